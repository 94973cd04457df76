//! Known answers for the fidelity figures of spec section 7 and for `auto`'s rule, on motion
//! built in code: a pose jump of known size, a walker turned by a known angle per loop, a
//! one-handed wave, a clip that already loops, and the inputs that cannot make a loop.

mod common;

use common::Walker;
use cyclify::cyclify::{
    CycleChoice, Cyclifier, CyclifyError, CyclifyOptions, Method, MotionClass, Piece, Reach, Reference, Rig, Take,
    features, mirror, raw_cut, seam_figures, seam_figures_against,
};
use cyclify::events::{EventKind, EventOptions, KeyEvent, Side};
use cyclify::kinematics::{BodyError, FootChoice};
use cyclify::model::{Channel, Clip, Joint, JointId, Skeleton};
use glam::{Quat, Vec3};
use std::sync::Arc;

/// A small humanoid: hips (translated) with legs, a spine and head, and optionally arms.
/// Returns the skeleton and the joint names in order.
fn humanoid(legs: bool, arms: bool) -> Arc<Skeleton> {
    let rot = vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    let mut root = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
    root.extend(rot.iter().copied());
    let mut joints =
        vec![Joint { name: "Hips".into(), parent: None, offset: Vec3::ZERO, channels: root, end_site: None }];
    let mut add = |name: &str, parent: usize, offset: [f32; 3], end: Option<[f32; 3]>| {
        joints.push(Joint {
            name: name.into(),
            parent: Some(JointId(parent)),
            offset: Vec3::from(offset),
            channels: rot.clone(),
            end_site: end.map(Vec3::from),
        });
        joints.len() - 1
    };
    if legs {
        for (side, x) in [("Left", 0.1), ("Right", -0.1)] {
            let up = add(&format!("{side}UpLeg"), 0, [x, 0.0, 0.0], None);
            let leg = add(&format!("{side}Leg"), up, [0.0, -0.45, 0.0], None);
            let foot = add(&format!("{side}Foot"), leg, [0.0, -0.45, 0.0], None);
            add(&format!("{side}ToeBase"), foot, [0.0, -0.05, 0.12], Some([0.0, 0.0, 0.05]));
        }
    }
    let spine = add("Spine", 0, [0.0, 0.15, 0.0], None);
    let chest = add("Chest", spine, [0.0, 0.25, 0.0], None);
    add("Head", chest, [0.0, 0.25, 0.0], Some([0.0, 0.15, 0.0]));
    if arms {
        for (side, x) in [("Left", 1.0f32), ("Right", -1.0)] {
            let sh = add(&format!("{side}Shoulder"), chest, [0.08 * x, 0.2, 0.0], None);
            let arm = add(&format!("{side}Arm"), sh, [0.12 * x, 0.0, 0.0], None);
            let fore = add(&format!("{side}ForeArm"), arm, [0.28 * x, 0.0, 0.0], None);
            add(&format!("{side}Hand"), fore, [0.25 * x, 0.0, 0.0], Some([0.08 * x, 0.0, 0.0]));
        }
    }
    Arc::new(Skeleton::new(joints).expect("humanoid skeleton"))
}

/// A clip of `frames` frames whose frame `f` has the root at `root(f)` and each joint named in
/// `turns` rotated by its function of `f`; every other rotation is the identity.
fn clip_of(
    sk: &Arc<Skeleton>,
    fps: f64,
    frames: usize,
    root: impl Fn(usize) -> (Vec3, Quat),
    turns: &[(&str, &dyn Fn(usize) -> Quat)],
) -> Clip {
    let ids: Vec<(JointId, &dyn Fn(usize) -> Quat)> =
        turns.iter().map(|(name, q)| (sk.find(name).expect("joint"), *q)).collect();
    let (mut rotations, mut translations) = (Vec::new(), Vec::new());
    for f in 0..frames {
        let (p, q) = root(f);
        for j in 0..sk.len() {
            let r = if j == 0 { q } else { ids.iter().find(|(id, _)| id.0 == j).map_or(Quat::IDENTITY, |(_, q)| q(f)) };
            rotations.push(r);
        }
        translations.push(p);
    }
    Clip::new(sk.clone(), 1.0 / fps, rotations, translations).expect("clip")
}

