//! Meshes parented to bones without a skin (a robot's rigid parts, a sword in a hand): read as
//! meshes bound with weight 1 to their joint, listed by `info` with their kind, and moving
//! exactly with their node. Known answer: each rigid box's vertices on a frame, computed here
//! from the glTF with plain math (the node TRS chain, the animation's keys), equal what
//! cyclify's skinning gives (`kinematics::skin_vertices`, the reference of the editor's
//! shader), on the fixtures `robot_rigid.glb` and `robot_noskin.glb` (tests/fixtures/README.md
//! section 3, written by a script of their own).

#[path = "support/validator.rs"]
mod validator;

use cyclify::io::read_clip;
use cyclify::kinematics::{forward_kinematics, skin_vertices, skinning_matrices};
use glam::{DMat4, DQuat, DVec3};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cyclify");

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gltf").join(rel)
}

/// A GLB's JSON and BIN chunk.
fn glb(path: &Path) -> (Value, Vec<u8>) {
    let b = std::fs::read(path).unwrap();
    let n = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    (serde_json::from_slice(&b[20..20 + n]).unwrap(), b[20 + n + 8..].to_vec())
}

/// An accessor's float values (FLOAT components, tightly packed or strided), `width` a row.
fn floats(doc: &Value, bin: &[u8], accessor: u64) -> (Vec<Vec<f64>>, usize) {
    let a = &doc["accessors"][accessor as usize];
    assert_eq!(a["componentType"], 5126);
    let width = match a["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        t => panic!("{t}"),
    };
    let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let start = v["byteOffset"].as_u64().unwrap_or(0) as usize + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    let stride = v["byteStride"].as_u64().map_or(4 * width, |s| s as usize);
    let rows = (0..a["count"].as_u64().unwrap() as usize)
        .map(|i| {
            (0..width)
                .map(|c| {
                    let at = start + i * stride + 4 * c;
                    f32::from_le_bytes(bin[at..at + 4].try_into().unwrap()) as f64
                })
                .collect()
        })
        .collect();
    (rows, width)
}

/// Every node's local transform on key `key` of the first animation (rest TRS where a path is
/// not animated).
fn locals_at_key(doc: &Value, bin: &[u8], key: usize) -> Vec<DMat4> {
    let nodes = doc["nodes"].as_array().unwrap();
    let mut trs: Vec<(DVec3, DQuat, DVec3)> = nodes
        .iter()
        .map(|n| {
            assert!(n.get("matrix").is_none(), "the fixture's nodes have TRS");
            let v = |k: &str, d: &[f64]| -> Vec<f64> {
                n.get(k).map_or(d.to_vec(), |x| x.as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect())
            };
            let (t, r, s) = (v("translation", &[0.0; 3]), v("rotation", &[0.0, 0.0, 0.0, 1.0]), v("scale", &[1.0; 3]));
            (DVec3::new(t[0], t[1], t[2]), DQuat::from_xyzw(r[0], r[1], r[2], r[3]), DVec3::new(s[0], s[1], s[2]))
        })
        .collect();
    let anim = &doc["animations"][0];
    for c in anim["channels"].as_array().unwrap() {
        let sampler = &anim["samplers"][c["sampler"].as_u64().unwrap() as usize];
        assert_eq!(sampler["interpolation"], "LINEAR");
        let (times, _) = floats(doc, bin, sampler["input"].as_u64().unwrap());
        // Keys at k / 30 s: frame `key` of a 30 fps clip is key `key`.
        assert!((times[key][0] - key as f64 / 30.0).abs() < 1e-6);
        let (values, _) = floats(doc, bin, sampler["output"].as_u64().unwrap());
        let v = &values[key];
        let node = c["target"]["node"].as_u64().unwrap() as usize;
        match c["target"]["path"].as_str().unwrap() {
            "translation" => trs[node].0 = DVec3::new(v[0], v[1], v[2]),
            "rotation" => trs[node].1 = DQuat::from_xyzw(v[0], v[1], v[2], v[3]).normalize(),
            "scale" => trs[node].2 = DVec3::new(v[0], v[1], v[2]),
            p => panic!("{p}"),
        }
    }
    trs.into_iter().map(|(t, r, s)| DMat4::from_scale_rotation_translation(s, r, t)).collect()
}

