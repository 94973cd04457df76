//! Properties of the edit operations: mirror twice and reverse twice are the identity, a time
//! warp hits its events exactly, a blend equals its inputs at its ends, no operation leaves a
//! non-unit quaternion or a NaN.

mod common;

use common::Walker;
use cyclify::cyclify::{Rig, RootBlend, Segment, TimeWarp, WeightCurve, mirror, mirror_frames, sync_blend};
use cyclify::kinematics::{FootChoice, forward_kinematics};
use cyclify::model::Clip;
use proptest::prelude::*;

fn shared(rel: &str) -> Clip {
    cyclify::io::read_clip(&common::shared_clips().join(rel)).unwrap().clip
}

fn max_position_error(a: &Clip, b: &Clip, height: f32) -> f32 {
    let (pa, pb) = (forward_kinematics(a), forward_kinematics(b));
    pa.positions().iter().zip(pb.positions()).map(|(x, y)| x.distance(*y)).fold(0.0, f32::max) / height
}

#[test]
fn mirror_twice_is_the_identity() {
    for clip in [
        Walker::default().clip(),
        shared("cmu-bvh11/131_01.bvh"),
        shared("bandai-namco/dataset-1/dataset-1_walk_normal_001.bvh"),
        shared("animation-toolkit/mixamo/walking.bvh"),
        shared("animation-toolkit/cmu-style-loops/AverageWalk_LOOP.bvh"),
    ] {
        let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
        let twice = mirror(&rig, &mirror(&rig, &clip).unwrap()).unwrap();
        let sk = clip.skeleton();
        let worst = (0..sk.len())
            .map(|j| {
                let id = cyclify::model::JointId(j);
                let e = (0..clip.frame_count())
                    .map(|f| cyclify::math::angle_between(clip.rotation(f, id), twice.rotation(f, id)))
                    .fold(0.0, f32::max);
                (e, sk.joint(id).name.clone())
            })
            .fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a });
        assert!(worst.0 < 1e-3, "rotation error {worst:?}");
        assert!(max_position_error(&clip, &twice, rig.body.height) < 1e-4);
    }
}

/// Mirrored joint positions are the reflections of their counterparts' positions, to within
/// the skeleton's own asymmetry.
#[test]
fn mirror_reflects_joint_positions() {
    for (rel, tolerance) in [
        ("bandai-namco/dataset-1/dataset-1_walk_normal_001.bvh", 0.01),
        // The CMU skeleton's left and right hips differ by 0.06 units (0.3% of its height).
        ("cmu-bvh11/131_01.bvh", 0.03),
        ("animation-toolkit/mixamo/walking.bvh", 0.01),
        ("deep-motion-editing/xia_test/neutral_01_000.bvh", 0.03),
    ] {
        let clip = shared(rel);
        let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
        let m = mirror(&rig, &clip).unwrap();
        let (p, pm) = (forward_kinematics(&clip), forward_kinematics(&m));
        let sk = clip.skeleton();
        // The plane: through the first root position, normal to the mean facing and up.
        let mut facing = glam::Vec3::ZERO;
        for f in 0..clip.frame_count() {
            facing += rig.facing(clip.rotation(f, rig.root));
        }
        let normal = rig.ground(facing).normalize().cross(rig.up).normalize();
        let origin = rig.ground(clip.translation(0, rig.root));
        let mut worst = 0f32;
        for f in (0..clip.frame_count()).step_by(7) {
            for &j in &rig.body_joints {
                let q = p.position(f, sk.mirror_of(j));
                let reflected = q - 2.0 * (q - origin).dot(normal) * normal;
                worst = worst.max(pm.position(f, j).distance(reflected) / rig.body.height);
            }
        }
        assert!(worst < tolerance, "{rel}: a mirrored joint is {worst} body heights from the reflection");
    }
}

#[test]
fn reverse_twice_is_the_identity() {
    let clip = Walker::default().clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let s = Segment::new(&clip, vec![0.3, 0.7, 1.6]).unwrap();
    let back = s.reverse().reverse();
    assert!(back.events.iter().zip(&s.events).all(|(a, b)| (a - b).abs() < 1e-12));
    for t in [0.3, 0.55, 1.0, 1.6] {
        let (a, _) = s.sample(&rig, t);
        let (b, _) = back.sample(&rig, t);
        assert_eq!(a, b);
        // Reverse once plays the same pose at the mirrored time.
        let (c, _) = s.reverse().sample(&rig, 0.3 + 1.6 - t);
        assert!(a.rotations.iter().zip(&c.rotations).all(|(x, y)| cyclify::math::angle_between(*x, *y) < 1e-5));
    }
}

