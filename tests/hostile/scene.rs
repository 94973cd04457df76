//! The scene-file classes of the hostile corpus: glTF, GLB and FBX files and output paths made
//! here, one class per safety rule (files a glTF refers to, inputs as outputs, memory, depth,
//! values that are not finite or far too large, text that reaches a terminal).
//!
//! Every glTF file of a case lies two folders below [`CANARY`]'s file, and every run's outputs
//! are searched for its bytes afterwards.

use super::{Case, Expect, os};
use serde_json::{Value, json};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// A file no glTF may read: it lies two folders above every case's glTF.
pub const CANARY: &[u8] = b"CANARY-5e1f0c7a-d2b4: bytes from outside every glTF's folder";

/// Its name, in the scratch folder's root.
pub const CANARY_NAME: &str = "CANARY-secret.txt";

/// The address-space cap the memory cases run under (2 GiB).
const ADDRESS_SPACE: &str = "--as=2147483648";

/// The walker as a glTF document with its buffer named `walk.bin`, and the buffer.
pub fn walker_document(frames: usize) -> (Value, Vec<u8>) {
    let clip = crate::common::Walker { frames, ..Default::default() }.clip();
    let layout = cyclify::formats::GltfLayout::Separate { bin_uri: "walk.bin".into() };
    let bytes = cyclify::formats::write_gltf_new(&clip, &[], 1.0, "walk", &layout);
    (serde_json::from_slice(&bytes.main).unwrap(), bytes.bin.unwrap())
}

