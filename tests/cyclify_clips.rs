//! The quality bar of the cyclification core on the shared clips.

mod common;

use cyclify::cyclify::{
    CycleChoice, Cyclifier, CyclifyOptions, Method, MotionClass, Rig, RootBlend, RootMode, WeightCurve, features,
    mirrored, seam_figures, stream,
};
use cyclify::events::EventOptions;
use cyclify::kinematics::forward_kinematics;

fn load(rel: &str) -> cyclify::model::Clip {
    cyclify::io::read_clip(&common::shared_clips().join(rel)).unwrap().clip
}

/// Walks, runs, dashes, walk-backs, side-steps and walking turns: the gait clips of
/// `common::GAIT_CLIPS` and those of `bandai-namco/sample/` by the motion kind in their name
/// (`dataset-N_KIND_STYLE_TAKE.bvh`).
fn is_gait_clip(rel: &str) -> bool {
    common::is_gait_clip(rel)
}

/// What a stream of three loops shows when read as plain joint positions: the largest
/// frame-to-frame change of the joints relative to the root joint (root mean square over the
/// body) over the 99th percentile of the same in the take, and the heading change of the hip
/// axis over each repetition. Nothing of the seam figures is used.
struct StreamCheck {
    pop: f32,
    turns_deg: Vec<f32>,
}

fn hip_heading(rig: &Rig, poses: &cyclify::kinematics::ModelPoses, f: usize) -> f32 {
    let (l, r) = rig.body.hips;
    let axis = rig.ground(poses.position(f, l) - poses.position(f, r));
    let side = rig.up.cross(rig.reference_forward);
    axis.dot(side).atan2(axis.dot(rig.reference_forward))
}

fn relative_steps(rig: &Rig, poses: &cyclify::kinematics::ModelPoses, frames: std::ops::Range<usize>) -> Vec<f32> {
    let rel = |f: usize| -> Vec<glam::Vec3> {
        let root = poses.position(f, rig.root);
        rig.body_joints.iter().map(|j| (poses.position(f, *j) - root) / rig.body.height).collect()
    };
    frames
        .clone()
        .skip(1)
        .map(|f| {
            let (a, b) = (rel(f - 1), rel(f));
            (a.iter().zip(&b).map(|(x, y)| x.distance_squared(*y)).sum::<f32>() / a.len() as f32).sqrt()
        })
        .collect()
}

fn check_stream(c: &Cyclifier, loop_piece: &cyclify::cyclify::Piece) -> StreamCheck {
    let n = loop_piece.clip.frame_count();
    let s = stream(&c.rig, loop_piece, 3, RootMode::Travel).unwrap();
    let poses = forward_kinematics(&s);
    let take = forward_kinematics(&c.clip);
    let dt = c.clip.frame_time_secs();
    let first = (c.data.0 / dt).ceil() as usize;
    let last = ((c.data.1 / dt).floor() as usize).min(c.clip.frame_count() - 1);
    let take_last = c.junction.map_or(last, |j| ((j / dt).round() as usize).saturating_sub(1).min(last));
    let p99 = cyclify::math::percentile(&relative_steps(&c.rig, &take, first..take_last + 1), 0.99).max(1e-9);
    let largest = relative_steps(&c.rig, &poses, 0..3 * n).into_iter().fold(0.0, f32::max);
    let turn = |from: usize, to: usize| {
        cyclify::cyclify::wrap_angle(hip_heading(&c.rig, &poses, to) - hip_heading(&c.rig, &poses, from)).to_degrees()
    };
    StreamCheck { pop: largest / p99, turns_deg: vec![turn(0, n), turn(n, 2 * n)] }
}

/// One clip's outcome: its table line, whether it meets the whole bar (loop and stream), whether
/// its loop is judged as gait, and what it misses.
type ClipOutcome = (String, bool, bool, String);

