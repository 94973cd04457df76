//! What the glTF and FBX readers share: a skeleton given as nodes with world transforms (a rest
//! pose and one transform per frame), turned into a [`Clip`] in the BVH convention.
//!
//! Glossary: `world_from_node` a node's full transform (translation, rotation, any scale) in
//! the scene's world space, which becomes the clip's model space; `bind_rotation` a joint's
//! world rotation at rest (node transforms without animation).
//!
//! A scene file puts a rest orientation on every joint (Blender: bone +Y toward the child), a
//! BVH file has none (every rest frame is aligned with the model axes). The clip keeps the BVH
//! convention, so that the cyclification core (mirroring by axis-aligned reflections, joint
//! ranges) sees a glTF or FBX character exactly as it sees the BVH it may have come from: each
//! joint's world rotation is re-based by its bind rotation (`model_from_joint =
//! world_rotation * bind_rotation^-1`), parent-local rotations and translations are taken from
//! those, and joint world positions are kept exactly. Scale is folded into the translations
//! (a scaled parent moves its children further), so positions stay exact under any scale.

use crate::model::{Channel, Clip, Joint, JointId, ModelError, Skeleton};
use crate::text::escaped;
use glam::{DMat4, DQuat, DVec3, Quat, Vec3};
use std::sync::Arc;

/// A skeleton as a scene file gives it, joints in topological order (parents first).
///
/// # Invariants
/// `names`, `parents`, `rest` and `tips` have one entry per joint; parents precede their
/// children. The frames' transforms are not held: [`NodeSkeleton::to_clip`] asks for them a
/// block at a time.
pub(crate) struct NodeSkeleton {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    /// `world_from_node` at rest.
    pub rest: Vec<DMat4>,
    pub frame_count: usize,
    pub frame_time_secs: f64,
    /// For a leaf joint, a point in world space at rest that its bone ends at (the mean of the
    /// farthest vertices it moves), which becomes its end site.
    pub tips: Vec<Option<DVec3>>,
}

/// How a read clip's joints relate to the file's nodes: kept to write the motion back into
/// the file's own node conventions and to bring its meshes into the clip's model space.
#[derive(Clone, Debug, PartialEq)]
pub struct Rebase {
    /// Per joint, its world rotation at rest in the file (`world_from_joint` at bind, scale
    /// removed).
    pub bind_rotation: Vec<Quat>,
    /// Per joint, its uniform world scale at rest (1 for unscaled files).
    pub rest_scale: Vec<f32>,
}

impl Rebase {
    /// `clip_joint_from_file_joint`: maps a vector in the file's joint frame (scaled) into the
    /// clip's joint frame; a file's inverse bind matrix becomes the clip's by this factor.
    pub fn file_joint_to_clip_joint(&self, joint: usize) -> glam::Mat4 {
        glam::Mat4::from_scale_rotation_translation(
            Vec3::splat(self.rest_scale[joint]),
            self.bind_rotation[joint],
            Vec3::ZERO,
        )
    }
}

/// The farthest a joint may be from the scene's origin, in the clip's units (metres for glTF
/// and FBX), as for BVH positions: beyond it the arithmetic downstream loses its precision
/// (and, squared, overflows), so such a file is refused.
pub const MAX_POSITION: f64 = 1_000_000.0;

/// Frames sampled at a time: the world transforms of one block are held, never the take's.
pub(crate) const SAMPLE_BLOCK: usize = 256;

/// The most joints a skeleton read from a scene file may have (a game character has tens to
/// a few hundred; a face rig may add several hundred more).
pub const MAX_SCENE_JOINTS: usize = 4096;

/// A skeleton or joint transform that cannot be part of a clip.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SceneError {
    #[error("the skeleton has {0} joints, more than the {MAX_SCENE_JOINTS} cyclify reads")]
    TooManyJoints(usize),
    #[error("joint '{}' ({}): {what}", escaped(joint), frame.map_or("rest pose".to_string(), |f| format!("frame {f}")))]
    Value { joint: String, frame: Option<usize>, what: String },
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Refuses a skeleton of more than [`MAX_SCENE_JOINTS`] joints (before anything is sampled).
pub(crate) fn check_joint_count(joints: usize) -> Result<(), SceneError> {
    if joints > MAX_SCENE_JOINTS { Err(SceneError::TooManyJoints(joints)) } else { Ok(()) }
}

