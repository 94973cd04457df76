//! The foot-distance plot: the curve over the whole take with its key events, the chosen
//! cycle and the corrected curve over it, and the playhead.
//!
//! Time is the only axis the user moves: the wheel zooms time around the pointer, Shift+wheel
//! pans it, and the value axis fits the curve in view. `F` frames the chosen cycle with its
//! neighbour data, `A` shows the whole take. A click or drag on empty space scrubs; an event
//! is grabbed only within [`GRAB_PX`] of its marker, moves once the pointer has gone past
//! egui's drag threshold, snaps to frames (Shift: sub-frame) and shows its time and frame
//! while dragged. Double-click on empty space adds the event kind that fits between its
//! neighbours; right-click on an event deletes it.

use super::EditorApp;
use super::playback::{self, Timing};
use crate::events::{EventKind, KeyEvent, Side};
use egui::{Color32, Pos2};
use egui_plot::{Line, LineStyle, MarkerShape, Plot, PlotBounds, PlotPoint, PlotPoints, Points, Span, VLine};

/// How near (screen points) the pointer must be to an event's marker to grab it.
pub const GRAB_PX: f32 = 7.0;

/// The plot's own state: the time span in view, the selected event and the gesture going on.
#[derive(Clone, Debug, Default)]
pub struct PlotState {
    /// The time span shown (seconds); `None`: the whole take.
    pub view: Option<(f64, f64)>,
    pub selected: Option<usize>,
    /// The event being dragged, or `Some(None)` while scrubbing.
    drag: Option<Option<usize>>,
    /// The event under the pointer when the button went down.
    pressed_on: Option<Option<usize>>,
    /// Where the plot was last drawn (value-to-screen map), for tests that click and drag.
    pub transform: Option<egui_plot::PlotTransform>,
    /// The value shown while an event is dragged: "left strike 3.142 s, frame 377.0", and
    /// where it was last drawn.
    pub readout: Option<String>,
    pub readout_rect: Option<egui::Rect>,
    /// The curves as last drawn, and how many times they were made (the tests and the
    /// benchmark see that playing reuses them).
    curves: Option<Curves>,
    pub curves_made: u64,
}

/// What the drawn curves were made from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct CurveKey {
    document: u64,
    curve: u64,
    result: u64,
    span: (u64, u64),
    columns: usize,
}

/// The take's curve and the corrected loop's as drawn, and the values they span.
#[derive(Clone, Debug)]
struct Curves {
    key: CurveKey,
    curve: Vec<[f64; 2]>,
    corrected: Option<Vec<[f64; 2]>>,
    /// A four-legged rig's fore-foot distance (empty for a biped).
    fore: Vec<[f64; 2]>,
    ymin: f32,
    ymax: f32,
}

pub const LEFT_STRIKE: Color32 = Color32::from_rgb(70, 150, 255);
pub const RIGHT_STRIKE: Color32 = Color32::from_rgb(255, 150, 40);
pub const LEFT_SWING: Color32 = Color32::from_rgb(120, 230, 230);
pub const RIGHT_SWING: Color32 = Color32::from_rgb(240, 110, 200);
pub const EXTREMUM: Color32 = Color32::from_gray(170);
pub const CURVE: Color32 = Color32::from_rgb(200, 200, 210);
pub const CORRECTED: Color32 = super::view::RED;
pub const CYCLE: Color32 = Color32::from_rgb(150, 120, 255);
/// A four-legged rig's fore-foot distance and strikes (the hind feet's is [`CURVE`]).
pub const FORE: Color32 = Color32::from_rgb(120, 200, 120);
pub const PLAYHEAD: Color32 = Color32::from_rgb(255, 255, 255);

/// Which events a group of markers shows.
type EventFilter = fn(&KeyEvent) -> bool;

/// The marker of one kind of event: colour, shape and what the legend calls it.
fn style(e: &KeyEvent) -> (Color32, MarkerShape, &'static str) {
    match (e.kind, e.side) {
        (EventKind::Strike, Some(Side::Left)) => (LEFT_STRIKE, MarkerShape::Circle, "left strike"),
        (EventKind::Strike, _) => (RIGHT_STRIKE, MarkerShape::Circle, "right strike"),
        (EventKind::MidSwing, Some(Side::Left)) => (LEFT_SWING, MarkerShape::Diamond, "left mid-swing"),
        (EventKind::MidSwing, _) => (RIGHT_SWING, MarkerShape::Diamond, "right mid-swing"),
        (EventKind::Extremum, _) if e.is_max => (EXTREMUM, MarkerShape::Up, "maximum"),
        (EventKind::Extremum, _) => (EXTREMUM, MarkerShape::Down, "minimum"),
    }
}

