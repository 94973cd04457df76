//! Baselines: how looping is done in game tooling today. Our techniques must beat them.

use super::ops::{Piece, WeightCurve, sample_clip};
use super::root::{GroundTransform, RootPose};
use super::techniques::{CycleEvents, Neighbours, guided};
use super::{CyclifyError, Rig};
use crate::math::{from_scaled_axis, percentile, to_scaled_axis};
use crate::model::{Clip, LocalPose};
use glam::Vec3;

/// The cycle `[a, b)` cut as it is.
pub fn raw_cut(rig: &Rig, clip: &Clip, a: f64, b: f64) -> Result<Piece, CyclifyError> {
    Piece::cut(rig, clip, a, b)
}

/// Crossfade of the cycle's end into its start over `fraction` of the cycle, frame by frame
/// with a linear weight and no key-event alignment: the capture after the cycle is faded into
/// its first frames when there is some, else the capture before it into its last frames, else
/// (a clip trimmed to the cycle) its last frames are faded into its first pose. Only capture
/// inside `data` (seconds) counts.
pub fn crossfade(
    rig: &Rig,
    clip: &Clip,
    a: f64,
    b: f64,
    fraction: f64,
    data: (f64, f64),
) -> Result<Piece, CyclifyError> {
    // With neighbour data this is the guided technique's blend with a linear weight, taking
    // the capture after the cycle first; only a clip trimmed to the cycle needs its own fade.
    let ends = CycleEvents::from_three(a, 0.5 * (a + b), b)?;
    match guided(rig, clip, &ends, fraction, WeightCurve::Linear, true, &Neighbours { data, events: &[] }) {
        Err(CyclifyError::NotApplicable { .. }) => {}
        other => return other,
    }
    let d = fraction.clamp(0.02, 0.5) * (b - a);
    let mut piece = Piece::cut(rig, clip, a, b)?;
    let n = piece.clip.frame_count();
    let k = ((d / clip.frame_time_secs()).round() as usize).clamp(1, n);
    let first = piece.clip.pose(0);
    let first_root = piece.root(rig, 0);
    let sk = piece.clip.skeleton_arc().clone();
    let poses: Vec<LocalPose> = (0..n)
        .map(|i| {
            let mut pose = piece.clip.pose(i);
            if i + k >= n {
                let u = (i + k + 1 - n) as f32 / (k + 1) as f32;
                let root = RootPose::of_pose(rig, &piece.clip, &pose);
                for (q, q0) in pose.rotations.iter_mut().zip(&first.rotations) {
                    *q = crate::math::nlerp_short(*q, *q0, u);
                }
                for (t, t0) in pose.translations.iter_mut().zip(&first.translations) {
                    *t = t.lerp(*t0, u);
                }
                RootPose {
                    height: root.height + (first_root.height - root.height) * u,
                    relative: crate::math::nlerp_short(root.relative, first_root.relative, u),
                    ..root
                }
                .apply(rig, &sk, &mut pose);
            }
            pose
        })
        .collect();
    piece.clip = Clip::from_poses(sk, clip.frame_time_secs(), &poses)?;
    Ok(piece)
}

/// Offset spreading: the difference between the pose that follows the cycle's last frame and
/// its first frame, spread over the cycle linearly.
pub fn offset_linear(rig: &Rig, clip: &Clip, a: f64, b: f64) -> Result<Piece, CyclifyError> {
    spread(rig, clip, a, b, false)
}

/// Inertialized offset spreading: like [`offset_linear`], with a cubic that also closes the
/// velocity mismatch at the seam and leaves the start's velocity untouched.
pub fn inertialize(rig: &Rig, clip: &Clip, a: f64, b: f64) -> Result<Piece, CyclifyError> {
    spread(rig, clip, a, b, true)
}

/// Pose channels that offsets act on: every rotation (the root's relative to its heading),
/// every translation but the root's, and the root height.
struct Channels {
    rotations: Vec<Vec3>,
    translations: Vec<Vec3>,
    height: f32,
}

fn channels(rig: &Rig, clip: &Clip, pose: &LocalPose) -> (Channels, RootPose) {
    let root = RootPose::of_pose(rig, clip, pose);
    let mut rotations: Vec<Vec3> = pose.rotations.iter().map(|q| to_scaled_axis(*q)).collect();
    rotations[rig.root.0] = to_scaled_axis(root.relative);
    (Channels { rotations, translations: pose.translations.clone(), height: root.height }, root)
}

