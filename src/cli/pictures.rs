//! What the page draws of a loop, measured from the joint positions: the foot-distance curve
//! around the seam, a strip of poses either side of it and, for a clip's detail, the curves
//! over two plays and the frames of the loop and of the raw cut for the animated preview.
//!
//! Poses are pose features (the body joints relative to the root's ground position, turned to
//! the heading of each frame, in body heights: see `Rig::features_at`) seen from the side:
//! across the heading (forward) and up. Stick figures keep the joints at least
//! [`MIN_BONE`] body heights from their kept parent (fingers and the like are folded into the
//! hand), so a 65-joint Mixamo rig draws as plainly as a 22-joint one.

use crate::cyclify::{Cyclifier, CyclifyReport, Piece, features_with};
use crate::kinematics::forward_kinematics;
use crate::model::JointId;
use base64::Engine as _;
use glam::Vec3;

/// The shortest bone drawn, body heights.
pub const MIN_BONE: f32 = 0.035;
/// Poses either side of the seam in a row's strip.
pub const STRIP_POSES: usize = 3;
/// Half the span of a row's curve around the seam, seconds.
pub const ROW_CURVE_SECS: f64 = 0.5;
/// Samples either side of the seam in a row's curve, at most.
const ROW_CURVE_SAMPLES: usize = 24;
/// The preview's rate, at most, and its samples of one loop, at most.
const PREVIEW_FPS: f64 = 60.0;
const PREVIEW_SAMPLES: usize = 480;
/// Points of a detail curve over two plays, at most.
const DETAIL_SAMPLES: usize = 400;

/// A table row's pictures: values as base64 of signed bytes, hundredths of body height.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RowPictures {
    /// Each drawn joint's parent among the drawn joints (-1 for the root).
    pub bones: Vec<i16>,
    /// Foot distance around the seam (`before`: the raw cut played twice; `after`: the loop),
    /// `curve_samples` samples, the seam between sample `curve_seam - 1` and `curve_seam`.
    pub curve_before: String,
    pub curve_after: String,
    pub curve_seam: usize,
    /// Seconds between two curve samples.
    pub curve_step_secs: f32,
    /// [`STRIP_POSES`] poses before the seam and as many after, each joint (forward, up).
    pub strip_before: String,
    pub strip_after: String,
    /// Frames between two poses of the strip.
    pub strip_step: usize,
}

/// A clip's detail pictures (written to the page's detail file).
#[derive(Clone, Debug, serde::Serialize)]
pub struct DetailPictures {
    /// Foot distance and pose change per frame over two plays, before (raw cut) and after
    /// (loop), body heights, `plot_step_secs` apart; the seams at `seam_before`, `seam_after`.
    pub distance_before: Vec<f32>,
    pub distance_after: Vec<f32>,
    pub change_before: Vec<f32>,
    pub change_after: Vec<f32>,
    pub seam_before: usize,
    pub seam_after: usize,
    pub plot_step_secs_before: f64,
    pub plot_step_secs_after: f64,
    /// One play of the loop and of the raw cut, thousandths of body height as base64 of
    /// little-endian i16 (forward, up per drawn joint), at `preview_fps_*` frames a second.
    pub preview_after: String,
    pub preview_before: String,
    pub preview_fps_after: f64,
    pub preview_fps_before: f64,
    pub bones: Vec<i16>,
}

/// The joints a stick figure draws: indices into `rig.body_joints`, and each one's parent
/// among them (-1 for the first).
fn stick_joints(cyclifier: &Cyclifier) -> (Vec<usize>, Vec<i16>) {
    let rig = &cyclifier.rig;
    let sk = cyclifier.clip.skeleton();
    let scale = rig.body.height.max(1e-9).recip();
    // Rest positions in the skeleton's space.
    let mut rest = vec![Vec3::ZERO; sk.len()];
    for j in 0..sk.len() {
        let id = JointId(j);
        rest[j] = sk.parent(id).map_or(Vec3::ZERO, |p| rest[p.0]) + sk.joint(id).offset;
    }
    let mut must = vec![rig.root, rig.body.feet.left, rig.body.feet.right, rig.body.pelvis];
    must.extend(rig.body.head);
    if let Some((l, r)) = rig.hands {
        must.extend([l, r]);
    }
    let mut kept: Vec<usize> = Vec::new();
    let mut parents: Vec<i16> = Vec::new();
    // The drawn joint each body joint hangs from (itself when drawn).
    let mut anchor: std::collections::HashMap<JointId, usize> = std::collections::HashMap::new();
    for (i, &j) in rig.body_joints.iter().enumerate() {
        let parent_anchor = sk.parent(j).and_then(|p| anchor.get(&p).copied());
        let keep = match parent_anchor {
            None => true,
            Some(a) => {
                let from = rig.body_joints[kept[a]];
                must.contains(&j) || (rest[j.0] - rest[from.0]).length() * scale >= MIN_BONE
            }
        };
        if keep {
            parents.push(parent_anchor.map_or(-1, |a| a as i16));
            kept.push(i);
            anchor.insert(j, kept.len() - 1);
        } else if let Some(a) = parent_anchor {
            anchor.insert(j, a);
        }
    }
    (kept, parents)
}

/// Features of a piece played twice (the seam at frame `L`). Pose features are relative to the
/// root's ground position and heading, so the second play's are the first's: one play is
/// measured and repeated.
fn two_plays(cyclifier: &Cyclifier, piece: &Piece) -> Option<Vec<Vec<Vec3>>> {
    let poses = forward_kinematics(&piece.clip);
    let one = features_with(&cyclifier.rig, &piece.clip, &poses);
    if one.is_empty() {
        return None;
    }
    Some(one.iter().chain(one.iter()).cloned().collect())
}

