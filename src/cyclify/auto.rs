//! The automatic layer: cycle choice, category scores, every applicable method, the best kept.

use super::extract::{Candidate, candidate_cycles, choose_cycle};
use super::fidelity::Take;
use super::fidelity::{KEPT_RATIO, Limbs, one_sided};
use super::metrics::{
    FOOT_LOCK_OFFSET_LIMIT, FOOT_SKATE_LIMIT, INTERIOR_POP_LIMIT, MotionClass, Reach, Reference, SeamFigures,
    TURN_ERROR_LIMIT_DEG, figures_but_pose_deviation, foot_skate_allowed, seam_figures_against,
};
use super::ops::{Piece, RootBlend, WeightCurve, mirror_frames, sample_clip};
use super::techniques::{CycleEvents, Neighbours, guided, mirrored, reversed};
use super::{CyclifyError, Rig, baselines};
use crate::events::{EventAnalysis, EventKind, EventOptions, KeyEvent, analyse};
use crate::kinematics::{FootChoice, ModelPoses, forward_kinematics, pose_to_model};
use crate::model::Clip;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::Arc;

/// A way to make a loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Every method tried, baselines included; the best against the bar kept, with the reason.
    // The rule is `choose` below (ALGORITHMS.md section 7).
    Auto,
    /// Guided by part of a neighbouring cycle.
    Guided,
    /// Mirrored half-cycle (walks, runs).
    Mirror,
    /// Reversed half-cycle (kicks, jump-turns, waves).
    Reverse,
    /// Offset spreading over the rest either side of the seam, the action left as captured
    /// (gestures that start and end at rest).
    Rest,
    /// Baseline: crossfade of the cycle's end into its start.
    Crossfade,
    /// Baseline: the start/end difference spread linearly.
    Offset,
    /// Baseline: offset spreading that also closes the velocity at the seam.
    Inertialize,
    /// Baseline: the cycle cut as it is.
    Raw,
}

impl Method {
    pub const ALL: [Method; 8] = [
        Method::Raw,
        Method::Crossfade,
        Method::Offset,
        Method::Inertialize,
        Method::Guided,
        Method::Mirror,
        Method::Reverse,
        Method::Rest,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Guided => "guided",
            Method::Mirror => "mirror",
            Method::Reverse => "reverse",
            Method::Rest => "rest",
            Method::Crossfade => "crossfade",
            Method::Offset => "offset",
            Method::Inertialize => "inertialize",
            Method::Raw => "raw",
        }
    }
}

/// Which cycle to loop.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum CycleChoice {
    /// The most typical candidate ([`choose_cycle`]).
    #[default]
    Auto,
    /// The candidate with this index (time order).
    Candidate(usize),
    /// A span by hand, seconds; its split is the event nearest its middle.
    Span { start_secs: f64, end_secs: f64 },
}

/// The largest `interior_accel` the automatic foot lock may leave in a loop (unless the loop
/// has more without it): a foot stopped on its pin too abruptly shows as a kink, a second
/// difference far above any the take has; 1.6 times the take's 99th percentile, the threshold
/// section 7 sets for a visible pop.
pub const LOCK_INTERIOR_ACCEL_LIMIT: f32 = 1.6;

/// Whether planted feet are pinned by leg IK after blending.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum FootLock {
    /// Where it lowers foot skate without raising the seam's step or acceleration ratio
    /// above the targets, nor the loop's `interior_accel` above [`LOCK_INTERIOR_ACCEL_LIMIT`]
    /// (or above the loop's own without the lock), nor losing fidelity, nor holding a foot
    /// farther than [`FOOT_LOCK_OFFSET_LIMIT`] from where the capture planted it
    /// (`SeamFigures::foot_lock_offset`).
    #[default]
    Auto,
    On,
    Off,
}

/// Settings of one cyclification.
#[derive(Clone, Debug, PartialEq)]
pub struct CyclifyOptions {
    pub method: Method,
    pub cycle: CycleChoice,
    pub blend: WeightCurve,
    /// Length of neighbour data for the guided technique and of the crossfade, as a fraction
    /// of the cycle (the paper: a fifth is enough).
    pub neighbour_fraction: f64,
    /// The reverse technique's root switch: blend the root (kick) or let it follow (jump-turn).
    pub reverse_root: RootBlend,
    pub foot_lock: FootLock,
    pub events: EventOptions,
}

impl Default for CyclifyOptions {
    fn default() -> Self {
        CyclifyOptions {
            method: Method::Auto,
            cycle: CycleChoice::Auto,
            blend: WeightCurve::Smoothstep,
            neighbour_fraction: 0.2,
            reverse_root: RootBlend::Blend,
            foot_lock: FootLock::Auto,
            events: EventOptions::default(),
        }
    }
}

/// The outcome of one method on the chosen cycle.
#[derive(Clone, Debug)]
pub struct MethodResult {
    pub method: Method,
    pub outcome: Result<(Piece, SeamFigures), String>,
}

impl MethodResult {
    /// The worst of the bar's figures over its limit ([`bar_score`]): at most 1 when the whole
    /// bar is met; infinite when the method produced no loop.
    pub fn score(&self) -> f32 {
        self.figures().map_or(f32::INFINITY, bar_score)
    }

    pub fn figures(&self) -> Option<&SeamFigures> {
        self.outcome.as_ref().ok().map(|(_, f)| f)
    }
}

/// The seam figures and foot skate over their limits, the worst of them: at most 1 when the
/// seam is invisible and the feet slide no more than in the original.
pub fn seam_score(f: &SeamFigures) -> f32 {
    let skate = f.foot_skate / foot_skate_allowed(f.foot_skate_original);
    (f.step_ratio / f.class.step_limit()).max(f.accel_ratio / f.class.accel_limit()).max(skate)
}

