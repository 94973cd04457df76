//! glTF 2.0 writing, as `.glb` or `.gltf` with a `.bin`.
//!
//! Two ways: a clip read from a glTF file goes back into that file's document
//! ([`GltfOutput::into_source`]): nodes, meshes, skins, materials, textures, every other
//! animation and every accessor's data stay as they were (buffers are merged into one and
//! external images embedded, byte for byte), and the clip is added as a new animation in the
//! file's own node conventions (or replaces the one it was read from). Any other clip gets a
//! document of its own ([`GltfOutput::new_document`]): one node per joint with its rest
//! offset, a skin, and the given meshes (for BVH, a box around every bone), in metres.
//!
//! Every frame becomes a key of the animation at `frame * frame_time` (LINEAR), so a loop
//! written with its closing frame ends on a key at `L / fps` and players that wrap by time
//! interpolate across the seam. The keys are made as they are written, from any
//! [`Frames`] (a stream of many loops included): a document's size never has to be held
//! twice, and a stream's frames never at all.

use super::gltf::{GltfError, GltfSource};
use crate::model::{Frames, JointId, SkinnedMesh};
use glam::{DMat4, DQuat, DVec3, Mat4, Quat, Vec3};
use serde_json::{Value, json};
use std::io::Write;
use std::sync::Arc;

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

/// A stretch of the one buffer, written in order.
enum Part<'a> {
    Owned(Vec<u8>),
    Borrowed(&'a [u8]),
    Zeros(usize),
    /// One joint's translations or rotations on every frame, made as they are written.
    Track {
        motion: Arc<NodeMotion<'a>>,
        joint: usize,
        rotation: bool,
    },
}

impl Part<'_> {
    fn write_to(&self, frames: usize, w: &mut dyn Write) -> std::io::Result<()> {
        match self {
            Part::Owned(b) => w.write_all(b),
            Part::Borrowed(b) => w.write_all(b),
            Part::Zeros(n) => w.write_all(&vec![0; *n]),
            Part::Track { motion, joint, rotation } => {
                const CHUNK: usize = 4096;
                let mut buf = Vec::with_capacity(CHUNK * 16);
                // Sign-continuous, so that LINEAR slerp between keys takes the short way.
                let mut previous = Quat::IDENTITY;
                let mut f = 0;
                while f < frames {
                    buf.clear();
                    for f in f..(f + CHUNK).min(frames) {
                        if *rotation {
                            let q = motion.rotation(f, *joint);
                            let q = if q.dot(previous) < 0.0 { -q } else { q };
                            previous = q;
                            for c in q.normalize().to_array() {
                                buf.extend_from_slice(&c.to_le_bytes());
                            }
                        } else {
                            for c in motion.translation(f, *joint).to_array() {
                                buf.extend_from_slice(&c.to_le_bytes());
                            }
                        }
                    }
                    w.write_all(&buf)?;
                    f += CHUNK;
                }
                Ok(())
            }
        }
    }
}

/// The one buffer's contents and the buffer views and accessors that describe them.
struct Bin<'a> {
    parts: Vec<Part<'a>>,
    len: usize,
    views: Vec<Value>,
    accessors: Vec<Value>,
    view_base: usize,
    accessor_base: usize,
}

impl<'a> Bin<'a> {
    fn new(view_base: usize, accessor_base: usize) -> Bin<'a> {
        Bin { parts: Vec::new(), len: 0, views: Vec::new(), accessors: Vec::new(), view_base, accessor_base }
    }

    fn push(&mut self, part: Part<'a>, len: usize) {
        self.parts.push(part);
        self.len += len;
    }

    /// Pads with zeros to a multiple of `n` bytes.
    fn align(&mut self, n: usize) {
        let pad = self.len.next_multiple_of(n) - self.len;
        if pad > 0 {
            self.push(Part::Zeros(pad), pad);
        }
    }

    /// A buffer view over `part` (`len` bytes); its index.
    fn view(&mut self, part: Part<'a>, len: usize, target: Option<u32>) -> usize {
        self.align(4);
        let mut v = json!({"buffer": 0, "byteOffset": self.len, "byteLength": len});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.push(part, len);
        self.views.push(v);
        self.view_base + self.views.len() - 1
    }

    /// An accessor of `width`-component floats in a view of its own; with bounds when asked.
    fn floats(&mut self, values: &[f32], width: usize, kind: &str, target: Option<u32>, bounds: bool) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let len = bytes.len();
        let view = self.view(Part::Owned(bytes), len, target);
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

    fn integers(&mut self, bytes: Vec<u8>, component: u32, count: usize, kind: &str, target: u32) -> usize {
        let len = bytes.len();
        let view = self.view(Part::Owned(bytes), len, Some(target));
        self.accessors.push(json!({"bufferView": view, "componentType": component, "count": count, "type": kind}));
        self.accessor_base + self.accessors.len() - 1
    }

    /// An accessor over one joint's keys on every frame (VEC4 rotations or VEC3
    /// translations), made when the buffer is written.
    fn track(&mut self, motion: &Arc<NodeMotion<'a>>, joint: usize, rotation: bool) -> usize {
        let frames = motion.frames.frame_count();
        let (width, kind) = if rotation { (4, "VEC4") } else { (3, "VEC3") };
        let part = Part::Track { motion: motion.clone(), joint, rotation };
        let view = self.view(part, frames * width * 4, None);
        self.accessors.push(json!({"bufferView": view, "componentType": FLOAT, "count": frames, "type": kind}));
        self.accessor_base + self.accessors.len() - 1
    }
}

