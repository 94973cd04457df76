//! The editor (eframe + egui, wgpu renderer): a thin shell over [`state`] and [`worker`].
//!
//! One file a panel: [`menu`] (menu bar), [`settings`] (the side panel's settings),
//! [`figures`] (the seam figures table), [`plot`] (the foot-distance plot), [`curves`] (the
//! joint-curve panel), [`timeline`] (transport and time), [`view`] and [`render`] (the 3-D
//! view), [`export`] (Export As), [`browser`] (the in-window file browser), [`dialogs`]
//! (questions, help, notices), [`keys`] (shortcuts), [`playback`] (time and its mapping to
//! the take), [`library`] (a `cyclify batch` output's clip list).

pub mod browser;
pub mod curves;
pub mod dialogs;
pub mod export;
pub mod figures;
pub mod keys;
pub mod library;
pub mod menu;
pub mod playback;
pub mod plot;
pub mod render;
pub mod settings;
pub mod state;
pub mod timeline;
pub mod view;
pub mod worker;

use anyhow::Result;
use playback::Playback;
use state::{CycleSetting, Document, Recent};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use worker::{Computed, Job, Worker};

/// The clip bundled with the editor, opened when no file is given.
pub const BUNDLED_CLIP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/131_01.bvh");

/// How the two avatars share the viewport.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    SideBySide,
    /// In the same place: the original solid, the corrected one translucent over it.
    Overlaid,
    /// One avatar, flipped between the original (A) and the corrected loop (B) with one key.
    Flip,
}

/// What the 3-D view shows.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewSettings {
    pub layout: Layout,
    pub contacts: bool,
    pub follow: bool,
    /// Draw the skinned meshes (the file's, or boxes around the bones).
    pub mesh: bool,
    /// Draw the bones (on top of the mesh when both are on).
    pub bones: bool,
    /// A/B (`Layout::Flip`): the corrected loop shown (B), else the original (A).
    pub flip_corrected: bool,
    /// Onion skins: a few poses either side of the one shown, fading.
    pub onion: bool,
    /// Foot and root trajectories on the ground.
    pub trails: bool,
    /// The file's material colours and base-colour textures (else each avatar in its tint).
    pub materials: bool,
}

impl Default for ViewSettings {
    fn default() -> Self {
        ViewSettings {
            layout: Layout::SideBySide,
            contacts: true,
            follow: true,
            mesh: true,
            bones: false,
            flip_corrected: true,
            onion: false,
            trails: false,
            materials: true,
        }
    }
}

/// What waits for the answer to "save the unsaved edits?".
#[derive(Clone, Debug, PartialEq)]
pub enum Pending {
    Open(PathBuf),
    Quit,
}

/// A short message that says what happened, shown for a few seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Toast {
    pub text: String,
    /// `egui` time (seconds) at which it goes; `None` until first shown.
    pub until: Option<f64>,
}

/// Everything the window holds.
pub struct EditorApp {
    pub document: Option<Document>,
    pub computed: Option<Computed>,
    pub compute_error: Option<String>,
    /// The revision the UI last asked for.
    requested: Option<u64>,
    /// Bumped on every result accepted (what the plot's drawn curves were made from).
    pub result_version: u64,
    pub error: Option<String>,
    pub status: String,
    pub toast: Option<Toast>,
    pub recent: Recent,
    recent_path: Option<PathBuf>,
    pub playback: Playback,
    pub view: ViewSettings,
    pub camera: view::Camera,
    pub show_shortcuts: bool,
    pub show_about: bool,
    pub show_curves: bool,
    /// Show how long the core took (off for snapshots, where it would differ run to run).
    pub show_timing: bool,
    /// An action waiting for the "unsaved edits" answer.
    pub pending: Option<Pending>,
    /// Set once the user agreed to quit (the next close request goes through).
    quit_confirmed: bool,
    pub plot: plot::PlotState,
    pub export: export::ExportState,
    pub browser: Option<browser::FileBrowser>,
    /// The span typed in for a cycle by hand (seconds).
    pub hand_span: (f64, f64),
    /// The joint whose rotation curves are plotted, original against corrected.
    pub picked_joint: Option<usize>,
    /// Where the 3-D view and the joint curves were last drawn (for tests that click them).
    pub view_rect: Option<egui::Rect>,
    pub curves_rect: Option<egui::Rect>,
    /// The wgpu view renderer (none without a wgpu device: the view is then drawn with egui's
    /// painter).
    pub renderer: Option<render::SkeletonRenderer>,
    worker: Option<Worker>,
    /// Use the system file dialog (a desktop portal) when it answers; the in-window browser
    /// otherwise, and always when false.
    pub system_dialogs: bool,
    file_dialog: Option<(std::sync::mpsc::Receiver<Option<PathBuf>>, std::time::Instant)>,
    pub last_export: Option<PathBuf>,
    /// A batch output opened as a library (its clip list beside the view).
    pub library: Option<library::Library>,
    pub library_dialog: Option<library::LibraryDialog>,
    /// The document whose cycle `hand_span` was last set from (each clip starts with its
    /// own chosen cycle there).
    hand_span_of: Option<u64>,
}

