//! What the fidelity figures of spec section 7 compare a loop with: the take it was cut from,
//! measured once (pose features of every usable frame, the 99th percentiles of its
//! frame-to-frame pose changes and second differences, an index for the nearest-pose search),
//! and the busyness of each left/right limb pair.
//!
//! Distances are between pose features (`Rig::features_of`: body joints relative to the root's
//! ground position, turned to heading zero, in body heights). A frame-to-frame change is the
//! root mean square of the joints' displacements, as in the seam figures; the distance to the
//! nearest pose is the mean joint distance, as `deviation` is.

use super::Rig;
use crate::math::percentile;
use glam::{Vec3, Vec3A};
use rayon::prelude::*;

/// How many projections [`Take::nearest`] orders and prunes its candidates by.
const KEYS: usize = 6;
/// Frames in a leaf of the k-d tree.
const LEAF: usize = 16;
/// Frames of a k-d tree node whose halves are built on all cores.
const PARALLEL_NODE: usize = 1024;
/// Joints summed at once in the scan.
const LANES: usize = 8;

/// `sum |a_i - b_i|` over equally long slices whose length is a multiple of [`LANES`], stopping
/// (with infinity) once past `limit`.
fn l1_within(a: &[f32], b: &[f32], limit: f32) -> f32 {
    let mut sum = 0.0;
    for (x, y) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        let mut acc = [0.0f32; LANES];
        for ((a, x), y) in acc.iter_mut().zip(x).zip(y) {
            *a = (x - y).abs();
        }
        sum += acc.iter().sum::<f32>();
        if sum > limit {
            return f32::INFINITY;
        }
    }
    sum
}

/// `sum |a_j - b_j|` over joints given as three rows of coordinates each (`[3][lanes]`),
/// stopping (with infinity) once past `limit`.
fn distance_within(a: &[f32], b: &[f32], lanes: usize, limit: f32) -> f32 {
    let mut sum = 0.0;
    for start in (0..lanes).step_by(LANES) {
        let mut acc = [0.0f32; LANES];
        for (l, d) in acc.iter_mut().enumerate() {
            let i = start + l;
            let (dx, dy, dz) = (a[i] - b[i], a[lanes + i] - b[lanes + i], a[2 * lanes + i] - b[2 * lanes + i]);
            *d = (dx * dx + dy * dy + dz * dz).sqrt();
        }
        sum += acc.iter().sum::<f32>();
        if sum > limit {
            return f32::INFINITY;
        }
    }
    sum
}

/// A box of the k-d tree: stored positions `start..end`, the keys' range over them, and its
/// two halves (`None` for a leaf).
#[derive(Clone, Debug)]
struct Node {
    start: u32,
    end: u32,
    low: [f32; KEYS],
    high: [f32; KEYS],
    children: Option<(u32, u32)>,
}

/// A take frame and its keys, as the k-d tree orders them.
#[derive(Clone, Copy, Debug)]
struct Entry {
    key: [f32; KEYS],
    frame: u32,
}

/// Builds the node over `entries` (reordered in place), stored from position `offset`, and its
/// descendants, depth first (the node, its first half's nodes, its second half's); returns its
/// index. The halves of a node of over [`PARALLEL_NODE`] frames are built on all cores, into
/// the same places.
fn build_node(entries: &mut [Entry], offset: usize, nodes: &mut Vec<Node>) -> u32 {
    let (mut low, mut high) = ([f32::INFINITY; KEYS], [f32::NEG_INFINITY; KEYS]);
    for e in entries.iter() {
        for d in 0..KEYS {
            low[d] = low[d].min(e.key[d]);
            high[d] = high[d].max(e.key[d]);
        }
    }
    let index = nodes.len() as u32;
    nodes.push(Node { start: offset as u32, end: (offset + entries.len()) as u32, low, high, children: None });
    if entries.len() > LEAF {
        let dim = (0..KEYS).max_by(|a, b| (high[*a] - low[*a]).total_cmp(&(high[*b] - low[*b]))).unwrap_or(0);
        let mid = entries.len() / 2;
        entries.select_nth_unstable_by(mid, |a, b| a.key[dim].total_cmp(&b.key[dim]));
        let large = entries.len() > PARALLEL_NODE;
        let (left, right) = entries.split_at_mut(mid);
        let children = if large {
            let half = |entries: &mut [Entry], offset: usize| {
                let mut own = Vec::new();
                build_node(entries, offset, &mut own);
                own
            };
            let (l, r) = rayon::join(|| half(left, offset), || half(right, offset + mid));
            // Each half's node indices count from its own first node.
            let mut place = |half: Vec<Node>| {
                let base = nodes.len() as u32;
                nodes.extend(half.into_iter().map(|mut n| {
                    n.children = n.children.map(|(a, b)| (a + base, b + base));
                    n
                }));
                base
            };
            (place(l), place(r))
        } else {
            let l = build_node(left, offset, nodes);
            (l, build_node(right, offset + mid, nodes))
        };
        nodes[index as usize].children = Some(children);
    }
    index
}