fn whole(rig: &Rig, clip: &Clip) -> Piece {
    raw_cut(rig, clip, 0.0, clip.duration_secs()).unwrap()
}

/// The root rises and falls in steps of `s` with holds in between: every frame-to-frame change
/// is 0 or `s` (so the take's 99th percentile is `s`), every second difference 0 or `s`. One
/// frame in a hold raised by `d` makes the largest change `d` and the largest second
/// difference `2 d`.
#[test]
fn a_loop_with_one_frame_displaced_pops_by_the_displacement_over_the_takes_p99() {
    let sk = humanoid(true, false);
    let s = 0.01f32;
    let height = |f: usize| {
        let k = f % 40;
        let level = match k {
            0..=9 => 0,
            10..=19 => k - 9,
            20..=29 => 10,
            _ => 39 - k,
        };
        s * level as f32
    };
    let clean = clip_of(&sk, 30.0, 80, |f| (Vec3::new(0.0, 0.95 + height(f), 0.0), Quat::IDENTITY), &[]);
    let rig = Rig::new(&clean, &FootChoice::Auto).unwrap();
    let body_height = rig.body.height;
    for d in [3.0 * s, 7.5 * s] {
        let displaced = clip_of(
            &sk,
            30.0,
            80,
            |f| (Vec3::new(0.0, 0.95 + height(f) + if f == 45 { d } else { 0.0 }, 0.0), Quat::IDENTITY),
            &[],
        );
        let reference = Reference::new(&rig, &whole(&rig, &clean));
        let f = seam_figures_against(&rig, &whole(&rig, &displaced), &reference);
        println!("displacement {d}: pop {:.4}, accel {:.4} (height {body_height})", f.interior_pop, f.interior_accel);
        assert!((f.interior_pop - d / s).abs() < 1e-3 * d / s, "{f:?}");
        assert!((f.interior_accel - 2.0 * d / s).abs() < 1e-3 * d / s, "{f:?}");
        assert!(f.interior_pop > cyclify::cyclify::INTERIOR_POP_LIMIT && !f.keeps_fidelity());
    }
    let f = seam_figures(&rig, &whole(&rig, &clean), &whole(&rig, &clean));
    assert!((f.interior_pop - 1.0).abs() < 1e-3, "the take itself: {f:?}");
}

/// The walker of `tests/common`, its heading turned by `deg_per_period` degrees per gait
/// period, its travel turned with it.
fn turning_walker(w: &Walker, deg_per_period: f32) -> Clip {
    let straight = w.clip();
    let sk = straight.skeleton_arc().clone();
    let dt = straight.frame_time_secs();
    let yaw = |f: usize| (deg_per_period * (f as f64 * dt / w.period_secs) as f32).to_radians();
    let mut p = straight.translation(0, JointId(0));
    let mut rotations = Vec::new();
    let mut translations = Vec::new();
    for f in 0..straight.frame_count() {
        if f > 0 {
            let step = straight.translation(f, JointId(0)) - straight.translation(f - 1, JointId(0));
            p += Quat::from_rotation_y(0.5 * (yaw(f) + yaw(f - 1))) * step;
        }
        for j in 0..sk.len() {
            let q = straight.rotation(f, JointId(j));
            rotations.push(if j == 0 { Quat::from_rotation_y(yaw(f)) * q } else { q });
        }
        translations.push(p);
    }
    Clip::new(sk, dt, rotations, translations).unwrap()
}

