//! The forms a loop's root takes for engines (spec section 8, "Roots for engines"): travel as
//! captured, in place at the origin, and root motion on a root joint at the ground; each
//! optionally turned so that the character starts facing a chosen axis.
//!
//! All three come from one decomposition of the loop's root. The loop delta `D` (the ground
//! motion from the first frame to where the next repetition starts) is a turn about up and a
//! move on the ground; `A(u) = D^u` (`u` from 0 to 1 over the loop) is the steady motion
//! along the circular arc (a straight line when the loop does not turn) that carries the
//! first frame's ground frame onto the next repetition's, turning at a constant rate. Frame
//! `k` of `L` is then `A(k/L)` (the steady part, what root motion carries) times the frame
//! with `A(k/L)` taken out (what stays: periodic, since `A(1) = D`). Because `A(1 + u) = D A(u)`,
//! taking `A` out of repetitions played one after another gives the same smooth motion as the
//! travelling loop, seams included: nothing is removed as a straight line while the heading
//! is removed as a turn.

use super::{CyclifyError, GroundTransform, Piece, Rig, RootMode, RootPose};
use crate::model::Frames as _;
use glam::{Quat, Vec3};

/// An axis of the model (the clip's own coordinates: glTF's +Y up, +Z forward; BVH's as the
/// file has them) that the character can be turned to face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Facing {
    PlusX,
    MinusX,
    PlusY,
    MinusY,
    PlusZ,
    MinusZ,
}

impl Facing {
    pub const ALL: [Facing; 6] =
        [Facing::PlusX, Facing::MinusX, Facing::PlusY, Facing::MinusY, Facing::PlusZ, Facing::MinusZ];

    /// `+x`, `-x`, ... `-z`.
    pub fn name(self) -> &'static str {
        match self {
            Facing::PlusX => "+x",
            Facing::MinusX => "-x",
            Facing::PlusY => "+y",
            Facing::MinusY => "-y",
            Facing::PlusZ => "+z",
            Facing::MinusZ => "-z",
        }
    }

    /// The axis named `+x`, `-z`, `x` (meaning `+x`), ... (case ignored).
    pub fn parse(text: &str) -> Option<Facing> {
        let t = text.trim().to_ascii_lowercase();
        let t = if t.len() == 1 { format!("+{t}") } else { t };
        Facing::ALL.into_iter().find(|f| f.name() == t)
    }

    /// The unit vector along the axis.
    pub fn direction(self) -> Vec3 {
        match self {
            Facing::PlusX => Vec3::X,
            Facing::MinusX => Vec3::NEG_X,
            Facing::PlusY => Vec3::Y,
            Facing::MinusY => Vec3::NEG_Y,
            Facing::PlusZ => Vec3::Z,
            Facing::MinusZ => Vec3::NEG_Z,
        }
    }
}

impl std::fmt::Display for Facing {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How a loop's root is written: the form, and optionally the axis the character starts
/// facing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RootForm {
    pub mode: RootMode,
    /// Turn the loop about up so that its start heading (the first frame's, the hips' sway
    /// averaged out over the loop) faces this axis: in place and root motion about the origin
    /// (where the first frame stands), travelling about the first frame's ground position.
    pub face: Option<Facing>,
}

impl From<RootMode> for RootForm {
    fn from(mode: RootMode) -> RootForm {
        RootForm { mode, face: None }
    }
}

impl RootForm {
    /// The heading yaw (about the rig's up) the character is turned to face, or why it cannot
    /// face that axis (it is the clip's up or down).
    pub fn target_yaw(&self, rig: &Rig) -> Result<Option<f32>, CyclifyError> {
        let Some(face) = self.face else { return Ok(None) };
        let d = face.direction();
        if d.dot(rig.up).abs() > 0.5 {
            let choices: Vec<&str> =
                Facing::ALL.iter().filter(|f| f.direction().dot(rig.up).abs() < 0.5).map(|f| f.name()).collect();
            return Err(CyclifyError::BadFacing { axis: face.name(), choices: choices.join(", ") });
        }
        Ok(Some(rig.yaw_of(rig.ground(d))))
    }
}

/// The decomposition of one loop's root (see the module's documentation), in the frame of
/// the root's parent (the model frame, as for every operation on the root).
#[derive(Clone, Debug)]
pub struct RootSplit {
    /// Frames in the loop.
    pub frames: usize,
    /// The loop delta `D`, with the loop's turn wrapped into (-180, 180] degrees.
    pub delta: GroundTransform,
    /// Where the output is placed: the start's ground position moved to the origin (in place,
    /// root motion) and the start heading turned to face the axis asked for.
    pub place: GroundTransform,
    /// The start heading: the mean over the loop of each frame's heading with the steady
    /// turn taken out (the first frame's heading, the sway averaged out).
    pub start_yaw: f32,
}

