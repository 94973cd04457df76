//! Baselines: how looping is done in game tooling today. Our techniques must beat them.

use super::ops::{Piece, WeightCurve, sample_clip};
use super::root::RootPose;
use super::techniques::{CycleEvents, Neighbours, guided};
use super::{CyclifyError, Rig};
use crate::math::{from_scaled_axis, to_scaled_axis};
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
/// spread over the frames either side of the seam where the body rests, and so is the velocity
/// mismatch (a smoothstep for the pose, a cubic for the velocity, both flat where a window meets
/// the action), so that neither the pose nor its velocity jumps at the seam and the action
/// between the rests is left as captured. Each end's window is the run of
/// frames from the seam whose pose change stays under half the loop's median (at least a
/// quarter of a second, at most 40% of the loop); the difference is shared between the two
/// windows in proportion to their lengths. The feet are then put back where the capture has
/// them ([`super::lock_feet`]'s leg IK), so the correction moves the body, not the feet.
pub fn rest_spread(rig: &Rig, clip: &Clip, a: f64, b: f64) -> Result<Piece, CyclifyError> {
    let piece = Piece::cut(rig, clip, a, b)?;
    let n = piece.clip.frame_count();
    let f = super::metrics::features(rig, &piece.clip);
    let steps: Vec<f32> = (1..n).map(|k| super::fidelity::rms_distance(&f[k], &f[k - 1])).collect();
    let still = 0.5 * crate::math::percentile(&steps, 0.5);
    let dt = piece.clip.frame_time_secs();
    let least = ((0.25 / dt).round() as usize).clamp(1, (n / 2).max(1));
    let most = ((0.4 * n as f64) as usize).max(least);
    let run = |iter: &mut dyn Iterator<Item = &f32>| iter.take_while(|s| **s <= still).count();
    let w_start = run(&mut steps.iter()).clamp(least, most);
    let w_end = run(&mut steps.iter().rev()).clamp(least, most);
    let alpha = w_start as f32 / (w_start + w_end) as f32;
    let smooth = |u: f32| {
        let u = u.clamp(0.0, 1.0);
        u * u * (3.0 - 2.0 * u)
    };
    // Position share and velocity share (in frames) at frame k: each window's cubic
    // `u^3 - u^2` is flat where the window meets the action and has unit slope at the seam, so
    // the velocity mismatch is closed too, split between the windows like the position.
    let share = |k: usize| -> (f32, f32) {
        let (mut g, mut v) = (0.0, 0.0);
        if k < w_start {
            let u = 1.0 - k as f32 / w_start as f32;
            g -= alpha * smooth(u);
            v += alpha * (u * u * u - u * u) * w_start as f32;
        }
        // The end window reaches its full share at the seam itself, one frame past the last:
        // there the loop goes on into the start window.
        if k + w_end >= n {
            let u = (k + w_end - n) as f32 / w_end as f32;
            g += (1.0 - alpha) * smooth(u);
            v += (1.0 - alpha) * (u * u * u - u * u) * w_end as f32;
        }
        (g, v)
    };
    let spread = spread_by(rig, clip, a, b, &piece, share)?;
    super::footlock::keep_feet_of(rig, &spread, &piece)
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
