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
use glam::Vec3;

/// The take a loop is made from, measured once and shared by every method tried on it.
///
/// # Invariants
/// `features` holds `frames * joints` entries, `[frame][joint]`, with `frames >= 1`;
/// `sorted` is a permutation of `0..frames` ordered by `key[0]`.
#[derive(Clone, Debug)]
pub struct Take {
    joints: usize,
    frames: usize,
    /// Features in `sorted` order, joints in `joint_order` order (the scan reads them in a
    /// row and abandons a candidate after its busiest joints).
    features: Vec<Vec3>,
    /// Take frame of each sorted position, and the sorted position of each take frame.
    sorted: Vec<u32>,
    position: Vec<u32>,
    joint_order: Vec<usize>,
    /// Two projections whose difference between two poses never exceeds their mean joint
    /// distance (per-joint weights of length at most 1, averaged over the joints), at each
    /// sorted position.
    keys: [Vec<f32>; 2],
    weights: [Vec<Vec3>; 2],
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

impl Take {
    /// The take of pose features `[frame][joint]` (at least one frame).
    pub fn new(features: &[Vec<Vec3>]) -> Take {
        let frames = features.len().max(1);
        let joints = features.first().map_or(0, Vec::len);
        let at = |f: usize| features.get(f).map_or(&[][..], |v| &v[..]);
        let steps: Vec<f32> = (1..features.len()).map(|f| rms_distance(at(f), at(f - 1))).collect();
        let seconds: Vec<f32> = (2..features.len()).map(|f| rms_second(at(f - 2), at(f - 1), at(f))).collect();
        let step_p99 = percentile(&steps, 0.99).max(1e-9);
        let accel_p99 = percentile(&seconds, 0.99).max(1e-9);
        // Principal directions of a sample of the poses, by power iteration: projections onto
        // them spread the poses widest, so the search window they give is narrow.
        let stride = (features.len() / 400).max(1);
        let sample: Vec<&[Vec3]> = (0..features.len()).step_by(stride).map(at).collect();
        let mut mean = vec![Vec3::ZERO; joints];
        for s in &sample {
            for (m, x) in mean.iter_mut().zip(s.iter()) {
                *m += *x;
            }
        }
        for m in &mut mean {
            *m /= sample.len().max(1) as f32;
        }
        let centred: Vec<Vec<Vec3>> =
            sample.iter().map(|s| s.iter().zip(&mean).map(|(x, m)| *x - *m).collect()).collect();
        let dot = |a: &[Vec3], b: &[Vec3]| a.iter().zip(b).map(|(x, y)| x.dot(*y)).sum::<f32>();
        let mut directions: Vec<Vec<Vec3>> = Vec::new();
        for d in 0..2 {
            let mut v: Vec<Vec3> =
                (0..joints).map(|j| Vec3::new(1.0 + j as f32 * 0.01, 0.5 - d as f32, 0.25 + d as f32)).collect();
            for _ in 0..16 {
                let mut next = vec![Vec3::ZERO; joints];
                for x in &centred {
                    let mut x = x.clone();
                    for u in &directions {
                        let c = dot(&x, u);
                        x.iter_mut().zip(u).for_each(|(a, b)| *a -= *b * c);
                    }
                    let c = dot(&x, &v);
                    next.iter_mut().zip(&x).for_each(|(a, b)| *a += *b * c);
                }
                let len = dot(&next, &next).sqrt();
                if !(len > 1e-20) {
                    break;
                }
                v = next.into_iter().map(|a| a / len).collect();
            }
            directions.push(v);
        }
        // Scaled so that the largest joint weight has length 1: then the projection of a pose
        // difference, over the joint count, is at most the mean joint distance.
        let weights: [Vec<Vec3>; 2] = std::array::from_fn(|d| {
            let v = &directions[d];
            let largest = v.iter().map(|w| w.length()).fold(0f32, f32::max);
            if largest > 0.0 { v.iter().map(|w| *w / largest).collect() } else { vec![Vec3::ZERO; joints] }
        });
        let key = |w: &[Vec3], x: &[Vec3]| dot(w, x) / joints.max(1) as f32;
        let raw_keys: Vec<f32> = (0..frames).map(|f| key(&weights[0], at(f))).collect();
        let mut sorted: Vec<u32> = (0..frames as u32).collect();
        sorted.sort_by(|a, b| raw_keys[*a as usize].total_cmp(&raw_keys[*b as usize]));
        let mut position = vec![0u32; frames];
        for (p, f) in sorted.iter().enumerate() {
            position[*f as usize] = p as u32;
        }
        // Joints that move most first, so that a far candidate is abandoned early.
        let mut spread: Vec<(f32, usize)> =
            (0..joints).map(|j| (centred.iter().map(|x| x[j].length_squared()).sum::<f32>(), j)).collect();
        spread.sort_by(|a, b| b.0.total_cmp(&a.0));
        let joint_order: Vec<usize> = spread.into_iter().map(|(_, j)| j).collect();
        let mut stored = Vec::with_capacity(frames * joints);
        for &f in &sorted {
            let x = at(f as usize);
            stored.extend(joint_order.iter().map(|&j| x.get(j).copied().unwrap_or(Vec3::ZERO)));
        }
        let keys = std::array::from_fn(|d| sorted.iter().map(|&f| key(&weights[d], at(f as usize))).collect());
        Take { joints, frames, features: stored, sorted, position, joint_order, keys, weights, step_p99, accel_p99 }
    }

    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// The mean joint distance (body heights) from `pose` to the nearest pose of the take, and
    /// that pose's frame. `hint` is a frame likely to be near (the previous answer, for a run
    /// of neighbouring frames): it only makes the search faster.
    ///
    /// Exact: candidates are visited in the order of the first projection outwards from the
    /// pose's own, and the visit stops once that projection alone differs by more than the
    /// best distance found (it bounds the distance from below); a candidate is abandoned once
    /// its partial distance exceeds the best.
    pub fn nearest(&self, pose: &[Vec3], hint: usize) -> (f32, usize) {
        let j = self.joints;
        if j == 0 || pose.len() != j {
            return (0.0, 0);
        }
        let q: Vec<Vec3> = self.joint_order.iter().map(|&k| pose[k]).collect();
        let key = |d: usize| self.weights[d].iter().zip(pose).map(|(w, x)| w.dot(*x)).sum::<f32>() / j as f32;
        let (k0, k1) = (key(0), key(1));
        let distance = |p: usize, limit: f32| -> f32 {
            let x = &self.features[p * j..(p + 1) * j];
            let mut sum = 0.0;
            for (a, b) in q.iter().zip(x) {
                sum += a.distance(*b);
                if sum > limit {
                    return f32::INFINITY;
                }
            }
            sum
        };
        let start = self.position[hint.min(self.frames - 1)] as usize;
        let mut best_sum = distance(start, f32::INFINITY);
        let mut best_pos = start;
        let visit = |p: usize, best_sum: &mut f32, best_pos: &mut usize| {
            if (self.keys[1][p] - k1).abs() * j as f32 >= *best_sum {
                return;
            }
            let d = distance(p, *best_sum);
            if d < *best_sum {
                *best_sum = d;
                *best_pos = p;
            }
        };
        let centre = self.keys[0].partition_point(|k| *k < k0);
        let mut up = centre;
        let jf = j as f32;
        while up < self.frames && (self.keys[0][up] - k0) * jf < best_sum {
            visit(up, &mut best_sum, &mut best_pos);
            up += 1;
        }
        let mut down = centre;
        while down > 0 && (k0 - self.keys[0][down - 1]) * jf < best_sum {
            down -= 1;
            visit(down, &mut best_sum, &mut best_pos);
        }
        (best_sum / j as f32, self.sorted[best_pos] as usize)
    }

