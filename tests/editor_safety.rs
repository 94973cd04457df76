//! The editor's file safety: a glTF whose buffer or image lies outside its folder does not
//! open (from the menu, the command line or a drop alike, all of which open through
//! `EditorApp::open`), and no export goes over a file the open clip was read from (its buffer,
//! its images, through links too); a `.gltf` export leaves the input's `.bin` as it was.
#![cfg(feature = "gui")]

use cyclify::app::EditorApp;
use cyclify::app::export::{ExportState, export_to};
use serde_json::json;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A walk as `walk.gltf` reading `victim.bin` and the image `skin.png`, in `dir`.
fn walk_gltf(dir: &std::path::Path, image_uri: &str) -> PathBuf {
    let clip = cyclify::io::read_clip(std::path::Path::new(cyclify::app::BUNDLED_CLIP)).unwrap().clip;
    let layout = cyclify::formats::GltfLayout::Separate { bin_uri: "victim.bin".into() };
    let bytes = cyclify::formats::write_gltf_new(&clip.slice(0, 300), &[], 0.056, "walk", &layout);
    let mut doc: serde_json::Value = serde_json::from_slice(&bytes.main).unwrap();
    doc["images"] = json!([{"uri": image_uri}]);
    std::fs::write(dir.join("victim.bin"), bytes.bin.unwrap()).unwrap();
    std::fs::write(dir.join("skin.png"), b"\x89PNG\r\n\x1a\nimage").unwrap();
    let path = dir.join("walk.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    path
}

#[test]
fn a_gltf_reaching_outside_its_folder_does_not_open() {
    let dir = scratch("editor-safety-open");
    std::fs::write(dir.join("secret.txt"), "outside").unwrap();
    let inner = dir.join("a").join("b");
    std::fs::create_dir_all(&inner).unwrap();
    let path = walk_gltf(&inner, "../../secret.txt");
    let mut app = EditorApp::headless(None);
    app.open(&path);
    assert!(app.document.is_none(), "the document opened");
    let error = app.error.clone().unwrap_or_default();
    assert!(error.contains("walk.gltf") && error.contains("'..' component"), "{error}");
}

#[test]
fn exports_never_go_over_a_file_the_clip_was_read_from() {
    let dir = scratch("editor-safety-export");
    let path = walk_gltf(&dir, "skin.png");
    std::os::unix::fs::symlink("victim.bin", dir.join("to-bin.glb")).unwrap();
    std::os::unix::fs::symlink("skin.png", dir.join("to-image.bvh")).unwrap();
    std::fs::hard_link(dir.join("victim.bin"), dir.join("hard.glb")).unwrap();
    let before: Vec<Vec<u8>> =
        ["victim.bin", "skin.png", "walk.gltf"].iter().map(|n| std::fs::read(dir.join(n)).unwrap()).collect();
    let mut app = EditorApp::headless(None);
    app.open(&path);
    assert!(app.document.is_some(), "{:?}", app.error);
    for name in ["to-bin.glb", "to-image.bvh", "hard.glb", "walk.gltf"] {
        let out = dir.join(name);
        let e = export_to(&mut app, &out, &ExportState::default()).expect_err(name).to_string();
        assert!(e.contains("input file"), "{name}: {e}");
    }
    // A .gltf beside it: its buffer gets a name of its own, the input's stays as it was.
    export_to(&mut app, &dir.join("victim.gltf"), &ExportState::default()).unwrap();
    let after: Vec<Vec<u8>> =
        ["victim.bin", "skin.png", "walk.gltf"].iter().map(|n| std::fs::read(dir.join(n)).unwrap()).collect();
    assert!(before == after, "an input changed");
    let back = cyclify::io::read_clip(&dir.join("victim.gltf")).unwrap();
    assert!(back.files().iter().skip(1).all(|f| f.file_name().is_some_and(|n| n != "victim.bin")));
}
