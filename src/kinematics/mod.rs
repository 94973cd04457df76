//! Forward kinematics and body measures: where every joint is in model space, which joints
//! are the feet and the pelvis, which way is up, and how tall the body is; a box body for
//! skeletons without a mesh; linear blend skinning on the CPU.

mod body;
mod bone_mesh;
mod fk;
mod skin;

pub use body::{Body, BodyError, Feet, FootChoice, ForeLegs, LengthUnit, find_quadruped};
pub use bone_mesh::bone_mesh;
pub use fk::{ModelPoses, forward_kinematics, pose_to_model};
pub use skin::{skin_vertices, skinning_matrices};

/// Skeletons the unit tests of this module share.
#[cfg(test)]
mod test_rigs {
    use crate::model::{Channel, Joint, JointId, Skeleton};
    use glam::Vec3;

    /// Hips (position and yaw channels) over a 10-unit leg that bends about X.
    pub fn hips_and_leg() -> Skeleton {
        Skeleton::new(vec![
            Joint {
                name: "Hips".into(),
                parent: None,
                offset: Vec3::ZERO,
                channels: vec![Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Yrotation],
                end_site: None,
            },
            Joint {
                name: "Leg".into(),
                parent: Some(JointId(0)),
                offset: Vec3::new(0.0, -10.0, 0.0),
                channels: vec![Channel::Xrotation],
                end_site: Some(Vec3::new(0.0, -10.0, 0.0)),
            },
        ])
        .unwrap()
    }
}