/// A joint's motion in the target document's node conventions: its translation and rotation
/// in its parent node's space on each frame.
struct NodeMotion<'a> {
    frames: &'a dyn Frames,
    convention: Convention,
}

enum Convention {
    /// Nodes as the clip's joints, lengths scaled.
    Own { scale: f32 },
    /// A source document's nodes: each joint's rest frame rotated by its bind rotation, scaled
    /// by its rest scale, and the root below the nodes above it.
    Source { bind: Vec<DQuat>, rest_scale: Vec<f64>, parents: Vec<Option<usize>>, above_inv: DMat4 },
}

impl NodeMotion<'_> {
    fn translation(&self, f: usize, j: usize) -> Vec3 {
        let t = self.frames.translation(f, JointId(j));
        match &self.convention {
            Convention::Own { scale } => t * *scale,
            Convention::Source { bind, rest_scale, parents, .. } => match parents[j] {
                // A child's position relative to its parent, in the parent node's frame:
                // (bind_parent^-1 * model_parent^-1) * (model_parent * t) / scale.
                Some(pa) => (bind[pa].inverse() * t.as_dvec3() / rest_scale[pa].max(1e-12)).as_vec3(),
                None => self.root_local(f).0,
            },
        }
    }

    fn rotation(&self, f: usize, j: usize) -> Quat {
        let q = self.frames.rotation(f, JointId(j));
        match &self.convention {
            Convention::Own { .. } => q,
            Convention::Source { bind, parents, .. } => match parents[j] {
                Some(pa) => (bind[pa].inverse() * q.as_dquat() * bind[j]).normalize().as_quat(),
                None => self.root_local(f).1,
            },
        }
    }

    /// The root joint's node transform: its world transform brought below the nodes above it.
    fn root_local(&self, f: usize) -> (Vec3, Quat) {
        let Convention::Source { bind, rest_scale, above_inv, .. } = &self.convention else {
            return (self.frames.translation(f, JointId(0)), self.frames.rotation(f, JointId(0)));
        };
        let world_r = self.frames.rotation(f, JointId(0)).as_dquat() * bind[0];
        let p = self.frames.translation(f, JointId(0)).as_dvec3();
        let local = *above_inv * DMat4::from_scale_rotation_translation(DVec3::splat(rest_scale[0]), world_r, p);
        let (_, r, t) = local.to_scale_rotation_translation();
        (t.as_vec3(), r.normalize().as_quat())
    }
}

/// The animation of `motion` as glTF JSON, its keys laid out in `bin`: a rotation channel for
/// every joint, a translation channel for the root and for each joint whose translation leaves
/// `rest_t` (more than 1e-6 of the skeleton's size).
fn animation_json<'a>(
    motion: &Arc<NodeMotion<'a>>,
    nodes: &[usize],
    rest_t: &[Vec3],
    name: &str,
    bin: &mut Bin<'a>,
) -> Value {
    let frames = motion.frames;
    let times: Vec<f32> = (0..frames.frame_count()).map(|k| (k as f64 * frames.frame_time_secs()) as f32).collect();
    let input = bin.floats(&times, 1, "SCALAR", None, true);
    let size = rest_t.iter().map(|t| t.length()).fold(0.0, f32::max).max(1e-9);
    let mut channels = Vec::new();
    let mut samplers = Vec::new();
    for (j, &node) in nodes.iter().enumerate() {
        let moves = (0..frames.frame_count()).any(|f| motion.translation(f, j).distance(rest_t[j]) > 1e-6 * size);
        if moves || j == 0 {
            let output = bin.track(motion, j, false);
            channels.push(json!({"sampler": samplers.len(), "target": {"node": node, "path": "translation"}}));
            samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
        }
        let output = bin.track(motion, j, true);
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
    let joint = bin.integers(joints, UNSIGNED_SHORT, n, "VEC4", ARRAY_BUFFER);
    let weight = bin.floats(&weights, 4, "VEC4", Some(ARRAY_BUFFER), false);
    let index = bin.integers(indices, UNSIGNED_INT, mesh.indices().len(), "SCALAR", ELEMENT_ARRAY_BUFFER);
    json!({
        "name": mesh.name,
        "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "JOINTS_0": joint, "WEIGHTS_0": weight},
            "indices": index,
            "mode": 4
        }]
    })
}

