//! Export As: where (a path, typed or browsed), which format, one loop or a stream of loops,
//! the closing frame, the root (travel or in place), and a frame range of the output. An
//! existing file is replaced only after asking, the open clip never; the write is atomic, and
//! a toast says what was written where.

use super::state::Document;
use super::{EditorApp, Toast};
use crate::cyclify::{RootMode, stream, with_closing_frame};
use crate::io::{check_outputs, write_clip};
use anyhow::{Result, bail};
use std::path::{Path, PathBuf};

/// The file formats the editor writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Bvh,
    Gltf,
    Glb,
}

impl Format {
    pub const ALL: [Format; 3] = [Format::Bvh, Format::Gltf, Format::Glb];

    pub fn extension(self) -> &'static str {
        match self {
            Format::Bvh => "bvh",
            Format::Gltf => "gltf",
            Format::Glb => "glb",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Format::Bvh => "BVH",
            Format::Gltf => "glTF",
            Format::Glb => "GLB",
        }
    }

    /// Whether this build writes the format, or why not.
    pub fn available(self) -> Result<(), &'static str> {
        match self {
            Format::Bvh => Ok(()),
            Format::Gltf | Format::Glb => Err("writing glTF and GLB is not part of this build yet"),
        }
    }
}

/// One loop, or several in a row with the root carried on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum What {
    Loop,
    Stream,
}

/// The Export As dialog's fields.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportState {
    pub open: bool,
    pub path: String,
    pub format: Format,
    pub what: What,
    /// Loops in a stream.
    pub loops: usize,
    /// A single loop with its first frame repeated at the end.
    pub closing_frame: bool,
    pub root: RootMode,
    /// Frames of the output to write, first and last (inclusive); `None`: all.
    pub range: Option<(usize, usize)>,
    /// A path that exists, waiting for "replace it?".
    pub confirm: Option<PathBuf>,
    /// Why the last attempt failed.
    pub problem: Option<String>,
}

impl Default for ExportState {
    fn default() -> Self {
        ExportState {
            open: false,
            path: String::new(),
            format: Format::Bvh,
            what: What::Loop,
            loops: 4,
            closing_frame: false,
            root: RootMode::Travel,
            range: None,
            confirm: None,
            problem: None,
        }
    }
}

impl ExportState {
    /// Fields for a newly opened document: `NAME.loop.bvh` beside it, its root setting.
    pub fn for_document(doc: Option<&Document>) -> ExportState {
        let mut s = ExportState::default();
        if let Some(d) = doc {
            let stem = d.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "clip".into());
            s.path = d.path.with_file_name(format!("{stem}.loop.bvh")).display().to_string();
            s.root = d.settings.root_mode;
        }
        s
    }

    /// The path with the format's extension.
    pub fn set_format(&mut self, f: Format) {
        self.format = f;
        let p = PathBuf::from(&self.path);
        if !self.path.is_empty() {
            self.path = p.with_extension(f.extension()).display().to_string();
        }
    }
}

/// The clip the dialog's fields describe, from the shown result.
pub fn output_clip(app: &EditorApp, s: &ExportState) -> Result<crate::model::Clip> {
    let Some(c) = &app.computed else { bail!("nothing to export: {}", app.unavailable().unwrap_or_default()) };
    let clip = match s.what {
        What::Loop if s.closing_frame => with_closing_frame(&c.rig, &c.report.result, s.root)?,
        What::Loop => stream(&c.rig, &c.report.result, 1, s.root)?,
        What::Stream => stream(&c.rig, &c.report.result, s.loops.max(1), s.root)?,
    };
    Ok(match s.range {
        Some((a, b)) => {
            let n = clip.frame_count();
            let (a, b) = (a.min(n - 1), b.min(n - 1));
            if b < a {
                bail!("the frame range {a}..{b} is empty");
            }
            clip.slice(a, b + 1)
        }
        None => clip,
    })
}

/// Writes what the fields describe to `path` (atomically; never over the open clip). Asks
/// nothing: the dialog asks before replacing a file.
pub fn export_to(app: &mut EditorApp, path: &Path, s: &ExportState) -> Result<usize> {
    let Some(doc) = &app.document else { bail!("no clip is open") };
    // Never over the open clip (or through a link to it), nor a folder or a device.
    check_outputs(&[&doc.path], &[path])?;
    if let Err(why) = s.format.available() {
        bail!("{}: {why}", s.format.name());
    }
    let clip = output_clip(app, s)?;
    write_clip(path, &clip, &crate::io::WriteOptions::default())?;
    let frames = clip.frame_count();
    app.last_export = Some(path.to_owned());
    let where_ = path.parent().map(|p| p.display().to_string()).unwrap_or_default();
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let text = format!(
        "Wrote {name} ({} {}, {frames} frames, {:.2} s) to {where_}",
        s.format.name(),
        match s.what {
            What::Loop => "loop".to_string(),
            What::Stream => format!("stream of {} loops", s.loops),
        },
        frames as f64 * clip.frame_time_secs()
    );
    app.status = text.clone();
    app.toast = Some(Toast { text, until: None });
    Ok(frames)
}

/// The Export button: asks before replacing an existing file.
pub fn start_export(app: &mut EditorApp) {
    let path = PathBuf::from(app.export.path.trim());
    if app.export.path.trim().is_empty() {
        app.export.problem = Some("choose where to write the file".into());
        return;
    }
    if path.exists() {
        app.export.confirm = Some(path);
        return;
    }
    finish_export(app, &path);
}