/// The fidelity figures over their limits, the worst of them (a side swapped counts as its
/// shortfall below 1.2): at most 1 when the loop keeps fidelity.
pub fn fidelity_score(f: &SeamFigures) -> f32 {
    let lateral = f.laterality.map_or(0.0, |r| KEPT_RATIO / r.max(1e-3));
    (f.interior_pop / INTERIOR_POP_LIMIT)
        .max(f.turn_error_deg.abs() / TURN_ERROR_LIMIT_DEG)
        .max(lateral)
        .max(f.pose_deviation / f.class.pose_deviation_limit())
}

/// [`seam_score`] and [`fidelity_score`], the worse of the two.
pub fn bar_score(f: &SeamFigures) -> f32 {
    seam_score(f).max(fidelity_score(f))
}

/// Whether `a` is worse than `b` on every figure the choice looks at.
fn worse_everywhere(a: &SeamFigures, b: &SeamFigures) -> bool {
    let lat = |f: &SeamFigures| f.laterality.unwrap_or(f32::INFINITY);
    a.step_ratio > b.step_ratio
        && a.accel_ratio > b.accel_ratio
        && a.foot_skate > b.foot_skate
        && a.deviation > b.deviation
        && a.interior_pop > b.interior_pop
        && a.turn_error_deg.abs() > b.turn_error_deg.abs()
        && a.pose_deviation > b.pose_deviation
        && (lat(a) < lat(b) || a.laterality.is_none() && b.laterality.is_none())
}

/// `auto`'s rule (spec section 7), and the one-line reason for its choice. A raw cut that
/// meets the whole bar is kept as it is. Otherwise: the methods that meet the whole bar, the
/// smallest deviation from the original among them; failing that, the methods that keep
/// fidelity, the best seam (lowest [`seam_score`]) among them; failing that, the lowest
/// [`bar_score`]. A method worse on every figure than another is never kept. The mirrored
/// technique is a candidate only for motion the category scores call symmetric, and never once
/// its loop has swapped a one-sided limb (laterality not kept).
pub fn choose(results: &[MethodResult], category: &CategoryScores) -> Option<(Method, String)> {
    let mirror_allowed = category.best() == Method::Mirror;
    let ok: Vec<(&MethodResult, &SeamFigures)> = results
        .iter()
        .filter(|r| r.method != Method::Mirror || mirror_allowed)
        .filter_map(|r| r.figures().map(|f| (r, f)))
        .collect();
    // Measured, so listed among the ruled out with their reasons, but never kept.
    let candidates: Vec<(&MethodResult, &SeamFigures)> =
        ok.iter().copied().filter(|(r, f)| r.method != Method::Mirror || f.laterality_kept()).collect();
    let ruled_out = |keep: Method| -> String {
        let why: Vec<String> = ok
            .iter()
            .filter(|(r, f)| r.method != keep && !f.meets_bar())
            .map(|(r, f)| format!("{} ({})", r.method.name(), f.misses().join(", ")))
            .collect();
        let mut why = if why.is_empty() { String::new() } else { format!("; ruled out: {}", why.join("; ")) };
        if !mirror_allowed && results.iter().any(|r| r.method == Method::Mirror) {
            let mut reasons = Vec::new();
            if category.mirror > category.reverse {
                reasons.push(format!(
                    "the motion is closer to its reversal ({:.3}) than to its mirror image ({:.3})",
                    category.reverse, category.mirror
                ));
            }
            if let Some(r) = category.one_sided.filter(|_| !category.gait) {
                reasons.push(format!("one-sided motion (laterality {r:.1})"));
            }
            if reasons.is_empty() {
                reasons.push("the category scores do not call the motion symmetric".to_string());
            }
            why.push_str(&format!("; mirror not used: {}", reasons.join(", and ")));
        }
        why
    };
    if let Some((r, _)) = candidates.iter().find(|(r, f)| r.method == Method::Raw && f.meets_bar()) {
        return Some((r.method, "the raw cut is already a clean loop (every figure within the bar)".into()));
    }
    let by = |key: fn(&SeamFigures) -> f32| {
        move |a: &&(&MethodResult, &SeamFigures), b: &&(&MethodResult, &SeamFigures)| key(a.1).total_cmp(&key(b.1))
    };
    let passing: Vec<_> = candidates.iter().filter(|(_, f)| f.meets_bar()).collect();
    let faithful: Vec<_> = candidates.iter().filter(|(_, f)| f.keeps_fidelity()).collect();
    let (pick, why) = if let Some(p) = passing.iter().copied().min_by(by(|f| f.deviation)) {
        (p, format!("meets the whole bar with the smallest deviation ({:.2}%)", p.1.deviation))
    } else if let Some(p) = faithful.iter().copied().min_by(by(seam_score)) {
        (p, format!("keeps fidelity with the best seam, but misses {}", p.1.misses().join(", ")))
    } else {
        let p = candidates.iter().min_by(by(bar_score))?;
        (p, format!("no method keeps fidelity; the least bad misses {}", p.1.misses().join(", ")))
    };
    // Never a method worse on every figure than another one.
    let mut pick = pick;
    while let Some(better) = candidates.iter().find(|(_, f)| worse_everywhere(pick.1, f)) {
        pick = better;
    }
    Some((pick.0.method, format!("{}{}", why, ruled_out(pick.0.method))))
}

/// Mean distance (body heights) of the second half-cycle B against the time-warped `Mirror(A)`
/// and against `Reverse(A)`, compared as short pieces of motion (a pose and the pose an eighth
/// of the half-cycle later, both in the first one's root frame, so that the direction of travel
/// and of every limb's motion counts, not only the poses): the smaller says which technique
/// suits the motion. Gait is mirror material (B is A with the sides swapped, moving the same
/// way); a kick or a wave is reverse material (B is A played backwards). A walk whose body is
/// turned well away from its direction of travel (a side walk) is neither: its steps are not
/// mirror images of each other, and its mirror image walks straighter than it does.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CategoryScores {
    pub mirror: f32,
    pub reverse: f32,
    /// The raw cut's laterality (its busier side's speed over the other's, for the most
    /// one-sided limb pair that counts as one-sided; see `SeamFigures::laterality`), `None` when
    /// every limb pair moves alike on both sides.
    pub one_sided: Option<f32>,
    /// Whether the cycle runs between foot strikes (see [`Cyclifier::cycle_is_gait`]).
    pub gait: bool,
}

