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
use glam::{DMat4, DQuat, DVec3, Quat, Vec3};
use std::sync::Arc;

/// A skeleton as a scene file gives it, joints in topological order (parents first).
///
/// # Invariants
/// `names`, `parents`, `rest` and `tips` have one entry per joint; `frames` holds
/// `frame_count * joints` transforms, `[frame][joint]`; parents precede their children.
pub(crate) struct NodeSkeleton {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    /// `world_from_node` at rest.
    pub rest: Vec<DMat4>,
    /// `world_from_node` on every frame.
    pub frames: Vec<DMat4>,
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
        self.frames.len() / self.names.len().max(1)
    }

    /// The clip in the BVH convention and the rebase that relates it to the file.
    ///
    /// The root always carries position channels; another joint does when its parent-local
    /// translation moves by more than 1e-5 of the skeleton's size during the clip (else its
    /// constant translation is its rest offset). Every joint gets three rotation channels in
    /// the order Z, X, Y (the common BVH order) for BVH output.
    pub fn to_clip(&self) -> Result<(Clip, Rebase), ModelError> {
        let n = self.joint_count();
        let frames = self.frame_count();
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
        // Parent-local rotations and translations in the BVH convention, per frame.
        let mut rotations = Vec::with_capacity(frames * n);
        let mut local_t = vec![DVec3::ZERO; frames * n];
        let mut model_r = vec![DQuat::IDENTITY; n];
        for f in 0..frames {
            let world = &self.frames[f * n..(f + 1) * n];
            for j in 0..n {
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
                local_t[f * n + j] = t;
            }
        }
        let mut joints = Vec::with_capacity(n);
        let mut translated = vec![false; n];
        for j in 0..n {
            let offset_rest = match self.parents[j] {
                None => rest[j].0,
                Some(pa) => rest[j].0 - rest[pa].0,
            };
            let first = local_t[j];
            let moves = (0..frames).any(|f| local_t[f * n + j].distance(first) > tolerance);
            translated[j] = self.parents[j].is_none() || moves;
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
                translations.push(local_t[f * n + j.0].as_vec3());
            }
        }
        let clip = Clip::new(skeleton, self.frame_time_secs, rotations, translations)?;
        let rebase = Rebase {
            bind_rotation: rest.iter().map(|(_, r, _)| to_f32(*r)).collect(),
            rest_scale: rest.iter().map(|(_, _, s)| *s as f32).collect(),
        };
        Ok((clip, rebase))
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
