use crate::kinematics::{Body, ModelPoses};
use crate::math::{percentile, sliding_max, sliding_min};
use glam::Vec3;
use rayon::prelude::*;

/// Per-frame foot contact flags.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Contacts {
    pub left: Vec<bool>,
    pub right: Vec<bool>,
    /// The ground's velocity under the feet (model units per second, in the ground plane):
    /// zero for a clip with root motion, the treadmill speed for an in-place clip.
    pub ground_velocity: Vec3,
}

/// Ankle: low within half its swing height, slower than a tenth of its 95th percentile speed
/// (and at least 10% of body height per second).
const ANKLE: Thresholds = Thresholds { height_fraction: 0.5, speed_fraction: 0.1, speed_min: 0.1 };
/// Toe: low within a third of its swing height, slower than a quarter of its 95th percentile
/// speed (and at least 40% of body height per second); the forefoot of a runner is still while
/// the ankle above it rolls.
const TOE: Thresholds = Thresholds { height_fraction: 0.33, speed_fraction: 0.25, speed_min: 0.4 };

struct Thresholds {
    height_fraction: f32,
    speed_fraction: f32,
    speed_min: f32,
}

/// A foot is in contact where its ankle or its toe is low and still. Low: near its local floor
/// (the lowest it gets within a second either side, so slopes and calibration drift do not
/// matter; dips shorter than 50 ms do not count), within a fraction of its own swing height
/// (95th percentile above that floor) or 1% of body height, whichever is more (a standing foot
/// has only jitter for a swing), and never more than 5% of body height above it. Still:
/// 3-D speed relative to the ground under a fraction of its own 95th percentile speed. The
/// ground's own speed is the median horizontal velocity of whichever foot is lower (at its
/// toe, where there is one): zero for a clip with root motion, the treadmill speed for an
/// in-place clip. Runs of contact or of no contact shorter than 50 ms are merged into their
/// neighbours.
pub fn detect_contacts(poses: &ModelPoses, body: &Body, dt: f64) -> Contacts {
    detect_contacts_of(poses.frame_count(), &|j| poses.track(j), body, dt)
}

