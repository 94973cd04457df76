//! The transport bar: play, step, speed, loops, seam mode, a strip showing the played loops
//! with their seams (or the take), and the playhead in the take's own frames and seconds with
//! the loop number beside. Disabled, with the reason, while there is nothing to play.

use super::playback::{self, SEAM_HALF_SECS, Source, Timing};
use super::{EditorApp, plot};
use egui::{Color32, Sense, Stroke};

pub fn timeline_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    let why = app.unavailable();
    let enabled = why.is_none();
    let reason = why.clone().unwrap_or_default();
    ui.add_space(2.0);
    ui.horizontal(|ui| {
        ui.add_enabled_ui(enabled, |ui| transport_ui(app, ui)).response.on_disabled_hover_text(&reason);
        if let Some(w) = &why {
            ui.colored_label(Color32::from_rgb(230, 170, 90), w);
        }
    });
    let tm = playback::timing(app);
    if let Some(tm) = tm.filter(|_| enabled) {
        strip_ui(app, ui, &tm);
    }
    ui.horizontal(|ui| {
        if !app.status.is_empty() {
            ui.small(&app.status);
        }
    });
}

fn transport_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    // Nothing to play: the button offers to play, as it will once a loop is shown.
    let playing = app.playback.playing && app.unavailable().is_none();
    let play = if playing { "Pause" } else { "Play" };
    if ui.button(play).on_hover_text("Play / pause (Space)").clicked() {
        app.playback.playing = !app.playback.playing;
    }
    if ui.button("|<").on_hover_text("First frame (Home)").clicked() {
        playback::to_end(app, false);
    }
    if ui.button("<").on_hover_text("One frame back (Left)").clicked() {
        playback::step_frames(app, -1);
    }
    if ui.button(">").on_hover_text("One frame on (Right)").clicked() {
        playback::step_frames(app, 1);
    }
    if ui.button(">|").on_hover_text("Last frame (End)").clicked() {
        playback::to_end(app, true);
    }
    egui::ComboBox::from_label("Speed")
        .width(60.0)
        .selected_text(format!("{}x", app.playback.speed))
        .show_ui(ui, |ui| {
            for s in [0.1, 0.25, 0.5, 1.0, 2.0] {
                ui.selectable_value(&mut app.playback.speed, s, format!("{s}x"));
            }
        })
        .response
        .on_hover_text("Playback speed");
    let mut seam = app.playback.seam_mode;
    if ui
        .checkbox(&mut seam, "Seam")
        .on_hover_text(format!(
            "Play only the {SEAM_HALF_SECS} s either side of the wrap from the first loop to the second (S)"
        ))
        .changed()
    {
        playback::set_seam_mode(app, seam);
    }
    let before = app.playback.repeats;
    let label = ui.label("Loops").on_hover_text("How many loops play in a row, the root carried on");
    ui.add(egui::DragValue::new(&mut app.playback.repeats).range(1..=20)).labelled_by(label.id);
    if before != app.playback.repeats {
        app.request();
    }
    let Some(tm) = playback::timing(app) else { return };
    ui.separator();
    // The playhead in the take's own frames and seconds.
    let mut frame = tm.take_frame(&app.playback);
    let label = ui.label("Frame").on_hover_text("The take's frame at the playhead (type one to go there)");
    let max = tm.take_frames.saturating_sub(1);
    if ui.add(egui::DragValue::new(&mut frame).range(0..=max)).labelled_by(label.id).changed() {
        playback::scrub_take(app, frame as f64 * tm.dt);
    }
    ui.label(format!("{:.3} s", tm.take_time(&app.playback)));
    match tm.loop_index(&app.playback) {
        Some(k) => {
            ui.label(format!("loop {} of {}", k + 1, tm.loops)).on_hover_text("Which repetition of the loop is playing")
        }
        None => {
            let inside = tm.phase_of(tm.take_time(&app.playback)).is_some();
            ui.label(format!("take, {}", playback::take_place(inside)))
                .on_hover_text("The take itself is shown (scrubbed in the plot); the corrected loop plays beside it inside the chosen cycle")
        }
    };
    if app.playback.seam_mode {
        let from_seam = app.playback.t_secs - tm.loop_secs();
        ui.label(format!("{:+.3} s from the seam", from_seam));
    }
    let clip_fps = 1.0 / tm.dt;
    if let Some(fps) = app.playback.dropping_frames(clip_fps) {
        ui.colored_label(Color32::from_rgb(230, 170, 90), format!("drawing {fps:.0} of {clip_fps:.0} fps"))
            .on_hover_text("Drawing is slower than the clip: playback keeps real time and skips frames between the ones drawn (step with Left/Right to see every frame)");
    }
}

