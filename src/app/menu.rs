//! The menu bar: File, Edit, View, Help, and the open file's name (with `•` while it has
//! unsaved edits).

use super::{EditorApp, Layout, plot};

pub fn menu_ui(app: &mut EditorApp, ui: &mut egui::Ui) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| file_menu(app, ui));
        ui.menu_button("Edit", |ui| edit_menu(app, ui));
        ui.menu_button("View", |ui| view_menu(app, ui));
        ui.menu_button("Help", |ui| {
            if ui.button("Shortcuts  (F1)").clicked() {
                app.show_shortcuts = true;
                ui.close();
            }
            if ui.button("About").clicked() {
                app.show_about = true;
                ui.close();
            }
        });
        ui.separator();
        if let Some(d) = &app.document {
            let name = d.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let dirty = d.is_dirty();
            let label = ui.label(format!("{name}{}", if dirty { " •" } else { "" }));
            label.on_hover_text(if dirty {
                format!("{}\nunsaved edits (File > Save Events and Settings)", d.path.display())
            } else {
                d.path.display().to_string()
            });
        }
    });
}

fn file_menu(app: &mut EditorApp, ui: &mut egui::Ui) {
    if ui.button("Open…  (Ctrl+O)").clicked() {
        app.open_dialog();
        ui.close();
    }
    if ui
        .button("Open Library…")
        .on_hover_text("A folder written by `cyclify batch`: its clips listed beside the view")
        .clicked()
    {
        super::library::open_library_dialog(app);
        ui.close();
    }
    ui.menu_button("Open Recent", |ui| {
        let files = app.recent.files.clone();
        if files.is_empty() {
            ui.label("(none)");
        }
        for f in files {
            if ui.button(f.display().to_string()).clicked() {
                app.open(&f);
                ui.close();
            }
        }
    });
    ui.separator();
    let has_doc = app.document.is_some();
    let sidecar = app.document.as_ref().map_or_else(
        || "NAME.bvh.cyclify.json".to_string(),
        |d| {
            super::state::sidecar_path(&d.path)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        },
    );
    let save = ui
        .add_enabled(has_doc, egui::Button::new("Save Events and Settings  (Ctrl+S)"))
        .on_hover_text(format!(
            "Writes the key events and settings beside the clip ({sidecar}); reopening the clip restores them"
        ))
        .on_disabled_hover_text("no clip is open");
    if save.clicked() {
        app.save_sidecar();
        ui.close();
    }
    let why = app.unavailable();
    let export = ui
        .add_enabled(why.is_none(), egui::Button::new("Export As…  (Ctrl+E)"))
        .on_disabled_hover_text(format!("Nothing to export: {}", why.clone().unwrap_or_default()));
    if export.clicked() {
        super::export::open_dialog(app);
        ui.close();
    }
    ui.separator();
    if ui.button("Quit  (Ctrl+Q)").clicked() {
        app.request_quit(ui.ctx());
        ui.close();
    }
}

fn edit_menu(app: &mut EditorApp, ui: &mut egui::Ui) {
    let (can_undo, can_redo) =
        app.document.as_ref().map_or((false, false), |d| (!d.undo.is_empty(), !d.redo.is_empty()));
    if ui.add_enabled(can_undo, egui::Button::new("Undo  (Ctrl+Z)")).clicked() {
        app.undo();
        ui.close();
    }
    if ui.add_enabled(can_redo, egui::Button::new("Redo  (Ctrl+Shift+Z)")).clicked() {
        app.redo();
        ui.close();
    }
    ui.separator();
    let edited = app.document.as_ref().is_some_and(|d| d.events_edited());
    if ui
        .add_enabled(edited, egui::Button::new("Reset Events to Detected"))
        .on_hover_text("Puts back the key events as detected in the clip (one undo step)")
        .clicked()
    {
        if let Some(d) = app.document.as_mut() {
            d.reset_events();
        }
        app.plot.selected = None;
        app.after_event_edit();
        ui.close();
    }
    let custom = app.document.as_ref().is_some_and(|d| d.settings != super::state::Settings::default());
    if ui
        .add_enabled(custom, egui::Button::new("Reset Settings"))
        .on_hover_text("Method, blend, root, foot lock and cycle back to their defaults (one undo step)")
        .clicked()
    {
        if let Some(d) = app.document.as_mut() {
            d.reset_settings();
        }
        app.after_edit();
        ui.close();
    }
    let held = app.document.as_ref().is_some_and(|d| d.settings.cycle != super::state::CycleSetting::Auto);
    if ui
        .add_enabled(held, egui::Button::new("Re-pick Cycle"))
        .on_hover_text("Let auto choose the most typical cycle again (editing a cycle's events holds it)")
        .clicked()
    {
        app.repick_cycle();
        ui.close();
    }
}

fn view_menu(app: &mut EditorApp, ui: &mut egui::Ui) {
    ui.radio_value(&mut app.view.layout, Layout::SideBySide, "Side by side  (O)");
    ui.radio_value(&mut app.view.layout, Layout::Overlaid, "Overlaid, corrected translucent  (O)");
    if ui
        .radio(app.view.layout == Layout::Flip, "A/B: one avatar, flipped  (B)")
        .on_hover_text("One avatar in one place: B flips it between the original (A) and the corrected loop (B)")
        .clicked()
    {
        app.flip_ab();
    }
    ui.separator();
    ui.checkbox(&mut app.view.onion, "Onion Skins  (G)")
        .on_hover_text("A few poses either side of the one shown, fading: earlier ones bluish, later ones orange; they run across the seam");
    ui.checkbox(&mut app.view.trails, "Trajectories  (T)")
        .on_hover_text("The root's path (the avatar's colour) and each foot's (left blue, right orange) on the ground; a white tick where the avatar is now");
    ui.checkbox(&mut app.view.materials, "Material Colours")
        .on_hover_text("The file's material colours and base-colour textures; off: each avatar in its colour (green original, red corrected)");
    ui.menu_button("Camera", |ui| {
        use super::view::Preset;
        for (p, key) in [
            (Preset::Front, "1"),
            (Preset::Right, "3"),
            (Preset::Top, "7"),
            (Preset::Back, "Ctrl+1"),
            (Preset::Left, "Ctrl+3"),
        ] {
            let mut name = p.name().to_string();
            name[..1].make_ascii_uppercase();
            if ui.button(format!("{name}  ({key})")).clicked() {
                app.camera.preset = Some(p);
                ui.close();
            }
        }
    });
    ui.separator();
    ui.checkbox(&mut app.view.mesh, "Mesh")
        .on_hover_text("The file's skinned mesh (glTF, FBX), or boxes around the bones for a file without one (BVH)");
    ui.checkbox(&mut app.view.bones, "Bones").on_hover_text("The bones, on top of the mesh");
    ui.checkbox(&mut app.view.contacts, "Contacts").on_hover_text("Planted feet marked in yellow");
    ui.checkbox(&mut app.view.follow, "Follow camera").on_hover_text("The camera follows the avatars as they travel");
    if ui.button("Frame Both Avatars  (F over the view)").clicked() {
        app.camera.frame_all = true;
        ui.close();
    }
    ui.separator();
    if ui.button("Frame Chosen Cycle in the Plot  (F)").clicked() {
        plot::frame_cycle(app);
        ui.close();
    }
    if ui.button("Whole Take in the Plot  (A)").clicked() {
        app.plot.view = None;
        ui.close();
    }
    ui.checkbox(&mut app.show_curves, "Joint Curves Panel  (J)");
}
