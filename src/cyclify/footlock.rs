//! Contact-preserving correction: planted feet are pinned by two-bone leg IK where the
//! capture planted them, so that blending does not make them slide, and how far a held foot
//! stays from the capture's plant (`foot_lock_offset`).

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

/// The loop with its feet pinned during contacts, each contact's foot held where the loop has
/// it on the contact's middle frame (see [`lock_feet_to`], which holds it where the capture
/// planted it).
pub fn lock_feet(rig: &Rig, piece: &Piece) -> Result<Piece, CyclifyError> {
    Ok(lock(rig, piece, None)?.0)
}

/// Which frames of a loop the foot lock pins, per foot: the pin's weight on each frame (0: the
/// foot as the loop has it, 1: held on its pin; in between while it eases on and off).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pins {
    pub left: Vec<f32>,
    pub right: Vec<f32>,
    /// A four-legged rig's fore feet (left, right); empty for a biped.
    pub fore_left: Vec<f32>,
    pub fore_right: Vec<f32>,
}

/// A pin counts as holding its foot from this weight on.
pub const PINNED: f32 = 0.5;

/// A pin's weight once it has eased on: the frames `foot_lock_offset` measures.
const FULLY_HELD: f32 = 0.999;

/// How a capture's contact is carried onto a loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// Where it is in the clip's own space: for a cycle that stands in place (the loop's body
    /// stands where the capture's does; closing the loop moves the body, never the feet).
    World,
    /// Relative to the body on the contact's middle frame (its ground position and heading),
    /// the same phase of the cycle in the capture and in the loop: for a cycle that travels.
    Body,
}

/// A foot lock and what it did.
#[derive(Clone, Debug)]
pub struct Locked {
    pub piece: Piece,
    pub pins: Pins,
    /// Over the frames a foot is fully held in contacts inside the loop, the largest distance
    /// across the ground between the held foot and where the capture planted it (carried by
    /// the anchor), percent of body height: what `SeamFigures::foot_lock_offset` reports (a pin
    /// the leg cannot reach shows there).
    pub offset: f32,
}

/// The loop with its feet pinned during contacts, held where `captured` (the raw cut the loop
/// was made from) planted them, carried onto the loop by `anchor`: in a contact inside the
/// loop the foot is held where the capture has it on the contact's middle frame (the same
/// phase of the cycle), not where blending moved it; a contact across the seam, which the loop
/// must close (the capture's cycle need not end where it began), holds the foot where the loop
/// has it mid-contact. `offset` says how far a held foot stays from the capture's plant.
pub fn lock_feet_to(rig: &Rig, piece: &Piece, captured: &Piece, anchor: Anchor) -> Result<Locked, CyclifyError> {
    let (piece, pins, offset) = lock(rig, piece, Some((captured, anchor)))?;
    Ok(Locked { piece, pins, offset })
}

/// A piece played three times in a row, moved rigidly as `stream` plays it: every play's
/// joint positions and root poses from the piece's own poses.
struct Plays {
    n: usize,
    poses: crate::kinematics::ModelPoses,
    moves: [GroundTransform; 3],
    turns: [Quat; 3],
}

impl Plays {
    fn of(rig: &Rig, piece: &Piece) -> Plays {
        let poses = forward_kinematics(&piece.clip);
        let start = piece.root(rig, 0);
        let delta =
            GroundTransform::between(rig, (start.ground, start.yaw), (piece.next_root.ground, piece.next_root.yaw));
        let moves = [GroundTransform::IDENTITY, delta, delta.after(rig, &delta)];
        Plays { n: piece.clip.frame_count(), poses, moves, turns: moves.map(|t| rig.yaw_rotation(t.yaw)) }
    }

    fn at(&self, f: usize, j: JointId) -> Vec3 {
        let (play, k) = ((f / self.n).min(2), f % self.n);
        self.turns[play] * self.poses.position(k, j) + self.moves[play].shift
    }

    /// The root's ground position and heading yaw on frame `f` of the three plays.
    fn root(&self, rig: &Rig, f: usize) -> (Vec3, f32) {
        let (play, k) = ((f / self.n).min(2), f % self.n);
        let (yaw, _) = rig.heading(self.poses.rotation(k, rig.root));
        (rig.ground(self.at(f, rig.root)), yaw + self.moves[play].yaw)
    }
}