/// Refuses a pose (`world_from_node` of each joint, named) that holds a transform
/// [`NodeSkeleton::to_clip`] would refuse.
pub(crate) fn check_pose(names: &[String], world: &[DMat4], frame: Option<usize>) -> Result<(), SceneError> {
    for (name, m) in names.iter().zip(world) {
        if let Some(what) = implausible(m) {
            return Err(SceneError::Value { joint: name.clone(), frame, what });
        }
    }
    Ok(())
}

/// Why `m` is not a joint transform a clip can hold, if it is not.
fn implausible(m: &DMat4) -> Option<String> {
    if !m.is_finite() {
        return Some(
            "its transform is not finite (a scale, rotation or translation, or their product, overflows)".into(),
        );
    }
    let p = m.w_axis.truncate();
    if p.abs().max_element() > MAX_POSITION {
        return Some(format!(
            "it lies {:.3e} units from the origin, beyond the {MAX_POSITION:.0} read (a scale or translation far too large)",
            p.length()
        ));
    }
    None
}

/// Rotation and uniform scale of a transform (the mean of its axis scales); the rotation of
/// a transform with a reflection is taken after flipping one axis.
fn rotation_scale(m: &DMat4) -> (DQuat, f64) {
    let (scale, rotation, _) = m.to_scale_rotation_translation();
    let s = (scale.x.abs() + scale.y.abs() + scale.z.abs()) / 3.0;
    let rotation = if rotation.is_finite() { rotation.normalize() } else { DQuat::IDENTITY };
    (rotation, if s.is_finite() && s > 0.0 { s } else { 1.0 })
}

fn to_f32(q: DQuat) -> Quat {
    Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
}

/// Makes a joint name safe to write into a BVH file (no whitespace runs, line breaks or
/// braces; cut to 1,000 bytes, so that with a suffix it stays within the BVH reader's
/// [`super::bvh::MAX_NAME_BYTES`]) and unique among `taken`.
pub(crate) fn joint_name(raw: Option<&str>, fallback: &str, taken: &mut std::collections::HashSet<String>) -> String {
    const KEPT_BYTES: usize = 1000;
    // Room for a `_k` suffix of any count of names.
    const _: () = assert!(KEPT_BYTES + 21 <= super::bvh::MAX_NAME_BYTES);
    let mut cleaned: String = raw
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join("_")
        .chars()
        .map(|c| if c == '{' || c == '}' || c.is_control() { '_' } else { c })
        .collect();
    if cleaned.len() > KEPT_BYTES {
        let cut = (0..=KEPT_BYTES).rev().find(|&i| cleaned.is_char_boundary(i)).unwrap_or(0);
        cleaned.truncate(cut);
    }
    let base = if cleaned.is_empty() { fallback.to_string() } else { cleaned };
    let mut name = base.clone();
    let mut k = 1;
    while !taken.insert(name.clone()) {
        k += 1;
        name = format!("{base}_{k}");
    }
    name
}

impl NodeSkeleton {
    pub fn joint_count(&self) -> usize {
        self.names.len()
    }

