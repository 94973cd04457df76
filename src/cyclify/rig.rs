//! What the operations need to know about a skeleton beyond its hierarchy: which joint carries
//! the trajectory, which way is up and forward, how tall the body is, and how each joint's
//! frame maps onto its mirror image.
//!
//! The root's ancestors are taken to be static (true of every common BVH convention: either the
//! root is joint 0, or joint 0 is a fixed `joint_Root` above it), so the root's parent frame is
//! the model frame.

use crate::kinematics::{Body, BodyError, FootChoice, forward_kinematics};
use crate::model::{Clip, JointId, Skeleton};
use glam::{Mat3, Quat, Vec3, Vec3A};

/// Per-skeleton facts used by every operation.
///
/// # Invariants
/// `up` and `reference_forward` are orthogonal unit vectors; `reflect` holds one improper
/// orthogonal matrix per joint with `reflect[m(j)] = reflect[j]^T`.
#[derive(Clone, Debug)]
pub struct Rig {
    pub body: Body,
    /// The joint whose translation is the trajectory (the deepest translated joint at or above
    /// the pelvis).
    pub root: JointId,
    pub up: Vec3,
    /// The ground direction at yaw 0.
    pub reference_forward: Vec3,
    /// The left-right hip axis in the root's own frame, from the rest offsets.
    pub rest_lateral: Vec3,
    /// For each joint, the reflection `K_j` that carries its children's rest offsets onto those
    /// of its mirror joint (fitted to the rest offsets; the joint's own lateral reflection for
    /// central joints).
    pub reflect: Vec<Mat3>,
    /// The root and its descendants: the joints that move with the body (joints above the
    /// root are static and left out of every pose measure).
    pub body_joints: Vec<JointId>,
    /// The left and right hand (or wrist), by name, else the ends of the two longest paired
    /// chains outside the legs; a four-legged rig's fore feet (its other limb ends); `None`
    /// for a skeleton without arms.
    pub hands: Option<(JointId, JointId)>,
}

impl Rig {
    /// Measures a clip's rig (feet as chosen).
    pub fn new(clip: &Clip, feet: &FootChoice) -> Result<Rig, BodyError> {
        Rig::with_poses(clip, &forward_kinematics(clip), feet)
    }

    /// [`Rig::new`] with the clip's forward kinematics already computed.
    pub fn with_poses(clip: &Clip, poses: &crate::kinematics::ModelPoses, feet: &FootChoice) -> Result<Rig, BodyError> {
        let body = Body::measure(clip, poses, feet)?;
        let sk = clip.skeleton();
        let root = sk.ancestors(body.pelvis).find(|j| sk.translation_slot(*j).is_some()).unwrap_or(JointId(0));
        let up = body.up;
        let reference_forward = any_perpendicular(up);
        let rest_in_root =
            |j: JointId| -> Vec3 { sk.ancestors(j).take_while(|a| *a != root).map(|a| sk.joint(a).offset).sum() };
        let mut rest_lateral = rest_in_root(body.hips.0) - rest_in_root(body.hips.1);
        if rest_lateral.length() < 1e-6 {
            rest_lateral = rest_in_root(body.feet.left) - rest_in_root(body.feet.right);
        }
        let rest_lateral = rest_lateral.normalize_or(Vec3::X);
        let reflect = fit_reflections(clip, rest_lateral);
        let body_joints = (0..sk.len()).map(JointId).filter(|j| sk.ancestors(*j).any(|a| a == root)).collect();
        let hands = find_hands(sk, &body);
        Ok(Rig { body, root, up, reference_forward, rest_lateral, reflect, body_joints, hands })
    }

    /// Heading yaw (radians about `up`, from `reference_forward`) of a facing direction.
    pub fn yaw_of(&self, facing: Vec3) -> f32 {
        let side = self.up.cross(self.reference_forward);
        facing.dot(side).atan2(facing.dot(self.reference_forward))
    }

    /// The rotation by `yaw` about up.
    pub fn yaw_rotation(&self, yaw: f32) -> Quat {
        Quat::from_axis_angle(self.up, yaw)
    }

