//! Cyclification on the procedural walker, whose cycle is known exactly.

mod common;

use common::Walker;
use cyclify::cyclify::{
    CycleEvents, Cyclifier, CyclifyOptions, Method, Neighbours, Rig, RootBlend, RootMode, WeightCurve, guided,
    mirrored, raw_cut, reversed, seam_figures, stream,
};
use cyclify::kinematics::FootChoice;

#[test]
fn raw_cut_of_an_exact_period_already_loops() {
    let w = Walker { fps: 30.0, frames: 120, ..Walker::default() };
    let clip = w.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let (a, b) = (w.strikes()[0].0, w.strikes()[2].0);
    let raw = raw_cut(&rig, &clip, a, b).unwrap();
    let f = seam_figures(&rig, &raw, &raw);
    println!("{f:?}");
    assert!(f.step_ratio < 1.3, "{f:?}");
    assert!(f.accel_ratio < 1.5, "{f:?}");
}

#[test]
fn baselines_close_a_seam_that_a_raw_cut_leaves_open() {
    let w = Walker { fps: 30.0, frames: 120, ..Walker::default() };
    let clip = w.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    // A cut a quarter period too long: the raw seam jumps.
    let (a, b) = (w.strikes()[0].0, w.strikes()[2].0 + 0.25 * w.period_secs);
    let raw = raw_cut(&rig, &clip, a, b).unwrap();
    let fr = seam_figures(&rig, &raw, &raw);
    for (name, piece) in [
        ("offset", cyclify::cyclify::offset_linear(&rig, &clip, a, b).unwrap()),
        ("inertialize", cyclify::cyclify::inertialize(&rig, &clip, a, b).unwrap()),
        (
            "crossfade",
            cyclify::cyclify::crossfade(&rig, &clip, a, b, 0.2, (0.0, clip.duration_secs() - clip.frame_time_secs()))
                .unwrap(),
        ),
    ] {
        let f = seam_figures(&rig, &piece, &raw);
        println!("{name}: raw {:.2} -> {:.2}", fr.step_ratio, f.step_ratio);
        assert!(f.step_ratio < 0.5 * fr.step_ratio, "{name}: {fr:?} -> {f:?}");
    }
}

/// The walker's exact cycle with its five key events.
fn walker_cycle(w: &Walker) -> CycleEvents {
    let s = w.strikes();
    let (a, b) = (s[0].0, s[2].0);
    CycleEvents::new(vec![a, a + 0.25 * w.period_secs, s[1].0, s[1].0 + 0.25 * w.period_secs, b]).unwrap()
}

fn raw_delta(rig: &Rig, raw: &cyclify::cyclify::Piece) -> f32 {
    seam_figures(rig, raw, raw).loop_delta_distance
}

#[test]
fn every_technique_loops_the_walker_and_stays_on_it() {
    let w = Walker { fps: 30.0, frames: 150, ..Walker::default() };
    let clip = w.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let cycle = walker_cycle(&w);
    let raw = raw_cut(&rig, &clip, cycle.start(), cycle.end()).unwrap();
    let data = (0.0, clip.duration_secs() - clip.frame_time_secs());
    // Every strike and mid-swing: the following cycle's events line up with the cycle's.
    let events: Vec<f64> =
        (0..).map(|k| w.strikes()[0].0 + k as f64 * 0.25 * w.period_secs).take_while(|t| *t < data.1).collect();
    let with_events = Neighbours { data, events: &events };
    for (name, piece) in [
        ("mirror", mirrored(&rig, &clip, &cycle, WeightCurve::Smoothstep).unwrap()),
        (
            "guided",
            guided(&rig, &clip, &cycle, 0.2, WeightCurve::Smoothstep, false, &Neighbours { data, events: &[] })
                .unwrap(),
        ),
        ("guided-following", guided(&rig, &clip, &cycle, 0.2, WeightCurve::Cosine, true, &with_events).unwrap()),
        ("reverse", reversed(&rig, &clip, &cycle, WeightCurve::Linear, RootBlend::Blend).unwrap()),
    ] {
        let f = seam_figures(&rig, &piece, &raw);
        println!("{name}: {f:?}");
        assert!(f.step_ratio <= 1.3 && f.accel_ratio <= 1.5, "{name}: {f:?}");
        // The walker is symmetric and periodic: mirroring and neighbours change nothing.
        if name != "reverse" {
            assert!(f.deviation < 0.5, "{name}: {f:?}");
            assert!((f.loop_delta_distance - raw_delta(&rig, &raw)).abs() < 0.02, "{name}: {f:?}");
        }
        assert!((piece.clip.frame_count() as i64 - raw.clip.frame_count() as i64).abs() <= 1, "{name}");
    }
}

