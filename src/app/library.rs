//! A batch output opened as a library (File > Open Library, or `cyclify OUTDIR`): the list of
//! its clips beside the view (verdict, method, name; the failures alone on request), the next
//! and previous clip with Ctrl+PageDown and Ctrl+PageUp, and saving a clip's hand edits
//! (Ctrl+S) makes its loop again into the batch output with them, updating the manifest and
//! the page (`cli::batch::remake_entry`, the batch's own code), so that a later `cyclify
//! batch` keeps the hand-fixed loop.

use super::EditorApp;
use crate::cli::batch::remake_entry;
use crate::cli::manifest::{Entry, MANIFEST_NAME, Manifest, Verdict};
use anyhow::Result;
use std::path::{Path, PathBuf};

/// An open library.
#[derive(Clone, Debug)]
pub struct Library {
    /// The batch output folder.
    pub dir: PathBuf,
    pub manifest: Manifest,
    /// Show only the clips whose loop misses the bar or that could not be read.
    pub failures_only: bool,
    /// The entry (output key) last opened from the list.
    pub selected: Option<String>,
    /// What the last save into the library did.
    pub message: Option<String>,
}

/// The window that asks for a library's folder (File > Open Library).
#[derive(Clone, Debug, Default)]
pub struct LibraryDialog {
    pub path: String,
    pub problem: Option<String>,
}

/// Whether `path` names a batch output: a folder holding `cyclify-batch.json`, or that file.
pub fn is_library(path: &Path) -> bool {
    (path.is_dir() && path.join(MANIFEST_NAME).is_file())
        || (path.is_file() && path.file_name().is_some_and(|n| n == MANIFEST_NAME))
}

impl Library {
    /// Opens a batch output folder, or the folder of the manifest given.
    pub fn open(path: &Path) -> Result<Library> {
        let dir = if path.is_file() { path.parent().map(Path::to_owned).unwrap_or_default() } else { path.to_owned() };
        anyhow::ensure!(
            dir.join(MANIFEST_NAME).is_file(),
            "{}: not a batch output (it has no {MANIFEST_NAME}; make one with `cyclify batch LIBRARY -o {}`)",
            dir.display(),
            dir.display()
        );
        let manifest = Manifest::load(&dir)?;
        Ok(Library { dir, manifest, failures_only: false, selected: None, message: None })
    }

    /// The entries listed: by name, the failures alone when asked.
    pub fn listed(&self) -> Vec<&Entry> {
        let mut list: Vec<&Entry> =
            self.manifest.entries.values().filter(|e| !self.failures_only || e.verdict() != Verdict::Met).collect();
        list.sort_by(|a, b| a.name.cmp(&b.name));
        list
    }

    /// How many loops meet the bar, of how many entries.
    pub fn counts(&self) -> (usize, usize) {
        let met = self.manifest.entries.values().filter(|e| e.verdict() == Verdict::Met).count();
        (met, self.manifest.entries.len())
    }
}

/// Opens a library: its list shows, its first clip (the first failure when there is one)
/// opens.
pub fn open_library(app: &mut EditorApp, path: &Path) {
    match Library::open(path) {
        Ok(lib) => {
            let listed = lib.listed();
            let first = listed
                .iter()
                .find(|e| e.verdict() != Verdict::Met)
                .or_else(|| listed.first())
                .map(|e| e.output.clone());
            let (met, n) = lib.counts();
            app.status = format!("opened the library {} ({met} of {n} loops meet the bar)", lib.dir.display());
            app.library = Some(lib);
            app.library_dialog = None;
            if let Some(key) = first {
                open_entry(app, &key);
            }
        }
        Err(e) => match &mut app.library_dialog {
            Some(d) => d.problem = Some(format!("{e:#}")),
            None => app.error = Some(format!("{e:#}")),
        },
    }
}

/// Opens an entry's input clip in the editor (asking first about unsaved edits).
pub fn open_entry(app: &mut EditorApp, key: &str) {
    let Some(lib) = &mut app.library else { return };
    let Some(input) = lib.manifest.entries.get(key).and_then(|e| e.inputs.first()).map(|i| i.path.clone()) else {
        return;
    };
    lib.selected = Some(key.to_string());
    lib.message = None;
    app.open(&input);
}

/// The listed entry `delta` places from the selected one (Ctrl+PageDown: 1, Ctrl+PageUp: -1);
/// the first (or last) when none is selected. Stays at the ends.
pub fn step(app: &mut EditorApp, delta: i64) {
    let Some(lib) = &app.library else { return };
    let list = lib.listed();
    if list.is_empty() {
        return;
    }
    let at = lib.selected.as_ref().and_then(|s| list.iter().position(|e| &e.output == s));
    let next = match at {
        Some(i) => (i as i64 + delta).clamp(0, list.len() as i64 - 1) as usize,
        None if delta >= 0 => 0,
        None => list.len() - 1,
    };
    if Some(next) == at {
        return;
    }
    let key = list[next].output.clone();
    open_entry(app, &key);
}

/// The library entry the open document is: the selected entry when its input is the open
/// clip and it is the animation the editor read.
fn current_entry(app: &EditorApp) -> Option<String> {
    let (lib, doc) = (app.library.as_ref()?, app.document.as_ref()?);
    let matches = |e: &Entry| {
        e.inputs.first().is_some_and(|i| crate::io::same_file(&i.path, &doc.path))
            && e.animation.as_ref().is_none_or(|(i, _)| Some(*i) == doc.file.animation)
    };
    lib.selected
        .as_ref()
        .filter(|k| lib.manifest.entries.get(*k).is_some_and(matches))
        .cloned()
        .or_else(|| lib.manifest.entries.values().find(|e| matches(e)).map(|e| e.output.clone()))
}