#[test]
fn a_walker_turned_by_30_degrees_per_loop_has_a_turn_error_of_30() {
    let w = Walker { fps: 30.0, frames: 150, ..Walker::default() };
    let straight = w.clip();
    let rig = Rig::new(&straight, &FootChoice::Auto).unwrap();
    let (a, b) = (w.strikes()[0].0, w.strikes()[2].0);
    let raw = raw_cut(&rig, &straight, a, b).unwrap();
    let turned = raw_cut(&rig, &turning_walker(&w, 30.0), a, b).unwrap();
    let f = seam_figures_against(&rig, &turned, &Reference::new(&rig, &raw));
    println!("turn per loop {:.2}, turn error {:.2}", f.loop_delta_yaw_deg, f.turn_error_deg);
    assert!((f.turn_error_deg - 30.0).abs() < 0.5, "{f:?}");
    assert!(!f.keeps_fidelity(), "30 degrees per loop is beyond the 25 degree limit: {f:?}");
    // The other way round, and a walk in a circle against its own raw cut adds no turn.
    let back = seam_figures_against(&rig, &raw, &Reference::new(&rig, &turned));
    assert!((back.turn_error_deg + 30.0).abs() < 0.5, "{back:?}");
    let own = seam_figures(&rig, &turned, &turned);
    assert!(own.turn_error_deg.abs() < 0.01 && (own.loop_delta_yaw_deg - 30.0).abs() < 0.5, "{own:?}");
    // Within the limit: 20 degrees per loop is a turn error of 20 that keeps fidelity.
    let gentle = raw_cut(&rig, &turning_walker(&w, 20.0), a, b).unwrap();
    let f = seam_figures_against(&rig, &gentle, &Reference::new(&rig, &raw));
    assert!((f.turn_error_deg - 20.0).abs() < 0.5 && f.turn_error_deg.abs() <= 25.0, "{f:?}");
}

/// A left hand waving (the forearm swinging four and a half times in 2.2 s, so the clip does not
/// loop as it is), the right arm still.
fn left_hand_wave() -> Clip {
    let sk = humanoid(true, true);
    let fps = 30.0;
    let wave = |f: usize| Quat::from_rotation_y(0.8 * (std::f32::consts::TAU * f as f32 / 15.0).sin());
    let raised = |_: usize| Quat::from_rotation_z(1.2);
    clip_of(
        &sk,
        fps,
        66,
        |_| (Vec3::new(0.0, 0.95, 0.0), Quat::IDENTITY),
        &[("LeftForeArm", &wave), ("LeftArm", &raised)],
    )
}

#[test]
fn a_one_handed_wave_keeps_its_laterality_and_loses_it_when_mirrored() {
    let clip = left_hand_wave();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    assert!(rig.hands.is_some());
    let raw = whole(&rig, &clip);
    let own = seam_figures(&rig, &raw, &raw);
    println!("wave: laterality {:?} (raw {:?})", own.laterality, own.laterality_original);
    let original = own.laterality_original.expect("the left hand waves: a one-sided pair");
    assert!(original >= 1.5 && own.laterality_kept(), "{own:?}");
    let mirrored = Piece { clip: mirror(&rig, &clip).unwrap(), next_root: raw.next_root };
    let m = seam_figures_against(&rig, &mirrored, &Reference::new(&rig, &raw));
    println!("mirrored: laterality {:?}", m.laterality);
    let lost = m.laterality.expect("the pair is one-sided in the raw cut");
    assert!(lost < 1.0 / 1.2 && !m.laterality_kept() && !m.keeps_fidelity(), "{m:?}");
    // Both hands waving alike: no pair is one-sided, nothing to keep.
    let sk = clip.skeleton_arc().clone();
    let wave = |f: usize| Quat::from_rotation_y(0.8 * (std::f32::consts::TAU * f as f32 / 15.0).sin());
    let both = clip_of(
        &sk,
        30.0,
        60,
        |_| (Vec3::new(0.0, 0.95, 0.0), Quat::IDENTITY),
        &[("LeftForeArm", &wave), ("RightForeArm", &wave)],
    );
    let f = seam_figures(&rig, &whole(&rig, &both), &whole(&rig, &both));
    assert!(f.laterality.is_none() && f.laterality_original.is_none(), "{f:?}");
}

