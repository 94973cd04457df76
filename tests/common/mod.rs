//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared clip folder (`../shared/clips` beside the checkout, or `$CYCLIFY_CLIPS`).
/// Tests that need it fail, with this message, when it is missing: CI always has it.
pub fn shared_clips() -> PathBuf {
    let dir = std::env::var_os("CYCLIFY_CLIPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/clips"));
    assert!(
        dir.is_dir(),
        "this test needs the shared motion-capture clips at {} (set CYCLIFY_CLIPS to another folder)",
        dir.display()
    );
    dir
}

/// Every `.bvh` file below the shared clip folder, sorted.
pub fn all_shared_clips() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![shared_clips()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read clip folder").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "bvh") {
                out.push(p);
            }
        }
    }
    out.sort();
    assert!(
        out.len() >= 40,
        "expected the 44 shared clips, found {}",
        out.len()
    );
    out
}

/// The walks, runs, dashes and walk-backs among the shared clips (by their SOURCES.md
/// descriptions), relative to the clip folder.
pub const GAIT_CLIPS: &[&str] = &[
    "animation-toolkit/cmu-style-loops/142_08_EDIT_LOOP.bvh",
    "animation-toolkit/cmu-style-loops/AverageWalk_LOOP.bvh",
    "animation-toolkit/cmu-style-loops/neutral_1_EDIT_LOOP.bvh",
    "animation-toolkit/mixamo/WarrokRun.bvh",
    "animation-toolkit/mixamo/standard_run.bvh",
    "animation-toolkit/mixamo/walking.bvh",
    "animation-toolkit/nikki/120_Nikki_FastWalk.bvh",
    "animation-toolkit/nikki/120_Nikki_MedWalk.bvh",
    "animation-toolkit/nikki/120_Nikki_SlowWalk.bvh",
    "bandai-namco/dataset-1/dataset-1_dash_happy_001.bvh",
    "bandai-namco/dataset-1/dataset-1_run_happy_001.bvh",
    "bandai-namco/dataset-1/dataset-1_run_normal_001.bvh",
    "bandai-namco/dataset-1/dataset-1_walk-back_normal_001.bvh",
    "bandai-namco/dataset-1/dataset-1_walk-back_old_001.bvh",
    "bandai-namco/dataset-1/dataset-1_walk_normal_001.bvh",
    "bandai-namco/dataset-1/dataset-1_walk_not-confident_001.bvh",
    "bandai-namco/dataset-1/dataset-1_walk_old_001.bvh",
    "bandai-namco/dataset-1/dataset-1_walk_proud_001.bvh",
    "bandai-namco/dataset-2/dataset-2_run_elderly_001.bvh",
    "bandai-namco/dataset-2/dataset-2_run_normal_001.bvh",
    "bandai-namco/dataset-2/dataset-2_walk-turn-left_feminine_001.bvh",
    "bandai-namco/dataset-2/dataset-2_walk_elderly_001.bvh",
    "bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh",
    "cmu-bvh11/131_01.bvh",
    "deep-motion-editing/example.bvh",
    "deep-motion-editing/xia_test/angry_13_000.bvh",
    "deep-motion-editing/xia_test/neutral_01_000.bvh",
    "deep-motion-editing/xia_test/old_13_000.bvh",
    "deep-motion-editing/xia_test/strutting_01_000.bvh",
    "pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh",
];