/// A strip across the window: the played loops with their seams (or the take with the chosen
/// cycle), the playhead; click or drag to scrub.
fn strip_ui(app: &mut EditorApp, ui: &mut egui::Ui, tm: &Timing) {
    let (rect, resp) = ui.allocate_exact_size(egui::vec2(ui.available_width(), 18.0), Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, Color32::from_gray(38));
    let (lo, hi) = tm.range(&app.playback);
    let (lo, hi) = (lo, hi + tm.dt);
    let x_of = |t: f64| rect.left() + ((t - lo) / (hi - lo).max(1e-9)) as f32 * rect.width();
    let t_of = |x: f32| lo + ((x - rect.left()) / rect.width().max(1.0)) as f64 * (hi - lo);
    match app.playback.source {
        Source::Loops => {
            for k in 0..tm.loops {
                let (a, b) = (k as f64 * tm.loop_secs(), (k + 1) as f64 * tm.loop_secs());
                let r =
                    egui::Rect::from_x_y_ranges(x_of(a).max(rect.left())..=x_of(b).min(rect.right()), rect.y_range());
                if r.width() > 0.0 {
                    let shade = if k % 2 == 0 { 58 } else { 48 };
                    painter.rect_filled(r.shrink(1.0), 1.0, Color32::from_gray(shade));
                    painter.text(
                        r.center(),
                        egui::Align2::CENTER_CENTER,
                        format!("loop {}", k + 1),
                        egui::FontId::proportional(10.0),
                        Color32::from_gray(150),
                    );
                }
                if k > 0 {
                    let x = x_of(a);
                    if x >= rect.left() && x <= rect.right() {
                        painter.line_segment(
                            [egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())],
                            Stroke::new(2.0, plot::CYCLE),
                        );
                        painter.text(
                            egui::pos2(x + 3.0, rect.top()),
                            egui::Align2::LEFT_TOP,
                            "seam",
                            egui::FontId::proportional(10.0),
                            plot::CYCLE,
                        );
                    }
                }
            }
        }
        Source::Take => {
            let (a, b) = tm.cycle;
            let r = egui::Rect::from_x_y_ranges(x_of(a).max(rect.left())..=x_of(b).min(rect.right()), rect.y_range());
            if r.width() > 0.0 {
                painter.rect_filled(r, 1.0, plot::CYCLE.gamma_multiply(0.35));
            }
            painter.text(
                rect.left_center() + egui::vec2(4.0, 0.0),
                egui::Align2::LEFT_CENTER,
                "take",
                egui::FontId::proportional(10.0),
                Color32::from_gray(150),
            );
        }
    }
    let x = x_of(app.playback.t_secs);
    painter.line_segment([egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())], Stroke::new(2.0, plot::PLAYHEAD));
    if (resp.clicked() || resp.dragged())
        && let Some(p) = resp.interact_pointer_pos()
    {
        let t = t_of(p.x).clamp(lo, hi - tm.dt);
        app.playback.playing = false;
        app.playback.t_secs = (t / tm.dt).round() * tm.dt;
    }
    resp.on_hover_text("The loops played in a row and their seams: click or drag to scrub");
}
