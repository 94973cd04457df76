//! The edit operations of spec section 4: Reverse, Mirror, TimeWarp, SyncBlend, Append. All are
//! pure: they read clips and return new data.

use super::root::{GroundTransform, RootPose};
use super::{CyclifyError, Rig};
use crate::events::{KeyEvent, Side};
use crate::math::nlerp_short;
use crate::model::{Clip, JointId, LocalPose};
use glam::{Mat3, Quat, Vec3, Vec4};

/// A span `[start, end]` of a clip with its key events (clip times, seconds, increasing, the
/// first at `start` and the last at `end`), played forwards or backwards.
#[derive(Clone, Debug)]
pub struct Segment<'a> {
    pub clip: &'a Clip,
    pub events: Vec<f64>,
    pub reversed: bool,
}

impl<'a> Segment<'a> {
    /// A forward segment; `events` must hold at least the two ends.
    pub fn new(clip: &'a Clip, events: Vec<f64>) -> Result<Segment<'a>, CyclifyError> {
        if events.len() < 2 || events.windows(2).any(|w| w[1] <= w[0]) || events.iter().any(|t| !t.is_finite()) {
            return Err(CyclifyError::BadEvents(format!("segment events must increase: {events:?}")));
        }
        Ok(Segment { clip, events, reversed: false })
    }

    /// A forward segment with no inner events.
    pub fn span(clip: &'a Clip, start: f64, end: f64) -> Result<Segment<'a>, CyclifyError> {
        Segment::new(clip, vec![start, end])
    }

    pub fn start(&self) -> f64 {
        self.events[0]
    }

    pub fn end(&self) -> f64 {
        self.events[self.events.len() - 1]
    }

    pub fn intervals(&self) -> usize {
        self.events.len() - 1
    }

    /// `Reverse(S)`: the same span played backwards; events keep their kinds and land at the
    /// mirrored times. Root handling is the blend's business ([`RootBlend`]).
    pub fn reverse(&self) -> Segment<'a> {
        let (s, e) = (self.start(), self.end());
        Segment {
            clip: self.clip,
            events: self.events.iter().rev().map(|t| s + e - t).collect(),
            reversed: !self.reversed,
        }
    }

    /// The clip time shown at segment time `t`.
    fn clip_time(&self, t: f64) -> f64 {
        if self.reversed { self.start() + self.end() - t } else { t }
    }

    /// The pose at segment time `t` (interpolated; beyond the clip's last frame the root keeps
    /// moving as on the last step).
    pub fn sample(&self, rig: &Rig, t: f64) -> (LocalPose, RootPose) {
        sample_clip(rig, self.clip, self.clip_time(t))
    }

    /// The root alone at segment time `t` (as [`Segment::sample`] gives it) and its heading
    /// rotation.
    fn root_and_heading_at(&self, rig: &Rig, t: f64) -> (RootPose, Quat) {
        root_and_heading_at(rig, self.clip, self.clip_time(t))
    }

    /// The two clip frames around segment time `t` and the weight on the second
    /// ([`Clip::frame_pair`]).
    fn frame_pair(&self, t: f64) -> (usize, usize, f32) {
        self.clip.frame_pair(self.clip_time(t) / self.clip.frame_time_secs())
    }
}

/// A clip's pose and root at time `t`; past the last frame, the root is extrapolated by the
/// last step (so the pose that would follow the final frame is defined).
pub fn sample_clip(rig: &Rig, clip: &Clip, t: f64) -> (LocalPose, RootPose) {
    let mut pose = LocalPose { rotations: Vec::new(), translations: Vec::new() };
    let root = sample_clip_into(rig, clip, t, &mut pose);
    (pose, root)
}

/// The pose at time `t`, interpolated, and past the clip's last frame carried on by its last
/// step (rotations by the last frame-to-frame rotation, translations by the last difference),
/// so that the pose that would follow the final frame is the motion's own continuation rather
/// than a repeat of the final frame.
pub fn pose_continued(clip: &Clip, t: f64) -> LocalPose {
    let f = t / clip.frame_time_secs();
    let frames = clip.frame_count();
    let last = frames - 1;
    if f <= last as f64 || frames < 2 {
        return clip.sample(f);
    }
    let k = (f - last as f64) as f32;
    let (a, b) = (clip.pose(last - 1), clip.pose(last));
    LocalPose {
        rotations: a
            .rotations
            .iter()
            .zip(&b.rotations)
            .map(|(qa, qb)| {
                let step = crate::math::to_scaled_axis(qa.inverse() * *qb);
                (*qb * crate::math::from_scaled_axis(step * k)).normalize()
            })
            .collect(),
        translations: a.translations.iter().zip(&b.translations).map(|(ta, tb)| *tb + (*tb - *ta) * k).collect(),
    }
}

/// [`sample_clip`] into a pose whose buffers are reused; returns the root.
pub fn sample_clip_into(rig: &Rig, clip: &Clip, t: f64, pose: &mut LocalPose) -> RootPose {
    clip.sample_into(t / clip.frame_time_secs(), pose);
    root_at(rig, clip, t)
}

/// The root of a clip at time `t` (the root joint alone is interpolated, as [`sample_clip`]
/// does); past the last frame it is extrapolated by the last step, before the first by the
/// first step.
pub fn root_at(rig: &Rig, clip: &Clip, t: f64) -> RootPose {
    root_and_heading_at(rig, clip, t).0
}

/// [`root_at`] and the root's heading rotation (`yaw_rotation(yaw)`).
fn root_and_heading_at(rig: &Rig, clip: &Clip, t: f64) -> (RootPose, Quat) {
    let f = t / clip.frame_time_secs();
    let (i, k, w) = clip.frame_pair(f);
    let (qa, pa) = (clip.rotation(i, rig.root), clip.translation(i, rig.root));
    let (mut root, heading) = if w <= 0.0 || i == k {
        RootPose::with_heading(rig, qa, pa)
    } else {
        let (qb, pb) = (clip.rotation(k, rig.root), clip.translation(k, rig.root));
        RootPose::with_heading(rig, nlerp_short(qa, qb, w), pa.lerp(pb, w))
    };
    let frames = clip.frame_count();
    let last = (frames - 1) as f64;
    if f > last && frames >= 2 {
        let a = RootPose::of_frame(rig, clip, frames - 2);
        let (d, dy) = a.step_to(rig, &root);
        let k = (f - last) as f32;
        (root.ground, root.yaw) = root.advanced(rig, d * k, dy * k);
    } else if f < 0.0 && frames >= 2 {
        let b = RootPose::of_frame(rig, clip, 1);
        let (d, dy) = root.step_to(rig, &b);
        let k = (-f) as f32;
        (root.ground, root.yaw) = root.advanced(rig, -d * k, -dy * k);
    } else {
        return (root, heading);
    }
    (root, rig.yaw_rotation(root.yaw))
}

/// The heading change (radians, unwrapped: a full spin counts as 2 pi) of a clip's root from
/// time `t0` to `t1`, summed over its frames.
pub fn turning(rig: &Rig, clip: &Clip, t0: f64, t1: f64) -> f32 {
    let dt = clip.frame_time_secs();
    let mut prev = root_at(rig, clip, t0).yaw;
    let mut total = 0.0;
    let mut f = (t0 / dt).floor() + 1.0;
    loop {
        let t = (f * dt).min(t1);
        let yaw = root_at(rig, clip, t).yaw;
        total += super::root::wrap_angle(yaw - prev);
        prev = yaw;
        if t >= t1 {
            return total;
        }
        f += 1.0;
    }
}

/// Frames with the root pose that would follow the last one (where the next piece, or the next
/// repetition of a loop, starts).
#[derive(Clone, Debug)]
pub struct Piece {
    pub clip: Clip,
    pub next_root: RootPose,
}

impl Piece {
    /// Frames `[start, end)` of a clip (times in seconds, resampled to whole frames from
    /// `start`), with the root at `end` as the next root.
    pub fn cut(rig: &Rig, clip: &Clip, start: f64, end: f64) -> Result<Piece, CyclifyError> {
        let dt = clip.frame_time_secs();
        let frames = ((end - start) / dt).round().max(1.0) as usize;
        let step = (end - start) / frames as f64;
        let mut pose = LocalPose { rotations: Vec::new(), translations: Vec::new() };
        let (mut rotations, mut translations) = (Vec::new(), Vec::new());
        for k in 0..frames {
            clip.sample_into((start + k as f64 * step) / dt, &mut pose);
            rotations.extend_from_slice(&pose.rotations);
            translations.extend_from_slice(&pose.translations);
        }
        let next_root = sample_clip_into(rig, clip, end, &mut pose);
        Ok(Piece { clip: Clip::from_unit_parts(clip.skeleton_arc().clone(), dt, rotations, translations)?, next_root })
    }

