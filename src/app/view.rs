//! The 3-D view: the original (green) and corrected (red) avatars playing their loops, side by
//! side, overlaid (the corrected one translucent over the original) or one avatar flipped
//! between the two with a key (A/B), drawn as skinned meshes (with the file's material colours
//! and base-colour textures) with the bones optionally on top; onion skins (a few poses either
//! side, fading, across the seam), foot and root trajectories on the ground, a ground grid,
//! planted feet marked; orbit, pan and zoom towards the pointer with the mouse, camera presets
//! (front, side, top), `F` frames both avatars, a click on a bone picks its joint.

use super::playback::Frames;
use super::state::Document;
use super::worker::Computed;
use super::{Layout, ViewSettings};
use crate::kinematics::{ModelPoses, skinning_matrices};
use egui::{Color32, Pos2, Stroke, Vec2};
use glam::{Mat4, Vec3};

/// A camera preset, as Blender's numpad 1, 3 and 7 (Ctrl for the opposite side).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    Front,
    Back,
    Right,
    Left,
    Top,
    /// Three-quarters from the right side, looking down a little: how a four-legged animal
    /// opens (its length across the view, the far legs showing).
    Quarter,
}

impl Preset {
    /// Yaw from the avatar's facing and pitch of the camera.
    fn angles(self) -> (f32, f32) {
        use std::f32::consts::{FRAC_PI_2, PI};
        match self {
            Preset::Front => (0.0, 0.08),
            Preset::Back => (PI, 0.08),
            Preset::Right => (FRAC_PI_2, 0.08),
            Preset::Left => (-FRAC_PI_2, 0.08),
            Preset::Top => (0.0, TOP_PITCH),
            Preset::Quarter => (1.15, 0.3),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Preset::Front => "front",
            Preset::Back => "back",
            Preset::Right => "right side",
            Preset::Left => "left side",
            Preset::Top => "top",
            Preset::Quarter => "three-quarter side",
        }
    }
}

/// The steepest the camera looks down (radians): the top view.
pub const TOP_PITCH: f32 = 1.55;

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
    /// A preset to take on the next frame (it needs the avatar's facing there).
    pub preset: Option<Preset>,
}

impl Default for Camera {
    fn default() -> Self {
        Camera { yaw: 0.6, pitch: 0.25, zoom: 2.2, pan: Vec2::ZERO, hovered: false, frame_all: false, preset: None }
    }
}

pub const GREEN: Color32 = Color32::from_rgb(70, 200, 110);
pub const RED: Color32 = Color32::from_rgb(235, 80, 70);
/// The picked joint's bone.
pub const PICKED: Color32 = Color32::from_rgb(255, 230, 80);

/// The corrected avatar's opacity when overlaid on the original.
pub const GHOST_ALPHA: f32 = 0.45;

/// Onion skins: this many poses either side of the one shown, this far apart (seconds), their
/// opacity falling from the nearest.
pub const ONION_POSES: usize = 3;
pub const ONION_STEP_SECS: f64 = 0.06;
const ONION_ALPHA: [f32; ONION_POSES] = [0.45, 0.28, 0.16];

/// How far the trajectories reach in the take (seconds either side of the playhead) when the
/// take itself is shown; the loops' trajectories are drawn whole.
const TRAIL_TAKE_SECS: f64 = 3.0;
/// At most this many points a trajectory.
const TRAIL_POINTS: usize = 400;

/// One avatar on one frame: the poses and frame it shows, where it is moved to (side by
/// side, or overlaid on the other), its colour.
struct Avatar<'a> {
    poses: &'a ModelPoses,
    frame: usize,
    shift: Vec3,
    color: Color32,
    alpha: f32,
    contacts: Option<&'a crate::events::Contacts>,
    /// The frames its trajectories and onion skins may use (the loops played, or the take).
    span: std::ops::Range<usize>,
}

