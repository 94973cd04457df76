//! The skeleton view: the original (green) and corrected (red) avatars playing their loops,
//! a ground grid, planted feet marked; orbit, pan and zoom with the mouse.

use super::worker::Computed;
use super::{Layout, Playback};
use egui::{Color32, Pos2, Stroke, Vec2};
use glam::Vec3;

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

/// What the view shows.
pub struct ViewOptions {
    pub layout: Layout,
    pub contacts: bool,
    pub follow: bool,
}

/// Everything drawn on one frame, in model space: bones (start, end, colour), contact marks,
/// grid lines; and the camera looking at it.
struct Scene {
    bones: Vec<(Vec3, Vec3, Color32)>,
    joints: Vec<(Vec3, Color32)>,
    contacts: Vec<Vec3>,
    lines: Vec<(Vec3, Vec3, Color32)>,
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    height: f32,
    label: String,
}

const FOV: f32 = 0.6;
const BACKGROUND: Color32 = Color32::from_rgb(28, 30, 36);

pub fn skeleton_view_ui(
    ui: &mut egui::Ui,
    c: &Computed,
    camera: &mut Camera,
    playback: &Playback,
    opts: &ViewOptions,
    renderer: Option<&mut super::render::SkeletonRenderer>,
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
    let scene = scene(c, camera, playback, opts);
    match renderer {
        Some(r) => draw_wgpu(ui, rect, &scene, r),
        None => draw_painter(ui, rect, &scene),
    }
    ui.painter_at(rect).text(
        rect.left_top() + Vec2::new(8.0, 8.0),
        egui::Align2::LEFT_TOP,
        &scene.label,
        egui::FontId::proportional(14.0),
        Color32::from_gray(220),
    );
}

fn scene(c: &Computed, camera: &Camera, playback: &Playback, opts: &ViewOptions) -> Scene {
    let rig = &c.rig;
    let h = rig.body.height;
    let up = rig.up;
    let dt = c.corrected_stream.frame_time_secs();
    let frame_of = |n: usize| ((playback.t_secs / dt).floor() as usize).min(n.saturating_sub(1));
    let fo = frame_of(c.original_poses.frame_count());
    let fc = frame_of(c.corrected_poses.frame_count());
    let root_o = c.original_poses.position(fo, rig.root);
    let root_c = c.corrected_poses.position(fc, rig.root);
    let start = c.corrected_poses.position(0, rig.root);
    let floor_h = c.original_poses.positions().iter().map(|p| p.dot(up)).fold(f32::INFINITY, f32::min);
    let ground_point = |p: Vec3| rig.ground(p) + up * floor_h;
    let focus = if opts.follow { ground_point(0.5 * (root_o + root_c)) } else { ground_point(start) };
    let fwd = rig.reference_forward;
    let side = up.cross(fwd);
    let dir = side * (camera.yaw.sin() * camera.pitch.cos())
        + up * camera.pitch.sin()
        + fwd * (camera.yaw.cos() * camera.pitch.cos());
    let dist = camera.zoom * h / (2.0 * (0.5 * FOV).tan());
    // Screen right and up of a camera at `dir` from the target, looking back at it.
    let right = up.cross(dir).normalize_or(side);
    let cam_up = dir.cross(right).normalize_or(up);
    let target = focus + up * (0.45 * h) + (right * camera.pan.x + cam_up * camera.pan.y) * h;
    let eye = target + dir * dist;
    // Side by side: each avatar shifted half a body height to its side of the view.
    let shift = |sign: f32| if opts.layout == Layout::SideBySide { right * (sign * 0.45 * h) } else { Vec3::ZERO };
    let mut bones = Vec::new();
    let mut joints = Vec::new();
    let mut contacts = Vec::new();
    let sk = c.corrected_stream.skeleton();
    let mut add =
        |poses: &crate::kinematics::ModelPoses, f: usize, s: Vec3, color: Color32, flags: &crate::events::Contacts| {
            for &j in &rig.body_joints {
                joints.push((poses.position(f, j) + s, darker(color)));
                if let Some(p) = sk.parent(j)
                    && rig.body_joints.contains(&p)
                {
                    let (a, b) = (poses.position(f, p) + s, poses.position(f, j) + s);
                    if a.distance(b) > 1e-3 * h {
                        bones.push((a, b, color));
                    }
                }
            }
            if opts.contacts {
                for (foot, fl) in [(rig.body.feet.left, &flags.left), (rig.body.feet.right, &flags.right)] {
                    if fl.get(f).copied().unwrap_or(false) {
                        contacts.push(poses.position(f, foot) + s);
                    }
                }
            }
        };
    add(&c.original_poses, fo, shift(-1.0), GREEN, &c.original_contacts);
    add(&c.corrected_poses, fc, shift(1.0), RED, &c.corrected_contacts);
    // Ground grid on the floor, every quarter of a body height, snapped so it does not swim.
    let mut lines = Vec::new();
    let snap = |x: f32| (x / (0.25 * h)).round() * 0.25 * h;
    let (cx, cz) = (snap(focus.dot(side)), snap(focus.dot(fwd)));
    let floor = up * floor_h;
    for i in -12..=12 {
        let k = i as f32 * 0.25 * h;
        let col = if i == 0 { Color32::from_gray(90) } else { Color32::from_gray(60) };
        lines.push((
            side * (cx + k) + fwd * (cz - 3.0 * h) + floor,
            side * (cx + k) + fwd * (cz + 3.0 * h) + floor,
            col,
        ));
        lines.push((
            side * (cx - 3.0 * h) + fwd * (cz + k) + floor,
            side * (cx + 3.0 * h) + fwd * (cz + k) + floor,
            col,
        ));
    }
    let loop_frames = c.report.result.clip.frame_count().max(1);
    let label = format!(
        "original (raw cut)  vs  corrected ({})   frame {} of loop {}",
        c.report.method.name(),
        fc % loop_frames,
        fc / loop_frames + 1
    );
    Scene { bones, joints, contacts, lines, eye, target, up, height: h, label }
}

