//! The command line: `cyclify [FILE]` starts the editor; subcommands do the work headless.

/// `eprintln!` that never panics: a message that cannot be shown (stderr closed, or on a full
/// disk) is dropped, and the command's outcome stands.
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

use crate::cyclify::{
    CycleChoice, Cyclifier, CyclifyOptions, CyclifyReport, Facing, FootLock, Method, RootBlend, RootForm, RootMode,
    SeamFigures, Stream, WeightCurve,
};
use crate::events::{DistanceMode, EventOptions, EventsDocument, analyse};
use crate::formats::{AnimationChoice, SceneReadOptions};
use crate::io::{
    AtomicFile, FileError, LoadedClip, OutputFormat, WriteOptions, check_outputs, read_clip, read_clip_with,
    write_atomic, write_clip,
};
use crate::kinematics::{FootChoice, forward_kinematics};
use crate::model::Frames as _;
use crate::text::{escaped, shown};
use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};

pub mod batch;
pub mod manifest;
pub mod page;
pub mod pictures;

pub use batch::ExitStatus;

#[derive(Parser, Debug)]
#[command(name = "cyclify", version, about = "Makes motion-capture cycles loop seamlessly.")]
#[command(args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// A clip to open in the editor (default: the bundled walk).
    pub file: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Read a clip and write it again: BVH, glTF, GLB or FBX in; BVH, GLB or glTF (by the
    /// output's extension) out. BVH to BVH keeps every joint's channel order.
    Convert {
        /// Input clip.
        input: PathBuf,
        /// Output file (.bvh, .glb or .gltf).
        #[arg(short, long)]
        output: PathBuf,
        /// Allow the output to be the input file.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        read: ReadArgs,
        /// glTF written back: replace the source animation instead of adding one.
        #[arg(long)]
        replace_animation: bool,
    },
    /// Describe a clip file: frames, rate, joints, and a glTF's animations or an FBX's takes
    /// with their durations and joint counts, and its meshes.
    Info {
        /// Input clip.
        input: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Make one loop (or a stream of loops) and print the seam figures before and after.
    #[command(after_help = "Exit status: 0 when the loop written meets the whole bar; 3 when nothing does and the \
                            best loop was written all the same (the reason is printed); 1 when no loop could be \
                            made or written; 2 for a command line that does not parse.")]
    Loop(LoopArgs),
    /// Loop every clip of a library into a mirror of its folders, incrementally, with a page of
    /// the results (OUTDIR/index.html). Exit status: 0 when every loop meets the whole bar, 3
    /// when some were written missing it, 1 when some clips could not be read.
    Batch(batch::BatchArgs),
    /// Run every method on every clip and tabulate the seam figures.
    Report {
        /// Clips or folders (searched recursively for .bvh, .gltf, .glb and .fbx files).
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// Also write the table as CSV.
        #[arg(long, value_name = "FILE.csv")]
        csv: Option<PathBuf>,
        /// Also write a page of every clip's figures and pictures (the clips' details go in
        /// FILE_files/ beside it); it opens in any browser, offline.
        #[arg(long, value_name = "FILE.html")]
        html: Option<PathBuf>,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        detect: DetectArgs,
    },
    /// Detect key events (foot strikes, mid-swings) and the complete cycles.
    Events {
        /// Input clip.
        input: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Print JSON (the format `loop --events` and the editor read back).
        #[arg(long)]
        json: bool,
        /// Also write the per-frame foot distance, foot heights and contacts as CSV.
        #[arg(long, value_name = "FILE.csv")]
        curve: Option<PathBuf>,
        #[command(flatten)]
        detect: DetectArgs,
    },
}

/// How to read a glTF or FBX file.
#[derive(Args, Debug, Clone, Default)]
pub struct ReadArgs {
    /// The glTF animation or FBX take to read, by name or index (default: the first that moves
    /// the skeleton); `all` for every one (`loop`, `report`, `batch`: every animation looped).
    #[arg(long, value_name = "NAME|INDEX|all")]
    pub animation: Option<String>,
    /// Sample a glTF or FBX animation at this rate instead of its own key rate.
    #[arg(long, value_name = "FPS", value_parser = parse_fps)]
    pub fps: Option<f64>,
}

fn parse_fps(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (0.1..=10_000.0).contains(&v) => Ok(v),
        _ => Err(format!("{text:?} is not a frame rate between 0.1 and 10000")),
    }
}

impl ReadArgs {
    /// `--animation all`: every animation of the file.
    pub fn all_animations(&self) -> bool {
        self.animation.as_deref().is_some_and(|a| a.trim().eq_ignore_ascii_case("all"))
    }

    /// Reads each animation of a file (`all`), or the one asked for: each with its name when
    /// the file has several, or why it could not be read.
    pub fn read_each(&self, path: &Path) -> Result<Vec<(Option<String>, Result<LoadedClip>)>> {
        if !self.all_animations() {
            return Ok(vec![(None, self.read(path))]);
        }
        let one = ReadArgs { animation: None, ..self.clone() };
        let first = one.read(path)?;
        if first.animations.len() <= 1 {
            return Ok(vec![(None, Ok(first))]);
        }
        let names: Vec<(usize, String)> = first.animations.iter().map(|a| (a.index, a.name.clone())).collect();
        Ok(names
            .into_iter()
            .map(|(i, name)| {
                let read = if Some(i) == first.animation {
                    Ok(first.clone())
                } else {
                    ReadArgs { animation: Some(i.to_string()), ..self.clone() }.read(path)
                };
                (Some(name), read)
            })
            .collect())
    }