fn finish_export(app: &mut EditorApp, path: &Path) {
    let s = app.export.clone();
    match export_to(app, path, &s) {
        Ok(_) => {
            app.export.open = false;
            app.export.problem = None;
        }
        Err(e) => app.export.problem = Some(format!("{e:#}")),
    }
}

pub fn export_ui(app: &mut EditorApp, ctx: &egui::Context) {
    if let Some(path) = app.export.confirm.clone() {
        let mut answer = None;
        egui::Modal::new(egui::Id::unique("replace file")).show(ctx, |ui| {
            ui.heading("Replace the file?");
            ui.label(format!("{} already exists. Replace it?", path.display()));
            ui.horizontal(|ui| {
                if ui.button("Replace").clicked() {
                    answer = Some(true);
                }
                if ui.button("Cancel").clicked() {
                    answer = Some(false);
                }
            });
        });
        match answer {
            Some(true) => {
                app.export.confirm = None;
                finish_export(app, &path);
            }
            Some(false) => app.export.confirm = None,
            None => {}
        }
        // The question stands alone until answered.
        return;
    }
    if !app.export.open {
        return;
    }
    let mut open = true;
    let mut browse = false;
    let mut go = false;
    let preview = output_clip(app, &app.export).map(|c| (c.frame_count(), c.duration_secs()));
    let full = {
        let mut s = app.export.clone();
        s.range = None;
        output_clip(app, &s).map(|c| c.frame_count()).unwrap_or(1)
    };
    let s = &mut app.export;
    egui::Window::new("Export As")
        .open(&mut open)
        .collapsible(false)
        .resizable(false)
        .pivot(egui::Align2::CENTER_CENTER)
        .default_pos(ctx.content_rect().center())
        .show(ctx, |ui| {
            egui::Grid::new("export").num_columns(2).spacing([8.0, 6.0]).show(ui, |ui| {
                let label = ui.label("Save to");
                ui.horizontal(|ui| {
                    ui.add(egui::TextEdit::singleline(&mut s.path).desired_width(360.0)).labelled_by(label.id);
                    browse = ui.button("Browse…").clicked();
                });
                ui.end_row();
                ui.label("Format");
                ui.horizontal(|ui| {
                    for f in Format::ALL {
                        let r = ui.add_enabled(f.available().is_ok(), egui::RadioButton::new(s.format == f, f.name()));
                        if let Err(why) = f.available() {
                            r.clone().on_disabled_hover_text(why);
                        }
                        if r.clicked() {
                            s.set_format(f);
                        }
                    }
                });
                ui.end_row();
                ui.label("Contents");
                ui.vertical(|ui| {
                    ui.radio_value(&mut s.what, What::Loop, "One loop")
                        .on_hover_text("The loop once, to be looped by the engine");
                    ui.horizontal(|ui| {
                        ui.radio_value(&mut s.what, What::Stream, "A stream of")
                            .on_hover_text("Several loops in a row with the root carried on");
                        ui.add_enabled(
                            s.what == What::Stream,
                            egui::DragValue::new(&mut s.loops).range(1..=1000).suffix(" loops"),
                        );
                    });
                    ui.add_enabled(s.what == What::Loop, egui::Checkbox::new(&mut s.closing_frame, "Closing frame"))
                        .on_hover_text("Repeat the first pose at the end (for engines that want the closing frame)");
                });
                ui.end_row();
                ui.label("Root");
                ui.horizontal(|ui| {
                    ui.radio_value(&mut s.root, RootMode::Travel, "Travel (as captured)")
                        .on_hover_text("The root moves and turns as captured");
                    ui.radio_value(&mut s.root, RootMode::InPlace, "In place (travel removed)")
                        .on_hover_text("Travel and heading drift removed, for engines that drive the root");
                });
                ui.end_row();
                ui.label("Frames");
                ui.horizontal(|ui| {
                    let mut all = s.range.is_none();
                    if ui.checkbox(&mut all, "All").changed() {
                        s.range = if all { None } else { Some((0, full.saturating_sub(1))) };
                    }
                    if let Some((a, b)) = &mut s.range {
                        let from = ui.label("from");
                        ui.add(egui::DragValue::new(a).range(0..=full.saturating_sub(1))).labelled_by(from.id);
                        let to = ui.label("to");
                        ui.add(egui::DragValue::new(b).range(0..=full.saturating_sub(1))).labelled_by(to.id);
                    }
                });
                ui.end_row();
            });
            match &preview {
                Ok((n, secs)) => ui.small(format!("{n} frames, {secs:.2} s")),
                Err(e) => ui.colored_label(egui::Color32::LIGHT_RED, format!("{e:#}")),
            };
            if let Some(p) = &s.problem {
                ui.colored_label(egui::Color32::LIGHT_RED, p);
            }
            ui.horizontal(|ui| {
                go = ui.add_enabled(preview.is_ok(), egui::Button::new("Export")).clicked();
                if ui.button("Cancel").clicked() {
                    s.open = false;
                }
            });
        });
    if !open {
        app.export.open = false;
    }
    if browse {
        let start = PathBuf::from(&app.export.path);
        let dir = start.parent().map(Path::to_owned).filter(|p| p.is_dir()).unwrap_or_else(|| app.start_dir());
        let name = start.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        app.browser = Some(super::browser::FileBrowser::save_file(dir, name, app.export.format.extension()));
    }
    if go {
        start_export(app);
    }
}
