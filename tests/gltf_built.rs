//! A glTF built here with known STEP, LINEAR and CUBICSPLINE channels, a scaled and rotated
//! node above the skeleton, a rest rotation, a skinned mesh, materials, an embedded and an
//! external texture and two animations: it samples exactly (against TRS composed here), and
//! written back it keeps everything it had, with the same accessor data.

#[path = "support/validator.rs"]
mod validator;

use cyclify::formats::{AnimationChoice, SceneReadOptions};
use cyclify::io::{WriteOptions, read_clip, read_clip_with, write_clip};
use cyclify::kinematics::forward_kinematics;
use glam::{Mat4, Quat, Vec3};
use serde_json::{Value, json};
use std::path::Path;

/// A valid 1x1 PNG.
const PNG: [u8; 70] = [
    137, 80, 78, 71, 13, 10, 26, 10, 0, 0, 0, 13, 73, 72, 68, 82, 0, 0, 0, 1, 0, 0, 0, 1, 8, 6, 0, 0, 0, 31, 21, 196,
    137, 0, 0, 0, 13, 73, 68, 65, 84, 120, 156, 99, 248, 223, 224, 240, 31, 0, 7, 0, 2, 191, 43, 215, 199, 226, 0, 0,
    0, 0, 73, 69, 78, 68, 174, 66, 96, 130,
];

struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn floats(&mut self, values: &[f32], kind: &str, width: usize, target: Option<u32>, bounds: bool) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let mut a = json!({"bufferView": view, "componentType": 5126, "count": values.len() / width, "type": kind});
        if bounds {
            let lo: Vec<f32> =
                (0..width).map(|c| values.iter().skip(c).step_by(width).copied().fold(f32::MAX, f32::min)).collect();
            let hi: Vec<f32> =
                (0..width).map(|c| values.iter().skip(c).step_by(width).copied().fold(f32::MIN, f32::max)).collect();
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }
}

fn rx(deg: f32) -> Quat {
    Quat::from_rotation_x(deg.to_radians())
}

// The skeleton: Armature (above the skeleton: moved, turned, scaled) > Hips > Leg > Foot.
const ARMATURE_T: Vec3 = Vec3::new(1.0, 0.0, 0.0);
const ARMATURE_S: f32 = 2.0;
fn armature_r() -> Quat {
    Quat::from_rotation_y(90f32.to_radians())
}
fn leg_rest_r() -> Quat {
    Quat::from_rotation_z(30f32.to_radians())
}
const HIPS_KEYS: [Vec3; 3] = [Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 1.2, 0.3), Vec3::new(0.0, 0.9, 0.6)];
// Foot translation, CUBICSPLINE over t = 0..1: (in-tangent, value, out-tangent) per key.
const FOOT_T: [[Vec3; 3]; 2] = [
    [Vec3::ZERO, Vec3::new(0.0, -0.5, 0.0), Vec3::new(0.4, 0.0, 0.0)],
    [Vec3::new(0.0, 0.0, 0.8), Vec3::new(0.0, -0.7, 0.2), Vec3::ZERO],
];
fn foot_r_keys() -> [[Quat; 3]; 2] {
    let zero = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    [
        [zero, Quat::IDENTITY, Quat::from_xyzw(0.0, 0.5, 0.0, 0.0)],
        [zero, Quat::from_rotation_y(60f32.to_radians()), zero],
    ]
}

fn hermite(u: f32) -> (f32, f32, f32, f32) {
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2)
}

/// World positions of Hips, Leg, Foot at time `t` of animation 0, from the glTF rules.
fn expected(t: f32) -> [Vec3; 3] {
    let hips_t = if t < 0.5 {
        HIPS_KEYS[0]
    } else if t < 1.0 {
        HIPS_KEYS[1]
    } else {
        HIPS_KEYS[2]
    };
    let u = t.clamp(0.0, 1.0);
    let leg_r = Quat::IDENTITY.slerp(rx(90.0), u);
    let (h00, h10, h01, h11) = hermite(u);
    let foot_t = FOOT_T[0][1] * h00 + FOOT_T[0][2] * h10 + FOOT_T[1][1] * h01 + FOOT_T[1][0] * h11;
    let q = foot_r_keys();
    let foot_r = (q[0][1] * h00 + q[0][2] * h10 + q[1][1] * h01 + q[1][0] * h11).normalize();
    let armature = Mat4::from_scale_rotation_translation(Vec3::splat(ARMATURE_S), armature_r(), ARMATURE_T);
    let hips = armature * Mat4::from_translation(hips_t);
    let leg = hips * Mat4::from_rotation_translation(leg_r, Vec3::new(0.0, -0.5, 0.0));
    let foot = leg * Mat4::from_rotation_translation(foot_r, foot_t);
    [hips, leg, foot].map(|m| m.w_axis.truncate())
}

