//! Forward kinematics and body measures: where every joint is in model space, which joints
//! are the feet and the pelvis, which way is up, and how tall the body is; a box body for
//! skeletons without a mesh; linear blend skinning on the CPU.

mod body;
mod bone_mesh;
mod fk;
mod skin;

pub use body::{Body, BodyError, Feet, FootChoice, LengthUnit};
pub use bone_mesh::bone_mesh;
pub use fk::{ModelPoses, forward_kinematics, pose_to_model};
pub use skin::{skin_vertices, skinning_matrices};
