//! The editor's state, free of any UI: the open document, its editable key events and settings,
//! undo and redo, the sidecar file that keeps hand edits, and the recent-files list.

use crate::cyclify::{CycleChoice, CyclifyOptions, FootLock, Method, RootBlend, RootMode, WeightCurve};
use crate::events::Contacts;
use crate::events::{EventKind, EventOptions, EventsDocument, KeyEvent, Side, analyse};
use crate::io::{LoadedClip, read_clip, write_atomic};
use crate::kinematics::{ModelPoses, bone_mesh, forward_kinematics};
use crate::model::{Clip, SkinnedMesh};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Settings that drive the core; saved beside the clip with the events.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    pub method: Method,
    pub blend: WeightCurve,
    pub neighbour_fraction: f64,
    pub root_mode: RootMode,
    /// The reverse technique's root: true to let it follow the original (jump-turns).
    pub root_follows: bool,
    pub foot_lock: FootLock,
    /// `None`: automatic; `Some(i)`: candidate `i`; a span by hand otherwise.
    pub cycle: CycleSetting,
}

/// The cycle choice in a form that can be saved.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CycleSetting {
    #[default]
    Auto,
    Candidate(usize),
    Span {
        start_secs: f64,
        end_secs: f64,
    },
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            method: Method::Auto,
            blend: WeightCurve::Smoothstep,
            neighbour_fraction: 0.2,
            root_mode: RootMode::Travel,
            root_follows: false,
            foot_lock: FootLock::Auto,
            cycle: CycleSetting::Auto,
        }
    }
}

impl Settings {
    pub fn options(&self) -> CyclifyOptions {
        CyclifyOptions {
            method: self.method,
            cycle: match &self.cycle {
                CycleSetting::Auto => CycleChoice::Auto,
                CycleSetting::Candidate(i) => CycleChoice::Candidate(*i),
                CycleSetting::Span { start_secs, end_secs } => {
                    CycleChoice::Span { start_secs: *start_secs, end_secs: *end_secs }
                }
            },
            blend: self.blend,
            neighbour_fraction: self.neighbour_fraction,
            reverse_root: if self.root_follows { RootBlend::FollowFirst } else { RootBlend::Blend },
            foot_lock: self.foot_lock,
            events: EventOptions::default(),
        }
    }
}

/// What undo restores.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub events: Vec<KeyEvent>,
    pub settings: Settings,
}

/// The sidecar file `NAME.bvh.cyclify.json`: the events (in the format `cyclify events --json`
/// prints) and the settings.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Sidecar {
    #[serde(flatten)]
    pub events: EventsDocument,
    #[serde(default)]
    pub settings: Settings,
}

/// An open clip with its edits.
pub struct Document {
    pub path: PathBuf,
    /// The take (shared with the worker).
    pub clip: Arc<Clip>,
    /// The file as read: its format, meshes, animations and, for glTF, the whole document,
    /// which exports write back. Its `clip` is cut to the first frame (the take is `clip`
    /// above); only its skeleton matters to a write.
    pub file: LoadedClip,
    pub events: Vec<KeyEvent>,
    /// The events as detected when the clip was opened.
    pub detected: Vec<KeyEvent>,
    pub settings: Settings,
    /// Foot distance per frame (body heights), for the plot.
    pub distance: Vec<f32>,
    /// Forward kinematics of the whole take, and its foot contacts (the view shows the take
    /// when the playhead is outside the chosen cycle).
    pub poses: ModelPoses,
    pub contacts: Contacts,
    /// Body height in the clip's units.
    pub body_height: f32,
    /// The meshes drawn for the avatars: the file's skinned meshes, or boxes rigidly bound to
    /// the bones for a file without any (BVH).
    pub meshes: Vec<SkinnedMesh>,
    /// Whether `meshes` are the file's own (else the box body).
    pub meshes_from_file: bool,
    /// Different for every document opened (the renderer uploads a document's meshes once).
    pub generation: u64,
    pub undo: Vec<Snapshot>,
    pub redo: Vec<Snapshot>,
    /// The state last saved to the sidecar (or as opened when there is none): the document is
    /// dirty exactly when it differs, so undoing back to it clears the unsaved mark.
    saved: Snapshot,
    /// Said once after opening: edits were restored from the sidecar or the recovery file.
    pub restored: Option<String>,
    /// Bumped on every change of events or settings: the result shown is for this revision.
    pub revision: u64,
    /// Warnings from reading the file.
    pub warnings: Vec<String>,
    /// The state before a drag began: a whole drag is one undo step.
    gesture: Option<Snapshot>,
}

static NEXT_GENERATION: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// `clip.bvh` -> `clip.bvh.cyclify.json`.
pub fn sidecar_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".cyclify.json");
    path.with_file_name(name)
}

/// `clip.bvh` -> `clip.bvh.cyclify.recovery.json`: unsaved edits, written after every edit so
/// that they survive a crash; removed when the edits are saved or discarded.
pub fn recovery_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".cyclify.recovery.json");
    path.with_file_name(name)
}

