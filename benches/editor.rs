//! Editor benchmarks on a one-minute 120 fps take: the core's rerun after an event drag (it
//! runs on the worker thread), and the UI's own frame (layout, plots, view) with that take
//! loaded. They read `../shared/clips`.

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use cyclify::app::EditorApp;
use cyclify::app::worker::{Job, compute};
use egui_kittest::Harness;
use std::path::PathBuf;
use std::sync::Arc;

/// Writes the slow walk three times over (62 s at 120 fps) as a BVH file and returns its path.
fn one_minute_file() -> PathBuf {
    let take = common::one_minute_take();
    let path = std::env::temp_dir().join(format!("cyclify-bench-{}.bvh", std::process::id()));
    cyclify::io::write_clip(&path, &take, &cyclify::io::WriteOptions::default()).unwrap();
    path
}

fn rerun_after_drag(c: &mut Criterion) {
    let path = one_minute_file();
    let mut app = EditorApp::headless(None);
    app.open(&path);
    let doc = app.document.as_mut().unwrap();
    let i = doc.events.len() / 2;
    let t = doc.events[i].t_secs;
    doc.move_event(i, t + 0.02);
    let job = Job {
        revision: 1,
        clip: Arc::new(doc.clip.clone()),
        events: Some(doc.events.clone()),
        options: doc.settings.options(),
        root_mode: doc.settings.root_mode,
        repeats: 3,
    };
    let mut g = c.benchmark_group("editor_one_minute_120fps");
    g.sample_size(10);
    g.bench_function("rerun_after_event_drag", |b| b.iter(|| compute(&job).unwrap()));
    g.finish();
}

fn ui_frame(c: &mut Criterion) {
    let path = one_minute_file();
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(&path);
    let mut h = Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    let mut g = c.benchmark_group("editor_one_minute_120fps");
    g.bench_function("ui_frame", |b| b.iter(|| h.step()));
    g.finish();
}

criterion_group!(benches, rerun_after_drag, ui_frame);
criterion_main!(benches);
