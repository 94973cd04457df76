//! Round trips on every shared BVH clip: BVH -> glTF -> BVH, and glTF -> glTF (a clip read
//! from glTF written back into its own document), keep every joint's world position within
//! 1e-4 of body height; every file written passes the Khronos validator with no error and no
//! warning.

mod common;
#[path = "support/validator.rs"]
mod validator;

use cyclify::formats::{AnimationChoice, SceneReadOptions};
use cyclify::io::{Format, WriteOptions, read_clip, read_clip_with, write_clip};
use cyclify::kinematics::{Body, FootChoice, ModelPoses, forward_kinematics};
use cyclify::model::Clip;
use rayon::prelude::*;

/// Worst distance between `a` and `scale * b` over `height`, frame by frame, joints by index.
fn worst(a: &Clip, b: &ModelPoses, scale: f32, height: f32) -> f32 {
    let pa = forward_kinematics(a);
    assert_eq!(pa.frame_count(), b.frame_count());
    pa.positions().iter().zip(b.positions()).map(|(x, y)| x.distance(*y * scale) / height).fold(0.0, f32::max)
}

#[test]
fn bvh_to_gltf_to_bvh_and_gltf_to_gltf_on_every_shared_clip() {
    let clips = common::all_shared_clips();
    let dir = validator::scratch("roundtrip");
    let results: Vec<(String, f32, f32, f32, Vec<std::path::PathBuf>)> = clips
        .par_iter()
        .enumerate()
        .map(|(i, path)| {
            let name = path.file_stem().unwrap().to_string_lossy().into_owned();
            let bvh = read_clip(path).unwrap_or_else(|e| panic!("{e}"));
            let poses = forward_kinematics(&bvh.clip);
            let body = Body::measure(&bvh.clip, &poses, &FootChoice::Auto).unwrap();
            let scale = body.unit.meters_per_unit();
            let height = body.height * scale;
            // BVH -> glTF (GLB for most, .gltf + .bin for every fourth clip).
            let ext = if i % 4 == 0 { "gltf" } else { "glb" };
            let g1 = dir.join(format!("{i:03}-{name}.{ext}"));
            let first = WriteOptions { source: Some(&bvh), animation_name: Some(&name), replace_animation: false };
            write_clip(&g1, &bvh.clip, &first).unwrap_or_else(|e| panic!("{e}"));
            let read1 = read_clip(&g1).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(read1.format, if ext == "glb" { Format::Glb } else { Format::Gltf });
            assert_eq!(read1.clip.frame_count(), bvh.clip.frame_count(), "{name}");
            assert!((read1.clip.frame_time_secs() - bvh.clip.frame_time_secs()).abs() < 1e-6, "{name}: frame time");
            let e_gltf = worst(&read1.clip, &poses, scale, height);
            // glTF -> BVH.
            let b2 = dir.join(format!("{i:03}-{name}.back.bvh"));
            write_clip(&b2, &read1.clip, &WriteOptions::default()).unwrap();
            let read2 = read_clip(&b2).unwrap();
            let e_bvh = worst(&read2.clip, &poses, scale, height);
            // glTF -> glTF: written back into its own document as a second animation.
            let g3 = dir.join(format!("{i:03}-{name}.again.glb"));
            write_clip(&g3, &read1.clip, &WriteOptions { source: Some(&read1), ..WriteOptions::default() }).unwrap();
            let options = SceneReadOptions { animation: Some(AnimationChoice::Index(1)), fps: None };
            let read3 = read_clip_with(&g3, &options).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(read3.animations.len(), 2, "{name}");
            assert_eq!(read3.animations[1].name, format!("{name}_loop"), "{name}");
            let e_again = worst(&read3.clip, &poses, scale, height);
            (name, e_gltf, e_bvh, e_again, vec![g1, g3])
        })
        .collect();
    let mut files = Vec::new();
    let mut worst_all = [0f32; 3];
    let mut sorted: Vec<_> = results.iter().map(|r| (r.1, r.0.clone())).collect();
    sorted.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("largest: {:?}", &sorted[..5]);
    for (name, a, b, c, written) in results {
        assert!(
            a < 1e-4 && b < 1e-4 && c < 1e-4,
            "{name}: BVH->glTF {a:e}, ->BVH {b:e}, glTF->glTF {c:e} of body height"
        );
        worst_all = [worst_all[0].max(a), worst_all[1].max(b), worst_all[2].max(c)];
        files.extend(written);
    }
    println!(
        "{} clips: worst BVH->glTF {:e}, glTF->BVH {:e}, glTF->glTF {:e} of body height",
        clips.len(),
        worst_all[0],
        worst_all[1],
        worst_all[2]
    );
    validator::assert_clean(&files);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn blender_fixtures_written_back_keep_their_accessors_and_other_animations() {
    let dir = validator::scratch("fixtures-back");
    let clips = common::shared_clips();
    let mut files = Vec::new();
    for rel in ["gltf/cmu-two-actions.glb", "gltf/cmu-131_03.gltf", "gltf/bandai-dataset-2_walk_normal_001.glb"] {
        let input = read_clip(&clips.join(rel)).unwrap();
        let source: serde_json::Value = {
            let bytes = std::fs::read(clips.join(rel)).unwrap();
            let json = if bytes.starts_with(b"glTF") {
                let n = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
                bytes[20..20 + n].to_vec()
            } else {
                bytes
            };
            serde_json::from_slice(&json).unwrap()
        };
        let out = dir.join(rel.replace('/', "-").replace(".gltf", ".glb"));
        write_clip(&out, &input.clip, &WriteOptions { source: Some(&input), ..WriteOptions::default() }).unwrap();
        let again = read_clip(&out).unwrap();
        assert_eq!(again.animations.len(), input.animations.len() + 1, "{rel}");
        let bytes = std::fs::read(&out).unwrap();
        let n = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + n]).unwrap();
        for key in ["meshes", "skins", "asset"] {
            assert_eq!(doc[key], source[key], "{rel}: {key}");
        }
        let k = source["accessors"].as_array().unwrap().len();
        assert_eq!(doc["accessors"].as_array().unwrap()[..k], source["accessors"].as_array().unwrap()[..], "{rel}");
        assert_eq!(
            doc["animations"].as_array().unwrap()[..input.animations.len()],
            source["animations"].as_array().unwrap()[..],
            "{rel}"
        );
        // Each original animation reads back to the same clip.
        for a in 0..input.animations.len() {
            let options = SceneReadOptions { animation: Some(AnimationChoice::Index(a)), fps: None };
            let (x, y) = (read_clip_with(&clips.join(rel), &options).unwrap(), read_clip_with(&out, &options).unwrap());
            assert_eq!(x.clip.rotations(), y.clip.rotations(), "{rel}: animation {a}");
            assert_eq!(x.clip.translations(), y.clip.translations(), "{rel}: animation {a}");
            assert_eq!(x.meshes, y.meshes, "{rel}: meshes");
        }
        files.push((out, clips.join(rel)));
    }
    validator::assert_clean_beside(&files);
    let _ = std::fs::remove_dir_all(&dir);
}
