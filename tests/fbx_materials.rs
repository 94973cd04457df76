//! Materials and textures of FBX characters become glTF PBR materials with their images
//! embedded: the Mixamo-style fixtures (textures embedded, and beside the file) and CesiumMan
//! exported from Blender, converted through the binary (`loop` and `convert`). The facts they
//! are checked against (base colour, the PNGs' sha256, the meshes' control points) were
//! measured by readers cyclify does not contain (`tests/fixtures/facts.json`), the CesiumMan
//! image against the Khronos GLB it came from; every GLB passes the Khronos validator.

mod common;
#[path = "support/validator.rs"]
mod validator;

use serde_json::Value;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cyclify");

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(rel)
}

fn facts() -> Value {
    serde_json::from_slice(&std::fs::read(fixture("facts.json")).unwrap()).unwrap()
}

fn sha256(bytes: &[u8]) -> String {
    // The system's sha256sum: a digest we did not write.
    let mut child = Command::new("sha256sum")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("sha256sum (coreutils) runs");
    use std::io::Write;
    child.stdin.take().unwrap().write_all(bytes).unwrap();
    let out = child.wait_with_output().unwrap();
    String::from_utf8_lossy(&out.stdout).split_whitespace().next().unwrap_or("").to_string()
}

/// A GLB's JSON and BIN chunk.
fn glb(path: &Path) -> (Value, Vec<u8>) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..4], b"glTF", "{}", path.display());
    let n = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json: Value = serde_json::from_slice(&b[20..20 + n]).unwrap();
    let bin = b.get(20 + n + 8..).unwrap_or(&[]).to_vec();
    (json, bin)
}

fn view_bytes<'a>(doc: &Value, bin: &'a [u8], view: &Value) -> &'a [u8] {
    let v = &doc["bufferViews"][view.as_u64().unwrap() as usize];
    let offset = v["byteOffset"].as_u64().unwrap_or(0) as usize;
    &bin[offset..offset + v["byteLength"].as_u64().unwrap() as usize]
}

/// The bytes and media type of texture `index`'s image.
fn texture_image(doc: &Value, bin: &[u8], index: &Value) -> (String, String) {
    let t = &doc["textures"][index.as_u64().unwrap() as usize];
    assert!(t["sampler"].is_u64(), "texture without a sampler: {t}");
    let image = &doc["images"][t["source"].as_u64().unwrap() as usize];
    (sha256(view_bytes(doc, bin, &image["bufferView"])), image["mimeType"].as_str().unwrap_or("").to_string())
}

fn convert(input: &Path, out: &Path, command: &str) {
    // "loop-root-motion": `loop --root motion` (the meshes bound one joint on).
    let (command, extra): (&str, &[&str]) =
        if command == "loop-root-motion" { ("loop", &["--root", "motion"]) } else { (command, &[]) };
    let o = Command::new(BIN).arg(command).arg(input).arg("-o").arg(out).args(extra).output().unwrap();
    let code = o.status.code();
    // `loop` exits 3 when the loop written misses the bar; the file is written either way.
    assert!(
        code == Some(0) || (command == "loop" && code == Some(3)),
        "{command} {}: {code:?}\n{}",
        input.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.is_file());
}

/// Every primitive of every mesh has TEXCOORD_0 and the material `material`.
fn assert_primitives_textured(doc: &Value, material: u64, what: &str) {
    for m in doc["meshes"].as_array().unwrap() {
        for p in m["primitives"].as_array().unwrap() {
            assert!(p["attributes"]["TEXCOORD_0"].is_u64(), "{what}: a primitive without TEXCOORD_0");
            assert_eq!(p["material"].as_u64(), Some(material), "{what}: {p}");
        }
    }
}

/// 0 errors; the only warning allowed is the one every glTF with a normal map and no
/// tangents gets (the client makes MikkTSpace tangents, as glTF says).
fn assert_validator_passes(files: &[PathBuf]) {
    for v in validator::validate(files) {
        let warnings: Vec<&(String, u64, String, String)> = v.messages.iter().filter(|m| m.1 <= 1).collect();
        assert_eq!(v.errors, 0, "{}: {warnings:?}", v.file);
        assert!(warnings.iter().all(|m| m.0 == "MESH_PRIMITIVE_GENERATED_TANGENT_SPACE"), "{}: {warnings:?}", v.file);
    }
}

