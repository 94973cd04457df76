//! One test per kind of malformed glTF or GLB: each is an error that names the file and what
//! is wrong, never a panic; and a property test that no mutation of a good file panics.

#[path = "support/validator.rs"]
mod validator;

use base64::Engine as _;
use cyclify::formats::{SceneReadOptions, read_gltf};
use cyclify::io::read_clip;
use proptest::prelude::*;
use serde_json::{Value, json};
use std::path::PathBuf;

/// The binary data of the small good file: key times, Hips translations, Leg rotations.
fn good_bin() -> Vec<u8> {
    let floats: Vec<f32> = [
        vec![0.0, 0.5, 1.0],
        vec![0.0, 1.0, 0.0, 0.0, 1.0, 0.2, 0.0, 1.0, 0.4],
        vec![0.0, 0.0, 0.0, 1.0, 0.258_819, 0.0, 0.0, 0.965_925_8, 0.5, 0.0, 0.0, 0.866_025_4],
    ]
    .concat();
    floats.iter().flat_map(|f| f.to_le_bytes()).collect()
}

/// A small good document: Hips > Leg, animated, its buffer in a data URI.
fn good() -> Value {
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(good_bin())
    );
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "Hips", "translation": [0.0, 1.0, 0.0], "children": [1]}, {"name": "Leg", "translation": [0.0, -0.5, 0.0]}],
        "animations": [{"name": "walk",
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}, {"sampler": 1, "target": {"node": 1, "path": "rotation"}}],
            "samplers": [{"input": 0, "output": 1}, {"input": 0, "output": 2}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "SCALAR", "min": [0.0], "max": [1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC4"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 12},
            {"buffer": 0, "byteOffset": 12, "byteLength": 36},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48}
        ],
        "buffers": [{"byteLength": 96, "uri": uri}]
    })
}

/// A GLB container around `doc` (its buffer 0 made the BIN chunk) and `bin`.
fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut doc = doc.clone();
    if let Some(b) = doc["buffers"][0].as_object_mut() {
        b.remove("uri");
    }
    let mut j = serde_json::to_vec(&doc).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = b"glTF".to_vec();
    for v in [2u32, total as u32, j.len() as u32] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}

struct Case {
    dir: PathBuf,
}

impl Case {
    fn new(name: &str) -> Case {
        Case { dir: validator::scratch(&format!("gltf-errors-{name}")) }
    }

    /// Writes the file, reads it, and returns the error message (which must name the file).
    fn error(&self, name: &str, bytes: &[u8]) -> String {
        let path = self.dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let message = match read_clip(&path) {
            Ok(_) => panic!("{name}: read without an error"),
            Err(e) => e.to_string(),
        };
        assert!(message.contains(&path.display().to_string()), "{name}: the error does not name the file: {message}");
        message
    }

