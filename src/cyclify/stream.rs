//! Streams of loops: a loop played many times, the root carried on from one repetition to the
//! next (Travel) or kept in place (InPlace), made frame by frame as a writer asks for them.

use super::{CyclifyError, GroundTransform, Piece, Rig, RootMode, RootPose};
use crate::model::{Clip, Frames, JointId, Skeleton};
use glam::{Quat, Vec3};
use std::sync::Arc;

/// `frame_count` frames of a loop played over and over: frame `f` is frame `f mod L` of the
/// loop, its root moved rigidly by the repetitions before it (Travel), or with the loop's
/// travel and heading drift removed (InPlace). Only the root differs from the loop's frames,
/// so a stream of any length holds one root pose per repetition (Travel) or per loop frame
/// (InPlace), never its frames.
pub struct Stream {
    clip: Clip,
    root: JointId,
    slot: Option<usize>,
    frame_count: usize,
    root_poses: RootPoses,
}

enum RootPoses {
    /// Per repetition: the turn about up and the ground shift it is moved by.
    Travel(Vec<(Quat, Vec3)>),
    /// Per loop frame: the root's rotation and translation.
    InPlace(Vec<(Quat, Vec3)>),
}

impl Stream {
    /// `frame_count` frames (at least one) of `piece` played as a loop in `mode`.
    pub fn new(rig: &Rig, piece: &Piece, mode: RootMode, frame_count: usize) -> Stream {
        let clip = piece.clip.clone();
        let n = clip.frame_count();
        let frame_count = frame_count.max(1);
        let reps = frame_count.div_ceil(n);
        let start = piece.root(rig, 0);
        let delta =
            GroundTransform::between(rig, (start.ground, start.yaw), (piece.next_root.ground, piece.next_root.yaw));
        let root_poses = match mode {
            RootMode::Travel => {
                let mut t = GroundTransform::IDENTITY;
                let mut reps_out = Vec::with_capacity(reps);
                for _ in 0..reps {
                    reps_out.push((rig.yaw_rotation(t.yaw), t.shift));
                    t = delta.after(rig, &t);
                }
                RootPoses::Travel(reps_out)
            }
            RootMode::InPlace => {
                let (d, drift) = start.step_to(rig, &piece.next_root);
                let travel = rig.yaw_rotation(start.yaw) * d;
                let slot = clip.skeleton().translation_slot(rig.root);
                let poses = (0..n)
                    .map(|k| {
                        let mut r = RootPose::of_frame(rig, &clip, k);
                        let u = k as f32 / n as f32;
                        r.ground -= travel * u;
                        r.yaw -= drift * u;
                        let q = (rig.yaw_rotation(r.yaw) * r.relative).normalize();
                        let p = match slot {
                            Some(_) => r.ground + rig.up * r.height,
                            None => clip.translation(k, rig.root),
                        };
                        (q, p)
                    })
                    .collect();
                RootPoses::InPlace(poses)
            }
        };
        let slot = clip.skeleton().translation_slot(rig.root);
        Stream { clip, root: rig.root, slot, frame_count, root_poses }
    }

    /// `repeats` plays of the loop.
    pub fn repeated(rig: &Rig, piece: &Piece, mode: RootMode, repeats: usize) -> Stream {
        Stream::new(rig, piece, mode, repeats.max(1) * piece.clip.frame_count())
    }

    fn split(&self, frame: usize) -> (usize, usize) {
        let n = self.clip.frame_count();
        (frame / n, frame % n)
    }
}

impl Frames for Stream {
    fn skeleton_arc(&self) -> &Arc<Skeleton> {
        self.clip.skeleton_arc()
    }

    fn frame_time_secs(&self) -> f64 {
        self.clip.frame_time_secs()
    }

    fn frame_count(&self) -> usize {
        self.frame_count
    }

    fn representative(&self) -> Option<&Clip> {
        Some(&self.clip)
    }

    fn rotation(&self, frame: usize, joint: JointId) -> Quat {
        let (rep, k) = self.split(frame);
        let q = self.clip.rotation(k, joint);
        if joint != self.root {
            return q;
        }
        match &self.root_poses {
            RootPoses::Travel(reps) => (reps[rep].0 * q).normalize(),
            RootPoses::InPlace(poses) => poses[k].0,
        }
    }

    fn translation(&self, frame: usize, joint: JointId) -> Vec3 {
        let (rep, k) = self.split(frame);
        let t = self.clip.translation(k, joint);
        if joint != self.root || self.slot.is_none() {
            return t;
        }
        match &self.root_poses {
            RootPoses::Travel(reps) => reps[rep].0 * t + reps[rep].1,
            RootPoses::InPlace(poses) => poses[k].1,
        }
    }
}

/// `repeats` plays of a loop, the root carried on from one to the next (Travel), or the loop
/// with its travel and heading drift removed and repeated in place (InPlace), as one clip.
pub fn stream(rig: &Rig, piece: &Piece, repeats: usize, mode: RootMode) -> Result<Clip, CyclifyError> {
    Ok(Stream::repeated(rig, piece, mode, repeats).to_clip()?)
}

/// The loop with the pose that follows its last frame appended (the first frame of the next
/// repetition), for tools that want the closing frame repeated.
pub fn with_closing_frame(rig: &Rig, piece: &Piece, mode: RootMode) -> Result<Clip, CyclifyError> {
    Ok(Stream::new(rig, piece, mode, piece.clip.frame_count() + 1).to_clip()?)
}
