//! The skeleton view: the original (green) and corrected (red) avatars playing their loops,
//! a ground grid, planted feet marked; orbit, pan and zoom with the mouse.

use super::worker::Computed;
use super::{Layout, Playback};
use egui::{Color32, Pos2, Stroke, Vec2};
use glam::{Quat, Vec3};

/// An orbiting camera around a target.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub yaw: f32,
    pub pitch: f32,
    /// Visible height, in body heights.
    pub zoom: f32,
    /// Pan offset of the target, in body heights (screen right, screen up).
    pub pan: Vec2,
}

impl Default for Camera {
    fn default() -> Self {
        Camera { yaw: 0.6, pitch: 0.25, zoom: 2.2, pan: Vec2::ZERO }
    }
}

pub const GREEN: Color32 = Color32::from_rgb(70, 200, 110);
pub const RED: Color32 = Color32::from_rgb(235, 80, 70);

pub fn skeleton_view_ui(
    ui: &mut egui::Ui,
    c: &Computed,
    camera: &mut Camera,
    playback: &Playback,
    layout: Layout,
    contacts: bool,
    follow: bool,
) {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    if response.dragged() {
        let d = response.drag_delta();
        if ui.input(|i| i.modifiers.shift) {
            camera.pan += Vec2::new(-d.x, d.y) * camera.zoom / rect.height();
        } else {
            camera.yaw -= d.x * 0.01;
            camera.pitch = (camera.pitch + d.y * 0.01).clamp(-1.4, 1.4);
        }
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        camera.zoom = (camera.zoom * (1.0 - scroll * 0.002)).clamp(0.3, 20.0);
    }
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_rgb(28, 30, 36));
    let rig = &c.rig;
    let h = rig.body.height;
    let dt = c.corrected_stream.frame_time_secs();
    let frame_of = |n: usize| ((playback.t_secs / dt).floor() as usize).min(n.saturating_sub(1));
    let fo = frame_of(c.original_poses.frame_count());
    let fc = frame_of(c.corrected_poses.frame_count());
    let root_o = c.original_poses.position(fo, rig.root);
    let root_c = c.corrected_poses.position(fc, rig.root);
    let start = c.corrected_poses.position(0, rig.root);
    let target = if follow { rig.ground(0.5 * (root_o + root_c)) } else { rig.ground(start) };
    // Side by side: each avatar shifted half a body height to its side of the view.
    let view_rot = Quat::from_rotation_x(camera.pitch) * Quat::from_axis_angle(rig.up, camera.yaw);
    let screen_right = view_rot.inverse() * Vec3::X;
    let offset = |sign: f32| if layout == Layout::SideBySide { screen_right * (sign * 0.45 * h) } else { Vec3::ZERO };
    let floor = rig.up * (c.original_poses.positions().iter().map(|p| p.dot(rig.up)).fold(f32::INFINITY, f32::min));
    let scale = rect.height() / (camera.zoom * h);
    let centre = rect.center() + Vec2::new(-camera.pan.x, camera.pan.y) * scale * h;
    let project = |p: Vec3| -> Pos2 {
        let v = view_rot * (p - target - rig.up * (0.45 * h) - (floor - rig.up * floor.dot(rig.up)));
        Pos2::new(centre.x + v.x * scale, centre.y - v.y * scale)
    };
    // Ground grid on the floor plane, every quarter of a body height.
    let fwd = rig.reference_forward;
    let side = rig.up.cross(fwd);
    let base = target + floor - rig.up * target.dot(rig.up);
    let snap = |x: f32| (x / (0.25 * h)).round() * 0.25 * h;
    let (cx, cz) = (snap(base.dot(side)), snap(base.dot(fwd)));
    for i in -12..=12 {
        let k = i as f32 * 0.25 * h;
        let col = if i == 0 { Color32::from_gray(85) } else { Color32::from_gray(55) };
        let a = side * (cx + k) + fwd * (cz - 3.0 * h) + floor;
        let b = side * (cx + k) + fwd * (cz + 3.0 * h) + floor;
        painter.line_segment([project(a), project(b)], Stroke::new(1.0, col));
        let a = side * (cx - 3.0 * h) + fwd * (cz + k) + floor;
        let b = side * (cx + 3.0 * h) + fwd * (cz + k) + floor;
        painter.line_segment([project(a), project(b)], Stroke::new(1.0, col));
    }
    let sk = c.corrected_stream.skeleton();
    let draw = |poses: &crate::kinematics::ModelPoses,
                f: usize,
                shift: Vec3,
                color: Color32,
                flags: &crate::events::Contacts| {
        for &j in &rig.body_joints {
            if let Some(p) = sk.parent(j)
                && rig.body_joints.contains(&p)
            {
                let a = project(poses.position(f, p) + shift);
                let b = project(poses.position(f, j) + shift);
                painter.line_segment([a, b], Stroke::new(4.0, color));
            }
            painter.circle_filled(project(poses.position(f, j) + shift), 2.5, color.gamma_multiply(0.8));
        }
        if contacts {
            for (foot, fl) in [(rig.body.feet.left, &flags.left), (rig.body.feet.right, &flags.right)] {
                if fl.get(f).copied().unwrap_or(false) {
                    painter.circle_stroke(
                        project(poses.position(f, foot) + shift),
                        7.0,
                        Stroke::new(2.0, Color32::YELLOW),
                    );
                }
            }
        }
    };
    draw(&c.original_poses, fo, offset(-1.0), GREEN, &c.original_contacts);
    draw(&c.corrected_poses, fc, offset(1.0), RED, &c.corrected_contacts);
    let loop_frames = c.report.result.clip.frame_count();
    painter.text(
        rect.left_top() + Vec2::new(8.0, 8.0),
        egui::Align2::LEFT_TOP,
        format!(
            "original (raw cut)  vs  corrected ({})   frame {} of loop {}",
            c.report.method.name(),
            fc % loop_frames.max(1),
            fc / loop_frames.max(1) + 1
        ),
        egui::FontId::proportional(14.0),
        Color32::from_gray(220),
    );
}
