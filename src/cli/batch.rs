//! `cyclify batch LIBRARY... -o OUTDIR`: every clip of a library looped into a mirror of its
//! folders, incrementally (see [`super::manifest`]), with a page of the results
//! (`OUTDIR/index.html`, see [`super::page`]).
//!
//! A run walks the libraries as `report` does, plans (an output whose input files, settings,
//! version and hand edits are unchanged is kept; outputs of inputs no longer in the libraries
//! are removed unless `--keep-orphans`), loops the rest in parallel (a few clips in memory at
//! a time, each output written atomically and then recorded in the journal), folds the journal
//! into the manifest, writes the page and prints what met the bar. Exit status: 0 when every
//! loop meets the whole bar, 3 when some were written missing it, 1 when some clips could not
//! be read (or the run could not finish: a full disk).

use super::manifest::{Entry, Figures, InputFile, Journal, LoopRecord, Manifest, Outcome, PAGE_NAME, Verdict, version};
use super::{LoopSettings, loop_clip, walk_clips};
use crate::cyclify::{Cyclifier, CyclifyReport, FootLock, Method, MotionClass, RootMode, WeightCurve};
use crate::events::{EventsDocument, KeyEvent, analyse};
use crate::formats::{AnimationChoice, SceneReadOptions};
use crate::io::{FileError, LoadedClip, OutputFormat, WriteOptions, read_clip_with, write_frames};
use crate::kinematics::forward_kinematics;
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// The folder beside a page that holds its clips' detail files.
pub fn detail_dir(page: &Path) -> PathBuf {
    let stem = page.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "page".into());
    page.with_file_name(format!("{stem}_files"))
}

/// A command's exit status other than 0 or 1, with what to say (printed on standard error).
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct ExitStatus {
    pub code: u8,
    pub message: String,
}

/// Arguments of `cyclify batch`.
#[derive(Args, Debug, Clone)]
pub struct BatchArgs {
    /// Clip files or folders (searched recursively for .bvh, .gltf, .glb and .fbx files).
    #[arg(required = true, value_name = "LIBRARY")]
    pub libraries: Vec<PathBuf>,
    /// The output folder: a mirror of the libraries' folders with one loop per clip
    /// (`walks/a.bvh` to `OUTDIR/walks/a.loop.bvh`), the manifest `cyclify-batch.json` and the
    /// page `index.html`.
    #[arg(short, long, value_name = "OUTDIR")]
    pub output: PathBuf,
    /// The glTF animation or FBX take to loop, by name or index, or `all` for every one (one
    /// output each, `NAME.ANIMATION.loop.EXT`); default: the first.
    #[arg(long, value_name = "NAME|INDEX|all")]
    pub animation: Option<String>,
    /// Sample glTF and FBX animations at this rate instead of their own key rate.
    #[arg(long, value_name = "FPS", value_parser = super::parse_fps)]
    pub fps: Option<f64>,
    /// Output format; default: the input's (GLB for FBX, which cyclify reads only).
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
    #[command(flatten)]
    pub settings: LoopSettings,
    /// Keep the outputs whose input is no longer in the libraries (default: removed).
    #[arg(long)]
    pub keep_orphans: bool,
    /// Print nothing while working (the summary still ends the run).
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FormatArg {
    Bvh,
    Glb,
    Gltf,
}

impl FormatArg {
    pub fn extension(self) -> &'static str {
        match self {
            FormatArg::Bvh => "bvh",
            FormatArg::Glb => "glb",
            FormatArg::Gltf => "gltf",
        }
    }

    /// The input's own format by its extension (GLB for FBX).
    fn of_input(path: &Path) -> FormatArg {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("bvh") => FormatArg::Bvh,
            Some("gltf") => FormatArg::Gltf,
            _ => FormatArg::Glb,
        }
    }
}

/// The settings a loop was made with, as the manifest records them: a loop whose settings
/// differ is made again.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    pub method: Method,
    pub cycle: String,
    pub blend: String,
    pub root: String,
    /// `--face`: the axis the character is turned to face (`+z`), if any.
    #[serde(default)]
    pub face: Option<String>,
    pub neighbour: f64,
    pub root_follows: bool,
    pub foot_lock: FootLock,
    pub closing_frame: bool,
    pub ground: bool,
    pub left_foot: Option<String>,
    pub right_foot: Option<String>,
    pub animation: Option<String>,
    pub fps: Option<f64>,
    /// `None`: the input's format.
    pub format: Option<FormatArg>,
}

fn value_name<T: ValueEnum>(v: &T) -> String {
    v.to_possible_value().map(|p| p.get_name().to_string()).unwrap_or_default()
}

impl Settings {
    pub fn of(args: &BatchArgs) -> Settings {
        let s = &args.settings;
        Settings {
            method: s.method,
            cycle: s.cycle.trim().to_string(),
            blend: value_name(&s.blend),
            root: value_name(&s.root),
            face: s.face.map(|f| f.name().to_string()),
            neighbour: s.neighbour,
            root_follows: s.root_follows,
            foot_lock: s.foot_lock,
            closing_frame: s.closing_frame,
            ground: s.detect.ground,
            left_foot: s.detect.left_foot.clone(),
            right_foot: s.detect.right_foot.clone(),
            animation: args.animation.clone(),
            fps: args.fps,
            format: args.format,
        }
    }

    /// The loop settings these stand for.
    pub fn loop_settings(&self) -> Result<LoopSettings> {
        let parse = |what: &str, v: &str| anyhow::anyhow!("the manifest's {what} {v:?} is not one cyclify knows");
        Ok(LoopSettings {
            method: self.method,
            cycle: self.cycle.clone(),
            blend: super::BlendArg::from_str(&self.blend, true).map_err(|_| parse("blend", &self.blend))?,
            root: super::RootArg::from_str(&self.root, true).map_err(|_| parse("root", &self.root))?,
            face: match &self.face {
                Some(f) => Some(crate::cyclify::Facing::parse(f).ok_or_else(|| parse("face", f))?),
                None => None,
            },
            neighbour: self.neighbour,
            root_follows: self.root_follows,
            foot_lock: self.foot_lock,
            closing_frame: self.closing_frame,
            detect: super::DetectArgs {
                ground: self.ground,
                left_foot: self.left_foot.clone(),
                right_foot: self.right_foot.clone(),
            },
        })
    }