/// The take a loop is made from, measured once and shared by every method tried on it.
///
/// # Invariants
/// `rows` holds `frames * 3 * lanes` entries and `projections` `frames * lanes`; `sorted` is a
/// permutation of `0..frames` in the leaf order of `nodes` and `position` its inverse; an
/// empty take (no frames or no joints) finds every pose at distance 0.
#[derive(Clone, Debug)]
pub struct Take {
    joints: usize,
    /// Indexed poses, and the take frames between two of them (indexed pose `i` is take frame
    /// `i * every`).
    frames: usize,
    every: usize,
    /// The poses in `sorted` order as rows of x, y and z coordinates (`[position][3][lanes]`),
    /// joints in `joint_order` order (busiest first, so that a far candidate is abandoned
    /// early), padded with zeros to `lanes` joints for a scan that runs eight joints at a time.
    rows: Vec<f32>,
    lanes: usize,
    /// Take frame of each sorted position, and the sorted position of each take frame.
    sorted: Vec<u32>,
    position: Vec<u32>,
    joint_order: Vec<usize>,
    /// Keys: the joints' projections (below) weighed by the signs of a principal direction of
    /// them and averaged over the joints: the difference of two poses' keys never exceeds their
    /// mean joint distance. `keys[position][k]`; signs `[joint][k]`, in `joint_order` order.
    keys: Vec<[f32; KEYS]>,
    nodes: Vec<Node>,
    signs: Vec<[f32; KEYS]>,
    /// Each joint's principal direction of motion, and every stored pose's joints projected on
    /// it (`[position][joint]`): the mean over the joints of the projections' differences is
    /// a tighter lower bound of the mean joint distance.
    axes: Vec<Vec3A>,
    projections: Vec<f32>,
    /// The 99th percentile of the pose change between neighbouring frames (body heights per
    /// frame) and of the second differences.
    pub step_p99: f32,
    pub accel_p99: f32,
}

/// Root mean square of the joints' displacements between two poses.
pub(crate) fn rms_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    (a.iter().zip(b).map(|(x, y)| x.distance_squared(*y)).sum::<f32>() / a.len().max(1) as f32).sqrt()
}

/// Root mean square of the joints' second differences `a - 2b + c`.
pub(crate) fn rms_second(a: &[Vec3], b: &[Vec3], c: &[Vec3]) -> f32 {
    (a.iter().zip(b).zip(c).map(|((a, b), c)| (*a - 2.0 * *b + *c).length_squared()).sum::<f32>()
        / a.len().max(1) as f32)
        .sqrt()
}

