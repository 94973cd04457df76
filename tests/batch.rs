//! `cyclify batch` through the binary: over the shared clips (one output per clip, read back as
//! the loop the manifest describes, the folders mirrored), reruns that redo exactly what
//! changed (counted), orphans, exit statuses, and runs killed at several points that leave
//! only complete outputs and resume.

mod common;

use cyclify::cli::manifest::{Entry, JOURNAL_NAME, MANIFEST_NAME, Manifest, Outcome};
use cyclify::cyclify::{Piece, Rig, RootPose, seam_figures};
use cyclify::io::read_clip;
use cyclify::kinematics::FootChoice;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cyclify-batch-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn batch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cyclify")).arg("batch").args(args).output().expect("run cyclify batch")
}

/// The clips a run made, from its plain progress lines (`[i/n] NAME: ...`).
fn made(out: &Output) -> Vec<String> {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter(|l| l.starts_with('['))
        .filter_map(|l| l.split_once("] ").and_then(|(_, r)| r.split(": ").next()).map(str::to_string))
        .collect()
}

fn copy_tree(from: &Path, to: &Path, keep: &dyn Fn(&Path) -> bool) -> usize {
    let mut n = 0;
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let t = to.join(e.file_name());
        if p.is_dir() {
            std::fs::create_dir_all(&t).unwrap();
            n += copy_tree(&p, &t, keep);
        } else if keep(&p) {
            std::fs::copy(&p, &t).unwrap();
            n += 1;
        }
    }
    n
}

fn text(out: &Output) -> String {
    format!("{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
}

/// Every loop entry's output read back: a clip of the recorded frames (a glTF one closing key
/// more), whose seam, measured on the file against the raw cut of the recorded cycle, has the
/// step and acceleration ratios the manifest records.
fn check_outputs_read_back(outdir: &Path, manifest: &Manifest) {
    for (key, e) in &manifest.entries {
        let Outcome::Loop(r) = &e.outcome else { continue };
        for f in &e.files {
            assert!(outdir.join(f).is_file(), "{key}: {f} is missing");
        }
        let mut out = read_clip(&outdir.join(key)).unwrap_or_else(|err| panic!("{key}: does not read back: {err}"));
        if out.animations.len() > 1 {
            // A glTF written back whole: the loop is the animation added last.
            let last = cyclify::formats::AnimationChoice::Index(out.animations.len() - 1);
            let options = cyclify::formats::SceneReadOptions { animation: Some(last), fps: None };
            out = cyclify::io::read_clip_with(&outdir.join(key), &options).unwrap();
        }
        let closing = !key.ends_with(".bvh") || r.command.contains("--closing-frame");
        assert_eq!(out.clip.frame_count(), r.frames + closing as usize, "{key}: frames");
        let input = &e.inputs[0].path;
        let source = cyclify::io::read_clip_with(
            input,
            &cyclify::formats::SceneReadOptions {
                animation: e.animation.as_ref().map(|(i, _)| cyclify::formats::AnimationChoice::Index(*i)),
                fps: None,
            },
        )
        .unwrap();
        let rig = Rig::new(&out.clip, &FootChoice::Auto).unwrap();
        let clip = out.clip.slice(0, r.frames);
        let looped = Piece { next_root: RootPose::of_frame(&rig, &clip, 0), clip };
        let raw = Piece::cut(&rig, &source.clip, r.cycle.0, r.cycle.1);
        let Ok(raw) = raw else { continue }; // a clip taken as a loop: its cycle spans the doubled clip
        let f = seam_figures(&rig, &looped, &raw);
        let close = |a: f32, b: f32| (a - b).abs() <= 0.05 * b.abs().max(1.0);
        assert!(
            close(f.step_ratio, r.after.step_ratio),
            "{key}: step ratio of the file {} against the manifest's {}",
            f.step_ratio,
            r.after.step_ratio
        );
        assert!(
            close(f.accel_ratio, r.after.accel_ratio),
            "{key}: acceleration ratio of the file {} against the manifest's {}",
            f.accel_ratio,
            r.after.accel_ratio
        );
    }
}

/// Only complete outputs: every file under the output folder is the manifest, the journal,
/// the page, a detail file or an output that reads back; the manifest (with its journal)
/// reads and every file it names exists.
fn check_only_complete(outdir: &Path, allow_temporaries: bool) -> Manifest {
    let manifest = Manifest::load(outdir).expect("the manifest reads");
    let mut stack = vec![outdir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if name.starts_with('.') && name.ends_with(".tmp") {
                assert!(allow_temporaries, "a temporary file was left: {}", p.display());
                continue;
            }
            if [MANIFEST_NAME, JOURNAL_NAME, "index.html"].contains(&name.as_str())
                || p.parent().is_some_and(|d| d.ends_with("index_files"))
                || name.ends_with(".bin")
            {
                continue;
            }
            read_clip(&p).unwrap_or_else(|err| panic!("{} is not a complete output: {err}", p.display()));
        }
    }
    for (key, e) in &manifest.entries {
        for f in &e.files {
            assert!(outdir.join(f).is_file(), "the manifest describes {key}, but {f} is not there");
        }
        if e.record().is_some() {
            assert!(outdir.join("index_files").join(format!("{}.js", e.page_id())).is_file(), "{key}: no detail file");
        }
    }
    manifest
}

