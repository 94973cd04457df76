//! Writes `OUT/NAME.ours.json` for each glTF or FBX file named: the world positions of its
//! skinned meshes' vertices on a few frames, as cyclify reads and skins them (the editor draws
//! the same on the GPU), for `scripts/check_meshes.sh` to compare with Blender's own import.
//! Usage: cargo run --release --example mesh_vertices OUT FILE...

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().ok_or_else(|| anyhow::anyhow!("usage: mesh_vertices OUT FILE..."))?);
    for arg in args {
        let path = std::path::Path::new(&arg);
        let file = cyclify::io::read_clip(path)?;
        let poses = cyclify::kinematics::forward_kinematics(&file.clip);
        let n = file.clip.frame_count();
        let frames = [0, n / 3, 2 * n / 3, n - 1];
        let vertices: Vec<Vec<[f32; 3]>> = frames
            .iter()
            .map(|&k| {
                file.meshes
                    .iter()
                    .flat_map(|m| {
                        let matrices = cyclify::kinematics::skinning_matrices(m, &poses, k);
                        cyclify::kinematics::skin_vertices(m, &matrices)
                    })
                    .map(|v| v.to_array())
                    .collect()
            })
            .collect();
        let joints: Vec<Vec<[f32; 3]>> =
            frames.iter().map(|&k| poses.frame_positions(k).iter().map(|v| v.to_array()).collect()).collect();
        let doc = serde_json::json!({
            "file": arg,
            "fps": 1.0 / file.clip.frame_time_secs(),
            "frames": frames,
            "vertices": vertices,
            "joints": joints,
            "names": file.clip.skeleton().joints().iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        });
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        std::fs::write(out.join(format!("{name}.ours.json")), serde_json::to_vec(&doc)?)?;
        println!("{arg}: {} vertices on frames {frames:?}", vertices[0].len());
    }
    Ok(())
}
