//! The editor driven through its UI by egui_kittest: by accessibility labels, keyboard and
//! pointer events, with the core computed in place (no worker thread) so every step settles.
#![cfg(feature = "gui")]

mod common;
#[path = "support/validator.rs"]
mod validator;

use cyclify::app::playback::{Source, Timing, frames};
use cyclify::app::{BUNDLED_CLIP, EditorApp, Pending, figures};
use egui::{Key, Modifiers, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_plot::PlotPoint;
use std::path::{Path, PathBuf};

/// A copy of the bundled clip in a fresh folder (exports and sidecars land beside it).
fn bundled_copy(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cyclify-ui-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("walk.bvh");
    std::fs::copy(BUNDLED_CLIP, &path).unwrap();
    path
}

fn harness_sized(path: &Path, size: [f32; 2]) -> Harness<'static, EditorApp> {
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(path);
    let mut h =
        Harness::builder().with_size(size).with_max_steps(32).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    h
}

fn harness(path: &Path) -> Harness<'static, EditorApp> {
    harness_sized(path, [1400.0, 900.0])
}

/// A click (press and release without moving) at `pos`.
fn click_at(h: &mut Harness<'static, EditorApp>, pos: Pos2) {
    h.hover_at(pos);
    h.run();
    h.drag_at(pos);
    h.run();
    h.drop_at(pos);
    h.run();
}

/// A drag from `from` to `to` in small steps.
fn drag(h: &mut Harness<'static, EditorApp>, from: Pos2, to: Pos2) {
    h.hover_at(from);
    h.run();
    h.drag_at(from);
    h.run();
    for k in 1..=6 {
        h.hover_at(from + (to - from) * (k as f32 / 6.0));
        h.run();
    }
    h.drop_at(to);
    h.run();
}

/// The screen position of take time `t` at the foot distance there.
fn plot_pos(h: &Harness<'static, EditorApp>, t: f64, value: f64) -> Pos2 {
    h.state().plot.transform.unwrap().position_from_point(&PlotPoint::new(t, value))
}

/// The screen position of take time `t`, near the bottom of the plot (empty space).
fn plot_low(h: &Harness<'static, EditorApp>, t: f64) -> Pos2 {
    let b = *h.state().plot.transform.unwrap().bounds();
    plot_pos(h, t, b.min()[1] + 0.04 * (b.max()[1] - b.min()[1]))
}

fn event_pos(h: &Harness<'static, EditorApp>, i: usize) -> Pos2 {
    let doc = h.state().document.as_ref().unwrap();
    let e = doc.events[i];
    let dt = doc.clip.frame_time_secs();
    let d = doc.distance[(e.t_secs / dt).round() as usize] as f64;
    plot_pos(h, e.t_secs, d)
}

/// The event nearest the chosen cycle's start.
fn event_at_cycle_start(h: &Harness<'static, EditorApp>) -> usize {
    let doc = h.state().document.as_ref().unwrap();
    let start = h.state().computed.as_ref().unwrap().report.cycle.start();
    (0..doc.events.len())
        .min_by(|a, b| (doc.events[*a].t_secs - start).abs().total_cmp(&(doc.events[*b].t_secs - start).abs()))
        .unwrap()
}

fn close_request(h: &mut Harness<'static, EditorApp>) {
    h.input_mut().viewports.entry(egui::ViewportId::ROOT).or_default().events.push(egui::ViewportEvent::Close);
    h.run();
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
    // The method's description (the command line's) is shown.
    h.get_by_label_contains("start/end difference spread linearly");
}

#[test]
fn dragging_an_event_changes_events_and_figures_and_undo_restores_them() {
    let mut h = harness(&bundled_copy("drag"));
    let index = event_at_cycle_start(&h);
    let event = h.state().document.as_ref().unwrap().events[index];
    let figures = h.state().computed.as_ref().unwrap().report.after.clone();
    let from = event_pos(&h, index);
    drag(&mut h, from, from + egui::vec2(14.0, 0.0));
    let doc = h.state().document.as_ref().unwrap();
    let moved = doc.events[index].t_secs;
    assert!(moved > event.t_secs + 0.01, "the event stayed at {} (was {})", moved, event.t_secs);
    // Snapped to a frame.
    let dt = doc.clip.frame_time_secs();
    assert!(((moved / dt) - (moved / dt).round()).abs() < 1e-6, "{moved} is not on a frame");
    assert!(doc.is_dirty());
    let after = h.state().computed.as_ref().unwrap().report.after.clone();
    assert_ne!(after, figures, "the figures did not change");
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    let doc = h.state().document.as_ref().unwrap();
    let restored = doc.events[index].t_secs;
    assert!((restored - event.t_secs).abs() < 1e-9, "undo left the event at {restored}");
    assert!(!doc.is_dirty(), "undone back to the saved state, the clip still counts as edited");
    assert_eq!(h.state().computed.as_ref().unwrap().report.after, figures);
}

#[test]
fn an_event_is_grabbed_only_within_the_radius() {
    let mut h = harness(&bundled_copy("radius"));
    let index = event_at_cycle_start(&h);
    let t0 = h.state().document.as_ref().unwrap().events[index].t_secs;
    // 20 points below the marker: not the event; the drag scrubs instead.
    let near = event_pos(&h, index) + egui::vec2(0.0, 20.0);
    drag(&mut h, near, near + egui::vec2(30.0, 0.0));
    let doc = h.state().document.as_ref().unwrap();
    assert_eq!(doc.events[index].t_secs, t0, "an event 20 px away was moved");
    assert!(!doc.is_dirty());
    // 3 points off: grabbed.
    let on = event_pos(&h, index) + egui::vec2(0.0, 3.0);
    drag(&mut h, on, on + egui::vec2(30.0, 0.0));
    let t1 = h.state().document.as_ref().unwrap().events[index].t_secs;
    assert!(t1 > t0 + 0.01, "the event 3 px away was not grabbed ({t0} -> {t1})");
    assert_eq!(h.state().plot.selected, Some(index), "the dragged event is not the selected one");
}

#[test]
fn clicking_empty_plot_space_moves_the_playhead_and_the_frame_shown() {
    let mut h = harness(&bundled_copy("scrub"));
    let (doc, c) = (h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    let tm = Timing::of(doc, c);
    let shown_before = frames(doc, c, &h.state().playback);
    // Inside the chosen cycle, two thirds in: the loops play there.
    let inside = tm.cycle.0 + 0.66 * (tm.cycle.1 - tm.cycle.0);
    let pos = plot_low(&h, inside);
    click_at(&mut h, pos);
    let (doc, c) = (h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    let pb = &h.state().playback;
    assert_eq!(pb.source, Source::Loops);
    let at = tm.take_time(pb);
    let px = 1.0 / h.state().plot.transform.unwrap().dpos_dvalue_x();
    assert!((at - inside).abs() < 2.0 * px + tm.dt, "playhead at {at}, clicked at {inside}");
    let shown = frames(doc, c, pb);
    assert_ne!(shown, shown_before, "the frame shown did not change");
    // Outside the cycle: the take itself is shown at that frame.
    let outside = 0.5 * tm.cycle.0;
    let pos = plot_low(&h, outside);
    click_at(&mut h, pos);
    let (doc, c) = (h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    let pb = &h.state().playback;
    assert_eq!(pb.source, Source::Take);
    let shown = frames(doc, c, pb);
    assert!(shown.take && shown.corrected.is_none());
    assert!((shown.original as f64 * tm.dt - outside).abs() < 2.0 * px + tm.dt, "take frame {}", shown.original);
}

#[test]
fn f_frames_the_chosen_cycle_and_a_shows_the_whole_take() {
    let mut h = harness(&bundled_copy("frame"));
    assert_eq!(h.state().plot.view, None);
    h.key_press(Key::F);
    h.run();
    h.run();
    let cycle = h.state().computed.as_ref().unwrap().report.cycle.clone();
    let (lo, hi) = h.state().plot.view.expect("F did not zoom the plot");
    assert!(lo < cycle.start() && hi > cycle.end(), "{lo}..{hi} does not hold the cycle");
    assert!(hi - lo < 2.0 * (cycle.end() - cycle.start()), "{lo}..{hi} is much wider than the cycle");
    // The value axis fits the curve in view (not the whole take's range).
    let doc = h.state().document.as_ref().unwrap();
    let dt = doc.clip.frame_time_secs();
    let visible: Vec<f32> = doc.distance[(lo / dt) as usize..(hi / dt) as usize].to_vec();
    let vmax = visible.iter().copied().fold(0f32, f32::max) as f64;
    let vmin = visible.iter().copied().fold(f32::INFINITY, f32::min) as f64;
    let b = *h.state().plot.transform.unwrap().bounds();
    assert!(b.min()[0] <= lo + 1e-6 && b.max()[0] >= hi - 1e-6);
    assert!(b.max()[1] >= vmax && b.max()[1] < vmax + 0.5 * (vmax - vmin) + 0.02, "y max {} for {vmax}", b.max()[1]);
    h.key_press(Key::A);
    h.run();
    assert_eq!(h.state().plot.view, None);
}

#[test]
fn the_wheel_zooms_time_around_the_pointer() {
    let mut h = harness(&bundled_copy("wheel"));
    let duration = h.state().document.as_ref().unwrap().clip.duration_secs();
    let at = 0.7 * duration;
    let pos = plot_pos(&h, at, 0.3);
    h.hover_at(pos);
    h.run();
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, 200.0),
        phase: egui::TouchPhase::Move,
        modifiers: Modifiers::NONE,
        source: egui::MouseWheelSource::Wheel,
    });
    h.run();
    let (lo, hi) = h.state().plot.view.expect("the wheel did not zoom");
    assert!(hi - lo < 0.9 * duration, "{lo}..{hi}");
    assert!(lo < at && hi > at, "the time under the pointer left the view: {lo}..{hi} vs {at}");
    let u = (at - lo) / (hi - lo);
    assert!((u - 0.7).abs() < 0.1, "zoom not around the pointer: it is at {u:.2} of the view");
}

