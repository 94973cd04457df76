//! Known answers: the Blender-exported glTF fixtures read to the joint world positions of the
//! BVH clips they were made from (`../shared/clips/gltf/README.md`), within 1e-4 of body height
//! on every frame.

mod common;

use cyclify::formats::{AnimationChoice, SceneReadOptions, read_bvh, read_gltf};
use cyclify::kinematics::{Body, FootChoice, forward_kinematics};
use cyclify::model::Clip;
use std::path::Path;

fn read_gltf_file(path: &Path, options: &SceneReadOptions) -> cyclify::formats::GltfFile {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let dir = path.parent().unwrap().to_owned();
    read_gltf(&bytes, options, &mut |uri| std::fs::read(dir.join(uri)).map_err(|e| e.to_string()))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn bvh(rel: &str) -> Clip {
    let path = common::shared_clips().join(rel);
    read_bvh(&std::fs::read(&path).unwrap()).unwrap().clip
}

/// Worst distance between the glTF joints and `scale` times the BVH joints (frames
/// `first..`), over body height, with joints matched by name.
fn worst_error(gltf: &Clip, source: &Clip, first: usize, scale: f32) -> f32 {
    let pg = forward_kinematics(gltf);
    let ps = forward_kinematics(source);
    let height = Body::measure(source, &ps, &FootChoice::Auto).unwrap().height * scale;
    let map: Vec<usize> = gltf
        .skeleton()
        .joints()
        .iter()
        .map(|j| source.skeleton().find(&j.name).unwrap_or_else(|| panic!("joint {} not in the BVH", j.name)).0)
        .collect();
    let mut worst = 0f32;
    for f in 0..gltf.frame_count() {
        for (j, &s) in map.iter().enumerate() {
            let a = pg.frame_positions(f)[j];
            let b = ps.frame_positions(first + f)[s] * scale;
            worst = worst.max(a.distance(b) / height);
        }
    }
    worst
}

struct Fixture {
    file: &'static str,
    source: &'static str,
    animation: Option<&'static str>,
    first: usize,
    frames: usize,
    joints: usize,
    scale: f32,
    fps: f64,
}

const FIXTURES: &[Fixture] = &[
    Fixture {
        file: "gltf/cmu-131_03.glb",
        source: "cmu-bvh11/131_03.bvh",
        animation: None,
        first: 0,
        frames: 1102,
        joints: 31,
        scale: 1.0,
        fps: 120.0,
    },
    Fixture {
        file: "gltf/cmu-131_03.gltf",
        source: "cmu-bvh11/131_03.bvh",
        animation: None,
        first: 0,
        frames: 1102,
        joints: 31,
        scale: 1.0,
        fps: 120.0,
    },
    Fixture {
        file: "gltf/cmu-14_04.glb",
        source: "cmu-daz/14_04.bvh",
        animation: None,
        first: 0,
        frames: 760,
        joints: 43,
        scale: 1.0,
        fps: 120.0,
    },
    Fixture {
        file: "gltf/bandai-dataset-2_walk_normal_001.glb",
        source: "bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh",
        animation: None,
        first: 0,
        frames: 273,
        joints: 22,
        scale: 0.01,
        fps: 30.0,
    },
    Fixture {
        file: "gltf/cmu-two-actions.glb",
        source: "cmu-bvh11/131_03.bvh",
        animation: Some("walk_a"),
        first: 0,
        frames: 300,
        joints: 31,
        scale: 1.0,
        fps: 120.0,
    },
    Fixture {
        file: "gltf/cmu-two-actions.glb",
        source: "cmu-bvh11/131_03.bvh",
        animation: Some("walk_b"),
        first: 300,
        frames: 300,
        joints: 31,
        scale: 1.0,
        fps: 120.0,
    },
];

#[test]
fn every_fixture_matches_its_source_bvh_on_every_frame() {
    let dir = common::shared_clips();
    for f in FIXTURES {
        let options = SceneReadOptions { animation: f.animation.map(|a| AnimationChoice::Name(a.into())), fps: None };
        let file = read_gltf_file(&dir.join(f.file), &options);
        let clip = &file.clip;
        assert_eq!(clip.frame_count(), f.frames, "{}", f.file);
        assert_eq!(clip.skeleton().len(), f.joints, "{}", f.file);
        assert!(
            (1.0 / clip.frame_time_secs() - f.fps).abs() < 1e-9,
            "{}: {} fps",
            f.file,
            1.0 / clip.frame_time_secs()
        );
        let source = bvh(f.source);
        let err = worst_error(clip, &source, f.first, f.scale);
        println!("{} {:?}: worst {err:e} of body height", f.file, f.animation);
        assert!(err < 1e-4, "{} {:?}: worst joint error {err:e} of body height", f.file, f.animation);
        for (a, b) in clip.skeleton().joints().iter().zip(source.skeleton().joints()) {
            assert_eq!(a.name, b.name, "{}: joint order", f.file);
            assert_eq!(a.parent, b.parent, "{}: hierarchy", f.file);
        }
    }
}

#[test]
fn fixtures_read_in_the_bvh_convention_with_the_bvh_body() {
    let dir = common::shared_clips();
    for f in FIXTURES.iter().filter(|f| f.animation.is_none()) {
        let file = read_gltf_file(&dir.join(f.file), &SceneReadOptions::default());
        let source = bvh(f.source);
        let (a, b) = (&file.clip, &source);
        // Rotations re-based onto model-aligned rest frames equal the BVH's own.
        let worst = (0..a.frame_count())
            .flat_map(|k| (0..a.skeleton().len()).map(move |j| (k, j)))
            .map(|(k, j)| cyclify::math::angle_between(a.frame_rotations(k)[j], b.frame_rotations(f.first + k)[j]))
            .fold(0f32, f32::max);
        assert!(worst < 1e-3, "{}: local rotations differ from the BVH's by {worst} rad", f.file);
        let ha = Body::measure(a, &forward_kinematics(a), &FootChoice::Auto).unwrap();
        let hb = Body::measure(b, &forward_kinematics(b), &FootChoice::Auto).unwrap();
        assert_eq!((ha.feet, ha.pelvis, ha.head), (hb.feet, hb.pelvis, hb.head), "{}", f.file);
        let rel = (ha.height - f.scale * hb.height).abs() / (f.scale * hb.height);
        println!("{}: height {} vs {} x {}", f.file, ha.height, f.scale, hb.height);
        assert!(rel < 1e-4, "{}: body height {} vs the BVH's {} x {}", f.file, ha.height, f.scale, hb.height);
        assert_eq!(file.meshes.len(), 1, "{}", f.file);
        assert_eq!(file.meshes[0].positions().len(), 24 * f.joints, "{}", f.file);
        assert_eq!(file.meshes[0].triangle_count(), 12 * f.joints, "{}", f.file);
    }
}
