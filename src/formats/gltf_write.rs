//! glTF 2.0 writing, as `.glb` or `.gltf` with a `.bin`.
//!
//! Two ways: a clip read from a glTF file goes back into that file's document
//! ([`write_gltf_into`]): nodes, meshes, skins, materials, textures, every other animation and
//! every accessor's data stay as they were (buffers are merged into one and external images
//! embedded, byte for byte), and the clip is added as a new animation in the file's own node
//! conventions (or replaces the one it was read from). Any other clip gets a document of its
//! own ([`write_gltf_new`]): one node per joint with its rest offset, a skin, and the given
//! meshes (for BVH, a box around every bone), in metres.
//!
//! Every key of the clip becomes a key of the animation at `frame * frame_time` (LINEAR), so a
//! loop written with its closing frame ends on a key at `L / fps` and players that wrap by time
//! interpolate across the seam.

use super::gltf::{GltfError, GltfSource};
use crate::kinematics::forward_kinematics;
use crate::model::{Clip, JointId, SkinnedMesh};
use glam::{DMat4, DQuat, DVec3, Mat4, Quat, Vec3};
use serde_json::{Value, json};

/// How the document and its binary data are stored.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GltfLayout {
    /// One `.glb` file.
    Glb,
    /// A `.gltf` JSON file and a `.bin` beside it, named by this URI.
    Separate { bin_uri: String },
}

/// The bytes to write: the main file, and the `.bin` for [`GltfLayout::Separate`].
#[derive(Clone, Debug, PartialEq)]
pub struct GltfBytes {
    pub main: Vec<u8>,
    pub bin: Option<Vec<u8>>,
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// Binary data and the buffer views and accessors that describe it.
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    view_base: usize,
    accessor_base: usize,
}

impl Bin {
    fn new(data: Vec<u8>, view_base: usize, accessor_base: usize) -> Bin {
        Bin { data, views: Vec::new(), accessors: Vec::new(), view_base, accessor_base }
    }

    fn align(&mut self) {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
    }

