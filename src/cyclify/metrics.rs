//! Seam figures (spec section 6), computable for any loop. All are unit-free and computed on
//! pose features: model-space joint positions relative to the root's ground position, turned
//! to a common heading (so a loop's travel and turning do not count as pose change).

use super::Rig;
use super::fidelity::{KEPT_RATIO, Limbs, Take, one_sided, rms_distance, rms_second};
use super::ops::Piece;
use super::root::{GroundTransform, wrap_angle};
use crate::kinematics::forward_kinematics;
use crate::math::{percentile, to_scaled_axis};
use crate::model::{Clip, JointId};
use glam::Vec3;
use std::sync::Arc;

/// Which quality bar a loop is held to: gait (walks, runs) or other motion (gestures,
/// actions, jumps).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotionClass {
    Gait,
    #[default]
    Other,
}

impl MotionClass {
    /// The largest `step_ratio` of a seam nobody sees.
    pub fn step_limit(self) -> f32 {
        match self {
            MotionClass::Gait => 1.3,
            MotionClass::Other => 1.6,
        }
    }

    /// The largest `accel_ratio` of a seam nobody sees.
    pub fn accel_limit(self) -> f32 {
        match self {
            MotionClass::Gait => 1.5,
            MotionClass::Other => 2.0,
        }
    }

    /// The largest `pose_deviation` (percent of body height) of a faithful loop.
    pub fn pose_deviation_limit(self) -> f32 {
        match self {
            MotionClass::Gait => 3.0,
            MotionClass::Other => 5.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            MotionClass::Gait => "gait",
            MotionClass::Other => "other",
        }
    }
}

/// Above this `interior_pop` a pop inside the loop is visible.
pub const INTERIOR_POP_LIMIT: f32 = 1.6;
/// The largest `turn_error_deg` (either way) of a faithful loop.
pub const TURN_ERROR_LIMIT_DEG: f32 = 25.0;
/// The loop's foot skate may be at most this many times the original's.
pub const FOOT_SKATE_LIMIT: f32 = 1.25;
/// Below this foot skate (body heights per second; 0.035 mm/s on a body of 1.75 m) feet are
/// held still to within the rounding of their positions: an original cycle that skates less
/// is taken as skating this much, so that feet a capture or a clean-up holds perfectly still
/// (skate 0) do not leave no allowance at all. Every shared clip skates ten times more.
pub const FOOT_SKATE_FLOOR: f32 = 2e-5;

/// The largest `foot_lock_offset` (percent of body height) of a faithful loop: a foot held
/// farther than this from where the capture planted it has visibly moved (3.5 cm on a body of
/// 1.75 m).
pub const FOOT_LOCK_OFFSET_LIMIT: f32 = 2.0;

/// The least `coverage` of a faithful loop (spec section 8): a loop whose hands and feet reach
/// less than this of where the capture's reach around the cycle leaves part of the motion out
/// (half a stride covers about half of a foot's fore-aft range).
pub const COVERAGE_LIMIT: f32 = 0.9;
/// The least length of a faithful loop as a fraction of the motion's fundamental period.
pub const PERIOD_LIMIT: f32 = 0.9;
/// A limb end's range on an axis smaller than this (body heights) around the cycle is not
/// counted in `coverage`: a hand that hangs still has no reach a loop could miss.
pub const COVERAGE_FLOOR: f32 = 0.05;

/// The most foot skate a loop may have given the original's.
pub fn foot_skate_allowed(original: f32) -> f32 {
    FOOT_SKATE_LIMIT * original.max(FOOT_SKATE_FLOOR)
}

