//! The automatic layer: cycle choice, category scores, every applicable method, the best kept.

use super::extract::{Candidate, candidate_cycles, choose_cycle};
use super::metrics::{SeamFigures, seam_figures_against};
use super::ops::{Piece, RootBlend, WeightCurve, mirror_frames, sample_clip};
use super::techniques::{CycleEvents, Neighbours, guided, mirrored, reversed};
use super::{CyclifyError, Rig, baselines};
use crate::events::{EventAnalysis, EventOptions, KeyEvent, analyse};
use crate::kinematics::{FootChoice, forward_kinematics, pose_to_model};
use crate::model::Clip;
use glam::Vec3;
use rayon::prelude::*;

/// A way to make a loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Every applicable technique, the best kept (see `MethodResult::score`).
    Auto,
    /// Guided by part of a neighbouring cycle.
    Guided,
    /// Mirrored half-cycle (walks, runs).
    Mirror,
    /// Reversed half-cycle (kicks, jump-turns, waves).
    Reverse,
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
    pub const ALL: [Method; 7] = [
        Method::Raw,
        Method::Crossfade,
        Method::Offset,
        Method::Inertialize,
        Method::Guided,
        Method::Mirror,
        Method::Reverse,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Guided => "guided",
            Method::Mirror => "mirror",
            Method::Reverse => "reverse",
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

/// Whether planted feet are pinned by leg IK after blending.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum FootLock {
    /// Where it lowers foot skate without raising the seam's step or acceleration ratio
    /// above the targets.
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
    /// `max(step_ratio / 1.3, accel_ratio / 1.5, foot_skate / (1.25 * original + 0.02 heights/s),
    /// deviation / 3%)`: at most 1 when every seam target is met. `auto` keeps, among the results scoring at most
    /// 1, the one with the smallest deviation from the original; when none does, the lowest
    /// score.
    pub fn score(&self) -> f32 {
        match &self.outcome {
            Ok((_, f)) => score(f),
            Err(_) => f32::INFINITY,
        }
    }

    pub fn figures(&self) -> Option<&SeamFigures> {
        self.outcome.as_ref().ok().map(|(_, f)| f)
    }
}

fn score(f: &SeamFigures) -> f32 {
    let skate = f.foot_skate / (1.25 * f.foot_skate_original + 0.02);
    (f.step_ratio / 1.3).max(f.accel_ratio / 1.5).max(skate).max(f.deviation / 3.0)
}

/// Mean pose distance (body heights) of the second half-cycle B against the time-warped
/// `Mirror(A)` and against `Reverse(A)`: the smaller says which technique suits the motion.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CategoryScores {
    pub mirror: f32,
    pub reverse: f32,
}

impl CategoryScores {
    pub fn best(&self) -> Method {
        if self.mirror <= self.reverse { Method::Mirror } else { Method::Reverse }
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
}

impl Cyclifier {
    /// Detects the key events (or takes the given ones: hand edits are never re-detected).
    pub fn new(clip: &Clip, options: &EventOptions, events: Option<Vec<KeyEvent>>) -> Result<Cyclifier, CyclifyError> {
        let poses = forward_kinematics(clip);
        let rig = Rig::with_poses(clip, &poses, &options.feet)?;
        let given = events.is_some();
        let (events, is_gait) = match events {
            Some(e) => {
                let gait = e.iter().any(|e| e.kind == crate::events::EventKind::Strike);
                (e, gait)
            }
            None => {
                let a: EventAnalysis = analyse(clip, &poses, options)?;
                (a.events, a.is_gait)
            }
        };
        let mut c = Cyclifier { clip: clip.clone(), rig, events, is_gait, wrapped: false, data: (0.0, 0.0) };
        c.data = c.usable_span_with(&poses);
        if !given && is_gait && candidate_cycles(&c.events).is_empty() {
            let (a, b, _) = c.whole_clip_span();
            let once = baselines::raw_cut(&c.rig, &c.clip, a, b)?;
            let twice = super::stream(&c.rig, &once, 2, super::RootMode::Travel)?;
            let analysis = analyse(&twice, &forward_kinematics(&twice), options)?;
            if !candidate_cycles(&analysis.events).is_empty() {
                let data = (0.0, twice.duration_secs() - twice.frame_time_secs());
                return Ok(Cyclifier {
                    clip: twice,
                    rig: c.rig,
                    events: analysis.events,
                    is_gait: true,
                    wrapped: true,
                    data,
                });
            }
        }
        Ok(c)
    }

    /// A cyclifier with a rig measured with the given feet.
    pub fn with_feet(clip: &Clip, feet: &FootChoice, events: Vec<KeyEvent>) -> Result<Cyclifier, CyclifyError> {
        let rig = Rig::new(clip, feet)?;
        let is_gait = events.iter().any(|e| e.kind == crate::events::EventKind::Strike);
        let mut c = Cyclifier { clip: clip.clone(), rig, events, is_gait, wrapped: false, data: (0.0, 0.0) };
        c.data = c.usable_span();
        Ok(c)
    }

    fn usable_span(&self) -> (f64, f64) {
        self.usable_span_with(&forward_kinematics(&self.clip))
    }