    /// The root of frame `k`.
    pub fn root(&self, rig: &Rig, k: usize) -> RootPose {
        RootPose::of_frame(rig, &self.clip, k)
    }

    /// The piece with its loop delta removed: the root's travel and heading change from the
    /// first frame to `next_root` taken back a little on every frame, so that the next
    /// repetition starts where this one did.
    pub fn in_place(&self, rig: &Rig) -> Result<Piece, CyclifyError> {
        let n = self.clip.frame_count();
        let start = self.root(rig, 0);
        let travel = self.next_root.ground - start.ground;
        let drift = super::root::wrap_angle(self.next_root.yaw - start.yaw);
        let sk = self.clip.skeleton_arc().clone();
        let (mut rotations, mut translations) = (Vec::with_capacity(self.clip.rotations().len()), Vec::new());
        for k in 0..n {
            let u = k as f32 / n as f32;
            let mut r = RootPose::of_frame(rig, &self.clip, k);
            r.ground -= travel * u;
            r.yaw -= drift * u;
            r.push_frame(rig, &self.clip, k, &mut rotations, &mut translations);
        }
        let next_root = RootPose { ground: start.ground, yaw: start.yaw, ..self.next_root };
        Ok(Piece { clip: Clip::from_unit_parts(sk, self.clip.frame_time_secs(), rotations, translations)?, next_root })
    }