    /// The heading of a root rotation: the yaw of its facing (as `yaw_of(facing(q))`) and the
    /// rotation about up by that yaw (as `yaw_rotation`), from half-angle formulas rather than
    /// a sine and cosine.
    pub fn heading(&self, root_rotation: Quat) -> (f32, Quat) {
        let (c, s, rotation) = self.heading_parts(root_rotation);
        (s.atan2(c), rotation)
    }

    /// The heading rotation of a root rotation alone (as `heading(q).1`, without the yaw
    /// angle's arctangent).
    pub fn heading_rotation(&self, root_rotation: Quat) -> Quat {
        self.heading_parts(root_rotation).2
    }

    /// The facing's components along `reference_forward` and its left (`c`, `s`, both scaled
    /// by the facing's length) and the heading rotation.
    fn heading_parts(&self, root_rotation: Quat) -> (f32, f32, Quat) {
        // The facing direction, not normalised: its length `len` scales both (c, s) below.
        let facing = self.facing_unnormalised(root_rotation);
        let len = facing.length();
        let (c, s, len) = if len > 1e-12 && len.is_finite() {
            (facing.dot(self.reference_forward), self.reference_forward.cross(facing).dot(self.up), len)
        } else {
            (1.0, 0.0, 1.0)
        };
        // (cos, sin) of half the yaw is proportional to (len + c, s) and to (s, len - c); the
        // first is well conditioned for |yaw| <= pi/2, the second beyond. The scalar part is
        // kept non-negative, as `yaw_rotation` gives it for yaws in [-pi, pi].
        let (hc, hs) = if c >= 0.0 { (len + c, s) } else { (s, len - c) };
        let norm = (hc * hc + hs * hs).sqrt().recip();
        let (hc, hs) = if hc < 0.0 { (-hc * norm, -hs * norm) } else { (hc * norm, hs * norm) };
        (c, s, Quat::from_xyzw(self.up.x * hs, self.up.y * hs, self.up.z * hs, hc))
    }

    /// Pose features (as [`Rig::features_of`]) of model-space positions whose root joint has
    /// local rotation `root_rotation` and position `root_position`.
    pub fn features_at(&self, positions: &[Vec3], root_rotation: Quat, root_position: Vec3) -> Vec<Vec3> {
        let mut out = Vec::with_capacity(self.body_joints.len());
        self.features_into(positions, root_rotation, root_position, &mut out);
        out
    }

    /// [`Rig::features_at`] appended to `out`, as `Vec3` or as `Vec3A` (the same values).
    pub fn features_into<T: From<Vec3A>>(
        &self,
        positions: &[Vec3],
        root_rotation: Quat,
        root_position: Vec3,
        out: &mut Vec<T>,
    ) {
        let scale = self.body.height.recip();
        // In SIMD registers: the same products and sums, lane by lane.
        let turn = glam::Mat3A::from_quat(self.heading_rotation(root_rotation).inverse()) * scale;
        let ground = Vec3A::from(self.ground(root_position));
        out.extend(self.body_joints.iter().map(|j| T::from(turn * (Vec3A::from(positions[j.0]) - ground))));
    }

    /// The facing direction of a root rotation: `cross(lateral, up)` in the ground plane.
    pub fn facing(&self, root_rotation: Quat) -> Vec3 {
        self.facing_unnormalised(root_rotation).normalize_or(self.reference_forward)
    }

    fn facing_unnormalised(&self, root_rotation: Quat) -> Vec3 {
        let lateral = crate::math::rotate(root_rotation, self.rest_lateral);
        (lateral - self.up * lateral.dot(self.up)).cross(self.up)
    }

    /// Pose features of model-space joint positions: the body joints relative to the root's
    /// ground position, turned to heading zero, in body heights.
    pub fn features_of(&self, positions: &[Vec3], root: &super::RootPose) -> Vec<Vec3> {
        let inv = self.yaw_rotation(root.yaw).inverse();
        self.body_joints.iter().map(|j| inv * (positions[j.0] - root.ground) / self.body.height).collect()
    }

    /// Ground-plane part of a vector.
    pub fn ground(&self, v: Vec3) -> Vec3 {
        v - self.up * v.dot(self.up)
    }
}

