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
use serde_json::value::RawValue;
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

/// A document's top-level members in their order, each kept as the JSON text it had: a
/// document written back keeps every member it does not change exactly as the source wrote it
/// (its numbers digit for digit, its extensions and extras).
#[derive(Clone, Debug, Default)]
struct Members(Vec<(String, Box<RawValue>)>);

impl<'de> serde::Deserialize<'de> for Members {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Members, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Members;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Members, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, Box<RawValue>>()? {
                    out.push((k, v));
                }
                Ok(Members(out))
            }
        }
        d.deserialize_map(Visit)
    }
}

impl Members {
    fn of_value(doc: &Value) -> Members {
        let Some(map) = doc.as_object() else { return Members::default() };
        Members(map.iter().filter_map(|(k, v)| Some((k.clone(), serde_json::value::to_raw_value(v).ok()?))).collect())
    }

    /// A member parsed as `T` (`None` when absent or not a `T`).
    fn get<T: serde::de::DeserializeOwned>(&self, key: &str) -> Option<T> {
        self.0.iter().find(|(k, _)| k == key).and_then(|(_, v)| serde_json::from_str(v.get()).ok())
    }

    /// Sets a member (in its place, or at the end when new).
    fn set(&mut self, key: &str, value: &impl serde::Serialize) {
        let Ok(raw) = serde_json::value::to_raw_value(value) else { return };
        match self.0.iter_mut().find(|(k, _)| k == key) {
            Some(entry) => entry.1 = raw,
            None => self.0.push((key.to_string(), raw)),
        }
    }