    fn all_animations(&self) -> bool {
        self.animation.as_deref().is_some_and(|a| a.eq_ignore_ascii_case("all"))
    }

    /// The command-line flags that differ from the defaults, for the reproducing command.
    fn flags(&self, hand: Option<&Hand>) -> Vec<String> {
        let d = Settings::default();
        let mut out = Vec::new();
        let (method, cycle, blend, neighbour, root, root_follows, foot_lock) = match hand {
            Some(h) => {
                (h.method, h.cycle.clone(), h.blend.clone(), h.neighbour, h.root.clone(), h.root_follows, h.foot_lock)
            }
            None => (
                self.method,
                self.cycle.clone(),
                self.blend.clone(),
                self.neighbour,
                self.root.clone(),
                self.root_follows,
                self.foot_lock,
            ),
        };
        if method != d.method {
            out.push(format!("--method {}", value_name(&method)));
        }
        if cycle != d.cycle {
            out.push(format!("--cycle {}", shell_word(&cycle)));
        }
        if blend != d.blend {
            out.push(format!("--blend {blend}"));
        }
        if root != d.root {
            out.push(format!("--root {root}"));
        }
        if let Some(face) = &self.face {
            out.push(format!("--face={face}"));
        }
        if neighbour != d.neighbour {
            out.push(format!("--neighbour {neighbour}"));
        }
        if root_follows {
            out.push("--root-follows".into());
        }
        if foot_lock != d.foot_lock {
            out.push(format!("--foot-lock {}", value_name(&foot_lock)));
        }
        if self.closing_frame {
            out.push("--closing-frame".into());
        }
        if self.ground {
            out.push("--ground".into());
        }
        if let (Some(l), Some(r)) = (&self.left_foot, &self.right_foot) {
            out.push(format!("--left-foot {} --right-foot {}", shell_word(l), shell_word(r)));
        }
        if let Some(fps) = self.fps {
            out.push(format!("--fps {fps}"));
        }
        out
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            method: Method::Auto,
            cycle: "auto".into(),
            blend: "smoothstep".into(),
            root: "travel".into(),
            face: None,
            neighbour: 0.2,
            root_follows: false,
            foot_lock: FootLock::Auto,
            closing_frame: false,
            ground: false,
            left_foot: None,
            right_foot: None,
            animation: None,
            fps: None,
            format: None,
        }
    }
}

/// A word for a shell command line: as it is when plain, else in single quotes.
pub fn shell_word(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./:=+,@%".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// Hand edits from the editor's sidecar beside a clip (`NAME.cyclify.json`): its key events
/// and settings replace the detected events and the command line's settings for that clip.
#[derive(Clone, Debug)]
pub struct Hand {
    pub path: PathBuf,
    pub hash: String,
    pub events: EventsDocument,
    pub method: Method,
    pub cycle: String,
    /// The blend curve's name (`smoothstep`, `linear`, `cosine`).
    pub blend: String,
    pub neighbour: f64,
    pub root: String,
    pub root_follows: bool,
    pub foot_lock: FootLock,
}

/// The sidecar as the editor writes it (`app::state::Sidecar`): the events document with the
/// settings beside it. Fields the batch does not know are ignored.
#[derive(serde::Deserialize)]
struct SidecarFile {
    #[serde(flatten)]
    events: EventsDocument,
    #[serde(default)]
    settings: Option<SidecarSettings>,
}

#[derive(serde::Deserialize)]
struct SidecarSettings {
    #[serde(default = "auto_method")]
    method: Method,
    #[serde(default)]
    blend: Option<WeightCurve>,
    #[serde(default = "default_neighbour")]
    neighbour_fraction: f64,
    #[serde(default)]
    root_mode: RootMode,
    #[serde(default)]
    root_follows: bool,
    #[serde(default)]
    foot_lock: FootLock,
    #[serde(default)]
    cycle: Option<SidecarCycle>,
}

fn auto_method() -> Method {
    Method::Auto
}

fn default_neighbour() -> f64 {
    0.2
}

#[derive(serde::Deserialize)]
#[serde(rename_all = "lowercase")]
enum SidecarCycle {
    Auto,
    Candidate(usize),
    Span { start_secs: f64, end_secs: f64 },
}

/// The editor's sidecar path of a clip (`clip.bvh` -> `clip.bvh.cyclify.json`).
pub fn sidecar_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".cyclify.json");
    path.with_file_name(name)
}

impl Hand {
    /// The hand edits beside `input`, if any; a sidecar that cannot be read is an error that
    /// names it.
    pub fn read(input: &Path) -> Result<Option<Hand>> {
        let path = sidecar_path(input);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(cause) => return Err(FileError::Io { path, cause }.into()),
        };
        let file: SidecarFile = serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not an editor sidecar (events and settings)", path.display()))?;
        let s = file.settings.unwrap_or(SidecarSettings {
            method: Method::Auto,
            blend: None,
            neighbour_fraction: 0.2,
            root_mode: RootMode::Travel,
            root_follows: false,
            foot_lock: FootLock::Auto,
            cycle: None,
        });
        let cycle = match s.cycle {
            None | Some(SidecarCycle::Auto) => "auto".to_string(),
            Some(SidecarCycle::Candidate(i)) => i.to_string(),
            Some(SidecarCycle::Span { start_secs, end_secs }) => format!("{start_secs}..{end_secs}"),
        };
        Ok(Some(Hand {
            hash: hash_hex(&bytes),
            path,
            events: file.events,
            method: s.method,
            cycle,
            blend: serde_json::to_value(s.blend.unwrap_or(WeightCurve::Smoothstep))
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_else(|| "smoothstep".into()),
            neighbour: s.neighbour_fraction,
            root: match s.root_mode {
                RootMode::Travel => "travel".into(),
                RootMode::InPlace => "in-place".into(),
                RootMode::Motion => "motion".into(),
            },
            root_follows: s.root_follows,
            foot_lock: s.foot_lock,
        }))
    }

    /// The loop settings of a clip with these hand edits (the command line's detection and
    /// output settings kept).
    fn loop_settings(&self, base: &LoopSettings) -> Result<LoopSettings> {
        Ok(LoopSettings {
            method: self.method,
            cycle: self.cycle.clone(),
            blend: super::BlendArg::from_str(&self.blend, true)
                .map_err(|_| anyhow::anyhow!("{}: unknown blend", self.path.display()))?,
            root: super::RootArg::from_str(&self.root, true)
                .map_err(|_| anyhow::anyhow!("{}: unknown root mode", self.path.display()))?,
            neighbour: self.neighbour,
            root_follows: self.root_follows,
            foot_lock: self.foot_lock,
            ..base.clone()
        })
    }
}