impl Document {
    /// Reads a clip, its sidecar if there is one (hand edits come back), else detects events.
    pub fn open(path: &Path) -> Result<Document> {
        let mut file = read_clip(path)?;
        let first = file.clip.slice(0, 1);
        let clip = Arc::new(std::mem::replace(&mut file.clip, first));
        let poses = forward_kinematics(&clip);
        let analysis = analyse(&clip, &poses, &EventOptions::default()).with_context(|| path.display().to_string())?;
        let h = analysis.body.height;
        let distance = analysis.distance.smooth.iter().map(|d| d / h).collect();
        // The file's skinned meshes (glTF, FBX), else the box body bound on the first frame.
        let meshes_from_file = !file.meshes.is_empty();
        let meshes =
            if meshes_from_file { file.meshes.clone() } else { bone_mesh(&clip, 0, h).ok().into_iter().collect() };
        let mut doc = Document {
            path: path.to_owned(),
            detected: analysis.events.clone(),
            events: analysis.events.clone(),
            settings: Settings::default(),
            distance,
            poses,
            contacts: analysis.contacts,
            body_height: h,
            meshes,
            meshes_from_file,
            generation: NEXT_GENERATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            undo: Vec::new(),
            redo: Vec::new(),
            saved: Snapshot { events: analysis.events, settings: Settings::default() },
            restored: None,
            revision: 0,
            warnings: file.warnings.clone(),
            gesture: None,
            clip,
            file,
        };
        let read = |side: &Path, doc: &Document| -> Result<Snapshot> {
            let text = std::fs::read_to_string(side).with_context(|| side.display().to_string())?;
            let sidecar: Sidecar = serde_json::from_str(&text).with_context(|| side.display().to_string())?;
            let events =
                sidecar.events.to_events(doc.clip.duration_secs()).with_context(|| side.display().to_string())?;
            Ok(Snapshot { events, settings: sidecar.settings })
        };
        let side = sidecar_path(path);
        if side.exists() {
            doc.saved = read(&side, &doc)?;
            doc.restore_snapshot(doc.saved.clone());
            doc.restored = Some(format!(
                "Restored the events and settings saved in {} (Edit > Reset events to detected, Reset settings).",
                side.file_name().map(|n| n.to_string_lossy()).unwrap_or_default()
            ));
        }
        let recovery = recovery_path(path);
        if recovery.exists() {
            let s = read(&recovery, &doc)?;
            doc.restore_snapshot(s);
            doc.warnings.push(format!("restored unsaved edits from {}", recovery.display()));
            doc.restored = Some(format!(
                "Restored unsaved edits from {} (the last session ended without saving them).",
                recovery.file_name().map(|n| n.to_string_lossy()).unwrap_or_default()
            ));
        }
        Ok(doc)
    }

    fn restore_snapshot(&mut self, s: Snapshot) {
        self.events = s.events;
        self.settings = s.settings;
    }

    /// Edits not yet saved to the sidecar: the events or settings differ from the saved ones.
    pub fn is_dirty(&self) -> bool {
        self.events != self.saved.events || self.settings != self.saved.settings
    }

    /// Events back to the detected ones, as one undo step.
    pub fn reset_events(&mut self) {
        let before = self.snapshot();
        self.events = self.detected.clone();
        self.changed(before);
    }

    /// Settings back to the defaults, as one undo step.
    pub fn reset_settings(&mut self) {
        self.edit_settings(|s| *s = Settings::default());
    }

    /// Whether the events differ from the detected ones.
    pub fn events_edited(&self) -> bool {
        self.events != self.detected
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot { events: self.events.clone(), settings: self.settings.clone() }
    }

    /// Starts a gesture (a drag): the edits until [`Document::end_gesture`] undo as one.
    pub fn begin_gesture(&mut self) {
        self.gesture = Some(self.snapshot());
    }

    /// Whether a drag is going on.
    pub fn in_gesture(&self) -> bool {
        self.gesture.is_some()
    }

    pub fn end_gesture(&mut self) {
        if let Some(before) = self.gesture.take()
            && before != self.snapshot()
        {
            self.undo.push(before);
            self.redo.clear();
        }
    }

    fn changed(&mut self, before: Snapshot) {
        if before == self.snapshot() {
            return;
        }
        self.revision += 1;
        self.write_recovery();
        if self.gesture.is_some() {
            return;
        }
        self.undo.push(before);
        self.redo.clear();
    }

    /// Applies an edit to the settings as one undo step.
    pub fn edit_settings(&mut self, f: impl FnOnce(&mut Settings)) {
        let before = self.snapshot();
        f(&mut self.settings);
        self.changed(before);
    }

