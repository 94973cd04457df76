//! The clip model: [`Skeleton`] (hierarchy, rest offsets, channel layout, left/right map),
//! [`Clip`] (per-frame parent-local rotations and translations), [`SkinnedMesh`] (a mesh
//! bound to a skeleton) and its [`Material`]s (base colour, [`Texture`]). All are validated at construction, so algorithms never re-check them.

mod clip;
mod frames;
mod material;
mod mesh;
mod skeleton;

pub use clip::{Clip, LocalPose};
pub use frames::Frames;
pub use material::{Image, ImageError, Material, MeshPart, Texture, Wrap};
pub use mesh::{INFLUENCES, MeshError, SkinnedMesh};
pub(crate) use skeleton::base_name as skeleton_base_name;
pub use skeleton::{Channel, Joint, JointId, Skeleton};

/// What can be wrong with data handed to a model constructor.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    #[error("the skeleton has no joints")]
    NoJoints,
    #[error("joint {joint} ('{name}') names parent {parent}, which does not come before it")]
    BadParent { joint: usize, name: String, parent: usize },
    #[error("joint 0 ('{0}') must be the root and have no parent")]
    RootHasParent(String),
    #[error("two joints are named '{0}'")]
    DuplicateName(String),
    #[error("joint '{name}' lists the channel {channel:?} twice")]
    DuplicateChannel { name: String, channel: Channel },
    #[error("joint '{0}' has a rest offset that is not finite")]
    NonFiniteOffset(String),
    #[error("the frame time {0} s is not a positive finite number")]
    BadFrameTime(f64),
    #[error("the clip has no frames")]
    NoFrames,
    #[error("{what}: expected {expected} values, got {got}")]
    WrongLength { what: &'static str, expected: usize, got: usize },
    #[error("frame {frame}, joint '{joint}': {what} is not finite or not a rotation")]
    BadValue { frame: usize, joint: String, what: &'static str },
}