/// The standard of the fidelity work: on every shared clip, default settings, `auto`'s loop
/// meets the whole bar (fidelity, seam and foot skate), and so does a stream of three loops
/// read back as plain joint positions: no pop at any seam, every repetition turning like the
/// raw cut. At least 95% of the clips, and every gait clip.
#[test]
fn auto_meets_the_whole_bar_on_the_shared_clips_in_a_loop_and_in_a_stream() {
    use rayon::prelude::*;
    let dir = common::shared_clips();
    let files = common::all_shared_clips();
    let rows: Vec<(String, Result<ClipOutcome, String>)> = files
        .par_iter()
        .map(|path| {
            let rel = path.strip_prefix(&dir).unwrap().to_string_lossy().replace('\\', "/");
            let result = (|| -> Result<ClipOutcome, String> {
                let clip = cyclify::io::read_clip(path).map_err(|e| e.to_string())?.clip;
                let c = Cyclifier::new(&clip, &EventOptions::default(), None).map_err(|e| e.to_string())?;
                let r = c.run(&CyclifyOptions::default()).map_err(|e| e.to_string())?;
                let f = &r.after;
                let st = check_stream(&c, &r.result);
                let raw_turn = f.loop_delta_yaw_deg - f.turn_error_deg;
                let stream_ok = st.pop <= cyclify::cyclify::INTERIOR_POP_LIMIT
                    && st.turns_deg.iter().all(|t| {
                        cyclify::cyclify::wrap_angle((t - raw_turn).to_radians()).to_degrees().abs()
                            <= cyclify::cyclify::TURN_ERROR_LIMIT_DEG
                    });
                let mut why = f.misses();
                if !stream_ok {
                    why.push(format!("stream: pop {:.2}, turns {:?} against {raw_turn:.1}", st.pop, st.turns_deg));
                }
                let line = format!(
                    "{} | pop {:.2} | turn {:+.1} | lat {} | posedev {:.2}% | step {:.2} | accel {:.2} | skate {:.3}/{:.3} | stream pop {:.2}",
                    r.method.name(),
                    f.interior_pop,
                    f.turn_error_deg,
                    f.laterality.map_or("-".to_string(), |l| format!("{l:.1}")),
                    f.pose_deviation,
                    f.step_ratio,
                    f.accel_ratio,
                    f.foot_skate,
                    f.foot_skate_original,
                    st.pop
                );
                Ok((line, f.meets_bar() && stream_ok, f.class == MotionClass::Gait, why.join(", ")))
            })();
            (rel, result)
        })
        .collect();
    let mut misses = Vec::new();
    let mut gait_misses = Vec::new();
    let mut met = 0;
    for (rel, row) in &rows {
        match row {
            Ok((line, ok, gait_class, why)) => {
                println!("{rel} | {line} | {}", if *ok { "meets".to_string() } else { format!("misses: {why}") });
                met += *ok as usize;
                if !ok {
                    misses.push(format!("{rel}: {why}"));
                }
                if is_gait_clip(rel) && !(*ok && *gait_class) {
                    gait_misses.push(format!("{rel}: gait class {gait_class}, {why}"));
                }
            }
            Err(e) => {
                println!("{rel} | error: {e}");
                misses.push(format!("{rel}: {e}"));
                if is_gait_clip(rel) {
                    gait_misses.push(format!("{rel}: {e}"));
                }
            }
        }
    }
    let needed = (0.95 * rows.len() as f64).ceil() as usize;
    println!("{met} of {} clips meet the whole bar (needed {needed}); misses:\n{}", rows.len(), misses.join("\n"));
    assert!(gait_misses.is_empty(), "gait clips below the gait bar:\n{}", gait_misses.join("\n"));
    assert!(met >= needed, "{met} of {} clips meet the bar, fewer than 95%:\n{}", rows.len(), misses.join("\n"));
    assert_eq!(rows.iter().filter(|(rel, _)| is_gait_clip(rel)).count(), 70, "the gait clips of the shared set");
}

