//! The command line: `cyclify [FILE]` starts the editor; subcommands do the work headless.

use crate::events::{DistanceMode, EventOptions, EventsDocument, analyse};
use crate::io::{FileError, read_clip, same_file, write_atomic, write_clip};
use crate::kinematics::{FootChoice, forward_kinematics};
use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "cyclify",
    version,
    about = "Makes motion-capture cycles loop seamlessly."
)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// A clip to open in the editor (default: the bundled walk).
    pub file: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Read a clip and write it again (BVH to BVH), keeping every joint's channel order.
    Convert {
        /// Input clip.
        input: PathBuf,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
        /// Allow the output to be the input file.
        #[arg(long)]
        force: bool,
    },
    /// Detect key events (foot strikes, mid-swings) and the complete cycles.
    Events {
        /// Input clip.
        input: PathBuf,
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
            distance: if self.ground {
                DistanceMode::Ground
            } else {
                DistanceMode::ThreeD
            },
            feet: match (&self.left_foot, &self.right_foot) {
                (Some(l), Some(r)) => FootChoice::Named {
                    left: l.clone(),
                    right: r.clone(),
                },
                _ => FootChoice::Auto,
            },
            ..EventOptions::default()
        }
    }
}

/// Runs a subcommand.
pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Convert {
            input,
            output,
            force,
        } => {
            if same_file(&input, &output) && !force {
                return Err(FileError::WouldOverwriteInput { path: output }.into());
            }
            let file = read_clip(&input)?;
            for w in &file.warnings {
                eprintln!("warning: {}: {w}", input.display());
            }
            write_clip(&output, &file.clip)?;
            eprintln!(
                "wrote {} ({} frames, {} joints)",
                output.display(),
                file.clip.frame_count(),
                file.clip.skeleton().len()
            );
            Ok(())
        }
        Command::Events {
            input,
            json,
            curve,
            detect,
        } => {
            let file = read_clip(&input)?;
            for w in &file.warnings {
                eprintln!("warning: {}: {w}", input.display());
            }
            let clip = &file.clip;
            let poses = forward_kinematics(clip);
            let analysis = analyse(clip, &poses, &detect.options())
                .with_context(|| input.display().to_string())?;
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
                input.display(),
                clip.frame_count(),
                1.0 / dt,
                sk.joint(analysis.body.feet.left).name,
                sk.joint(analysis.body.feet.right).name,
                analysis.body.height,
                analysis.body.unit,
                if analysis.is_gait { "gait" } else { "not gait" }
            );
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
                println!(
                    "{:>9.4} {:>9.2}  {:<9} {side}",
                    e.t_secs,
                    e.t_secs / dt,
                    kind
                );
            }
            println!("{} complete cycles", analysis.cycles.len());
            for c in &analysis.cycles {
                println!(
                    "  {:.4} .. {:.4} .. {:.4} s ({:.3} s)",
                    c.start_secs,
                    c.mid_secs,
                    c.end_secs,
                    c.duration_secs()
                );
            }
            Ok(())
        }
    }
}

/// Per-frame CSV: time, raw and smoothed foot distance (fractions of body height), foot heights
/// above the lowest foot height of the clip (fractions of body height), contacts.
fn curve_csv(
    poses: &crate::kinematics::ModelPoses,
    a: &crate::events::EventAnalysis,
    dt: f64,
) -> String {
    use std::fmt::Write as _;
    let h = a.body.height;
    let hl: Vec<f32> = poses
        .track(a.body.feet.left)
        .iter()
        .map(|p| a.body.height_of(*p))
        .collect();
    let hr: Vec<f32> = poses
        .track(a.body.feet.right)
        .iter()
        .map(|p| a.body.height_of(*p))
        .collect();
    let floor = hl.iter().chain(&hr).copied().fold(f32::INFINITY, f32::min);
    let mut out = String::from(
        "t_secs,distance,distance_smooth,left_height,right_height,left_contact,right_contact\n",
    );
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
