//! Contact-preserving correction: planted feet are pinned where they stand by two-bone leg IK,
//! so that blending does not make them slide.

use super::ops::Piece;
use super::root::GroundTransform;
use super::{CyclifyError, Rig};
use crate::events::detect_contacts_of;
use crate::kinematics::forward_kinematics;
use crate::model::{Clip, JointId, LocalPose};
use glam::{Quat, Vec3};

/// How long a pin takes to fade in and out at the ends of a contact (seconds; at least
/// [`MIN_RAMP_FRAMES`]), along a smoothstep, so that the foot eases onto its pin instead of
/// changing speed from one frame to the next.
const RAMP_SECS: f64 = 0.1;
const MIN_RAMP_FRAMES: usize = 3;

/// The loop with its feet pinned during contacts. Contacts are found on three plays of the
/// loop (so the ones that cross the seam are whole), and each contact's ground position is
/// held at its middle frame's; heights are left as they are. The knee bends and the thigh turns
/// to reach the pinned ankle; the foot keeps its model-space orientation.
pub fn lock_feet(rig: &Rig, piece: &Piece) -> Result<Piece, CyclifyError> {
    let sk = piece.clip.skeleton();
    let n = piece.clip.frame_count();
    if n < 4 {
        return Ok(piece.clone());
    }
    // The three plays are the loop moved rigidly (as `stream` plays it): the loop's own poses,
    // turned and shifted, give every play's feet.
    let poses = forward_kinematics(&piece.clip);
    let start = piece.root(rig, 0);
    let delta = GroundTransform::between(rig, (start.ground, start.yaw), (piece.next_root.ground, piece.next_root.yaw));
    let moves = [GroundTransform::IDENTITY, delta, delta.after(rig, &delta)];
    let turns = moves.map(|t| rig.yaw_rotation(t.yaw));
    let at = |f: usize, j: JointId| turns[f / n] * poses.position(f % n, j) + moves[f / n].shift;
    let track = |j: JointId| -> Vec<Vec3> { (0..3 * n).map(|f| at(f, j)).collect() };
    let contacts = detect_contacts_of(3 * n, &track, &rig.body, piece.clip.frame_time_secs());
    let ramp_frames = ((RAMP_SECS / piece.clip.frame_time_secs()).round() as usize).max(MIN_RAMP_FRAMES);
    let mut out: Vec<LocalPose> = (0..n).map(|k| piece.clip.pose(k)).collect();
    for (foot, flags) in [(rig.body.feet.left, &contacts.left), (rig.body.feet.right, &contacts.right)] {
        let Some(knee) = sk.parent(foot) else {
            continue;
        };
        let Some(hip) = sk.parent(knee) else { continue };
        // Contact intervals that touch the middle play.
        let mut k = 0;
        while k < 3 * n {
            if !flags[k] {
                k += 1;
                continue;
            }
            let start = k;
            while k < 3 * n && flags[k] {
                k += 1;
            }
            let end = k; // exclusive
            if end <= n || start >= 2 * n {
                continue;
            }
            let mid = (start + end) / 2;
            let target_ground = rig.ground(at(mid, foot));
            for f in start.max(n)..end.min(2 * n) {
                let u = ((f - start + 1).min(end - f) as f32 / ramp_frames as f32).min(1.0);
                let ramp = u * u * (3.0 - 2.0 * u);
                // The pin in the middle play's frame, carried back onto the loop's own.
                let pull = turns[1].inverse() * (target_ground - rig.ground(at(f, foot)));
                let target = poses.position(f - n, foot) + pull * ramp;
                solve_two_bone(&piece.clip, &poses, f - n, hip, knee, foot, target, &mut out[f - n]);
            }
        }
    }
    Ok(Piece {
        clip: Clip::from_poses(piece.clip.skeleton_arc().clone(), piece.clip.frame_time_secs(), &out)?,
        next_root: piece.next_root,
    })
}