    /// The heading change (radians, unwrapped) from the first frame to `next_root`.
    pub fn turning(&self, rig: &Rig) -> f32 {
        let n = self.clip.frame_count();
        let yaw = |k: usize| if k < n { RootPose::of_frame(rig, &self.clip, k).yaw } else { self.next_root.yaw };
        (0..n).map(|k| super::root::wrap_angle(yaw(k + 1) - yaw(k))).sum()
    }

    /// The piece turned by an extra heading change that grows from nothing at the first frame to
    /// `extra` (radians) at `next_root` along `curve` (rising as the curve falls), each frame's
    /// step turned with it: the same poses on a trajectory that bends by `extra` more.
    pub fn turned_by(&self, rig: &Rig, extra: f32, curve: WeightCurve) -> Result<Piece, CyclifyError> {
        let n = self.clip.frame_count();
        if extra.abs() < 1e-6 {
            return Ok(self.clone());
        }
        let sk = self.clip.skeleton_arc().clone();
        let slot = sk.translation_slot(rig.root);
        let c = |k: usize| extra * (1.0 - curve.falling(k as f64 / n as f64) as f32);
        let mut rotations = self.clip.rotations().to_vec();
        let mut translations = self.clip.translations().to_vec();
        let (nj, nt) = (sk.len(), sk.translated_joints().len());
        let roots: Vec<RootPose> =
            (0..n).map(|k| RootPose::of_frame(rig, &self.clip, k)).chain([self.next_root]).collect();
        let mut ground = roots[0].ground;
        let mut out_next = self.next_root;
        for k in 0..=n {
            if k > 0 {
                let turn = rig.yaw_rotation(0.5 * (c(k - 1) + c(k)));
                ground += turn * (roots[k].ground - roots[k - 1].ground);
            }
            let yaw = roots[k].yaw + c(k);
            if k == n {
                out_next = RootPose { yaw, ground, ..self.next_root };
                break;
            }
            let r = &mut rotations[k * nj + rig.root.0];
            *r = (rig.yaw_rotation(c(k)) * *r).normalize();
            if let Some(s) = slot {
                translations[k * nt + s] = ground + rig.up * roots[k].height;
            }
        }
        Ok(Piece {
            clip: Clip::from_unit_parts(sk, self.clip.frame_time_secs(), rotations, translations)?,
            next_root: out_next,
        })
    }