impl CategoryScores {
    /// The mirrored technique for motion that is symmetric over the cycle: closer to its mirror
    /// image than to its reversal, and either gait or with no one-sided limb (a left-hand wave
    /// stays a left-hand wave; in a walk the legs make the category, and a hand busier on one
    /// side is kept by the `laterality` figure, which a mirrored loop that swaps it fails).
    /// Else the reversed one.
    pub fn best(&self) -> Method {
        if (self.gait || self.one_sided.is_none()) && self.mirror <= self.reverse {
            Method::Mirror
        } else {
            Method::Reverse
        }
    }
}

/// Everything one run produced.
#[derive(Clone, Debug)]
pub struct CyclifyReport {
    pub candidates: Vec<Candidate>,
    /// Index into `candidates`, or `None` for a span by hand.
    pub chosen: Option<usize>,
    pub cycle: CycleEvents,
    pub category: CategoryScores,
    /// The raw cut of the cycle and its figures: the "before".
    pub raw: Piece,
    pub before: SeamFigures,
    /// Every method tried, in [`Method::ALL`] order.
    pub results: Vec<MethodResult>,
    /// The method whose loop is `result`.
    pub method: Method,
    /// Why `auto` chose `method` (which figures ruled the others out), or that it was asked for.
    pub reason: String,
    pub result: Piece,
    pub after: SeamFigures,
}

/// The longest span, seconds, taken as the cycle of a clip with no complete cycle (see
/// `Cyclifier::cycle`): a longer take is looped over its first 30 seconds.
pub const MAX_WHOLE_CLIP_SECS: f64 = 30.0;

/// A clip prepared for cyclification: its rig and key events.
///
/// A gait clip whose detected events hold no complete cycle (a clip trimmed to about one
/// cycle, or an exported loop) is taken as a loop: the clip is played twice, the root carried
/// on, and the events are detected on that, so that whole cycles with neighbours exist
/// (`wrapped` says so; times then refer to the doubled clip).
pub struct Cyclifier {
    pub clip: Clip,
    pub rig: Rig,
    pub events: Vec<KeyEvent>,
    pub is_gait: bool,
    pub wrapped: bool,
    /// The span of usable capture (seconds): the clip less broken frames at its ends.
    pub data: (f64, f64),
    /// For a clip taken as a loop (`wrapped`), where the first play ends and the second
    /// begins (seconds): the clip's own seam, which no neighbour data may cross.
    pub junction: Option<f64>,
    /// The usable capture's pose features, measured once for the fidelity figures of every
    /// method: the frames `take_frames` of the clip.
    pub take: Arc<Take>,
    pub take_frames: std::ops::Range<usize>,
    /// The take's hands and feet (`Reach::limb_ends` of each frame's pose features, frame
    /// after frame): where `coverage` and `period` look around a cycle.
    pub limb_track: Arc<Vec<glam::Vec3>>,
}

impl Cyclifier {
    /// Detects the key events (or takes the given ones: hand edits are never re-detected).
    pub fn new(clip: &Clip, options: &EventOptions, events: Option<Vec<KeyEvent>>) -> Result<Cyclifier, CyclifyError> {
        if clip.frame_count() < super::MIN_LOOP_FRAMES {
            return Err(CyclifyError::TooShort { frames: clip.frame_count() });
        }
        let poses = forward_kinematics(clip);
        let mut rig = Rig::with_poses(clip, &poses, &options.feet)?;
        let folded = super::rig::fold_moving_ancestors(clip, rig.root);
        if let Some(f) = &folded {
            rig = Rig::with_poses(f, &poses, &options.feet)?;
        }
        let clip = folded.as_ref().unwrap_or(clip);
        let given = events.is_some();
        // The usable span and the take are measured while the key events are found: neither
        // needs the other.
        let mut c = Cyclifier::unmeasured(clip.clone(), rig, Vec::new(), false);
        let (found, (data, (take, take_frames, limb_track))) = rayon::join(
            || -> Result<(Vec<KeyEvent>, bool), CyclifyError> {
                Ok(match events {
                    Some(e) => {
                        let gait = e.iter().any(|e| e.kind == crate::events::EventKind::Strike);
                        (e, gait)
                    }
                    None => {
                        let a: EventAnalysis = analyse(clip, &poses, options)?;
                        (a.events, a.is_gait)
                    }
                })
            },
            || {
                let data = c.usable_span_with(&poses);
                (data, c.take_of(data, &poses))
            },
        );
        c.data = data;
        (c.events, c.is_gait) = found?;
        (c.take, c.take_frames, c.limb_track) = (take, take_frames, limb_track);
        let is_gait = c.is_gait;
        if !given && is_gait && candidate_cycles(&c.events).is_empty() {
            let (a, b, _) = c.whole_clip_span_with(&poses);
            let once = baselines::raw_cut(&c.rig, &c.clip, a, b)?;
            let twice = super::stream(&c.rig, &once, 2, super::RootMode::Travel)?;
            let twice_poses = forward_kinematics(&twice);
            let analysis = analyse(&twice, &twice_poses, options)?;
            if !candidate_cycles(&analysis.events).is_empty() {
                let mut w = Cyclifier::measured(twice, c.rig, analysis.events, true, &twice_poses);
                w.wrapped = true;
                w.data = (0.0, w.clip.duration_secs() - w.clip.frame_time_secs());
                w.junction = Some(once.clip.duration_secs());
                // The take is the clip itself (the second play holds the same poses; the seam
                // between the plays is not capture).
                w.data.1 = once.clip.duration_secs() - w.clip.frame_time_secs();
                w.measure_take(&twice_poses);
                w.data.1 = w.clip.duration_secs() - w.clip.frame_time_secs();
                return Ok(w);
            }
        }
        Ok(c)
    }

