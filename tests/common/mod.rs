//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

pub mod fbx;
pub mod quad;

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
    assert!(out.len() >= 40, "expected the 44 shared clips, found {}", out.len());
    out
}

/// The walks, runs, dashes and walk-backs among the shared clips (by their SOURCES.md
/// descriptions), relative to the clip folder.
/// Whether a shared clip (path relative to the shared folder) is a gait clip: one of
/// [`GAIT_CLIPS`], or a `bandai-namco/sample/` clip whose motion kind (`dataset-N_KIND_...`) is
/// a walk, run or dash.
pub fn is_gait_clip(rel: &str) -> bool {
    let kind = rel.strip_prefix("bandai-namco/sample/").and_then(|name| name.split('_').nth(1));
    GAIT_CLIPS.contains(&rel) || kind.is_some_and(|k| ["walk", "run", "dash"].iter().any(|g| k.starts_with(g)))
}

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

use cyclify::model::{Channel, Clip, Joint, JointId, Skeleton};
use glam::{Quat, Vec3};
use std::sync::Arc;

/// A procedural two-legged walker with exactly known key events.
///
/// The hips travel along +Z at `speed` while the legs swing about X with
/// `left = amplitude * sin(2 pi t / period)` and `right = -left`. A leg pitched by `a` puts its
/// foot at `z = -leg * sin(a)` from its hip, so the feet are furthest apart (strikes) at
/// `t = period/4 + k period/2` and pass each other (mid-swings) at `t = k period/2`. At
/// `period/4` the left leg is pitched back, so the right foot leads: a right strike; at
/// `3 period/4` a left strike.
pub struct Walker {
    pub period_secs: f64,
    pub fps: f64,
    pub frames: usize,
    pub amplitude: f32,
    pub speed: f32,
    /// Amplitude (relative) of a second harmonic that makes the swing uneven in time (zero
    /// keeps the strikes where the doc says; non-zero makes the walk not time-reversible).
    pub harmonic: f32,
    /// Joint names: hips, left thigh, left shin, left foot, left toe, then the right ones.
    pub names: [&'static str; 9],
}

impl Default for Walker {
    fn default() -> Self {
        Walker {
            period_secs: 1.1,
            fps: 30.0,
            frames: 100,
            amplitude: 0.45,
            speed: 1.2,
            harmonic: 0.0,
            names: [
                "Hips",
                "LeftUpLeg",
                "LeftLeg",
                "LeftFoot",
                "LeftToeBase",
                "RightUpLeg",
                "RightLeg",
                "RightFoot",
                "RightToeBase",
            ],
        }
    }
}

impl Walker {
    pub fn skeleton(&self) -> Arc<Skeleton> {
        let rot = vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
        let mut hips_channels = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
        hips_channels.extend(rot.iter().copied());
        let j =
            |name: &str, parent: Option<usize>, offset: [f32; 3], channels: &Vec<Channel>, end: Option<[f32; 3]>| {
                Joint {
                    name: name.to_string(),
                    parent: parent.map(JointId),
                    offset: Vec3::from(offset),
                    channels: channels.clone(),
                    end_site: end.map(Vec3::from),
                }
            };
        let n = &self.names;
        Arc::new(
            Skeleton::new(vec![
                j(n[0], None, [0.0, 0.0, 0.0], &hips_channels, None),
                j(n[1], Some(0), [0.1, 0.0, 0.0], &rot, None),
                j(n[2], Some(1), [0.0, -0.45, 0.0], &rot, None),
                j(n[3], Some(2), [0.0, -0.45, 0.0], &rot, None),
                j(n[4], Some(3), [0.0, -0.05, 0.12], &rot, Some([0.0, 0.0, 0.05])),
                j(n[5], Some(0), [-0.1, 0.0, 0.0], &rot, None),
                j(n[6], Some(5), [0.0, -0.45, 0.0], &rot, None),
                j(n[7], Some(6), [0.0, -0.45, 0.0], &rot, None),
                j(n[8], Some(7), [0.0, -0.05, 0.12], &rot, Some([0.0, 0.0, 0.05])),
            ])
            .expect("walker skeleton"),
        )
    }

    pub fn left_angle(&self, t: f64) -> f32 {
        let x = std::f64::consts::TAU * t / self.period_secs;
        self.amplitude * (x.sin() as f32 + self.harmonic * (2.0 * x + 0.7).sin() as f32)
    }

    /// The right leg's angle: the left one half a period later (a symmetric gait).
    pub fn right_angle(&self, t: f64) -> f32 {
        self.left_angle(t + 0.5 * self.period_secs)
    }

    pub fn clip(&self) -> Clip {
        let skeleton = self.skeleton();
        let dt = 1.0 / self.fps;
        let mut rotations = Vec::new();
        let mut translations = Vec::new();
        for f in 0..self.frames {
            let t = f as f64 * dt;
            let (a, b) = (self.left_angle(t), self.right_angle(t));
            let q = [Quat::IDENTITY, Quat::from_rotation_x(a), Quat::IDENTITY, Quat::IDENTITY, Quat::IDENTITY];
            rotations.extend_from_slice(&q);
            rotations.extend_from_slice(&[Quat::from_rotation_x(b), Quat::IDENTITY, Quat::IDENTITY, Quat::IDENTITY]);
            translations.push(Vec3::new(0.0, 0.95, self.speed * t as f32));
        }
        Clip::new(skeleton, dt, rotations, translations).expect("walker clip")
    }

    /// True strike times (s) with the striking side, inside the clip.
    pub fn strikes(&self) -> Vec<(f64, cyclify::events::Side)> {
        use cyclify::events::Side;
        let end = self.frames as f64 / self.fps;
        (0..)
            .map(|k| {
                (
                    self.period_secs / 4.0 + k as f64 * self.period_secs / 2.0,
                    if k % 2 == 0 { Side::Right } else { Side::Left },
                )
            })
            .take_while(|(t, _)| *t < end)
            .collect()
    }
}