/// Offset spreading over the rest (spec section 7, motion that starts and ends at rest): the
/// difference between the pose that follows the cycle's last frame and its first frame is
/// spread over the frames either side of the seam, and so is the velocity mismatch (a
/// smoothstep for the pose, a cubic for the velocity, both flat where a window meets the rest
/// of the loop), so that neither the pose nor its velocity jumps at the seam and the action
/// between the windows is left as captured.
///
/// Each end's window is the run of frames from the seam whose pose change stays under half the
/// loop's median (the rest), widened where the correction would otherwise move the body faster
/// than the rest moves of itself (the added second difference of a smoothstep of height `m`
/// over `w` frames is about `6 m / w^2`, of the velocity cubic `4 dv / w`), at least a quarter
/// of a second and at most 40% of the loop; the difference is shared between the two windows
/// in proportion to their lengths. The feet keep the capture's positions, with their own
/// mismatch spread the same way, and the legs follow by IK: the correction moves the body, and
/// the feet only slide as much as the loop needs, never into the floor.
pub fn rest_spread(rig: &Rig, clip: &Clip, a: f64, b: f64) -> Result<Piece, CyclifyError> {
    use super::fidelity::{rms_distance, rms_second};
    let piece = Piece::cut(rig, clip, a, b)?;
    let n = piece.clip.frame_count();
    let f = super::metrics::features(rig, &piece.clip);
    if n < 4 {
        return Ok(piece);
    }
    let sk = piece.clip.skeleton();
    let next_pose = super::ops::pose_continued(clip, b);
    let f_next = rig.features_of(&crate::kinematics::pose_to_model(sk, &next_pose).0, &piece.next_root);
    let steps: Vec<f32> = (1..n).map(|k| rms_distance(&f[k], &f[k - 1])).collect();
    let seconds: Vec<f32> = (1..n - 1).map(|k| rms_second(&f[k - 1], &f[k], &f[k + 1])).collect();
    let still = 0.5 * percentile(&steps, 0.5);
    let dt = piece.clip.frame_time_secs();
    let least = ((0.25 / dt).round() as usize).clamp(1, (n / 2).max(1));
    let most = ((0.4 * n as f64) as usize).max(least);
    // How much the rest moves of itself: the second differences near the seam (or the loop's,
    // when those are larger), never below a ten-thousandth of body height.
    let near: Vec<f32> = seconds[..least.min(seconds.len())]
        .iter()
        .chain(&seconds[seconds.len() - least.min(seconds.len())..])
        .copied()
        .collect();
    let calm = percentile(&near, 0.95).min(percentile(&seconds, 0.95)).max(1e-4);
    let mismatch = rms_distance(&f[0], &f_next);
    let velocity_mismatch = {
        let d: Vec<Vec3> = (0..f[0].len()).map(|j| (f[1][j] - f[0][j]) - (f_next[j] - f[n - 1][j])).collect();
        (d.iter().map(|v| v.length_squared()).sum::<f32>() / d.len().max(1) as f32).sqrt()
    };
    let run = |iter: &mut dyn Iterator<Item = &f32>| iter.take_while(|s| **s <= still).count();
    let (mut w_start, mut w_end) = (run(&mut steps.iter()), run(&mut steps.iter().rev()));
    let needed = |share: f32| (6.0 * share * mismatch / calm).sqrt().max(4.0 * share * velocity_mismatch / calm);
    for _ in 0..2 {
        let alpha = w_start.max(1) as f32 / (w_start.max(1) + w_end.max(1)) as f32;
        w_start = w_start.max(needed(alpha).ceil() as usize).clamp(least, most);
        w_end = w_end.max(needed(1.0 - alpha).ceil() as usize).clamp(least, most);
    }
    let alpha = w_start as f32 / (w_start + w_end) as f32;
    let smooth = |u: f32| {
        let u = u.clamp(0.0, 1.0);
        u * u * (3.0 - 2.0 * u)
    };
    // Position and velocity (in frames) shares at frame k, of the start window and of the end
    // window: each window's cubic `u^3 - u^2` is flat where the window meets the rest of the
    // loop and has unit slope at the seam. The end window reaches its full share at the seam
    // itself, one frame past the last: there the loop goes on into the start window.
    let shares = |k: usize| -> [f32; 4] {
        let mut out = [0.0; 4];
        if k < w_start {
            let u = 1.0 - k as f32 / w_start as f32;
            out[0] = -alpha * smooth(u);
            out[1] = alpha * (u * u * u - u * u) * w_start as f32;
        }
        if k + w_end >= n {
            let u = (k + w_end - n) as f32 / w_end as f32;
            out[2] = (1.0 - alpha) * smooth(u);
            out[3] = (1.0 - alpha) * (u * u * u - u * u) * w_end as f32;
        }
        out
    };
    let spread = spread_by(rig, clip, a, b, &piece, |k| {
        let s = shares(k);
        (s[0] + s[2], s[1] + s[3])
    })?;
    // The feet: where the capture has them, with their own seam mismatch (in the ground frame
    // of the next repetition) spread by the same shares.
    let poses = crate::kinematics::forward_kinematics(&piece.clip);
    let start = piece.root(rig, 0);
    let next = GroundTransform::between(rig, (start.ground, start.yaw), (piece.next_root.ground, piece.next_root.yaw));
    let turn = rig.yaw_rotation(next.yaw);
    let feet: Vec<(crate::model::JointId, Vec3, Vec3)> = rig
        .body
        .all_feet()
        .into_iter()
        .map(|foot| {
            let x = |k: usize| poses.position(k, foot);
            let after = 2.0 * x(n - 1) - x(n - 2);
            let m = turn * x(0) + next.shift - after;
            let dv = turn * (x(1) - x(0)) - (after - x(n - 1));
            (foot, m, dv)
        })
        .collect();
    super::footlock::place_feet(rig, &spread, |k, foot| {
        let s = shares(k);
        let (_, m, dv) = feet.iter().find(|(j, _, _)| *j == foot).copied().unwrap_or((foot, Vec3::ZERO, Vec3::ZERO));
        let back = turn.inverse();
        let p = poses.position(k, foot) + back * (m * s[0] + dv * s[1]) + m * s[2] + dv * s[3];
        (p, poses.rotation(k, foot))
    })
}