/// The legend, a row above the plot (it never covers data).
fn legend_ui(ui: &mut egui::Ui, events: &[KeyEvent], corrected: bool, fore: bool) {
    let mut kinds: Vec<(Color32, MarkerShape, &'static str)> = Vec::new();
    for e in events {
        let s = style(e);
        if !kinds.iter().any(|k| k.2 == s.2) {
            kinds.push(s);
        }
    }
    kinds.sort_by_key(|k| k.2);
    // Each marker with its words, as one item of the wrapping row.
    // One widget each (marker and words together), so that the row wraps between items.
    let swatch = |ui: &mut egui::Ui, color: Color32, shape: Option<MarkerShape>, text: &str| {
        let font = egui::TextStyle::Small.resolve(ui.style());
        let galley = ui.painter().layout_no_wrap(text.to_string(), font, ui.visuals().text_color());
        let size = egui::vec2(16.0 + galley.size().x, galley.size().y.max(12.0));
        let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
        let marker = egui::Rect::from_min_size(rect.min, egui::vec2(14.0, rect.height()));
        swatch_item(ui, marker, color, shape);
        ui.painter().galley(
            egui::pos2(rect.min.x + 16.0, rect.center().y - galley.size().y / 2.0),
            galley,
            Color32::WHITE,
        );
    };
    fn swatch_item(ui: &mut egui::Ui, rect: egui::Rect, color: Color32, shape: Option<MarkerShape>) {
        let p = ui.painter();
        let c = rect.center();
        match shape {
            Some(MarkerShape::Circle) => {
                p.circle_filled(c, 4.5, color);
            }
            Some(MarkerShape::Diamond) => {
                p.add(egui::Shape::convex_polygon(
                    vec![
                        c + egui::vec2(0.0, -5.0),
                        c + egui::vec2(5.0, 0.0),
                        c + egui::vec2(0.0, 5.0),
                        c + egui::vec2(-5.0, 0.0),
                    ],
                    color,
                    egui::Stroke::NONE,
                ));
            }
            Some(MarkerShape::Up) => {
                p.add(egui::Shape::convex_polygon(
                    vec![c + egui::vec2(0.0, -5.0), c + egui::vec2(5.0, 4.0), c + egui::vec2(-5.0, 4.0)],
                    color,
                    egui::Stroke::NONE,
                ));
            }
            Some(MarkerShape::Down) => {
                p.add(egui::Shape::convex_polygon(
                    vec![c + egui::vec2(0.0, 5.0), c + egui::vec2(-5.0, -4.0), c + egui::vec2(5.0, -4.0)],
                    color,
                    egui::Stroke::NONE,
                ));
            }
            Some(_) => {}
            None => {
                p.rect_filled(egui::Rect::from_center_size(c, egui::vec2(14.0, 4.0)), 1.0, color);
            }
        }
    }
    if fore {
        swatch(ui, CURVE, None, "hind feet (cut the cycle)");
        swatch(ui, FORE, None, "fore feet");
    } else {
        swatch(ui, CURVE, None, "foot distance");
    }
    if corrected {
        swatch(ui, CORRECTED, None, "corrected");
    }
    swatch(ui, CYCLE, None, "chosen cycle");
    swatch(ui, PLAYHEAD, None, "playhead");
    for (color, shape, text) in kinds {
        swatch(ui, color, Some(shape), text);
    }
}

/// The curve between `lo` and `hi` seconds, at most about two points a pixel column (the
/// smallest and largest value of each column), so a ten-minute take draws as fast as a
/// short one.
fn decimated(values: &[f32], start: f64, dt: f64, lo: f64, hi: f64, columns: usize) -> (Vec<[f64; 2]>, f32, f32) {
    if values.is_empty() {
        return (Vec::new(), 0.0, 1.0);
    }
    let n = values.len();
    let first = (((lo - start) / dt).floor().max(0.0) as usize).min(n - 1);
    let last = (((hi - start) / dt).ceil().max(0.0) as usize + 1).min(n);
    let span = &values[first..last.max(first + 1)];
    let (mut min, mut max) = (f32::INFINITY, f32::NEG_INFINITY);
    for v in span {
        min = min.min(*v);
        max = max.max(*v);
    }
    let columns = columns.max(16);
    if span.len() <= 2 * columns {
        let pts = span.iter().enumerate().map(|(k, v)| [start + (first + k) as f64 * dt, *v as f64]).collect();
        return (pts, min, max);
    }
    let per = span.len() as f64 / columns as f64;
    let mut pts = Vec::with_capacity(2 * columns);
    for c in 0..columns {
        let a = (c as f64 * per) as usize;
        let b = (((c + 1) as f64 * per) as usize).min(span.len()).max(a + 1);
        let (mut kmin, mut kmax) = (a, a);
        for k in a..b {
            if span[k] < span[kmin] {
                kmin = k;
            }
            if span[k] > span[kmax] {
                kmax = k;
            }
        }
        for k in if kmin < kmax { [kmin, kmax] } else { [kmax, kmin] } {
            pts.push([start + (first + k) as f64 * dt, span[k] as f64]);
        }
    }
    (pts, min, max)
}

pub fn plot_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    if app.document.is_none() {
        ui.centered_and_justified(|ui| ui.label("No clip open."));
        return;
    }
    let has_cycle = app.computed.as_ref().is_some_and(|c| !c.wrapped);
    let has_corrected = has_cycle;
    let events_for_legend = app.document.as_ref().map(|d| d.events.clone()).unwrap_or_default();
    let four_legs = app.document.as_ref().is_some_and(|d| d.is_quadruped());
    // The legend wraps in the room the two buttons on the right leave it.
    ui.horizontal_top(|ui| {
        let room = (ui.available_width() - 180.0).max(100.0);
        ui.vertical(|ui| {
            ui.set_max_width(room);
            ui.horizontal_wrapped(|ui| legend_ui(ui, &events_for_legend, has_corrected, four_legs));
        });
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Min), |ui| {
            if ui.small_button("Whole take").on_hover_text("Show the whole take (A)").clicked() {
                app.plot.view = None;
            }
            if ui
                .add_enabled(has_cycle, egui::Button::new("Frame cycle").small())
                .on_hover_text("Frame the chosen cycle with its neighbour data (F)")
                .clicked()
            {
                frame_cycle(app);
            }
        });
    });
    let Some(doc) = &app.document else { return };
    let dt = doc.clip.frame_time_secs();
    let duration = doc.clip.duration_secs();
    let tm = app.computed.as_ref().map(|c| Timing::of(doc, c));
    let playhead = tm.map(|t| t.take_time(&app.playback));
    let events = doc.events.clone();
    let shown = app.computed.as_ref().filter(|c| !c.wrapped);
    let cycle = shown.map(|c| (c.report.cycle.start(), c.report.cycle.end()));
    // The corrected loop over the cycle it replaces, stretched to its span (a technique may
    // make the loop a few frames longer or shorter than the cycle), as the playhead maps it.
    let (lo, hi) = app.plot.view.unwrap_or((0.0, duration));
    let columns = ui.available_width().max(100.0) as usize;
    // The curves as drawn (at most two points a pixel column) are made once for what is in
    // view; playing moves only the playhead, so a frame reuses them.
    let key = CurveKey {
        document: doc.generation,
        curve: doc.distance_version,
        result: app.result_version,
        span: (lo.to_bits(), hi.to_bits()),
        columns,
    };
    if app.plot.curves.as_ref().is_none_or(|c| c.key != key) {
        let (curve, mut ymin, mut ymax) = decimated(&doc.distance, 0.0, dt, lo, hi, columns);
        let corrected = shown.map(|c| corrected_curve(doc, c)).map(|(start, step, v)| {
            let (pts, a, b) = decimated(&v, start, step, lo, hi, columns);
            if a.is_finite() && !pts.is_empty() {
                ymin = ymin.min(a);
                ymax = ymax.max(b);
            }
            pts
        });
        let (fore, a, b) = decimated(&doc.fore_distance, 0.0, dt, lo, hi, columns);
        if !fore.is_empty() && a.is_finite() {
            ymin = ymin.min(a);
            ymax = ymax.max(b);
        }
        app.plot.curves = Some(Curves { key, curve, corrected, fore, ymin, ymax });
        app.plot.curves_made += 1;
    }
    let Some(Curves { curve, corrected, fore, ymin, ymax, .. }) = &app.plot.curves else { return };
    let (curve, corrected, fore, ymin, ymax) = (curve.as_slice(), corrected.as_deref(), fore.as_slice(), *ymin, *ymax);
    let pad = (0.08 * (ymax - ymin)).max(0.01);
    let (y0, y1) = ((ymin - pad) as f64, (ymax + pad) as f64);
    let points_of = |filter: &dyn Fn(&KeyEvent) -> bool| -> Vec<[f64; 2]> {
        events
            .iter()
            .filter(|e| filter(e) && e.t_secs >= lo - dt && e.t_secs <= hi + dt)
            .map(|e| [e.t_secs, value_at(&doc.distance, e.t_secs, dt)])
            .collect()
    };
    let selected = app.plot.selected.filter(|i| *i < events.len());
    let neighbour = doc.settings.neighbour_fraction;
    let seam_x: Vec<f64> = cycle.map(|(a, b)| vec![a, b]).unwrap_or_default();
    let response = Plot::new("foot distance")
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .show_crosshair(false)
        .x_axis_label("take time (s)")
        .y_axis_label("feet apart (ht)")
        .y_axis_min_width(28.0)
        .label_formatter(|_| None)
        .show(ui, |plot| {
            plot.set_plot_bounds(PlotBounds::from_min_max([lo, y0], [hi, y1]));
            if let Some((a, b)) = cycle {
                let pad = neighbour * (b - a);
                plot.span(Span::new("", (a - pad)..=a).fill(CYCLE.gamma_multiply(0.07)).border_width(0.0));
                plot.span(Span::new("", b..=(b + pad)).fill(CYCLE.gamma_multiply(0.07)).border_width(0.0));
                plot.span(Span::new("chosen cycle", a..=b).fill(CYCLE.gamma_multiply(0.22)).border_width(0.0));
                for x in &seam_x {
                    plot.vline(VLine::new("seam", *x).color(CYCLE).width(1.5).style(LineStyle::dashed_dense()));
                }
            }
            if !fore.is_empty() {
                plot.line(
                    Line::new("fore feet", PlotPoints::new(fore.to_vec()))
                        .color(FORE)
                        .width(1.0)
                        .style(LineStyle::dashed_loose()),
                );
                let strikes: Vec<[f64; 2]> = doc
                    .fore_strikes
                    .iter()
                    .filter(|e| e.t_secs >= lo - dt && e.t_secs <= hi + dt)
                    .map(|e| [e.t_secs, value_at(&doc.fore_distance, e.t_secs, dt)])
                    .collect();
                plot.points(Points::new("fore strike", PlotPoints::new(strikes)).color(FORE).radius(2.5).filled(true));
            }
            plot.line(Line::new("foot distance", PlotPoints::new(curve.to_vec())).color(CURVE).width(1.5));
            if let Some(c) = corrected {
                plot.line(Line::new("corrected", PlotPoints::new(c.to_vec())).color(CORRECTED).width(1.5));
            }
            // Strike lines only where they do not crowd the curve (a few pixels apart).
            let px = plot.transform().dpos_dvalue_x();
            let mut last_x = f64::NEG_INFINITY;
            for e in events.iter().filter(|e| e.kind == EventKind::Strike && e.t_secs >= lo && e.t_secs <= hi) {
                if (e.t_secs - last_x) * px > 24.0 {
                    plot.vline(VLine::new("", e.t_secs).color(Color32::from_gray(70)).width(1.0));
                    last_x = e.t_secs;
                }
            }
            let groups: [(&str, EventFilter); 6] = [
                ("left strike", |e| e.kind == EventKind::Strike && e.side == Some(Side::Left)),
                ("right strike", |e| e.kind == EventKind::Strike && e.side != Some(Side::Left)),
                ("left mid-swing", |e| e.kind == EventKind::MidSwing && e.side == Some(Side::Left)),
                ("right mid-swing", |e| e.kind == EventKind::MidSwing && e.side != Some(Side::Left)),
                ("maximum", |e| e.kind == EventKind::Extremum && e.is_max),
                ("minimum", |e| e.kind == EventKind::Extremum && !e.is_max),
            ];
            // Markers shrink where events crowd (a long take seen whole), so the curve shows.
            let shown = events.iter().filter(|e| e.t_secs >= lo && e.t_secs <= hi).count().max(1);
            let spacing = plot.transform().frame().width() / shown as f32;
            let radius = (0.35 * spacing).clamp(1.5, 4.5);
            for (name, filter) in groups {
                let pts = points_of(&filter);
                let Some(first) = events.iter().find(|e| filter(e)) else { continue };
                let (color, shape, _) = style(first);
                plot.points(
                    Points::new(name, PlotPoints::new(pts)).color(color).radius(radius).shape(shape).filled(true),
                );
            }
            if let Some(i) = selected {
                let e = &events[i];
                let p = [e.t_secs, value_at(&doc.distance, e.t_secs, dt)];
                plot.points(
                    Points::new("selected", PlotPoints::new(vec![p]))
                        .color(Color32::WHITE)
                        .radius(8.0)
                        .shape(MarkerShape::Circle)
                        .filled(false),
                );
                plot.vline(
                    VLine::new("selected", e.t_secs)
                        .color(Color32::from_gray(200))
                        .width(1.0)
                        .style(LineStyle::dotted_dense()),
                );
            }
            if let Some(t) = playhead {
                plot.vline(VLine::new("playhead", t).color(PLAYHEAD).width(2.0));
            }
            (plot.response().clone(), *plot.transform())
        });
    let (resp, transform) = response.inner;
    app.plot.transform = Some(transform);
    let before = (app.document.as_ref().map(|d| d.revision), app.playback.t_secs, app.plot.selected, app.plot.view);
    interact(app, ui, &resp, &transform, &events);
    // The plot was drawn before the pointer acted on it: draw the change at once.
    if (app.document.as_ref().map(|d| d.revision), app.playback.t_secs, app.plot.selected, app.plot.view) != before {
        ui.ctx().request_repaint();
    }
}