/// The figures of one loop against the original cycle it was made from and the take it was
/// cut from (spec sections 6 and 7). Pose changes are measured on pose features (joint
/// positions relative to the root's ground position, turned to heading zero), so a loop's
/// travel and turning are not pose change.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SeamFigures {
    /// The bar the loop is held to (gait or other motion).
    pub class: MotionClass,
    /// Pose change across the seam (last frame to the first) over the typical pose change
    /// between consecutive frames inside the loop (their median; where the seam falls in a
    /// rest, the rest's own). Unit-free; about 1 for a perfect loop.
    pub step_ratio: f32,
    /// The larger of the two second differences that straddle the seam over the 95th percentile
    /// of second differences inside the loop (in a rest, the rest's own). Unit-free; about 1 or
    /// below for a perfect loop.
    pub accel_ratio: f32,
    /// `step_ratio` of the worst single joint (joints that barely move are measured against
    /// a tenth of the whole pose's median step, not their own). Unit-free.
    pub max_joint_step_ratio: f32,
    /// Mean distance from the loop to the original cycle at the same phase, percent of body
    /// height.
    pub deviation: f32,
    /// Mean horizontal foot speed while a foot is in contact, body heights per second: the
    /// loop played twice (so the seam is inside), and the original cycle.
    pub foot_skate: f32,
    pub foot_skate_original: f32,
    /// Fraction of joint rotation components (each joint's rotation relative to its pose in the
    /// original cycle's first frame, as a scaled axis, per axis) whose range over the loop stays
    /// within the original cycle's range widened by 5 degrees, and the largest excess in degrees.
    pub joint_range_ok: f32,
    pub joint_range_excess_deg: f32,
    /// Displacement (body heights, in the loop's start heading frame) and heading change
    /// (degrees) per loop.
    pub loop_delta_distance: f32,
    pub loop_delta_yaw_deg: f32,
    /// The largest pose change between neighbouring frames anywhere in the loop played
    /// cyclically (the seam included) over the 99th percentile of those of the original take.
    /// Unit-free; about 1 or below for a clean loop, above 1.6 a pop is visible.
    pub interior_pop: f32,
    /// The same for second differences (against the take's 99th percentile). Unit-free.
    pub interior_accel: f32,
    /// Heading change per loop minus the raw cut's heading change per loop, degrees, in
    /// (-180, 180]: the turn the loop adds to the capture's own.
    pub turn_error_deg: f32,
    /// For the left/right limb pairs (hands, feet) that are one-sided in the raw cut (the
    /// busier side at least 1.5x as fast relative to the pelvis, and at least 0.1 body heights
    /// per second): the smallest ratio, in the loop, of that same side's mean speed over the
    /// other's. Kept at 1.2 or more; `None` when no pair is one-sided.
    pub laterality: Option<f32>,
    /// The same ratio in the raw cut.
    pub laterality_original: Option<f32>,
    /// Mean over the loop's frames (at least 32 of them evenly spread) of the distance to the
    /// nearest pose anywhere in the original take, its frames and the motion between them
    /// (mean joint distance, within 0.05% of body height), percent of body height: blind to
    /// phase and timing, high for poses the capture never held.
    pub pose_deviation: f32,
    /// Where the foot lock holds a foot (leg IK during contacts inside the loop): the largest
    /// distance across the ground between the held foot and where the capture planted it (its
    /// position mid-contact, the same phase of the cycle, relative to the body there; for a
    /// cycle that stands in place, where it stands), percent of body height; 0 for a loop
    /// without a lock.
    pub foot_lock_offset: f32,
    /// How much of the capture's reach around the cycle the loop covers (spec section 8): for
    /// each hand and foot, its position in the root's heading frame has a range on each
    /// horizontal axis around the cycle (what one period of the capture reaches over the raw
    /// cut and half a cycle either side, [`Reach::around`]); the part of those ranges the
    /// loop's own ranges overlap, each range weighing by its length (ranges under
    /// [`COVERAGE_FLOOR`] not counted; 1 when none is counted). 1 = the loop reaches everywhere
    /// the capture did.
    pub coverage: f32,
    /// The loop's length over the motion's fundamental period (the lag of the first strong
    /// dip of the distance between root-relative poses around the cycle, not mirrored: a
    /// step is not a stride); `None` when the motion has no such period there.
    pub period_ratio: Option<f32>,
}

impl SeamFigures {
    /// Whether `coverage` is held to its limit: for gait, and for any motion with a period
    /// around the cycle. A gesture with no period (from rest to rest, a single kick) is one
    /// whole motion whatever it reaches, and loops that spread its seam shrink its reach a
    /// little at the ends: its coverage is shown, not held to the bar.
    pub fn coverage_counts(&self) -> bool {
        self.class == MotionClass::Gait || self.period_ratio.is_some()
    }

    /// Whether the loop holds a whole period of the motion (spec section 8): `period_ratio`
    /// and, where it counts, `coverage` at their limits.
    pub fn whole_period(&self) -> bool {
        (!self.coverage_counts() || self.coverage >= COVERAGE_LIMIT)
            && self.period_ratio.is_none_or(|r| r >= PERIOD_LIMIT)
    }

    /// Whether the side that leads a one-sided motion still leads it (true when there is none).
    pub fn laterality_kept(&self) -> bool {
        self.laterality.is_none_or(|r| r >= KEPT_RATIO)
    }

    /// Whether the loop keeps fidelity (spec section 7): no visible pop inside it, no turn
    /// added, the busy side kept, no pose the capture never held.
    pub fn keeps_fidelity(&self) -> bool {
        self.interior_pop <= INTERIOR_POP_LIMIT
            && self.turn_error_deg.abs() <= TURN_ERROR_LIMIT_DEG
            && self.laterality_kept()
            && self.pose_deviation <= self.class.pose_deviation_limit()
            && self.foot_lock_offset <= FOOT_LOCK_OFFSET_LIMIT
            && self.whole_period()
    }

    /// Whether the seam is invisible and the feet do not slide more than in the original:
    /// `step_ratio` and `accel_ratio` within the class's limits, `foot_skate` at most
    /// [`FOOT_SKATE_LIMIT`] times the original's.
    pub fn meets_seam(&self) -> bool {
        self.step_ratio <= self.class.step_limit()
            && self.accel_ratio <= self.class.accel_limit()
            && self.foot_skate <= foot_skate_allowed(self.foot_skate_original)
    }

    /// The whole bar: fidelity and seam.
    pub fn meets_bar(&self) -> bool {
        self.keeps_fidelity() && self.meets_seam()
    }

