//! The command line on glTF and FBX: `loop` and `report` give the same cycle, method and
//! figures as on the BVH the files were made from; glTF output ends on a closing key at
//! L / fps, keeps the joint names, stays in place with `--root in-place`; `info`,
//! `--animation`, `--fps`, `--replace-animation`; outputs cyclify cannot write are refused.

mod common;
#[path = "support/validator.rs"]
mod validator;

use cyclify::events::EventOptions;
use cyclify::formats::split_glb_json;
use cyclify::io::read_clip;
use std::path::{Path, PathBuf};

/// The BVH's motion as a file's data holds it: re-timed to the file's key interval and stored
/// in 32-bit floats (written as GLB by cyclify), to measure how far rounding alone moves a
/// figure.
fn rounded_copy(bvh: &Path, like: &Path, out: &Path) -> PathBuf {
    let source = read_clip(bvh).unwrap();
    let dt = read_clip(like).unwrap().clip.frame_time_secs();
    let c = &source.clip;
    let retimed =
        cyclify::model::Clip::new(c.skeleton_arc().clone(), dt, c.rotations().to_vec(), c.translations().to_vec())
            .unwrap();
    cyclify::io::write_clip(out, &retimed, &cyclify::io::WriteOptions::default()).unwrap();
    out.to_owned()
}
use std::process::Command;

