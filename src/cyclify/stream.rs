//! Streams of loops: a loop played many times in one of the root forms of
//! [`super::RootForm`] (travel carried on from one repetition to the next, in place at the
//! origin, or root motion on a root joint), made frame by frame as a writer asks for them.

use super::forms::{RootSplit, moved};
use super::{CyclifyError, GroundTransform, Piece, Rig, RootForm, RootMode};
use crate::kinematics::pose_to_model;
use crate::model::{Channel, Clip, Frames, Joint, JointId, Skeleton};
use glam::{Quat, Vec3};
use std::sync::Arc;

/// `frame_count` frames of a loop played over and over: frame `f` is frame `f mod L` of the
/// loop with its root in the form asked for (see [`super::forms`]): moved rigidly by the
/// repetitions before it (travel); with the loop's steady travel and turn taken out, the
/// first frame at the origin (in place); or in place below a root joint that carries the
/// steady travel and turn (root motion). Only the root (and the root joint) differ from the
/// loop's frames, so a stream of any length holds one transform per repetition and per loop
/// frame, never its frames.
pub struct Stream {
    clip: Clip,
    /// The skeleton written: the loop's, or the loop's with a root joint added as joint 0.
    skeleton: Arc<Skeleton>,
    root: JointId,
    slot: Option<usize>,
    frame_count: usize,
    poses: RootPoses,
    /// One loop in the written form, when its skeleton is not the loop's.
    representative: Option<Clip>,
    rig: Rig,
}

enum RootPoses {
    /// Per repetition: the ground transform every frame of it is moved by.
    Travel(Vec<GroundTransform>),
    /// Per loop frame: the root's rotation and translation.
    InPlace(Vec<(Quat, Vec3)>),
    Motion(Box<MotionRoot>),
}

/// The root-motion form's parts.
struct MotionRoot {
    /// Whether joint 0 was added (the loop's joints are one index on), or is the loop's own
    /// top joint.
    added: bool,
    /// Per repetition: the placed loop delta to the power of the repetitions before it.
    reps: Vec<GroundTransform>,
    /// Per loop frame: the steady part of the root (identity on the first frame).
    steady: Vec<GroundTransform>,
    /// Per loop frame: the root joint of the loop, in place.
    pelvis: Vec<(Quat, Vec3)>,
    /// The frame the root's trajectory lives in (its parent's, static), in model space:
    /// rotation and origin; the identity for a root without a parent.
    parent: (Quat, Vec3),
    /// Joint 0's own transform on the loop's first frame (the identity for a joint added).
    top: (Quat, Vec3),
}

impl MotionRoot {
    /// Joint 0's local rotation and translation: `parent G parent^-1 top`.
    fn joint0(&self, rig: &Rig, rep: usize, k: usize) -> (Quat, Vec3) {
        let g = self.reps[rep].after(rig, &self.steady[k]);
        let (pq, pp) = self.parent;
        let r = rig.yaw_rotation(g.yaw);
        let rot = pq * r * pq.inverse();
        let trans = pp + pq * g.shift - rot * pp;
        let (tq, tp) = self.top;
        ((rot * tq).normalize(), rot * tp + trans)
    }
}

/// The name of a root joint added to `skeleton`: `root`, unless a joint has it.
fn root_name(skeleton: &Skeleton) -> String {
    let taken = |n: &str| skeleton.joints().iter().any(|j| j.name.eq_ignore_ascii_case(n));
    if !taken("root") {
        return "root".into();
    }
    (1..)
        .map(|i| if i == 1 { "root_motion".to_string() } else { format!("root_motion{i}") })
        .find(|n| !taken(n))
        .unwrap_or_else(|| "root_motion".into())
}

