//! Export As: where (a path, typed or browsed), which format (BVH, glTF with its .bin, GLB),
//! one loop or a stream of loops, the closing frame, the root (travel or in place), a frame
//! range of the output, and for a glTF source whether the loop replaces its animation. An
//! existing file is replaced only after asking, the files the clip was read from never; the
//! writes are atomic, and a toast says what was written where.
//!
//! A glTF or GLB export of a glTF input is the source document written back whole with the
//! loop added as `NAME_loop`; of an FBX input, a new document with the FBX's meshes; of a BVH
//! input, a new document with the box body the view shows. glTF loops end on a closing key
//! at `L / fps` (the pose the next repetition starts from), as the command line writes them.

use super::state::Document;
use super::{EditorApp, Toast};
use crate::cyclify::{Facing, RootForm, RootMode, stream, with_closing_frame};
use crate::io::{OutputFormat, WriteOptions, check_outputs, output_files, write_clip};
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

    /// What the format is, for its button's tooltip.
    pub fn description(self) -> &'static str {
        match self {
            Format::Bvh => "Motion only: the skeleton and one frame of channels per line",
            Format::Gltf => "glTF 2.0 as JSON (.gltf) with its data in a .bin file of the same name beside it",
            Format::Glb => "glTF 2.0 in one binary file (.glb)",
        }
    }

    /// The format a file name asks for.
    pub fn of(path: &Path) -> Option<Format> {
        match OutputFormat::of(path).ok()? {
            OutputFormat::Bvh => Some(Format::Bvh),
            OutputFormat::Gltf => Some(Format::Gltf),
            OutputFormat::Glb => Some(Format::Glb),
        }
    }

    /// Played by time (glTF): a loop ends on a closing key.
    pub fn closing_key(self) -> bool {
        self != Format::Bvh
    }

    /// The format an export of a file of `input` format starts with: the same, FBX as GLB.
    pub fn for_input(input: crate::io::Format) -> Format {
        match input {
            crate::io::Format::Bvh => Format::Bvh,
            crate::io::Format::Gltf => Format::Gltf,
            crate::io::Format::Glb | crate::io::Format::Fbx => Format::Glb,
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
    /// Turn the character to start facing +Z.
    pub face_z: bool,
    /// Frames of the output to write, first and last (inclusive); `None`: all.
    pub range: Option<(usize, usize)>,
    /// How many frames the output had when the range was chosen: a range chosen for other
    /// contents (one loop, then a stream) no longer applies, and the whole output is written.
    pub range_of: usize,
    /// The side panel's root output when the dialog last looked: the dialog follows it,
    /// unless changed in the dialog.
    pub panel_root: RootMode,
    /// glTF written back: the loop replaces the animation it was made from instead of being
    /// added beside it.
    pub replace_animation: bool,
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
            face_z: false,
            range: None,
            range_of: 0,
            panel_root: RootMode::Travel,
            replace_animation: false,
            confirm: None,
            problem: None,
        }
    }
}

impl ExportState {
    /// Fields for a newly opened document: `NAME.loop.EXT` beside it in the input's format
    /// (GLB for FBX, which is read only), its root setting.
    pub fn for_document(doc: Option<&Document>) -> ExportState {
        let mut s = ExportState::default();
        if let Some(d) = doc {
            s.format = Format::for_input(d.file.format);
            let stem = d.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "clip".into());
            s.path = d.path.with_file_name(format!("{stem}.loop.{}", s.format.extension())).display().to_string();
            s.root = d.settings.root_mode;
            s.panel_root = d.settings.root_mode;
        }
        s
    }

    /// The frame range that applies to an output of `frames` frames.
    pub fn range_for(&self, frames: usize) -> Option<(usize, usize)> {
        self.range.filter(|_| self.range_of == frames)
    }

    /// The path with the format's extension.
    pub fn set_format(&mut self, f: Format) {
        self.format = f;
        let p = PathBuf::from(&self.path);
        if !self.path.is_empty() {
            self.path = p.with_extension(f.extension()).display().to_string();
        }
    }

    /// The format the typed path asks for, when its extension names one (else the one chosen).
    fn effective_format(&self) -> Format {
        Format::of(Path::new(self.path.trim())).unwrap_or(self.format)
    }
}

/// What an export in `format` of the open document holds besides the motion, in a sentence.
pub fn contents(doc: &Document, s: &ExportState) -> String {
    let file = &doc.file;
    match s.format {
        Format::Bvh => "The skeleton and the loop's motion (BVH holds no mesh).".into(),
        _ if file.gltf.is_some() => {
            let name = file.gltf.as_ref().map(|g| g.animation_name()).unwrap_or("clip");
            if s.replace_animation {
                format!("The source document whole, with its animation '{name}' replaced by the loop '{name}_loop'.")
            } else {
                let n = file.animations.len();
                let animations = if n == 1 { "its animation".to_string() } else { format!("its {n} animations") };
                format!(
                    "The source document whole (meshes, materials, {animations}) with the loop added as '{name}_loop'."
                )
            }
        }
        _ => {
            let triangles: usize = doc.meshes.iter().map(|m| m.triangle_count()).sum();
            let body = if doc.meshes_from_file {
                format!("the {}'s own mesh ({triangles} triangles)", file.format.name())
            } else {
                format!("a box body ({triangles} triangles, as in the view)")
            };
            format!("A new document: one node a joint, {body}, and the loop, in metres.")
        }
    }
}