/// How far (degrees) a cycle's direction of travel turns from the body's facing: about 0 for a
/// walk or run, 180 for a walk-back, 90 for a pure side-step; `None` for a cycle that travels
/// less than a tenth of body height.
fn travel_off_facing_deg(c: &Cyclifier, cycle: &cyclify::cyclify::CycleEvents) -> Option<f32> {
    let piece = cyclify::cyclify::Piece::cut(&c.rig, &c.clip, cycle.start(), cycle.end()).unwrap();
    let (start, end) = (piece.root(&c.rig, 0), piece.next_root);
    let travel = end.ground - start.ground;
    let facing = c.rig.yaw_rotation(0.5 * (start.yaw + end.yaw)) * c.rig.reference_forward;
    (travel.length() >= 0.1 * c.rig.body.height)
        .then(|| travel.normalize().dot(facing).clamp(-1.0, 1.0).acos().to_degrees())
}

/// The category scores on the most typical cycle of every shared clip: every gait clip (walks,
/// runs, dashes, walk-backs, walking turns) whose body faces along its travel (or straight
/// back, within 30 degrees) is closer to its mirror image than to its reversal and gets the
/// mirrored technique's category; every one-handed raise or wave is closer to its reversal,
/// found one-sided, and never gets it; kicks and punches neither. Side walks turned further
/// from their travel are not mirror images of themselves and are left to the scores.
#[test]
fn category_scores_call_gait_mirror_material_and_one_handed_actions_not() {
    use rayon::prelude::*;
    let dir = common::shared_clips();
    let wrong: Vec<String> = common::all_shared_clips()
        .par_iter()
        .filter_map(|path| {
            let rel = path.strip_prefix(&dir).unwrap().to_string_lossy().replace('\\', "/");
            let clip = cyclify::io::read_clip(path).unwrap().clip;
            let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
            let (_, _, cycle) = c.cycle(&CycleChoice::Auto).unwrap();
            let k = c.category(&cycle).unwrap();
            let one_handed = rel.contains("-left-hand") || rel.contains("-right-hand");
            let strikes = rel.contains("kick") || rel.contains("punch");
            let off = travel_off_facing_deg(&c, &cycle);
            let sideways = off.is_some_and(|a| a > 30.0 && a < 150.0);
            println!("{rel}: travel {off:?} degrees off facing, {k:?}");
            let ok = if is_gait_clip(&rel) {
                sideways || k.gait && k.mirror <= k.reverse && k.best() == Method::Mirror
            } else if one_handed {
                k.reverse < k.mirror && k.one_sided.is_some() && k.best() == Method::Reverse
            } else {
                !strikes || k.best() == Method::Reverse
            };
            (!ok).then(|| format!("{rel}: {k:?}"))
        })
        .collect();
    assert!(wrong.is_empty(), "category scores that contradict the motion:\n{}", wrong.join("\n"));
}

/// A standing bow (legs nearly straight, feet still in the capture): with its feet locked, the
/// rest method's loop holds them where they stand, the seam included (the hip turns a leg by
/// well under a milliradian to do it).
#[test]
fn locked_feet_of_a_standing_bow_do_not_slide() {
    let clip = load("bandai-namco/dataset-1/dataset-1_bow_normal_001.bvh");
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    let options =
        CyclifyOptions { method: Method::Rest, foot_lock: cyclify::cyclify::FootLock::On, ..CyclifyOptions::default() };
    let r = c.run(&options).unwrap();
    println!("skate {} (original {})", r.after.foot_skate, r.after.foot_skate_original);
    assert!(r.after.foot_skate < 0.05 * r.after.foot_skate_original, "{:?}", r.after);
}