/// Everything drawn on one frame, in model space: bones (start, end, colour, the joint at the
/// end), contact marks, lines (grid, trajectories), the skinning matrices of each avatar's
/// meshes; and the camera looking at it.
struct Scene {
    bones: Vec<(Vec3, Vec3, Color32, usize)>,
    /// Onion-skin bones: start, end, colour with its opacity.
    ghosts: Vec<(Vec3, Vec3, Color32)>,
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
    /// The avatar's facing yaw (in the camera's yaw convention) on this frame, and its
    /// facing direction.
    facing_yaw: f32,
    facing: Vec3,
    /// The frames the onion skins show, per avatar in turn.
    ghost_frames: Vec<usize>,
    /// Trajectories drawn, their segments, and the farthest any is from the floor (body
    /// heights).
    trails: usize,
    trail_segments: usize,
    trail_height: f32,
}

/// What the view shows on this frame, in numbers (what tests check of onion skins,
/// trajectories, the A/B flip, camera presets and the avatars' places).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewSummary {
    pub label: String,
    /// Onion-skin bones and the frames they come from.
    pub ghosts: usize,
    pub ghost_frames: Vec<usize>,
    pub trails: usize,
    pub trail_segments: usize,
    /// The farthest a trajectory point is from the floor, body heights.
    pub trail_height_above_floor: f32,
    /// Per avatar, the span its mesh covers across the view (along screen right), body
    /// heights.
    pub avatar_spans: Vec<(f32, f32)>,
    /// The camera's direction from its target along the avatar's facing and along up (unit
    /// vectors' dot products: 1 in front, 0 beside; 1 from above).
    pub eye_along_facing: f32,
    pub eye_along_up: f32,
}

/// The view's [`ViewSummary`] for the app as it stands (the camera as last drawn).
pub fn summary(app: &super::EditorApp) -> Option<ViewSummary> {
    let (doc, c) = (app.document.as_ref()?, app.computed.as_ref()?);
    let frames = super::playback::frames(doc, c, &app.playback);
    let scene = scene(doc, c, &app.camera, &frames, &app.view, app.picked_joint);
    let h = scene.height.max(1e-6);
    let avatar_spans = scene
        .meshes
        .iter()
        .map(|(skinning, _)| {
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for (m, matrices) in doc.meshes.iter().zip(skinning) {
                for p in crate::kinematics::skin_vertices(m, matrices) {
                    let x = p.dot(scene.right) / h;
                    lo = lo.min(x);
                    hi = hi.max(x);
                }
            }
            (lo, hi)
        })
        .collect();
    let dir = (scene.eye - scene.target).normalize_or_zero();
    Some(ViewSummary {
        label: scene.label.clone(),
        ghosts: scene.ghosts.len(),
        ghost_frames: scene.ghost_frames.clone(),
        trails: scene.trails,
        trail_segments: scene.trail_segments,
        trail_height_above_floor: scene.trail_height / h,
        avatar_spans,
        eye_along_facing: dir.dot(scene.facing),
        eye_along_up: dir.dot(scene.up),
    })
}

const FOV: f32 = 0.6;
const BACKGROUND: Color32 = Color32::from_rgb(28, 30, 36);

/// How near (screen points) a click must be to a bone to pick its joint.
pub const PICK_PX: f32 = 10.0;

/// What the view did on this frame that the app acts on.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewResponse {
    /// A bone was clicked: the joint at its end.
    pub picked: Option<usize>,
}

