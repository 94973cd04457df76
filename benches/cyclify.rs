//! Cyclification benchmarks: one technique on a 120-frame, 31-joint cycle; `auto` on a
//! one-minute 120 fps take including cycle extraction; the fidelity figures' own cost on that
//! take, and what measuring the take adds to the key-event step it runs beside; `cyclify report` over every shared clip (reading, detection, every method, in
//! parallel). They read `../shared/clips`.

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use cyclify::cyclify::{
    CycleEvents, Cyclifier, CyclifyOptions, Limbs, Neighbours, Rig, Take, WeightCurve, features, guided, mirrored,
};
use cyclify::events::EventOptions;
use cyclify::kinematics::FootChoice;
use cyclify::kinematics::forward_kinematics;
use std::hint::black_box;

fn technique(c: &mut Criterion) {
    // CMU 131_01: 31 joints at 120 fps; a cycle of 120 frames (1 s) in its walking part.
    let take = common::clip("cmu-bvh11/131_01.bvh");
    let rig = Rig::new(&take, &FootChoice::Auto).unwrap();
    let cycle = CycleEvents::new(vec![4.0, 4.25, 4.5, 4.75, 5.0]).unwrap();
    let data = (0.0, take.duration_secs());
    // The cycle and the one before it, as events.
    let events = [3.0, 3.25, 3.5, 3.75, 4.0, 4.25, 4.5, 4.75, 5.0];
    let mut g = c.benchmark_group("technique_120_frames_31_joints");
    g.bench_function("mirrored", |b| {
        b.iter(|| mirrored(&rig, black_box(&take), &cycle, WeightCurve::Smoothstep).unwrap())
    });
    g.bench_function("guided", |b| {
        b.iter(|| {
            guided(
                &rig,
                black_box(&take),
                &cycle,
                0.2,
                WeightCurve::Smoothstep,
                false,
                &Neighbours { data, events: &events },
            )
            .unwrap()
        })
    });
    g.finish();
}

fn auto(c: &mut Criterion) {
    let take = common::one_minute_take();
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

/// What the fidelity figures cost on their own, measured on the one-minute take: the take's
/// pose features and nearest-pose index, and the figures of every method's loop of `auto`.
/// In `auto` the take is measured while the key events are found and the loops' figures on
/// all cores, so this (done serially) is the most they add to it.
fn fidelity(c: &mut Criterion) {
    let take = common::one_minute_take();
    let cy = Cyclifier::new(&take, &EventOptions::default(), None).unwrap();
    let report = cy.run(&CyclifyOptions::default()).unwrap();
    let poses = forward_kinematics(&take);
    let loops: Vec<_> = report
        .results
        .iter()
        .filter_map(|m| m.outcome.as_ref().ok())
        .map(|(p, _)| features(&cy.rig, &p.clip))
        .collect();
    let mut g = c.benchmark_group("fidelity_figures_one_minute_120fps");
    g.sample_size(10);
    g.bench_function("take_index", |b| {
        b.iter(|| Take::of_poses(&cy.rig, black_box(&take), &poses, 0..take.frame_count()))
    });
    g.bench_function(format!("pose_deviation_of_{}_loops", loops.len()), |b| {
        b.iter(|| loops.iter().map(|f| cy.take.pose_deviation(black_box(f), cy.take_first)).sum::<f32>())
    });
    let limbs = Limbs::of(&cy.rig);
    g.bench_function(format!("laterality_of_{}_loops", loops.len()), |b| {
        b.iter(|| loops.iter().map(|f| limbs.speeds(black_box(f), take.frame_time_secs()).len()).sum::<usize>())
    });
    // As `auto` runs it: the take measured on a second core while the key events are found.
    // The difference between these two is what the take's measurement adds to auto's time.
    g.bench_function("key_events_alone", |b| {
        b.iter(|| cyclify::events::analyse(black_box(&take), &poses, &EventOptions::default()).unwrap())
    });
    g.bench_function("key_events_with_take_index_alongside", |b| {
        b.iter(|| {
            rayon::join(
                || cyclify::events::analyse(black_box(&take), &poses, &EventOptions::default()).unwrap(),
                || Take::of_poses(&cy.rig, black_box(&take), &poses, 0..take.frame_count()),
            )
        })
    });
    g.finish();
}

fn report(c: &mut Criterion) {
    let files = cyclify::cli::bvh_files(&[common::clips_dir()]).unwrap();
    let mut g = c.benchmark_group("report_all_shared_clips");
    g.sample_size(10);
    g.bench_function(format!("{}_clips", files.len()), |b| {
        b.iter(|| cyclify::cli::report_rows(black_box(&files), &EventOptions::default(), None))
    });
    g.finish();
}

criterion_group!(benches, technique, auto, fidelity, report);
criterion_main!(benches);
