//! Key events on every walk, run, dash and walk-back of the shared clips, checked against the
//! foot contacts found from foot height and speed.

mod common;

use cyclify::events::{EventKind, EventOptions, Side, analyse, contact_onsets};
use cyclify::io::read_clip;
use cyclify::kinematics::forward_kinematics;

const TOLERANCE_SECS: f64 = 0.1;
/// The gait clips on which the foot-distance maximum, which the spec makes the strike, lies more
/// than 100 ms from the contact onset for more than 5% of strikes or 10% of onsets; any other
/// clip below the per-clip target is a regression.
const BELOW_TARGET: [&str; 5] = [
    // In place, 25 frames: D peaks at push-off, 118 ms before the other foot lands.
    "animation-toolkit/mixamo/WarrokRun.bvh",
    // D creeps up while both feet are down (peak 104 ms after the heel lands); a closing step.
    "animation-toolkit/nikki/120_Nikki_MedWalk.bvh",
    // Hesitant short steps: D peaks when the other foot lifts, 0.2 to 0.5 s later.
    "animation-toolkit/nikki/120_Nikki_SlowWalk.bvh",
    // Backward steps land toe first; D peaks at heel-down, 105 to 118 ms later.
    "bandai-namco/dataset-1/dataset-1_walk-back_old_001.bvh",
    // Stylised start-walk-stop: slides and high steps; only the four-step walk is gait.
    "cmu-bvh11/131_01.bvh",
];

struct Row {
    name: String,
    strikes: usize,
    good: usize,
    onsets: usize,
    found: usize,
}

#[test]
fn strikes_match_contact_onsets_on_gait_clips() {
    let dir = common::shared_clips();
    let mut rows = Vec::new();
    for rel in common::GAIT_CLIPS {
        let file = read_clip(&dir.join(rel)).unwrap_or_else(|e| panic!("{e}"));
        let clip = &file.clip;
        let dt = clip.frame_time_secs();
        let poses = forward_kinematics(clip);
        let a = analyse(clip, &poses, &EventOptions::default()).unwrap();
        let onsets = |side| {
            let flags = if side == Side::Left { &a.contacts.left } else { &a.contacts.right };
            contact_onsets(flags).into_iter().map(|f| f as f64 * dt).collect::<Vec<_>>()
        };
        let (on_l, on_r) = (onsets(Side::Left), onsets(Side::Right));
        let strikes: Vec<_> = a.events.iter().filter(|e| e.kind == EventKind::Strike).collect();
        let good = strikes
            .iter()
            .filter(|e| {
                let on = if e.side == Some(Side::Left) { &on_l } else { &on_r };
                on.iter().any(|t| (t - e.t_secs).abs() <= TOLERANCE_SECS)
            })
            .count();
        // Onsets too near either end of the clip cannot have an extremum detected beside them.
        let duration = clip.duration_secs();
        let mut onset_count = 0;
        let mut found = 0;
        for (side, on) in [(Side::Left, &on_l), (Side::Right, &on_r)] {
            for t in on.iter().filter(|t| **t > TOLERANCE_SECS && **t < duration - TOLERANCE_SECS) {
                onset_count += 1;
                if strikes.iter().any(|e| e.side == Some(side) && (e.t_secs - t).abs() <= TOLERANCE_SECS) {
                    found += 1;
                }
            }
        }
        rows.push(Row { name: rel.to_string(), strikes: strikes.len(), good, onsets: onset_count, found });
    }
    println!("| clip | strikes | within 100 ms of a contact onset | contact onsets | found |");
    println!("|---|---|---|---|---|");
    let mut below = Vec::new();
    let (mut ts, mut tg, mut to, mut tf) = (0, 0, 0, 0);
    for r in &rows {
        let precision = if r.strikes == 0 { 0.0 } else { r.good as f64 / r.strikes as f64 };
        let recall = if r.onsets == 0 { 1.0 } else { r.found as f64 / r.onsets as f64 };
        println!(
            "| {} | {} | {} ({:.0}%) | {} | {} ({:.0}%) |",
            r.name,
            r.strikes,
            r.good,
            100.0 * precision,
            r.onsets,
            r.found,
            100.0 * recall
        );
        (ts, tg, to, tf) = (ts + r.strikes, tg + r.good, to + r.onsets, tf + r.found);
        if precision < 0.95 || recall < 0.90 {
            below.push((r.name.clone(), format!("{}: precision {:.2}, recall {:.2}", r.name, precision, recall)));
        }
    }
    let (precision, recall) = (tg as f64 / ts as f64, tf as f64 / to as f64);
    println!("| all | {ts} | {tg} ({:.1}%) | {to} | {tf} ({:.1}%) |", 100.0 * precision, 100.0 * recall);
    let lines: Vec<&str> = below.iter().map(|(_, line)| line.as_str()).collect();
    println!("below the per-clip target (95% / 90%):\n{}", lines.join("\n"));
    assert!(precision >= 0.95 && recall >= 0.90, "over all gait clips: precision {precision:.3}, recall {recall:.3}");
    let regressions: Vec<&str> = below
        .iter()
        .filter(|(name, _)| !BELOW_TARGET.contains(&name.as_str()))
        .map(|(_, line)| line.as_str())
        .collect();
    assert!(regressions.is_empty(), "below the per-clip target:\n{}", regressions.join("\n"));
}

/// The Bandai walk starts standing still: the foot distance has a maximum there, but no foot
/// lands, so it is not a strike. The first strike is the first step's (the right foot lifts
/// at 0.55 s and lands at 0.98 s).
#[test]
fn standing_before_the_first_step_is_not_a_strike() {
    let file = read_clip(&common::shared_clips().join("bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh"))
        .unwrap_or_else(|e| panic!("{e}"));
    let a = analyse(&file.clip, &forward_kinematics(&file.clip), &EventOptions::default()).unwrap();
    assert!(a.is_gait);
    let first_max = a.events.iter().find(|e| e.is_max).unwrap();
    assert!(first_max.t_secs < 0.5 && first_max.kind == EventKind::Extremum && first_max.side.is_none());
    let first = a.events.iter().find(|e| e.kind == EventKind::Strike).unwrap();
    assert_eq!(first.side, Some(Side::Right));
    assert!((first.t_secs - 1.0).abs() < 0.1, "first strike at {}", first.t_secs);
}

/// CMU 131_01 (bundled) stands, steps and slides in a stylised way, then walks four steps
/// (from about 4.6 s to 6.2 s) and stops: not gait as a whole, but the walk inside it is
/// labelled as gait with alternating feet, and it holds a complete cycle.
#[test]
fn the_walk_inside_a_stylised_take_is_labelled_as_gait() {
    let file = read_clip(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/131_01.bvh"))).unwrap();
    let a = analyse(&file.clip, &forward_kinematics(&file.clip), &EventOptions::default()).unwrap();
    assert!(!a.is_gait);
    let strikes: Vec<_> = a.events.iter().filter(|e| e.kind == EventKind::Strike).collect();
    assert!(strikes.len() >= 4, "{strikes:?}");
    assert!(strikes.iter().all(|e| e.t_secs > 4.0 && e.t_secs < 6.5), "{strikes:?}");
    assert!(strikes.windows(2).all(|w| w[0].side != w[1].side), "{strikes:?}");
    assert!(a.cycles.iter().any(|c| c.start_secs > 4.0 && c.end_secs < 6.5));
    // Outside the walk, extrema without a side.
    assert!(a.events.iter().filter(|e| e.t_secs < 4.0).all(|e| e.kind == EventKind::Extremum && e.side.is_none()));
}