    /// A cyclifier with a rig measured with the given feet.
    pub fn with_feet(clip: &Clip, feet: &FootChoice, events: Vec<KeyEvent>) -> Result<Cyclifier, CyclifyError> {
        if clip.frame_count() < super::MIN_LOOP_FRAMES {
            return Err(CyclifyError::TooShort { frames: clip.frame_count() });
        }
        let poses = forward_kinematics(clip);
        let mut rig = Rig::with_poses(clip, &poses, feet)?;
        let folded = super::rig::fold_moving_ancestors(clip, rig.root);
        if let Some(f) = &folded {
            rig = Rig::with_poses(f, &poses, feet)?;
        }
        let clip = folded.as_ref().unwrap_or(clip);
        let is_gait = events.iter().any(|e| e.kind == crate::events::EventKind::Strike);
        Ok(Cyclifier::measured(clip.clone(), rig, events, is_gait, &poses))
    }

    /// The usable span and the take measured from the clip's poses.
    fn measured(clip: Clip, rig: Rig, events: Vec<KeyEvent>, is_gait: bool, poses: &ModelPoses) -> Cyclifier {
        let mut c = Cyclifier::unmeasured(clip, rig, events, is_gait);
        c.data = c.usable_span_with(poses);
        c.measure_take(poses);
        c
    }

    /// A cyclifier whose usable span and take are still to be measured.
    fn unmeasured(clip: Clip, rig: Rig, events: Vec<KeyEvent>, is_gait: bool) -> Cyclifier {
        Cyclifier {
            clip,
            rig,
            events,
            is_gait,
            wrapped: false,
            data: (0.0, 0.0),
            junction: None,
            take: Arc::new(Take::new(&[])),
            take_frames: 0..0,
            limb_track: Arc::new(Vec::new()),
        }
    }

    fn measure_take(&mut self, poses: &ModelPoses) {
        (self.take, self.take_frames, self.limb_track) = self.take_of(self.data, poses);
    }

    /// The pose features of the usable span `data` (seconds), measured, and its frames.
    #[allow(clippy::type_complexity)]
    fn take_of(
        &self,
        data: (f64, f64),
        poses: &ModelPoses,
    ) -> (Arc<Take>, std::ops::Range<usize>, Arc<Vec<glam::Vec3>>) {
        let dt = self.clip.frame_time_secs();
        let last = self.clip.frame_count() - 1;
        let first = ((data.0 / dt - 1e-6).ceil().max(0.0) as usize).min(last);
        let end = ((data.1 / dt + 1e-6).floor() as usize).clamp(first, last);
        let (take, track) = rayon::join(
            || Arc::new(Take::of_poses(&self.rig, &self.clip, poses, first..end + 1)),
            || {
                let ends = Reach::limb_ends(&self.rig);
                let mut features: Vec<glam::Vec3A> = Vec::new();
                let mut track = Vec::with_capacity((end + 1 - first) * ends.len());
                for f in first..=end {
                    features.clear();
                    let (r, t) = (self.clip.rotation(f, self.rig.root), self.clip.translation(f, self.rig.root));
                    self.rig.features_into(poses.frame_positions(f), r, t, &mut features);
                    track.extend(ends.iter().map(|&j| glam::Vec3::from(features[j])));
                }
                Arc::new(track)
            },
        );
        (take, first..end + 1, track)
    }

    fn usable_span_with(&self, poses: &crate::kinematics::ModelPoses) -> (f64, f64) {
        let (a, b, _) = self.whole_clip_span_with(poses);
        (a, b.min(self.clip.duration_secs() - self.clip.frame_time_secs()))
    }

    /// Refuses a cycle `[a, b)` of fewer frames than a loop needs, or of more joint samples
    /// than [`super::MAX_LOOP_SAMPLES`].
    fn long_enough(&self, a: f64, b: f64) -> Result<(), CyclifyError> {
        let frames = (b - a) / self.clip.frame_time_secs();
        if frames < super::MIN_LOOP_FRAMES as f64 - 0.5 {
            return Err(CyclifyError::CycleTooShort { start_secs: a, end_secs: b, frames });
        }
        let joints = self.clip.skeleton().len();
        if frames * joints as f64 > super::MAX_LOOP_SAMPLES as f64 {
            return Err(CyclifyError::CycleTooLong {
                start_secs: a,
                end_secs: b,
                frames: frames.round() as usize,
                joints,
            });
        }
        Ok(())
    }

    /// The cycle the options choose, with the candidate list.
    pub fn cycle(&self, choice: &CycleChoice) -> Result<(Vec<Candidate>, Option<usize>, CycleEvents), CyclifyError> {
        let cycles = candidate_cycles(&self.events);
        let duration = self.clip.duration_secs() - self.clip.frame_time_secs();
        match choice {
            CycleChoice::Span { start_secs, end_secs } => {
                let (a, b) = (*start_secs, *end_secs);
                if !(a >= 0.0 && b <= &self.clip.duration_secs() + 1e-9 && b > a) {
                    return Err(CyclifyError::BadCycle { start_secs: a, end_secs: b, duration_secs: duration });
                }
                self.long_enough(a, b)?;
                let candidates =
                    if cycles.is_empty() { Vec::new() } else { choose_cycle(&self.rig, &self.clip, cycles)?.0 };
                Ok((candidates, None, self.span_cycle(a, b, None)?))
            }
            _ if cycles.is_empty() => {
                // No complete cycle among the events: the clip is (about) one cycle itself, or
                // a motion the feet do not mark (a bow, a wave). Take the whole clip, less any
                // broken frames at its ends (at most its first MAX_WHOLE_CLIP_SECS), split at its
                // most extreme pose.
                let (a, b, extreme) = self.whole_clip_span();
                self.long_enough(a, b)?;
                let cycle = self.span_cycle(a, b, Some(extreme))?;
                let candidates = choose_cycle(&self.rig, &self.clip, vec![cycle.clone()])?.0;
                Ok((candidates, Some(0), cycle))
            }
            _ => {
                let (candidates, best) = choose_cycle(&self.rig, &self.clip, cycles)?;
                let index = match choice {
                    CycleChoice::Candidate(i) if *i < candidates.len() => *i,
                    CycleChoice::Candidate(i) => {
                        return Err(CyclifyError::NoCycle(format!(
                            "there is no candidate {i}; there are {}",
                            candidates.len()
                        )));
                    }
                    _ => best,
                };
                let cycle = candidates[index].cycle.clone();
                self.long_enough(cycle.start(), cycle.end())?;
                Ok((candidates, Some(index), cycle))
            }
        }
    }