/// Writes `built.gltf` + `built.bin` + `tex a.png` into `dir` and returns the document.
fn build(dir: &Path) -> Value {
    let mut b = Builder { bin: Vec::new(), views: Vec::new(), accessors: Vec::new() };
    let q = |q: Quat| q.to_array();
    // Animation 0: STEP translation on Hips, LINEAR rotation on Leg, CUBICSPLINE on Foot.
    let t3 = b.floats(&[0.0, 0.5, 1.0], "SCALAR", 1, None, true);
    let t2 = b.floats(&[0.0, 1.0], "SCALAR", 1, None, true);
    let hips: Vec<f32> = HIPS_KEYS.iter().flat_map(|v| v.to_array()).collect();
    let hips = b.floats(&hips, "VEC3", 3, None, false);
    let leg: Vec<f32> = [Quat::IDENTITY, rx(90.0)].iter().flat_map(|r| q(*r)).collect();
    let leg = b.floats(&leg, "VEC4", 4, None, false);
    let foot_t: Vec<f32> = FOOT_T.iter().flatten().flat_map(|v| v.to_array()).collect();
    let foot_t = b.floats(&foot_t, "VEC3", 3, None, false);
    let foot_r: Vec<f32> = foot_r_keys().iter().flatten().flat_map(|r| q(*r)).collect();
    let foot_r = b.floats(&foot_r, "VEC4", 4, None, false);
    // Animation 1: something else on the Leg.
    let t_other = b.floats(&[0.0, 2.0], "SCALAR", 1, None, true);
    let other: Vec<f32> = [Quat::IDENTITY, Quat::from_rotation_z(0.8)].iter().flat_map(|r| q(*r)).collect();
    let other = b.floats(&other, "VEC4", 4, None, false);
    // A triangle skinned to the three joints, and the rest pose's inverse bind matrices.
    let armature = Mat4::from_scale_rotation_translation(Vec3::splat(ARMATURE_S), armature_r(), ARMATURE_T);
    let hips_w = armature * Mat4::from_translation(HIPS_KEYS[0]);
    let leg_w = hips_w * Mat4::from_rotation_translation(leg_rest_r(), Vec3::new(0.0, -0.5, 0.0));
    let foot_w = leg_w * Mat4::from_translation(Vec3::new(0.0, -0.5, 0.0));
    let ibm: Vec<f32> = [hips_w, leg_w, foot_w].iter().flat_map(|m| m.inverse().to_cols_array()).collect();
    let ibm = b.floats(&ibm, "MAT4", 16, None, false);
    let positions: Vec<f32> = [hips_w, leg_w, foot_w].iter().flat_map(|m| m.w_axis.truncate().to_array()).collect();
    let positions = b.floats(&positions, "VEC3", 3, Some(34962), true);
    let normals = b.floats(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0], "VEC3", 3, Some(34962), false);
    let uv = b.floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0], "VEC2", 2, Some(34962), false);
    let joints_view = b.view(&[0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0], Some(34962));
    b.accessors.push(json!({"bufferView": joints_view, "componentType": 5121, "count": 3, "type": "VEC4"}));
    let joints = b.accessors.len() - 1;
    let weights =
        b.floats(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], "VEC4", 4, Some(34962), false);
    let png_view = b.view(&PNG, None);
    let channel = |s: usize, node: usize, path: &str| json!({"sampler": s, "target": {"node": node, "path": path}});
    let sampler = |i: usize, o: usize, how: &str| json!({"input": i, "output": o, "interpolation": how});
    let attributes =
        json!({"POSITION": positions, "NORMAL": normals, "TEXCOORD_0": uv, "JOINTS_0": joints, "WEIGHTS_0": weights});
    let doc = json!({
        "asset": {"version": "2.0", "generator": "cyclify tests"},
        "scene": 0,
        "scenes": [{"nodes": [0, 4]}],
        "nodes": [
            {"name": "Armature", "translation": ARMATURE_T.to_array(), "rotation": q(armature_r()), "scale": [ARMATURE_S, ARMATURE_S, ARMATURE_S], "children": [1]},
            {"name": "Hips", "translation": HIPS_KEYS[0].to_array(), "children": [2]},
            {"name": "Leg", "translation": [0.0, -0.5, 0.0], "rotation": q(leg_rest_r()), "children": [3]},
            {"name": "Foot", "translation": [0.0, -0.5, 0.0]},
            {"name": "Body", "mesh": 0, "skin": 0}
        ],
        "skins": [{"name": "Rig", "joints": [1, 2, 3], "inverseBindMatrices": ibm, "skeleton": 1}],
        "meshes": [{"name": "Body", "primitives": [
            {"attributes": attributes.clone(), "material": 0},
            {"attributes": attributes, "material": 1}
        ]}],
        "materials": [
            {"name": "Skin", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}},
            {"name": "Cloth", "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}, "roughnessFactor": 0.7}, "doubleSided": true}
        ],
        "textures": [{"sampler": 0, "source": 0}, {"sampler": 0, "source": 1}],
        "samplers": [{"magFilter": 9729, "minFilter": 9729}],
        "images": [{"name": "embedded", "bufferView": png_view, "mimeType": "image/png"}, {"name": "external", "uri": "tex%20a.png"}],
        "animations": [
            {"name": "steps", "channels": [channel(0, 1, "translation"), channel(1, 2, "rotation"), channel(2, 3, "translation"), channel(3, 3, "rotation")],
             "samplers": [sampler(t3, hips, "STEP"), sampler(t2, leg, "LINEAR"), sampler(t2, foot_t, "CUBICSPLINE"), sampler(t2, foot_r, "CUBICSPLINE")]},
            {"name": "other", "channels": [channel(0, 2, "rotation")], "samplers": [sampler(t_other, other, "LINEAR")]}
        ],
        "bufferViews": b.views,
        "accessors": b.accessors,
        "buffers": [{"byteLength": b.bin.len(), "uri": "built.bin"}]
    });
    std::fs::write(dir.join("built.bin"), &b.bin).unwrap();
    std::fs::write(dir.join("tex a.png"), PNG).unwrap();
    std::fs::write(dir.join("built.gltf"), serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    doc
}

