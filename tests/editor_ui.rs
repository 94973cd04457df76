//! The editor driven through its UI by egui_kittest: by accessibility labels, keyboard and
//! pointer events, with the core computed in place (no worker thread) so every step settles.
#![cfg(feature = "gui")]

use cyclify::app::{BUNDLED_CLIP, EditorApp};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use std::path::PathBuf;

/// A copy of the bundled clip in a fresh folder (exports and sidecars land beside it).
fn bundled_copy(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cyclify-ui-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("walk.bvh");
    std::fs::copy(BUNDLED_CLIP, &path).unwrap();
    path
}

fn harness(path: &std::path::Path) -> Harness<'static, EditorApp> {
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(path);
    let mut h = Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    h
}

#[test]
fn bundled_clip_opens_with_key_events_shown() {
    let h = harness(&bundled_copy("open"));
    let events = h.state().document.as_ref().unwrap().events.len();
    assert!(events > 5, "{events} events");
    h.get_by_label_contains(&format!("{events} key events"));
    h.get_by_label("Seam figures");
    assert!(h.state().computed.is_some());
}

#[test]
fn choosing_another_method_changes_the_result_and_its_figures() {
    let mut h = harness(&bundled_copy("method"));
    let before = h.state().computed.as_ref().unwrap().report.after.clone();
    h.get_by_label("Method").click();
    h.run();
    h.get_by_label("offset").click();
    h.run();
    let c = h.state().computed.as_ref().unwrap();
    assert_eq!(c.report.method.name(), "offset");
    assert_ne!(c.report.after, before);
}

#[test]
fn dragging_an_event_changes_events_and_figures_and_undo_restores_them() {
    let mut h = harness(&bundled_copy("drag"));
    let doc = h.state().document.as_ref().unwrap();
    let cycle = h.state().computed.as_ref().unwrap().report.cycle.clone();
    // The event at the chosen cycle's start: moving it changes the cycle, so the result.
    let (index, event) = doc
        .events
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1.t_secs - cycle.start()).abs().total_cmp(&(b.1.t_secs - cycle.start()).abs()))
        .map(|(i, e)| (i, *e))
        .unwrap();
    let dt = doc.clip.frame_time_secs();
    let d = doc.distance[(event.t_secs / dt).round() as usize] as f64;
    let figures = h.state().computed.as_ref().unwrap().report.after.clone();
    let transform = h.state().plot_transform.unwrap();
    let from = transform.position_from_point(&egui_plot::PlotPoint::new(event.t_secs, d));
    let to = from + egui::vec2(12.0, 0.0);
    h.hover_at(from);
    h.run();
    h.drag_at(from);
    h.run();
    for k in 1..=4 {
        h.hover_at(from + (to - from) * (k as f32 / 4.0));
        h.run();
    }
    h.drop_at(to);
    h.run();
    let moved = h.state().document.as_ref().unwrap().events[index].t_secs;
    assert!(moved > event.t_secs + 0.01, "the event stayed at {} (was {})", moved, event.t_secs);
    let after = h.state().computed.as_ref().unwrap().report.after.clone();
    assert_ne!(after, figures, "the figures did not change");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    let restored = h.state().document.as_ref().unwrap().events[index].t_secs;
    assert!((restored - event.t_secs).abs() < 1e-9, "undo left the event at {restored}");
    assert_eq!(h.state().computed.as_ref().unwrap().report.after, figures);
}

#[test]
fn export_writes_a_file_that_loads_back_with_the_figures_shown() {
    let path = bundled_copy("export");
    let mut h = harness(&path);
    h.get_by_label("File").click();
    h.run();
    h.get_by_label_contains("Export Loop").click();
    h.run();
    let out = path.with_file_name("walk.loop.bvh");
    assert!(out.exists(), "no export at {}", out.display());
    let c = h.state().computed.as_ref().unwrap();
    let shown = c.report.after.clone();
    let exported = cyclify::io::read_clip(&out).unwrap().clip;
    assert_eq!(exported.frame_count(), c.report.result.clip.frame_count());
    // The exported loop measured against the same raw cut gives the figures the window showed.
    let piece = cyclify::cyclify::Piece { clip: exported, next_root: c.report.result.next_root };
    let f = cyclify::cyclify::seam_figures(&c.rig, &piece, &c.report.raw);
    assert!((f.step_ratio - shown.step_ratio).abs() < 0.02, "{} vs {}", f.step_ratio, shown.step_ratio);
    assert!((f.deviation - shown.deviation).abs() < 0.02, "{} vs {}", f.deviation, shown.deviation);
}

