//! Editor benchmarks, the targets of the editor's standard:
//! - drawing a frame of two skinned, textured avatars of a 20,000-triangle mesh at 1400x900
//!   with the wgpu renderer (on lavapipe where there is no GPU): within 8 ms, so that playback
//!   holds 60 fps where the machine allows;
//! - opening a ten-minute 120 fps take until its loop is shown (reading the file, the key
//!   events, the first result): within 2 s;
//! - the UI's frame while that take plays with the whole take in the plot (layout, plot, view):
//!   what playback costs per drawn frame (it keeps real time whatever this is, dropping frames);
//! - a settings change until the figures update on a one-minute take (the worker's first
//!   step): within 50 ms; and the rerun after an event drag, the comparison methods after it.
//!
//! They read `../shared/clips`.

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use cyclify::app::render::{Frame, MeshDraw, SkeletonRenderer};
use cyclify::app::state::Document;
use cyclify::app::worker::{Cache, Job, compute_all, compute_shown};
use cyclify::app::{EditorApp, pollster_block};
use cyclify::kinematics::{forward_kinematics, skinning_matrices};
use cyclify::model::{Clip, Image, JointId, Material, SkinnedMesh, Texture, Wrap};
use egui_kittest::Harness;
use glam::{Mat4, Quat, Vec2, Vec3};
use std::path::PathBuf;
use std::sync::Arc;

/// Removes a take file and what the editor wrote beside it.
fn remove_take(path: &std::path::Path) {
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_file(cyclify::app::state::recovery_path(path));
}

/// Writes a take as a BVH file and returns its path.
fn take_file(take: &Clip, name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("cyclify-bench-{name}-{}.bvh", std::process::id()));
    cyclify::io::write_clip(&path, take, &cyclify::io::WriteOptions::default()).unwrap();
    path
}

/// The first request for an opened document, as the editor sends it.
fn first_job(doc: &Document) -> Job {
    Job {
        revision: doc.revision,
        clip: doc.clip.clone(),
        events: None,
        options: doc.settings.options(),
        root_mode: doc.settings.root_mode,
        repeats: 3,
        hint: None,
    }
}

fn rerun_after_changes(c: &mut Criterion) {
    let path = take_file(&common::one_minute_take(), "minute");
    let mut app = EditorApp::headless(None);
    app.open(&path);
    let method = app.computed.as_ref().unwrap().report.method;
    let doc = app.document.as_mut().unwrap();
    let i = doc.events.len() / 2;
    let t = doc.events[i].t_secs;
    let dt = doc.clip.frame_time_secs();
    let clip = doc.clip.clone();
    let job_of = |doc: &Document| Job {
        revision: 1,
        clip: clip.clone(),
        events: doc.events_edited().then(|| doc.events.clone()),
        options: doc.settings.options(),
        root_mode: doc.settings.root_mode,
        repeats: 3,
        hint: Some(method),
    };
    // A settings change: the blend length, between two values, so every run sees a new one.
    let blends: Vec<Job> = [0.2, 0.25]
        .into_iter()
        .map(|f| {
            let mut job = job_of(doc);
            job.options.neighbour_fraction = f;
            job
        })
        .collect();
    // Two positions of the dragged event, alternated.
    let mut drags = Vec::new();
    for offset in [2.0 * dt, 3.0 * dt] {
        doc.move_event(i, t + offset);
        drags.push(job_of(doc));
    }
    let mut cache = Cache::default();
    compute_shown(&mut cache, &blends[0]).unwrap();
    let mut g = c.benchmark_group("editor_one_minute_120fps");
    g.sample_size(20);
    let mut k = 0;
    g.bench_function("settings_change_until_figures", |b| {
        b.iter(|| {
            k += 1;
            compute_shown(&mut cache, &blends[k % 2]).unwrap()
        })
    });
    g.bench_function("rerun_after_event_drag", |b| {
        b.iter(|| {
            k += 1;
            compute_shown(&mut cache, &drags[k % 2]).unwrap()
        })
    });
    g.sample_size(10);
    g.bench_function("comparison_methods_after_the_drag", |b| {
        b.iter(|| {
            k += 1;
            compute_all(&mut cache, &drags[k % 2]).unwrap()
        })
    });
    g.finish();
    remove_take(&path);
}