const LEFT_HANDS: &[&str] = &["lefthand", "handl", "lhand", "leftwrist", "wristl", "lwrist"];
const RIGHT_HANDS: &[&str] = &["righthand", "handr", "rhand", "rightwrist", "wristr", "rwrist"];

/// The hands by name (the common conventions, namespaces ignored), else the ends of the two
/// longest mirrored chains that are neither legs nor the head.
fn find_hands(sk: &Skeleton, body: &Body) -> Option<(JointId, JointId)> {
    if let Some(fore) = body.fore {
        return Some((fore.feet.left, fore.feet.right));
    }
    let names: Vec<String> = sk
        .joints()
        .iter()
        .map(|j| {
            crate::model::skeleton_base_name(&j.name)
                .chars()
                .filter(|c| c.is_ascii_alphanumeric())
                .map(|c| c.to_ascii_lowercase())
                .collect()
        })
        .collect();
    let by_list = |list: &[&str]| list.iter().find_map(|want| names.iter().position(|n| n == want)).map(JointId);
    if let (Some(l), Some(r)) = (by_list(LEFT_HANDS), by_list(RIGHT_HANDS)) {
        return Some((l, r));
    }
    let in_leg = |j: JointId| sk.ancestors(j).any(|a| a == body.hips.0 || a == body.hips.1);
    let in_head = |j: JointId| body.head.is_some_and(|h| sk.ancestors(j).any(|a| a == h));
    (0..sk.len())
        .map(JointId)
        .filter(|&j| sk.children(j).is_empty() && sk.mirror_of(j) != j && !in_leg(j) && !in_head(j))
        .filter(|&j| sk.ancestors(j).any(|a| a == body.pelvis))
        .max_by(|a, b| {
            sk.chain_length(*a, body.pelvis).total_cmp(&sk.chain_length(*b, body.pelvis)).then(b.0.cmp(&a.0))
        })
        .map(|j| {
            let m = sk.mirror_of(j);
            // Which of the pair is left: the one on the +lateral side is not known here, so
            // the pair is ordered like the feet (the left foot's side of the pelvis at rest).
            let side = |x: JointId| {
                let rest = |k: JointId| -> Vec3 { sk.ancestors(k).map(|a| sk.joint(a).offset).sum() };
                (rest(x) - rest(body.pelvis)).dot(rest(body.feet.left) - rest(body.feet.right))
            };
            if side(j) >= side(m) { (j, m) } else { (m, j) }
        })
}

/// The clip with the root's ancestors held at their first frame and their motion carried by
/// the root instead (the same model-space poses), when any of them moves; `None` when they are
/// static already, as every operation takes them to be. Some exporters put the travel on a
/// `joint_Root` above the hips.
pub fn fold_moving_ancestors(clip: &Clip, root: JointId) -> Option<Clip> {
    let sk = clip.skeleton();
    let ancestors: Vec<JointId> = sk.ancestors(root).skip(1).collect();
    let frames = clip.frame_count();
    let moves = ancestors.iter().any(|&a| {
        (1..frames).any(|f| {
            crate::math::angle_between(clip.rotation(f, a), clip.rotation(0, a)) > 1e-5
                || clip.translation(f, a).distance(clip.translation(0, a))
                    > 1e-5 * (1.0 + clip.translation(0, a).length())
        })
    });
    let parent = sk.parent(root).filter(|_| moves)?;
    let slot = sk.translation_slot(root)?;
    let poses = forward_kinematics(clip);
    let (p0, q0) = (poses.position(0, parent), poses.rotation(0, parent));
    let q0_inv = q0.inverse();
    let mut rotations = clip.rotations().to_vec();
    let mut translations = clip.translations().to_vec();
    let (joints, slots) = (sk.len(), sk.translated_joints().len());
    for f in 0..frames {
        let (pf, qf) = (poses.position(f, parent), poses.rotation(f, parent));
        for &a in &ancestors {
            rotations[f * joints + a.0] = clip.rotation(0, a);
            if let Some(s) = sk.translation_slot(a) {
                translations[f * slots + s] = clip.translation(0, a);
            }
        }
        let (t, r) = (clip.translation(f, root), clip.rotation(f, root));
        translations[f * slots + slot] = q0_inv * (pf + qf * t - p0);
        rotations[f * joints + root.0] = (q0_inv * qf * r).normalize();
    }
    Clip::new(clip.skeleton_arc().clone(), clip.frame_time_secs(), rotations, translations).ok()
}