#[test]
fn the_keyboard_selects_and_nudges_events_and_drives_playback_whatever_has_focus() {
    let mut h = harness(&bundled_copy("keys"));
    h.key_press(Key::Tab);
    h.run();
    let i = h.state().plot.selected.expect("Tab selected no event");
    let doc = h.state().document.as_ref().unwrap();
    let dt = doc.clip.frame_time_secs();
    let t0 = doc.events[i].t_secs;
    h.key_press_modifiers(Modifiers::ALT, Key::ArrowRight);
    h.run();
    let t1 = h.state().document.as_ref().unwrap().events[i].t_secs;
    assert!(((t1 - t0) - dt).abs() < 0.5 * dt + 1e-9 || t1 > t0, "Alt+Right moved {t0} to {t1}");
    h.key_press_modifiers(Modifiers::ALT, Key::ArrowLeft);
    h.key_press_modifiers(Modifiers::ALT, Key::ArrowLeft);
    h.run();
    let t2 = h.state().document.as_ref().unwrap().events[i].t_secs;
    assert!(t2 < t1, "Alt+Left twice did not move it back ({t1} -> {t2})");
    // `]` moves the playhead to the next event.
    h.key_press(Key::CloseBracket);
    h.run();
    let (doc, c) = (h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    let tm = Timing::of(doc, c);
    let sel = h.state().plot.selected.unwrap();
    assert!((tm.take_time(&h.state().playback) - doc.events[sel].t_secs).abs() <= tm.dt);
    // Click Play (the button takes focus), then Space still toggles playback, and arrows
    // still step frames rather than moving focus.
    h.get_by_label("Play").click();
    h.run_steps(2);
    assert!(h.state().playback.playing);
    h.key_press(Key::Space);
    h.step();
    assert!(!h.state().playback.playing, "Space went to the focused button");
    let t = h.state().playback.t_secs;
    for _ in 0..3 {
        h.key_press(Key::ArrowRight);
    }
    h.run();
    let stepped = ((h.state().playback.t_secs - t) / tm.dt).round() as i64;
    assert_eq!(stepped, 3, "three Right presses stepped {stepped} frames");
    // S: seam mode; Home and End stay within the seam window, like the strip and the field.
    h.key_press(Key::S);
    h.run();
    assert!(h.state().playback.seam_mode);
    let (lo, hi) = tm.range(&h.state().playback);
    h.key_press(Key::Home);
    h.run();
    assert!((h.state().playback.t_secs - lo).abs() < 1e-9);
    h.key_press(Key::ArrowLeft);
    h.run();
    let t = h.state().playback.t_secs;
    assert!(t >= lo - 1e-9 && t <= hi + 1e-9, "Left left the seam window: {t} not in {lo}..{hi}");
    h.key_press(Key::End);
    h.run();
    assert!((h.state().playback.t_secs - hi).abs() < 1e-9);
    // O: overlay.
    h.key_press(Key::O);
    h.run();
    assert_eq!(h.state().view.layout, cyclify::app::Layout::Overlaid);
}

#[test]
fn quitting_with_unsaved_edits_asks_and_so_does_opening() {
    let path = bundled_copy("quit");
    let mut h = harness(&path);
    // No edits: the window closes at once.
    close_request(&mut h);
    assert!(h.state().quit_confirmed());
    let mut h = harness(&path);
    h.state_mut().document.as_mut().unwrap().delete_event(0);
    h.run();
    close_request(&mut h);
    assert_eq!(h.state().pending, Some(Pending::Quit));
    assert!(!h.state().quit_confirmed());
    h.get_by_label("Unsaved edits");
    h.get_by_label("Cancel").click();
    h.run();
    assert_eq!(h.state().pending, None);
    assert!(!h.state().quit_confirmed() && h.state().document.as_ref().unwrap().is_dirty());
    // Opening another file asks the same question.
    let other = path.with_file_name("other.bvh");
    std::fs::copy(&path, &other).unwrap();
    h.state_mut().open(&other);
    h.run();
    assert_eq!(h.state().pending, Some(Pending::Open(other.clone())));
    h.get_by_label("Cancel").click();
    h.run();
    // Ctrl+Q, then Save: the edits are saved beside the clip, and the window may close.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Q);
    h.run();
    assert_eq!(h.state().pending, Some(Pending::Quit));
    h.get_by_label("Save").click();
    h.run();
    assert!(h.state().quit_confirmed());
    assert!(cyclify::app::state::sidecar_path(&path).exists());
    // Reopening says the saved edits were restored, and Reset brings back the detected ones.
    let mut h = harness(&path);
    let doc = h.state().document.as_ref().unwrap();
    assert!(doc.restored.is_some() && !doc.is_dirty() && doc.events_edited());
    h.get_by_label_contains("Restored the events and settings");
    h.get_by_label("Edit").click();
    h.run();
    h.get_by_label("Reset Events to Detected").click();
    h.run();
    let doc = h.state().document.as_ref().unwrap();
    assert!(!doc.events_edited() && doc.is_dirty());
    // Discard on quit: the window may close, nothing is written.
    let written = std::fs::read_to_string(cyclify::app::state::sidecar_path(&path)).unwrap();
    close_request(&mut h);
    h.get_by_label("Discard").click();
    h.run();
    assert!(h.state().quit_confirmed());
    assert_eq!(std::fs::read_to_string(cyclify::app::state::sidecar_path(&path)).unwrap(), written);
}

#[test]
fn export_as_writes_the_chosen_format_to_the_chosen_place_and_asks_before_replacing() {
    let path = bundled_copy("export");
    let mut h = harness(&path);
    let out_dir = path.parent().unwrap().join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join("walk stream.bvh");
    h.key_press_modifiers(Modifiers::COMMAND, Key::E);
    h.run();
    h.get_by_label("Export As");
    // Where: typed in the path field. What: a stream of 2 loops, in place, frames 10..99.
    {
        let s = &mut h.state_mut().export;
        s.path.clear();
    }
    h.get_by_label("Save to").focus();
    h.get_by_label("Save to").type_text(&out.display().to_string());
    h.run();
    h.get_by_label("A stream of").click();
    h.run();
    h.state_mut().export.loops = 2;
    h.get_by_label("In place (travel removed)").click();
    h.run();
    h.get_by_label("All").click();
    h.run();
    h.state_mut().export.range = Some((10, 99));
    h.run();
    h.get_by_label("Export").click();
    h.run();
    assert!(out.exists(), "no export at {}", out.display());
    let c = h.state().computed.as_ref().unwrap();
    let exported = cyclify::io::read_clip(&out).unwrap().clip;
    assert_eq!(exported.frame_count(), 90);
    let full = cyclify::cyclify::stream(&c.rig, &c.report.result, 2, cyclify::cyclify::RootMode::InPlace).unwrap();
    let expected = full.slice(10, 100);
    let err =
        exported.rotations().iter().zip(expected.rotations()).map(|(a, b)| a.angle_between(*b)).fold(0f32, f32::max);
    assert!(err < 3e-3, "the exported frames are not the stream's frames 10..99 ({err} rad)");
    assert!(h.state().toast.as_ref().is_some_and(|t| t.text.contains("walk stream.bvh") && t.text.contains("out")));
    // A second export to the same place asks first; Cancel keeps the file.
    let first = std::fs::read(&out).unwrap();
    h.state_mut().export.open = true;
    h.state_mut().export.range = None;
    h.run();
    h.get_by_label("Export").click();
    h.run();
    h.get_by_label("Replace the file?");
    h.get_by_label("Cancel").click();
    h.run();
    assert_eq!(std::fs::read(&out).unwrap(), first);
    h.state_mut().export.open = true;
    h.run();
    h.get_by_label("Export").click();
    h.run();
    h.get_by_label("Replace").click();
    h.run();
    assert_ne!(std::fs::read(&out).unwrap(), first);
    // Never over the open clip.
    let before = std::fs::read(&path).unwrap();
    h.state_mut().export.path = path.display().to_string();
    h.state_mut().export.open = true;
    h.run();
    h.get_by_label("Export").click();
    h.run();
    if h.query_by_label("Replace").is_some() {
        h.get_by_label("Replace").click();
        h.run();
    }
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert!(h.state().export.problem.as_ref().is_some_and(|p| p.contains("refusing")));
}

/// The largest distance between the joints' rotations of two clips of the same skeleton, as
/// unit quaternions (either sign; about half the angle, without `acos`'s rounding near zero),
/// frame by frame over the shorter one.
fn worst_angle(a: &cyclify::model::Clip, b: &cyclify::model::Clip) -> f32 {
    a.rotations()
        .iter()
        .zip(b.rotations())
        .map(|(x, y)| (*x - *y).length().min((*x + *y).length()))
        .fold(0f32, f32::max)
}

#[test]
fn export_as_writes_glb_and_gltf_that_read_back_and_pass_the_validator() {
    use cyclify::cyclify::{RootMode, stream};
    use cyclify::formats::{AnimationChoice, SceneReadOptions};
    // A BVH to GLB: chosen by the format button; the loop with its closing key and the box body.
    let path = bundled_copy("export-glb");
    let mut h = harness(&path);
    h.key_press_modifiers(Modifiers::COMMAND, Key::E);
    h.run();
    h.get_by_label("GLB").click();
    h.run();
    let glb = path.with_file_name("walk.loop.glb");
    assert_eq!(PathBuf::from(h.state().export.path.trim()), glb);
    h.get_by_label("Export").click();
    h.run();
    assert!(glb.is_file(), "no GLB at {}", glb.display());
    assert!(h.state().toast.as_ref().is_some_and(|t| t.text.contains("walk.loop.glb") && t.text.contains("GLB loop")));
    let c = h.state().computed.as_ref().unwrap();
    let l = c.report.result.clip.frame_count();
    let expected = stream(&c.rig, &c.report.result, 2, RootMode::Travel).unwrap().slice(0, l + 1);
    let back = cyclify::io::read_clip(&glb).unwrap();
    assert_eq!(back.format, cyclify::io::Format::Glb);
    assert_eq!(back.clip.frame_count(), l + 1, "a loop of {l} frames and its closing key");
    let names = |c: &cyclify::model::Clip| c.skeleton().joints().iter().map(|j| j.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&back.clip), names(&expected));
    let err = worst_angle(&back.clip, &expected);
    assert!(err < 1e-4, "the GLB's keys are {err} rad from the loop's frames");
    let doc = h.state().document.as_ref().unwrap();
    let triangles = |m: &[cyclify::model::SkinnedMesh]| m.iter().map(|m| m.triangle_count()).sum::<usize>();
    assert_eq!(triangles(&back.meshes), triangles(&doc.meshes), "the GLB's mesh is not the view's box body");

    // A glTF (with its .bin) written back: the source document whole, the loop added beside
    // its animation; then, asked to, in its place.
    let dir = path.parent().unwrap().join("gltf");
    std::fs::create_dir_all(&dir).unwrap();
    let clips = common::shared_clips().join("gltf");
    for f in ["cmu-131_03.gltf", "cmu-131_03.bin"] {
        std::fs::copy(clips.join(f), dir.join(f)).unwrap();
    }
    let source = dir.join("cmu-131_03.gltf");
    let mut h = harness(&source);
    let doc = h.state().document.as_ref().unwrap();
    assert!(doc.meshes_from_file);
    let (source_triangles, source_animations) = (triangles(&doc.meshes), doc.file.animations.len());
    h.key_press_modifiers(Modifiers::COMMAND, Key::E);
    h.run();
    let gltf = dir.join("cmu-131_03.loop.gltf");
    assert_eq!(PathBuf::from(h.state().export.path.trim()), gltf, "the export starts in the input's format");
    h.get_by_label("Export").click();
    h.run();
    // Its buffer is named after its content, beside it.
    let written: serde_json::Value = serde_json::from_slice(&std::fs::read(&gltf).unwrap()).unwrap();
    let bin_name = written["buffers"][0]["uri"].as_str().unwrap().to_string();
    assert!(bin_name.starts_with("cmu-131_03.loop.") && bin_name.ends_with(".bin"), "{bin_name}");
    let bin = dir.join(&bin_name);
    assert!(gltf.is_file() && bin.is_file(), "no .gltf and .bin in {}", dir.display());
    let text = &h.state().toast.as_ref().unwrap().text;
    assert!(text.contains(&format!("cmu-131_03.loop.gltf and {bin_name}")), "{text}");
    let c = h.state().computed.as_ref().unwrap();
    let l = c.report.result.clip.frame_count();
    let expected = stream(&c.rig, &c.report.result, 2, RootMode::Travel).unwrap().slice(0, l + 1);
    let original = cyclify::io::read_clip(&source).unwrap().clip;
    let read = |file: &Path, animation: &str| {
        let options = SceneReadOptions { animation: Some(AnimationChoice::Name(animation.into())), fps: None };
        cyclify::io::read_clip_with(file, &options).unwrap()
    };
    let looped = read(&gltf, "131_03_loop");
    assert_eq!(looped.animations.len(), source_animations + 1, "the loop is added beside the source animation");
    assert_eq!(triangles(&looped.meshes), source_triangles, "the source's mesh is written back");
    assert_eq!(looped.clip.frame_count(), l + 1);
    let err = worst_angle(&looped.clip, &expected);
    assert!(err < 1e-4, "the glTF loop's keys are {err} rad from the loop's frames");
    let travel = looped
        .clip
        .translations()
        .iter()
        .zip(expected.translations())
        .map(|(a, b)| a.distance(*b))
        .fold(0f32, f32::max);
    assert!(travel < 1e-4, "the glTF loop's root is {travel} m from the loop's");
    // The source animation is kept as it was.
    let kept = read(&gltf, "131_03");
    assert_eq!(kept.clip.frame_count(), original.frame_count());
    assert!(worst_angle(&kept.clip, &original) < 1e-5, "the source animation changed");

    // Replacing the animation: one animation, the loop.
    let replaced = dir.join("replaced.gltf");
    h.state_mut().export.path = replaced.display().to_string();
    h.state_mut().export.open = true;
    h.run();
    h.get_by_label("Replace the animation '131_03'").click();
    h.run();
    h.get_by_label("Export").click();
    h.run();
    let back = cyclify::io::read_clip(&replaced).unwrap();
    assert_eq!(back.animations.len(), source_animations);
    assert_eq!(back.animations[0].name, "131_03");
    assert_eq!(back.clip.frame_count(), l + 1);
    // Never over the files the clip was read from, its .bin included.
    let before = std::fs::read(dir.join("cmu-131_03.bin")).unwrap();
    h.state_mut().export.path = source.display().to_string();
    h.state_mut().export.open = true;
    h.run();
    h.get_by_label("Export").click();
    h.run();
    if h.query_by_label("Replace").is_some() {
        h.get_by_label("Replace").click();
        h.run();
    }
    assert_eq!(std::fs::read(dir.join("cmu-131_03.bin")).unwrap(), before);
    assert!(
        h.state().export.problem.as_ref().is_some_and(|p| p.contains("refusing")),
        "{:?}",
        h.state().export.problem
    );

    // The glTF written back keeps the source's own nodes (and what the validator says of them).
    validator::assert_clean_from(&[(glb, None), (gltf, Some(source.clone())), (replaced, Some(source.clone()))]);
}