    /// The figures that miss the bar, each with its value and limit (`"step 2.10 > 1.3"`),
    /// fidelity first.
    pub fn misses(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.interior_pop > INTERIOR_POP_LIMIT {
            out.push(format!("pop {:.2} > {INTERIOR_POP_LIMIT}", self.interior_pop));
        }
        if self.turn_error_deg.abs() > TURN_ERROR_LIMIT_DEG {
            out.push(format!("turn {:+.1}° beyond ±{TURN_ERROR_LIMIT_DEG}°", self.turn_error_deg));
        }
        if let Some(r) = self.laterality.filter(|_| !self.laterality_kept()) {
            out.push(format!("laterality {r:.2} < {KEPT_RATIO} (side swapped)"));
        }
        if self.pose_deviation > self.class.pose_deviation_limit() {
            out.push(format!("pose deviation {:.1}% > {}%", self.pose_deviation, self.class.pose_deviation_limit()));
        }
        if self.foot_lock_offset > FOOT_LOCK_OFFSET_LIMIT {
            out.push(format!("foot lock offset {:.1}% > {FOOT_LOCK_OFFSET_LIMIT}%", self.foot_lock_offset));
        }
        if self.coverage_counts() && self.coverage < COVERAGE_LIMIT {
            out.push(format!("coverage {:.2} < {COVERAGE_LIMIT}", self.coverage));
        }
        if let Some(r) = self.period_ratio.filter(|r| *r < PERIOD_LIMIT) {
            out.push(format!("period {r:.2} < {PERIOD_LIMIT} (part of a cycle)"));
        }
        if self.step_ratio > self.class.step_limit() {
            out.push(format!("step {:.2} > {}", self.step_ratio, self.class.step_limit()));
        }
        if self.accel_ratio > self.class.accel_limit() {
            out.push(format!("accel {:.2} > {}", self.accel_ratio, self.class.accel_limit()));
        }
        if self.foot_skate > foot_skate_allowed(self.foot_skate_original) {
            out.push(format!("skate {:.4} > {FOOT_SKATE_LIMIT}x {:.4}", self.foot_skate, self.foot_skate_original));
        }
        out
    }

    /// The header of [`SeamFigures::table_row`].
    pub const TABLE_HEADER: &'static str = "method         step   accel  jointstep deviation skate/orig   range  delta    yaw \
         |   pop  iaccel   turn  lateral  posedev  lockoff  cover period  bar";

    /// One line of the `cyclify loop` and `cyclify report` tables: the seam figures, then the
    /// fidelity figures (laterality as loop/raw ratio of the busy side, `-` when no limb is
    /// one-sided), and whether the whole bar is met.
    pub fn table_row(&self, name: &str) -> String {
        let lateral = match (self.laterality, self.laterality_original) {
            (Some(l), Some(o)) => format!("{l:.1}/{o:.1}"),
            _ => "-".to_string(),
        };
        format!(
            "{name:<12} {:>7.2} {:>7.2} {:>7.2} {:>7.2}% {:>6.3}/{:<6.3} {:>5.0}% {:>6.2} {:>6.1} | {:>5.2} {:>7.2} {:>6.1} {:>8} {:>7.2}% {:>7.2}% {:>6.2} {:>6}  {}",
            self.step_ratio,
            self.accel_ratio,
            self.max_joint_step_ratio,
            self.deviation,
            self.foot_skate,
            self.foot_skate_original,
            100.0 * self.joint_range_ok,
            self.loop_delta_distance,
            self.loop_delta_yaw_deg,
            self.interior_pop,
            self.interior_accel,
            self.turn_error_deg,
            lateral,
            self.pose_deviation,
            self.foot_lock_offset,
            self.coverage,
            self.period_ratio.map_or("-".to_string(), |r| format!("{r:.2}")),
            if self.meets_bar() { "yes" } else { "no" }
        )
    }

    /// The columns of `cyclify report --csv`, in the order of [`SeamFigures::csv_values`].
    pub const CSV_COLUMNS: [&'static str; 22] = [
        "class",
        "step_ratio",
        "accel_ratio",
        "max_joint_step_ratio",
        "deviation_pct",
        "foot_skate",
        "foot_skate_original",
        "joint_range_ok",
        "joint_range_excess_deg",
        "loop_delta_distance",
        "loop_delta_yaw_deg",
        "interior_pop",
        "interior_accel",
        "turn_error_deg",
        "laterality",
        "laterality_original",
        "pose_deviation_pct",
        "foot_lock_offset_pct",
        "coverage",
        "period_ratio",
        "keeps_fidelity",
        "meets_bar",
    ];

    /// Every figure as a number, in the order of [`SeamFigures::CSV_COLUMNS`] without the class
    /// and the two verdicts (0 for a laterality that does not apply): for comparing two loops
    /// figure by figure.
    pub fn values(&self) -> [f32; 19] {
        [
            self.step_ratio,
            self.accel_ratio,
            self.max_joint_step_ratio,
            self.deviation,
            self.foot_skate,
            self.foot_skate_original,
            self.joint_range_ok,
            self.joint_range_excess_deg,
            self.loop_delta_distance,
            self.loop_delta_yaw_deg,
            self.interior_pop,
            self.interior_accel,
            self.turn_error_deg,
            self.laterality.unwrap_or(0.0),
            self.laterality_original.unwrap_or(0.0),
            self.pose_deviation,
            self.foot_lock_offset,
            self.coverage,
            self.period_ratio.unwrap_or(0.0),
        ]
    }