/// `skeleton` with a root joint added above it (joint 0, at the origin, with position and
/// rotation channels in the old top joint's rotation order); `root` gets position channels
/// when it has none.
fn with_root_joint(skeleton: &Skeleton, root: JointId) -> Result<Skeleton, CyclifyError> {
    let old_top = skeleton.joint(JointId(0));
    let mut rotation: Vec<Channel> = old_top.channels.iter().copied().filter(|c| c.is_rotation()).collect();
    if rotation.len() != 3 {
        rotation = vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    }
    let mut channels = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
    channels.extend(rotation);
    let mut joints =
        vec![Joint { name: root_name(skeleton), parent: None, offset: Vec3::ZERO, channels, end_site: None }];
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let mut joint = joint.clone();
        joint.parent = Some(joint.parent.map_or(JointId(0), |p| JointId(p.0 + 1)));
        if j == root.0 && skeleton.translation_slot(root).is_none() {
            let mut c = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
            c.extend(joint.channels);
            joint.channels = c;
        }
        joints.push(joint);
    }
    Ok(Skeleton::new(joints)?)
}

impl Stream {
    /// `frame_count` frames (at least one) of `piece` played as a loop with its root in `form`,
    /// or why it cannot take that form (a facing along up).
    pub fn new(
        rig: &Rig,
        piece: &Piece,
        form: impl Into<RootForm>,
        frame_count: usize,
    ) -> Result<Stream, CyclifyError> {
        let form = form.into();
        let clip = piece.clip.clone();
        let n = clip.frame_count();
        let frame_count = frame_count.max(1);
        let reps = frame_count.div_ceil(n);
        let split = RootSplit::new(rig, piece, &form)?;
        let slot = clip.skeleton().translation_slot(rig.root);
        let in_place = |k: usize| {
            let (q, p) = (clip.rotation(k, rig.root), clip.translation(k, rig.root));
            let (q2, p2) = moved(rig, &split.in_place(rig, k), q, p);
            (q2, if slot.is_some() { p2 } else { p })
        };
        let powers = |delta: GroundTransform, first: GroundTransform| {
            let mut t = first;
            let mut out = Vec::with_capacity(reps);
            for _ in 0..reps {
                out.push(t);
                t = delta.after(rig, &t);
            }
            out
        };
        let mut skeleton = clip.skeleton_arc().clone();
        let poses = match form.mode {
            RootMode::Travel => RootPoses::Travel(powers(split.placed_delta(rig), split.place)),
            RootMode::InPlace => RootPoses::InPlace((0..n).map(in_place).collect()),
            RootMode::Motion => {
                let sk = clip.skeleton();
                let model = |f: usize, j: JointId| {
                    let (p, r) = pose_to_model(sk, &clip.pose(f));
                    (r[j.0], p[j.0])
                };
                let parent = sk.parent(rig.root).map_or((Quat::IDENTITY, Vec3::ZERO), |p| model(0, p));
                // The skeleton's own top joint carries the root motion when it is an ancestor
                // of the root with position channels and starts at the origin (a reference
                // joint at the ground, as studio rigs have); else one is added.
                let top_position = clip.translation(0, JointId(0));
                let reuse = rig.root != JointId(0)
                    && sk.translation_slot(JointId(0)).is_some()
                    && top_position.length() <= 0.05 * rig.body.height;
                let top = if reuse {
                    (clip.rotation(0, JointId(0)), top_position)
                } else {
                    skeleton = Arc::new(with_root_joint(sk, rig.root)?);
                    (Quat::IDENTITY, Vec3::ZERO)
                };
                RootPoses::Motion(Box::new(MotionRoot {
                    added: !reuse,
                    reps: powers(split.placed_delta(rig), GroundTransform::IDENTITY),
                    steady: (0..n).map(|k| split.steady(rig, k as f32 / n as f32)).collect(),
                    pelvis: (0..n).map(in_place).collect(),
                    parent,
                    top,
                }))
            }
        };
        let added = matches!(&poses, RootPoses::Motion(m) if m.added);
        let mut stream =
            Stream { clip, skeleton, root: rig.root, slot, frame_count, poses, representative: None, rig: rig.clone() };
        if added {
            let one = Stream { frame_count: n, representative: None, ..stream };
            let representative = one.to_clip()?;
            stream = Stream { frame_count, representative: Some(representative), ..one };
        }
        Ok(stream)
    }

