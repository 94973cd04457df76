//! Seam figures (spec section 6), computable for any loop. All are unit-free and computed on
//! pose features: model-space joint positions relative to the root's ground position, turned
//! to a common heading (so a loop's travel and turning do not count as pose change).

use super::Rig;
use super::ops::Piece;
use super::root::RootPose;
use crate::events::detect_contacts;
use crate::kinematics::forward_kinematics;
use crate::math::{percentile, to_scaled_axis};
use crate::model::{Clip, JointId};
use glam::Vec3;

/// The figures of one loop against the original cycle it was made from.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SeamFigures {
    /// Pose change across the seam (last frame to the first) over the median pose change
    /// between consecutive frames inside the loop. About 1 for a perfect loop.
    pub step_ratio: f32,
    /// The larger of the two second differences that straddle the seam over the 95th percentile
    /// of second differences inside the loop. About 1 or below for a perfect loop.
    pub accel_ratio: f32,
    /// `step_ratio` of the worst single joint (joints that barely move are measured against
    /// a tenth of the whole pose's median step, not their own).
    pub max_joint_step_ratio: f32,
    /// Mean distance from the loop to the original cycle at the same phase, percent of body
    /// height.
    pub deviation: f32,
    /// Mean horizontal foot speed while a foot is in contact, body heights per second: the
    /// loop played twice (so the seam is inside), and the original cycle.
    pub foot_skate: f32,
    pub foot_skate_original: f32,
    /// Fraction of rotation channels whose range over the loop stays within the original
    /// cycle's range widened by 5 degrees, and the largest excess in degrees.
    pub joint_range_ok: f32,
    pub joint_range_excess_deg: f32,
    /// Displacement (body heights, in the loop's start heading frame) and heading change
    /// (degrees) per loop.
    pub loop_delta_distance: f32,
    pub loop_delta_yaw_deg: f32,
}

impl SeamFigures {
    /// The gait quality bar: `step_ratio` at most 1.3, `accel_ratio` at most 1.5, `deviation`
    /// at most 3% of body height and `foot_skate` at most 1.25 times the original's.
    pub fn meets_gait_bar(&self) -> bool {
        self.step_ratio <= 1.3
            && self.accel_ratio <= 1.5
            && self.deviation <= 3.0
            && self.foot_skate <= 1.25 * self.foot_skate_original
    }

    /// The figures in declaration order (step, accel, max joint step, deviation, skate,
    /// original skate, joint range ok, joint range excess, loop distance, loop yaw): the
    /// columns of `cyclify report --csv`.
    pub fn values(&self) -> [f32; 10] {
        [
            self.step_ratio,
            self.accel_ratio,
            self.max_joint_step_ratio,
            self.deviation,
            self.foot_skate,
            self.foot_skate_original,
            self.joint_range_ok,
            self.joint_range_excess_deg,
            self.loop_delta_distance,
            self.loop_delta_yaw_deg,
        ]
    }
}

/// Pose features of every frame: `[frame][joint]` positions in the heading frame, relative to
/// the root's ground position, in body heights.
pub fn features(rig: &Rig, clip: &Clip) -> Vec<Vec<Vec3>> {
    features_with(rig, clip, &forward_kinematics(clip))
}

/// [`features`] from poses already computed.
pub fn features_with(rig: &Rig, clip: &Clip, poses: &crate::kinematics::ModelPoses) -> Vec<Vec<Vec3>> {
    (0..clip.frame_count())
        .map(|f| rig.features_of(poses.frame_positions(f), &RootPose::of_frame(rig, clip, f)))
        .collect()
}

fn pose_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    (a.iter().zip(b).map(|(x, y)| x.distance_squared(*y)).sum::<f32>() / a.len() as f32).sqrt()
}

/// Seam figures of `looped` against `original` (the raw cycle cut from the capture, the same
/// span of time).
pub fn seam_figures(rig: &Rig, looped: &Piece, original: &Piece) -> SeamFigures {
    seam_figures_against(rig, looped, &Reference::new(rig, original))
}

/// What the figures compare a loop with, computed once for many loops of the same cycle.
#[derive(Clone, Debug)]
pub struct Reference {
    pub piece: Piece,
    features: Vec<Vec<Vec3>>,
    skate: f32,
}

impl Reference {
    pub fn new(rig: &Rig, original: &Piece) -> Reference {
        Reference {
            features: features(rig, &original.clip),
            skate: foot_skate(rig, original, 1),
            piece: original.clone(),
        }
    }
}