    pub fn options(&self) -> SceneReadOptions {
        SceneReadOptions { animation: self.animation.as_deref().map(AnimationChoice::parse), fps: self.fps }
    }

    /// Reads the clip, printing what was odd about it.
    pub fn read(&self, path: &std::path::Path) -> Result<LoadedClip> {
        let file = read_clip_with(path, &self.options())?;
        for w in &file.warnings {
            note!("warning: {}: {}", shown(&path), escaped(w));
        }
        Ok(file)
    }
}

/// Arguments of `cyclify loop`.
#[derive(Args, Debug, Clone)]
pub struct LoopArgs {
    /// Input clip (.bvh, .gltf, .glb or .fbx).
    pub input: PathBuf,
    /// Output file: .bvh, .glb or .gltf (with a .bin beside it).
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub read: ReadArgs,
    /// glTF written back: replace the source animation instead of adding `NAME_loop`.
    #[arg(long)]
    pub replace_animation: bool,
    #[command(flatten)]
    pub settings: LoopSettings,
    /// Write a stream of N loops with the root carried on.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10000))]
    pub repeat: u32,
    /// Key events to use instead of detecting them (the JSON `cyclify events --json` prints).
    #[arg(long, value_name = "FILE.json")]
    pub events: Option<PathBuf>,
    /// Allow the output to be the input file.
    #[arg(long)]
    pub force: bool,
}

/// How a loop is made: the settings `loop` and `batch` share.
#[derive(Args, Debug, Clone)]
pub struct LoopSettings {
    #[arg(long, value_enum, default_value_t = Method::Auto)]
    pub method: Method,
    /// `auto`, a candidate number (0, 1, ...), or a span: seconds `1.2..2.4` or frames `120f..240f`.
    #[arg(long, default_value = "auto")]
    pub cycle: String,
    #[arg(long, value_enum, default_value_t = BlendArg::Smoothstep)]
    pub blend: BlendArg,
    /// The root's form: travel as captured; in place (travel and turn taken out, the first
    /// frame at the origin); or motion (a root joint at the ground carries the travel and turn,
    /// the hips the rest, for engines' root motion).
    #[arg(long, value_enum, default_value_t = RootArg::Travel)]
    pub root: RootArg,
    /// Turn the loop so that the character starts facing this axis (+x, -x, +y, -y, +z or -z,
    /// one across up; glTF's forward is +z).
    #[arg(long, value_name = "AXIS", value_parser = parse_face, allow_hyphen_values = true)]
    pub face: Option<Facing>,
    /// Length of neighbour data (guided) and of the crossfade, as a fraction of the cycle.
    #[arg(long, default_value_t = 0.2)]
    pub neighbour: f64,
    /// Reverse technique: let the root follow the original instead of blending it (jump-turns).
    #[arg(long)]
    pub root_follows: bool,
    /// Pin planted feet with leg IK: auto (where it lowers foot skate), on or off.
    #[arg(long, value_enum, default_value_t = FootLock::Auto)]
    pub foot_lock: FootLock,
    /// End on the closing frame: the first pose again, moved on by the loop's travel (some
    /// engines want it); with `--repeat N`, after the last repetition.
    #[arg(long)]
    pub closing_frame: bool,
    #[command(flatten)]
    pub detect: DetectArgs,
}

impl LoopSettings {
    /// The core's options for a clip of frame time `frame_time_secs` (a `--cycle` in frames
    /// needs it).
    pub fn options(&self, frame_time_secs: f64) -> Result<CyclifyOptions> {
        Ok(CyclifyOptions {
            method: self.method,
            cycle: parse_cycle(&self.cycle, frame_time_secs)?,
            blend: match self.blend {
                BlendArg::Smoothstep => WeightCurve::Smoothstep,
                BlendArg::Linear => WeightCurve::Linear,
                BlendArg::Cosine => WeightCurve::Cosine,
            },
            neighbour_fraction: self.neighbour,
            reverse_root: if self.root_follows { RootBlend::FollowFirst } else { RootBlend::Blend },
            foot_lock: self.foot_lock,
            events: self.detect.options(),
        })
    }

    pub fn root_mode(&self) -> RootMode {
        match self.root {
            RootArg::Travel => RootMode::Travel,
            RootArg::InPlace => RootMode::InPlace,
            RootArg::Motion => RootMode::Motion,
        }
    }

    /// The root's form: `--root` and `--face`.
    pub fn root_form(&self) -> RootForm {
        RootForm { mode: self.root_mode(), face: self.face }
    }
}

fn parse_face(text: &str) -> Result<Facing, String> {
    Facing::parse(text).ok_or_else(|| format!("{text:?} is not an axis: one of +x, -x, +y, -y, +z, -z"))
}

