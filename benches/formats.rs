//! Format benchmarks: reading the largest glTF and FBX fixtures and a glTF below a
//! 200,000-deep node chain, and writing a one-minute
//! 120 fps loop as GLB (the closing key included), from a BVH source (new document with a box
//! body) and from a glTF source (written back whole with the loop added).
//! They read `../shared/clips` (or `$CYCLIFY_CLIPS`).

mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use cyclify::formats::{GltfLayout, SceneReadOptions, read_fbx, read_gltf, write_gltf_into, write_gltf_new};
use cyclify::kinematics::bone_mesh;
use cyclify::model::Clip;
use std::hint::black_box;

/// The largest fixtures of each format.
const LARGEST_FBX: &str = "fbx/cmu-131_03.fbx";
const LARGEST_GLB: &str = "gltf/cmu-131_03.glb";

fn read(c: &mut Criterion) {
    let mut g = c.benchmark_group("read");
    let fbx = std::fs::read(common::clips_dir().join(LARGEST_FBX)).expect("read fixture");
    g.throughput(Throughput::Bytes(fbx.len() as u64));
    g.bench_function(BenchmarkId::new("fbx", LARGEST_FBX), |b| {
        b.iter(|| read_fbx(black_box(&fbx), &SceneReadOptions::default()).unwrap())
    });
    let glb = std::fs::read(common::clips_dir().join(LARGEST_GLB)).expect("read fixture");
    g.throughput(Throughput::Bytes(glb.len() as u64));
    g.bench_function(BenchmarkId::new("glb", LARGEST_GLB), |b| {
        b.iter(|| read_gltf(black_box(&glb), &SceneReadOptions::default(), &mut |_| Err("no files".into())).unwrap())
    });
    g.finish();
    // A glTF whose skeleton lies below a 200,000-deep chain of nodes (target: under 2 s; node
    // trees are walked in linear time and the nodes above the skeleton composed once).
    let mut g = c.benchmark_group("read_deep");
    g.sample_size(10);
    let deep = deep_chain_glb(200_000);
    g.throughput(Throughput::Bytes(deep.len() as u64));
    g.bench_function("glb_200000_deep_chain", |b| {
        b.iter(|| read_gltf(black_box(&deep), &SceneReadOptions::default(), &mut |_| Err("no files".into())).unwrap())
    });
    g.finish();
}

/// The bundled walk as a GLB whose hips lie below a chain of `depth` plain nodes.
fn deep_chain_glb(depth: usize) -> Vec<u8> {
    let clip = common::clip(common::LARGEST);
    let layout = GltfLayout::Separate { bin_uri: "walk.bin".into() };
    let bytes = write_gltf_new(&clip.slice(0, 240), &[], 0.01, "walk", &layout);
    let mut doc: serde_json::Value = serde_json::from_slice(&bytes.main).unwrap();
    let bin = bytes.bin.unwrap();
    let joints = doc["nodes"].as_array().unwrap().len();
    let nodes = doc["nodes"].as_array_mut().unwrap();
    for k in 0..depth {
        let child = if k + 1 < depth { joints + k + 1 } else { 0 };
        nodes.push(serde_json::json!({"name": format!("n{k}"), "children": [child]}));
    }
    doc["scenes"][0]["nodes"] = serde_json::json!([joints]);
    doc["buffers"] = serde_json::json!([{"byteLength": bin.len()}]);
    let mut json = serde_json::to_vec(&doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut out = b"glTF".to_vec();
    for v in [2u32, (28 + json.len() + bin.len()) as u32, json.len() as u32] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// `clip` repeated to `frames` frames.
fn lengthen(clip: &Clip, frames: usize) -> Clip {
    let n = clip.frame_count();
    let (j, t) = (clip.skeleton().len(), clip.skeleton().translated_joints().len());
    let rotations = (0..frames).flat_map(|f| clip.rotations()[(f % n) * j..(f % n + 1) * j].to_vec()).collect();
    let translations = (0..frames).flat_map(|f| clip.translations()[(f % n) * t..(f % n + 1) * t].to_vec()).collect();
    Clip::new(clip.skeleton_arc().clone(), clip.frame_time_secs(), rotations, translations).expect("lengthened clip")
}

fn write(c: &mut Criterion) {
    let mut g = c.benchmark_group("write_glb_one_minute_120fps");
    // 60 s at 120 fps and the closing key.
    let frames = 60 * 120 + 1;
    let bvh = common::clip(common::LARGEST);
    let minute = lengthen(
        &Clip::new(bvh.skeleton_arc().clone(), 1.0 / 120.0, bvh.rotations().to_vec(), bvh.translations().to_vec())
            .unwrap(),
        frames,
    );
    let mesh = bone_mesh(&minute, 0, 90.0).unwrap();
    g.throughput(Throughput::Elements((frames * minute.skeleton().len()) as u64));
    g.bench_function("from_bvh", |b| {
        b.iter(|| write_gltf_new(black_box(&minute), std::slice::from_ref(&mesh), 0.01, "walk_loop", &GltfLayout::Glb))
    });
    let glb = std::fs::read(common::clips_dir().join(LARGEST_GLB)).expect("read fixture");
    let file = read_gltf(&glb, &SceneReadOptions::default(), &mut |_| Err("no files".into())).unwrap();
    let minute = lengthen(&file.clip, frames);
    g.bench_function("into_gltf_source", |b| {
        b.iter(|| write_gltf_into(&file.source, black_box(&minute), "131_03_loop", false, &GltfLayout::Glb).unwrap())
    });
    g.finish();
}

criterion_group!(benches, read, write);
criterion_main!(benches);