    /// The span `[a, b]` as a cycle: the events strictly inside if they make a whole cycle, else
    /// split at the event nearest the middle, or at `extreme`, or at the middle.
    fn span_cycle(&self, a: f64, b: f64, extreme: Option<f64>) -> Result<CycleEvents, CyclifyError> {
        let inner: Vec<f64> = self.events.iter().map(|e| e.t_secs).filter(|t| *t > a + 1e-6 && *t < b - 1e-6).collect();
        if inner.len() % 2 == 1 {
            let mut ev = vec![a];
            ev.extend(inner);
            ev.push(b);
            return CycleEvents::new(ev);
        }
        let centre = 0.5 * (a + b);
        let mid = inner
            .iter()
            .copied()
            .chain(extreme)
            .min_by(|x, y| (x - centre).abs().total_cmp(&(y - centre).abs()))
            .filter(|m| (m - centre).abs() < 0.3 * (b - a))
            .unwrap_or(centre);
        CycleEvents::from_three(a, mid, b)
    }

    /// The whole clip without broken end frames (within the first or last ten frames, a pose
    /// jump that the motion around it does not keep up and no body makes, like a T-pose frame
    /// left at the start) or a repeated closing frame, and the time of its
    /// pose farthest from the start.
    ///
    /// A take longer than [`MAX_WHOLE_CLIP_SECS`] (standing for an hour, a slow gesture) is
    /// taken for its first `MAX_WHOLE_CLIP_SECS` only: a loop need not be as long as the take,
    /// and the cost of what follows grows with the span.
    fn whole_clip_span(&self) -> (f64, f64, f64) {
        let dt = self.clip.frame_time_secs();
        // Room for broken frames trimmed at the start.
        let head = (MAX_WHOLE_CLIP_SECS / dt).round() as usize + 12;
        if self.clip.frame_count() <= head {
            return self.whole_clip_span_with(&forward_kinematics(&self.clip));
        }
        let mut first = Cyclifier::unmeasured(self.clip.slice(0, head), self.rig.clone(), Vec::new(), self.is_gait);
        first.data = self.data;
        let (a, b, far) = first.whole_clip_span_with(&forward_kinematics(&first.clip));
        let b = b.min(a + MAX_WHOLE_CLIP_SECS);
        (a, b, far.min(b))
    }

    fn whole_clip_span_with(&self, poses: &crate::kinematics::ModelPoses) -> (f64, f64, f64) {
        let n = self.clip.frame_count();
        let feature = |f: usize| {
            self.rig.features_of(poses.frame_positions(f), &super::root::RootPose::of_frame(&self.rig, &self.clip, f))
        };
        let dist = |a: &[Vec3], b: &[Vec3]| {
            (a.iter().zip(b).map(|(x, y)| x.distance_squared(*y)).sum::<f32>() / a.len() as f32).sqrt()
        };
        let step = |k: usize| dist(&feature(k), &feature(k + 1));
        // The median step from at most 256 evenly spread frame pairs.
        let stride = (n / 256).max(1);
        let sampled: Vec<f32> = (0..n.saturating_sub(1)).step_by(stride).map(step).collect();
        let median = crate::math::percentile(&sampled, 0.5).max(1e-9);
        // Broken: any of the first (last) ten frames from which a jump follows that no body
        // makes (over eight times the median step, over three times the median of the ten
        // steps after it, or before it at the end, and faster than a body height per second
        // for the joints' root mean square), and every frame before (after) it: a T-pose can
        // take a few frames to blend out, with a quieter step among them, while a gesture that
        // starts fast and slows into a hold is motion.
        let dt = self.clip.frame_time_secs() as f32;
        let typical =
            |range: std::ops::Range<usize>| crate::math::percentile(&range.map(step).collect::<Vec<_>>(), 0.5);
        let jump = |k: usize, around: f32| step(k) > 8.0 * median && step(k) > 3.0 * around && step(k) > dt;
        let broken_after = |k: usize| jump(k, typical(k + 1..(k + 11).min(n - 1)));
        let broken_before = |k: usize| jump(k, typical(k.saturating_sub(10)..k));
        let first = (0..n.saturating_sub(1).min(10)).rfind(|&k| broken_after(k)).map_or(0, |k| k + 1);
        let last =
            (1..n).rev().take(10).filter(|&k| k > first + 4 && broken_before(k - 1)).min().map_or(n - 1, |k| k - 1);
        let start = feature(first);
        let far = (first..=last)
            .step_by(stride)
            .map(|k| (dist(&feature(k), &start), k))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(first, |(_, k)| k);
        let dt = self.clip.frame_time_secs();
        // The clip's own end: a clip that holds one loop wraps from its last frame to its first,
        // unless its last frame repeats its first (a loop exported with its closing frame).
        let repeats_first = last == n - 1 && last > first && dist(&feature(last), &start) < 0.1 * median;
        let end = if last == n - 1 && !repeats_first { n as f64 * dt } else { last as f64 * dt };
        (first as f64 * dt, end, far as f64 * dt)
    }