    /// A buffer view over `bytes`; its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        self.align();
        let mut v = json!({"buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(v);
        self.view_base + self.views.len() - 1
    }

    /// An accessor of `width`-component floats in a view of its own; with bounds when asked.
    fn floats(&mut self, values: &[f32], width: usize, kind: &str, target: Option<u32>, bounds: bool) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let mut a = json!({"bufferView": view, "componentType": FLOAT, "count": values.len() / width, "type": kind});
        if bounds {
            let mut lo = vec![f32::INFINITY; width];
            let mut hi = vec![f32::NEG_INFINITY; width];
            for e in values.chunks(width) {
                for c in 0..width {
                    lo[c] = lo[c].min(e[c]);
                    hi[c] = hi[c].max(e[c]);
                }
            }
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessors.push(a);
        self.accessor_base + self.accessors.len() - 1
    }

    fn integers(&mut self, bytes: &[u8], component: u32, count: usize, kind: &str, target: u32) -> usize {
        let view = self.view(bytes, Some(target));
        self.accessors.push(json!({"bufferView": view, "componentType": component, "count": count, "type": kind}));
        self.accessor_base + self.accessors.len() - 1
    }
}

/// Per joint and frame, the joint's translation and rotation in its parent node's space, as
/// the target document's nodes expect them.
struct NodeMotion {
    translations: Vec<Vec<Vec3>>,
    rotations: Vec<Vec<Quat>>,
}

/// The animation of `clip` as glTF JSON, its data appended to `bin`: a rotation channel for
/// every joint, a translation channel for each joint whose translation leaves `rest_t` (more
/// than 1e-6 of the skeleton's size).
fn animation_json(
    clip: &Clip,
    motion: &NodeMotion,
    nodes: &[usize],
    rest_t: &[Vec3],
    name: &str,
    bin: &mut Bin,
) -> Value {
    let times: Vec<f32> = (0..clip.frame_count()).map(|k| (k as f64 * clip.frame_time_secs()) as f32).collect();
    let input = bin.floats(&times, 1, "SCALAR", None, true);
    let size = rest_t.iter().map(|t| t.length()).fold(0.0, f32::max).max(1e-9);
    let mut channels = Vec::new();
    let mut samplers = Vec::new();
    for (j, &node) in nodes.iter().enumerate() {
        let moves = motion.translations[j].iter().any(|t| t.distance(rest_t[j]) > 1e-6 * size);
        if moves || j == 0 {
            let values: Vec<f32> = motion.translations[j].iter().flat_map(|t| t.to_array()).collect();
            let output = bin.floats(&values, 3, "VEC3", None, false);
            channels.push(json!({"sampler": samplers.len(), "target": {"node": node, "path": "translation"}}));
            samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
        }
        // Sign-continuous, so that LINEAR slerp between keys takes the short way.
        let mut previous = Quat::IDENTITY;
        let values: Vec<f32> = motion.rotations[j]
            .iter()
            .flat_map(|q| {
                let q = if q.dot(previous) < 0.0 { -*q } else { *q };
                previous = q;
                q.normalize().to_array()
            })
            .collect();
        let output = bin.floats(&values, 4, "VEC4", None, false);
        channels.push(json!({"sampler": samplers.len(), "target": {"node": node, "path": "rotation"}}));
        samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
    }
    json!({"name": name, "channels": channels, "samplers": samplers})
}

/// An inverse bind matrix as glTF stores it: column-major, its last row exactly (0, 0, 0, 1).
fn ibm_values(m: &Mat4) -> [f32; 16] {
    let mut a = m.to_cols_array();
    a[3] = 0.0;
    a[7] = 0.0;
    a[11] = 0.0;
    a[15] = 1.0;
    a
}

/// The mesh as a glTF mesh with one primitive, scaled by `scale`.
fn mesh_json(mesh: &SkinnedMesh, scale: f32, bin: &mut Bin) -> Value {
    let positions: Vec<f32> = mesh.positions().iter().flat_map(|p| (*p * scale).to_array()).collect();
    let normals: Vec<f32> =
        mesh.normals().iter().flat_map(|n| n.try_normalize().unwrap_or(Vec3::Y).to_array()).collect();
    let joints: Vec<u8> = mesh.joints().iter().flatten().flat_map(|j| j.to_le_bytes()).collect();
    // Weights as written sum to 1 in 32-bit floats (the last non-zero one takes the rest).
    let weights: Vec<f32> = mesh
        .weights()
        .iter()
        .flat_map(|w| {
            let mut w = *w;
            let sum: f32 = w.iter().sum();
            w = w.map(|x| x / sum);
            if let Some(last) = (0..4).rev().find(|&k| w[k] > 0.0) {
                w[last] = 1.0 - w.iter().enumerate().filter(|(k, _)| *k != last).map(|(_, x)| x).sum::<f32>();
            }
            w
        })
        .collect();
    let indices: Vec<u8> = mesh.indices().iter().flat_map(|i| i.to_le_bytes()).collect();
    let n = mesh.positions().len();
    let position = bin.floats(&positions, 3, "VEC3", Some(ARRAY_BUFFER), true);
    let normal = bin.floats(&normals, 3, "VEC3", Some(ARRAY_BUFFER), false);
    let joint = bin.integers(&joints, UNSIGNED_SHORT, n, "VEC4", ARRAY_BUFFER);
    let weight = bin.floats(&weights, 4, "VEC4", Some(ARRAY_BUFFER), false);
    let index = bin.integers(&indices, UNSIGNED_INT, mesh.indices().len(), "SCALAR", ELEMENT_ARRAY_BUFFER);
    json!({
        "name": mesh.name,
        "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "JOINTS_0": joint, "WEIGHTS_0": weight},
            "indices": index,
            "mode": 4
        }]
    })
}

