//! FBX reading (binary and ASCII, FBX 6 and 7) through `ufbx`.
//!
//! ufbx converts the file's axes and units to the clip's (metres, +Y up, +Z forward, right
//! handed), so the numbers match a glTF of the same scene. The skeleton is the bones (limb
//! nodes and the nodes skin clusters bind to) below their deepest common ancestor; nodes
//! above it are folded into the root. The chosen take (animation stack) is sampled at its own
//! key rate (the spacing of its keys, exact in FBX's time units) or a given one. The rest pose
//! is the bind pose (skin clusters, else the file's bind pose, else the nodes' static
//! transforms), and the clip is in the BVH convention (see `scene.rs`).

use super::gltf::{AnimationChoice, AnimationInfo, MAX_JOINT_SAMPLES, SceneReadOptions, smooth_normals};
use super::scene::{NodeSkeleton, joint_name, key_interval, leaf_tips};
use crate::model::{Clip, INFLUENCES, MeshError, ModelError, SkinnedMesh};
use glam::{DMat4, DQuat, DVec3, Mat4, Vec2, Vec3};
use std::collections::{HashMap, HashSet};

/// An FBX file read: the clip of the chosen take and the meshes skinned to its skeleton.
#[derive(Clone, Debug)]
pub struct FbxFile {
    pub clip: Clip,
    /// Meshes skinned to the clip's skeleton, in the clip's model space.
    pub meshes: Vec<SkinnedMesh>,
    pub animations: Vec<AnimationInfo>,
    /// Index of the take the clip was read from.
    pub animation: usize,
    pub warnings: Vec<String>,
}

