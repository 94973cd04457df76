use super::{Contacts, Cycle, EventKind, KeyEvent, Side, cycles_from_events, detect_contacts};
use crate::kinematics::{Body, BodyError, FootChoice, ModelPoses};
use crate::math::{gaussian_smooth, parabola_vertex, percentile};
use crate::model::Clip;

/// Which foot distance to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DistanceMode {
    /// Full 3-D distance between the foot joints (the paper's).
    #[default]
    ThreeD,
    /// Distance in the ground plane only (ignores foot lift).
    Ground,
}

/// Settings of key-event detection.
#[derive(Clone, Debug, PartialEq)]
pub struct EventOptions {
    pub distance: DistanceMode,
    /// Standard deviation of the Gaussian low-pass, seconds.
    pub smoothing_secs: f32,
    /// An extremum must stand out from its neighbours by this fraction of the curve's range
    /// (5th to 95th percentile) ...
    pub min_prominence: f32,
    /// ... and by at least this fraction of body height.
    pub min_prominence_height: f32,
    /// Two consecutive extrema must be at least this far apart, seconds.
    pub min_spacing_secs: f32,
    pub feet: FootChoice,
}

impl Default for EventOptions {
    fn default() -> Self {
        EventOptions {
            distance: DistanceMode::ThreeD,
            smoothing_secs: 0.025,
            min_prominence: 0.15,
            min_prominence_height: 0.02,
            min_spacing_secs: 0.08,
            feet: FootChoice::Auto,
        }
    }
}

/// The foot-distance curve, per frame, raw and low-passed.
#[derive(Clone, Debug, PartialEq)]
pub struct FootDistance {
    pub raw: Vec<f32>,
    pub smooth: Vec<f32>,
}

/// Everything key-event detection found in a clip.
#[derive(Clone, Debug)]
pub struct EventAnalysis {
    pub body: Body,
    pub distance: FootDistance,
    /// Sorted by time; maxima and minima alternate.
    pub events: Vec<KeyEvent>,
    pub cycles: Vec<Cycle>,
    pub contacts: Contacts,
    /// Whether the extrema were labelled as gait (strikes and mid-swings).
    pub is_gait: bool,
    /// A four-legged rig's fore legs measured as the hind legs are (their foot distance, events,
    /// cycles and contacts): shown in figures and plots, while the key events that cut the
    /// cycle are the hind legs' (the fields above). `None` for a biped.
    pub fore: Option<Box<EventAnalysis>>,
}

/// Computes D(i) for every frame.
pub fn foot_distance(poses: &ModelPoses, body: &Body, mode: DistanceMode) -> Vec<f32> {
    (0..poses.frame_count())
        .map(|f| {
            let d = poses.position(f, body.feet.left) - poses.position(f, body.feet.right);
            match mode {
                DistanceMode::ThreeD => d.length(),
                DistanceMode::Ground => body.ground(d).length(),
            }
        })
        .collect()
}