#[test]
fn batch_over_the_shared_clips_mirrors_them_and_reruns_only_what_changed() {
    let clips = common::shared_clips();
    let dir = scratch("shared");
    let lib = dir.join("library");
    std::fs::create_dir_all(&lib).unwrap();
    // A copy, so that inputs can be changed; every clip file and a .gltf's buffers.
    copy_tree(&clips, &lib, &|p| {
        p.extension().and_then(|e| e.to_str()).is_some_and(|e| ["bvh", "gltf", "glb", "fbx", "bin"].contains(&e))
    });
    let (walked, problems) = cyclify::cli::walk_clips(std::slice::from_ref(&lib));
    assert!(problems.is_empty(), "{problems:?}");
    let out = dir.join("out");
    let first = batch(&[lib.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let code = first.status.code();
    let manifest = check_only_complete(&out, false);
    // One output per clip, its folder mirrored.
    assert_eq!(manifest.entries.len(), walked.len(), "one entry per clip\n{}", text(&first));
    assert_eq!(made(&first).len(), walked.len());
    for file in &walked {
        let rel = file.strip_prefix(&lib).unwrap().to_string_lossy().replace('\\', "/");
        let e: &Entry =
            manifest.entries.values().find(|e| e.name == rel).unwrap_or_else(|| panic!("no entry for {rel}"));
        let (stem, ext) = rel.rsplit_once('.').unwrap();
        let out_ext = if ext.eq_ignore_ascii_case("fbx") { "glb" } else { ext };
        assert_eq!(e.output, format!("{stem}.loop.{out_ext}"), "{rel}: output not mirrored");
        assert_eq!(e.inputs[0].path, *file);
        let bytes = std::fs::read(file).unwrap();
        assert_eq!(e.inputs[0].hash, format!("{:032x}", xxhash_rust::xxh3::xxh3_128(&bytes)), "{rel}: content hash");
        assert_eq!(e.version, env!("CARGO_PKG_VERSION"));
    }
    // The exit status is the library's: 1 with errors, 3 with loops missing the bar, else 0.
    let errors = manifest.entries.values().filter(|e| e.record().is_none()).count();
    let missed = manifest.entries.values().filter(|e| e.verdict() == cyclify::cli::manifest::Verdict::Missed).count();
    let expected = if errors > 0 {
        1
    } else if missed > 0 {
        3
    } else {
        0
    };
    assert_eq!(code, Some(expected), "{}", text(&first));
    let summary = String::from_utf8_lossy(&first.stdout);
    assert!(
        summary.contains(&format!("loops meeting the whole bar: {} of", walked.len() - errors - missed)),
        "{summary}"
    );
    check_outputs_read_back(&out, &manifest);
    assert!(out.join("index.html").is_file());

    // Nothing changed: nothing made, no output rewritten.
    let stamp = |k: &str| std::fs::metadata(out.join(k)).unwrap().modified().unwrap();
    let keys: Vec<String> = manifest.entries.keys().cloned().collect();
    let before: Vec<_> = keys.iter().filter(|k| out.join(k).is_file()).map(|k| stamp(k)).collect();
    let second = batch(&[lib.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(made(&second), Vec::<String>::new(), "{}", text(&second));
    assert_eq!(second.status.code(), Some(expected));
    let after: Vec<_> = keys.iter().filter(|k| out.join(k).is_file()).map(|k| stamp(k)).collect();
    assert_eq!(before, after, "a rerun with nothing changed rewrote outputs");

    // One input changed, one touched without a change, one clip given hand settings by a
    // sidecar: exactly the changed and the hand-edited ones are made again.
    let bvh: Vec<&PathBuf> = walked.iter().filter(|p| p.extension().is_some_and(|e| e == "bvh")).collect();
    let (changed, touched, hand) = (bvh[0], bvh[1], bvh[2]);
    let mut bytes = std::fs::read(changed).unwrap();
    bytes.extend_from_slice(b"\n");
    std::fs::write(changed, bytes).unwrap();
    let content = std::fs::read(touched).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::write(touched, content).unwrap();
    std::fs::write(
        cyclify::cli::batch::sidecar_path(hand),
        r#"{"events": [], "settings": {"method": "crossfade", "blend": "smoothstep", "neighbour_fraction": 0.2,
            "root_mode": "travel", "root_follows": false, "foot_lock": "auto", "cycle": "auto"}}"#,
    )
    .unwrap();
    let third = batch(&[lib.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let rel = |p: &Path| p.strip_prefix(&lib).unwrap().to_string_lossy().replace('\\', "/");
    let mut expect = vec![rel(changed), rel(hand)];
    expect.sort();
    let mut got = made(&third);
    got.sort();
    assert_eq!(got, expect, "{}", text(&third));
    let manifest = check_only_complete(&out, false);
    let hand_entry = manifest.entries.values().find(|e| e.name == rel(hand)).unwrap();
    assert!(hand_entry.hand.is_some());
    assert_eq!(hand_entry.record().map(|r| r.method), Some(cyclify::cyclify::Method::Crossfade));
    assert!(hand_entry.record().unwrap().command.contains("--events"), "the command names the sidecar");

    // An input gone: its output goes (kept with --keep-orphans).
    std::fs::remove_file(changed).unwrap();
    let key = manifest.entries.values().find(|e| e.name == rel(changed)).unwrap().output.clone();
    let kept = batch(&[lib.to_str().unwrap(), "-o", out.to_str().unwrap(), "--keep-orphans"]);
    assert!(made(&kept).is_empty(), "{}", text(&kept));
    assert!(out.join(&key).is_file(), "--keep-orphans keeps the output");
    let removed = batch(&[lib.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(made(&removed).is_empty());
    assert!(!out.join(&key).exists(), "an output whose input is gone is removed");
    let manifest = check_only_complete(&out, false);
    assert!(!manifest.entries.contains_key(&key));
    assert_eq!(manifest.entries.len(), walked.len() - 1);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A small library of quick clips (walks of 1 to 4 s).
fn small_library(dir: &Path) -> PathBuf {
    let clips = common::shared_clips();
    let lib = dir.join("lib");
    for (sub, files) in [
        ("cmu", vec!["cmu-bvh11/131_01.bvh", "cmu-bvh11/131_03.bvh"]),
        (
            "styles",
            vec![
                "animation-toolkit/cmu-style-loops/142_08_EDIT_LOOP.bvh",
                "animation-toolkit/cmu-style-loops/AverageWalk_LOOP.bvh",
                "animation-toolkit/cmu-style-loops/neutral_1_EDIT_LOOP.bvh",
                "deep-motion-editing/xia_test/angry_13_000.bvh",
                "deep-motion-editing/xia_test/neutral_01_000.bvh",
                "deep-motion-editing/xia_test/old_13_000.bvh",
            ],
        ),
    ] {
        std::fs::create_dir_all(lib.join(sub)).unwrap();
        for f in files {
            let p = clips.join(f);
            std::fs::copy(&p, lib.join(sub).join(p.file_name().unwrap())).unwrap();
        }
    }
    lib
}

fn described(outdir: &Path) -> usize {
    Manifest::load(outdir).map(|m| m.entries.len()).unwrap_or(0)
}

#[test]
fn a_batch_killed_at_several_points_leaves_complete_outputs_and_resumes() {
    let dir = scratch("kill");
    let lib = small_library(&dir);
    let total = 8;
    let out = dir.join("out");
    let args = |extra: &[&str]| {
        let mut a = vec![lib.to_str().unwrap().to_string(), "-o".into(), out.to_str().unwrap().to_string()];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    // Killed (SIGKILL) before anything is finished, after one clip, after four; then stopped
    // by SIGTERM after six. Each time only complete outputs, and the next run makes exactly the
    // clips not yet described.
    for (signal, after) in [("KILL", 0usize), ("KILL", 1), ("KILL", 4), ("TERM", 6)] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_cyclify"))
            .arg("batch")
            .args(args(&["--root", "in-place"]))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let start = std::time::Instant::now();
        loop {
            let journal = std::fs::read_to_string(out.join(JOURNAL_NAME)).unwrap_or_default();
            let lines = journal.lines().filter(|l| l.starts_with("{\"put\"")).count();
            let first_run_started = journal.lines().count() > 0 || out.join("index_files").is_dir();
            if (after == 0 && first_run_started) || (after > 0 && lines >= after) {
                break;
            }
            if child.try_wait().unwrap().is_some() || start.elapsed().as_secs() > 300 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let _ = Command::new("kill").args([format!("-{signal}"), child.id().to_string()]).status();
        let _ = child.wait();
        let manifest = check_only_complete(&out, signal == "KILL");
        let n = manifest.entries.len();
        assert!(n < total, "killed after {after}: the run had already finished ({n} described)");
        if signal == "TERM" {
            assert!(n >= after, "stopped after {after} clips but only {n} described");
        }
        let resumed = batch(&args(&["--root", "in-place"]).iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(made(&resumed).len(), total - n, "resumed after {n} of {total}\n{}", text(&resumed));
        let manifest = check_only_complete(&out, false);
        assert_eq!(manifest.entries.len(), total);
        assert!(!out.join(JOURNAL_NAME).exists(), "a finished run folds its journal into the manifest");
        check_outputs_read_back(&out, &manifest);
        // The next round starts from nothing again.
        let _ = std::fs::remove_dir_all(&out);
    }
    // A setting changed redoes every clip; the same again redoes none.
    let first = batch(&args(&[]).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(made(&first).len(), total);
    let changed = batch(&args(&["--root", "in-place"]).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(made(&changed).len(), total, "{}", text(&changed));
    let again = batch(&args(&["--root", "in-place"]).iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(made(&again).len(), 0);
    assert_eq!(described(&out), total);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn exit_status_says_whether_every_loop_met_the_bar() {
    let clips = common::shared_clips();
    let dir = scratch("status");
    let lib = dir.join("lib");
    std::fs::create_dir_all(&lib).unwrap();
    std::fs::copy(clips.join("cmu-bvh11/131_01.bvh"), lib.join("131_01.bvh")).unwrap();
    let out = dir.join("out");
    let run = || batch(&[lib.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
    let ok = run();
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok));
    assert!(String::from_utf8_lossy(&ok.stderr).is_empty(), "--quiet prints nothing while working");
    // A clip whose loop misses the bar (a take that turns and stops: no whole cycle within the
    // bar) is written, and the status is 3.
    std::fs::copy(clips.join("fbx/cmu-14_04.fbx"), lib.join("14_04.fbx")).unwrap();
    let missed = run();
    let m = Manifest::load(&out).unwrap();
    let verdict = m.entries.values().find(|e| e.name == "14_04.fbx").map(|e| e.verdict());
    if verdict == Some(cyclify::cli::manifest::Verdict::Missed) {
        assert_eq!(missed.status.code(), Some(3), "{}", text(&missed));
        assert!(out.join("14_04.loop.glb").is_file(), "a loop missing the bar is still written");
    }
    // A clip that cannot be read: status 1, its reason in the summary, the others kept.
    std::fs::write(lib.join("broken.bvh"), "HIERARCHY\nROOT Hips\n{\n").unwrap();
    let broken = run();
    assert_eq!(broken.status.code(), Some(1), "{}", text(&broken));
    let summary = String::from_utf8_lossy(&broken.stdout);
    assert!(summary.contains("broken.bvh"), "{summary}");
    assert!(out.join("131_01.loop.bvh").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A folder on a small file system of its own (tmpfs, mounted for the test: CI runs as root),
/// unmounted when dropped.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(dir: &Path, kib: u64) -> SmallDisk {
        std::fs::create_dir_all(dir).unwrap();
        let status = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(dir)
            .status()
            .expect("run mount");
        assert!(status.success(), "the full-disk test mounts a small tmpfs at {} and needs root to", dir.display());
        SmallDisk(dir.to_owned())
    }

    fn grow(&self, kib: u64) {
        let status = Command::new("mount")
            .args(["-o", &format!("remount,size={kib}k")])
            .arg(&self.0)
            .status()
            .expect("run mount");
        assert!(status.success());
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_stops_the_run_with_complete_outputs_and_the_next_run_resumes() {
    let dir = scratch("full");
    let lib = small_library(&dir);
    let disk = SmallDisk::mount(&dir.join("disk"), 700);
    let out = disk.0.join("out");
    let args = [lib.to_str().unwrap(), "-o", out.to_str().unwrap()];
    let full = batch(&args);
    assert_eq!(full.status.code(), Some(1), "{}", text(&full));
    assert!(String::from_utf8_lossy(&full.stderr).contains("No space left on device"), "{}", text(&full));
    let manifest = check_only_complete(&out, false);
    let done = manifest.entries.len();
    assert!(done < 8, "the disk was not full: {done} clips made");
    check_outputs_read_back(&out, &manifest);
    disk.grow(64 * 1024);
    let resumed = batch(&args);
    assert_eq!(made(&resumed).len(), 8 - done, "{}", text(&resumed));
    assert_eq!(check_only_complete(&out, false).entries.len(), 8);
    drop(disk);
    let _ = std::fs::remove_dir_all(&dir);
}
