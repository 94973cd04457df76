//! Known answers: the Blender-exported FBX fixtures read to the joint world positions of the
//! BVH clips they were made from (`../shared/clips/fbx/README.md`), in metres, within 1e-4 of
//! body height on every frame, at the file's own frame rate (its time mode).

mod common;

use cyclify::formats::{SceneReadOptions, read_bvh, read_fbx};
use cyclify::kinematics::{Body, FootChoice, forward_kinematics};
use cyclify::model::Clip;

fn bvh(rel: &str) -> Clip {
    read_bvh(&std::fs::read(common::shared_clips().join(rel)).unwrap()).unwrap().clip
}

struct Fixture {
    file: &'static str,
    source: &'static str,
    frames: usize,
    joints: usize,
    /// Metres per BVH unit.
    scale: f32,
    fps: f64,
}

const FIXTURES: &[Fixture] = &[
    Fixture {
        file: "fbx/cmu-131_03.fbx",
        source: "cmu-bvh11/131_03.bvh",
        frames: 1102,
        joints: 31,
        scale: 1.0,
        fps: 120.00047922325778,
    },
    Fixture {
        file: "fbx/cmu-14_04.fbx",
        source: "cmu-daz/14_04.bvh",
        frames: 760,
        joints: 43,
        scale: 1.0,
        // Its time mode says 120 fps (its keys lie 1/120.00005 s apart): the file's own rate.
        fps: 120.0,
    },
    Fixture {
        file: "fbx/bandai-dataset-2_walk_normal_001.fbx",
        source: "bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh",
        frames: 273,
        joints: 22,
        scale: 0.01,
        fps: 30.0000303984,
    },
];

#[test]
fn every_fixture_matches_its_source_bvh_on_every_frame() {
    let dir = common::shared_clips();
    for f in FIXTURES {
        let bytes = std::fs::read(dir.join(f.file)).unwrap();
        let file = read_fbx(&bytes, &SceneReadOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", f.file));
        let clip = &file.clip;
        let source = bvh(f.source);
        assert_eq!(clip.frame_count(), f.frames, "{}", f.file);
        assert_eq!(clip.skeleton().len(), f.joints, "{}", f.file);
        let fps = 1.0 / clip.frame_time_secs();
        assert!((fps - f.fps).abs() < 1e-6, "{}: {fps} fps", f.file);
        for (a, b) in clip.skeleton().joints().iter().zip(source.skeleton().joints()) {
            assert_eq!((&a.name, a.parent), (&b.name, b.parent), "{}: hierarchy", f.file);
        }
        let pg = forward_kinematics(clip);
        let ps = forward_kinematics(&source);
        let body = Body::measure(&source, &ps, &FootChoice::Auto).unwrap();
        let height = body.height * f.scale;
        let mut worst = 0f32;
        for k in 0..clip.frame_count() {
            for (a, b) in pg.frame_positions(k).iter().zip(ps.frame_positions(k)) {
                worst = worst.max(a.distance(*b * f.scale) / height);
            }
        }
        println!("{}: worst {worst:e} of body height", f.file);
        assert!(worst < 1e-4, "{}: worst joint error {worst:e} of body height", f.file);
        let mine = Body::measure(clip, &pg, &FootChoice::Auto).unwrap();
        assert!((mine.height - height).abs() < 1e-4 * height, "{}: body height {} vs {}", f.file, mine.height, height);
        assert_eq!(file.meshes.len(), 1, "{}", f.file);
    }
}