    /// The piece turned (as [`Piece::turned_by`]) so that its heading change is `target`
    /// (radians, unwrapped).
    pub fn with_turning(&self, rig: &Rig, target: f32, curve: WeightCurve) -> Result<Piece, CyclifyError> {
        self.turned_by(rig, target - self.turning(rig), curve)
    }
}

/// How a blend treats the root.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RootBlend {
    /// The root takes part in the blend like every joint.
    Blend,
    /// The root follows the first input throughout.
    FollowFirst,
}

/// Weight curves falling from 1 to 0 over `u` in `[0, 1]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WeightCurve {
    /// `1 - u` (the paper's).
    Linear,
    /// `1 - (3u^2 - 2u^3)`: zero slope at both ends.
    #[default]
    Smoothstep,
    /// `(1 + cos(pi u)) / 2`.
    Cosine,
}

impl WeightCurve {
    pub fn falling(self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self {
            WeightCurve::Linear => 1.0 - u,
            WeightCurve::Smoothstep => 1.0 - u * u * (3.0 - 2.0 * u),
            WeightCurve::Cosine => 0.5 * (1.0 + (std::f64::consts::PI * u).cos()),
        }
    }
}

/// The monotone piecewise-linear map that sends each event of one segment onto the
/// corresponding event of another (extended linearly beyond the ends).
///
/// # Invariants
/// `from` and `to` have the same length (at least 2) and both increase strictly.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeWarp {
    from: Vec<f64>,
    to: Vec<f64>,
}

impl TimeWarp {
    pub fn new(from: Vec<f64>, to: Vec<f64>) -> Result<TimeWarp, CyclifyError> {
        let inc = |v: &[f64]| v.len() >= 2 && v.windows(2).all(|w| w[1] > w[0]) && v.iter().all(|x| x.is_finite());
        if from.len() != to.len() {
            return Err(CyclifyError::EventCountMismatch { first: from.len(), second: to.len() });
        }
        if !inc(&from) || !inc(&to) {
            return Err(CyclifyError::BadEvents("time-warp events must increase".into()));
        }
        Ok(TimeWarp { from, to })
    }

    pub fn apply(&self, t: f64) -> f64 {
        let n = self.from.len();
        let k = match self.from.iter().position(|&e| e > t) {
            Some(0) => 0,
            Some(k) => k - 1,
            None => n - 2,
        }
        .min(n - 2);
        let (a, b) = (self.from[k], self.from[k + 1]);
        let (c, d) = (self.to[k], self.to[k + 1]);
        c + (t - a) / (b - a) * (d - c)
    }
}