    fn usable_span_with(&self, poses: &crate::kinematics::ModelPoses) -> (f64, f64) {
        let (a, b, _) = self.whole_clip_span_with(poses);
        (a, b.min(self.clip.duration_secs() - self.clip.frame_time_secs()))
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
                let min_secs = 4.0 * self.clip.frame_time_secs();
                if b - a <= min_secs {
                    return Err(CyclifyError::CycleTooShort { start_secs: a, end_secs: b, min_secs });
                }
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
                let min_secs = 4.0 * self.clip.frame_time_secs();
                if b - a <= min_secs {
                    return Err(CyclifyError::CycleTooShort { start_secs: a, end_secs: b, min_secs });
                }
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

    /// The whole clip without broken end frames (a pose jump over eight times the median step,
    /// like a T-pose frame left at the start) or a repeated closing frame, and the time of its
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
        let first = Cyclifier {
            clip: self.clip.slice(0, head),
            rig: self.rig.clone(),
            events: Vec::new(),
            is_gait: self.is_gait,
            wrapped: false,
            data: self.data,
        };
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
        let mut first = 0;
        while first < n.saturating_sub(1).min(10) && step(first) > 8.0 * median {
            first += 1;
        }
        let mut last = n - 1;
        while last > first + 4 && n - 1 - last < 10 && step(last - 1) > 8.0 * median {
            last -= 1;
        }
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
        match method {
            Method::Raw => baselines::raw_cut(rig, clip, a, b),
            Method::Crossfade => baselines::crossfade(rig, clip, a, b, options.neighbour_fraction, self.data),
            Method::Offset => baselines::offset_linear(rig, clip, a, b),
            Method::Inertialize => baselines::inertialize(rig, clip, a, b),
            Method::Guided => {
                let events: Vec<f64> = self.events.iter().map(|e| e.t_secs).collect();
                let neighbours = Neighbours { data: self.data, events: &events };
                guided(rig, clip, &cycle5()?, options.neighbour_fraction, options.blend, false, &neighbours)
            }
            Method::Mirror => mirrored(rig, clip, &cycle5()?, options.blend),
            Method::Reverse => reversed(rig, clip, cycle, options.blend, options.reverse_root),
            Method::Auto => Err(CyclifyError::NotApplicable { method: "auto", needs: "a concrete method".into() }),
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
        let feature = |c: &Clip, t: f64| -> Vec<Vec3> {
            let (pose, root) = sample_clip(rig, c, t);
            let (p, _) = pose_to_model(sk, &pose);
            rig.features_of(&p, &root)
        };
        let at = |ev: &[f64], p: f64| {
            let n = ev.len() - 1;
            let k = ((p * n as f64).floor() as usize).min(n - 1);
            let f = p * n as f64 - k as f64;
            ev[k] + f * (ev[k + 1] - ev[k])
        };
        const SAMPLES: usize = 16;
        let (mut dm, mut dr) = (0f32, 0f32);
        for s in 0..SAMPLES {
            let p = (s as f64 + 0.5) / SAMPLES as f64;
            let b = feature(clip, at(&second, p));
            let m = feature(&mirrored_clip, at(&first, p) - offset);
            let r = feature(clip, at(&first, 1.0 - p));
            let d = |x: &[Vec3]| x.iter().zip(&b).map(|(u, v)| u.distance(*v)).sum::<f32>() / b.len() as f32;
            dm += d(&m);
            dr += d(&r);
        }
        Ok(CategoryScores { mirror: dm / SAMPLES as f32, reverse: dr / SAMPLES as f32 })
    }

    /// Chooses the cycle, runs the requested method (or every one, for `auto`) and measures.
    pub fn run(&self, options: &CyclifyOptions) -> Result<CyclifyReport, CyclifyError> {
        let (candidates, chosen, cycle) = self.cycle(&options.cycle)?;
        let raw = self.run_method(Method::Raw, &cycle, options)?;
        let reference = super::metrics::Reference::new(&self.rig, &raw);
        let before = seam_figures_against(&self.rig, &raw, &reference);
        let category = self.category(&cycle)?;
        let methods: Vec<Method> =
            if options.method == Method::Auto { Method::ALL.to_vec() } else { vec![options.method] };
        let is_technique = |m: Method| matches!(m, Method::Guided | Method::Mirror | Method::Reverse);
        let results: Vec<MethodResult> = methods
            .par_iter()
            .map(|&m| MethodResult {
                method: m,
                outcome: self
                    .run_method(m, &cycle, options)
                    .map(|p| {
                        let f = seam_figures_against(&self.rig, &p, &reference);
                        if !is_technique(m) || options.foot_lock == FootLock::Off {
                            return (p, f);
                        }
                        let Ok(locked) = super::lock_feet(&self.rig, &p) else {
                            return (p, f);
                        };
                        let fl = seam_figures_against(&self.rig, &locked, &reference);
                        let helps = fl.foot_skate < f.foot_skate
                            && fl.step_ratio <= f.step_ratio.max(1.3)
                            && fl.accel_ratio <= f.accel_ratio.max(1.5);
                        if options.foot_lock == FootLock::On || helps { (locked, fl) } else { (p, f) }
                    })
                    .map_err(|e| e.to_string()),
            })
            .collect();
        let pick = if options.method == Method::Auto {
            let techniques: Vec<&MethodResult> = results
                .iter()
                .filter(|r| matches!(r.method, Method::Guided | Method::Mirror | Method::Reverse))
                .collect();
            let passing = techniques.iter().filter(|r| r.score() <= 1.0).min_by(|x, y| {
                let dx = x.figures().map_or(f32::INFINITY, |f| f.deviation);
                let dy = y.figures().map_or(f32::INFINITY, |f| f.deviation);
                dx.total_cmp(&dy)
            });
            passing.or_else(|| techniques.iter().min_by(|x, y| x.score().total_cmp(&y.score()))).map(|r| r.method)
        } else {
            Some(options.method)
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
            results,
            result,
            after,
        })
    }
}