/// The piece with each ankle moved by leg IK to `target(frame, foot)`'s position, the foot
/// taking its model-space rotation: a correction spread over the joints' channels moves the
/// pelvis and the legs, and with them the feet, which should stay where the capture put them.
pub fn place_feet(
    rig: &Rig,
    piece: &Piece,
    target: impl Fn(usize, JointId) -> (Vec3, Quat),
) -> Result<Piece, CyclifyError> {
    let n = piece.clip.frame_count();
    let sk = piece.clip.skeleton();
    let poses = forward_kinematics(&piece.clip);
    let mut out: Vec<LocalPose> = (0..n).map(|k| piece.clip.pose(k)).collect();
    for foot in [rig.body.feet.left, rig.body.feet.right] {
        let Some(knee) = sk.parent(foot) else { continue };
        let Some(hip) = sk.parent(knee) else { continue };
        for (f, pose) in out.iter_mut().enumerate() {
            let (p, q) = target(f, foot);
            solve_two_bone(&piece.clip, &poses, f, hip, knee, foot, p, pose);
            let parent = sk.parent(hip).map_or(Quat::IDENTITY, |p| poses.rotation(f, p));
            let knee_model = parent * pose.rotations[hip.0] * pose.rotations[knee.0];
            pose.rotations[foot.0] = (knee_model.inverse() * q).normalize();
        }
    }
    Ok(Piece {
        clip: Clip::from_poses(piece.clip.skeleton_arc().clone(), piece.clip.frame_time_secs(), &out)?,
        next_root: piece.next_root,
    })
}

/// Bends the knee and turns the hip so the ankle reaches `target`, writing the new local
/// rotations of hip, knee and foot (the foot keeps its model-space rotation).
#[allow(clippy::too_many_arguments)]
fn solve_two_bone(
    clip: &Clip,
    poses: &crate::kinematics::ModelPoses,
    f: usize,
    hip: JointId,
    knee: JointId,
    foot: JointId,
    target: Vec3,
    pose: &mut LocalPose,
) {
    let sk = clip.skeleton();
    let (h, k, a) = (poses.position(f, hip), poses.position(f, knee), poses.position(f, foot));
    let (rh, rk, ra) = (poses.rotation(f, hip), poses.rotation(f, knee), poses.rotation(f, foot));
    let parent_rot = sk.parent(hip).map_or(Quat::IDENTITY, |p| poses.rotation(f, p));
    let (l1, l2) = ((k - h).length(), (a - k).length());
    if l1 < 1e-6 || l2 < 1e-6 {
        return;
    }
    // max then min, not clamp: for bones shorter than 0.1 mm the bounds cross, and clamp
    // panics on crossed or NaN bounds.
    let d = (target - h).length().max((l1 - l2).abs() + 1e-4).min(l1 + l2 - 1e-4);
    // Knee: change the angle between thigh and shin so the hip-ankle distance becomes d.
    let (u, v) = ((h - k).normalize(), (a - k).normalize());
    let current = u.dot(v).clamp(-1.0, 1.0).acos();
    let wanted = ((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2)).clamp(-1.0, 1.0).acos();
    // Turning the shin about `u x v` by a positive angle opens the knee (moves it away from the
    // thigh).
    let axis = u.cross(v);
    let bend =
        if axis.length() > 1e-6 { Quat::from_axis_angle(axis.normalize(), wanted - current) } else { Quat::IDENTITY };
    let rk1 = bend * rk;
    let a1 = k + bend * (a - k);
    // Hip: turn the whole leg so the ankle points at the target.
    let turn = rotation_arc((a1 - h).normalize(), (target - h).normalize());
    let rh2 = turn * rh;
    let rk2 = turn * rk1;
    pose.rotations[hip.0] = (parent_rot.inverse() * rh2).normalize();
    pose.rotations[knee.0] = (rh2.inverse() * rk2).normalize();
    pose.rotations[foot.0] = (rk2.inverse() * ra).normalize();
}

/// The shortest rotation taking unit vector `from` onto unit vector `to`, exact for small
/// angles too (`Quat::from_rotation_arc` returns the identity below about 0.7 milliradians,
/// which leaves an ankle up to half a millimetre off its target at the end of a leg).
fn rotation_arc(from: Vec3, to: Vec3) -> Quat {
    let c = from.cross(to);
    let w = 1.0 + from.dot(to);
    if w < 1e-6 {
        return Quat::from_axis_angle(from.any_orthonormal_vector(), std::f32::consts::PI);
    }
    Quat::from_xyzw(c.x, c.y, c.z, w).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_arc_is_exact_for_small_and_large_angles() {
        let from = Vec3::new(0.3, -0.9, 0.2).normalize();
        for angle in [1e-5f32, 1e-4, 6e-4, 1e-2, 1.0, 3.0] {
            let axis = from.any_orthonormal_vector();
            let to = Quat::from_axis_angle(axis, angle) * from;
            let got = rotation_arc(from, to) * from;
            // On an 80 cm leg, an ankle error of at most 4 micrometres (`from_rotation_arc`
            // misses by the whole angle below 7e-4 radians).
            assert!((got - to).length() < 5e-6, "angle {angle}: off by {}", (got - to).length());
        }
        let back = rotation_arc(from, -from) * from;
        assert!((back + from).length() < 1e-5);
    }
}