/// The corrected loop's foot distance as the plot draws it: its first time, the time between
/// its values, and the values (body heights), low-passed as the take's curve is. The loop is
/// stretched over the cycle it replaces (a technique may make the loop a few frames longer or
/// shorter than the cycle), as the playhead maps it.
pub fn corrected_curve(doc: &super::state::Document, c: &super::worker::Computed) -> (f64, f64, Vec<f32>) {
    let h = doc.body_height;
    let v: Vec<f32> = c.corrected_distance.iter().map(|d| d / h).collect();
    let step = (c.report.cycle.end() - c.report.cycle.start()) / v.len().max(1) as f64;
    (c.report.cycle.start(), step, v)
}

/// The smoothed foot distance at `t` (nearest frame).
fn value_at(distance: &[f32], t: f64, dt: f64) -> f64 {
    let f = ((t / dt).round().max(0.0) as usize).min(distance.len().saturating_sub(1));
    distance.get(f).copied().unwrap_or(0.0) as f64
}

/// The event whose marker is within [`GRAB_PX`] of `pos`, the nearest.
pub fn event_at(app: &EditorApp, pos: Pos2) -> Option<usize> {
    let doc = app.document.as_ref()?;
    let transform = app.plot.transform?;
    let dt = doc.clip.frame_time_secs();
    doc.events
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let p = transform.position_from_point(&PlotPoint::new(e.t_secs, value_at(&doc.distance, e.t_secs, dt)));
            (i, p.distance(pos))
        })
        .filter(|(_, d)| *d <= GRAB_PX)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