#[test]
fn mixamo_materials_and_textures_come_through_into_the_glb() {
    let facts = facts();
    let dir = validator::scratch("fbx-materials");
    let base = facts["mixamo"]["source"]["base_color"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect::<Vec<_>>();
    let mut written = Vec::new();
    for rel in ["mixamo/mixamo_walk_embedded.fbx", "mixamo/mixamo_walk_separate/mixamo_walk_separate.fbx"] {
        let file = &facts["mixamo"]["files"][rel];
        // The PNGs' digests as measured: embedded bytes, or the files beside.
        let digest = |property: &str| -> String {
            let t = file["textures"].as_array().unwrap().iter().find(|t| t["property"] == property).unwrap();
            match t["embedded_sha256"].as_str() {
                Some(s) => s.to_string(),
                None => file["files_beside"][t["RelativeFilename"].as_str().unwrap()].as_str().unwrap().to_string(),
            }
        };
        let (colour_sha, normal_sha) = (digest("DiffuseColor"), digest("NormalMap"));
        for command in ["loop", "convert", "loop-root-motion"] {
            let stem = Path::new(rel).file_stem().unwrap().to_string_lossy().into_owned();
            let out = dir.join(format!("{stem}_{command}.glb"));
            convert(&fixture(rel), &out, command);
            let what = format!("{rel} ({command})");
            let (doc, bin) = glb(&out);
            let materials = doc["materials"].as_array().unwrap_or_else(|| panic!("{what}: no materials"));
            assert_eq!(materials.len(), 1, "{what}");
            let m = &materials[0];
            assert_eq!(m["name"], "Body", "{what}");
            let pbr = &m["pbrMetallicRoughness"];
            let factor: Vec<f64> =
                pbr["baseColorFactor"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            for c in 0..3 {
                assert!((factor[c] - base[c]).abs() < 1e-6, "{what}: base colour {factor:?}, the file states {base:?}");
            }
            assert_eq!(factor[3], 1.0, "{what}");
            // A Phong material is not metallic.
            assert_eq!(pbr["metallicFactor"].as_f64(), Some(0.0), "{what}");
            assert_eq!(
                texture_image(&doc, &bin, &pbr["baseColorTexture"]["index"]),
                (colour_sha.clone(), "image/png".into()),
                "{what}: base colour"
            );
            assert_eq!(
                texture_image(&doc, &bin, &m["normalTexture"]["index"]),
                (normal_sha.clone(), "image/png".into()),
                "{what}: normal map"
            );
            assert_eq!(doc["images"].as_array().unwrap().len(), 2, "{what}");
            assert_primitives_textured(&doc, 0, &what);
            written.push(out);
        }
    }
    assert_validator_passes(&written);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn textures_beside_an_fbx_are_inputs_and_never_read_from_outside_its_folder() {
    let rel = "mixamo/mixamo_walk_separate/mixamo_walk_separate.fbx";
    let loaded = cyclify::io::read_clip(&fixture(rel)).unwrap();
    let beside: HashSet<PathBuf> = ["Body_BaseColor.png", "Body_Normal.png"]
        .iter()
        .map(|n| std::fs::canonicalize(fixture("mixamo/mixamo_walk_separate").join(n)).unwrap())
        .collect();
    let files: HashSet<PathBuf> = loaded.files().iter().cloned().collect();
    assert!(beside.is_subset(&files), "the textures read are not among the inputs: {files:?}");
    let m = &loaded.meshes[0].materials()[0];
    assert!(m.base_color_texture.is_some() && m.normal_texture.is_some(), "{:?}", loaded.warnings);

    // An output that is a texture read (through a link named as a GLB) is refused, the texture
    // untouched.
    let dir = validator::scratch("fbx-textures-inputs");
    std::fs::copy(fixture(rel), dir.join("walk.fbx")).unwrap();
    for n in ["Body_BaseColor.png", "Body_Normal.png"] {
        std::fs::copy(fixture("mixamo/mixamo_walk_separate").join(n), dir.join(n)).unwrap();
    }
    std::os::unix::fs::symlink(dir.join("Body_Normal.png"), dir.join("out.glb")).unwrap();
    let before = std::fs::read(dir.join("Body_Normal.png")).unwrap();
    let o =
        Command::new(BIN).arg("convert").arg(dir.join("walk.fbx")).arg("-o").arg(dir.join("out.glb")).output().unwrap();
    assert!(!o.status.success(), "an input texture was written over");
    assert!(String::from_utf8_lossy(&o.stderr).contains("refusing to overwrite the input file"), "{o:?}");
    assert_eq!(std::fs::read(dir.join("Body_Normal.png")).unwrap(), before);
    let _ = std::fs::remove_dir_all(&dir);

    // The same FBX in a folder where the textures are links to files outside it: not read.
    let dir = validator::scratch("fbx-textures-outside");
    let inside = dir.join("inside");
    std::fs::create_dir_all(&inside).unwrap();
    std::fs::copy(fixture(rel), inside.join("walk.fbx")).unwrap();
    for n in ["Body_BaseColor.png", "Body_Normal.png"] {
        std::fs::copy(fixture("mixamo/mixamo_walk_separate").join(n), dir.join(n)).unwrap();
        std::os::unix::fs::symlink(dir.join(n), inside.join(n)).unwrap();
    }
    let outside = cyclify::io::read_clip(&inside.join("walk.fbx")).unwrap();
    let m = &outside.meshes[0].materials()[0];
    assert!(m.base_color_texture.is_none() && m.normal_texture.is_none());
    assert!(outside.files().iter().all(|f| !f.to_string_lossy().ends_with(".png")), "{:?}", outside.files());
    assert!(
        outside.warnings.iter().any(|w| w.contains("outside the FBX's folder")),
        "no warning says why: {:?}",
        outside.warnings
    );
    // Without the textures the colour is kept and the conversion still succeeds.
    assert!((m.base_color[0] - 0.9).abs() < 1e-6);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fbx_corners_are_welded_into_shared_vertices() {
    let facts = facts();
    let rel = "mixamo/mixamo_walk_embedded.fbx";
    let control_points = facts["mixamo"]["files"][rel]["meshes"][0]["vertices"].as_u64().unwrap() as usize;
    let triangles = facts["mixamo"]["files"][rel]["meshes"][0]["triangles"].as_u64().unwrap() as usize;
    let loaded = cyclify::io::read_clip(&fixture(rel)).unwrap();
    let mesh = &loaded.meshes[0];
    assert_eq!(mesh.triangle_count(), triangles);
    let n = mesh.positions().len();
    // Fewer vertices than corners; no two vertices alike (welding is complete) ...
    assert!(n < 3 * triangles, "{n} vertices for {} corners", 3 * triangles);
    let key = |v: usize| {
        let q = |x: f32| (x * 1e4).round() as i64;
        let (p, nn, uv) = (mesh.positions()[v], mesh.normals()[v], mesh.uvs()[v]);
        (
            [p.x, p.y, p.z, uv.x, uv.y].map(f32::to_bits),
            [nn.x, nn.y, nn.z].map(q),
            mesh.joints()[v],
            mesh.weights()[v].map(f32::to_bits),
        )
    };
    let distinct: HashSet<_> = (0..n).map(key).collect();
    assert_eq!(distinct.len(), n, "vertices left unwelded");
    // ... and the control points (position with their skin weights) are exactly the file's.
    let points: HashSet<_> = (0..n)
        .map(|v| {
            (mesh.positions()[v].to_array().map(f32::to_bits), mesh.joints()[v], mesh.weights()[v].map(f32::to_bits))
        })
        .collect();
    assert_eq!(points.len(), control_points);
    println!("{rel}: {} corners welded into {n} vertices ({control_points} control points)", 3 * triangles);
}

#[test]
fn cesiumman_fbx_converts_with_the_khronos_image() {
    let clips = common::shared_clips();
    let (source, source_bin) = glb(&clips.join("gltf/khronos-CesiumMan.glb"));
    let source_image = sha256(view_bytes(&source, &source_bin, &source["images"][0]["bufferView"]));
    let dir = validator::scratch("fbx-materials-cesium");
    let mut written = Vec::new();
    for command in ["loop", "convert"] {
        let out = dir.join(format!("CesiumMan_{command}.glb"));
        convert(&fixture("CesiumMan.fbx"), &out, command);
        let (doc, bin) = glb(&out);
        let m = &doc["materials"][0];
        let (image, mime) = texture_image(&doc, &bin, &m["pbrMetallicRoughness"]["baseColorTexture"]["index"]);
        assert_eq!(image, source_image, "{command}: the image is not the Khronos GLB's");
        assert_eq!(mime, source["images"][0]["mimeType"].as_str().unwrap_or("image/png"));
        assert_primitives_textured(&doc, 0, command);
        written.push(out);
    }
    validator::assert_clean(&written);
    let _ = std::fs::remove_dir_all(&dir);
}