/// [`lock_feet`] (`captured` none) and [`lock_feet_to`]: the locked loop, its pins, and the
/// offset of the held feet from the capture's (0 without a capture).
fn lock(rig: &Rig, piece: &Piece, captured: Option<(&Piece, Anchor)>) -> Result<(Piece, Pins, f32), CyclifyError> {
    let sk = piece.clip.skeleton();
    let n = piece.clip.frame_count();
    let quadruped = rig.body.is_quadruped();
    let fore_pins = || if quadruped { vec![0.0; n] } else { Vec::new() };
    let mut pins = Pins { left: vec![0.0; n], right: vec![0.0; n], fore_left: fore_pins(), fore_right: fore_pins() };
    if n < 4 {
        return Ok((piece.clone(), pins, 0.0));
    }
    let plays = Plays::of(rig, piece);
    let poses = &plays.poses;
    let (turns, at) = (plays.turns, |f: usize, j: JointId| plays.at(f, j));
    let track = |j: JointId| -> Vec<Vec3> { (0..3 * n).map(|f| at(f, j)).collect() };
    let contacts = detect_contacts_of(3 * n, &track, &rig.body, piece.clip.frame_time_secs());
    // A four-legged rig's fore feet, measured as the hind ones.
    let fore_body = rig.body.fore_body();
    let fore_contacts = fore_body.as_ref().map(|b| detect_contacts_of(3 * n, &track, b, piece.clip.frame_time_secs()));
    let captured = captured.map(|(c, anchor)| (Plays::of(rig, c), anchor));
    // The capture's frame, in its own three plays, at the phase of frame `f` of the loop's.
    let phase = |f: usize, m: usize| (f / n).min(2) * m + captured_frame(f % n, n, m);
    let ramp_frames = ((RAMP_SECS / piece.clip.frame_time_secs()).round() as usize).max(MIN_RAMP_FRAMES);
    let mut out: Vec<LocalPose> = (0..n).map(|k| piece.clip.pose(k)).collect();
    let mut offset = 0f32;
    let mut held: Vec<(usize, JointId, Vec3)> = Vec::new();
    let mut legs = vec![
        (rig.body.feet.left, &contacts.left, &mut pins.left),
        (rig.body.feet.right, &contacts.right, &mut pins.right),
    ];
    if let (Some(b), Some(c)) = (&fore_body, &fore_contacts) {
        legs.push((b.feet.left, &c.left, &mut pins.fore_left));
        legs.push((b.feet.right, &c.right, &mut pins.fore_right));
    }
    for (foot, flags, weights) in legs {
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
            // The capture carried onto the loop: its positions, by the anchor at `mid`.
            let carry = captured.as_ref().map(|(c, anchor)| {
                let m = c.n;
                let (lg, ly) = plays.root(rig, mid);
                let (cg, cy) = c.root(rig, phase(mid, m));
                let turn = rig.yaw_rotation(ly - cy);
                move |f: usize| -> Vec3 {
                    let p = c.at(phase(f, m), foot);
                    match anchor {
                        Anchor::World => p,
                        Anchor::Body => lg + turn * (p - cg),
                    }
                }
            });
            // Without a capture, the foot stays where the loop has it mid-contact. With one,
            // a contact inside the loop holds the foot where the capture planted it (its
            // position on the contact's middle frame). One that runs across the seam has no
            // one place in the capture (its cycle need not end where it began, and the loop
            // must close it): there the foot stays where the loop has it mid-contact.
            let inner = start >= n && end <= 2 * n;
            let planted = carry.as_ref().filter(|_| inner).map(|carry| carry(mid));
            let target_ground = rig.ground(planted.unwrap_or_else(|| at(mid, foot)));
            for f in start.max(n)..end.min(2 * n) {
                let u = ((f - start + 1).min(end - f) as f32 / ramp_frames as f32).min(1.0);
                let ramp = u * u * (3.0 - 2.0 * u);
                weights[f - n] = weights[f - n].max(ramp);
                // The pin in the middle play's frame, carried back onto the loop's own.
                let pull = turns[1].inverse() * (target_ground - rig.ground(at(f, foot)));
                let target = poses.position(f - n, foot) + pull * ramp;
                solve_two_bone(&piece.clip, poses, f - n, hip, knee, foot, target, &mut out[f - n]);
                if let Some(planted) = planted
                    && ramp >= FULLY_HELD
                {
                    held.push((f - n, foot, planted));
                }
            }
        }
    }
    let locked = Piece {
        clip: Clip::from_poses(piece.clip.skeleton_arc().clone(), piece.clip.frame_time_secs(), &out)?,
        next_root: piece.next_root,
    };
    if !held.is_empty() {
        // Where the held feet ended up (the leg may not reach its pin), in the middle play.
        let after = forward_kinematics(&locked.clip);
        for (f, foot, want) in held {
            let have = turns[1] * after.position(f, foot) + plays.moves[1].shift;
            offset = offset.max(rig.ground(have - want).length());
        }
    }
    Ok((locked, pins, 100.0 * offset / rig.body.height))
}

/// The frame of a capture of `m` frames at the phase of frame `f` of a loop of `n`.
fn captured_frame(f: usize, n: usize, m: usize) -> usize {
    ((f as f64 * m as f64 / n as f64).round() as usize).min(m.saturating_sub(1))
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
    for foot in rig.body.all_feet() {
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
