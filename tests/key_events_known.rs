//! Key events on a procedural walker whose strikes are known exactly.

mod common;

use common::Walker;
use cyclify::events::{EventKind, EventOptions, Side, analyse};
use cyclify::kinematics::{FootChoice, forward_kinematics};

fn strikes_of(w: &Walker, opts: &EventOptions) -> Vec<(f64, Side)> {
    let clip = w.clip();
    let poses = forward_kinematics(&clip);
    let a = analyse(&clip, &poses, opts).expect("analyse");
    assert!(a.is_gait, "the walker is gait");
    a.events.iter().filter(|e| e.kind == EventKind::Strike).map(|e| (e.t_secs, e.side.unwrap())).collect()
}

fn assert_strikes_match(w: &Walker, found: &[(f64, Side)]) {
    let truth = w.strikes();
    let half_frame = 0.5 / w.fps;
    // Strikes within the first or last frame cannot be located (no sample beyond them).
    let inner: Vec<_> = truth.iter().filter(|(t, _)| *t > 1.0 / w.fps && *t < (w.frames - 2) as f64 / w.fps).collect();
    assert_eq!(found.len(), inner.len(), "found {found:?}, expected {inner:?}");
    for ((t, side), (tt, ts)) in found.iter().zip(inner) {
        assert!((t - tt).abs() < half_frame, "strike at {t} s, true {tt} s");
        assert_eq!(side, ts, "strike at {t} s");
    }
}

#[test]
fn strikes_within_half_a_frame_and_on_the_right_foot() {
    let w = Walker::default();
    assert_strikes_match(&w, &strikes_of(&w, &EventOptions::default()));
}

#[test]
fn strikes_at_120_fps_and_other_periods() {
    for (period, fps) in [(0.8, 120.0), (1.3, 60.0), (0.7, 24.0)] {
        let w = Walker { period_secs: period, fps, frames: (4.0 * fps) as usize, ..Walker::default() };
        assert_strikes_match(&w, &strikes_of(&w, &EventOptions::default()));
    }
}

#[test]
fn ground_plane_distance_finds_the_same_strikes() {
    let w = Walker::default();
    let opts = EventOptions { distance: cyclify::events::DistanceMode::Ground, ..EventOptions::default() };
    assert_strikes_match(&w, &strikes_of(&w, &opts));
}

#[test]
fn mid_swings_alternate_and_cycles_are_complete() {
    let w = Walker::default();
    let clip = w.clip();
    let poses = forward_kinematics(&clip);
    let a = analyse(&clip, &poses, &EventOptions::default()).unwrap();
    let mids: Vec<_> = a.events.iter().filter(|e| e.kind == EventKind::MidSwing).collect();
    for m in &mids {
        // Mid-swings at k*period/2; the left leg swings forward when its angle falls.
        let k = (m.t_secs / (w.period_secs / 2.0)).round();
        assert!((m.t_secs - k * w.period_secs / 2.0).abs() < 0.5 / w.fps, "mid-swing at {}", m.t_secs);
        let expect = if (k as i64) % 2 == 1 { Side::Left } else { Side::Right };
        assert_eq!(m.side, Some(expect), "mid-swing at {}", m.t_secs);
    }
    // 100 frames at 30 fps = 3.3 s: strikes at 0.275, 0.825, ... 3.025; cycles of five events.
    assert_eq!(a.cycles.len(), w.strikes().len() - 2);
    for c in &a.cycles {
        assert!((c.duration_secs() - w.period_secs).abs() < 1.0 / w.fps);
    }
}

#[test]
fn feet_by_topology_when_names_say_nothing() {
    let w = Walker { names: ["j0", "j1", "j2", "j3", "j4", "j5", "j6", "j7", "j8"], ..Walker::default() };
    let clip = w.clip();
    let poses = forward_kinematics(&clip);
    let a = analyse(&clip, &poses, &EventOptions::default()).unwrap();
    // The toes point forward, so the topology fallback takes their parents (j3, j7).
    assert_eq!(clip.skeleton().joint(a.body.feet.left).name, "j3");
    assert_eq!(clip.skeleton().joint(a.body.feet.right).name, "j7");
    assert_strikes_match(&w, &strikes_of(&w, &EventOptions::default()));
}

#[test]
fn explicit_feet_override_and_its_errors() {
    let w = Walker::default();
    let clip = w.clip();
    let poses = forward_kinematics(&clip);
    let named = |l: &str, r: &str| EventOptions {
        feet: FootChoice::Named { left: l.into(), right: r.into() },
        ..EventOptions::default()
    };
    let a = analyse(&clip, &poses, &named("lefttoebase", "RightToeBase")).unwrap();
    assert_eq!(clip.skeleton().joint(a.body.feet.left).name, "LeftToeBase");
    assert!(analyse(&clip, &poses, &named("Nope", "RightFoot")).is_err());
    assert!(analyse(&clip, &poses, &named("LeftFoot", "LeftFoot")).is_err());
}

#[test]
fn body_measure_of_the_walker() {
    let w = Walker::default();
    let clip = w.clip();
    let poses = forward_kinematics(&clip);
    let a = analyse(&clip, &poses, &EventOptions::default()).unwrap();
    assert_eq!(a.body.up, glam::Vec3::Y);
    // No head: leg chain 0.1 + 0.45 + 0.45 = 1.0 (a mean of both legs), upper body 0.9 of it.
    assert!((a.body.height - 1.9).abs() < 1e-3, "height {}", a.body.height);
}
