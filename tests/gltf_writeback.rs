//! A glTF looped is its source document written back unchanged but for the loop: every
//! member but `animations`, `accessors`, `bufferViews` and `buffers` is the source's text,
//! number for number (nodes, scenes and their roots, meshes, skins, materials, textures,
//! images, extensions, extras); those four keep every original entry (the views pointing into
//! the one merged buffer) and gain the loop's; `--replace-animation` keeps the animation's
//! name and index. On every shared glTF, the committed fixtures with rigid parts and several
//! skins, and a document built here; each output has no validator issue its source lacks.

mod common;
#[path = "support/validator.rs"]
mod validator;

use serde_json::value::RawValue;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cyclify");

/// The JSON of a `.gltf` or a `.glb`.
fn json_text(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap();
    if bytes.starts_with(b"glTF") {
        String::from_utf8(cyclify::formats::split_glb_json(&bytes).unwrap().to_vec()).unwrap()
    } else {
        String::from_utf8(bytes).unwrap()
    }
}

/// Top-level members as their text.
fn members(path: &Path) -> BTreeMap<String, Box<RawValue>> {
    serde_json::from_str(&json_text(path)).unwrap()
}

fn entries(m: &BTreeMap<String, Box<RawValue>>, key: &str) -> Vec<Box<RawValue>> {
    m.get(key).map(|v| serde_json::from_str(v.get()).unwrap()).unwrap_or_default()
}

/// Checks `out` against `source` as the module says; `replaced` when the loop replaced the
/// animation it was read from (its index).
fn check(source: &Path, out: &Path, replaced: Option<usize>) {
    let (s, o) = (members(source), members(out));
    let label = format!("{} -> {}", source.display(), out.display());
    for (key, value) in &s {
        if ["animations", "accessors", "bufferViews", "buffers"].contains(&key.as_str()) {
            continue;
        }
        let written = o.get(key).unwrap_or_else(|| panic!("{label}: '{key}' is gone"));
        assert_eq!(written.get(), value.get(), "{label}: '{key}' changed");
    }
    for key in o.keys() {
        assert!(
            s.contains_key(key) || ["accessors", "bufferViews", "buffers", "animations"].contains(&key.as_str()),
            "{label}: '{key}' was added"
        );
    }
    // Accessors: every original one, as it was, then the loop's.
    let (sa, oa) = (entries(&s, "accessors"), entries(&o, "accessors"));
    assert!(oa.len() > sa.len(), "{label}: no accessor added");
    for (k, (a, b)) in sa.iter().zip(&oa).enumerate() {
        assert_eq!(a.get(), b.get(), "{label}: accessor {k} changed");
    }
    // Buffer views: every original one, its data at a new place in the one buffer.
    let (sv, ov) = (entries(&s, "bufferViews"), entries(&o, "bufferViews"));
    assert!(ov.len() >= sv.len());
    for (k, (a, b)) in sv.iter().zip(&ov).enumerate() {
        let (mut a, mut b): (Value, Value) =
            (serde_json::from_str(a.get()).unwrap(), serde_json::from_str(b.get()).unwrap());
        for v in [&mut a, &mut b] {
            let o = v.as_object_mut().unwrap();
            o.remove("buffer");
            o.remove("byteOffset");
        }
        assert_eq!(a, b, "{label}: buffer view {k} changed");
    }
    // Animations: every original one kept, the loop added (or in the place of the one replaced,
    // under its name).
    let (sn, on) = (entries(&s, "animations"), entries(&o, "animations"));
    let name = |r: &RawValue| serde_json::from_str::<Value>(r.get()).unwrap()["name"].clone();
    match replaced {
        None => {
            assert_eq!(on.len(), sn.len() + 1, "{label}");
            for (k, (a, b)) in sn.iter().zip(&on).enumerate() {
                assert_eq!(a.get(), b.get(), "{label}: animation {k} changed");
            }
        }
        Some(i) => {
            assert_eq!(on.len(), sn.len(), "{label}");
            for (k, (a, b)) in sn.iter().zip(&on).enumerate() {
                if k == i {
                    assert_eq!(name(a), name(b), "{label}: the replaced animation's name");
                } else {
                    assert_eq!(a.get(), b.get(), "{label}: animation {k} changed");
                }
            }
        }
    }
}