    /// The figures as CSV fields (an empty field for a laterality that does not apply).
    pub fn csv_values(&self) -> Vec<String> {
        let opt = |v: Option<f32>| v.map_or(String::new(), |v| v.to_string());
        let mut out = vec![self.class.name().to_string()];
        // The plain figures, up to the two lateralities (which may not apply).
        out.extend(self.values()[..13].iter().map(|v| v.to_string()));
        out.push(opt(self.laterality));
        out.push(opt(self.laterality_original));
        out.push(self.pose_deviation.to_string());
        out.push(self.foot_lock_offset.to_string());
        out.push(self.coverage.to_string());
        out.push(opt(self.period_ratio));
        out.push((self.keeps_fidelity() as u8).to_string());
        out.push((self.meets_bar() as u8).to_string());
        out
    }
}

/// Pose features of every frame: `[frame][joint]` positions in the heading frame, relative to
/// the root's ground position, in body heights.
pub fn features(rig: &Rig, clip: &Clip) -> Vec<Vec<Vec3>> {
    features_with(rig, clip, &forward_kinematics(clip))
}

/// [`features`] from poses already computed.
pub fn features_with(rig: &Rig, clip: &Clip, poses: &crate::kinematics::ModelPoses) -> Vec<Vec<Vec3>> {
    (0..clip.frame_count())
        .map(|f| rig.features_at(poses.frame_positions(f), clip.rotation(f, rig.root), clip.translation(f, rig.root)))
        .collect()
}

/// Seam figures of `looped` against `original` (the raw cycle cut from the capture, the same
/// span of time), with the original itself as the take and the bar for other motion.
pub fn seam_figures(rig: &Rig, looped: &Piece, original: &Piece) -> SeamFigures {
    seam_figures_against(rig, looped, &Reference::new(rig, original))
}

/// What the figures compare a loop with, computed once for many loops of the same cycle: the
/// raw cut (its features, foot skate, heading change and limb speeds) and the take.
#[derive(Clone, Debug)]
pub struct Reference {
    pub piece: Piece,
    pub class: MotionClass,
    pub take: Arc<Take>,
    features: Vec<Vec<Vec3>>,
    ranges: JointRanges,
    skate: f32,
    yaw_deg: f32,
    limbs: Limbs,
    one_sided: Vec<(usize, bool, f32)>,
    /// The take frame where the raw cut starts (where the nearest-pose search starts).
    take_start: usize,
    /// The capture's reach around the cycle and the motion's period there.
    reach: Reach,
}

impl Reference {
    /// The raw cut `original` as its own take, held to the bar for other motion.
    pub fn new(rig: &Rig, original: &Piece) -> Reference {
        let features = features(rig, &original.clip);
        let take = Arc::new(Take::new(&features));
        let reach = Reach::of_features(rig, &features);
        Reference::with_take(rig, original, take, 0, MotionClass::Other, reach)
    }

    /// The raw cut `original`, cut from `take` at frame `take_start`, held to `class`'s bar.
    /// `reach` is the capture's reach around the cycle ([`Reach::around`]).
    pub fn with_take(
        rig: &Rig,
        original: &Piece,
        take: Arc<Take>,
        take_start: usize,
        class: MotionClass,
        reach: Reach,
    ) -> Reference {
        let features = features(rig, &original.clip);
        let limbs = Limbs::of(rig);
        let one_sided = one_sided(&limbs.speeds(&features, original.clip.frame_time_secs()));
        let start = original.root(rig, 0);
        let yaw_deg = start.step_to(rig, &original.next_root).1.to_degrees();
        Reference {
            skate: foot_skate(rig, original, 1),
            piece: original.clone(),
            class,
            take,
            features,
            ranges: JointRanges::of(&original.clip),
            yaw_deg,
            limbs,
            one_sided,
            take_start,
            reach,
        }
    }

    /// The fidelity figures (spec section 7) of a loop whose pose features (as [`features`]
    /// gives them, one per frame) are `features` and whose frame-to-frame changes are `changes`
    /// (as [`Changes::of`] measures them from those features), but `pose_deviation`
    /// ([`Reference::pose_deviation`]): what `auto` measures of every loop it weighs, beside
    /// the seam figures, which read the same changes.
    pub fn fidelity(&self, rig: &Rig, looped: &Piece, features: &[Vec<Vec3>], changes: &Changes) -> Fidelity {
        let fa = features;
        let (_, dy) = looped.root(rig, 0).step_to(rig, &looped.next_root);
        let turn_error_deg = wrap_angle((dy.to_degrees() - self.yaw_deg).to_radians()).to_degrees();
        // Frame to frame and across the seam; second differences, cyclic.
        let largest_step = changes.steps.iter().copied().fold(changes.seam_step, f32::max);
        let (first, last) = changes.seam_seconds;
        let largest_second = changes.inner_seconds.iter().copied().fold(first.max(last), f32::max);
        let speeds = self.limbs.speeds(fa, looped.clip.frame_time_secs());
        let ratios: Vec<(f32, f32)> = self
            .one_sided
            .iter()
            .map(|&(i, left, original)| {
                let (l, r) = speeds[i];
                let (busy, other) = if left { (l, r) } else { (r, l) };
                (busy / other.max(1e-6), original)
            })
            .collect();
        Fidelity {
            interior_pop: largest_step / self.take.step_p99,
            interior_accel: largest_second / self.take.accel_p99,
            turn_error_deg,
            laterality: ratios.iter().map(|r| r.0).reduce(f32::min),
            laterality_original: ratios.iter().map(|r| r.1).reduce(f32::min),
        }
    }

