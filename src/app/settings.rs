//! The side panel's settings: the clip's summary, the method (with the descriptions the
//! command line gives), blend, root output, foot lock and the cycle. Every setting says what
//! it does when hovered. Each change is one undo step and reruns the core.

use super::EditorApp;
use super::state::{CycleSetting, EventJoints, Settings};
use crate::cyclify::{FootLock, Method, RootMode, WeightCurve};

/// The description `cyclify loop --help` gives a method.
pub fn method_description(m: Method) -> String {
    use clap::ValueEnum;
    m.to_possible_value().and_then(|v| v.get_help().map(|h| h.to_string())).unwrap_or_default()
}

/// What a candidate cycle's number means.
pub const CANDIDATE_SCORE: &str = "untypical: how far the cycle is from the take's typical one (its period and speed against the median, its turn, its raw seam mismatch, no capture either side); 0 is typical, lower is better, and automatic picks the lowest";

fn blend_description(b: WeightCurve) -> &'static str {
    match b {
        WeightCurve::Linear => "weight 1 - u, the paper's: a constant rate of change",
        WeightCurve::Smoothstep => "weight 1 - (3u² - 2u³): eases in and out, no kink where the blend starts or ends",
        WeightCurve::Cosine => "weight (1 + cos πu) / 2: eases in and out, a little softer than smoothstep",
    }
}

fn foot_lock_description(f: FootLock) -> &'static str {
    match f {
        FootLock::Auto => "pin planted feet with leg IK where it lowers foot skate without hurting the seam",
        FootLock::On => "always pin planted feet with leg IK",
        FootLock::Off => "never pin the feet",
    }
}

/// The methods in the order the Method list shows them: auto, our techniques, the baselines.
pub const METHODS: [Method; 9] = [
    Method::Auto,
    Method::Guided,
    Method::Mirror,
    Method::Reverse,
    Method::Rest,
    Method::Crossfade,
    Method::Offset,
    Method::Inertialize,
    Method::Raw,
];

/// The file's format, the animation read from it, and what the avatars are drawn with.
pub fn file_summary(doc: &super::state::Document) -> String {
    let f = &doc.file;
    let mut out = format!("{}, {} joints", f.format.name(), doc.clip.skeleton().len());
    if let Some(i) = f.animation
        && let Some(a) = f.animations.get(i)
    {
        let what = if f.format == crate::io::Format::Fbx { "take" } else { "animation" };
        out += &format!(", {what} '{}' ({} of {})", a.name, i + 1, f.animations.len());
    }
    let triangles: usize = doc.meshes.iter().map(|m| m.triangle_count()).sum();
    if doc.meshes_from_file {
        let names: Vec<String> = doc.meshes.iter().map(|m| format!("'{}'", m.name)).collect();
        out += &format!("; mesh {} ({triangles} triangles)", names.join(", "));
    } else {
        out += &format!("; box body ({triangles} triangles)");
    }
    out
}

