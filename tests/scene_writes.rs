//! Writing scene files when things go wrong, through the binary: a `.gltf` and its `.bin`
//! interrupted at every system call of the write (killed, or the call failing as a full disk
//! fails it) and written by two processes at once always leave a pair that reads, the old one
//! or the new one whole; `report` writes its CSV quoted as CSV needs and shows control
//! characters in file names escaped; every shared glTF, GLB and FBX file loops and converts.

mod common;

use cyclify::io::read_clip;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cyclify");

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A walker of `frames` frames written as GLB.
fn walker_glb(path: &Path, frames: usize) {
    let clip = common::Walker { frames, ..Default::default() }.clip();
    cyclify::io::write_clip(path, &clip, &cyclify::io::WriteOptions::default()).unwrap();
}

/// Every joint value of a clip, for comparing two reads.
fn values(clip: &cyclify::model::Clip) -> Vec<f32> {
    clip.rotations()
        .iter()
        .flat_map(|q| q.to_array())
        .chain(clip.translations().iter().flat_map(|t| t.to_array()))
        .collect()
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-5)
}

/// The files of a folder but the hidden temporary ones, with their bytes.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    out.sort();
    out
}

#[test]
fn a_gltf_pair_interrupted_at_every_step_leaves_a_pair_that_reads() {
    assert!(
        Command::new("strace").arg("-V").output().is_ok_and(|o| o.status.success()),
        "this test needs strace (Debian package strace) to interrupt the write at each system call"
    );
    let dir = scratch("pair-interrupted");
    let (old_in, new_in) = (dir.join("old.glb"), dir.join("new.glb"));
    walker_glb(&old_in, 126);
    walker_glb(&new_in, 90);
    // The pair before, and the pair an uninterrupted write makes.
    let before = dir.join("before");
    std::fs::create_dir(&before).unwrap();
    let status = Command::new(BIN)
        .args(["convert".as_ref(), old_in.as_os_str(), "-o".as_ref()])
        .arg(before.join("out.gltf"))
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let old = values(&read_clip(&before.join("out.gltf")).unwrap().clip);
    let after = dir.join("after");
    std::fs::create_dir(&after).unwrap();
    let status = Command::new(BIN)
        .args(["convert".as_ref(), new_in.as_os_str(), "-o".as_ref()])
        .arg(after.join("out.gltf"))
        .output()
        .unwrap();
    assert!(status.status.success());
    let new = values(&read_clip(&after.join("out.gltf")).unwrap().clip);
    let work = dir.join("work");
    let mut runs = 0;
    let mut interrupted = 0;
    let mut outcomes = std::collections::BTreeMap::<String, (usize, usize)>::new();
    for (calls, how) in [
        ("openat", "signal=KILL"),
        ("openat", "error=ENOSPC"),
        ("write", "signal=KILL"),
        ("write", "error=ENOSPC"),
        ("fsync,fdatasync", "signal=KILL"),
        ("fsync,fdatasync", "error=EIO"),
        ("rename,renameat,renameat2", "signal=KILL"),
        ("rename,renameat,renameat2", "error=ENOSPC"),
        ("unlink,unlinkat", "signal=KILL"),
        ("unlink,unlinkat", "error=EIO"),
    ] {
        for when in 1.. {
            let _ = std::fs::remove_dir_all(&work);
            std::fs::create_dir(&work).unwrap();
            for (name, bytes) in contents(&before) {
                std::fs::write(work.join(name), bytes).unwrap();
            }
            let log = dir.join("strace.log");
            let out = Command::new("strace")
                .args(["-f", "-qq", "-o"])
                .arg(&log)
                .arg(format!("-etrace={calls}"))
                .arg(format!("-einject={calls}:{how}:when={when}"))
                .arg(BIN)
                .args(["convert".as_ref(), new_in.as_os_str(), "-o".as_ref()])
                .arg(work.join("out.gltf"))
                .output()
                .unwrap();
            runs += 1;
            let log = std::fs::read_to_string(&log).unwrap_or_default();
            let hit = log.contains("(INJECTED)") || log.contains("killed by SIGKILL");
            let read = read_clip(&work.join("out.gltf"));
            let label = format!("{calls} {how} at call {when}");
            let Ok(read) = read else {
                panic!(
                    "{label}: the pair no longer reads: {}\n{log}",
                    read.err().map(|e| e.to_string()).unwrap_or_default()
                )
            };
            let v = values(&read.clip);
            let is_old = close(&v, &old);
            assert!(is_old || close(&v, &new), "{label}: the pair reads as neither the old one nor the new one");
            if !hit {
                // The call was not made that many times: the write went through.
                assert!(out.status.success() && !is_old, "{label}: {}", String::from_utf8_lossy(&out.stderr));
                break;
            }
            interrupted += 1;
            let e = outcomes.entry(format!("{calls} {how}")).or_default();
            if is_old {
                e.0 += 1;
            } else {
                e.1 += 1;
            }
            // Failed calls end with a clean error naming the file (or, past the last rename, in
            // success); nothing but the buffer and the document is left in the folder.
            if how.starts_with("error") {
                // A clean end: never a panic; an error says so (a call the loader makes before
                // the program starts fails as the loader fails, status 127).
                let stderr = String::from_utf8_lossy(&out.stderr);
                let code = out.status.code();
                assert!(
                    matches!(code, Some(0) | Some(127)) || (code == Some(1) && stderr.contains("error:")),
                    "{label}: {:?} {stderr}",
                    out.status
                );
                let strays: Vec<String> = std::fs::read_dir(&work)
                    .unwrap()
                    .flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.starts_with('.'))
                    .collect();
                assert!(strays.is_empty(), "{label}: temporary files left: {strays:?}");
            }
            assert!(when < 400, "{label}: the write never got through");
        }
    }
    println!("{runs} runs, {interrupted} interrupted; per call and action: (old pair, new pair)");
    for (k, (o, n)) in &outcomes {
        println!("  {k}: {o} old, {n} new");
    }
    assert!(outcomes.values().any(|(o, _)| *o > 0) && outcomes.values().any(|(_, n)| *n > 0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn two_writers_of_one_gltf_leave_one_of_their_pairs() {
    let dir = scratch("pair-concurrent");
    let (a, b) = (dir.join("a.glb"), dir.join("b.glb"));
    walker_glb(&a, 126);
    walker_glb(&b, 90);
    let reference = |input: &Path, name: &str| {
        let out = dir.join(name);
        assert!(Command::new(BIN).arg("convert").arg(input).arg("-o").arg(&out).status().unwrap().success());
        values(&read_clip(&out).unwrap().clip)
    };
    let (va, vb) = (reference(&a, "ref-a.gltf"), reference(&b, "ref-b.gltf"));
    let out = dir.join("shared");
    std::fs::create_dir(&out).unwrap();
    for round in 0..12 {
        let spawn = |input: &Path| {
            Command::new(BIN).arg("convert").arg(input).arg("-o").arg(out.join("out.gltf")).spawn().unwrap()
        };
        let (mut x, mut y) = if round % 2 == 0 { (spawn(&a), spawn(&b)) } else { (spawn(&b), spawn(&a)) };
        assert!(x.wait().unwrap().success() && y.wait().unwrap().success());
        let v = values(&read_clip(&out.join("out.gltf")).unwrap_or_else(|e| panic!("round {round}: {e}")).clip);
        assert!(close(&v, &va) || close(&v, &vb), "round {round}: the pair is neither writer's");
        // The buffer of the document in place is there; the other writer's is gone.
        let bins: Vec<String> = contents(&out).into_iter().map(|(n, _)| n).filter(|n| n.ends_with(".bin")).collect();
        assert_eq!(bins.len(), 1, "round {round}: {bins:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_csv_is_quoted_and_names_reach_the_terminal_escaped() {
    let dir = scratch("report-text");
    let lib = dir.join("lib");
    std::fs::create_dir(&lib).unwrap();
    let text = cyclify::formats::write_bvh(&common::Walker { frames: 126, ..Default::default() }.clip());
    let names = ["a,b.bvh", "q\"uote.bvh", "new\nline.bvh", "esc\u{1b}[2Jclear.bvh", "plain.bvh"];
    for n in names {
        std::fs::write(lib.join(n), &text).unwrap();
    }
    std::fs::write(lib.join("bad\u{1b}]0;title\u{7}.bvh"), "HIERARCHY\nROOT x\n").unwrap();
    let csv = dir.join("table.csv");
    let out = Command::new(BIN).arg("report").arg(&lib).arg("--csv").arg(&csv).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    // The broken file fails the report (exit 1) after every other clip is reported.
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    for t in [&stdout, &stderr] {
        assert!(!t.chars().any(|c| c.is_control() && c != '\n' && c != '\t'), "a control character shown raw:\n{t}");
    }
    assert!(stdout.contains("esc\\u{1b}[2Jclear.bvh") && stdout.contains("new\\nline.bvh"), "{stdout}");
    assert!(stderr.contains("bad\\u{1b}]0;title\\u{7}.bvh"), "{stderr}");
    // Read back with a CSV reader, every clip's path is exactly its file's.
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header = reader.headers().unwrap().clone();
    assert_eq!(&header[0], "clip");
    let mut clips = std::collections::BTreeSet::new();
    for row in reader.records() {
        let row = row.unwrap();
        assert_eq!(row.len(), header.len());
        clips.insert(row[0].to_string());
    }
    let expected: std::collections::BTreeSet<String> =
        names.iter().map(|n| lib.join(n).to_string_lossy().into_owned()).collect();
    assert_eq!(clips, expected);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_shared_scene_file_loops_and_converts() {
    let clips = common::shared_clips();
    let dir = scratch("shared-scenes");
    let mut files: Vec<PathBuf> = ["gltf", "fbx"]
        .iter()
        .flat_map(|d| std::fs::read_dir(clips.join(d)).unwrap().flatten().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "glb" || e == "gltf" || e == "fbx"))
        .collect();
    files.sort();
    assert!(files.len() >= 9, "{files:?}");
    for f in &files {
        let source = read_clip(f).unwrap_or_else(|e| panic!("{e}"));
        for (sub, ext) in [("convert", "glb"), ("convert", "gltf"), ("loop", "glb"), ("loop", "bvh")] {
            let out = dir.join(format!("{}.{sub}.{ext}", f.file_name().unwrap().to_string_lossy()));
            let o = Command::new(BIN).arg(sub).arg(f).arg("-o").arg(&out).output().unwrap();
            // `loop` exits 3 when it wrote a loop that misses the whole bar: written all the same.
            let written = o.status.success() || (sub == "loop" && o.status.code() == Some(3));
            assert!(written, "{sub} {}: {}", f.display(), String::from_utf8_lossy(&o.stderr));
            let back = read_clip(&out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
            assert_eq!(back.clip.skeleton().len(), source.clip.skeleton().len(), "{}", out.display());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
