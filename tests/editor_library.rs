//! The editor's library (a `cyclify batch` output) driven through its UI by egui_kittest:
//! File > Open Library, the clip list with verdicts and methods, the failures filter,
//! Ctrl+PageDown / Ctrl+PageUp, and a hand fix saved into the batch output (the loop, the
//! manifest and the page), which a later `cyclify batch` keeps.
#![cfg(feature = "gui")]

mod common;

use cyclify::app::EditorApp;
use cyclify::cli::manifest::{Manifest, Verdict};
use egui::{Key, Modifiers};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A library of three clips (one meeting the bar, one missing it, one that cannot be read)
/// and its batch output. Returns (library, output folder).
fn batch_output(name: &str) -> (PathBuf, PathBuf) {
    let clips = common::shared_clips();
    let dir = std::env::temp_dir().join(format!("cyclify-library-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let lib = dir.join("lib");
    std::fs::create_dir_all(lib.join("walks")).unwrap();
    std::fs::copy(clips.join("cmu-bvh11/131_01.bvh"), lib.join("walks/131_01.bvh")).unwrap();
    std::fs::copy(clips.join("cmu-daz/14_04.bvh"), lib.join("14_04.bvh")).unwrap();
    std::fs::write(lib.join("broken.bvh"), "HIERARCHY\nROOT Hips\n").unwrap();
    let out = dir.join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_cyclify"))
        .args(["batch", lib.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stdout));
    (lib, out)
}

fn harness() -> Harness<'static, EditorApp> {
    let mut app = EditorApp::headless(None);
    app.playback.playing = false;
    let mut h = Harness::builder()
        .with_size([1400.0, 900.0])
        .with_max_steps(32)
        .build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    h.run();
    h
}

fn open_by_menu(h: &mut Harness<'static, EditorApp>, path: &Path) {
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Open Library…").click();
    h.run();
    h.get_by_label("Open Library");
    h.state_mut().library_dialog.as_mut().unwrap().path.clear();
    h.get_by_label("Folder").focus();
    h.get_by_label("Folder").type_text(&path.display().to_string());
    h.run();
    h.get_by_label("Open").click();
    h.run();
}

fn open_clip(h: &Harness<'static, EditorApp>) -> Option<String> {
    h.state().document.as_ref().map(|d| d.path.file_name().unwrap().to_string_lossy().into_owned())
}

#[test]
fn open_library_lists_every_clip_with_its_verdict_and_method() {
    let (_, out) = batch_output("list");
    let mut h = harness();
    open_by_menu(&mut h, &out);
    assert!(h.state().library.is_some(), "{:?}", h.state().error);
    h.get_by_label("1 of 3 loops meet the bar");
    // Verdict, method and name on each row.
    let m = Manifest::load(&out).unwrap();
    for e in m.entries.values() {
        let method = e.record().map_or("-", |r| r.method.name());
        let mark = match e.verdict() {
            Verdict::Met => "met ",
            Verdict::Missed => "miss",
            Verdict::Error => "err ",
        };
        h.get_by_label_contains(&format!("{mark} {method:<11} {}", e.name));
    }
    // The first failure opens first; a click on a row opens that clip.
    assert!(open_clip(&h).is_some_and(|n| n != "131_01.bvh"), "{:?}", open_clip(&h));
    h.get_by_label_contains(" walks/131_01.bvh").click();
    h.run();
    assert_eq!(open_clip(&h).as_deref(), Some("131_01.bvh"));
    assert!(h.state().computed.is_some(), "the clip's loop is shown");
    // The failures alone.
    h.get_by_label("Failures only").click();
    h.run();
    assert!(h.query_by_label_contains(" walks/131_01.bvh").is_none(), "a clip meeting the bar is hidden");
    h.get_by_label_contains("14_04.bvh");
    h.get_by_label_contains("broken.bvh");
    // The library also opens from its manifest, as `cyclify OUTDIR` opens the folder.
    let mut h2 = harness();
    open_by_menu(&mut h2, &out.join("cyclify-batch.json"));
    assert!(h2.state().library.is_some());
    // Not a library: said in the window.
    let mut h3 = harness();
    open_by_menu(&mut h3, out.parent().unwrap());
    assert!(h3.state().library.is_none());
    h3.get_by_label_contains("not a batch output");
}

#[test]
fn ctrl_page_down_and_up_step_through_the_list() {
    let (_, out) = batch_output("step");
    let mut h = harness();
    cyclify::app::library::open_library(h.state_mut(), &out);
    h.run();
    let order: Vec<String> = h.state().library.as_ref().unwrap().listed().iter().map(|e| e.output.clone()).collect();
    assert_eq!(order.len(), 3);
    let selected = |h: &Harness<'static, EditorApp>| h.state().library.as_ref().unwrap().selected.clone().unwrap();
    // The first failure is selected on opening: 14_04 (listed first by name).
    assert_eq!(selected(&h), order[0]);
    h.key_press_modifiers(Modifiers::COMMAND, Key::PageDown);
    h.run();
    assert_eq!(selected(&h), order[1]);
    h.key_press_modifiers(Modifiers::COMMAND, Key::PageDown);
    h.run();
    assert_eq!(selected(&h), order[2]);
    assert_eq!(open_clip(&h).as_deref(), Some("131_01.bvh"));
    h.key_press_modifiers(Modifiers::COMMAND, Key::PageDown);
    h.run();
    assert_eq!(selected(&h), order[2], "the last clip stays the last");
    h.key_press_modifiers(Modifiers::COMMAND, Key::PageUp);
    h.run();
    assert_eq!(selected(&h), order[1]);
    // The buttons do the same.
    h.get_by_label("Next").click();
    h.run();
    assert_eq!(selected(&h), order[2]);
    h.get_by_label("Previous").click();
    h.run();
    assert_eq!(selected(&h), order[1]);
    // With the failures alone, the next clip skips those meeting the bar.
    h.state_mut().library.as_mut().unwrap().failures_only = true;
    h.key_press_modifiers(Modifiers::COMMAND, Key::PageUp);
    h.run();
    assert_eq!(selected(&h), order[0]);
}

#[test]
fn saving_a_hand_fix_writes_the_loop_manifest_and_page_and_batch_keeps_it() {
    let (lib, out) = batch_output("save");
    let mut h = harness();
    cyclify::app::library::open_library(h.state_mut(), &out);
    h.run();
    let key = "walks/131_01.loop.bvh".to_string();
    cyclify::app::library::open_entry(h.state_mut(), &key);
    h.run();
    assert_eq!(open_clip(&h).as_deref(), Some("131_01.bvh"));
    let before = Manifest::load(&out).unwrap().entries[&key].clone();
    let page_before = std::fs::read_to_string(out.join("index.html")).unwrap();
    let loop_before = std::fs::read(out.join(&key)).unwrap();
    // A hand fix: the method set to crossfade in the side panel.
    h.get_by_label("Method").click();
    h.run();
    h.get_by_label("crossfade").click();
    h.run();
    assert_eq!(h.state().document.as_ref().unwrap().settings.method, cyclify::cyclify::Method::Crossfade);
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run();
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    let said = h.state().library.as_ref().unwrap().message.clone().unwrap_or_default();
    assert!(said.starts_with("Wrote walks/131_01.loop.bvh into the library"), "{said}");
    assert!(h.query_all_by_label_contains("Wrote walks/131_01.loop.bvh into the library").count() >= 1);
    // The loop, the manifest and the page are the hand fix's.
    let after = Manifest::load(&out).unwrap().entries[&key].clone();
    assert!(after.hand.is_some(), "the entry records the hand edits");
    assert_eq!(after.record().unwrap().method, cyclify::cyclify::Method::Crossfade);
    assert_ne!(after.record().unwrap().after, before.record().unwrap().after);
    assert_ne!(std::fs::read(out.join(&key)).unwrap(), loop_before, "the loop was written again");
    let page_after = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert_ne!(page_after, page_before, "the page was written again");
    assert!(page_after.contains("\"m\":\"crossfade\""));
    // The list shows the new method at once.
    h.get_by_label_contains("crossfade   walks/131_01.bvh");
    // A later batch run keeps the hand fix: nothing made again, the same entry.
    let rerun = Command::new(env!("CARGO_BIN_EXE_cyclify"))
        .args(["batch", lib.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .output()
        .unwrap();
    let made = String::from_utf8_lossy(&rerun.stderr).lines().filter(|l| l.starts_with('[')).count();
    assert_eq!(made, 0, "{}", String::from_utf8_lossy(&rerun.stderr));
    assert_eq!(Manifest::load(&out).unwrap().entries[&key], after);
}
