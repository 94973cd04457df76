//! Cyclification benchmarks: one technique on a 120-frame, 31-joint cycle; `auto` on a
//! one-minute 120 fps take including cycle extraction; the fidelity figures' own work in that
//! `auto` (their share of it), and what measuring the take adds to the key-event step it runs
//! beside; `cyclify report` over every shared clip (reading, detection, every method, in
//! parallel). They read `../shared/clips`.

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use cyclify::cyclify::{
    Changes, CycleEvents, Cyclifier, CyclifyOptions, Limbs, Method, Neighbours, Rig, Take, WeightCurve, features,
    guided, mirrored,
};
use cyclify::events::EventOptions;
use cyclify::kinematics::FootChoice;
use cyclify::kinematics::forward_kinematics;
use rayon::prelude::*;
use std::hint::black_box;
use std::time::{Duration, Instant};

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

/// The fidelity figures' share of `auto`, measured: exactly the fidelity work `auto` does on the
/// one-minute take (`all_of_auto`), to set beside `auto_one_minute_120fps` (share = the one over
/// the other, both measured in the same run). That work is: the take's pose features and nearest-pose index built once
/// (`Take::of_poses` over the frames `auto` measures); the raw cut's limb speeds (twice: for the
/// reference's laterality and for the category's one-sided test); interior pop and
/// acceleration, turn error and laterality (`Reference::fidelity`) of each loop `auto` weighs:
/// the eight methods' loops, and the four techniques' a second time (each is measured with and
/// without leg IK before one is kept; both are as long, and this work does not depend on the
/// poses); and the pose deviation (`Reference::pose_deviation`) of the eight loops kept. The
/// functions are the ones `auto` calls, on the same data; the pose features and frame-to-frame
/// changes they take are the seam figures' and are computed outside the timing.
///
/// Measuring `auto` with the figures switched off instead would change what it measures: the
/// figures take part in its choice (a different method, or the next cycles tried), so the
/// difference would not be their cost. Here, as in `auto`, the take is built on all cores and
/// the loops are measured on all cores (there, beside the methods' other work); but in `auto`
/// the take is built beside the key events, which it then shares the cores with, so this is
/// the most the figures add to `auto`. What building the take beside the key events adds to
/// that step is measured too (`key_events_alone` and `key_events_with_take_index_alongside`),
/// and the loops' part alone (`loops_of_auto`): what the figures add to `auto` is about that
/// difference plus `loops_of_auto`, and at most `all_of_auto`.
fn fidelity(c: &mut Criterion) {
    let take = common::one_minute_take();
    let options = CyclifyOptions::default();
    let cy = Cyclifier::new(&take, &EventOptions::default(), None).unwrap();
    let report = cy.run(&options).unwrap();
    // A report whose most typical cycle met the bar: `auto` measured that one cycle only.
    assert!(report.after.meets_bar(), "auto tried more than one cycle of the take");
    let poses = forward_kinematics(&cy.clip);
    let reference = cy.reference(&report.raw, &report.cycle);
    let dt = cy.clip.frame_time_secs();
    let raw_features = features(&cy.rig, &report.raw.clip);
    let limbs = Limbs::of(&cy.rig);
    let is_technique = |m: Method| matches!(m, Method::Guided | Method::Mirror | Method::Reverse | Method::Rest);
    // Each kept loop with its pose features, and how many times `auto` measured its like.
    let loops: Vec<_> = report
        .results
        .iter()
        .filter_map(|r| {
            r.outcome.as_ref().ok().map(|(p, _)| {
                let f = features(&cy.rig, &p.clip);
                let changes = Changes::of(&f);
                (p, f, changes, 1 + is_technique(r.method) as usize)
            })
        })
        .collect();
    let mut g = c.benchmark_group("fidelity_figures_one_minute_120fps");
    g.sample_size(10);
    // The loops' part: the raw cut's limb speeds, then every loop's figures on all cores.
    let loops_part = || {
        let raw_speeds = [limbs.speeds(&raw_features, dt), limbs.speeds(&raw_features, dt)];
        let deviation: f32 = loops
            .par_iter()
            .map(|(piece, f, changes, times)| {
                for _ in 0..*times {
                    black_box(reference.fidelity(&cy.rig, piece, black_box(f), black_box(changes)));
                }
                reference.pose_deviation(black_box(f))
            })
            .sum();
        (raw_speeds, deviation)
    };
    // Each timed body once, for the benchmarks below and for their paired round.
    let take_index = || Take::of_poses(&cy.rig, &cy.clip, black_box(&poses), cy.take_frames.clone());
    let all_of_auto = || (take_index(), loops_part());
    let key_events = || cyclify::events::analyse(black_box(&cy.clip), &poses, &EventOptions::default()).unwrap();
    // As `auto` runs it: the take measured on a second core while the key events are found.
    // The difference between this and the key events alone is what the take's measurement
    // adds to auto's time.
    let key_events_with_take = || rayon::join(key_events, take_index);
    let run_auto = || {
        let fresh = Cyclifier::new(black_box(&take), &EventOptions::default(), None).unwrap();
        fresh.run(&options).unwrap()
    };
    g.bench_function("all_of_auto", |b| b.iter(all_of_auto));
    g.bench_function("loops_of_auto", |b| b.iter(loops_part));
    g.bench_function("take_index", |b| b.iter(take_index));
    g.bench_function(format!("pose_deviation_of_{}_loops", loops.len()), |b| {
        b.iter(|| loops.iter().map(|(_, f, _, _)| reference.pose_deviation(black_box(f))).sum::<f32>())
    });
    g.bench_function("key_events_alone", |b| b.iter(key_events));
    g.bench_function("key_events_with_take_index_alongside", |b| b.iter(key_events_with_take));
    // The same, paired: each round times `auto` and then each of the figures' parts above, so
    // that every share is taken between runs made moments apart (this machine's speed drifts
    // between benchmarks run one after the other). The figures' own work is reported as the
    // time; the shares are printed after the group.
    let rounds = std::cell::RefCell::new(Vec::<[f64; 5]>::new());
    g.bench_function("paired_with_auto", |b| {
        b.iter_custom(|iters| {
            let mut figures = Duration::ZERO;
            for _ in 0..iters {
                let timed = |f: &dyn Fn()| {
                    let t = Instant::now();
                    f();
                    t.elapsed()
                };
                let auto = timed(&|| drop(black_box(run_auto())));
                let all = timed(&|| drop(black_box(all_of_auto())));
                let alone = timed(&|| drop(black_box(key_events())));
                let beside = timed(&|| drop(black_box(key_events_with_take())));
                let loops = timed(&|| drop(black_box(loops_part())));
                figures += all;
                rounds.borrow_mut().push([auto, all, alone, beside, loops].map(|d| d.as_secs_f64()));
            }
            figures
        })
    });
    g.finish();
    let rounds = rounds.into_inner();
    if !rounds.is_empty() {
        // Median and quartiles of a share over the rounds.
        let spread = |share: &dyn Fn(&[f64; 5]) -> f64| {
            let mut v: Vec<f64> = rounds.iter().map(share).collect();
            v.sort_by(f64::total_cmp);
            let at = |q: f64| 100.0 * v[((v.len() - 1) as f64 * q).round() as usize];
            format!("{:.1}% [{:.1}, {:.1}]", at(0.5), at(0.25), at(0.75))
        };
        let added = |r: &[f64; 5]| (r[3] - r[2]).max(0.0) + r[4];
        let median = |i: usize| {
            let mut v: Vec<f64> = rounds.iter().map(|r| r[i]).collect();
            v.sort_by(f64::total_cmp);
            1e3 * v[v.len() / 2]
        };
        println!(
            "medians (ms): auto {:.2}, figures' own work {:.2}, key events alone {:.2}, with the take beside {:.2}, loops' part {:.2}",
            median(0),
            median(1),
            median(2),
            median(3),
            median(4)
        );
        println!(
            "fidelity figures, paired with auto over {} rounds (median [quartiles]): own work {} of auto, {} over auto \
             without it; added inside auto (take beside the key events, then the loops' part) {} over auto without it",
            rounds.len(),
            spread(&|r| r[1] / r[0]),
            spread(&|r| r[1] / (r[0] - r[1])),
            spread(&|r| added(r) / (r[0] - added(r))),
        );
    }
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
