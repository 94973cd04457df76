//! Quaternion, Euler-angle and signal helpers. Depends on glam only.
//!
//! Glossary: `q` a unit quaternion; `a_from_b` maps vectors of frame `b` into frame `a`;
//! Euler angles exist only at file boundaries and are always in radians here.

mod euler;
mod signal;

pub use euler::{Axis, EulerOrder};
pub use signal::{gaussian_smooth, parabola_vertex, percentile, sliding_max, sliding_min};

use glam::{Quat, Vec3};

/// Makes every quaternion lie in the same hemisphere as the one before it, so that
/// interpolation between neighbours never takes the long way round.
pub fn make_sign_continuous(qs: &mut [Quat], stride: usize) {
    if stride == 0 {
        return;
    }
    for i in stride..qs.len() {
        if qs[i].dot(qs[i - stride]) < 0.0 {
            qs[i] = -qs[i];
        }
    }
}

/// Normalised linear interpolation that takes the short way (sign-corrected nlerp).
pub fn nlerp_short(a: Quat, b: Quat, t: f32) -> Quat {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    let v = a * (1.0 - t) + b * t;
    let len = v.length();
    if len > 1e-12 { v / len } else { a }
}

/// Spherical interpolation along the short arc.
pub fn slerp_short(a: Quat, b: Quat, t: f32) -> Quat {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    a.slerp(b, t)
}

/// Rotation angle (radians, in `[0, pi]`) between two unit quaternions.
pub fn angle_between(a: Quat, b: Quat) -> f32 {
    // atan2 of the relative rotation keeps its precision near zero, where acos of the dot
    // product loses it in f32.
    let r = a.inverse() * b;
    2.0 * r.xyz().length().atan2(r.w.abs())
}

/// The scaled-angle-axis vector of `q` (axis times angle), short way.
pub fn to_scaled_axis(q: Quat) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let (axis, angle) = q.to_axis_angle();
    if angle.abs() < 1e-9 { Vec3::ZERO } else { axis * angle }
}

/// Inverse of [`to_scaled_axis`].
pub fn from_scaled_axis(v: Vec3) -> Quat {
    let angle = v.length();
    if angle < 1e-12 { Quat::IDENTITY } else { Quat::from_axis_angle(v / angle, angle) }
}

/// `q * v` for a unit quaternion, in scalar arithmetic: the same operations in the same order
/// as glam's, so the same result to the bit in a build without fused multiply-add (the
/// default x86-64 target; with the `fma` target feature glam fuses some of them), but about
/// three times as fast on the root rotations of a capture on x86-64, where glam's SIMD form
/// slows down (with subnormals flushed to zero both take the same time).
pub fn rotate(q: Quat, v: Vec3) -> Vec3 {
    let (w, b) = (q.w, Vec3::new(q.x, q.y, q.z));
    v * (w * w - b.dot(b)) + b * (v.dot(b) * 2.0) + b.cross(v) * (w * 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(not(target_feature = "fma"))]
    fn rotate_is_glams_rotation_to_the_bit() {
        let mut seed = 3u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        for _ in 0..10_000 {
            let q = Quat::from_xyzw(next(), next(), next(), next()).normalize();
            let v = Vec3::new(next(), next(), next()) * 10.0;
            assert_eq!(rotate(q, v).to_array().map(f32::to_bits), (q * v).to_array().map(f32::to_bits), "{q:?} {v:?}");
        }
    }

    #[test]
    fn sign_continuity_flips_only_opposite_hemisphere() {
        let a = Quat::from_rotation_y(0.1);
        let mut qs = vec![a, -a, a];
        make_sign_continuous(&mut qs, 1);
        assert!(qs.iter().all(|q| q.dot(a) > 0.0));
    }

    #[test]
    fn scaled_axis_round_trip() {
        let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, -0.5).normalize(), 2.5);
        let back = from_scaled_axis(to_scaled_axis(q));
        assert!(angle_between(q, back) < 1e-5);
    }

    #[test]
    fn nlerp_ends_are_inputs() {
        let a = Quat::from_rotation_x(0.3);
        let b = -Quat::from_rotation_z(1.3);
        assert!(angle_between(nlerp_short(a, b, 0.0), a) < 1e-6);
        assert!(angle_between(nlerp_short(a, b, 1.0), b) < 1e-6);
    }
}