#[test]
fn step_linear_and_cubicspline_channels_sample_exactly() {
    let dir = validator::scratch("built-sample");
    build(&dir);
    let path = dir.join("built.gltf");
    validator::assert_clean(std::slice::from_ref(&path));
    // At its own key rate (keys 0.5 s apart): three frames; at 10 fps: eleven.
    let own = read_clip(&path).unwrap();
    assert_eq!(own.clip.frame_count(), 3);
    assert!((own.clip.frame_time_secs() - 0.5).abs() < 1e-12);
    let options = SceneReadOptions { animation: Some(AnimationChoice::Name("steps".into())), fps: Some(10.0) };
    let file = read_clip_with(&path, &options).unwrap();
    let clip = &file.clip;
    assert_eq!(clip.frame_count(), 11);
    let names: Vec<&str> = clip.skeleton().joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["Hips", "Leg", "Foot"], "the node above the skeleton is folded into the root");
    let poses = forward_kinematics(clip);
    let mut worst = 0f32;
    for k in 0..clip.frame_count() {
        let want = expected(k as f32 * 0.1);
        for (j, w) in want.iter().enumerate() {
            worst = worst.max(poses.frame_positions(k)[j].distance(*w));
        }
    }
    assert!(worst < 1e-5, "sampled joints are {worst} from the known positions");
    // The mesh comes out in the clip's model space: each vertex sits on the joint it is bound
    // to, so skinned with the clip's own joint transforms it follows that joint on every frame.
    let mesh = &file.meshes[0];
    assert_eq!((mesh.positions().len(), mesh.triangle_count()), (6, 2));
    let mut worst_skin = 0f32;
    for k in 0..clip.frame_count() {
        for (v, p) in mesh.positions().iter().enumerate() {
            let j = mesh.joints()[v][0] as usize;
            let id = cyclify::model::JointId(j);
            let model_from_joint = Mat4::from_rotation_translation(poses.rotation(k, id), poses.position(k, id));
            let skinned = (model_from_joint * mesh.inverse_bind()[j]).transform_point3(*p);
            worst_skin = worst_skin.max(skinned.distance(poses.frame_positions(k)[j]));
        }
    }
    assert!(worst_skin < 1e-5, "skinned vertices are {worst_skin} off their joints");
    // Animation summaries.
    assert_eq!(file.animations.len(), 2);
    assert_eq!((file.animations[1].name.as_str(), file.animations[1].joints), ("other", 1));
    assert!((file.animations[1].duration_secs - 2.0).abs() < 1e-9);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The bytes behind every accessor of a document, by accessor.