#[test]
fn auto_never_mirrors_a_one_handed_wave_and_says_why() {
    let clip = left_hand_wave();
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    let r = c.run(&CyclifyOptions::default()).unwrap();
    assert!(r.category.one_sided.is_some() && r.category.best() == Method::Reverse, "{:?}", r.category);
    assert_ne!(r.method, Method::Mirror);
    assert!(
        r.reason.contains("mirror not used: ") && r.reason.contains("one-sided motion (laterality"),
        "{}",
        r.reason
    );
    assert!(r.after.laterality_kept(), "{:?}", r.after);
}

#[test]
fn pose_deviation_is_blind_to_phase_and_sees_poses_the_take_never_held() {
    let w = Walker { fps: 30.0, frames: 150, ..Walker::default() };
    let clip = w.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let (a, b) = (w.strikes()[0].0, w.strikes()[2].0);
    let raw = raw_cut(&rig, &clip, a, b).unwrap();
    let take = Arc::new(Take::new(&features(&rig, &clip)));
    let reach = Reach::of_features(&rig, &features(&rig, &raw.clip));
    let reference = Reference::with_take(&rig, &raw, take.clone(), 0, MotionClass::Gait, reach);
    // Loop frames fall between the take's frames: the nearest pose is at most half a frame's
    // change away (mean joint distance is at most the root mean square).
    let between = 100.0 * 0.5 * take.step_p99;
    // The same loop started a quarter period later, and played slower (the same poses over a
    // longer period).
    let later = raw_cut(&rig, &clip, a + 0.25 * w.period_secs, b + 0.25 * w.period_secs).unwrap();
    let slow_walker = Walker { period_secs: 1.4, fps: 30.0, frames: 150, ..Walker::default() };
    let slow = raw_cut(&rig, &slow_walker.clip(), slow_walker.strikes()[0].0, slow_walker.strikes()[2].0).unwrap();
    for (name, piece) in [("raw", &raw), ("later", &later), ("slow", &slow)] {
        let f = seam_figures_against(&rig, piece, &reference);
        println!(
            "{name}: pose deviation {:.3}% (half a frame: {between:.3}%), phase deviation {:.3}%",
            f.pose_deviation, f.deviation
        );
        assert!(f.pose_deviation <= between, "{name}: {f:?}");
    }
    assert!(seam_figures_against(&rig, &raw, &reference).deviation < 0.01);
    assert!(seam_figures_against(&rig, &later, &reference).deviation > 3.0, "phase-matched deviation sees the shift");
    // Legs swung twice as far: poses the walker never held.
    let wide = Walker { amplitude: 0.9, fps: 30.0, frames: 150, ..Walker::default() }.clip();
    let f = seam_figures_against(&rig, &raw_cut(&rig, &wide, a, b).unwrap(), &reference);
    println!("wide: pose deviation {:.2}%", f.pose_deviation);
    assert!(f.pose_deviation > 3.0, "{f:?}");
}

#[test]
fn a_clip_that_already_loops_comes_back_unchanged() {
    // Standing still, breathing: the chest rocks on an exact period of the clip.
    let sk = humanoid(true, true);
    let breathe = |f: usize| Quat::from_rotation_x(0.03 * (std::f32::consts::TAU * f as f32 / 60.0).sin());
    let clip = clip_of(&sk, 30.0, 120, |_| (Vec3::new(0.0, 0.95, 0.0), Quat::IDENTITY), &[("Chest", &breathe)]);
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    let r = c.run(&CyclifyOptions::default()).unwrap();
    println!("{}: {}", r.method.name(), r.reason);
    assert_eq!(r.method, Method::Raw, "{}", r.reason);
    assert!(r.reason.contains("the clip is already a loop"), "{}", r.reason);
    assert_eq!(r.result.clip.frame_count(), clip.frame_count());
    for f in 0..clip.frame_count() {
        for j in 0..sk.len() {
            let id = JointId(j);
            assert!(cyclify::math::angle_between(r.result.clip.rotation(f, id), clip.rotation(f, id)) < 1e-5);
        }
        assert!(r.result.clip.translation(f, JointId(0)).distance(clip.translation(f, JointId(0))) < 1e-5);
    }
}