/// The frames `loop` writes of a report, made as they are written: `repeats` plays of the loop
/// with its root in `form`, and for a format played by time (or with `closing_frame`) the
/// pose the next repetition starts from as its last frame.
pub fn loop_clip(
    cyclifier: &Cyclifier,
    report: &CyclifyReport,
    format: OutputFormat,
    repeats: usize,
    closing_frame: bool,
    form: RootForm,
) -> Result<Stream> {
    // Ending on the pose the next repetition would start from: played by time, the last key
    // at repeats * L / fps, so a player that wraps interpolates across the seam.
    let closing = format.wants_closing_key() || closing_frame;
    let frames = repeats.saturating_mul(report.result.clip.frame_count()) + closing as usize;
    Ok(Stream::new(&cyclifier.rig, &report.result, form, frames)?)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BlendArg {
    Smoothstep,
    Linear,
    Cosine,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RootArg {
    Travel,
    InPlace,
    Motion,
}

/// Parses `--cycle`: `auto`, a candidate index, `A..B` seconds or `Af..Bf` frames.
pub fn parse_cycle(text: &str, frame_time_secs: f64) -> Result<CycleChoice> {
    let t = text.trim();
    if t.eq_ignore_ascii_case("auto") {
        return Ok(CycleChoice::Auto);
    }
    if let Ok(i) = t.parse::<usize>() {
        return Ok(CycleChoice::Candidate(i));
    }
    let (a, b) = t.split_once("..").ok_or_else(|| {
        anyhow::anyhow!("--cycle {t:?}: expected auto, a candidate number, A..B (seconds) or Af..Bf (frames)")
    })?;
    anyhow::ensure!(
        !a.trim_end().ends_with('.') && !b.trim_start().starts_with('.'),
        "--cycle {t:?}: a span has two dots between its ends, as in 1.0..2.0 or 120f..240f"
    );
    let value = |s: &str| -> Result<f64> {
        let s = s.trim();
        let (num, frames) = match s.strip_suffix(['f', 'F']) {
            Some(n) => (n, true),
            None => (s, false),
        };
        let v: f64 = num.parse().map_err(|_| anyhow::anyhow!("--cycle {t:?}: {s:?} is not a number"))?;
        anyhow::ensure!(v.is_finite() && v >= 0.0, "--cycle {t:?}: {s:?} must be a non-negative number");
        Ok(if frames { v * frame_time_secs } else { v })
    };
    let (start_secs, end_secs) = (value(a)?, value(b)?);
    anyhow::ensure!(end_secs > start_secs, "--cycle {t:?}: the end must come after the start");
    Ok(CycleChoice::Span { start_secs, end_secs })
}

/// Key-event detection settings shared by the subcommands.
#[derive(Args, Debug, Clone)]
pub struct DetectArgs {
    /// Use the foot distance in the ground plane instead of the 3-D distance.
    #[arg(long)]
    pub ground: bool,
    /// Name of the left foot joint (overrides detection; needs --right-foot).
    #[arg(long, requires = "right_foot")]
    pub left_foot: Option<String>,
    /// Name of the right foot joint (overrides detection; needs --left-foot).
    #[arg(long, requires = "left_foot")]
    pub right_foot: Option<String>,
}

impl DetectArgs {
    pub fn options(&self) -> EventOptions {
        EventOptions {
            distance: if self.ground { DistanceMode::Ground } else { DistanceMode::ThreeD },
            feet: match (&self.left_foot, &self.right_foot) {
                (Some(l), Some(r)) => FootChoice::Named { left: l.clone(), right: r.clone() },
                _ => FootChoice::Auto,
            },
            ..EventOptions::default()
        }
    }
}

/// Runs a subcommand.
pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Convert { input, output, force, read, replace_animation } => {
            check_paths(&[&input], &[&output], Some(force))?;
            OutputFormat::of(&output)?;
            let file = read.read(&input)?;
            check_read_paths(&file, &[&output], Some(force))?;
            let converted = format!("{}_converted", source_name(&file));
            let options = WriteOptions {
                source: Some(&file),
                animation_name: Some(&converted).filter(|_| !replace_animation).map(String::as_str),
                replace_animation,
            };
            let written = write_clip(&output, &file.clip, &options)?;
            note!(
                "wrote {} ({} frames, {} joints)",
                listed(&written),
                file.clip.frame_count(),
                file.clip.skeleton().len()
            );
            Ok(())
        }
        Command::Loop(args) => run_loop(&args),
        Command::Info { input, read } => run_info(&input, &read),
        Command::Batch(args) => batch::run_batch(&args),
        Command::Report { paths, csv, html, read, detect } => {
            run_report(&paths, csv.as_deref(), html.as_deref(), &read, &detect)
        }
        Command::Events { input, read, json, curve, detect } => {
            check_paths(&[&input], curve.as_deref().as_slice(), None)?;
            let file = read.read(&input)?;
            check_read_paths(&file, curve.as_deref().as_slice(), None)?;
            let clip = &file.clip;
            let poses = forward_kinematics(clip);
            let analysis = analyse(clip, &poses, &detect.options()).with_context(|| shown(&input).to_string())?;
            let dt = clip.frame_time_secs();
            if let Some(csv) = curve {
                write_atomic(&csv, curve_csv(&poses, &analysis, dt).as_bytes())?;
            }
            if json {
                println!("{}", EventsDocument::new(&analysis.events, dt).to_json());
                return Ok(());
            }
            let sk = clip.skeleton();
            println!(
                "{}: {} frames at {:.1} fps, feet {} / {}, height {:.2} ({:?}), {}",
                shown(&input),
                clip.frame_count(),
                1.0 / dt,
                sk.joint(analysis.body.feet.left).name,
                sk.joint(analysis.body.feet.right).name,
                analysis.body.height,
                analysis.body.unit,
                if analysis.is_gait { "gait" } else { "not gait" }
            );
            if let Some(fore) = analysis.body.fore {
                println!(
                    "four legs: the key events are the hind feet's; fore feet {} / {} shown after them",
                    sk.joint(fore.feet.left).name,
                    sk.joint(fore.feet.right).name
                );
            }
            print_events(&analysis, dt);
            if let Some(fore) = &analysis.fore {
                println!("fore feet ({}):", if fore.is_gait { "gait" } else { "not gait" });
                print_events(fore, dt);
            }
            Ok(())
        }
    }
}

