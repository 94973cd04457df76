//! The trajectory-relative form of the root (spec section 2): heading yaw and ground position,
//! height, and the root's rotation relative to its heading frame.

use super::Rig;
use crate::math::nlerp_short;
use crate::model::{Clip, LocalPose};
use glam::{Quat, Vec3};
use std::f32::consts::{PI, TAU};

/// The root of one frame in trajectory-relative form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootPose {
    /// Heading yaw about up, radians (unwrapped along a clip).
    pub yaw: f32,
    /// Root position projected onto the ground plane.
    pub ground: Vec3,
    /// Root height along up.
    pub height: f32,
    /// Root rotation relative to the heading frame.
    pub relative: Quat,
}

/// `a - b` wrapped into `(-pi, pi]`.
pub fn wrap_angle(a: f32) -> f32 {
    let mut x = (a + PI).rem_euclid(TAU) - PI;
    if x <= -PI {
        x += TAU;
    }
    x
}

impl RootPose {
    /// The root pose of a local pose.
    pub fn of_pose(rig: &Rig, clip: &Clip, pose: &LocalPose) -> RootPose {
        let p = match clip.skeleton().translation_slot(rig.root) {
            Some(s) => pose.translations[s],
            None => clip.skeleton().joint(rig.root).offset,
        };
        RootPose::of_parts(rig, pose.rotations[rig.root.0], p)
    }

    /// The root pose of frame `f` of a clip (no pose is built).
    pub fn of_frame(rig: &Rig, clip: &Clip, f: usize) -> RootPose {
        RootPose::of_parts(rig, clip.rotation(f, rig.root), clip.translation(f, rig.root))
    }

    /// The root pose of a root joint's local rotation `q` and position `p`.
    pub fn of_parts(rig: &Rig, q: Quat, p: Vec3) -> RootPose {
        RootPose::with_heading(rig, q, p).0
    }

    /// [`RootPose::of_parts`] and its heading rotation `yaw_rotation(yaw)`.
    pub fn with_heading(rig: &Rig, q: Quat, p: Vec3) -> (RootPose, Quat) {
        let (yaw, heading) = rig.heading(q);
        (RootPose { yaw, ground: rig.ground(p), height: p.dot(rig.up), relative: heading.inverse() * q }, heading)
    }

    /// [`RootPose::step_to`] with `heading = yaw_rotation(self.yaw)` already known.
    pub fn step_with_heading(&self, heading: Quat, next: &RootPose) -> (Vec3, f32) {
        (heading.inverse() * (next.ground - self.ground), wrap_angle(next.yaw - self.yaw))
    }

    /// Writes this root into a local pose.
    pub fn apply(&self, rig: &Rig, clip_skeleton: &crate::model::Skeleton, pose: &mut LocalPose) {
        pose.rotations[rig.root.0] = (rig.yaw_rotation(self.yaw) * self.relative).normalize();
        if let Some(s) = clip_skeleton.translation_slot(rig.root) {
            pose.translations[s] = self.ground + rig.up * self.height;
        }
    }

    /// Appends frame `k` of `clip` to flat `[frame][joint]` arrays with this root written in.
    pub fn push_frame(
        &self,
        rig: &Rig,
        clip: &Clip,
        k: usize,
        rotations: &mut Vec<Quat>,
        translations: &mut Vec<Vec3>,
    ) {
        let (rb, tb) = (rotations.len(), translations.len());
        rotations.extend_from_slice(clip.frame_rotations(k));
        translations.extend_from_slice(clip.frame_translations(k));
        rotations[rb + rig.root.0] = (rig.yaw_rotation(self.yaw) * self.relative).normalize();
        if let Some(slot) = clip.skeleton().translation_slot(rig.root) {
            translations[tb + slot] = self.ground + rig.up * self.height;
        }
    }

    /// Interpolation (yaw along the short way from `a`).
    pub fn lerp(a: &RootPose, b: &RootPose, t: f32) -> RootPose {
        RootPose {
            yaw: a.yaw + wrap_angle(b.yaw - a.yaw) * t,
            ground: a.ground.lerp(b.ground, t),
            height: a.height + (b.height - a.height) * t,
            relative: nlerp_short(a.relative, b.relative, t),
        }
    }

    /// The motion from `self` to `next` in `self`'s heading frame: (local displacement, yaw
    /// change).
    pub fn step_to(&self, rig: &Rig, next: &RootPose) -> (Vec3, f32) {
        self.step_with_heading(rig.yaw_rotation(self.yaw), next)
    }

    /// `self` moved by a local displacement and yaw change (the inverse of [`RootPose::step_to`]).
    pub fn advanced(&self, rig: &Rig, local: Vec3, dyaw: f32) -> (Vec3, f32) {
        (self.ground + rig.yaw_rotation(self.yaw) * local, self.yaw + dyaw)
    }
}

/// A rigid motion of the ground plane: turn by `yaw` about up (around the origin), then move by
/// `shift`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundTransform {
    pub yaw: f32,
    pub shift: Vec3,
}

impl GroundTransform {
    pub const IDENTITY: GroundTransform = GroundTransform { yaw: 0.0, shift: Vec3::ZERO };

    /// The transform that carries pose `from` (its yaw and ground) onto `to`.
    pub fn between(rig: &Rig, from: (Vec3, f32), to: (Vec3, f32)) -> GroundTransform {
        let yaw = to.1 - from.1;
        let shift = to.0 - rig.yaw_rotation(yaw) * from.0;
        GroundTransform { yaw, shift }
    }

    pub fn apply(&self, rig: &Rig, r: &RootPose) -> RootPose {
        RootPose { yaw: r.yaw + self.yaw, ground: rig.yaw_rotation(self.yaw) * r.ground + self.shift, ..*r }
    }

    /// `self` after `other` (apply `other` first).
    pub fn after(&self, rig: &Rig, other: &GroundTransform) -> GroundTransform {
        GroundTransform { yaw: self.yaw + other.yaw, shift: rig.yaw_rotation(self.yaw) * other.shift + self.shift }
    }

    /// The transform that undoes `self`.
    pub fn inverse(&self, rig: &Rig) -> GroundTransform {
        GroundTransform { yaw: -self.yaw, shift: -(rig.yaw_rotation(-self.yaw) * self.shift) }
    }

    /// `self` to the power `u`: the steady motion (constant turn rate and speed, along a
    /// circular arc, or a straight line without a turn) that is the identity at `u = 0` and
    /// `self` at `u = 1`, `power(u + 1) = self.after(power(u))`. The turn is taken the short
    /// way, within (-180, 180] degrees. For a turn `t` about the arc's centre `c`, the shift
    /// at `u` is `(1 - R(u t)) c`, written as `R((u - 1) t / 2) sin(u t / 2) / sin(t / 2)` times
    /// the whole shift, which holds for any turn and tends to `u` times it as the turn goes.
    pub fn power(&self, rig: &Rig, u: f32) -> GroundTransform {
        let t = f64::from(wrap_angle(self.yaw));
        let u64 = f64::from(u);
        let half = (0.5 * t).sin();
        let ratio = if half.abs() < 1e-9 { u64 } else { (0.5 * u64 * t).sin() / half };
        let turn = rig.yaw_rotation((0.5 * (u64 - 1.0) * t) as f32);
        GroundTransform { yaw: (u64 * t) as f32, shift: turn * self.shift * ratio as f32 }
    }
}
