//! Four-legged rigs (spec section 8): a procedural walker and trotter whose strikes are known
//! exactly are found as quadrupeds, cut at their hind strikes and looped to a whole stride;
//! mirroring keeps the trot's diagonal pairs; the foot lock and the skate figure see all four
//! feet; a rig without legs is refused through the binary.

mod common;

use common::quad::{Gait, Quadruped};
use cyclify::cyclify::{Cyclifier, CyclifyOptions, Rig, foot_skate, lock_feet, mirror, raw_cut};
use cyclify::events::{EventKind, EventOptions, KeyEvent, Side, analyse};
use cyclify::kinematics::{FootChoice, forward_kinematics};
use cyclify::model::JointId;
use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cyclify-quadruped-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn strikes(events: &[KeyEvent]) -> Vec<(f64, Side)> {
    events.iter().filter(|e| e.kind == EventKind::Strike).filter_map(|e| Some((e.t_secs, e.side?))).collect()
}

/// The largest error (frames) between each known strike well inside the clip and the detected
/// strike of the same side nearest it; panics when one has none within a frame.
fn strike_error(known: &[(f64, Side)], found: &[(f64, Side)], q: &Quadruped) -> f64 {
    let dt = 1.0 / q.fps;
    let end = (q.frames - 1) as f64 * dt;
    let mut worst = 0f64;
    for &(t, side) in known.iter().filter(|(t, _)| *t > 0.1 && *t < end - 0.1) {
        let nearest =
            found.iter().filter(|(_, s)| *s == side).map(|(f, _)| (f - t).abs()).fold(f64::INFINITY, f64::min);
        assert!(nearest < dt, "{:?}: no {side:?} strike near {t:.3} s in {found:?}", q.gait);
        worst = worst.max(nearest / dt);
    }
    worst
}

#[test]
fn four_legs_are_found_with_height_along_up() {
    for q in [Quadruped::walk(), Quadruped::trot()] {
        let clip = q.clip();
        let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
        let sk = clip.skeleton();
        let name = |j: JointId| sk.joint(j).name.clone();
        let body = &rig.body;
        let fore = body.fore.expect("four legs");
        assert_eq!((name(body.feet.left), name(body.feet.right)), ("LeftHindFoot".into(), "RightHindFoot".into()));
        assert_eq!((name(fore.feet.left), name(fore.feet.right)), ("LeftFrontFoot".into(), "RightFrontFoot".into()));
        assert_eq!(name(body.pelvis), "Hips");
        assert_eq!(body.up, glam::Vec3::Y);
        // Height: the rest pose's extent along up (head top to toe), not the nose-to-tail length.
        let rest = |j: usize| -> glam::Vec3 { sk.ancestors(JointId(j)).map(|a| sk.joint(a).offset).sum() };
        let points: Vec<glam::Vec3> = (0..sk.len())
            .flat_map(|j| [rest(j), rest(j) + sk.joint(JointId(j)).end_site.unwrap_or_default()])
            .collect();
        let (lo, hi) = points.iter().fold((f32::MAX, f32::MIN), |(l, h), p| (l.min(p.y), h.max(p.y)));
        let (back, front) = points.iter().fold((f32::MAX, f32::MIN), |(l, h), p| (l.min(p.z), h.max(p.z)));
        assert!((body.height - (hi - lo)).abs() < 1e-5, "height {} vs {}", body.height, hi - lo);
        assert!(front - back > 1.5 * body.height, "the test animal is longer than it is tall");
        assert_eq!(rig.hands.map(|(l, r)| (name(l), name(r))), Some(("LeftFrontFoot".into(), "RightFrontFoot".into())));
    }
}

#[test]
fn key_events_come_from_the_hind_legs_within_half_a_frame_with_the_fore_legs_kept() {
    for q in [Quadruped::walk(), Quadruped::trot()] {
        let clip = q.clip();
        let a = analyse(&clip, &forward_kinematics(&clip), &EventOptions::default()).unwrap();
        assert!(a.is_gait, "{:?}", q.gait);
        let hind = strike_error(&q.hind_strikes(), &strikes(&a.events), &q);
        let fore_analysis = a.fore.as_ref().expect("the fore legs' events");
        let fore = strike_error(&q.fore_strikes(), &strikes(&fore_analysis.events), &q);
        println!("{:?}: hind strikes within {hind:.3} frames, fore within {fore:.3} frames", q.gait);
        assert!(hind < 0.5, "{:?}: hind strikes {hind:.3} frames off", q.gait);
        assert!(fore < 0.5, "{:?}: fore strikes {fore:.3} frames off", q.gait);
        // The events that cut the cycle are the hind legs' own.
        assert_eq!(a.distance.raw.len(), clip.frame_count());
        assert_ne!(a.distance.raw, fore_analysis.distance.raw);
    }
}

