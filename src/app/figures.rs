//! The seam figures: one table of rows (name, unit, meaning, which way is better, the bar),
//! so a new figure is one line. The loop's figures are coloured by whether they are better
//! or worse than the raw cut's (before), and marked against the bar where there is one;
//! flags say what the numbers mean for the loop (a turn per loop, a target missed).

use super::EditorApp;
use super::settings::method_description;
use crate::cyclify::{
    COVERAGE_LIMIT, FOOT_LOCK_OFFSET_LIMIT, INTERIOR_POP_LIMIT, KEPT_RATIO, Method, PERIOD_LIMIT, RootMode,
    SeamFigures, TURN_ERROR_LIMIT_DEG, foot_skate_allowed,
};
use egui::Color32;

/// Which way a figure is better.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Better {
    Lower,
    Higher,
    /// Not compared with before (the raw cut is its own reference, or the figure is a fact).
    Neither,
}

/// One row of the table.
pub struct FigureRow {
    pub name: &'static str,
    /// Short: "× med" (times the median step), "% ht" (percent of body height), "ht/s" (body
    /// heights per second); the tooltip says it in full.
    pub unit: &'static str,
    pub tip: &'static str,
    pub value: fn(&SeamFigures) -> f32,
    pub better: Better,
    /// The target the loop should meet (at most it, for `Lower`), from the figures.
    pub bar: Option<fn(&SeamFigures) -> f32>,
    pub decimals: usize,
    /// Removed from an in-place output (travel and turn).
    pub travel: bool,
}