/// Every node's world transform: the TRS chain from its scene root down.
fn worlds(doc: &Value, locals: &[DMat4]) -> Vec<DMat4> {
    let nodes = doc["nodes"].as_array().unwrap();
    let mut parent = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n["children"].as_array().into_iter().flatten() {
            parent[c.as_u64().unwrap() as usize] = Some(i);
        }
    }
    (0..nodes.len())
        .map(|mut n| {
            let mut m = locals[n];
            while let Some(p) = parent[n] {
                m = locals[p] * m;
                n = p;
            }
            m
        })
        .collect()
}

/// On frames spread over the walk, each rigid mesh's vertices as cyclify skins them and as the
/// node chain puts them; the largest distance (metres).
fn worst_rigid_error(file: &str, expected_rigid: usize) -> f64 {
    let path = fixture(file);
    let (doc, bin) = glb(&path);
    let loaded = read_clip(&path).unwrap();
    let poses = forward_kinematics(&loaded.clip);
    let nodes = doc["nodes"].as_array().unwrap();
    let rigid_nodes: Vec<(usize, &Value)> =
        nodes.iter().enumerate().filter(|(_, n)| n.get("mesh").is_some() && n.get("skin").is_none()).collect();
    assert_eq!(rigid_nodes.len(), expected_rigid, "{file}");
    let mut worst: f64 = 0.0;
    for frame in [0, 17, 45, 76, 90] {
        let world = worlds(&doc, &locals_at_key(&doc, &bin, frame));
        for (index, node) in &rigid_nodes {
            let name = node["name"].as_str().unwrap();
            let mesh =
                loaded.meshes.iter().find(|m| m.name == name).unwrap_or_else(|| panic!("{file}: '{name}' not read"));
            assert!(mesh.rigid_joint().is_some(), "{file}: '{name}' is not marked rigid");
            let ours = skin_vertices(mesh, &skinning_matrices(mesh, &poses, frame));
            let primitive = &doc["meshes"][node["mesh"].as_u64().unwrap() as usize]["primitives"][0];
            let (local, _) = floats(&doc, &bin, primitive["attributes"]["POSITION"].as_u64().unwrap());
            assert_eq!(ours.len(), local.len(), "{file}: '{name}'");
            for (p, q) in local.iter().zip(&ours) {
                let expected = world[*index].transform_point3(DVec3::new(p[0], p[1], p[2]));
                worst = worst.max(expected.distance(q.as_dvec3()));
            }
        }
    }
    worst
}

#[test]
fn rigid_boxes_move_exactly_with_their_nodes() {
    for (file, rigid) in [("robot_rigid.glb", 4), ("robot_noskin.glb", 15)] {
        let worst = worst_rigid_error(file, rigid);
        println!("{file}: {rigid} rigid meshes, largest vertex error {worst:.2e} m");
        assert!(worst < 1e-5, "{file}: a rigid vertex is {worst} m from where its node puts it");
    }
}