#[test]
fn auto_loops_a_whole_stride_cut_at_the_hind_strikes() {
    for q in [Quadruped::walk(), Quadruped::trot()] {
        let clip = q.clip();
        let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
        let r = c.run(&CyclifyOptions::default()).unwrap();
        let dt = 1.0 / q.fps;
        let length = r.result.clip.frame_count() as f64 * dt;
        println!(
            "{:?}: {} loop of {length:.3} s (stride {:.3} s), cycle {:.3}..{:.3}: {}",
            q.gait,
            r.method.name(),
            q.stride_secs,
            r.cycle.start(),
            r.cycle.end(),
            r.reason
        );
        assert!((length - q.stride_secs).abs() <= dt + 1e-9, "{:?}: loop {length:.3} s", q.gait);
        // The cycle starts and ends on hind strikes of the same foot.
        let near = |t: f64| q.hind_strikes().into_iter().find(|(s, _)| (s - t).abs() < 0.5 * dt);
        let (start, end) = (near(r.cycle.start()), near(r.cycle.end()));
        assert!(start.is_some() && end.is_some(), "{:?}: cycle {:?}", q.gait, r.cycle);
        assert_eq!(start.map(|s| s.1), end.map(|s| s.1));
        assert!(r.after.meets_bar(), "{:?}: {}: {:?}", q.gait, r.reason, r.after);
    }
}

#[test]
fn mirroring_swaps_every_pair_and_keeps_the_trots_diagonals() {
    let q = Quadruped::trot();
    let clip = q.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let mirrored = mirror(&rig, &clip).unwrap();
    let (p, m) = (forward_kinematics(&clip), forward_kinematics(&mirrored));
    let sk = clip.skeleton();
    // Every left joint of the mirror moves as its right twin did, reflected across the body.
    for name in ["HindFoot", "FrontFoot", "FrontToe", "HindKnee"] {
        let (l, r) = (sk.find(&format!("Left{name}")).unwrap(), sk.find(&format!("Right{name}")).unwrap());
        for f in (0..clip.frame_count()).step_by(7) {
            let (a, b) = (m.position(f, l), p.position(f, r));
            assert!((a - glam::Vec3::new(-b.x, b.y, b.z)).length() < 1e-3, "{name} frame {f}: {a} vs {b}");
        }
    }
    // The mirror's left hind foot strikes with its right fore foot, as the trot's did.
    let a = analyse(&mirrored, &m, &EventOptions::default()).unwrap();
    let hind = strikes(&a.events);
    let fore = strikes(&a.fore.as_ref().unwrap().events);
    let dt = 1.0 / q.fps;
    let mut paired = 0;
    for (t, side) in &hind {
        let partner = fore.iter().find(|(ft, _)| (ft - t).abs() < 0.5 * dt).map(|f| f.1);
        assert_eq!(partner, Some(side.other()), "hind {side:?} at {t:.3}: fore {fore:?}");
        paired += 1;
    }
    assert!(paired >= 6, "{hind:?}");
}

