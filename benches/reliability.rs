//! Scale benchmarks: BVH writing throughput, and `cyclify loop`'s path (read the file, detect,
//! choose the cycle, every method, write the loop) on one-hour 120 fps takes, one walking and
//! one standing still. The takes are made from the shared clips (`../shared/clips`) and
//! written under the system's temporary folder for the run, then removed.
//!
//! Targets: writing at least 200 MB/s; `loop` on a one-hour take within 3 s. Memory (1.5 GB
//! for `loop` on the hour, a few hundred MB for `report` over 10,000 files) is measured with
//! `scripts/scale.sh` (`/usr/bin/time -v` on the binary).

mod common;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use cyclify::cyclify::{Cyclifier, CyclifyOptions, RootMode, stream};
use cyclify::events::EventOptions;
use cyclify::formats::write_bvh_to;
use cyclify::model::Clip;
use std::hint::black_box;
use std::path::{Path, PathBuf};

const HOUR_FRAMES: usize = 432_000;

/// An hour when measuring (`cargo bench`), a minute when the suite only checks that the
/// benchmarks run (`cargo test --all-targets`, no `--bench` argument).
fn take_frames() -> usize {
    if std::env::args().any(|a| a == "--bench") { HOUR_FRAMES } else { HOUR_FRAMES / 60 }
}

/// A walk for an hour: a loop of the Nikki medium walk (24 joints), repeated with the root
/// carried on.
fn walking_hour() -> Clip {
    let walk = common::clip("animation-toolkit/nikki/120_Nikki_MedWalk.bvh");
    let c = Cyclifier::new(&walk, &EventOptions::default(), None).unwrap();
    let r = c.run(&CyclifyOptions::default()).unwrap();
    let n = r.result.clip.frame_count();
    let long = stream(&c.rig, &r.result, take_frames().div_ceil(n), RootMode::Travel).unwrap();
    long.slice(0, take_frames())
}

/// Someone standing still for an hour: the first pose of CMU 131_01 (31 joints), swaying by a
/// few millimetres with a 4-second period.
fn standing_hour() -> Clip {
    let c = common::clip("cmu-bvh11/131_01.bvh");
    let sk = c.skeleton_arc().clone();
    let rotations: Vec<_> = (0..take_frames()).flat_map(|_| c.frame_rotations(0).to_vec()).collect();
    let nt = sk.translated_joints().len();
    let translations: Vec<_> = (0..take_frames())
        .flat_map(|f| {
            let mut t = c.translations()[..nt].to_vec();
            t[0].x += 0.05 * (std::f32::consts::TAU * f as f32 / 480.0).sin();
            t
        })
        .collect();
    Clip::new(sk, c.frame_time_secs(), rotations, translations).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("cyclify-bench-{}-{name}", std::process::id()))
}

/// A clip played `times` times over, frames only (the root jumps back at each repeat).
fn repeated(c: &Clip, times: usize) -> Clip {
    let rotations = c.rotations().repeat(times);
    let translations = c.translations().repeat(times);
    Clip::new(c.skeleton_arc().clone(), c.frame_time_secs(), rotations, translations).unwrap()
}

fn write(c: &mut Criterion) {
    // Two layouts: six channels on every joint (Nikki, 24 joints) and positions on the root
    // only (CMU, 31 joints), about a minute at 120 fps each.
    let takes = [
        ("six_channels_24_joints", common::one_minute_take()),
        ("root_positions_31_joints", repeated(&common::clip("cmu-bvh11/131_01.bvh"), 8)),
    ];
    let mut g = c.benchmark_group("bvh_write_one_minute_120fps");
    g.sample_size(20);
    let path = scratch("write.bvh");
    for (name, take) in &takes {
        let mut bytes = Vec::new();
        write_bvh_to(take, &mut bytes).unwrap();
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function(format!("{name}/to_memory"), |b| {
            b.iter(|| {
                bytes.clear();
                write_bvh_to(black_box(take), &mut bytes).unwrap();
            })
        });
        g.bench_function(format!("{name}/to_file_atomically"), |b| {
            b.iter(|| cyclify::io::write_clip(&path, black_box(take), &cyclify::io::WriteOptions::default()).unwrap())
        });
    }
    let _ = std::fs::remove_file(&path);
    g.finish();
}

/// What `cyclify loop IN -o OUT` does, default settings.
fn loop_file(input: &Path, output: &Path) -> usize {
    let file = cyclify::io::read_clip(input).unwrap();
    let c = Cyclifier::new(&file.clip, &EventOptions::default(), None).unwrap();
    let r = c.run(&CyclifyOptions::default()).unwrap();
    let out = stream(&c.rig, &r.result, 1, RootMode::Travel).unwrap();
    cyclify::io::write_clip(output, &out, &cyclify::io::WriteOptions::default()).unwrap();
    out.frame_count()
}

fn one_hour(c: &mut Criterion) {
    let mut g = c.benchmark_group("loop_one_hour_120fps");
    g.sample_size(10);
    for (name, make) in [("walking", walking_hour as fn() -> Clip), ("standing_still", standing_hour)] {
        let input = scratch(&format!("{name}.bvh"));
        let output = scratch(&format!("{name}.loop.bvh"));
        cyclify::io::write_clip(&input, &make(), &cyclify::io::WriteOptions::default()).unwrap();
        g.throughput(Throughput::Bytes(std::fs::metadata(&input).unwrap().len()));
        g.bench_function(name, |b| b.iter(|| loop_file(black_box(&input), &output)));
        let _ = std::fs::remove_file(&input);
        let _ = std::fs::remove_file(&output);
    }
    g.finish();
}

criterion_group!(benches, write, one_hour);
criterion_main!(benches);
