//! [`Frames`]: motion read one joint value at a time, so that writers can take a [`Clip`] or
//! frames made as they are asked for (a stream of many loops) without holding them all.

use super::{Clip, JointId, Skeleton};
use glam::{Quat, Vec3};
use std::sync::Arc;

/// Frames of motion on a skeleton, each joint's parent-local rotation and translation.
///
/// # Contract
/// `frame_count()` is at least 1; for every `frame < frame_count()` and joint of `skeleton()`,
/// `rotation` is a unit quaternion (its sign may flip from frame to frame) and `translation` a
/// finite vector (the rest offset for a joint without position channels).
pub trait Frames: Sync {
    fn skeleton_arc(&self) -> &Arc<Skeleton>;
    fn frame_time_secs(&self) -> f64;
    fn frame_count(&self) -> usize;
    fn rotation(&self, frame: usize, joint: JointId) -> Quat;
    fn translation(&self, frame: usize, joint: JointId) -> Vec3;

    fn skeleton(&self) -> &Skeleton {
        self.skeleton_arc()
    }

    /// A clip whose body (height, unit, feet) is that of these frames, when one is at hand: a
    /// clip itself, the loop a stream repeats.
    fn representative(&self) -> Option<&Clip> {
        None
    }

    /// The frames collected into a clip (sign-continuous, as every clip is).
    fn to_clip(&self) -> Result<Clip, super::ModelError> {
        let sk = self.skeleton();
        let slots = sk.translated_joints();
        let n = self.frame_count();
        let mut rotations = Vec::with_capacity(n * sk.len());
        let mut translations = Vec::with_capacity(n * slots.len());
        for f in 0..n {
            rotations.extend((0..sk.len()).map(|j| self.rotation(f, JointId(j))));
            translations.extend(slots.iter().map(|j| self.translation(f, *j)));
        }
        Clip::new(self.skeleton_arc().clone(), self.frame_time_secs(), rotations, translations)
    }
}

impl Frames for Clip {
    fn skeleton_arc(&self) -> &Arc<Skeleton> {
        Clip::skeleton_arc(self)
    }

    fn frame_time_secs(&self) -> f64 {
        Clip::frame_time_secs(self)
    }

    fn frame_count(&self) -> usize {
        Clip::frame_count(self)
    }

    fn rotation(&self, frame: usize, joint: JointId) -> Quat {
        Clip::rotation(self, frame, joint)
    }

    fn translation(&self, frame: usize, joint: JointId) -> Vec3 {
        Clip::translation(self, frame, joint)
    }

    fn representative(&self) -> Option<&Clip> {
        Some(self)
    }
}