    /// A loop's `pose_deviation` from its pose features (the nearest-pose search in the take:
    /// the dearest of the figures, left for last when a choice can be made without it).
    pub fn pose_deviation(&self, features: &[Vec<Vec3>]) -> f32 {
        self.take.pose_deviation(features, self.take_start)
    }
}

/// A loop's frame-to-frame pose changes, the loop played cyclically (root mean square over
/// the joints of pose features, as [`SeamFigures`] measures pose change): read by the seam
/// figures and the fidelity figures alike.
///
/// # Invariants
/// For a loop of `n >= 2` frames, `steps` holds `n - 1` changes (frame `k` to `k + 1`) and
/// `inner_seconds` `n - 2` second differences (around frames `1..n - 1`); fewer frames have
/// none, and their seam figures are 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Changes {
    pub steps: Vec<f32>,
    /// From the last frame to the first.
    pub seam_step: f32,
    pub inner_seconds: Vec<f32>,
    /// The second differences around the first frame and around the last (each straddling
    /// the seam).
    pub seam_seconds: (f32, f32),
}

impl Changes {
    /// The changes of a loop whose pose features are `features` (one per frame).
    pub fn of(features: &[Vec<Vec3>]) -> Changes {
        let (fa, n) = (features, features.len());
        if n == 0 {
            return Changes { steps: Vec::new(), seam_step: 0.0, inner_seconds: Vec::new(), seam_seconds: (0.0, 0.0) };
        }
        let second = |k: usize| -> f32 { rms_second(&fa[(k + n - 1) % n], &fa[k], &fa[(k + 1) % n]) };
        Changes {
            steps: (0..n - 1).map(|k| rms_distance(&fa[k + 1], &fa[k])).collect(),
            seam_step: rms_distance(&fa[0], &fa[n - 1]),
            inner_seconds: (1..n.saturating_sub(1)).map(second).collect(),
            seam_seconds: (second(0), second(n - 1)),
        }
    }
}

/// The fidelity figures of a loop but `pose_deviation`, as [`SeamFigures`] holds them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fidelity {
    pub interior_pop: f32,
    pub interior_accel: f32,
    pub turn_error_deg: f32,
    pub laterality: Option<f32>,
    pub laterality_original: Option<f32>,
}

/// A pose change of a ten-thousandth of body height per frame: too small to see at any frame
/// rate, the least a yardstick may be (a capture that holds perfectly still has none).
const STILL: f32 = 1e-4;

/// Frames either side of the seam whose motion is the seam's own yardstick: a quarter of a
/// second (at least two frames, at most a quarter of the loop).
fn seam_window(frames: usize, frame_time_secs: f64) -> usize {
    ((0.25 / frame_time_secs).round() as usize).max(2).min((frames / 4).max(1)).min(frames.saturating_sub(2).max(1))
}

/// [`seam_figures`] against a prepared reference.
pub fn seam_figures_against(rig: &Rig, looped: &Piece, reference: &Reference) -> SeamFigures {
    let (mut f, fa) = figures_but_pose_deviation(rig, looped, reference);
    f.pose_deviation = reference.pose_deviation(&fa);
    f
}

