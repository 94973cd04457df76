//! What the benchmarks share: the shared clips and one- and ten-minute takes made from them.
#![allow(dead_code)]

use cyclify::model::Clip;
use std::path::PathBuf;

/// `../shared/clips` beside the checkout, or `$CYCLIFY_CLIPS`.
pub fn clips_dir() -> PathBuf {
    let dir = std::env::var_os("CYCLIFY_CLIPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/clips"));
    assert!(dir.is_dir(), "the benchmarks need the shared clips at {}", dir.display());
    dir
}

/// A shared clip by its path below the clip folder.
pub fn clip(rel: &str) -> Clip {
    cyclify::io::read_clip(&clips_dir().join(rel)).unwrap_or_else(|e| panic!("{e}")).clip
}

/// The largest shared clip (3.1 MB, 20.8 s at 120 fps).
pub const LARGEST: &str = "animation-toolkit/nikki/120_Nikki_SlowWalk.bvh";

/// A one-minute take at 120 fps: the largest clip three times over (62 s).
pub fn one_minute_take() -> Clip {
    repeated_take(3)
}

/// A ten-minute take at 120 fps: the largest clip 29 times over (603 s, 72,000 frames).
pub fn ten_minute_take() -> Clip {
    repeated_take(29)
}

/// The largest clip `times` times over.
fn repeated_take(times: usize) -> Clip {
    let c = clip(LARGEST);
    let mut rotations = Vec::new();
    let mut translations = Vec::new();
    for _ in 0..times {
        rotations.extend_from_slice(c.rotations());
        translations.extend_from_slice(c.translations());
    }
    Clip::new(c.skeleton_arc().clone(), c.frame_time_secs(), rotations, translations).expect("repeated clip")
}