fn run(args: &[&std::ffi::OsStr]) {
    let o = Command::new(BIN).args(args).output().unwrap();
    // 0: the loop meets the whole bar; 3: written, missing it (these files need not loop well).
    assert!(matches!(o.status.code(), Some(0) | Some(3)), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

/// A walking character built here: a skeleton with a skinned body (one skin), a second mesh
/// skinned to the legs only (another skin), a rigid box under each hand and a prop under the
/// right hand's box, extras on nodes and the document, numbers written with many digits.
fn built(dir: &Path) -> PathBuf {
    let clip = common::Walker { frames: 99, ..Default::default() }.clip();
    let layout = cyclify::formats::GltfLayout::Separate { bin_uri: "built.bin".into() };
    let bytes = cyclify::formats::write_gltf_new(&clip, &[], 1.0, "walk", &layout);
    let mut doc: Value = serde_json::from_slice(&bytes.main).unwrap();
    let mut bin = bytes.bin.unwrap();
    let n_nodes = doc["nodes"].as_array().unwrap().len();
    // A cube's positions and indices, appended to the buffer.
    let at = bin.len();
    let cube: Vec<f32> = [
        [-1.0, -1.0, -1.0],
        [1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0],
    ]
    .iter()
    .flatten()
    .map(|v| v * 0.05)
    .collect();
    for v in &cube {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    let idx_at = bin.len();
    let idx: [u16; 36] =
        [0, 1, 2, 0, 2, 3, 4, 6, 5, 4, 7, 6, 0, 4, 5, 0, 5, 1, 1, 5, 6, 1, 6, 2, 2, 6, 7, 2, 7, 3, 3, 7, 4, 3, 4, 0];
    for i in idx {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let joints_at = bin.len();
    for k in 0..8u16 {
        for j in [if k < 4 { 1 } else { 5 }, 0, 0, 0] {
            bin.extend_from_slice(&(j as u16).to_le_bytes());
        }
    }
    let weights_at = bin.len();
    for _ in 0..8 {
        for w in [1.0f32, 0.0, 0.0, 0.0] {
            bin.extend_from_slice(&w.to_le_bytes());
        }
    }
    let ibm_at = bin.len();
    for _ in 0..9 {
        for v in [1.0f32, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    let views = doc["bufferViews"].as_array_mut().unwrap();
    let v0 = views.len();
    views.push(json!({"buffer": 0, "byteOffset": at, "byteLength": 96, "target": 34962}));
    views.push(json!({"buffer": 0, "byteOffset": idx_at, "byteLength": 72, "target": 34963}));
    views.push(json!({"buffer": 0, "byteOffset": joints_at, "byteLength": 64, "target": 34962}));
    views.push(json!({"buffer": 0, "byteOffset": weights_at, "byteLength": 128, "target": 34962}));
    views.push(json!({"buffer": 0, "byteOffset": ibm_at, "byteLength": 576}));
    let accessors = doc["accessors"].as_array_mut().unwrap();
    let a0 = accessors.len();
    accessors.push(json!({"bufferView": v0, "componentType": 5126, "count": 8, "type": "VEC3", "min": [-0.05, -0.05, -0.05], "max": [0.05, 0.05, 0.05]}));
    accessors.push(json!({"bufferView": v0 + 1, "componentType": 5123, "count": 36, "type": "SCALAR"}));
    accessors.push(json!({"bufferView": v0 + 2, "componentType": 5123, "count": 8, "type": "VEC4"}));
    accessors.push(json!({"bufferView": v0 + 3, "componentType": 5126, "count": 8, "type": "VEC4"}));
    accessors.push(json!({"bufferView": v0 + 4, "componentType": 5126, "count": 9, "type": "MAT4"}));
    let prim = |skinned: bool| {
        let mut a = json!({"POSITION": a0});
        if skinned {
            a["JOINTS_0"] = json!(a0 + 2);
            a["WEIGHTS_0"] = json!(a0 + 3);
        }
        json!({"primitives": [{"attributes": a, "indices": a0 + 1, "material": 0}]})
    };
    doc["meshes"] = json!([prim(true), prim(true), prim(false), prim(false)]);
    doc["materials"] = json!([{"name": "skin", "pbrMetallicRoughness": {"baseColorFactor": [0.800000011920929, 0.5, 0.25, 1.0]}, "extras": {"note": "kept"}}]);
    doc["skins"] = json!([
        {"joints": (0..9).collect::<Vec<_>>(), "inverseBindMatrices": a0 + 4, "name": "body"},
        {"joints": [1, 2, 3, 4, 5, 6, 7, 8, 0], "inverseBindMatrices": a0 + 4, "name": "legs"}
    ]);
    let nodes = doc["nodes"].as_array_mut().unwrap();
    nodes.push(json!({"name": "Body", "mesh": 0, "skin": 0}));
    nodes.push(json!({"name": "Legs", "mesh": 1, "skin": 1, "extras": {"lod": 0}}));
    nodes.push(json!({"name": "LeftBox", "mesh": 2, "translation": [0.0, -0.123456789012345, 0.0]}));
    nodes.push(json!({"name": "RightBox", "mesh": 2, "children": [n_nodes + 4], "rotation": [0.0, 0.0, 0.6, 0.8]}));
    nodes.push(json!({"name": "Prop", "mesh": 3, "scale": [0.5, 2.0, 0.5]}));
    // The boxes hang under the feet (the walker has no hands).
    for (foot, child) in [(3, n_nodes + 2), (7, n_nodes + 3)] {
        let mut children: Vec<Value> = nodes[foot]["children"].as_array().cloned().unwrap_or_default();
        children.push(json!(child));
        nodes[foot]["children"] = json!(children);
    }
    doc["scenes"][0]["nodes"] = json!([0, n_nodes, n_nodes + 1]);
    doc["extras"] = json!({"author": "a test", "version": 3});
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    std::fs::write(dir.join("built.bin"), &bin).unwrap();
    let path = dir.join("built.gltf");
    std::fs::write(&path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    path
}

#[test]
fn looped_gltf_is_the_source_unchanged_but_for_the_loop() {
    let clips = common::shared_clips();
    let dir = validator::scratch("writeback");
    let mut sources: Vec<PathBuf> = std::fs::read_dir(clips.join("gltf"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "glb" || e == "gltf"))
        .collect();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gltf");
    for f in ["robot_rigid.glb", "robot_noskin.glb", "two_skins.glb", "root_motion.glb"] {
        sources.push(fixtures.join(f));
    }
    sources.push(built(&dir));
    sources.sort();
    let mut pairs = Vec::new();
    for source in &sources {
        let stem = source.file_stem().unwrap().to_string_lossy().into_owned();
        for (ext, replace) in [("glb", false), ("gltf", false), ("glb", true)] {
            let out = dir.join(format!("{stem}.{}.{ext}", if replace { "replaced" } else { "loop" }));
            let mut args = vec![std::ffi::OsStr::new("loop"), source.as_os_str(), "-o".as_ref(), out.as_os_str()];
            if replace {
                args.push("--replace-animation".as_ref());
            }
            run(&args);
            check(source, &out, replace.then_some(0));
            pairs.push((out, source.clone()));
        }
    }
    validator::assert_clean_beside(&pairs);
    let _ = std::fs::remove_dir_all(&dir);
}
