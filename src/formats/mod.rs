//! File formats: bytes in, [`Clip`](crate::model::Clip) out, and back. Readers report errors
//! with the line they are on; writers keep each joint's channel layout as the file had it.

pub mod bvh;

pub use bvh::{BvhError, BvhErrorKind, BvhFile, BvhWarning, read_bvh, write_bvh, write_bvh_to};
