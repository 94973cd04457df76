//! The edit operations of spec section 4: Reverse, Mirror, TimeWarp, SyncBlend, Append. All are
//! pure: they read clips and return new data.

use super::root::{GroundTransform, RootPose};
use super::{CyclifyError, Rig};
use crate::events::{KeyEvent, Side};
use crate::math::nlerp_short;
use crate::model::{Clip, JointId, LocalPose};
use glam::{Mat3, Quat, Vec3};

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

    /// [`Segment::sample`] into a pose whose buffers are reused; returns the root.
    pub fn sample_into(&self, rig: &Rig, t: f64, pose: &mut LocalPose) -> RootPose {
        sample_clip_into(rig, self.clip, self.clip_time(t), pose)
    }
}

/// A clip's pose and root at time `t`; past the last frame, the root is extrapolated by the
/// last step (so the pose that would follow the final frame is defined).
pub fn sample_clip(rig: &Rig, clip: &Clip, t: f64) -> (LocalPose, RootPose) {
    let mut pose = LocalPose { rotations: Vec::new(), translations: Vec::new() };
    let root = sample_clip_into(rig, clip, t, &mut pose);
    (pose, root)
}

/// [`sample_clip`] into a pose whose buffers are reused; returns the root.
pub fn sample_clip_into(rig: &Rig, clip: &Clip, t: f64, pose: &mut LocalPose) -> RootPose {
    let dt = clip.frame_time_secs();
    let f = t / dt;
    let last = (clip.frame_count() - 1) as f64;
    clip.sample_into(f, pose);
    let mut root = RootPose::of_pose(rig, clip, pose);
    if f > last && clip.frame_count() >= 2 {
        let a = RootPose::of_pose(rig, clip, &clip.pose(clip.frame_count() - 2));
        let (d, dy) = a.step_to(rig, &root);
        let k = (f - last) as f32;
        let (g, y) = root.advanced(rig, d * k, dy * k);
        root.ground = g;
        root.yaw = y;
    } else if f < 0.0 && clip.frame_count() >= 2 {
        let b = RootPose::of_pose(rig, clip, &clip.pose(1));
        let (d, dy) = root.step_to(rig, &b);
        let k = (-f) as f32;
        let (g, y) = root.advanced(rig, -d * k, -dy * k);
        root.ground = g;
        root.yaw = y;
    }
    root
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
        Ok(Piece { clip: Clip::new(clip.skeleton_arc().clone(), dt, rotations, translations)?, next_root })
    }

    /// The root of frame `k`.
    pub fn root(&self, rig: &Rig, k: usize) -> RootPose {
        RootPose::of_pose(rig, &self.clip, &self.clip.pose(k))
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
    let rate = |p: f64| {
        let k = (p.floor() as usize).min(n - 1);
        let d1 = s1.events[k + 1] - s1.events[k];
        let d2 = s2.events[k + 1] - s2.events[k];
        w(p) * d1 + (1.0 - w(p)) * d2
    };
    let mut t_out = vec![0.0f64; grid + 1];
    for g in 1..=grid {
        let (p0, p1) = ((g - 1) as f64 / PER_INTERVAL as f64, g as f64 / PER_INTERVAL as f64);
        // Sample the rate just inside each cell so that interval ends use their own interval.
        let r = 0.5 * (rate(p0 + 1e-9) + rate(p1 - 1e-9));
        t_out[g] = t_out[g - 1] + r * (p1 - p0);
    }
    let total = t_out[grid];
    let dt = s1.clip.frame_time_secs();
    let frames = (total / dt).round().max(1.0) as usize;
    let phase_at = |t: f64| -> f64 {
        let g = t_out.partition_point(|&x| x <= t).clamp(1, grid);
        let (a, b) = (t_out[g - 1], t_out[g]);
        let frac = if b > a { (t - a) / (b - a) } else { 0.0 };
        ((g - 1) as f64 + frac.clamp(0.0, 1.0)) / PER_INTERVAL as f64
    };
    let sk = s1.clip.skeleton();
    let (nj, nt) = (sk.len(), sk.translated_joints().len());
    let root_slot = sk.translation_slot(rig.root);
    let mut rotations = Vec::with_capacity(frames * nj);
    let mut translations = Vec::with_capacity(frames * nt);
    let empty = || LocalPose { rotations: Vec::with_capacity(nj), translations: Vec::with_capacity(nt) };
    let (mut pose1, mut pose2) = (empty(), empty());
    let mut prev: Option<(RootPose, RootPose, f64)> = None;
    let mut track = (Vec3::ZERO, 0.0f32);
    let mut next_root = None;
    for k in 0..=frames {
        let p = phase_at(total * k as f64 / frames as f64);
        let wk = w(p);
        let r1 = s1.sample_into(rig, tau1.apply(p), &mut pose1);
        let r2 = s2.sample_into(rig, tau2.apply(p), &mut pose2);
        let wr = if root == RootBlend::FollowFirst { 1.0 } else { wk } as f32;
        track = match prev {
            None => (r1.ground, r1.yaw),
            Some((p1, p2, wp)) => {
                let (d1, y1) = p1.step_to(rig, &r1);
                let (d2, y2) = p2.step_to(rig, &r2);
                let ws = if root == RootBlend::FollowFirst { 1.0 } else { (0.5 * (wp + wk)) as f32 };
                let here = RootPose { yaw: track.1, ground: track.0, height: 0.0, relative: Quat::IDENTITY };
                here.advanced(rig, d2.lerp(d1, ws), y2 + (y1 - y2) * ws)
            }
        };
        prev = Some((r1, r2, wk));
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
        let wf = wk as f32;
        let base = rotations.len();
        rotations.extend(pose2.rotations.iter().zip(&pose1.rotations).map(|(b, a)| nlerp_short(*b, *a, wf)));
        rotations[base + rig.root.0] = (rig.yaw_rotation(blended_root.yaw) * blended_root.relative).normalize();
        let base = translations.len();
        translations.extend(pose2.translations.iter().zip(&pose1.translations).map(|(b, a)| b.lerp(*a, wf)));
        if let Some(slot) = root_slot {
            translations[base + slot] = blended_root.ground + rig.up * blended_root.height;
        }
    }
    let clip = Clip::new(s1.clip.skeleton_arc().clone(), dt, rotations, translations)?;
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
        for k in 0..piece.clip.frame_count() {
            t.apply(rig, &RootPose::of_frame(rig, &piece.clip, k)).push_frame(
                rig,
                &piece.clip,
                k,
                &mut rotations,
                &mut translations,
            );
        }
        next = t.apply(rig, &piece.next_root);
    }
    debug_assert_eq!(rotations.len() % nj, 0);
    debug_assert!(nt == 0 || translations.len() % nt == 0);
    Ok(Piece { clip: Clip::new(sk, dt, rotations, translations)?, next_root: next })
}