fn interact(
    app: &mut EditorApp,
    ui: &egui::Ui,
    resp: &egui::Response,
    transform: &egui_plot::PlotTransform,
    events: &[KeyEvent],
) {
    let Some(dt) = app.document.as_ref().map(|d| d.clip.frame_time_secs()) else { return };
    let duration = app.document.as_ref().map_or(0.0, |d| d.clip.duration_secs());
    let (shift, pointer, press_origin) =
        ui.input(|i| (i.modifiers.shift, i.pointer.interact_pos(), i.pointer.press_origin()));
    let snap = |t: f64| if shift { t } else { (t / dt).round() * dt };
    // Wheel: zoom time around the pointer; Shift+wheel (or a sideways wheel): pan time.
    if resp.hovered() {
        let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta, i.zoom_delta()));
        let (lo, hi) = app.plot.view.unwrap_or((0.0, duration));
        let at = pointer.map_or(0.5 * (lo + hi), |p| transform.value_from_position(p).x);
        let mut factor = (-scroll.y as f64 * 0.003).exp();
        if shift {
            factor = 1.0;
        }
        factor /= zoom as f64;
        let pan = if shift { scroll.x + scroll.y } else { scroll.x } as f64;
        if (factor - 1.0).abs() > 1e-6 || pan.abs() > 1e-6 {
            let min_span = 20.0 * dt;
            let span = ((hi - lo) * factor).clamp(min_span, duration.max(min_span));
            let u = ((at - lo) / (hi - lo)).clamp(0.0, 1.0);
            let mut a = at - u * span - pan / transform.dpos_dvalue_x();
            a = a.clamp(0.0, (duration - span).max(0.0));
            app.plot.view = if span >= duration - 1e-9 { None } else { Some((a, a + span)) };
        }
    }
    let pressed = ui.input(|i| i.pointer.primary_pressed());
    if pressed && resp.hovered() {
        let on = press_origin.and_then(|p| event_at(app, p));
        app.plot.pressed_on = Some(on);
        if on.is_some() {
            app.plot.selected = on;
        }
    }
    if resp.drag_started() {
        let on = app.plot.pressed_on.flatten();
        app.plot.drag = Some(on);
        if on.is_some()
            && let Some(doc) = app.document.as_mut()
        {
            doc.begin_gesture();
        }
    }
    if resp.dragged()
        && let Some(p) = pointer
    {
        let t = transform.value_from_position(p).x;
        match app.plot.drag {
            Some(Some(i)) => {
                let t = snap(t);
                if let Some(doc) = app.document.as_mut() {
                    doc.move_event(i, t);
                    let e = doc.events[i];
                    app.plot.readout = Some(format!("{} {:.3} s, frame {:.1}", style(&e).2, e.t_secs, e.t_secs / dt));
                }
                app.after_event_edit();
            }
            Some(None) => playback::scrub_take(app, t.clamp(0.0, duration)),
            None => {}
        }
    }
    if resp.drag_stopped() {
        if let Some(Some(_)) = app.plot.drag
            && let Some(doc) = app.document.as_mut()
        {
            doc.end_gesture();
        }
        app.plot.drag = None;
        app.plot.readout = None;
    }
    if let (Some(text), Some(p)) = (&app.plot.readout, pointer) {
        let painter =
            ui.ctx().layer_painter(egui::LayerId::new(egui::Order::Tooltip, egui::Id::unique("plot readout")));
        let galley = painter.layout_no_wrap(text.clone(), egui::FontId::proportional(13.0), Color32::WHITE);
        let mut rect = egui::Rect::from_min_size(p + egui::vec2(12.0, -26.0), galley.size()).expand(4.0);
        // Inside the window: to the pointer's left near the right edge, below it near the top.
        let screen = ui.ctx().content_rect();
        if rect.right() > screen.right() {
            rect = rect.translate(egui::vec2(p.x - 12.0 - rect.right(), 0.0));
        }
        if rect.top() < screen.top() {
            rect = rect.translate(egui::vec2(0.0, screen.top() - rect.top()));
        }
        painter.rect_filled(rect, 3.0, Color32::from_black_alpha(210));
        painter.galley(rect.min + egui::vec2(4.0, 4.0), galley, Color32::WHITE);
        app.plot.readout_rect = Some(rect);
    } else {
        app.plot.readout_rect = None;
    }
    let clicked_on = app.plot.pressed_on.flatten();
    if resp.double_clicked() {
        if clicked_on.is_none()
            && let Some(p) = pointer
        {
            let t = snap(transform.value_from_position(p).x);
            add_event(app, t);
        }
    } else if resp.secondary_clicked() {
        if let Some(i) = pointer.and_then(|p| event_at(app, p)) {
            if let Some(doc) = app.document.as_mut() {
                doc.delete_event(i);
            }
            app.plot.selected = None;
            app.after_event_edit();
        }
    } else if resp.clicked() {
        match clicked_on {
            Some(i) => app.plot.selected = Some(i),
            None => {
                app.plot.selected = None;
                if let Some(p) = pointer {
                    playback::scrub_take(app, transform.value_from_position(p).x.clamp(0.0, duration));
                }
            }
        }
    }
    let _ = events;
}