    fn json_error(&self, doc: &Value) -> String {
        self.error("case.gltf", &serde_json::to_vec(doc).unwrap())
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn expect(message: &str, words: &[&str]) {
    for w in words {
        assert!(message.contains(w), "expected '{w}' in: {message}");
    }
}

#[test]
fn the_good_files_read() {
    let c = Case::new("good");
    let path = c.dir.join("good.gltf");
    std::fs::write(&path, serde_json::to_vec(&good()).unwrap()).unwrap();
    let file = read_clip(&path).unwrap();
    assert_eq!((file.clip.frame_count(), file.clip.skeleton().len()), (3, 2));
    let path = c.dir.join("good.glb");
    std::fs::write(&path, glb(&good(), &good_bin())).unwrap();
    assert_eq!(read_clip(&path).unwrap().clip.frame_count(), 3);
}

#[test]
fn empty_glb() {
    expect(&Case::new("empty").error("empty.glb", b""), &["the file is empty"]);
}

#[test]
fn glb_that_is_something_else() {
    expect(&Case::new("png").error("image.glb", b"\x89PNG\r\n\x1a\n0000"), &["no 'glTF' magic"]);
}

#[test]
fn glb_header_cut_short() {
    let bytes = glb(&good(), &good_bin());
    expect(&Case::new("header").error("cut.glb", &bytes[..8]), &["truncated", "8 bytes"]);
}

#[test]
fn truncated_glb() {
    let bytes = glb(&good(), &good_bin());
    let m = Case::new("truncated").error("half.glb", &bytes[..bytes.len() / 2]);
    expect(&m, &["truncated", "declares"]);
}

#[test]
fn glb_version_1() {
    let mut bytes = glb(&good(), &good_bin());
    bytes[4] = 1;
    expect(&Case::new("version").error("v1.glb", &bytes), &["version 1"]);
}

#[test]
fn glb_chunk_longer_than_the_file() {
    let mut bytes = glb(&good(), &good_bin());
    let at = bytes.len() - 96 - 8;
    bytes[at..at + 4].copy_from_slice(&10_000u32.to_le_bytes());
    expect(&Case::new("chunk").error("chunk.glb", &bytes), &["truncated", "10000 bytes"]);
}

#[test]
fn glb_json_chunk_not_json() {
    let mut bytes = glb(&good(), &good_bin());
    bytes[20] = b'#';
    expect(&Case::new("glbjson").error("json.glb", &bytes), &["JSON chunk is not valid JSON"]);
}

#[test]
fn glb_bin_chunk_shorter_than_its_buffer() {
    let mut doc = good();
    doc["buffers"][0]["byteLength"] = json!(200);
    expect(
        &Case::new("shortbin").error("short.glb", &glb(&doc, &good_bin())),
        &["buffer 0", "declares 200 bytes", "truncated"],
    );
}

#[test]
fn gltf_that_is_not_json() {
    expect(&Case::new("notjson").error("text.gltf", b"{ this is not json"), &["not JSON"]);
}

#[test]
fn json_that_is_not_gltf() {
    expect(&Case::new("notgltf").json_error(&json!({"hello": 1})), &["no 'asset'"]);
}

#[test]
fn gltf_version_1() {
    let mut doc = good();
    doc["asset"]["version"] = json!("1.0");
    expect(&Case::new("v1").json_error(&doc), &["asset version '1.0'"]);
}

#[test]
fn no_animation() {
    let mut doc = good();
    doc.as_object_mut().unwrap().remove("animations");
    expect(&Case::new("noanim").json_error(&doc), &["no animation"]);
}

#[test]
fn animation_that_targets_no_skin_joint() {
    let mut doc = good();
    doc["nodes"].as_array_mut().unwrap().push(json!({"name": "Prop", "translation": [2.0, 0.0, 0.0]}));
    doc["scenes"][0]["nodes"] = json!([0, 2]);
    doc["skins"] = json!([{"joints": [0, 1]}]);
    doc["animations"][0]["channels"] = json!([{"sampler": 0, "target": {"node": 2, "path": "translation"}}]);
    doc["animations"][0]["samplers"] = json!([{"input": 0, "output": 1}]);
    expect(&Case::new("noskin").json_error(&doc), &["animation 0 ('walk')", "none of the skin's joints"]);
}

#[test]
fn missing_bin() {
    let mut doc = good();
    doc["buffers"][0]["uri"] = json!("missing.bin");
    expect(&Case::new("nobin").json_error(&doc), &["buffer 0", "missing.bin"]);
}

#[test]
fn uri_that_is_not_a_file_beside_the_gltf() {
    let mut doc = good();
    doc["buffers"][0]["uri"] = json!("https://example.com/walk.bin");
    expect(
        &Case::new("remote").json_error(&doc),
        &["buffer 0", "names the scheme 'https:'", "inside the glTF's folder"],
    );
}

#[test]
fn bad_base64() {
    let mut doc = good();
    doc["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@@");
    expect(&Case::new("base64").json_error(&doc), &["buffer 0", "base64"]);
}

#[test]
fn buffer_view_past_its_buffer() {
    let mut doc = good();
    doc["bufferViews"][2]["byteLength"] = json!(480);
    expect(&Case::new("view").json_error(&doc), &["buffer view 2", "past the end of buffer 0"]);
}

#[test]
fn accessor_past_its_buffer_view() {
    let mut doc = good();
    doc["accessors"][1]["count"] = json!(30);
    expect(&Case::new("accessor").json_error(&doc), &["accessor 1", "needs 360 bytes of buffer view 1"]);
}

#[test]
fn index_to_nothing() {
    let mut doc = good();
    doc["animations"][0]["samplers"][0]["output"] = json!(99);
    expect(
        &Case::new("index").json_error(&doc),
        &["invalid glTF", "animations[0].samplers[0].output", "out of bounds"],
    );
}

#[test]
fn key_times_that_do_not_increase() {
    let mut doc = good();
    let mut bin = good_bin();
    bin[4..8].copy_from_slice(&2.0f32.to_le_bytes());
    doc["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    ));
    doc["accessors"][0]["max"] = json!([2.0]);
    expect(&Case::new("times").json_error(&doc), &["animation 0", "key times do not increase at key 2"]);
}

#[test]
fn output_count_that_does_not_match_the_keys() {
    let mut doc = good();
    doc["accessors"][1]["count"] = json!(2);
    expect(&Case::new("outputs").json_error(&doc), &["channel 0 has 3 keys but 2 output values"]);
}

#[test]
fn value_that_is_not_finite() {
    let mut doc = good();
    let mut bin = good_bin();
    bin[16..20].copy_from_slice(&f32::NAN.to_le_bytes());
    doc["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    ));
    expect(&Case::new("nan").json_error(&doc), &["channel 0", "not finite"]);
}

#[test]
fn node_with_two_parents() {
    let mut doc = good();
    doc["nodes"].as_array_mut().unwrap().push(json!({"name": "Other", "children": [1]}));
    expect(&Case::new("parents").json_error(&doc), &["node 1 has more than one parent"]);
}

#[test]
fn rotation_animated_with_three_components() {
    let mut doc = good();
    doc["animations"][0]["samplers"][1]["output"] = json!(1);
    expect(&Case::new("width").json_error(&doc), &["channel 1 animates rotation with 3-component values"]);
}

#[test]
fn unknown_animation_lists_the_ones_there_are() {
    let path = validator::scratch("gltf-errors-choice").join("good.gltf");
    std::fs::write(&path, serde_json::to_vec(&good()).unwrap()).unwrap();
    let options =
        SceneReadOptions { animation: Some(cyclify::formats::AnimationChoice::Name("run".into())), fps: None };
    let m = cyclify::io::read_clip_with(&path, &options).unwrap_err().to_string();
    expect(&m, &["no animation named 'run'", "0 'walk'"]);
    let _ = std::fs::remove_dir_all(path.parent().unwrap());
}

/// A Blender-exported file of the shared clips, if they are there.
fn fixture() -> Vec<u8> {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/clips/gltf/bandai-dataset-2_walk_normal_001.glb");
    std::fs::read(&path).unwrap_or_else(|e| panic!("this test needs the shared clips ({}): {e}", path.display()))
}

fn mutate(bytes: &[u8], edits: &[(usize, u8)], cut: Option<usize>) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for &(at, v) in edits {
        if !out.is_empty() {
            let i = at % out.len();
            out[i] = v;
        }
    }
    if let Some(c) = cut {
        out.truncate(c % (out.len() + 1));
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Mutated GLB and glTF files read or fail, never panic.
    #[test]
    fn no_mutation_panics(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8), cut in proptest::option::of(any::<usize>())) {
        let glb_bytes = glb(&good(), &good_bin());
        let json_bytes = serde_json::to_vec(&good()).unwrap();
        for bytes in [mutate(&glb_bytes, &edits, cut), mutate(&json_bytes, &edits, cut)] {
            let _ = read_gltf(&bytes, &SceneReadOptions::default(), &mut |_| Err("no files".into()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Mutations of a real exported GLB (bytes in its JSON or its data, or cut short) read or
    /// fail, never panic.
    #[test]
    fn no_mutation_of_a_real_file_panics(edits in proptest::collection::vec((0usize..4000, any::<u8>()), 1..6), far in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6), cut in proptest::option::of(any::<usize>())) {
        let bytes = fixture();
        let mut all = edits;
        all.extend(far);
        let _ = read_gltf(&mutate(&bytes, &all, cut), &SceneReadOptions::default(), &mut |_| Err("no files".into()));
    }
}

/// Every leaf of a JSON document, by its pointer.
fn leaves(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => m.iter().for_each(|(k, x)| leaves(x, format!("{at}/{k}"), out)),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| leaves(x, format!("{at}/{i}"), out)),
        _ => out.push(at),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Documents with indices, counts, offsets and names replaced by odd values (out of range,
    /// negative, huge, of the wrong type) read or fail, never panic.
    #[test]
    fn no_odd_value_panics(picks in proptest::collection::vec((any::<usize>(), 0usize..9), 1..4)) {
        let mut doc = good();
        let mut paths = Vec::new();
        leaves(&doc, String::new(), &mut paths);
        let odd = [json!(0), json!(1), json!(2), json!(3), json!(-1), json!(99), json!(4_294_967_295u64), json!("x"), json!(null)];
        for (at, value) in picks {
            let path = &paths[at % paths.len()];
            if let Some(slot) = doc.pointer_mut(path) {
                *slot = odd[value].clone();
            }
        }
        for bytes in [serde_json::to_vec(&doc).unwrap(), glb(&doc, &good_bin())] {
            let _ = read_gltf(&bytes, &SceneReadOptions::default(), &mut |_| Err("no files".into()));
        }
    }
}

/// The good document with a skin, a skinned triangle and a sparse accessor, for the odd-value
/// property below.
fn rich() -> (Value, Vec<u8>) {
    let mut bin = good_bin();
    let base = bin.len();
    let identity: Vec<f32> = glam::Mat4::IDENTITY
        .to_cols_array()
        .iter()
        .chain(glam::Mat4::IDENTITY.to_cols_array().iter())
        .copied()
        .collect();
    let floats = |v: &[f32]| v.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>();
    bin.extend(floats(&identity)); // 128 bytes of inverse bind matrices
    bin.extend(floats(&[0.0, 1.0, 0.0, 0.0, 0.5, 0.0, 0.1, 1.0, 0.0])); // 36 bytes of positions
    bin.extend([0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]); // 12 bytes of joints
    bin.extend(floats(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0])); // 48 bytes of weights
    bin.extend([0, 0, 1, 0, 2, 0, 0, 0]); // indices, padded
    bin.extend([1, 0, 0, 0]); // a sparse index
    bin.extend(floats(&[0.0, 2.0, 0.0])); // its value
    let mut doc = good();
    let views = [
        (base, 128),
        (base + 128, 36),
        (base + 164, 12),
        (base + 176, 48),
        (base + 224, 6),
        (base + 232, 4),
        (base + 236, 12),
    ];
    for (offset, length) in views {
        doc["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": length}));
    }
    let accessors = [
        json!({"bufferView": 3, "componentType": 5126, "count": 2, "type": "MAT4"}),
        json!({"bufferView": 4, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [0.1, 1.0, 0.0],
               "sparse": {"count": 1, "indices": {"bufferView": 8, "componentType": 5125}, "values": {"bufferView": 9}}}),
        json!({"bufferView": 5, "componentType": 5121, "count": 3, "type": "VEC4"}),
        json!({"bufferView": 6, "componentType": 5126, "count": 3, "type": "VEC4"}),
        json!({"bufferView": 7, "componentType": 5123, "count": 3, "type": "SCALAR"}),
    ];
    doc["accessors"].as_array_mut().unwrap().extend(accessors);
    doc["skins"] = json!([{"joints": [0, 1], "inverseBindMatrices": 3, "skeleton": 0}]);
    doc["meshes"] =
        json!([{"primitives": [{"attributes": {"POSITION": 4, "JOINTS_0": 5, "WEIGHTS_0": 6}, "indices": 7}]}]);
    doc["nodes"].as_array_mut().unwrap().push(json!({"name": "Body", "mesh": 0, "skin": 0}));
    doc["scenes"][0]["nodes"] = json!([0, 2]);
    doc["buffers"][0] = json!({"byteLength": bin.len()});
    (doc, bin)
}

#[test]
fn the_rich_file_reads() {
    let (doc, bin) = rich();
    let file = read_gltf(&glb(&doc, &bin), &SceneReadOptions::default(), &mut |_| Err("no files".into())).unwrap();
    assert_eq!(file.meshes.len(), 1);
    assert_eq!(file.meshes[0].positions()[1], glam::Vec3::new(0.0, 2.0, 0.0), "the sparse value replaces vertex 1");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    /// The same for a document with a skin, a mesh and a sparse accessor, as GLB.
    #[test]
    fn no_odd_value_in_a_skinned_file_panics(picks in proptest::collection::vec((any::<usize>(), 0usize..9), 1..4)) {
        let (mut doc, bin) = rich();
        let mut paths = Vec::new();
        leaves(&doc, String::new(), &mut paths);
        let odd = [json!(0), json!(1), json!(2), json!(5), json!(-1), json!(99), json!(4_294_967_295u64), json!("x"), json!(null)];
        for (at, value) in picks {
            let path = &paths[at % paths.len()];
            if let Some(slot) = doc.pointer_mut(path) {
                *slot = odd[value].clone();
            }
        }
        let _ = read_gltf(&glb(&doc, &bin), &SceneReadOptions::default(), &mut |_| Err("no files".into()));
    }
}
