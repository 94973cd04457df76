//! A small in-window file browser, used wherever the system file dialog is not available (no
//! desktop portal runs) and for choosing where to export: a folder path that can be typed,
//! Up and Home, the folders and matching files of the folder, and a file name when saving.

use super::EditorApp;
use std::path::{Path, PathBuf};

/// The files a clip is opened from (the system dialog's filter, the browser's).
pub const CLIP_EXTENSIONS: [&str; 4] = ["bvh", "gltf", "glb", "fbx"];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Pick an existing clip to open.
    Open,
    /// Name a file to export to.
    Save,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FileBrowser {
    pub mode: Mode,
    pub dir: PathBuf,
    /// The folder as typed.
    pub dir_text: String,
    /// The file name (Save), or the file picked (Open).
    pub name: String,
    /// Extensions shown (lower case, no dot).
    pub extensions: Vec<String>,
    /// Folders and files of `dir`: name and whether it is a folder, folders first.
    pub entries: Vec<(String, bool)>,
    pub error: Option<String>,
}

impl FileBrowser {
    pub fn open_file(dir: PathBuf) -> FileBrowser {
        FileBrowser::new(Mode::Open, dir, String::new(), CLIP_EXTENSIONS.iter().map(|e| e.to_string()).collect())
    }

    pub fn save_file(dir: PathBuf, name: String, extension: &str) -> FileBrowser {
        FileBrowser::new(Mode::Save, dir, name, vec![extension.to_string()])
    }

    fn new(mode: Mode, dir: PathBuf, name: String, extensions: Vec<String>) -> FileBrowser {
        let dir = absolute(dir);
        let mut b = FileBrowser {
            mode,
            dir_text: dir.display().to_string(),
            dir,
            name,
            extensions,
            entries: Vec::new(),
            error: None,
        };
        b.refresh();
        b
    }

    /// Reads the folder.
    pub fn refresh(&mut self) {
        self.error = None;
        self.entries.clear();
        match std::fs::read_dir(&self.dir) {
            Ok(read) => {
                for entry in read.flatten() {
                    let name = entry.file_name().to_string_lossy().into_owned();
                    if name.starts_with('.') {
                        continue;
                    }
                    let is_dir = entry.path().is_dir();
                    let matches = Path::new(&name)
                        .extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| self.extensions.iter().any(|x| x.eq_ignore_ascii_case(e)));
                    if is_dir || matches {
                        self.entries.push((name, is_dir));
                    }
                }
                self.entries.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.to_lowercase().cmp(&b.0.to_lowercase())));
            }
            Err(e) => self.error = Some(format!("{}: {e}", self.dir.display())),
        }
    }

    /// Goes into a folder.
    pub fn enter(&mut self, dir: PathBuf) {
        self.dir = absolute(dir);
        self.dir_text = self.dir.display().to_string();
        self.refresh();
    }

    /// The file chosen, when there is a name.
    pub fn chosen(&self) -> Option<PathBuf> {
        let name = self.name.trim();
        (!name.is_empty()).then(|| self.dir.join(name))
    }
}

/// The folder as an absolute path (a clip opened as `clips/walk.bvh` has the folder `clips`,
/// whose parent is the empty path): relative to the working folder, `.` and `..` resolved
/// where the folder exists.
fn absolute(dir: PathBuf) -> PathBuf {
    let dir = if dir.as_os_str().is_empty() { PathBuf::from(".") } else { dir };
    std::fs::canonicalize(&dir).or_else(|_| std::path::absolute(&dir)).unwrap_or(dir)
}

/// Shows the browser while one is open and acts on its answer.
pub fn browser_ui(app: &mut EditorApp, ctx: &egui::Context) {
    let Some(b) = &mut app.browser else { return };
    let mut done: Option<Option<PathBuf>> = None;
    let title = match b.mode {
        Mode::Open => "Open a Clip",
        Mode::Save => "Export To",
    };
    egui::Window::new(title).collapsible(false).default_size([560.0, 420.0]).show(ctx, |ui| {
        ui.horizontal(|ui| {
            let up = b.dir.parent().map(Path::to_owned);
            if ui
                .add_enabled(up.is_some(), egui::Button::new("Up"))
                .on_hover_text("The folder above")
                .on_disabled_hover_text("the top of the file system")
                .clicked()
                && let Some(p) = up
            {
                b.enter(p);
            }
            if ui.button("Home").clicked()
                && let Some(h) = std::env::var_os("HOME")
            {
                b.enter(PathBuf::from(h));
            }
            let label = ui.label("Folder");
            let r =
                ui.add(egui::TextEdit::singleline(&mut b.dir_text).desired_width(f32::INFINITY)).labelled_by(label.id);
            if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                let p = PathBuf::from(b.dir_text.trim());
                if p.is_dir() {
                    b.enter(p);
                } else {
                    b.error = Some(format!("{}: not a folder", p.display()));
                }
            }
        });
        if let Some(e) = &b.error {
            ui.colored_label(egui::Color32::LIGHT_RED, e);
        }
        ui.separator();
        let mut enter = None;
        egui::ScrollArea::vertical().max_height(280.0).auto_shrink([false, false]).show(ui, |ui| {
            if b.entries.is_empty() {
                ui.weak(format!("(no folders or .{} files here)", b.extensions.join(", .")));
            }
            for (name, is_dir) in &b.entries {
                let text = if *is_dir { format!("{name}/") } else { format!("   {name}") };
                let r = ui.selectable_label(!is_dir && b.name == *name, text);
                if r.clicked() {
                    if *is_dir {
                        enter = Some(b.dir.join(name));
                    } else {
                        b.name = name.clone();
                    }
                }
                if r.double_clicked() && !is_dir {
                    done = Some(Some(b.dir.join(name)));
                }
            }
        });
        if let Some(d) = enter {
            b.enter(d);
        }
        ui.separator();
        ui.horizontal(|ui| {
            let label = ui.label("File name");
            ui.add(egui::TextEdit::singleline(&mut b.name).desired_width(300.0)).labelled_by(label.id);
            let ok = match b.mode {
                Mode::Open => "Open",
                Mode::Save => "Choose",
            };
            if ui.add_enabled(b.chosen().is_some(), egui::Button::new(ok)).clicked() {
                done = Some(b.chosen());
            }
            if ui.button("Cancel").clicked() {
                done = Some(None);
            }
        });
    });
    let Some(answer) = done else { return };
    let mode = b.mode;
    app.browser = None;
    let Some(path) = answer else { return };
    match mode {
        Mode::Open => app.open(&path),
        Mode::Save => {
            app.export.path = path.display().to_string();
            app.export.open = true;
        }
    }
}