/// The `events` table of one pair of feet: each event, then the complete cycles.
fn print_events(analysis: &crate::events::EventAnalysis, dt: f64) {
    println!("{:>9} {:>9}  {:<9} side", "t_secs", "frame", "kind");
    for e in &analysis.events {
        let kind = match e.kind {
            crate::events::EventKind::Strike => "strike",
            crate::events::EventKind::MidSwing => "midswing",
            crate::events::EventKind::Extremum => {
                if e.is_max {
                    "max"
                } else {
                    "min"
                }
            }
        };
        let side = match e.side {
            Some(crate::events::Side::Left) => "left",
            Some(crate::events::Side::Right) => "right",
            None => "-",
        };
        println!("{:>9.4} {:>9.2}  {:<9} {side}", e.t_secs, e.t_secs / dt, kind);
    }
    println!("{} complete cycles", analysis.cycles.len());
    for c in &analysis.cycles {
        println!("  {:.4} .. {:.4} .. {:.4} s ({:.3} s)", c.start_secs, c.mid_secs, c.end_secs, c.duration_secs());
    }
}

/// Per-frame CSV: time, raw and smoothed foot distance (fractions of body height), foot heights
/// above the lowest foot height of the clip (fractions of body height), contacts.
fn curve_csv(poses: &crate::kinematics::ModelPoses, a: &crate::events::EventAnalysis, dt: f64) -> String {
    use std::fmt::Write as _;
    let h = a.body.height;
    let hl: Vec<f32> = poses.track(a.body.feet.left).iter().map(|p| a.body.height_of(*p)).collect();
    let hr: Vec<f32> = poses.track(a.body.feet.right).iter().map(|p| a.body.height_of(*p)).collect();
    let floor = hl.iter().chain(&hr).copied().fold(f32::INFINITY, f32::min);
    let mut out = String::from("t_secs,distance,distance_smooth,left_height,right_height,left_contact,right_contact\n");
    for f in 0..poses.frame_count() {
        let _ = writeln!(
            out,
            "{:.5},{:.5},{:.5},{:.5},{:.5},{},{}",
            f as f64 * dt,
            a.distance.raw[f] / h,
            a.distance.smooth[f] / h,
            (hl[f] - floor) / h,
            (hr[f] - floor) / h,
            a.contacts.left[f] as u8,
            a.contacts.right[f] as u8
        );
    }
    out
}

/// Checks the outputs against the inputs before any work (see [`check_outputs`]): the files
/// named, and every file a glTF among them refers to. `force`: `Some` for the subcommands with
/// `--force`, which lets an output replace an input.
fn check_paths(inputs: &[&Path], outputs: &[&Path], force: Option<bool>) -> Result<()> {
    let mut all: Vec<PathBuf> = inputs.iter().map(|p| p.to_path_buf()).collect();
    for input in inputs {
        all.extend(crate::io::referenced_files(input));
    }
    check_against(&all, outputs, force)
}

/// Checks the outputs again once a clip is read, against every file it was read from.
fn check_read_paths(file: &LoadedClip, outputs: &[&Path], force: Option<bool>) -> Result<()> {
    check_against(file.files(), outputs, force)
}

fn check_against(inputs: &[PathBuf], outputs: &[&Path], force: Option<bool>) -> Result<()> {
    let inputs: Vec<&Path> =
        if force == Some(true) { Vec::new() } else { inputs.iter().map(PathBuf::as_path).collect() };
    match check_outputs(&inputs, outputs) {
        Err(FileError::OutputIsInput { output, input }) if force.is_some() => {
            Err(FileError::WouldOverwriteInput { path: output, input }.into())
        }
        r => Ok(r?),
    }
}

/// Files for a message: "a.gltf and a.0123456789abcdef.bin".
fn listed(files: &[PathBuf]) -> String {
    files.iter().map(|f| shown(f).to_string()).collect::<Vec<_>>().join(" and ")
}

