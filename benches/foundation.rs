//! Foundation benchmarks: BVH parsing, forward kinematics, key events.
//! They read `../shared/clips` (or `$CYCLIFY_CLIPS`).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use cyclify::events::{EventOptions, analyse};
use cyclify::formats::read_bvh;
use cyclify::kinematics::forward_kinematics;
use cyclify::model::Clip;
use std::hint::black_box;
use std::path::PathBuf;

fn clips_dir() -> PathBuf {
    let dir = std::env::var_os("CYCLIFY_CLIPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/clips"));
    assert!(dir.is_dir(), "the benchmarks need the shared clips at {}", dir.display());
    dir
}

/// The largest shared clip (120_Nikki_SlowWalk.bvh, 3.1 MB).
fn largest() -> (String, Vec<u8>) {
    let path = clips_dir().join("animation-toolkit/nikki/120_Nikki_SlowWalk.bvh");
    (path.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&path).expect("read clip"))
}

/// A one-minute take at 120 fps: the slow walk (20.8 s) three times over.
pub fn one_minute_take() -> Clip {
    let clip = read_bvh(&largest().1).unwrap().clip;
    let mut rotations = Vec::new();
    let mut translations = Vec::new();
    for _ in 0..3 {
        rotations.extend_from_slice(clip.rotations());
        translations.extend_from_slice(clip.translations());
    }
    Clip::new(clip.skeleton_arc().clone(), clip.frame_time_secs(), rotations, translations).unwrap()
}

fn parse(c: &mut Criterion) {
    let (name, bytes) = largest();
    let mut g = c.benchmark_group("bvh_parse");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function(BenchmarkId::from_parameter(name), |b| b.iter(|| read_bvh(black_box(&bytes)).unwrap()));
    g.finish();
}

fn kinematics(c: &mut Criterion) {
    let clip = read_bvh(&largest().1).unwrap().clip;
    let mut g = c.benchmark_group("forward_kinematics");
    g.throughput(Throughput::Elements((clip.frame_count() * clip.skeleton().len()) as u64));
    g.bench_function("joint_transforms", |b| b.iter(|| forward_kinematics(black_box(&clip))));
    g.finish();
}

fn key_events(c: &mut Criterion) {
    let clip = one_minute_take();
    let poses = forward_kinematics(&clip);
    let opts = EventOptions::default();
    c.bench_function("key_events_one_minute_120fps", |b| b.iter(|| analyse(black_box(&clip), &poses, &opts).unwrap()));
}

criterion_group!(benches, parse, kinematics, key_events);
criterion_main!(benches);