/// Alternating maxima and minima of `x` whose prominence is at least `threshold` (zig-zag with
/// hysteresis), at least `min_spacing` samples apart, each refined to a sub-sample position by
/// a parabola through its three samples. Returns `(position, is_max)`.
pub fn find_extrema(x: &[f32], threshold: f32, min_spacing: f32) -> Vec<(f64, bool)> {
    let n = x.len();
    if n < 3 {
        return Vec::new();
    }
    #[derive(PartialEq)]
    enum Trend {
        Unknown,
        Up,
        Down,
    }
    let mut found: Vec<(usize, bool)> = Vec::new();
    let (mut hi, mut lo) = (0usize, 0usize);
    let mut trend = Trend::Unknown;
    for i in 1..n {
        match trend {
            Trend::Unknown => {
                if x[i] > x[hi] {
                    hi = i;
                }
                if x[i] < x[lo] {
                    lo = i;
                }
                if x[hi] - x[i] >= threshold {
                    found.push((hi, true));
                    trend = Trend::Down;
                    lo = i;
                } else if x[i] - x[lo] >= threshold {
                    found.push((lo, false));
                    trend = Trend::Up;
                    hi = i;
                }
            }
            Trend::Up => {
                if x[i] > x[hi] {
                    hi = i;
                }
                if x[hi] - x[i] >= threshold {
                    found.push((hi, true));
                    trend = Trend::Down;
                    lo = i;
                }
            }
            Trend::Down => {
                if x[i] < x[lo] {
                    lo = i;
                }
                if x[i] - x[lo] >= threshold {
                    found.push((lo, false));
                    trend = Trend::Up;
                    hi = i;
                }
            }
        }
    }
    // An extremum still pending at the end counts when the curve has turned by a third of the
    // threshold since (the clip ends shortly after it).
    match trend {
        Trend::Up if x[hi] - x[n - 1] >= threshold / 3.0 => found.push((hi, true)),
        Trend::Down if x[n - 1] - x[lo] >= threshold / 3.0 => found.push((lo, false)),
        _ => {}
    }
    // Extrema on the first or last sample cannot be located: the true one may lie outside.
    found.retain(|&(i, _)| i > 0 && i < n - 1);
    // Enforce the spacing: a max-min pair closer than that is a wiggle; drop it and keep the
    // more extreme of the neighbours it separated.
    let too_close = |found: &[(usize, bool)]| {
        (0..found.len().saturating_sub(1)).filter(|&k| ((found[k + 1].0 - found[k].0) as f32) < min_spacing).min_by(
            |&a, &b| {
                let da = (x[found[a].0] - x[found[a + 1].0]).abs();
                let db = (x[found[b].0] - x[found[b + 1].0]).abs();
                da.total_cmp(&db)
            },
        )
    };
    while let Some(k) = too_close(&found) {
        let (a, b) = (found[k], found[k + 1]);
        found.drain(k..=k + 1);
        // Neighbours of the removed pair: found[k-1] has b's type, found[k] (after the drain)
        // a's. Either may be replaced by the more extreme removed one, but not both: that
        // would put a after b.
        if k > 0 && found[k - 1].1 == b.1 && better(x, b, found[k - 1]) {
            found[k - 1] = b;
        } else if k < found.len() && found[k].1 == a.1 && better(x, a, found[k]) {
            found[k] = a;
        }
    }
    found
        .into_iter()
        .map(|(i, is_max)| {
            let (off, _) = parabola_vertex(x[i - 1], x[i], x[i + 1]);
            (i as f64 + off as f64, is_max)
        })
        .collect()
}

fn better(x: &[f32], cand: (usize, bool), cur: (usize, bool)) -> bool {
    if cand.1 { x[cand.0] > x[cur.0] } else { x[cand.0] < x[cur.0] }
}

/// At a strike, one foot's swing since the previous extremum must be this many times the
/// other's for the swing to name the landing foot.
const SWING_CLEAR: f32 = 2.0;

/// Finds the feet, the foot distance, its extrema and their labels, the cycles and contacts.
pub fn analyse(clip: &Clip, poses: &ModelPoses, opts: &EventOptions) -> Result<EventAnalysis, BodyError> {
    let body = Body::measure(clip, poses, &opts.feet)?;
    let fore = body.fore_body().map(|fore| Box::new(analyse_legs(clip, poses, opts, fore)));
    Ok(EventAnalysis { fore, ..analyse_legs(clip, poses, opts, body) })
}

