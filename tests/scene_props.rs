//! Property test: mutated URIs, node trees and key times of real glTF files never make the
//! reader panic, and it reads only the document's own folder: a canary file two folders above
//! is never opened (watched with inotify, whether the read succeeds or fails), every file the
//! reader records lies inside the folder, and a loop written from it holds none of the
//! canary's bytes.

mod common;

use proptest::prelude::*;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::sync::LazyLock;

const CANARY: &[u8] = b"CANARY-93b1-scene-props: outside the document's folder";

/// A shared glTF file as JSON and its one buffer.
struct Source {
    name: &'static str,
    json: Value,
    bin: Vec<u8>,
}

static SOURCES: LazyLock<Vec<Source>> = LazyLock::new(|| {
    let clips = common::shared_clips();
    let glb = |name: &'static str| {
        let bytes = std::fs::read(clips.join("gltf").join(name)).unwrap();
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        let at = 20 + json_len;
        let bin_len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        Source { name, json, bin: bytes[at + 8..at + 8 + bin_len].to_vec() }
    };
    let gltf = Source {
        name: "cmu-131_03.gltf",
        json: serde_json::from_slice(&std::fs::read(clips.join("gltf/cmu-131_03.gltf")).unwrap()).unwrap(),
        bin: std::fs::read(clips.join("gltf/cmu-131_03.bin")).unwrap(),
    };
    vec![gltf, glb("khronos-CesiumMan.glb"), glb("cmu-two-actions.glb")]
});

/// One change to a document.
#[derive(Clone, Debug)]
enum Mutation {
    /// The first buffer's URI (0) or an image's (1) set to this.
    Uri(u8, String),
    /// A node's children set to these indices (as a fraction of the node count, so that some
    /// fall out of range, some make cycles).
    Children(usize, Vec<u16>),
    /// A key time of an animation input set to this.
    KeyTime(usize, usize, f32),
}

fn uri() -> impl Strategy<Value = String> {
    prop_oneof![
        // References that stay in the folder, spelt in the ways a file may spell them.
        prop::sample::select(vec![
            "buffer.bin",
            "./buffer.bin",
            "%62uffer.bin",
            "buffer%2Ebin",
            "alias.bin",
            "sub/buffer.bin",
            "./sub/./buffer.bin",
            "image.png",
            "sub/image.png",
        ])
        .prop_map(str::to_string),
        // The canary by every way out of the folder.
        prop::sample::select(vec![
            "../../CANARY.txt",
            "..%2F..%2FCANARY.txt",
            "%2E%2E/%2E%2E/CANARY.txt",
            "link",
            "uplink/CANARY.txt",
            "sub/../../../CANARY.txt",
            "./uplink/./CANARY.txt",
            "file:../../CANARY.txt",
            "..\\..\\CANARY.txt",
        ])
        .prop_map(str::to_string),
        composed_uri(),
    ]
}

fn composed_uri() -> impl Strategy<Value = String> {
    let part = prop::sample::select(vec![
        "..",
        ".",
        "",
        "%2E%2E",
        "%2e.",
        "%2F",
        "/",
        "\\",
        "%5C",
        "C:",
        "file:",
        "file:///",
        "http://x/",
        "%00",
        "?",
        "#",
        "sub",
        "buffer.bin",
        "image.png",
        "link",
        "uplink",
        "CANARY.txt",
        "%43ANARY.txt",
        "a b",
        "%20",
        "%zz",
        "%",
    ]);
    prop::collection::vec(part, 1..6).prop_map(|parts| {
        let mut s = String::new();
        for (i, p) in parts.iter().enumerate() {
            if i > 0 && !p.starts_with('%') && !p.starts_with('?') && !p.starts_with('#') {
                s.push('/');
            }
            s.push_str(p);
        }
        s
    })
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (0u8..2, uri()).prop_map(|(k, u)| Mutation::Uri(k, u)),
        1 => (0usize..10_000, prop::collection::vec(0u16..1100, 0..4)).prop_map(|(n, c)| Mutation::Children(n, c)),
        2 => (
            0usize..8,
            0usize..10_000,
            prop_oneof![
                Just(f32::NAN),
                Just(f32::INFINITY),
                Just(-1.0f32),
                Just(1e30f32),
                Just(13_000.0f32),
                Just(0.0f32),
                -10.0f32..100.0,
            ]
        )
            .prop_map(|(a, k, t)| Mutation::KeyTime(a, k, t)),
    ]
}