/// A document of its own for `clip`: one node per joint (named as the joint, its rest offset
/// as translation, no rest rotation), `meshes` skinned to them (one skin each), and the clip as
/// the animation `animation_name`. Lengths are multiplied by `meters_per_unit`.
pub fn write_gltf_new(
    clip: &Clip,
    meshes: &[SkinnedMesh],
    meters_per_unit: f32,
    animation_name: &str,
    layout: &GltfLayout,
) -> GltfBytes {
    let sk = clip.skeleton();
    let s = meters_per_unit;
    let mut bin = Bin::new(Vec::new(), 0, 0);
    let mut nodes: Vec<Value> = sk
        .joints()
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let mut node = json!({"name": joint.name});
            if joint.offset != Vec3::ZERO {
                node["translation"] = json!((joint.offset * s).to_array());
            }
            let children: Vec<usize> = sk.children(JointId(j)).iter().map(|c| c.0).collect();
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            node
        })
        .collect();
    let mut scene_nodes = vec![0usize];
    let mut mesh_json_list = Vec::new();
    let mut skins = Vec::new();
    let scale_m = Mat4::from_scale(Vec3::splat(s));
    let unscale_m = Mat4::from_scale(Vec3::splat(1.0 / s));
    for mesh in meshes {
        let ibm: Vec<f32> = mesh.inverse_bind().iter().flat_map(|m| ibm_values(&(scale_m * *m * unscale_m))).collect();
        let ibm_accessor = bin.floats(&ibm, 16, "MAT4", None, false);
        skins.push(json!({
            "name": format!("{}_skin", mesh.name),
            "joints": (0..sk.len()).collect::<Vec<_>>(),
            "inverseBindMatrices": ibm_accessor,
            "skeleton": 0
        }));
        mesh_json_list.push(mesh_json(mesh, s, &mut bin));
        scene_nodes.push(nodes.len());
        nodes.push(json!({"name": mesh.name, "mesh": mesh_json_list.len() - 1, "skin": skins.len() - 1}));
    }
    let n = sk.len();
    let mut motion = NodeMotion { translations: vec![Vec::new(); n], rotations: vec![Vec::new(); n] };
    for f in 0..clip.frame_count() {
        for j in 0..n {
            motion.translations[j].push(clip.translation(f, JointId(j)) * s);
            motion.rotations[j].push(clip.rotation(f, JointId(j)));
        }
    }
    let rest_t: Vec<Vec3> = sk.joints().iter().map(|j| j.offset * s).collect();
    let joint_nodes: Vec<usize> = (0..n).collect();
    let animation = animation_json(clip, &motion, &joint_nodes, &rest_t, animation_name, &mut bin);
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": concat!("cyclify ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": animation_name, "nodes": scene_nodes}],
        "nodes": nodes,
        "animations": [animation],
    });
    if !meshes.is_empty() {
        doc["meshes"] = json!(mesh_json_list);
        doc["skins"] = json!(skins);
    }
    finish(doc, bin, layout)
}

