//! The joint-curve panel: the picked joint's rotation (scaled-angle-axis components,
//! degrees) over two repetitions across the seam, original (raw cut) dashed, corrected solid.

use super::EditorApp;
use egui_plot::{Line, LineStyle, Plot, PlotPoints, VLine};

pub fn joint_curves_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    ui.heading("Joint curves");
    let Some(c) = &app.computed else {
        ui.label(app.unavailable().unwrap_or_default());
        return;
    };
    let sk = c.corrected_stream.skeleton();
    let name = |j: usize| sk.joints()[j].name.clone();
    let current = app.picked_joint.map(name).unwrap_or_else(|| "(pick a joint)".into());
    egui::ComboBox::from_label("Joint")
        .selected_text(current)
        .show_ui(ui, |ui| {
            for j in &c.rig.body_joints {
                ui.selectable_value(&mut app.picked_joint, Some(j.0), name(j.0));
            }
        })
        .response
        .on_hover_text("The joint whose rotation is plotted across the seam");
    let Some(j) = app.picked_joint else {
        ui.label("Pick a joint to compare its rotation before and after across the seam.");
        return;
    };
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
    ui.small("x, y, z of the rotation from the loop's first frame, over two loops across the seam");
    // The legend, a row above the plot (it never covers the curves).
    ui.horizontal_wrapped(|ui| {
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let (rect, _) = ui.allocate_exact_size(egui::vec2(18.0, 10.0), egui::Sense::hover());
            let y = rect.center().y;
            let p = ui.painter();
            p.line_segment(
                [egui::pos2(rect.left(), y), egui::pos2(rect.right(), y)],
                egui::Stroke::new(2.0, colors[k]),
            );
            ui.small(format!("{axis} original (dashed) / corrected"));
        }
    });
    let shown =
        Plot::new("joint curves").x_axis_label("seconds into the loops").y_axis_label("degrees").show(ui, |plot| {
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
    app.curves_rect = Some(shown.response.rect);
}
