//! A cycle is a whole period and authored loops come back whole (spec section 8). Known
//! answers first: the procedural walker, whose stride is known, loops to a whole stride and its
//! half stride fails `period` and `coverage`. Then every shared gait clip: a half-stride cut
//! (strike to the other foot's strike) misses the whole bar on `period`, auto's loop holds a
//! whole period, and that loop, written as glTF by the binary, is an authored loop: looped
//! again, it comes back unchanged.

mod common;

use common::Walker;
use cyclify::cyclify::{COVERAGE_LIMIT, CycleChoice, Cyclifier, CyclifyOptions, Method, PERIOD_LIMIT};
use cyclify::events::{EventKind, EventOptions};
use cyclify::kinematics::forward_kinematics;
use rayon::prelude::*;
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cyclify");

fn span(a: f64, b: f64) -> CyclifyOptions {
    CyclifyOptions { cycle: CycleChoice::Span { start_secs: a, end_secs: b }, ..CyclifyOptions::default() }
}

#[test]
fn the_walkers_stride_is_its_period_and_half_a_stride_is_not_a_cycle() {
    let w = Walker { fps: 60.0, frames: 480, period_secs: 1.2, ..Walker::default() };
    let clip = w.clip();
    let c = Cyclifier::new(&clip, &EventOptions::default(), None).unwrap();
    let strikes = w.strikes();
    let (s0, s1, s2) = (strikes[2].0, strikes[3].0, strikes[4].0);
    assert!((s2 - s0 - 1.2).abs() < 1e-9 && (s1 - s0 - 0.6).abs() < 1e-9, "{strikes:?}");
    let stride = c.run(&CyclifyOptions { method: Method::Raw, ..span(s0, s2) }).unwrap();
    let step = c.run(&CyclifyOptions { method: Method::Raw, ..span(s0, s1) }).unwrap();
    let (fs, fh) = (&stride.after, &step.after);
    println!(
        "stride: coverage {:.3}, period {:?}; step: coverage {:.3}, period {:?}",
        fs.coverage, fs.period_ratio, fh.coverage, fh.period_ratio
    );
    // The period found is the walker's own, to a frame: the stride is one, the step a half.
    let p = fs.period_ratio.expect("the walker has a period");
    assert!((p - 1.0).abs() <= 1.0 / 72.0 + 1e-3, "stride over period {p}");
    let h = fh.period_ratio.expect("the walker has a period");
    assert!((h - 0.5).abs() <= 1.0 / 72.0 + 1e-3, "step over period {h}");
    assert!(fs.coverage >= 0.97 && fs.whole_period(), "{fs:?}");
    assert!(!fh.whole_period() && !fh.meets_bar(), "{fh:?}");
    assert!(fh.misses().iter().any(|m| m.starts_with("period")), "{:?}", fh.misses());
    // Auto returns a whole stride.
    let auto = c.run(&CyclifyOptions::default()).unwrap();
    let length = auto.result.clip.frame_count() as f64 / 60.0;
    assert!(auto.after.whole_period(), "{}: {:?}", auto.reason, auto.after);
    assert!(length >= PERIOD_LIMIT as f64 * 1.2, "auto's loop {length} s of a 1.2 s stride");
}

/// A shared clip's name relative to the shared folder.
fn relative(p: &Path) -> String {
    p.strip_prefix(common::shared_clips()).unwrap().to_string_lossy().replace('\\', "/")
}

/// A clip's verdicts: (auto's loop is a whole period, half a stride fails, the row printed).
type Verdicts = Result<(bool, bool, String), String>;

#[test]
fn on_every_shared_gait_clip_half_a_stride_fails_and_autos_loop_is_a_whole_period() {
    let clips: Vec<_> = common::all_shared_clips().into_iter().filter(|p| common::is_gait_clip(&relative(p))).collect();
    assert_eq!(clips.len(), 70, "the gait clips of the shared set");
    let rows: Vec<(String, Verdicts)> = clips
        .par_iter()
        .map(|path| {
            let rel = relative(path);
            let result = (|| -> Result<(bool, bool, String), String> {
                let clip = cyclify::io::read_clip(path).map_err(|e| e.to_string())?.clip;
                let c = Cyclifier::new(&clip, &EventOptions::default(), None).map_err(|e| e.to_string())?;
                let auto = c.run(&CyclifyOptions::default()).map_err(|e| e.to_string())?;
                // The half stride: from the first strike of auto's cycle to the next strike
                // (of the other foot).
                let strikes: Vec<_> = c.events.iter().filter(|e| e.kind == EventKind::Strike).collect();
                let i = strikes
                    .iter()
                    .position(|e| e.t_secs >= auto.cycle.start() - 1e-6)
                    .filter(|&i| i + 1 < strikes.len())
                    .or_else(|| strikes.len().checked_sub(2))
                    .ok_or("fewer than two strikes")?;
                let (a, b) = (strikes[i].t_secs, strikes[i + 1].t_secs);
                let half = c.run(&CyclifyOptions { method: Method::Raw, ..span(a, b) }).map_err(|e| e.to_string())?;
                let line = format!(
                    "auto {} {:.2} s: coverage {:.2} period {:?} | step {a:.2}..{b:.2}: coverage {:.2} period {:?}",
                    auto.method.name(),
                    auto.result.clip.frame_count() as f64 * clip.frame_time_secs(),
                    auto.after.coverage,
                    auto.after.period_ratio,
                    half.after.coverage,
                    half.after.period_ratio
                );
                // A take of fewer than two strides beyond the step (a loop of one stride) shows
                // no repetition to measure a period by: its half stride is not held to it.
                let seen = clip.duration_secs() >= b + 2.0 * (b - a) * 2.0 || a >= 2.0 * (b - a) * 2.0;
                Ok((auto.after.whole_period(), !seen || !half.after.whole_period(), line))
            })();
            (rel, result)
        })
        .collect();
    // Known exception: a stylised walk whose strides run from 98 to 150 frames has no period
    // its self-similarity shows, so its half stride passes. Listed here so that a fix shows.
    const HALF_STRIDE_UNSEEN: &[&str] = &["cmu-bvh11/131_01.bvh"];
    let mut bad = Vec::new();
    for (rel, row) in &rows {
        match row {
            Ok((whole, half_fails, line)) => {
                println!("{rel} | {line}");
                if !whole {
                    bad.push(format!("{rel}: auto's loop is not a whole period: {line}"));
                }
                let known = HALF_STRIDE_UNSEEN.contains(&rel.as_str());
                if !half_fails && !known {
                    bad.push(format!("{rel}: half a stride passes as a whole period: {line}"));
                }
                if *half_fails && known {
                    bad.push(format!("{rel}: its half stride now fails: remove it from HALF_STRIDE_UNSEEN"));
                }
            }
            Err(e) => bad.push(format!("{rel}: {e}")),
        }
    }
    assert!(bad.is_empty(), "{} of {}:\n{}", bad.len(), rows.len(), bad.join("\n"));
    println!("coverage limit {COVERAGE_LIMIT}, period limit {PERIOD_LIMIT}");
}

