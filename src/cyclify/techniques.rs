//! The paper's three techniques (spec section 5).

use super::ops::{Piece, RootBlend, Segment, TimeWarp, WeightCurve, append, mirror_frames, sync_blend, turning};
use super::{CyclifyError, Rig};
use crate::model::Clip;

/// The key events of one cycle, clip times in seconds: `events[0]` and the last are the cycle
/// boundaries, the middle one (an even count of intervals) is the half-cycle split. For gait:
/// KET1..KET5.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleEvents {
    pub events: Vec<f64>,
}

impl CycleEvents {
    /// Checks that there are at least two intervals, an even number, in increasing order.
    pub fn new(events: Vec<f64>) -> Result<CycleEvents, CyclifyError> {
        let n = events.len();
        if n < 3 || n.is_multiple_of(2) || events.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan()) {
            return Err(CyclifyError::BadEvents(format!(
                "a cycle needs an odd number (at least 3) of increasing event times, got {events:?}"
            )));
        }
        Ok(CycleEvents { events })
    }

    /// Events `[start, mid, end]` with the halves split evenly again (KET2 and KET4 at the
    /// half-way points) when only the boundaries and the split are known.
    pub fn from_three(start: f64, mid: f64, end: f64) -> Result<CycleEvents, CyclifyError> {
        CycleEvents::new(vec![start, 0.5 * (start + mid), mid, 0.5 * (mid + end), end])
    }

    pub fn start(&self) -> f64 {
        self.events[0]
    }

    pub fn end(&self) -> f64 {
        self.events[self.events.len() - 1]
    }

    pub fn mid_index(&self) -> usize {
        self.events.len() / 2
    }

    pub fn first_half(&self) -> Vec<f64> {
        self.events[..=self.mid_index()].to_vec()
    }

    pub fn second_half(&self) -> Vec<f64> {
        self.events[self.mid_index()..].to_vec()
    }
}

/// Where the guided technique may take neighbour data from.
#[derive(Clone, Copy, Debug)]
pub struct Neighbours<'a> {
    /// The usable capture, seconds (the clip less any broken end frames): only data inside it
    /// counts.
    pub data: (f64, f64),
    /// Every key-event time of the clip, increasing. The cycles just before and after the
    /// chosen one are read from them, so that the neighbour data and the part of the cycle it
    /// replaces are matched by phase, event onto event; with none (or no whole neighbouring
    /// cycle), spans of equal duration are matched.
    pub events: &'a [f64],
}