#[test]
fn an_unreadable_file_shows_its_error_and_keeps_the_clip() {
    let path = bundled_copy("bad");
    let mut h = harness(&path);
    let bad = path.with_file_name("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n").unwrap();
    h.state_mut().open(&bad);
    h.run();
    h.get_by_label_contains("line 4");
    assert_eq!(h.state().document.as_ref().unwrap().path, path);
}

#[test]
fn settings_and_events_survive_a_reopen() {
    let path = bundled_copy("sidecar");
    let mut h = harness(&path);
    h.state_mut().document.as_mut().unwrap().delete_event(0);
    let n = h.state().document.as_ref().unwrap().events.len();
    h.state_mut().document.as_mut().unwrap().save_sidecar().unwrap();
    let h2 = harness(&path);
    assert_eq!(h2.state().document.as_ref().unwrap().events.len(), n);
    drop(h);
}

#[test]
fn window_snapshot() {
    let path = PathBuf::from(BUNDLED_CLIP);
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(&path);
    app.status.clear();
    let mut h =
        Harness::builder().with_size([1400.0, 900.0]).wgpu().build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    h.snapshot("editor_window");
}

#[test]
fn unsaved_edits_survive_a_crash() {
    let path = bundled_copy("crash");
    let mut h = harness(&path);
    h.state_mut().document.as_mut().unwrap().delete_event(1);
    let n = h.state().document.as_ref().unwrap().events.len();
    // The window goes without saving (as in a crash): the edit is back on reopening.
    std::mem::forget(h);
    let h2 = harness(&path);
    let doc = h2.state().document.as_ref().unwrap();
    assert_eq!(doc.events.len(), n);
    assert!(doc.dirty && doc.warnings.iter().any(|w| w.contains("restored unsaved edits")));
}

/// The whole window with the 3-D view drawn by the wgpu renderer (own depth and MSAA target) on
/// the CPU Vulkan adapter.
#[test]
fn window_snapshot_with_the_wgpu_view() {
    let mut h = Harness::builder().with_size([1400.0, 900.0]).wgpu().build_eframe(|cc| {
        let mut app = EditorApp::headless(None);
        app.renderer = cc.wgpu_render_state.as_ref().map(cyclify::app::render::SkeletonRenderer::new);
        assert!(app.renderer.is_some(), "the harness has no wgpu device");
        app.playback.playing = false;
        app.open(std::path::Path::new(BUNDLED_CLIP));
        app.status.clear();
        app
    });
    h.run();
    h.snapshot("editor_window_wgpu");
}

/// The 3-D view alone, drawn by the wgpu renderer on the CPU Vulkan adapter, half a second into
/// the bundled clip's loops (so the avatars are mid-stride).
#[test]
fn viewport_snapshot() {
    struct ViewOnly(EditorApp);
    impl eframe::App for ViewOnly {
        fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
            egui::CentralPanel::default().show(ui, |ui| self.0.viewport_ui(ui));
        }
    }
    let mut h = Harness::builder().with_size([800.0, 500.0]).wgpu().build_eframe(|cc| {
        let mut app = EditorApp::headless(None);
        app.renderer = cc.wgpu_render_state.as_ref().map(cyclify::app::render::SkeletonRenderer::new);
        app.playback.playing = false;
        app.open(std::path::Path::new(BUNDLED_CLIP));
        app.playback.t_secs = 0.5;
        ViewOnly(app)
    });
    h.run();
    h.snapshot("viewport");
}
