//! Writes `FILE.ours.json` beside each glTF file named: the joint world positions of its last
//! animation (the loop cyclify added) on every key, as cyclify reads them, for
//! `scripts/check_engines.sh` to compare with what other loaders make of the file.

fn main() -> anyhow::Result<()> {
    for arg in std::env::args().skip(1) {
        let path = std::path::Path::new(&arg);
        let first = cyclify::io::read_clip(path)?;
        let last = first.animations.len().saturating_sub(1);
        let choice = Some(cyclify::formats::AnimationChoice::Index(last));
        let file =
            cyclify::io::read_clip_with(path, &cyclify::formats::SceneReadOptions { animation: choice, fps: None })?;
        let poses = cyclify::kinematics::forward_kinematics(&file.clip);
        let frames: Vec<Vec<[f32; 3]>> = (0..file.clip.frame_count())
            .map(|k| poses.frame_positions(k).iter().map(|v| v.to_array()).collect())
            .collect();
        let names: Vec<&str> = file.clip.skeleton().joints().iter().map(|j| j.name.as_str()).collect();
        let doc = serde_json::json!({
            "animation": file.animations[last].name,
            "fps": 1.0 / file.clip.frame_time_secs(),
            "names": names,
            "frames": frames,
        });
        std::fs::write(format!("{arg}.ours.json"), serde_json::to_vec(&doc)?)?;
    }
    Ok(())
}