fn rgba(c: Color32) -> [f32; 4] {
    [c.r() as f32 / 255.0, c.g() as f32 / 255.0, c.b() as f32 / 255.0, c.a() as f32 / 255.0]
}

fn view_proj(scene: &Scene, aspect: f32) -> glam::Mat4 {
    let view = glam::camera::rh::view::look_at_mat4(scene.eye, scene.target, scene.up);
    let proj = glam::camera::rh::proj::directx::perspective(FOV, aspect, 0.01 * scene.height, 200.0 * scene.height);
    proj * view
}

fn draw_wgpu(ui: &mut egui::Ui, rect: egui::Rect, scene: &Scene, r: &mut super::render::SkeletonRenderer) {
    use super::render::{BoneInstance, LineVertex};
    let ppp = ui.ctx().pixels_per_point();
    let size = [(rect.width() * ppp).round() as u32, (rect.height() * ppp).round() as u32];
    let radius = 0.018 * scene.height;
    let mut bones: Vec<BoneInstance> =
        scene.bones.iter().map(|(a, b, c)| BoneInstance::new(*a, *b, radius, rgba(*c))).collect();
    // Joints: short, wide boxes, darker than the bones, so the chain's articulation shows.
    for (p, c) in &scene.joints {
        let d = scene.up * (0.012 * scene.height);
        bones.push(BoneInstance::new(*p - d, *p + d, 0.026 * scene.height, rgba(*c)));
    }
    for p in &scene.contacts {
        let d = scene.up * (0.01 * scene.height);
        bones.push(BoneInstance::new(*p - d, *p + d, 0.04 * scene.height, rgba(Color32::YELLOW)));
    }
    let lines: Vec<LineVertex> = scene
        .lines
        .iter()
        .flat_map(|(a, b, c)| {
            let color = rgba(*c);
            [
                LineVertex { position: a.extend(1.0).to_array(), color },
                LineVertex { position: b.extend(1.0).to_array(), color },
            ]
        })
        .collect();
    let bg = rgba(BACKGROUND).map(f64::from);
    let light = scene.eye - scene.target + scene.up * scene.height;
    let vp = view_proj(scene, rect.width() / rect.height().max(1.0));
    let id = r.render(size, vp, light, [bg[0], bg[1], bg[2]], &bones, &lines);
    let uv = egui::Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
    ui.painter_at(rect).image(id, rect, uv, Color32::WHITE);
}

fn draw_painter(ui: &mut egui::Ui, rect: egui::Rect, scene: &Scene) {
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, BACKGROUND);
    let vp = view_proj(scene, rect.width() / rect.height().max(1.0));
    let project = |p: Vec3| -> Option<Pos2> {
        let c = vp * p.extend(1.0);
        (c.w > 1e-6).then(|| {
            Pos2::new(
                rect.center().x + 0.5 * rect.width() * c.x / c.w,
                rect.center().y - 0.5 * rect.height() * c.y / c.w,
            )
        })
    };
    let segment = |a: Vec3, b: Vec3, width: f32, color: Color32| {
        if let (Some(a), Some(b)) = (project(a), project(b)) {
            painter.line_segment([a, b], Stroke::new(width, color));
        }
    };
    for (a, b, c) in &scene.lines {
        segment(*a, *b, 1.0, *c);
    }
    for (a, b, c) in &scene.bones {
        segment(*a, *b, 4.0, *c);
    }
    for (p, c) in &scene.joints {
        if let Some(q) = project(*p) {
            painter.circle_filled(q, 3.0, *c);
        }
    }
    for p in &scene.contacts {
        if let Some(q) = project(*p) {
            painter.circle_stroke(q, 7.0, Stroke::new(2.0, Color32::YELLOW));
        }
    }
}

/// The same colour at 60% brightness, opaque.
fn darker(c: Color32) -> Color32 {
    let k = |v: u8| (v as f32 * 0.6) as u8;
    Color32::from_rgb(k(c.r()), k(c.g()), k(c.b()))
}