/// Why an FBX file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum FbxError {
    #[error("corrupt or unreadable FBX: {0}")]
    Parse(String),
    #[error("the file has no animation (take): nothing to loop")]
    NoAnimation,
    #[error("no take {wanted}; the file has {available}")]
    NoSuchAnimation { wanted: String, available: String },
    #[error("the file has no bones (limb nodes or skin clusters)")]
    NoBones,
    #[error("{0}")]
    Skeleton(String),
    #[error("the take '{0}' animates none of the skeleton's bones")]
    NotAnimated(String),
    #[error(
        "the take would have {frames} frames of {joints} joints, more than cyclify reads (at most {limit} joint samples)"
    )]
    TooLong { frames: usize, joints: usize, limit: usize },
    #[error("{0}")]
    Model(#[from] ModelError),
    #[error("{0}")]
    Mesh(#[from] MeshError),
}

/// True when the bytes look like an FBX file (the binary magic, or an ASCII FBX's header).
pub fn is_fbx(bytes: &[u8]) -> bool {
    if bytes.starts_with(b"Kaydara FBX Binary") {
        return true;
    }
    let head = &bytes[..bytes.len().min(4096)];
    let text = String::from_utf8_lossy(head);
    text.trim_start_matches('\u{feff}').trim_start().starts_with("; FBX") || text.contains("FBXHeaderExtension:")
}

fn matrix(m: &ufbx::Matrix) -> DMat4 {
    DMat4::from_cols_array(&[
        m.m00, m.m10, m.m20, 0.0, m.m01, m.m11, m.m21, 0.0, m.m02, m.m12, m.m22, 0.0, m.m03, m.m13, m.m23, 1.0,
    ])
}

fn transform(t: &ufbx::Transform) -> DMat4 {
    DMat4::from_scale_rotation_translation(
        DVec3::new(t.scale.x, t.scale.y, t.scale.z),
        DQuat::from_xyzw(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w),
        DVec3::new(t.translation.x, t.translation.y, t.translation.z),
    )
}

/// Reads an FBX file from its bytes.
pub fn read_fbx(bytes: &[u8], options: &SceneReadOptions) -> Result<FbxFile, FbxError> {
    if bytes.is_empty() {
        return Err(FbxError::Parse("the file is empty".into()));
    }
    let opts = ufbx::LoadOpts {
        target_axes: ufbx::CoordinateAxes {
            right: ufbx::CoordinateAxis::PositiveX,
            up: ufbx::CoordinateAxis::PositiveY,
            front: ufbx::CoordinateAxis::PositiveZ,
        },
        target_unit_meters: 1.0,
        space_conversion: ufbx::SpaceConversion::AdjustTransforms,
        inherit_mode_handling: ufbx::InheritModeHandling::Compensate,
        load_external_files: false,
        // Embedded textures are read (material colours and base-colour textures).
        ignore_embedded: false,
        generate_missing_normals: true,
        ..Default::default()
    };
    let scene = ufbx::load_memory(bytes, opts).map_err(|e| {
        let what = e.description.to_string();
        let info = e.info().to_string();
        FbxError::Parse(if info.is_empty() { what } else { format!("{what} ({info})") })
    })?;
    let mut warnings = Vec::new();

    let stacks: Vec<&ufbx::AnimStack> = scene.anim_stacks.iter().map(|s| &**s).collect();
    if stacks.is_empty() {
        return Err(FbxError::NoAnimation);
    }
    let name_of = |s: &ufbx::AnimStack, i: usize| {
        let n = s.element.name.to_string();
        if n.is_empty() { format!("take{i}") } else { n }
    };
    let chosen = match &options.animation {
        None => 0,
        Some(AnimationChoice::Index(i)) if *i < stacks.len() => *i,
        Some(AnimationChoice::Name(n)) if stacks.iter().enumerate().any(|(i, s)| name_of(s, i) == *n) => {
            stacks.iter().enumerate().position(|(i, s)| name_of(s, i) == *n).unwrap_or(0)
        }
        Some(wanted) => {
            let list: Vec<String> =
                stacks.iter().enumerate().map(|(i, s)| format!("{i} '{}'", name_of(s, i))).collect();
            return Err(FbxError::NoSuchAnimation {
                wanted: match wanted {
                    AnimationChoice::Index(i) => format!("number {i}"),
                    AnimationChoice::Name(n) => format!("named '{n}'"),
                },
                available: list.join(", "),
            });
        }
    };

    // Bones: limb nodes and the nodes skin clusters bind to.
    let node_count = scene.nodes.len();
    let index_of = |n: &ufbx::Node| n.element.typed_id as usize;
    let mut bones: HashSet<usize> = HashSet::new();
    for node in scene.nodes.iter() {
        if node.bone.is_some() || node.attrib_type == ufbx::ElementType::Bone {
            bones.insert(index_of(node));
        }
    }
    for cluster in scene.skin_clusters.iter() {
        if let Some(b) = &cluster.bone_node {
            bones.insert(index_of(b));
        }
    }
    if bones.is_empty() {
        return Err(FbxError::NoBones);
    }
    let parent: Vec<Option<usize>> = (0..node_count)
        .map(|i| scene.nodes[i].parent.as_ref().map(|p| index_of(p)).filter(|p| *p < node_count))
        .collect();
    let ancestors = |mut n: usize| {
        let mut out = Vec::new();
        while let Some(p) = parent[n] {
            if out.len() > node_count {
                break;
            }
            out.push(p);
            n = p;
        }
        out
    };
    // The deepest common ancestor of all bones (the scene root counts as no bone).
    let mut common: Option<Vec<usize>> = None;
    let mut sorted_bones: Vec<usize> = bones.iter().copied().collect();
    sorted_bones.sort_unstable();
    for &b in &sorted_bones {
        let mut chain = ancestors(b);
        chain.reverse();
        chain.push(b);
        common = Some(match common {
            None => chain,
            Some(c) => c.iter().zip(&chain).take_while(|(a, b)| a == b).map(|(a, _)| *a).collect(),
        });
    }
    let chain = common.unwrap_or_default();
    let root = *chain.last().ok_or_else(|| FbxError::Skeleton("the bones share no common ancestor".into()))?;
    // The scene root is not a joint: the skeleton starts at the one node below it that holds
    // every bone.
    let root = if scene.nodes[root].is_root {
        let below: Vec<usize> = scene.nodes[root].children.iter().map(|c| index_of(c)).collect();
        match below
            .iter()
            .filter(|c| sorted_bones.iter().any(|b| *b == **c || ancestors(*b).contains(c)))
            .collect::<Vec<_>>()[..]
        {
            [only] => *only,
            _ => return Err(FbxError::Skeleton("the bones form more than one skeleton".into())),
        }
    } else {
        root
    };
    let on_path: HashSet<usize> = sorted_bones
        .iter()
        .flat_map(|&b| std::iter::once(b).chain(ancestors(b).into_iter().take_while(move |a| *a != root)))
        .chain(std::iter::once(root))
        .collect();
    let mut skeleton_nodes = vec![root];
    let mut stack: Vec<usize> = scene.nodes[root].children.iter().rev().map(|c| index_of(c)).collect();
    while let Some(n) = stack.pop() {
        if on_path.contains(&n) {
            skeleton_nodes.push(n);
            stack.extend(scene.nodes[n].children.iter().rev().map(|c| index_of(c)));
        }
    }
    let above: Vec<usize> = ancestors(root).into_iter().rev().collect();
    let joint_of: HashMap<usize, usize> = skeleton_nodes.iter().enumerate().map(|(j, &n)| (n, j)).collect();
    let parents: Vec<Option<usize>> =
        skeleton_nodes.iter().map(|&n| parent[n].and_then(|p| joint_of.get(&p).copied())).collect();

    // Take summaries and key times. A baked file keys every curve at the same times, so the
    // times of each distinct (first, last, count) of keys are gathered once.
    let node_of_element: HashMap<u32, usize> =
        scene.nodes.iter().map(|n| (n.element.element_id, index_of(n))).collect();
    let mut infos = Vec::new();
    let mut chosen_times = Vec::new();
    for (i, s) in stacks.iter().enumerate() {
        let mut times = Vec::new();
        let mut seen = HashSet::new();
        let mut animated = HashSet::new();
        for layer in s.layers.iter() {
            for prop in layer.anim_props.iter() {
                let Some(&owner) = node_of_element.get(&prop.element.element_id) else { continue };
                let joint = joint_of.get(&owner).copied();
                if joint.is_none() && !above.contains(&owner) {
                    continue;
                }
                for c in prop.anim_value.curves.iter().flatten() {
                    let keys = &c.keyframes;
                    let (Some(first), Some(last)) = (keys.first(), keys.last()) else { continue };
                    if let Some(j) = joint {
                        animated.insert(j);
                    }
                    if seen.insert((first.time.to_bits(), last.time.to_bits(), keys.len())) {
                        times.extend(keys.iter().map(|k| k.time));
                    }
                }
            }
        }
        times.sort_by(f64::total_cmp);
        times.dedup();
        let duration_secs = match (times.first(), times.last()) {
            (Some(a), Some(b)) => b - a,
            _ => (s.time_end - s.time_begin).max(0.0),
        };
        infos.push(AnimationInfo {
            index: i,
            name: name_of(s, i),
            duration_secs,
            joints: animated.len(),
            key_fps: key_interval(&times, false).map(|dt| 1.0 / dt),
        });
        if i == chosen {
            if animated.is_empty() {
                return Err(FbxError::NotAnimated(name_of(s, i)));
            }
            chosen_times = times;
        }
    }
    let stack = stacks[chosen];
    let (t0, t1) = match (chosen_times.first(), chosen_times.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => (stack.time_begin, stack.time_end.max(stack.time_begin)),
    };
    let dt = match options.fps {
        Some(fps) => 1.0 / fps,
        None => key_interval(&chosen_times, false).unwrap_or_else(|| {
            let fps = scene.settings.frames_per_second;
            if fps.is_finite() && fps > 0.0 { 1.0 / fps } else { 1.0 / 30.0 }
        }),
    };
    let span = ((t1 - t0) / dt).round();
    let frames = span as usize + 1;
    if !span.is_finite() || frames.saturating_mul(skeleton_nodes.len()) > MAX_JOINT_SAMPLES {
        return Err(FbxError::TooLong { frames, joints: skeleton_nodes.len(), limit: MAX_JOINT_SAMPLES });
    }

    // World transforms per frame.
    let anim = &stack.anim;
    let nodes: Vec<&ufbx::Node> = skeleton_nodes.iter().map(|&n| &scene.nodes[n]).collect();
    let above_nodes: Vec<&ufbx::Node> = above.iter().map(|&n| &scene.nodes[n]).collect();
    let shared = Shared { anim, nodes: &nodes, above: &above_nodes, parents: &parents };
    let world = shared.world_transforms(t0, dt, frames);

    // The rest (bind) pose: skin clusters, else the bind pose, else static transforms.
    let mut rest: Vec<Option<DMat4>> = vec![None; skeleton_nodes.len()];
    for cluster in scene.skin_clusters.iter() {
        if let Some(&j) = cluster.bone_node.as_ref().and_then(|b| joint_of.get(&index_of(b))) {
            rest[j].get_or_insert(matrix(&cluster.bind_to_world));
        }
    }
    for pose in scene.poses.iter().filter(|p| p.is_bind_pose) {
        for bp in pose.bone_poses.iter() {
            if let Some(&j) = joint_of.get(&index_of(&bp.bone_node)) {
                rest[j].get_or_insert(matrix(&bp.bone_to_world));
            }
        }
    }
    let rest: Vec<DMat4> = rest
        .into_iter()
        .zip(&skeleton_nodes)
        .map(|(r, &n)| r.unwrap_or_else(|| matrix(&scene.nodes[n].node_to_world)))
        .collect();

    let mut taken = HashSet::new();
    let names: Vec<String> = skeleton_nodes
        .iter()
        .map(|&n| joint_name(Some(scene.nodes[n].element.name.as_ref()), &format!("node{n}"), &mut taken))
        .collect();

    // Skinned meshes.
    let mut raw = Vec::new();
    let mut textures = HashMap::new();
    for mesh in scene.meshes.iter() {
        let Some(skin) = mesh.skin_deformers.first() else { continue };
        match read_mesh(mesh, skin, &joint_of, index_of, &rest, &mut textures, &mut warnings) {
            Ok(Some(m)) => raw.push(m),
            Ok(None) => warnings
                .push(format!("mesh '{}' is skinned to bones outside the skeleton; left out", mesh.element.name)),
            Err(e) => warnings.push(format!("mesh '{}': {e}; left out", mesh.element.name)),
        }
    }
    let mut per_joint: Vec<Vec<DVec3>> = vec![Vec::new(); skeleton_nodes.len()];
    for m in &raw {
        for (v, p) in m.positions.iter().enumerate() {
            let best = (0..INFLUENCES).max_by(|a, b| m.weights[v][*a].total_cmp(&m.weights[v][*b])).unwrap_or(0);
            per_joint[m.joints[v][best] as usize].push(p.as_dvec3());
        }
    }
    let tips = leaf_tips(&rest, &per_joint);
    let skeleton = NodeSkeleton { names, parents, rest, frames: world, frame_time_secs: dt, tips };
    let (clip, rebase) = skeleton.to_clip()?;
    let mut meshes = Vec::new();
    for m in raw {
        let inverse_bind: Vec<Mat4> = (0..skeleton_nodes.len())
            .map(|j| (rebase.file_joint_to_clip_joint(j).as_dmat4() * m.world_to_bone[j]).as_mat4())
            .collect();
        meshes.push(
            SkinnedMesh::new(
                m.name,
                clip.skeleton(),
                m.positions,
                m.normals,
                m.joints,
                m.weights,
                m.indices,
                inverse_bind,
            )?
            .with_materials(m.uvs, &m.triangle_materials, m.materials)?,
        );
    }
    Ok(FbxFile { clip, meshes, animations: infos, animation: chosen, warnings })
}

/// What evaluating the take needs, to be shared by the threads that evaluate its frames.
struct Shared<'a> {
    anim: &'a ufbx::Anim,
    nodes: &'a [&'a ufbx::Node],
    above: &'a [&'a ufbx::Node],
    parents: &'a [Option<usize>],
}

