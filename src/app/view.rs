//! The 3-D view: the original (green) and corrected (red) avatars playing their loops, side by
//! side or overlaid (the corrected one translucent over the original), drawn as skinned
//! meshes with the bones optionally on top; a ground grid, planted feet marked; orbit, pan
//! and zoom towards the pointer with the mouse, `F` frames both avatars.

use super::playback::Frames;
use super::state::Document;
use super::worker::Computed;
use super::{Layout, ViewSettings};
use crate::kinematics::{ModelPoses, skinning_matrices};
use egui::{Color32, Pos2, Stroke, Vec2};
use glam::{Mat4, Vec3};

/// An orbiting camera around a target.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub yaw: f32,
    pub pitch: f32,
    /// Visible height, in body heights.
    pub zoom: f32,
    /// Pan offset of the target, in body heights (screen right, screen up).
    pub pan: Vec2,
    /// The pointer was over the view on the last frame (`F` then frames the avatars).
    pub hovered: bool,
    /// Frame both avatars on the next frame.
    pub frame_all: bool,
}

impl Default for Camera {
    fn default() -> Self {
        Camera { yaw: 0.6, pitch: 0.25, zoom: 2.2, pan: Vec2::ZERO, hovered: false, frame_all: false }
    }
}

pub const GREEN: Color32 = Color32::from_rgb(70, 200, 110);
pub const RED: Color32 = Color32::from_rgb(235, 80, 70);

/// The corrected avatar's opacity when overlaid on the original.
pub const GHOST_ALPHA: f32 = 0.45;

/// One avatar on one frame: the poses and frame it shows, where it is moved to (side by
/// side, or overlaid on the other), its colour.
struct Avatar<'a> {
    poses: &'a ModelPoses,
    frame: usize,
    shift: Vec3,
    color: Color32,
    alpha: f32,
    contacts: Option<&'a crate::events::Contacts>,
}

/// Everything drawn on one frame, in model space: bones (start, end, colour), contact marks,
/// grid lines, the skinning matrices of each avatar's meshes; and the camera looking at it.
struct Scene {
    bones: Vec<(Vec3, Vec3, Color32)>,
    joints: Vec<(Vec3, Color32)>,
    contacts: Vec<Vec3>,
    lines: Vec<(Vec3, Vec3, Color32)>,
    /// Per avatar: per mesh the skinning matrices, and the tint.
    meshes: Vec<(Vec<Vec<Mat4>>, [f32; 4])>,
    /// Bounds of every joint shown (for framing).
    bounds: (Vec3, Vec3),
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    right: Vec3,
    cam_up: Vec3,
    /// The point the pan is measured from.
    pivot: Vec3,
    height: f32,
    label: String,
}

const FOV: f32 = 0.6;
const BACKGROUND: Color32 = Color32::from_rgb(28, 30, 36);

pub fn skeleton_view_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    c: &Computed,
    camera: &mut Camera,
    frames: &Frames,
    opts: &ViewSettings,
    renderer: Option<&mut super::render::SkeletonRenderer>,
) {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    camera.hovered = response.hovered();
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
        let (scroll, pointer) = ui.input(|i| (i.smooth_scroll_delta.y, i.pointer.hover_pos()));
        if scroll != 0.0 {
            let old = camera.zoom;
            camera.zoom = (camera.zoom * (1.0 - scroll * 0.002)).clamp(0.3, 20.0);
            // Towards the pointer: the point under it stays under it.
            if let Some(p) = pointer {
                let s = Vec2::new(p.x - rect.center().x, rect.center().y - p.y) / rect.height();
                camera.pan += s * (old - camera.zoom);
            }
        }
    }
    if response.double_clicked() {
        camera.frame_all = true;
    }
    let aspect = rect.width() / rect.height().max(1.0);
    let mut scene = scene(doc, c, camera, frames, opts);
    if camera.frame_all {
        camera.frame_all = false;
        frame(camera, &scene, aspect);
        scene = scene_again(doc, c, camera, frames, opts);
    }
    match renderer {
        Some(r) => draw_wgpu(ui, rect, &scene, r, doc, opts),
        None => draw_painter(ui, rect, &scene),
    }
    ui.painter_at(rect).text(
        rect.left_top() + Vec2::new(8.0, 8.0),
        egui::Align2::LEFT_TOP,
        &scene.label,
        egui::FontId::proportional(14.0),
        Color32::from_gray(220),
    );
    let hint = "drag: orbit   Shift-drag: pan   wheel: zoom   F or double-click: frame both";
    ui.painter_at(rect).text(
        rect.left_bottom() + Vec2::new(8.0, -6.0),
        egui::Align2::LEFT_BOTTOM,
        hint,
        egui::FontId::proportional(11.0),
        Color32::from_gray(130),
    );
}