    pub fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// The clip in the BVH convention and the rebase that relates it to the file.
    /// `world(first, out)` fills `out` with `world_from_node` of frames `first..` (as many as
    /// `out` holds, `[frame][joint]`); at most [`SAMPLE_BLOCK`] frames are asked for at a time,
    /// so the take's transforms are never held.
    ///
    /// The root always carries position channels; another joint does when its parent-local
    /// translation moves by more than 1e-5 of the skeleton's size during the clip (else its
    /// constant translation is its rest offset). Every joint gets three rotation channels in
    /// the order Z, X, Y (the common BVH order) for BVH output. A transform that is not finite
    /// or lies beyond [`MAX_POSITION`] is an error naming its joint and frame.
    pub fn to_clip(&self, world: &mut dyn FnMut(usize, &mut [DMat4])) -> Result<(Clip, Rebase), SceneError> {
        let n = self.joint_count();
        check_joint_count(n)?;
        let frames = self.frame_count();
        let bad = |j: usize, frame: Option<usize>, what: String| SceneError::Value {
            joint: self.names[j].clone(),
            frame,
            what,
        };
        for (j, m) in self.rest.iter().enumerate() {
            if let Some(what) = implausible(m) {
                return Err(bad(j, None, what));
            }
        }
        let rest: Vec<(DVec3, DQuat, f64)> = self
            .rest
            .iter()
            .map(|m| {
                let (r, s) = rotation_scale(m);
                (m.w_axis.truncate(), r, s)
            })
            .collect();
        let size = {
            let (lo, hi) = rest
                .iter()
                .fold((DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)), |(lo, hi), (p, _, _)| (lo.min(*p), hi.max(*p)));
            (hi - lo).length().max(1e-9)
        };
        let tolerance = 1e-5 * size;
        // Parent-local rotations and translations in the BVH convention, per frame; whether
        // each joint's translation leaves its first frame's is tracked as they come.
        let mut rotations = Vec::with_capacity(frames * n);
        let mut local_t: Vec<Vec3> = Vec::with_capacity(frames * n);
        let mut first_t = vec![DVec3::ZERO; n];
        let mut moves = vec![false; n];
        let mut model_r = vec![DQuat::IDENTITY; n];
        let mut block = vec![DMat4::IDENTITY; SAMPLE_BLOCK.min(frames.max(1)) * n];
        let mut start = 0;
        while start < frames {
            let count = SAMPLE_BLOCK.min(frames - start);
            let block = &mut block[..count * n];
            world(start, block);
            for (k, world) in block.chunks_exact(n.max(1)).enumerate() {
                let f = start + k;
                for j in 0..n {
                    if let Some(what) = implausible(&world[j]) {
                        return Err(bad(j, Some(f), what));
                    }
                    let (r, _) = rotation_scale(&world[j]);
                    let m = (r * rest[j].1.inverse()).normalize();
                    let p = world[j].w_axis.truncate();
                    let (local_r, t) = match self.parents[j] {
                        None => (m, p),
                        Some(pa) => {
                            let inv = model_r[pa].inverse();
                            (inv * m, inv * (p - world[pa].w_axis.truncate()))
                        }
                    };
                    model_r[j] = m;
                    rotations.push(to_f32(local_r.normalize()));
                    if f == 0 {
                        first_t[j] = t;
                    } else if !moves[j] && t.distance(first_t[j]) > tolerance {
                        moves[j] = true;
                    }
                    local_t.push(t.as_vec3());
                }
            }
            start += count;
        }
        let mut joints = Vec::with_capacity(n);
        let mut translated = vec![false; n];
        for j in 0..n {
            let offset_rest = match self.parents[j] {
                None => rest[j].0,
                Some(pa) => rest[j].0 - rest[pa].0,
            };
            let first = first_t[j];
            translated[j] = self.parents[j].is_none() || moves[j];
            // A joint whose translation is constant but differs from its rest keeps the value
            // it actually has, so that positions stay exact.
            let offset = if translated[j] || frames == 0 { offset_rest } else { first };
            // An offset within rounding of zero is zero (a BVH joint that sits on its parent, such
            // as CMU's hip joints, comes back from a scene file a few millionths off).
            let offset = if offset.length() <= tolerance { DVec3::ZERO } else { offset };
            let mut channels = Vec::with_capacity(6);
            if translated[j] {
                channels.extend([Channel::Xposition, Channel::Yposition, Channel::Zposition]);
            }
            channels.extend([Channel::Zrotation, Channel::Xrotation, Channel::Yrotation]);
            let is_leaf = !self.parents.contains(&Some(j));
            // Blender gives a zero-length leaf bone (an end site at the joint itself) the
            // direction and length of its parent's bone (plus a millimetre); such a tip says
            // nothing about where the body ends.
            let repeats_parent = |tip: DVec3| {
                self.parents[j].is_some_and(|pa| {
                    let bone = rest[j].0 - rest[pa].0;
                    (tip - rest[j].0).distance(bone) <= 1e-3 * bone.length() + 1.1e-3
                })
            };
            let end_site =
                self.tips[j].filter(|tip| is_leaf && !repeats_parent(*tip)).map(|tip| (tip - rest[j].0).as_vec3());
            joints.push(Joint {
                name: self.names[j].clone(),
                parent: self.parents[j].map(JointId),
                offset: offset.as_vec3(),
                channels,
                end_site,
            });
        }
        let skeleton = Arc::new(Skeleton::new(joints)?);
        let mut translations = Vec::with_capacity(frames * skeleton.translated_joints().len());
        for f in 0..frames {
            for j in skeleton.translated_joints() {
                translations.push(local_t[f * n + j.0]);
            }
        }
        drop(local_t);
        let clip = Clip::new(skeleton, self.frame_time_secs, rotations, translations)?;
        let rebase = Rebase {
            bind_rotation: rest.iter().map(|(_, r, _)| to_f32(*r)).collect(),
            rest_scale: rest.iter().map(|(_, _, s)| *s as f32).collect(),
        };
        Ok((clip, rebase))
    }
}

