//! glTF 2.0 reading (`.gltf` with its buffers, `.glb`, data URIs), with the `gltf` crate for
//! the document and its validation, and bounds-checked accessor decoding of our own (a
//! malformed file is an error, never a panic).
//!
//! The skeleton is the skin's joints (the skin whose joints the chosen animation moves most),
//! or, without a skin, the node tree below the nodes the animation moves. Nodes between joints
//! join the skeleton; nodes above its root are folded into the root's transform. The chosen
//! animation is sampled at its own key rate (or a given one) with STEP, LINEAR and CUBICSPLINE
//! interpolation; nodes it does not animate keep their rest transforms. The clip is in the BVH
//! convention (see `scene.rs`): joint world positions are exactly the file's.
//!
//! Writing lives in `gltf_write.rs`; the document read here is kept in [`GltfSource`] so that
//! a file is written back with everything it held.

use super::scene::{Forest, NodeSkeleton, Rebase, joint_name, key_interval, leaf_tips};
use crate::model::{Clip, INFLUENCES, MeshError, ModelError, SkinnedMesh};
use crate::text::escaped;
use glam::{DMat4, DQuat, DVec3, Mat4, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::{Interpolation, Property};
use std::collections::{HashMap, HashSet};

/// Which animation of a file to read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AnimationChoice {
    Index(usize),
    Name(String),
}

impl AnimationChoice {
    /// A number is an index, anything else a name.
    pub fn parse(text: &str) -> AnimationChoice {
        match text.trim().parse::<usize>() {
            Ok(i) => AnimationChoice::Index(i),
            Err(_) => AnimationChoice::Name(text.to_string()),
        }
    }
}

/// How to read an animated scene file (glTF or FBX).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneReadOptions {
    /// The animation (glTF) or take (FBX); default the first.
    pub animation: Option<AnimationChoice>,
    /// Sample at this rate instead of the animation's own key rate.
    pub fps: Option<f64>,
}

/// One animation of a file, as `cyclify info` lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationInfo {
    pub index: usize,
    pub name: String,
    /// From the first key to the last.
    pub duration_secs: f64,
    /// Skeleton joints it animates.
    pub joints: usize,
    /// Its key rate (frames per second), if it has two keys or more.
    pub key_fps: Option<f64>,
    /// Whether it moves anything (an FBX take whose curves all hold one value, or that spans
    /// no time, does not; a glTF animation with a channel on the skeleton does).
    pub moves: bool,
}

/// A glTF file read: the clip of the chosen animation, the skinned meshes bound to its
/// skeleton, every animation's summary, and the document itself.
#[derive(Clone, Debug)]
pub struct GltfFile {
    pub clip: Clip,
    /// Meshes skinned to the clip's skeleton, in the clip's model space.
    pub meshes: Vec<SkinnedMesh>,
    pub animations: Vec<AnimationInfo>,
    /// Index of the animation the clip was read from.
    pub animation: usize,
    pub source: GltfSource,
    pub warnings: Vec<String>,
}

/// The document a clip was read from, with its buffers resolved, so that it can be written
/// back whole with new motion added.
///
/// # Invariants
/// `joint_nodes` and `rest` have one entry per joint of the clip read from it; `buffers` holds
/// the data of every buffer, at least `byteLength` bytes each.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfSource {
    /// The document's JSON as the file holds it (parsed again only to be written back).
    pub(crate) json: Vec<u8>,
    pub(crate) buffers: Vec<Vec<u8>>,
    /// Data and media type of images the file refers to by a relative URI.
    pub(crate) images: Vec<Option<(Vec<u8>, String)>>,
    /// The node of each joint.
    pub(crate) joint_nodes: Vec<usize>,
    /// Each joint node's rest translation, rotation and scale.
    pub(crate) rest: Vec<(DVec3, DQuat, DVec3)>,
    /// `world_from_parent` of the skeleton root at rest (the nodes above it).
    pub(crate) above_root: DMat4,
    pub(crate) rebase: Rebase,
    /// The animation the clip came from, and its name.
    pub(crate) animation: usize,
    pub(crate) animation_name: String,
}

impl GltfSource {
    /// The name of the animation the clip was read from.
    pub fn animation_name(&self) -> &str {
        &self.animation_name
    }
}

/// Why a glTF file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    #[error("not a glTF file: {0}")]
    NotGltf(String),
    #[error("GLB: {0}")]
    Glb(String),
    #[error("invalid glTF: {0}")]
    Invalid(String),
    #[error("buffer {index}: {what}")]
    Buffer { index: usize, what: String },
    #[error("accessor {index}: {what}")]
    Accessor { index: usize, what: String },
    #[error("image {index}: {what}")]
    Image { index: usize, what: String },
    #[error("animation {animation} ('{name}'): {what}")]
    Animation { animation: usize, name: String, what: String },
    #[error("the file has no animation: nothing to loop")]
    NoAnimation,
    #[error("no animation {wanted}; the file has {available}")]
    NoSuchAnimation { wanted: String, available: String },
    #[error("{0}")]
    Skeleton(String),
    #[error(
        "the animation would have {frames} frames of {joints} joints, {} joint samples: more than the {limit} cyclify \
         reads; sample it at a lower rate with --fps",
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

/// At most this many joint samples (frames times joints) are read from a glTF or FBX file:
/// 8,388,608, a ten-minute 120 fps take of 116 joints or an hour at 30 fps of 77. A scene file
/// states its length by key times, not by its size, so a small file could ask for any number;
/// this bounds what reading and looping it take (about 60 bytes a sample to read, some 100
/// more to loop: under 1 GB in all). `--fps` samples a longer take at a lower rate.
pub const MAX_JOINT_SAMPLES: usize = 1 << 23;

/// Splits a GLB container into its JSON and BIN chunks, checking every length first.
pub(crate) fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), GltfError> {
    let word =
        |at: usize| -> Option<u32> { bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])) };
    if bytes.len() < 12 {
        return Err(GltfError::Glb(format!(
            "the file is truncated: {} bytes, shorter than the 12-byte header",
            bytes.len()
        )));
    }
    let version = word(4).unwrap_or(0);
    if version != 2 {
        return Err(GltfError::Glb(format!("container version {version}; only glTF 2.0 (version 2) is read")));
    }
    let declared = word(8).unwrap_or(0) as usize;
    if declared > bytes.len() {
        return Err(GltfError::Glb(format!(
            "the file is truncated: the header declares {declared} bytes but the file has {}",
            bytes.len()
        )));
    }
    let body = &bytes[..declared.max(12)];
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    while at + 8 <= body.len() {
        let length = word(at).unwrap_or(0) as usize;
        let kind = word(at + 4).unwrap_or(0);
        let start = at + 8;
        let end = start.checked_add(length).filter(|e| *e <= body.len()).ok_or_else(|| {
            GltfError::Glb(format!(
                "the file is truncated: a chunk at byte {at} declares {length} bytes, past the end ({} bytes)",
                body.len()
            ))
        })?;
        match kind {
            0x4E4F_534A if json.is_none() && at == 12 => json = Some(&body[start..end]),
            0x004E_4942 if json.is_some() && bin.is_none() => bin = Some(&body[start..end]),
            0x4E4F_534A | 0x004E_4942 => {
                return Err(GltfError::Glb(format!("a JSON or BIN chunk out of place at byte {at}")));
            }
            _ => {} // unknown chunks are skipped, as the specification asks
        }
        at = end + (4 - end % 4) % 4;
    }
    let json = json.ok_or_else(|| GltfError::Glb("no JSON chunk after the header".into()))?;
    Ok((json, bin))
}