    /// `repeats` plays of the loop.
    pub fn repeated(
        rig: &Rig,
        piece: &Piece,
        form: impl Into<RootForm>,
        repeats: usize,
    ) -> Result<Stream, CyclifyError> {
        Stream::new(rig, piece, form, repeats.max(1) * piece.clip.frame_count())
    }

    fn split(&self, frame: usize) -> (usize, usize) {
        let n = self.clip.frame_count();
        (frame / n, frame % n)
    }

    /// The loop's joint a written joint stands for (`None` for a root joint added).
    fn source_joint(&self, joint: JointId) -> Option<JointId> {
        match &self.poses {
            RootPoses::Motion(m) if m.added => joint.0.checked_sub(1).map(JointId),
            _ => Some(joint),
        }
    }
}

impl Frames for Stream {
    fn skeleton_arc(&self) -> &Arc<Skeleton> {
        &self.skeleton
    }

    fn frame_time_secs(&self) -> f64 {
        self.clip.frame_time_secs()
    }

    fn frame_count(&self) -> usize {
        self.frame_count
    }

    fn representative(&self) -> Option<&Clip> {
        Some(self.representative.as_ref().unwrap_or(&self.clip))
    }

    fn rotation(&self, frame: usize, joint: JointId) -> Quat {
        let (rep, k) = self.split(frame);
        let Some(source) = self.source_joint(joint) else {
            let RootPoses::Motion(m) = &self.poses else { unreachable!("only root motion adds a joint") };
            return m.joint0(&self.rig, rep, k).0;
        };
        let q = self.clip.rotation(k, source);
        match &self.poses {
            RootPoses::Travel(reps) if source == self.root => moved(&self.rig, &reps[rep], q, Vec3::ZERO).0,
            RootPoses::InPlace(poses) if source == self.root => poses[k].0,
            RootPoses::Motion(m) if source == self.root => m.pelvis[k].0,
            RootPoses::Motion(m) if joint.0 == 0 => m.joint0(&self.rig, rep, k).0,
            _ => q,
        }
    }

    fn translation(&self, frame: usize, joint: JointId) -> Vec3 {
        let (rep, k) = self.split(frame);
        let Some(source) = self.source_joint(joint) else {
            let RootPoses::Motion(m) = &self.poses else { unreachable!("only root motion adds a joint") };
            return m.joint0(&self.rig, rep, k).1;
        };
        let t = self.clip.translation(k, source);
        match &self.poses {
            RootPoses::Travel(reps) if source == self.root && self.slot.is_some() => {
                moved(&self.rig, &reps[rep], Quat::IDENTITY, t).1
            }
            RootPoses::InPlace(poses) if source == self.root => poses[k].1,
            RootPoses::Motion(m) if source == self.root => m.pelvis[k].1,
            RootPoses::Motion(m) if joint.0 == 0 => m.joint0(&self.rig, rep, k).1,
            _ => t,
        }
    }
}

/// `repeats` plays of a loop with its root in `form`, as one clip.
pub fn stream(rig: &Rig, piece: &Piece, repeats: usize, form: impl Into<RootForm>) -> Result<Clip, CyclifyError> {
    Ok(Stream::repeated(rig, piece, form, repeats)?.to_clip()?)
}

/// The loop with the pose that follows its last frame appended (the first frame of the next
/// repetition), for tools that want the closing frame repeated.
pub fn with_closing_frame(rig: &Rig, piece: &Piece, form: impl Into<RootForm>) -> Result<Clip, CyclifyError> {
    Ok(Stream::new(rig, piece, form, piece.clip.frame_count() + 1)?.to_clip()?)
}