/// [`detect_contacts`] from the model-space tracks of the feet and toes, `track(joint)` giving
/// `frames` positions (for motion whose poses are not all computed, such as a loop and its
/// repetitions moved rigidly).
pub fn detect_contacts_of(
    frames: usize,
    track: &(dyn Fn(crate::model::JointId) -> Vec<Vec3> + Sync),
    body: &Body,
    dt: f64,
) -> Contacts {
    if frames < 3 {
        return Contacts { left: vec![true; frames], right: vec![true; frames], ground_velocity: Vec3::ZERO };
    }
    // The slower of the backward and forward difference, so that the first and last frame
    // of a stance count as still even at low frame rates.
    let velocity = |track: &[Vec3]| -> Vec<Vec3> {
        let inv_dt = (1.0 / dt) as f32;
        let step: Vec<Vec3> = track.windows(2).map(|w| (w[1] - w[0]) * inv_dt).collect();
        (0..frames)
            .map(|f| match (f.checked_sub(1).map(|b| step[b]), step.get(f)) {
                (Some(back), Some(&fwd)) => {
                    if back.length_squared() <= fwd.length_squared() {
                        back
                    } else {
                        fwd
                    }
                }
                (Some(back), None) => back,
                (None, Some(&fwd)) => fwd,
                (None, None) => Vec3::ZERO,
            })
            .collect()
    };
    let above_floor = |track: &[Vec3]| -> Vec<f32> {
        let h: Vec<f32> = track.iter().map(|p| body.height_of(*p)).collect();
        height_above_floor(&h, dt)
    };
    // Per joint: height above the local floor and velocity, computed once.
    let measure = |j: crate::model::JointId| {
        let track = track(j);
        (above_floor(&track), velocity(&track))
    };
    // The four joints are independent: measure them on all cores.
    let mut joints = vec![body.feet.left, body.feet.right];
    if let Some((l, r)) = body.toes {
        joints.extend([l, r]);
    }
    let mut measured: Vec<_> = joints.par_iter().map(|&j| measure(j)).collect();
    let toes = if measured.len() == 4 {
        let r = measured.pop();
        let l = measured.pop();
        [l, r]
    } else {
        [None, None]
    };
    let feet = [measured.swap_remove(0), measured.swap_remove(0)];
    // The ground moves with whichever foot is lower, measured at the joint nearest the ground:
    // the toe where the skeleton has one (an ankle can sit high above a planted forefoot).
    let lowest = match &toes {
        [Some(l), Some(r)] => [l, r],
        _ => [&feet[0], &feet[1]],
    };
    let lower_v: Vec<Vec3> =
        (0..frames).map(|f| if lowest[0].0[f] <= lowest[1].0[f] { lowest[0].1[f] } else { lowest[1].1[f] }).collect();
    let median = |c: fn(&Vec3) -> f32| percentile(&lower_v.iter().map(c).collect::<Vec<_>>(), 0.5);
    let v_ground = body.ground(Vec3::new(median(|v| v.x), median(|v| v.y), median(|v| v.z)));
    let min_run = ((0.05 / dt).round() as usize).max(1);
    let low_and_still = |(above, vel): &(Vec<f32>, Vec<Vec3>), t: &Thresholds| -> Vec<bool> {
        let speed: Vec<f32> = vel.iter().map(|v| (*v - v_ground).length()).collect();
        // A foot that never lifts (standing) has no swing height to speak of: within 1% of body
        // height of its floor it is low whatever its jitter.
        let h_max = (percentile(above, 0.95) * t.height_fraction).max(0.01 * body.height).min(0.05 * body.height);
        let v_max = (t.speed_fraction * percentile(&speed, 0.95)).max(t.speed_min * body.height);
        (0..frames).map(|f| above[f] <= h_max && speed[f] < v_max).collect()
    };
    let side = |k: usize| {
        let mut flags = low_and_still(&feet[k], &ANKLE);
        if let Some(toe) = &toes[k] {
            flags.iter_mut().zip(low_and_still(toe, &TOE)).for_each(|(f, t)| *f |= t);
        }
        clean_runs(flags, min_run)
    };
    let (left, right) = rayon::join(|| side(0), || side(1));
    Contacts { left, right, ground_velocity: v_ground }
}
/// Height above the local floor: the lowest the joint gets within a second either side, not
/// counting dips shorter than 50 ms (a T-pose first frame, a marker glitch), which would
/// otherwise lower the floor for a second around them.
fn height_above_floor(h: &[f32], dt: f64) -> Vec<f32> {
    let window = ((1.0 / dt).round() as usize).max(1);
    let glitch = ((0.025 / dt).round() as usize).max(1);
    // Closing (sliding maximum, then minimum): fills dips narrower than the glitch window.
    sliding_min(&sliding_max(h, glitch), window.saturating_add(glitch))
        .iter()
        .zip(h)
        .map(|(floor, h)| h - floor)
        .collect()
}

/// Merges runs shorter than `min_run` frames into their surroundings (gaps first, then blips).
fn clean_runs(mut flags: Vec<bool>, min_run: usize) -> Vec<bool> {
    for value in [false, true] {
        let n = flags.len();
        let mut i = 0;
        while i < n {
            if flags[i] != value {
                i += 1;
                continue;
            }
            let start = i;
            while i < n && flags[i] == value {
                i += 1;
            }
            let inner = start > 0 && i < n;
            if inner && i - start < min_run {
                flags[start..i].iter_mut().for_each(|f| *f = !value);
            }
        }
    }
    flags
}

/// Frames where a contact begins (a run of `true` that does not start on frame 0).
pub fn contact_onsets(flags: &[bool]) -> Vec<usize> {
    (1..flags.len()).filter(|&f| flags[f] && !flags[f - 1]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_one_frame_dip_does_not_lower_the_floor() {
        // A foot standing at height 2 for two seconds at 120 fps, with a first frame at -5.
        let mut h = vec![2.0f32; 240];
        h[0] = -5.0;
        let above = height_above_floor(&h, 1.0 / 120.0);
        assert!(above[1..].iter().all(|a| a.abs() < 1e-6), "{:?}", &above[..8]);
        // A stance lower by one unit for 100 ms does count as floor.
        h[100..112].iter_mut().for_each(|v| *v = 1.0);
        let above = height_above_floor(&h, 1.0 / 120.0);
        assert!((above[50] - 1.0).abs() < 1e-6 && above[105].abs() < 1e-6);
    }

    #[test]
    fn short_runs_are_merged() {
        let f = clean_runs(vec![true, true, false, true, true, true, false, false, false, true], 2);
        assert_eq!(f, vec![true, true, true, true, true, true, false, false, false, true]);
        assert_eq!(contact_onsets(&f), vec![9]);
    }
}