pub const ROWS: &[FigureRow] = &[
    FigureRow {
        name: "seam step",
        unit: "× med",
        tip: "Pose change across the seam (last frame to first) over the median pose change between frames inside the loop. About 1 for a perfect loop.",
        value: |f| f.step_ratio,
        better: Better::Lower,
        bar: Some(|f| f.class.step_limit()),
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "seam accel",
        unit: "× p95",
        tip: "The larger second difference of the pose across the seam over the 95th percentile inside the loop. At most about 1 for a loop without a pop.",
        value: |f| f.accel_ratio,
        better: Better::Lower,
        bar: Some(|f| f.class.accel_limit()),
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "worst joint",
        unit: "× med",
        tip: "The seam step of the single worst joint (joints that barely move are measured against a tenth of the whole pose's median step).",
        value: |f| f.max_joint_step_ratio,
        better: Better::Lower,
        bar: None,
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "deviation",
        unit: "% ht",
        tip: "Mean distance of the loop from the original cycle at the same phase, in percent of body height. The raw cut is the original, so it has none. Not part of the bar (a loop may start elsewhere or be retimed); pose deviation is.",
        value: |f| f.deviation,
        better: Better::Neither,
        bar: None,
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "foot skate",
        unit: "ht/s",
        tip: "Mean horizontal speed of planted feet, in body heights per second, over the loop played twice (so the seam is inside). The bar: at most 1.25 times the original cycle's.",
        value: |f| f.foot_skate,
        better: Better::Lower,
        bar: Some(|f| foot_skate_allowed(f.foot_skate_original)),
        decimals: 3,
        travel: false,
    },
    FigureRow {
        name: "range kept",
        unit: "%",
        tip: "Share of rotation channels whose range over the loop stays within the original cycle's range widened by 5 degrees.",
        value: |f| 100.0 * f.joint_range_ok,
        better: Better::Higher,
        bar: None,
        decimals: 0,
        travel: false,
    },
    FigureRow {
        name: "travel/loop",
        unit: "ht",
        tip: "How far the root moves in one loop (in the loop's start heading). In place: removed from the output.",
        value: |f| f.loop_delta_distance,
        better: Better::Neither,
        bar: None,
        decimals: 2,
        travel: true,
    },
    FigureRow {
        name: "turn/loop",
        unit: "°",
        tip: "How far the heading turns in one loop. Played in a row, a loop that turns walks in a circle. In place: removed from the output.",
        value: |f| f.loop_delta_yaw_deg,
        better: Better::Neither,
        bar: None,
        decimals: 1,
        travel: true,
    },
    FigureRow {
        name: "interior pop",
        unit: "× p99",
        tip: "The largest pose change between neighbouring frames anywhere in the loop played cyclically (the seam included) over the 99th percentile of the original take's. About 1 or below for a clean loop; above 1.6 a pop is visible.",
        value: |f| f.interior_pop,
        better: Better::Lower,
        bar: Some(|_| INTERIOR_POP_LIMIT),
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "interior accel",
        unit: "× p99",
        tip: "The largest second difference of the pose anywhere in the loop played cyclically over the 99th percentile of the original take's.",
        value: |f| f.interior_accel,
        better: Better::Lower,
        bar: None,
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "turn added",
        unit: "°",
        tip: "The loop's heading change per loop minus the raw cut's, in degrees (its size; the sign is in the command line's table): the turn the loop adds to the capture's own. The bar: 25 degrees. In place: the turn is removed from the output.",
        value: |f| f.turn_error_deg.abs(),
        better: Better::Lower,
        bar: Some(|_| TURN_ERROR_LIMIT_DEG),
        decimals: 1,
        travel: true,
    },
    FigureRow {
        name: "laterality",
        unit: "×",
        tip: "For a one-sided motion (a hand or foot at least 1.5 times as busy as the other in the raw cut): how much busier that same side is in the loop. Kept at 1.2 or more: a left-hand wave stays a left-hand wave. '-' when no limb is one-sided.",
        value: |f| f.laterality.unwrap_or(f32::NAN),
        better: Better::Higher,
        bar: Some(|_| KEPT_RATIO),
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "foot lock",
        unit: "% ht",
        tip: "Where the foot lock holds a planted foot (leg IK): the largest distance between the held foot and where the capture planted it (mid-contact, the same phase of the cycle, relative to the body), in percent of body height. '-' when no foot is held. The bar: 2% (auto never keeps a lock that holds a foot farther away).",
        value: |f| if f.foot_lock_offset > 0.0 { f.foot_lock_offset } else { f32::NAN },
        better: Better::Lower,
        bar: Some(|_| FOOT_LOCK_OFFSET_LIMIT),
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "coverage",
        unit: "",
        tip: "How much of the capture's reach the loop covers: for each hand and foot, the part of its fore-aft and sideways range (relative to the root, over the raw cut and half a cycle either side) that the loop's own range overlaps, averaged. 1 = the loop reaches everywhere the capture did; half a stride covers about half. The bar: 0.9.",
        value: |f| f.coverage,
        better: Better::Higher,
        bar: Some(|_| COVERAGE_LIMIT),
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "period",
        unit: "×",
        tip: "The loop's length over the motion's fundamental period (the lag at which its root-relative poses first come back, not mirrored: a step is not a stride). The bar: 0.9. '-' when the motion has no clear period around the cycle.",
        value: |f| f.period_ratio.unwrap_or(f32::NAN),
        better: Better::Higher,
        bar: Some(|_| PERIOD_LIMIT),
        decimals: 2,
        travel: false,
    },
    FigureRow {
        name: "pose deviation",
        unit: "% ht",
        tip: "Mean distance of the loop's poses from the nearest pose anywhere in the original take, in percent of body height: blind to phase and timing, high for poses the capture never held. The raw cut is the take, so it has none; the bar: 3% for gait, 5% for other motion.",
        value: |f| f.pose_deviation,
        better: Better::Neither,
        bar: Some(|f| f.class.pose_deviation_limit()),
        decimals: 2,
        travel: false,
    },
];

pub const BETTER: Color32 = Color32::from_rgb(90, 200, 120);
pub const WORSE: Color32 = Color32::from_rgb(235, 95, 85);
pub const SAME: Color32 = Color32::from_gray(200);