fn run_loop(args: &LoopArgs) -> Result<()> {
    let mut inputs = vec![args.input.as_path()];
    inputs.extend(args.events.as_deref());
    check_paths(&inputs, &[&args.output], Some(args.force))?;
    let format = OutputFormat::of(&args.output)?;
    if args.read.all_animations() {
        anyhow::ensure!(
            format != OutputFormat::Bvh,
            "{}: --animation all writes every animation into one file, and a BVH file holds one; write .glb or .gltf",
            shown(&args.output)
        );
        anyhow::ensure!(args.events.is_none(), "--events names the key events of one animation, not of all");
    }
    let mut made = Vec::new();
    let mut not_looped = Vec::new();
    for (name, file) in args.read.read_each(&args.input)? {
        let file = match (file, &name) {
            (Ok(f), _) => f,
            (Err(e), Some(n)) => {
                not_looped.push(format!("'{}': {}", escaped(n), escaped(&format!("{e:#}"))));
                continue;
            }
            (Err(e), None) => return Err(e),
        };
        check_read_paths(&file, &[&args.output], Some(args.force))?;
        let label = match &name {
            Some(n) => format!("{}#{}", shown(&args.input), escaped(n)),
            None => shown(&args.input).to_string(),
        };
        match loop_one(args, &file, format, &label) {
            Ok((report, out)) => made.push((file, report, out, label)),
            Err(e) if name.is_some() => not_looped.push(format!("{label}: {}", escaped(&format!("{e:#}")))),
            Err(e) => return Err(e),
        }
    }
    anyhow::ensure!(
        !made.is_empty(),
        "{}: no animation could be looped:\n  {}",
        shown(&args.input),
        not_looped.join("\n  ")
    );
    let animations: Vec<(&dyn crate::model::Frames, Option<&LoadedClip>)> =
        made.iter().map(|(file, _, out, _)| (out as &dyn crate::model::Frames, Some(file))).collect();
    let options = WriteOptions { source: None, animation_name: None, replace_animation: args.replace_animation };
    let written = crate::io::write_animations(&args.output, &animations, &options)?;
    for (_, report, _, label) in &made {
        print_report(Path::new(label), report);
    }
    let frames: Vec<String> = made.iter().map(|(_, _, out, _)| out.frame_count().to_string()).collect();
    note!("wrote {} ({} frames)", listed(&written), frames.join(" + "));
    for n in &not_looped {
        note!("not looped: {n}");
    }
    let missed: Vec<String> = made
        .iter()
        .filter(|(_, report, _, _)| !report.after.meets_bar())
        .map(|(_, report, _, label)| format!("{label}: {}", report.reason))
        .collect();
    if !missed.is_empty() {
        // Written all the same (the best there is), and said so in the exit status.
        return Err(ExitStatus {
            code: 3,
            message: format!(
                "warning: {}: {} written missing the whole bar (exit status 3):\n  {}",
                shown(&args.output),
                if missed.len() == 1 { "the loop was".to_string() } else { format!("{} loops were", missed.len()) },
                missed.join("\n  ")
            ),
        }
        .into());
    }
    Ok(())
}

/// One animation's loop as `loop` makes it: the report and the frames to write.
fn loop_one(args: &LoopArgs, file: &LoadedClip, format: OutputFormat, label: &str) -> Result<(CyclifyReport, Stream)> {
    let clip = &file.clip;
    let detect = args.settings.detect.options();
    let events = match &args.events {
        Some(path) => {
            let bytes = crate::io::read_input(path)?;
            let text = String::from_utf8(bytes).with_context(|| format!("{}: not UTF-8 text", shown(&path)))?;
            let doc = EventsDocument::parse(&text).with_context(|| shown(&path).to_string())?;
            Some(doc.to_events(clip.duration_secs()).with_context(|| shown(&path).to_string())?)
        }
        None => None,
    };
    let cyclifier = Cyclifier::new(clip, &detect, events).with_context(|| label.to_string())?;
    let options = args.settings.options(clip.frame_time_secs())?;
    let report = cyclifier.run(&options).with_context(|| label.to_string())?;
    // The repetitions are made as they are written: memory does not grow with --repeat.
    let form = args.settings.root_form();
    let out = loop_clip(&cyclifier, &report, format, args.repeat as usize, args.settings.closing_frame, form)
        .with_context(|| label.to_string())?;
    // The figures printed (and the exit status) are those of the loop as written.
    let report = crate::cyclify::figures_in_form(&cyclifier, &report, &form).with_context(|| label.to_string())?;
    Ok((report, out))
}

/// The name of what a clip was read from: its animation or take, else the file's stem.
fn source_name(file: &LoadedClip) -> String {
    file.animation
        .and_then(|i| file.animations.get(i))
        .map(|a| a.name.clone())
        .or_else(|| file.path.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "clip".into())
}