/// `SyncBlend(S1, S2, w)`: both inputs run through their events in step (phase `p` in `[0, n]`,
/// event `k` at `p = k`); poses are blended with weight `w(p/n)` on S1, falling from 1 to 0;
/// the root is blended in trajectory-relative form (height, heading-relative rotation, and the
/// per-frame step in the heading frame) and re-integrated from S1's start; time advances with
/// `dt/dp = w dt1/dp + (1 - w) dt2/dp`. The result starts as S1 and ends as S2; it holds
/// `round(T / dt)` frames (T its blended duration) and its `next_root` is where S2's end lands.
pub fn sync_blend(
    rig: &Rig,
    s1: &Segment<'_>,
    s2: &Segment<'_>,
    curve: WeightCurve,
    root: RootBlend,
) -> Result<Piece, CyclifyError> {
    let n = s1.intervals();
    if s2.intervals() != n {
        return Err(CyclifyError::EventCountMismatch { first: s1.events.len(), second: s2.events.len() });
    }
    let phases: Vec<f64> = (0..=n).map(|k| k as f64).collect();
    let tau1 = TimeWarp::new(phases.clone(), s1.events.clone())?;
    let tau2 = TimeWarp::new(phases, s2.events.clone())?;
    let w = |p: f64| curve.falling(p / n as f64);
    // Output time as a function of phase, by the trapezoid rule on a fine grid.
    const PER_INTERVAL: usize = 64;
    let grid = n * PER_INTERVAL;
    // The rate in a cell is that of the event interval the cell lies in.
    let weights: Vec<f64> = (0..=grid).map(|g| w(g as f64 / PER_INTERVAL as f64)).collect();
    let mut t_out = vec![0.0f64; grid + 1];
    for g in 1..=grid {
        let k = (g - 1) / PER_INTERVAL;
        let d1 = s1.events[k + 1] - s1.events[k];
        let d2 = s2.events[k + 1] - s2.events[k];
        let mean_w = 0.5 * (weights[g - 1] + weights[g]);
        t_out[g] = t_out[g - 1] + (d2 + (d1 - d2) * mean_w) / PER_INTERVAL as f64;
    }
    let total = t_out[grid];
    let dt = s1.clip.frame_time_secs();
    let frames = (total / dt).round().max(1.0) as usize;
    // Output frames are visited in increasing time, so the grid cell is found by walking on.
    let mut cell = 1;
    let mut phase_at = |t: f64| -> f64 {
        while cell < grid && t_out[cell] <= t {
            cell += 1;
        }
        let (a, b) = (t_out[cell - 1], t_out[cell]);
        let frac = if b > a { (t - a) / (b - a) } else { 0.0 };
        ((cell - 1) as f64 + frac.clamp(0.0, 1.0)) / PER_INTERVAL as f64
    };
    let sk = s1.clip.skeleton();
    let (nj, nt) = (sk.len(), sk.translated_joints().len());
    let root_slot = sk.translation_slot(rig.root);
    let mut rotations = Vec::with_capacity(frames * nj);
    let mut translations = Vec::with_capacity(frames * nt);
    // Headings (yaw rotations) are carried from frame to frame rather than recomputed.
    type Headed = (RootPose, Quat);
    let mut prev: Option<(Headed, Headed, f64)> = None;
    let mut track = (Vec3::ZERO, 0.0f32);
    let mut track_heading = Quat::IDENTITY;
    let mut next_root = None;
    for k in 0..=frames {
        let p = phase_at(total * k as f64 / frames as f64);
        let wk = w(p);
        let (t1, t2) = (tau1.apply(p), tau2.apply(p));
        let (rh1, rh2) = (s1.root_and_heading_at(rig, t1), s2.root_and_heading_at(rig, t2));
        let (r1, r2) = (rh1.0, rh2.0);
        let wr = if root == RootBlend::FollowFirst { 1.0 } else { wk } as f32;
        (track, track_heading) = match prev {
            None => ((r1.ground, r1.yaw), rh1.1),
            Some(((p1, h1), (p2, h2), wp)) => {
                let (d1, y1) = p1.step_with_heading(h1, &r1);
                let (d2, y2) = p2.step_with_heading(h2, &r2);
                let ws = if root == RootBlend::FollowFirst { 1.0 } else { (0.5 * (wp + wk)) as f32 };
                let yaw = track.1 + y2 + (y1 - y2) * ws;
                ((track.0 + track_heading * d2.lerp(d1, ws), yaw), rig.yaw_rotation(yaw))
            }
        };
        prev = Some((rh1, rh2, wk));
        let blended_root = RootPose {
            yaw: track.1,
            ground: track.0,
            height: r2.height + (r1.height - r2.height) * wr,
            relative: nlerp_short(r2.relative, r1.relative, wr),
        };
        if k == frames {
            next_root = Some(blended_root);
            break;
        }
        // The four frames around the two samples, mixed with one normalisation per joint: the
        // interpolation inside each input and the blend between them at once.
        let wf = wk as f32;
        let ((a0, a1, ta), (b0, b1, tb)) = (s1.frame_pair(t1), s2.frame_pair(t2));
        let c = [wf * (1.0 - ta), wf * ta, (1.0 - wf) * (1.0 - tb), (1.0 - wf) * tb];
        let (qa0, qa1) = (s1.clip.frame_rotations(a0), s1.clip.frame_rotations(a1));
        let (qb0, qb1) = (s2.clip.frame_rotations(b0), s2.clip.frame_rotations(b1));
        let base = rotations.len();
        // Neighbouring frames of one clip share a hemisphere (clips are sign-continuous), so
        // one sign decides for both frames of the first input.
        rotations.extend((0..nj).map(|j| {
            let r = qb0[j];
            let ca = if qa0[j].dot(r) < 0.0 { [-c[0], -c[1]] } else { [c[0], c[1]] };
            r * c[2] + qb1[j] * c[3] + qa0[j] * ca[0] + qa1[j] * ca[1]
        }));
        for (q, r) in rotations[base..].iter_mut().zip(qb0) {
            let len2 = q.length_squared();
            *q = if len2 > 1e-24 { *q * len2.sqrt().recip() } else { *r };
        }
        rotations[base + rig.root.0] = (track_heading * blended_root.relative).normalize();
        let base = translations.len();
        let (pa0, pa1) = (s1.clip.frame_translations(a0), s1.clip.frame_translations(a1));
        let (pb0, pb1) = (s2.clip.frame_translations(b0), s2.clip.frame_translations(b1));
        translations.extend((0..nt).map(|j| pa0[j] * c[0] + pa1[j] * c[1] + pb0[j] * c[2] + pb1[j] * c[3]));
        if let Some(slot) = root_slot {
            translations[base + slot] = blended_root.ground + rig.up * blended_root.height;
        }
    }
    let clip = Clip::from_unit_parts(s1.clip.skeleton_arc().clone(), dt, rotations, translations)?;
    Ok(Piece { clip, next_root: next_root.unwrap_or_else(|| RootPose::of_pose(rig, s1.clip, &s1.clip.pose(0))) })
}

