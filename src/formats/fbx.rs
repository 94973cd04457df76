//! FBX reading (binary and ASCII, FBX 6 and 7) through `ufbx`.
//!
//! ufbx converts the file's axes and units to the clip's (metres, +Y up, +Z forward, right
//! handed), so the numbers match a glTF of the same scene. The skeleton is the bones (limb
//! nodes and the nodes skin clusters bind to) below their deepest common ancestor; nodes
//! above it are folded into the root. The chosen take (animation stack) is sampled at its own
//! key rate (the spacing of its keys, exact in FBX's time units) or a given one. The rest pose
//! is the bind pose (skin clusters, else the file's bind pose, else the nodes' static
//! transforms), and the clip is in the BVH convention (see `scene.rs`).

use super::gltf::{
    AnimationChoice, AnimationInfo, MAX_JOINT_SAMPLES, MeshSummary, SceneReadOptions, SceneSummary, smooth_normals,
};
pub use super::material::FbxResolver;
use super::scene::{Forest, NodeSkeleton, joint_name, key_interval, leaf_tips};
use crate::model::{Clip, INFLUENCES, MeshError, ModelError, SkinnedMesh};
use crate::text::escaped;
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
    #[error(
        "reading the file would take more than the {} MiB cyclify allows for an FBX scene (a compressed array \
         inflates past it, or the scene is that large)",
        MAX_UFBX_BYTES >> 20
    )]
    TooBig,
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
        "the take would have {frames} frames of {joints} joints, {} joint samples: more than the {limit} cyclify reads; \
         sample it at a lower rate with --fps",
        frames.saturating_mul(*joints)
    )]
    TooLong { frames: usize, joints: usize, limit: usize },
    #[error(transparent)]
    Scene(#[from] super::scene::SceneError),
    #[error("{0}")]
    Model(#[from] ModelError),
    #[error("{0}")]
    Mesh(#[from] MeshError),
}

/// The most memory ufbx may take for a file's parsed scene, and as much again for its work
/// while parsing: 384 MiB each.
pub const MAX_UFBX_BYTES: usize = 384 << 20;

/// True when the bytes look like an FBX file (the binary magic, or an ASCII FBX's header).
pub fn is_fbx(bytes: &[u8]) -> bool {
    if bytes.starts_with(b"Kaydara FBX Binary") {
        return true;
    }
    let head = &bytes[..bytes.len().min(4096)];
    let text = String::from_utf8_lossy(head);
    text.trim_start_matches('\u{feff}').trim_start().starts_with("; FBX") || text.contains("FBXHeaderExtension:")
}

/// Frames a summary checks, spread over the take from its first to its last.
const SUMMARY_FRAMES: usize = 16;

/// The frame rate a file states by its time mode, a custom one as it is written (Blender's
/// keys for 120 fps lie at 1/120.00048 s, as its custom rate says); `None` for the default
/// mode, which states none.
fn stated_fps(settings: &ufbx::SceneSettings) -> Option<f64> {
    // A file without a TimeMode property states nothing (ufbx fills in a default).
    let written = settings
        .props
        .find_prop("TimeMode")
        .is_some_and(|p| !p.flags.has_any(ufbx::PropFlags::NOT_FOUND | ufbx::PropFlags::SYNTHETIC));
    let fps = settings.frames_per_second;
    (written && settings.time_mode != ufbx::TimeMode::Default && fps.is_finite() && (0.1..=10_000.0).contains(&fps))
        .then_some(fps)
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

/// Reads an FBX file from its bytes; textures not embedded in it are left out (see
/// [`read_fbx_with`]).
pub fn read_fbx(bytes: &[u8], options: &SceneReadOptions) -> Result<FbxFile, FbxError> {
    read_fbx_with(bytes, options, &mut |_| Err("the file was read without its folder".into()))
}

/// Reads an FBX file from its bytes; `resolve` reads a texture's file that is not embedded
/// (called with the names the texture gives, see `material::fbx_texture_names`).
pub fn read_fbx_with(bytes: &[u8], options: &SceneReadOptions, resolve: &mut FbxResolver) -> Result<FbxFile, FbxError> {
    match read(bytes, options, false, resolve)? {
        Read::File(f) => Ok(*f),
        Read::Summary(_) => unreachable!("a file is read whole unless its summary is asked for"),
    }
}

/// [`read_fbx`]'s checks and what `cyclify info` says (see [`SceneSummary`]), without sampling
/// the take or reading the meshes' vertices (their control points are counted).
pub fn read_fbx_summary(bytes: &[u8], options: &SceneReadOptions) -> Result<SceneSummary, FbxError> {
    match read(bytes, options, true, &mut |_| Err("not read for a summary".into()))? {
        Read::Summary(s) => Ok(s),
        Read::File(f) => Ok(SceneSummary::of_read(&f.clip, f.animations, f.animation, &f.meshes, f.warnings)),
    }
}

enum Read {
    File(Box<FbxFile>),
    Summary(SceneSummary),
}

fn read(bytes: &[u8], options: &SceneReadOptions, summary: bool, resolve: &mut FbxResolver) -> Result<Read, FbxError> {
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
        // A compressed array that inflates past these ends the read with a clear error, within
        // the memory the limits allow.
        temp_allocator: ufbx::AllocatorOpts { memory_limit: MAX_UFBX_BYTES, ..Default::default() },
        result_allocator: ufbx::AllocatorOpts { memory_limit: MAX_UFBX_BYTES, ..Default::default() },
        ..Default::default()
    };
    let scene = ufbx::load_memory(bytes, opts).map_err(|e| {
        if matches!(e.type_, ufbx::ErrorType::MemoryLimit | ufbx::ErrorType::AllocationLimit) {
            return FbxError::TooBig;
        }
        let what = e.description.to_string();
        let info = e.info().to_string();
        FbxError::Parse(escaped(&if info.is_empty() { what } else { format!("{what} ({info})") }).into_owned())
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
    // `None`: the first take that moves the skeleton, found once the takes are summed up.
    let asked = match &options.animation {
        None => None,
        Some(AnimationChoice::Index(i)) if *i < stacks.len() => Some(*i),
        Some(AnimationChoice::Name(n)) if stacks.iter().enumerate().any(|(i, s)| name_of(s, i) == *n) => {
            stacks.iter().enumerate().position(|(i, s)| name_of(s, i) == *n)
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
    // A mesh without a skin deformer below a bone (a rigid part, a prop in a hand) moves with
    // its parent, which joins the skeleton.
    let unskinned_mesh = |n: &ufbx::Node| n.mesh.as_ref().is_some_and(|m| m.skin_deformers.is_empty());
    let mut rigid_parents = Vec::new();
    for node in scene.nodes.iter().filter(|n| unskinned_mesh(n)) {
        let Some(p) = parent[index_of(node)] else { continue };
        let mut at = Some(p);
        let mut steps = 0;
        while let Some(a) = at
            && steps <= node_count
        {
            if bones.contains(&a) {
                rigid_parents.push(p);
                break;
            }
            at = parent[a];
            steps += 1;
        }
    }
    bones.extend(rigid_parents);
    let children: Vec<Vec<usize>> = (0..node_count)
        .map(|i| scene.nodes[i].children.iter().map(|c| index_of(c)).filter(|c| *c < node_count).collect())
        .collect();
    let forest = Forest::new(parent.clone(), children)
        .map_err(|n| FbxError::Skeleton(format!("the node hierarchy has a cycle through node {n}")))?;
    let mut sorted_bones: Vec<usize> = bones.iter().copied().collect();
    sorted_bones.sort_unstable();
    // The deepest common ancestor of all bones. The scene root is not a joint: bones whose only
    // common ancestor is the scene root lie in separate trees.
    let root = forest
        .common_ancestor(sorted_bones.iter().copied())
        .filter(|r| !scene.nodes[*r].is_root)
        .ok_or_else(|| FbxError::Skeleton("the bones form more than one skeleton".into()))?;
    let on_path = forest.paths_up_to(sorted_bones.iter().copied(), root);
    let skeleton_nodes = forest.subtree(root, &|n| on_path.contains(&n));
    super::scene::check_joint_count(skeleton_nodes.len())?;
    let above: Vec<usize> = forest.ancestors(root).into_iter().rev().collect();
    let above_set: HashSet<usize> = above.iter().copied().collect();
    let joint_of: HashMap<usize, usize> = skeleton_nodes.iter().enumerate().map(|(j, &n)| (n, j)).collect();
    let parents: Vec<Option<usize>> =
        skeleton_nodes.iter().map(|&n| parent[n].and_then(|p| joint_of.get(&p).copied())).collect();

    // Take summaries and key times. A baked file keys every curve at the same times, so the
    // times of each distinct (first, last, count) of keys are gathered once.
    let node_of_element: HashMap<u32, usize> =
        scene.nodes.iter().map(|n| (n.element.element_id, index_of(n))).collect();
    let mut infos = Vec::new();
    let mut take_times = Vec::new();
    for (i, s) in stacks.iter().enumerate() {
        let mut times = Vec::new();
        let mut seen = HashSet::new();
        let mut animated = HashSet::new();
        let mut moving = false;
        for layer in s.layers.iter() {
            for prop in layer.anim_props.iter() {
                let Some(&owner) = node_of_element.get(&prop.element.element_id) else { continue };
                let joint = joint_of.get(&owner).copied();
                if joint.is_none() && !above_set.contains(&owner) {
                    continue;
                }
                for c in prop.anim_value.curves.iter().flatten() {
                    let keys = &c.keyframes;
                    let (Some(first), Some(last)) = (keys.first(), keys.last()) else { continue };
                    if let Some(j) = joint {
                        animated.insert(j);
                    }
                    moving |= keys.iter().any(|k| (k.value - first.value).abs() > 1e-9 * first.value.abs().max(1.0));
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
            moves: moving && duration_secs > 0.0,
        });
        take_times.push(times);
    }
    // A DCC tool's export often starts with an empty or still take ("Take 001").
    let chosen = asked.unwrap_or_else(|| infos.iter().position(|a| a.moves).unwrap_or(0));
    if infos[chosen].joints == 0 {
        return Err(FbxError::NotAnimated(name_of(stacks[chosen], chosen)));
    }
    let chosen_times = std::mem::take(&mut take_times[chosen]);
    let stack = stacks[chosen];
    let (t0, t1) = match (chosen_times.first(), chosen_times.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => (stack.time_begin, stack.time_end.max(stack.time_begin)),
    };
    // Sampled at the file's own frame rate (its time mode), else its keys' rate.
    let dt = match options.fps.or_else(|| stated_fps(&scene.settings)) {
        Some(fps) => 1.0 / fps,
        None => key_interval(&chosen_times, false).unwrap_or(1.0 / 30.0),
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
    let mut world = |first: usize, out: &mut [DMat4]| shared.world_transforms(t0 + first as f64 * dt, dt, out);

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

    // The joint a mesh node without a skin moves with: its nearest ancestor that is a joint.
    let rigid_joint_of = |node: &ufbx::Node| -> Option<usize> {
        let mut at = parent[index_of(node)];
        let mut steps = 0;
        while let Some(a) = at
            && steps <= node_count
        {
            if let Some(&j) = joint_of.get(&a) {
                return Some(j);
            }
            at = parent[a];
            steps += 1;
        }
        None
    };
    let mut taken = HashSet::new();
    let names: Vec<String> = skeleton_nodes
        .iter()
        .map(|&n| joint_name(Some(scene.nodes[n].element.name.as_ref()), &format!("node{n}"), &mut taken))
        .collect();

    if summary {
        // The poses a read would refuse, looked for at rest and on frames spread over the take
        // (a read checks every frame).
        super::scene::check_pose(&names, &rest, None)?;
        let mut frame = vec![DMat4::IDENTITY; skeleton_nodes.len()];
        for k in 0..SUMMARY_FRAMES.min(frames) {
            let f = k * (frames - 1) / (SUMMARY_FRAMES - 1).max(1);
            shared.world_transforms(t0 + f as f64 * dt, dt, &mut frame);
            super::scene::check_pose(&names, &frame, Some(f))?;
        }
        let skinned_here = |mesh: &ufbx::Mesh| {
            mesh.skin_deformers.first().is_some_and(|skin| {
                skin.clusters.iter().all(|c| c.bone_node.as_ref().is_some_and(|b| joint_of.contains_key(&index_of(b))))
            })
        };
        let mut meshes: Vec<MeshSummary> = scene
            .meshes
            .iter()
            .filter(|m| skinned_here(m))
            .map(|m| MeshSummary {
                name: m.element.name.to_string(),
                vertices: m.num_vertices,
                triangles: m.num_triangles,
                rigid_under: None,
            })
            .collect();
        for node in scene.nodes.iter().filter(|n| unskinned_mesh(n)) {
            let (Some(mesh), Some(j)) = (node.mesh.as_ref(), rigid_joint_of(node)) else { continue };
            meshes.push(MeshSummary {
                name: node.element.name.to_string(),
                vertices: mesh.num_vertices,
                triangles: mesh.num_triangles,
                rigid_under: Some(names[j].clone()),
            });
        }
        return Ok(Read::Summary(SceneSummary {
            frames,
            frame_time_secs: dt,
            joints: skeleton_nodes.len(),
            animations: infos,
            animation: chosen,
            meshes,
            warnings,
        }));
    }

    // Skinned meshes.
    let mut raw = Vec::new();
    let mut textures = HashMap::new();
    for mesh in scene.meshes.iter() {
        let Some(skin) = mesh.skin_deformers.first() else { continue };
        let bind = Bind::Skin { skin, joint_of: &joint_of };
        match read_mesh(mesh, bind, index_of, &rest, &mut textures, resolve, &mut warnings) {
            Ok(Some(m)) => raw.push(m),
            Ok(None) => warnings
                .push(format!("mesh '{}' is skinned to bones outside the skeleton; left out", mesh.element.name)),
            Err(e) => warnings.push(format!("mesh '{}': {e}; left out", mesh.element.name)),
        }
    }
    // Rigid parts: bound to their joint with weight 1, at their place relative to it in the
    // file's static transforms, moved to the joint's rest.
    for node in scene.nodes.iter().filter(|n| unskinned_mesh(n)) {
        let (Some(mesh), Some(joint)) = (node.mesh.as_ref(), rigid_joint_of(node)) else { continue };
        let bone_from_geometry =
            matrix(&scene.nodes[skeleton_nodes[joint]].node_to_world).inverse() * matrix(&node.geometry_to_world);
        let bind = Bind::Rigid { joint, world_from_geometry: rest[joint] * bone_from_geometry };
        match read_mesh(mesh, bind, index_of, &rest, &mut textures, resolve, &mut warnings) {
            Ok(Some(mut m)) => {
                m.name = node.element.name.to_string();
                m.rigid_under = Some(joint);
                raw.push(m);
            }
            Ok(None) => {}
            Err(e) => warnings.push(format!("mesh '{}': {e}; left out", node.element.name)),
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
    let skeleton =
        NodeSkeleton { names, parents: parents.clone(), rest, frame_count: frames, frame_time_secs: dt, tips };
    let (clip, rebase) = skeleton.to_clip(&mut world)?;
    let mut meshes = Vec::new();
    for m in raw {
        let inverse_bind: Vec<Mat4> = (0..skeleton_nodes.len())
            .map(|j| (rebase.file_joint_to_clip_joint(j).as_dmat4() * m.world_to_bone[j]).as_mat4())
            .collect();
        let mesh = SkinnedMesh::new(
            m.name,
            clip.skeleton(),
            m.positions,
            m.normals,
            m.joints,
            m.weights,
            m.indices,
            inverse_bind,
        )?
        .with_materials(m.uvs, &m.triangle_materials, m.materials)?;
        meshes.push(match m.rigid_under {
            Some(j) => mesh.rigid_under(crate::model::JointId(j)),
            None => mesh,
        });
    }
    Ok(Read::File(Box::new(FbxFile { clip, meshes, animations: infos, animation: chosen, warnings })))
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
    /// `world_from_node` of every joint on the frames `out` holds (`[frame][joint]`, the first
    /// at `t0`), evaluated in parallel.
    fn world_transforms(&self, t0: f64, dt: f64, out: &mut [DMat4]) {
        use rayon::prelude::*;
        let n = self.nodes.len().max(1);
        out.par_chunks_mut(n * 16).enumerate().for_each(|(chunk, out)| {
            for (k, frame) in out.chunks_mut(n).enumerate() {
                self.frame(t0 + (chunk * 16 + k) as f64 * dt, frame);
            }
        });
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
    /// The joint a mesh without a skin is rigid on.
    rigid_under: Option<usize>,
}

/// How a mesh is bound to the skeleton.
#[derive(Clone, Copy)]
enum Bind<'a> {
    /// By its skin deformer's clusters.
    Skin { skin: &'a ufbx::SkinDeformer, joint_of: &'a HashMap<usize, usize> },
    /// Rigidly, every vertex weight 1 on `joint`; `world_from_geometry` puts its vertices at
    /// the joint's rest.
    Rigid { joint: usize, world_from_geometry: DMat4 },
}

/// Triangulated, with the four largest skin weights of each control point; corners that
/// share position, normal, texture coordinate, joints and weights are one vertex (FBX
/// attributes live on face corners).
fn read_mesh(
    mesh: &ufbx::Mesh,
    bind: Bind,
    index_of: impl Fn(&ufbx::Node) -> usize,
    rest: &[DMat4],
    textures: &mut HashMap<u32, Option<std::sync::Arc<crate::model::Texture>>>,
    resolve: &mut FbxResolver,
    warnings: &mut Vec<String>,
) -> Result<Option<RawMesh>, String> {
    let mut world_to_bone: Vec<DMat4> = rest.iter().map(|m| m.inverse()).collect();
    let (skin, g2w, cluster_joint) = match bind {
        Bind::Skin { skin, joint_of } => {
            let mut cluster_joint = Vec::with_capacity(skin.clusters.len());
            // FBX skinning: a vertex follows `world_from_bone(t) * bone_from_geometry`; the
            // mesh's own placement gives its world position at bind.
            let g2w = mesh.element.instances.first().map_or(DMat4::IDENTITY, |n| matrix(&n.geometry_to_world));
            let w2g = g2w.inverse();
            for cluster in skin.clusters.iter() {
                let Some(&j) = cluster.bone_node.as_ref().and_then(|b| joint_of.get(&index_of(b))) else {
                    return Ok(None);
                };
                cluster_joint.push(j);
                world_to_bone[j] = matrix(&cluster.geometry_to_bone) * w2g;
            }
            (Some(skin), g2w, cluster_joint)
        }
        Bind::Rigid { joint, world_from_geometry } => (None, world_from_geometry, vec![joint]),
    };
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
        materials: mesh
            .materials
            .iter()
            .map(|m| super::material::fbx_material(m, textures, resolve, warnings))
            .collect(),
        rigid_under: None,
    };
    // Each distinct corner's vertex, by the bits of everything it carries.
    let mut welded: HashMap<[u32; 16], u32> = HashMap::new();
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
            let mut influences: Vec<(u16, f32)> =
                match skin.and_then(|skin| skin.vertices.get(vertex).map(|v| (skin, v))) {
                    None if skin.is_none() => vec![(cluster_joint[0] as u16, 1.0)],
                    Some((skin, sv)) => {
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
            // FBX counts v up from the image's bottom row; glTF (and the view) down from its
            // top.
            let uv = if has_uvs {
                let uv = mesh
                    .vertex_uv
                    .indices
                    .get(corner)
                    .and_then(|k| mesh.vertex_uv.values.get(*k as usize))
                    .map_or(Vec2::ZERO, |uv| Vec2::new(uv.x as f32, 1.0 - uv.y as f32));
                if uv.is_finite() { uv } else { Vec2::ZERO }
            } else {
                Vec2::ZERO
            };
            let p = p.as_vec3();
            // Position, texture coordinate and weights exactly (a control point's and a UV
            // index's values); the normal to 1e-4 (a DCC tool computes each corner's normal
            // on its own, the same one differing in its last bits). A corner without a normal
            // of its own gets one from its triangles, below: it is not merged with another.
            let key = (normal != Vec3::ZERO).then(|| {
                let mut key = [0u32; 16];
                let exact = p.to_array().into_iter().chain(uv.to_array()).chain(weights).map(f32::to_bits);
                let quantised = normal.to_array().map(|c| (c * 1e4).round() as i32 as u32);
                for (k, bits) in exact.chain(quantised).enumerate() {
                    key[k] = bits;
                }
                key[12] = u32::from(joints[0]) | u32::from(joints[1]) << 16;
                key[13] = u32::from(joints[2]) | u32::from(joints[3]) << 16;
                key
            });
            if let Some(&i) = key.as_ref().and_then(|k| welded.get(k)) {
                out.indices.push(i);
                continue;
            }
            let i = out.positions.len() as u32;
            if let Some(k) = key {
                welded.insert(k, i);
            }
            if has_uvs {
                out.uvs.push(uv);
            }
            out.indices.push(i);
            out.positions.push(p);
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