/// `source`'s document with `clip` (read from it, or made from a clip read from it) as a new
/// animation `animation_name`, or in place of the animation the clip was read from when
/// `replace` is set; everything else is kept.
pub fn write_gltf_into(
    source: &GltfSource,
    clip: &Clip,
    animation_name: &str,
    replace: bool,
    layout: &GltfLayout,
) -> Result<GltfBytes, GltfError> {
    if clip.skeleton().len() != source.joint_nodes.len() {
        return Err(GltfError::Skeleton(format!(
            "the clip has {} joints but the document's skeleton {}",
            clip.skeleton().len(),
            source.joint_nodes.len()
        )));
    }
    let mut doc = source.json.clone();
    // One buffer: the file's buffers one after another, then the new data.
    let mut data = Vec::new();
    let mut base = Vec::new();
    let declared: Vec<usize> = doc
        .get("buffers")
        .and_then(Value::as_array)
        .map(|b| b.iter().map(|x| x.get("byteLength").and_then(Value::as_u64).unwrap_or(0) as usize).collect())
        .unwrap_or_default();
    for (i, buffer) in source.buffers.iter().enumerate() {
        while !data.len().is_multiple_of(8) {
            data.push(0);
        }
        base.push(data.len());
        let len = declared.get(i).copied().unwrap_or(buffer.len()).min(buffer.len());
        data.extend_from_slice(&buffer[..len]);
    }
    if let Some(views) = doc.get_mut("bufferViews").and_then(Value::as_array_mut) {
        for v in views {
            let b = v.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
            let offset = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
            v["buffer"] = json!(0);
            v["byteOffset"] = json!(offset + base.get(b).copied().unwrap_or(0));
        }
    }
    let view_count = doc.get("bufferViews").and_then(Value::as_array).map_or(0, Vec::len);
    let accessor_count = doc.get("accessors").and_then(Value::as_array).map_or(0, Vec::len);
    let mut bin = Bin::new(data, view_count, accessor_count);
    if let Some(images) = doc.get_mut("images").and_then(Value::as_array_mut) {
        for (i, image) in images.iter_mut().enumerate() {
            if let Some(Some((bytes, mime))) = source.images.get(i) {
                let view = bin.view(bytes, None);
                if let Some(obj) = image.as_object_mut() {
                    obj.remove("uri");
                    obj.insert("bufferView".into(), json!(view));
                    obj.insert("mimeType".into(), json!(mime));
                }
            }
        }
    }

    lift_skinned_meshes(&mut doc);

    // The clip in the document's node conventions.
    let poses = forward_kinematics(clip);
    let n = clip.skeleton().len();
    let parents: Vec<Option<usize>> = clip.skeleton().joints().iter().map(|j| j.parent.map(|p| p.0)).collect();
    let bind: Vec<DQuat> = source.rebase.bind_rotation.iter().map(|q| q.as_dquat()).collect();
    let above_inv = source.above_root.inverse();
    let mut motion = NodeMotion { translations: vec![Vec::new(); n], rotations: vec![Vec::new(); n] };
    for f in 0..clip.frame_count() {
        let world_r: Vec<DQuat> = (0..n).map(|j| poses.rotation(f, JointId(j)).as_dquat() * bind[j]).collect();
        for j in 0..n {
            let p = poses.position(f, JointId(j)).as_dvec3();
            let (t, r) = match parents[j] {
                Some(pa) => {
                    let inv = world_r[pa].inverse();
                    let s = f64::from(source.rebase.rest_scale[pa]).max(1e-12);
                    (inv * (p - poses.position(f, JointId(pa)).as_dvec3()) / s, inv * world_r[j])
                }
                None => {
                    let scale = DVec3::splat(f64::from(source.rebase.rest_scale[j]));
                    let local = above_inv * DMat4::from_scale_rotation_translation(scale, world_r[j], p);
                    let (_, r, t) = local.to_scale_rotation_translation();
                    (t, r)
                }
            };
            motion.translations[j].push(t.as_vec3());
            motion.rotations[j].push(r.normalize().as_quat());
        }
    }
    let rest_t: Vec<Vec3> = source.rest.iter().map(|(t, _, _)| t.as_vec3()).collect();
    let animation = animation_json(clip, &motion, &source.joint_nodes, &rest_t, animation_name, &mut bin);
    let animations = doc.as_object_mut().map(|o| o.entry("animations").or_insert_with(|| json!([])));
    match animations.and_then(Value::as_array_mut) {
        Some(list) if replace && source.animation < list.len() => list[source.animation] = animation,
        Some(list) => list.push(animation),
        None => doc["animations"] = json!([animation]),
    }
    Ok(finish(doc, bin, layout))
}

/// A node's local transform from its JSON (matrix, or translation, rotation and scale).
fn node_local(node: &Value) -> DMat4 {
    let numbers = |key: &str| -> Option<Vec<f64>> {
        node.get(key).and_then(Value::as_array).map(|a| a.iter().map(|v| v.as_f64().unwrap_or(0.0)).collect())
    };
    if let Some(m) = numbers("matrix").filter(|m| m.len() == 16) {
        return DMat4::from_cols_slice(&m);
    }
    let t = numbers("translation").filter(|v| v.len() == 3).map_or(DVec3::ZERO, |v| DVec3::from_slice(&v));
    let r = numbers("rotation").filter(|v| v.len() == 4).map_or(DQuat::IDENTITY, |v| DQuat::from_slice(&v).normalize());
    let s = numbers("scale").filter(|v| v.len() == 3).map_or(DVec3::ONE, |v| DVec3::from_slice(&v));
    DMat4::from_scale_rotation_translation(s, r, t)
}

