//! Editor benchmarks on a one-minute 120 fps take: the rerun after an event drag (the first
//! step of the worker, the method shown; the comparison methods follow off the critical
//! path and are measured too), the UI's own frame (layout, plots, view) with that take
//! loaded, and drawing two skinned avatars of a 20,000-triangle mesh with the wgpu renderer
//! (on lavapipe where there is no GPU). They read `../shared/clips`.

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use cyclify::app::render::{Frame, MeshDraw, SkeletonRenderer};
use cyclify::app::worker::{Cache, Job, compute_all, compute_shown};
use cyclify::app::{EditorApp, pollster_block};
use cyclify::kinematics::{forward_kinematics, skinning_matrices};
use cyclify::model::{Clip, JointId, SkinnedMesh};
use egui_kittest::Harness;
use glam::{Mat4, Quat, Vec3};
use std::path::PathBuf;

/// Writes the slow walk three times over (62 s at 120 fps) as a BVH file and returns its path.
fn one_minute_file() -> PathBuf {
    let take = common::one_minute_take();
    let path = std::env::temp_dir().join(format!("cyclify-bench-{}.bvh", std::process::id()));
    cyclify::io::write_clip(&path, &take, &cyclify::io::WriteOptions::default()).unwrap();
    path
}

fn rerun_after_drag(c: &mut Criterion) {
    let path = one_minute_file();
    let mut app = EditorApp::headless(None);
    app.open(&path);
    let method = app.computed.as_ref().unwrap().report.method;
    let doc = app.document.as_mut().unwrap();
    let i = doc.events.len() / 2;
    let t = doc.events[i].t_secs;
    let dt = doc.clip.frame_time_secs();
    let clip = doc.clip.clone();
    let job_at = |offset: f64, doc: &mut cyclify::app::state::Document| {
        doc.move_event(i, t + offset);
        Job {
            revision: 1,
            clip: clip.clone(),
            events: Some(doc.events.clone()),
            options: doc.settings.options(),
            root_mode: doc.settings.root_mode,
            repeats: 3,
            hint: Some(method),
        }
    };
    // Two positions of the dragged event, alternated: every run sees new events.
    let jobs = [job_at(2.0 * dt, doc), job_at(3.0 * dt, doc)];
    let mut cache = Cache::default();
    compute_shown(&mut cache, &jobs[0]).unwrap();
    let mut g = c.benchmark_group("editor_one_minute_120fps");
    g.sample_size(20);
    let mut k = 0;
    g.bench_function("rerun_after_event_drag", |b| {
        b.iter(|| {
            k += 1;
            compute_shown(&mut cache, &jobs[k % 2]).unwrap()
        })
    });
    g.sample_size(10);
    g.bench_function("comparison_methods_after_the_drag", |b| {
        b.iter(|| {
            k += 1;
            compute_all(&mut cache, &jobs[k % 2]).unwrap()
        })
    });
    g.finish();
}

fn ui_frame(c: &mut Criterion) {
    let path = one_minute_file();
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    app.open(&path);
    let mut h = Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    let mut g = c.benchmark_group("editor_one_minute_120fps");
    g.bench_function("ui_frame", |b| b.iter(|| h.step()));
    // Playing: the playhead moves every frame.
    h.state_mut().playback.playing = true;
    g.bench_function("ui_frame_playing", |b| b.iter(|| h.step()));
    g.finish();
}

/// A mesh of about `triangles` triangles over the clip's skeleton: a tube around every bone
/// (from each joint to each child), its rings weighted from the parent joint to the child
/// joint (two influences, as a skinned character's limbs are).
fn tube_mesh(clip: &Clip, triangles: usize) -> SkinnedMesh {
    let sk = clip.skeleton();
    let poses = forward_kinematics(clip);
    let bones: Vec<(usize, usize)> = (0..sk.len()).filter_map(|j| sk.parent(JointId(j)).map(|p| (p.0, j))).collect();
    let per_bone = (triangles / bones.len()).max(8);
    let around = 16usize;
    let rings = (per_bone / (2 * around)).max(1) + 1;
    let (mut positions, mut normals, mut joints, mut weights, mut indices) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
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
    SkinnedMesh::new("tubes".into(), sk, positions, normals, joints, weights, indices, inverse_bind).unwrap()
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
    eprintln!("mesh: {} triangles over {} joints", mesh.triangle_count(), clip.skeleton().len());
    let poses = forward_kinematics(&clip);
    let samples = cyclify::app::render::samples_for(&adapter.get_info());
    let samples = std::env::var("SAMPLES").ok().and_then(|v| v.parse().ok()).unwrap_or(samples);
    eprintln!("{samples} samples per pixel");
    let mut r = SkeletonRenderer::offscreen(device, queue, samples);
    r.set_meshes(1, std::slice::from_ref(&mesh));
    let body = cyclify::kinematics::Body::measure(&clip, &poses, &Default::default()).unwrap();
    let h = body.height;
    // The camera the view starts with: the avatars filling about half the view's height.
    let camera_at = |f: usize| {
        let root = poses.position(f, JointId(0));
        let target = Vec3::new(root.x, 0.45 * h, root.z);
        glam::camera::rh::proj::directx::perspective(0.6, 1100.0 / 620.0, 0.01 * h, 200.0 * h)
            * glam::camera::rh::view::look_at_mat4(target + Vec3::new(1.2 * h, 0.6 * h, 3.2 * h), target, Vec3::Y)
    };
    let view_proj = camera_at(0);
    let mut frame_index = 0usize;
    let mut g = c.benchmark_group("editor_mesh_20k_triangles");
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
            })
            .collect();
        r.draw(&Frame {
            size: [1100, 620],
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
    g.bench_function("one_skinned_avatar_1100x620", |b| b.iter(|| draw_avatars(&mut r, &[green])));
    g.bench_function("two_skinned_avatars_1100x620", |b| b.iter(|| draw_avatars(&mut r, &[green, red])));
    // The same frame without the meshes: what the view costs with nothing on it (clearing
    // and resolving the multisampled target), so the mesh's own share shows.
    g.bench_function("empty_frame_1100x620", |b| {
        b.iter(|| {
            r.draw(&Frame {
                size: [1100, 620],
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

criterion_group!(benches, rerun_after_drag, ui_frame, mesh_drawing);
criterion_main!(benches);