#[allow(clippy::too_many_arguments)]
pub fn skeleton_view_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    c: &Computed,
    camera: &mut Camera,
    frames: &Frames,
    opts: &ViewSettings,
    picked: Option<usize>,
    renderer: Option<&mut super::render::SkeletonRenderer>,
) -> ViewResponse {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    camera.hovered = response.hovered();
    if response.dragged() {
        let d = response.drag_delta();
        if ui.input(|i| i.modifiers.shift) {
            camera.pan += Vec2::new(-d.x, d.y) * camera.zoom / rect.height();
        } else {
            camera.yaw -= d.x * 0.01;
            camera.pitch = (camera.pitch + d.y * 0.01).clamp(-TOP_PITCH, TOP_PITCH);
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
    let mut scene = scene(doc, c, camera, frames, opts, picked);
    if let Some(p) = camera.preset.take() {
        let (yaw, pitch) = p.angles();
        camera.yaw = scene.facing_yaw + yaw;
        camera.pitch = pitch;
        camera.pan = Vec2::ZERO;
        scene = self::scene(doc, c, camera, frames, opts, picked);
    }
    if camera.frame_all {
        camera.frame_all = false;
        frame(camera, &scene, aspect);
        scene = self::scene(doc, c, camera, frames, opts, picked);
    }
    let mut out = ViewResponse::default();
    if response.clicked()
        && !response.double_clicked()
        && let Some(p) = response.interact_pointer_pos()
    {
        out.picked = bone_at(&scene, rect, p);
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
    let hint = "drag: orbit   Shift-drag: pan   wheel: zoom   F / double-click: frame   1 3 7: front side top   click a bone: its curves";
    ui.painter_at(rect).text(
        rect.left_bottom() + Vec2::new(8.0, -6.0),
        egui::Align2::LEFT_BOTTOM,
        hint,
        egui::FontId::proportional(11.0),
        Color32::from_gray(130),
    );
    out
}

/// The joint whose bone is nearest `pos` on screen, within [`PICK_PX`].
fn bone_at(scene: &Scene, rect: egui::Rect, pos: Pos2) -> Option<usize> {
    let vp = view_proj(scene, rect.width() / rect.height().max(1.0));
    let project = |p: Vec3| project_to(vp, rect, p);
    scene
        .bones
        .iter()
        .filter_map(|(a, b, _, j)| {
            let (a, b) = (project(*a)?, project(*b)?);
            let ab = b - a;
            let u = ((pos - a).dot(ab) / ab.length_sq().max(1e-6)).clamp(0.0, 1.0);
            Some((*j, (a + ab * u).distance(pos)))
        })
        .filter(|(_, d)| *d <= PICK_PX)
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .map(|(j, _)| j)
}

/// Where a model-space point lands in `rect`, if in front of the camera.
fn project_to(vp: Mat4, rect: egui::Rect, p: Vec3) -> Option<Pos2> {
    let c = vp * p.extend(1.0);
    (c.w > 1e-6).then(|| {
        Pos2::new(rect.center().x + 0.5 * rect.width() * c.x / c.w, rect.center().y - 0.5 * rect.height() * c.y / c.w)
    })
}

/// Where a joint of the shown avatars is on screen (the first avatar's), for tests that click
/// a bone: the view's rectangle is the whole `rect` the view was given.
pub fn joint_on_screen(
    doc: &Document,
    c: &Computed,
    camera: &Camera,
    frames: &Frames,
    opts: &ViewSettings,
    rect: egui::Rect,
    joint: usize,
) -> Option<Pos2> {
    let scene = scene(doc, c, camera, frames, opts, None);
    let vp = view_proj(&scene, rect.width() / rect.height().max(1.0));
    let (a, b, _, _) = scene.bones.iter().find(|b| b.3 == joint)?;
    project_to(vp, rect, 0.5 * (*a + *b))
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

/// Up to `points` evenly spread frames of `span` (its ends included).
fn spread(span: &std::ops::Range<usize>, points: usize) -> Vec<usize> {
    let n = span.len();
    if n <= points {
        return span.clone().collect();
    }
    (0..points).map(|k| span.start + (k * (n - 1)) / (points - 1)).collect()
}

fn scene(
    doc: &Document,
    c: &Computed,
    camera: &Camera,
    frames: &Frames,
    opts: &ViewSettings,
    picked: Option<usize>,
) -> Scene {
    let rig = &c.rig;
    let h = rig.body.height;
    let up = rig.up;
    let dt = doc.clip.frame_time_secs();
    let (original, original_contacts) =
        if frames.take { (&doc.poses, &doc.contacts) } else { (&c.original_poses, &c.original_contacts) };
    let fo = frames.original.min(original.frame_count().saturating_sub(1));
    let root_o = original.position(fo, rig.root);
    let fc = frames.corrected.map(|f| f.min(c.corrected_poses.frame_count().saturating_sub(1)));
    let root_c = fc.map(|f| c.corrected_poses.position(f, rig.root));
    let start = c.corrected_poses.position(0, rig.root);
    let floor_h = c.original_poses.positions().iter().map(|p| p.dot(up)).fold(f32::INFINITY, f32::min);
    let ground_point = |p: Vec3| rig.ground(p) + up * floor_h;
    // A/B: one avatar, the original (A) or the corrected (B, where there is one on this frame).
    let flip_b = opts.layout == Layout::Flip && opts.flip_corrected && root_c.is_some();
    let both = opts.layout != Layout::Flip;
    let mid = match root_c {
        Some(rc) if opts.layout == Layout::SideBySide => 0.5 * (root_o + rc),
        Some(rc) if flip_b => rc,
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
    // Side by side: each avatar moved to its side of the view by half its width and a margin
    // (a character with its arms out, or a wide mesh, takes more room than a body height).
    let half = (doc.half_width + 0.06 * h).max(0.45 * h);
    let (shift_o, shift_c) = match (opts.layout, root_c) {
        (Layout::SideBySide, _) => (right * -half, right * half),
        // Overlaid: the corrected avatar stands where the original stands, so only the poses
        // differ (a loop chosen by hand starts elsewhere than the take).
        (Layout::Overlaid, Some(rc)) => (Vec3::ZERO, rig.ground(root_o) - rig.ground(rc)),
        _ => (Vec3::ZERO, Vec3::ZERO),
    };
    let overlaid = opts.layout == Layout::Overlaid;
    let original_span = if frames.take {
        let reach = (TRAIL_TAKE_SECS / dt).round() as usize;
        fo.saturating_sub(reach)..(fo + reach + 1).min(original.frame_count())
    } else {
        0..original.frame_count()
    };
    let mut avatars = Vec::new();
    if both || !flip_b {
        avatars.push(Avatar {
            poses: original,
            frame: fo,
            shift: shift_o,
            color: GREEN,
            alpha: 1.0,
            contacts: Some(original_contacts),
            span: original_span,
        });
    }
    if let Some(f) = fc.filter(|_| both || flip_b) {
        avatars.push(Avatar {
            poses: &c.corrected_poses,
            frame: f,
            shift: shift_c,
            color: RED,
            alpha: if overlaid { GHOST_ALPHA } else { 1.0 },
            contacts: (!overlaid).then_some(&c.corrected_contacts),
            span: 0..c.corrected_poses.frame_count(),
        });
    }
    let mut bones = Vec::new();
    let mut ghosts = Vec::new();
    let mut ghost_frames = Vec::new();
    let (mut trails, mut trail_segments, mut trail_height) = (0, 0, 0f32);
    let mut joints = Vec::new();
    let mut contacts = Vec::new();
    let mut meshes = Vec::new();
    let mut lines = Vec::new();
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let sk = c.corrected_stream.skeleton();
    let lift = up * (floor_h + 0.002 * h);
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
                    let bone_color = if picked == Some(j.0) { PICKED } else { color };
                    bones.push((q, p, bone_color, j.0));
                }
            }
        }
        if opts.onion {
            let step = ((ONION_STEP_SECS / dt).round() as usize).max(1);
            for k in 1..=ONION_POSES {
                for sign in [-1i64, 1] {
                    let f = a.frame as i64 + sign * (k * step) as i64;
                    if f < a.span.start as i64 || f >= a.span.end as i64 {
                        continue;
                    }
                    ghost_frames.push(f as usize);
                    // Poses before the one shown cooler, after it warmer.
                    let tone =
                        if sign < 0 { Color32::from_rgb(120, 170, 255) } else { Color32::from_rgb(255, 200, 120) };
                    let ghost = lerp_color(a.color, tone, 0.35).gamma_multiply(ONION_ALPHA[k - 1] * a.alpha);
                    for &j in &rig.body_joints {
                        if let Some(parent) = sk.parent(j)
                            && rig.body_joints.contains(&parent)
                        {
                            let p = a.poses.position(f as usize, j) + a.shift;
                            let q = a.poses.position(f as usize, parent) + a.shift;
                            if q.distance(p) > 1e-3 * h {
                                ghosts.push((q, p, ghost));
                            }
                        }
                    }
                }
            }
        }
        if opts.trails {
            let points = spread(&a.span, TRAIL_POINTS);
            let tracks = [
                (rig.root, a.color.gamma_multiply(0.8)),
                (rig.body.feet.left, super::plot::LEFT_STRIKE.gamma_multiply(0.8)),
                (rig.body.feet.right, super::plot::RIGHT_STRIKE.gamma_multiply(0.8)),
            ];
            for (j, col) in tracks {
                let at = |f: usize| rig.ground(a.poses.position(f, j) + a.shift) + lift;
                for w in points.windows(2) {
                    lines.push((at(w[0]), at(w[1]), col));
                    trail_height = trail_height.max((at(w[0]).dot(up) - floor_h).abs());
                }
                trails += 1;
                trail_segments += points.len().saturating_sub(1);
                // Where the avatar is now on its trajectory.
                let now = at(a.frame);
                let d = right * (0.02 * h);
                lines.push((now - d, now + d, Color32::WHITE));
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
    let method = c.report.method.name();
    let label = match (opts.layout, frames.take, fc.is_some()) {
        (Layout::Flip, _, true) if flip_b => format!("B: corrected ({method})   (B flips to A)\n{}", frames.label),
        (Layout::Flip, true, false) => {
            format!("A: take (the corrected loop plays only inside the chosen cycle)\n{}", frames.label)
        }
        (Layout::Flip, false, _) => format!("A: original (raw cut)   (B flips to B)\n{}", frames.label),
        (Layout::Flip, true, true) => format!("A: take   (B flips to B)\n{}", frames.label),
        (_, false, _) => format!("original (raw cut)  vs  corrected ({method})\n{}", frames.label),
        (_, true, true) => format!("take  vs  corrected ({method})\n{}", frames.label),
        (_, true, false) => format!("take (the corrected loop plays only inside the chosen cycle)\n{}", frames.label),
    };
    let facing = rig.body.facing(original, fo);
    let facing_yaw = if facing.length_squared() > 0.0 { facing.dot(side).atan2(facing.dot(fwd)) } else { 0.0 };
    Scene {
        bones,
        ghosts,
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
        facing_yaw,
        facing,
        ghost_frames,
        trails,
        trail_segments,
        trail_height,
    }
}

fn lerp_color(a: Color32, b: Color32, t: f32) -> Color32 {
    let m = |x: u8, y: u8| (x as f32 + (y as f32 - x as f32) * t).round() as u8;
    Color32::from_rgba_unmultiplied(m(a.r(), b.r()), m(a.g(), b.g()), m(a.b(), b.b()), 255)
}

fn rgba_alpha(c: Color32, alpha: f32) -> [f32; 4] {
    let [r, g, b, _] = rgba(c);
    [r, g, b, alpha]
}

/// A colour with its opacity as straight (not premultiplied) alpha.
fn rgba_unmultiplied(c: Color32) -> [f32; 4] {
    let [r, g, b, a] = c.to_srgba_unmultiplied();
    [r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0, a as f32 / 255.0]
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
        bones.extend(scene.bones.iter().map(|(a, b, c, _)| BoneInstance::new(*a, *b, bone_r * scene.height, rgba(*c))));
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
    // Onion skins: thin translucent bones.
    bones.extend(
        scene.ghosts.iter().map(|(a, b, c)| BoneInstance::new(*a, *b, 0.008 * scene.height, rgba_unmultiplied(*c))),
    );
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
        scene
            .meshes
            .iter()
            .map(|(skinning, tint)| MeshDraw { skinning: skinning.clone(), tint: *tint, materials: opts.materials })
            .collect()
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
    let project = |p: Vec3| project_to(vp, rect, p);
    let segment = |a: Vec3, b: Vec3, width: f32, color: Color32| {
        if let (Some(a), Some(b)) = (project(a), project(b)) {
            painter.line_segment([a, b], Stroke::new(width, color));
        }
    };
    for (a, b, c) in &scene.lines {
        segment(*a, *b, 1.0, *c);
    }
    for (a, b, c) in &scene.ghosts {
        segment(*a, *b, 2.0, *c);
    }
    for (a, b, c, _) in &scene.bones {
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