fn cyclify(args: &[&dyn AsRef<std::ffi::OsStr>]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cyclify")).args(args.iter().map(|a| a.as_ref())).output().unwrap();
    (
        // 3: the loop was written, missing the whole bar (these tests compare figures).
        matches!(out.status.code(), Some(0) | Some(3)),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The report `loop` prints, without the file name, as words and numbers.
fn tokens(report: &str) -> Vec<String> {
    report
        .lines()
        .map(|l| l.split_once(": cycle").map_or(l.to_string(), |(_, rest)| format!("cycle{rest}")))
        .flat_map(|l| {
            l.split(|c: char| c.is_whitespace() || c == '/' || c == '(' || c == ')' || c == ',')
                .map(str::to_string)
                .collect::<Vec<_>>()
        })
        .filter(|t| !t.is_empty())
        .collect()
}

/// Whether `x` agrees with the BVH's `want` within rounding: within the last printed digit
/// (0.011, or half a percent of the larger), or no further from it than twice what rounding
/// the BVH's own motion to the file's precision moves it (its key interval, and 32-bit floats
/// as glTF and FBX store), `f32` being the BVH's figure so rounded.
fn within_rounding(x: f64, want: f64, f32: f64) -> bool {
    let d = (x - want).abs();
    d <= 0.011 + 0.005 * x.abs().max(want.abs()) || d <= 2.0 * (f32 - want).abs() + 0.011
}

/// The differences between a report and the BVH's, given the BVH's report after a float32
/// round trip.
fn report_differences(want: &str, f32: &str, got: &str) -> Vec<String> {
    let (tw, tf, tg) = (tokens(want), tokens(f32), tokens(got));
    if tw.len() != tg.len() || tw.len() != tf.len() {
        return vec![format!("the reports differ in shape:\n{want}\n---\n{got}")];
    }
    let num = |s: &str| s.trim_end_matches(['%', 's']).parse::<f64>().ok();
    let mut out = Vec::new();
    for ((w, f), g) in tw.iter().zip(&tf).zip(&tg) {
        match (num(w), num(f), num(g)) {
            (Some(w), Some(f), Some(g)) if within_rounding(g, w, f) => {}
            _ if w == g => {}
            _ => out.push(format!("{g} where the BVH gives {w} ({f} after a float32 round trip)")),
        }
    }
    out
}

const SOURCES: &[(&str, &[&str])] = &[
    ("cmu-bvh11/131_03.bvh", &["gltf/cmu-131_03.glb", "gltf/cmu-131_03.gltf", "fbx/cmu-131_03.fbx"]),
    ("cmu-daz/14_04.bvh", &["gltf/cmu-14_04.glb", "fbx/cmu-14_04.fbx"]),
    (
        "bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh",
        &["gltf/bandai-dataset-2_walk_normal_001.glb", "fbx/bandai-dataset-2_walk_normal_001.fbx"],
    ),
];

/// `loop` on each glTF and FBX file prints what it prints on the source BVH: the same cycle,
/// category, method and figures within rounding.
#[test]
fn loop_on_gltf_and_fbx_gives_the_bvh_cycle_method_and_figures() {
    let clips = common::shared_clips();
    let dir = validator::scratch("cli-same");
    let mut written = Vec::new();
    let mut failures = Vec::new();
    for (bvh, others) in SOURCES {
        let source = clips.join(bvh);
        let (ok, want, err) = cyclify(&[&"loop", &source, &"-o", &dir.join("as-is.bvh")]);
        assert!(ok, "{bvh}: {err}");
        for other in *others {
            let f32_copy = rounded_copy(&source, &clips.join(other), &dir.join("f32.glb"));
            let (ok, f32, err) = cyclify(&[&"loop", &f32_copy, &"-o", &dir.join("f32.out.glb")]);
            assert!(ok, "{bvh}: {err}");
            let out = dir.join(format!("{}.glb", other.replace('/', "-")));
            let (ok, got, err) = cyclify(&[&"loop", &clips.join(other), &"-o", &out]);
            assert!(ok, "{other}: {err}");
            let differences = report_differences(&want, &f32, &got);
            if !differences.is_empty() {
                failures.push(format!("{other}: {}\n{want}\n---\n{got}", differences.join(", ")));
            }
            written.push((out, validator::gltf_source(&clips.join(other))));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    validator::assert_clean_from(&written);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `report` (its own code path) gives each glTF and FBX file the BVH's cycle, method and
/// figures within rounding.
#[test]
fn report_on_gltf_and_fbx_gives_the_bvh_figures() {
    let clips = common::shared_clips();
    let dir = validator::scratch("cli-report");
    let mut failures = Vec::new();
    for (k, (bvh, others)) in SOURCES.iter().enumerate() {
        let mut files = vec![clips.join(bvh)];
        for (i, other) in others.iter().enumerate() {
            files.push(rounded_copy(&clips.join(bvh), &clips.join(other), &dir.join(format!("{k}-{i}-f32.glb"))));
            files.push(clips.join(other));
        }
        let rows = cyclify::cli::report_rows(&files, &EventOptions::default(), None);
        let result = |i: usize| rows[i].1.as_ref().unwrap_or_else(|e| panic!("{}: {e}", files[i].display()));
        let want = result(0);
        for (i, other) in others.iter().enumerate() {
            let (f32, got) = (result(1 + 2 * i), result(2 + 2 * i));
            if got.chosen != want.chosen {
                failures.push(format!(
                    "{other}: method {} where the BVH's is {}",
                    got.chosen.name(),
                    want.chosen.name()
                ));
            }
            for (g, (w, f)) in
                [(got.start_secs, (want.start_secs, f32.start_secs)), (got.end_secs, (want.end_secs, f32.end_secs))]
            {
                if !within_rounding(g, w, f) {
                    failures.push(format!("{other}: cycle bound {g} where the BVH's is {w}"));
                }
            }
            for ((g, w), f) in got.methods.iter().zip(&want.methods).zip(&f32.methods) {
                match (&g.1, &w.1, &f.1) {
                    (Ok(fg), Ok(fw), Ok(ff)) => {
                        for ((x, y), z) in fg.values().iter().zip(fw.values()).zip(ff.values()) {
                            if !within_rounding(f64::from(*x), f64::from(y), f64::from(z)) {
                                failures.push(format!(
                                    "{other} {}: {x} where the BVH gives {y} ({z} after a float32 round trip)",
                                    g.0.name()
                                ));
                            }
                        }
                    }
                    (Err(_), Err(_), _) => {}
                    _ => failures.push(format!("{other}: {} applies to one file and not the other", g.0.name())),
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The JSON of a GLB file.
fn glb_json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap();
    serde_json::from_slice(split_glb_json(&bytes).unwrap()).unwrap()
}

#[test]
fn gltf_loops_end_on_a_closing_key_keep_names_and_stay_in_place_when_asked() {
    let clips = common::shared_clips();
    let dir = validator::scratch("cli-closing");
    let input = clips.join("cmu-bvh11/131_01.bvh");
    let source = read_clip(&input).unwrap();
    let mut files = Vec::new();
    for root in ["travel", "in-place"] {
        let out = dir.join(format!("walk-{root}.glb"));
        let (ok, _, err) = cyclify(&[&"loop", &input, &"-o", &out, &"--root", &root]);
        assert!(ok, "{err}");
        let doc = glb_json(&out);
        // Node names are the joint names.
        let names: Vec<&str> = doc["nodes"].as_array().unwrap().iter().filter_map(|n| n["name"].as_str()).collect();
        for j in source.clip.skeleton().joints() {
            assert!(names.contains(&j.name.as_str()), "{root}: no node named {}", j.name);
        }
        // The last key is at L / fps.
        let back = read_clip(&out).unwrap();
        let clip = &back.clip;
        let frames = clip.frame_count();
        let input_accessor = doc["animations"][0]["samplers"][0]["input"].as_u64().unwrap() as usize;
        let last_t = doc["accessors"][input_accessor]["max"][0].as_f64().unwrap();
        let fps = 1.0 / source.clip.frame_time_secs();
        assert!((last_t - (frames - 1) as f64 / fps).abs() < 1e-5, "{root}: last key at {last_t} s");
        assert_eq!(doc["accessors"][input_accessor]["min"][0].as_f64(), Some(0.0));
        // The closing key is the first pose (moved on by the loop delta when travelling).
        let (first, last) = (clip.frame_rotations(0), clip.frame_rotations(frames - 1));
        let turn = cyclify::math::angle_between(first[1], last[1]);
        assert!(turn < 1e-3, "{root}: the closing key's pose differs from the first by {turn} rad");
        let poses = cyclify::kinematics::forward_kinematics(clip);
        let hips = cyclify::model::JointId(0);
        let travel = poses.position(frames - 1, hips) - poses.position(0, hips);
        let horizontal = glam::Vec2::new(travel.x, travel.z).length();
        if root == "in-place" {
            assert!(horizontal < 1e-5, "in place, the root moves {horizontal} m per loop");
            let mut wander = 0f32;
            for f in 0..frames {
                let p = poses.position(f, hips);
                wander = wander
                    .max(glam::Vec2::new(p.x - poses.position(0, hips).x, p.z - poses.position(0, hips).z).length());
            }
            assert!(wander < 0.25, "in place, the root wanders {wander} m");
        } else {
            assert!(horizontal > 0.3, "travelling, the root moves only {horizontal} m per loop");
        }
        files.push(out);
    }
    validator::assert_clean(&files);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn outputs_cyclify_cannot_write_are_refused_naming_the_file() {
    let clips = common::shared_clips();
    let dir = validator::scratch("cli-refuse");
    for name in ["walk.fbx", "walk.txt", "walk"] {
        let out = dir.join(name);
        for command in ["loop", "convert"] {
            let (ok, _, err) = cyclify(&[&command, &clips.join("cmu-bvh11/131_01.bvh"), &"-o", &out]);
            assert!(!ok, "{command} -o {name} succeeded");
            assert!(
                err.contains(&out.display().to_string()) && err.contains("cannot write"),
                "{command} -o {name}: {err}"
            );
            assert!(!out.exists(), "{command} -o {name} wrote a file");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn info_animation_fps_and_replace_animation() {
    let clips = common::shared_clips();
    let dir = validator::scratch("cli-info");
    let two = clips.join("gltf/cmu-two-actions.glb");
    let (ok, info, err) = cyclify(&[&"info", &two]);
    assert!(ok, "{err}");
    assert!(info.contains("2 animations"), "{info}");
    assert!(
        info.contains("'walk_a'")
            && info.contains("'walk_b'")
            && info.contains("2.492 s")
            && info.contains("31 joints"),
        "{info}"
    );
    let (ok, info, _) = cyclify(&[&"info", &clips.join("fbx/cmu-131_03.fbx")]);
    assert!(
        ok && info.contains("1102 frames") && info.contains("120.000 fps") && info.contains("'131_03|131_03'"),
        "{info}"
    );
    // --animation by name and by index pick the same; a wrong one lists what there is.
    let (_, by_name, _) = cyclify(&[&"info", &two, &"--animation", &"walk_b"]);
    let (_, by_index, _) = cyclify(&[&"info", &two, &"--animation", &"1"]);
    assert_eq!(by_name, by_index);
    assert!(by_name.contains("*   1"), "{by_name}");
    let (ok, _, err) = cyclify(&[&"info", &two, &"--animation", &"run"]);
    assert!(!ok && err.contains("no animation named 'run'") && err.contains("0 'walk_a', 1 'walk_b'"), "{err}");
    // --fps resamples.
    let (_, half, _) = cyclify(&[&"info", &two, &"--fps", &"60"]);
    assert!(half.contains("150 frames at 60.000 fps"), "{half}");
    // --replace-animation replaces the source animation instead of adding one.
    let out = dir.join("replaced.glb");
    let (ok, _, err) = cyclify(&[&"loop", &two, &"-o", &out, &"--animation", &"walk_b", &"--replace-animation"]);
    assert!(ok, "{err}");
    let doc = glb_json(&out);
    let names: Vec<&str> = doc["animations"].as_array().unwrap().iter().map(|a| a["name"].as_str().unwrap()).collect();
    // In its place, under its own name (an engine asks for it by name).
    assert_eq!(names, ["walk_a", "walk_b"]);
    let out2 = dir.join("added.gltf");
    let (ok, _, err) = cyclify(&[&"loop", &two, &"-o", &out2]);
    assert!(ok, "{err}");
    // The buffer is named for its content, beside the .gltf that names it.
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&out2).unwrap()).unwrap();
    let bin = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    let hash = bin.strip_prefix("added.").and_then(|r| r.strip_suffix(".bin")).unwrap_or("");
    assert!(hash.len() == 16 && hash.bytes().all(|b| b.is_ascii_hexdigit()), "{bin}");
    assert!(dir.join(&bin).is_file());
    let back = read_clip(&out2).unwrap();
    let names: Vec<&str> = back.animations.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["walk_a", "walk_b", "walk_a_loop"]);
    validator::assert_clean_beside(&[(out, two.clone()), (out2, two.clone())]);
    let _ = std::fs::remove_dir_all(&dir);
}