fn add_event(app: &mut EditorApp, t: f64) {
    let Some(doc) = app.document.as_mut() else { return };
    let i = doc.add_event(t);
    app.plot.selected = Some(i);
    let e = doc.events[i];
    app.status = format!("added a {} at {:.3} s", style(&e).2, e.t_secs);
    app.after_event_edit();
}

/// `F`: the chosen cycle and its neighbour data fill the plot.
pub fn frame_cycle(app: &mut EditorApp) {
    let (Some(c), Some(doc)) = (&app.computed, &app.document) else { return };
    let (a, b) = (c.report.cycle.start(), c.report.cycle.end());
    let pad = (doc.settings.neighbour_fraction + 0.1) * (b - a);
    let duration = doc.clip.duration_secs();
    let (lo, hi) = ((a - pad).max(0.0), (b + pad).min(duration));
    app.plot.view = if c.wrapped || hi - lo >= duration { None } else { Some((lo, hi)) };
}

/// Keeps `t` in view, moving the span as little as needed.
fn reveal(app: &mut EditorApp, t: f64) {
    if let Some((lo, hi)) = app.plot.view
        && (t < lo || t > hi)
    {
        let span = hi - lo;
        let duration = app.document.as_ref().map_or(span, |d| d.clip.duration_secs());
        let a = (t - 0.5 * span).clamp(0.0, (duration - span).max(0.0));
        app.plot.view = Some((a, a + span));
    }
}