fn hash_hex(bytes: &[u8]) -> String {
    format!("{:032x}", xxhash_rust::xxh3::xxh3_128(bytes))
}

fn modified_ns(m: &std::fs::Metadata) -> i128 {
    m.modified().ok().and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok()).map_or(0, |d| d.as_nanos() as i128)
}

/// The record of an input file now: size, time and content hash.
fn input_file(path: &Path) -> Result<InputFile, FileError> {
    let bytes = crate::io::read_input(path)?;
    let m = std::fs::metadata(path).map_err(|cause| FileError::Io { path: path.to_owned(), cause })?;
    Ok(InputFile { path: path.to_owned(), size: m.len(), modified_ns: modified_ns(&m), hash: hash_hex(&bytes) })
}

/// Whether an input file is as recorded: by size and time, else by content.
fn unchanged(f: &InputFile) -> bool {
    match std::fs::metadata(&f.path) {
        Ok(m) if m.len() == f.size && modified_ns(&m) == f.modified_ns => true,
        Ok(m) if m.len() == f.size => crate::io::read_input(&f.path).is_ok_and(|b| hash_hex(&b) == f.hash),
        _ => false,
    }
}

/// One input file to loop: where it is, how it is shown, where its loops go.
#[derive(Clone, Debug)]
pub struct Job {
    pub input: PathBuf,
    /// The path relative to its library (`walks/a.bvh`), `/` between folders.
    pub name: String,
    /// The output path without `.loop.EXT`, relative to the output folder.
    pub base: String,
    pub format: FormatArg,
}

impl Job {
    fn key(&self, animation: Option<&str>) -> String {
        match animation {
            Some(a) => format!("{}.{a}.loop.{}", self.base, self.format.extension()),
            None => format!("{}.loop.{}", self.base, self.format.extension()),
        }
    }
}

fn slash_path(p: &Path) -> String {
    p.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect::<Vec<_>>().join("/")
}

/// Every clip of the libraries with its place in the output folder, and the paths that could
/// not be walked. Files inside the output folder are left out (an output folder inside a
/// library is not read back as input). With one library folder, paths are relative to it;
/// with several, each keeps its folder's name as the first part. Two inputs that would write
/// the same output (`a.bvh` and `a.glb` with `--format glb`) keep their extension in it
/// (`a.bvh.loop.glb`).
pub fn plan_jobs(
    libraries: &[PathBuf],
    outdir: &Path,
    format: Option<FormatArg>,
) -> (Vec<Job>, Vec<(PathBuf, String)>) {
    let out_abs = std::fs::canonicalize(outdir).ok();
    let mut seen = HashSet::new();
    let mut jobs = Vec::new();
    let mut problems = Vec::new();
    let several = libraries.len() > 1;
    for lib in libraries {
        let (files, mut p) = walk_clips(std::slice::from_ref(lib));
        problems.append(&mut p);
        let lib_is_dir = lib.is_dir();
        let prefix = if several && lib_is_dir {
            std::fs::canonicalize(lib)
                .ok()
                .and_then(|c| c.file_name().map(|n| n.to_string_lossy().into_owned()))
                .unwrap_or_default()
        } else {
            String::new()
        };
        for file in files {
            let canon = std::fs::canonicalize(&file).unwrap_or_else(|_| file.clone());
            if out_abs.as_ref().is_some_and(|o| canon.starts_with(o)) || !seen.insert(canon) {
                continue;
            }
            let rel = if lib_is_dir { file.strip_prefix(lib).unwrap_or(&file).to_path_buf() } else { file.clone() };
            let rel = if lib_is_dir { rel } else { PathBuf::from(rel.file_name().unwrap_or_default()) };
            let name = if prefix.is_empty() { slash_path(&rel) } else { format!("{prefix}/{}", slash_path(&rel)) };
            let base = name.rsplit_once('.').map_or(name.clone(), |(b, _)| b.to_string());
            let format = format.unwrap_or_else(|| FormatArg::of_input(&file));
            jobs.push(Job { input: file, name, base, format });
        }
    }
    let mut count: HashMap<(String, FormatArg), usize> = HashMap::new();
    for j in &jobs {
        *count.entry((j.base.clone(), j.format)).or_default() += 1;
    }
    for j in &mut jobs {
        if count[&(j.base.clone(), j.format)] > 1 {
            j.base = j.name.clone();
        }
    }
    jobs.sort_by(|a, b| a.name.cmp(&b.name));
    (jobs, problems)
}

