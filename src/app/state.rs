//! The editor's state, free of any UI: the open document, its editable key events and settings,
//! undo and redo, the sidecar file that keeps hand edits, and the recent-files list.

use crate::cyclify::{CycleChoice, CyclifyOptions, FootLock, Method, RootBlend, RootMode, WeightCurve};
use crate::events::Contacts;
use crate::events::{EventAnalysis, EventKind, EventOptions, EventsDocument, KeyEvent, Side, analyse};
use crate::io::{LoadedClip, read_clip, write_atomic};
use crate::kinematics::{FootChoice, ModelPoses, bone_mesh, forward_kinematics};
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
    /// The joints whose distance drives the key events (the feet, or the hands for a wave),
    /// as the command line's `--left-foot` / `--right-foot`.
    #[serde(default)]
    pub event_joints: EventJoints,
}

/// Which pair of joints drives the key events.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EventJoints {
    /// The feet, found by name across the common conventions, else by topology.
    #[default]
    Feet,
    /// Two joints by name (the hands, for a wave).
    Named { left: String, right: String },
}

impl EventJoints {
    pub fn choice(&self) -> FootChoice {
        match self {
            EventJoints::Feet => FootChoice::Auto,
            EventJoints::Named { left, right } => FootChoice::Named { left: left.clone(), right: right.clone() },
        }
    }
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
    /// The cycle that was shown when its events were first edited, held while they are
    /// edited (its ends follow the events dragged at them); auto picks again only when asked
    /// (Re-pick cycle).
    Pinned {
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
            event_joints: EventJoints::Feet,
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
                CycleSetting::Span { start_secs, end_secs } | CycleSetting::Pinned { start_secs, end_secs } => {
                    CycleChoice::Span { start_secs: *start_secs, end_secs: *end_secs }
                }
            },
            blend: self.blend,
            neighbour_fraction: self.neighbour_fraction,
            reverse_root: if self.root_follows { RootBlend::FollowFirst } else { RootBlend::Blend },
            foot_lock: self.foot_lock,
            events: EventOptions { feet: self.event_joints.choice(), ..EventOptions::default() },
        }
    }

    /// Whether the blend length changes the loop of `method` (the guided technique's
    /// neighbour data and the crossfade use it; `auto` may pick either).
    pub fn blend_length_applies(method: Method) -> bool {
        matches!(method, Method::Auto | Method::Guided | Method::Crossfade)
    }

    /// Whether the blend curve changes the loop of `method`.
    pub fn blend_curve_applies(method: Method) -> bool {
        matches!(method, Method::Auto | Method::Guided | Method::Mirror | Method::Reverse)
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
    /// A four-legged rig's fore-foot distance per frame (body heights) and its strikes: shown
    /// beside the hind feet's, which cut the cycle. Empty for a biped.
    pub fore_distance: Vec<f32>,
    pub fore_strikes: Vec<KeyEvent>,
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
    /// Half the avatar's width at its bind pose (the largest horizontal distance of a mesh
    /// vertex from the meshes' middle), in the clip's units: how far apart the avatars stand
    /// side by side.
    pub half_width: f32,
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
    /// The event joints `distance`, `detected` and `contacts` were found with.
    analysed_joints: EventJoints,
    /// The feet and the hands found in the skeleton (joint names, left and right), for the
    /// event-joint picker.
    pub feet: (String, String),
    pub hands: Option<(String, String)>,
    /// The cycle the result shown loops (take seconds), which an edit of the events pins;
    /// `None` while there is none, and for a clip taken as a loop.
    pub shown_cycle: Option<(f64, f64)>,
    /// Set when an edit pinned the cycle shown (the editor says so once).
    pub just_pinned: bool,
    /// Bumped whenever `distance` is found again (other event joints).
    pub distance_version: u64,
}

type JointPair = (usize, usize);

/// A four-legged rig's fore-foot distance (body heights) and strikes, for the plot; empty
/// for a biped.
fn fore_curve(analysis: &EventAnalysis) -> (Vec<f32>, Vec<KeyEvent>) {
    let h = analysis.body.height;
    analysis.fore.as_ref().map_or((Vec::new(), Vec::new()), |fore| {
        let strikes = fore.events.iter().filter(|e| e.kind == crate::events::EventKind::Strike).copied().collect();
        (fore.distance.smooth.iter().map(|d| d / h).collect(), strikes)
    })
}

/// The largest horizontal distance (across `up`) of a vertex of `meshes` from their bounding
/// box's middle.
fn half_width(meshes: &[SkinnedMesh], up: glam::Vec3) -> f32 {
    let flat = |p: glam::Vec3| p - up * p.dot(up);
    let (mut lo, mut hi) = (glam::Vec3::splat(f32::INFINITY), glam::Vec3::splat(f32::NEG_INFINITY));
    for p in meshes.iter().flat_map(|m| m.positions()) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !lo.is_finite() {
        return 0.0;
    }
    let mid = flat(0.5 * (lo + hi));
    meshes.iter().flat_map(|m| m.positions()).map(|p| flat(*p).distance(mid)).fold(0.0, f32::max)
}

