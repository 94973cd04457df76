//! cyclify: makes motion-capture cycles loop seamlessly.
//!
//! Module map (dependencies point down the list only):
//! - [`math`]: quaternion, Euler and signal helpers; [`text`]: names and messages made safe to show;
//! - [`model`]: `Skeleton`, `Clip`, `SkinnedMesh`, validated constructors;
//! - [`kinematics`]: forward kinematics, feet, body measures;
//! - [`formats`]: BVH, glTF and FBX bytes to a `Clip` (and its meshes), BVH and glTF back;
//! - [`events`]: foot distance, key events, cycles, contacts;
//! - [`cyclify`]: the operations, techniques and baselines, `auto`, seam and fidelity figures,
//!   foot lock, streams of loops;
//! - [`io`]: the file-system edge (reading a clip with its path in errors, atomic writes);
//! - [`cli`] and `app` (feature `gui`): the shells.

pub mod cli;
pub mod cyclify;
pub mod events;
pub mod formats;
pub mod io;
pub mod kinematics;
pub mod math;
pub mod model;
pub mod text;

#[cfg(feature = "gui")]
pub mod app;