fn foot_distance(cyclifier: &Cyclifier, features: &[Vec<Vec3>]) -> Vec<f32> {
    let rig = &cyclifier.rig;
    let find = |j: JointId| rig.body_joints.iter().position(|b| *b == j);
    match (find(rig.body.feet.left), find(rig.body.feet.right)) {
        (Some(l), Some(r)) => features.iter().map(|f| (f[l] - f[r]).length()).collect(),
        _ => vec![0.0; features.len()],
    }
}

/// Mean joint movement from each frame to the next (the last frame's is the previous one's).
fn pose_change(features: &[Vec<Vec3>]) -> Vec<f32> {
    let mut out: Vec<f32> = features
        .windows(2)
        .map(|w| {
            let n = w[0].len().max(1) as f32;
            w[0].iter().zip(&w[1]).map(|(a, b)| (*a - *b).length()).sum::<f32>() / n
        })
        .collect();
    if let Some(last) = out.last().copied() {
        out.push(last);
    }
    out
}

fn bytes_b64(values: impl IntoIterator<Item = f32>) -> String {
    let bytes: Vec<u8> = values.into_iter().map(|v| (v * 100.0).round().clamp(-127.0, 127.0) as i8 as u8).collect();
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn shorts_b64(values: impl IntoIterator<Item = f32>) -> String {
    let mut bytes = Vec::new();
    for v in values {
        bytes.extend_from_slice(&((v * 1000.0).round().clamp(-32767.0, 32767.0) as i16).to_le_bytes());
    }
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// One pose seen from the side: (forward, up) of each drawn joint.
fn side(cyclifier: &Cyclifier, pose: &[Vec3], kept: &[usize]) -> impl Iterator<Item = f32> {
    let (fwd, up) = (cyclifier.rig.reference_forward, cyclifier.rig.up);
    kept.iter().flat_map(move |&i| [pose[i].dot(fwd), pose[i].dot(up)]).collect::<Vec<_>>().into_iter()
}

/// Every `step`-th value, at most `max` of them, the seam index mapped.
fn sampled<T: Copy>(values: &[T], step: usize) -> Vec<T> {
    values.iter().step_by(step.max(1)).copied().collect()
}

/// The pictures of one clip's loop: the row's and the detail's.
pub fn pictures(cyclifier: &Cyclifier, report: &CyclifyReport) -> Option<(RowPictures, DetailPictures)> {
    let (kept, bones) = stick_joints(cyclifier);
    let dt = cyclifier.clip.frame_time_secs();
    let before = two_plays(cyclifier, &report.raw)?;
    let after = two_plays(cyclifier, &report.result)?;
    let (lb, la) = (report.raw.clip.frame_count(), report.result.clip.frame_count());
    let (db, da) = (foot_distance(cyclifier, &before), foot_distance(cyclifier, &after));
    // The row's curve: the same span either side of both seams.
    let half = ((ROW_CURVE_SECS / dt).round() as usize).min(lb.min(la)).max(1);
    let step = half.div_ceil(ROW_CURVE_SAMPLES).max(1);
    let around = |d: &[f32], seam: usize| -> Vec<f32> {
        let mut out: Vec<f32> = (1..=half / step).rev().map(|k| d[seam - k * step]).collect();
        out.extend((0..half / step).map(|k| d[(seam + k * step).min(d.len() - 1)]));
        out
    };
    let strip_step = ((1.0 / (30.0 * dt)).round() as usize).max(1);
    let strip = |f: &[Vec<Vec3>], seam: usize| -> String {
        let frames = (1..=STRIP_POSES)
            .rev()
            .map(|k| seam.saturating_sub(k * strip_step))
            .chain((0..STRIP_POSES).map(|k| (seam + k * strip_step).min(f.len() - 1)));
        bytes_b64(frames.flat_map(|k| side(cyclifier, &f[k], &kept)).collect::<Vec<_>>())
    };
    let row = RowPictures {
        bones: bones.clone(),
        curve_before: bytes_b64(around(&db, lb)),
        curve_after: bytes_b64(around(&da, la)),
        curve_seam: half / step,
        curve_step_secs: (step as f64 * dt) as f32,
        strip_before: strip(&before, lb),
        strip_after: strip(&after, la),
        strip_step,
    };
    let plot_step = |n: usize| n.div_ceil(DETAIL_SAMPLES).max(1);
    let (sb, sa) = (plot_step(db.len()), plot_step(da.len()));
    let round = |v: Vec<f32>| v.into_iter().map(|x| (x * 1e4).round() / 1e4).collect::<Vec<_>>();
    let preview_step = |n: usize| n.div_ceil(PREVIEW_SAMPLES).max((1.0 / (PREVIEW_FPS * dt)).round() as usize).max(1);
    let (pb, pa) = (preview_step(lb), preview_step(la));
    let preview = |f: &[Vec<Vec3>], n: usize, step: usize| -> String {
        shorts_b64((0..n).step_by(step).flat_map(|k| side(cyclifier, &f[k], &kept)).collect::<Vec<_>>())
    };
    let detail = DetailPictures {
        distance_before: round(sampled(&db, sb)),
        distance_after: round(sampled(&da, sa)),
        change_before: round(sampled(&pose_change(&before), sb)),
        change_after: round(sampled(&pose_change(&after), sa)),
        seam_before: lb.div_ceil(sb),
        seam_after: la.div_ceil(sa),
        plot_step_secs_before: sb as f64 * dt,
        plot_step_secs_after: sa as f64 * dt,
        preview_after: preview(&after, la, pa),
        preview_before: preview(&before, lb, pb),
        preview_fps_after: 1.0 / (pa as f64 * dt),
        preview_fps_before: 1.0 / (pb as f64 * dt),
        bones,
    };
    Some((row, detail))
}