impl EditorApp {
    /// An editor with a background worker that wakes `ctx` when results arrive, drawing its
    /// view with wgpu when the window has a wgpu device.
    pub fn new(ctx: &egui::Context, render_state: Option<&egui_wgpu::RenderState>, path: &Path) -> EditorApp {
        let wake = ctx.clone();
        let mut app = EditorApp::headless(Some(Worker::start(move || wake.request_repaint())));
        app.renderer = render_state.map(render::SkeletonRenderer::new);
        app.recent_path = Recent::default_path();
        app.system_dialogs = true;
        if let Some(p) = &app.recent_path {
            app.recent = Recent::load(p);
        }
        if library::is_library(path) {
            library::open_library(&mut app, path);
        } else {
            app.open(path);
        }
        app
    }

    /// An editor without a window context; with `worker: None` results are computed in place
    /// (what the UI tests use).
    pub fn headless(worker: Option<Worker>) -> EditorApp {
        EditorApp {
            document: None,
            computed: None,
            compute_error: None,
            requested: None,
            result_version: 0,
            error: None,
            status: String::new(),
            toast: None,
            recent: Recent::default(),
            recent_path: None,
            playback: Playback::default(),
            view: ViewSettings::default(),
            camera: view::Camera::default(),
            show_shortcuts: false,
            show_about: false,
            show_curves: false,
            show_timing: true,
            pending: None,
            quit_confirmed: false,
            plot: plot::PlotState::default(),
            export: export::ExportState::default(),
            browser: None,
            hand_span: (0.0, 1.0),
            picked_joint: None,
            view_rect: None,
            curves_rect: None,
            renderer: None,
            worker,
            system_dialogs: false,
            file_dialog: None,
            last_export: None,
            library: None,
            library_dialog: None,
            hand_span_of: None,
        }
    }

    /// Opens a file; on failure the error is shown and the current clip stays. With unsaved
    /// edits it first asks (Save / Discard / Cancel).
    pub fn open(&mut self, path: &Path) {
        if self.document.as_ref().is_some_and(|d| d.is_dirty()) {
            self.pending = Some(Pending::Open(path.to_owned()));
            return;
        }
        self.open_now(path);
    }