/// How the loop's value compares with the raw cut's: better, worse, or about the same (within
/// 2%, or 0.005 absolute, or the same to the decimals shown); not compared where either does
/// not apply (NaN).
pub fn compare(row: &FigureRow, before: f32, after: f32) -> Option<bool> {
    if before.is_nan() || after.is_nan() {
        return None;
    }
    // Values that read the same in the table are the same.
    let d = row.decimals;
    if format!("{before:.d$}") == format!("{after:.d$}") {
        return None;
    }
    let close = (after - before).abs() <= 0.02 * before.abs().max(after.abs()) + 0.005;
    match row.better {
        _ if close => None,
        Better::Lower => Some(after < before),
        Better::Higher => Some(after > before),
        Better::Neither => None,
    }
}

/// The colour of the loop's value.
pub fn after_color(row: &FigureRow, before: f32, after: f32) -> Color32 {
    match compare(row, before, after) {
        Some(true) => BETTER,
        Some(false) => WORSE,
        None => SAME,
    }
}

/// A turn per loop above this is flagged.
pub const TURN_FLAG_DEG: f32 = 30.0;

pub fn figures_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    ui.heading("Seam figures");
    if let Some(e) = &app.compute_error {
        ui.colored_label(WORSE, format!("No loop: {e}"));
    }
    let Some(c) = &app.computed else {
        if app.compute_error.is_none() && app.document.is_some() {
            ui.label("computing…");
        }
        return;
    };
    let r = &c.report;
    ui.label(format!(
        "cycle {:.2}..{:.2} s ({} frames), {}{}",
        r.cycle.start(),
        r.cycle.end(),
        r.result.clip.frame_count(),
        r.method.name(),
        if c.wrapped { " (the clip played as a loop)" } else { "" }
    ))
    .on_hover_text(method_description(r.method));
    let by_hand = app.document.as_ref().is_some_and(|d| d.settings.method != Method::Auto);
    if by_hand {
        ui.label(format!("why: {} chosen by hand", r.method.name()))
            .on_hover_text("The method was picked in the Method list; choose auto there to let the rule pick");
        if let Some((m, why)) = &c.auto_choice {
            ui.weak(format!("auto would keep {}", m.name())).on_hover_text(format!("auto's rule on this cycle: {why}"));
        }
    } else if !r.reason.is_empty() {
        ui.label(format!("why: {}", r.reason))
            .on_hover_text("why auto chose this method: which figures ruled the others out");
    }
    ui.label(format!("category: mirror {:.3}, reverse {:.3}", r.category.mirror, r.category.reverse)).on_hover_text(
        "Mean pose distance (body heights) of the cycle's second half from its mirrored first half and from its reversed first half: the smaller suits the motion (mirror: walks, runs; reverse: kicks, waves)",
    );
    let in_place = c.root_mode == RootMode::InPlace;
    egui::Grid::new("figures").striped(true).num_columns(5).show(ui, |ui| {
        ui.strong("").on_hover_text("hover a figure for its meaning");
        ui.strong("before").on_hover_text("the raw cut of the cycle");
        ui.strong("after").on_hover_text("the loop: green better than before, red worse, grey about the same");
        ui.strong("bar").on_hover_text("the target the loop should meet");
        ui.strong("unit").on_hover_text("× med: times the median step between frames; × p95: times the 95th percentile; % ht: percent of body height; ht/s: body heights per second; ht: body heights");
        ui.end_row();
        for row in ROWS {
            let (b, a) = ((row.value)(&r.before), (row.value)(&r.after));
            let d = row.decimals;
            ui.label(row.name).on_hover_text(format!("{}\n\nUnit: {}", row.tip, row.unit));
            if row.travel && in_place {
                ui.label("0").on_hover_text("in place: travel and turn are removed from the output");
                ui.label("0").on_hover_text("in place: travel and turn are removed from the output");
                ui.label("");
            } else if a.is_nan() {
                // A figure that does not apply to this loop (laterality without a one-sided limb).
                ui.label("-").on_hover_text("does not apply");
                ui.label("-").on_hover_text("does not apply");
                ui.label("");
            } else {
                if b.is_nan() {
                    ui.label("-").on_hover_text("does not apply");
                } else {
                    ui.label(format!("{b:.d$}"));
                }
                ui.colored_label(after_color(row, b, a), format!("{a:.d$}")).on_hover_text(match compare(row, b, a) {
                    Some(true) => "better than before",
                    Some(false) => "worse than before",
                    None => "about the same as before (or not compared)",
                });
                match row.bar {
                    Some(bar) => {
                        let limit = bar(&r.after);
                        let ok = match row.better {
                            Better::Higher => a >= limit,
                            _ => a <= limit,
                        };
                        ui.colored_label(if ok { BETTER } else { WORSE }, format!("{} {limit:.d$}", if ok { "ok" } else { "over" }))
                            .on_hover_text(if ok { "meets the bar" } else { "misses the bar" });
                    }
                    None => {
                        ui.label("");
                    }
                }
            }
            ui.small(row.unit);
            ui.end_row();
        }
    });
    let turn = r.after.loop_delta_yaw_deg;
    if !in_place && turn.abs() > TURN_FLAG_DEG {
        ui.colored_label(
            WORSE,
            format!("Warning: the loop turns {turn:.0}° per loop: played in a row it goes round in a circle."),
        )
        .on_hover_text("A kick or a turn on the spot: Output \"In place\" removes the turn; for a jump-turn, Reverse with \"root follows\".");
    }
    if !r.after.meets_bar() {
        ui.small(format!(
            "The loop misses the bar for {} motion: {}.",
            r.after.class.name(),
            r.after.misses().join(", ")
        ));
    }
    let mut apply = None;
    ui.collapsing("Every method", |ui| {
        if !c.complete {
            ui.small("comparing the other methods…");
        }
        egui::Grid::new("methods").striped(true).show(ui, |ui| {
            for (h, tip) in [
                ("method", "hover a method for what it does"),
                ("step", "seam step, × median step"),
                ("accel", "seam acceleration, × 95th percentile"),
                ("dev %", "deviation, % of body height"),
                ("score", "the largest of each figure over its bar: at most 1 meets every bar"),
            ] {
                ui.strong(h).on_hover_text(tip);
            }
            ui.end_row();
            for m in &r.results {
                let name =
                    if m.method == r.method { format!("> {}", m.method.name()) } else { m.method.name().to_string() };
                let row = ui
                    .add_enabled(m.outcome.is_ok(), egui::Button::selectable(m.method == r.method, name))
                    .on_hover_text(format!("{}\n\nClick to use this method.", method_description(m.method)));
                if row.clicked() {
                    apply = Some(m.method);
                }
                match &m.outcome {
                    Ok((_, f)) => {
                        ui.label(format!("{:.2}", f.step_ratio));
                        ui.label(format!("{:.2}", f.accel_ratio));
                        ui.label(format!("{:.2}", f.deviation));
                        ui.label(format!("{:.2}", m.score()));
                    }
                    Err(e) => {
                        ui.label("n/a").on_hover_text(e);
                        ui.label("");
                        ui.label("");
                        ui.label("");
                    }
                }
                ui.end_row();
            }
        });
    });
    if let Some(m) = apply
        && let Some(d) = app.document.as_mut()
    {
        d.edit_settings(|s| s.method = m);
        app.status = format!("method: {} (from the table of every method)", m.name());
        app.after_edit();
        return;
    }
    if app.show_timing {
        ui.small(format!("computed in {:.0} ms", 1000.0 * c.seconds))
            .on_hover_text("time the core took for this result, on the background thread");
    }
}