/// Every figure but `pose_deviation` (left at 0), and the loop's pose features.
pub(crate) fn figures_but_pose_deviation(
    rig: &Rig,
    looped: &Piece,
    reference: &Reference,
) -> (SeamFigures, Vec<Vec<Vec3>>) {
    let poses = forward_kinematics(&looped.clip);
    let fa = features_with(rig, &looped.clip, &poses);
    let fo = &reference.features;
    let n = fa.len();
    let joints = rig.body_joints.len();
    let changes = Changes::of(&fa);
    let (steps, inner) = (&changes.steps, &changes.inner_seconds);
    let median_step = percentile(steps, 0.5).max(1e-9);
    let seam_step = changes.seam_step;
    // The yardsticks: the loop's typical motion, or, where the seam falls inside a rest (the
    // body moving less on both sides of it), the rest's own tiny motion: the larger of the
    // typical motions just before and just after the seam.
    let w = seam_window(n, looped.clip.frame_time_secs());
    let wi = w.min(inner.len());
    let around = |before: &[f32], after: &[f32], p: f32| percentile(before, p).max(percentile(after, p));
    let step_yardstick = median_step.min(around(&steps[steps.len() - w..], &steps[..w], 0.5).max(STILL));
    let accel_yardstick =
        percentile(inner, 0.95).min(around(&inner[inner.len() - wi..], &inner[..wi], 0.95).max(STILL)).max(1e-9);
    let step_ratio = seam_step / step_yardstick;
    let accel_ratio = changes.seam_seconds.0.max(changes.seam_seconds.1) / accel_yardstick;
    let joint_ratio = |j: usize| {
        let js: Vec<f32> = (0..n.saturating_sub(1)).map(|k| fa[k + 1][j].distance(fa[k][j])).collect();
        let denom = percentile(&js, 0.5).max(0.1 * median_step);
        fa[0][j].distance(fa[n - 1][j]) / denom
    };
    let max_joint = (0..joints).map(joint_ratio).fold(0f32, f32::max);
    // Deviation: compare at the same phase.
    let m = fo.len();
    let deviation = 100.0
        * (0..n)
            .map(|k| {
                let o = &fo[((k as f64 / n as f64) * m as f64).round() as usize % m];
                fa[k].iter().zip(o).map(|(a, b)| a.distance(*b)).sum::<f32>() / joints as f32
            })
            .sum::<f32>()
        / n as f32;
    let (range_ok, excess) = joint_range(&looped.clip, &reference.ranges);
    let start = looped.root(rig, 0);
    let (d, dy) = start.step_to(rig, &looped.next_root);
    let fidelity = reference.fidelity(rig, looped, &fa, &changes);
    let figures = SeamFigures {
        class: reference.class,
        step_ratio,
        accel_ratio,
        max_joint_step_ratio: max_joint,
        deviation,
        foot_skate: foot_skate_with(rig, looped, &poses, 2),
        foot_skate_original: reference.skate,
        joint_range_ok: range_ok,
        joint_range_excess_deg: excess,
        loop_delta_distance: d.length() / rig.body.height,
        loop_delta_yaw_deg: dy.to_degrees(),
        interior_pop: fidelity.interior_pop,
        interior_accel: fidelity.interior_accel,
        turn_error_deg: fidelity.turn_error_deg,
        laterality: fidelity.laterality,
        laterality_original: fidelity.laterality_original,
        pose_deviation: 0.0,
        foot_lock_offset: 0.0,
        coverage: reference.reach.coverage(&fa),
        period_ratio: reference.reach.period_secs.map(|p| (n as f64 * looped.clip.frame_time_secs()) as f32 / p),
    };
    (figures, fa)
}

/// Mean horizontal speed of feet in contact (body heights per second) over `repeats` plays.
pub fn foot_skate(rig: &Rig, piece: &Piece, repeats: usize) -> f32 {
    foot_skate_with(rig, piece, &forward_kinematics(&piece.clip), repeats)
}

/// [`foot_skate`] from the loop's model-space poses: each repetition is the loop moved rigidly
/// (turned about up and shifted along the ground by the loop delta, as [`super::stream`]
/// plays it), so only the feet's tracks are carried on.
pub fn foot_skate_with(rig: &Rig, piece: &Piece, poses: &crate::kinematics::ModelPoses, repeats: usize) -> f32 {
    let n = piece.clip.frame_count();
    let reps = repeats.max(1);
    let start = piece.root(rig, 0);
    let delta = GroundTransform::between(rig, (start.ground, start.yaw), (piece.next_root.ground, piece.next_root.yaw));
    let mut moves = vec![GroundTransform::IDENTITY];
    for r in 1..reps {
        moves.push(delta.after(rig, &moves[r - 1]));
    }
    let turns: Vec<glam::Quat> = moves.iter().map(|t| rig.yaw_rotation(t.yaw)).collect();
    let track = |j: JointId| -> Vec<Vec3> {
        moves
            .iter()
            .zip(&turns)
            .flat_map(|(t, turn)| (0..n).map(move |k| *turn * poses.position(k, j) + t.shift))
            .collect()
    };
    let dt = piece.clip.frame_time_secs();
    let contacts = crate::events::detect_contacts_of(n * reps, &track, &rig.body, dt);
    let mut total = 0.0;
    let mut count = 0usize;
    let mut feet = vec![(rig.body.feet.left, contacts.left), (rig.body.feet.right, contacts.right)];
    // A four-legged rig's fore feet, measured as the hind ones.
    if let Some(fore) = rig.body.fore_body() {
        let c = crate::events::detect_contacts_of(n * reps, &track, &fore, dt);
        feet.extend([(fore.feet.left, c.left), (fore.feet.right, c.right)]);
    }
    for (foot, flags) in &feet {
        let foot = *foot;
        let positions = track(foot);
        for f in 1..positions.len() {
            if flags[f] && flags[f - 1] {
                total += rig.ground(positions[f] - positions[f - 1]).length() / dt as f32;
                count += 1;
            }
        }
    }
    if count == 0 { 0.0 } else { total / count as f32 / rig.body.height }
}

/// Per joint, the rotation over the original cycle relative to its rotation on the cycle's
/// frame 0, in scaled-angle-axis components: that reference rotation's inverse and each
/// component's range widened by 5 degrees (radians), what [`joint_range`] holds a loop to.
#[derive(Clone, Debug)]
struct JointRanges {
    joints: Vec<(glam::Quat, [(f32, f32); 3])>,
}