fn long_take(c: &mut Criterion) {
    let path = take_file(&common::ten_minute_take(), "ten-minutes");
    let mut g = c.benchmark_group("editor_ten_minutes_120fps");
    g.sample_size(10);
    // From the file to the first result shown: reading, forward kinematics and key events of
    // the take, then the worker's first step (auto on the most typical cycle).
    g.bench_function("open_until_loop_shown", |b| {
        b.iter(|| {
            let doc = Document::open(&path).unwrap();
            compute_shown(&mut Cache::default(), &first_job(&doc)).unwrap()
        })
    });
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(&path);
    assert!(app.computed.is_some());
    let mut h = Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    // Playing, the whole take in the plot: the playhead moves every frame.
    h.state_mut().playback.playing = true;
    g.sample_size(30);
    g.bench_function("ui_frame_playing_whole_take_in_plot", |b| b.iter(|| h.step()));
    // Zoomed to the cycle, for comparison.
    cyclify::app::plot::frame_cycle(h.state_mut());
    g.bench_function("ui_frame_playing_cycle_in_plot", |b| b.iter(|| h.step()));
    g.finish();
    remove_take(&path);
}

/// A mesh of about `triangles` triangles over the clip's skeleton: a tube around every bone
/// (from each joint to each child), its rings weighted from the parent joint to the child
/// joint (two influences, as a skinned character's limbs are), with texture coordinates
/// around and along each tube and one textured material.
fn tube_mesh(clip: &Clip, triangles: usize) -> SkinnedMesh {
    let sk = clip.skeleton();
    let poses = forward_kinematics(clip);
    let bones: Vec<(usize, usize)> = (0..sk.len()).filter_map(|j| sk.parent(JointId(j)).map(|p| (p.0, j))).collect();
    let per_bone = (triangles / bones.len()).max(8);
    let around = 16usize;
    let rings = (per_bone / (2 * around)).max(1) + 1;
    let (mut positions, mut normals, mut joints, mut weights, mut indices, mut uvs) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let height = {
        let ys: Vec<f32> = poses.frame_positions(0).iter().map(|p| p.y).collect();
        ys.iter().copied().fold(f32::NEG_INFINITY, f32::max) - ys.iter().copied().fold(f32::INFINITY, f32::min)
    };
    for &(p, c) in &bones {
        let (a, b) = (poses.position(0, JointId(p)), poses.position(0, JointId(c)));
        let axis = (b - a).normalize_or(Vec3::Y);
        let frame = Quat::from_rotation_arc(Vec3::Y, axis);
        let radius = 0.035 * height;
        let base = positions.len() as u32;
        for r in 0..rings {
            let u = r as f32 / (rings - 1) as f32;
            for s in 0..around {
                let angle = s as f32 / around as f32 * std::f32::consts::TAU;
                let n = frame * Vec3::new(angle.cos(), 0.0, angle.sin());
                positions.push(a + (b - a) * u + n * radius);
                normals.push(n);
                joints.push([p as u16, c as u16, 0, 0]);
                weights.push([1.0 - u, u, 0.0, 0.0]);
                uvs.push(Vec2::new(s as f32 / around as f32, u));
            }
        }
        for r in 0..rings - 1 {
            for s in 0..around {
                let (i0, i1) = (base + (r * around + s) as u32, base + (r * around + (s + 1) % around) as u32);
                let (j0, j1) = (i0 + around as u32, i1 + around as u32);
                indices.extend([i0, j0, i1, i1, j0, j1]);
            }
        }
    }
    let inverse_bind = (0..sk.len())
        .map(|j| {
            Mat4::from_rotation_translation(poses.rotation(0, JointId(j)), poses.position(0, JointId(j))).inverse()
        })
        .collect();
    let triangle_count = indices.len() / 3;
    // A 1024x1024 texture, as a character's base colour often is.
    let side = 1024u32;
    let pixels: Vec<u8> = (0..side * side)
        .flat_map(|i| {
            let (x, y) = (i % side, i / side);
            let check = ((x / 64) + (y / 64)) % 2 == 0;
            [if check { 200 } else { 90 }, (x / 4) as u8, (y / 4) as u8, 255]
        })
        .collect();
    let image = Arc::new(Image::new(side, side, pixels).unwrap());
    let texture = Texture {
        name: "checker".into(),
        encoded: Arc::from(&[][..]),
        mime: "image/png".into(),
        image,
        wrap: [Wrap::Repeat; 2],
    };
    let material = Material {
        name: "skin".into(),
        base_color: [0.9, 0.85, 0.8, 1.0],
        base_color_texture: Some(Arc::new(texture)),
        ..Material::default()
    };
    SkinnedMesh::new("tubes".into(), sk, positions, normals, joints, weights, indices, inverse_bind)
        .unwrap()
        .with_materials(uvs, &vec![0; triangle_count], vec![material])
        .unwrap()
}