impl RootSplit {
    /// The split of `piece`'s root, placed for `form`.
    pub fn new(rig: &Rig, piece: &Piece, form: &RootForm) -> Result<RootSplit, CyclifyError> {
        let n = piece.clip.frame_count().max(1);
        let start = piece.root(rig, 0);
        let mut delta =
            GroundTransform::between(rig, (start.ground, start.yaw), (piece.next_root.ground, piece.next_root.yaw));
        delta.yaw = super::wrap_angle(delta.yaw);
        let turn = delta.yaw;
        let (mut c, mut s) = (0.0f64, 0.0f64);
        for k in 0..n {
            let y = RootPose::of_frame(rig, &piece.clip, k).yaw - turn * k as f32 / n as f32;
            c += f64::from(y.cos());
            s += f64::from(y.sin());
        }
        let start_yaw = if c.hypot(s) > 1e-9 { s.atan2(c) as f32 } else { start.yaw };
        let turn_by = form.target_yaw(rig)?.map_or(0.0, |t| super::wrap_angle(t - start_yaw));
        let r = rig.yaw_rotation(turn_by);
        let place = match form.mode {
            // About the first frame's ground position: it stays where it was captured.
            RootMode::Travel => GroundTransform { yaw: turn_by, shift: start.ground - r * start.ground },
            RootMode::InPlace | RootMode::Motion => GroundTransform { yaw: turn_by, shift: -(r * start.ground) },
        };
        Ok(RootSplit { frames: n, delta, place, start_yaw })
    }

    /// `A(u)`: the steady part of the root `u` loops on (`A(0)` the identity, `A(1)` the loop
    /// delta), in the placed frame: `place A(u) place^-1`.
    pub fn steady(&self, rig: &Rig, u: f32) -> GroundTransform {
        let a = self.delta.power(rig, u);
        self.place.after(rig, &a.after(rig, &self.place.inverse(rig)))
    }

    /// The loop delta in the placed frame: `place D place^-1`.
    pub fn placed_delta(&self, rig: &Rig) -> GroundTransform {
        self.steady(rig, 1.0)
    }

    /// What frame `k` of the loop is moved by in place: `place A(k/L)^-1`.
    pub fn in_place(&self, rig: &Rig, k: usize) -> GroundTransform {
        let a = self.delta.power(rig, k as f32 / self.frames as f32);
        self.place.after(rig, &a.inverse(rig))
    }
}

/// A root rotation and translation (the root's parent frame) moved by a ground transform.
pub fn moved(rig: &Rig, t: &GroundTransform, q: Quat, p: Vec3) -> (Quat, Vec3) {
    let r = rig.yaw_rotation(t.yaw);
    ((r * q).normalize(), r * p + t.shift)
}

/// `report` with its figures measured on the form its loop is written in. In place, each loop
/// (the raw cut, every method's, the result) is measured with its steady travel and turn
/// taken out, against the raw cut in place: no travel or turn per loop, and the feet moving
/// over the ground as they do on a treadmill, in the raw cut as in the loop. Travelling and
/// root-motion loops move the body as captured (root motion only shares it between two
/// joints), so their figures are the report's own. The report's loops themselves are kept as
/// they were made (a [`super::Stream`] puts them in form as they are written).
pub fn figures_in_form(
    cyclifier: &super::Cyclifier,
    report: &super::CyclifyReport,
    form: &RootForm,
) -> Result<super::CyclifyReport, CyclifyError> {
    use rayon::prelude::*;
    if form.mode != RootMode::InPlace {
        return Ok(report.clone());
    }
    let rig = &cyclifier.rig;
    let in_place = |p: &Piece| -> Result<Piece, CyclifyError> {
        let clip = super::Stream::new(rig, p, *form, p.clip.frame_count())?.to_clip()?;
        Ok(Piece { next_root: RootPose::of_frame(rig, &clip, 0), clip })
    };
    let reference = cyclifier.reference(&in_place(&report.raw)?, &report.cycle);
    let figures = |p: &Piece| -> Result<super::SeamFigures, CyclifyError> {
        Ok(super::seam_figures_against(rig, &in_place(p)?, &reference))
    };
    let mut out = report.clone();
    let (before, after) = rayon::join(|| figures(&report.raw), || figures(&report.result));
    out.before = before?;
    out.after = after?;
    out.results.par_iter_mut().try_for_each(|r| -> Result<(), CyclifyError> {
        if let Ok((p, f)) = &mut r.outcome {
            *f = figures(p)?;
        }
        Ok(())
    })?;
    Ok(out)
}