/// The JSON chunk of a GLB file.
pub fn split_glb_json(bytes: &[u8]) -> Result<&[u8], GltfError> {
    split_glb(bytes).map(|(json, _)| json)
}

/// True when the bytes start like a binary glTF.
pub fn is_glb(bytes: &[u8]) -> bool {
    bytes.starts_with(b"glTF")
}

/// Decodes a `data:` URI's base64 payload; `None` for other URIs.
pub(crate) fn data_uri(uri: &str) -> Option<Result<Vec<u8>, String>> {
    use base64::Engine as _;
    let rest = uri.strip_prefix("data:")?;
    let Some((_, payload)) = rest.split_once(";base64,") else {
        return Some(Err("a data URI that is not base64".into()));
    };
    Some(base64::engine::general_purpose::STANDARD.decode(payload.trim()).map_err(|e| format!("bad base64 data: {e}")))
}

/// Reads a glTF or GLB file from its bytes; `resolve` loads what a relative URI names (the
/// `.bin` beside a `.gltf`, external images), or says why it cannot.
pub fn read_gltf(
    bytes: &[u8],
    options: &SceneReadOptions,
    resolve: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
) -> Result<GltfFile, GltfError> {
    match read(bytes, options, resolve, false)? {
        Read::File(f) => Ok(*f),
        Read::Summary(_) => unreachable!("a file is read whole unless its summary is asked for"),
    }
}

/// Frames a summary checks, spread over the take from its first to its last.
const SUMMARY_FRAMES: usize = 16;

/// What `cyclify info` says of a glTF or FBX file, found without sampling its animation or
/// reading its meshes' vertices: everything is checked as for a read, and the sizes are those
/// the read would give.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSummary {
    /// Frames of the chosen animation, sampled at its key rate (or the rate asked for).
    pub frames: usize,
    pub frame_time_secs: f64,
    pub joints: usize,
    pub animations: Vec<AnimationInfo>,
    pub animation: usize,
    /// Each mesh read with the clip.
    pub meshes: Vec<MeshSummary>,
    pub warnings: Vec<String>,
}

impl SceneSummary {
    /// The summary of a file read whole: its clip, animations and meshes.
    pub fn of_read(
        clip: &crate::model::Clip,
        animations: Vec<AnimationInfo>,
        animation: usize,
        meshes: &[crate::model::SkinnedMesh],
        warnings: Vec<String>,
    ) -> SceneSummary {
        SceneSummary {
            frames: clip.frame_count(),
            frame_time_secs: clip.frame_time_secs(),
            joints: clip.skeleton().len(),
            animations,
            animation,
            meshes: meshes.iter().map(|m| MeshSummary::of(m, clip.skeleton())).collect(),
            warnings,
        }
    }
}

/// One mesh as `cyclify info` lists it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshSummary {
    pub name: String,
    pub vertices: usize,
    pub triangles: usize,
    /// The joint a mesh without a skin moves with (its node's nearest joint); `None` for a
    /// skinned mesh.
    pub rigid_under: Option<String>,
}

impl MeshSummary {
    /// The summary of a mesh as read.
    pub fn of(mesh: &SkinnedMesh, skeleton: &crate::model::Skeleton) -> MeshSummary {
        MeshSummary {
            name: mesh.name.clone(),
            vertices: mesh.positions().len(),
            triangles: mesh.triangle_count(),
            rigid_under: mesh.rigid_joint().map(|j| skeleton.joint(j).name.clone()),
        }
    }
}

/// [`read_gltf`]'s checks (every buffer and image resolved) and [`SceneSummary`].
pub fn read_gltf_summary(
    bytes: &[u8],
    options: &SceneReadOptions,
    resolve: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
) -> Result<SceneSummary, GltfError> {
    match read(bytes, options, resolve, true)? {
        Read::Summary(s) => Ok(s),
        Read::File(f) => Ok(SceneSummary::of_read(&f.clip, f.animations, f.animation, &f.meshes, f.warnings)),
    }
}

enum Read {
    File(Box<GltfFile>),
    Summary(SceneSummary),
}