    /// Runs one method on a cycle.
    pub fn run_method(
        &self,
        method: Method,
        cycle: &CycleEvents,
        options: &CyclifyOptions,
    ) -> Result<Piece, CyclifyError> {
        let (rig, clip) = (&self.rig, &self.clip);
        let (a, b) = (cycle.start(), cycle.end());
        let cycle5 = || {
            if cycle.events.len() == 3 {
                CycleEvents::from_three(cycle.events[0], cycle.events[1], cycle.events[2])
            } else {
                Ok(cycle.clone())
            }
        };
        // Neighbour data never reaches across the seam of a clip taken as a loop.
        let data = match self.junction {
            Some(j) if j <= a + 1e-9 => (self.data.0.max(j), self.data.1),
            Some(j) if j >= b - 1e-9 => (self.data.0, self.data.1.min(j)),
            _ => self.data,
        };
        match method {
            Method::Raw => baselines::raw_cut(rig, clip, a, b),
            Method::Crossfade => baselines::crossfade(rig, clip, a, b, options.neighbour_fraction, data),
            Method::Offset => baselines::offset_linear(rig, clip, a, b),
            Method::Inertialize => baselines::inertialize(rig, clip, a, b),
            Method::Guided => {
                let events: Vec<f64> = self.events.iter().map(|e| e.t_secs).collect();
                let neighbours = Neighbours { data, events: &events };
                guided(rig, clip, &cycle5()?, options.neighbour_fraction, options.blend, false, &neighbours)
            }
            Method::Mirror => mirrored(rig, clip, &cycle5()?, options.blend),
            Method::Reverse => reversed(rig, clip, cycle, options.blend, options.reverse_root),
            Method::Rest => baselines::rest_spread(rig, clip, a, b),
            Method::Auto => Err(CyclifyError::NotApplicable { method: "auto", needs: "a concrete method".into() }),
        }
    }

    /// Whether a cycle runs between foot strikes (gait) rather than other key events.
    pub fn cycle_is_gait(&self, cycle: &CycleEvents) -> bool {
        // A gait clip's own wrap is gait too, wherever the clip starts.
        self.events.iter().any(|e| e.kind == EventKind::Strike && (e.t_secs - cycle.start()).abs() < 1e-6)
            || (self.is_gait && {
                let own = self.own_wrap_span();
                (cycle.start() - own.0).abs() < 1e-6 && (cycle.end() - own.1).abs() < 1e-6
            })
    }

    /// The span of the clip's own wrap (seconds): the whole clip (a closing frame that repeats
    /// the first pose dropped), or for a clip taken as a loop its first play.
    fn own_wrap_span(&self) -> (f64, f64) {
        match self.junction {
            Some(j) => (0.0, j),
            None => {
                let (a, b, _) = self.whole_clip_span();
                (a, b)
            }
        }
    }

    /// The category scores of a cycle.
    pub fn category(&self, cycle: &CycleEvents) -> Result<CategoryScores, CyclifyError> {
        let (rig, clip) = (&self.rig, &self.clip);
        let (frames, offset) = super::techniques::span_of(clip, cycle.start(), cycle.end());
        let mirrored_clip = mirror_frames(rig, clip, frames)?;
        let sk = clip.skeleton();
        let first = cycle.first_half();
        let second = cycle.second_half();
        // A short piece of motion: the pose at `t0` and the pose at `t1`, both in the root frame
        // at `t0` (so the travel between them counts, and which way the motion runs).
        let snippet = |c: &Clip, t0: f64, t1: f64| -> Vec<Vec3> {
            let (pose, root) = sample_clip(rig, c, t0);
            let (next, _) = sample_clip(rig, c, t1);
            let mut out = rig.features_of(&pose_to_model(sk, &pose).0, &root);
            out.extend(rig.features_of(&pose_to_model(sk, &next).0, &root));
            out
        };
        let at = |ev: &[f64], p: f64| {
            let n = ev.len() - 1;
            let k = ((p * n as f64).floor() as usize).min(n - 1);
            let f = p * n as f64 - k as f64;
            ev[k] + f * (ev[k + 1] - ev[k])
        };
        const SAMPLES: usize = 16;
        const STEP: f64 = 1.0 / 8.0;
        let (mut dm, mut dr) = (0f32, 0f32);
        for s in 0..SAMPLES {
            let p = (s as f64 + 0.5) / SAMPLES as f64 * (1.0 - STEP);
            let b = snippet(clip, at(&second, p), at(&second, p + STEP));
            let m = snippet(&mirrored_clip, at(&first, p) - offset, at(&first, p + STEP) - offset);
            let r = snippet(clip, at(&first, 1.0 - p), at(&first, 1.0 - p - STEP));
            let d = |x: &[Vec3]| x.iter().zip(&b).map(|(u, v)| u.distance(*v)).sum::<f32>() / b.len() as f32;
            dm += d(&m);
            dr += d(&r);
        }
        let raw = Piece::cut(rig, clip, cycle.start(), cycle.end())?;
        let limbs = Limbs::of(rig);
        let one_sided = one_sided(&limbs.speeds(&super::metrics::features(rig, &raw.clip), clip.frame_time_secs()))
            .iter()
            .map(|s| s.2)
            .reduce(f32::max);
        Ok(CategoryScores {
            mirror: dm / SAMPLES as f32,
            reverse: dr / SAMPLES as f32,
            one_sided,
            gait: self.cycle_is_gait(cycle),
        })
    }

