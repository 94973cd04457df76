//! The editor shell (eframe + egui, wgpu renderer).

use crate::events::{EventAnalysis, EventKind, EventOptions, Side, analyse};
use crate::io::read_clip;
use crate::kinematics::forward_kinematics;
use crate::model::Clip;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// The clip bundled with the editor, opened when no file is given.
pub const BUNDLED_CLIP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/131_01.bvh");

/// A clip that is open, with its analysis.
pub struct Document {
    pub path: PathBuf,
    pub clip: Clip,
    pub analysis: EventAnalysis,
}

impl Document {
    pub fn open(path: &Path) -> Result<Document> {
        let file = read_clip(path)?;
        let poses = forward_kinematics(&file.clip);
        let analysis = analyse(&file.clip, &poses, &EventOptions::default())?;
        Ok(Document { path: path.to_owned(), clip: file.clip, analysis })
    }
}

pub struct EditorApp {
    pub document: Option<Document>,
    pub error: Option<String>,
}

impl EditorApp {
    pub fn new(path: &Path) -> EditorApp {
        match Document::open(path) {
            Ok(d) => EditorApp { document: Some(d), error: None },
            Err(e) => EditorApp { document: None, error: Some(format!("{e:#}")) },
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        egui::Panel::left("info").show(ui, |ui| {
            ui.heading("cyclify");
            if let Some(err) = &self.error {
                ui.colored_label(egui::Color32::LIGHT_RED, err);
            }
            if let Some(d) = &self.document {
                ui.label(d.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default());
                ui.label(format!("{} frames, {:.1} fps", d.clip.frame_count(), 1.0 / d.clip.frame_time_secs()));
                ui.label(format!("{} key events, {} cycles", d.analysis.events.len(), d.analysis.cycles.len()));
            }
        });
        egui::CentralPanel::default().show(ui, |ui| {
            if let Some(d) = &self.document {
                foot_distance_plot_ui(ui, d);
            }
        });
    }
}

fn foot_distance_plot_ui(ui: &mut egui::Ui, d: &Document) {
    use egui_plot::{Line, Plot, PlotPoints, VLine};
    let dt = d.clip.frame_time_secs();
    let h = d.analysis.body.height as f64;
    let points: Vec<[f64; 2]> =
        d.analysis.distance.smooth.iter().enumerate().map(|(i, v)| [i as f64 * dt, *v as f64 / h]).collect();
    Plot::new("foot distance").show(ui, |plot| {
        plot.line(Line::new("foot distance / height", PlotPoints::new(points)));
        for e in &d.analysis.events {
            let color = match (e.kind, e.side) {
                (EventKind::Strike, Some(Side::Left)) => egui::Color32::from_rgb(80, 160, 255),
                (EventKind::Strike, Some(Side::Right)) => egui::Color32::from_rgb(255, 140, 60),
                _ => egui::Color32::GRAY,
            };
            plot.vline(VLine::new("event", e.t_secs).color(color));
        }
    });
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        EditorApp::ui(self, ui);
    }
}

/// Starts the editor on a file, or on the bundled clip.
pub fn run(file: Option<PathBuf>) -> Result<()> {
    let path = file.unwrap_or_else(|| PathBuf::from(BUNDLED_CLIP));
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 800.0]).with_title("cyclify"),
        ..Default::default()
    };
    eframe::run_native("cyclify", options, Box::new(move |_cc| Ok(Box::new(EditorApp::new(&path)))))
        .map_err(|e| anyhow::anyhow!("the editor could not start: {e}"))
}