#[test]
fn streams_carry_the_root_on_and_in_place_removes_travel() {
    let w = Walker { fps: 30.0, frames: 150, ..Walker::default() };
    let clip = w.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let cycle = walker_cycle(&w);
    let piece = mirrored(&rig, &clip, &cycle, WeightCurve::Smoothstep).unwrap();
    let n = piece.clip.frame_count();
    let travel = stream(&rig, &piece, 4, RootMode::Travel).unwrap();
    assert_eq!(travel.frame_count(), 4 * n);
    let root = rig.root;
    let z = |c: &cyclify::model::Clip, f: usize| c.translation(f, root).z;
    // One loop moves the walker by speed * period; three loops on, three times that.
    let per_loop = w.speed * w.period_secs as f32;
    let moved = z(&travel, 3 * n) - z(&travel, 0);
    assert!((moved - 3.0 * per_loop).abs() < 0.02 * per_loop, "moved {moved}, expected {}", 3.0 * per_loop);
    // No pop at any seam: the root's step across a seam matches its step inside.
    let step = |f: usize| z(&travel, f + 1) - z(&travel, f);
    for s in 1..4 {
        assert!((step(s * n - 1) - step(s * n - 2)).abs() < 0.05 * step(s * n - 2).abs(), "seam {s}");
    }
    let in_place = stream(&rig, &piece, 3, RootMode::InPlace).unwrap();
    let (lo, hi) = (0..in_place.frame_count())
        .map(|f| z(&in_place, f))
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    assert!(hi - lo < 0.1 * per_loop, "in place still travels {lo}..{hi}");
}

#[test]
fn auto_keeps_a_loop_within_the_bar_and_reports_every_method() {
    // An uneven swing: left-right symmetric but not the same played backwards.
    let w = Walker { fps: 30.0, frames: 150, harmonic: 0.3, ..Walker::default() };
    let clip = w.clip();
    let c = Cyclifier::new(&clip, &cyclify::events::EventOptions::default(), None).unwrap();
    let r = c.run(&CyclifyOptions::default()).unwrap();
    println!("auto: {}: {}", r.method.name(), r.reason);
    assert_ne!(r.method, Method::Auto);
    assert!(r.after.meets_bar(), "{}: {:?}", r.reason, r.after);
    assert_eq!(r.results.len(), Method::ALL.len());
    assert!(r.category.mirror < r.category.reverse, "a walk is mirror material: {:?}", r.category);
    // The walker's feet slide by construction, so the foot lock moves its legs a little.
    assert!(r.after.step_ratio <= 1.3 && r.after.deviation <= 3.0, "{:?}", r.after);
}

/// A loop exported with its closing frame (the last frame repeats the first): the repeated
/// frame is not played twice, so the loop lasts exactly one period.
#[test]
fn a_repeated_closing_frame_is_not_looped_twice() {
    let w = Walker { fps: 30.0, frames: 31, period_secs: 1.0, ..Walker::default() };
    let clip = w.clip();
    let c = Cyclifier::new(&clip, &cyclify::events::EventOptions::default(), None).unwrap();
    for method in [Method::Raw, Method::Auto] {
        let r = c.run(&CyclifyOptions { method, ..CyclifyOptions::default() }).unwrap();
        let duration = r.cycle.end() - r.cycle.start();
        assert!((duration - 1.0).abs() < 0.5 / 30.0, "{method:?}: cycle {duration} s");
        assert_eq!(r.result.clip.frame_count(), 30, "{method:?}");
        assert!(r.after.step_ratio < 1.3, "{method:?}: {:?}", r.after);
    }
}