    /// Chooses the cycle, runs the requested method (or every one, for `auto`) and measures.
    ///
    /// With `auto` for both the cycle and the method, a cycle on which no method meets the
    /// whole bar is not the last word: the whole clip (first, for motion other than gait: a
    /// gesture's natural loop is the whole action, rest to rest) and the next most typical
    /// candidates (up to three) are tried, and the first on which a loop meets the bar is kept,
    /// the reason saying so. Otherwise the most typical cycle's report stands.
    pub fn run(&self, options: &CyclifyOptions) -> Result<CyclifyReport, CyclifyError> {
        let fraction = options.neighbour_fraction;
        if !(fraction > 0.0 && fraction <= 0.5) {
            return Err(CyclifyError::BadNeighbourFraction(fraction));
        }
        if options.method == Method::Auto
            && options.cycle == CycleChoice::Auto
            && let Some(r) = self.own_wrap(options)
        {
            return Ok(r);
        }
        let (candidates, chosen, cycle) = self.cycle(&options.cycle)?;
        let first = self.run_on(candidates, chosen, cycle, options)?;
        if options.method != Method::Auto || options.cycle != CycleChoice::Auto || first.after.meets_bar() {
            return Ok(first);
        }
        let (a, b, extreme) = self.whole_clip_span();
        let whole = self.span_cycle(a, b, Some(extreme)).ok().filter(|w| *w != first.cycle);
        let mut others: Vec<usize> = (0..first.candidates.len()).filter(|i| Some(*i) != first.chosen).collect();
        others.sort_by(|i, j| first.candidates[*i].score.total_cmp(&first.candidates[*j].score));
        let mut tries: Vec<(Option<usize>, CycleEvents, String)> = others
            .into_iter()
            .take(3)
            .map(|i| (Some(i), first.candidates[i].cycle.clone(), format!("candidate #{i}")))
            .collect();
        if let Some(w) = whole {
            let entry = (None, w, "the whole clip".to_string());
            if self.is_gait { tries.push(entry) } else { tries.insert(0, entry) }
        }
        for (index, cycle, label) in tries {
            let Ok(mut r) = self.run_on(first.candidates.clone(), index, cycle, options) else { continue };
            if r.after.meets_bar() {
                r.reason = format!(
                    "{label} ({:.3}..{:.3} s): {}; the most typical cycle ({:.3}..{:.3} s) had no loop within the bar \
                     (its best, {}, misses {})",
                    r.cycle.start(),
                    r.cycle.end(),
                    r.reason,
                    first.cycle.start(),
                    first.cycle.end(),
                    first.method.name(),
                    first.after.misses().join(", ")
                );
                return Ok(r);
            }
        }
        Ok(first)
    }

    /// The clip's own wrap (spec section 8): the whole clip, its last frame joined to its
    /// first (a closing frame that repeats the first pose dropped), as a raw loop; the report
    /// on it when it meets the whole bar, `None` otherwise. An authored loop comes back whole
    /// and unchanged. Not tried for a clip longer than [`MAX_WHOLE_CLIP_SECS`].
    fn own_wrap(&self, options: &CyclifyOptions) -> Option<CyclifyReport> {
        let (a, b) = self.own_wrap_span();
        if b - a > MAX_WHOLE_CLIP_SECS + 1e-9 || self.long_enough(a, b).is_err() {
            return None;
        }
        let cycle = self.span_cycle(a, b, None).ok()?;
        let raw = self.run_method(Method::Raw, &cycle, options).ok()?;
        if !seam_figures_against(&self.rig, &raw, &self.reference(&raw, &cycle)).meets_bar() {
            return None;
        }
        let candidates = candidate_cycles(&self.events);
        let candidates =
            if candidates.is_empty() { Vec::new() } else { choose_cycle(&self.rig, &self.clip, candidates).ok()?.0 };
        // Every method is measured beside it (for the tables); the rule keeps a raw cut that
        // meets the whole bar.
        let mut r = self.run_on(candidates, None, cycle, options).ok()?;
        if r.method != Method::Raw {
            return None;
        }
        r.reason = format!(
            "the clip is already a loop: its own wrap ({:.3}..{:.3} s) meets the whole bar, so it comes back unchanged",
            a, b
        );
        Some(r)
    }

    /// What the figures of every loop of `cycle` are measured against: its raw cut `raw`
    /// ([`Method::Raw`]), the take, and the bar of the cycle's class.
    pub fn reference(&self, raw: &Piece, cycle: &CycleEvents) -> Reference {
        let class = if self.cycle_is_gait(cycle) { MotionClass::Gait } else { MotionClass::Other };
        let take_start =
            ((cycle.start() / self.clip.frame_time_secs()).round() as usize).saturating_sub(self.take_frames.start);
        let reach =
            Reach::around(&self.rig, &self.limb_track, take_start, raw.clip.frame_count(), self.clip.frame_time_secs());
        Reference::with_take(&self.rig, raw, self.take.clone(), take_start, class, reach)
    }

