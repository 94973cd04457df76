//! The paper's three techniques (spec section 5).

use super::ops::{Piece, RootBlend, Segment, WeightCurve, append, mirror_frames, sync_blend};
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

/// Guided by part of a neighbouring cycle (3.1). With data before the cycle, its tail
/// `T = [b - d, b)` is blended into the preceding `P = [a - d, a)`, which the capture itself
/// carries into the cycle's first frame; else, with data after it, the following
/// `N = [b, b + d)` is blended into the head `H = [a, a + d)`. `d = neighbour_fraction` of the
/// cycle. `prefer_following` picks the second when both exist. Only capture inside `data`
/// (seconds; the clip less any broken end frames) counts as neighbour data.
pub fn guided(
    rig: &Rig,
    clip: &Clip,
    cycle: &CycleEvents,
    neighbour_fraction: f64,
    curve: WeightCurve,
    prefer_following: bool,
    data: (f64, f64),
) -> Result<Piece, CyclifyError> {
    let (a, b) = (cycle.start(), cycle.end());
    let d = neighbour_fraction.clamp(0.02, 0.5) * (b - a);
    let before = a - d >= data.0 - 1e-9;
    let after = b + d <= data.1 + 1e-9;
    let use_following = after && (prefer_following || !before);
    if use_following {
        let n = Segment::span(clip, b, b + d)?;
        let h = Segment::span(clip, a, a + d)?;
        let head = sync_blend(rig, &n, &h, curve, RootBlend::Blend)?;
        let body = Piece::cut(rig, clip, a + d, b)?;
        append(rig, &[head, body])
    } else if before {
        let t = Segment::span(clip, b - d, b)?;
        let p = Segment::span(clip, (a - d).max(data.0), a)?;
        let body = Piece::cut(rig, clip, a, b - d)?;
        let tail = sync_blend(rig, &t, &p, curve, RootBlend::Blend)?;
        append(rig, &[body, tail])
    } else {
        Err(CyclifyError::NotApplicable {
            method: "guided",
            needs: format!("{d:.3} s of capture before or after the cycle"),
        })
    }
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
    let bcm = sync_blend(rig, &b_seg, &a_seg.reverse(), curve, root)?;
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
    let m1 = sync_blend(rig, &br, &a, curve, RootBlend::Blend)?;
    let m2 = sync_blend(rig, &b, &ar, curve, RootBlend::Blend)?;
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
