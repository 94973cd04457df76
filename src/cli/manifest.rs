//! The batch manifest `OUTDIR/cyclify-batch.json`: per output, the input it was made from (its
//! files' content hashes), the settings, the version, the figures and the row pictures of the
//! page. A run appends each finished clip to a journal (`cyclify-batch.journal`, one JSON
//! entry a line) after its output is committed, and at the end folds the journal into the
//! manifest, written atomically. An interrupted run leaves the last manifest and the journal:
//! [`Manifest::load`] reads both, so the outputs they describe are always complete files.

use crate::cyclify::{Method, MotionClass, SeamFigures};
use crate::io::FileError;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The manifest's file name in the output folder.
pub const MANIFEST_NAME: &str = "cyclify-batch.json";
/// The journal of an unfinished run, beside the manifest.
pub const JOURNAL_NAME: &str = "cyclify-batch.journal";
/// The page's file name in the output folder.
pub const PAGE_NAME: &str = "index.html";
/// The manifest's own format; a manifest of another format is read as empty (every clip
/// redone).
pub const MANIFEST_FORMAT: u32 = 1;

/// The program version recorded with every entry: an entry of another version is redone.
pub fn version() -> String {
    env!("CARGO_PKG_VERSION").to_string()
}

/// The whole manifest: every entry, keyed by its output path relative to the output folder
/// (`/` between folders).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    pub format: u32,
    /// The version of the last run.
    pub version: String,
    /// The libraries (folders or files) the last run was given, as given.
    pub libraries: Vec<PathBuf>,
    /// The last run's settings.
    pub settings: Option<super::batch::Settings>,
    pub entries: BTreeMap<String, Entry>,
}

/// One input file as it was when its loop was made.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InputFile {
    pub path: PathBuf,
    pub size: u64,
    /// Modification time, nanoseconds since the epoch: when size and time are unchanged the
    /// content is not hashed again (as `make` and `git` do).
    pub modified_ns: i128,
    /// xxh3-128 of the content, hexadecimal.
    pub hash: String,
}

/// One output (one clip, or one animation of a glTF or FBX file).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Entry {
    /// The output path relative to the output folder, `/` between folders (the key).
    pub output: String,
    /// The files written (the output, and a `.gltf`'s `.bin`), relative to the output folder.
    pub files: Vec<String>,
    /// The input as shown: its path relative to its library, `#ANIMATION` appended for one
    /// animation of several.
    pub name: String,
    /// The input file and, for a `.gltf`, the buffers it refers to.
    pub inputs: Vec<InputFile>,
    /// The animation or take (index, name), for glTF and FBX.
    pub animation: Option<(usize, String)>,
    pub settings: super::batch::Settings,
    /// The content hash of the editor's sidecar (`NAME.cyclify.json`) whose events and
    /// settings made this loop, when there is one.
    pub hand: Option<String>,
    pub version: String,
    pub outcome: Outcome,
}

/// What became of a clip.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// A loop was written (meeting the whole bar or not).
    Loop(Box<LoopRecord>),
    /// No loop: the clip could not be read or looped.
    Error { message: String },
}

/// Whether a clip's loop meets the whole bar.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Met,
    Missed,
    Error,
}

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Met => "met",
            Verdict::Missed => "missed",
            Verdict::Error => "error",
        }
    }
}

/// The loop written for a clip and its figures.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LoopRecord {
    pub method: Method,
    /// Why `auto` chose it (or "asked for").
    pub reason: String,
    pub class: MotionClass,
    /// The cycle, seconds into the clip (as read).
    pub cycle: (f64, f64),
    /// Frames of the loop (one repetition) and its frame time.
    pub frames: usize,
    pub frame_time_secs: f64,
    /// The written loop's figures, and the raw cut's.
    pub after: Figures,
    pub before: Figures,
    /// Every method tried, in [`Method::ALL`] order: its figures or why it made no loop.
    pub methods: Vec<(Method, Result<Figures, String>)>,
    /// The command line that makes the same loop.
    pub command: String,
    /// The small pictures of the page's table row.
    pub pictures: super::pictures::RowPictures,
}

impl Entry {
    pub fn verdict(&self) -> Verdict {
        match &self.outcome {
            Outcome::Loop(r) if r.after.seam().meets_bar() => Verdict::Met,
            Outcome::Loop(_) => Verdict::Missed,
            Outcome::Error { .. } => Verdict::Error,
        }
    }

    pub fn record(&self) -> Option<&LoopRecord> {
        match &self.outcome {
            Outcome::Loop(r) => Some(r),
            Outcome::Error { .. } => None,
        }
    }

    /// The page's name for the entry's detail file (`index_files/ID.js`): stable for an output.
    pub fn page_id(&self) -> String {
        format!("{:016x}", xxhash_rust::xxh3::xxh3_64(self.output.as_bytes()))
    }
}

/// [`SeamFigures`] as stored: every figure, read back whole.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Figures {
    pub class: MotionClass,
    pub step_ratio: f32,
    pub accel_ratio: f32,
    pub max_joint_step_ratio: f32,
    pub deviation: f32,
    pub foot_skate: f32,
    pub foot_skate_original: f32,
    pub joint_range_ok: f32,
    pub joint_range_excess_deg: f32,
    pub loop_delta_distance: f32,
    pub loop_delta_yaw_deg: f32,
    pub interior_pop: f32,
    pub interior_accel: f32,
    pub turn_error_deg: f32,
    pub laterality: Option<f32>,
    pub laterality_original: Option<f32>,
    pub pose_deviation: f32,
    /// How far a held foot stays from the capture's plant (percent of body height).
    #[serde(default)]
    pub foot_lock_offset: f32,
    /// The part of the capture's reach the loop covers, and its length over the motion's period.
    #[serde(default = "one")]
    pub coverage: f32,
    #[serde(default)]
    pub period_ratio: Option<f32>,
}