/// A GLB of `doc` with `bin` as its BIN chunk (the first buffer's URI dropped).
pub fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut doc = doc.clone();
    if let Some(b) = doc["buffers"][0].as_object_mut() {
        b.remove("uri");
        b.insert("byteLength".into(), json!(bin.len()));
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

/// The accessor an animation sampler's input (key times) or output reads.
fn sampler_accessor(doc: &Value, sampler: usize, key: &str) -> usize {
    doc["animations"][0]["samplers"][sampler][key].as_u64().unwrap() as usize
}

/// Byte range of an accessor in the one buffer.
fn accessor_bytes(doc: &Value, accessor: usize) -> std::ops::Range<usize> {
    let a = &doc["accessors"][accessor];
    let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let start = v["byteOffset"].as_u64().unwrap_or(0) as usize + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    start..start + v["byteLength"].as_u64().unwrap() as usize
}

/// Writes `value` into every `f32` of an accessor that `pick(k)` chooses.
fn set_floats(doc: &Value, bin: &mut [u8], accessor: usize, pick: impl Fn(usize) -> bool, value: f32) {
    let range = accessor_bytes(doc, accessor);
    for (k, chunk) in bin[range].chunks_exact_mut(4).enumerate() {
        if pick(k) {
            chunk.copy_from_slice(&value.to_le_bytes());
        }
    }
}

/// The case folders and what they hold.
pub struct Scene {
    pub root: PathBuf,
    pub cases: Vec<Case>,
    next: usize,
}

/// Which runs a file gets.
#[derive(Clone, Copy, PartialEq)]
enum Runs {
    /// `info`, `convert` to GLB and `loop` to GLB.
    All,
    /// `info` only.
    Info,
}

impl Scene {
    /// A new folder two below the root: `root/cases/NNN/`.
    fn folder(&mut self) -> PathBuf {
        let dir = self.root.join("cases").join(format!("{:03}", self.next));
        self.next += 1;
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// A case folder holding `name` (the file read) and `extra` files beside it, with the runs
    /// `runs` asks for, each expected to end as `expect`.
    #[allow(clippy::too_many_arguments)]
    fn file_case(
        &mut self,
        class: &'static str,
        label: &str,
        name: &str,
        bytes: &[u8],
        extra: &[(&str, Vec<u8>)],
        runs: Runs,
        expect: Expect,
        capped: bool,
    ) -> PathBuf {
        let dir = self.folder();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let mut inputs = vec![path.clone()];
        for (rel, data) in extra {
            let p = dir.join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, data).unwrap();
            inputs.push(p);
        }
        let subs: &[&str] = if runs == Runs::All { &["info", "convert", "loop"] } else { &["info"] };
        for sub in subs {
            let mut args = vec![os(sub), path.clone().into_os_string()];
            let out = dir.join(format!("out-{sub}.glb"));
            if *sub != "info" {
                args.extend([os("-o"), out.clone().into_os_string()]);
            }
            let expect = match expect {
                // `loop` of a file that reads may still find nothing to loop.
                Expect::Success if *sub == "loop" && capped => Expect::Either,
                e => e,
            };
            self.cases.push(Case {
                class,
                name: format!("{label} [{sub}]"),
                args,
                inputs: inputs.clone(),
                output: (*sub != "info").then_some(out),
                expect,
                names: Some(name.to_string()),
                prefix: if capped { vec![os("prlimit"), os(ADDRESS_SPACE)] } else { Vec::new() },
            });
        }
        dir
    }

    /// A run of its own (any subcommand and arguments) in `dir`.
    #[allow(clippy::too_many_arguments)]
    fn run_case(
        &mut self,
        class: &'static str,
        label: &str,
        args: Vec<OsString>,
        inputs: Vec<PathBuf>,
        output: Option<PathBuf>,
        expect: Expect,
        names: Option<&str>,
        capped: bool,
    ) {
        self.cases.push(Case {
            class,
            name: label.to_string(),
            args,
            inputs,
            output,
            expect,
            names: names.map(str::to_string),
            prefix: if capped { vec![os("prlimit"), os(ADDRESS_SPACE)] } else { Vec::new() },
        });
    }
}

/// Every case of the scene classes, their files written below `root`.
pub fn cases(root: &Path) -> Vec<Case> {
    std::fs::write(root.join(CANARY_NAME), CANARY).unwrap();
    let mut s = Scene { root: root.to_owned(), cases: Vec::new(), next: 0 };
    references(&mut s);
    inputs_as_outputs(&mut s);
    memory(&mut s);
    depth(&mut s);
    values(&mut s);
    text(&mut s);
    s.cases
}

/// Rule 1: a glTF reads only files inside its folder.
fn references(s: &mut Scene) {
    use std::os::unix::fs::symlink;
    let (doc, bin) = walker_document(126);
    let canary_abs = s.root.join(CANARY_NAME).to_string_lossy().into_owned();
    let encoded_abs: String = canary_abs.bytes().map(|b| format!("%{b:02X}")).collect();
    // (label, URI, what the refusal says)
    let refused: Vec<(&str, String, &str)> = vec![
        ("parent components", format!("../../{CANARY_NAME}"), "'..' component"),
        ("encoded slashes", format!("..%2F..%2F{CANARY_NAME}"), "'..' component"),
        ("encoded dots", format!("%2E%2E/%2E%2E/{CANARY_NAME}"), "'..' component"),
        ("absolute path", canary_abs.clone(), "absolute path"),
        ("encoded absolute path", encoded_abs, "absolute path"),
        ("file scheme", format!("file://{canary_abs}"), "scheme 'file:'"),
        ("http scheme", "http://127.0.0.1:9/walk.bin".into(), "scheme 'http:'"),
        ("drive letter", "C:/walk.bin".into(), "scheme 'C:'"),
        ("backslashes", format!("..\\..\\{CANARY_NAME}"), "backslash"),
        ("encoded backslashes", format!("..%5C..%5C{CANARY_NAME}"), "backslash"),
        ("encoded NUL", "walk.bin%00.png".into(), "NUL"),
        ("empty component", "sub//walk.bin".into(), "empty path component"),
        ("query", "walk.bin?part=2".into(), "query or fragment"),
        ("link out of the folder", "link-out.bin".into(), "outside the glTF's folder"),
        ("folder link out of the folder", format!("up/{CANARY_NAME}"), "outside the glTF's folder"),
        ("proc file", "/proc/self/environ".into(), "absolute path"),
        ("encoded system file", "%2Fetc%2Fpasswd".into(), "absolute path"),
        ("empty URI", String::new(), "empty"),
        ("missing file", "missing.bin".into(), "no such file"),
        ("bad escape", "walk%zz.bin".into(), "percent escape"),
    ];
    let links = |dir: &Path| {
        symlink(format!("../../{CANARY_NAME}"), dir.join("link-out.bin")).unwrap();
        symlink("../..", dir.join("up")).unwrap();
    };
    for &(label, ref uri, reason) in &refused {
        // As the buffer of a .gltf.
        let mut d = doc.clone();
        d["buffers"][0]["uri"] = json!(uri);
        let dir = s.file_case(
            "references",
            &format!("buffer: {label}"),
            "walk.gltf",
            &serde_json::to_vec(&d).unwrap(),
            &[],
            Runs::All,
            Expect::Error(reason),
            false,
        );
        links(&dir);
        // As an image of a .gltf whose buffer is beside it.
        let mut d = doc.clone();
        d["images"] = json!([{"uri": uri}]);
        let dir = s.file_case(
            "references",
            &format!("image: {label}"),
            "walk.gltf",
            &serde_json::to_vec(&d).unwrap(),
            &[("walk.bin", bin.clone())],
            Runs::All,
            Expect::Error(reason),
            false,
        );
        links(&dir);
        // As an image of a GLB.
        let mut d = doc.clone();
        d["images"] = json!([{"uri": uri}]);
        let dir = s.file_case(
            "references",
            &format!("GLB image: {label}"),
            "walk.glb",
            &glb(&d, &bin),
            &[],
            Runs::Info,
            Expect::Error(reason),
            false,
        );
        links(&dir);
    }
    // What may be read: plain paths inside the folder, links that stay inside it.
    let png = b"\x89PNG\r\n\x1a\n-not-decoded-here-".to_vec();
    let mut d = doc.clone();
    d["buffers"][0]["uri"] = json!("sub/walk%20copy.bin");
    d["images"] = json!([{"uri": "./textures/skin.png"}]);
    s.file_case(
        "references",
        "inside the folder (accepted)",
        "walk.gltf",
        &serde_json::to_vec(&d).unwrap(),
        &[("sub/walk copy.bin", bin.clone()), ("textures/skin.png", png.clone())],
        Runs::All,
        Expect::Success,
        false,
    );
    let mut d = doc.clone();
    d["buffers"][0]["uri"] = json!("alias.bin");
    let dir = s.file_case(
        "references",
        "link inside the folder (accepted)",
        "walk.gltf",
        &serde_json::to_vec(&d).unwrap(),
        &[("walk.bin", bin.clone())],
        Runs::All,
        Expect::Success,
        false,
    );
    symlink("walk.bin", dir.join("alias.bin")).unwrap();
}

/// Rule 2: no output names a file a clip was read from, through links too.
fn inputs_as_outputs(s: &mut Scene) {
    let (doc, bin) = walker_document(126);
    let dir = s.folder();
    let gltf = dir.join("walk.gltf");
    let mut d = doc.clone();
    d["buffers"][0]["uri"] = json!("victim.bin");
    d["images"] = json!([{"uri": "skin.png"}]);
    std::fs::write(&gltf, serde_json::to_vec(&d).unwrap()).unwrap();
    std::fs::write(dir.join("victim.bin"), &bin).unwrap();
    std::fs::write(dir.join("skin.png"), b"\x89PNG\r\n\x1a\nimage").unwrap();
    std::fs::write(dir.join("victim.gltf"), b"{\"asset\":{\"version\":\"2.0\"}}").unwrap();
    std::os::unix::fs::symlink("victim.bin", dir.join("to-bin.glb")).unwrap();
    std::os::unix::fs::symlink("skin.png", dir.join("to-image.csv")).unwrap();
    std::fs::hard_link(dir.join("victim.bin"), dir.join("hard-bin.glb")).unwrap();
    std::os::unix::fs::symlink("walk.gltf", dir.join("to-gltf.gltf")).unwrap();
    let inputs = vec![gltf.clone(), dir.join("victim.bin"), dir.join("skin.png")];
    let p = |n: &str| dir.join(n).into_os_string();
    let cls = "inputs as outputs";
    let refused: Vec<(&str, Vec<OsString>)> = vec![
        ("events --curve the buffer", vec![os("events"), p("walk.gltf"), os("--curve"), p("victim.bin")]),
        ("events --curve the image", vec![os("events"), p("walk.gltf"), os("--curve"), p("skin.png")]),
        ("events --curve a link to the image", vec![os("events"), p("walk.gltf"), os("--curve"), p("to-image.csv")]),
        ("report --csv the buffer", vec![os("report"), p("walk.gltf"), os("--csv"), p("victim.bin")]),
        ("report --csv over its folder", vec![os("report"), dir.clone().into_os_string(), os("--csv"), p("skin.png")]),
        ("loop -o a link to the buffer", vec![os("loop"), p("walk.gltf"), os("-o"), p("to-bin.glb")]),
        ("loop -o a hard link to the buffer", vec![os("loop"), p("walk.gltf"), os("-o"), p("hard-bin.glb")]),
        ("convert -o a link to the buffer", vec![os("convert"), p("walk.gltf"), os("-o"), p("to-bin.glb")]),
        ("convert -o the input", vec![os("convert"), p("walk.gltf"), os("-o"), p("walk.gltf")]),
        ("loop -o a link to the input", vec![os("loop"), p("walk.gltf"), os("-o"), p("to-gltf.gltf")]),
    ];
    for (label, args) in refused {
        s.run_case(cls, label, args, inputs.clone(), None, Expect::Error("input file"), None, false);
    }
    // Writing beside the inputs is fine and leaves them as they were: the new buffer gets a
    // name of its own, never victim.bin. (Each in a folder of its own: these runs write.)
    for (label, out, force) in [
        ("loop -o victim.gltf (the input's buffer is victim.bin)", "victim.gltf", false),
        ("convert -o the input with --force", "walk.gltf", true),
    ] {
        let dir = s.folder();
        std::fs::write(dir.join("walk.gltf"), serde_json::to_vec(&d).unwrap()).unwrap();
        std::fs::write(dir.join("victim.bin"), &bin).unwrap();
        std::fs::write(dir.join("skin.png"), b"\x89PNG\r\n\x1a\nimage").unwrap();
        let p = |n: &str| dir.join(n).into_os_string();
        let sub = if force { "convert" } else { "loop" };
        let mut args = vec![os(sub), p("walk.gltf"), os("-o"), p(out)];
        if force {
            args.push(os("--force"));
        }
        let mut inputs = vec![dir.join("victim.bin"), dir.join("skin.png")];
        if !force {
            inputs.push(dir.join("walk.gltf"));
        }
        s.run_case(cls, label, args, inputs, Some(dir.join(out)), Expect::Success, None, false);
    }
    // An FBX and a GLB are inputs too.
    let fbx_dir = s.folder();
    let fbx = fbx_dir.join("walk.fbx");
    std::fs::write(&fbx, crate::common::fbx::walker(3.0, 30.0).text()).unwrap();
    std::fs::write(fbx_dir.join("walk.glb"), glb(&doc, &bin)).unwrap();
    for (label, input, out) in
        [("events --curve the FBX", "walk.fbx", "walk.fbx"), ("events --curve the GLB", "walk.glb", "walk.glb")]
    {
        s.run_case(
            cls,
            label,
            vec![os("events"), fbx_dir.join(input).into_os_string(), os("--curve"), fbx_dir.join(out).into_os_string()],
            vec![fbx_dir.join(input)],
            None,
            Expect::Error("input file"),
            None,
            false,
        );
    }
}

/// Rule 4: memory bounded by design; every case under a 2 GiB address-space cap.
fn memory(s: &mut Scene) {
    let cls = "memory";
    let (doc, bin) = walker_document(126);
    let times = sampler_accessor(&doc, 0, "input");
    // A last key far out: the frame count comes from the key times, not the file's size.
    for (label, t, expect) in [
        ("last key at 59,500 s", 59_500.0f32, Expect::Error("joint samples")),
        ("last key at 3,000 s (within the limit)", 3_000.0, Expect::Success),
    ] {
        let mut b = bin.clone();
        let n = doc["accessors"][times]["count"].as_u64().unwrap() as usize;
        set_floats(&doc, &mut b, times, |k| k == n - 1, t);
        let mut d = doc.clone();
        d["accessors"][times]["max"] = json!([t]);
        s.file_case(cls, label, "far.glb", &glb(&d, &b), &[], Runs::All, expect, true);
    }
    // 10,000 animations sharing their keys.
    let mut d = doc.clone();
    let first = d["animations"][0].clone();
    d["animations"] = json!(
        (0..10_000)
            .map(|k| {
                let mut a = first.clone();
                a["name"] = json!(format!("take{k}"));
                a
            })
            .collect::<Vec<_>>()
    );
    let file = glb(&d, &bin);
    assert!(file.len() < 20 << 20, "{} bytes", file.len());
    s.file_case(cls, "10,000 animations", "many.glb", &file, &[], Runs::All, Expect::Success, true);
    // Declared sizes far beyond the data.
    let mut d = doc.clone();
    d["accessors"][times]["count"] = json!(10_000_000u64);
    s.file_case(
        cls,
        "10,000,000 keys declared",
        "keys.glb",
        &glb(&d, &bin),
        &[],
        Runs::All,
        Expect::Error("keys"),
        true,
    );
    let out = sampler_accessor(&doc, 0, "output");
    let mut d = doc.clone();
    d["accessors"][out] = json!({"componentType": 5126, "count": 1u64 << 30, "type": "VEC3"});
    s.file_case(
        cls,
        "an accessor of 2^30 elements and no data",
        "zeros.glb",
        &glb(&d, &bin),
        &[],
        Runs::All,
        Expect::Error("Missing data"),
        true,
    );
    // All zeros but one sparse value: valid glTF, 2^30 elements declared.
    let mut d = doc.clone();
    let views = d["bufferViews"].as_array().unwrap().len();
    d["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteOffset": 0, "byteLength": 16}));
    d["accessors"][out] = json!({"componentType": 5126, "count": 1u64 << 30, "type": "VEC3",
        "sparse": {"count": 1, "indices": {"bufferView": views, "componentType": 5125}, "values": {"bufferView": views}}});
    s.file_case(
        cls,
        "a sparse accessor of 2^30 zeros",
        "sparse.glb",
        &glb(&d, &bin),
        &[],
        Runs::All,
        Expect::Error("without a buffer view"),
        true,
    );
    let mut d = doc.clone();
    d["accessors"][out]["count"] = json!(u32::MAX);
    s.file_case(
        cls,
        "an accessor of 2^32 elements",
        "count.glb",
        &glb(&d, &bin),
        &[],
        Runs::All,
        Expect::Error("accessor"),
        true,
    );
    let mut d = doc.clone();
    d["buffers"][0]["byteLength"] = json!(1u64 << 40);
    d["buffers"][0]["uri"] = json!("walk.bin");
    s.file_case(
        cls,
        "a buffer of 2^40 bytes declared",
        "big.gltf",
        &serde_json::to_vec(&d).unwrap(),
        &[("walk.bin", bin.clone())],
        Runs::All,
        Expect::Error("truncated"),
        true,
    );
    // A genuine 4,000,000-key channel (64 MB of data).
    let keys = 4_000_000usize;
    let mut data = Vec::with_capacity(keys * 16);
    for k in 0..keys {
        data.extend_from_slice(&(k as f32 / 30.0).to_le_bytes());
    }
    for k in 0..keys {
        for c in [0.0f32, 0.95, k as f32 * 0.04] {
            data.extend_from_slice(&c.to_le_bytes());
        }
    }
    let d = json!({
        "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "Hips", "children": [1]}, {"name": "Leg", "translation": [0.0, -0.5, 0.0], "children": [2]},
                  {"name": "Foot", "translation": [0.0, -0.5, 0.0]}],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}],
                        "samplers": [{"input": 0, "output": 1}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": keys, "type": "SCALAR", "min": [0.0], "max": [(keys - 1) as f32 / 30.0]},
                      {"bufferView": 1, "componentType": 5126, "count": keys, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": keys * 4}, {"buffer": 0, "byteOffset": keys * 4, "byteLength": keys * 12}],
        "buffers": [{"byteLength": data.len()}]
    });
    s.file_case(
        cls,
        "4,000,000 keys",
        "long.glb",
        &glb(&d, &data),
        &[],
        Runs::Info,
        Expect::Error("joint samples"),
        true,
    );
    // References that would be read past 1 GiB together (a sparse file: nothing is written).
    let dir = s.folder();
    let mut d = doc.clone();
    d["images"] = json!([{"uri": "huge.png"}]);
    std::fs::write(dir.join("walk.bin"), &bin).unwrap();
    std::fs::File::create(dir.join("huge.png")).unwrap().set_len(1536 << 20).unwrap();
    let gltf = dir.join("walk.gltf");
    std::fs::write(&gltf, serde_json::to_vec(&d).unwrap()).unwrap();
    s.run_case(
        cls,
        "an image of 1.5 GB beside it",
        vec![os("info"), gltf.clone().into_os_string()],
        vec![gltf.clone()],
        None,
        Expect::Error("1 GiB"),
        Some("walk.gltf"),
        true,
    );
    // An FBX whose compressed array inflates to 2.4 GB.
    s.file_case(cls, "FBX decompression bomb", "bomb.fbx", &fbx_bomb(), &[], Runs::All, Expect::Error("MiB"), true);
    // An FBX take with a key at 59,500 s.
    let mut f = crate::common::fbx::walker(2.0, 30.0);
    for c in &mut f.curves {
        c.times_secs.push(59_500.0);
        c.values.push(*c.values.last().unwrap());
    }
    s.file_case(
        cls,
        "FBX key at 59,500 s",
        "far.fbx",
        f.text().as_bytes(),
        &[],
        Runs::All,
        Expect::Error("joint samples"),
        true,
    );
    // --repeat makes its repetitions as it writes them.
    let dir = s.folder();
    let input = dir.join("walk.glb");
    std::fs::write(&input, glb(&doc, &bin)).unwrap();
    let p = |n: &str| dir.join(n).into_os_string();
    s.run_case(
        cls,
        "loop --repeat 10000 to GLB (beyond what a glTF holds)",
        vec![
            os("loop"),
            p("walk.glb"),
            os("-o"),
            p("stream.glb"),
            os("--repeat"),
            os("10000"),
            os("--cycle"),
            os("0..4"),
        ],
        vec![input.clone()],
        None,
        Expect::Error("joint samples"),
        Some("stream.glb"),
        true,
    );
    s.run_case(
        cls,
        "loop --repeat 10000 to BVH",
        vec![os("loop"), p("walk.glb"), os("-o"), p("stream.bvh"), os("--repeat"), os("10000")],
        vec![input.clone()],
        Some(dir.join("stream.bvh")),
        Expect::Success,
        None,
        true,
    );
    let (long_doc, long_bin) = walker_document(9000);
    std::fs::write(dir.join("long.glb"), glb(&long_doc, &long_bin)).unwrap();
    s.run_case(
        cls,
        "loop --repeat 10000 --cycle of 250 s to BVH (beyond what BVH holds)",
        vec![
            os("loop"),
            p("long.glb"),
            os("-o"),
            p("long.bvh"),
            os("--repeat"),
            os("10000"),
            os("--cycle"),
            os("0..250"),
        ],
        vec![dir.join("long.glb")],
        None,
        Expect::Error("frames"),
        Some("long.bvh"),
        true,
    );
    s.run_case(
        cls,
        "loop --cycle of 300 s (more than a loop may hold)",
        vec![os("loop"), p("long.glb"), os("-o"), p("huge.glb"), os("--cycle"), os("0..299.9"), os("--fps"), os("600")],
        vec![dir.join("long.glb")],
        None,
        Expect::Error("joint samples"),
        Some("long.glb"),
        true,
    );
}