    fn open_now(&mut self, path: &Path) {
        self.pending = None;
        match Document::open(path) {
            Ok(doc) => {
                self.error = None;
                self.status = format!("opened {}", path.display());
                if !doc.warnings.is_empty() {
                    self.status = format!("{} ({})", self.status, doc.warnings.join("; "));
                }
                if let Some(r) = &doc.restored {
                    self.toast = Some(Toast { text: r.clone(), until: None });
                }
                if doc.is_quadruped() {
                    // A four-legged animal is longer than it is tall: seen from the side and
                    // framed whole once its loop is drawn.
                    self.camera.preset = Some(view::Preset::Quarter);
                    self.camera.frame_all = true;
                }
                self.document = Some(doc);
                self.computed = None;
                self.compute_error = None;
                self.playback.reset();
                self.picked_joint = None;
                self.plot = plot::PlotState::default();
                self.recent.add(path);
                if let Some(p) = &self.recent_path {
                    let _ = self.recent.save(p);
                }
                self.export = export::ExportState::for_document(self.document.as_ref());
                self.request();
            }
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    /// Asks for a result for the document's current revision.
    pub fn request(&mut self) {
        let Some(doc) = &self.document else { return };
        let job = Job {
            revision: doc.revision,
            clip: doc.clip.clone(),
            // Unedited events: let the core detect them itself (it may take a one-cycle clip as
            // a loop); edited ones drive it as they are.
            events: doc.events_edited().then(|| doc.events.clone()),
            options: doc.settings.options(),
            root_mode: doc.settings.root_mode,
            repeats: self.playback.repeats,
            hint: self.computed.as_ref().map(|c| c.report.method),
        };
        self.requested = Some(doc.revision);
        match &self.worker {
            Some(w) => w.request(job),
            None => {
                let r = worker::compute(&job);
                self.accept(worker::Outcome { revision: job.revision, result: r });
            }
        }
    }

    fn accept(&mut self, outcome: worker::Outcome) {
        if Some(outcome.revision) != self.requested {
            return; // an older request: a newer one is on its way
        }
        match outcome.result {
            Ok(c) => {
                let span = (c.report.cycle.start(), c.report.cycle.end());
                if let Some(d) = self.document.as_mut() {
                    d.shown_cycle = (!c.wrapped).then_some(span);
                    if self.hand_span_of != Some(d.generation) {
                        self.hand_span_of = Some(d.generation);
                        self.hand_span = span;
                    }
                }
                self.computed = Some(c);
                self.compute_error = None;
                self.result_version += 1;
                // A new loop may be shorter than the last: the playhead stays on it.
                playback::keep_in_range(self);
            }
            Err(e) => {
                self.compute_error = Some(e);
                self.computed = None;
                self.result_version += 1;
            }
        }
    }

    fn poll(&mut self) {
        let mut got = Vec::new();
        if let Some(w) = &self.worker {
            while let Ok(o) = w.results.try_recv() {
                got.push(o);
            }
        }
        for o in got {
            self.accept(o);
        }
    }

    /// True while the shown result is older than the settings and events.
    pub fn is_stale(&self) -> bool {
        match (&self.document, &self.computed) {
            (Some(d), Some(_)) => self.requested != Some(d.revision),
            _ => true,
        }
    }

    /// Why playback and export are unavailable, or `None` when they are.
    pub fn unavailable(&self) -> Option<String> {
        if self.document.is_none() {
            return Some("no clip is open".into());
        }
        if let Some(e) = &self.compute_error {
            return Some(format!("no loop could be made: {e}"));
        }
        if self.computed.is_none() {
            return Some("computing…".into());
        }
        None
    }

    /// Sends a new request after an edit, if the document changed.
    pub fn after_edit(&mut self) {
        if let Some(d) = &self.document
            && Some(d.revision) != self.requested
        {
            self.request();
        }
    }

    /// After an edit of the events (a drag, an added or deleted event): the first edit of a
    /// cycle auto chose pins it, which the status line says.
    pub fn after_event_edit(&mut self) {
        if let Some(d) = self.document.as_mut()
            && std::mem::take(&mut d.just_pinned)
            && let CycleSetting::Pinned { start_secs, end_secs } = d.settings.cycle
        {
            self.status = format!(
                "The cycle {start_secs:.2}..{end_secs:.2} s stays chosen while you edit its events (Cycle: Re-pick lets auto choose again)"
            );
        }
        self.after_edit();
    }

    /// Lets auto choose the cycle again.
    pub fn repick_cycle(&mut self) {
        if let Some(d) = self.document.as_mut() {
            d.repick_cycle();
            self.status = "auto chooses the cycle again".into();
        }
        self.after_edit();
    }

    pub fn undo(&mut self) {
        if self.document.as_mut().is_some_and(|d| d.undo()) {
            self.status = "undone".into();
            self.after_edit();
        }
    }

    pub fn redo(&mut self) {
        if self.document.as_mut().is_some_and(|d| d.redo()) {
            self.status = "redone".into();
            self.after_edit();
        }
    }

    pub fn save_sidecar(&mut self) {
        if let Some(d) = self.document.as_mut() {
            match d.save_sidecar() {
                Ok(p) => {
                    self.status = format!("saved {}", p.display());
                    library::after_save(self);
                }
                Err(e) => self.error = Some(format!("{e:#}")),
            }
        }
    }

    /// Opens a file chooser for a clip: the system dialog where a desktop portal answers,
    /// the in-window browser otherwise.
    pub fn open_dialog(&mut self) {
        if self.system_dialogs {
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                let picked = pollster_block(
                    rfd::AsyncFileDialog::new().add_filter("Motion clips", &browser::CLIP_EXTENSIONS).pick_file(),
                );
                let _ = tx.send(picked.map(|f| f.path().to_owned()));
            });
            self.file_dialog = Some((rx, std::time::Instant::now()));
        } else {
            self.browser = Some(browser::FileBrowser::open_file(self.start_dir()));
        }
    }