/// A file name part for an animation's name (letters, digits, `-` and `_` kept).
fn animation_part(name: &str, index: usize) -> String {
    let s: String = name.chars().map(|c| if c.is_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    if s.trim_matches('_').is_empty() { format!("animation{index}") } else { s }
}

/// Why a clip gave no entry: it could not be read or looped (an entry that says so), or its
/// output could not be written (the run stops).
enum ClipError {
    Clip(String),
    Write(anyhow::Error),
}

/// One clip's loop made and measured: the record, and the page's detail file text.
pub struct Made {
    pub record: LoopRecord,
    pub detail: String,
    /// The files written (a `.gltf` and its content-named buffer, or one file).
    pub written: Vec<PathBuf>,
}

/// Makes one clip's loop (the clip as read, with `hand` edits when given), writes it to
/// `output` when given (atomically), and measures it for the manifest and the page.
#[allow(clippy::too_many_arguments)]
fn make_loop(
    loaded: &LoadedClip,
    settings: &Settings,
    hand: Option<&Hand>,
    output: Option<&Path>,
    format: FormatArg,
    command_input: &Path,
    page_id: &str,
) -> Result<Made, ClipError> {
    let clip_err = |e: anyhow::Error| ClipError::Clip(format!("{e:#}"));
    let base = settings.loop_settings().map_err(clip_err)?;
    let loop_settings = match hand {
        Some(h) => h.loop_settings(&base).map_err(clip_err)?,
        None => base,
    };
    let clip = &loaded.clip;
    let detect = loop_settings.detect.options();
    let events: Option<Vec<KeyEvent>> = match hand {
        Some(h) => {
            let events = h
                .events
                .to_events(clip.duration_secs())
                .with_context(|| h.path.display().to_string())
                .map_err(clip_err)?;
            // Events as detected are left to the core, which may take a one-cycle clip as a
            // loop (as the editor does).
            let detected = analyse(clip, &forward_kinematics(clip), &detect).map(|a| a.events).ok();
            (detected.as_ref() != Some(&events)).then_some(events)
        }
        None => None,
    };
    let cyclifier = Cyclifier::new(clip, &detect, events).map_err(|e| clip_err(e.into()))?;
    let options = loop_settings.options(clip.frame_time_secs()).map_err(clip_err)?;
    let report = cyclifier.run(&options).map_err(|e| clip_err(e.into()))?;
    // Figures of the loop as written (in place: with its travel and turn taken out).
    let report = crate::cyclify::figures_in_form(&cyclifier, &report, &loop_settings.root_form())
        .map_err(|e| clip_err(e.into()))?;
    let out_format = match format {
        FormatArg::Bvh => OutputFormat::Bvh,
        FormatArg::Glb => OutputFormat::Glb,
        FormatArg::Gltf => OutputFormat::Gltf,
    };
    let mut written = Vec::new();
    if let Some(path) = output {
        let out = loop_clip(&cyclifier, &report, out_format, 1, loop_settings.closing_frame, loop_settings.root_form())
            .map_err(clip_err)?;
        let write = || -> Result<Vec<PathBuf>> {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).map_err(|cause| FileError::Io { path: dir.to_owned(), cause })?;
            }
            let inputs = loaded.files();
            crate::io::check_outputs(&inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(), &[path])?;
            Ok(write_frames(
                path,
                &out,
                &WriteOptions { source: Some(loaded), animation_name: None, replace_animation: false },
            )?)
        };
        written = write().map_err(ClipError::Write)?;
    }
    let command = command_line(command_input, output, loaded, settings, hand);
    let (row, detail) = super::pictures::pictures(&cyclifier, &report).unwrap_or_default_pictures();
    let record = LoopRecord {
        method: report.method,
        reason: report.reason.clone(),
        class: report.after.class,
        cycle: (report.cycle.start(), report.cycle.end()),
        frames: report.result.clip.frame_count(),
        frame_time_secs: clip.frame_time_secs(),
        after: Figures::from(&report.after),
        before: Figures::from(&report.before),
        methods: report
            .results
            .iter()
            .map(|m| (m.method, m.outcome.as_ref().map(|(_, f)| Figures::from(f)).map_err(Clone::clone)))
            .collect(),
        command,
        pictures: row,
    };
    let detail = super::page::detail_script(page_id, &record, &report_extras(&report), detail.as_ref());
    Ok(Made { record, detail, written })
}

/// What the detail shows of a report beyond the record: the category scores.
pub struct ReportExtras {
    pub mirror: f32,
    pub reverse: f32,
    pub candidates: usize,
}

fn report_extras(r: &CyclifyReport) -> ReportExtras {
    ReportExtras { mirror: r.category.mirror, reverse: r.category.reverse, candidates: r.candidates.len() }
}

trait OrDefaultPictures {
    fn unwrap_or_default_pictures(self) -> (super::pictures::RowPictures, Option<super::pictures::DetailPictures>);
}

impl OrDefaultPictures for Option<(super::pictures::RowPictures, super::pictures::DetailPictures)> {
    fn unwrap_or_default_pictures(self) -> (super::pictures::RowPictures, Option<super::pictures::DetailPictures>) {
        match self {
            Some((r, d)) => (r, Some(d)),
            None => (Default::default(), None),
        }
    }
}

/// `cyclify loop` with the flags that make the same loop.
fn command_line(
    input: &Path,
    output: Option<&Path>,
    loaded: &LoadedClip,
    settings: &Settings,
    hand: Option<&Hand>,
) -> String {
    let mut words = vec!["cyclify loop".to_string(), shell_word(&input.display().to_string())];
    let out = output.map_or_else(
        || {
            let stem = input.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            format!("{stem}.loop.{}", FormatArg::of_input(input).extension())
        },
        |o| o.display().to_string(),
    );
    words.push(format!("-o {}", shell_word(&out)));
    if loaded.animations.len() > 1
        && let Some(i) = loaded.animation
    {
        words.push(format!("--animation {i}"));
    }
    if let Some(h) = hand {
        words.push(format!("--events {}", shell_word(&h.path.display().to_string())));
    }
    words.extend(settings.flags(hand));
    words.join(" ")
}

