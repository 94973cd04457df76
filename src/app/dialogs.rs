//! Questions and notices: the unsaved-edits question (the same for Open and Quit), the
//! shortcut list, About, the error banner and the toast. Notices float over the panels, so
//! that an error never changes the layout.

use super::{EditorApp, Pending, keys};
use egui::Color32;

/// The answer to "save the unsaved edits?".
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Answer {
    Save,
    Discard,
    Cancel,
}

pub fn dialogs_ui(app: &mut EditorApp, ctx: &egui::Context) {
    if let Some(p) = app.pending.clone() {
        let what = match &p {
            Pending::Open(path) => {
                format!("open {}", path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default())
            }
            Pending::Quit => "quit".into(),
        };
        let mut answer = None;
        egui::Modal::new(egui::Id::unique("unsaved edits")).show(ctx, |ui| {
            ui.heading("Unsaved edits");
            let name = app
                .document
                .as_ref()
                .and_then(|d| d.path.file_name().map(|n| n.to_string_lossy().into_owned()))
                .unwrap_or_default();
            ui.label(format!(
                "{name} has edits to its events or settings that are not saved. Save them before you {what}?"
            ));
            ui.add_space(6.0);
            ui.horizontal(|ui| {
                if ui.button("Save").on_hover_text("Save the events and settings beside the clip, then go on").clicked()
                {
                    answer = Some(Answer::Save);
                }
                if ui.button("Discard").on_hover_text("Forget the edits, then go on").clicked() {
                    answer = Some(Answer::Discard);
                }
                if ui.button("Cancel").on_hover_text("Stay, with the edits").clicked() {
                    answer = Some(Answer::Cancel);
                }
            });
        });
        if let Some(a) = answer {
            app.resolve_pending(ctx, a);
        }
    }
    if app.show_shortcuts {
        // Each description on one line: the window is as wide as its longest, and scrolls
        // down when the window is short.
        let max_height = (ctx.content_rect().height() - 80.0).max(200.0);
        egui::Window::new("Shortcuts")
            .id(egui::Id::unique("Shortcuts"))
            .open(&mut app.show_shortcuts)
            .resizable(false)
            .show(ctx, |ui| {
                egui::ScrollArea::vertical().max_height(max_height).show(ui, |ui| {
                    egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                        for (k, v) in keys::SHORTCUTS {
                            ui.add(egui::Label::new(egui::RichText::new(*k).strong()).extend());
                            ui.add(egui::Label::new(*v).extend());
                            ui.end_row();
                        }
                    });
                });
                ui.small("Playback keys work whatever has focus, except while typing in a field.");
            });
    }
    if app.show_about {
        egui::Window::new("About cyclify").open(&mut app.show_about).show(ctx, |ui| {
            ui.label(format!("cyclify {}", env!("CARGO_PKG_VERSION")));
            ui.label("Makes motion-capture cycles loop seamlessly (after Ahmed, Mokhtarian & Hilton, 2003).");
            ui.label(
                "The bundled clip is from the CMU Graphics Lab Motion Capture Database, mocap.cs.cmu.edu, \
                 created with funding from NSF EIA-0196217.",
            );
        });
    }
}

/// The error banner (until dismissed) and the toast (a few seconds), over the view.
pub fn notices_ui(app: &mut EditorApp, ctx: &egui::Context) {
    let now = ctx.input(|i| i.time);
    let top = ctx.content_rect().center_top() + egui::vec2(0.0, 32.0);
    if let Some(e) = app.error.clone() {
        egui::Area::new(egui::Id::unique("error banner"))
            .fixed_pos(top)
            .pivot(egui::Align2::CENTER_TOP)
            .order(egui::Order::Foreground)
            .show(ctx, |ui| {
                egui::Frame::popup(ui.style()).fill(Color32::from_rgb(80, 30, 30)).show(ui, |ui| {
                    ui.set_max_width(700.0);
                    ui.horizontal_wrapped(|ui| {
                        ui.colored_label(Color32::from_rgb(255, 200, 200), format!("Error: {e}"));
                        if ui.small_button("Dismiss").clicked() {
                            app.error = None;
                        }
                    });
                });
            });
    }
    if let Some(t) = &mut app.toast {
        let until = *t.until.get_or_insert(now + 6.0);
        if now > until {
            app.toast = None;
        } else {
            let text = t.text.clone();
            // Top right, below the menu bar: over the view, never over the plot or its axes.
            let pos = ctx.content_rect().right_top() + egui::vec2(-16.0, 36.0);
            let mut close = false;
            egui::Area::new(egui::Id::unique("toast"))
                .fixed_pos(pos)
                .pivot(egui::Align2::RIGHT_TOP)
                .order(egui::Order::Foreground)
                .show(ctx, |ui| {
                    egui::Frame::popup(ui.style()).show(ui, |ui| {
                        ui.set_max_width((0.45 * ctx.content_rect().width()).clamp(260.0, 520.0));
                        ui.horizontal_wrapped(|ui| {
                            ui.label(&text);
                            close = ui.small_button("x").clicked();
                        });
                    });
                });
            if close {
                app.toast = None;
            }
            ctx.request_repaint_after(std::time::Duration::from_millis(250));
        }
    }
}