/// Feet held perfectly still (skate 0, as a clean-up leaves them): a loop whose feet move by
/// rounding alone still meets the foot-skate bar, and the seam score stays finite.
#[test]
fn feet_held_perfectly_still_leave_an_allowance_for_rounding() {
    let sk = humanoid(true, true);
    let breathe = |f: usize| Quat::from_rotation_x(0.03 * (std::f32::consts::TAU * f as f32 / 60.0).sin());
    let clip = clip_of(&sk, 30.0, 120, |_| (Vec3::new(0.0, 0.95, 0.0), Quat::IDENTITY), &[("Chest", &breathe)]);
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    let mut f = c.run(&CyclifyOptions::default()).unwrap().after;
    f.foot_skate_original = 0.0;
    f.foot_skate = 1e-6;
    assert!(f.meets_seam(), "{f:?}");
    assert!(cyclify::cyclify::seam_score(&f).is_finite());
    f.foot_skate = 10.0 * cyclify::cyclify::FOOT_SKATE_FLOOR;
    assert!(!f.meets_seam(), "{f:?}");
}

#[test]
fn auto_is_never_worse_on_every_figure_than_another_method() {
    for w in [Walker { fps: 30.0, frames: 150, harmonic: 0.3, ..Walker::default() }, Walker::default()] {
        let c = Cyclifier::new(&w.clip(), &EventOptions::default(), None).unwrap();
        let r = c.run(&CyclifyOptions::default()).unwrap();
        for m in r.results.iter().filter_map(|m| m.figures().map(|f| (m.method, f))) {
            let a = &r.after;
            let worse = a.step_ratio > m.1.step_ratio
                && a.accel_ratio > m.1.accel_ratio
                && a.foot_skate > m.1.foot_skate
                && a.deviation > m.1.deviation
                && a.interior_pop > m.1.interior_pop
                && a.pose_deviation > m.1.pose_deviation
                && a.turn_error_deg.abs() > m.1.turn_error_deg.abs();
            assert!(!worse, "auto ({}) is worse than {} on every figure", r.method.name(), m.0.name());
        }
        if r.results.iter().any(|m| m.figures().is_some_and(|f| f.meets_bar())) {
            assert!(r.after.meets_bar(), "{}: {}", r.method.name(), r.reason);
        }
    }
}