fn read(
    bytes: &[u8],
    options: &SceneReadOptions,
    resolve: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
    summary: bool,
) -> Result<Read, GltfError> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(GltfError::NotGltf("the file is empty".into()));
    }
    if !is_glb(bytes) && bytes.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
        return Err(GltfError::NotGltf("neither binary glTF (no 'glTF' magic) nor glTF JSON".into()));
    }
    let (json_bytes, blob) = if is_glb(bytes) { split_glb(bytes)? } else { (bytes, None) };
    // A first look that allocates nothing for the document's contents: is it JSON, a glTF
    // asset, version 2?
    #[derive(serde::Deserialize)]
    struct Probe {
        asset: Option<AssetProbe>,
    }
    #[derive(serde::Deserialize)]
    struct AssetProbe {
        version: Option<serde_json::Value>,
    }
    let probe: Probe = serde_json::from_slice(json_bytes).map_err(|e| {
        if is_glb(bytes) {
            GltfError::Glb(format!("the JSON chunk is not valid JSON: {e}"))
        } else {
            GltfError::NotGltf(format!("not JSON ({e})"))
        }
    })?;
    let Some(asset) = probe.asset else {
        return Err(GltfError::Invalid("no 'asset' object: this JSON is not a glTF document".into()));
    };
    let version = asset.version.as_ref().and_then(|v| v.as_str()).unwrap_or("").to_string();
    if !version.starts_with("2.") {
        return Err(GltfError::Invalid(format!("asset version '{}'; only glTF 2.x is read", escaped(&version))));
    }
    let root: gltf::json::Root =
        gltf::json::deserialize::from_slice(json_bytes).map_err(|e| GltfError::Invalid(e.to_string()))?;
    check_enumerations(&root)?;
    let document = gltf::Document::from_json(root).map_err(|e| match e {
        gltf::Error::Validation(list) => GltfError::Invalid(
            list.iter().take(5).map(|(path, err)| format!("{path}: {err}")).collect::<Vec<_>>().join("; "),
        ),
        other => GltfError::Invalid(other.to_string()),
    })?;

    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let index = buffer.index();
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.map(<[u8]>::to_vec).ok_or_else(|| GltfError::Buffer {
                index,
                what: "refers to the GLB's BIN chunk, which is missing".into(),
            })?,
            gltf::buffer::Source::Uri(uri) => match data_uri(uri) {
                Some(decoded) => decoded.map_err(|what| GltfError::Buffer { index, what })?,
                None => resolve(uri).map_err(|what| GltfError::Buffer { index, what })?,
            },
        };
        if data.len() < buffer.length() {
            return Err(GltfError::Buffer {
                index,
                what: format!("declares {} bytes but only {} are there (truncated)", buffer.length(), data.len()),
            });
        }
        buffers.push(data);
    }
    let mut images = Vec::new();
    for image in document.images() {
        images.push(match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                let data = resolve(uri).map_err(|what| GltfError::Image { index: image.index(), what })?;
                let mime = image_mime(uri, &data);
                Some((data, mime))
            }
            _ => None,
        });
    }

    let reader = Reader { buffers: &buffers, decoded: std::cell::Cell::new(0) };
    let mut warnings = Vec::new();
    let nodes = NodeTree::new(&document)?;
    let animations: Vec<gltf::Animation> = document.animations().collect();
    if animations.is_empty() {
        return Err(GltfError::NoAnimation);
    }
    let name_of =
        |a: &gltf::Animation| a.name().map(str::to_string).unwrap_or_else(|| format!("animation{}", a.index()));
    let chosen = match &options.animation {
        None => 0,
        Some(AnimationChoice::Index(i)) if *i < animations.len() => *i,
        Some(AnimationChoice::Name(n)) if animations.iter().any(|a| name_of(a) == *n) => {
            animations.iter().position(|a| name_of(a) == *n).unwrap_or(0)
        }
        Some(wanted) => {
            let list: Vec<String> = animations.iter().map(|a| format!("{} '{}'", a.index(), name_of(a))).collect();
            return Err(GltfError::NoSuchAnimation {
                wanted: match wanted {
                    AnimationChoice::Index(i) => format!("number {i}"),
                    AnimationChoice::Name(n) => format!("named '{n}'"),
                },
                available: list.join(", "),
            });
        }
    };
    let animation = &animations[chosen];
    let anim_name = name_of(animation);
    let anim_err = |what: String| GltfError::Animation { animation: chosen, name: anim_name.clone(), what };

    // The skeleton's nodes.
    let targeted: HashSet<usize> = animation
        .channels()
        .filter(|c| c.target().property() != Property::MorphTargetWeights)
        .map(|c| c.target().node().index())
        .collect();
    let skins: Vec<gltf::Skin> = document.skins().collect();
    let skeleton_nodes = if skins.is_empty() {
        if targeted.is_empty() {
            return Err(anim_err("it animates no node".into()));
        }
        let root = nodes.common_ancestor(targeted.iter().copied()).ok_or_else(|| {
            GltfError::Skeleton("the animated nodes lie in separate trees; there is no one skeleton".into())
        })?;
        // Every node below the root but leaves that only hold a mesh or a camera.
        let decorative: HashSet<usize> =
            document.nodes().filter(|d| d.mesh().is_some() || d.camera().is_some()).map(|d| d.index()).collect();
        let keep = |n: usize| targeted.contains(&n) || !nodes.children[n].is_empty() || !decorative.contains(&n);
        nodes.subtree(root, &keep)
    } else {
        let score = |s: &gltf::Skin| s.joints().filter(|j| targeted.contains(&j.index())).count();
        let best =
            skins.iter().max_by_key(|s| (score(s), std::cmp::Reverse(s.index()))).ok_or(GltfError::NoAnimation)?;
        if score(best) == 0 {
            return Err(anim_err("it targets none of the skin's joints".into()));
        }
        // Every skin of the same hierarchy as the one the animation moves most joins the
        // skeleton (a character in parts, each skinned to some of the bones).
        let top = |n: usize| nodes.ancestors(n).last().copied().unwrap_or(n);
        let tree = best.joints().next().map(|j| top(j.index()));
        let mut joints: Vec<usize> = best.joints().map(|j| j.index()).collect();
        for other in skins.iter().filter(|s| s.index() != best.index()) {
            let first = other.joints().next().map(|j| top(j.index()));
            if first.is_some() && first == tree && other.joints().all(|j| Some(top(j.index())) == tree) {
                joints.extend(other.joints().map(|j| j.index()));
            }
        }
        joints.sort_unstable();
        joints.dedup();
        let root = nodes.common_ancestor(joints.iter().copied()).ok_or_else(|| {
            GltfError::Skeleton(format!(
                "the joints of skin {} lie in separate trees; there is no one skeleton",
                best.index()
            ))
        })?;
        // A mesh without a skin below the skeleton (a rigid part, a prop in a hand) moves with
        // its parent (and itself when animated): those join the skeleton.
        for d in document.nodes().filter(|d| d.mesh().is_some() && d.skin().is_none()) {
            let n = d.index();
            if n != root && !nodes.ancestors(n).contains(&root) {
                continue;
            }
            if targeted.contains(&n) || !nodes.children[n].is_empty() {
                joints.push(n);
            } else if let Some(p) = nodes.parent[n] {
                joints.push(p);
            }
        }
        let on_path = nodes.paths_up_to(joints.iter().copied(), root);
        nodes.subtree(root, &|n| on_path.contains(&n))
    };
    super::scene::check_joint_count(skeleton_nodes.len())?;
    let root = skeleton_nodes[0];
    let above: Vec<usize> = nodes.ancestors(root).into_iter().rev().collect();
    let above_set: HashSet<usize> = above.iter().copied().collect();
    let joint_of: HashMap<usize, usize> = skeleton_nodes.iter().enumerate().map(|(j, &n)| (n, j)).collect();
    let parents: Vec<Option<usize>> =
        skeleton_nodes.iter().map(|&n| nodes.parent[n].and_then(|p| joint_of.get(&p).copied())).collect();
    // Meshes without a skin on a joint or below one: each rigid on its nearest joint (itself or
    // an ancestor).
    let rigid_joint = |d: &gltf::Node| -> Option<usize> {
        if d.mesh().is_none() || d.skin().is_some() {
            return None;
        }
        let n = d.index();
        std::iter::once(n).chain(nodes.ancestors(n)).find_map(|a| joint_of.get(&a).copied())
    };

    // Key times by input accessor: channels and animations usually share them, and each is
    // decoded once.
    let mut key_times: HashMap<usize, std::rc::Rc<Vec<f64>>> = HashMap::new();
    let mut times_of = |a: &gltf::Accessor| -> Result<std::rc::Rc<Vec<f64>>, GltfError> {
        if let Some(t) = key_times.get(&a.index()) {
            return Ok(t.clone());
        }
        let t = std::rc::Rc::new(reader.floats(a)?.0);
        key_times.insert(a.index(), t.clone());
        Ok(t)
    };

    // Every animation's summary (joints counted on this skeleton).
    let mut infos = Vec::new();
    for a in &animations {
        let mut times = Vec::new();
        let mut animated = HashSet::new();
        let mut inputs = HashSet::new();
        for c in a.channels() {
            if let Some(&j) = joint_of.get(&c.target().node().index()) {
                animated.insert(j);
            }
            if inputs.insert(c.sampler().input().index()) {
                times.extend_from_slice(&times_of(&c.sampler().input())?);
            }
        }
        times.sort_by(f64::total_cmp);
        times.dedup();
        let duration_secs = match (times.first(), times.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        infos.push(AnimationInfo {
            index: a.index(),
            name: name_of(a),
            duration_secs,
            joints: animated.len(),
            key_fps: key_interval(&times, true).map(|dt| 1.0 / dt),
            moves: !animated.is_empty() && duration_secs > 0.0,
        });
    }

    // Sample the chosen animation.
    let mut tracks: HashMap<(usize, u8), Track> = HashMap::new();
    let mut all_times = Vec::new();
    let mut inputs_seen = HashSet::new();
    for c in animation.channels() {
        let node = c.target().node().index();
        let path = match c.target().property() {
            Property::Translation => 0u8,
            Property::Rotation => 1,
            Property::Scale => 2,
            Property::MorphTargetWeights => continue,
        };
        let sampler = c.sampler();
        let keys = sampler.input().count();
        if keys > MAX_JOINT_SAMPLES {
            return Err(anim_err(format!(
                "channel {} has {keys} keys, more than the {MAX_JOINT_SAMPLES} joint samples cyclify reads",
                c.index()
            )));
        }
        let times = times_of(&sampler.input())?.to_vec();
        let (values, width) = reader.floats(&sampler.output())?;
        let expected_width = if path == 1 { 4 } else { 3 };
        if width != expected_width {
            return Err(anim_err(format!(
                "channel {} animates {} with {width}-component values",
                c.index(),
                ["translation", "rotation", "scale"][path as usize]
            )));
        }
        let per_key = if sampler.interpolation() == Interpolation::CubicSpline { 3 } else { 1 };
        if times.is_empty() {
            return Err(anim_err(format!("channel {} has no keys", c.index())));
        }
        if values.len() != times.len() * per_key * width {
            return Err(anim_err(format!(
                "channel {} has {} keys but {} output values (expected {})",
                c.index(),
                times.len(),
                values.len() / width,
                times.len() * per_key
            )));
        }
        if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(anim_err(format!("channel {}: key times do not increase at key {}", c.index(), k + 1)));
        }
        if times.iter().chain(&values).any(|v| !v.is_finite()) {
            return Err(anim_err(format!("channel {} holds a value that is not finite", c.index())));
        }
        if inputs_seen.insert(sampler.input().index()) {
            all_times.extend_from_slice(&times);
        }
        if joint_of.contains_key(&node) || above_set.contains(&node) {
            tracks.insert((node, path), Track { times, values, width, interpolation: sampler.interpolation() });
        }
    }
    if !skeleton_nodes
        .iter()
        .any(|n| tracks.contains_key(&(*n, 0)) || tracks.contains_key(&(*n, 1)) || tracks.contains_key(&(*n, 2)))
    {
        return Err(anim_err("it animates none of the skeleton's joints".into()));
    }
    all_times.sort_by(f64::total_cmp);
    all_times.dedup();
    let (t0, t1) = (all_times[0], all_times[all_times.len() - 1]);
    let dt = match options.fps {
        Some(fps) => 1.0 / fps,
        None => key_interval(&all_times, true).unwrap_or_else(|| {
            warnings.push("the animation has a single key; read as one frame at 30 fps".into());
            1.0 / 30.0
        }),
    };
    let span = ((t1 - t0) / dt).round();
    let frames = span as usize + 1;
    // Animated nodes above the root are composed on every frame: they count as joints.
    let is_animated = |n: &usize| (0..3u8).any(|p| tracks.contains_key(&(*n, p)));
    let first_animated_above = above.iter().position(is_animated).unwrap_or(above.len());
    let sampled = skeleton_nodes.len().max(1) + (above.len() - first_animated_above);
    if !span.is_finite() || frames.saturating_mul(sampled) > MAX_JOINT_SAMPLES {
        return Err(GltfError::TooLong { frames, joints: sampled, limit: MAX_JOINT_SAMPLES });
    }
    // The nodes sampled, by slot: those above the root, then the skeleton's; each with its rest
    // transform, its tracks (translation, rotation, scale) and where sampling each got to.
    let sampled: Vec<usize> = above.iter().chain(&skeleton_nodes).copied().collect();
    let slot_rest: Vec<(DVec3, DQuat, DVec3)> = sampled.iter().map(|&n| nodes.rest[n]).collect();
    let slot_tracks: Vec<[Option<Track>; 3]> =
        sampled.iter().map(|&n| [0u8, 1, 2].map(|p| tracks.remove(&(n, p)))).collect();
    let local_at = |slot: usize, t: Option<f64>, cursor: &mut [[usize; 3]]| -> DMat4 {
        let (mut tr, mut r, mut s) = slot_rest[slot];
        if let Some(t) = t {
            for (path, track) in slot_tracks[slot].iter().enumerate() {
                let Some(track) = track else { continue };
                let v = track.sample(t, &mut cursor[slot][path]);
                match path {
                    0 => tr = DVec3::new(v[0], v[1], v[2]),
                    1 => r = DQuat::from_xyzw(v[0], v[1], v[2], v[3]).normalize(),
                    _ => s = DVec3::new(v[0], v[1], v[2]),
                }
            }
        }
        DMat4::from_scale_rotation_translation(s, r, tr)
    };
    let mut no_cursor = vec![[0usize; 3]; sampled.len()];
    // The nodes above the root down to the first animated one compose to the same transform on
    // every frame: composed once (a long chain above a skeleton costs nothing per frame).
    let static_above =
        (0..first_animated_above).fold(DMat4::IDENTITY, |m, slot| m * local_at(slot, None, &mut no_cursor));
    let skeleton_slot = above.len();
    let pose = |t: Option<f64>, cursor: &mut [[usize; 3]], out: &mut Vec<DMat4>| {
        let mut world_above = static_above;
        for slot in first_animated_above..skeleton_slot {
            world_above *= local_at(slot, t, cursor);
        }
        let start = out.len();
        for (j, parent) in parents.iter().enumerate() {
            let parent = parent.map_or(world_above, |p| out[start + p]);
            out.push(parent * local_at(skeleton_slot + j, t, cursor));
        }
    };
    let mut rest = Vec::with_capacity(skeleton_nodes.len());
    pose(None, &mut no_cursor, &mut rest);
    // A block's frames are sampled in parallel runs, each with cursors of its own.
    let mut world = |first: usize, out: &mut [DMat4]| {
        use rayon::prelude::*;
        let joints = skeleton_nodes.len().max(1);
        const RUN: usize = 32;
        out.par_chunks_mut(joints * RUN).enumerate().for_each(|(run, frames)| {
            let mut cursor = vec![[usize::MAX; 3]; sampled.len()];
            let mut frame = Vec::with_capacity(joints);
            for (k, chunk) in frames.chunks_exact_mut(joints).enumerate() {
                frame.clear();
                pose(Some(t0 + (first + run * RUN + k) as f64 * dt), &mut cursor, &mut frame);
                chunk.copy_from_slice(&frame);
            }
        });
    };
    if summary {
        // The poses a read would refuse, looked for at rest and on frames spread over the take
        // (a read checks every frame).
        let names: Vec<String> = skeleton_nodes
            .iter()
            .map(|&n| document.nodes().nth(n).and_then(|d| d.name()).map_or_else(|| format!("node{n}"), str::to_string))
            .collect();
        super::scene::check_pose(&names, &rest, None)?;
        let mut cursor = vec![[usize::MAX; 3]; sampled.len()];
        let mut frame = Vec::with_capacity(skeleton_nodes.len());
        for k in 0..SUMMARY_FRAMES.min(frames) {
            let f = k * (frames - 1) / (SUMMARY_FRAMES - 1).max(1);
            frame.clear();
            pose(Some(t0 + f as f64 * dt), &mut cursor, &mut frame);
            super::scene::check_pose(&names, &frame, Some(f))?;
        }
        // The meshes a read would keep, counted from their accessors.
        let mut meshes = Vec::new();
        for node in document.nodes() {
            let Some(mesh) = node.mesh() else { continue };
            let rigid = rigid_joint(&node);
            match (node.skin(), rigid) {
                (Some(skin), _) if skin.joints().all(|j| joint_of.contains_key(&j.index())) => {}
                (None, Some(_)) => {}
                _ => continue,
            }
            let name =
                node.name().or(mesh.name()).map(str::to_string).unwrap_or_else(|| format!("mesh{}", mesh.index()));
            let (mut vertices, mut triangles) = (0, 0);
            for p in mesh.primitives().filter(|p| p.mode() == gltf::mesh::Mode::Triangles) {
                let Some(pos) = p.get(&gltf::Semantic::Positions) else { continue };
                if rigid.is_none()
                    && (p.get(&gltf::Semantic::Joints(0)).is_none() || p.get(&gltf::Semantic::Weights(0)).is_none())
                {
                    continue;
                }
                vertices += pos.count();
                triangles += p.indices().map_or(pos.count(), |i| i.count()) / 3;
            }
            let rigid_under = rigid.map(|j| names[j].clone());
            meshes.push(MeshSummary { name, vertices, triangles, rigid_under });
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

    let above_root = (0..skeleton_slot).fold(DMat4::IDENTITY, |m, slot| m * local_at(slot, None, &mut no_cursor));

    // Names.
    let mut taken = HashSet::new();
    let names: Vec<String> = skeleton_nodes
        .iter()
        .map(|&n| joint_name(document.nodes().nth(n).and_then(|d| d.name()), &format!("node{n}"), &mut taken))
        .collect();

    // Skinned meshes (read before the clip: their vertices give the leaf joints' tips).
    let materials = super::material::gltf_materials(&document, &buffers, &images, &mut warnings);
    let mut raw_meshes = Vec::new();
    for node in document.nodes() {
        let Some(mesh) = node.mesh() else { continue };
        if let Some(j) = rigid_joint(&node) {
            // Its vertices at rest in the world (through the node's transform at rest), bound
            // to the joint with weight 1: skinning moves them exactly with the node.
            let to_joint = std::iter::once(node.index())
                .chain(nodes.ancestors(node.index()))
                .take_while(|a| *a != skeleton_nodes[j])
                .fold(DMat4::IDENTITY, |m, a| {
                    let (t, r, s) = nodes.rest[a];
                    DMat4::from_scale_rotation_translation(s, r, t) * m
                });
            let rigid = Rigid { joint: j, world_at_rest: rest[j] * to_joint, joint_from_world: rest[j].inverse() };
            let mut m = read_mesh(
                &reader,
                &node,
                &mesh,
                &[],
                &[],
                Some(&rigid),
                skeleton_nodes.len(),
                &materials,
                &mut warnings,
            )?;
            m.rigid_under = Some(j);
            raw_meshes.push(m);
            continue;
        }
        let Some(s) = node.skin() else { continue };
        let skin_joints: Vec<usize> = s.joints().map(|j| j.index()).collect();
        let Some(map) = skin_joints.iter().map(|n| joint_of.get(n).copied()).collect::<Option<Vec<usize>>>() else {
            warnings.push(format!(
                "mesh '{}' is skinned to joints outside the skeleton; left out",
                mesh.name().unwrap_or("")
            ));
            continue;
        };
        let ibm: Vec<DMat4> = match s.inverse_bind_matrices() {
            Some(a) => {
                let (v, w) = reader.floats(&a)?;
                if w != 16 || v.len() != 16 * skin_joints.len() {
                    return Err(GltfError::Accessor {
                        index: a.index(),
                        what: format!("skin {} needs one MAT4 per joint ({})", s.index(), skin_joints.len()),
                    });
                }
                v.chunks(16).map(|m| DMat4::from_cols_slice(m)).collect()
            }
            None => vec![DMat4::IDENTITY; skin_joints.len()],
        };
        raw_meshes.push(read_mesh(
            &reader,
            &node,
            &mesh,
            &map,
            &ibm,
            None,
            skeleton_nodes.len(),
            &materials,
            &mut warnings,
        )?);
    }
    let mut per_joint: Vec<Vec<DVec3>> = vec![Vec::new(); skeleton_nodes.len()];
    for m in &raw_meshes {
        for (v, p) in m.positions.iter().enumerate() {
            let (best, _) = (0..INFLUENCES)
                .map(|k| (m.joints[v][k], m.weights[v][k]))
                .fold((0usize, -1.0f32), |a, b| if b.1 > a.1 { (b.0, b.1) } else { a });
            let bind = rest[best] * m.ibm[best] * p.as_dvec3().extend(1.0);
            per_joint[best].push(bind.truncate());
        }
    }
    let tips = leaf_tips(&rest, &per_joint);
    let skeleton =
        NodeSkeleton { names, parents: parents.clone(), rest, frame_count: frames, frame_time_secs: dt, tips };
    let (clip, rebase) = skeleton.to_clip(&mut world)?;

    let mut meshes = Vec::new();
    for m in raw_meshes {
        let inverse_bind: Vec<Mat4> = (0..skeleton_nodes.len())
            .map(|j| (rebase.file_joint_to_clip_joint(j).as_dmat4() * m.ibm[j]).as_mat4())
            .collect();
        let joints = m.joints.iter().map(|js| js.map(|j| j as u16)).collect();
        let mesh = SkinnedMesh::new(
            m.name,
            clip.skeleton(),
            m.positions,
            m.normals,
            joints,
            m.weights,
            m.indices,
            inverse_bind,
        )?
        .with_materials(m.uvs, &m.triangle_materials, materials.0.clone())?;
        meshes.push(match m.rigid_under {
            Some(j) => mesh.rigid_under(crate::model::JointId(j)),
            None => mesh,
        });
    }
    let source = GltfSource {
        json: json_bytes.to_vec(),
        buffers,
        images,
        joint_nodes: skeleton_nodes.clone(),
        rest: skeleton_nodes.iter().map(|&n| nodes.rest[n]).collect(),
        above_root,
        rebase,
        animation: chosen,
        animation_name: anim_name,
    };
    Ok(Read::File(Box::new(GltfFile { clip, meshes, animations: infos, animation: chosen, source, warnings })))
}

/// The `gltf` crate's validation leaves some enumerated fields and animation targets unchecked
/// (its accessors then panic on them) and indexes a POSITION accessor unchecked; those fields
/// are checked here first.
fn check_enumerations(root: &gltf::json::Root) -> Result<(), GltfError> {
    use gltf::json::validation::Checked;
    let bad = |what: String| Err(GltfError::Invalid(what));
    let nodes = root.nodes.len();
    for (i, a) in root.animations.iter().enumerate() {
        for (k, c) in a.channels.iter().enumerate() {
            let node = c.target.node.value();
            if node >= nodes {
                return bad(format!("animations[{i}].channels[{k}].target.node: {node} is not a node"));
            }
            if matches!(c.target.path, Checked::Invalid) {
                return bad(format!(
                    "animations[{i}].channels[{k}].target.path is not translation, rotation, scale or weights"
                ));
            }
        }
        for (k, sampler) in a.samplers.iter().enumerate() {
            if matches!(sampler.interpolation, Checked::Invalid) {
                return bad(format!("animations[{i}].samplers[{k}].interpolation is not LINEAR, STEP or CUBICSPLINE"));
            }
        }
    }
    for (i, a) in root.accessors.iter().enumerate() {
        if matches!(a.type_, Checked::Invalid) {
            return bad(format!("accessors[{i}].type is not an accessor type"));
        }
        if matches!(a.component_type, Checked::Invalid) {
            return bad(format!("accessors[{i}].componentType is not a component type"));
        }
        if let Some(sparse) = &a.sparse
            && matches!(sparse.indices.component_type, Checked::Invalid)
        {
            return bad(format!("accessors[{i}].sparse.indices.componentType is not an index type"));
        }
    }
    let accessors = root.accessors.len();
    for (i, m) in root.meshes.iter().enumerate() {
        for (k, p) in m.primitives.iter().enumerate() {
            // The crate's own validation indexes the POSITION accessor without a bounds check.
            let position = p.attributes.get(&Checked::Valid(gltf::json::mesh::Semantic::Positions));
            if let Some(a) = position.filter(|a| a.value() >= accessors) {
                return bad(format!(
                    "meshes[{i}].primitives[{k}].attributes.POSITION: {} is not an accessor",
                    a.value()
                ));
            }
            if matches!(p.mode, Checked::Invalid) {
                return bad(format!("meshes[{i}].primitives[{k}].mode is not a primitive mode"));
            }
        }
    }
    Ok(())
}

/// The media type of an image by its bytes, else by its file name.
fn image_mime(uri: &str, data: &[u8]) -> String {
    if data.starts_with(b"\x89PNG") || uri.to_ascii_lowercase().ends_with(".png") {
        "image/png".into()
    } else if data.starts_with(b"RIFF") && data.get(8..12) == Some(b"WEBP") {
        "image/webp".into()
    } else {
        "image/jpeg".into()
    }
}

/// The node hierarchy, checked to be a forest, with each node's rest transform.
struct NodeTree {
    forest: Forest,
    rest: Vec<(DVec3, DQuat, DVec3)>,
}

impl std::ops::Deref for NodeTree {
    type Target = Forest;
    fn deref(&self) -> &Forest {
        &self.forest
    }
}

impl NodeTree {
    fn new(document: &gltf::Document) -> Result<NodeTree, GltfError> {
        let count = document.nodes().count();
        let mut parent = vec![None; count];
        let mut children = vec![Vec::new(); count];
        let mut rest = Vec::with_capacity(count);
        for node in document.nodes() {
            for child in node.children() {
                let c = child.index();
                if parent[c].is_some() || c == node.index() {
                    return Err(GltfError::Invalid(format!("node {c} has more than one parent")));
                }
                parent[c] = Some(node.index());
                children[node.index()].push(c);
            }
            let (t, r, s) = match node.transform() {
                gltf::scene::Transform::Matrix { matrix } => {
                    let m = DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)));
                    let (s, r, t) = m.to_scale_rotation_translation();
                    (t, if r.is_finite() { r.normalize() } else { DQuat::IDENTITY }, s)
                }
                gltf::scene::Transform::Decomposed { translation, rotation, scale } => (
                    DVec3::from(translation.map(f64::from)),
                    {
                        let q = DQuat::from_array(rotation.map(f64::from));
                        if q.length() > 1e-6 { q.normalize() } else { DQuat::IDENTITY }
                    },
                    DVec3::from(scale.map(f64::from)),
                ),
            };
            if !(t.is_finite() && s.is_finite()) {
                return Err(GltfError::Invalid(format!("node {} has a transform that is not finite", node.index())));
            }
            rest.push((t, r, s));
        }
        let forest = Forest::new(parent, children)
            .map_err(|n| GltfError::Invalid(format!("the node hierarchy has a cycle through node {n}")))?;
        Ok(NodeTree { forest, rest })
    }
}

