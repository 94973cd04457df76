//! Keyboard shortcuts. Playback keys (Space, arrows, Home, End) always drive playback unless
//! a text field has focus: a button or slider focused by a click or by Tab never takes them.
//! Every key press counts, held keys included (their repeats step steadily).

use super::{EditorApp, Layout, playback};
use egui::{Key, KeyboardShortcut, Modifiers};

/// Every shortcut, as the Help window lists them.
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("Space", "play / pause"),
    ("Left / Right", "one frame back / on (held: steadily)"),
    ("Home / End", "first / last frame (of the seam window in seam mode)"),
    ("[ / ]", "previous / next key event (selects it, playhead on it)"),
    ("Tab / Shift+Tab", "select the next / previous key event"),
    ("Alt+Left / Alt+Right", "nudge the selected event one frame"),
    ("K or Insert", "add a key event at the playhead (the kind that fits there)"),
    ("Delete / Backspace", "delete the selected event"),
    ("Escape", "close an open list or menu; else deselect the event, close a window"),
    ("S", "seam mode on / off"),
    ("O", "overlaid / side by side"),
    ("B", "A/B: one avatar, flipped between the original (A) and the corrected loop (B)"),
    ("G", "onion skins: a few poses either side, fading (across the seam)"),
    ("T", "foot and root trajectories on the ground"),
    ("1 / 3 / 7", "camera: front / right side / top (Ctrl+1, Ctrl+3: back, left side)"),
    ("F", "plot: frame the chosen cycle; view (pointer over it): frame both avatars"),
    ("A", "plot: show the whole take"),
    ("J", "joint curves panel"),
    ("Ctrl+O", "open"),
    ("Ctrl+PageDown / Ctrl+PageUp", "library: the next / previous clip"),
    ("Ctrl+S", "save events and settings beside the clip"),
    ("Ctrl+E", "export as…"),
    ("Ctrl+Z / Ctrl+Shift+Z or Ctrl+Y", "undo / redo"),
    ("Ctrl+Q", "quit"),
    ("F1", "this list"),
    ("Plot: click or drag empty space", "scrub"),
    ("Plot: drag an event", "move it (snaps to frames; Shift: sub-frame)"),
    ("Plot: double-click empty space", "add the event kind that fits between its neighbours"),
    ("Plot: right-click an event", "delete it"),
    ("Plot: wheel / Shift+wheel", "zoom time around the pointer / pan time"),
    ("View: drag / Shift-drag / wheel", "orbit / pan / zoom towards the pointer"),
    ("View: click a bone", "plot its joint's rotation in the joint curves"),
    ("Every method: click a row", "use that method"),
];

