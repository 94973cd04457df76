//! Tait-Bryan Euler angles in any of the six axis orders, as BVH files write them.
//!
//! An order `[i, j, k]` means the rotation `R = R_i(a) * R_j(b) * R_k(c)`: the channel listed
//! first is the outermost factor, which is how BVH readers compose `CHANNELS ... Zrotation
//! Xrotation Yrotation`.

use glam::{DQuat, DVec3, Quat};
use std::f64::consts::PI;

/// A model axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// Index 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// Unit vector along the axis.
    pub fn unit(self) -> DVec3 {
        match self {
            Axis::X => DVec3::X,
            Axis::Y => DVec3::Y,
            Axis::Z => DVec3::Z,
        }
    }

    /// The axis with that index (taken modulo 3).
    pub fn from_index(i: usize) -> Axis {
        match i % 3 {
            0 => Axis::X,
            1 => Axis::Y,
            _ => Axis::Z,
        }
    }
}

/// The order of three distinct rotation axes.
///
/// # Invariants
/// The three axes are pairwise distinct (enforced by [`EulerOrder::new`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct EulerOrder([Axis; 3]);

impl EulerOrder {
    /// `None` unless the three axes are distinct.
    pub fn new(axes: [Axis; 3]) -> Option<Self> {
        let [a, b, c] = axes;
        (a != b && b != c && a != c).then_some(EulerOrder(axes))
    }

    /// The axes, outermost first.
    pub fn axes(self) -> [Axis; 3] {
        self.0
    }

    /// +1 for the cyclic orders (XYZ, YZX, ZXY), -1 for the others.
    fn parity(self) -> f64 {
        let [i, j, _] = self.0.map(Axis::index);
        if (i + 1) % 3 == j { 1.0 } else { -1.0 }
    }

    /// The rotation for angles `[a, b, c]` (radians) about the order's axes.
    pub fn to_quat(self, angles: [f64; 3]) -> DQuat {
        let [i, j, k] = self.0;
        DQuat::from_axis_angle(i.unit(), angles[0])
            * DQuat::from_axis_angle(j.unit(), angles[1])
            * DQuat::from_axis_angle(k.unit(), angles[2])
    }

    /// Angles `[a, b, c]` (radians) that reproduce `q`, chosen of the two equivalent solutions
    /// and their `2*pi` shifts as the one closest to `previous`; the principal solution
    /// (middle angle in `[-pi/2, pi/2]`) when there is no previous frame.
    pub fn from_quat(self, q: Quat, previous: Option<[f64; 3]>) -> [f64; 3] {
        let q = DQuat::from_xyzw(q.x as f64, q.y as f64, q.z as f64, q.w as f64);
        // r(row, col) of the rotation matrix of q / |q|, only the five entries used:
        // (w^2 - |v|^2) I + 2 v v^T + 2 w [v]x, over |q|^2.
        let v = [q.x, q.y, q.z];
        let inv = 1.0 / q.length_squared();
        let diag = (q.w * q.w - (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])) * inv;
        let r = |row: usize, col: usize| {
            if row == col {
                diag + 2.0 * v[row] * v[row] * inv
            } else {
                // The third axis and the sign of the permutation (row, col, other).
                let other = 3 - row - col;
                let sign = if (row + 1) % 3 == col { 1.0 } else { -1.0 };
                2.0 * (v[row] * v[col] - sign * q.w * v[other]) * inv
            }
        };
        let [i, j, k] = self.0.map(Axis::index);
        let s = self.parity();
        let sin_b = (s * r(i, k)).clamp(-1.0, 1.0);
        let b = sin_b.asin();
        let (a, c);
        if sin_b.abs() < 1.0 - 1e-10 {
            a = (-s * r(j, k)).atan2(r(k, k));
            c = (-s * r(i, j)).atan2(r(i, i));
        } else {
            // Gimbal lock: only a +/- c is defined; keep c as in the previous frame.
            let c_prev = previous.map_or(0.0, |p| p[2]);
            c = c_prev;
            let qc = DQuat::from_axis_angle(Axis::from_index(k).unit(), c);
            let qb = DQuat::from_axis_angle(Axis::from_index(j).unit(), b);
            let qa = q.normalize() * (qb * qc).inverse();
            let (axis, angle) = qa.to_axis_angle();
            a = angle * axis.dot(Axis::from_index(i).unit()).signum();
        }
        let first = [a, b, c];
        let Some(prev) = previous else {
            return first;
        };
        let second = [a + PI, PI - b, c + PI];
        let near = |cand: [f64; 3]| -> [f64; 3] {
            [wrap_near(cand[0], prev[0]), wrap_near(cand[1], prev[1]), wrap_near(cand[2], prev[2])]
        };
        let cost = |v: [f64; 3]| (0..3).map(|n| (v[n] - prev[n]).powi(2)).sum::<f64>();
        let n1 = near(first);
        let c1 = cost(n1);
        // Wrapped near `prev`, the two solutions differ by exactly pi in their first and last
        // angles, so they lie at least pi * sqrt(2) apart: the first is the closer whenever it
        // lies within half that of `prev` (the common case, which skips the second).
        if c1 < PI * PI / 2.0 {
            return n1;
        }
        let n2 = near(second);
        if cost(n2) < c1 { n2 } else { n1 }
    }
}

/// `x + 2*pi*n` for the integer `n` that brings it closest to `target`.
fn wrap_near(x: f64, target: f64) -> f64 {
    let d = target - x;
    if d.abs() < PI {
        // Already the closest (the common case: angles change little from frame to frame).
        return x;
    }
    let tau = 2.0 * PI;
    x + tau * (d / tau).round()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_orders() -> Vec<EulerOrder> {
        use Axis::*;
        [[X, Y, Z], [X, Z, Y], [Y, X, Z], [Y, Z, X], [Z, X, Y], [Z, Y, X]]
            .into_iter()
            .map(|a| EulerOrder::new(a).unwrap())
            .collect()
    }

    #[test]
    fn rejects_repeated_axes() {
        assert!(EulerOrder::new([Axis::X, Axis::X, Axis::Y]).is_none());
    }

    #[test]
    fn round_trip_every_order() {
        for order in all_orders() {
            for angles in [[0.3, -0.7, 1.9], [-2.5, 0.2, 3.0], [0.0, 1.2, -0.4]] {
                let q = order.to_quat(angles);
                let qf = Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
                let back = order.from_quat(qf, None);
                let q2 = order.to_quat(back);
                assert!(q.dot(q2).abs() > 1.0 - 1e-9, "{order:?} {angles:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn continuity_follows_previous_frame_through_wrap() {
        let order = all_orders()[4];
        let prev = [3.1, 0.1, -0.2];
        let next = [3.2 - 2.0 * PI, 0.12, -0.21];
        let q = order.to_quat(next);
        let qf = Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
        let got = order.from_quat(qf, Some(prev));
        assert!((got[0] - 3.2).abs() < 1e-5, "{got:?}");
    }
}