/// One animation channel's keys.
struct Track {
    times: Vec<f64>,
    values: Vec<f64>,
    width: usize,
    interpolation: Interpolation,
}

impl Track {
    /// The value at `t` (clamped to the keys); `cursor` remembers the last key interval, so
    /// sampling at increasing times is linear overall.
    fn sample(&self, t: f64, cursor: &mut usize) -> [f64; 4] {
        let n = self.times.len();
        let w = self.width;
        let cubic = self.interpolation == Interpolation::CubicSpline;
        let value = |k: usize| -> &[f64] {
            let at = if cubic { (3 * k + 1) * w } else { k * w };
            &self.values[at..at + w]
        };
        let mut out = [0.0; 4];
        if t <= self.times[0] || n == 1 {
            out[..w].copy_from_slice(value(0));
            return out;
        }
        if t >= self.times[n - 1] {
            out[..w].copy_from_slice(value(n - 1));
            return out;
        }
        if *cursor >= n - 1 || self.times[*cursor] > t {
            // Found again by bisection (sampling starts anywhere in the keys).
            *cursor = self.times.partition_point(|k| *k <= t).saturating_sub(1).min(n - 2);
        }
        while *cursor + 1 < n - 1 && self.times[*cursor + 1] <= t {
            *cursor += 1;
        }
        let k = *cursor;
        let (ta, tb) = (self.times[k], self.times[k + 1]);
        let u = (t - ta) / (tb - ta);
        match self.interpolation {
            Interpolation::Step => out[..w].copy_from_slice(value(k)),
            Interpolation::Linear => {
                let (a, b) = (value(k), value(k + 1));
                if w == 4 {
                    let qa = DQuat::from_slice(a).normalize();
                    let qb = DQuat::from_slice(b).normalize();
                    out = qa.slerp(qb, u).to_array();
                } else {
                    for i in 0..w {
                        out[i] = a[i] + (b[i] - a[i]) * u;
                    }
                }
            }
            Interpolation::CubicSpline => {
                let d = tb - ta;
                let (u2, u3) = (u * u, u * u * u);
                let (h00, h10, h01, h11) =
                    (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
                let p0 = value(k);
                let m0 = &self.values[(3 * k + 2) * w..(3 * k + 3) * w];
                let p1 = value(k + 1);
                let m1 = &self.values[(3 * (k + 1)) * w..(3 * (k + 1) + 1) * w];
                for i in 0..w {
                    out[i] = h00 * p0[i] + h10 * d * m0[i] + h01 * p1[i] + h11 * d * m1[i];
                }
                if w == 4 {
                    out = DQuat::from_array(out).normalize().to_array();
                }
            }
        }
        out
    }
}

/// A mesh as read, before it is bound to the clip's skeleton.
struct RawMesh {
    name: String,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    /// Skeleton joint indices.
    joints: Vec<[usize; INFLUENCES]>,
    weights: Vec<[f32; INFLUENCES]>,
    indices: Vec<u32>,
    /// The file's inverse bind matrix per skeleton joint (identity for joints not in the skin).
    ibm: Vec<DMat4>,
    /// Texture coordinates (one per vertex, zero where a primitive has none) and each
    /// triangle's material (see `material::gltf_materials`).
    uvs: Vec<glam::Vec2>,
    triangle_materials: Vec<usize>,
    /// The joint a mesh without a skin is rigid on.
    rigid_under: Option<usize>,
}

/// How a mesh without a skin is bound: to `joint` with weight 1, its vertices taken to the
/// world at rest by `world_at_rest` (the node's world transform at rest), `joint_from_world`
/// the joint's inverse bind matrix.
struct Rigid {
    joint: usize,
    world_at_rest: DMat4,
    joint_from_world: DMat4,
}

#[allow(clippy::too_many_arguments)]
fn read_mesh(
    reader: &Reader,
    node: &gltf::Node,
    mesh: &gltf::Mesh,
    map: &[usize],
    skin_ibm: &[DMat4],
    rigid: Option<&Rigid>,
    skeleton_joints: usize,
    materials: &(Vec<crate::model::Material>, Vec<u32>),
    warnings: &mut Vec<String>,
) -> Result<RawMesh, GltfError> {
    let name = node.name().or(mesh.name()).map(str::to_string).unwrap_or_else(|| format!("mesh{}", mesh.index()));
    // One matrix per joint of the skeleton (a skin may bind to some of them only).
    let joints_total = skeleton_joints.max(map.iter().copied().max().map_or(0, |m| m + 1));
    let mut out = RawMesh {
        name,
        positions: Vec::new(),
        normals: Vec::new(),
        joints: Vec::new(),
        weights: Vec::new(),
        indices: Vec::new(),
        ibm: vec![DMat4::IDENTITY; joints_total],
        uvs: Vec::new(),
        triangle_materials: Vec::new(),
        rigid_under: None,
    };
    for (k, &j) in map.iter().enumerate() {
        out.ibm[j] = skin_ibm[k];
    }
    if let Some(r) = rigid {
        out.ibm[r.joint] = r.joint_from_world;
    }
    let normal_matrix = rigid.map(|r| r.world_at_rest.inverse().transpose());
    for primitive in mesh.primitives() {
        if primitive.mode() != gltf::mesh::Mode::Triangles {
            warnings.push(format!("mesh '{}': a primitive that is not a triangle list is left out", out.name));
            continue;
        }
        let get = |s: gltf::Semantic| primitive.get(&s);
        let Some(pos) = get(gltf::Semantic::Positions) else {
            warnings.push(format!("mesh '{}': a primitive without POSITION is left out", out.name));
            continue;
        };
        let (p, pw) = reader.floats(&pos)?;
        let count = p.len() / pw.max(1);
        let (jv, jw, wv, ww) = match (rigid, get(gltf::Semantic::Joints(0)), get(gltf::Semantic::Weights(0))) {
            (Some(r), _, _) => {
                let one = [r.joint as f64, 0.0, 0.0, 0.0];
                (one.repeat(count), 4, [1.0, 0.0, 0.0, 0.0].repeat(count), 4)
            }
            (None, Some(js), Some(ws)) => {
                let (jv, jw) = reader.floats(&js)?;
                let (wv, ww) = reader.floats(&ws)?;
                (jv, jw, wv, ww)
            }
            _ => {
                warnings.push(format!(
                    "mesh '{}': a primitive without POSITION, JOINTS_0 and WEIGHTS_0 is left out",
                    out.name
                ));
                continue;
            }
        };
        // A rigid mesh's joint indices are the skeleton's own.
        let identity: Vec<usize>;
        let map = if rigid.is_some() {
            identity = (0..joints_total).collect();
            &identity[..]
        } else {
            map
        };
        if pw != 3 || jw != 4 || ww != 4 || jv.len() != 4 * count || wv.len() != 4 * count {
            return Err(GltfError::Invalid(format!(
                "mesh '{}': POSITION, JOINTS_0 and WEIGHTS_0 disagree in type or vertex count",
                out.name
            )));
        }
        let base = out.positions.len() as u32;
        let normals = match get(gltf::Semantic::Normals) {
            Some(a) => {
                let (n, nw) = reader.floats(&a)?;
                (nw == 3 && n.len() == p.len()).then_some(n)
            }
            None => None,
        };
        for v in 0..count {
            let position = DVec3::new(p[3 * v], p[3 * v + 1], p[3 * v + 2]);
            let position = rigid.map_or(position, |r| r.world_at_rest.transform_point3(position));
            out.positions.push(position.as_vec3());
            out.normals.push(match (&normals, normal_matrix) {
                (Some(n), None) => Vec3::new(n[3 * v] as f32, n[3 * v + 1] as f32, n[3 * v + 2] as f32),
                (Some(n), Some(m)) => {
                    m.transform_vector3(DVec3::new(n[3 * v], n[3 * v + 1], n[3 * v + 2])).normalize_or_zero().as_vec3()
                }
                (None, _) => Vec3::ZERO,
            });
            let mut joints = [0usize; INFLUENCES];
            let mut weights = [0f32; INFLUENCES];
            for i in 0..INFLUENCES {
                let index = jv[4 * v + i];
                let w = wv[4 * v + i] as f32;
                let Some(&joint) = map.get(index as usize).filter(|_| index >= 0.0 && index.fract() == 0.0) else {
                    return Err(GltfError::Invalid(format!(
                        "mesh '{}': vertex {v} names joint {index}, but its skin has {} joints",
                        out.name,
                        map.len()
                    )));
                };
                joints[i] = joint;
                weights[i] = w.max(0.0);
            }
            let sum: f32 = weights.iter().sum();
            if !(sum > 0.0 && sum.is_finite()) {
                return Err(GltfError::Invalid(format!("mesh '{}': vertex {v} has no skin weight", out.name)));
            }
            out.joints.push(joints);
            out.weights.push(weights.map(|w| w / sum));
        }
        match primitive.indices() {
            Some(a) => {
                let (ix, _) = reader.floats(&a)?;
                for i in ix {
                    if i < 0.0 || i as usize >= count {
                        return Err(GltfError::Invalid(format!(
                            "mesh '{}': triangle index {i} is not a vertex (there are {count})",
                            out.name
                        )));
                    }
                    out.indices.push(base + i as u32);
                }
            }
            None => out.indices.extend((0..count as u32).map(|i| base + i)),
        }
        let whole = out.indices.len() / 3 * 3;
        out.indices.truncate(whole);
        // The primitive's material (glTF's default one, last, without) and the texture
        // coordinates its base-colour texture reads.
        let material = primitive.material().index().unwrap_or(materials.0.len() - 1);
        let set = materials.1.get(material).copied().unwrap_or(0);
        let uvs = match get(gltf::Semantic::TexCoords(set)) {
            Some(a) => reader.floats(&a).ok().and_then(|(v, w)| super::material::uvs_from(&v, w, count)),
            None => None,
        };
        out.uvs.extend(uvs.unwrap_or_else(|| vec![glam::Vec2::ZERO; count]));
        out.triangle_materials.resize(out.indices.len() / 3, material);
        if normals.is_none() {
            smooth_normals(&out.positions, &out.indices, base as usize, &mut out.normals);
        }
    }
    Ok(out)
}

/// Area-weighted vertex normals for vertices from `first` on.
pub(crate) fn smooth_normals(positions: &[Vec3], indices: &[u32], first: usize, normals: &mut [Vec3]) {
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        if a < first || b < first || c < first {
            continue;
        }
        let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        for v in [a, b, c] {
            normals[v] += n;
        }
    }
    for n in normals.iter_mut().skip(first) {
        *n = n.try_normalize().unwrap_or(Vec3::Y);
    }
}