fn any_perpendicular(up: Vec3) -> Vec3 {
    // For the usual Y-up files this is +Z, the direction BVH characters face at rest.
    let candidate = if up.z.abs() < 0.9 { Vec3::Z } else { Vec3::X };
    (candidate - up * candidate.dot(up)).normalize()
}

/// Reflection across the plane with unit normal `n`.
pub fn reflection(n: Vec3) -> Mat3 {
    Mat3::IDENTITY - 2.0 * outer(n, n)
}

fn outer(a: Vec3, b: Vec3) -> Mat3 {
    Mat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Child offsets of a joint, paired with those of its mirror (children matched through the
/// left/right map); the end site counts as a child.
fn offset_pairs(sk: &Skeleton, j: JointId) -> Vec<(Vec3, Vec3)> {
    let m = sk.mirror_of(j);
    let mut pairs: Vec<(Vec3, Vec3)> = sk
        .children(j)
        .iter()
        .filter_map(|&c| {
            let mc = sk.mirror_of(c);
            (sk.parent(mc) == Some(m)).then(|| (sk.joint(c).offset, sk.joint(mc).offset))
        })
        .collect();
    if let (Some(a), Some(b)) = (sk.joint(j).end_site, sk.joint(m).end_site) {
        pairs.push((a, b));
    }
    pairs.retain(|(a, b)| a.length() > 1e-6 && b.length() > 1e-6);
    pairs
}

/// The 24 improper signed permutation matrices (reflections and rotoreflections that map model
/// axes onto model axes).
fn improper_axis_maps() -> Vec<Mat3> {
    let mut out = Vec::new();
    let perms = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    for p in perms {
        for signs in 0..8u8 {
            let col = |k: usize| {
                let mut v = Vec3::ZERO;
                v[p[k]] = if signs & (1 << k) != 0 { -1.0 } else { 1.0 };
                v
            };
            let m = Mat3::from_cols(col(0), col(1), col(2));
            if m.determinant() < 0.0 {
                out.push(m);
            }
        }
    }
    out
}

/// Chooses, parents first, each joint's reflection `K_j`. Candidates are the axis-aligned
/// improper maps that carry the joint's child offsets onto its mirror's (within 10% of their
/// length), and the least-squares fit; among them the one whose mirrored motion
/// `K_p^T L_m(j) K_j` stays closest to the joint's own motion `L_j` wins (a wrong choice
/// differs by a half turn, far more than any motion is asymmetric). Central joints get
/// reflections (involutions), pairs get `K` and `K^T`, so mirroring twice is the identity.
fn fit_reflections(clip: &Clip, rest_lateral: Vec3) -> Vec<Mat3> {
    let sk = clip.skeleton();
    let default = reflection(rest_lateral);
    let axis_maps = improper_axis_maps();
    let frames: Vec<usize> = (0..clip.frame_count()).step_by((clip.frame_count() / 40).max(1)).collect();
    let mut out = vec![default; sk.len()];
    for j in 0..sk.len() {
        let id = JointId(j);
        let m = sk.mirror_of(id);
        if m.0 < j {
            continue; // set from its pair
        }
        let pairs = offset_pairs(sk, id);
        let parent_k = sk.parent(id).map_or(default, |p| out[p.0]);
        let fits = |k: &Mat3| pairs.iter().all(|(a, b)| (*k * *a - *b).length() <= 0.1 * b.length().max(a.length()));
        let mut candidates: Vec<Mat3> = Vec::new();
        if m == id {
            let mut n = Vec3::ZERO;
            for &c in sk.children(id) {
                let mc = sk.mirror_of(c);
                if mc.0 > c.0 {
                    n += sk.joint(c).offset - sk.joint(mc).offset;
                }
            }
            if n.length() > 1e-6 {
                candidates.push(reflection(n.normalize()));
            }
            candidates.extend([Vec3::X, Vec3::Y, Vec3::Z].map(reflection).into_iter().filter(|k| fits(k)));
            if candidates.is_empty() {
                candidates.push(parent_k);
            }
        } else {
            candidates.push(fit_improper(&pairs, parent_k));
            candidates.extend(axis_maps.iter().copied().filter(|k| fits(k)));
        }
        // How far the mirrored motion of the pair's partner lies from this joint's own.
        let cost = |k: &Mat3| -> f32 {
            frames
                .iter()
                .map(|&f| {
                    let own = Mat3::from_quat(clip.rotation(f, id));
                    let mirrored = parent_k.transpose() * Mat3::from_quat(clip.rotation(f, m)) * *k;
                    let r = Quat::from_mat3(&(own.transpose() * mirrored)).normalize();
                    2.0 * r.xyz().length().atan2(r.w.abs())
                })
                .sum::<f32>()
        };
        let best = if candidates.len() == 1 || sk.parent(id).is_none() {
            candidates[0]
        } else {
            candidates.iter().copied().min_by(|a, b| cost(a).total_cmp(&cost(b))).unwrap_or(default)
        };
        out[j] = best;
        out[m.0] = best.transpose();
    }
    out
}

/// The improper orthogonal `K = R * default` that best carries each `a` onto its `b`, with
/// `R` the rotation nearest identity that does so (Horn's quaternion method, solved by power
/// iteration, with a pull towards identity that fixes the twist about a single bone).
fn fit_improper(pairs: &[(Vec3, Vec3)], default: Mat3) -> Mat3 {
    if pairs.is_empty() {
        return default;
    }
    // Cross-covariance of (default * a) against b, normalised per pair.
    let mut s = [[0f64; 3]; 3];
    for (a, b) in pairs {
        let a = (default * *a).normalize();
        let b = b.normalize();
        let (a, b) = (a.to_array(), b.to_array());
        for r in 0..3 {
            for c in 0..3 {
                s[r][c] += (a[r] * b[c]) as f64;
            }
        }
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let shift = 4.0 + pairs.len() as f64;
    let iterate = |mut v: [f64; 4]| -> Mat3 {
        for _ in 0..200 {
            let mut next = [0f64; 4];
            for r in 0..4 {
                next[r] = shift * v[r] + (0..4).map(|c| n[r][c] * v[c]).sum::<f64>();
            }
            let len = next.iter().map(|x| x * x).sum::<f64>().sqrt();
            v = next.map(|x| x / len);
        }
        let q = Quat::from_xyzw(v[1] as f32, v[2] as f32, v[3] as f32, v[0] as f32).normalize();
        Mat3::from_quat(q) * default
    };
    let error = |k: &Mat3| pairs.iter().map(|(a, b)| (*k * a.normalize() - b.normalize()).length()).sum::<f32>();
    // From the identity (w = 1) the iteration ends at the solution nearest it when the best fit
    // is not unique (a twist about a single bone). A half-turn solution has no identity
    // component to grow from, so when that start fails, start again from a mixed vector.
    let from_identity = iterate([1.0, 0.0, 0.0, 0.0]);
    if error(&from_identity) < 1e-3 * pairs.len() as f32 {
        return from_identity;
    }
    let mixed = iterate([0.97, 0.14, 0.14, 0.14]);
    if error(&mixed) < error(&from_identity) { mixed } else { from_identity }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn improper_fit_maps_offsets() {
        let d = reflection(Vec3::X);
        // Bones that point +X on the left and -X on the right (a Maya-style arm).
        let k = fit_improper(&[(Vec3::new(24.0, 0.0, 0.0), Vec3::new(-24.0, 0.0, 0.0))], reflection(Vec3::Z));
        assert!((k * Vec3::new(24.0, 0.0, 0.0) - Vec3::new(-24.0, 0.0, 0.0)).length() < 1e-3);
        assert!(k.determinant() < 0.0);
        // Offsets already mirror images under the default: the default is kept.
        let k = fit_improper(&[(Vec3::new(1.0, -2.0, 0.5), Vec3::new(-1.0, -2.0, 0.5))], d);
        assert!((k - d).abs_diff_eq(Mat3::ZERO, 1e-4) || (k.col(0) - d.col(0)).length() < 1e-3);
    }
}