impl JointRanges {
    fn of(original: &Clip) -> JointRanges {
        let tol = 5f32.to_radians();
        let joints = (0..original.skeleton().len())
            .map(|j| {
                let id = JointId(j);
                let inverse = original.rotation(0, id).inverse();
                let o: Vec<Vec3> =
                    (0..original.frame_count()).map(|f| to_scaled_axis(inverse * original.rotation(f, id))).collect();
                let range = std::array::from_fn(|axis| {
                    let lo = o.iter().map(|v| v[axis]).fold(f32::INFINITY, f32::min) - tol;
                    let hi = o.iter().map(|v| v[axis]).fold(f32::NEG_INFINITY, f32::max) + tol;
                    (lo, hi)
                });
                (inverse, range)
            })
            .collect();
        JointRanges { joints }
    }
}

/// Per joint, the rotation over the loop relative to the joint's rotation on frame 0 of the
/// original cycle, in scaled-angle-axis components: the fraction of components within the
/// original's range widened by 5 degrees, and the largest excess (degrees).
fn joint_range(looped: &Clip, original: &JointRanges) -> (f32, f32) {
    let mut ok = 0usize;
    let mut total = 0usize;
    let mut worst = 0f32;
    for (j, (inverse, range)) in original.joints.iter().enumerate() {
        let id = JointId(j);
        let a: Vec<Vec3> =
            (0..looped.frame_count()).map(|f| to_scaled_axis(*inverse * looped.rotation(f, id))).collect();
        for (axis, &(lo, hi)) in range.iter().enumerate() {
            let excess = a.iter().map(|v| (lo - v[axis]).max(v[axis] - hi).max(0.0)).fold(0f32, f32::max);
            total += 1;
            if excess <= 0.0 {
                ok += 1;
            }
            worst = worst.max(excess.to_degrees());
        }
    }
    (ok as f32 / total.max(1) as f32, worst)
}

/// Where the hands and feet reach around a cycle, and the motion's fundamental period there:
/// what `coverage` and `period_ratio` measure a loop against (spec section 8).
///
/// # Invariants
/// `ranges` holds one entry per limb end of [`Limbs::of`] (hands, then feet; left, then
/// right), each the `(lowest, highest)` coordinate on the two horizontal axes of the heading
/// frame ([`Reach::axes`]), in body heights.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Reach {
    limb_ends: Vec<usize>,
    axes: [Vec3; 2],
    ranges: Vec<[(f32, f32); 2]>,
    /// The motion's fundamental period (seconds) around the cycle, when it has one.
    pub period_secs: Option<f32>,
}

impl Reach {
    /// The horizontal axes of the heading frame: the rig's forward and its lateral.
    pub fn axes(rig: &Rig) -> [Vec3; 2] {
        let forward = (rig.reference_forward - rig.up * rig.reference_forward.dot(rig.up)).normalize_or(Vec3::X);
        [forward, rig.up.cross(forward).normalize_or(Vec3::Z)]
    }

    /// The limb ends' indices among the rig's body joints (as pose features hold them).
    pub fn limb_ends(rig: &Rig) -> Vec<usize> {
        Limbs::of(rig).pairs.iter().flat_map(|&(_, l, r)| [l, r]).collect()
    }

    /// The reach of the frames `features` themselves (a raw cut as its own take), with no
    /// period.
    pub fn of_features(rig: &Rig, features: &[Vec<Vec3>]) -> Reach {
        let limb_ends = Reach::limb_ends(rig);
        let axes = Reach::axes(rig);
        let track: Vec<Vec3> = features.iter().flat_map(|f| limb_ends.iter().map(move |&j| f[j])).collect();
        let ranges = ranges_of(&track, limb_ends.len(), &axes);
        Reach { limb_ends, axes, ranges, period_secs: None }
    }

    /// The reach around the cycle of `cycle` frames that starts at frame `start` of `track`
    /// (the take's limb ends, [`Reach::limb_ends`] of every pose feature frame, `ends` a
    /// frame). The motion's period is found first, over a window of two and a half cycles (and
    /// at least 1.5 s) either side of the cycle's middle. The reach is what one period of the
    /// capture covers there: over the raw cut and half a cycle either side, the ranges of
    /// every stretch as long as the cycle or the period (the longer), their median (so motion
    /// that changes around a cycle extracted from a long take does not count as reach the
    /// cycle misses).
    pub fn around(rig: &Rig, track: &[Vec3], start: usize, cycle: usize, frame_time_secs: f64) -> Reach {
        let limb_ends = Reach::limb_ends(rig);
        let axes = Reach::axes(rig);
        let k = limb_ends.len().max(1);
        let frames = track.len() / k;
        if frames == 0 || limb_ends.is_empty() || cycle == 0 {
            return Reach { limb_ends, axes, ranges: Vec::new(), period_secs: None };
        }
        let middle = start + cycle / 2;
        let half = ((2.5 * cycle as f64).max(1.5 / frame_time_secs)).round() as usize;
        // A window the take cuts at one end reaches as far again at the other.
        let wa = middle.saturating_sub(half + (middle + half).saturating_sub(frames)).min(frames - 1);
        let wb = (wa + 2 * half).min(frames);
        let period = fundamental_period(&track[wa * k..wb.max(wa + 1) * k], k);
        // The stretches: as long as a period (or the cycle, when longer), starting anywhere
        // from half a cycle before the cut to where they end half a cycle after it.
        let length = cycle.max(period.unwrap_or(0)).min(frames);
        let first = start.saturating_sub(cycle / 2);
        let last_start = (start + cycle + cycle / 2).saturating_sub(length).max(first).min(frames - length);
        let first = first.min(last_start);
        let count = (last_start - first + 1).min(33);
        let mut per_stretch: Vec<Vec<[(f32, f32); 2]>> = Vec::with_capacity(count);
        for i in 0..count {
            let a = first + if count > 1 { i * (last_start - first) / (count - 1) } else { 0 };
            per_stretch.push(ranges_of(&track[a * k..(a + length) * k], k, &axes));
        }
        let median = |mut v: Vec<f32>| -> f32 {
            v.sort_by(f32::total_cmp);
            v[v.len() / 2]
        };
        let ranges = (0..k)
            .map(|e| {
                let axis = |x: usize| {
                    let lo = median(per_stretch.iter().map(|r| r[e][x].0).collect());
                    let hi = median(per_stretch.iter().map(|r| r[e][x].1).collect());
                    (lo, hi.max(lo))
                };
                [axis(0), axis(1)]
            })
            .collect();
        let period_secs = period.map(|lag| (lag as f64 * frame_time_secs) as f32);
        Reach { limb_ends, axes, ranges, period_secs }
    }

