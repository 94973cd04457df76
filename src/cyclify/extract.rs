//! Cycle extraction from a long take: the candidate cycles the key events contain, and the most
//! typical of them.

use super::ops::sample_clip;
use super::techniques::CycleEvents;
use super::{CyclifyError, Rig};
use crate::events::{EventKind, KeyEvent};
use crate::kinematics::pose_to_model;
use crate::math::percentile;
use crate::model::Clip;
use glam::Vec3;

/// One candidate cycle and what was measured of it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Candidate {
    #[serde(skip)]
    pub cycle: CycleEvents,
    pub start_secs: f64,
    pub end_secs: f64,
    pub period_secs: f64,
    /// Pose mismatch between the cycle's end and its start over the pose change of one frame.
    pub raw_mismatch: f32,
    /// Mean ground speed over the cycle, body heights per second.
    pub speed: f32,
    /// Heading change over the cycle, degrees.
    pub turn_deg: f32,
    /// How far the feet spread at the split beyond their spread at the ends (foot distance,
    /// body heights): for a kick, how high the kick goes.
    pub spread: f32,
    /// Seconds of capture before and after.
    pub margin_before: f64,
    pub margin_after: f64,
    /// Lower is more typical; see [`choose_cycle`].
    pub score: f32,
}

/// Every complete cycle in the events: for gait, five events strike, mid-swing, strike (other
/// foot), mid-swing, strike; otherwise minimum, maximum, minimum. Where the events hold both
/// (a take that walks only part of the time), the gait cycles alone.
pub fn candidate_cycles(events: &[KeyEvent]) -> Vec<CycleEvents> {
    let (mut out, mut other) = (Vec::new(), Vec::new());
    for i in 0..events.len() {
        let w = &events[i..];
        if w.len() >= 5
            && w[0].kind == EventKind::Strike
            && w[1].kind == EventKind::MidSwing
            && w[2].kind == EventKind::Strike
            && w[3].kind == EventKind::MidSwing
            && w[4].kind == EventKind::Strike
            && w[0].side.is_some()
            && w[2].side != w[0].side
            && w[4].side == w[0].side
        {
            out.extend(CycleEvents::new(w[..5].iter().map(|e| e.t_secs).collect()).ok());
        }
        if w.len() >= 3
            && w[..3].iter().all(|e| e.kind == EventKind::Extremum)
            && !w[0].is_max
            && w[1].is_max
            && !w[2].is_max
        {
            other.extend(CycleEvents::new(w[..3].iter().map(|e| e.t_secs).collect()).ok());
        }
    }
    if out.is_empty() { other } else { out }
}

/// Measures every candidate and scores it: lower is more typical. The score adds the period's
/// relative distance from the median period (twice), the relative distance of its speed from
/// the median speed (a start or a stop), its heading change over 45 degrees (a turn), a tenth
/// of its raw seam mismatch, and 0.2 when there is no capture on either side of it (no
/// neighbour for the guided technique); for motion other than gait, ten times how far its
/// feet spread short of the widest candidate's. The candidates come back in time order with
/// the index of the lowest score.
pub fn choose_cycle(rig: &Rig, clip: &Clip, cycles: Vec<CycleEvents>) -> Result<(Vec<Candidate>, usize), CyclifyError> {
    if cycles.is_empty() {
        return Err(CyclifyError::NoCycle(
            "the key events hold no complete cycle; add events or pick a span by hand".into(),
        ));
    }
    let sk = clip.skeleton();
    let h = rig.body.height;
    let dt = clip.frame_time_secs();
    let duration = clip.duration_secs() - dt;
    // Pose features, root and how far apart the feet are (body heights) at time `t`.
    let feature = |t: f64| -> (Vec<Vec3>, super::root::RootPose, f32) {
        let (pose, root) = sample_clip(rig, clip, t);
        let (p, _) = pose_to_model(sk, &pose);
        let feet_apart = p[rig.body.feet.left.0].distance(p[rig.body.feet.right.0]) / h;
        (rig.features_of(&p, &root), root, feet_apart)
    };
    let dist = |a: &[Vec3], b: &[Vec3]| {
        (a.iter().zip(b).map(|(x, y)| x.distance_squared(*y)).sum::<f32>() / a.len() as f32).sqrt()
    };
    let mut out: Vec<Candidate> = cycles
        .into_iter()
        .map(|cycle| {
            let (a, b) = (cycle.start(), cycle.end());
            let (fa, ra, apart_a) = feature(a);
            let (fa1, _, _) = feature(a + dt);
            let (fb, rb, apart_b) = feature(b);
            let apart_mid = feature(cycle.events[cycle.mid_index()]).2;
            let (d, dy) = ra.step_to(rig, &rb);
            Candidate {
                start_secs: a,
                end_secs: b,
                period_secs: b - a,
                raw_mismatch: dist(&fa, &fb) / dist(&fa, &fa1).max(1e-6),
                speed: d.length() / h / (b - a) as f32,
                turn_deg: dy.to_degrees(),
                spread: apart_mid - 0.5 * (apart_a + apart_b),
                margin_before: a,
                margin_after: (duration - b).max(0.0),
                score: 0.0,
                cycle,
            }
        })
        .collect();
    let periods: Vec<f32> = out.iter().map(|c| c.period_secs as f32).collect();
    let speeds: Vec<f32> = out.iter().map(|c| c.speed).collect();
    let (mp, ms) = (percentile(&periods, 0.5), percentile(&speeds, 0.5));
    for c in &mut out {
        let period = (c.period_secs as f32 - mp).abs() / mp.max(1e-6);
        let speed = (c.speed - ms).abs() / ms.max(0.05);
        let neighbour = 0.02 * c.period_secs;
        let edge = if c.margin_before < neighbour && c.margin_after < neighbour { 0.2 } else { 0.0 };
        c.score = 2.0 * period + speed + c.turn_deg.abs() / 45.0 + 0.1 * c.raw_mismatch.min(50.0) + edge;
    }
    // Motion other than gait (three-event cycles): a take of kicks or jumps holds steps around
    // them; the cycle whose feet spread the most is the motion itself, and typicality only
    // decides between cycles within a tenth of that spread.
    let widest = out.iter().filter(|c| c.cycle.events.len() == 3).map(|c| c.spread).fold(0.0f32, f32::max);
    if widest > 0.0 {
        for c in out.iter_mut().filter(|c| c.cycle.events.len() == 3) {
            c.score += 10.0 * (1.0 - c.spread.max(0.0) / widest);
        }
    }
    let best = (0..out.len()).min_by(|&i, &j| out[i].score.total_cmp(&out[j].score)).unwrap_or(0);
    Ok((out, best))
}