/// At most this many numbers are decoded from a file's accessors, all together: 2^26, 512 MiB
/// as the 64-bit floats they are decoded to. An accessor with a buffer view holds at most what
/// its bytes do; one without (all zeros, perhaps with sparse values) holds at most
/// [`MAX_UNBACKED_VALUES`].
pub const MAX_DECODED_VALUES: usize = 1 << 26;

/// At most this many numbers in an accessor without a buffer view.
pub const MAX_UNBACKED_VALUES: usize = 1 << 20;

/// Decodes accessors with every offset and length checked against its buffer before anything
/// is allocated, and counts what it decodes against [`MAX_DECODED_VALUES`].
struct Reader<'a> {
    buffers: &'a [Vec<u8>],
    decoded: std::cell::Cell<usize>,
}

impl Reader<'_> {
    /// The accessor's elements as numbers (normalised integers mapped to [0, 1] or [-1, 1]),
    /// flat, with the number of components per element.
    fn floats(&self, a: &gltf::Accessor) -> Result<(Vec<f64>, usize), GltfError> {
        let index = a.index();
        let err = |what: String| GltfError::Accessor { index, what };
        let components = a.dimensions().multiplicity();
        let csize = a.data_type().size();
        let count = a.count();
        let values = count
            .checked_mul(components)
            .ok_or_else(|| err(format!("{count} elements of {components} components overflow")))?;
        let backed = match a.view() {
            Some(view) => {
                let (data, stride, elem) = self.view_bytes(&view, a.dimensions(), csize).map_err(&err)?;
                let stride = stride.unwrap_or(elem);
                if stride < elem {
                    return Err(err(format!("byte stride {stride} is smaller than its element ({elem} bytes)")));
                }
                let needed = match count {
                    0 => 0,
                    _ => stride
                        .checked_mul(count - 1)
                        .and_then(|b| b.checked_add(a.offset() + elem))
                        .ok_or_else(|| err(format!("{count} elements overflow its buffer view")))?,
                };
                if needed > data.len() {
                    return Err(err(format!(
                        "needs {needed} bytes of buffer view {} but it has {}",
                        view.index(),
                        data.len()
                    )));
                }
                Some((data, stride))
            }
            None if values > MAX_UNBACKED_VALUES => {
                return Err(err(format!(
                    "{values} numbers without a buffer view, more than the {MAX_UNBACKED_VALUES} cyclify reads"
                )));
            }
            None => None,
        };
        let decoded = self.decoded.get().saturating_add(values);
        if decoded > MAX_DECODED_VALUES {
            return Err(err(format!(
                "its {values} numbers bring what the file's accessors hold past the {MAX_DECODED_VALUES} cyclify \
                 decodes"
            )));
        }
        self.decoded.set(decoded);
        let mut out = vec![0.0; values];
        if let Some((data, stride)) = backed {
            let (dims, kind, normalized) = (a.dimensions(), a.data_type(), a.normalized());
            let packed_floats =
                kind == DataType::F32 && !matches!(dims, Dimensions::Mat2 | Dimensions::Mat3 | Dimensions::Mat4);
            if packed_floats {
                // The common case (every float accessor but small matrices): each element's
                // components lie one after another; the bounds were checked above.
                let elem = 4 * components;
                for (e, values) in out.chunks_exact_mut(components).enumerate() {
                    let at = a.offset() + e * stride;
                    for (v, b) in values.iter_mut().zip(data[at..at + elem].chunks_exact(4)) {
                        *v = f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
                    }
                }
            } else {
                for e in 0..count {
                    let at = a.offset() + e * stride;
                    for c in 0..components {
                        out[e * components + c] =
                            read_component(data, at + column_offset(dims, c, csize), kind, normalized);
                    }
                }
            }
        }
        if let Some(sparse) = a.sparse() {
            let n = sparse.count();
            if n > count {
                return Err(err(format!("{n} sparse values for {count} elements")));
            }
            let ix = sparse.indices();
            let it = match ix.index_type() {
                gltf::accessor::sparse::IndexType::U8 => DataType::U8,
                gltf::accessor::sparse::IndexType::U16 => DataType::U16,
                gltf::accessor::sparse::IndexType::U32 => DataType::U32,
            };
            let (idata, _, _) = self.view_bytes(&ix.view(), Dimensions::Scalar, it.size()).map_err(&err)?;
            let vals = sparse.values();
            let (vdata, _, elem) = self.view_bytes(&vals.view(), a.dimensions(), csize).map_err(&err)?;
            if ix.offset() + n * it.size() > idata.len() || vals.offset() + n * elem > vdata.len() {
                return Err(err("its sparse indices or values run past their buffer view".into()));
            }
            for k in 0..n {
                let target = read_component(idata, ix.offset() + k * it.size(), it, false) as usize;
                if target >= count {
                    return Err(err(format!("sparse index {target} is past its {count} elements")));
                }
                for c in 0..components {
                    out[target * components + c] = read_component(
                        vdata,
                        vals.offset() + k * elem + column_offset(a.dimensions(), c, csize),
                        a.data_type(),
                        a.normalized(),
                    );
                }
            }
        }
        Ok((out, components))
    }

    /// The bytes of a buffer view, its stride and the size of one element in it.
    fn view_bytes(
        &self,
        view: &gltf::buffer::View,
        dims: Dimensions,
        csize: usize,
    ) -> Result<(&[u8], Option<usize>, usize), String> {
        let buffer = self.buffers.get(view.buffer().index()).ok_or("its buffer is missing")?;
        let end = view.offset().checked_add(view.length()).filter(|e| *e <= buffer.len()).ok_or_else(|| {
            format!(
                "buffer view {} (bytes {}..{}) runs past the end of buffer {} ({} bytes)",
                view.index(),
                view.offset(),
                view.offset().saturating_add(view.length()),
                view.buffer().index(),
                buffer.len()
            )
        })?;
        let elem = match dims {
            Dimensions::Mat2 | Dimensions::Mat3 | Dimensions::Mat4 => {
                let n = dims.multiplicity().isqrt();
                n * (n * csize).next_multiple_of(4)
            }
            _ => dims.multiplicity() * csize,
        };
        Ok((&buffer[view.offset()..end], view.stride(), elem))
    }
}