fn run_info(input: &std::path::Path, read: &ReadArgs) -> Result<()> {
    // Described, not sampled: a glTF or FBX file's animation is checked but not made a clip.
    let file = crate::io::read_summary(input, &read.options())?;
    for w in &file.warnings {
        note!("warning: {}: {}", shown(&input), escaped(w));
    }
    let channels = file.translated.map(|t| format!(" ({t} with position channels)")).unwrap_or_default();
    println!(
        "{}: {}, {} frames at {:.3} fps ({:.3} s), {} joints{channels}",
        shown(&input),
        file.format.name(),
        file.frames,
        1.0 / file.frame_time_secs,
        file.frames as f64 * file.frame_time_secs,
        file.joints,
    );
    if !file.animations.is_empty() {
        let kind = match (file.format == crate::io::Format::Fbx, file.animations.len() == 1) {
            (true, true) => "take",
            (true, false) => "takes",
            (false, true) => "animation",
            (false, false) => "animations",
        };
        println!("{} {kind}:", file.animations.len());
        for a in &file.animations {
            let mark = if Some(a.index) == file.animation { "*" } else { " " };
            let mut rate = a.key_fps.map(|f| format!("{f:.3} fps")).unwrap_or_else(|| "one key".into());
            if !a.moves {
                rate.push_str("  (moves nothing)");
            }
            println!(
                " {mark} {:>3}  {:<32} {:>9.3} s  {:>4} joints  {rate}",
                a.index,
                format!("'{}'", escaped(&a.name)),
                a.duration_secs,
                a.joints
            );
        }
    }
    for m in &file.meshes {
        let kind = match &m.rigid_under {
            Some(joint) => format!("rigid under '{}'", escaped(joint)),
            None => "skinned".to_string(),
        };
        println!("mesh '{}': {kind}, {} vertices, {} triangles", escaped(&m.name), m.vertices, m.triangles);
    }
    Ok(())
}

fn figures_row(name: &str, f: &SeamFigures) -> String {
    f.table_row(name)
}

const FIGURES_HEADER: &str = SeamFigures::TABLE_HEADER;

fn print_report(input: &std::path::Path, r: &CyclifyReport) {
    println!(
        "{}: cycle {:.3}..{:.3} s (split {:.3} s), {} candidates{}",
        shown(&input),
        r.cycle.start(),
        r.cycle.end(),
        r.cycle.events[r.cycle.mid_index()],
        r.candidates.len(),
        r.chosen.map(|i| format!(", chose #{i}")).unwrap_or_default()
    );
    println!(
        "category: mirror {:.4}, reverse {:.4} -> {}",
        r.category.mirror,
        r.category.reverse,
        r.category.best().name()
    );
    println!("{FIGURES_HEADER}");
    println!("{}", figures_row("before (raw)", &r.before));
    for m in &r.results {
        match &m.outcome {
            Ok((_, f)) => println!("{}", figures_row(m.method.name(), f)),
            Err(e) => println!("{:<12} not applicable: {e}", m.method.name()),
        }
    }
    println!("result: {} (frames {}): {}", r.method.name(), r.result.clip.frame_count(), r.reason);
}

/// The clips a list of paths names: each file given, and every `.bvh`, `.gltf`, `.glb` and
/// `.fbx` file below each folder given, sorted, each file once. The walk follows symbolic links but enters each folder once,
/// so links that loop back are harmless. A path that does not exist or a folder that cannot be
/// read is a problem (path, why), reported with the clips.
pub fn walk_clips(paths: &[PathBuf]) -> (Vec<PathBuf>, Vec<(PathBuf, String)>) {
    let mut files = Vec::new();
    let mut problems = Vec::new();
    let mut seen = std::collections::HashSet::new();
    #[cfg(unix)]
    let node = |m: &std::fs::Metadata| {
        use std::os::unix::fs::MetadataExt;
        Some((m.dev(), m.ino()))
    };
    #[cfg(not(unix))]
    let node = |_: &std::fs::Metadata| None::<(u64, u64)>;
    // A node already listed or walked is skipped (a folder reached again through a link).
    let mut first_visit = |m: &std::fs::Metadata| node(m).is_none_or(|n| seen.insert(n));
    for given in paths {
        let mut stack = vec![given.clone()];
        while let Some(p) = stack.pop() {
            let m = match std::fs::metadata(&p) {
                Ok(m) => m,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    let why = if &p == given { "no such file or folder" } else { "a symbolic link to nothing" };
                    problems.push((p, why.to_string()));
                    continue;
                }
                Err(e) => {
                    problems.push((p, e.to_string()));
                    continue;
                }
            };
            if m.is_dir() {
                if !first_visit(&m) {
                    continue;
                }
                match std::fs::read_dir(&p) {
                    Ok(entries) => {
                        for e in entries {
                            match e {
                                Ok(e) => stack.push(e.path()),
                                Err(e) => problems.push((p.clone(), e.to_string())),
                            }
                        }
                    }
                    Err(e) => problems.push((p, format!("cannot read the folder: {e}"))),
                }
            } else if (&p == given || p.extension().is_some_and(is_clip_extension)) && first_visit(&m) {
                files.push(p);
            }
        }
    }
    files.sort();
    problems.sort();
    (files, problems)
}

/// True for the extensions of the formats cyclify reads.
fn is_clip_extension(e: &std::ffi::OsStr) -> bool {
    ["bvh", "gltf", "glb", "fbx"].iter().any(|x| e.eq_ignore_ascii_case(x))
}

/// [`walk_clips`], failing on the first problem.
pub fn bvh_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let (files, problems) = walk_clips(paths);
    if let Some((p, why)) = problems.into_iter().next() {
        anyhow::bail!("{}: {why}", shown(&p));
    }
    Ok(files)
}

/// What `report` keeps of one clip: every method's seam figures (or why it failed) and the
/// method `auto` chose. The loops themselves are dropped as soon as they are measured, so that
/// a report over a whole library holds a few clips in memory at a time, not all of them.
#[derive(Clone, Debug)]
pub struct ClipFigures {
    pub start_secs: f64,
    pub end_secs: f64,
    /// The method `auto` chose, why, and its figures.
    pub chosen: crate::cyclify::Method,
    pub reason: String,
    pub after: SeamFigures,
    /// Every method tried, in [`crate::cyclify::Method::ALL`] order.
    pub methods: Vec<(crate::cyclify::Method, Result<SeamFigures, String>)>,
}