/// The 3-D view's size (pixels) in a window of `window` points (the bundled walk open, pixels
/// per point 1).
fn view_size_in_window(window: [f32; 2]) -> [u32; 2] {
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(std::path::Path::new(cyclify::app::BUNDLED_CLIP));
    let mut h = Harness::builder().with_size(window).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    let r = h.state().view_rect.expect("the view was drawn");
    [r.width().round() as u32, r.height().round() as u32]
}

fn mesh_drawing(c: &mut Criterion) {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
    let Ok(adapter) = pollster_block(instance.request_adapter(&wgpu::RequestAdapterOptions::default())) else {
        eprintln!("mesh drawing: no wgpu adapter (install mesa-vulkan-drivers for lavapipe); skipped");
        return;
    };
    eprintln!("mesh drawing on {:?}", adapter.get_info().name);
    let (device, queue) = pollster_block(adapter.request_device(&wgpu::DeviceDescriptor::default())).unwrap();
    let clip = common::one_minute_take();
    let mesh = tube_mesh(&clip, std::env::var("TRIS").ok().and_then(|v| v.parse().ok()).unwrap_or(20_000));
    eprintln!("mesh: {} triangles over {} joints, textured", mesh.triangle_count(), clip.skeleton().len());
    let poses = forward_kinematics(&clip);
    let samples = cyclify::app::render::samples_for(&adapter.get_info());
    let samples = std::env::var("SAMPLES").ok().and_then(|v| v.parse().ok()).unwrap_or(samples);
    eprintln!("{samples} samples per pixel");
    let mut r = SkeletonRenderer::offscreen(device, queue, samples);
    r.set_meshes(1, std::slice::from_ref(&mesh));
    let body = cyclify::kinematics::Body::measure(&clip, &poses, &Default::default()).unwrap();
    let h = body.height;
    // The 3-D view's size in a 1400x900 window (the panels around it take the rest).
    let size = view_size_in_window([1400.0, 900.0]);
    eprintln!("the view in a 1400x900 window: {}x{}", size[0], size[1]);
    let aspect = size[0] as f32 / size[1] as f32;
    // The camera the view starts with: the avatars filling about half the view's height.
    let camera_at = |f: usize| {
        let root = poses.position(f, JointId(0));
        let target = Vec3::new(root.x, 0.45 * h, root.z);
        glam::camera::rh::proj::directx::perspective(0.6, aspect, 0.01 * h, 200.0 * h)
            * glam::camera::rh::view::look_at_mat4(target + Vec3::new(1.2 * h, 0.6 * h, 3.2 * h), target, Vec3::Y)
    };
    let view_proj = camera_at(0);
    let mut frame_index = 0usize;
    let mut g = c.benchmark_group("editor_mesh_20k_triangles_textured");
    g.sample_size(30);
    let mut draw_avatars = |r: &mut SkeletonRenderer, avatars: &[(f32, [f32; 4])]| {
        frame_index = (frame_index + 1) % poses.frame_count();
        // What the view does every frame: the skinning matrices of each avatar, then the
        // draw, waited for.
        let draws: Vec<MeshDraw> = avatars
            .iter()
            .map(|(shift, tint)| MeshDraw {
                skinning: vec![{
                    let shift = Mat4::from_translation(Vec3::X * *shift);
                    skinning_matrices(&mesh, &poses, frame_index).into_iter().map(|m| shift * m).collect()
                }],
                tint: *tint,
                materials: true,
            })
            .collect();
        r.draw(&Frame {
            size,
            view_proj: camera_at(frame_index),
            light: Vec3::new(0.3, 1.0, 0.5),
            background: [0.1, 0.1, 0.12],
            bones: &[],
            bones_on_top: false,
            lines: &[],
            meshes: &draws,
        });
        r.wait();
    };
    let green = (-0.45 * h, [0.3, 0.8, 0.4, 1.0]);
    let red = (0.45 * h, [0.9, 0.3, 0.3, 1.0]);
    g.bench_function("one_avatar_view_of_1400x900_window", |b| b.iter(|| draw_avatars(&mut r, &[green])));
    g.bench_function("two_avatars_view_of_1400x900_window", |b| b.iter(|| draw_avatars(&mut r, &[green, red])));
    // The same frame without the meshes: what the view costs with nothing on it (clearing
    // and resolving the target), so the meshes' own share shows.
    g.bench_function("empty_view_of_1400x900_window", |b| {
        b.iter(|| {
            r.draw(&Frame {
                size,
                view_proj,
                light: Vec3::new(0.3, 1.0, 0.5),
                background: [0.1, 0.1, 0.12],
                bones: &[],
                bones_on_top: false,
                lines: &[],
                meshes: &[],
            });
            r.wait();
        })
    });
    g.finish();
}

criterion_group!(benches, mesh_drawing, rerun_after_changes, long_take);
criterion_main!(benches);