    /// The folder a file chooser starts in: the open clip's.
    pub fn start_dir(&self) -> PathBuf {
        self.document
            .as_ref()
            .and_then(|d| d.path.parent().map(Path::to_owned))
            .filter(|p| !p.as_os_str().is_empty())
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("."))
    }

    fn poll_file_dialog(&mut self) {
        let Some((rx, since)) = &self.file_dialog else { return };
        let Ok(picked) = rx.try_recv() else { return };
        let quick = since.elapsed().as_secs_f64() < 0.5;
        self.file_dialog = None;
        match picked {
            Some(p) => self.open(&p),
            // An answer within half a second with no file: no portal runs. Use the browser
            // from now on.
            None if quick => {
                self.system_dialogs = false;
                self.browser = Some(browser::FileBrowser::open_file(self.start_dir()));
            }
            None => self.status = "no file chosen".into(),
        }
    }

    /// Asks to quit: at once without unsaved edits, else after Save / Discard.
    pub fn request_quit(&mut self, ctx: &egui::Context) {
        if self.document.as_ref().is_some_and(|d| d.is_dirty()) {
            self.pending = Some(Pending::Quit);
        } else {
            self.quit_confirmed = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// Carries out what waited for the unsaved-edits answer.
    pub fn resolve_pending(&mut self, ctx: &egui::Context, answer: dialogs::Answer) {
        let Some(pending) = self.pending.take() else { return };
        match answer {
            dialogs::Answer::Cancel => return,
            dialogs::Answer::Save => {
                self.save_sidecar();
                if self.document.as_ref().is_some_and(|d| d.is_dirty()) {
                    return; // the save failed: the error is shown, nothing is lost
                }
            }
            dialogs::Answer::Discard => {
                if let Some(d) = self.document.as_mut() {
                    d.discard_edits();
                }
                self.after_edit();
            }
        }
        match pending {
            Pending::Open(p) => self.open_now(&p),
            Pending::Quit => {
                self.quit_confirmed = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }

    /// Whether the window may close now (what the tests check after a close request).
    pub fn quit_confirmed(&self) -> bool {
        self.quit_confirmed
    }

    /// The whole window.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.poll();
        let ctx = ui.ctx().clone();
        self.poll_file_dialog();
        if ctx.input(|i| i.viewport().close_requested()) && !self.quit_confirmed {
            if self.document.as_ref().is_some_and(|d| d.is_dirty()) {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.pending = Some(Pending::Quit);
            } else {
                self.quit_confirmed = true;
            }
        }
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw.dropped_files.iter().map(|f| f.path().to_owned()).filter(|p| !p.as_os_str().is_empty()).collect()
        });
        if let Some(p) = dropped.first() {
            if library::is_library(p) { library::open_library(self, p) } else { self.open(p) }
        }
        keys::handle(self, &ctx);
        let size = ctx.content_rect().size();
        egui::Panel::top("menu").show(ui, |ui| menu::menu_ui(self, ui));
        egui::Panel::bottom("timeline").show(ui, |ui| timeline::timeline_ui(self, ui));
        let side = (0.24 * size.x).clamp(210.0, 420.0);
        if self.library.is_some() {
            egui::Panel::left("library")
                .default_size((0.2 * size.x).clamp(200.0, 360.0))
                .size_range(160.0..=(0.4 * size.x).max(180.0))
                .resizable(true)
                .show(ui, |ui| library::library_ui(self, ui));
        }
        egui::Panel::left("settings")
            .default_size(side)
            .size_range(180.0..=(0.5 * size.x).max(200.0))
            .resizable(true)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    settings::settings_ui(self, ui);
                    ui.separator();
                    figures::figures_ui(self, ui);
                });
            });
        if self.show_curves {
            egui::Panel::right("joint curves")
                .default_size((0.25 * size.x).clamp(240.0, 520.0))
                .size_range(180.0..=(0.5 * size.x).max(200.0))
                .resizable(true)
                .show(ui, |ui| curves::joint_curves_ui(self, ui));
        }
        egui::Panel::bottom("plot")
            .default_size((0.3 * size.y).clamp(150.0, 360.0))
            .size_range(110.0..=(0.7 * size.y).max(120.0))
            .resizable(true)
            .show(ui, |ui| plot::plot_ui(self, ui));
        egui::CentralPanel::default().show(ui, |ui| self.viewport_ui(ui));
        // Answers to the windows below act after they are drawn: show their effect at once.
        let before = self.window_state();
        dialogs::dialogs_ui(self, &ctx);
        export::export_ui(self, &ctx);
        browser::browser_ui(self, &ctx);
        library::library_dialog_ui(self, &ctx);
        if self.window_state() != before {
            ctx.request_repaint();
        }
        dialogs::notices_ui(self, &ctx);
        keys::release_focus(&ctx);
        // Playback follows the clock: a slow frame shows a later frame of the loop (frames
        // are dropped, time is not), and the rate actually drawn is measured.
        if self.playback.playing && self.unavailable().is_none() {
            let now = ctx.input(|i| i.time);
            let dt = self.playback.tick(now);
            playback::advance(self, dt * self.playback.speed as f64);
            ctx.request_repaint();
        } else {
            self.playback.stop_clock();
        }
    }

    /// What the windows show, to tell when an answer changed it.
    fn window_state(&self) -> (bool, bool, bool, bool, bool, Option<u64>) {
        (
            self.export.open,
            self.export.confirm.is_some(),
            self.pending.is_some(),
            self.browser.is_some(),
            self.toast.is_some(),
            self.document.as_ref().map(|d| d.generation),
        )
    }

    /// The 3-D view alone (what the viewport snapshot test shows).
    pub fn viewport_ui(&mut self, ui: &mut egui::Ui) {
        let (Some(c), Some(doc)) = (&self.computed, &self.document) else {
            let text = match self.unavailable() {
                Some(why) if self.document.is_some() => why,
                _ => "Open a clip: File > Open, drop a file on the window, or pass its path.".into(),
            };
            ui.centered_and_justified(|ui| ui.label(text));
            return;
        };
        let frames = playback::frames(doc, c, &self.playback);
        self.view_rect = Some(ui.available_rect_before_wrap());
        let r = view::skeleton_view_ui(
            ui,
            doc,
            c,
            &mut self.camera,
            &frames,
            &self.view,
            self.picked_joint,
            self.renderer.as_mut(),
        );
        if let Some(j) = r.picked {
            self.pick_joint(j);
        }
    }

    /// Picks a joint for the joint curves (a click on its bone) and shows them.
    pub fn pick_joint(&mut self, j: usize) {
        self.picked_joint = Some(j);
        self.show_curves = true;
        if let Some(c) = &self.computed {
            let name = &c.corrected_stream.skeleton().joints()[j].name;
            self.status = format!("joint curves: {name}");
        }
    }

    /// The A/B key: one avatar, flipped between the original and the corrected loop.
    pub fn flip_ab(&mut self) {
        if self.view.layout == Layout::Flip {
            self.view.flip_corrected = !self.view.flip_corrected;
        } else {
            self.view.layout = Layout::Flip;
            self.view.flip_corrected = true;
        }
    }
}