/// A hierarchy of nodes given by their parents, checked to hold no cycle. Every walk over it is
/// iterative and linear in the number of nodes, whatever their depth.
pub(crate) struct Forest {
    pub parent: Vec<Option<usize>>,
    pub children: Vec<Vec<usize>>,
    /// Steps from the node up to its tree's root.
    pub depth: Vec<usize>,
}

impl Forest {
    /// The forest of `parent` with each node's `children` in the file's order (the same
    /// relation), or the first node that lies on (or below) a cycle.
    pub fn new(parent: Vec<Option<usize>>, children: Vec<Vec<usize>>) -> Result<Forest, usize> {
        let count = parent.len();
        // Depths from the roots down; with one parent per node, a node no root reaches lies on
        // (or below) a cycle.
        let mut depth = vec![usize::MAX; count];
        let mut stack: Vec<usize> = (0..count).filter(|&n| parent[n].is_none()).collect();
        for &r in &stack {
            depth[r] = 0;
        }
        while let Some(n) = stack.pop() {
            for &c in &children[n] {
                depth[c] = depth[n] + 1;
                stack.push(c);
            }
        }
        match depth.iter().position(|d| *d == usize::MAX) {
            Some(n) => Err(n),
            None => Ok(Forest { parent, children, depth }),
        }
    }

    /// Parents from the nearest up.
    pub fn ancestors(&self, n: usize) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.depth[n]);
        let mut at = self.parent[n];
        while let Some(p) = at {
            out.push(p);
            at = self.parent[p];
        }
        out
    }

    /// The deepest node that is an ancestor of (or equal to) every node given; `None` when
    /// there is none or they lie in separate trees. Each node is walked over at most once.
    pub fn common_ancestor(&self, mut nodes: impl Iterator<Item = usize>) -> Option<usize> {
        let first = nodes.next()?;
        // Each walked node remembers the depth at which its way up meets the first node's
        // path to its root (the path's own nodes their own depth).
        let mut meets = vec![usize::MAX; self.parent.len()];
        let mut at = Some(first);
        while let Some(n) = at {
            meets[n] = self.depth[n];
            at = self.parent[n];
        }
        let mut deepest = self.depth[first];
        let mut walked = Vec::new();
        for n in nodes {
            walked.clear();
            let mut at = Some(n);
            let joined = loop {
                match at {
                    Some(x) if meets[x] != usize::MAX => break meets[x],
                    Some(x) => {
                        walked.push(x);
                        at = self.parent[x];
                    }
                    None => return None,
                }
            };
            for &x in &walked {
                meets[x] = joined;
            }
            deepest = deepest.min(joined);
        }
        let mut at = first;
        while self.depth[at] > deepest {
            at = self.parent[at]?;
        }
        Some(at)
    }

    /// The given nodes and their ancestors up to and including `root` (an ancestor of each).
    /// Each node is walked over at most once.
    pub fn paths_up_to(&self, nodes: impl Iterator<Item = usize>, root: usize) -> std::collections::HashSet<usize> {
        let mut out = std::collections::HashSet::from([root]);
        for n in nodes {
            let mut at = Some(n);
            while let Some(x) = at {
                if !out.insert(x) {
                    break;
                }
                at = self.parent[x];
            }
        }
        out
    }

    /// `root` and the nodes below it that `keep` accepts (with all their kept ancestors),
    /// depth first, parents before children.
    pub fn subtree(&self, root: usize, keep: &dyn Fn(usize) -> bool) -> Vec<usize> {
        let mut out = vec![root];
        let mut stack: Vec<usize> = self.children[root].iter().rev().copied().collect();
        while let Some(n) = stack.pop() {
            if !keep(n) {
                continue;
            }
            out.push(n);
            stack.extend(self.children[n].iter().rev().copied());
        }
        out
    }
}

