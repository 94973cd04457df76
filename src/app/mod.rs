//! The editor (eframe + egui, wgpu renderer): a thin shell over [`state`] and [`worker`].

pub mod render;
pub mod state;
pub mod view;
pub mod worker;

use crate::cyclify::{FootLock, Method, RootMode, WeightCurve, stream, with_closing_frame};
use crate::events::{EventKind, Side};
use crate::io::{same_file, write_clip};
use anyhow::Result;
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
    Overlaid,
}

/// Playback state.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    pub playing: bool,
    pub speed: f32,
    /// Seconds into the played stream.
    pub t_secs: f64,
    pub repeats: usize,
    /// Play and scrub only the half second either side of the first wrap.
    pub seam_mode: bool,
}

/// Everything the window holds.
pub struct EditorApp {
    pub document: Option<Document>,
    /// The clip shared with the worker, for the current document.
    shared_clip: Option<Arc<crate::model::Clip>>,
    pub computed: Option<Computed>,
    pub compute_error: Option<String>,
    /// The revision the UI last asked for.
    requested: Option<u64>,
    pub error: Option<String>,
    pub status: String,
    pub recent: Recent,
    recent_path: Option<PathBuf>,
    pub playback: Playback,
    pub layout: Layout,
    pub show_contacts: bool,
    pub follow_camera: bool,
    pub camera: view::Camera,
    pub show_shortcuts: bool,
    pub show_about: bool,
    /// A file waiting for the "discard unsaved edits?" answer.
    pending_open: Option<PathBuf>,
    /// Index of the event being dragged in the plot.
    dragging: Option<usize>,
    pub export_repeats: usize,
    pub export_closing_frame: bool,
    /// The span typed in for a cycle by hand (seconds).
    pub hand_span: (f64, f64),
    /// The joint whose rotation curves are plotted, original against corrected.
    pub picked_joint: Option<usize>,
    /// Where the plot was last drawn (value-to-screen map), for tests that drag events.
    pub plot_transform: Option<egui_plot::PlotTransform>,
    /// The wgpu view renderer (none without a wgpu device: the view is then drawn with egui's
    /// painter).
    pub renderer: Option<render::SkeletonRenderer>,
    worker: Option<Worker>,
    file_dialog: Option<std::sync::mpsc::Receiver<Option<PathBuf>>>,
    pub last_export: Option<PathBuf>,
}

impl EditorApp {
    /// An editor with a background worker that wakes `ctx` when results arrive, drawing its
    /// view with wgpu when the window has a wgpu device.
    pub fn new(ctx: &egui::Context, render_state: Option<&egui_wgpu::RenderState>, path: &Path) -> EditorApp {
        let wake = ctx.clone();
        let mut app = EditorApp::headless(Some(Worker::start(move || wake.request_repaint())));
        app.renderer = render_state.map(render::SkeletonRenderer::new);
        app.recent_path = Recent::default_path();
        if let Some(p) = &app.recent_path {
            app.recent = Recent::load(p);
        }
        app.open(path);
        app
    }

    /// An editor without a window context; with `worker: None` results are computed in place
    /// (what the UI tests use).
    pub fn headless(worker: Option<Worker>) -> EditorApp {
        EditorApp {
            document: None,
            shared_clip: None,
            computed: None,
            compute_error: None,
            requested: None,
            error: None,
            status: String::new(),
            recent: Recent::default(),
            recent_path: None,
            playback: Playback { playing: true, speed: 1.0, t_secs: 0.0, repeats: 3, seam_mode: false },
            layout: Layout::SideBySide,
            show_contacts: true,
            follow_camera: true,
            camera: view::Camera::default(),
            show_shortcuts: false,
            show_about: false,
            pending_open: None,
            dragging: None,
            export_repeats: 4,
            export_closing_frame: false,
            hand_span: (0.0, 1.0),
            picked_joint: None,
            plot_transform: None,
            renderer: None,
            worker,
            file_dialog: None,
            last_export: None,
        }
    }