#[test]
fn the_exported_loop_loads_back_with_the_figures_shown() {
    let path = bundled_copy("roundtrip");
    let mut h = harness(&path);
    let out = path.with_file_name("walk.loop.bvh");
    h.state_mut().export.path = out.display().to_string();
    h.state_mut().export.open = true;
    h.run();
    h.get_by_label("Export").click();
    h.run();
    let c = h.state().computed.as_ref().unwrap();
    let shown = c.report.after.clone();
    let exported = cyclify::io::read_clip(&out).unwrap().clip;
    assert_eq!(exported.frame_count(), c.report.result.clip.frame_count());
    let piece = cyclify::cyclify::Piece { clip: exported, next_root: c.report.result.next_root };
    let f = cyclify::cyclify::seam_figures(&c.rig, &piece, &c.report.raw);
    assert!((f.step_ratio - shown.step_ratio).abs() < 0.02, "{} vs {}", f.step_ratio, shown.step_ratio);
    assert!((f.deviation - shown.deviation).abs() < 0.02, "{} vs {}", f.deviation, shown.deviation);
}

#[test]
fn figures_are_coloured_against_before() {
    let skate = figures::ROWS.iter().find(|r| r.name == "foot skate").unwrap();
    // Foot skate up from 0.215 to 0.249: worse, whatever a fixed threshold says.
    assert_eq!(figures::after_color(skate, 0.215, 0.249), figures::WORSE);
    assert_eq!(figures::after_color(skate, 0.249, 0.215), figures::BETTER);
    assert_eq!(figures::after_color(skate, 0.215, 0.2151), figures::SAME);
    let range = figures::ROWS.iter().find(|r| r.name == "range kept").unwrap();
    assert_eq!(figures::after_color(range, 100.0, 90.0), figures::WORSE);
    // On the bundled walk, the loop's seam step is far better than the raw cut's, and the
    // table shows it with its unit and bar.
    let h = harness(&bundled_copy("figures"));
    let r = &h.state().computed.as_ref().unwrap().report;
    let step = &figures::ROWS[0];
    assert_eq!(figures::after_color(step, (step.value)(&r.before), (step.value)(&r.after)), figures::BETTER);
    h.get_by_label("seam step");
    assert_eq!(h.query_all_by_label("× med").count(), 2);
    assert!(
        h.query_all_by_label_contains("ok 1.30").next().is_some()
            || h.query_all_by_label_contains("over 1.30").next().is_some()
    );
}