    /// The document's text: `{"key": value, ...}`, one member a line when `pretty`.
    fn to_json(&self, pretty: bool) -> Vec<u8> {
        let mut out = b"{".to_vec();
        for (i, (k, v)) in self.0.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            if pretty {
                out.extend_from_slice(b"\n  ");
            }
            out.extend_from_slice(serde_json::to_string(k).unwrap_or_default().as_bytes());
            out.extend_from_slice(if pretty { b": " } else { b":" });
            out.extend_from_slice(v.get().as_bytes());
        }
        if pretty {
            out.push(b'\n');
        }
        out.push(b'}');
        out
    }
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
    fn write_to(&self, w: &mut dyn Write) -> std::io::Result<()> {
        match self {
            Part::Owned(b) => w.write_all(b),
            Part::Borrowed(b) => w.write_all(b),
            Part::Zeros(n) => w.write_all(&vec![0; *n]),
            Part::Track { motion, joint, rotation } => {
                const CHUNK: usize = 4096;
                let frames = motion.frames.frame_count();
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

#[allow(clippy::large_enum_variant)]
enum Convention {
    /// Nodes as the clip's joints, lengths scaled.
    Own { scale: f32 },
    /// A source document's nodes: each joint's rest frame rotated by its bind rotation, scaled
    /// by its rest scale, and the root below the nodes above it. With `added_root`, joint 0 is
    /// a root joint added above the document's skeleton (root motion), a node of its own
    /// between the skeleton's top node and the nodes above it (`above`), the identity at rest.
    Source {
        bind: Vec<DQuat>,
        rest_scale: Vec<f64>,
        parents: Vec<Option<usize>>,
        above: DMat4,
        above_inv: DMat4,
        added_root: bool,
    },
}

impl NodeMotion<'_> {
    fn translation(&self, f: usize, j: usize) -> Vec3 {
        let t = self.frames.translation(f, JointId(j));
        match &self.convention {
            Convention::Own { scale } => t * *scale,
            Convention::Source { bind, rest_scale, parents, added_root, .. } => match parents[j] {
                None if *added_root => self.added_root_local(f).0,
                // The skeleton's top node below the added root: as the root of the skeleton,
                // relative to the added node (the added node's motion cancels).
                Some(0) if *added_root => self.root_local(f, j).0,
                // A child's position relative to its parent, in the parent node's frame:
                // (bind_parent^-1 * model_parent^-1) * (model_parent * t) / scale.
                Some(pa) => (bind[pa].inverse() * t.as_dvec3() / rest_scale[pa].max(1e-12)).as_vec3(),
                None => self.root_local(f, j).0,
            },
        }
    }

    fn rotation(&self, f: usize, j: usize) -> Quat {
        let q = self.frames.rotation(f, JointId(j));
        match &self.convention {
            Convention::Own { .. } => q,
            Convention::Source { bind, parents, added_root, .. } => match parents[j] {
                None if *added_root => self.added_root_local(f).1,
                Some(0) if *added_root => self.root_local(f, j).1,
                Some(pa) => (bind[pa].inverse() * q.as_dquat() * bind[j]).normalize().as_quat(),
                None => self.root_local(f, j).1,
            },
        }
    }

    /// The node transform of the skeleton's top joint `j`: its transform (world, or relative
    /// to an added root joint) brought below the nodes above it.
    fn root_local(&self, f: usize, j: usize) -> (Vec3, Quat) {
        let Convention::Source { bind, rest_scale, above_inv, .. } = &self.convention else {
            return (self.frames.translation(f, JointId(j)), self.frames.rotation(f, JointId(j)));
        };
        let world_r = self.frames.rotation(f, JointId(j)).as_dquat() * bind[j];
        let p = self.frames.translation(f, JointId(j)).as_dvec3();
        let local = *above_inv * DMat4::from_scale_rotation_translation(DVec3::splat(rest_scale[j]), world_r, p);
        let (_, r, t) = local.to_scale_rotation_translation();
        (t.as_vec3(), r.normalize().as_quat())
    }

    /// The added root joint's node transform: its (rigid) world motion `M` seen from below the
    /// nodes above it, `above^-1 M above`.
    fn added_root_local(&self, f: usize) -> (Vec3, Quat) {
        let Convention::Source { above, above_inv, .. } = &self.convention else {
            return (self.frames.translation(f, JointId(0)), self.frames.rotation(f, JointId(0)));
        };
        let m = DMat4::from_rotation_translation(
            self.frames.rotation(f, JointId(0)).as_dquat(),
            self.frames.translation(f, JointId(0)).as_dvec3(),
        );
        let (_, r, t) = (*above_inv * m * *above).to_scale_rotation_translation();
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
    doc: Members,
    bin: Bin<'a>,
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
        GltfOutput::new_document_all(&[(frames, animation_name.to_string())], meshes, meters_per_unit)
    }

    /// [`GltfOutput::new_document`] with several animations of one skeleton (the first's
    /// nodes; each animation on the same joints), named as given.
    pub fn new_document_all(
        loops: &[(&'a dyn Frames, String)],
        meshes: &[SkinnedMesh],
        meters_per_unit: f32,
    ) -> GltfOutput<'a> {
        let Some((frames, animation_name)) = loops.first() else {
            return GltfOutput { doc: Members::default(), bin: Bin::new(0, 0) };
        };
        let (frames, animation_name) = (*frames, animation_name.as_str());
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
        let rest_t: Vec<Vec3> = sk.joints().iter().map(|j| j.offset * s).collect();
        let joint_nodes: Vec<usize> = (0..sk.len()).collect();
        let animations: Vec<Value> = loops
            .iter()
            .map(|(frames, name)| {
                let motion = Arc::new(NodeMotion { frames: *frames, convention: Convention::Own { scale: s } });
                animation_json(&motion, &joint_nodes, &rest_t, name, &mut bin)
            })
            .collect();
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": concat!("cyclify ", env!("CARGO_PKG_VERSION"))},
            "scene": 0,
            "scenes": [{"name": animation_name, "nodes": scene_nodes}],
            "nodes": nodes,
            "animations": animations,
        });
        if !meshes.is_empty() {
            doc["meshes"] = json!(mesh_json_list);
            doc["skins"] = json!(skins);
        }
        GltfOutput::finish(Members::of_value(&doc), bin)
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
        GltfOutput::into_source_all(&[(source, frames, animation_name.to_string())], replace)
    }

    /// [`GltfOutput::into_source`] with several loops of one document, each made from a clip
    /// read from it (`source` says which animation and which nodes), added under its name or,
    /// with `replace`, each in the place of the animation its clip was read from.
    pub fn into_source_all(
        loops: &[(&'a GltfSource, &'a dyn Frames, String)],
        replace: bool,
    ) -> Result<GltfOutput<'a>, GltfError> {
        let Some(&(source, _, _)) = loops.first() else {
            return Err(GltfError::Skeleton("nothing to write".into()));
        };
        // A clip with one joint more than the document's skeleton has a root joint added above
        // it (root motion): every loop of one document has, or none.
        let added_root = loops.iter().any(|(s, frames, _)| frames.skeleton().len() == s.joint_nodes.len() + 1);
        for (s, frames, _) in loops {
            if frames.skeleton().len() != s.joint_nodes.len() + added_root as usize {
                return Err(GltfError::Skeleton(format!(
                    "the clip has {} joints but the document's skeleton {}{}",
                    frames.skeleton().len(),
                    s.joint_nodes.len(),
                    if added_root { " (and a root joint added above it)" } else { "" }
                )));
            }
        }
        let mut doc: Members =
            serde_json::from_slice(&source.json).map_err(|e| GltfError::Invalid(format!("the document: {e}")))?;
        let root_node = match loops.first().filter(|_| added_root) {
            Some(&(source, frames, _)) => {
                Some(add_root_node(&mut doc, source, &frames.skeleton().joint(JointId(0)).name)?)
            }
            None => None,
        };
        // One buffer: the file's buffers one after another, then the new data.
        let mut bin = Bin::new(0, 0);
        let mut base = Vec::new();
        let declared: Vec<usize> = doc
            .get::<Vec<Value>>("buffers")
            .map(|b| b.iter().map(|x| x.get("byteLength").and_then(Value::as_u64).unwrap_or(0) as usize).collect())
            .unwrap_or_default();
        for (i, buffer) in source.buffers.iter().enumerate() {
            bin.align(8);
            base.push(bin.len);
            let len = declared.get(i).copied().unwrap_or(buffer.len()).min(buffer.len());
            bin.push(Part::Borrowed(&buffer[..len]), len);
        }
        // Every buffer view kept, in its place, pointing into the one buffer.
        let mut views: Vec<Value> = doc.get("bufferViews").unwrap_or_default();
        for v in &mut views {
            let b = v.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
            let offset = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
            v["buffer"] = json!(0);
            v["byteOffset"] = json!(offset + base.get(b).copied().unwrap_or(0));
        }
        let accessors: Vec<Box<RawValue>> = doc.get("accessors").unwrap_or_default();
        bin.view_base = views.len();
        bin.accessor_base = accessors.len();
        if let Some(plan) = &root_node {
            // The skins that hold the skeleton hold its added root too, with an inverse bind
            // matrix of its own (the inverse of its rest transform, the nodes' above it).
            let mut skins: Vec<Box<RawValue>> = doc.get("skins").unwrap_or_default();
            for (i, matrices) in &plan.skins {
                let Some(raw) = skins.get_mut(*i) else { continue };
                let mut skin: Members =
                    serde_json::from_str(raw.get()).map_err(|e| GltfError::Invalid(format!("skin {i}: {e}")))?;
                let mut joints: Vec<usize> = skin.get("joints").unwrap_or_default();
                joints.push(plan.node);
                skin.set("joints", &joints);
                if let Some(m) = matrices {
                    let accessor = bin.floats(m, 16, "MAT4", None, false);
                    skin.set("inverseBindMatrices", &accessor);
                }
                if skin.get::<usize>("skeleton") == Some(plan.old_top) {
                    skin.set("skeleton", &plan.node);
                }
                *raw = RawValue::from_string(String::from_utf8_lossy(&skin.to_json(false)).into_owned())
                    .map_err(|e| GltfError::Invalid(format!("skin {i}: {e}")))?;
            }
            if !plan.skins.is_empty() {
                doc.set("skins", &skins);
            }
        }
        // Images beside the file are embedded, byte for byte.
        let mut images: Option<Vec<Value>> = doc.get("images");
        for (i, image) in images.iter_mut().flatten().enumerate() {
            if let Some(Some((bytes, mime))) = source.images.get(i) {
                let view = bin.view(Part::Borrowed(bytes), bytes.len(), None);
                if let Some(obj) = image.as_object_mut() {
                    obj.remove("uri");
                    obj.insert("bufferView".into(), json!(view));
                    obj.insert("mimeType".into(), json!(mime));
                }
            }
        }
        if let Some(images) = &images {
            doc.set("images", images);
        }

        let mut animations: Vec<Box<RawValue>> = doc.get("animations").unwrap_or_default();
        for &(source, frames, ref animation_name) in loops {
            let parents: Vec<Option<usize>> =
                frames.skeleton().joints().iter().map(|j| j.parent.map(|p| p.0)).collect();
            // With an added root, its entries come first (unused: it has conventions of its own).
            let first = root_node.as_ref().map(|_| (DQuat::IDENTITY, 1.0, Vec3::ZERO));
            let convention = Convention::Source {
                bind: first
                    .map(|f| f.0)
                    .into_iter()
                    .chain(source.rebase.bind_rotation.iter().map(|q| q.as_dquat()))
                    .collect(),
                rest_scale: first
                    .map(|f| f.1)
                    .into_iter()
                    .chain(source.rebase.rest_scale.iter().map(|s| f64::from(*s)))
                    .collect(),
                parents,
                above: source.above_root,
                above_inv: source.above_root.inverse(),
                added_root: root_node.is_some(),
            };
            let motion = Arc::new(NodeMotion { frames, convention });
            let rest_t: Vec<Vec3> =
                first.map(|f| f.2).into_iter().chain(source.rest.iter().map(|(t, _, _)| t.as_vec3())).collect();
            let nodes: Vec<usize> =
                root_node.as_ref().map(|p| p.node).into_iter().chain(source.joint_nodes.iter().copied()).collect();
            let mut animation = animation_json(&motion, &nodes, &rest_t, animation_name, &mut bin);
            match animations.get_mut(source.animation).filter(|_| replace) {
                Some(old) => {
                    // In its place, named as it was (or not, if it was not), with what else it said
                    // of itself.
                    let old_value: Value = serde_json::from_str(old.get()).unwrap_or(Value::Null);
                    for key in ["name", "extras", "extensions"] {
                        match (old_value.get(key), animation.as_object_mut()) {
                            (Some(v), Some(a)) => _ = a.insert(key.into(), v.clone()),
                            (None, Some(a)) => _ = a.remove(key),
                            _ => {}
                        }
                    }
                    if let Ok(raw) = serde_json::value::to_raw_value(&animation) {
                        *old = raw;
                    }
                }
                None => animations.extend(serde_json::value::to_raw_value(&animation).ok()),
            }
        }
        doc.set("animations", &animations);
        views.append(&mut bin.views);
        doc.set("bufferViews", &views);
        let mut accessors = accessors;
        accessors.extend(bin.accessors.drain(..).filter_map(|a| serde_json::value::to_raw_value(&a).ok()));
        doc.set("accessors", &accessors);
        bin.align(4);
        Ok(GltfOutput { doc, bin })
    }

    fn finish(mut doc: Members, mut bin: Bin<'a>) -> GltfOutput<'a> {
        for (key, new) in [("bufferViews", &mut bin.views), ("accessors", &mut bin.accessors)] {
            let mut list: Vec<Value> = doc.get(key).unwrap_or_default();
            list.append(new);
            doc.set(key, &list);
        }
        bin.align(4);
        GltfOutput { doc, bin }
    }

    /// The length of the one buffer, bytes (a multiple of 4).
    pub fn bin_length(&self) -> usize {
        self.bin.len
    }

    /// Writes the one buffer.
    pub fn write_bin(&self, w: &mut dyn Write) -> std::io::Result<()> {
        for part in &self.bin.parts {
            part.write_to(w)?;
        }
        Ok(())
    }

    /// The document's JSON, its one buffer named by `bin_uri` (for a `.gltf`) or the GLB's
    /// BIN chunk (`None`).
    pub fn json(&self, bin_uri: Option<&str>) -> Vec<u8> {
        let mut doc = self.doc.clone();
        let mut buffer = json!({"byteLength": self.bin.len});
        if let Some(uri) = bin_uri {
            buffer["uri"] = json!(uri);
        }
        doc.set("buffers", &json!([buffer]));
        doc.to_json(bin_uri.is_some())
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

/// A root node added to a document (root motion): its index, the skeleton's top node it is
/// the parent of, and for each skin that holds the skeleton its inverse bind matrices with the
/// new node's appended (`None` for a skin without them, all identities).
struct RootNode {
    node: usize,
    old_top: usize,
    skins: Vec<(usize, Option<Vec<f32>>)>,
}

/// Adds a node named `name` (made unique among the document's) as the parent of `source`'s
/// skeleton top node, in that node's place (its parent's children, or the scenes' roots), the
/// identity at rest; every other node stays as written. Reads the inverse bind matrices of the
/// skins that hold the skeleton, to which the caller adds the node.
fn add_root_node(doc: &mut Members, source: &GltfSource, name: &str) -> Result<RootNode, GltfError> {
    let old_top = source.joint_nodes[0];
    let mut nodes: Vec<Box<RawValue>> = doc.get("nodes").unwrap_or_default();
    let node = nodes.len();
    let parse = |what: String, raw: &RawValue| -> Result<Members, GltfError> {
        serde_json::from_str(raw.get()).map_err(|e| GltfError::Invalid(format!("{what}: {e}")))
    };
    let raw_of = |what: String, m: &Members| -> Result<Box<RawValue>, GltfError> {
        RawValue::from_string(String::from_utf8_lossy(&m.to_json(false)).into_owned())
            .map_err(|e| GltfError::Invalid(format!("{what}: {e}")))
    };
    let mut names = std::collections::HashSet::new();
    let mut parent = None;
    for (i, raw) in nodes.iter().enumerate() {
        let n = parse(format!("node {i}"), raw)?;
        if let Some(s) = n.get::<String>("name") {
            names.insert(s);
        }
        if n.get::<Vec<usize>>("children").is_some_and(|c| c.contains(&old_top)) {
            parent = Some(i);
        }
    }
    let mut unique = name.to_string();
    let mut k = 2;
    while names.contains(&unique) {
        unique = format!("{name}{k}");
        k += 1;
    }
    let swap =
        |list: Vec<usize>| -> Vec<usize> { list.into_iter().map(|c| if c == old_top { node } else { c }).collect() };
    match parent {
        Some(p) => {
            let mut m = parse(format!("node {p}"), &nodes[p])?;
            let children = swap(m.get("children").unwrap_or_default());
            m.set("children", &children);
            nodes[p] = raw_of(format!("node {p}"), &m)?;
        }
        None => {
            let mut scenes: Vec<Box<RawValue>> = doc.get("scenes").unwrap_or_default();
            for (i, raw) in scenes.iter_mut().enumerate() {
                let mut m = parse(format!("scene {i}"), raw)?;
                if let Some(roots) = m.get::<Vec<usize>>("nodes").filter(|r| r.contains(&old_top)) {
                    m.set("nodes", &swap(roots));
                    *raw = raw_of(format!("scene {i}"), &m)?;
                }
            }
            doc.set("scenes", &scenes);
        }
    }
    nodes.extend(serde_json::value::to_raw_value(&json!({"name": unique, "children": [old_top]})).ok());
    doc.set("nodes", &nodes);

    let skins: Vec<Box<RawValue>> = doc.get("skins").unwrap_or_default();
    let accessors: Vec<Value> = doc.get("accessors").unwrap_or_default();
    let views: Vec<Value> = doc.get("bufferViews").unwrap_or_default();
    let ibm = ibm_values(&source.above_root.inverse().as_mat4());
    let mut out = Vec::new();
    for (i, raw) in skins.iter().enumerate() {
        let skin = parse(format!("skin {i}"), raw)?;
        let joints: Vec<usize> = skin.get("joints").unwrap_or_default();
        if !joints.iter().any(|j| source.joint_nodes.contains(j)) {
            continue;
        }
        let matrices = match skin.get::<usize>("inverseBindMatrices") {
            Some(a) => {
                let mut m = mat4_accessor(&accessors, &views, &source.buffers, a)?;
                m.extend_from_slice(&ibm);
                Some(m)
            }
            None => None,
        };
        out.push((i, matrices));
    }
    Ok(RootNode { node, old_top, skins: out })
}

/// The floats of a MAT4 accessor of 32-bit floats (as inverse bind matrices are), read from
/// the document's buffers.
fn mat4_accessor(
    accessors: &[Value],
    views: &[Value],
    buffers: &[Vec<u8>],
    index: usize,
) -> Result<Vec<f32>, GltfError> {
    let bad = |what: &str| GltfError::Accessor { index, what: what.to_string() };
    let a = accessors.get(index).ok_or_else(|| bad("does not exist"))?;
    let uint = |v: &Value, key: &str| v.get(key).and_then(Value::as_u64).map(|x| x as usize);
    if a.get("sparse").is_some()
        || uint(a, "componentType") != Some(FLOAT as usize)
        || a.get("type").and_then(Value::as_str) != Some("MAT4")
    {
        return Err(bad("inverse bind matrices that are not plain 32-bit float MAT4s cannot be extended"));
    }
    let count = uint(a, "count").ok_or_else(|| bad("has no count"))?;
    let view = uint(a, "bufferView").and_then(|v| views.get(v)).ok_or_else(|| bad("has no buffer view"))?;
    let buffer = uint(view, "buffer").and_then(|b| buffers.get(b)).ok_or_else(|| bad("names no buffer"))?;
    let start = uint(view, "byteOffset").unwrap_or(0) + uint(a, "byteOffset").unwrap_or(0);
    let stride = uint(view, "byteStride").unwrap_or(64).max(64);
    let view_end = uint(view, "byteOffset").unwrap_or(0) + uint(view, "byteLength").unwrap_or(0);
    let end = match count {
        0 => start,
        n => start + (n - 1) * stride + 64,
    };
    if end > view_end.min(buffer.len()) {
        return Err(bad("lies outside its buffer view"));
    }
    let mut out = Vec::with_capacity(count * 16);
    for k in 0..count {
        let at = start + k * stride;
        out.extend(buffer[at..at + 64].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])));
    }
    Ok(out)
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