/// Byte offset of component `c` inside an element (matrix columns start on 4-byte
/// boundaries).
fn column_offset(dims: Dimensions, c: usize, csize: usize) -> usize {
    match dims {
        Dimensions::Mat2 | Dimensions::Mat3 | Dimensions::Mat4 => {
            let n = dims.multiplicity().isqrt();
            (c / n) * (n * csize).next_multiple_of(4) + (c % n) * csize
        }
        _ => c * csize,
    }
}

fn read_component(data: &[u8], at: usize, kind: DataType, normalized: bool) -> f64 {
    let b = |k: usize| data.get(at + k).copied().unwrap_or(0);
    match kind {
        DataType::I8 => {
            let v = b(0) as i8 as f64;
            if normalized { (v / 127.0).max(-1.0) } else { v }
        }
        DataType::U8 => {
            let v = b(0) as f64;
            if normalized { v / 255.0 } else { v }
        }
        DataType::I16 => {
            let v = i16::from_le_bytes([b(0), b(1)]) as f64;
            if normalized { (v / 32767.0).max(-1.0) } else { v }
        }
        DataType::U16 => {
            let v = u16::from_le_bytes([b(0), b(1)]) as f64;
            if normalized { v / 65535.0 } else { v }
        }
        DataType::U32 => u32::from_le_bytes([b(0), b(1), b(2), b(3)]) as f64,
        DataType::F32 => f32::from_le_bytes([b(0), b(1), b(2), b(3)]) as f64,
    }
}