fn scene_again(doc: &Document, c: &Computed, camera: &Camera, frames: &Frames, opts: &ViewSettings) -> Scene {
    scene(doc, c, camera, frames, opts)
}

/// Zoom and pan so that every joint shown fits the view, with a margin.
fn frame(camera: &mut Camera, scene: &Scene, aspect: f32) {
    let (lo, hi) = scene.bounds;
    let centre = 0.5 * (lo + hi);
    let h = scene.height.max(1e-6);
    let corners = (0..8).map(|k| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    });
    let (mut w, mut v) = (0f32, 0f32);
    for p in corners {
        w = w.max((p - centre).dot(scene.right).abs());
        v = v.max((p - centre).dot(scene.cam_up).abs());
    }
    camera.zoom = (1.25 * (2.0 * v).max(2.0 * w / aspect.max(0.1)) / h).clamp(0.3, 20.0);
    let d = centre - scene.pivot;
    camera.pan = Vec2::new(d.dot(scene.right), d.dot(scene.cam_up)) / h;
}

fn scene(doc: &Document, c: &Computed, camera: &Camera, frames: &Frames, opts: &ViewSettings) -> Scene {
    let rig = &c.rig;
    let h = rig.body.height;
    let up = rig.up;
    let (original, original_contacts) =
        if frames.take { (&doc.poses, &doc.contacts) } else { (&c.original_poses, &c.original_contacts) };
    let fo = frames.original.min(original.frame_count().saturating_sub(1));
    let root_o = original.position(fo, rig.root);
    let fc = frames.corrected.map(|f| f.min(c.corrected_poses.frame_count().saturating_sub(1)));
    let root_c = fc.map(|f| c.corrected_poses.position(f, rig.root));
    let start = c.corrected_poses.position(0, rig.root);
    let floor_h = c.original_poses.positions().iter().map(|p| p.dot(up)).fold(f32::INFINITY, f32::min);
    let ground_point = |p: Vec3| rig.ground(p) + up * floor_h;
    let mid = match root_c {
        Some(rc) if opts.layout == Layout::SideBySide => 0.5 * (root_o + rc),
        _ => root_o,
    };
    let focus = if opts.follow { ground_point(mid) } else { ground_point(start) };
    let fwd = rig.reference_forward;
    let side = up.cross(fwd);
    let dir = side * (camera.yaw.sin() * camera.pitch.cos())
        + up * camera.pitch.sin()
        + fwd * (camera.yaw.cos() * camera.pitch.cos());
    let dist = camera.zoom * h / (2.0 * (0.5 * FOV).tan());
    // Screen right and up of a camera at `dir` from the target, looking back at it.
    let right = up.cross(dir).normalize_or(side);
    let cam_up = dir.cross(right).normalize_or(up);
    let pivot = focus + up * (0.45 * h);
    let target = pivot + (right * camera.pan.x + cam_up * camera.pan.y) * h;
    let eye = target + dir * dist;
    let (shift_o, shift_c) = match (opts.layout, root_c) {
        // Side by side: each avatar shifted half a body height to its side of the view.
        (Layout::SideBySide, _) => (right * (-0.45 * h), right * (0.45 * h)),
        // Overlaid: the corrected avatar stands where the original stands, so only the poses
        // differ (a loop chosen by hand starts elsewhere than the take).
        (Layout::Overlaid, Some(rc)) => (Vec3::ZERO, rig.ground(root_o) - rig.ground(rc)),
        (Layout::Overlaid, None) => (Vec3::ZERO, Vec3::ZERO),
    };
    let overlaid = opts.layout == Layout::Overlaid;
    let mut avatars = vec![Avatar {
        poses: original,
        frame: fo,
        shift: shift_o,
        color: GREEN,
        alpha: 1.0,
        contacts: Some(original_contacts),
    }];
    if let Some(f) = fc {
        avatars.push(Avatar {
            poses: &c.corrected_poses,
            frame: f,
            shift: shift_c,
            color: RED,
            alpha: if overlaid { GHOST_ALPHA } else { 1.0 },
            contacts: (!overlaid).then_some(&c.corrected_contacts),
        });
    }
    let mut bones = Vec::new();
    let mut joints = Vec::new();
    let mut contacts = Vec::new();
    let mut meshes = Vec::new();
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let sk = c.corrected_stream.skeleton();
    for a in &avatars {
        let color = a.color.gamma_multiply(a.alpha);
        for &j in &rig.body_joints {
            let p = a.poses.position(a.frame, j) + a.shift;
            lo = lo.min(p);
            hi = hi.max(p);
            joints.push((p, darker(color)));
            if let Some(parent) = sk.parent(j)
                && rig.body_joints.contains(&parent)
            {
                let q = a.poses.position(a.frame, parent) + a.shift;
                if q.distance(p) > 1e-3 * h {
                    bones.push((q, p, color));
                }
            }
        }
        if opts.contacts
            && let Some(flags) = a.contacts
        {
            for (foot, fl) in [(rig.body.feet.left, &flags.left), (rig.body.feet.right, &flags.right)] {
                if fl.get(a.frame).copied().unwrap_or(false) {
                    contacts.push(a.poses.position(a.frame, foot) + a.shift);
                }
            }
        }
        let shift = Mat4::from_translation(a.shift);
        let skinning = doc
            .meshes
            .iter()
            .map(|m| skinning_matrices(m, a.poses, a.frame).into_iter().map(|s| shift * s).collect())
            .collect();
        meshes.push((skinning, rgba_alpha(a.color, a.alpha)));
    }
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
    let label = match (frames.take, fc.is_some()) {
        (false, _) => format!("original (raw cut)  vs  corrected ({})\n{}", c.report.method.name(), frames.label),
        (true, true) => format!("take  vs  corrected ({})\n{}", c.report.method.name(), frames.label),
        (true, false) => format!("take (the corrected loop plays only inside the chosen cycle)\n{}", frames.label),
    };
    Scene {
        bones,
        joints,
        contacts,
        lines,
        meshes,
        bounds: (lo, hi),
        eye,
        target,
        up,
        right,
        cam_up,
        pivot,
        height: h,
        label,
    }
}