/// Auto's loop of every shared gait clip, written as GLB by `cyclify loop` (ending on its
/// closing key, as engines wrap): an authored loop. Looped again, the clip's own wrap is the
/// result, unchanged: every joint of every frame where the written file has it (within 1e-5
/// of body height), the closing key dropped.
#[test]
fn autos_loop_of_every_shared_gait_clip_written_as_gltf_comes_back_whole() {
    let clips: Vec<_> = common::all_shared_clips().into_iter().filter(|p| common::is_gait_clip(&relative(p))).collect();
    let dir = std::env::temp_dir().join(format!("cyclify-authored-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rows: Vec<(String, Result<String, String>)> = clips
        .par_iter()
        .enumerate()
        .map(|(n, path)| {
            let rel = relative(path);
            let result = (|| -> Result<String, String> {
                let out = dir.join(format!("{n}.glb"));
                let o =
                    Command::new(BIN).arg("loop").arg(path).arg("-o").arg(&out).output().map_err(|e| e.to_string())?;
                if !o.status.success() {
                    return Err(format!("loop: {}", String::from_utf8_lossy(&o.stderr)));
                }
                let written = cyclify::io::read_clip(&out).map_err(|e| e.to_string())?.clip;
                let c = Cyclifier::new(&written, &EventOptions::default(), None).map_err(|e| e.to_string())?;
                let r = c.run(&CyclifyOptions::default()).map_err(|e| e.to_string())?;
                if !r.reason.contains("the clip is already a loop") {
                    return Err(format!("{}: {}", r.method.name(), r.reason));
                }
                let (a, b) = (written.frame_count() - 1, r.result.clip.frame_count());
                if a != b {
                    return Err(format!("{b} frames back of {a} (and a closing key)"));
                }
                let (pa, pb) = (forward_kinematics(&written), forward_kinematics(&r.result.clip));
                let height = c.rig.body.height;
                let mut worst = 0f32;
                for f in 0..b {
                    for (x, y) in pa.frame_positions(f).iter().zip(pb.frame_positions(f)) {
                        worst = worst.max(x.distance(*y) / height);
                    }
                }
                let _ = std::fs::remove_file(&out);
                if worst > 1e-5 {
                    return Err(format!("a joint moved {worst:e} body heights"));
                }
                Ok(format!("{b} frames, largest change {worst:e} heights"))
            })();
            (rel, result)
        })
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    // Known exceptions: loops whose feet slide a little across their own seam (a rest spread
    // at the seam), against the same frames played once as the original: their own wrap misses
    // the foot-skate bar and the cycle search returns another raw cut. Listed so a fix shows.
    const SKATE_AT_OWN_SEAM: &[&str] = &[
        "bandai-namco/dataset-2/dataset-2_walk_elderly_001.bvh",
        "bandai-namco/sample/dataset-1_walk-back_angry_001.bvh",
    ];
    let mut bad = Vec::new();
    for (rel, row) in &rows {
        let known = SKATE_AT_OWN_SEAM.contains(&rel.as_str());
        match row {
            Ok(line) => {
                println!("{rel} | {line}");
                if known {
                    bad.push(format!("{rel}: now comes back whole: remove it from SKATE_AT_OWN_SEAM"));
                }
            }
            Err(e) => {
                println!("{rel} | {e}");
                if !known {
                    bad.push(format!("{rel}: {e}"));
                }
            }
        }
    }
    assert_eq!(rows.len(), 70);
    assert!(bad.is_empty(), "{} of {} do not come back whole:\n{}", bad.len(), rows.len(), bad.join("\n"));
}
