//! Cyclification benchmarks: one technique on a 120-frame, 31-joint cycle; `auto` on a
//! one-minute 120 fps take including cycle extraction. They read `../shared/clips`.

use criterion::{Criterion, criterion_group, criterion_main};
use cyclify::cyclify::{CycleEvents, Cyclifier, CyclifyOptions, Rig, WeightCurve, guided, mirrored};
use cyclify::events::EventOptions;
use cyclify::kinematics::FootChoice;
use cyclify::model::Clip;
use std::hint::black_box;
use std::path::PathBuf;

fn clip(rel: &str) -> Clip {
    let dir = std::env::var_os("CYCLIFY_CLIPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/clips"));
    cyclify::io::read_clip(&dir.join(rel)).unwrap_or_else(|e| panic!("the benchmarks need the shared clips: {e}")).clip
}

/// A one-minute take at 120 fps: the 20.8 s slow walk three times over.
fn one_minute_take() -> Clip {
    let c = clip("animation-toolkit/nikki/120_Nikki_SlowWalk.bvh");
    let mut rotations = Vec::new();
    let mut translations = Vec::new();
    for _ in 0..3 {
        rotations.extend_from_slice(c.rotations());
        translations.extend_from_slice(c.translations());
    }
    Clip::new(c.skeleton_arc().clone(), c.frame_time_secs(), rotations, translations).unwrap()
}

fn technique(c: &mut Criterion) {
    // CMU 131_01: 31 joints at 120 fps; a cycle of 120 frames (1 s) in its walking part.
    let take = clip("cmu-bvh11/131_01.bvh");
    let rig = Rig::new(&take, &FootChoice::Auto).unwrap();
    let cycle = CycleEvents::new(vec![4.0, 4.25, 4.5, 4.75, 5.0]).unwrap();
    let data = (0.0, take.duration_secs());
    let mut g = c.benchmark_group("technique_120_frames_31_joints");
    g.bench_function("mirrored", |b| {
        b.iter(|| mirrored(&rig, black_box(&take), &cycle, WeightCurve::Smoothstep).unwrap())
    });
    g.bench_function("guided", |b| {
        b.iter(|| guided(&rig, black_box(&take), &cycle, 0.2, WeightCurve::Smoothstep, false, data).unwrap())
    });
    g.finish();
}

fn auto(c: &mut Criterion) {
    let take = one_minute_take();
    let mut g = c.benchmark_group("auto_one_minute_120fps");
    g.sample_size(10);
    g.bench_function("detect_extract_all_methods", |b| {
        b.iter(|| {
            let cy = Cyclifier::new(black_box(&take), &EventOptions::default(), None).unwrap();
            cy.run(&CyclifyOptions::default()).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, technique, auto);
criterion_main!(benches);