/// Reads one file and makes the loops the settings ask for: its one animation, the chosen one,
/// or with `--animation all` each one. Each with its output path relative to the output folder
/// (`None` when not writing).
fn loop_file(
    job: &Job,
    settings: &Settings,
    outdir: Option<&Path>,
    page_dir: &Path,
) -> Result<Vec<Entry>, anyhow::Error> {
    let name_entry =
        |key: String, animation: Option<(usize, String)>, inputs: Vec<InputFile>, outcome, hand, several: bool| Entry {
            files: match outdir {
                Some(_) => crate::io::output_files(Path::new(&key)).iter().map(|p| slash_path(p)).collect(),
                None => Vec::new(),
            },
            name: match &animation {
                Some((_, a)) if several => format!("{}#{a}", job.name),
                _ => job.name.clone(),
            },
            output: key,
            inputs,
            animation,
            settings: settings.clone(),
            hand,
            version: version(),
            outcome,
        };
    let hand = Hand::read(&job.input);
    let hand_hash = hand.as_ref().ok().and_then(|h| h.as_ref().map(|h| h.hash.clone()));
    let error_entry = |message: String, inputs: Vec<InputFile>| {
        name_entry(job.key(None), None, inputs, Outcome::Error { message }, hand_hash.clone(), false)
    };
    let main_input = match input_file(&job.input) {
        Ok(f) => f,
        Err(e) => return Ok(vec![error_entry(e.to_string(), Vec::new())]),
    };
    let hand = match hand {
        Ok(h) => h,
        Err(e) => return Ok(vec![error_entry(format!("{e:#}"), vec![main_input])]),
    };
    let read = |animation: Option<AnimationChoice>| {
        read_clip_with(&job.input, &SceneReadOptions { animation, fps: settings.fps })
    };
    let first_choice = match settings.animation.as_deref() {
        None => None,
        Some(a) if a.eq_ignore_ascii_case("all") => None,
        Some(a) => Some(AnimationChoice::parse(a)),
    };
    let default_read = first_choice.is_none();
    let first = match read(first_choice) {
        Ok(f) => f,
        Err(e) => return Ok(vec![error_entry(e.to_string(), vec![main_input])]),
    };
    let mut inputs = vec![main_input];
    for extra in first.files().iter().skip(1) {
        match input_file(extra) {
            Ok(f) => inputs.push(f),
            Err(e) => return Ok(vec![error_entry(e.to_string(), inputs)]),
        }
    }
    let animations: Vec<Option<usize>> = if settings.all_animations() && first.animations.len() > 1 {
        (0..first.animations.len()).map(Some).collect()
    } else {
        vec![first.animation]
    };
    let several = animations.len() > 1;
    // The editor's hand edits are of the file's default animation.
    let hand_animation = default_read.then_some(first.animation);
    let mut used = HashSet::new();
    let mut out = Vec::new();
    for a in animations {
        let loaded = if a == first.animation {
            Ok(first.clone())
        } else {
            read(a.map(AnimationChoice::Index)).map_err(|e| e.to_string())
        };
        let info = a.and_then(|i| first.animations.get(i)).map(|x| (x.index, x.name.clone()));
        let key = if several {
            let (i, n) = info.clone().unwrap_or((0, String::new()));
            let mut part = animation_part(&n, i);
            if !used.insert(part.clone()) {
                part = format!("{part}_{i}");
            }
            job.key(Some(&part))
        } else {
            job.key(None)
        };
        let loaded = match loaded {
            Ok(l) => l,
            Err(e) => {
                out.push(name_entry(
                    key,
                    info,
                    inputs.clone(),
                    Outcome::Error { message: e },
                    hand_hash.clone(),
                    several,
                ));
                continue;
            }
        };
        let output = outdir.map(|d| d.join(&key));
        let mut entry = name_entry(
            key,
            info,
            inputs.clone(),
            Outcome::Error { message: String::new() },
            hand_hash.clone(),
            several,
        );
        let id = entry.page_id();
        let hand_here = hand.as_ref().filter(|_| hand_animation == Some(a));
        match make_loop(&loaded, settings, hand_here, output.as_deref(), job.format, &job.input, &id) {
            Ok(made) => {
                // Written in place, unsynced: it is recorded (in the journal, after it) only once
                // written whole, and a clip not recorded is made again, its detail file with it.
                let detail = page_dir.join(format!("{id}.js"));
                std::fs::write(&detail, made.detail.as_bytes())
                    .map_err(|cause| FileError::Io { path: detail, cause })?;
                entry.outcome = Outcome::Loop(Box::new(made.record));
                if let Some(d) = outdir {
                    entry.files = made.written.iter().filter_map(|f| f.strip_prefix(d).ok()).map(slash_path).collect();
                }
            }
            Err(ClipError::Clip(message)) => {
                let named = if message.starts_with(&job.input.display().to_string()) {
                    message
                } else {
                    format!("{}: {message}", job.input.display())
                };
                entry.outcome = Outcome::Error { message: named };
            }
            Err(ClipError::Write(e)) => return Err(e),
        }
        out.push(entry);
    }
    Ok(out)
}

/// Whether a job's entries are up to date: its input files, sidecar, settings and version as
/// recorded, and its outputs present.
fn up_to_date(job: &Job, entries: &[&Entry], settings: &Settings, outdir: &Path, page_dir: &Path) -> bool {
    if entries.is_empty() {
        return false;
    }
    if !settings.all_animations() && (entries.len() != 1 || entries[0].output != job.key(None)) {
        return false;
    }
    let hand_now = match std::fs::read(sidecar_path(&job.input)) {
        Ok(b) => Some(hash_hex(&b)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(_) => return false,
    };
    let first = entries[0];
    if !first.inputs.iter().all(unchanged) || first.inputs.is_empty() {
        return false;
    }
    entries.iter().all(|e| {
        e.settings == *settings
            && e.version == version()
            && e.hand == hand_now
            && e.inputs == first.inputs
            && match &e.outcome {
                Outcome::Loop(_) => {
                    e.files.iter().all(|f| outdir.join(f).is_file())
                        && page_dir.join(format!("{}.js", e.page_id())).is_file()
                }
                Outcome::Error { .. } => true,
            }
    })
}

/// Removes an output's files and its detail file.
fn remove_output(entry: &Entry, outdir: &Path, page_dir: &Path) {
    for f in &entry.files {
        let _ = std::fs::remove_file(outdir.join(f));
    }
    let _ = std::fs::remove_file(page_dir.join(format!("{}.js", entry.page_id())));
    // Folders left empty go too (never the output folder itself).
    if let Some(f) = entry.files.first() {
        let mut dir = outdir.join(f);
        while dir.pop() && dir != outdir && dir.starts_with(outdir) {
            if std::fs::remove_dir(&dir).is_err() {
                break;
            }
        }
    }
}

/// Temporary files an interrupted run left in the output folder (`.NAME.PID.N.tmp` of a
/// process that no longer runs).
fn remove_stale_temporaries(dir: &Path) {
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        let Ok(read) = std::fs::read_dir(&d) else { continue };
        for e in read.flatten() {
            let p = e.path();
            let Ok(t) = e.file_type() else { continue };
            if t.is_dir() {
                stack.push(p);
                continue;
            }
            let name = e.file_name().to_string_lossy().into_owned();
            let Some(inner) = name.strip_prefix('.').and_then(|n| n.strip_suffix(".tmp")) else { continue };
            let mut parts = inner.rsplitn(3, '.');
            let (_, pid) = (parts.next(), parts.next().and_then(|p| p.parse::<u32>().ok()));
            if let Some(pid) = pid
                && pid != std::process::id()
                && !Path::new(&format!("/proc/{pid}")).exists()
            {
                let _ = std::fs::remove_file(p);
            }
        }
    }
}