/// After the events and settings were saved beside the clip: when the clip belongs to the
/// open library, its loop is made again into the batch output with them, and the manifest
/// and the page are updated.
pub fn after_save(app: &mut EditorApp) {
    let Some(key) = current_entry(app) else {
        if let (Some(lib), Some(_)) = (&mut app.library, &app.document) {
            lib.message =
                Some("The open clip (this animation) is not in the library: only its sidecar was saved.".into());
        }
        return;
    };
    let Some(lib) = &mut app.library else { return };
    match remake_entry(&lib.dir, &key) {
        Ok(e) => {
            let verdict = match e.verdict() {
                Verdict::Met => "meets the bar".to_string(),
                Verdict::Missed => format!(
                    "misses the bar ({})",
                    e.record().map(|r| r.after.seam().misses().join(", ")).unwrap_or_default()
                ),
                Verdict::Error => "could not be made".to_string(),
            };
            let text = format!("Wrote {} into the library: {verdict}; manifest and page updated.", e.output);
            lib.manifest.entries.insert(key.clone(), e);
            lib.selected = Some(key);
            lib.message = Some(text.clone());
            app.status = text;
        }
        Err(err) => {
            let text = format!("The loop could not be written into the library: {err:#}");
            lib.message = Some(text.clone());
            app.error = Some(text);
        }
    }
}

fn verdict_mark(v: Verdict) -> (&'static str, egui::Color32) {
    match v {
        Verdict::Met => ("met ", egui::Color32::from_rgb(60, 170, 90)),
        Verdict::Missed => ("miss", egui::Color32::from_rgb(230, 140, 40)),
        Verdict::Error => ("err ", egui::Color32::from_rgb(225, 70, 70)),
    }
}

/// The clip list panel.
pub fn library_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    let Some(lib) = &mut app.library else { return };
    let mut open = None;
    let mut close = false;
    let mut go = 0;
    ui.horizontal(|ui| {
        ui.heading("Library");
        if ui.small_button("Close").on_hover_text("Close the library (the open clip stays)").clicked() {
            close = true;
        }
    });
    let (met, n) = lib.counts();
    ui.label(format!("{met} of {n} loops meet the bar")).on_hover_text(lib.dir.display().to_string());
    ui.checkbox(&mut lib.failures_only, "Failures only")
        .on_hover_text("List only the clips whose loop misses the bar or that could not be read");
    ui.horizontal(|ui| {
        if ui.button("Previous").on_hover_text("The previous clip (Ctrl+PageUp)").clicked() {
            go = -1;
        }
        if ui.button("Next").on_hover_text("The next clip (Ctrl+PageDown)").clicked() {
            go = 1;
        }
    });
    if let Some(m) = &lib.message {
        ui.small(m.as_str());
    }
    ui.separator();
    let list = lib.listed();
    egui::ScrollArea::vertical().auto_shrink([false, false]).show_rows(ui, 20.0, list.len(), |ui, rows| {
        for e in &list[rows] {
            let (mark, color) = verdict_mark(e.verdict());
            let method = e.record().map_or("-", |r| r.method.name());
            let selected = lib.selected.as_deref() == Some(e.output.as_str());
            let text = egui::RichText::new(format!("{mark} {method:<11} {}", e.name)).monospace().color(if selected {
                ui.visuals().strong_text_color()
            } else {
                color
            });
            let why = match &e.outcome {
                crate::cli::manifest::Outcome::Loop(r) => {
                    let misses = r.after.seam().misses();
                    if misses.is_empty() { r.reason.clone() } else { misses.join(", ") }
                }
                crate::cli::manifest::Outcome::Error { message } => message.clone(),
            };
            if ui.selectable_label(selected, text).on_hover_text(why).clicked() {
                open = Some(e.output.clone());
            }
        }
    });
    if close {
        app.library = None;
        return;
    }
    if let Some(k) = open {
        open_entry(app, &k);
    }
    if go != 0 {
        step(app, go);
    }
}

/// File > Open Library's window: a batch output folder (or its manifest) typed in.
pub fn library_dialog_ui(app: &mut EditorApp, ctx: &egui::Context) {
    let Some(d) = &mut app.library_dialog else { return };
    let mut open = true;
    let mut go = false;
    let mut cancel = false;
    egui::Window::new("Open Library")
        .open(&mut open)
        .collapsible(false)
        .resizable(false)
        .pivot(egui::Align2::CENTER_CENTER)
        .default_pos(ctx.content_rect().center())
        .show(ctx, |ui| {
            ui.label("A folder written by `cyclify batch LIBRARY -o OUTDIR`, or its cyclify-batch.json:");
            let label = ui.label("Folder");
            let field = ui.add(egui::TextEdit::singleline(&mut d.path).desired_width(420.0)).labelled_by(label.id);
            if field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                go = true;
            }
            if let Some(p) = &d.problem {
                ui.colored_label(egui::Color32::LIGHT_RED, p);
            }
            ui.horizontal(|ui| {
                go |= ui.button("Open").clicked();
                cancel = ui.button("Cancel").clicked();
            });
        });
    if !open || cancel {
        app.library_dialog = None;
        return;
    }
    if go {
        let path = PathBuf::from(d.path.trim());
        open_library(app, &path);
        ctx.request_repaint();
    }
}

/// File > Open Library: the window, starting from the open clip's folder.
pub fn open_library_dialog(app: &mut EditorApp) {
    let start = app.library.as_ref().map(|l| l.dir.clone()).unwrap_or_else(|| app.start_dir());
    app.library_dialog = Some(LibraryDialog { path: start.display().to_string(), problem: None });
}