fn one() -> f32 {
    1.0
}

impl From<&SeamFigures> for Figures {
    fn from(f: &SeamFigures) -> Figures {
        Figures {
            class: f.class,
            step_ratio: f.step_ratio,
            accel_ratio: f.accel_ratio,
            max_joint_step_ratio: f.max_joint_step_ratio,
            deviation: f.deviation,
            foot_skate: f.foot_skate,
            foot_skate_original: f.foot_skate_original,
            joint_range_ok: f.joint_range_ok,
            joint_range_excess_deg: f.joint_range_excess_deg,
            loop_delta_distance: f.loop_delta_distance,
            loop_delta_yaw_deg: f.loop_delta_yaw_deg,
            interior_pop: f.interior_pop,
            interior_accel: f.interior_accel,
            turn_error_deg: f.turn_error_deg,
            laterality: f.laterality,
            laterality_original: f.laterality_original,
            pose_deviation: f.pose_deviation,
            foot_lock_offset: f.foot_lock_offset,
            coverage: f.coverage,
            period_ratio: f.period_ratio,
        }
    }
}

impl Figures {
    /// The core's figures again, for its verdicts ([`SeamFigures::meets_bar`], `misses`).
    pub fn seam(&self) -> SeamFigures {
        SeamFigures {
            class: self.class,
            step_ratio: self.step_ratio,
            accel_ratio: self.accel_ratio,
            max_joint_step_ratio: self.max_joint_step_ratio,
            deviation: self.deviation,
            foot_skate: self.foot_skate,
            foot_skate_original: self.foot_skate_original,
            joint_range_ok: self.joint_range_ok,
            joint_range_excess_deg: self.joint_range_excess_deg,
            loop_delta_distance: self.loop_delta_distance,
            loop_delta_yaw_deg: self.loop_delta_yaw_deg,
            interior_pop: self.interior_pop,
            interior_accel: self.interior_accel,
            turn_error_deg: self.turn_error_deg,
            laterality: self.laterality,
            laterality_original: self.laterality_original,
            pose_deviation: self.pose_deviation,
            foot_lock_offset: self.foot_lock_offset,
            coverage: self.coverage,
            period_ratio: self.period_ratio,
        }
    }
}

impl Manifest {
    pub fn new() -> Manifest {
        Manifest { format: MANIFEST_FORMAT, version: version(), ..Manifest::default() }
    }

    /// Reads `dir`'s manifest and replays the journal an interrupted run left (a last line cut
    /// short by the interruption is ignored). No manifest: an empty one. A manifest that is not
    /// one (bad JSON) is an error that names it; one of another format is read as empty.
    pub fn load(dir: &Path) -> Result<Manifest> {
        let path = dir.join(MANIFEST_NAME);
        let mut manifest = match std::fs::read(&path) {
            Ok(bytes) => {
                let m: Manifest = serde_json::from_slice(&bytes).with_context(|| {
                    format!("{}: not a cyclify batch manifest (move it away to start afresh)", path.display())
                })?;
                if m.format == MANIFEST_FORMAT { m } else { Manifest::new() }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Manifest::new(),
            Err(cause) => return Err(FileError::Io { path, cause }.into()),
        };
        let journal = dir.join(JOURNAL_NAME);
        if let Ok(text) = std::fs::read_to_string(&journal) {
            for line in text.lines().filter(|l| !l.trim().is_empty()) {
                match serde_json::from_str::<JournalLine>(line) {
                    Ok(JournalLine::Put(e)) => {
                        manifest.entries.insert(e.output.clone(), *e);
                    }
                    Ok(JournalLine::Remove(key)) => {
                        manifest.entries.remove(&key);
                    }
                    Err(_) => break, // cut short by an interruption: nothing after it was written
                }
            }
        }
        Ok(manifest)
    }

    /// Writes the manifest atomically and removes the journal it now holds.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let path = dir.join(MANIFEST_NAME);
        let mut file = crate::io::AtomicFile::create(&path)?;
        serde_json::to_writer(&mut file, self).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        file.commit()?;
        match std::fs::remove_file(dir.join(JOURNAL_NAME)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(FileError::Io { path: dir.join(JOURNAL_NAME), cause: e }.into())
            }
            _ => Ok(()),
        }
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
enum JournalLine {
    Put(Box<Entry>),
    Remove(String),
}

/// The journal of a run in progress: each line is written whole with one `write` call and
/// flushed to the file at once, so a run killed at any point leaves whole lines and at most
/// one cut short (which [`Manifest::load`] ignores).
pub struct Journal {
    path: PathBuf,
    file: std::fs::File,
}

impl Journal {
    pub fn open(dir: &Path) -> Result<Journal> {
        let path = dir.join(JOURNAL_NAME);
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|cause| FileError::Io { path: path.clone(), cause })?;
        Ok(Journal { path, file })
    }

    /// Records an entry whose files are all committed.
    pub fn put(&mut self, entry: &Entry) -> Result<()> {
        self.line(&JournalLine::Put(Box::new(entry.clone())))
    }

    /// Records that an output is gone (its files removed, or about to be replaced).
    pub fn remove(&mut self, key: &str) -> Result<()> {
        self.line(&JournalLine::Remove(key.to_string()))
    }

    fn line(&mut self, line: &JournalLine) -> Result<()> {
        let mut bytes = serde_json::to_vec(line)?;
        bytes.push(b'\n');
        self.file.write_all(&bytes).map_err(|cause| FileError::Io { path: self.path.clone(), cause })?;
        Ok(())
    }
}