/// A figure standing still, its left foot planted from 0.4 s to 3.6 s (lifted before and
/// after); the loop made from it has that foot sliding 6 cm sideways while planted (as a blend
/// can leave it: the thigh turning about the forward axis). The foot lock holds the foot where
/// the capture planted it (its `foot_lock_offset` near zero), where a lock that holds it where
/// the loop has it mid-contact leaves it 3 cm from the capture's plant.
#[test]
fn the_foot_lock_holds_a_planted_foot_where_the_capture_planted_it() {
    use cyclify::cyclify::{Anchor, Piece, lock_feet, lock_feet_to};
    use cyclify::kinematics::forward_kinematics;
    use glam::{Quat, Vec3};
    let w = Walker { frames: 120, ..Walker::default() };
    let dt = 1.0 / w.fps;
    let smooth = |x: f64| {
        let x = x.clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x)
    };
    let standing = |slide_rad: f64| {
        let (mut rotations, mut translations) = (Vec::new(), Vec::new());
        for f in 0..w.frames {
            let t = f as f64 * dt;
            // Lifted (thigh forward, knee bent) in the first and last 0.4 s.
            let lift = (1.0 - smooth(t / 0.4)).max(smooth((t - 3.6) / 0.35)) as f32;
            let slide = (slide_rad * smooth((t - 0.4) / 3.2)) as f32;
            let thigh = Quat::from_rotation_z(slide) * Quat::from_rotation_x(-0.5 * lift);
            rotations.extend_from_slice(&[Quat::IDENTITY, thigh, Quat::from_rotation_x(lift), Quat::IDENTITY]);
            rotations.extend_from_slice(&[Quat::IDENTITY; 5]);
            translations.push(Vec3::new(0.0, 0.95, 0.0));
        }
        cyclify::model::Clip::new(w.skeleton(), dt, rotations, translations).unwrap()
    };
    let (capture_clip, loop_clip) = (standing(0.0), standing(0.067));
    let rig = Rig::with_poses(&capture_clip, &forward_kinematics(&capture_clip), &FootChoice::Auto).unwrap();
    let end = capture_clip.duration_secs();
    let capture = Piece::cut(&rig, &capture_clip, 0.0, end).unwrap();
    let looped = Piece::cut(&rig, &loop_clip, 0.0, end).unwrap();
    let foot = rig.body.feet.left;
    let planted = forward_kinematics(&capture.clip).position(60, foot);
    // The largest ground distance of the left foot from the capture's plant over the frames it
    // is planted (0.6..3.4 s, clear of the eases on and off).
    let off = |p: &Piece| {
        let q = forward_kinematics(&p.clip);
        ((0.6 / dt) as usize..(3.4 / dt) as usize)
            .map(|f| rig.ground(q.position(f, foot) - planted).length())
            .fold(0f32, f32::max)
    };
    assert!(off(&looped) > 0.05, "the loop's foot slides only {:.3} m", off(&looped));
    let held = lock_feet_to(&rig, &looped, &capture, Anchor::World).unwrap();
    assert!(held.pins.left.iter().filter(|w| **w >= 0.5).count() > 60, "the planted foot is not held");
    assert!(off(&held.piece) < 0.003, "held {:.3} m from the capture's plant", off(&held.piece));
    assert!(held.offset < 0.3, "foot_lock_offset {:.2}% for a foot held on the capture's plant", held.offset);
    let at_loops_own = lock_feet(&rig, &looped).unwrap();
    assert!(off(&at_loops_own) > 0.02, "held where the loop has it, it is only {:.3} m off", off(&at_loops_own));
}