// SAFETY: a loaded ufbx scene is immutable and `ufbx_evaluate_transform` only reads it; ufbx.h
// lists the few functions that must not run concurrently (evaluate_scene, free_scene,
// subdivide_mesh, tessellate_nurbs_surface, free_mesh), and then only for compilers without
// atomics. The pointers inside the scene stay valid while the scene (borrowed for 'a) lives.
unsafe impl Sync for Shared<'_> {}

impl Shared<'_> {
    /// `world_from_node` of every joint on every frame, `[frame][joint]`, frames evaluated in
    /// parallel.
    fn world_transforms(&self, t0: f64, dt: f64, frames: usize) -> Vec<DMat4> {
        use rayon::prelude::*;
        let n = self.nodes.len();
        let mut world = vec![DMat4::IDENTITY; frames * n];
        world.par_chunks_mut(n.max(1) * 16).enumerate().for_each(|(chunk, out)| {
            for (k, frame) in out.chunks_mut(n.max(1)).enumerate() {
                self.frame(t0 + (chunk * 16 + k) as f64 * dt, frame);
            }
        });
        world
    }

    fn frame(&self, t: f64, frame: &mut [DMat4]) {
        let above = self
            .above
            .iter()
            .fold(DMat4::IDENTITY, |m, node| m * transform(&ufbx::evaluate_transform(self.anim, node, t)));
        for j in 0..self.nodes.len() {
            let parent = self.parents[j].map_or(above, |p| frame[p]);
            frame[j] = parent * transform(&ufbx::evaluate_transform(self.anim, self.nodes[j], t));
        }
    }
}