/// Moves each skinned mesh node whose parents have no effect on it (their transforms compose to
/// identity) to the scene root, where the glTF specification says a skinned mesh acts anyway
/// (Blender puts it under the armature, which the validator warns about). Nothing drawn
/// changes.
fn lift_skinned_meshes(doc: &mut Value) {
    let Some(nodes) = doc.get("nodes").and_then(Value::as_array).cloned() else { return };
    let mut parent = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n.get("children").and_then(Value::as_array).map(Vec::as_slice).unwrap_or(&[]) {
            if let Some(c) = c.as_u64().map(|c| c as usize).filter(|c| *c < nodes.len()) {
                parent[c] = Some(i);
            }
        }
    }
    for (i, n) in nodes.iter().enumerate() {
        let (Some(p), true) = (parent[i], n.get("skin").is_some() && n.get("mesh").is_some()) else { continue };
        let mut world = DMat4::IDENTITY;
        let mut top = p;
        let mut at = Some(p);
        let mut steps = 0;
        while let Some(a) = at {
            world = node_local(&nodes[a]) * world;
            top = a;
            at = parent[a];
            steps += 1;
            if steps > nodes.len() {
                return;
            }
        }
        if !world.abs_diff_eq(DMat4::IDENTITY, 1e-6) {
            continue;
        }
        if let Some(children) = doc["nodes"][p].get_mut("children").and_then(Value::as_array_mut) {
            children.retain(|c| c.as_u64() != Some(i as u64));
            if children.is_empty()
                && let Some(o) = doc["nodes"][p].as_object_mut()
            {
                o.remove("children");
            }
        }
        if let Some(scenes) = doc.get_mut("scenes").and_then(Value::as_array_mut) {
            for scene in scenes {
                if let Some(list) = scene.get_mut("nodes").and_then(Value::as_array_mut)
                    && list.iter().any(|x| x.as_u64() == Some(top as u64))
                {
                    list.push(json!(i));
                }
            }
        }
    }
}

/// Sets the one buffer and lays the document out as GLB or JSON plus `.bin`.
fn finish(mut doc: Value, mut bin: Bin, layout: &GltfLayout) -> GltfBytes {
    for (key, new) in [("bufferViews", &mut bin.views), ("accessors", &mut bin.accessors)] {
        match doc.get_mut(key).and_then(Value::as_array_mut) {
            Some(list) => list.append(new),
            None => doc[key] = json!(std::mem::take(new)),
        }
    }
    let mut buffer = json!({"byteLength": bin.data.len()});
    match layout {
        GltfLayout::Glb => {
            doc["buffers"] = json!([buffer]);
            let mut json_bytes = serde_json::to_vec(&doc).unwrap_or_default();
            while !json_bytes.len().is_multiple_of(4) {
                json_bytes.push(b' ');
            }
            let mut data = bin.data;
            while !data.len().is_multiple_of(4) {
                data.push(0);
            }
            let total = 12 + 8 + json_bytes.len() + 8 + data.len();
            let mut out = Vec::with_capacity(total);
            out.extend_from_slice(b"glTF");
            out.extend_from_slice(&2u32.to_le_bytes());
            out.extend_from_slice(&(total as u32).to_le_bytes());
            out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
            out.extend_from_slice(b"JSON");
            out.extend_from_slice(&json_bytes);
            out.extend_from_slice(&(data.len() as u32).to_le_bytes());
            out.extend_from_slice(b"BIN\0");
            out.extend_from_slice(&data);
            GltfBytes { main: out, bin: None }
        }
        GltfLayout::Separate { bin_uri } => {
            buffer["uri"] = json!(bin_uri);
            doc["buffers"] = json!([buffer]);
            let main = serde_json::to_vec_pretty(&doc).unwrap_or_default();
            GltfBytes { main, bin: Some(bin.data) }
        }
    }
}

/// A file name as a relative URI (reserved characters percent-encoded).
pub fn uri_of_file_name(name: &str) -> String {
    let mut out = String::new();
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Decodes percent-encoding in a relative URI (the file name it stands for).
pub fn file_name_of_uri(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let Ok(v) = u8::from_str_radix(std::str::from_utf8(&bytes[i + 1..i + 3]).unwrap_or("zz"), 16)
        {
            out.push(v);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_round_trip() {
        for name in ["walk loop.bin", "a%b.bin", "plain.bin", "ünï.bin"] {
            assert_eq!(file_name_of_uri(&uri_of_file_name(name)), name);
        }
    }
}