pub fn settings_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    let Some(doc) = app.document.as_mut() else {
        ui.label("Open a clip (BVH, glTF, GLB or FBX): File > Open, drop one on the window, or pass its path.");
        return;
    };
    ui.label(format!(
        "{} frames at {:.0} fps ({:.1} s), {} key events",
        doc.clip.frame_count(),
        1.0 / doc.clip.frame_time_secs(),
        doc.clip.duration_secs(),
        doc.events.len()
    ));
    ui.small(file_summary(doc)).on_hover_text(
        "The avatars are the file's skinned meshes (glTF, FBX), or boxes around the bones for a file without one (BVH)",
    );
    let mut s = doc.settings.clone();
    ui.heading("Cyclification");
    let picked = app.computed.as_ref().map(|c| c.report.method);
    let method_text = match (s.method, picked) {
        (Method::Auto, Some(m)) => format!("auto: {}", m.name()),
        (m, _) => m.name().to_string(),
    };
    let combo = egui::ComboBox::from_label("Method").selected_text(method_text).show_ui(ui, |ui| {
        for m in METHODS {
            ui.selectable_value(&mut s.method, m, m.name()).on_hover_text(method_description(m));
        }
    });
    combo.response.on_hover_text("How the loop is closed. Hover a method in the list for what it does.");
    ui.small(method_description(s.method)).on_hover_text("what the chosen method does");
    let shown = match s.method {
        Method::Auto => picked.unwrap_or(Method::Auto),
        m => m,
    };
    let curve_applies = Settings::blend_curve_applies(shown);
    let length_applies = Settings::blend_length_applies(shown);
    let not_used = |what: &str| format!("The {} method does not use the blend {what}", shown.name());
    ui.add_enabled_ui(curve_applies, |ui| {
        egui::ComboBox::from_label("Blend curve")
            .selected_text(format!("{:?}", s.blend).to_lowercase())
            .show_ui(ui, |ui| {
                for b in [WeightCurve::Smoothstep, WeightCurve::Linear, WeightCurve::Cosine] {
                    ui.selectable_value(&mut s.blend, b, format!("{b:?}").to_lowercase())
                        .on_hover_text(blend_description(b));
                }
            })
            .response
            .on_hover_text(format!("The weight of the blend over its length: {}", blend_description(s.blend)))
    })
    .response
    .on_disabled_hover_text(not_used("curve"));
    ui.add_enabled(
        length_applies,
        egui::Slider::new(&mut s.neighbour_fraction, 0.05..=0.5)
            .text("Blend")
            .custom_formatter(|v, _| format!("{:.0}% cycle", 100.0 * v))
            .custom_parser(|t| t.trim().trim_end_matches(|c: char| !c.is_ascii_digit() && c != '.').parse::<f64>().ok().map(|v| v / 100.0)),
    )
    .on_hover_text("Length of the neighbour data blended in (guided) and of the crossfade, as a share of the cycle's duration (the paper: a fifth is enough)")
    .on_disabled_hover_text(not_used("length (only guided and crossfade blend over a length)"));
    ui.horizontal(|ui| {
        ui.label("Output").on_hover_text("What the exported loop does with the root");
        ui.radio_value(&mut s.root_mode, RootMode::Travel, "Travel")
            .on_hover_text("The root moves and turns as captured; each repetition carries on from the last");
        ui.radio_value(&mut s.root_mode, RootMode::InPlace, "In place")
            .on_hover_text("Horizontal travel and heading drift removed, for engines that drive the root");
    });
    ui.checkbox(&mut s.root_follows, "Reverse: root follows")
        .on_hover_text("For jump-turns: the reversed half-cycle's root follows the original instead of coming back to where it started (kicks)");
    egui::ComboBox::from_label("Foot lock")
        .selected_text(format!("{:?}", s.foot_lock).to_lowercase())
        .show_ui(ui, |ui| {
            for f in [FootLock::Auto, FootLock::On, FootLock::Off] {
                ui.selectable_value(&mut s.foot_lock, f, format!("{f:?}").to_lowercase())
                    .on_hover_text(foot_lock_description(f));
            }
        })
        .response
        .on_hover_text(foot_lock_description(s.foot_lock));
    let cycle_text = match &s.cycle {
        CycleSetting::Auto => "automatic".to_string(),
        CycleSetting::Candidate(i) => format!("candidate {i}"),
        CycleSetting::Span { start_secs, end_secs } => format!("{start_secs:.2}..{end_secs:.2} s"),
        CycleSetting::Pinned { start_secs, end_secs } => format!("held {start_secs:.2}..{end_secs:.2} s"),
    };
    let mut repick = false;
    ui.horizontal(|ui| {
        egui::ComboBox::from_label("Cycle")
            .selected_text(cycle_text)
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut s.cycle, CycleSetting::Auto, "automatic").on_hover_text(
                    "The most typical cycle of the take (period, speed, turn, seam mismatch, neighbour data)",
                );
                if let Some(c) = &app.computed {
                    for (i, cand) in c.report.candidates.iter().enumerate() {
                        let label = format!(
                            "{i}: {:.2}..{:.2} s (untypical {:.2})",
                            cand.start_secs, cand.end_secs, cand.score
                        );
                        ui.selectable_value(&mut s.cycle, CycleSetting::Candidate(i), label)
                            .on_hover_text(CANDIDATE_SCORE);
                    }
                }
            })
            .response
            .on_hover_text(
                "Which cycle of the take is looped. Editing the events of the cycle shown holds it (\"held\"); Re-pick lets auto choose again.",
            );
        repick = ui
            .add_enabled(!matches!(s.cycle, CycleSetting::Auto), egui::Button::new("Re-pick"))
            .on_hover_text("Re-pick cycle: let auto choose the most typical cycle again (after edits held it)")
            .on_disabled_hover_text("auto already chooses the cycle")
            .clicked();
    });
    if repick {
        s.cycle = CycleSetting::Auto;
    }
    ui.horizontal_wrapped(|ui| {
        let from = ui.label("By hand").on_hover_text("A span of the take to loop, in seconds");
        ui.add(egui::DragValue::new(&mut app.hand_span.0).speed(0.01).suffix(" s").range(0.0..=1e4))
            .labelled_by(from.id)
            .on_hover_text("start of the span (take seconds)");
        let to = ui.label("to");
        ui.add(egui::DragValue::new(&mut app.hand_span.1).speed(0.01).suffix(" s").range(0.0..=1e4))
            .labelled_by(to.id)
            .on_hover_text("end of the span (take seconds)");
        if ui.button("Use span").on_hover_text("Loop this span of the take").clicked()
            && app.hand_span.1 > app.hand_span.0
        {
            s.cycle = CycleSetting::Span { start_secs: app.hand_span.0, end_secs: app.hand_span.1 };
        }
    });
    if s != doc.settings {
        doc.edit_settings(|x| *x = s);
    }
    event_joints_ui(app, ui);
    app.after_edit();
}