/// `Append(S1, S2, ...)`: concatenation, each piece's trajectory turned and moved so that its
/// first frame stands where the previous piece's `next_root` says.
pub fn append(rig: &Rig, pieces: &[Piece]) -> Result<Piece, CyclifyError> {
    let first = pieces.first().ok_or(CyclifyError::Empty)?;
    let sk = first.clip.skeleton_arc().clone();
    let dt = first.clip.frame_time_secs();
    let (nj, nt) = (sk.len(), sk.translated_joints().len());
    let mut rotations = first.clip.rotations().to_vec();
    let mut translations = first.clip.translations().to_vec();
    let mut next = first.next_root;
    for piece in &pieces[1..] {
        let start = RootPose::of_frame(rig, &piece.clip, 0);
        let t = GroundTransform::between(rig, (start.ground, start.yaw), (next.ground, next.yaw));
        // Turning about up and moving along the ground change only the root joint: its
        // rotation is turned and its position turned and moved.
        // Each piece is sign-continuous already; at the join, a joint whose first quaternion
        // lies in the other hemisphere from the last one before it is negated throughout the
        // piece, which keeps the whole sign-continuous.
        let turn = rig.yaw_rotation(t.yaw);
        let slot = sk.translation_slot(rig.root);
        let turned = |k: usize, j: usize| {
            let q = piece.clip.frame_rotations(k)[j];
            if j == rig.root.0 { (turn * q).normalize() } else { q }
        };
        let before = rotations.len() - nj;
        let signs: Vec<f32> =
            (0..nj).map(|j| if rotations[before + j].dot(turned(0, j)) < 0.0 { -1.0 } else { 1.0 }).collect();
        let flips = signs.contains(&-1.0);
        for k in 0..piece.clip.frame_count() {
            if flips {
                rotations.extend((0..nj).map(|j| turned(k, j) * signs[j]));
            } else {
                let rb = rotations.len();
                rotations.extend_from_slice(piece.clip.frame_rotations(k));
                rotations[rb + rig.root.0] = turned(k, rig.root.0);
            }
            let tb = translations.len();
            translations.extend_from_slice(piece.clip.frame_translations(k));
            if let Some(s) = slot {
                translations[tb + s] = turn * translations[tb + s] + t.shift;
            }
        }
        next = t.apply(rig, &piece.next_root);
    }
    debug_assert_eq!(rotations.len() % nj, 0);
    debug_assert!(nt == 0 || translations.len() % nt == 0);
    Ok(Piece { clip: Clip::from_continuous_unit_parts(sk, dt, rotations, translations)?, next_root: next })
}

/// `Mirror(S)`: left and right swapped and everything reflected across the sagittal plane (the
/// vertical plane through the clip's first root position that holds its mean facing). Each
/// joint's rotation is carried through its fitted reflection ([`Rig::reflect`]), so rigs whose
/// rest frames are not aligned with the model axes mirror correctly too.
pub fn mirror(rig: &Rig, clip: &Clip) -> Result<Clip, CyclifyError> {
    mirror_frames(rig, clip, 0..clip.frame_count())
}