#[test]
fn info_lists_every_mesh_with_its_kind() {
    let run = |file: &str| {
        let o = Command::new(BIN).arg("info").arg(fixture(file)).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let rigid = run("robot_rigid.glb");
    for line in [
        "mesh 'Body': skinned, 264 vertices, 132 triangles",
        "mesh 'LeftForeArmBox': rigid under 'LeftForeArm', 24 vertices, 12 triangles",
        "mesh 'RightForeArmBox': rigid under 'RightForeArm', 24 vertices, 12 triangles",
        "mesh 'Sword': rigid under 'RightHand', 24 vertices, 12 triangles",
        "mesh 'Visor': rigid under 'Head', 24 vertices, 12 triangles",
    ] {
        assert!(rigid.contains(line), "no line '{line}' in:\n{rigid}");
    }
    let noskin = run("robot_noskin.glb");
    assert_eq!(noskin.matches(": rigid under '").count(), 15, "{noskin}");
    assert!(noskin.contains("mesh 'LeftThigh': rigid under 'LeftUpLeg', 24 vertices"), "{noskin}");
    let two = run("two_skins.glb");
    assert!(
        two.contains("mesh 'LowerBody': skinned, 168 vertices")
            && two.contains("mesh 'UpperBody': skinned, 144 vertices"),
        "{two}"
    );
}

#[test]
fn rigid_meshes_are_kept_in_the_output() {
    let dir = validator::scratch("rigid-meshes");
    let mut written = Vec::new();
    for file in ["robot_rigid.glb", "robot_noskin.glb", "two_skins.glb"] {
        let (source, _) = glb(&fixture(file));
        // Written back into the source's document: its nodes and meshes as they were.
        let back = dir.join(format!("back_{file}"));
        let o = Command::new(BIN).arg("loop").arg(fixture(file)).arg("-o").arg(&back).output().unwrap();
        assert!(matches!(o.status.code(), Some(0 | 3)), "{file}: {}", String::from_utf8_lossy(&o.stderr));
        let (doc, _) = glb(&back);
        for key in ["nodes", "meshes", "skins", "materials", "scenes"] {
            assert_eq!(doc[key], source[key], "{file}: {key} changed in the write-back");
        }
        written.push((back, Some(fixture(file))));
    }
    validator::assert_clean_from(&written);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The largest distance from a point of `a` to the nearest point of `b`, and back.
fn hausdorff(a: &[DVec3], b: &[DVec3]) -> f64 {
    let one_way = |a: &[DVec3], b: &[DVec3]| {
        a.iter().map(|p| b.iter().map(|q| p.distance(*q)).fold(f64::INFINITY, f64::min)).fold(0.0, f64::max)
    };
    one_way(a, b).max(one_way(b, a))
}

#[test]
fn rigid_parts_of_an_fbx_move_with_their_bones() {
    // The robot as Blender's FBX exporter writes it (tests/fixtures/README.md section 5): the
    // forearm boxes, the sword and the visor are meshes under bones with no skin deformer.
    let fbx = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/robot_rigid.fbx");
    let loaded = read_clip(&fbx).unwrap();
    assert_eq!(loaded.clip.frame_count(), 91);
    let poses = forward_kinematics(&loaded.clip);
    let (doc, bin) = glb(&fixture("robot_rigid.glb"));
    let nodes = doc["nodes"].as_array().unwrap();
    let mut worst: f64 = 0.0;
    for frame in [0, 17, 45, 76, 90] {
        let world = worlds(&doc, &locals_at_key(&doc, &bin, frame));
        for (index, node) in
            nodes.iter().enumerate().filter(|(_, n)| n.get("mesh").is_some() && n.get("skin").is_none())
        {
            let name = node["name"].as_str().unwrap();
            let mesh = loaded.meshes.iter().find(|m| m.name == name).unwrap_or_else(|| panic!("'{name}' not read"));
            assert!(mesh.rigid_joint().is_some(), "'{name}' is not marked rigid");
            let ours: Vec<DVec3> =
                skin_vertices(mesh, &skinning_matrices(mesh, &poses, frame)).iter().map(|v| v.as_dvec3()).collect();
            let primitive = &doc["meshes"][node["mesh"].as_u64().unwrap() as usize]["primitives"][0];
            let (local, _) = floats(&doc, &bin, primitive["attributes"]["POSITION"].as_u64().unwrap());
            let expected: Vec<DVec3> =
                local.iter().map(|p| world[index].transform_point3(DVec3::new(p[0], p[1], p[2]))).collect();
            worst = worst.max(hausdorff(&ours, &expected));
        }
    }
    println!("robot_rigid.fbx: rigid box corners within {worst:.2e} m of the glTF's node chain");
    assert!(worst < 1e-5, "a rigid FBX part is {worst} m from where its bone puts it");
    // Kept in the GLB written from it.
    let dir = validator::scratch("rigid-fbx");
    let out = dir.join("robot_rigid_from_fbx.glb");
    let o = Command::new(BIN).arg("convert").arg(&fbx).arg("-o").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (written, _) = glb(&out);
    let mut names: Vec<&str> =
        written["meshes"].as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap()).collect();
    names.sort_unstable();
    assert_eq!(names, ["Body", "LeftForeArmBox", "RightForeArmBox", "Sword", "Visor"]);
    // And with a root joint added above the skeleton (the meshes bound one joint on).
    let motion = dir.join("robot_rigid_from_fbx_root_motion.glb");
    let o = Command::new(BIN).arg("loop").arg(&fbx).arg("-o").arg(&motion).args(["--root", "motion"]).output().unwrap();
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(glb(&motion).0["meshes"].as_array().map(Vec::len), Some(5));
    validator::assert_clean(&[out, motion]);
    let _ = std::fs::remove_dir_all(&dir);
}