/// A binary FBX whose one array inflates from about 2.3 MB to 2.4 GB.
pub fn fbx_bomb() -> Vec<u8> {
    use std::io::Write as _;
    let n: u32 = 300_000_000;
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    let zeros = vec![0u8; 1 << 24];
    let mut left = n as usize * 8;
    while left > 0 {
        let k = left.min(zeros.len());
        z.write_all(&zeros[..k]).unwrap();
        left -= k;
    }
    let compressed = z.finish().unwrap();
    let mut array = b"d".to_vec();
    for v in [n, 1, compressed.len() as u32] {
        array.extend_from_slice(&v.to_le_bytes());
    }
    array.extend_from_slice(&compressed);
    // Records: end offset, property count, property bytes, name; nested records end with 13 zeros.
    fn record(name: &[u8], props: &[Vec<u8>], children: &[&dyn Fn(usize) -> Vec<u8>], at: usize) -> Vec<u8> {
        let plist: Vec<u8> = props.concat();
        let mut body = Vec::new();
        let mut cur = at + 13 + name.len() + plist.len();
        for child in children {
            let b = child(cur);
            cur += b.len();
            body.extend(b);
        }
        if !children.is_empty() {
            body.extend([0u8; 13]);
            cur += 13;
        }
        let mut out = Vec::new();
        for v in [cur as u32, props.len() as u32, plist.len() as u32] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.push(name.len() as u8);
        out.extend_from_slice(name);
        out.extend(plist);
        out.extend(body);
        out
    }
    let mut header = b"Kaydara FBX Binary  \x00\x1a\x00".to_vec();
    header.extend_from_slice(&7400u32.to_le_bytes());
    let string = |s: &[u8]| {
        let mut p = b"S".to_vec();
        p.extend_from_slice(&(s.len() as u32).to_le_bytes());
        p.extend_from_slice(s);
        p
    };
    let mut id = b"L".to_vec();
    id.extend_from_slice(&1i64.to_le_bytes());
    let vertices = |at: usize| record(b"Vertices", std::slice::from_ref(&array), &[], at);
    let geometry =
        |at: usize| record(b"Geometry", &[id.clone(), string(b"Geometry\x00\x01"), string(b"Mesh")], &[&vertices], at);
    let objects = record(b"Objects", &[], &[&geometry], header.len());
    let mut out = header;
    out.extend(objects);
    out.extend([0u8; 13]);
    out
}