/// [`analyse`] for the pair of legs that `body` takes as its feet.
fn analyse_legs(clip: &Clip, poses: &ModelPoses, opts: &EventOptions, body: Body) -> EventAnalysis {
    let dt = clip.frame_time_secs();
    let raw = foot_distance(poses, &body, opts.distance);
    let smooth = gaussian_smooth(&raw, (opts.smoothing_secs as f64 / dt) as f32);
    let range = percentile(&smooth, 0.95) - percentile(&smooth, 0.05);
    let threshold = (opts.min_prominence * range).max(opts.min_prominence_height * body.height);
    let extrema = find_extrema(&smooth, threshold, (opts.min_spacing_secs as f64 / dt) as f32);
    let contacts = detect_contacts(poses, &body, dt);

    let frames = poses.frame_count();
    let pelvis = poses.track(body.pelvis);
    let at = |track: &[glam::Vec3], f: f64| {
        let i = (f.floor() as usize).min(frames - 1);
        let k = (i + 1).min(frames - 1);
        track[i].lerp(track[k], (f - i as f64) as f32)
    };
    let left = poses.track(body.feet.left);
    let right = poses.track(body.feet.right);
    // The travel direction around each event: pelvis displacement between its neighbours.
    let mut events = Vec::with_capacity(extrema.len());
    // Whether the swing named the landing foot at each maximum (rather than the fallback).
    let mut decisive = Vec::with_capacity(extrema.len());
    for (k, &(f, is_max)) in extrema.iter().enumerate() {
        let f_prev = if k > 0 { extrema[k - 1].0 } else { (f - 0.25 / dt).max(0.0) };
        let f_next = if k + 1 < extrema.len() { extrema[k + 1].0 } else { (f + 0.25 / dt).min((frames - 1) as f64) };
        let mut travel = body.ground(at(&pelvis, f_next) - at(&pelvis, f_prev));
        if travel.length() < 0.02 * body.height {
            // Moving in place: use the facing direction from the hip-level left-right axis.
            travel = body.facing(poses, f.round() as usize);
        }
        let travel = travel.normalize_or_zero();
        let side = if is_max {
            let ahead = (at(&left, f) - at(&right, f)).dot(travel);
            // The landing foot is the one that swung since the previous extremum (moved over
            // the ground; on a treadmill, against it). When both moved alike, the one ahead
            // along the travel direction.
            let from = 0.5 * (f + f_prev);
            let swing = |track: &[glam::Vec3]| {
                let moved = body.ground(at(track, f) - at(track, from));
                (moved - contacts.ground_velocity * ((f - from) * dt) as f32).length()
            };
            let (sl, sr) = (swing(&left), swing(&right));
            let swung = |a: f32, b: f32| a > SWING_CLEAR * b && a > 0.02 * body.height;
            let (left_swung, right_swung) = (swung(sl, sr), swung(sr, sl));
            decisive.push(left_swung || right_swung);
            if sl.max(sr) < 0.01 * body.height {
                // Neither foot moved: a stance, not a strike.
                None
            } else if left_swung {
                Some(Side::Left)
            } else if right_swung {
                Some(Side::Right)
            } else if ahead >= 0.0 {
                Some(Side::Left)
            } else {
                Some(Side::Right)
            }
        } else {
            // The swinging foot is the faster one.
            let speed = |track: &[glam::Vec3]| {
                body.ground(at(track, (f + 1.0).min((frames - 1) as f64)) - at(track, (f - 1.0).max(0.0))).length()
            };
            decisive.push(false);
            Some(if speed(&left) >= speed(&right) { Side::Left } else { Side::Right })
        };
        events.push(KeyEvent { kind: EventKind::Extremum, side, t_secs: f * dt, is_max });
    }
    let sides =
        |is_max: bool| -> Vec<Side> { events.iter().filter(|e| e.is_max == is_max).filter_map(|e| e.side).collect() };
    let alternating =
        |s: &[Side]| s.len() >= 2 && s.windows(2).filter(|w| w[0] != w[1]).count() as f32 >= 0.7 * (s.len() - 1) as f32;
    let (maxima, minima) = (sides(true), sides(false));
    // Gait: the legs swing apart by a good part of the body's height, and the leading foot
    // alternates at the maxima (or, in a clip with a single maximum, the swinging foot
    // alternates at the minima).
    let is_gait = range >= 0.08 * body.height
        && if maxima.len() >= 2 { alternating(&maxima) } else { maxima.len() == 1 && alternating(&minima) };
    // In a clip that is not gait as a whole (a start-walk-stop take with stylised steps), the
    // stretches where at least four maxima in a row have clearly swinging, alternating feet
    // are walking: their events are labelled as gait; the rest stay plain extrema.
    let mut local_gait = vec![is_gait; events.len()];
    if !is_gait && range >= 0.08 * body.height {
        let maxima: Vec<usize> = (0..events.len()).filter(|&k| events[k].is_max).collect();
        let mut run = 0;
        while run < maxima.len() {
            let mut end = run;
            // A decisive maximum always has a side (its swinging foot).
            while end + 1 < maxima.len()
                && decisive[maxima[end]]
                && decisive[maxima[end + 1]]
                && events[maxima[end]].side != events[maxima[end + 1]].side
            {
                end += 1;
            }
            if end >= run + 3 {
                local_gait[maxima[run]..=maxima[end]].iter_mut().for_each(|g| *g = true);
            }
            run = end + 1;
        }
    }
    for (e, gait) in events.iter_mut().zip(&local_gait) {
        if *gait {
            // A maximum where no foot landed (standing before the first step or after the
            // last) stays an extremum.
            e.kind = match (e.is_max, e.side) {
                (true, Some(_)) => EventKind::Strike,
                (true, None) => EventKind::Extremum,
                (false, _) => EventKind::MidSwing,
            };
        } else {
            e.side = None;
        }
    }
    let cycles = cycles_from_events(&events);
    EventAnalysis { body, distance: FootDistance { raw, smooth }, events, cycles, contacts, is_gait, fore: None }
}
