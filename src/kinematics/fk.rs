use crate::model::{Clip, JointId, LocalPose, Skeleton};
use glam::{Quat, Vec3};
use rayon::prelude::*;

/// Model-space joint transforms of every frame of a clip.
///
/// # Invariants
/// `positions` and `rotations` hold `frames * joints` entries, `[frame][joint]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelPoses {
    frames: usize,
    joints: usize,
    positions: Vec<Vec3>,
    rotations: Vec<Quat>,
}

impl ModelPoses {
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    pub fn joint_count(&self) -> usize {
        self.joints
    }

    /// Model-space position of a joint.
    pub fn position(&self, frame: usize, joint: JointId) -> Vec3 {
        self.positions[frame * self.joints + joint.0]
    }

    /// Model-space rotation of a joint (model_from_joint).
    pub fn rotation(&self, frame: usize, joint: JointId) -> Quat {
        self.rotations[frame * self.joints + joint.0]
    }

    /// Positions of all joints on one frame.
    pub fn frame_positions(&self, frame: usize) -> &[Vec3] {
        &self.positions[frame * self.joints..(frame + 1) * self.joints]
    }

    /// All positions, `[frame][joint]`.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// One joint's positions over all frames.
    pub fn track(&self, joint: JointId) -> Vec<Vec3> {
        (0..self.frames).map(|f| self.position(f, joint)).collect()
    }
}

/// Frames per block of [`forward_kinematics`]; a clip of more than two blocks is posed on all
/// cores (a shorter one costs less than handing it out).
const FK_BLOCK: usize = 256;

/// Model-space positions and rotations of every joint on every frame.
pub fn forward_kinematics(clip: &Clip) -> ModelPoses {
    let skeleton = clip.skeleton();
    let joints = skeleton.len();
    let frames = clip.frame_count();
    // Per joint, its parent and where its translation comes from (a stored slot, else its
    // rest offset), looked up once rather than on every frame.
    let plan: Vec<(Option<usize>, Result<usize, Vec3>)> = skeleton
        .joints()
        .iter()
        .enumerate()
        .map(|(j, joint)| (joint.parent.map(|p| p.0), skeleton.translation_slot(JointId(j)).ok_or(joint.offset)))
        .collect();
    let mut positions = vec![Vec3::ZERO; frames * joints];
    let mut rotations = vec![Quat::IDENTITY; frames * joints];
    // Frames `first..` posed into `positions` and `rotations` (whole frames, `[frame][joint]`).
    let pose_block = |first: usize, positions: &mut [Vec3], rotations: &mut [Quat]| {
        let frame_positions = positions.chunks_exact_mut(joints.max(1));
        for (f, (p, r)) in (first..).zip(frame_positions.zip(rotations.chunks_exact_mut(joints.max(1)))) {
            let (local_r, local_t) = (clip.frame_rotations(f), clip.frame_translations(f));
            for (j, (parent, source)) in plan.iter().enumerate() {
                let t = match source {
                    Ok(slot) => local_t[*slot],
                    Err(offset) => *offset,
                };
                // Parents precede their children (a `Skeleton` invariant): already posed.
                match parent {
                    None => {
                        p[j] = t;
                        r[j] = local_r[j];
                    }
                    Some(q) => {
                        let pr = r[*q];
                        p[j] = p[*q] + pr * t;
                        r[j] = pr * local_r[j];
                    }
                }
            }
        }
    };
    let block = FK_BLOCK * joints.max(1);
    if frames > 2 * FK_BLOCK {
        positions.par_chunks_mut(block).zip(rotations.par_chunks_mut(block)).enumerate().for_each(|(b, (p, r))| {
            pose_block(b * FK_BLOCK, p, r);
        });
    } else {
        pose_block(0, &mut positions, &mut rotations);
    }
    ModelPoses { frames, joints, positions, rotations }
}

/// Model-space positions and rotations of one local pose.
pub fn pose_to_model(skeleton: &Skeleton, pose: &LocalPose) -> (Vec<Vec3>, Vec<Quat>) {
    let n = skeleton.len();
    let mut p = vec![Vec3::ZERO; n];
    let mut r = vec![Quat::IDENTITY; n];
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let t = match skeleton.translation_slot(JointId(j)) {
            Some(s) => pose.translations[s],
            None => joint.offset,
        };
        match joint.parent {
            None => {
                p[j] = t;
                r[j] = pose.rotations[j];
            }
            Some(JointId(pa)) => {
                p[j] = p[pa] + r[pa] * t;
                r[j] = r[pa] * pose.rotations[j];
            }
        }
    }
    (p, r)
}
