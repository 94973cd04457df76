//! File formats: bytes in, [`Clip`](crate::model::Clip) out, and back. Readers report errors
//! with the line (BVH) or the object (glTF, FBX) they are on; writers keep each joint's
//! channel layout as the file had it.

pub mod bvh;
pub mod fbx;
pub mod gltf;
pub mod gltf_write;
mod material;
mod scene;

pub use bvh::{BvhError, BvhErrorKind, BvhFile, BvhWarning, read_bvh, write_bvh, write_bvh_to};
pub use fbx::{FbxError, FbxFile, FbxResolver, is_fbx, read_fbx, read_fbx_summary, read_fbx_with};
pub use gltf::{
    AnimationChoice, AnimationInfo, GltfError, GltfFile, GltfSource, MeshSummary, SceneReadOptions, SceneSummary,
    read_gltf, read_gltf_summary, split_glb_json,
};
pub use gltf_write::{GltfBytes, GltfLayout, GltfOutput, write_gltf_into, write_gltf_new};
pub use scene::Rebase;
