//! Materials and base-colour textures as the readers find them, against an independent
//! exporter: CesiumMan's GLB (the Khronos sample) and the FBX Blender made of it with the
//! texture embedded (`tests/fixtures/CesiumMan.fbx`). Both must give the same image and, at the
//! same place on the mesh, the same texture coordinate (FBX counts v up the image, glTF down).

mod common;

use cyclify::io::read_clip;
use glam::{Mat3, Vec3};
use std::path::PathBuf;

/// The 24 rotations that take the axes onto the axes.
fn axis_rotations() -> Vec<Mat3> {
    let axes = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z];
    let mut out = Vec::new();
    for a in axes {
        for b in axes {
            if a.dot(b).abs() < 0.5 {
                out.push(Mat3::from_cols(a, b, a.cross(b)));
            }
        }
    }
    out
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

#[test]
fn the_glb_and_the_fbx_of_cesiumman_give_the_same_texture_at_the_same_places() {
    let glb = read_clip(&common::shared_clips().join("gltf/khronos-CesiumMan.glb")).unwrap();
    let fbx = read_clip(&fixture("CesiumMan.fbx")).unwrap();
    assert!(fbx.warnings.is_empty(), "{:?}", fbx.warnings);
    for (what, file) in [("GLB", &glb), ("FBX", &fbx)] {
        let m = &file.meshes[0];
        assert!(!m.uvs().is_empty(), "{what}: no texture coordinates");
        let textured: Vec<_> = m.materials().iter().filter_map(|x| x.base_color_texture.clone()).collect();
        assert_eq!(textured.len(), 1, "{what}: {} textured materials", textured.len());
        let parts = m.parts();
        assert_eq!(parts.iter().map(|p| p.index_count as usize).sum::<usize>(), m.indices().len());
    }
    let texture = |f: &cyclify::io::LoadedClip| {
        f.meshes[0].materials().iter().find_map(|m| m.base_color_texture.clone()).unwrap()
    };
    let (a, b) = (texture(&glb), texture(&fbx));
    assert_eq!((a.image.width(), a.image.height()), (b.image.width(), b.image.height()));
    // The same texels (Blender embeds the image it read; a re-encoded JPEG may differ a little).
    let diff: u64 = a.image.pixels().iter().zip(b.image.pixels()).map(|(x, y)| x.abs_diff(*y) as u64).sum();
    let mean = diff as f64 / a.image.pixels().len() as f64;
    assert!(mean < 2.0, "the images differ by {mean:.2} a channel on average");
    // At the same place of the bind-pose mesh, the same texture coordinate: for every 50th FBX
    // vertex, the GLB vertex nearest it (seams aside, where one place has two coordinates).
    // The GLB's character stands along its own Z, the FBX's along Y: the GLB's positions are
    // turned by the axis rotation that makes the two bounding boxes agree.
    let (mg, mf) = (&glb.meshes[0], &fbx.meshes[0]);
    let bounds = |ps: &[Vec3]| {
        ps.iter()
            .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
    };
    let (flo, fhi) = bounds(mf.positions());
    let turned: Vec<Vec3> = axis_rotations()
        .into_iter()
        .map(|r| mg.positions().iter().map(|p| r * *p).collect::<Vec<Vec3>>())
        .min_by(|a, b| {
            let err = |ps: &[Vec3]| {
                let (lo, hi) = bounds(ps);
                lo.distance(flo) + hi.distance(fhi)
            };
            err(a).total_cmp(&err(b))
        })
        .unwrap();
    let (glo, ghi) = bounds(&turned);
    assert!(
        glo.distance(flo) + ghi.distance(fhi) < 1e-3,
        "no axis rotation lines the meshes up: {glo:?}..{ghi:?} vs {flo:?}..{fhi:?}"
    );
    let (mut close, mut total) = (0, 0);
    for v in (0..mf.positions().len()).step_by(50) {
        let p = mf.positions()[v];
        let nearest =
            (0..turned.len()).min_by(|x, y| turned[*x].distance(p).total_cmp(&turned[*y].distance(p))).unwrap();
        if turned[nearest].distance(p) > 1e-3 {
            continue;
        }
        total += 1;
        if mg.uvs()[nearest].distance(mf.uvs()[v]) < 1e-3 {
            close += 1;
        }
    }
    assert!(total > 50, "only {total} FBX vertices found in the GLB's mesh");
    assert!(close * 10 >= total * 9, "{close} of {total} vertices have the GLB's texture coordinate");
}