struct RawMesh {
    name: String,
    /// World positions at bind (the mesh node's placement applied).
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    joints: Vec<[u16; INFLUENCES]>,
    weights: Vec<[f32; INFLUENCES]>,
    indices: Vec<u32>,
    /// `bone_from_world` at bind, per skeleton joint.
    world_to_bone: Vec<DMat4>,
    /// Texture coordinates (v down the image, as glTF has them; empty without), each
    /// triangle's material, and the mesh's materials (a default one without any).
    uvs: Vec<Vec2>,
    triangle_materials: Vec<usize>,
    materials: Vec<crate::model::Material>,
}

/// One vertex per face corner (FBX attributes live on corners), triangulated, with the four
/// largest skin weights of its control point.
fn read_mesh(
    mesh: &ufbx::Mesh,
    skin: &ufbx::SkinDeformer,
    joint_of: &HashMap<usize, usize>,
    index_of: impl Fn(&ufbx::Node) -> usize,
    rest: &[DMat4],
    textures: &mut HashMap<u32, Option<std::sync::Arc<crate::model::Texture>>>,
    warnings: &mut Vec<String>,
) -> Result<Option<RawMesh>, String> {
    let mut cluster_joint = Vec::with_capacity(skin.clusters.len());
    let mut world_to_bone: Vec<DMat4> = rest.iter().map(|m| m.inverse()).collect();
    // FBX skinning: a vertex follows `world_from_bone(t) * bone_from_geometry`; the mesh's
    // own placement gives its world position at bind.
    let g2w = mesh.element.instances.first().map_or(DMat4::IDENTITY, |n| matrix(&n.geometry_to_world));
    let w2g = g2w.inverse();
    for cluster in skin.clusters.iter() {
        let Some(&j) = cluster.bone_node.as_ref().and_then(|b| joint_of.get(&index_of(b))) else {
            return Ok(None);
        };
        cluster_joint.push(j);
        world_to_bone[j] = matrix(&cluster.geometry_to_bone) * w2g;
    }
    let normal_m = g2w.inverse().transpose();
    let mut out = RawMesh {
        name: mesh.element.name.to_string(),
        positions: Vec::new(),
        normals: Vec::new(),
        joints: Vec::new(),
        weights: Vec::new(),
        indices: Vec::new(),
        world_to_bone,
        uvs: Vec::new(),
        triangle_materials: Vec::new(),
        materials: mesh.materials.iter().map(|m| super::material::fbx_material(m, textures, warnings)).collect(),
    };
    if out.materials.is_empty() {
        out.materials.push(crate::model::Material::default());
    }
    let has_uvs = mesh.vertex_uv.exists;
    let mut tri = Vec::new();
    let has_normals = mesh.vertex_normal.exists;
    for (face_index, face) in mesh.faces.iter().enumerate() {
        if face.num_indices < 3 {
            continue;
        }
        let n = ufbx::triangulate_face_vec(&mut tri, mesh, *face);
        let material = mesh.face_material.get(face_index).map_or(0, |m| *m as usize);
        let material = if material < out.materials.len() { material } else { 0 };
        out.triangle_materials.extend(std::iter::repeat_n(material, (n as usize).min(tri.len() / 3)));
        for &corner in &tri[..(3 * n as usize).min(tri.len())] {
            let corner = corner as usize;
            let vertex = *mesh.vertex_indices.get(corner).ok_or("a face corner outside the mesh")? as usize;
            let p = mesh
                .vertex_position
                .values
                .get(*mesh.vertex_position.indices.get(corner).ok_or("bad position index")? as usize)
                .ok_or("bad position index")?;
            let p = g2w.transform_point3(DVec3::new(p.x, p.y, p.z));
            let normal = if has_normals {
                let k = *mesh.vertex_normal.indices.get(corner).ok_or("bad normal index")? as usize;
                let q = mesh.vertex_normal.values.get(k).ok_or("bad normal index")?;
                normal_m.transform_vector3(DVec3::new(q.x, q.y, q.z)).normalize_or_zero().as_vec3()
            } else {
                Vec3::ZERO
            };
            let mut influences: Vec<(u16, f32)> = match skin.vertices.get(vertex) {
                Some(sv) => {
                    let start = sv.weight_begin as usize;
                    let end = start + sv.num_weights as usize;
                    skin.weights
                        .get(start..end)
                        .ok_or("skin weights out of range")?
                        .iter()
                        .filter_map(|w| {
                            cluster_joint.get(w.cluster_index as usize).map(|j| (*j as u16, w.weight as f32))
                        })
                        .collect()
                }
                None => Vec::new(),
            };
            influences.sort_by(|a, b| b.1.total_cmp(&a.1));
            influences.truncate(INFLUENCES);
            let sum: f32 = influences.iter().map(|i| i.1.max(0.0)).sum();
            let mut joints = [0u16; INFLUENCES];
            let mut weights = [0f32; INFLUENCES];
            if sum > 0.0 && sum.is_finite() {
                for (k, (j, w)) in influences.iter().enumerate() {
                    joints[k] = *j;
                    weights[k] = w.max(0.0) / sum;
                }
            } else {
                // An unweighted vertex follows the skeleton's root.
                weights[0] = 1.0;
            }
            if has_uvs {
                // FBX counts v up from the image's bottom row; glTF (and the view) down from
                // its top.
                let uv = mesh
                    .vertex_uv
                    .indices
                    .get(corner)
                    .and_then(|k| mesh.vertex_uv.values.get(*k as usize))
                    .map_or(Vec2::ZERO, |uv| Vec2::new(uv.x as f32, 1.0 - uv.y as f32));
                out.uvs.push(if uv.is_finite() { uv } else { Vec2::ZERO });
            }
            out.indices.push(out.positions.len() as u32);
            out.positions.push(p.as_vec3());
            out.normals.push(normal);
            out.joints.push(joints);
            out.weights.push(weights);
        }
    }
    if !has_normals || out.normals.contains(&Vec3::ZERO) {
        let mut normals = vec![Vec3::ZERO; out.positions.len()];
        smooth_normals(&out.positions, &out.indices, 0, &mut normals);
        for (n, s) in out.normals.iter_mut().zip(normals) {
            if *n == Vec3::ZERO {
                *n = s;
            }
        }
    }
    Ok(Some(out))
}