#[test]
fn sync_blend_equals_its_inputs_at_its_ends() {
    let w = Walker::default();
    let clip = w.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let s1 = Segment::new(&clip, vec![0.2, 0.5, 0.9]).unwrap();
    // The same proportions as S1 (3:4), so the blended length lies between the two.
    let s2 = Segment::new(&clip, vec![1.4, 1.4 + 0.9 * 3.0 / 7.0, 2.3]).unwrap();
    let out = sync_blend(&rig, &s1, &s2, WeightCurve::Smoothstep, RootBlend::Blend).unwrap();
    let first = out.clip.pose(0);
    let (p1, _) = s1.sample(&rig, 0.2);
    let non_root = |p: &cyclify::model::LocalPose| p.rotations[1..].to_vec();
    assert!(non_root(&first).iter().zip(non_root(&p1)).all(|(a, b)| cyclify::math::angle_between(*a, b) < 1e-5));
    // The pose after the last frame (where the blend ends) is S2's end pose: compare the last
    // frame with S2 one output step before its end.
    let n = out.clip.frame_count();
    let last = out.clip.pose(n - 1);
    let (p2, _) = s2.sample(&rig, 2.3 - (2.3 - 1.4) / n as f64);
    let err =
        non_root(&last).iter().zip(non_root(&p2)).map(|(a, b)| cyclify::math::angle_between(*a, b)).fold(0.0, f32::max);
    assert!(err < 0.02, "last frame differs from S2 by {err} rad");
    // Its length lies between the two inputs' (0.7 s and 0.9 s), to within half a frame.
    let d = out.clip.duration_secs();
    let half = 0.5 * clip.frame_time_secs();
    assert!(d >= 0.7 - half && d <= 0.9 + half, "blend lasts {d} s");
}

/// Mirroring a range of frames in place is mirroring the same frames cut out first.
#[test]
fn mirror_of_a_frame_range_is_that_of_the_slice() {
    let clip = shared("cmu-bvh11/131_01.bvh");
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let a = mirror_frames(&rig, &clip, 470..600).unwrap();
    let b = mirror(&rig, &clip.slice(470, 600)).unwrap();
    assert_eq!(a.frame_count(), 130);
    assert_eq!(a.rotations(), b.rotations());
    assert_eq!(a.translations(), b.translations());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// The trigonometry-free heading agrees with the yaw of the facing and the rotation by it.
    #[test]
    fn heading_is_the_yaw_and_the_rotation_by_it(
        x in -1.0f32..1.0, y in -1.0f32..1.0, z in -1.0f32..1.0, w in -1.0f32..1.0,
    ) {
        let clip = Walker::default().clip();
        let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
        let q = glam::Quat::from_xyzw(x, y, z, w);
        prop_assume!(q.length() > 0.1);
        let q = q.normalize();
        let (yaw, heading) = rig.heading(q);
        let expected = rig.yaw_of(rig.facing(q));
        prop_assert!((yaw - expected).abs() < 1e-4, "yaw {} vs {}", yaw, expected);
        let r = rig.yaw_rotation(expected);
        // Equal up to sign only at a half turn, where both signs describe the same rotation.
        let err = (heading - r).length().min(if expected.abs() > 3.1 { (heading + r).length() } else { f32::MAX });
        prop_assert!(err < 1e-4, "heading {:?} vs {:?}", heading, r);
    }

    #[test]
    fn time_warp_sends_every_event_onto_its_target(
        from in proptest::collection::vec(0.01f64..1.0, 2..8),
        to in proptest::collection::vec(0.01f64..1.0, 2..8),
        probe in 0.0f64..1.0,
    ) {
        let n = from.len().min(to.len());
        let cum = |v: &[f64]| v[..n].iter().scan(0.0, |s, x| { *s += x; Some(*s) }).collect::<Vec<_>>();
        let (f, t) = (cum(&from), cum(&to));
        let warp = TimeWarp::new(f.clone(), t.clone()).unwrap();
        for (a, b) in f.iter().zip(&t) {
            prop_assert!((warp.apply(*a) - b).abs() < 1e-9);
        }
        // Monotone.
        let x = f[0] + probe * (f[n - 1] - f[0]);
        prop_assert!(warp.apply(x) <= warp.apply(x + 1e-3) + 1e-12);
    }

    #[test]
    fn blends_never_leave_a_nan_or_a_non_unit_quaternion(
        a in 0.0f64..1.0, len1 in 0.3f64..1.0, b in 0.0f64..1.0, len2 in 0.3f64..1.0, curve in 0usize..3,
    ) {
        let clip = Walker { frames: 120, ..Walker::default() }.clip();
        let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
        let s1 = Segment::new(&clip, vec![a, a + 0.4 * len1, a + len1]).unwrap();
        let s2 = Segment::new(&clip, vec![b, b + 0.6 * len2, b + len2]).unwrap();
        let curve = [WeightCurve::Linear, WeightCurve::Smoothstep, WeightCurve::Cosine][curve];
        let out = sync_blend(&rig, &s1, &s2, curve, RootBlend::Blend).unwrap();
        prop_assert!(out.clip.rotations().iter().all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-4));
        prop_assert!(out.clip.translations().iter().all(|t| t.is_finite()));
    }
}