/// A glTF document ready to be written: its JSON and the parts of its one buffer, which are
/// written in order, the animation's keys made as they go.
pub struct GltfOutput<'a> {
    doc: Value,
    bin: Bin<'a>,
    frames: usize,
}

impl<'a> GltfOutput<'a> {
    /// A document of its own for `frames`: one node per joint (named as the joint, its rest
    /// offset as translation, no rest rotation), `meshes` skinned to them (one skin each), and
    /// the motion as the animation `animation_name`. Lengths are multiplied by
    /// `meters_per_unit`.
    pub fn new_document(
        frames: &'a dyn Frames,
        meshes: &[SkinnedMesh],
        meters_per_unit: f32,
        animation_name: &str,
    ) -> GltfOutput<'a> {
        let sk = frames.skeleton();
        let s = meters_per_unit;
        let mut bin = Bin::new(0, 0);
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
            let ibm: Vec<f32> =
                mesh.inverse_bind().iter().flat_map(|m| ibm_values(&(scale_m * *m * unscale_m))).collect();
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
        let motion = Arc::new(NodeMotion { frames, convention: Convention::Own { scale: s } });
        let rest_t: Vec<Vec3> = sk.joints().iter().map(|j| j.offset * s).collect();
        let joint_nodes: Vec<usize> = (0..sk.len()).collect();
        let animation = animation_json(&motion, &joint_nodes, &rest_t, animation_name, &mut bin);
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
        GltfOutput::finish(doc, bin, frames.frame_count())
    }

    /// `source`'s document with `frames` (read from it, or made from a clip read from it) as a
    /// new animation `animation_name`, or in place of the animation the clip was read from
    /// when `replace` is set; everything else is kept.
    pub fn into_source(
        source: &'a GltfSource,
        frames: &'a dyn Frames,
        animation_name: &str,
        replace: bool,
    ) -> Result<GltfOutput<'a>, GltfError> {
        if frames.skeleton().len() != source.joint_nodes.len() {
            return Err(GltfError::Skeleton(format!(
                "the clip has {} joints but the document's skeleton {}",
                frames.skeleton().len(),
                source.joint_nodes.len()
            )));
        }
        let mut doc: Value =
            serde_json::from_slice(&source.json).map_err(|e| GltfError::Invalid(format!("the document: {e}")))?;
        // One buffer: the file's buffers one after another, then the new data.
        let mut bin = Bin::new(0, 0);
        let mut base = Vec::new();
        let declared: Vec<usize> = doc
            .get("buffers")
            .and_then(Value::as_array)
            .map(|b| b.iter().map(|x| x.get("byteLength").and_then(Value::as_u64).unwrap_or(0) as usize).collect())
            .unwrap_or_default();
        for (i, buffer) in source.buffers.iter().enumerate() {
            bin.align(8);
            base.push(bin.len);
            let len = declared.get(i).copied().unwrap_or(buffer.len()).min(buffer.len());
            bin.push(Part::Borrowed(&buffer[..len]), len);
        }
        if let Some(views) = doc.get_mut("bufferViews").and_then(Value::as_array_mut) {
            for v in views {
                let b = v.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
                let offset = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
                v["buffer"] = json!(0);
                v["byteOffset"] = json!(offset + base.get(b).copied().unwrap_or(0));
            }
        }
        bin.view_base = doc.get("bufferViews").and_then(Value::as_array).map_or(0, Vec::len);
        bin.accessor_base = doc.get("accessors").and_then(Value::as_array).map_or(0, Vec::len);
        if let Some(images) = doc.get_mut("images").and_then(Value::as_array_mut) {
            for (i, image) in images.iter_mut().enumerate() {
                if let Some(Some((bytes, mime))) = source.images.get(i) {
                    let view = bin.view(Part::Borrowed(bytes), bytes.len(), None);
                    if let Some(obj) = image.as_object_mut() {
                        obj.remove("uri");
                        obj.insert("bufferView".into(), json!(view));
                        obj.insert("mimeType".into(), json!(mime));
                    }
                }
            }
        }

        lift_skinned_meshes(&mut doc);

        let parents: Vec<Option<usize>> = frames.skeleton().joints().iter().map(|j| j.parent.map(|p| p.0)).collect();
        let convention = Convention::Source {
            bind: source.rebase.bind_rotation.iter().map(|q| q.as_dquat()).collect(),
            rest_scale: source.rebase.rest_scale.iter().map(|s| f64::from(*s)).collect(),
            parents,
            above_inv: source.above_root.inverse(),
        };
        let motion = Arc::new(NodeMotion { frames, convention });
        let rest_t: Vec<Vec3> = source.rest.iter().map(|(t, _, _)| t.as_vec3()).collect();
        let animation = animation_json(&motion, &source.joint_nodes, &rest_t, animation_name, &mut bin);
        let animations = doc.as_object_mut().map(|o| o.entry("animations").or_insert_with(|| json!([])));
        match animations.and_then(Value::as_array_mut) {
            Some(list) if replace && source.animation < list.len() => list[source.animation] = animation,
            Some(list) => list.push(animation),
            None => doc["animations"] = json!([animation]),
        }
        Ok(GltfOutput::finish(doc, bin, frames.frame_count()))
    }

    fn finish(mut doc: Value, mut bin: Bin<'a>, frames: usize) -> GltfOutput<'a> {
        for (key, new) in [("bufferViews", &mut bin.views), ("accessors", &mut bin.accessors)] {
            match doc.get_mut(key).and_then(Value::as_array_mut) {
                Some(list) => list.append(new),
                None => doc[key] = json!(std::mem::take(new)),
            }
        }
        bin.align(4);
        GltfOutput { doc, bin, frames }
    }

    /// The length of the one buffer, bytes (a multiple of 4).
    pub fn bin_length(&self) -> usize {
        self.bin.len
    }

    /// Writes the one buffer.
    pub fn write_bin(&self, w: &mut dyn Write) -> std::io::Result<()> {
        for part in &self.bin.parts {
            part.write_to(self.frames, w)?;
        }
        Ok(())
    }

    /// The document's JSON, its one buffer named by `bin_uri` (for a `.gltf`) or the GLB's
    /// BIN chunk (`None`).
    pub fn json(&self, bin_uri: Option<&str>) -> Vec<u8> {
        let mut doc = self.doc.clone();
        let mut buffer = json!({"byteLength": self.bin.len});
        match bin_uri {
            Some(uri) => {
                buffer["uri"] = json!(uri);
                doc["buffers"] = json!([buffer]);
                serde_json::to_vec_pretty(&doc).unwrap_or_default()
            }
            None => {
                doc["buffers"] = json!([buffer]);
                serde_json::to_vec(&doc).unwrap_or_default()
            }
        }
    }

    /// The GLB's JSON chunk (padded to 4 bytes) and the file's total size, or why it cannot
    /// be one (a GLB holds less than 4 GiB).
    fn glb_json(&self) -> Result<(Vec<u8>, u32), GltfError> {
        let mut json = self.json(None);
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let total = 12 + 8 + json.len() as u64 + 8 + self.bin.len as u64;
        let total = u32::try_from(total).map_err(|_| {
            GltfError::Glb(format!("the file would be {total} bytes, more than the 4 GiB a GLB can hold; write .gltf"))
        })?;
        Ok((json, total))
    }

    /// Writes the document as one GLB file (refused, before anything is written, when it
    /// would not fit in the 4 GiB a GLB holds).
    pub fn write_glb(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let (json, total) = self.glb_json().map_err(std::io::Error::other)?;
        w.write_all(b"glTF")?;
        w.write_all(&2u32.to_le_bytes())?;
        w.write_all(&total.to_le_bytes())?;
        w.write_all(&(json.len() as u32).to_le_bytes())?;
        w.write_all(b"JSON")?;
        w.write_all(&json)?;
        w.write_all(&(self.bin.len as u32).to_le_bytes())?;
        w.write_all(b"BIN\0")?;
        self.write_bin(w)
    }

    /// The whole document in memory.
    pub fn to_bytes(&self, layout: &GltfLayout) -> GltfBytes {
        match layout {
            GltfLayout::Glb => {
                let mut main = Vec::new();
                let _ = self.write_glb(&mut main);
                GltfBytes { main, bin: None }
            }
            GltfLayout::Separate { bin_uri } => {
                let mut bin = Vec::with_capacity(self.bin.len);
                let _ = self.write_bin(&mut bin);
                GltfBytes { main: self.json(Some(bin_uri)), bin: Some(bin) }
            }
        }
    }
}

/// [`GltfOutput::new_document`] in memory.
pub fn write_gltf_new(
    frames: &dyn Frames,
    meshes: &[SkinnedMesh],
    meters_per_unit: f32,
    animation_name: &str,
    layout: &GltfLayout,
) -> GltfBytes {
    GltfOutput::new_document(frames, meshes, meters_per_unit, animation_name).to_bytes(layout)
}

/// [`GltfOutput::into_source`] in memory.
pub fn write_gltf_into(
    source: &GltfSource,
    frames: &dyn Frames,
    animation_name: &str,
    replace: bool,
    layout: &GltfLayout,
) -> Result<GltfBytes, GltfError> {
    Ok(GltfOutput::into_source(source, frames, animation_name, replace)?.to_bytes(layout))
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