/// [`mirror`] of frames `range` of a clip (clamped to the clip, at least one frame), without
/// copying them out first: the same as mirroring `clip.slice(range)`.
pub fn mirror_frames(rig: &Rig, clip: &Clip, range: std::ops::Range<usize>) -> Result<Clip, CyclifyError> {
    let sk = clip.skeleton();
    let end = range.end.min(clip.frame_count()).max(1);
    let start = range.start.min(end - 1);
    let frames = end - start;
    let mut facing = Vec3::ZERO;
    for f in start..end {
        facing += rig.facing(clip.rotation(f, rig.root));
    }
    let forward = rig.ground(facing).normalize_or(rig.reference_forward);
    let normal = forward.cross(rig.up).normalize();
    let m_world = super::rig::reflection(normal);
    let origin = rig.ground(clip.translation(start, rig.root));
    let k = &rig.reflect;
    // Every reflection is minus a proper rotation (K = -P), and two minus signs cancel, so
    // `K_p^T R K_j = P_p^-1 R P_j` and `M_w R K_root = Q_w R P_root` with `Q_w = -M_w`:
    // quaternion products only.
    let proper = |m: Mat3| Quat::from_mat3(&(-m)).normalize();
    let p: Vec<Quat> = k.iter().map(|m| proper(*m)).collect();
    let q_world = proper(m_world);
    // Each joint's rotation becomes `left * r * right` (identity factors for joints outside the
    // root's subtree).
    let factors: Vec<(Quat, Quat)> = (0..sk.len())
        .map(|j| {
            let id = JointId(j);
            if id == rig.root {
                (q_world, p[j])
            } else if let Some(par) = sk.parent(id).filter(|_| sk.ancestors(id).any(|a| a == rig.root)) {
                (p[par.0].inverse(), p[j])
            } else {
                (Quat::IDENTITY, Quat::IDENTITY)
            }
        })
        .collect();
    // `q -> l q r` is linear in q's four components; for most joints of axis-aligned rigs it
    // only flips signs of components, which is cheaper than two products.
    let signs: Vec<Option<Vec4>> = factors
        .iter()
        .map(|&(l, r)| {
            let basis = [Vec4::X, Vec4::Y, Vec4::Z, Vec4::W];
            let images = basis.map(|e| Vec4::from(l * Quat::from_vec4(e) * r));
            let mask = Vec4::new(images[0].x, images[1].y, images[2].z, images[3].w);
            let diagonal =
                basis.iter().zip(&images).all(|(e, im)| (*e * mask.dot(*e) - *im).abs().max_element() < 1e-6);
            diagonal.then(|| mask.signum())
        })
        .collect();
    let mirror_of: Vec<usize> = (0..sk.len()).map(|j| sk.mirror_of(JointId(j)).0).collect();
    let mut rotations = Vec::with_capacity(frames * sk.len());
    let mut translations = Vec::with_capacity(frames * sk.translated_joints().len());
    for f in start..end {
        let src = clip.frame_rotations(f);
        rotations.extend(factors.iter().zip(&signs).zip(&mirror_of).map(|(((l, r), sign), &m)| match sign {
            Some(sign) => Quat::from_vec4(Vec4::from(src[m]) * *sign),
            None => *l * src[m] * *r,
        }));
        for &j in sk.translated_joints() {
            let t = clip.translation(f, sk.mirror_of(j));
            translations.push(if j == rig.root {
                origin + m_world * (t - origin)
            } else {
                match sk.parent(j) {
                    Some(par) => k[par.0].transpose() * t,
                    None => t,
                }
            });
        }
    }
    Ok(Clip::from_continuous_unit_parts(clip.skeleton_arc().clone(), clip.frame_time_secs(), rotations, translations)?)
}

/// Key events of a mirrored clip: the same times, left and right swapped.
pub fn mirror_events(events: &[KeyEvent]) -> Vec<KeyEvent> {
    events.iter().map(|e| KeyEvent { side: e.side.map(Side::other), ..*e }).collect()
}

/// Resamples a clip to `frames` frames over the same span `[0, F*dt)` (a change of duration of
/// at most half a frame when `frames = round(duration / dt)`).
pub fn resample(clip: &Clip, frames: usize) -> Result<Clip, CyclifyError> {
    let frames = frames.max(1);
    let scale = clip.frame_count() as f64 / frames as f64;
    let poses: Vec<LocalPose> = (0..frames).map(|k| clip.sample(k as f64 * scale)).collect();
    Ok(Clip::from_poses(clip.skeleton_arc().clone(), clip.frame_time_secs(), &poses)?)
}