/// Rule 5: node trees of any depth read in time linear in the file.
fn depth(s: &mut Scene) {
    let cls = "depth";
    let (doc, bin) = walker_document(126);
    let joints = doc["nodes"].as_array().unwrap().len();
    // A 200,000-deep chain of plain nodes beside the skeleton.
    let chain = 200_000;
    let mut d = doc.clone();
    let nodes = d["nodes"].as_array_mut().unwrap();
    for k in 0..chain {
        let mut n = json!({"name": format!("n{k}")});
        if k + 1 < chain {
            n["children"] = json!([joints + k + 1]);
        }
        nodes.push(n);
    }
    d["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(joints));
    s.file_case(cls, "a 200,000-deep node chain", "deep.glb", &glb(&d, &bin), &[], Runs::All, Expect::Success, false);
    // The skeleton itself below a 200,000-deep chain.
    let mut d = doc.clone();
    let nodes = d["nodes"].as_array_mut().unwrap();
    for k in 0..chain {
        nodes.push(json!({"name": format!("n{k}"), "children": [if k + 1 < chain { joints + k + 1 } else { 0 }]}));
    }
    d["scenes"][0]["nodes"] = json!([joints]);
    s.file_case(
        cls,
        "the skeleton below a 200,000-deep chain",
        "below.glb",
        &glb(&d, &bin),
        &[],
        Runs::All,
        Expect::Success,
        false,
    );
    // 200,000 joints in a chain, all animated: more joints than a skeleton may have.
    let mut d = doc.clone();
    let nodes = d["nodes"].as_array_mut().unwrap();
    for k in 0..chain {
        let mut n = json!({"name": format!("n{k}"), "translation": [0.0, 0.001, 0.0]});
        if k + 1 < chain {
            n["children"] = json!([joints + k + 1]);
        }
        nodes.push(n);
    }
    nodes[8]["children"] = json!([joints]);
    s.file_case(
        cls,
        "a 200,000-joint skeleton",
        "joints.glb",
        &glb(&d, &bin),
        &[],
        Runs::Info,
        Expect::Error("joints"),
        false,
    );
    // 200,000 children of one node.
    let mut d = doc.clone();
    let nodes = d["nodes"].as_array_mut().unwrap();
    for k in 0..chain {
        nodes.push(json!({"name": format!("leaf{k}")}));
    }
    nodes[0]["children"].as_array_mut().unwrap().extend((0..chain).map(|k| json!(joints + k)));
    s.file_case(cls, "200,000 children of the hips", "wide.glb", &glb(&d, &bin), &[], Runs::All, Expect::Either, false);
    // A cycle in the hierarchy.
    let mut d = doc.clone();
    d["nodes"][8]["children"] = json!([0]);
    s.file_case(
        cls,
        "a cycle through the hips",
        "cycle.glb",
        &glb(&d, &bin),
        &[],
        Runs::All,
        Expect::Error("cycle"),
        false,
    );
    // FBX: a 20,000-deep chain of limbs.
    let names: Vec<String> = (0..20_000).map(|k| format!("Bone{k}")).collect();
    let f = crate::common::fbx::AsciiFbx {
        limbs: crate::common::fbx::AsciiFbx::chain(&names.iter().map(String::as_str).collect::<Vec<_>>(), 0.01),
        curves: vec![crate::common::fbx::Curve {
            limb: 0,
            property: "R",
            axis: 0,
            times_secs: vec![0.0, 1.0],
            values: vec![0.0, 10.0],
        }],
        take: "Deep".into(),
    };
    s.file_case(
        cls,
        "FBX: a 20,000-deep limb chain",
        "deep.fbx",
        f.text().as_bytes(),
        &[],
        Runs::Info,
        Expect::Error("joints"),
        false,
    );
}

/// Rule 6: values that are not finite, or whose products overflow, are errors naming the file,
/// the joint and the frame.
fn values(s: &mut Scene) {
    let cls = "values";
    let (doc, bin) = walker_document(126);
    let out = sampler_accessor(&doc, 0, "output");
    let rot = sampler_accessor(&doc, 1, "output");
    let times = sampler_accessor(&doc, 0, "input");
    let node = |d: &mut Value, k: usize, key: &str, v: Value| d["nodes"][k][key] = v;
    let mut docs: Vec<(&str, Value, Vec<u8>, &str)> = Vec::new();
    let mut d = doc.clone();
    node(&mut d, 0, "scale", json!([1e30, 1e30, 1e30]));
    docs.push(("root scale 1e30", d, bin.clone(), "beyond"));
    let mut d = doc.clone();
    node(&mut d, 1, "scale", json!([1e20, 1e20, 1e20]));
    node(&mut d, 2, "scale", json!([1e20, 1e20, 1e20]));
    docs.push(("scales 1e20 on two nested joints", d, bin.clone(), "beyond"));
    let mut d = doc.clone();
    d["nodes"][1].as_object_mut().unwrap().remove("translation");
    node(&mut d, 1, "matrix", json!([1e300, 0, 0, 0, 0, 1e300, 0, 0, 0, 0, 1e300, 0, 0.1, -0.05, 0, 1]));
    d["nodes"][2]["translation"] = json!([0.0, -1e300, 0.0]);
    docs.push(("a matrix of 1e300 times a translation of 1e300", d, bin.clone(), "not finite"));
    let mut b = bin.clone();
    set_floats(&doc, &mut b, out, |k| k == 40, f32::NAN);
    docs.push(("a NaN translation key", doc.clone(), b, "not finite"));
    let mut b = bin.clone();
    set_floats(&doc, &mut b, out, |k| k == 41, f32::INFINITY);
    docs.push(("an infinite translation key", doc.clone(), b, "not finite"));
    let mut b = bin.clone();
    set_floats(&doc, &mut b, out, |k| k % 3 == 2 && k > 150, 3e30);
    docs.push(("translation keys of 3e30", doc.clone(), b, "beyond"));
    let mut b = bin.clone();
    set_floats(&doc, &mut b, rot, |k| k == 9, f32::NAN);
    docs.push(("a NaN rotation key", doc.clone(), b, "not finite"));
    let mut b = bin.clone();
    set_floats(&doc, &mut b, times, |k| k == 7, f32::NAN);
    docs.push(("a NaN key time", doc.clone(), b, "not finite"));
    let mut b = bin.clone();
    set_floats(&doc, &mut b, times, |k| k == 7, -1.0);
    docs.push(("key times that go back", doc.clone(), b, "do not increase"));
    // A scale channel that blows the root up on frame 50 only.
    let mut d = doc.clone();
    let mut b = bin.clone();
    let n = doc["accessors"][times]["count"].as_u64().unwrap() as usize;
    let at = b.len();
    for k in 0..n {
        let v = if k == 50 { 1e30f32 } else { 1.0 };
        for _ in 0..3 {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    d["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteOffset": at, "byteLength": n * 12}));
    let view = d["bufferViews"].as_array().unwrap().len() - 1;
    d["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": view, "componentType": 5126, "count": n, "type": "VEC3"}));
    let accessor = d["accessors"].as_array().unwrap().len() - 1;
    let samplers = d["animations"][0]["samplers"].as_array().unwrap().len();
    d["animations"][0]["samplers"].as_array_mut().unwrap().push(json!({"input": times, "output": accessor}));
    d["animations"][0]["channels"]
        .as_array_mut()
        .unwrap()
        .push(json!({"sampler": samplers, "target": {"node": 0, "path": "scale"}}));
    docs.push(("a scale key of 1e30 on key 50", d, b, "(frame "));
    let mut d = doc.clone();
    node(&mut d, 3, "scale", json!([0.0, 0.0, 0.0]));
    docs.push(("a foot scaled to nothing", d, bin.clone(), ""));
    for (label, d, b, reason) in docs {
        let expect = if reason.is_empty() { Expect::Either } else { Expect::Error(reason) };
        s.file_case(cls, label, "walk.glb", &glb(&d, &b), &[], Runs::All, expect, false);
    }
    // FBX: a scale and a key far too large.
    let mut f = crate::common::fbx::walker(2.0, 30.0);
    f.limbs[0].scaling = Some([1e30, 1e30, 1e30]);
    s.file_case(
        cls,
        "FBX: hips scaled by 1e30",
        "walk.fbx",
        f.text().as_bytes(),
        &[],
        Runs::All,
        Expect::Error("beyond"),
        false,
    );
    let mut f = crate::common::fbx::walker(2.0, 30.0);
    f.curves[0].values[20] = 1e35;
    s.file_case(
        cls,
        "FBX: a key of 1e35",
        "walk.fbx",
        f.text().as_bytes(),
        &[],
        Runs::All,
        Expect::Error("frame"),
        false,
    );
}