/// Guided by part of a neighbouring cycle (3.1). With data before the cycle, `P = [a - d, a)`
/// replaces the tail `T = [b - d', b)` that is at the same phase of the cycle
/// (`T` is blended into `P`, which the capture itself carries into the cycle's first frame);
/// else, with data after it, the following `N = [b, b + d)` is blended into the head
/// `H = [a, a + d')` at its phase. `d = neighbour_fraction` of the cycle; `d'` follows from the
/// neighbouring cycle's events (equal to `d` without them), and events inside the two spans
/// are aligned by the blend. `prefer_following` picks the second when both exist. When neither
/// side holds `d` of capture, as much as the roomier side holds is used (down to a twentieth of
/// the cycle and three frames). The blended part turns as much as the part of the cycle it
/// replaces, so the loop keeps the capture's own turning.
pub fn guided(
    rig: &Rig,
    clip: &Clip,
    cycle: &CycleEvents,
    neighbour_fraction: f64,
    curve: WeightCurve,
    prefer_following: bool,
    neighbours: &Neighbours<'_>,
) -> Result<Piece, CyclifyError> {
    let (a, b) = (cycle.start(), cycle.end());
    let data = neighbours.data;
    // `d` as asked, or as much capture as lies on the roomier side when neither has that much
    // (down to a twentieth of the cycle, and three frames).
    let wanted = neighbour_fraction.clamp(0.02, 0.5) * (b - a);
    let room = (a - data.0).max(data.1 - b);
    let least = (0.05 * (b - a)).max(3.0 * clip.frame_time_secs()).min(wanted);
    let d = if room >= wanted - 1e-9 { wanted } else { room };
    if d < least - 1e-9 {
        return Err(CyclifyError::NotApplicable {
            method: "guided",
            needs: format!("{least:.3} s of capture before or after the cycle (there is {:.3} s)", room.max(0.0)),
        });
    }
    let before = a - d >= data.0 - 1e-9;
    let after = b + d <= data.1 + 1e-9;
    let use_following = after && (prefer_following || !before);
    let n = cycle.events.len() - 1;
    // Where the cycle's events sit in the event list: the neighbouring cycles are read off it
    // only when they are consecutive events of it.
    let events = neighbours.events;
    let own = events.iter().position(|e| (e - a).abs() < 1e-6).filter(|&i| {
        events.get(i..=i + n).is_some_and(|e| e.iter().zip(&cycle.events).all(|(x, y)| (x - y).abs() < 1e-6))
    });
    // A neighbouring cycle is used only when it resembles this one: about the same duration,
    // no interval less than half or more than twice the corresponding one (a capture glitch
    // makes spurious events).
    let resembles = |other: &&[f64]| {
        let span = |e: &[f64]| e[e.len() - 1] - e[0];
        let ratio = span(other) / span(&cycle.events);
        (0.75..=1.33).contains(&ratio)
            && other
                .windows(2)
                .zip(cycle.events.windows(2))
                .all(|(x, y)| (0.5..=2.0).contains(&((x[1] - x[0]) / (y[1] - y[0]))))
    };
    if use_following {
        // The next cycle's events, when the event list holds it whole.
        let next = own.and_then(|i| events.get(i + n..=i + 2 * n)).filter(resembles);
        let (n_events, h_events) = match next {
            Some(next) => matched_spans(next, &cycle.events, b, b + d, true),
            None => (vec![b, b + d], vec![a, a + d]),
        };
        let h_end = h_events[h_events.len() - 1];
        let head =
            sync_blend(rig, &Segment::new(clip, n_events)?, &Segment::new(clip, h_events)?, curve, RootBlend::Blend)?
                .with_turning(rig, turning(rig, clip, a, h_end), curve)?;
        let body = Piece::cut(rig, clip, h_end, b)?;
        append(rig, &[head, body])
    } else if before {
        let prev = own.and_then(|i| i.checked_sub(n).and_then(|s| events.get(s..=i))).filter(resembles);
        let (p_events, t_events) = match prev {
            Some(prev) => matched_spans(prev, &cycle.events, a - d, a, false),
            None => (vec![(a - d).max(data.0), a], vec![b - d, b]),
        };
        let t_start = t_events[0];
        let body = Piece::cut(rig, clip, a, t_start)?;
        let tail =
            sync_blend(rig, &Segment::new(clip, t_events)?, &Segment::new(clip, p_events)?, curve, RootBlend::Blend)?
                .with_turning(rig, turning(rig, clip, t_start, b), curve)?;
        append(rig, &[body, tail])
    } else {
        Err(CyclifyError::NotApplicable {
            method: "guided",
            needs: format!("{d:.3} s of capture before or after the cycle"),
        })
    }
}

/// A span `[from, to]` of a neighbouring cycle (events `neighbour`) and the span of the cycle
/// (events `own`) at the same phase, each with the events inside it: phase runs
/// piecewise-linearly through each cycle's events. `at_start` says the span begins at the
/// neighbour's first event (data after the cycle), else it ends at its last (data before).
fn matched_spans(neighbour: &[f64], own: &[f64], from: f64, to: f64, at_start: bool) -> (Vec<f64>, Vec<f64>) {
    let equal_durations = || {
        let span = to - from;
        let last = own[own.len() - 1];
        (vec![from, to], if at_start { vec![own[0], own[0] + span] } else { vec![last - span, last] })
    };
    let phases: Vec<f64> = (0..neighbour.len()).map(|k| k as f64).collect();
    let (Ok(phase_of), Ok(time_of)) =
        (TimeWarp::new(neighbour.to_vec(), phases.clone()), TimeWarp::new(phases, own.to_vec()))
    else {
        return equal_durations();
    };
    let edge = if at_start { to } else { from };
    // Clamped to the neighbouring cycle: a span longer than it is matched by duration beyond.
    let p = phase_of.apply(edge).max(0.0).min(neighbour.len().saturating_sub(1) as f64);
    let inner_n: Vec<f64> = neighbour.iter().copied().filter(|e| *e > from + 1e-6 && *e < to - 1e-6).collect();
    let inner_o: Vec<f64> = inner_n.iter().map(|e| time_of.apply(phase_of.apply(*e))).collect();
    let edge_own = time_of.apply(p);
    let mut n_events = vec![from];
    n_events.extend(&inner_n);
    n_events.push(to);
    let mut o_events = if at_start { vec![own[0]] } else { vec![edge_own] };
    o_events.extend(&inner_o);
    o_events.push(if at_start { edge_own } else { own[own.len() - 1] });
    let increasing = |v: &[f64]| v.windows(2).all(|w| w[1] > w[0] + 1e-9);
    if increasing(&n_events) && increasing(&o_events) { (n_events, o_events) } else { equal_durations() }
}