/// The event that fits at `t` between the events around it (sorted `events`; `value` the
/// foot distance at a time). Gait: among left and right strikes and mid-swings, the one that
/// keeps the left/right order (strikes alternate feet; a mid-swing is the foot that strikes
/// next, the other than the one that struck last), then the maximum/minimum alternation with
/// its neighbours, then the curve (a maximum where the curve stands above its neighbours'
/// mean). Other motion: a maximum or minimum by the same alternation and curve.
pub fn event_kind_at(events: &[KeyEvent], t: f64, value: impl Fn(f64) -> f32) -> KeyEvent {
    let at = events.partition_point(|e| e.t_secs < t);
    let (prev, next) = (at.checked_sub(1).map(|i| events[i]), events.get(at).copied());
    let gait = events.iter().any(|e| e.kind == EventKind::Strike);
    let strike_before = events[..at].iter().rev().find(|e| e.kind == EventKind::Strike).and_then(|e| e.side);
    let strike_after = events[at..].iter().find(|e| e.kind == EventKind::Strike).and_then(|e| e.side);
    let around: Vec<f32> = [prev, next].iter().flatten().map(|e| value(e.t_secs)).collect();
    let above = if around.is_empty() { true } else { value(t) >= around.iter().sum::<f32>() / around.len() as f32 };
    let cost = |e: &KeyEvent| -> f32 {
        let mut c = 0.0;
        for n in [prev, next].iter().flatten() {
            if n.is_max == e.is_max {
                c += 1.0;
            }
        }
        if e.is_max != above {
            c += 0.5;
        }
        match (e.kind, e.side) {
            (EventKind::Strike, Some(s)) => {
                c += 2.0 * (strike_before == Some(s)) as u8 as f32 + 2.0 * (strike_after == Some(s)) as u8 as f32;
            }
            (EventKind::MidSwing, Some(s)) => {
                c += 2.0 * (strike_after.is_some_and(|n| n != s)) as u8 as f32
                    + 2.0 * (strike_before == Some(s)) as u8 as f32;
            }
            _ => {}
        }
        c
    };
    let options: Vec<KeyEvent> = if gait {
        [(EventKind::Strike, true), (EventKind::MidSwing, false)]
            .into_iter()
            .flat_map(|(kind, is_max)| {
                [Side::Left, Side::Right].map(|s| KeyEvent { kind, side: Some(s), t_secs: t, is_max })
            })
            .collect()
    } else {
        [true, false].map(|is_max| KeyEvent { kind: EventKind::Extremum, side: None, t_secs: t, is_max }).to_vec()
    };
    options.into_iter().min_by(|a, b| cost(a).total_cmp(&cost(b))).expect("options are never empty")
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
        let names = |a: JointPair| {
            let sk = clip.skeleton();
            (sk.joints()[a.0].name.clone(), sk.joints()[a.1].name.clone())
        };
        let feet = names((analysis.body.feet.left.0, analysis.body.feet.right.0));
        let hands = crate::cyclify::Rig::with_poses(&clip, &poses, &FootChoice::Auto)
            .ok()
            .and_then(|r| r.hands)
            .map(|(l, r)| names((l.0, r.0)));
        // The file's skinned meshes (glTF, FBX), else the box body bound on the first frame.
        let meshes_from_file = !file.meshes.is_empty();
        let meshes =
            if meshes_from_file { file.meshes.clone() } else { bone_mesh(&clip, 0, h).ok().into_iter().collect() };
        let half_width = half_width(&meshes, analysis.body.up);
        let (fore_distance, fore_strikes) = fore_curve(&analysis);
        let mut doc = Document {
            half_width,
            fore_distance,
            fore_strikes,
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
            analysed_joints: EventJoints::Feet,
            feet,
            hands,
            shown_cycle: None,
            just_pinned: false,
            distance_version: 0,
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
            // The saved events are the edits; what was detected with the saved event joints is
            // what "edited" compares them with.
            let saved_events = doc.saved.events.clone();
            doc.reanalyse().with_context(|| side.display().to_string())?;
            doc.events = saved_events;
            doc.restored = Some(format!(
                "Restored the events and settings saved in {} (Edit > Reset events to detected, Reset settings).",
                side.file_name().map(|n| n.to_string_lossy()).unwrap_or_default()
            ));
        }
        let recovery = recovery_path(path);
        if recovery.exists() {
            let s = read(&recovery, &doc)?;
            let events = s.events.clone();
            doc.restore_snapshot(s);
            doc.reanalyse().with_context(|| recovery.display().to_string())?;
            doc.events = events;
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

    /// The key-event analysis with the settings' event joints, when they are not the ones
    /// the curve, the detected events and the contacts were found with: those are found again
    /// (the events themselves are left as they are).
    fn reanalyse(&mut self) -> Result<()> {
        if self.analysed_joints == self.settings.event_joints {
            return Ok(());
        }
        let options = EventOptions { feet: self.settings.event_joints.choice(), ..EventOptions::default() };
        let analysis = analyse(&self.clip, &self.poses, &options)?;
        self.apply_analysis(analysis);
        self.analysed_joints = self.settings.event_joints.clone();
        Ok(())
    }

    /// Whether the clip's rig walks on four legs (its fore feet are measured too).
    pub fn is_quadruped(&self) -> bool {
        !self.fore_distance.is_empty()
    }

    fn apply_analysis(&mut self, analysis: EventAnalysis) {
        let h = analysis.body.height;
        self.distance = analysis.distance.smooth.iter().map(|d| d / h).collect();
        (self.fore_distance, self.fore_strikes) = fore_curve(&analysis);
        self.distance_version += 1;
        self.detected = analysis.events;
        self.contacts = analysis.contacts;
        self.body_height = h;
    }

    /// Uses another pair of joints for the key events: the curve and the detected events are
    /// found again with them and replace the events, as one undo step. Fails (changing
    /// nothing) when the joints cannot drive events (no such joint, the same joint twice).
    pub fn set_event_joints(&mut self, joints: EventJoints) -> Result<()> {
        if joints == self.settings.event_joints {
            return Ok(());
        }
        let options = EventOptions { feet: joints.choice(), ..EventOptions::default() };
        let analysis = analyse(&self.clip, &self.poses, &options)?;
        let before = self.snapshot();
        self.apply_analysis(analysis);
        self.analysed_joints = joints.clone();
        self.settings.event_joints = joints;
        self.settings.cycle = CycleSetting::Auto;
        self.events = self.detected.clone();
        self.changed(before);
        Ok(())
    }

    /// The joints that drive the key events now, by name (left, right).
    pub fn event_joint_names(&self) -> (String, String) {
        match &self.settings.event_joints {
            EventJoints::Feet => self.feet.clone(),
            EventJoints::Named { left, right } => (left.clone(), right.clone()),
        }
    }

    /// Before an edit of the events: the cycle shown is held (pinned) unless one was already
    /// chosen by hand, so that auto does not pick another cycle because of the edit.
    fn pin_shown_cycle(&mut self) {
        if let (CycleSetting::Auto | CycleSetting::Candidate(_), Some((a, b))) =
            (&self.settings.cycle, self.shown_cycle)
        {
            self.settings.cycle = CycleSetting::Pinned { start_secs: a, end_secs: b };
            self.just_pinned = true;
        }
    }

    /// Lets auto choose the cycle again (after edits pinned it), as one undo step.
    pub fn repick_cycle(&mut self) {
        self.edit_settings(|s| s.cycle = CycleSetting::Auto);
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
        let old = e.t_secs;
        self.pin_shown_cycle();
        // A pinned cycle's end dragged with its event.
        if let CycleSetting::Pinned { start_secs, end_secs } = &mut self.settings.cycle {
            if (*start_secs - old).abs() < 1e-6 {
                *start_secs = t;
            }
            if (*end_secs - old).abs() < 1e-6 {
                *end_secs = t;
            }
        }
        self.events[i].t_secs = t;
        self.changed(before);
    }

    /// Adds an event at `t_secs`: the kind that keeps the alternation there (see
    /// [`event_kind_at`]); returns its index.
    pub fn add_event(&mut self, t_secs: f64) -> usize {
        let t = t_secs.clamp(0.0, self.clip.duration_secs() - self.clip.frame_time_secs());
        let before = self.snapshot();
        let at = self.events.partition_point(|e| e.t_secs < t);
        let dt = self.clip.frame_time_secs();
        let value = |t: f64| {
            let f = ((t / dt).round().max(0.0) as usize).min(self.distance.len().saturating_sub(1));
            self.distance.get(f).copied().unwrap_or(0.0)
        };
        let e = event_kind_at(&self.events, t, value);
        self.pin_shown_cycle();
        self.events.insert(at, e);
        self.changed(before);
        at
    }

    pub fn delete_event(&mut self, i: usize) {
        if i >= self.events.len() {
            return;
        }
        let before = self.snapshot();
        self.pin_shown_cycle();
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
        let events = s.events.clone();
        self.restore_snapshot(s);
        // Joints that analysed once analyse again.
        if self.reanalyse().is_err() {
            self.settings.event_joints = self.analysed_joints.clone();
        }
        self.events = events;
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
        let saved = self.saved.clone();
        let events = saved.events.clone();
        self.restore_snapshot(saved);
        if self.reanalyse().is_err() {
            self.settings.event_joints = self.analysed_joints.clone();
        }
        self.events = events;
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