/// Paths that could not be walked, and why.
pub type Problems = Vec<(PathBuf, String)>;

/// How a run shows its progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// A bar with done/total, rate and time left (standard error is a terminal).
    Bar,
    /// One line per clip on standard error.
    Lines,
    Quiet,
}

/// What a run did, for its summary and its exit status.
#[derive(Clone, Debug, Default)]
pub struct RunCounts {
    pub files: usize,
    pub made: usize,
    pub kept: usize,
    pub orphans_removed: usize,
    pub orphans_kept: usize,
}

/// Runs `cyclify batch`.
pub fn run_batch(args: &BatchArgs) -> Result<()> {
    use std::io::IsTerminal as _;
    let progress = if args.quiet {
        Progress::Quiet
    } else if std::io::stderr().is_terminal() {
        Progress::Bar
    } else {
        Progress::Lines
    };
    let settings = Settings::of(args);
    settings.loop_settings()?.options(1.0 / 30.0)?; // a bad --cycle is refused before any work
    anyhow::ensure!(
        settings.neighbour > 0.0 && settings.neighbour <= 0.5,
        "--neighbour {}: it must be above 0 and at most 0.5 (of the cycle)",
        settings.neighbour
    );
    let start = std::time::Instant::now();
    let (manifest, counts, problems) = batch(&args.libraries, &args.output, &settings, args.keep_orphans, progress)?;
    let page = args.output.join(PAGE_NAME);
    let summary = summary_text(&manifest, &counts, &problems, start.elapsed().as_secs_f64(), &page);
    print!("{summary}");
    exit_status(&manifest, &problems)
}

/// The exit status of a library's state: 1 when some clips could not be read, 3 when some
/// loops miss the whole bar, else 0.
fn exit_status(manifest: &Manifest, problems: &[(PathBuf, String)]) -> Result<()> {
    let (mut missed, mut errors) = (0, problems.len());
    for e in manifest.entries.values() {
        match e.verdict() {
            Verdict::Met => {}
            Verdict::Missed => missed += 1,
            Verdict::Error => errors += 1,
        }
    }
    if errors > 0 {
        return Err(ExitStatus { code: 1, message: format!("{errors} clips could not be read or looped") }.into());
    }
    if missed > 0 {
        return Err(
            ExitStatus { code: 3, message: format!("{missed} loops were written missing the whole bar") }.into()
        );
    }
    Ok(())
}

