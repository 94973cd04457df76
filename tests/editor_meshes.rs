//! The avatars of glTF and FBX characters: the meshes the editor draws (`Document::meshes`),
//! skinned by the clip's joints as its vertex shader skins them (`kinematics::skinning_matrices`,
//! the CPU reference), on the Blender-exported fixtures in `../shared/clips/gltf` and `fbx`.
//!
//! Known answers: the fixtures' mesh is one box per bone, built by Blender on the armature at
//! rest, so the clip's rest pose skins it back to its bind positions; and the glTF and the FBX
//! of one character, read by two readers sharing no parsing code, skin to the same mesh on
//! every frame. (`scripts/check_meshes.sh` compares the same vertices with Blender's own import:
//! within 6.5e-5 of body height.)
#![cfg(feature = "gui")]

mod common;

use cyclify::app::state::Document;
use cyclify::kinematics::{ModelPoses, forward_kinematics, skin_vertices, skinning_matrices};
use cyclify::model::{Clip, LocalPose};
use glam::{Quat, Vec3};

fn open(rel: &str) -> Document {
    let path = common::shared_clips().join(rel);
    Document::open(&path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()))
}

/// Every mesh's vertices on `frame`, skinned.
fn skinned(doc: &Document, frame: usize) -> Vec<Vec3> {
    doc.meshes.iter().flat_map(|m| skin_vertices(m, &skinning_matrices(m, &doc.poses, frame))).collect()
}

/// The clip's rest pose (identity local rotations, rest offsets) as model poses.
fn rest_poses(doc: &Document) -> ModelPoses {
    let sk = doc.clip.skeleton_arc().clone();
    let pose = LocalPose {
        rotations: vec![Quat::IDENTITY; sk.len()],
        translations: sk.translated_joints().iter().map(|j| sk.joint(*j).offset).collect(),
    };
    forward_kinematics(&Clip::from_poses(sk, doc.clip.frame_time_secs(), &[pose]).unwrap())
}

/// The largest distance from a point of either set to the nearest point of the other.
fn hausdorff(a: &[Vec3], b: &[Vec3]) -> f32 {
    let one_way = |a: &[Vec3], b: &[Vec3]| {
        a.iter().map(|p| b.iter().map(|q| p.distance_squared(*q)).fold(f32::INFINITY, f32::min)).fold(0f32, f32::max)
    };
    one_way(a, b).max(one_way(b, a)).sqrt()
}

#[test]
fn gltf_and_fbx_characters_open_with_their_own_meshes() {
    for (rel, triangles) in [
        ("gltf/cmu-131_03.glb", 372),
        ("gltf/cmu-131_03.gltf", 372),
        ("gltf/bandai-dataset-2_walk_normal_001.glb", 264),
        ("fbx/cmu-131_03.fbx", 372),
        ("fbx/bandai-dataset-2_walk_normal_001.fbx", 264),
    ] {
        let doc = open(rel);
        assert!(doc.meshes_from_file, "{rel}: drawn with the box body");
        assert_eq!(doc.meshes.iter().map(|m| m.triangle_count()).sum::<usize>(), triangles, "{rel}");
        assert!(doc.meshes.iter().all(|m| m.name.ends_with("_mesh")), "{rel}: {:?}", doc.meshes[0].name);
    }
    // A BVH has no mesh: the box body.
    let doc = Document::open(std::path::Path::new(cyclify::app::BUNDLED_CLIP)).unwrap();
    assert!(!doc.meshes_from_file && doc.meshes.len() == 1);
}

/// The fixtures' boxes were built on the armature at rest, which the readers map onto the
/// clip's rest pose (BVH convention: identity rotations, rest offsets): skinned with that pose
/// every vertex is back where the mesh binds it, exactly. A wrong inverse bind (a rest
/// rotation, a unit, the floor joint's transform) moves boxes away.
#[test]
fn the_clips_rest_pose_skins_the_meshes_to_their_bind_pose() {
    for rel in [
        "gltf/cmu-131_03.glb",
        "gltf/cmu-14_04.glb",
        "gltf/bandai-dataset-2_walk_normal_001.glb",
        "fbx/cmu-131_03.fbx",
        "fbx/cmu-14_04.fbx",
        "fbx/bandai-dataset-2_walk_normal_001.fbx",
    ] {
        let doc = open(rel);
        let rest = rest_poses(&doc);
        let mut worst = 0f32;
        for m in &doc.meshes {
            let at_rest = skin_vertices(m, &skinning_matrices(m, &rest, 0));
            worst = at_rest.iter().zip(m.positions()).map(|(a, b)| a.distance(*b)).fold(worst, f32::max);
        }
        let rel_err = worst / doc.body_height;
        println!("{rel}: the rest pose skins every vertex to within {rel_err:.1e} of body height of its bind position");
        assert!(rel_err < 1e-5, "{rel}: the rest pose moves a vertex {rel_err:.1e} body heights off its bind position");
    }
}

#[test]
fn the_gltf_and_the_fbx_of_one_character_skin_to_the_same_mesh() {
    for stem in ["cmu-131_03", "cmu-14_04", "bandai-dataset-2_walk_normal_001"] {
        let (g, f) = (open(&format!("gltf/{stem}.glb")), open(&format!("fbx/{stem}.fbx")));
        assert_eq!(g.clip.frame_count(), f.clip.frame_count(), "{stem}");
        let n = g.clip.frame_count();
        let mut worst = 0f32;
        for k in [0, n / 4, n / 2, 3 * n / 4, n - 1] {
            worst = worst.max(hausdorff(&skinned(&g, k), &skinned(&f, k)));
        }
        let rel = worst / g.body_height;
        println!("{stem}: glTF and FBX meshes within {rel:.1e} of body height on 5 frames");
        assert!(rel < 1e-4, "{stem}: the glTF and FBX meshes are {rel:.1e} body heights apart");
    }
}