/// Handles the keyboard for one frame (before the panels, so that widgets never see the
/// playback keys).
pub fn handle(app: &mut EditorApp, ctx: &egui::Context) {
    if ctx.text_edit_focused() {
        return;
    }
    let shortcut = |m, k| KeyboardShortcut::new(m, k);
    let cmd = Modifiers::COMMAND;
    let cmd_shift = Modifiers::COMMAND | Modifiers::SHIFT;
    let (next_clip, previous_clip) = ctx.input_mut(|i| {
        (i.consume_shortcut(&shortcut(cmd, Key::PageDown)), i.consume_shortcut(&shortcut(cmd, Key::PageUp)))
    });
    if next_clip || previous_clip {
        super::library::step(app, if next_clip { 1 } else { -1 });
    }
    let (redo, undo, redo_y, open, save, export, quit) = ctx.input_mut(|i| {
        (
            i.consume_shortcut(&shortcut(cmd_shift, Key::Z)),
            i.consume_shortcut(&shortcut(cmd, Key::Z)),
            i.consume_shortcut(&shortcut(cmd, Key::Y)),
            i.consume_shortcut(&shortcut(cmd, Key::O)),
            i.consume_shortcut(&shortcut(cmd, Key::S)),
            i.consume_shortcut(&shortcut(cmd, Key::E)),
            i.consume_shortcut(&shortcut(cmd, Key::Q)),
        )
    });
    if redo || redo_y {
        app.redo();
    } else if undo {
        app.undo();
    }
    if open {
        app.open_dialog();
    }
    if save {
        app.save_sidecar();
    }
    if export {
        super::export::open_dialog(app);
    }
    if quit {
        app.request_quit(ctx);
    }
    // A window asking a question takes no playback keys.
    if app.pending.is_some() || app.browser.is_some() || app.export.confirm.is_some() {
        return;
    }
    let none = Modifiers::NONE;
    let popup_open = egui::Popup::is_any_open(ctx);
    let presets = ctx.input_mut(|i| {
        use super::view::Preset;
        [
            (Modifiers::COMMAND, Key::Num1, Preset::Back),
            (Modifiers::COMMAND, Key::Num3, Preset::Left),
            (none, Key::Num1, Preset::Front),
            (none, Key::Num3, Preset::Right),
            (none, Key::Num7, Preset::Top),
        ]
        .into_iter()
        .filter(|(m, k, _)| i.consume_key(*m, *k))
        .map(|(_, _, p)| p)
        .last()
    });
    if let Some(p) = presets {
        app.camera.preset = Some(p);
        app.status = format!("camera: {}", p.name());
    }
    let (nudge_back, nudge_on) = ctx.input_mut(|i| {
        (
            i.count_and_consume_key(Modifiers::ALT, Key::ArrowLeft),
            i.count_and_consume_key(Modifiers::ALT, Key::ArrowRight),
        )
    });
    let k = ctx.input_mut(|i| Keys {
        space: i.count_and_consume_key(none, Key::Space),
        back: i.count_and_consume_key(none, Key::ArrowLeft),
        on: i.count_and_consume_key(none, Key::ArrowRight),
        home: i.consume_key(none, Key::Home),
        end: i.consume_key(none, Key::End),
        prev_event: i.count_and_consume_key(none, Key::OpenBracket),
        next_event: i.count_and_consume_key(none, Key::CloseBracket),
        tab_back: i.count_and_consume_key(Modifiers::SHIFT, Key::Tab),
        tab: i.count_and_consume_key(none, Key::Tab),
        add: i.consume_key(none, Key::K) || i.consume_key(none, Key::Insert),
        delete: i.consume_key(none, Key::Delete) || i.consume_key(none, Key::Backspace),
        // An open list or menu takes Escape itself (it closes).
        escape: !popup_open && i.consume_key(none, Key::Escape),
        seam: i.consume_key(none, Key::S),
        overlay: i.consume_key(none, Key::O),
        frame: i.consume_key(none, Key::F),
        all: i.consume_key(none, Key::A),
        curves: i.consume_key(none, Key::J),
        flip: i.consume_key(none, Key::B),
        onion: i.consume_key(none, Key::G),
        trails: i.consume_key(none, Key::T),
        help: i.consume_key(none, Key::F1),
    });
    if k.space % 2 == 1 && app.unavailable().is_none() {
        app.playback.playing = !app.playback.playing;
    }
    let steps = k.on as i64 - k.back as i64;
    if steps != 0 {
        playback::step_frames(app, steps);
    }
    if k.home {
        playback::to_end(app, false);
    }
    if k.end {
        playback::to_end(app, true);
    }
    let nudge = nudge_on as i64 - nudge_back as i64;
    if nudge != 0 {
        super::plot::nudge_selected(app, nudge);
    }
    for _ in 0..k.prev_event {
        super::plot::jump_to_event(app, false);
    }
    for _ in 0..k.next_event {
        super::plot::jump_to_event(app, true);
    }
    let cycle = k.tab as i64 - k.tab_back as i64;
    if cycle != 0 {
        super::plot::cycle_selection(app, cycle);
    }
    if k.add {
        super::plot::add_event_at_playhead(app);
    }
    if k.delete {
        super::plot::delete_selected(app);
    }
    if k.escape {
        app.plot.selected = None;
        app.show_shortcuts = false;
        app.show_about = false;
        app.export.open = false;
    }
    if k.seam {
        let on = !app.playback.seam_mode;
        playback::set_seam_mode(app, on);
    }
    if k.overlay {
        app.view.layout = if app.view.layout == Layout::SideBySide { Layout::Overlaid } else { Layout::SideBySide };
    }
    if k.frame {
        if app.camera.hovered {
            app.camera.frame_all = true;
        } else {
            super::plot::frame_cycle(app);
        }
    }
    if k.all {
        app.plot.view = None;
    }
    if k.curves {
        app.show_curves = !app.show_curves;
    }
    if k.flip {
        app.flip_ab();
    }
    if k.onion {
        app.view.onion = !app.view.onion;
    }
    if k.trails {
        app.view.trails = !app.view.trails;
    }
    if k.help {
        app.show_shortcuts = !app.show_shortcuts;
    }
}

struct Keys {
    space: usize,
    back: usize,
    on: usize,
    home: bool,
    end: bool,
    prev_event: usize,
    next_event: usize,
    tab_back: usize,
    tab: usize,
    add: bool,
    delete: bool,
    escape: bool,
    seam: bool,
    overlay: bool,
    frame: bool,
    all: bool,
    curves: bool,
    flip: bool,
    onion: bool,
    trails: bool,
    help: bool,
}

/// After the panels: a widget other than a text field keeps no keyboard focus, so that the
/// next Space or arrow goes to playback.
pub fn release_focus(ctx: &egui::Context) {
    if !ctx.text_edit_focused()
        && let Some(id) = ctx.memory(|m| m.focused())
    {
        ctx.memory_mut(|m| m.surrender_focus(id));
    }
}