    /// Moves event `i` to `t_secs`, kept between its neighbours and inside the clip.
    pub fn move_event(&mut self, i: usize, t_secs: f64) {
        let Some(e) = self.events.get(i) else { return };
        let dt = self.clip.frame_time_secs();
        let lo = if i > 0 { self.events[i - 1].t_secs + dt } else { 0.0 };
        let hi = self.events.get(i + 1).map_or(self.clip.duration_secs() - dt, |n| n.t_secs - dt);
        let t = t_secs.clamp(lo, hi.max(lo));
        if (t - e.t_secs).abs() < 1e-9 {
            return;
        }
        let before = self.snapshot();
        self.events[i].t_secs = t;
        self.changed(before);
    }

    /// Adds an event at `t_secs`: the kind the alternation there asks for.
    pub fn add_event(&mut self, t_secs: f64) {
        let t = t_secs.clamp(0.0, self.clip.duration_secs() - self.clip.frame_time_secs());
        let before = self.snapshot();
        let at = self.events.partition_point(|e| e.t_secs < t);
        let prev = at.checked_sub(1).map(|i| self.events[i]);
        let is_max = prev.is_none_or(|p| !p.is_max);
        let gait = self.events.iter().any(|e| e.kind == EventKind::Strike);
        let (kind, side) = if gait {
            let side = prev.and_then(|p| p.side).map_or(Side::Left, |s| if is_max { s.other() } else { s });
            (if is_max { EventKind::Strike } else { EventKind::MidSwing }, Some(side))
        } else {
            (EventKind::Extremum, None)
        };
        self.events.insert(at, KeyEvent { kind, side, t_secs: t, is_max });
        self.changed(before);
    }

    pub fn delete_event(&mut self, i: usize) {
        if i >= self.events.len() {
            return;
        }
        let before = self.snapshot();
        self.events.remove(i);
        self.changed(before);
    }

    pub fn undo(&mut self) -> bool {
        let (from, to) = (&mut self.undo, &mut self.redo);
        let Some(s) = step_history(from, to, Snapshot { events: self.events.clone(), settings: self.settings.clone() })
        else {
            return false;
        };
        self.restore(s);
        true
    }

    /// Redoes the last undone edit.
    pub fn redo(&mut self) -> bool {
        let (from, to) = (&mut self.redo, &mut self.undo);
        let Some(s) = step_history(from, to, Snapshot { events: self.events.clone(), settings: self.settings.clone() })
        else {
            return false;
        };
        self.restore(s);
        true
    }

    fn restore(&mut self, s: Snapshot) {
        self.restore_snapshot(s);
        self.revision += 1;
        self.write_recovery();
    }

    fn sidecar_text(&self) -> Result<String> {
        let sidecar = Sidecar {
            events: EventsDocument::new(&self.events, self.clip.frame_time_secs()),
            settings: self.settings.clone(),
        };
        Ok(serde_json::to_string_pretty(&sidecar)?)
    }

    /// Best effort: a failure to write the recovery file must not stop an edit. Back at the
    /// saved state there is nothing to recover, and the file goes.
    fn write_recovery(&self) {
        if !self.is_dirty() {
            let _ = std::fs::remove_file(recovery_path(&self.path));
        } else if let Ok(text) = self.sidecar_text() {
            let _ = write_atomic(&recovery_path(&self.path), text.as_bytes());
        }
    }

    /// Writes the sidecar (atomically) and drops the recovery file.
    pub fn save_sidecar(&mut self) -> Result<PathBuf> {
        let path = sidecar_path(&self.path);
        write_atomic(&path, self.sidecar_text()?.as_bytes())?;
        self.saved = self.snapshot();
        let _ = std::fs::remove_file(recovery_path(&self.path));
        Ok(path)
    }

    /// Forgets unsaved edits: back to the saved state (the recovery file goes; the sidecar
    /// stays as it was).
    pub fn discard_edits(&mut self) {
        self.restore_snapshot(self.saved.clone());
        self.revision += 1;
        let _ = std::fs::remove_file(recovery_path(&self.path));
    }
}

/// The recent-files list, kept in the user's configuration folder.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Recent {
    pub files: Vec<PathBuf>,
}

impl Recent {
    const MAX: usize = 10;

    /// `$XDG_CONFIG_HOME/cyclify/recent.json` or `~/.config/cyclify/recent.json`.
    pub fn default_path() -> Option<PathBuf> {
        std::env::var_os("XDG_CONFIG_HOME")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))
            .map(|d| d.join("cyclify").join("recent.json"))
    }

    pub fn load(path: &Path) -> Recent {
        std::fs::read_to_string(path).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or_default()
    }

    pub fn add(&mut self, file: &Path) {
        let file = std::fs::canonicalize(file).unwrap_or_else(|_| file.to_owned());
        self.files.retain(|f| f != &file);
        self.files.insert(0, file);
        self.files.truncate(Self::MAX);
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
        }
        write_atomic(path, serde_json::to_string_pretty(self)?.as_bytes())?;
        Ok(())
    }
}

/// Pops the newest snapshot of `from`, pushing `now` onto `to` (one step of undo or redo).
fn step_history(from: &mut Vec<Snapshot>, to: &mut Vec<Snapshot>, now: Snapshot) -> Option<Snapshot> {
    let s = from.pop()?;
    to.push(now);
    Some(s)
}