/// The pair of joints whose distance drives the key events: the feet (the default), the
/// hands (a wave, where the feet give no events), or any two joints.
fn event_joints_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    let Some(doc) = app.document.as_ref() else { return };
    let (left, right) = doc.event_joint_names();
    let current = doc.settings.event_joints.clone();
    let feet = doc.feet.clone();
    let hands = doc.hands.clone();
    let names: Vec<String> = doc.clip.skeleton().joints().iter().map(|j| j.name.clone()).collect();
    let mut want: Option<EventJoints> = None;
    let text = match &current {
        EventJoints::Feet => "feet".to_string(),
        EventJoints::Named { .. } if hands.as_ref().is_some_and(|h| *h == (left.clone(), right.clone())) => {
            "hands".into()
        }
        EventJoints::Named { .. } => "two joints".into(),
    };
    egui::ComboBox::from_label("Event joints")
        .selected_text(text)
        .show_ui(ui, |ui| {
            if ui.selectable_label(current == EventJoints::Feet, format!("feet ({}, {})", feet.0, feet.1)).clicked() {
                want = Some(EventJoints::Feet);
            }
            match &hands {
                Some((l, r)) => {
                    let named = EventJoints::Named { left: l.clone(), right: r.clone() };
                    if ui
                        .selectable_label(current == named, format!("hands ({l}, {r})"))
                        .on_hover_text("for a wave or any motion the hands lead: the events follow the distance between the hands")
                        .clicked()
                    {
                        want = Some(named);
                    }
                }
                None => {
                    ui.weak("(no hands found in the skeleton)");
                }
            }
        })
        .response
        .on_hover_text(
            "The two joints whose distance makes the key events (the command line's --left-foot and --right-foot). Changing them detects the events again (one undo step).",
        );
    ui.horizontal(|ui| {
        let mut pick = |ui: &mut egui::Ui, label: &str, chosen: &str, other: &str, is_left: bool| {
            egui::ComboBox::from_label(label).width(110.0).selected_text(chosen.to_string()).show_ui(ui, |ui| {
                for n in &names {
                    if ui.selectable_label(n == chosen, n).clicked() && n != chosen {
                        let (l, r) =
                            if is_left { (n.clone(), other.to_string()) } else { (other.to_string(), n.clone()) };
                        want = Some(if (l.clone(), r.clone()) == feet {
                            EventJoints::Feet
                        } else {
                            EventJoints::Named { left: l, right: r }
                        });
                    }
                }
            });
        };
        pick(ui, "left", &left, &right, true);
        pick(ui, "right", &right, &left, false);
    });
    if let Some(joints) = want
        && let Some(doc) = app.document.as_mut()
    {
        match doc.set_event_joints(joints) {
            Ok(()) => {
                let (l, r) = doc.event_joint_names();
                app.status = format!("key events detected again from {l} and {r}: {} events", doc.events.len());
                app.plot.selected = None;
            }
            Err(e) => app.error = Some(format!("those joints cannot drive the key events: {e:#}")),
        }
    }
}