/// [`seam_figures`] against a prepared reference.
pub fn seam_figures_against(rig: &Rig, looped: &Piece, reference: &Reference) -> SeamFigures {
    let original = &reference.piece;
    let fa = features(rig, &looped.clip);
    let fo = &reference.features;
    let n = fa.len();
    let joints = rig.body_joints.len();
    let steps: Vec<f32> = (0..n.saturating_sub(1)).map(|k| pose_distance(&fa[k + 1], &fa[k])).collect();
    let median_step = percentile(&steps, 0.5).max(1e-9);
    let seam_step = pose_distance(&fa[0], &fa[n - 1]);
    let step_ratio = seam_step / median_step;
    // Second differences, cyclic.
    let second = |k: usize| -> f32 {
        let (a, b, c) = (&fa[(k + n - 1) % n], &fa[k], &fa[(k + 1) % n]);
        (a.iter().zip(b).zip(c).map(|((a, b), c)| (*a - 2.0 * *b + *c).length_squared()).sum::<f32>() / joints as f32)
            .sqrt()
    };
    let inner: Vec<f32> = (1..n.saturating_sub(1)).map(second).collect();
    let accel_ratio = second(0).max(second(n - 1)) / percentile(&inner, 0.95).max(1e-9);
    let joint_ratio = |j: usize| {
        let js: Vec<f32> = (0..n.saturating_sub(1)).map(|k| fa[k + 1][j].distance(fa[k][j])).collect();
        let denom = percentile(&js, 0.5).max(0.1 * median_step);
        fa[0][j].distance(fa[n - 1][j]) / denom
    };
    let max_joint = (0..joints).map(joint_ratio).fold(0f32, f32::max);
    // Deviation: compare at the same phase.
    let m = fo.len();
    let deviation = 100.0
        * (0..n)
            .map(|k| {
                let o = &fo[((k as f64 / n as f64) * m as f64).round() as usize % m];
                fa[k].iter().zip(o).map(|(a, b)| a.distance(*b)).sum::<f32>() / joints as f32
            })
            .sum::<f32>()
        / n as f32;
    let (range_ok, excess) = joint_range(&looped.clip, &original.clip);
    let start = looped.root(rig, 0);
    let (d, dy) = start.step_to(rig, &looped.next_root);
    SeamFigures {
        step_ratio,
        accel_ratio,
        max_joint_step_ratio: max_joint,
        deviation,
        foot_skate: foot_skate(rig, looped, 2),
        foot_skate_original: reference.skate,
        joint_range_ok: range_ok,
        joint_range_excess_deg: excess,
        loop_delta_distance: d.length() / rig.body.height,
        loop_delta_yaw_deg: dy.to_degrees(),
    }
}

/// Mean horizontal speed of feet in contact (body heights per second) over `repeats` plays.
pub fn foot_skate(rig: &Rig, piece: &Piece, repeats: usize) -> f32 {
    let Ok(stream) = super::stream(rig, piece, repeats, super::RootMode::Travel) else {
        return 0.0;
    };
    let poses = forward_kinematics(&stream);
    let dt = stream.frame_time_secs();
    let contacts = detect_contacts(&poses, &rig.body, dt);
    let mut total = 0.0;
    let mut count = 0usize;
    for (foot, flags) in [(rig.body.feet.left, &contacts.left), (rig.body.feet.right, &contacts.right)] {
        for f in 1..poses.frame_count() {
            if flags[f] && flags[f - 1] {
                total += rig.ground(poses.position(f, foot) - poses.position(f - 1, foot)).length() / dt as f32;
                count += 1;
            }
        }
    }
    if count == 0 { 0.0 } else { total / count as f32 / rig.body.height }
}

/// Per joint, the rotation over the loop relative to the original cycle's mean rotation, in
/// scaled-angle-axis components: the fraction of components within the original's range
/// widened by 5 degrees, and the largest excess (degrees).
fn joint_range(looped: &Clip, original: &Clip) -> (f32, f32) {
    let sk = looped.skeleton();
    let tol = 5f32.to_radians();
    let mut ok = 0usize;
    let mut total = 0usize;
    let mut worst = 0f32;
    for j in 0..sk.len() {
        let id = JointId(j);
        let reference = original.rotation(0, id);
        let comps = |clip: &Clip| -> Vec<Vec3> {
            (0..clip.frame_count()).map(|f| to_scaled_axis(reference.inverse() * clip.rotation(f, id))).collect()
        };
        let (a, o) = (comps(looped), comps(original));
        for axis in 0..3 {
            let lo = o.iter().map(|v| v[axis]).fold(f32::INFINITY, f32::min) - tol;
            let hi = o.iter().map(|v| v[axis]).fold(f32::NEG_INFINITY, f32::max) + tol;
            let excess = a.iter().map(|v| (lo - v[axis]).max(v[axis] - hi).max(0.0)).fold(0f32, f32::max);
            total += 1;
            if excess <= 0.0 {
                ok += 1;
            }
            worst = worst.max(excess.to_degrees());
        }
    }
    (ok as f32 / total.max(1) as f32, worst)
}