fn rgba_alpha(c: Color32, alpha: f32) -> [f32; 4] {
    let [r, g, b, _] = rgba(c);
    [r, g, b, alpha]
}

fn rgba(c: Color32) -> [f32; 4] {
    [c.r() as f32 / 255.0, c.g() as f32 / 255.0, c.b() as f32 / 255.0, c.a() as f32 / 255.0]
}

fn view_proj(scene: &Scene, aspect: f32) -> glam::Mat4 {
    let view = glam::camera::rh::view::look_at_mat4(scene.eye, scene.target, scene.up);
    let proj = glam::camera::rh::proj::directx::perspective(FOV, aspect, 0.01 * scene.height, 200.0 * scene.height);
    proj * view
}

fn draw_wgpu(
    ui: &mut egui::Ui,
    rect: egui::Rect,
    scene: &Scene,
    r: &mut super::render::SkeletonRenderer,
    doc: &Document,
    opts: &ViewSettings,
) {
    use super::render::{BoneInstance, Frame, LineVertex, MeshDraw};
    let ppp = ui.ctx().pixels_per_point();
    let size = [(rect.width() * ppp).round() as u32, (rect.height() * ppp).round() as u32];
    let with_mesh = opts.mesh && !doc.meshes.is_empty();
    if with_mesh {
        r.set_meshes(doc.generation, &doc.meshes);
    }
    let show_bones = opts.bones || !with_mesh;
    // Over a mesh the bones are thin, drawn through it.
    let (bone_r, joint_r) = if with_mesh { (0.006, 0.0) } else { (0.018, 0.026) };
    let mut bones: Vec<BoneInstance> = Vec::new();
    if show_bones {
        bones.extend(scene.bones.iter().map(|(a, b, c)| BoneInstance::new(*a, *b, bone_r * scene.height, rgba(*c))));
        // Joints: short, wide boxes, darker than the bones, so the chain's articulation shows
        // (over a mesh, the mesh shows it).
        for (p, c) in scene.joints.iter().filter(|_| !with_mesh) {
            let d = scene.up * (0.012 * scene.height);
            bones.push(BoneInstance::new(*p - d, *p + d, joint_r * scene.height, rgba(*c)));
        }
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
    let meshes: Vec<MeshDraw> = if with_mesh {
        scene.meshes.iter().map(|(skinning, tint)| MeshDraw { skinning: skinning.clone(), tint: *tint }).collect()
    } else {
        Vec::new()
    };
    let bg = rgba(BACKGROUND).map(f64::from);
    let light = scene.eye - scene.target + scene.up * scene.height;
    let vp = view_proj(scene, rect.width() / rect.height().max(1.0));
    let frame = Frame {
        size,
        view_proj: vp,
        light,
        background: [bg[0], bg[1], bg[2]],
        bones: &bones,
        bones_on_top: with_mesh,
        lines: &lines,
        meshes: &meshes,
    };
    if let Some(id) = r.render(&frame) {
        let uv = egui::Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
        ui.painter_at(rect).image(id, rect, uv, Color32::WHITE);
    }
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
