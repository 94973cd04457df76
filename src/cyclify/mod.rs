//! Cyclification (spec sections 4 to 6): the edit operations, the paper's three techniques,
//! the baselines they must beat, cycle extraction, the automatic choice, seam figures and
//! streams of loops with the root carried on.

mod auto;
mod baselines;
mod extract;
mod fidelity;
mod footlock;
mod forms;
mod metrics;
mod ops;
mod rig;
mod root;
mod stream;
mod techniques;

pub use auto::{
    BarTally, CategoryScores, CycleChoice, Cyclifier, CyclifyOptions, CyclifyReport, FootLock,
    LOCK_INTERIOR_ACCEL_LIMIT, MAX_WHOLE_CLIP_SECS, Method, MethodResult, bar_score, choose, fidelity_score,
    seam_score,
};
pub use baselines::{crossfade, inertialize, offset_linear, raw_cut, rest_spread};
pub use extract::{Candidate, candidate_cycles, choose_cycle};
pub use fidelity::{KEPT_RATIO, Limbs, NEAREST_TOLERANCE, POSE_SAMPLES, Take};

pub use footlock::{Anchor, Locked, PINNED, Pins, lock_feet, lock_feet_to};
pub use forms::{Facing, RootForm, RootSplit, figures_in_form};
pub use metrics::{
    COVERAGE_FLOOR, COVERAGE_LIMIT, Changes, FOOT_LOCK_OFFSET_LIMIT, FOOT_SKATE_FLOOR, FOOT_SKATE_LIMIT, Fidelity,
    INTERIOR_POP_LIMIT, MotionClass, PERIOD_LIMIT, Reach, Reference, SeamFigures, TURN_ERROR_LIMIT_DEG, features,
    features_with, foot_skate, foot_skate_allowed, seam_figures, seam_figures_against,
};
pub use ops::{
    Piece, RootBlend, Segment, TimeWarp, WeightCurve, append, mirror, mirror_events, mirror_frames, resample,
    sample_clip, sync_blend, turning,
};
pub use rig::Rig;
pub use root::{GroundTransform, RootPose, wrap_angle};
pub use stream::{Stream, stream, with_closing_frame};
pub use techniques::{CycleEvents, Neighbours, guided, mirrored, reversed};

use crate::model::ModelError;

/// The fewest frames a loop may have: fewer cannot hold a motion and its seam (the figures
/// need neighbouring frames either side of it).
pub const MIN_LOOP_FRAMES: usize = 8;

/// The most joint samples (frames times joints) a loop may hold: 1,048,576, almost five
/// minutes at 120 fps of a 30-joint skeleton. Every method makes a loop of the cycle's length
/// and `auto` keeps them side by side while it compares them, so this bounds what looping
/// takes (about 300 MB) whatever span `--cycle` names.
pub const MAX_LOOP_SAMPLES: usize = 1 << 20;

/// Why a loop could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CyclifyError {
    #[error("the two segments have {first} and {second} key events; a synchronised blend needs the same number")]
    EventCountMismatch { first: usize, second: usize },
    #[error("bad key events: {0}")]
    BadEvents(String),
    #[error("no complete cycle found: {0}")]
    NoCycle(String),
    #[error("the {method} technique needs {needs}")]
    NotApplicable { method: &'static str, needs: String },
    #[error("nothing to append")]
    Empty,
    #[error("the cycle {start_secs:.3}..{end_secs:.3} s lies outside the clip (0..{duration_secs:.3} s) or is empty")]
    BadCycle { start_secs: f64, end_secs: f64, duration_secs: f64 },
    #[error("a loop needs at least {MIN_LOOP_FRAMES} frames; the clip has {frames}")]
    TooShort { frames: usize },
    #[error(
        "the cycle {start_secs:.3}..{end_secs:.3} s is too short: it spans {frames:.1} frames and a loop needs at least \
         {MIN_LOOP_FRAMES} (check the key events or the span)"
    )]
    CycleTooShort { start_secs: f64, end_secs: f64, frames: f64 },
    #[error(
        "the cycle {start_secs:.3}..{end_secs:.3} s spans {frames} frames of {joints} joints, more than the \
         {MAX_LOOP_SAMPLES} joint samples a loop may hold; choose a shorter cycle"
    )]
    CycleTooLong { start_secs: f64, end_secs: f64, frames: usize, joints: usize },
    #[error("the neighbour fraction is {0}; it must be a number above 0 and at most 0.5 (of the cycle)")]
    BadNeighbourFraction(f64),
    /// A method's own error, already worded (it names the method).
    #[error("{0}")]
    MethodFailed(String),
    #[error(
        "the character cannot be turned to face {axis}: that is the clip's up axis or its opposite (it can face {choices})"
    )]
    BadFacing { axis: &'static str, choices: String },
    #[error(transparent)]
    Body(#[from] crate::kinematics::BodyError),
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Which form the output's root takes (spec section 8, "Roots for engines").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RootMode {
    /// The root moves and turns as captured; each repetition carries on from the last.
    #[default]
    Travel,
    /// Horizontal travel and the loop's turn removed, the first frame's ground position at the
    /// origin, for engines that drive the root.
    InPlace,
    /// Root motion: a root joint at the ground (added above the skeleton, or the skeleton's
    /// own top joint when it sits at the ground above the hips) carries the steady travel and
    /// turn; the hips keep everything else, as in place (Unreal's and Unity's convention).
    Motion,
}