    /// Opens a file; on failure the error is shown and the current clip stays.
    pub fn open(&mut self, path: &Path) {
        if self.document.as_ref().is_some_and(|d| d.dirty) && self.pending_open.is_none() {
            self.pending_open = Some(path.to_owned());
            return;
        }
        self.pending_open = None;
        match Document::open(path) {
            Ok(doc) => {
                self.error = None;
                self.status = format!("opened {}", path.display());
                if !doc.warnings.is_empty() {
                    self.status = format!("{} ({})", self.status, doc.warnings.join("; "));
                }
                self.shared_clip = Some(Arc::new(doc.clip.clone()));
                self.document = Some(doc);
                self.computed = None;
                self.playback.t_secs = 0.0;
                self.recent.add(path);
                if let Some(p) = &self.recent_path {
                    let _ = self.recent.save(p);
                }
                self.request();
            }
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    /// Asks for a result for the document's current revision.
    pub fn request(&mut self) {
        let (Some(doc), Some(clip)) = (&self.document, &self.shared_clip) else { return };
        let job = Job {
            revision: doc.revision,
            clip: clip.clone(),
            // Unedited events: let the core detect them itself (it may take a one-cycle clip as
            // a loop); edited ones drive it as they are.
            events: (doc.events != doc.detected).then(|| doc.events.clone()),
            options: doc.settings.options(),
            root_mode: doc.settings.root_mode,
            repeats: self.playback.repeats,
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
                self.computed = Some(c);
                self.compute_error = None;
            }
            Err(e) => self.compute_error = Some(e),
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

    fn after_edit(&mut self) {
        if let Some(d) = &self.document
            && Some(d.revision) != self.requested
        {
            self.request();
        }
    }

    pub fn undo(&mut self) {
        if self.document.as_mut().is_some_and(|d| d.undo()) {
            self.after_edit();
        }
    }

    pub fn redo(&mut self) {
        if self.document.as_mut().is_some_and(|d| d.redo()) {
            self.after_edit();
        }
    }

    /// Exports the corrected loop (`repeats` = 1) or a stream; never over the input file.
    pub fn export(&mut self, path: &Path, repeats: usize) -> Result<()> {
        let (Some(doc), Some(c)) = (&self.document, &self.computed) else { anyhow::bail!("nothing to export yet") };
        if same_file(path, &doc.path) {
            anyhow::bail!("{}: refusing to overwrite the clip that is open", path.display());
        }
        let mode = doc.settings.root_mode;
        let clip = if repeats <= 1 && self.export_closing_frame {
            with_closing_frame(&c.rig, &c.report.result, mode)?
        } else {
            stream(&c.rig, &c.report.result, repeats.max(1), mode)?
        };
        write_clip(path, &clip, &crate::io::WriteOptions::default())?;
        self.last_export = Some(path.to_owned());
        self.status = format!("exported {} ({} frames)", path.display(), clip.frame_count());
        Ok(())
    }

    fn default_export_path(&self, stream: bool) -> Option<PathBuf> {
        let doc = self.document.as_ref()?;
        let stem = doc.path.file_stem()?.to_string_lossy().into_owned();
        let suffix = if stream { "stream" } else { "loop" };
        Some(doc.path.with_file_name(format!("{stem}.{suffix}.bvh")))
    }

    fn export_ui_action(&mut self, stream: bool) {
        let Some(path) = self.default_export_path(stream) else { return };
        let repeats = if stream { self.export_repeats } else { 1 };
        if let Err(e) = self.export(&path, repeats) {
            self.error = Some(format!("{e:#}"));
        }
    }

    fn open_dialog(&mut self) {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let picked = pollster_block(
                rfd::AsyncFileDialog::new().add_filter("Motion clips", &["bvh", "gltf", "glb", "fbx"]).pick_file(),
            );
            let _ = tx.send(picked.map(|f| f.path().to_owned()));
        });
        self.file_dialog = Some(rx);
    }

    /// The whole window.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.poll();
        let ctx = ui.ctx().clone();
        if let Some(rx) = &self.file_dialog
            && let Ok(picked) = rx.try_recv()
        {
            self.file_dialog = None;
            match picked {
                Some(p) => self.open(&p),
                None => {
                    self.status = "no file chosen (or no file dialog is available: pass a path or drop a file)".into()
                }
            }
        }
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw.dropped_files.iter().map(|f| f.path().to_owned()).filter(|p| !p.as_os_str().is_empty()).collect()
        });
        if let Some(p) = dropped.first() {
            self.open(p);
        }
        self.shortcuts(&ctx);
        egui::Panel::top("menu").show(ui, |ui| self.menu_ui(ui));
        egui::Panel::bottom("timeline").show(ui, |ui| self.timeline_ui(ui));
        egui::Panel::left("settings").default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.settings_ui(ui));
        });
        egui::Panel::bottom("plot").default_size(220.0).resizable(true).show(ui, |ui| self.plot_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| self.viewport_ui(ui));
        self.dialogs_ui(&ctx);
        if self.playback.playing {
            let dt = ctx.input(|i| i.stable_dt).min(0.1) as f64;
            self.advance(dt * self.playback.speed as f64);
            ctx.request_repaint();
        }
    }

    /// Duration of the played stream and the loop.
    pub fn loop_secs(&self) -> Option<(f64, f64)> {
        let c = self.computed.as_ref()?;
        let dt = c.corrected_stream.frame_time_secs();
        Some((c.report.result.clip.frame_count() as f64 * dt, c.corrected_stream.frame_count() as f64 * dt))
    }

    fn advance(&mut self, dt: f64) {
        let Some((loop_secs, total)) = self.loop_secs() else { return };
        let (lo, hi) = if self.playback.seam_mode {
            ((loop_secs - 0.5).max(0.0), (loop_secs + 0.5).min(total))
        } else {
            (0.0, total)
        };
        let mut t = self.playback.t_secs + dt;
        if t >= hi || t < lo {
            t = lo + (t - lo).rem_euclid((hi - lo).max(1e-6));
        }
        self.playback.t_secs = t;
    }

    fn step_frames(&mut self, n: i64) {
        let Some(c) = &self.computed else { return };
        let dt = c.corrected_stream.frame_time_secs();
        self.playback.playing = false;
        let total = c.corrected_stream.frame_count() as f64 * dt;
        self.playback.t_secs = ((self.playback.t_secs / dt).round() + n as f64).rem_euclid(total / dt) * dt;
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        let open = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
        let export = KeyboardShortcut::new(Modifiers::COMMAND, Key::E);
        let (r, u, o, e) = ctx.input_mut(|i| {
            (
                i.consume_shortcut(&redo),
                i.consume_shortcut(&undo),
                i.consume_shortcut(&open),
                i.consume_shortcut(&export),
            )
        });
        if r {
            self.redo();
        } else if u {
            self.undo();
        }
        if o {
            self.open_dialog();
        }
        if e {
            self.export_ui_action(false);
        }
        let keys = ctx.input(|i| {
            (
                i.key_pressed(Key::Space),
                i.key_pressed(Key::ArrowLeft),
                i.key_pressed(Key::ArrowRight),
                i.key_pressed(Key::Home),
                i.key_pressed(Key::End),
                i.key_pressed(Key::Delete),
            )
        });
        if keys.0 {
            self.playback.playing = !self.playback.playing;
        }
        if keys.1 {
            self.step_frames(-1);
        }
        if keys.2 {
            self.step_frames(1);
        }
        if keys.3 {
            self.playback.t_secs = 0.0;
        }
        if keys.4
            && let Some((_, total)) = self.loop_secs()
        {
            self.playback.t_secs = total - 1e-3;
        }
        if keys.5
            && let Some(i) = self.dragging.take()
        {
            if let Some(d) = self.document.as_mut() {
                d.delete_event(i);
            }
            self.after_edit();
        }
    }

    fn menu_ui(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open…  (Ctrl+O)").clicked() {
                    self.open_dialog();
                    ui.close();
                }
                ui.menu_button("Open Recent", |ui| {
                    let files = self.recent.files.clone();
                    if files.is_empty() {
                        ui.label("(none)");
                    }
                    for f in files {
                        if ui.button(f.display().to_string()).clicked() {
                            self.open(&f);
                            ui.close();
                        }
                    }
                });
                if ui.button("Export Loop  (Ctrl+E)").clicked() {
                    self.export_ui_action(false);
                    ui.close();
                }
                if ui.button(format!("Export Stream ({} loops)", self.export_repeats)).clicked() {
                    self.export_ui_action(true);
                    ui.close();
                }
                if ui.button("Save Events and Settings").clicked() {
                    self.save_sidecar();
                    ui.close();
                }
                ui.separator();
                if ui.button("Quit").clicked() {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
            ui.menu_button("Edit", |ui| {
                let (can_undo, can_redo) =
                    self.document.as_ref().map_or((false, false), |d| (!d.undo.is_empty(), !d.redo.is_empty()));
                if ui.add_enabled(can_undo, egui::Button::new("Undo  (Ctrl+Z)")).clicked() {
                    self.undo();
                    ui.close();
                }
                if ui.add_enabled(can_redo, egui::Button::new("Redo  (Ctrl+Shift+Z)")).clicked() {
                    self.redo();
                    ui.close();
                }
            });
            ui.menu_button("View", |ui| {
                ui.radio_value(&mut self.layout, Layout::SideBySide, "Side by side");
                ui.radio_value(&mut self.layout, Layout::Overlaid, "Overlaid");
                ui.checkbox(&mut self.show_contacts, "Contacts");
                ui.checkbox(&mut self.follow_camera, "Follow camera");
            });
            ui.menu_button("Help", |ui| {
                if ui.button("Shortcuts").clicked() {
                    self.show_shortcuts = true;
                    ui.close();
                }
                if ui.button("About").clicked() {
                    self.show_about = true;
                    ui.close();
                }
            });
            ui.separator();
            if let Some(d) = &self.document {
                let name = d.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                ui.label(format!("{name}{}", if d.dirty { " •" } else { "" }));
            }
        });
    }

    fn save_sidecar(&mut self) {
        if let Some(d) = self.document.as_mut() {
            match d.save_sidecar() {
                Ok(p) => self.status = format!("saved {}", p.display()),
                Err(e) => self.error = Some(format!("{e:#}")),
            }
        }
    }

    fn settings_ui(&mut self, ui: &mut egui::Ui) {
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::LIGHT_RED, format!("Error: {e}"));
            if ui.small_button("Dismiss").clicked() {
                self.error = None;
            }
            ui.separator();
        }
        let Some(doc) = self.document.as_mut() else {
            ui.label("Open a BVH file (File > Open, drop one on the window, or pass its path).");
            return;
        };
        ui.label(format!(
            "{} frames at {:.0} fps, {} key events",
            doc.clip.frame_count(),
            1.0 / doc.clip.frame_time_secs(),
            doc.events.len()
        ));
        let mut s = doc.settings.clone();
        ui.heading("Cyclification");
        egui::ComboBox::from_label("Method").selected_text(s.method.name()).show_ui(ui, |ui| {
            for m in [Method::Auto, Method::Guided, Method::Mirror, Method::Reverse].into_iter().chain([
                Method::Crossfade,
                Method::Offset,
                Method::Inertialize,
                Method::Raw,
            ]) {
                ui.selectable_value(&mut s.method, m, m.name());
            }
        });
        egui::ComboBox::from_label("Blend curve").selected_text(format!("{:?}", s.blend)).show_ui(ui, |ui| {
            for b in [WeightCurve::Smoothstep, WeightCurve::Linear, WeightCurve::Cosine] {
                ui.selectable_value(&mut s.blend, b, format!("{b:?}"));
            }
        });
        ui.add(egui::Slider::new(&mut s.neighbour_fraction, 0.05..=0.5).text("Blend / neighbour length (cycle)"));
        ui.horizontal(|ui| {
            ui.label("Output");
            ui.radio_value(&mut s.root_mode, RootMode::Travel, "Root travel");
            ui.radio_value(&mut s.root_mode, RootMode::InPlace, "In place");
        });
        ui.checkbox(&mut s.root_follows, "Reverse: root follows the original (jump-turn)");
        egui::ComboBox::from_label("Foot lock").selected_text(format!("{:?}", s.foot_lock)).show_ui(ui, |ui| {
            for f in [FootLock::Auto, FootLock::On, FootLock::Off] {
                ui.selectable_value(&mut s.foot_lock, f, format!("{f:?}"));
            }
        });
        let candidates = self.computed.as_ref().map_or(0, |c| c.report.candidates.len());
        let cycle_text = match &s.cycle {
            CycleSetting::Auto => "automatic".to_string(),
            CycleSetting::Candidate(i) => format!("candidate {i}"),
            CycleSetting::Span { start_secs, end_secs } => format!("{start_secs:.2}..{end_secs:.2} s"),
        };
        egui::ComboBox::from_label("Cycle").selected_text(cycle_text).show_ui(ui, |ui| {
            ui.selectable_value(&mut s.cycle, CycleSetting::Auto, "automatic");
            if let Some(c) = &self.computed {
                for (i, cand) in c.report.candidates.iter().enumerate() {
                    let label =
                        format!("{i}: {:.2}..{:.2} s (score {:.2})", cand.start_secs, cand.end_secs, cand.score);
                    ui.selectable_value(&mut s.cycle, CycleSetting::Candidate(i), label);
                }
            }
            let _ = candidates;
        });
        ui.horizontal(|ui| {
            let from = ui.label("By hand");
            ui.add(egui::DragValue::new(&mut self.hand_span.0).speed(0.01).suffix(" s").range(0.0..=1e4))
                .labelled_by(from.id);
            let to = ui.label("to");
            ui.add(egui::DragValue::new(&mut self.hand_span.1).speed(0.01).suffix(" s").range(0.0..=1e4))
                .labelled_by(to.id);
            if ui.button("Use span").clicked() && self.hand_span.1 > self.hand_span.0 {
                s.cycle = CycleSetting::Span { start_secs: self.hand_span.0, end_secs: self.hand_span.1 };
            }
        });
        if s != doc.settings {
            doc.edit_settings(|x| *x = s);
        }
        ui.horizontal(|ui| {
            let label = ui.label("Stream loops");
            ui.add(egui::DragValue::new(&mut self.export_repeats).range(1..=1000)).labelled_by(label.id);
            ui.checkbox(&mut self.export_closing_frame, "Closing frame");
        });
        ui.separator();
        self.figures_ui(ui);
        self.after_edit();
    }

    fn figures_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Seam figures");
        if let Some(e) = &self.compute_error {
            ui.colored_label(egui::Color32::LIGHT_RED, e);
        }
        let Some(c) = &self.computed else {
            ui.label("computing…");
            return;
        };
        let r = &c.report;
        ui.label(format!(
            "cycle {:.3}..{:.3} s, method {}{}",
            r.cycle.start(),
            r.cycle.end(),
            r.method.name(),
            if c.wrapped { " (clip played as a loop)" } else { "" }
        ));
        ui.label(format!("category: mirror {:.3}, reverse {:.3}", r.category.mirror, r.category.reverse));
        let good = egui::Color32::from_rgb(90, 200, 120);
        let bad = egui::Color32::from_rgb(230, 90, 80);
        egui::Grid::new("figures").striped(true).show(ui, |ui| {
            ui.label("");
            ui.label("before");
            ui.label("after");
            ui.end_row();
            let rows: [(&str, f32, f32, f32); 4] = [
                ("step ratio", r.before.step_ratio, r.after.step_ratio, 1.3),
                ("accel ratio", r.before.accel_ratio, r.after.accel_ratio, 1.5),
                ("max joint step", r.before.max_joint_step_ratio, r.after.max_joint_step_ratio, 2.0),
                ("deviation %", r.before.deviation, r.after.deviation, 3.0),
            ];
            for (name, b, a, limit) in rows {
                ui.label(name);
                ui.colored_label(if b <= limit { good } else { bad }, format!("{b:.2}"));
                ui.colored_label(if a <= limit { good } else { bad }, format!("{a:.2}"));
                ui.end_row();
            }
            ui.label("foot skate");
            ui.label(format!("{:.3}", r.before.foot_skate));
            let ok = r.after.foot_skate <= 1.25 * r.after.foot_skate_original + 0.02;
            ui.colored_label(if ok { good } else { bad }, format!("{:.3}", r.after.foot_skate));
            ui.end_row();
            ui.label("joint range ok");
            ui.label(format!("{:.0}%", 100.0 * r.before.joint_range_ok));
            ui.label(format!("{:.0}%", 100.0 * r.after.joint_range_ok));
            ui.end_row();
            ui.label("loop delta");
            ui.label(format!("{:.2} h, {:.1}°", r.before.loop_delta_distance, r.before.loop_delta_yaw_deg));
            ui.label(format!("{:.2} h, {:.1}°", r.after.loop_delta_distance, r.after.loop_delta_yaw_deg));
            ui.end_row();
        });
        ui.collapsing("Every method", |ui| {
            egui::Grid::new("methods").striped(true).show(ui, |ui| {
                for h in ["method", "step", "accel", "dev %"] {
                    ui.label(h);
                }
                ui.end_row();
                for m in &r.results {
                    ui.label(m.method.name());
                    match &m.outcome {
                        Ok((_, f)) => {
                            ui.label(format!("{:.2}", f.step_ratio));
                            ui.label(format!("{:.2}", f.accel_ratio));
                            ui.label(format!("{:.2}", f.deviation));
                        }
                        Err(e) => {
                            ui.label("n/a").on_hover_text(e);
                            ui.label("");
                            ui.label("");
                        }
                    }
                    ui.end_row();
                }
            });
        });
        ui.small("timing").on_hover_text(format!("computed in {:.1} ms", 1000.0 * c.seconds));
        ui.separator();
        self.joint_curves_ui(ui);
    }

    /// The picked joint's rotation (scaled-angle-axis components, degrees) over two repetitions
    /// across the seam: original (raw cut) dashed, corrected solid.
    fn joint_curves_ui(&mut self, ui: &mut egui::Ui) {
        use egui_plot::{Line, LineStyle, Plot, PlotPoints, VLine};
        let Some(c) = &self.computed else { return };
        let sk = c.corrected_stream.skeleton();
        let name = |j: usize| sk.joints()[j].name.clone();
        let current = self.picked_joint.map(name).unwrap_or_else(|| "(pick a joint)".into());
        egui::ComboBox::from_label("Joint curves").selected_text(current).show_ui(ui, |ui| {
            for j in &c.rig.body_joints {
                ui.selectable_value(&mut self.picked_joint, Some(j.0), name(j.0));
            }
        });
        let Some(j) = self.picked_joint else { return };
        let id = crate::model::JointId(j);
        let dt = c.corrected_stream.frame_time_secs();
        let curves = |clip: &crate::model::Clip, frames: usize| -> [Vec<[f64; 2]>; 3] {
            let n = frames.min(clip.frame_count());
            let reference = clip.rotation(0, id);
            let v: Vec<glam::Vec3> =
                (0..n).map(|f| crate::math::to_scaled_axis(reference.inverse() * clip.rotation(f, id))).collect();
            [0, 1, 2].map(|k| v.iter().enumerate().map(|(f, x)| [f as f64 * dt, x[k].to_degrees() as f64]).collect())
        };
        let loop_o = c.report.raw.clip.frame_count();
        let loop_c = c.report.result.clip.frame_count();
        let (o, r) = (curves(&c.original_stream, 2 * loop_o), curves(&c.corrected_stream, 2 * loop_c));
        let colors = [
            egui::Color32::from_rgb(230, 90, 80),
            egui::Color32::from_rgb(90, 200, 120),
            egui::Color32::from_rgb(90, 150, 240),
        ];
        Plot::new("joint curves").height(160.0).legend(egui_plot::Legend::default()).show(ui, |plot| {
            for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                plot.line(
                    Line::new(format!("original {axis}"), PlotPoints::new(o[k].clone()))
                        .color(colors[k])
                        .style(LineStyle::dashed_loose()),
                );
                plot.line(Line::new(format!("corrected {axis}"), PlotPoints::new(r[k].clone())).color(colors[k]));
            }
            plot.vline(VLine::new("seam", loop_c as f64 * dt).color(egui::Color32::GRAY));
        });
    }

    fn plot_ui(&mut self, ui: &mut egui::Ui) {
        use egui_plot::{Line, Plot, PlotPoints, Points, Polygon, VLine};
        let Some(doc) = &self.document else { return };
        let dt = doc.clip.frame_time_secs();
        let curve: Vec<[f64; 2]> = doc.distance.iter().enumerate().map(|(i, v)| [i as f64 * dt, *v as f64]).collect();
        let max_d = doc.distance.iter().copied().fold(0.0f32, f32::max) as f64 * 1.1 + 0.01;
        let events = doc.events.clone();
        let cycle =
            self.computed.as_ref().filter(|c| !c.wrapped).map(|c| (c.report.cycle.start(), c.report.cycle.end()));
        let corrected: Option<Vec<[f64; 2]>> = self.computed.as_ref().filter(|c| !c.wrapped).map(|c| {
            let l = c.rig.body.feet.left;
            let r = c.rig.body.feet.right;
            let n = c.report.result.clip.frame_count();
            let start = c.report.cycle.start();
            (0..n)
                .map(|k| {
                    let d = c.corrected_poses.position(k, l).distance(c.corrected_poses.position(k, r));
                    [start + k as f64 * dt, (d / c.rig.body.height) as f64]
                })
                .collect()
        });
        let response = Plot::new("foot distance")
            .allow_drag(false)
            .allow_double_click_reset(false)
            .include_y(0.0)
            .include_y(max_d)
            .legend(egui_plot::Legend::default())
            .show(ui, |plot| {
                if let Some((a, b)) = cycle {
                    plot.polygon(
                        Polygon::new("chosen cycle", PlotPoints::new(vec![[a, 0.0], [b, 0.0], [b, max_d], [a, max_d]]))
                            .fill_color(egui::Color32::from_rgba_unmultiplied(120, 120, 200, 30)),
                    );
                }
                plot.line(Line::new("foot distance", PlotPoints::new(curve)));
                if let Some(c) = corrected {
                    plot.line(Line::new("corrected", PlotPoints::new(c)).color(egui::Color32::from_rgb(230, 80, 70)));
                }
                for (side, color, name) in [
                    (Some(Side::Left), egui::Color32::from_rgb(80, 160, 255), "left"),
                    (Some(Side::Right), egui::Color32::from_rgb(255, 160, 60), "right"),
                    (None, egui::Color32::GRAY, "extremum"),
                ] {
                    for (max, shape, what) in [
                        (true, egui_plot::MarkerShape::Circle, "strikes"),
                        (false, egui_plot::MarkerShape::Diamond, "mid-swings"),
                    ] {
                        let pts: Vec<[f64; 2]> = events
                            .iter()
                            .filter(|e| e.side == side && e.is_max == max)
                            .map(|e| {
                                let f = ((e.t_secs / dt).round() as usize).min(doc.distance.len() - 1);
                                [e.t_secs, doc.distance[f] as f64]
                            })
                            .collect();
                        let label = match side {
                            Some(_) => format!("{name} {what}"),
                            None => format!("{name} {}", if max { "maxima" } else { "minima" }),
                        };
                        plot.points(Points::new(label, PlotPoints::new(pts)).color(color).radius(5.0).shape(shape));
                    }
                }
                for e in &events {
                    if e.kind == EventKind::Strike {
                        plot.vline(VLine::new("", e.t_secs).color(egui::Color32::from_gray(90)));
                    }
                }
                let pointer = plot.pointer_coordinate();
                let resp = plot.response().clone();
                (pointer, resp, *plot.transform())
            });
        let (pointer, resp, transform) = response.inner;
        self.plot_transform = Some(transform);
        let px_per_sec = transform.dpos_dvalue_x();
        let Some(p) = pointer else { return };
        let nearest = events
            .iter()
            .enumerate()
            .map(|(i, e)| (i, ((e.t_secs - p.x) * px_per_sec).abs()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .filter(|(_, d)| *d < 10.0)
            .map(|(i, _)| i);
        if resp.drag_started() {
            self.dragging = nearest;
            if let Some(doc) = self.document.as_mut() {
                doc.begin_gesture();
            }
        }
        if resp.drag_stopped()
            && let Some(doc) = self.document.as_mut()
        {
            doc.end_gesture();
        }
        if resp.dragged()
            && let Some(i) = self.dragging
            && let Some(doc) = self.document.as_mut()
        {
            doc.move_event(i, p.x);
            self.after_edit();
        }
        if resp.double_clicked() {
            if let Some(doc) = self.document.as_mut() {
                doc.add_event(p.x);
            }
            self.after_edit();
        } else if resp.secondary_clicked()
            && let Some(i) = nearest
        {
            if let Some(doc) = self.document.as_mut() {
                doc.delete_event(i);
            }
            self.after_edit();
        } else if resp.clicked() {
            self.dragging = nearest;
        }
    }

    fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if ui.button(if self.playback.playing { "Pause" } else { "Play" }).clicked() {
                self.playback.playing = !self.playback.playing;
            }
            if ui.button("|<").on_hover_text("Home").clicked() {
                self.playback.t_secs = 0.0;
            }
            if ui.button("<").on_hover_text("One frame back (Left)").clicked() {
                self.step_frames(-1);
            }
            if ui.button(">").on_hover_text("One frame on (Right)").clicked() {
                self.step_frames(1);
            }
            egui::ComboBox::from_label("Speed").selected_text(format!("{}x", self.playback.speed)).show_ui(ui, |ui| {
                for s in [0.1, 0.25, 0.5, 1.0, 2.0] {
                    ui.selectable_value(&mut self.playback.speed, s, format!("{s}x"));
                }
            });
            ui.checkbox(&mut self.playback.seam_mode, "Seam").on_hover_text("Play the second either side of the wrap");
            let before = self.playback.repeats;
            let label = ui.label("Loops");
            ui.add(egui::DragValue::new(&mut self.playback.repeats).range(1..=20)).labelled_by(label.id);
            if before != self.playback.repeats {
                self.request();
            }
            if let Some((loop_secs, total)) = self.loop_secs() {
                let (lo, hi) = if self.playback.seam_mode {
                    ((loop_secs - 0.5).max(0.0), (loop_secs + 0.5).min(total))
                } else {
                    (0.0, total)
                };
                let mut t = self.playback.t_secs.clamp(lo, hi);
                let slider = ui.add(egui::Slider::new(&mut t, lo..=hi).suffix(" s").text("time"));
                if slider.changed() {
                    self.playback.t_secs = t;
                    self.playback.playing = false;
                }
                ui.label(format!("loop {:.3} s", loop_secs));
            }
            if !self.status.is_empty() {
                ui.separator();
                ui.small(&self.status);
            }
        });
    }

    /// The 3-D view alone (what the viewport snapshot test shows).
    pub fn viewport_ui(&mut self, ui: &mut egui::Ui) {
        let Some(c) = &self.computed else {
            ui.centered_and_justified(|ui| ui.label(if self.document.is_some() { "computing…" } else { "" }));
            return;
        };
        let opts = view::ViewOptions { layout: self.layout, contacts: self.show_contacts, follow: self.follow_camera };
        view::skeleton_view_ui(ui, c, &mut self.camera, &self.playback, &opts, self.renderer.as_mut());
    }

    fn dialogs_ui(&mut self, ctx: &egui::Context) {
        if let Some(p) = self.pending_open.clone() {
            egui::Window::new("Unsaved edits").collapsible(false).show(ctx, |ui| {
                ui.label("The open clip has edits that are not saved. Save them before opening another?");
                ui.horizontal(|ui| {
                    if ui.button("Save and open").clicked() {
                        self.save_sidecar();
                        if let Some(d) = self.document.as_mut() {
                            d.dirty = false;
                        }
                        self.open(&p);
                    }
                    if ui.button("Discard and open").clicked() {
                        if let Some(d) = self.document.as_mut() {
                            d.discard_edits();
                        }
                        self.open(&p);
                    }
                    if ui.button("Cancel").clicked() {
                        self.pending_open = None;
                    }
                });
            });
        }
        if self.show_shortcuts {
            egui::Window::new("Shortcuts").open(&mut self.show_shortcuts).show(ctx, |ui| {
                for (k, v) in [
                    ("Space", "play / pause"),
                    ("Left / Right", "one frame back / on"),
                    ("Home / End", "first / last frame"),
                    ("Ctrl+O", "open"),
                    ("Ctrl+E", "export the loop"),
                    ("Ctrl+Z / Ctrl+Shift+Z", "undo / redo"),
                    ("Drag an event", "move it"),
                    ("Double-click the plot", "add an event"),
                    ("Right-click an event, or Delete", "delete it"),
                    ("Drag / Shift-drag / wheel in the view", "orbit / pan / zoom"),
                ] {
                    ui.horizontal(|ui| {
                        ui.strong(k);
                        ui.label(v);
                    });
                }
            });
        }
        if self.show_about {
            egui::Window::new("About cyclify").open(&mut self.show_about).show(ctx, |ui| {
                ui.label(format!("cyclify {}", env!("CARGO_PKG_VERSION")));
                ui.label("Makes motion-capture cycles loop seamlessly (after Ahmed, Mokhtarian & Hilton, 2003).");
                ui.label(
                    "The bundled clip is from the CMU Graphics Lab Motion Capture Database, mocap.cs.cmu.edu, \
                     created with funding from NSF EIA-0196217.",
                );
            });
        }
    }
}

/// Waits for a future on this thread (the file dialog's).
fn pollster_block<F: std::future::Future>(f: F) -> F::Output {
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

    fn on_exit(&mut self) {
        // Edits survive: a session that ends with unsaved edits writes them to the sidecar.
        if self.document.as_ref().is_some_and(|d| d.dirty) {
            self.save_sidecar();
        }
    }
}

/// Starts the editor on a file, or on the bundled clip.
pub fn run(file: Option<PathBuf>) -> Result<()> {
    let path = file.unwrap_or_else(|| PathBuf::from(BUNDLED_CLIP));
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 900.0])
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