/// `Mirror(S)`: left and right swapped and everything reflected across the sagittal plane (the
/// vertical plane through the clip's first root position that holds its mean facing). Each
/// joint's rotation is carried through its fitted reflection ([`Rig::reflect`]), so rigs whose
/// rest frames are not aligned with the model axes mirror correctly too.
pub fn mirror(rig: &Rig, clip: &Clip) -> Result<Clip, CyclifyError> {
    let sk = clip.skeleton();
    let frames = clip.frame_count();
    let mut facing = Vec3::ZERO;
    for f in 0..frames {
        facing += rig.facing(clip.rotation(f, rig.root));
    }
    let forward = rig.ground(facing).normalize_or(rig.reference_forward);
    let normal = forward.cross(rig.up).normalize();
    let m_world = super::rig::reflection(normal);
    let origin = rig.ground(clip.translation(0, rig.root));
    let k = &rig.reflect;
    // Every reflection is minus a proper rotation (K = -P), and two minus signs cancel, so
    // `K_p^T R K_j = P_p^-1 R P_j` and `M_w R K_root = Q_w R P_root` with `Q_w = -M_w`:
    // quaternion products only.
    let proper = |m: Mat3| Quat::from_mat3(&(-m)).normalize();
    let p: Vec<Quat> = k.iter().map(|m| proper(*m)).collect();
    let q_world = proper(m_world);
    enum Rule {
        Keep,
        Root,
        Child(usize),
    }
    let rules: Vec<Rule> = (0..sk.len())
        .map(|j| {
            let id = JointId(j);
            if id == rig.root {
                Rule::Root
            } else if let Some(par) = sk.parent(id).filter(|_| sk.ancestors(id).any(|a| a == rig.root)) {
                Rule::Child(par.0)
            } else {
                Rule::Keep
            }
        })
        .collect();
    let mirror_of: Vec<usize> = (0..sk.len()).map(|j| sk.mirror_of(JointId(j)).0).collect();
    let mut rotations = Vec::with_capacity(frames * sk.len());
    let mut translations = Vec::with_capacity(frames * sk.translated_joints().len());
    for f in 0..frames {
        let src = clip.frame_rotations(f);
        for (j, rule) in rules.iter().enumerate() {
            let r = src[mirror_of[j]];
            rotations.push(match rule {
                Rule::Root => q_world * r * p[j],
                Rule::Child(par) => p[*par].inverse() * r * p[j],
                Rule::Keep => r,
            });
        }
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
    Ok(Clip::new(clip.skeleton_arc().clone(), clip.frame_time_secs(), rotations, translations)?)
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