fn expect_err<T>(r: Result<T, CyclifyError>) -> CyclifyError {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

#[test]
fn a_clip_of_fewer_frames_than_a_loop_needs_is_refused() {
    for frames in [1, 2, 3, cyclify::cyclify::MIN_LOOP_FRAMES - 1] {
        let clip = Walker { frames, ..Walker::default() }.clip();
        let e = expect_err(Cyclifier::new(&clip, &EventOptions::default(), None));
        assert!(matches!(e, CyclifyError::TooShort { .. }), "{frames} frames: {e}");
        assert!(e.to_string().contains(&format!("the clip has {frames}")), "{e}");
    }
}

#[test]
fn key_events_whose_cycle_spans_a_few_frames_are_refused() {
    let clip = Walker { frames: 120, ..Walker::default() }.clip();
    let dt = clip.frame_time_secs();
    let ev = |k: usize, kind, side| KeyEvent {
        kind,
        side: Some(side),
        t_secs: 1.0 + k as f64 * 0.5 * dt,
        is_max: kind == EventKind::Strike,
    };
    let events = vec![
        ev(0, EventKind::Strike, Side::Left),
        ev(1, EventKind::MidSwing, Side::Right),
        ev(2, EventKind::Strike, Side::Right),
        ev(3, EventKind::MidSwing, Side::Left),
        ev(4, EventKind::Strike, Side::Left),
    ];
    let c = Cyclifier::new(&clip, &EventOptions::default(), Some(events)).unwrap();
    let e = expect_err(c.run(&CyclifyOptions::default()));
    assert!(matches!(e, CyclifyError::CycleTooShort { .. }), "{e}");
    assert!(e.to_string().contains("spans 2.0 frames"), "{e}");
    // A span by hand of two frames: refused as well.
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    let span = CycleChoice::Span { start_secs: 1.0, end_secs: 1.0 + 2.0 * dt };
    assert!(c.run(&CyclifyOptions { cycle: span, ..CyclifyOptions::default() }).is_err());
}

#[test]
fn a_neighbour_fraction_that_is_not_a_fraction_of_the_cycle_is_refused() {
    let c =
        Cyclifier::new(&Walker { frames: 150, ..Walker::default() }.clip(), &EventOptions::default(), None).unwrap();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.1, 0.0, 0.6] {
        let e = expect_err(c.run(&CyclifyOptions { neighbour_fraction: bad, ..CyclifyOptions::default() }));
        assert!(matches!(e, CyclifyError::BadNeighbourFraction(_)), "{bad}: {e}");
    }
    for good in [0.05, 0.2, 0.5] {
        assert!(c.run(&CyclifyOptions { neighbour_fraction: good, ..CyclifyOptions::default() }).is_ok(), "{good}");
    }
}

#[test]
fn a_skeleton_without_legs_says_so_instead_of_taking_the_arms_for_legs() {
    let sk = humanoid(false, true);
    let wave = |f: usize| Quat::from_rotation_y(0.5 * (f as f32 * 0.3).sin());
    let clip = clip_of(&sk, 30.0, 60, |_| (Vec3::new(0.0, 1.2, 0.0), Quat::IDENTITY), &[("LeftForeArm", &wave)]);
    let e = expect_err(Cyclifier::new(&clip, &EventOptions::default(), None));
    assert!(matches!(e, CyclifyError::Body(BodyError::NoFeet)), "{e}");
    assert!(e.to_string().contains("the skeleton has no legs"), "{e}");
    // The same skeleton with legs has its feet found by name.
    assert!(
        Rig::new(&clip_of(&humanoid(true, true), 30.0, 10, |_| (Vec3::Y, Quat::IDENTITY), &[]), &FootChoice::Auto)
            .is_ok()
    );
}

/// The bundled walk swings one hand more than the other: its legs make it mirror material, the
/// mirrored loop is measured, and it evens the hands out, so `auto` never keeps it, not even
/// as the least bad of loops that all pop.
#[test]
fn a_walk_with_a_busier_hand_is_never_looped_by_mirroring() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/131_01.bvh");
    let clip = cyclify::io::read_clip(&path).unwrap().clip;
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    let r = c.run(&CyclifyOptions::default()).unwrap();
    assert!(r.category.gait && r.category.one_sided.is_some(), "{:?}", r.category);
    assert_eq!(r.category.best(), Method::Mirror, "{:?}", r.category);
    let mirror = r.results.iter().find(|m| m.method == Method::Mirror).and_then(|m| m.figures()).unwrap();
    assert!(!mirror.laterality_kept(), "{mirror:?}");
    assert_ne!(r.method, Method::Mirror);
    let mut popping = r.results.clone();
    for m in &mut popping {
        if let (Ok((_, f)), false) = (&mut m.outcome, m.method == Method::Mirror) {
            f.interior_pop = 2.4;
        }
    }
    let (picked, why) = cyclify::cyclify::choose(&popping, &r.category).unwrap();
    assert_ne!(picked, Method::Mirror, "{why}");
    assert!(why.contains("no method keeps fidelity"), "{why}");
}