impl ClipFigures {
    pub fn of(r: &CyclifyReport) -> ClipFigures {
        ClipFigures {
            start_secs: r.cycle.start(),
            end_secs: r.cycle.end(),
            chosen: r.method,
            reason: r.reason.clone(),
            after: r.after.clone(),
            methods: r
                .results
                .iter()
                .map(|m| (m.method, m.outcome.as_ref().map(|(_, f)| f.clone()).map_err(Clone::clone)))
                .collect(),
        }
    }
}

/// One clip of a report: its path and its figures, or why it produced no loop.
pub type ReportRow = (PathBuf, Result<ClipFigures, String>);

/// Every method on one clip.
pub fn report_row(path: &Path, opts: &EventOptions) -> ReportRow {
    let result = (|| -> Result<ClipFigures> { figures_of(&read_clip(path)?, opts) })();
    (path.to_owned(), result.map_err(|e| escaped(&format!("{e:#}")).into_owned()))
}

fn figures_of(file: &LoadedClip, opts: &EventOptions) -> Result<ClipFigures> {
    let c = Cyclifier::new(&file.clip, opts, None)?;
    let report = c.run(&CyclifyOptions { events: opts.clone(), ..CyclifyOptions::default() })?;
    Ok(ClipFigures::of(&report))
}

/// Every method on each animation of one file that `read` names (with `--animation all`, one
/// row each, named `FILE#ANIMATION`).
pub fn report_rows_of(path: &Path, read: &ReadArgs, opts: &EventOptions) -> Vec<ReportRow> {
    let err = |e: anyhow::Error| escaped(&format!("{e:#}")).into_owned();
    match read.read_each(path) {
        Err(e) => vec![(path.to_owned(), Err(err(e)))],
        Ok(each) => each
            .into_iter()
            .map(|(name, file)| {
                let row = match name {
                    Some(n) => PathBuf::from(format!("{}#{n}", path.display())),
                    None => path.to_owned(),
                };
                (row, file.and_then(|f| figures_of(&f, opts)).map_err(err))
            })
            .collect(),
    }
}

/// What `cyclify report` computes: every method on every file, the files in parallel, each
/// handed to `each` in the files' order as soon as it and those before it are done. Only the
/// clips being worked on are in memory. When `each` fails (or panics, as printing to a closed
/// pipe does), the files not yet started are skipped. With a progress bar, it advances as
/// files finish.
pub fn report_each(
    files: &[PathBuf],
    opts: &EventOptions,
    bar: Option<&indicatif::ProgressBar>,
    each: impl FnMut(ReportRow) -> Result<()>,
) -> Result<()> {
    report_each_with(files, bar, |path| report_row(path, opts), each)
}

/// [`report_each`] with the work on one file given: `make` runs on the files in parallel and
/// `each` gets its results in the files' order.
pub fn report_each_with<T: Send>(
    files: &[PathBuf],
    bar: Option<&indicatif::ProgressBar>,
    make: impl Fn(&Path) -> T + Sync,
    mut each: impl FnMut(T) -> Result<()>,
) -> Result<()> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicBool, Ordering};
    struct StopOnDrop<'a>(&'a AtomicBool);
    impl Drop for StopOnDrop<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Relaxed);
        }
    }
    let stop = AtomicBool::new(false);
    let (tx, rx) = std::sync::mpsc::channel::<(usize, T)>();
    std::thread::scope(|scope| {
        let stop = &stop;
        let make = &make;
        scope.spawn(move || {
            files.par_iter().enumerate().for_each_with(tx, |tx, (i, path)| {
                if stop.load(Ordering::Relaxed) {
                    return;
                }
                let row = make(path);
                if let Some(bar) = bar {
                    bar.inc(1);
                }
                let _ = tx.send((i, row));
            })
        });
        let _stop = StopOnDrop(stop);
        // Rows that finished before an earlier one, held until it comes.
        let mut waiting = std::collections::BTreeMap::new();
        let mut next = 0;
        for (i, row) in rx {
            waiting.insert(i, row);
            while let Some(row) = waiting.remove(&next) {
                next += 1;
                each(row)?;
            }
        }
        Ok(())
    })
}

/// [`report_each`], the rows collected.
pub fn report_rows(files: &[PathBuf], opts: &EventOptions, bar: Option<indicatif::ProgressBar>) -> Vec<ReportRow> {
    let mut rows = Vec::with_capacity(files.len());
    let _ = report_each(files, opts, bar.as_ref(), |row| {
        rows.push(row);
        Ok(())
    });
    if let Some(bar) = &bar {
        bar.finish();
    }
    rows
}

/// The CSV table's columns: the clip, the method, every figure, and whether auto chose it.
fn csv_header() -> Vec<&'static str> {
    let mut columns = vec!["clip", "method"];
    columns.extend(SeamFigures::CSV_COLUMNS);
    columns.push("chosen");
    columns
}