fn accessor_bytes(doc: &Value, buffers: &[Vec<u8>]) -> Vec<Vec<u8>> {
    doc["accessors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            let view = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
            let buffer = &buffers[view["buffer"].as_u64().unwrap_or(0) as usize];
            let start = view["byteOffset"].as_u64().unwrap_or(0) as usize;
            buffer[start..start + view["byteLength"].as_u64().unwrap() as usize].to_vec()
        })
        .collect()
}

/// A written file's JSON and its one buffer.
fn written(path: &Path) -> (Value, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    if bytes.starts_with(b"glTF") {
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        let bin_at = 20 + json_len;
        let bin_len = u32::from_le_bytes(bytes[bin_at..bin_at + 4].try_into().unwrap()) as usize;
        (doc, bytes[bin_at + 8..bin_at + 8 + bin_len].to_vec())
    } else {
        let doc: Value = serde_json::from_slice(&bytes).unwrap();
        let uri = doc["buffers"][0]["uri"].as_str().unwrap().replace("%20", " ");
        let bin = std::fs::read(path.with_file_name(uri)).unwrap();
        (doc, bin)
    }
}

#[test]
fn a_gltf_written_back_keeps_meshes_skins_materials_textures_and_other_animations() {
    let dir = validator::scratch("built-keep");
    let source_doc = build(&dir);
    let source_bin = std::fs::read(dir.join("built.bin")).unwrap();
    let input = read_clip(&dir.join("built.gltf")).unwrap();
    let mut outputs = Vec::new();
    for (name, replace) in [("added.glb", false), ("added.gltf", false), ("replaced.glb", true)] {
        let out = dir.join(name);
        write_clip(
            &out,
            &input.clip,
            &WriteOptions { source: Some(&input), animation_name: None, replace_animation: replace },
        )
        .unwrap();
        let (doc, bin) = written(&out);
        for key in ["meshes", "skins", "materials", "textures", "samplers", "scenes", "scene", "asset"] {
            assert_eq!(doc[key], source_doc[key], "{name}: '{key}' changed");
        }
        for (k, (a, b)) in
            source_doc["nodes"].as_array().unwrap().iter().zip(doc["nodes"].as_array().unwrap()).enumerate()
        {
            assert_eq!(a, b, "{name}: node {k} changed");
        }
        let animations = doc["animations"].as_array().unwrap();
        // A replaced animation keeps its name.
        let loop_name = if replace { "steps" } else { "steps_loop" };
        if replace {
            assert_eq!(animations.len(), 2, "{name}");
            assert_eq!(animations[0]["name"], "steps");
            assert_eq!(animations[1], source_doc["animations"][1], "{name}: the other animation changed");
        } else {
            assert_eq!(animations.len(), 3, "{name}");
            assert_eq!(animations[..2], source_doc["animations"].as_array().unwrap()[..], "{name}: animations changed");
            assert_eq!(animations[2]["name"], "steps_loop");
        }
        // Every accessor of the source holds the same bytes, and keeps its description.
        let before = accessor_bytes(&source_doc, std::slice::from_ref(&source_bin));
        let after = accessor_bytes(&doc, std::slice::from_ref(&bin));
        for (i, bytes) in before.iter().enumerate() {
            assert_eq!(doc["accessors"][i], source_doc["accessors"][i], "{name}: accessor {i} described differently");
            assert_eq!(&after[i], bytes, "{name}: accessor {i} holds other data");
        }
        // Both images are there: the embedded one as it was, the external one now embedded.
        let image_bytes = |img: &Value| {
            let view = &doc["bufferViews"][img["bufferView"].as_u64().unwrap() as usize];
            let start = view["byteOffset"].as_u64().unwrap() as usize;
            bin[start..start + view["byteLength"].as_u64().unwrap() as usize].to_vec()
        };
        assert_eq!(image_bytes(&doc["images"][0]), PNG.to_vec(), "{name}");
        assert_eq!(image_bytes(&doc["images"][1]), PNG.to_vec(), "{name}");
        assert_eq!(doc["images"][1]["name"], "external");
        // The new animation reads back as the clip it was made from.
        let again = read_clip_with(
            &out,
            &SceneReadOptions { animation: Some(AnimationChoice::Name(loop_name.into())), fps: None },
        )
        .unwrap();
        let (pa, pb) = (forward_kinematics(&again.clip), forward_kinematics(&input.clip));
        let worst = pa.positions().iter().zip(pb.positions()).map(|(a, b)| a.distance(*b)).fold(0f32, f32::max);
        assert!(worst < 1e-5, "{name}: the written animation is {worst} off the clip");
        outputs.push(out);
    }
    validator::assert_clean(&outputs);
    let _ = std::fs::remove_dir_all(&dir);
}
