use crate::model::{Clip, JointId, LocalPose, Skeleton};
use glam::{Quat, Vec3};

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

/// Model-space positions and rotations of every joint on every frame.
pub fn forward_kinematics(clip: &Clip) -> ModelPoses {
    let skeleton = clip.skeleton();
    let joints = skeleton.len();
    let frames = clip.frame_count();
    let mut positions = vec![Vec3::ZERO; frames * joints];
    let mut rotations = vec![Quat::IDENTITY; frames * joints];
    let parents: Vec<Option<usize>> = skeleton.joints().iter().map(|j| j.parent.map(|p| p.0)).collect();
    for f in 0..frames {
        let local_r = clip.frame_rotations(f);
        let base = f * joints;
        for j in 0..joints {
            let t = clip.translation(f, JointId(j));
            match parents[j] {
                None => {
                    positions[base + j] = t;
                    rotations[base + j] = local_r[j];
                }
                Some(p) => {
                    let pr = rotations[base + p];
                    positions[base + j] = positions[base + p] + pr * t;
                    rotations[base + j] = pr * local_r[j];
                }
            }
        }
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