    /// Mean over `poses` of the distance to the nearest pose of the take, percent of body
    /// height (`pose_deviation`).
    pub fn pose_deviation(&self, poses: &[Vec<Vec3>], first_hint: usize) -> f32 {
        let mut hint = first_hint;
        let mut total = 0.0;
        for p in poses {
            let (d, f) = self.nearest(p, hint);
            total += d;
            hint = (f + 1).min(self.frames - 1);
        }
        100.0 * total / poses.len().max(1) as f32
    }
}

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
    fn nearest_pose_matches_a_search_of_every_frame() {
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
        for q in 0..200 {
            let spread = if q % 2 == 0 { 0.01 } else { 0.5 };
            let query: Vec<Vec3> = take[(q * 37) % take.len()]
                .iter()
                .map(|p| *p + spread * Vec3::new(noise(&mut seed), noise(&mut seed), noise(&mut seed)))
                .collect();
            let brute = take.iter().map(|t| mean(&query, t)).fold(f32::INFINITY, f32::min);
            let (d, frame) = index.nearest(&query, (q * 11) % take.len());
            assert!((d - brute).abs() <= 1e-5 * (1.0 + brute), "query {q}: {d} vs {brute}");
            assert!((mean(&query, &take[frame]) - d).abs() <= 1e-5 * (1.0 + d), "query {q}: frame {frame}");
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
