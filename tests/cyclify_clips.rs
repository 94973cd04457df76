//! The quality bar of the cyclification core on the shared clips.

mod common;

use cyclify::cyclify::{
    CycleChoice, Cyclifier, CyclifyOptions, Method, RootBlend, WeightCurve, features, mirrored, seam_figures,
};
use cyclify::events::EventOptions;

fn load(rel: &str) -> cyclify::model::Clip {
    cyclify::io::read_clip(&common::shared_clips().join(rel)).unwrap().clip
}

#[test]
fn auto_meets_the_bar_on_gait_clips() {
    let mut failures = Vec::new();
    println!("| clip | method | step | accel | deviation % | skate / original |");
    println!("|---|---|---|---|---|---|");
    for rel in common::GAIT_CLIPS {
        let clip = load(rel);
        let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
        let r = c.run(&CyclifyOptions::default()).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let f = &r.after;
        println!(
            "| {rel} | {} | {:.2} | {:.2} | {:.2} | {:.3} / {:.3} |",
            r.method.name(),
            f.step_ratio,
            f.accel_ratio,
            f.deviation,
            f.foot_skate,
            f.foot_skate_original
        );
        if !f.meets_bar() {
            failures.push(format!("{rel}: {f:?}"));
        }
    }
    assert!(failures.is_empty(), "below the bar:\n{}", failures.join("\n"));
}

#[test]
fn reversed_technique_closes_kicks_punches_waves_bows_and_raises() {
    for rel in [
        "bandai-namco/dataset-1/dataset-1_kick_normal_001.bvh",
        "bandai-namco/dataset-1/dataset-1_punch_normal_001.bvh",
        "bandai-namco/dataset-2/dataset-2_wave-both-hands_youthful_001.bvh",
        "bandai-namco/dataset-1/dataset-1_bow_normal_001.bvh",
        "bandai-namco/dataset-2/dataset-2_raise-up-both-hands_elderly_001.bvh",
    ] {
        let clip = load(rel);
        let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
        let r = c.run(&CyclifyOptions { method: Method::Reverse, ..CyclifyOptions::default() }).unwrap();
        println!("{rel}: raw {:.2} -> reverse {:.2}", r.before.step_ratio, r.after.step_ratio);
        assert!(r.after.step_ratio <= 1.5, "{rel}: {:?}", r.after);
    }
}

#[test]
fn the_t_pose_frame_never_enters_the_loop() {
    let clip = load("deep-motion-editing/example.bvh");
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    assert!(c.data.0 > 0.0, "frame 0 (a T-pose) is not recognised as broken");
    let tpose = clip.pose(0);
    for method in [Method::Auto, Method::Guided, Method::Mirror, Method::Crossfade, Method::Raw] {
        let r = c.run(&CyclifyOptions { method, ..CyclifyOptions::default() }).unwrap();
        let arm = clip.skeleton().find("LeftArm").unwrap();
        for k in 0..r.result.clip.frame_count() {
            let q = r.result.clip.rotation(k, arm);
            let d = cyclify::math::angle_between(q, tpose.rotations[arm.0]);
            assert!(d > 0.2, "{}: frame {k} of the loop holds the T-pose arm", method.name());
        }
    }
}