/// The work of a batch run: plan, loop what changed, remove orphans, write the manifest and
/// the page. Returns the manifest as written, the counts, and the paths that could not be
/// walked.
pub fn batch(
    libraries: &[PathBuf],
    outdir: &Path,
    settings: &Settings,
    keep_orphans: bool,
    progress: Progress,
) -> Result<(Manifest, RunCounts, Problems)> {
    use rayon::prelude::*;
    for lib in libraries {
        anyhow::ensure!(
            !(lib.is_dir() && crate::io::same_file(lib, outdir)),
            "{}: the output folder is the library itself; choose another folder for the loops",
            outdir.display()
        );
    }
    std::fs::create_dir_all(outdir).map_err(|cause| FileError::Io { path: outdir.to_owned(), cause })?;
    // Every output is renamed into place whole; the disk is synced once, at the end.
    let syncs = crate::io::DeferredSyncs::start();
    let page_dir = detail_dir(&outdir.join(PAGE_NAME));
    let interrupted = outdir.join(super::manifest::JOURNAL_NAME).exists();
    let mut manifest = Manifest::load(outdir)?;
    if interrupted {
        remove_stale_temporaries(outdir);
    }
    let (jobs, problems) = plan_jobs(libraries, outdir, settings.format);
    anyhow::ensure!(
        !jobs.is_empty() || !problems.is_empty(),
        "no .bvh, .gltf, .glb or .fbx files in {}",
        libraries.iter().map(|l| l.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    // The entries of each input, and which inputs are in this run.
    let mut by_input: HashMap<PathBuf, Vec<String>> = HashMap::new();
    for (k, e) in &manifest.entries {
        if let Some(i) = e.inputs.first() {
            by_input.entry(i.path.clone()).or_default().push(k.clone());
        } else {
            by_input.entry(PathBuf::new()).or_default().push(k.clone());
        }
    }
    let mut counts = RunCounts { files: jobs.len(), ..RunCounts::default() };
    let mut todo = Vec::new();
    let mut wanted: HashSet<String> = HashSet::new();
    for job in &jobs {
        let keys = by_input.get(&job.input).cloned().unwrap_or_default();
        let entries: Vec<&Entry> = keys.iter().filter_map(|k| manifest.entries.get(k)).collect();
        if up_to_date(job, &entries, settings, outdir, &page_dir) {
            counts.kept += entries.len();
            wanted.extend(keys);
        } else {
            todo.push(job.clone());
        }
    }
    let todo_inputs: HashSet<&Path> = todo.iter().map(|j| j.input.as_path()).collect();
    let orphans: Vec<String> = manifest
        .entries
        .iter()
        .filter(|(k, e)| {
            !wanted.contains(*k) && !e.inputs.first().is_some_and(|i| todo_inputs.contains(i.path.as_path()))
        })
        .map(|(k, _)| k.clone())
        .collect();
    let orphans: Vec<String> = if keep_orphans {
        counts.orphans_kept = orphans.len();
        Vec::new()
    } else {
        orphans
    };
    let page_missing = !outdir.join(PAGE_NAME).is_file();
    let changed = !todo.is_empty() || !orphans.is_empty();
    if !changed {
        if page_missing {
            super::page::write_batch_page(outdir, &manifest)?;
        }
        return Ok((manifest, counts, problems));
    }
    std::fs::create_dir_all(&page_dir).map_err(|cause| FileError::Io { path: page_dir.clone(), cause })?;
    let mut journal = Journal::open(outdir)?;
    for k in &orphans {
        if let Some(e) = manifest.entries.remove(k) {
            remove_output(&e, outdir, &page_dir);
            journal.remove(k)?;
            counts.orphans_removed += 1;
        }
    }
    // The entries about to be made again stop describing their outputs now.
    let mut replaced: HashMap<String, Entry> = HashMap::new();
    for job in &todo {
        for k in by_input.get(&job.input).into_iter().flatten() {
            if let Some(e) = manifest.entries.remove(k) {
                journal.remove(k)?;
                replaced.insert(k.clone(), e);
            }
        }
    }
    let bar = match progress {
        Progress::Bar => {
            let bar = indicatif::ProgressBar::new(todo.len() as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{wide_bar} {pos}/{len} clips  {per_sec}  {eta} left  {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            Some(bar)
        }
        _ => None,
    };
    if progress == Progress::Lines {
        eprintln!(
            "{} files: {} to loop, {} loops unchanged, {} orphans removed",
            jobs.len(),
            todo.len(),
            counts.kept,
            counts.orphans_removed
        );
    }
    let stop = AtomicBool::new(false);
    let (tx, rx) = std::sync::mpsc::channel::<(Job, Result<Vec<Entry>>)>();
    let mut fatal: Option<anyhow::Error> = None;
    let total = todo.len();
    let mut done = 0usize;
    let mut old_keys: BTreeMap<PathBuf, Vec<String>> = BTreeMap::new();
    for job in &todo {
        old_keys.insert(job.input.clone(), by_input.get(&job.input).cloned().unwrap_or_default());
    }
    let write_result = std::thread::scope(|scope| -> Result<()> {
        let stop = &stop;
        let todo = &todo;
        let page_dir = &page_dir;
        scope.spawn(move || {
            // Twice as many threads as cores: while one waits for its files to reach the disk
            // (every output is synced before it is renamed), another computes.
            let threads = 2 * std::thread::available_parallelism().map_or(1, |n| n.get());
            let work = || {
                todo.par_iter().for_each_with(tx, |tx, job| {
                    if stop.load(Ordering::Relaxed) {
                        return;
                    }
                    let r = loop_file(job, settings, Some(outdir), page_dir);
                    let _ = tx.send((job.clone(), r));
                })
            };
            match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
                Ok(pool) => pool.install(work),
                Err(_) => work(),
            }
        });
        for (job, result) in rx {
            done += 1;
            match result {
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    if fatal.is_none() {
                        fatal = Some(e.context(format!("{}: the loop could not be written", job.input.display())));
                    }
                }
                Ok(entries) => {
                    let made: HashSet<&str> = entries.iter().map(|e| e.output.as_str()).collect();
                    for k in old_keys.get(&job.input).into_iter().flatten() {
                        if !made.contains(k.as_str())
                            && let Some(old) = replaced.get(k)
                        {
                            // An animation gone from the file, or an output renamed.
                            remove_output(old, outdir, page_dir);
                        }
                    }
                    for e in entries {
                        journal.put(&e)?;
                        let line = progress_line(&e);
                        match (&bar, progress) {
                            (Some(b), _) => b.set_message(e.name.clone()),
                            (None, Progress::Lines) => {
                                eprintln!("[{done:>w$}/{total}] {line}", w = total.to_string().len())
                            }
                            _ => {}
                        }
                        counts.made += 1;
                        manifest.entries.insert(e.output.clone(), e);
                    }
                }
            }
            if let Some(b) = &bar {
                b.inc(1);
            }
        }
        Ok(())
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    manifest.format = super::manifest::MANIFEST_FORMAT;
    manifest.version = version();
    manifest.libraries = libraries.to_vec();
    manifest.settings = Some(settings.clone());
    write_result?;
    if let Some(e) = fatal {
        // What was finished is in the journal; the next run resumes from it.
        return Err(e);
    }
    super::page::write_batch_page(outdir, &manifest)?;
    syncs.finish(outdir)?;
    // The manifest last, synced itself: it describes only outputs already on disk.
    manifest.save(outdir)?;
    Ok((manifest, counts, problems))
}

fn progress_line(e: &Entry) -> String {
    match &e.outcome {
        Outcome::Loop(r) => {
            let f = r.after.seam();
            if f.meets_bar() {
                format!("{}: meets the bar ({})", e.name, r.method.name())
            } else {
                format!("{}: misses the bar ({}: {})", e.name, r.method.name(), f.misses().join(", "))
            }
        }
        Outcome::Error { message } => format!("{}: error: {message}", e.name),
    }
}

/// Counts of loops meeting the whole bar, per class and per method.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// [gait, other] counts of loops.
    pub loops: [usize; 2],
    /// [gait, other] of the written loops meeting the bar.
    pub met: [usize; 2],
    /// Per method in `Method::ALL` order, [gait, other] meeting the bar.
    pub methods: Vec<[usize; 2]>,
    /// How often auto chose each method.
    pub chosen: BTreeMap<String, usize>,
}

impl Tally {
    pub fn of<'a>(entries: impl IntoIterator<Item = &'a Entry>) -> Tally {
        let mut t = Tally { methods: vec![[0; 2]; Method::ALL.len()], ..Tally::default() };
        for e in entries {
            let Some(r) = e.record() else { continue };
            let c = (r.class == MotionClass::Other) as usize;
            t.loops[c] += 1;
            t.met[c] += r.after.seam().meets_bar() as usize;
            *t.chosen.entry(r.method.name().to_string()).or_default() += 1;
            for (m, f) in &r.methods {
                if let (Some(i), Ok(f)) = (Method::ALL.iter().position(|x| x == m), f) {
                    t.methods[i][c] += f.seam().meets_bar() as usize;
                }
            }
        }
        t
    }
}

/// The lines a batch run ends with.
pub fn summary_text(
    manifest: &Manifest,
    counts: &RunCounts,
    problems: &[(PathBuf, String)],
    secs: f64,
    page: &Path,
) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let entries: Vec<&Entry> = manifest.entries.values().collect();
    let t = Tally::of(entries.iter().copied());
    let loops = t.loops[0] + t.loops[1];
    let errors: Vec<&Entry> = entries.iter().copied().filter(|e| e.verdict() == Verdict::Error).collect();
    let missed: Vec<&Entry> = entries.iter().copied().filter(|e| e.verdict() == Verdict::Missed).collect();
    let _ = writeln!(
        out,
        "{} clips from {} files in {secs:.1} s: {} looped now, {} unchanged, {} orphans removed{}",
        entries.len(),
        counts.files,
        counts.made,
        counts.kept,
        counts.orphans_removed,
        if counts.orphans_kept > 0 { format!(", {} kept", counts.orphans_kept) } else { String::new() }
    );
    let _ = writeln!(
        out,
        "loops meeting the whole bar: {} of {loops} (gait {} of {}, other {} of {}); {} missing it; {} clips could not be read",
        t.met[0] + t.met[1],
        t.met[0],
        t.loops[0],
        t.met[1],
        t.loops[1],
        missed.len(),
        errors.len() + problems.len()
    );
    let _ = writeln!(out, "  {:<14} {:>12} {:>12} {:>12}", "method", "gait", "other", "all");
    let row = |name: &str, n: [usize; 2]| {
        format!(
            "  {name:<14} {:>12} {:>12} {:>12}",
            format!("{}/{}", n[0], t.loops[0]),
            format!("{}/{}", n[1], t.loops[1]),
            format!("{}/{loops}", n[0] + n[1])
        )
    };
    let _ = writeln!(out, "{}", row("written", t.met));
    for (m, n) in Method::ALL.iter().zip(&t.methods) {
        if *m != Method::Auto {
            let _ = writeln!(out, "{}", row(m.name(), *n));
        }
    }
    if !t.chosen.is_empty() {
        let mut chosen: Vec<(&String, &usize)> = t.chosen.iter().collect();
        chosen.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        let list: Vec<String> = chosen.iter().map(|(m, n)| format!("{m} {n}")).collect();
        let _ = writeln!(out, "methods written: {}", list.join(", "));
    }
    if !missed.is_empty() {
        let _ = writeln!(out, "\n{} loops written missing the whole bar:", missed.len());
        for e in &missed {
            if let Some(r) = e.record() {
                let _ = writeln!(out, "  {} ({}): {}", e.name, r.method.name(), r.after.seam().misses().join(", "));
            }
        }
    }
    if !errors.is_empty() || !problems.is_empty() {
        let _ = writeln!(out, "\n{} clips could not be read or looped:", errors.len() + problems.len());
        for e in &errors {
            if let Outcome::Error { message } = &e.outcome {
                let _ = writeln!(out, "  {message}");
            }
        }
        for (p, why) in problems {
            let _ = writeln!(out, "  {}: {why}", p.display());
        }
    }
    let _ = writeln!(out, "\npage: {}", page.display());
    out
}

/// `report --html FILE`: every clip's figures and pictures, each clip's detail beside the page
/// in `FILE_files/`. Returns the entries (no outputs) for the page.
pub fn report_entries(
    path: &Path,
    detect: &super::DetectArgs,
    read: &super::ReadArgs,
    page_dir: &Path,
) -> Result<Vec<Entry>> {
    let settings = Settings {
        ground: detect.ground,
        left_foot: detect.left_foot.clone(),
        right_foot: detect.right_foot.clone(),
        animation: read.animation.clone(),
        fps: read.fps,
        ..Settings::default()
    };
    let name = path.display().to_string();
    let job = Job { input: path.to_owned(), name: name.clone(), base: name, format: FormatArg::of_input(path) };
    let entries = loop_file(&job, &settings, None, page_dir)?;
    anyhow::ensure!(!entries.is_empty(), "{}: nothing read", path.display());
    Ok(entries)
}

/// Makes one clip's loop again into its library output with the hand edits beside its input
/// (the editor's save): writes the output and the detail file, records the entry in the
/// manifest and writes the page. Returns the new entry.
pub fn remake_entry(outdir: &Path, key: &str) -> Result<Entry> {
    let mut manifest = Manifest::load(outdir)?;
    let old = manifest
        .entries
        .get(key)
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("{}: no clip {key} in the library's manifest", outdir.display()))?;
    let input =
        old.inputs.first().map(|i| i.path.clone()).ok_or_else(|| anyhow::anyhow!("{key}: no input recorded"))?;
    let base =
        key.strip_suffix(&format!(".loop.{}", Path::new(key).extension().and_then(|e| e.to_str()).unwrap_or("")));
    let format = FormatArg::of_output(key);
    // The editor edits a file's first (default) animation: that is the one made again.
    let settings = Settings { animation: None, ..old.settings.clone() };
    let page_dir = detail_dir(&outdir.join(PAGE_NAME));
    std::fs::create_dir_all(&page_dir).map_err(|cause| FileError::Io { path: page_dir.clone(), cause })?;
    let job = Job {
        input,
        name: old.name.split('#').next().unwrap_or(&old.name).to_string(),
        base: base.unwrap_or(key).to_string(),
        format,
    };
    let mut entries = loop_file(&job, &settings, Some(outdir), &page_dir)?;
    let mut e = entries.pop().ok_or_else(|| anyhow::anyhow!("{key}: nothing made"))?;
    e.output = key.to_string();
    // A .gltf's buffer is named after its content: the files are the ones just written.
    if e.files.is_empty() {
        e.files = old.files.clone();
    }
    e.name = old.name.clone();
    e.settings = old.settings.clone();
    manifest.entries.insert(key.to_string(), e.clone());
    manifest.save(outdir)?;
    super::page::write_batch_page(outdir, &manifest)?;
    Ok(e)
}

impl FormatArg {
    fn of_output(key: &str) -> FormatArg {
        match Path::new(key).extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("bvh") => FormatArg::Bvh,
            Some("gltf") => FormatArg::Gltf,
            _ => FormatArg::Glb,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_words_are_quoted_when_needed() {
        assert_eq!(shell_word("walks/a.bvh"), "walks/a.bvh");
        assert_eq!(shell_word("my walk.bvh"), "'my walk.bvh'");
        assert_eq!(shell_word("it's"), r"'it'\''s'");
    }

    #[test]
    fn animation_parts_are_file_name_safe() {
        assert_eq!(animation_part("Armature|Walk 01", 0), "Armature_Walk_01");
        assert_eq!(animation_part("|||", 3), "animation3");
    }

    #[test]
    fn default_settings_are_loops_defaults() {
        let s = Settings::default().loop_settings().unwrap();
        assert_eq!(s.options(1.0 / 30.0).unwrap(), crate::cyclify::CyclifyOptions::default());
    }
}