    /// [`Cyclifier::run`] on one cycle.
    fn run_on(
        &self,
        candidates: Vec<Candidate>,
        chosen: Option<usize>,
        cycle: CycleEvents,
        options: &CyclifyOptions,
    ) -> Result<CyclifyReport, CyclifyError> {
        self.long_enough(cycle.start(), cycle.end())?;
        let raw = self.run_method(Method::Raw, &cycle, options)?;
        let (reference, standing) = rayon::join(|| self.reference(&raw, &cycle), || stands_in_place(&self.rig, &raw));
        let methods: Vec<Method> =
            if options.method == Method::Auto { Method::ALL.to_vec() } else { vec![options.method] };
        // The category scores and the raw cut's figures are measured while the methods run (the
        // raw cut's result is filled in from its figures once they are known).
        let ((category, before), measured) = rayon::join(
            || rayon::join(|| self.category(&cycle), || seam_figures_against(&self.rig, &raw, &reference)),
            || {
                methods
                    .par_iter()
                    .map(|&m| (m != Method::Raw).then(|| self.measure_method(m, &cycle, options, &reference, standing)))
                    .collect::<Vec<_>>()
            },
        );
        let category = category?;
        let results: Vec<MethodResult> = methods
            .iter()
            .zip(measured)
            .map(|(&m, r)| r.unwrap_or_else(|| MethodResult { method: m, outcome: Ok((raw.clone(), before.clone())) }))
            .collect();
        let (pick, reason) = if options.method == Method::Auto {
            choose(&results, &category).map_or((None, String::new()), |(m, why)| (Some(m), why))
        } else {
            (Some(options.method), "asked for".to_string())
        };
        let picked = pick
            .and_then(|m| results.iter().find(|r| r.method == m))
            .ok_or_else(|| CyclifyError::NoCycle("no method produced a loop".into()))?;
        let (result, after) = match &picked.outcome {
            Ok((p, f)) => (p.clone(), f.clone()),
            Err(e) => return Err(CyclifyError::MethodFailed(e.clone())),
        };
        Ok(CyclifyReport {
            candidates,
            chosen,
            cycle,
            category,
            raw,
            before,
            method: picked.method,
            reason,
            results,
            result,
            after,
        })
    }
    /// One method's loop of `cycle` and its figures against `reference` (for our techniques,
    /// with the feet planted by leg IK where that helps, see [`FootLock`]).
    fn measure_method(
        &self,
        m: Method,
        cycle: &CycleEvents,
        options: &CyclifyOptions,
        reference: &Reference,
        standing: bool,
    ) -> MethodResult {
        // Our techniques plant the feet (leg IK during contacts; for a cycle that stands in
        // place, the loop's drift is removed first, since planted feet can stay planted from
        // one repetition to the next only if the body comes back to where it started). The
        // baselines are left as game tools make them.
        let is_technique = matches!(m, Method::Guided | Method::Mirror | Method::Reverse | Method::Rest);
        let outcome = self.run_method(m, cycle, options).map(|p| {
            let (f, features) = figures_but_pose_deviation(&self.rig, &p, reference);
            let (p, mut f, features) = if !is_technique || options.foot_lock == FootLock::Off {
                (p, f, features)
            } else {
                // Feet held where the capture planted them: in place where the cycle stands
                // (closing the loop then moves the body, never the feet), else relative to the
                // body at each contact's middle.
                let (planted, captured, anchor) = if standing {
                    (p.in_place(&self.rig), reference.piece.in_place(&self.rig), super::footlock::Anchor::World)
                } else {
                    (Ok(p.clone()), Ok(reference.piece.clone()), super::footlock::Anchor::Body)
                };
                let locked = planted.and_then(|q| {
                    let l = super::footlock::lock_feet_to(&self.rig, &q, &captured?, anchor)?;
                    Ok((l.piece, l.offset))
                });
                match locked {
                    Err(_) => (p, f, features),
                    Ok((locked, offset)) => {
                        let (mut fl, locked_features) = figures_but_pose_deviation(&self.rig, &locked, reference);
                        fl.foot_lock_offset = offset;
                        // Decided before the nearest-pose search, which leg IK hardly changes;
                        // never a lock that holds a foot away from where the capture planted it.
                        let helps = fl.foot_skate < f.foot_skate
                            && fl.foot_lock_offset <= FOOT_LOCK_OFFSET_LIMIT
                            && fl.step_ratio <= f.step_ratio.max(f.class.step_limit())
                            && fl.accel_ratio <= f.accel_ratio.max(f.class.accel_limit())
                            && fl.interior_accel <= f.interior_accel.max(LOCK_INTERIOR_ACCEL_LIMIT)
                            && (fl.keeps_fidelity() || !f.keeps_fidelity());
                        if options.foot_lock == FootLock::On || helps {
                            (locked, fl, locked_features)
                        } else {
                            (p, f, features)
                        }
                    }
                }
            };
            f.pose_deviation = reference.pose_deviation(&features);
            (p, f)
        });
        MethodResult { method: m, outcome: outcome.map_err(|e| e.to_string()) }
    }
}

/// Whether a cycle stands in place: both feet in contact on at least nine frames in ten.
fn stands_in_place(rig: &Rig, raw: &Piece) -> bool {
    let poses = forward_kinematics(&raw.clip);
    let contacts = crate::events::detect_contacts(&poses, &rig.body, raw.clip.frame_time_secs());
    let share = |flags: &[bool]| flags.iter().filter(|c| **c).count() as f32 / flags.len().max(1) as f32;
    share(&contacts.left) >= 0.9 && share(&contacts.right) >= 0.9
}

/// How many clips each method brings within the whole bar, and `auto` (the method it chose),
/// counted one report at a time (so that a batch can stream its reports).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BarTally {
    /// Clips counted (reports that produced a loop).
    pub clips: usize,
    pub auto: usize,
    /// Per method, in [`Method::ALL`] order.
    pub methods: [usize; Method::ALL.len()],
}

impl BarTally {
    pub fn add(&mut self, report: &CyclifyReport) {
        self.add_figures(&report.after, report.results.iter().map(|r| (r.method, r.figures())));
    }

    /// [`BarTally::add`] from the figures alone: `auto`'s, and each method's (`None` where it
    /// produced no loop).
    pub fn add_figures<'a>(
        &mut self,
        after: &SeamFigures,
        methods: impl IntoIterator<Item = (Method, Option<&'a SeamFigures>)>,
    ) {
        self.clips += 1;
        self.auto += after.meets_bar() as usize;
        for (method, figures) in methods {
            if let (Some(i), Some(f)) = (Method::ALL.iter().position(|m| *m == method), figures) {
                self.methods[i] += f.meets_bar() as usize;
            }
        }
    }

    /// The methods that bring more clips within the bar than `auto` does (none, by the rule).
    pub fn beating_auto(&self) -> Vec<Method> {
        Method::ALL.iter().zip(&self.methods).filter(|(_, n)| **n > self.auto).map(|(m, _)| *m).collect()
    }

    /// The counts as the lines `cyclify report` ends with.
    pub fn summary(&self) -> String {
        let mut out = format!(
            "clips meeting the whole bar (pop <= {INTERIOR_POP_LIMIT}, |turn| <= {TURN_ERROR_LIMIT_DEG} deg, \
             laterality kept, pose deviation <= 3% gait / 5% other, step <= 1.3 / 1.6, accel <= 1.5 / 2.0, \
             skate <= {FOOT_SKATE_LIMIT}x):\n  {:<12} {:>4} of {}",
            "auto", self.auto, self.clips
        );
        for (m, n) in Method::ALL.iter().zip(&self.methods) {
            out.push_str(&format!("\n  {:<12} {:>4} of {}", m.name(), n, self.clips));
        }
        out
    }
}