/// `sum a_i b_i`, summed eight lanes at a time (the lanes' order of summation, not the
/// slices').
fn lane_dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f32 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ca.zip(cb) {
        for ((s, x), y) in acc.iter_mut().zip(x).zip(y) {
            *s += x * y;
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// The keys of a pose's projections `projected` (`[joint]`): each the sum of the projections
/// weighed by the signs `[joint][key]`, times `scale`.
fn keys_of(projected: &[f32], signs: &[[f32; KEYS]], scale: f32) -> [f32; KEYS] {
    let mut keys = [0.0f32; KEYS];
    for (p, s) in projected.iter().zip(signs) {
        for (k, s) in keys.iter_mut().zip(s) {
            *k += p * s;
        }
    }
    keys.map(|k| k * scale)
}

/// The sums over a frame's joints of the squared displacement from the frame before
/// (`sum |b - a|^2`) and of the squared second difference (`sum |z - 2a + b|^2`, `None` without
/// a frame `z` before `a`), in SIMD registers.
fn squared_changes(z: Option<&[Vec3A]>, a: &[Vec3A], b: &[Vec3A]) -> (f32, Option<f32>) {
    let mut step = Vec3A::ZERO;
    for (a, b) in a.iter().zip(b) {
        let d = *b - *a;
        step += d * d;
    }
    let second = z.map(|z| {
        let mut sum = Vec3A::ZERO;
        for ((z, a), b) in z.iter().zip(a).zip(b) {
            let d = *z - 2.0 * *a + *b;
            sum += d * d;
        }
        sum.element_sum()
    });
    (step.element_sum(), second)
}

/// Frames in a block of [`Blocks`].
const BLOCK: usize = 256;

/// Pose features of `count` frames of `joints` joints, `[frame][joint]`, in blocks of
/// [`BLOCK`] frames (each computed on a core of its own).
struct Blocks {
    joints: usize,
    count: usize,
    blocks: Vec<Vec<Vec3A>>,
}

impl Blocks {
    /// The features of frame `f` (`f < count`).
    fn frame(&self, f: usize) -> &[Vec3A] {
        let start = (f % BLOCK) * self.joints;
        &self.blocks[f / BLOCK][start..start + self.joints]
    }
}

/// A frame's pose features appended to a list: `(frame, out)`.
type FeatureFn<'a> = dyn Fn(usize, &mut Vec<Vec3A>) + Sync + 'a;

/// The pose features of frames `0..count` (`feature` gives them) in one pass on all cores, in
/// runs of frames: the features of every `every`-th frame, kept, and with `changes`, each
/// frame's change from the one before (one for every frame after the first) and its second
/// difference (one for every frame after the second), root mean square over the joints, in
/// frame order.
fn measure_frames(
    count: usize,
    joints: usize,
    every: usize,
    changes: bool,
    feature: &FeatureFn,
) -> (Blocks, Vec<f32>, Vec<f32>) {
    let run = BLOCK * every;
    let scale = 1.0 / joints.max(1) as f32;
    let parts: Vec<(Vec<Vec3A>, Vec<f32>, Vec<f32>)> = (0..count.div_ceil(run))
        .into_par_iter()
        .map(|b| {
            let (start, end) = (b * run, ((b + 1) * run).min(count));
            let mut kept = Vec::with_capacity(BLOCK * joints);
            let (mut steps, mut seconds) = (Vec::new(), Vec::new());
            if !changes {
                for f in (start..end).step_by(every) {
                    feature(f, &mut kept);
                }
                return (kept, steps, seconds);
            }
            steps.reserve(end - start);
            seconds.reserve(end - start);
            // The last three frames' features (frame `f` in slot `f % 3`), from the two
            // before the run: each frame's changes are measured as soon as it is posed.
            let mut last: [Vec<Vec3A>; 3] = std::array::from_fn(|_| Vec::with_capacity(joints));
            for f in start.saturating_sub(2)..end {
                last[f % 3].clear();
                feature(f, &mut last[f % 3]);
                if f < start {
                    continue;
                }
                let (b, a, z) = (&last[f % 3], &last[(f + 2) % 3], &last[(f + 1) % 3]);
                if f % every == 0 {
                    kept.extend_from_slice(b);
                }
                if f >= 1 {
                    let (step, second) = squared_changes((f >= 2).then_some(&z[..]), a, b);
                    steps.push((step * scale).sqrt());
                    seconds.extend(second.map(|s| (s * scale).sqrt()));
                }
            }
            (kept, steps, seconds)
        })
        .collect();
    let (mut steps, mut seconds) = (Vec::with_capacity(count), Vec::with_capacity(count));
    let mut blocks = Vec::with_capacity(parts.len());
    for (kept, run_steps, run_seconds) in parts {
        blocks.push(kept);
        steps.extend(run_steps);
        seconds.extend(run_seconds);
    }
    (Blocks { joints, count: count.div_ceil(every), blocks }, steps, seconds)
}

impl Take {
    /// The take of frames `frames` of a clip whose model-space poses are `poses` (its pose
    /// features computed on all cores).
    pub fn of_poses(
        rig: &Rig,
        clip: &crate::model::Clip,
        poses: &crate::kinematics::ModelPoses,
        frames: std::ops::Range<usize>,
    ) -> Take {
        let joints = rig.body_joints.len();
        let (first, n) = (frames.start, frames.len());
        let feature = |f: usize, out: &mut Vec<Vec3A>| {
            rig.features_into(poses.frame_positions(f), clip.rotation(f, rig.root), clip.translation(f, rig.root), out)
        };
        if n <= LONG_TAKE {
            return Take::measured(n, joints, &|f, out| feature(first + f, out));
        }
        // A long take (over nine minutes at 120 fps): its percentiles from `LONG_TAKE / 3`
        // evenly spread runs of three frames, its index from every `every`-th frame.
        let runs = LONG_TAKE / 3;
        let scale = 1.0 / joints.max(1) as f32;
        let changes: Vec<(f32, f32, f32)> = (0..runs)
            .into_par_iter()
            .with_min_len(64)
            .map(|k| {
                let f = first + k * (n - 3) / runs;
                let mut t = Vec::with_capacity(3 * joints);
                (f..f + 3).for_each(|f| feature(f, &mut t));
                let (z, a, b) = (&t[..joints], &t[joints..2 * joints], &t[2 * joints..]);
                let (s1, _) = squared_changes(None, z, a);
                let (s2, s3) = squared_changes(Some(z), a, b);
                ((s1 * scale).sqrt(), (s2 * scale).sqrt(), (s3.unwrap_or(0.0) * scale).sqrt())
            })
            .collect();
        let steps: Vec<f32> = changes.iter().flat_map(|c| [c.0, c.1]).collect();
        let seconds: Vec<f32> = changes.iter().map(|c| c.2).collect();
        let every = n.div_ceil(INDEXED).max(1);
        let (indexed, _, _) =
            measure_frames(n.div_ceil(every), joints, 1, false, &|i, out| feature(first + i * every, out));
        let poses: Vec<&[Vec3A]> = (0..indexed.count).map(|f| indexed.frame(f)).collect();
        Take {
            step_p99: percentile(&steps, 0.99).max(1e-9),
            accel_p99: percentile(&seconds, 0.99).max(1e-9),
            ..Take::indexing(&poses, joints, every)
        }
    }

    /// The take of pose features `[frame][joint]`, each frame as many joints as the first (a
    /// frame's joints past that count are left out, missing ones count as at the origin); no
    /// frames, or none with joints, make an empty take.
    pub fn new(features: &[Vec<Vec3>]) -> Take {
        let joints = features.first().map_or(0, Vec::len);
        let count = if joints == 0 { 0 } else { features.len() };
        Take::measured(count, joints, &|f, out| {
            let frame = features[f].iter().map(|v| Vec3A::from(*v)).chain(std::iter::repeat(Vec3A::ZERO));
            out.extend(frame.take(joints))
        })
    }

    /// The take of `count` frames whose pose features `feature` gives: the frames' changes
    /// measured and the poses to index kept in one pass, then the index built while the
    /// changes' percentiles are taken.
    fn measured(count: usize, joints: usize, feature: &FeatureFn) -> Take {
        // The index holds at most `INDEXED` poses: every `every`-th frame of a longer take (the
        // motion between them stands in for the frames in between).
        let every = count.div_ceil(INDEXED).max(1);
        let (kept, steps, seconds) = measure_frames(count, joints, every, true, feature);
        let indexed: Vec<&[Vec3A]> = (0..kept.count).map(|f| kept.frame(f)).collect();
        let (take, (step_p99, accel_p99)) = rayon::join(
            || Take::indexing(&indexed, joints, every),
            || (percentile(&steps, 0.99).max(1e-9), percentile(&seconds, 0.99).max(1e-9)),
        );
        Take { step_p99, accel_p99, ..take }
    }

    /// The take of the poses `indexed` (`joints` joints each), every `every`-th frame of it,
    /// indexed; its percentiles are left at 1 for the caller to set.
    fn indexing(indexed: &[&[Vec3A]], joints: usize, every: usize) -> Take {
        let count = if joints == 0 { 0 } else { indexed.len() };
        let at = |f: usize| indexed[f];
        // A sample of the poses, centred.
        let stride = (count / 256).max(1);
        let sample: Vec<&[Vec3A]> = (0..count).step_by(stride).map(at).collect();
        let mut mean = vec![Vec3A::ZERO; joints];
        for x in &sample {
            mean.iter_mut().zip(x.iter()).for_each(|(m, v)| *m += *v);
        }
        mean.iter_mut().for_each(|m| *m /= sample.len().max(1) as f32);
        let centred: Vec<Vec3A> = sample.iter().flat_map(|x| x.iter().zip(&mean).map(|(v, m)| *v - *m)).collect();
        let sample_rows = || centred.chunks(joints.max(1));
        // Joints that move most first, so that a far candidate is abandoned early.
        let mut spread: Vec<(f32, usize)> =
            (0..joints).map(|j| (sample_rows().map(|x| x[j].length_squared()).sum::<f32>(), j)).collect();
        spread.sort_by(|a, b| b.0.total_cmp(&a.0));
        let joint_order: Vec<usize> = spread.into_iter().map(|(_, j)| j).collect();
        // Each joint's principal direction of motion (power iteration on its 3x3 covariance).
        let axes: Vec<Vec3A> = joint_order
            .iter()
            .map(|&j| {
                let cov = sample_rows().fold(glam::Mat3A::ZERO, |m, x| {
                    let v = x[j];
                    m + glam::Mat3A::from_cols(v * v.x, v * v.y, v * v.z)
                });
                let mut e = Vec3A::new(0.577, 0.577, 0.577);
                for _ in 0..24 {
                    let next = cov * e;
                    if next.length_squared() < 1e-30 {
                        break;
                    }
                    e = next.normalize();
                }
                e
            })
            .collect();
        // A frame's joints projected on their axes, in `joint_order` order.
        let project = |f: usize, out: &mut [f32]| {
            let x = at(f);
            for (p, (&j, e)) in out.iter_mut().zip(joint_order.iter().zip(&axes)) {
                *p = x[j].dot(*e);
            }
        };
        // Every frame projected (`[frame][joint]`, on all cores) while the keys' directions are
        // found from the sample's projections.
        let (projected, directions) = rayon::join(
            || {
                let mut projected = vec![0.0f32; count * joints];
                projected
                    .par_chunks_mut(joints.max(1))
                    .enumerate()
                    .with_min_len(256)
                    .for_each(|(f, out)| project(f, out));
                projected
            },
            || {
                // Principal directions of the projected poses (power iteration on their
                // covariance, each new direction kept orthogonal to those before). A key weighs
                // each joint's projection by the sign of its component: never more than 1, so the
                // key's difference over the joint count bounds the mean joint distance from
                // below, and every joint counts fully.
                let mut cov = vec![0.0f32; joints * joints];
                let mut row = vec![0.0f32; joints];
                for f in (0..count).step_by(stride) {
                    project(f, &mut row);
                    for (c, &x) in cov.chunks_exact_mut(joints.max(1)).zip(&row) {
                        c.iter_mut().zip(&row).for_each(|(c, y)| *c += x * y);
                    }
                }
                let mut directions: Vec<Vec<f32>> = Vec::with_capacity(KEYS);
                for d in 0..KEYS {
                    let mut v: Vec<f32> =
                        (0..joints).map(|j| 1.0 + 0.37 * ((j * 7 + d * 3) % 5) as f32 - 0.6 * (j % 2) as f32).collect();
                    for _ in 0..16 {
                        let mut next: Vec<f32> = cov.chunks_exact(joints.max(1)).map(|c| lane_dot(c, &v)).collect();
                        for u in &directions {
                            let c = lane_dot(&next, u);
                            next.iter_mut().zip(u).for_each(|(a, b)| *a -= *b * c);
                        }
                        let len = lane_dot(&next, &next).sqrt();
                        if len.is_nan() || len <= 1e-20 {
                            break;
                        }
                        v = next.into_iter().map(|a| a / len).collect();
                    }
                    directions.push(v);
                }
                directions
            },
        );
        let prow = |f: usize| &projected[f * joints..(f + 1) * joints];
        let signs: Vec<[f32; KEYS]> =
            (0..joints).map(|j| std::array::from_fn(|d| if directions[d][j] < 0.0 { -1.0 } else { 1.0 })).collect();
        let inv_joints = 1.0 / joints.max(1) as f32;
        let mut entries: Vec<Entry> = (0..count)
            .into_par_iter()
            .with_min_len(256)
            .map(|f| Entry { key: keys_of(prow(f), &signs, inv_joints), frame: f as u32 })
            .collect();
        // A k-d tree over the keys: frames in leaf order, each node with its keys' box.
        let mut nodes = Vec::with_capacity(2 * count / LEAF + 2);
        build_node(&mut entries, 0, &mut nodes);
        let sorted: Vec<u32> = entries.iter().map(|e| e.frame).collect();
        let mut position = vec![0u32; count];
        for (p, f) in sorted.iter().enumerate() {
            position[*f as usize] = p as u32;
        }
        // Stored for the scan: joint coordinates as three rows per pose, and the projections,
        // each padded with zeros to a whole number of lanes.
        let lanes = joints.div_ceil(LANES) * LANES;
        let mut rows = vec![0.0f32; count * 3 * lanes];
        let mut projections = vec![0.0f32; count * lanes];
        // Written in the tree's order, on all cores.
        rows.par_chunks_mut((3 * lanes).max(1))
            .zip(projections.par_chunks_mut(lanes.max(1)))
            .zip(&sorted)
            .with_min_len(256)
            .for_each(|((row, projection), &f)| {
                let x = at(f as usize);
                let (xs, rest) = row.split_at_mut(lanes);
                let (ys, zs) = rest.split_at_mut(lanes);
                let coordinates = xs.iter_mut().zip(ys.iter_mut()).zip(zs.iter_mut());
                for (&j, ((rx, ry), rz)) in joint_order.iter().zip(coordinates) {
                    (*rx, *ry, *rz) = (x[j].x, x[j].y, x[j].z);
                }
                projection[..joints].copy_from_slice(prow(f as usize));
            });
        let keys: Vec<[f32; KEYS]> = entries.iter().map(|e| e.key).collect();
        Take {
            joints,
            frames: count,
            every,
            rows,
            lanes,
            sorted,
            position,
            joint_order,
            keys,
            nodes,
            signs,
            axes,
            projections,
            step_p99: 1.0,
            accel_p99: 1.0,
        }
    }

    /// How many poses the search indexes.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// The mean joint distance (body heights) from `pose` to the nearest pose of the take, and
    /// that pose's frame. `hint` is a frame likely to be near (the previous answer, for a run
    /// of neighbouring frames): it only makes the search faster.
    ///
    /// The take's poses are its frames and the motion between neighbouring frames (a loop
    /// resampled between the capture's frames holds the capture's poses): the nearest frame is
    /// refined along the segments to its neighbours. The frame is found depth first in the k-d
    /// tree over the keys, from the hint's frame as the best so far, the nearer half of a box
    /// first; a box whose keys' range alone puts it farther than the best is skipped (a key's
    /// difference bounds the distance from below); a candidate is passed over when its keys, or
    /// the joints' own principal directions, already put it farther, and abandoned once its
    /// partial distance does.
    /// Within [`NEAREST_TOLERANCE`] of exact: a pose that close to the hint's frame or its
    /// segments is taken as found, and a candidate whose lower bound is within that of the best
    /// is not refined.
    pub fn nearest(&self, pose: &[Vec3], hint: usize) -> (f32, usize) {
        let j = self.joints;
        if j == 0 || self.frames == 0 || pose.len() != j {
            return (0.0, 0);
        }
        let jf = j as f32;
        let slack = NEAREST_TOLERANCE * jf;
        let lanes = self.lanes;
        // The pose as the take stores its poses: joints in `joint_order` order as rows of x, y
        // and z coordinates, then the joints' projections on their axes, padded to `lanes`.
        let mut query = vec![0.0f32; 4 * lanes];
        let (q_rows, q_proj) = query.split_at_mut(3 * lanes);
        for (k, (&joint, e)) in self.joint_order.iter().zip(&self.axes).enumerate() {
            let p = pose[joint];
            (q_rows[k], q_rows[lanes + k], q_rows[2 * lanes + k]) = (p.x, p.y, p.z);
            q_proj[k] = Vec3A::from(p).dot(*e);
        }
        let (q_rows, q_proj) = (&*q_rows, &*q_proj);
        let qk = keys_of(&q_proj[..j], &self.signs, 1.0 / jf);
        let distance = |p: usize, limit: f32| -> f32 {
            distance_within(q_rows, &self.rows[p * 3 * lanes..(p + 1) * 3 * lanes], lanes, limit)
        };
        let within = |p: usize, limit: f32| -> bool {
            let k = &self.keys[p];
            // The keys' largest difference, without a branch per key.
            let gap = k.iter().zip(&qk).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
            gap * jf < limit && l1_within(q_proj, &self.projections[p * lanes..(p + 1) * lanes], limit) <= limit
        };
        // The motion between two neighbouring frames is the capture's too: the distance to the
        // segment between them, at the point that is nearest in the least-squares sense.
        let segment = |p: usize, r: usize| -> f32 {
            let (x, y) =
                (&self.rows[p * 3 * lanes..(p + 1) * 3 * lanes], &self.rows[r * 3 * lanes..(r + 1) * 3 * lanes]);
            let (mut num, mut den) = (0.0f32, 0.0f32);
            for i in 0..3 * lanes {
                let d = y[i] - x[i];
                num += (q_rows[i] - x[i]) * d;
                den += d * d;
            }
            let t = if den > 0.0 { (num / den).clamp(0.0, 1.0) } else { 0.0 };
            let mut sum = 0.0;
            for i in 0..lanes {
                let c = |r: usize| x[r * lanes + i] + (y[r * lanes + i] - x[r * lanes + i]) * t - q_rows[r * lanes + i];
                let (dx, dy, dz) = (c(0), c(1), c(2));
                sum += (dx * dx + dy * dy + dz * dz).sqrt();
            }
            sum
        };
        let around = |f: usize| -> f32 {
            let p = self.position[f] as usize;
            let mut d = distance(p, f32::INFINITY);
            if f > 0 {
                d = d.min(segment(self.position[f - 1] as usize, p));
            }
            if f + 1 < self.frames {
                d = d.min(segment(p, self.position[f + 1] as usize));
            }
            d
        };
        let hint = (hint / self.every).min(self.frames - 1);
        let near_hint = around(hint);
        if near_hint <= slack {
            return (near_hint / jf, hint * self.every);
        }
        let start = self.position[hint] as usize;
        let mut best = (distance(start, f32::INFINITY), start);
        let visit = |p: usize, best: &mut (f32, usize)| {
            let limit = best.0 - slack;
            if within(p, limit) {
                let d = distance(p, limit);
                if d < best.0 {
                    *best = (d, p);
                }
            }
        };
        // Depth first, the nearer half first, boxes the best distance cannot reach skipped.
        let box_gap = |n: &Node| (0..KEYS).map(|d| (n.low[d] - qk[d]).max(qk[d] - n.high[d])).fold(0f32, f32::max) * jf;
        // At most two entries a level of the tree.
        let mut stack = Vec::with_capacity(64);
        stack.push((0u32, 0f32));
        while let Some((index, gap)) = stack.pop() {
            if gap >= best.0 - slack {
                continue;
            }
            let node = &self.nodes[index as usize];
            match node.children {
                None => (node.start..node.end).for_each(|p| visit(p as usize, &mut best)),
                Some((l, r)) => {
                    let (gl, gr) = (box_gap(&self.nodes[l as usize]), box_gap(&self.nodes[r as usize]));
                    if gl <= gr {
                        stack.push((r, gr));
                        stack.push((l, gl));
                    } else {
                        stack.push((l, gl));
                        stack.push((r, gr));
                    }
                }
            }
        }
        let frame = self.sorted[best.1] as usize;
        let refined = around(frame);
        if near_hint < refined { (near_hint / jf, hint * self.every) } else { (refined / jf, frame * self.every) }
    }

    /// Mean over `poses` of the distance to the nearest pose of the take, percent of body
    /// height (`pose_deviation`): over every pose of a loop of up to `2 * POSE_SAMPLES` frames,
    /// and over every `k`-th of a longer one, at least [`POSE_SAMPLES`] of them evenly spread
    /// (neighbouring frames are near copies, and the deviation changes smoothly along a loop:
    /// over the 1,062 loops `auto` weighs on the shared clips, the mean over every frame
    /// differs by 0.03 percentage points or less for 95% of them, and by at most 0.16 where
    /// the deviation is under 8%). `first_hint` is a take frame near the first pose.
    pub fn pose_deviation(&self, poses: &[Vec<Vec3>], first_hint: usize) -> f32 {
        let stride = (poses.len() / POSE_SAMPLES).max(1);
        let mut hint = first_hint;
        let (mut total, mut count) = (0.0, 0usize);
        for p in poses.iter().step_by(stride) {
            let (d, f) = self.nearest(p, hint);
            total += d;
            count += 1;
            hint = f + stride;
        }
        100.0 * total / count.max(1) as f32
    }
}

/// The fewest loop frames [`Take::pose_deviation`] averages over (all of a shorter loop).
pub const POSE_SAMPLES: usize = 32;
/// The most poses of a take the nearest-pose search indexes (34 s at 60 frames per second); a
/// longer take is indexed every other frame, or sparser, the motion between two indexed poses
/// standing in for the frames between them. Against twice as many (a take of up to 4096
/// frames indexed whole), the one shared clip of more frames (2,493 at 120 fps) changes its
/// loops' `pose_deviation` by 0.015 percentage points or less, and the figures' own work in
/// `auto` on a one-minute 120 fps take falls from 20-21% of its time to 18%.
const INDEXED: usize = 2048;
/// Takes of more frames than this (nine minutes at 120 fps) have their percentiles measured
/// on a sample of their frames rather than on every one.
const LONG_TAKE: usize = 65_536;

/// How far (body heights) [`Take::nearest`] may be from the exact nearest distance: a
/// two-thousandth of body height, under a millimetre on a body of 1.75 m, a sixtieth of the
/// 3% goal of `pose_deviation`.
pub const NEAREST_TOLERANCE: f32 = 5e-4;

/// The left/right limb pairs whose sides are compared (hands, feet), as indices into the pose
/// features (`Rig::body_joints` order), with the pelvis they are measured against.
#[derive(Clone, Debug, PartialEq)]
pub struct Limbs {
    pub pelvis: usize,
    /// (name, left, right)
    pub pairs: Vec<(&'static str, usize, usize)>,
}

impl Limbs {
    pub fn of(rig: &Rig) -> Limbs {
        let index = |id: crate::model::JointId| rig.body_joints.iter().position(|j| *j == id);
        let pelvis = index(rig.body.pelvis).unwrap_or(0);
        let mut pairs = Vec::new();
        if let Some((l, r)) = rig.hands
            && let (Some(l), Some(r)) = (index(l), index(r))
        {
            pairs.push(("hands", l, r));
        }
        if let (Some(l), Some(r)) = (index(rig.body.feet.left), index(rig.body.feet.right)) {
            pairs.push(("feet", l, r));
        }
        Limbs { pelvis, pairs }
    }

    /// Mean speed (body heights per second) of each pair's left and right limb relative to the
    /// pelvis over consecutive frames of `poses`.
    pub fn speeds(&self, poses: &[Vec<Vec3>], dt: f64) -> Vec<(f32, f32)> {
        let steps = poses.len().saturating_sub(1).max(1) as f32;
        self.pairs
            .iter()
            .map(|&(_, l, r)| {
                let speed = |j: usize| {
                    poses
                        .windows(2)
                        .map(|w| ((w[1][j] - w[1][self.pelvis]) - (w[0][j] - w[0][self.pelvis])).length())
                        .sum::<f32>()
                        / steps
                        / dt as f32
                };
                (speed(l), speed(r))
            })
            .collect()
    }
}

/// A limb pair's busier side must move at least this many times as much as the other for the
/// pair to count as one-sided ...
pub const ONE_SIDED_RATIO: f32 = 1.5;
/// ... and travel at least this fast (body heights per second) relative to the pelvis.
pub const ONE_SIDED_MIN_SPEED: f32 = 0.1;
/// A loop keeps a one-sided pair when the same side is busier by at least this ratio.
pub const KEPT_RATIO: f32 = 1.2;

/// The one-sided pairs of the original (index into the pairs, and whether the left is the
/// busier side) and their ratio busier / other.
pub fn one_sided(speeds: &[(f32, f32)]) -> Vec<(usize, bool, f32)> {
    speeds
        .iter()
        .enumerate()
        .filter_map(|(i, &(l, r))| {
            let (busy, other, left) = if l >= r { (l, r, true) } else { (r, l, false) };
            (busy >= ONE_SIDED_MIN_SPEED && busy >= ONE_SIDED_RATIO * other).then_some((
                i,
                left,
                busy / other.max(1e-6),
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (no dependency for a test).
    fn noise(seed: &mut u64) -> f32 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 40) as f32 / (1u64 << 24) as f32) - 0.5
    }

    #[test]
    fn nearest_pose_matches_a_search_of_every_frame_and_the_motion_between() {
        let mut seed = 7;
        // A smooth take (a random walk of 12 joints) and queries near it and far from it.
        let mut pose: Vec<Vec3> = (0..12).map(|_| Vec3::ZERO).collect();
        let take: Vec<Vec<Vec3>> = (0..900)
            .map(|_| {
                for p in &mut pose {
                    *p += 0.02 * Vec3::new(noise(&mut seed), noise(&mut seed), noise(&mut seed));
                }
                pose.clone()
            })
            .collect();
        let index = Take::new(&take);
        let mean = |a: &[Vec3], b: &[Vec3]| a.iter().zip(b).map(|(x, y)| x.distance(*y)).sum::<f32>() / a.len() as f32;
        let along = |q: &[Vec3], a: &[Vec3], b: &[Vec3], t: f32| {
            q.iter().zip(a).zip(b).map(|((q, a), b)| (*a + (*b - *a) * t).distance(*q)).sum::<f32>() / q.len() as f32
        };
        for q in 0..200 {
            let spread = if q % 2 == 0 { 0.01 } else { 0.5 };
            let query: Vec<Vec3> = take[(q * 37) % take.len()]
                .iter()
                .map(|p| *p + spread * Vec3::new(noise(&mut seed), noise(&mut seed), noise(&mut seed)))
                .collect();
            let frames = take.iter().map(|t| mean(&query, t)).fold(f32::INFINITY, f32::min);
            let continuous = take
                .windows(2)
                .flat_map(|w| (0..=64).map(|i| along(&query, &w[0], &w[1], i as f32 / 64.0)).collect::<Vec<_>>())
                .fold(frames, f32::min);
            let (d, frame) = index.nearest(&query, (q * 11) % take.len());
            // Never nearer than the take's motion allows, never farther than its nearest frame
            // by more than the tolerance.
            assert!(d >= continuous - 1e-4 * (1.0 + continuous), "query {q}: {d} below {continuous}");
            assert!(d <= frames + NEAREST_TOLERANCE + 1e-6, "query {q}: {d} above {frames}");
            assert!(mean(&query, &take[frame]) <= frames + 2.0 * NEAREST_TOLERANCE + 0.05, "query {q}: frame {frame}");
        }
    }

    #[test]
    fn every_length_of_take_measures_every_frame_and_indexes_every_kept_one() {
        // Lengths around the runs' and the index's boundaries: one run of frames, two, a take
        // indexed every other frame and every third.
        for count in [0usize, 1, 2, 3, 255, 256, 257, 258, 513, 4097, 9000] {
            let mut seed = count as u64 + 1;
            let mut pose: Vec<Vec3> = (0..3).map(|_| Vec3::ZERO).collect();
            let take: Vec<Vec<Vec3>> = (0..count)
                .map(|_| {
                    for p in &mut pose {
                        *p += 0.02 * Vec3::new(noise(&mut seed), noise(&mut seed), noise(&mut seed));
                    }
                    pose.clone()
                })
                .collect();
            let t = Take::new(&take);
            let steps: Vec<f32> = take.windows(2).map(|w| rms_distance(&w[1], &w[0])).collect();
            let seconds: Vec<f32> = take.windows(3).map(|w| rms_second(&w[0], &w[1], &w[2])).collect();
            let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * b.abs().max(1e-9);
            // Each frame's change and second difference, in order, none left out at the runs'
            // boundaries; every kept frame's features.
            let every = count.div_ceil(INDEXED).max(1);
            let feature = |f: usize, out: &mut Vec<Vec3A>| out.extend(take[f].iter().map(|v| Vec3A::from(*v)));
            let (kept, s, a) = measure_frames(count, 3, every, true, &feature);
            assert_eq!((s.len(), a.len()), (steps.len(), seconds.len()), "{count} frames");
            assert!(s.iter().zip(&steps).chain(a.iter().zip(&seconds)).all(|(x, y)| close(*x, *y)), "{count} frames");
            assert_eq!(kept.count, count.div_ceil(every));
            for (i, f) in (0..count).step_by(every).enumerate() {
                assert!(kept.frame(i).iter().zip(&take[f]).all(|(k, v)| Vec3::from(*k) == *v), "{count}: kept {i}");
            }
            assert!(close(t.step_p99, percentile(&steps, 0.99).max(1e-9)), "{count} frames: {}", t.step_p99);
            assert!(close(t.accel_p99, percentile(&seconds, 0.99).max(1e-9)), "{count} frames: {}", t.accel_p99);
            assert_eq!(t.frame_count(), if count == 0 { 0 } else { count.div_ceil(every) }, "{count} frames");
            // Every kept frame is found where it is.
            for f in (0..count).step_by(every).step_by(37) {
                let (d, frame) = t.nearest(&take[f], (f + 500) % count);
                assert!(d < 1e-6 && frame == f, "{count} frames: frame {f} found at {frame}, {d}");
            }
        }
    }

    #[test]
    fn the_takes_percentiles_are_those_of_its_steps_and_second_differences() {
        // One joint moving by 1 per frame along x, then standing: steps 1 or 0.
        let take: Vec<Vec<Vec3>> = (0..200).map(|f| vec![Vec3::new(f.min(150) as f32, 0.0, 0.0)]).collect();
        let t = Take::new(&take);
        assert!((t.step_p99 - 1.0).abs() < 1e-6);
        // A single second difference of 1 (where it stops) among 198: below the 99th percentile.
        assert!(t.accel_p99 < 1e-3);
    }
}