/// The feet of auto's walks ease onto their pins: where the foot lock plants them, no kink
/// inside the loop (these loops had interior accelerations of 3.9 to 7.7 times the take's 99th
/// percentile when a 3-frame ramp stopped the feet dead), and where it would kink a loop
/// (xia angry_13: 2.7 locked, 1.6 unlocked) the feet are left as blended.
#[test]
fn auto_walks_have_no_kink_where_the_feet_are_planted() {
    use cyclify::cyclify::{FootLock, LOCK_INTERIOR_ACCEL_LIMIT};
    for (rel, planted) in [
        ("cmu-bvh11/131_01.bvh", true),
        ("cmu-bvh11/131_03.bvh", true),
        ("deep-motion-editing/xia_test/old_13_000.bvh", true),
        ("deep-motion-editing/xia_test/angry_13_000.bvh", false),
    ] {
        let clip = load(rel);
        let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
        let r = c.run(&CyclifyOptions::default()).unwrap();
        let off = CyclifyOptions { method: r.method, foot_lock: FootLock::Off, ..CyclifyOptions::default() };
        let unlocked = c.run(&off).unwrap().after;
        let f = &r.after;
        println!(
            "{rel}: {} interior accel {:.2} (unlocked {:.2}), skate {:.3} (unlocked {:.3}, capture {:.3})",
            r.method.name(),
            f.interior_accel,
            unlocked.interior_accel,
            f.foot_skate,
            unlocked.foot_skate,
            f.foot_skate_original
        );
        assert!(f.meets_bar(), "{rel}: {f:?}");
        assert!(f.interior_accel <= LOCK_INTERIOR_ACCEL_LIMIT.max(unlocked.interior_accel), "{rel}: {f:?}");
        if planted {
            assert!(f.interior_accel <= LOCK_INTERIOR_ACCEL_LIMIT, "{rel}: {f:?}");
            assert!(f.foot_skate < 0.8 * unlocked.foot_skate.min(f.foot_skate_original), "{rel}: {f:?}");
        }
    }
}

/// The loops that popped or spun: measured as plain joint positions in a stream, no repetition
/// pops or turns more than the raw cut. The guided technique popped where its neighbour data
/// reached across the seam of a clip taken as a loop, or across travel carried by a moving
/// `joint_Root`; the kick spun because the blend did not keep the turn of the part it replaced.
/// (On the jump and the punch, whose cycles are not repeated in their takes, guided blends
/// unlike poses and is ruled out by its figures; `auto` loops them whole.)
#[test]
fn the_clips_that_popped_or_spun_no_longer_do() {
    let all = [Method::Auto, Method::Guided, Method::Reverse];
    for (rel, methods) in [
        ("deep-motion-editing/xia_test/angry_13_000.bvh", &all[..]),
        ("bandai-namco/dataset-1/dataset-1_walk-back_normal_001.bvh", &all[..]),
        ("bandai-namco/dataset-1/dataset-1_run_normal_001.bvh", &all[..]),
        ("bandai-namco/dataset-1/dataset-1_kick_normal_001.bvh", &all[..]),
        ("animation-toolkit/mixamo/jump.bvh", &all[..1]),
        ("deep-motion-editing/xia_test/depressed_18_000.bvh", &all[..1]),
    ] {
        let clip = load(rel);
        let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
        for &method in methods {
            let r = c.run(&CyclifyOptions { method, ..CyclifyOptions::default() }).unwrap();
            let st = check_stream(&c, &r.result);
            let raw_turn = r.after.loop_delta_yaw_deg - r.after.turn_error_deg;
            println!(
                "{rel} {}: stream pop {:.2}, turns {:?} (raw {raw_turn:.1}), pop {:.2}, turn error {:.1}",
                method.name(),
                st.pop,
                st.turns_deg,
                r.after.interior_pop,
                r.after.turn_error_deg
            );
            assert!(r.after.turn_error_deg.abs() <= 25.0, "{rel} {}: {:?}", method.name(), r.after);
            for t in &st.turns_deg {
                assert!((t - raw_turn).abs() <= 25.0, "{rel} {}: turns {:?}", method.name(), st.turns_deg);
            }
            assert!(st.pop <= 1.6 && r.after.interior_pop <= 1.6, "{rel} {}: stream pop {}", method.name(), st.pop);
        }
    }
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