/// Waits for a future on this thread (the file dialog's, a wgpu adapter's).
pub fn pollster_block<F: std::future::Future>(f: F) -> F::Output {
    use std::task::{Context, Poll, Wake, Waker};
    struct ThreadWaker(std::thread::Thread);
    impl Wake for ThreadWaker {
        fn wake(self: Arc<Self>) {
            self.0.unpark();
        }
    }
    let waker = Waker::from(Arc::new(ThreadWaker(std::thread::current())));
    let mut cx = Context::from_waker(&waker);
    let mut f = std::pin::pin!(f);
    loop {
        match f.as_mut().poll(&mut cx) {
            Poll::Ready(v) => return v,
            Poll::Pending => std::thread::park(),
        }
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        EditorApp::ui(self, ui);
    }

    // Unsaved edits are never written without asking: quitting asks first, and a session
    // that ends otherwise (a crash, a kill) leaves them in the recovery file.
}

/// Starts the editor on a file, or on the bundled clip.
pub fn run(file: Option<PathBuf>) -> Result<()> {
    let path = file.unwrap_or_else(|| PathBuf::from(BUNDLED_CLIP));
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 900.0])
            .with_min_inner_size([640.0, 420.0])
            .with_title("cyclify")
            .with_drag_and_drop(true),
        ..Default::default()
    };
    eframe::run_native(
        "cyclify",
        options,
        Box::new(move |cc| Ok(Box::new(EditorApp::new(&cc.egui_ctx, cc.wgpu_render_state.as_ref(), &path)))),
    )
    .map_err(|e| anyhow::anyhow!("the editor could not start: {e}"))
}