fn spread(rig: &Rig, clip: &Clip, a: f64, b: f64, inertial: bool) -> Result<Piece, CyclifyError> {
    let piece = Piece::cut(rig, clip, a, b)?;
    let n = piece.clip.frame_count();
    spread_by(rig, clip, a, b, &piece, |i| {
        let u = (i + 1) as f32 / n as f32;
        // Position weight and velocity weight (in frames) of the correction at frame i.
        if inertial { (u * u * (3.0 - 2.0 * u), (u * u * u - u * u) * n as f32) } else { (u, 0.0) }
    })
}

/// The raw cut `piece` of `[a, b)` with the seam's mismatch (position, and velocity per frame)
/// added to frame `i` with the weights `weights(i)`.
fn spread_by(
    rig: &Rig,
    clip: &Clip,
    a: f64,
    b: f64,
    piece: &Piece,
    weights: impl Fn(usize) -> (f32, f32),
) -> Result<Piece, CyclifyError> {
    let n = piece.clip.frame_count();
    let step = (b - a) / n as f64;
    let pose_at = |t: f64| sample_clip(rig, clip, t).0;
    let first = piece.clip.pose(0);
    let second = pose_at(a + step);
    let last = piece.clip.pose(n - 1);
    // What follows the last frame: past the clip's end, the motion carried on by its last step.
    let next = super::ops::pose_continued(clip, b);
    let sk = piece.clip.skeleton_arc().clone();
    let root_slot = sk.translation_slot(rig.root);
    // Mismatch at the seam: what the first frame is, relative to what follows the last one.
    let diff_q = |from: glam::Quat, to: glam::Quat| to_scaled_axis(from.inverse() * to);
    let (c_first, _) = channels(rig, clip, &first);
    let (c_next, _) = channels(rig, clip, &next);
    let (c_second, _) = channels(rig, clip, &second);
    let (c_last, _) = channels(rig, clip, &last);
    let q_of = |c: &Channels, j: usize| from_scaled_axis(c.rotations[j]);
    let joints = sk.len();
    let dq: Vec<Vec3> = (0..joints).map(|j| diff_q(q_of(&c_next, j), q_of(&c_first, j))).collect();
    // Velocity mismatch (per frame): first step of the loop against the step into `next`.
    let dv: Vec<Vec3> = (0..joints)
        .map(|j| diff_q(q_of(&c_first, j), q_of(&c_second, j)) - diff_q(q_of(&c_last, j), q_of(&c_next, j)))
        .collect();
    let dt_t: Vec<Vec3> = c_first.translations.iter().zip(&c_next.translations).map(|(f, x)| *f - *x).collect();
    let dv_t: Vec<Vec3> = (0..c_first.translations.len())
        .map(|s| {
            (c_second.translations[s] - c_first.translations[s]) - (c_next.translations[s] - c_last.translations[s])
        })
        .collect();
    let dh = c_first.height - c_next.height;
    let dv_h = (c_second.height - c_first.height) - (c_next.height - c_last.height);
    let poses: Vec<LocalPose> = (0..n)
        .map(|i| {
            let (wp, wv) = weights(i);
            let mut pose = piece.clip.pose(i);
            let (c, root) = channels(rig, &piece.clip, &pose);
            for j in 0..joints {
                let q = q_of(&c, j) * from_scaled_axis(dq[j] * wp + dv[j] * wv);
                if j == rig.root.0 {
                    continue;
                }
                pose.rotations[j] = q;
            }
            for s in 0..pose.translations.len() {
                if Some(s) != root_slot {
                    pose.translations[s] += dt_t[s] * wp + dv_t[s] * wv;
                }
            }
            let relative = q_of(&c, rig.root.0) * from_scaled_axis(dq[rig.root.0] * wp + dv[rig.root.0] * wv);
            RootPose { height: root.height + dh * wp + dv_h * wv, relative, ..root }.apply(rig, &sk, &mut pose);
            pose
        })
        .collect();
    Ok(Piece { clip: Clip::from_poses(sk, clip.frame_time_secs(), &poses)?, next_root: piece.next_root })
}
