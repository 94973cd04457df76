//! Cyclification (spec sections 4 to 6): the edit operations, the paper's three techniques,
//! the baselines they must beat, cycle extraction, the automatic choice, seam figures and
//! streams of loops with the root carried on.

mod auto;
mod baselines;
mod extract;
mod fidelity;
mod footlock;
mod metrics;
mod ops;
mod rig;
mod root;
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
pub use metrics::{
    Changes, FOOT_LOCK_OFFSET_LIMIT, FOOT_SKATE_FLOOR, FOOT_SKATE_LIMIT, Fidelity, INTERIOR_POP_LIMIT, MotionClass,
    Reference, SeamFigures, TURN_ERROR_LIMIT_DEG, features, features_with, foot_skate, foot_skate_allowed,
    seam_figures, seam_figures_against,
};
pub use ops::{
    Piece, RootBlend, Segment, TimeWarp, WeightCurve, append, mirror, mirror_events, mirror_frames, resample,
    sample_clip, sync_blend, turning,
};
pub use rig::Rig;
pub use root::{GroundTransform, RootPose, wrap_angle};
pub use techniques::{CycleEvents, Neighbours, guided, mirrored, reversed};

use crate::model::{Clip, ModelError};

/// The fewest frames a loop may have: fewer cannot hold a motion and its seam (the figures
/// need neighbouring frames either side of it).
pub const MIN_LOOP_FRAMES: usize = 8;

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
    #[error("the neighbour fraction is {0}; it must be a number above 0 and at most 0.5 (of the cycle)")]
    BadNeighbourFraction(f64),
    /// A method's own error, already worded (it names the method).
    #[error("{0}")]
    MethodFailed(String),
    #[error(transparent)]
    Body(#[from] crate::kinematics::BodyError),
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Whether the output keeps the root's travel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RootMode {
    /// The root moves and turns as captured; each repetition carries on from the last.
    #[default]
    Travel,
    /// Horizontal travel and heading drift removed, for engines that drive the root.
    InPlace,
}

/// `repeats` plays of a loop, the root carried on from one to the next (Travel), or the loop
/// with its travel and heading drift removed and repeated in place (InPlace).
pub fn stream(rig: &Rig, piece: &Piece, repeats: usize, mode: RootMode) -> Result<Clip, CyclifyError> {
    let sk = piece.clip.skeleton_arc().clone();
    let n = piece.clip.frame_count();
    let start = piece.root(rig, 0);
    let delta = GroundTransform::between(rig, (start.ground, start.yaw), (piece.next_root.ground, piece.next_root.yaw));
    let (travel, drift) = {
        let (d, dy) = start.step_to(rig, &piece.next_root);
        (rig.yaw_rotation(start.yaw) * d, dy)
    };
    let reps = repeats.max(1);
    let mut rotations = Vec::with_capacity(n * reps * sk.len());
    let mut translations = Vec::with_capacity(n * reps * sk.translated_joints().len());
    let mut t = GroundTransform::IDENTITY;
    if mode == RootMode::Travel {
        // Each repetition is the loop moved rigidly (turned about up and shifted along the
        // ground): the root's rotation and position are, nothing else.
        let (nj, nt) = (sk.len(), sk.translated_joints().len());
        let slot = sk.translation_slot(rig.root);
        for _ in 0..reps {
            let turn = rig.yaw_rotation(t.yaw);
            for k in 0..n {
                let (rb, tb) = (rotations.len(), translations.len());
                rotations.extend_from_slice(piece.clip.frame_rotations(k));
                translations.extend_from_slice(piece.clip.frame_translations(k));
                rotations[rb + rig.root.0] = (turn * rotations[rb + rig.root.0]).normalize();
                if let Some(s) = slot {
                    translations[tb + s] = turn * translations[tb + s] + t.shift;
                }
            }
            t = delta.after(rig, &t);
        }
        debug_assert_eq!(rotations.len(), n * reps * nj);
        debug_assert_eq!(translations.len(), n * reps * nt);
        return Ok(Clip::new(sk, piece.clip.frame_time_secs(), rotations, translations)?);
    }
    for _ in 0..reps {
        for k in 0..n {
            let mut r = RootPose::of_frame(rig, &piece.clip, k);
            match mode {
                RootMode::Travel => r = t.apply(rig, &r),
                RootMode::InPlace => {
                    let u = k as f32 / n as f32;
                    r.ground -= travel * u;
                    r.yaw -= drift * u;
                }
            }
            r.push_frame(rig, &piece.clip, k, &mut rotations, &mut translations);
        }
        t = delta.after(rig, &t);
    }
    Ok(Clip::new(sk, piece.clip.frame_time_secs(), rotations, translations)?)
}

/// The loop with the pose that follows its last frame appended (the first frame of the next
/// repetition), for tools that want the closing frame repeated.
pub fn with_closing_frame(rig: &Rig, piece: &Piece, mode: RootMode) -> Result<Clip, CyclifyError> {
    let two = stream(rig, piece, 2, mode)?;
    Ok(two.slice(0, piece.clip.frame_count() + 1))
}
