//! Game assets as DCC tools and Mixamo write them (the fixtures in `tests/fixtures`, made by
//! Blender and by scripts of their own; their facts measured by readers cyclify does not
//! contain): FBX read at the file's own frame rate and from the first take that moves, every
//! take listed, `mixamorig:` feet and hands found; honest exit statuses; every animation of a
//! file looped with `--animation all`.

mod common;

use cyclify::formats::{AnimationChoice, SceneReadOptions};
use cyclify::io::{read_clip, read_clip_with};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cyclify");

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(rel)
}

fn facts() -> Value {
    serde_json::from_slice(&std::fs::read(fixture("facts.json")).unwrap()).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn cyclify(args: &[&std::ffi::OsStr]) -> (Option<i32>, String, String) {
    let o = Command::new(BIN).args(args).output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn mixamo_fbx_reads_at_its_time_mode_from_the_take_that_moves() {
    let facts = facts();
    let file = &facts["mixamo"]["files"]["mixamo/mixamo_walk_embedded.fbx"];
    let fps = file["custom_frame_rate"].as_f64().unwrap();
    assert_eq!(fps, 30.0);
    let walk = read_clip(&fixture("mixamo/mixamo_walk_embedded.fbx")).unwrap();
    assert!((1.0 / walk.clip.frame_time_secs() - fps).abs() < 1e-9, "{} fps", 1.0 / walk.clip.frame_time_secs());
    assert_eq!(walk.clip.frame_count(), 38);
    // Two takes, the first still: it is listed as such, and the one that moves is read.
    let two = fixture("mixamo/mixamo_two_takes.fbx");
    let loaded = read_clip(&two).unwrap();
    assert_eq!(loaded.animations.len(), 2);
    assert!(!loaded.animations[0].moves && loaded.animations[1].moves, "{:?}", loaded.animations);
    assert_eq!(loaded.animation, Some(1));
    assert_eq!(loaded.clip.frame_count(), 38);
    let (code, info, err) = cyclify(&["info".as_ref(), two.as_os_str()]);
    assert_eq!(code, Some(0), "{err}");
    assert!(info.contains("'Armature|Take 001'") && info.contains("(moves nothing)"), "{info}");
    assert!(info.contains("*   1  'Armature|Walk'"), "{info}");
    // The still take is still there to be asked for.
    let still =
        read_clip_with(&two, &SceneReadOptions { animation: Some(AnimationChoice::Index(0)), fps: None }).unwrap();
    assert_eq!(still.animation, Some(0));
    // --fps resamples.
    let dense = read_clip_with(&two, &SceneReadOptions { animation: None, fps: Some(60.0) }).unwrap();
    assert_eq!(dense.clip.frame_count(), 75);
}

#[test]
fn mixamorig_feet_and_hands_are_found() {
    let walk = read_clip(&fixture("mixamo/mixamo_walk_embedded.fbx")).unwrap();
    let sk = walk.clip.skeleton();
    let c = cyclify::cyclify::Cyclifier::new(&walk.clip, &Default::default(), None).unwrap();
    let name = |j: cyclify::model::JointId| sk.joint(j).name.clone();
    assert_eq!(
        (name(c.rig.body.feet.left), name(c.rig.body.feet.right)),
        ("mixamorig:LeftFoot".into(), "mixamorig:RightFoot".into())
    );
    let (l, r) = c.rig.hands.expect("hands");
    assert_eq!((name(l), name(r)), ("mixamorig:LeftHand".into(), "mixamorig:RightHand".into()));
}

#[test]
fn loop_exits_3_when_the_loop_written_misses_the_bar() {
    let dir = scratch("exit-status");
    // A clean loop: exit 0.
    let out = dir.join("loop.glb");
    let (code, _, err) =
        cyclify(&["loop".as_ref(), fixture("authored/cmu131_01_loop.glb").as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert_eq!(code, Some(0), "{err}");
    // A stride cut at strikes by hand, which no method closes within the bar: written all the
    // same, the reason said, exit 3.
    let out = dir.join("stride.glb");
    let (code, stdout, err) = cyclify(&[
        "loop".as_ref(),
        fixture("authored/cmu131_01_stride.glb").as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(code, Some(3), "{err}");
    assert!(out.is_file() && read_clip(&out).is_ok());
    assert!(err.contains("missing the whole bar") && err.contains("exit status 3"), "{err}");
    assert!(stdout.contains("result:"), "{stdout}");
    // A file that cannot be looped at all: exit 1, nothing written.
    let bad = dir.join("bad.glb");
    std::fs::write(&bad, b"glTF\x02\x00\x00\x00\x0c\x00\x00\x00").unwrap();
    let out = dir.join("bad.loop.glb");
    let (code, _, _) = cyclify(&["loop".as_ref(), bad.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert_eq!(code, Some(1));
    assert!(!out.exists());
    let (_, help, _) = cyclify(&["loop".as_ref(), "--help".as_ref()]);
    assert!(help.contains("Exit status: 0") && help.contains("3 when nothing does"), "{help}");
}

#[test]
fn every_animation_of_a_file_loops_into_one_output() {
    let clips = common::shared_clips();
    let dir = scratch("animation-all");
    let two = clips.join("gltf/cmu-two-actions.glb");
    for (replace, names) in
        [(false, vec!["walk_a", "walk_b", "walk_a_loop", "walk_b_loop"]), (true, vec!["walk_a", "walk_b"])]
    {
        let out = dir.join(format!("all-{replace}.glb"));
        let mut args = vec![
            "loop".as_ref(),
            two.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--animation".as_ref(),
            "all".as_ref(),
        ];
        if replace {
            args.push("--replace-animation".as_ref());
        }
        let (code, stdout, err) = cyclify(&args);
        assert!(matches!(code, Some(0) | Some(3)), "{err}");
        assert!(
            stdout.contains("cmu-two-actions.glb#walk_a") && stdout.contains("cmu-two-actions.glb#walk_b"),
            "{stdout}"
        );
        let back = read_clip(&out).unwrap();
        let got: Vec<&str> = back.animations.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(got, names);
    }
    // A BVH file holds one animation.
    let (code, _, err) = cyclify(&[
        "loop".as_ref(),
        two.as_os_str(),
        "-o".as_ref(),
        dir.join("x.bvh").as_os_str(),
        "--animation".as_ref(),
        "all".as_ref(),
    ]);
    assert_eq!(code, Some(1));
    assert!(err.contains("holds one"), "{err}");
    // An FBX with a still take: the takes that loop are written, the other listed with why.
    let out = dir.join("takes.glb");
    let (code, _, err) = cyclify(&[
        "loop".as_ref(),
        fixture("mixamo/mixamo_two_takes.fbx").as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--animation".as_ref(),
        "all".as_ref(),
    ]);
    assert!(matches!(code, Some(0) | Some(3)), "{err}");
    assert!(err.contains("not looped: ") && err.contains("Take 001"), "{err}");
    let back = read_clip(&out).unwrap();
    assert_eq!(back.animations.iter().map(|a| a.name.as_str()).collect::<Vec<_>>(), ["Walk_loop"]);
    // report: a row per animation.
    let csv = dir.join("report.csv");
    let (code, stdout, err) = cyclify(&[
        "report".as_ref(),
        two.as_os_str(),
        "--animation".as_ref(),
        "all".as_ref(),
        "--csv".as_ref(),
        csv.as_os_str(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(stdout.contains("cmu-two-actions.glb#walk_b"), "{stdout}");
    let mut rows = csv::Reader::from_path(&csv).unwrap();
    let clips: std::collections::BTreeSet<String> = rows.records().map(|r| r.unwrap()[0].to_string()).collect();
    assert_eq!(clips.len(), 2, "{clips:?}");
    assert!(clips.iter().all(|c| c.contains("#walk_")));
}