#[test]
fn with_a_broken_file_transport_and_export_are_disabled_with_a_reason() {
    let dir = std::env::temp_dir().join(format!("cyclify-ui-broken-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n").unwrap();
    let mut h = harness(&bad);
    assert!(h.state().document.is_none());
    h.get_by_label_contains("line 4");
    assert!(h.state().unavailable().is_some());
    assert!(h.query_by_label("Play").is_none_or(|n| n.accesskit_node().is_disabled()));
    h.key_press(Key::Space);
    h.run();
    assert!(!h.state().playback.playing);
    h.get_by_label("File").click();
    h.run();
    assert!(h.get_by_label_contains("Export As").accesskit_node().is_disabled());
}

#[test]
fn after_an_unreadable_file_the_layout_is_as_before() {
    let path = bundled_copy("bad");
    let mut h = harness_sized(&path, [900.0, 600.0]);
    let frame_before = *h.state().plot.transform.unwrap().frame();
    let bad = path.with_file_name("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n").unwrap();
    h.state_mut().open(&bad);
    h.run();
    h.get_by_label_contains("line 4");
    assert_eq!(h.state().document.as_ref().unwrap().path, path);
    let other = path.with_file_name("again.bvh");
    std::fs::copy(&path, &other).unwrap();
    h.state_mut().open(&other);
    h.run();
    let frame_after = *h.state().plot.transform.unwrap().frame();
    assert!((frame_after.height() - frame_before.height()).abs() < 2.0, "{frame_before:?} then {frame_after:?}");
    assert!(frame_after.height() > 80.0, "the plot is {} tall at 900x600", frame_after.height());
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
    assert!(doc.is_dirty() && doc.warnings.iter().any(|w| w.contains("restored unsaved edits")));
}

#[test]
fn the_in_window_browser_opens_a_clip_where_no_system_dialog_runs() {
    let path = bundled_copy("browser");
    let other = path.with_file_name("second.bvh");
    std::fs::copy(&path, &other).unwrap();
    let mut h = harness(&path);
    h.key_press_modifiers(Modifiers::COMMAND, Key::O);
    h.run();
    h.get_by_label("Open a Clip");
    h.get_by_label_contains("second.bvh").click();
    h.run();
    h.get_by_label("Open").click();
    h.run();
    assert_eq!(h.state().document.as_ref().unwrap().path, other);
}

#[test]
fn the_layout_holds_at_900_by_600() {
    let h = harness_sized(&bundled_copy("small"), [900.0, 600.0]);
    let frame = *h.state().plot.transform.unwrap().frame();
    // The plot keeps most of the window's width, the side panel does not crowd it.
    assert!(frame.width() > 450.0, "the plot is {} wide", frame.width());
    assert!(frame.height() > 80.0, "the plot is {} tall", frame.height());
    // The plot's buttons stay inside the window, beside a legend that wraps, above the plot.
    for label in ["Frame cycle", "Whole take"] {
        let rect = h.get_by_label(label).rect();
        assert!(rect.right() <= 900.0 && rect.bottom() <= frame.top(), "{label} at {rect:?}, the plot at {frame:?}");
    }
}

#[test]
fn window_snapshot() {
    let path = PathBuf::from(BUNDLED_CLIP);
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(&path);
    app.status.clear();
    app.show_timing = false;
    let mut h =
        Harness::builder().with_size([1400.0, 900.0]).wgpu().build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    h.snapshot("editor_window");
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
        app.show_timing = false;
        app
    });
    h.run();
    h.snapshot("editor_window_wgpu");
}

struct ViewOnly(EditorApp);
impl eframe::App for ViewOnly {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        egui::CentralPanel::default().show(ui, |ui| self.0.viewport_ui(ui));
    }
}