    /// The part of these ranges a loop with pose features `features` covers (see
    /// [`SeamFigures::coverage`]).
    pub fn coverage(&self, features: &[Vec<Vec3>]) -> f32 {
        let track: Vec<Vec3> = features.iter().flat_map(|f| self.limb_ends.iter().map(move |&j| f[j])).collect();
        let own = ranges_of(&track, self.limb_ends.len(), &self.axes);
        // Each range weighs by its length: the part of the whole reach the loop covers.
        let (mut covered, mut total) = (0f32, 0f32);
        for (o, l) in self.ranges.iter().zip(&own) {
            for axis in 0..2 {
                let ((lo, hi), (a, b)) = (o[axis], l[axis]);
                if hi - lo < COVERAGE_FLOOR {
                    continue;
                }
                covered += (hi.min(b) - lo.max(a)).clamp(0.0, hi - lo);
                total += hi - lo;
            }
        }
        if total <= 0.0 { 1.0 } else { covered / total }
    }
}

/// Per limb end (`k` a frame in `track`), the range of its coordinate on each axis.
fn ranges_of(track: &[Vec3], k: usize, axes: &[Vec3; 2]) -> Vec<[(f32, f32); 2]> {
    let mut out = vec![[(f32::INFINITY, f32::NEG_INFINITY); 2]; k];
    for frame in track.chunks_exact(k.max(1)) {
        for (r, p) in out.iter_mut().zip(frame) {
            for axis in 0..2 {
                let v = p.dot(axes[axis]);
                r[axis] = (r[axis].0.min(v), r[axis].1.max(v));
            }
        }
    }
    for r in &mut out {
        for axis in r.iter_mut() {
            if axis.0 > axis.1 {
                *axis = (0.0, 0.0);
            }
        }
    }
    out
}

/// The least distance (body heights) a pose must move, at some lag, for the motion to have a
/// period: stiller motion has none.
const PERIOD_MOTION_FLOOR: f32 = 0.02;
/// Frames sampled per lag of the self-similarity: enough for a stable mean.
const PERIOD_SAMPLES: usize = 256;

/// The fundamental period of `track` (frames of `k` limb ends), in frames: the lag of the
/// first strong dip of the mean distance between poses that far apart (the mean over a third
/// of the window or more), a dip at least half way down from the highest distance before it;
/// `None` when there is none (too still, too short, or no repetition).
fn fundamental_period(track: &[Vec3], k: usize) -> Option<usize> {
    let frames = track.len() / k.max(1);
    if k == 0 || frames < 8 {
        return None;
    }
    let pose = |f: usize| &track[f * k..(f + 1) * k];
    let distance = |lag: usize| -> f32 {
        let pairs = frames - lag;
        let every = pairs.div_ceil(PERIOD_SAMPLES).max(1);
        let (mut sum, mut n) = (0f32, 0usize);
        for t in (0..pairs).step_by(every) {
            sum += pose(t).iter().zip(pose(t + lag)).map(|(a, b)| a.distance(*b)).sum::<f32>() / k as f32;
            n += 1;
        }
        sum / n.max(1) as f32
    };
    let last = frames - frames / 3;
    let d: Vec<f32> = (0..=last).map(distance).collect();
    let mut highest = 0f32;
    let mut lag = 1;
    while lag < d.len() {
        highest = highest.max(d[lag]);
        if highest >= PERIOD_MOTION_FLOOR && d[lag] <= 0.5 * highest {
            // The bottom of this dip: the least distance before it climbs back above half.
            let mut best = lag;
            while lag + 1 < d.len() && d[lag + 1] <= 0.5 * highest {
                lag += 1;
                if d[lag] < d[best] {
                    best = lag;
                }
            }
            // A dip cut by the window's end is not known to be a dip.
            return (lag + 1 < d.len()).then_some(best);
        }
        lag += 1;
    }
    None
}