#[test]
fn mirrored_technique_repairs_frames_damaged_near_the_cycle_boundary() {
    let clean = load("bandai-namco/dataset-1/dataset-1_walk_normal_001.bvh");
    let c = Cyclifier::new(&clean, &EventOptions::default(), None).unwrap();
    let (_, _, cycle) = c.cycle(&CycleChoice::Auto).unwrap();
    // Throw the upper body and arms about on the three frames from the cycle's start.
    let dt = clean.frame_time_secs();
    let first = (cycle.start() / dt).ceil() as usize;
    let sk = clean.skeleton_arc().clone();
    let mut poses: Vec<_> = (0..clean.frame_count()).map(|f| clean.pose(f)).collect();
    for pose in poses.iter_mut().skip(first).take(3) {
        for name in ["Spine", "Chest", "UpperArm_L", "LowerArm_R", "Head"] {
            let j = sk.find(name).unwrap();
            pose.rotations[j.0] = glam::Quat::from_rotation_x(1.2) * pose.rotations[j.0];
        }
    }
    let damaged = cyclify::model::Clip::from_poses(sk, dt, &poses).unwrap();
    let loop_clean = mirrored(&c.rig, &clean, &cycle, WeightCurve::Smoothstep).unwrap();
    let loop_damaged = mirrored(&c.rig, &damaged, &cycle, WeightCurve::Smoothstep).unwrap();
    let raw_damaged = cyclify::cyclify::raw_cut(&c.rig, &damaged, cycle.start(), cycle.end()).unwrap();
    let (fc, fd, fr) =
        (features(&c.rig, &loop_clean.clip), features(&c.rig, &loop_damaged.clip), features(&c.rig, &raw_damaged.clip));
    let worst = |a: &Vec<Vec<glam::Vec3>>, b: &Vec<Vec<glam::Vec3>>| {
        a.iter()
            .zip(b)
            .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p.distance(*q)).sum::<f32>() / x.len() as f32)
            .fold(0f32, f32::max)
    };
    let repaired = 100.0 * worst(&fc, &fd);
    let unrepaired = 100.0 * worst(&fc, &fr);
    println!(
        "worst frame, mean joint distance from the clean loop: mirrored {repaired:.2}% of height, raw cut {unrepaired:.2}%"
    );
    assert!(repaired <= 3.0, "the damaged loop is {repaired}% of body height from the clean one");
    assert!(unrepaired > 3.0, "the damage is too small to test anything ({unrepaired}%)");
    // The raw cut of the damaged cycle pops; the mirrored loop does not.
    let raw_figures = seam_figures(&c.rig, &raw_damaged, &raw_damaged);
    let mirrored_figures = seam_figures(&c.rig, &loop_damaged, &raw_damaged);
    println!("damaged cycle: raw step {:.2}, mirrored step {:.2}", raw_figures.step_ratio, mirrored_figures.step_ratio);
    assert!((3.0..=25.0).contains(&raw_figures.step_ratio), "raw cut of the damaged cycle: {raw_figures:?}");
    assert!(mirrored_figures.step_ratio <= 1.3, "mirrored loop of the damaged cycle: {mirrored_figures:?}");
    let _ = RootBlend::Blend;
}

/// In the Bandai kick take the feet part widest at the kick (6.45 s); the steps before and
/// after are smaller. The kick is the cycle chosen, and the reversed technique closes it.
#[test]
fn the_kick_itself_is_the_cycle_chosen_in_a_kick_take() {
    let clip = load("bandai-namco/dataset-1/dataset-1_kick_normal_001.bvh");
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    let r = c.run(&CyclifyOptions { method: Method::Reverse, ..CyclifyOptions::default() }).unwrap();
    let (a, b) = (r.cycle.start(), r.cycle.end());
    assert!(a < 6.45 && b > 6.45, "cycle {a}..{b}");
    let widest = r.candidates.iter().map(|c| c.spread).fold(f32::MIN, f32::max);
    assert_eq!(r.candidates[r.chosen.unwrap()].spread, widest);
    assert!(r.after.step_ratio <= 1.5);
}

/// The raw cut of the cycle `auto` loops pops: between 3 and 25 times a frame's pose change on
/// the 120 fps gait captures that are not loops already. (The step ratio of a fixed seam jump
/// scales with the frame rate: the 30 fps Bandai and Mixamo captures score 0.4 to 1.9, one to
/// two of their longer frame steps, and the three CMU-style loops were made to loop.)
#[test]
fn raw_cuts_of_120_fps_captures_score_between_3_and_25() {
    let mut checked = 0;
    for rel in common::GAIT_CLIPS.iter().filter(|rel| !rel.contains("_LOOP")) {
        let clip = load(rel);
        if (clip.frame_time_secs() - 1.0 / 120.0).abs() > 1e-6 {
            continue;
        }
        checked += 1;
        let r = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap().run(&CyclifyOptions::default()).unwrap();
        println!("{rel}: raw {:.2} -> {} {:.2}", r.before.step_ratio, r.method.name(), r.after.step_ratio);
        assert!((3.0..=25.0).contains(&r.before.step_ratio), "{rel}: raw step ratio {}", r.before.step_ratio);
    }
    // Nikki x3, CMU 131_01, the deep-motion-editing walk and four Xia walks, the pymo walk.
    assert_eq!(checked, 10);
}