/// Alt+arrows: the selected event `frames` frames on (back when negative).
pub fn nudge_selected(app: &mut EditorApp, frames: i64) {
    let Some(i) = app.plot.selected else {
        app.status = "select an event first (click it, or Tab)".into();
        return;
    };
    let Some(doc) = app.document.as_mut() else { return };
    let Some(e) = doc.events.get(i).copied() else { return };
    let dt = doc.clip.frame_time_secs();
    let t = ((e.t_secs / dt).round() + frames as f64) * dt;
    doc.move_event(i, t);
    let now = doc.events[i].t_secs;
    app.status = format!("{} at {:.3} s, frame {:.0}", style(&e).2, now, now / dt);
    reveal(app, now);
    app.after_event_edit();
}

/// Tab / Shift+Tab: selects the next (or previous) event after the selected one (or after the
/// playhead).
pub fn cycle_selection(app: &mut EditorApp, by: i64) {
    let Some(doc) = &app.document else { return };
    let n = doc.events.len() as i64;
    if n == 0 {
        return;
    }
    let from = match app.plot.selected {
        Some(i) => i as i64,
        None => {
            let t = playback::timing(app).map_or(0.0, |tm| tm.take_time(&app.playback));
            doc.events.partition_point(|e| e.t_secs < t) as i64 - if by > 0 { 1 } else { 0 }
        }
    };
    let i = (from + by).rem_euclid(n) as usize;
    let t = doc.events[i].t_secs;
    app.plot.selected = Some(i);
    reveal(app, t);
}

/// `[` / `]`: the playhead to the previous (or next) event, which becomes the selection.
pub fn jump_to_event(app: &mut EditorApp, forward: bool) {
    let Some(doc) = &app.document else { return };
    let Some(tm) = playback::timing(app) else { return };
    let now = tm.take_time(&app.playback);
    let eps = 0.5 * tm.dt;
    let found = if forward {
        doc.events.iter().position(|e| e.t_secs > now + eps)
    } else {
        doc.events.iter().rposition(|e| e.t_secs < now - eps)
    };
    let Some(i) = found else { return };
    let t = doc.events[i].t_secs;
    app.plot.selected = Some(i);
    playback::scrub_take(app, t);
    reveal(app, t);
}

/// `K`: an event at the playhead.
pub fn add_event_at_playhead(app: &mut EditorApp) {
    let Some(tm) = playback::timing(app) else { return };
    let t = (tm.take_time(&app.playback) / tm.dt).round() * tm.dt;
    add_event(app, t);
}

/// Delete: removes the selected event.
pub fn delete_selected(app: &mut EditorApp) {
    let Some(i) = app.plot.selected.take() else { return };
    if let Some(doc) = app.document.as_mut() {
        doc.delete_event(i);
    }
    app.after_event_edit();
}