fn view_harness(setup: impl FnOnce(&mut EditorApp) + 'static) -> Harness<'static, ViewOnly> {
    view_harness_on(move |app| {
        app.open(std::path::Path::new(BUNDLED_CLIP));
        app.playback.t_secs = 0.5;
        setup(app);
    })
}

/// The view alone at 800x500 with the wgpu renderer; `setup` opens the clip.
fn view_harness_on(setup: impl FnOnce(&mut EditorApp) + 'static) -> Harness<'static, ViewOnly> {
    Harness::builder().with_size([800.0, 500.0]).wgpu().build_eframe(move |cc| {
        let mut app = EditorApp::headless(None);
        app.renderer = cc.wgpu_render_state.as_ref().map(cyclify::app::render::SkeletonRenderer::new);
        app.playback.playing = false;
        setup(&mut app);
        ViewOnly(app)
    })
}

/// The 3-D view alone, drawn by the wgpu renderer on the CPU Vulkan adapter, half a second into
/// the bundled clip's loops (so the avatars are mid-stride): the box mesh skinned on the GPU.
#[test]
fn viewport_snapshot() {
    let mut h = view_harness(|_| {});
    h.run();
    assert_eq!(h.state().0.renderer.as_ref().unwrap().mesh_count(), 1, "the box mesh was not uploaded");
    h.snapshot("viewport");
}

/// Overlaid: the corrected avatar translucent over the original, bones drawn on top.
#[test]
fn viewport_snapshot_overlaid_with_bones() {
    let mut h = view_harness(|app| {
        app.view.layout = cyclify::app::Layout::Overlaid;
        app.view.bones = true;
        app.camera.frame_all = true;
    });
    h.run();
    h.snapshot("viewport_overlaid");
}

// ---- The editor an animator trusts: each defect found in use, and the tools added for it.

/// A shared clip by its path below the clips folder.
fn shared(rel: &str) -> PathBuf {
    common::shared_clips().join(rel)
}

/// A copy of a shared clip in a fresh folder (sidecars land beside it).
fn shared_copy(rel: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cyclify-ui-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let from = shared(rel);
    let path = dir.join(from.file_name().unwrap());
    std::fs::copy(&from, &path).unwrap();
    path
}

/// A double click at `pos`: both clicks in one frame (the harness's frames are a quarter of a
/// second apart, more than a double click allows).
fn double_click(h: &mut Harness<'static, EditorApp>, pos: Pos2) {
    h.hover_at(pos);
    h.run();
    for pressed in [true, false, true, false] {
        let e = egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Modifiers::NONE,
        };
        h.input_mut().events.push(e);
    }
    h.run();
}

/// The chosen cycle's first and last event (the strikes it runs between).
fn cycle_edges(h: &Harness<'static, EditorApp>) -> (usize, usize) {
    let doc = h.state().document.as_ref().unwrap();
    let c = h.state().computed.as_ref().unwrap();
    let nearest = |t: f64| {
        (0..doc.events.len())
            .min_by(|a, b| (doc.events[*a].t_secs - t).abs().total_cmp(&(doc.events[*b].t_secs - t).abs()))
    };
    (nearest(c.report.cycle.start()).unwrap(), nearest(c.report.cycle.end()).unwrap())
}

#[test]
fn up_in_the_file_browser_climbs_from_a_clip_opened_by_a_relative_path() {
    // `cyclify target/…/walk.bvh`: the clip's folder is relative to the working folder, and
    // its parent's parent is the empty path.
    let cwd = std::env::current_dir().unwrap();
    let dir = cwd.join("target").join(format!("ui-relative-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(BUNDLED_CLIP, dir.join("walk.bvh")).unwrap();
    let relative = dir.join("walk.bvh").strip_prefix(&cwd).unwrap().to_owned();
    assert!(relative.is_relative());
    let mut h = harness(&relative);
    h.key_press_modifiers(Modifiers::COMMAND, Key::O);
    h.run();
    h.get_by_label("Open a Clip");
    let mut seen = vec![h.state().browser.as_ref().unwrap().dir.clone()];
    for _ in 0..3 {
        h.get_by_label("Up").click();
        h.run();
        let b = h.state().browser.as_ref().unwrap();
        assert_eq!(b.error, None, "Up from {} failed", seen.last().unwrap().display());
        seen.push(b.dir.clone());
    }
    let canonical = |p: &Path| std::fs::canonicalize(p).unwrap();
    assert_eq!(canonical(&seen[1]), canonical(&cwd.join("target")), "{seen:?}");
    assert_eq!(canonical(&seen[2]), canonical(&cwd), "{seen:?}");
    assert_eq!(canonical(&seen[3]), canonical(cwd.parent().unwrap()), "{seen:?}");
    // Export As > Browse climbs the same way.
    h.get_by_label("Cancel").click();
    h.run();
    h.key_press_modifiers(Modifiers::COMMAND, Key::E);
    h.run();
    h.get_by_label("Browse…").click();
    h.run();
    h.get_by_label("Up").click();
    h.run();
    h.get_by_label("Up").click();
    h.run();
    let b = h.state().browser.as_ref().unwrap();
    assert_eq!(b.error, None);
    assert_eq!(canonical(&b.dir), canonical(&cwd));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn export_as_starts_with_the_side_panels_root_output() {
    let path = bundled_copy("export-root");
    let mut h = harness(&path);
    // Output: In place in the side panel; the view shows the loop in place.
    h.get_by_label("In place").click();
    h.run();
    assert_eq!(h.state().document.as_ref().unwrap().settings.root_mode, cyclify::cyclify::RootMode::InPlace);
    h.key_press_modifiers(Modifiers::COMMAND, Key::E);
    h.run();
    assert_eq!(h.state().export.root, cyclify::cyclify::RootMode::InPlace, "Export As starts travelling");
    h.get_by_label("Export").click();
    h.run();
    let out = path.with_file_name("walk.loop.bvh");
    let written = cyclify::io::read_clip(&out).unwrap().clip;
    let c = h.state().computed.as_ref().unwrap();
    let root = c.rig.root;
    let ground = |f: usize| c.rig.ground(written.translation(f, root));
    let travel = ground(0).distance(ground(written.frame_count() - 1)) / c.rig.body.height;
    assert!(travel < 0.05, "the exported loop travels {travel:.2} body heights");
    assert!(h.state().toast.as_ref().is_some_and(|t| t.text.contains("in place")), "{:?}", h.state().toast);
    // Changed back in the panel while the dialog is open: the dialog follows.
    h.state_mut().export.open = true;
    h.run();
    h.get_by_label("Travel").click();
    h.run();
    assert_eq!(h.state().export.root, cyclify::cyclify::RootMode::Travel);
}

#[test]
fn a_stream_of_n_loops_holds_n_loops_after_a_range_chosen_for_one() {
    let path = bundled_copy("export-stream");
    let mut h = harness(&path);
    h.key_press_modifiers(Modifiers::COMMAND, Key::E);
    h.run();
    // A range chosen for one loop (all its frames), then a stream of 4.
    h.get_by_label("All").click();
    h.run();
    assert!(h.state().export.range.is_some());
    h.get_by_label("A stream of").click();
    h.run();
    assert_eq!(h.state().export.loops, 4);
    h.get_by_label("Export").click();
    h.run();
    let l = h.state().computed.as_ref().unwrap().report.result.clip.frame_count();
    let written = cyclify::io::read_clip(&path.with_file_name("walk.loop.bvh")).unwrap().clip;
    assert_eq!(written.frame_count(), 4 * l, "a stream of 4 loops of {l} frames");
    let toast = &h.state().toast.as_ref().unwrap().text;
    assert!(toast.contains("stream of 4 loops") && toast.contains(&format!("{} frames", 4 * l)), "{toast}");
}

#[test]
fn the_rest_method_can_be_picked_by_hand() {
    let mut h = harness(&bundled_copy("rest"));
    h.get_by_label("Method").click();
    h.run();
    h.get_by_label("rest").click();
    h.run();
    let c = h.state().computed.as_ref().unwrap();
    assert_eq!(c.report.method, cyclify::cyclify::Method::Rest);
    h.get_by_label_contains("Offset spreading over the rest");
}

#[test]
fn the_transport_never_counts_past_the_last_loop() {
    let mut h = harness(&bundled_copy("loop-count"));
    // A cycle chosen by hand; the playhead on the last frame of the last loop.
    h.get_by_label("Cycle").click();
    h.run();
    let first = h.state().computed.as_ref().unwrap().report.candidates.len() / 2;
    h.get_by_label_contains(&format!("{first}: ")).click();
    h.run();
    h.key_press(Key::End);
    h.run();
    let loops = Timing::of(h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap()).loops;
    h.get_by_label(&format!("loop {loops} of {loops}"));
    // The cycle's last strike three frames earlier: the loop gets shorter under the playhead.
    let (_, end) = cycle_edges(&h);
    h.state_mut().plot.selected = Some(end);
    let before = h.state().computed.as_ref().unwrap().report.result.clip.frame_count();
    for _ in 0..3 {
        h.key_press_modifiers(Modifiers::ALT, Key::ArrowLeft);
    }
    h.run();
    let after = h.state().computed.as_ref().unwrap().report.result.clip.frame_count();
    assert!(after < before, "the loop did not get shorter ({before} -> {after} frames)");
    assert!(
        h.query_by_label(&format!("loop {} of {loops}", loops + 1)).is_none(),
        "the transport counts past the last loop"
    );
    h.get_by_label(&format!("loop {loops} of {loops}"));
    let (doc, c) = (h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    let shown = frames(doc, c, &h.state().playback);
    assert!(shown.label.starts_with(&format!("loop {loops} of {loops}")), "{}", shown.label);
}

#[test]
fn a_method_chosen_by_hand_never_shows_autos_reason_as_its_own() {
    let mut h = harness(&bundled_copy("why"));
    let auto_reason = h.state().computed.as_ref().unwrap().report.reason.clone();
    assert!(!auto_reason.is_empty());
    h.get_by_label(&format!("why: {auto_reason}"));
    h.get_by_label("Method").click();
    h.run();
    h.get_by_label("mirror").click();
    h.run();
    assert!(h.query_by_label(&format!("why: {auto_reason}")).is_none(), "auto's reason under a hand-picked method");
    h.get_by_label("why: mirror chosen by hand");
    // What auto would keep is said as auto's.
    let kept = h.state().computed.as_ref().unwrap().auto_choice.clone().unwrap().0;
    h.get_by_label(&format!("auto would keep {}", kept.name()));
}

#[test]
fn the_plot_compares_the_loop_smoothed_as_the_take_is() {
    let mut h = harness(&bundled_copy("smooth"));
    h.get_by_label("Method").click();
    h.run();
    h.get_by_label("raw").click();
    h.run();
    let (doc, c) = (h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    assert_eq!(c.report.method, cyclify::cyclify::Method::Raw);
    let (start, step, red) = cyclify::app::plot::corrected_curve(doc, c);
    let dt = doc.clip.frame_time_secs();
    let white = |t: f64| {
        let f = t / dt;
        let (i, u) = (f.floor() as usize, (f - f.floor()) as f32);
        doc.distance[i] * (1.0 - u) + doc.distance[i + 1] * u
    };
    // Away from the seam (where the raw cut jumps and the take runs on), the raw cut's curve
    // is the take's: red lies on white, at the minima too.
    let margin = (0.1 / dt) as usize;
    let worst =
        (margin..red.len() - margin).map(|k| (red[k] - white(start + k as f64 * step)).abs()).fold(0f32, f32::max);
    assert!(worst < 2e-3, "the raw cut's curve is {worst:.4} body heights off the take's");
}

#[test]
fn editing_the_chosen_cycles_events_holds_it_until_re_pick() {
    let mut h = harness(&bundled_copy("pin"));
    let cycle = h.state().computed.as_ref().unwrap().report.cycle.clone();
    let dt = h.state().document.as_ref().unwrap().clip.frame_time_secs();
    let (_, end) = cycle_edges(&h);
    // Its last strike dragged three frames on: the loop is still this cycle, three frames longer.
    let from = event_pos(&h, end);
    let to = plot_pos(&h, cycle.end() + 3.0 * dt, 0.0);
    drag(&mut h, from, egui::pos2(to.x, from.y));
    let now = h.state().computed.as_ref().unwrap().report.cycle.clone();
    assert!((now.start() - cycle.start()).abs() < 1e-9, "auto picked another cycle: {:?}", (now.start(), now.end()));
    assert!(
        (now.end() - (cycle.end() + 3.0 * dt)).abs() < 0.5 * dt,
        "the end is at {} (was {})",
        now.end(),
        cycle.end()
    );
    assert!(matches!(
        h.state().document.as_ref().unwrap().settings.cycle,
        cyclify::app::state::CycleSetting::Pinned { .. }
    ));
    h.get_by_label_contains("stays chosen while you edit");
    // A double-click add holds it too.
    let mid = 0.5 * (now.start() + now.end());
    let pos = plot_low(&h, mid + 0.013);
    let count = h.state().document.as_ref().unwrap().events.len();
    double_click(&mut h, pos);
    assert_eq!(h.state().document.as_ref().unwrap().events.len(), count + 1, "the double click added no event");
    let again = h.state().computed.as_ref().unwrap().report.cycle.clone();
    assert!((again.start() - now.start()).abs() < 1e-9 && (again.end() - now.end()).abs() < 1e-9);
    // Undo twice: the events and the automatic cycle are back, and the message is gone.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    let doc = h.state().document.as_ref().unwrap();
    assert_eq!(doc.settings.cycle, cyclify::app::state::CycleSetting::Auto);
    assert!(!doc.is_dirty());
    assert!(h.query_by_label_contains("stays chosen").is_none(), "the message stays after undo");
    // Re-pick: after an edit, auto chooses again.
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run();
    h.get_by_label("Re-pick").click();
    h.run();
    assert_eq!(h.state().document.as_ref().unwrap().settings.cycle, cyclify::app::state::CycleSetting::Auto);
}

#[test]
fn a_double_click_add_keeps_the_left_right_alternation() {
    use cyclify::events::{EventKind, Side};
    let mut h = harness(&bundled_copy("alternate"));
    let doc = h.state().document.as_ref().unwrap();
    // A left mid-swing and the left strike after it.
    let i = (0..doc.events.len() - 1)
        .find(|&i| {
            let (a, b) = (doc.events[i], doc.events[i + 1]);
            a.kind == EventKind::MidSwing
                && a.side == Some(Side::Left)
                && b.kind == EventKind::Strike
                && b.side == Some(Side::Left)
        })
        .expect("the walk has a left mid-swing before a left strike");
    let t = 0.5 * (doc.events[i].t_secs + doc.events[i + 1].t_secs);
    let n = doc.events.len();
    let pos = plot_low(&h, t);
    h.hover_at(pos);
    h.run();
    double_click(&mut h, pos);
    let doc = h.state().document.as_ref().unwrap();
    assert_eq!(doc.events.len(), n + 1, "no event added");
    let added = doc.events[i + 1];
    assert!(
        !(added.kind == EventKind::Strike && added.side == Some(Side::Right)),
        "a right strike between a left mid-swing and a left strike"
    );
    // Every mid-swing is the foot that strikes next, and strikes alternate feet.
    let strikes: Vec<Side> = doc.events.iter().filter(|e| e.kind == EventKind::Strike).filter_map(|e| e.side).collect();
    assert!(strikes.windows(2).all(|w| w[0] != w[1]), "strikes no longer alternate: {strikes:?}");
    for (k, e) in doc.events.iter().enumerate().filter(|(_, e)| e.kind == EventKind::MidSwing) {
        if let Some(next) = doc.events[k..].iter().find(|x| x.kind == EventKind::Strike) {
            assert_eq!(e.side, next.side, "the mid-swing at {:.3} s is not the foot that strikes next", e.t_secs);
        }
    }
    // Where a strike is missing (a left one between two right ones), the add restores it.
    let path = bundled_copy("alternate-missing");
    let mut h = harness(&path);
    let doc = h.state_mut().document.as_mut().unwrap();
    let j = (2..doc.events.len() - 2)
        .find(|&j| doc.events[j].kind == EventKind::Strike && doc.events[j].side == Some(Side::Left))
        .unwrap();
    let (t, removed) = (doc.events[j].t_secs, doc.events[j]);
    doc.delete_event(j + 1);
    doc.delete_event(j);
    h.run();
    let pos = plot_low(&h, t);
    h.hover_at(pos);
    h.run();
    double_click(&mut h, pos);
    let doc = h.state().document.as_ref().unwrap();
    let back = doc.events[j];
    assert_eq!((back.kind, back.side), (removed.kind, removed.side));
}

#[test]
fn playback_keeps_real_time_and_says_when_frames_are_dropped() {
    let mut h = harness(&bundled_copy("clock"));
    // The harness draws four frames a second; the walk is 120 fps.
    let fps = 1.0 / h.state().document.as_ref().unwrap().clip.frame_time_secs();
    h.get_by_label("Play").click();
    h.step();
    let t0 = h.state().playback.t_secs;
    for _ in 0..2 {
        h.step();
    }
    let moved = h.state().playback.t_secs - t0;
    assert!((moved - 0.5).abs() < 1e-6, "two frames a quarter of a second apart played {moved:.3} s");
    h.step();
    h.get_by_label(&format!("drawing 4 of {fps:.0} fps"));
    // Paused, nothing is said.
    h.key_press(Key::Space);
    h.step();
    assert!(h.query_by_label_contains("drawing").is_none());
}

#[test]
fn the_view_and_the_transport_name_the_take_alike() {
    let mut h = harness(&bundled_copy("take-words"));
    let tm = Timing::of(h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    let pos = plot_low(&h, 0.5 * tm.cycle.0);
    click_at(&mut h, pos);
    h.get_by_label("take, outside the chosen cycle");
    let (doc, c) = (h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    assert!(frames(doc, c, &h.state().playback).label.ends_with("outside the chosen cycle"));
    // Played on into the cycle, both say inside.
    let steps = ((tm.cycle.0 - 0.5 * tm.cycle.0) / tm.dt).ceil() as usize + 2;
    for _ in 0..steps {
        h.key_press(Key::ArrowRight);
    }
    h.run();
    h.get_by_label("take, inside the chosen cycle");
    let (doc, c) = (h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    assert!(frames(doc, c, &h.state().playback).label.ends_with("inside the chosen cycle"));
}

#[test]
fn the_blend_controls_are_off_for_methods_they_do_not_change() {
    let mut h = harness(&bundled_copy("blend"));
    h.get_by_label("Method").click();
    h.run();
    h.get_by_label("mirror").click();
    h.run();
    use egui::accesskit::Role;
    assert!(
        h.get_by_role_and_label(Role::Slider, "Blend").accesskit_node().is_disabled(),
        "the blend length is live for mirror"
    );
    h.get_by_label("Method").click();
    h.run();
    h.get_by_label("guided").click();
    h.run();
    assert!(!h.get_by_role_and_label(Role::Slider, "Blend").accesskit_node().is_disabled());
}

#[test]
fn each_clip_starts_its_by_hand_span_at_its_own_cycle() {
    let mut h = harness(&bundled_copy("span"));
    h.state_mut().hand_span = (5.0, 6.0);
    let other = shared("cmu-bvh11/131_03.bvh");
    h.state_mut().open(&other);
    h.run();
    let c = h.state().computed.as_ref().unwrap();
    let cycle = (c.report.cycle.start(), c.report.cycle.end());
    assert_eq!(h.state().hand_span, cycle, "the span typed for the last clip carried over");
}

#[test]
fn figures_that_read_the_same_are_grey() {
    let turn = figures::ROWS.iter().find(|r| r.name == "turn added").unwrap();
    // 0.0 before, 0.04 after: both read 0.0.
    assert_eq!(figures::after_color(turn, 0.0, 0.04), figures::SAME);
    assert_eq!(figures::after_color(turn, 0.0, 3.0), figures::WORSE);
}

#[test]
fn the_cycle_list_says_what_its_numbers_mean() {
    let mut h = harness(&bundled_copy("cycle-list"));
    h.get_by_label("Cycle").click();
    h.run();
    let option = h.get_by_label_contains("0: ");
    assert!(
        option.accesskit_node().label().is_some_and(|l| l.contains("untypical")),
        "{:?}",
        option.accesskit_node().label()
    );
    assert!(cyclify::app::settings::CANDIDATE_SCORE.contains("lower is better"));
    h.get_by_label("Re-pick").hover();
    h.run();
}

#[test]
fn escape_closes_an_open_list_before_anything_else() {
    let mut h = harness(&bundled_copy("escape"));
    h.key_press_modifiers(Modifiers::COMMAND, Key::E);
    h.run();
    h.get_by_label("Method").click();
    h.run();
    assert!(egui::Popup::is_any_open(&h.ctx), "the list did not open");
    h.key_press(Key::Escape);
    h.run();
    assert!(!egui::Popup::is_any_open(&h.ctx), "Escape left the list open");
    assert!(h.state().export.open, "Escape closed the export window under the list");
    h.key_press(Key::Escape);
    h.run();
    assert!(!h.state().export.open);
}

#[test]
fn with_no_clip_the_transport_offers_play() {
    let dir = std::env::temp_dir().join(format!("cyclify-ui-noclip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\n").unwrap();
    let mut app = EditorApp::headless(None);
    app.open(&bad);
    let mut h = Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.step();
    assert!(h.query_by_label("Pause").is_none(), "the transport says Pause with nothing to play");
    assert!(h.get_by_label("Play").accesskit_node().is_disabled());
}

#[test]
fn the_shortcuts_window_shows_each_description_whole() {
    let mut h = harness(&bundled_copy("shortcuts"));
    h.key_press(Key::F1);
    h.run();
    h.run();
    let window = h.ctx.memory(|m| m.area_rect(egui::Id::unique("Shortcuts"))).expect("no Shortcuts window");
    for (_, what) in cyclify::app::keys::SHORTCUTS {
        let r = h.get_by_label(what).rect();
        assert!(
            r.right() <= window.right() + 0.5 && r.height() < 22.0,
            "'{what}' is cut or wrapped: {r:?} in {window:?}"
        );
    }
}

#[test]
fn the_drag_readout_stays_inside_the_window() {
    let mut h = harness(&bundled_copy("readout"));
    let n = h.state().document.as_ref().unwrap().events.len();
    // The last event, near the right edge of the plot.
    let from = event_pos(&h, n - 1);
    h.hover_at(from);
    h.run();
    h.drag_at(from);
    h.run();
    for k in 1..=3 {
        h.hover_at(from + egui::vec2(-2.0 * k as f32, 0.0));
        h.run();
    }
    let r = h.state().plot.readout_rect.expect("no readout while dragging");
    assert!(r.right() <= 1400.0 && r.left() >= 0.0 && r.top() >= 0.0, "the readout is clipped: {r:?}");
    h.drop_at(from);
    h.run();
}

#[test]
fn the_joint_curves_legend_leaves_the_curves_clear() {
    let mut h = harness(&bundled_copy("legend"));
    let j = h.state().computed.as_ref().unwrap().rig.body.feet.left.0;
    h.state_mut().pick_joint(j);
    h.run();
    h.run();
    let plot = h.state().curves_rect.expect("the joint curves were not drawn");
    for name in ["x", "y", "z"] {
        let r = h.get_by_label(&format!("{name} original (dashed) / corrected")).rect();
        assert!(!r.intersects(plot), "the legend entry '{name}' covers the curves: {r:?} in {plot:?}");
    }
}

#[test]
fn side_by_side_characters_stand_clear_of_each_other() {
    for rel in ["fbx/cmu-131_03.fbx", "gltf/khronos-CesiumMan.glb", "cmu-bvh11/131_03.bvh"] {
        let mut h = harness(&shared(rel));
        h.run();
        let s = cyclify::app::view::summary(h.state()).expect("nothing in view");
        assert_eq!(s.avatar_spans.len(), 2, "{rel}");
        let (a, b) = (s.avatar_spans[0], s.avatar_spans[1]);
        assert!(a.1 < b.0 || b.1 < a.0, "{rel}: the avatars overlap across the view: {a:?} and {b:?}");
    }
}

#[test]
fn the_restore_notice_leaves_the_plot_clear_at_900_by_600() {
    let path = bundled_copy("notice");
    let mut h = harness(&path);
    h.state_mut().document.as_mut().unwrap().delete_event(0);
    h.state_mut().save_sidecar();
    let mut h = harness_sized(&path, [900.0, 600.0]);
    h.run();
    let toast = h.ctx.memory(|m| m.area_rect(egui::Id::unique("toast"))).expect("no notice");
    let plot = *h.state().plot.transform.unwrap().frame();
    let axis = plot.expand2(egui::vec2(30.0, 20.0));
    assert!(!toast.intersects(axis), "the notice {toast:?} covers the plot {plot:?}");
}

#[test]
fn onion_skins_show_poses_either_side_across_the_seam() {
    let mut h = harness(&bundled_copy("onion"));
    h.key_press(Key::S);
    h.run();
    let tm = Timing::of(h.state().document.as_ref().unwrap(), h.state().computed.as_ref().unwrap());
    // On the seam: the poses before it are the first loop's end, those after the second's start.
    h.state_mut().playback.t_secs = tm.loop_secs();
    assert!(cyclify::app::view::summary(h.state()).unwrap().ghost_frames.is_empty());
    h.key_press(Key::G);
    h.run();
    let s = cyclify::app::view::summary(h.state()).unwrap();
    let l = tm.loop_frames;
    let per = 2 * cyclify::app::view::ONION_POSES;
    assert_eq!(s.ghost_frames.len(), 2 * per, "two avatars, {per} poses each: {:?}", s.ghost_frames);
    assert!(s.ghost_frames.iter().any(|f| *f < l) && s.ghost_frames.iter().any(|f| *f > l), "{:?}", s.ghost_frames);
    assert!(s.ghosts > 0);
}

#[test]
fn trajectories_show_the_root_and_the_feet_on_the_ground() {
    let mut h = harness(&bundled_copy("trails"));
    let before = cyclify::app::view::summary(h.state()).unwrap().trail_segments;
    assert_eq!(before, 0);
    h.key_press(Key::T);
    h.run();
    let s = cyclify::app::view::summary(h.state()).unwrap();
    // Root, left foot and right foot for each avatar.
    assert_eq!(s.trails, 6);
    assert!(s.trail_segments > 100, "{} segments", s.trail_segments);
    assert!(
        s.trail_height_above_floor.abs() < 0.01,
        "the trajectories float {} body heights up",
        s.trail_height_above_floor
    );
}

#[test]
fn b_flips_one_avatar_between_the_original_and_the_loop() {
    let mut h = harness(&bundled_copy("ab"));
    assert_eq!(cyclify::app::view::summary(h.state()).unwrap().avatar_spans.len(), 2);
    h.key_press(Key::B);
    h.run();
    let s = cyclify::app::view::summary(h.state()).unwrap();
    assert_eq!(s.avatar_spans.len(), 1);
    assert!(s.label.starts_with("B: corrected"), "{}", s.label);
    let b_span = s.avatar_spans[0];
    h.key_press(Key::B);
    h.run();
    let s = cyclify::app::view::summary(h.state()).unwrap();
    assert!(s.label.starts_with("A: original"), "{}", s.label);
    // In the same place: only the poses differ.
    let a_span = s.avatar_spans[0];
    assert!((0.5 * (a_span.0 + a_span.1) - 0.5 * (b_span.0 + b_span.1)).abs() < 0.3, "{a_span:?} vs {b_span:?}");
    h.key_press(Key::O);
    h.run();
    assert_eq!(h.state().view.layout, cyclify::app::Layout::SideBySide);
}

#[test]
fn camera_presets_look_from_the_front_the_side_and_the_top() {
    let mut h = harness(&bundled_copy("presets"));
    h.key_press(Key::Num1);
    h.run();
    let s = cyclify::app::view::summary(h.state()).unwrap();
    assert!(s.eye_along_facing > 0.95, "front: the camera is not in front of the avatar ({})", s.eye_along_facing);
    h.key_press(Key::Num3);
    h.run();
    let s = cyclify::app::view::summary(h.state()).unwrap();
    assert!(s.eye_along_facing.abs() < 0.1, "side: {}", s.eye_along_facing);
    h.key_press(Key::Num7);
    h.run();
    let s = cyclify::app::view::summary(h.state()).unwrap();
    assert!(s.eye_along_up > 0.99, "top: the camera looks down at {}", s.eye_along_up);
    h.key_press_modifiers(Modifiers::COMMAND, Key::Num1);
    h.run();
    assert!(cyclify::app::view::summary(h.state()).unwrap().eye_along_facing < -0.95, "back");
}

#[test]
fn clicking_a_bone_picks_its_joint_for_the_curves() {
    let mut h = harness(&bundled_copy("pick"));
    let app = h.state();
    let (doc, c) = (app.document.as_ref().unwrap(), app.computed.as_ref().unwrap());
    let knee = c.corrected_stream.skeleton().parent(c.rig.body.feet.right).unwrap();
    let rect = app.view_rect.expect("the view was not drawn");
    let shown = frames(doc, c, &app.playback);
    let at = cyclify::app::view::joint_on_screen(doc, c, &app.camera, &shown, &app.view, rect, c.rig.body.feet.right.0)
        .expect("the shin is off screen");
    assert!(rect.contains(at));
    let _ = knee;
    click_at(&mut h, at);
    assert_eq!(h.state().picked_joint, Some(h.state().computed.as_ref().unwrap().rig.body.feet.right.0));
    assert!(h.state().show_curves, "the joint curves did not open");
    h.get_by_label("Joint curves");
}

#[test]
fn a_row_of_the_every_method_table_applies_its_method() {
    let mut h = harness(&bundled_copy("rows"));
    h.get_by_label("Every method").scroll_to_me();
    h.run();
    h.get_by_label("Every method").click();
    h.run();
    h.get_by_label("crossfade").scroll_to_me();
    h.run();
    h.get_by_label("crossfade").click();
    h.run();
    assert_eq!(h.state().computed.as_ref().unwrap().report.method, cyclify::cyclify::Method::Crossfade);
    assert_eq!(h.state().document.as_ref().unwrap().settings.method, cyclify::cyclify::Method::Crossfade);
    h.get_by_label("> crossfade");
}

#[test]
fn the_hands_drive_the_key_events_of_a_wave() {
    let path = shared_copy("bandai-namco/sample/dataset-2_wave-both-hands_normal_003.bvh", "wave");
    let mut h = harness(&path);
    let feet_events = h.state().document.as_ref().unwrap().events.len();
    h.get_by_label("Event joints").click();
    h.run();
    h.get_by_label_contains("hands (").click();
    h.run();
    let doc = h.state().document.as_ref().unwrap();
    let (l, r) = doc.event_joint_names();
    assert!(l.to_lowercase().contains("hand") || l.to_lowercase().contains("wrist"), "{l}, {r}");
    let hand_events = doc.events.len();
    assert!(hand_events > feet_events + 2, "the hands give {hand_events} events, the feet {feet_events}");
    assert!(!doc.events_edited(), "the events are the hands' detected ones");
    let c = h.state().computed.as_ref().unwrap();
    assert_eq!(c.rig.body.feet.left.0, doc.clip.skeleton().joints().iter().position(|j| j.name == l).unwrap());
    // Saved and reopened: the hands again. Undone: the feet.
    h.state_mut().save_sidecar();
    let h2 = harness(&path);
    assert_eq!(h2.state().document.as_ref().unwrap().events.len(), hand_events);
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(h.state().document.as_ref().unwrap().events.len(), feet_events);
}

/// CesiumMan's base-colour texture drawn by the wgpu view: with the materials the character
/// shows the texture's colours, with the tint alone it does not.
#[test]
fn a_textured_character_is_drawn_with_its_texture() {
    let path = shared("gltf/khronos-CesiumMan.glb");
    let render = |materials: bool| {
        let path = path.clone();
        let mut h = view_harness_on(move |app| {
            app.open(&path);
            app.view.materials = materials;
            app.view.layout = cyclify::app::Layout::Flip;
            app.camera.frame_all = true;
        });
        h.run();
        let parts = h.state().0.renderer.as_ref().unwrap().part_count();
        (h.render().expect("render"), parts)
    };
    let (textured, parts) = render(true);
    assert!(parts >= 1);
    let doc = cyclify::app::state::Document::open(&path).unwrap();
    let texture = doc.meshes.iter().flat_map(|m| m.materials()).find_map(|m| m.base_color_texture.clone());
    let texture = texture.expect("CesiumMan has a base-colour texture");
    assert!(texture.image.width() >= 64 && texture.mime == "image/jpeg" || texture.mime == "image/png");
    let (tinted, _) = render(false);
    // Pixels of the character: not the background.
    let bg = textured.get_pixel(2, 2).0;
    let differs = |a: [u8; 4], b: [u8; 4]| a.iter().zip(b).take(3).any(|(x, y)| x.abs_diff(y) > 12);
    let character: Vec<(u32, u32)> = (0..textured.height())
        .flat_map(|y| (0..textured.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| differs(tinted.get_pixel(x, y).0, bg))
        .collect();
    assert!(character.len() > 2000, "the character covers {} pixels", character.len());
    let changed =
        character.iter().filter(|&&(x, y)| differs(textured.get_pixel(x, y).0, tinted.get_pixel(x, y).0)).count();
    assert!(changed * 2 > character.len(), "only {changed} of {} pixels show the texture", character.len());
}

/// A long take whose feet shift while planted (a sword slash): where the loop auto keeps holds
/// a planted foot, it holds it where the capture has it (within the foot-lock bar), and the
/// figure is in the table.
#[test]
fn the_foot_lock_never_moves_a_planted_foot_from_the_capture() {
    let path = shared_copy("bandai-namco/sample/dataset-1_slash_normal_002.bvh", "slash");
    let mut h = harness(&path);
    h.run();
    let c = h.state().computed.as_ref().unwrap();
    assert!(c.report.after.meets_bar(), "{:?}", c.report.after.misses());
    // Every technique's loop, locked or not.
    for r in &c.report.results {
        if let Some(f) = r.figures() {
            assert!(
                f.foot_lock_offset <= cyclify::cyclify::FOOT_LOCK_OFFSET_LIMIT,
                "{}: a held foot {:.2}% of body height from the capture's",
                r.method.name(),
                f.foot_lock_offset
            );
        }
    }
    h.get_by_label("foot lock");
    // Forced on, every technique's held feet stay within the bar of the capture's plants, and
    // the table judges the figure against it.
    h.get_by_label("Foot lock").click();
    h.run();
    h.get_by_label("on").click();
    h.run();
    let c = h.state().computed.as_ref().unwrap();
    for r in &c.report.results {
        if let Some(f) = r.figures() {
            assert!(
                f.foot_lock_offset <= cyclify::cyclify::FOOT_LOCK_OFFSET_LIMIT,
                "{}: {:.2}%",
                r.method.name(),
                f.foot_lock_offset
            );
        }
    }
    let f = &c.report.after;
    assert_eq!(f.meets_bar(), f.misses().is_empty());
}

/// Playing moves the playhead only: the plot's curves (a long take's whole curve, at most two
/// points a pixel column) are made once for what is in view and reused frame after frame.
#[test]
fn playing_redraws_the_playhead_not_the_whole_curve() {
    let mut h = harness(&bundled_copy("plot-cache"));
    let made = h.state().plot.curves_made;
    h.get_by_label("Play").click();
    for _ in 0..6 {
        h.step();
    }
    assert!(h.state().playback.t_secs > 0.5, "playback did not move");
    assert_eq!(h.state().plot.curves_made, made, "the curves were made again while playing");
    // Zooming makes them again, once.
    h.key_press(Key::F);
    h.step();
    h.step();
    assert_eq!(h.state().plot.curves_made, made + 1);
}

/// Enter in the Export As window exports.
#[test]
fn enter_exports() {
    let path = bundled_copy("enter");
    let mut h = harness(&path);
    h.key_press_modifiers(Modifiers::COMMAND, Key::E);
    h.run();
    h.key_press(Key::Enter);
    h.run();
    assert!(path.with_file_name("walk.loop.bvh").is_file());
    assert!(!h.state().export.open);
}