/// Rule 7: names with control characters reach the terminal escaped.
fn text(s: &mut Scene) {
    let cls = "text";
    let (doc, bin) = walker_document(126);
    for name in ["esc\u{1b}[2Jclear.glb", "bell\u{7}title\u{1b}]0;pwned\u{7}.glb", "new\nline.glb"] {
        // A file that does not read (a NaN key): its name is in the error.
        let mut b = bin.clone();
        set_floats(&doc, &mut b, sampler_accessor(&doc, 0, "output"), |k| k == 3, f32::NAN);
        let dir = s.folder();
        let path = dir.join(name);
        std::fs::write(&path, glb(&doc, &b)).unwrap();
        let shown = cyclify::text::escaped(name).into_owned();
        s.run_case(
            cls,
            &format!("error for {}", shown),
            vec![os("info"), path.clone().into_os_string()],
            vec![path.clone()],
            None,
            Expect::Error("not finite"),
            Some(&shown),
            false,
        );
    }
    // An animation and a mesh named with escape sequences, listed by info.
    let mut d = doc.clone();
    d["animations"][0]["name"] = json!("walk\u{1b}[31mred");
    let dir = s.folder();
    let path = dir.join("named.glb");
    std::fs::write(&path, glb(&d, &bin)).unwrap();
    s.run_case(
        cls,
        "an animation named with an escape",
        vec![os("info"), path.clone().into_os_string()],
        vec![path],
        None,
        Expect::Success,
        None,
        false,
    );
}