fn run_report(
    paths: &[PathBuf],
    csv: Option<&Path>,
    html: Option<&Path>,
    read: &ReadArgs,
    detect: &DetectArgs,
) -> Result<()> {
    use indicatif::{ProgressBar, ProgressStyle};
    use std::io::Write as _;
    let (files, mut failures) = walk_clips(paths);
    anyhow::ensure!(!files.is_empty() || !failures.is_empty(), "no .bvh, .gltf, .glb or .fbx files in {paths:?}");
    let inputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    let outputs: Vec<&Path> = csv.into_iter().chain(html).collect();
    check_paths(&inputs, &outputs, None)?;
    let page_dir = html.map(batch::detail_dir);
    if let Some(d) = &page_dir {
        std::fs::create_dir_all(d).map_err(|cause| FileError::Io { path: d.clone(), cause })?;
    }
    let mut entries = Vec::new();
    // Every field quoted as CSV needs (a path may hold a comma, a quote or a line break).
    let mut table = csv.map(AtomicFile::create).transpose()?.map(csv::Writer::from_writer);
    let csv_err = |cause: csv::Error| FileError::Io {
        path: csv.unwrap_or(Path::new("")).to_owned(),
        cause: match cause.into_kind() {
            csv::ErrorKind::Io(e) => e,
            other => std::io::Error::other(format!("{other:?}")),
        },
    };
    if let Some(t) = &mut table {
        t.write_record(csv_header()).map_err(csv_err)?;
    }
    let bar = ProgressBar::new(files.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} clips {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut bars = crate::cyclify::BarTally::default();
    // Written with errors returned, not panics: a closed pipe ends the report quietly and stops
    // the work not yet started.
    let mut out = std::io::stdout().lock();
    let opts = detect.options();
    let make = |path: &Path| -> Vec<(ReportRow, Option<manifest::Entry>)> {
        match &page_dir {
            None => report_rows_of(path, read, &opts).into_iter().map(|r| (r, None)).collect(),
            Some(dir) => match batch::report_entries(path, detect, read, dir) {
                Ok(list) => {
                    let several = list.len() > 1;
                    list.into_iter()
                        .map(|e| {
                            let row = if several { PathBuf::from(&e.name) } else { path.to_owned() };
                            (page::report_row_of(&row, &e), Some(e))
                        })
                        .collect()
                }
                Err(e) => vec![((path.to_owned(), Err(format!("{e:#}"))), None)],
            },
        }
    };
    report_each_with(&files, Some(&bar), make, |rows| {
        for ((path, r), entry) in rows {
            entries.extend(entry);
            bar.suspend(|| -> Result<()> {
                writeln!(out, "\n{}", shown(&path))?;
                match r {
                    Err(e) => {
                        writeln!(out, "  error: {e}")?;
                        failures.push((path, e));
                    }
                    Ok(r) => {
                        writeln!(
                            out,
                            "  cycle {:.3}..{:.3} s, auto chose {}: {}",
                            r.start_secs,
                            r.end_secs,
                            r.chosen.name(),
                            r.reason
                        )?;
                        writeln!(out, "  {FIGURES_HEADER}")?;
                        for (method, outcome) in &r.methods {
                            match outcome {
                                Ok(f) => {
                                    writeln!(out, "  {}", figures_row(method.name(), f))?;
                                    if let Some(t) = &mut table {
                                        let clip = path.to_string_lossy();
                                        let chosen = if *method == r.chosen { "1" } else { "0" };
                                        let mut record = vec![clip.into_owned(), method.name().to_string()];
                                        record.extend(f.csv_values());
                                        record.push(chosen.to_string());
                                        t.write_record(&record).map_err(csv_err)?;
                                    }
                                }
                                Err(e) => writeln!(out, "  {:<12} not applicable: {e}", method.name())?,
                            }
                        }
                        bars.add_figures(&r.after, r.methods.iter().map(|(m, f)| (*m, f.as_ref().ok())));
                    }
                }
                Ok(())
            })?;
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    // How often each method meets the whole bar, and auto (the method it chose), over the clips
    // that produced a loop.
    if bars.clips > 0 {
        writeln!(out, "\n{}", bars.summary())?;
    }
    if let Some(t) = table {
        // Checked again before it replaces anything: the inputs as they are now.
        check_paths(&inputs, csv.as_slice(), None)?;
        let t = t.into_inner().map_err(|e| FileError::Io {
            path: csv.unwrap_or(Path::new("")).to_owned(),
            cause: std::io::Error::other(e.to_string()),
        })?;
        t.commit()?;
    }
    if let (Some(html), Some(dir)) = (html, &page_dir) {
        page::write_report_page(html, dir, &entries)?;
        writeln!(out, "\npage: {}", html.display())?;
    }
    if !failures.is_empty() {
        let total = bars.clips + failures.len();
        writeln!(out, "\n{} of {total} clips produced no loop:", failures.len())?;
        // Errors from reading a clip name it already.
        let named = |path: &Path, why: &str| {
            let p = shown(&path).to_string();
            if why.starts_with(&p) { why.to_string() } else { format!("{p}: {why}") }
        };
        for (path, why) in &failures {
            writeln!(out, "  {}", named(path, why))?;
        }
        out.flush()?;
        for (path, why) in &failures {
            note!("{}", named(path, why));
        }
        anyhow::bail!("{} of {total} clips produced no loop", failures.len());
    }
    Ok(())
}