/// Writes `source` mutated into `dir` (two below the canary) and returns the document's path.
fn write_case(source: &Source, mutations: &[Mutation], dir: &Path) -> PathBuf {
    let mut doc = source.json.clone();
    let mut bin = source.bin.clone();
    doc["buffers"][0]["uri"] = json!("buffer.bin");
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    doc["images"] = json!([{"uri": "image.png"}]);
    let nodes = doc["nodes"].as_array().map_or(0, Vec::len);
    for m in mutations {
        match m {
            Mutation::Uri(0, u) => doc["buffers"][0]["uri"] = json!(u),
            Mutation::Uri(_, u) => doc["images"][0]["uri"] = json!(u),
            Mutation::Children(n, c) if nodes > 0 => {
                let scale = |x: u16| x as usize * (nodes + nodes / 10 + 1) / 1100;
                doc["nodes"][n % nodes]["children"] = json!(c.iter().map(|x| scale(*x)).collect::<Vec<_>>());
            }
            Mutation::Children(..) => {}
            Mutation::KeyTime(a, k, t) => {
                let animations = doc["animations"].as_array().map_or(0, Vec::len);
                if animations == 0 {
                    continue;
                }
                let anim = &doc["animations"][a % animations];
                let Some(input) = anim["samplers"][0]["input"].as_u64() else { continue };
                let acc = &doc["accessors"][input as usize];
                let view = &doc["bufferViews"][acc["bufferView"].as_u64().unwrap_or(0) as usize];
                let start = view["byteOffset"].as_u64().unwrap_or(0) as usize
                    + acc["byteOffset"].as_u64().unwrap_or(0) as usize;
                let count = acc["count"].as_u64().unwrap_or(1).max(1) as usize;
                let at = start + 4 * (k % count);
                if let Some(b) = bin.get_mut(at..at + 4) {
                    b.copy_from_slice(&t.to_le_bytes());
                }
            }
        }
    }
    std::fs::write(dir.join("buffer.bin"), &bin).unwrap();
    std::fs::write(dir.join("image.png"), b"\x89PNG\r\n\x1a\nnot-a-real-image").unwrap();
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(dir.join("sub/buffer.bin"), &bin).unwrap();
    std::fs::write(dir.join("sub/image.png"), b"\x89PNG\r\n\x1a\nanother").unwrap();
    let _ = std::os::unix::fs::symlink("buffer.bin", dir.join("alias.bin"));
    let _ = std::os::unix::fs::symlink("../../CANARY.txt", dir.join("link"));
    let _ = std::os::unix::fs::symlink("../..", dir.join("uplink"));
    let path = dir.join(source.name.replace(".glb", ".gltf"));
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    path
}

/// The folder the cases are written below, with the canary at its top, watched.
static ROOT: LazyLock<(PathBuf, std::sync::Mutex<inotify::Inotify>)> = LazyLock::new(|| {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scene-props");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    std::fs::write(root.join("CANARY.txt"), CANARY).unwrap();
    let watch = inotify::Inotify::init().expect("inotify");
    watch.watches().add(root.join("CANARY.txt"), inotify::WatchMask::OPEN | inotify::WatchMask::ACCESS).unwrap();
    (root, std::sync::Mutex::new(watch))
});

/// True when the canary was opened or read since the last call.
fn canary_touched() -> bool {
    let mut watch = ROOT.1.lock().unwrap();
    let mut buffer = [0u8; 4096];
    match watch.read_events(&mut buffer) {
        Ok(mut events) => events.next().is_some(),
        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => false,
        Err(e) => panic!("inotify: {e}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn mutated_documents_read_only_their_own_folder(
        source in 0usize..3,
        mutations in prop::collection::vec(mutation(), 1..4),
        case in 0u64..u64::MAX,
    ) {
        let dir = ROOT.0.join("a").join(format!("{case:016x}"));
        std::fs::create_dir_all(&dir).unwrap();
        let path = write_case(&SOURCES[source], &mutations, &dir);
        let folder = std::fs::canonicalize(&dir).unwrap();
        let read = cyclify::io::read_clip(&path);
        prop_assert!(!canary_touched(), "reading {} opened the canary ({:?})", path.display(), read.as_ref().err().map(ToString::to_string));
        if let Ok(loaded) = read {
            for f in loaded.files().iter().skip(1) {
                prop_assert!(f.starts_with(&folder), "{} was read, outside {}", f.display(), folder.display());
            }
            let out = dir.join("out.glb");
            if cyclify::io::write_clip(&out, &loaded.clip, &cyclify::io::WriteOptions { source: Some(&loaded), ..Default::default() }).is_ok() {
                let bytes = std::fs::read(&out).unwrap();
                prop_assert!(!bytes.windows(CANARY.len()).any(|w| w == CANARY), "the canary's bytes were written");
            }
            prop_assert!(!canary_touched(), "writing from {} opened the canary", path.display());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
