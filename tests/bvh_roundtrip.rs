//! Read, write, read on every shared clip gives the same model-space joint positions.

mod common;

use cyclify::events::EventOptions;
use cyclify::formats::{read_bvh, write_bvh};
use cyclify::kinematics::{Body, forward_kinematics};

#[test]
fn every_shared_clip_round_trips_within_1e5_of_body_height() {
    let clips = common::all_shared_clips();
    let mut worst = 0f32;
    for path in &clips {
        let bytes = std::fs::read(path).unwrap();
        let first = read_bvh(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(first.warnings.is_empty(), "{}: {:?}", path.display(), first.warnings);
        let text = write_bvh(&first.clip);
        let second = read_bvh(text.as_bytes()).unwrap_or_else(|e| panic!("{} (written): {e}", path.display()));
        let (a, b) = (&first.clip, &second.clip);
        assert_eq!(a.frame_count(), b.frame_count());
        assert_eq!(a.skeleton().joints(), b.skeleton().joints(), "{}: hierarchy and channel layout", path.display());
        assert!((a.frame_time_secs() - b.frame_time_secs()).abs() < 1e-12);
        let pa = forward_kinematics(a);
        let pb = forward_kinematics(b);
        let height = Body::measure(a, &pa, &EventOptions::default().feet).unwrap().height;
        let err = pa.positions().iter().zip(pb.positions()).map(|(x, y)| x.distance(*y)).fold(0f32, f32::max) / height;
        assert!(err < 1e-5, "{}: worst joint moved {err:e} of body height", path.display());
        worst = worst.max(err);
    }
    println!("{} clips, worst round-trip error {worst:e} of body height", clips.len());
}

#[test]
fn written_euler_angles_never_jump_by_half_a_turn() {
    let dir = common::shared_clips();
    // Both clips have angles that wrap through +/-180 degrees.
    for rel in
        ["cmu-bvh11/131_01.bvh", "animation-toolkit/mixamo/WarrokRun.bvh", "animation-toolkit/mixamo/gangnam_style.bvh"]
    {
        let clip = read_bvh(&std::fs::read(dir.join(rel)).unwrap()).unwrap().clip;
        let text = write_bvh(&clip);
        let rows: Vec<Vec<f64>> = text
            .lines()
            .skip_while(|l| !l.starts_with("Frame Time"))
            .skip(1)
            .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
            .collect();
        let mut worst = 0f64;
        for w in rows.windows(2) {
            for (x, y) in w[0].iter().zip(&w[1]) {
                worst = worst.max((x - y).abs());
            }
        }
        // Position channels are in file units; rotations in degrees. None of these clips moves
        // a joint by 180 degrees, or its root by 180 units, in one frame.
        assert!(worst < 180.0, "{rel}: a channel jumps by {worst} between frames");
    }
}

#[test]
fn bundled_asset_reads() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/131_01.bvh");
    let clip = read_bvh(&std::fs::read(path).unwrap()).unwrap().clip;
    assert_eq!(clip.frame_count(), 994);
    assert_eq!(clip.skeleton().len(), 31);
}