#[test]
fn foot_lock_and_skate_cover_all_four_feet() {
    let q = Quadruped::walk();
    let clip = q.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let s = q.hind_strikes();
    let piece = raw_cut(&rig, &clip, s[1].0, s[3].0).unwrap();
    let locked = cyclify::cyclify::lock_feet_to(&rig, &piece, &piece, cyclify::cyclify::Anchor::World).unwrap();
    let pinned = |w: &[f32]| w.iter().filter(|x| **x >= cyclify::cyclify::PINNED).count() as f32 / w.len() as f32;
    let shares =
        [&locked.pins.left, &locked.pins.right, &locked.pins.fore_left, &locked.pins.fore_right].map(|w| pinned(w));
    println!("pinned shares of the walk's stride (hind L, R, fore L, R): {shares:?}");
    // Each foot of the walk is on the ground about 70% of the stride.
    assert!(shares.iter().all(|s| (0.5..0.85).contains(s)), "{shares:?}");
    let _ = lock_feet(&rig, &piece).unwrap();
    // The skate figure over four feet, and over the hind feet alone (the rig read as a biped).
    let hind_only = Rig { body: cyclify::kinematics::Body { fore: None, ..rig.body.clone() }, ..rig.clone() };
    let skate = |clip: &cyclify::model::Clip| {
        let piece = raw_cut(&rig, clip, s[1].0, s[3].0).unwrap();
        (foot_skate(&rig, &piece, 3), foot_skate(&hind_only, &piece, 3))
    };
    let still = skate(&clip);
    // The fore legs swung back and forth by a few degrees at twice the stride rate: their feet
    // slide while planted, the hind feet do not.
    let sk = clip.skeleton();
    let n = sk.len();
    let mut rotations = clip.rotations().to_vec();
    for f in 0..clip.frame_count() {
        let w = (std::f64::consts::TAU * 2.0 * f as f64 / q.fps / q.stride_secs).sin() as f32 * 0.15;
        for leg in ["LeftFrontLeg", "RightFrontLeg"] {
            let j = sk.find(leg).unwrap().0;
            rotations[f * n + j] = glam::Quat::from_rotation_x(w) * rotations[f * n + j];
        }
    }
    let sliding_clip = cyclify::model::Clip::new(
        clip.skeleton_arc().clone(),
        clip.frame_time_secs(),
        rotations,
        clip.translations().to_vec(),
    )
    .unwrap();
    let sliding = skate(&sliding_clip);
    println!("skate (four feet, hind feet) heights/s: planted {still:?}, fore feet sliding {sliding:?}");
    // Fore and hind feet move alike in the animal: four feet skate as two do.
    assert!((still.0 - still.1).abs() < 0.1 * still.1, "{still:?}");
    // Sliding fore feet: the hind feet alone do not see it; the four-foot figure does.
    assert!((sliding.1 - still.1).abs() < 0.1 * still.1, "{still:?} -> {sliding:?}");
    assert!(sliding.0 > 1.3 * still.0, "{still:?} -> {sliding:?}");
}

fn write_bvh(dir: &std::path::Path, name: &str, clip: &cyclify::model::Clip) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, cyclify::formats::write_bvh(clip)).unwrap();
    path
}

#[test]
fn the_binary_loops_the_walker_and_trotter_files_to_a_whole_stride() {
    let dir = scratch("binary");
    for q in [Quadruped::walk(), Quadruped::trot()] {
        let name = if q.gait == Gait::Walk { "walker" } else { "trotter" };
        let clip = q.clip();
        // As BVH and as GLB (+Y up, metres), both through our writers.
        let bvh = write_bvh(&dir, &format!("{name}.bvh"), &clip);
        let glb = dir.join(format!("{name}.glb"));
        let bytes = cyclify::formats::write_gltf_new(&clip, &[], 1.0, name, &cyclify::formats::GltfLayout::Glb);
        std::fs::write(&glb, bytes.main).unwrap();
        for (input, ext) in [(bvh, "bvh"), (glb, "glb")] {
            let out = dir.join(format!("{name}-loop.{ext}"));
            let run = Command::new(env!("CARGO_BIN_EXE_cyclify"))
                .arg("loop")
                .arg(&input)
                .arg("-o")
                .arg(&out)
                .output()
                .unwrap();
            let stdout = String::from_utf8_lossy(&run.stdout);
            assert!(run.status.success(), "{name}.{ext}: {}\n{stdout}", String::from_utf8_lossy(&run.stderr));
            // A glTF written back keeps the source's animation and adds the loop beside it.
            let animation = (ext == "glb").then(|| cyclify::formats::AnimationChoice::Name(format!("{name}_loop")));
            let options = cyclify::formats::SceneReadOptions { animation, fps: None };
            let looped = cyclify::io::read_clip_with(&out, &options).unwrap().clip;
            // A glTF loop ends on a closing key (the first pose again): its length is its duration.
            let frames = looped.frame_count() - usize::from(ext == "glb");
            let length = frames as f64 * looped.frame_time_secs();
            println!("{name}.{ext}: {frames} frames, {length:.3} s (stride {:.3} s)", q.stride_secs);
            assert!((length - q.stride_secs).abs() <= 1.0 / q.fps + 1e-6, "{name}.{ext}: {length} s\n{stdout}");
        }
    }
}

