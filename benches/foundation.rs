//! Foundation benchmarks: BVH parsing, forward kinematics, key events.
//! They read `../shared/clips` (or `$CYCLIFY_CLIPS`).

mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use cyclify::events::{EventOptions, analyse};
use cyclify::formats::read_bvh;
use cyclify::kinematics::forward_kinematics;
use std::hint::black_box;

/// The largest shared clip's name and bytes.
fn largest() -> (String, Vec<u8>) {
    let path = common::clips_dir().join(common::LARGEST);
    (path.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&path).expect("read clip"))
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
    let clip = common::one_minute_take();
    let poses = forward_kinematics(&clip);
    let opts = EventOptions::default();
    c.bench_function("key_events_one_minute_120fps", |b| b.iter(|| analyse(black_box(&clip), &poses, &opts).unwrap()));
}

criterion_group!(benches, parse, kinematics, key_events);
criterion_main!(benches);