/// The clip the dialog's fields describe, from the shown result, within its frame range. glTF: `loops * L + 1` keys,
/// the last one closing the loop.
pub fn output_clip(app: &EditorApp, s: &ExportState) -> Result<crate::model::Clip> {
    let clip = whole_output(app, s)?;
    Ok(match s.range_for(clip.frame_count()) {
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

/// The whole output the dialog's fields describe (before any frame range): one loop, or
/// `loops` loops in a row.
pub fn whole_output(app: &EditorApp, s: &ExportState) -> Result<crate::model::Clip> {
    let Some(c) = &app.computed else { bail!("nothing to export: {}", app.unavailable().unwrap_or_default()) };
    let (rig, piece) = (&c.rig, &c.report.result);
    let loops = if s.what == What::Stream { s.loops.max(1) } else { 1 };
    let form = RootForm { mode: s.root, face: s.face_z.then_some(Facing::PlusZ) };
    let clip = if s.effective_format().closing_key() {
        stream(rig, piece, loops + 1, form)?.slice(0, loops * piece.clip.frame_count() + 1)
    } else if s.what == What::Loop && s.closing_frame {
        with_closing_frame(rig, piece, form)?
    } else {
        stream(rig, piece, loops, form)?
    };
    Ok(clip)
}

/// Writes what the fields describe to `path` (atomically, a `.gltf` with its `.bin`; never
/// over the files the clip was read from). The format is the path's extension's. Asks
/// nothing: the dialog asks before replacing a file.
pub fn export_to(app: &mut EditorApp, path: &Path, s: &ExportState) -> Result<usize> {
    let Some(doc) = &app.document else { bail!("no clip is open") };
    let format = Format::of(path).ok_or_else(|| crate::io::FileError::CannotWrite { path: path.to_owned() })?;
    let s = &ExportState { format, ..s.clone() };
    // Never over the open clip or a file it was read with (a .gltf's buffers and images),
    // through a link to one of them, nor a folder or a device.
    let inputs = doc.file.files();
    let outputs = output_files(path);
    check_outputs(
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
        &outputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )?;
    let full = whole_output(app, s)?.frame_count();
    let range = s.range_for(full);
    let clip = output_clip(app, s)?;
    let options = WriteOptions {
        source: Some(&doc.file),
        animation_name: None,
        replace_animation: s.replace_animation && doc.file.gltf.is_some(),
    };
    let written = write_clip(path, &clip, &options)?;
    let frames = clip.frame_count();
    app.last_export = Some(path.to_owned());
    let where_ = path.parent().map(|p| p.display().to_string()).unwrap_or_default();
    let names: Vec<String> =
        written.iter().map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()).collect();
    // A glTF's last key closes the loop: it lasts (keys - 1) frame times.
    let (count, secs) = if format.closing_key() {
        (format!("{frames} keys"), (frames - 1) as f64 * clip.frame_time_secs())
    } else {
        (format!("{frames} frames"), frames as f64 * clip.frame_time_secs())
    };
    let what = match s.what {
        What::Loop => "loop".to_string(),
        What::Stream => format!("stream of {} loops", s.loops.max(1)),
    };
    let what = match range {
        Some((a, b)) => format!("frames {a}..{b} of the {what}"),
        None => what,
    };
    let root = match s.root {
        RootMode::Travel => "travelling",
        RootMode::InPlace => "in place",
        RootMode::Motion => "root motion",
    };
    let text =
        format!("Wrote {} ({} {what}, {root}, {count}, {secs:.2} s) to {where_}", names.join(" and "), format.name());
    app.status = text.clone();
    app.toast = Some(Toast { text, until: None });
    Ok(frames)
}

/// Opens the Export As dialog with the side panel's root output (what the view shows).
pub fn open_dialog(app: &mut EditorApp) {
    if let Some(d) = &app.document {
        app.export.root = d.settings.root_mode;
        app.export.panel_root = d.settings.root_mode;
    }
    app.export.open = true;
}

/// The Export button: asks before replacing an existing file (a `.gltf` or its `.bin`).
pub fn start_export(app: &mut EditorApp) {
    let path = PathBuf::from(app.export.path.trim());
    if app.export.path.trim().is_empty() {
        app.export.problem = Some("choose where to write the file".into());
        return;
    }
    if Format::of(&path).is_none() {
        app.export.problem =
            Some(format!("{}: name the file .bvh, .gltf or .glb (the format is the extension's)", path.display()));
        return;
    }
    if output_files(&path).iter().any(|p| p.exists()) {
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
        let existing: Vec<PathBuf> = output_files(&path).into_iter().filter(|p| p.exists()).collect();
        egui::Modal::new(egui::Id::unique("replace file")).show(ctx, |ui| {
            if existing.len() > 1 {
                ui.heading("Replace the files?");
                let list: Vec<String> = existing.iter().map(|p| p.display().to_string()).collect();
                ui.label(format!("{} already exist. Replace them?", list.join(" and ")));
            } else {
                ui.heading("Replace the file?");
                let shown = existing.first().unwrap_or(&path);
                ui.label(format!("{} already exists. Replace it?", shown.display()));
            }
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
    let preview = output_clip(app, &app.export).map(|c| {
        let n = c.frame_count();
        if app.export.effective_format().closing_key() {
            (format!("{n} keys"), (n - 1) as f64 * c.frame_time_secs())
        } else {
            (format!("{n} frames"), n as f64 * c.frame_time_secs())
        }
    });
    let full = whole_output(app, &app.export).map(|c| c.frame_count()).unwrap_or(1);
    let doc = app.document.as_ref();
    let browsing = app.browser.is_some();
    let s = &mut app.export;
    // The dialog follows the side panel's Output unless changed here.
    if let Some(d) = doc
        && d.settings.root_mode != s.panel_root
    {
        s.panel_root = d.settings.root_mode;
        s.root = d.settings.root_mode;
    }
    let range_now = s.range_for(full);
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
                // A typed extension chooses the format.
                if let Some(f) = Format::of(Path::new(s.path.trim())) {
                    s.format = f;
                }
                ui.label("Format");
                ui.vertical(|ui| {
                    ui.horizontal(|ui| {
                        for f in Format::ALL {
                            if ui.radio(s.format == f, f.name()).on_hover_text(f.description()).clicked() {
                                s.set_format(f);
                            }
                        }
                    });
                    if let Some(doc) = doc {
                        ui.small(contents(doc, s));
                        if s.format.closing_key() && doc.file.gltf.is_some() {
                            let name = doc.file.gltf.as_ref().map(|g| g.animation_name()).unwrap_or_default();
                            ui.checkbox(&mut s.replace_animation, format!("Replace the animation '{name}'"))
                                .on_hover_text("Write the loop in place of the animation it was made from instead of beside it");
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
                    if s.format.closing_key() {
                        let mut on = true;
                        ui.add_enabled(false, egui::Checkbox::new(&mut on, "Closing key")).on_disabled_hover_text(
                            "glTF is played by time: the last key, at the loop's length, is the pose the next loop starts from",
                        );
                    } else {
                        ui.add_enabled(s.what == What::Loop, egui::Checkbox::new(&mut s.closing_frame, "Closing frame"))
                            .on_hover_text("Repeat the first pose at the end (for engines that want the closing frame)");
                    }
                });
                ui.end_row();
                ui.label("Root");
                ui.horizontal(|ui| {
                    ui.radio_value(&mut s.root, RootMode::Travel, "Travel (as captured)")
                        .on_hover_text("The root moves and turns as captured");
                    ui.radio_value(&mut s.root, RootMode::InPlace, "In place (travel removed)")
                        .on_hover_text("Travel and turn removed, the first frame at the origin, for engines that drive the root");
                    ui.radio_value(&mut s.root, RootMode::Motion, "Root motion")
                        .on_hover_text("A root joint at the ground carries the travel and turn, the hips the rest (Unreal, Unity)");
                    ui.checkbox(&mut s.face_z, "Face +Z").on_hover_text("Turn the character to start facing +Z");
                });
                ui.end_row();
                ui.label("Frames");
                ui.horizontal(|ui| {
                    let mut all = range_now.is_none();
                    if ui.checkbox(&mut all, "All").changed() {
                        s.range = if all { None } else { Some((0, full.saturating_sub(1))) };
                        s.range_of = full;
                    }
                    if let Some((a, b)) = s.range.as_mut().filter(|_| s.range_of == full) {
                        let from = ui.label("from");
                        ui.add(egui::DragValue::new(a).range(0..=full.saturating_sub(1))).labelled_by(from.id);
                        let to = ui.label("to");
                        ui.add(egui::DragValue::new(b).range(0..=full.saturating_sub(1))).labelled_by(to.id);
                    }
                });
                ui.end_row();
            });
            match &preview {
                Ok((n, secs)) => ui.small(match range_now {
                    Some((a, b)) => format!("{n}, {secs:.2} s: frames {a}..{b} of {full}"),
                    None => format!("{n}, {secs:.2} s"),
                }),
                Err(e) => ui.colored_label(egui::Color32::LIGHT_RED, format!("{e:#}")),
            };
            if let Some(p) = &s.problem {
                ui.colored_label(egui::Color32::LIGHT_RED, p);
            }
            ui.horizontal(|ui| {
                // Enter exports (the path field gives up its focus on Enter).
                let enter = !browsing && ui.input(|i| i.key_pressed(egui::Key::Enter));
                go = ui.add_enabled(preview.is_ok(), egui::Button::new("Export")).on_hover_text("Export (Enter)").clicked()
                    || enter && preview.is_ok();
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