#[test]
fn a_rig_without_legs_is_refused_through_the_binary() {
    let dir = scratch("legless");
    // A tail (a chain of four joints) and a prop (one joint), each animated.
    let tail = "HIERARCHY\nROOT Base\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Tail1\n  {\n    OFFSET 0 0 -10\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT Tail2\n    {\n      OFFSET 0 0 -10\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      End Site\n      {\n        OFFSET 0 0 -8\n      }\n    }\n  }\n}\n";
    let prop = "HIERARCHY\nROOT Prop\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  End Site\n  {\n    OFFSET 0 10 0\n  }\n}\n";
    for (name, hierarchy, channels) in [("tail.bvh", tail, 12), ("prop.bvh", prop, 6)] {
        let mut text = format!("{hierarchy}MOTION\nFrames: 60\nFrame Time: 0.0333333\n");
        for f in 0..60 {
            let a = 20.0 * (f as f32 * 0.2).sin();
            let mut values = vec![0.0f32; channels];
            values[2] = f as f32;
            for v in values.iter_mut().skip(6).step_by(3) {
                *v = a;
            }
            values[4] = a;
            text.push_str(&values.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(" "));
            text.push('\n');
        }
        let input = dir.join(name);
        std::fs::write(&input, text).unwrap();
        let out = dir.join(format!("{name}-loop.bvh"));
        let run =
            Command::new(env!("CARGO_BIN_EXE_cyclify")).arg("loop").arg(&input).arg("-o").arg(&out).output().unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{name}: {stderr}");
        assert!(stderr.contains("has no legs"), "{name}: {stderr}");
        assert!(stderr.contains(name), "{name}: the message names the file: {stderr}");
        assert!(!out.exists(), "{name}: nothing written");
    }
}

/// The editor on the walker: the fore feet's curve and strikes beside the hind feet's, the
/// animal standing on its feet, seen from three-quarters side and framed whole.
#[cfg(feature = "gui")]
#[test]
fn the_editor_stands_the_animal_on_its_feet_plots_the_fore_feet_and_frames_it() {
    use cyclify::app::EditorApp;
    use egui_kittest::Harness;
    let q = Quadruped::walk();
    let dir = scratch("editor");
    let path = write_bvh(&dir, "walker.bvh", &q.clip());
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(&path);
    let mut h = Harness::builder()
        .with_size([1400.0, 900.0])
        .with_max_steps(32)
        .build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    h.run();
    let app = h.state();
    let doc = app.document.as_ref().unwrap();
    assert!(doc.is_quadruped());
    assert_eq!(doc.fore_distance.len(), q.frames);
    let dt = 1.0 / q.fps;
    let known: Vec<f64> = q.fore_strikes().iter().map(|s| s.0).filter(|t| *t > 0.1 && *t < 4.9).collect();
    for t in &known {
        assert!(
            doc.fore_strikes.iter().any(|e| (e.t_secs - t).abs() < 0.5 * dt),
            "fore strike at {t:.3} s not plotted"
        );
    }
    let c = app.computed.as_ref().expect("a loop");
    assert_eq!(c.rig.up, glam::Vec3::Y);
    // On its feet: the four feet lowest, the spine above them, on every frame of the loop.
    let sk = c.rig.body.feet;
    let fore = c.rig.body.fore.unwrap().feet;
    for f in 0..c.original_poses.frame_count() {
        let y = |j: JointId| c.original_poses.position(f, j).y;
        let feet = [sk.left, sk.right, fore.left, fore.right].map(y);
        assert!(feet.iter().all(|&v| v < y(c.rig.body.pelvis) - 0.3 * c.rig.body.height), "frame {f}: {feet:?}");
    }
    let summary = cyclify::app::view::summary(app).unwrap();
    println!("{summary:?}, zoom {}", app.camera.zoom);
    // Seen from three-quarters side, a little from above.
    assert!(summary.eye_along_facing.abs() < 0.6 && summary.eye_along_up > 0.15, "{summary:?}");
    assert!(app.camera.preset.is_none() && !app.camera.frame_all, "the view was framed");
    // Framed as F frames (the request taken on the first frame drawn), the two animals side by
    // side across the view, nose to tail without overlapping.
    let spans = &summary.avatar_spans;
    assert_eq!(spans.len(), 2, "{summary:?}");
    assert!(spans[0].1 < spans[1].0, "{summary:?}");
}

/// Nothing is taken for four legs that is not: the two-legged walker, and every shared clip
/// (BVH, glTF, FBX: people, one with hands that hang low, none with four legs).
#[test]
fn bipeds_are_not_taken_for_quadrupeds() {
    let clip = common::Walker::default().clip();
    assert_eq!(Rig::new(&clip, &FootChoice::Auto).unwrap().body.fore, None);
    let mut files = Vec::new();
    let mut stack = vec![common::shared_clips()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| ["bvh", "glb", "gltf", "fbx"].contains(&x.to_str().unwrap_or(""))) {
                files.push(p);
            }
        }
    }
    assert!(files.len() > 140, "{} clips", files.len());
    let mut read = 0;
    for path in &files {
        let Ok(file) = cyclify::io::read_clip(path) else { continue };
        read += 1;
        let found = cyclify::kinematics::find_quadruped(file.clip.skeleton());
        assert_eq!(found, None, "{} taken for four legs", path.display());
    }
    println!("{read} of {} shared clips read, none with four legs", files.len());
    assert!(read > 140, "{read} clips read");
}