/// The key interval of a set of sorted key times: the span divided by the number of median
/// gaps that fit in it (precise to the times' rounding over the whole span), snapped to a
/// whole number of frames per second when that moves the last key by no more than 32-bit
/// float rounding of the times could (Blender writes `k / 120` that way); `None` with fewer
/// than two distinct keys.
pub(crate) fn key_interval(times: &[f64], snap: bool) -> Option<f64> {
    let mut gaps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 1e-9).collect();
    if gaps.is_empty() {
        return None;
    }
    gaps.sort_by(f64::total_cmp);
    let median = gaps[gaps.len() / 2];
    let span = times[times.len() - 1] - times[0];
    let steps = (span / median).round().max(1.0);
    let dt = span / steps;
    let whole = (1.0 / dt).round();
    let rounding = 4.0 * f64::from(f32::EPSILON) * times[0].abs().max(times[times.len() - 1].abs());
    if snap && whole >= 1.0 && (steps * dt - steps / whole).abs() <= rounding { Some(1.0 / whole) } else { Some(dt) }
}

/// The mean of the vertices farthest from `joint_p` (within 1% of the farthest distance):
/// for a box around a bone, the bone's far end; for a character, the top of the head or the
/// tip of a toe.
pub(crate) fn tip_of(joint_p: DVec3, vertices: &[DVec3]) -> Option<DVec3> {
    let far = vertices.iter().map(|v| v.distance(joint_p)).fold(0.0, f64::max);
    if far <= 0.0 || !far.is_finite() {
        return None;
    }
    let (sum, count) = vertices
        .iter()
        .filter(|v| v.distance(joint_p) >= 0.99 * far)
        .fold((DVec3::ZERO, 0usize), |(s, c), v| (s + *v, c + 1));
    (count > 0).then(|| sum / count as f64)
}

/// Leaf tips from skinned vertices: per joint, the bind-pose world positions of the vertices
/// whose largest weight is on that joint.
pub(crate) fn leaf_tips(rest: &[DMat4], per_joint: &[Vec<DVec3>]) -> Vec<Option<DVec3>> {
    rest.iter().zip(per_joint).map(|(m, vs)| tip_of(m.w_axis.truncate(), vs)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_names_are_cut_to_what_a_bvh_file_can_hold() {
        let mut taken = std::collections::HashSet::new();
        let long = "é".repeat(1500);
        let a = joint_name(Some(&long), "joint", &mut taken);
        let b = joint_name(Some(&long), "joint", &mut taken);
        assert!(a.len() <= 1000 && a.chars().all(|c| c == 'é'), "{} bytes", a.len());
        assert_eq!(b, format!("{a}_2"));
        assert!(b.len() <= super::super::bvh::MAX_NAME_BYTES);
        assert_eq!(joint_name(Some("Left Arm {x}"), "joint", &mut taken), "Left_Arm__x_");
    }
}