/// Reversed half-cycle (3.2.1): `A = [k0, k_mid)`, `B = [k_mid, kN)`,
/// `Bcm = SyncBlend(B, Reverse(A))`, result `Append(A, Bcm)`. With `root` =
/// [`RootBlend::Blend`] the root comes back to where it started (kick); with
/// [`RootBlend::FollowFirst`] it follows B and the loop delta carries it on (jump-turn).
pub fn reversed(
    rig: &Rig,
    clip: &Clip,
    cycle: &CycleEvents,
    curve: WeightCurve,
    root: RootBlend,
) -> Result<Piece, CyclifyError> {
    let a_seg = Segment::new(clip, cycle.first_half())?;
    let b_seg = Segment::new(clip, cycle.second_half())?;
    let a = Piece::cut(rig, clip, a_seg.start(), a_seg.end())?;
    let bcm = sync_blend(rig, &b_seg, &a_seg.reverse(), curve, root)?.with_turning(
        rig,
        turning(rig, clip, b_seg.start(), b_seg.end()),
        curve,
    )?;
    append(rig, &[a, bcm])
}

/// Mirrored half-cycle (3.2.2): `A = M[KET1, KET3)`, `B = M[KET3, KET5)`, `Ar`, `Br` the same
/// spans of `Mirror(M)`; `M1 = SyncBlend(Br, A)`, `M2 = SyncBlend(B, Ar)`, result
/// `Append(M1, M2)`. Both ends are the mirror of the mid pose, so the seam closes; frames
/// near the boundaries are replaced by blended data, which also repairs them.
pub fn mirrored(rig: &Rig, clip: &Clip, cycle: &CycleEvents, curve: WeightCurve) -> Result<Piece, CyclifyError> {
    // Only the cycle's span (and a frame either side) needs mirroring.
    let (frames, offset) = span_of(clip, cycle.start(), cycle.end());
    let mirrored_clip = mirror_frames(rig, clip, frames)?;
    let shift = |v: Vec<f64>| v.into_iter().map(|t| t - offset).collect::<Vec<_>>();
    let a = Segment::new(clip, cycle.first_half())?;
    let b = Segment::new(clip, cycle.second_half())?;
    let ar = Segment::new(&mirrored_clip, shift(cycle.first_half()))?;
    let br = Segment::new(&mirrored_clip, shift(cycle.second_half()))?;
    // The halves are independent, but each is too small for running them on two threads to pay.
    let m1 = sync_blend(rig, &br, &a, curve, RootBlend::Blend)?.with_turning(
        rig,
        turning(rig, clip, a.start(), a.end()),
        curve,
    )?;
    let m2 = sync_blend(rig, &b, &ar, curve, RootBlend::Blend)?.with_turning(
        rig,
        turning(rig, clip, b.start(), b.end()),
        curve,
    )?;
    append(rig, &[m1, m2])
}

/// The frames covering `[start, end]` with a frame of margin either side, and the time of the
/// first of them in the clip.
pub(crate) fn span_of(clip: &Clip, start: f64, end: f64) -> (std::ops::Range<usize>, f64) {
    let dt = clip.frame_time_secs();
    let first = ((start / dt).floor() as usize).saturating_sub(1);
    let last = ((end / dt).ceil() as usize + 2).min(clip.frame_count());
    let first = first.min(last.saturating_sub(1));
    (first..last, first as f64 * dt)
}

#[cfg(test)]
mod tests {
    use super::matched_spans;

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
    }

    #[test]
    fn following_data_is_matched_to_the_head_by_phase() {
        // The next cycle's first interval is half as long as the cycle's: 0.3 s after its start
        // lies past its first inner event, a fifteenth of the way into its second interval.
        let (n, h) = matched_spans(&[1.0, 1.25, 2.0], &[0.0, 0.5, 1.0], 1.0, 1.3, true);
        assert!(close(&n, &[1.0, 1.25, 1.3]), "{n:?}");
        assert!(close(&h, &[0.0, 0.5, 0.5 + 0.5 * 0.05 / 0.75]), "{h:?}");
    }

    #[test]
    fn preceding_data_is_matched_to_the_tail_by_phase() {
        // The previous cycle is uniform and twice as long: its last 0.4 s are the last fifth
        // of it, so the tail is the cycle's last fifth too.
        let (p, t) = matched_spans(&[-2.0, -1.0, 0.0], &[0.0, 0.5, 1.0], -0.4, 0.0, false);
        assert!(close(&p, &[-0.4, 0.0]), "{p:?}");
        assert!(close(&t, &[0.8, 1.0]), "{t:?}");
    }

    #[test]
    fn spans_fall_back_to_equal_durations_when_events_do_not_increase() {
        let (n, h) = matched_spans(&[1.0, 1.0, 2.0], &[0.0, 0.5, 1.0], 1.0, 1.2, true);
        assert!(close(&n, &[1.0, 1.2]) && close(&h, &[0.0, 0.2]), "{n:?} {h:?}");
    }
}
