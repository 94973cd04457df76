//! The hostile-input corpus, run through the command-line binary.
//!
//! Every case is generated here (malformed and hostile BVH files, special files, output paths
//! and arguments, folders for `report`, signals and closed pipes) in a scratch folder, then run
//! as a user would run it. Each run must end within a time limit with either a clean error
//! (exit 1 or 2, and for exit 1 the file and the reason on stderr) or a valid result (exit 0
//! and an output that reads back), never a panic (exit 101), never a signal, and never with an
//! input changed. The test prints the table of cases by class and outcome.
//!
//! `tests/hostile_props.rs` holds the long-running property test (thousands of mutated files,
//! run on demand).

mod common;
#[path = "hostile/scene.rs"]
mod scene;

use cyclify::formats::{read_bvh, write_bvh};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_cyclify");
/// Far above what any case takes (the slowest, a loop on a 1,200-frame clip, takes well under
/// a second); a run that reaches it has hung.
const TIME_LIMIT: Duration = Duration::from_secs(60);

/// A scratch folder under the target directory, emptied first.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// How one run ended.
#[derive(Debug)]
struct Run {
    status: Option<i32>,
    signal: Option<i32>,
    timed_out: bool,
    stdout: String,
    stderr: String,
}

fn run(args: &[&std::ffi::OsStr], dir: &Path) -> Run {
    run_with(&[], args, dir)
}

/// [`run`] under another command (`prefix`, such as `prlimit --as=...`), which runs the binary.
fn run_with(prefix: &[std::ffi::OsString], args: &[&std::ffi::OsStr], dir: &Path) -> Run {
    let mut command = match prefix.split_first() {
        Some((program, rest)) => {
            let mut c = Command::new(program);
            c.args(rest).arg(BIN);
            c
        }
        None => Command::new(BIN),
    };
    let mut child = command
        .args(args)
        .current_dir(dir)
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start cyclify");
    // Drain the pipes on threads so that a chatty child never blocks on a full pipe.
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = std::io::Read::read_to_end(&mut out, &mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = std::io::Read::read_to_end(&mut err, &mut s);
        s
    });
    let start = Instant::now();
    let mut timed_out = false;
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > TIME_LIMIT {
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    use std::os::unix::process::ExitStatusExt;
    Run {
        status: status.code(),
        signal: status.signal(),
        timed_out,
        stdout: String::from_utf8_lossy(&t_out.join().unwrap()).into_owned(),
        stderr: String::from_utf8_lossy(&t_err.join().unwrap()).into_owned(),
    }
}

/// What a run must leave behind when it succeeds.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// Exit 0 or a clean error; with exit 0, the output (if any) reads back as BVH.
    Either,
    /// A clean error naming this text on stderr.
    Error(&'static str),
    /// Exit 0 and a valid output.
    Success,
}

/// One run of the corpus.
struct Case {
    class: &'static str,
    name: String,
    args: Vec<std::ffi::OsString>,
    /// Files that must not change.
    inputs: Vec<PathBuf>,
    /// A BVH output to check on success.
    output: Option<PathBuf>,
    expect: Expect,
    /// Text that must appear on stderr when the run fails with exit 1 (the file it is about).
    names: Option<String>,
    /// A command the binary runs under (`prlimit --as=...`), or none.
    prefix: Vec<std::ffi::OsString>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Outcome {
    Valid,
    CleanError,
    UsageError,
    // Failures of the standard:
    Panic,
    Signal,
    Timeout,
    ChangedInput,
    RawControl,
    BadMessage,
    InvalidOutput,
    Unexpected,
}

impl Outcome {
    fn name(self) -> &'static str {
        match self {
            Outcome::Valid => "valid result (exit 0)",
            Outcome::CleanError => "clean error (exit 1)",
            Outcome::UsageError => "usage error (exit 2)",
            Outcome::Panic => "PANIC (exit 101)",
            Outcome::Signal => "KILLED BY A SIGNAL",
            Outcome::Timeout => "TIMED OUT",
            Outcome::ChangedInput => "CHANGED AN INPUT",
            Outcome::RawControl => "CONTROL CHARACTER SHOWN RAW",
            Outcome::BadMessage => "ERROR WITHOUT FILE OR REASON",
            Outcome::InvalidOutput => "INVALID OUTPUT",
            Outcome::Unexpected => "NOT THE EXPECTED OUTCOME",
        }
    }

    fn ok(self) -> bool {
        matches!(self, Outcome::Valid | Outcome::CleanError | Outcome::UsageError)
    }
}

/// What a file is and holds (for files too large to read whole, their size and time).
type Snapshot = Option<(std::fs::FileType, u64, Option<std::time::SystemTime>, Vec<u8>)>;

fn snapshot(paths: &[PathBuf]) -> Vec<Snapshot> {
    paths
        .iter()
        .map(|p| {
            let m = std::fs::symlink_metadata(p).ok()?;
            let small = m.is_file() && m.len() < 64 << 20;
            let bytes = if small { std::fs::read(p).ok()? } else { Vec::new() };
            Some((m.file_type(), m.len(), m.modified().ok(), bytes))
        })
        .collect()
}

/// A file name part unique to a `--cycle` span.
fn cases_len(span: &str) -> String {
    span.bytes().map(|b| format!("{b:02x}")).collect()
}

fn judge(case: &Case, dir: &Path) -> (Outcome, String) {
    let before = snapshot(&case.inputs);
    let r = run_with(&case.prefix, &case.args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>(), dir);
    let detail = format!("status {:?} signal {:?}\nstderr: {}", r.status, r.signal, r.stderr.trim());
    if r.timed_out {
        return (Outcome::Timeout, detail);
    }
    if r.signal.is_some() {
        return (Outcome::Signal, detail);
    }
    if r.status == Some(101) || r.stderr.contains("panicked") {
        return (Outcome::Panic, detail);
    }
    if snapshot(&case.inputs) != before {
        return (Outcome::ChangedInput, detail);
    }
    // Names and messages reach the terminal with their control characters escaped.
    if [&r.stdout, &r.stderr].iter().any(|t| t.chars().any(|c| c.is_control() && c != '\n' && c != '\t')) {
        return (Outcome::RawControl, detail);
    }
    let outcome = match r.status {
        // 3: a loop written that misses the whole bar.
        Some(0) | Some(3) => {
            if let Some(o) = &case.output {
                let reads = if o.extension().is_some_and(|e| e == "bvh") {
                    std::fs::read(o).is_ok_and(|b| read_bvh(&b).is_ok())
                } else {
                    cyclify::io::read_clip(o).is_ok()
                };
                if !reads {
                    return (Outcome::InvalidOutput, detail);
                }
            } else if r.stdout.trim().is_empty() {
                return (Outcome::InvalidOutput, format!("nothing printed\n{detail}"));
            }
            Outcome::Valid
        }
        Some(1) => {
            let line = r.stderr.lines().find(|l| l.starts_with("error: ")).unwrap_or_default();
            let names = case.names.as_deref().is_none_or(|n| r.stderr.contains(n));
            // "error: FILE: reason": something after the file.
            let reason = line.len() > "error: ".len() + case.names.as_deref().map_or(0, str::len) + 2;
            if !names || !reason {
                return (Outcome::BadMessage, detail);
            }
            Outcome::CleanError
        }
        Some(2) => {
            if !r.stderr.contains("error") {
                return (Outcome::BadMessage, detail);
            }
            Outcome::UsageError
        }
        _ => return (Outcome::Unexpected, detail),
    };
    let expected = match case.expect {
        Expect::Either => true,
        Expect::Success => outcome == Outcome::Valid,
        Expect::Error(text) => outcome != Outcome::Valid && r.stderr.contains(text),
    };
    if !expected {
        return (Outcome::Unexpected, format!("expected {:?}\n{detail}", case.expect));
    }
    (outcome, detail)
}

/// A good, loopable file: the procedural walker, 4.2 s at 30 fps.
fn walker_bvh() -> String {
    let w = common::Walker { frames: 126, ..Default::default() };
    write_bvh(&w.clip())
}

/// A real capture bundled with the product: CMU 131_01, its first 1,200 frames at most.
fn capture_bvh() -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/131_01.bvh")).unwrap();
    text.lines().collect::<Vec<_>>().join("\n") + "\n"
}

/// The header (up to and including the frame time line) and the frame lines of a file.
fn split(text: &str) -> (String, Vec<String>) {
    let mut header = String::new();
    let mut lines = text.lines();
    for l in lines.by_ref() {
        header.push_str(l);
        header.push('\n');
        if l.trim_start().starts_with("Frame Time") {
            break;
        }
    }
    (header, lines.map(str::to_string).collect())
}

fn join(header: &str, frames: &[String]) -> String {
    let mut s = header.to_string();
    for f in frames {
        s.push_str(f);
        s.push('\n');
    }
    s
}

/// Every value of every frame line replaced by `value` where `pick(index)` says so.
fn map_values(text: &str, pick: impl Fn(usize) -> bool, value: &str) -> String {
    let (header, frames) = split(text);
    let frames: Vec<String> = frames
        .iter()
        .map(|l| {
            l.split_whitespace()
                .enumerate()
                .map(|(i, v)| if pick(i) { value.to_string() } else { v.to_string() })
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    join(&header, &frames)
}

/// A small deterministic generator (xorshift) for the random mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Whether the reader must take a file.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Read {
    /// `events` and `convert` succeed.
    Yes,
    /// Every subcommand fails with a clean error naming the file.
    No,
    /// Either, as long as it is clean.
    Either,
}

/// The class a file's reading expectation follows from.
fn read_expectation(class: &str, name: &str) -> Read {
    match class {
        "accepted variants" => Read::Yes,
        "foundation syntax" if name.starts_with("frame count") => Read::Yes,
        "limits: sizes" if name.contains("joint name") => Read::Either,
        "foundation syntax" | "encoding" | "limits: sizes" => Read::No,
        "limits: frame time" if name.contains("at the limit") => Read::Yes,
        "limits: frame time" => Read::No,
        "limits: values" if name.starts_with("denormal") || name.contains("999999") => Read::Yes,
        "limits: values" => Read::No,
        _ => Read::Either,
    }
}

/// A file with its frame time line replaced.
fn with_frame_time(text: &str, value: &str) -> String {
    let (h, f) = split(text);
    let h: String = h
        .lines()
        .map(|l| if l.starts_with("Frame Time") { format!("Frame Time: {value}\n") } else { format!("{l}\n") })
        .collect();
    join(&h, &f)
}

/// The malformed and hostile files: (class, name, bytes).
fn hostile_files() -> Vec<(&'static str, String, Vec<u8>)> {
    let walker = walker_bvh();
    let capture = capture_bvh();
    let mut out: Vec<(&'static str, String, Vec<u8>)> = Vec::new();
    let mut add = |class: &'static str, name: &str, bytes: Vec<u8>| out.push((class, name.to_string(), bytes));
    let w = |f: &dyn Fn(&str) -> String| f(&walker).into_bytes();

    // The good files themselves, and what readers must take.
    add("accepted variants", "walker", walker.clone().into_bytes());
    add("accepted variants", "capture", capture.clone().into_bytes());
    add("accepted variants", "crlf", w(&|t| t.replace('\n', "\r\n")));
    add("accepted variants", "cr-only", w(&|t| t.replace('\n', "\r")));
    add("accepted variants", "mixed line ends", w(&|t| t.replacen('\n', "\r\n", 7).replacen('\n', "\r", 5)));
    add("accepted variants", "utf-8 bom", format!("\u{feff}{walker}").into_bytes());
    add("accepted variants", "tabs", w(&|t| t.replace(' ', "\t")));
    add("accepted variants", "blank lines between frames", {
        let (h, f) = split(&walker);
        join(&h, &f.iter().flat_map(|l| [l.clone(), String::new()]).collect::<Vec<_>>()).into_bytes()
    });
    add("accepted variants", "trailing spaces", w(&|t| t.replace('\n', "  \n")));
    add("accepted variants", "braces glued", w(&|t| t.replace("Hips\n{", "Hips{")));
    add("accepted variants", "frame count too high", w(&|t| t.replace("Frames: 126", "Frames: 900")));
    add("accepted variants", "frame count absurd", w(&|t| t.replace("Frames: 126", "Frames: 18446744073709551615")));
    add("accepted variants", "exponent notation", w(&|t| map_values(t, |i| i == 1, "9.5e-1")));
    add("accepted variants", "plus signs", w(&|t| map_values(t, |i| i == 0, "+0.0")));
    add("accepted variants", "many turns", w(&|t| map_values(t, |i| i == 7, "3599999")));
    add("accepted variants", "namespaced names", w(&|t| t.replace("Hips", "mixamorig:Hips")));

    // The foundation's malformed inputs.
    add("foundation syntax", "empty", Vec::new());
    add("foundation syntax", "blank", b" \n\t\r\n".to_vec());
    add("foundation syntax", "png", vec![0x89, b'P', b'N', b'G', 13, 10, 26, 10, 0, 0, 0, 13]);
    add("foundation syntax", "nul in first 4k", w(&|t| t.replacen("Hips", "Hi\0ps", 1)));
    add("foundation syntax", "invalid utf-8", {
        let mut b = walker.clone().into_bytes();
        b.splice(40..40, [0xff, 0xfe, 0xc0]);
        b
    });
    add("foundation syntax", "utf-16", {
        let mut b = vec![0xff, 0xfe];
        b.extend(walker.encode_utf16().flat_map(|u| u.to_le_bytes()));
        b
    });
    add("foundation syntax", "no hierarchy keyword", w(&|t| t.replace("HIERARCHY", "HIERARCH")));
    add("foundation syntax", "no root", w(&|t| t.replace("ROOT", "RooT_")));
    add("foundation syntax", "missing brace", w(&|t| t.replacen("}\n", "\n", 1)));
    add("foundation syntax", "extra brace", w(&|t| t.replace("MOTION", "}\nMOTION")));
    add("foundation syntax", "unknown channel", w(&|t| t.replacen("Xrotation", "Wrotation", 1)));
    for n in ["7", "99999999", "-1", "abc", "3.5"] {
        add(
            "foundation syntax",
            &format!("channel count {n}"),
            w(&|t| t.replacen("CHANNELS 3", &format!("CHANNELS {n}"), 1)),
        );
    }
    add("foundation syntax", "duplicate channel", w(&|t| t.replacen("Zrotation Xrotation", "Zrotation Zrotation", 1)));
    add("foundation syntax", "non-numeric value", w(&|t| map_values(t, |i| i == 4, "abc")));
    add("foundation syntax", "decimal comma", w(&|t| map_values(t, |i| i == 4, "1,5")));
    add("foundation syntax", "hex float", w(&|t| map_values(t, |i| i == 4, "0x1p3")));
    for v in ["nan", "NaN", "inf", "-infinity"] {
        add("foundation syntax", &format!("value {v}"), w(&|t| map_values(t, |i| i == 5, v)));
    }
    add("foundation syntax", "offset nan", w(&|t| t.replacen("OFFSET 0.1 0 0", "OFFSET 0.1 nan 0", 1)));
    add(
        "foundation syntax",
        "too few values",
        w(&|t| {
            let (h, mut f) = split(t);
            f[3] = f[3].rsplit_once(' ').unwrap().0.to_string();
            join(&h, &f)
        }),
    );
    add(
        "foundation syntax",
        "too many values",
        w(&|t| {
            let (h, mut f) = split(t);
            f[3].push_str(" 1");
            join(&h, &f)
        }),
    );
    add("foundation syntax", "no frames", w(&|t| split(t).0));
    add("foundation syntax", "no motion section", w(&|t| t.split("MOTION").next().unwrap().to_string()));
    add("foundation syntax", "frames: -1", w(&|t| t.replace("Frames: 126", "Frames: -1")));
    add("foundation syntax", "frames: many", w(&|t| t.replace("Frames: 126", "Frames: many")));
    add("foundation syntax", "no frame time", w(&|t| t.replace("Frame Time:", "Frame Rate:")));
    for v in ["0", "-0.033", "fast", ""] {
        add("foundation syntax", &format!("frame time '{v}'"), w(&|t| with_frame_time(t, v)));
    }
    add("foundation syntax", "deep nesting", {
        let mut text = String::from("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\n");
        for i in 0..5000 {
            text.push_str(&format!("JOINT J{i}\n{{\nOFFSET 0 0 0\nCHANNELS 0\n"));
        }
        text.into_bytes()
    });
    add("foundation syntax", "duplicate joint names", w(&|t| t.replace("RightLeg", "LeftLeg")));
    add("foundation syntax", "joint without name", w(&|t| t.replacen("JOINT LeftUpLeg", "JOINT", 1)));
    add("foundation syntax", "end site unclosed", w(&|t| t.replacen("End Site\n\t\t\t\t\t{\n", "End Site\n", 1)));
    add("foundation syntax", "text after frames", w(&|t| format!("{t}this is not a frame\n")));
    for pct in [1, 5, 10, 25, 40, 50, 60, 75, 90, 99] {
        let cut = walker.len() * pct / 100;
        add("truncation", &format!("walker cut at {pct}%"), walker.as_bytes()[..cut].to_vec());
    }
    for pct in [3, 30, 70] {
        let cut = capture.len() * pct / 100;
        add("truncation", &format!("capture cut at {pct}%"), capture.as_bytes()[..cut].to_vec());
    }

    // The classes of the reliability issue.
    for v in ["1e-300", "1e-9", "1e-6", "0.00009", "10.5", "1e300", "1e-310"] {
        add("limits: frame time", &format!("frame time {v}"), w(&|t| with_frame_time(t, v)));
    }
    for v in ["0.0001", "10"] {
        add("limits: frame time", &format!("frame time {v} (at the limit)"), w(&|t| with_frame_time(t, v)));
    }
    add("limits: values", "all translations 3e38", w(&|t| map_values(t, |i| i < 3, "3e38")));
    add("limits: values", "translation 1e39 (overflows f32)", w(&|t| map_values(t, |i| i == 1, "1e39")));
    add("limits: values", "translation -1e7", w(&|t| map_values(t, |i| i == 2, "-1e7")));
    add("limits: values", "rotations 1e30 degrees", w(&|t| map_values(t, |i| i >= 3, "1e30")));
    add("limits: values", "rotation 1e7 degrees", w(&|t| map_values(t, |i| i == 9, "1e7")));
    add("limits: values", "rotation 1.7e308", w(&|t| map_values(t, |i| i == 9, "1.7e308")));
    add("limits: values", "offset 1e30", w(&|t| t.replacen("OFFSET 0.1 0 0", "OFFSET 1e30 0 0", 1)));
    add(
        "limits: values",
        "offset 3e38 everywhere",
        w(&|t| {
            t.lines()
                .map(|l| {
                    if l.trim_start().starts_with("OFFSET") {
                        "OFFSET 3e38 3e38 3e38\n".to_string()
                    } else {
                        format!("{l}\n")
                    }
                })
                .collect()
        }),
    );
    add("limits: values", "denormal values", w(&|t| map_values(t, |i| i % 2 == 0, "4e-320")));
    add("limits: values", "translations 999999", w(&|t| map_values(t, |i| i < 3, "999999")));
    add("limits: sizes", "1200 joints", {
        let mut text = String::from("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n");
        for i in 0..1200 {
            text.push_str(&format!("JOINT J{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n}}\n"));
        }
        text.push_str("}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n");
        text.into_bytes()
    });
    add("limits: sizes", "2000001 frames", {
        let mut text = String::from(
            "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xposition\n}\nMOTION\nFrames: 2000001\nFrame Time: 0.01\n",
        );
        text.push_str(&"0\n".repeat(2_000_001));
        text.into_bytes()
    });
    add(
        "limits: sizes",
        "a million words of header",
        format!("HIERARCHY\nROOT A\n{}", "x ".repeat(1_000_001)).into_bytes(),
    );
    add(
        "limits: sizes",
        "a 20 MB frame line",
        w(&|t| {
            let (h, mut f) = split(t);
            f[1] = "1 ".repeat(10_000_000);
            join(&h, &f)
        }),
    );
    add("limits: sizes", "a 1 MB joint name", w(&|t| t.replacen("LeftUpLeg", &"L".repeat(1 << 20), 1)));
    add("encoding", "nul late in a frame", {
        let mut text = String::new();
        text.push_str(&" \n".repeat(3000));
        text.push_str(&map_values(&walker, |i| i == 4, "1\u{0}2"));
        text.into_bytes()
    });
    add("encoding", "escape sequence in a name", w(&|t| t.replacen("LeftLeg", "Left\u{1b}[2JLeg", 1)));
    add("encoding", "zero-width space in a keyword", w(&|t| t.replace("HIERARCHY", "HIER\u{200b}ARCHY")));
    add("encoding", "bom before each line", w(&|t| t.replace('\n', "\n\u{feff}")));
    add("encoding", "latin-1 name", {
        let mut b = walker.replacen("LeftLeg", "Left_Leg", 1).into_bytes();
        let at = b.windows(8).position(|x| x == b"Left_Leg").unwrap() + 4;
        b[at] = 0xe9;
        b
    });
    add(
        "degenerate motion",
        "one frame",
        w(&|t| {
            let (h, f) = split(t);
            join(&h, &f[..1])
        }),
    );
    add(
        "degenerate motion",
        "two frames",
        w(&|t| {
            let (h, f) = split(t);
            join(&h, &f[..2])
        }),
    );
    add(
        "degenerate motion",
        "five frames",
        w(&|t| {
            let (h, f) = split(t);
            join(&h, &f[..5])
        }),
    );
    add(
        "degenerate motion",
        "every frame the same",
        w(&|t| {
            let (h, f) = split(t);
            join(&h, &vec![f[0].clone(); f.len()])
        }),
    );
    add("degenerate motion", "all zeros", w(&|t| map_values(t, |_| true, "0")));
    add(
        "degenerate motion",
        "root teleports",
        w(&|t| {
            let (h, mut f) = split(t);
            for (k, l) in f.iter_mut().enumerate().filter(|(k, _)| k % 9 == 0) {
                *l = l.replacen("0.95", &format!("{}", 500.0 + k as f64), 1);
            }
            join(&h, &f)
        }),
    );
    add(
        "degenerate motion",
        "legs flail at random",
        w(&|t| {
            let mut rng = Rng(7);
            let (h, f) = split(t);
            let f: Vec<String> = f
                .iter()
                .map(|l| {
                    l.split(' ')
                        .enumerate()
                        .map(|(i, v)| if i >= 6 { format!("{}", rng.below(720) as i64 - 360) } else { v.to_string() })
                        .collect::<Vec<_>>()
                        .join(" ")
                })
                .collect();
            join(&h, &f)
        }),
    );
    add("degenerate motion", "no legs (one joint)", b"HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 3\nFrame Time: 0.0333\n0 0 0 0 0 0\n0 1 0 0 0 0\n0 2 0 0 0 0\n".to_vec());
    add(
        "degenerate motion",
        "no channels at all",
        w(&|t| {
            let t = t
                .lines()
                .map(|l| if l.trim_start().starts_with("CHANNELS") { "CHANNELS 0\n".into() } else { format!("{l}\n") })
                .collect::<String>();
            let (h, f) = split(&t);
            join(&h, &vec![String::new(); f.len()])
        }),
    );
    add("degenerate motion", "capture frozen after frame 10", {
        let (h, f) = split(&capture);
        let frozen: Vec<String> =
            f.iter().enumerate().map(|(k, l)| if k > 10 { f[10].clone() } else { l.clone() }).collect();
        join(&h, &frozen).into_bytes()
    });

    // Seeded random mutations: bytes replaced, lines dropped or doubled, numbers swapped for
    // extremes.
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let extremes = ["1e38", "-1e38", "1e-45", "0", "-0", "1e308", "nan", "1e6", "3600000", "."];
    for k in 0..24 {
        let mut b = walker.clone().into_bytes();
        for _ in 0..1 + k % 4 {
            let at = rng.below(b.len());
            b[at] = rng.next() as u8;
        }
        add("random mutation", &format!("bytes #{k}"), b);
    }
    for k in 0..12 {
        let lines: Vec<&str> = walker.lines().collect();
        let at = rng.below(lines.len());
        let mut l: Vec<&str> = lines.clone();
        if k % 2 == 0 {
            l.remove(at);
        } else {
            l.insert(at, lines[at]);
        }
        add(
            "random mutation",
            &format!("line {} #{k}", if k % 2 == 0 { "dropped" } else { "doubled" }),
            (l.join("\n") + "\n").into_bytes(),
        );
    }
    for k in 0..16 {
        let value = extremes[rng.below(extremes.len())];
        let column = rng.below(30);
        let text = if k % 2 == 0 { &walker } else { &capture };
        add(
            "random mutation",
            &format!("column {column} = {value} #{k}"),
            map_values(text, |i| i == column, value).into_bytes(),
        );
    }
    out
}

/// Runs the cases in parallel and returns (class, name, outcome, detail) for each.
fn run_all(cases: &[Case], dir: &Path) -> Vec<(&'static str, String, Outcome, String)> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).min(4);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(case) = cases.get(i) else { break };
                    let start = Instant::now();
                    let (outcome, detail) = judge(case, dir);
                    if std::env::var_os("CYCLIFY_TIME_CASES").is_some() {
                        eprintln!("{:8.2} s  {} / {}", start.elapsed().as_secs_f64(), case.class, case.name);
                    }
                    results.lock().unwrap().push((i, case.class, case.name.clone(), outcome, detail));
                }
            });
        }
    });
    let mut r = results.into_inner().unwrap();
    r.sort_by_key(|x| x.0);
    r.into_iter().map(|(_, c, n, o, d)| (c, n, o, d)).collect()
}

fn os(s: impl AsRef<std::ffi::OsStr>) -> std::ffi::OsString {
    s.as_ref().to_owned()
}

/// The cases of the argument, output-path, special-file and folder classes.
fn path_cases(dir: &Path, walker: &Path) -> Vec<Case> {
    use std::os::unix::fs::symlink;
    let mut cases = Vec::new();
    let w = walker.to_owned();
    let file = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let walker_text = std::fs::read_to_string(walker).unwrap();
    let mut case = |class: &'static str,
                    name: &str,
                    args: Vec<std::ffi::OsString>,
                    inputs: Vec<PathBuf>,
                    output: Option<PathBuf>,
                    expect: Expect,
                    names: Option<&str>| {
        cases.push(Case {
            class,
            name: name.to_string(),
            args,
            inputs,
            output,
            expect,
            names: names.map(str::to_string),
            prefix: Vec::new(),
        });
    };

    // Inputs that are not regular files.
    let fifo = dir.join("fifo.bvh");
    let _ = Command::new("mkfifo").arg(&fifo).status();
    symlink("/dev/zero", dir.join("zero.bvh")).unwrap();
    symlink("/dev/urandom", dir.join("urandom.bvh")).unwrap();
    std::fs::create_dir(dir.join("folder.bvh")).unwrap();
    symlink("loop-b.bvh", dir.join("loop-a.bvh")).unwrap();
    symlink("loop-a.bvh", dir.join("loop-b.bvh")).unwrap();
    symlink("nowhere.bvh", dir.join("dangling.bvh")).unwrap();
    let sparse = dir.join("sparse.bvh");
    std::fs::File::create(&sparse).unwrap().set_len(3 << 30).unwrap();
    for (name, why) in [
        ("fifo.bvh", "FIFO"),
        ("zero.bvh", "character device"),
        ("urandom.bvh", "character device"),
        ("folder.bvh", "folder"),
        ("loop-a.bvh", "loop-a.bvh"),
        ("dangling.bvh", "no such file"),
        ("missing.bvh", "no such file"),
        ("sparse.bvh", "2 GiB"),
    ] {
        for sub in ["events", "convert", "loop"] {
            let mut args = vec![os(sub), os(name)];
            if sub != "events" {
                args.extend([os("-o"), os("out.bvh")]);
            }
            case(
                "special input files",
                &format!("{sub} {name}"),
                args,
                vec![dir.join(name)],
                None,
                Expect::Error(why),
                Some(name),
            );
        }
    }
    let other = file("clip.txt", &walker_text);
    case(
        "special input files",
        "wrong extension",
        vec![os("events"), os(&other)],
        vec![other.clone()],
        None,
        Expect::Error("unsupported"),
        Some("clip.txt"),
    );

    // Outputs that must not destroy anything.
    let input = file("input.bvh", &walker_text);
    let copy = file("copy.bvh", &walker_text);
    symlink("input.bvh", dir.join("to-input.bvh")).unwrap();
    std::fs::hard_link(&input, dir.join("hard-input.bvh")).unwrap();
    let events_json = dir.join("events.json");
    let r = run(&[os("events").as_os_str(), input.as_os_str(), os("--json").as_os_str()], dir);
    std::fs::write(&events_json, r.stdout).unwrap();
    let keep = vec![input.clone(), copy.clone(), events_json.clone(), dir.join("to-input.bvh")];
    for sub in ["convert", "loop"] {
        for (target, why) in [
            ("input.bvh", "refusing to overwrite"),
            ("./input.bvh", "refusing to overwrite"),
            ("to-input.bvh", "refusing to overwrite"),
            ("hard-input.bvh", "refusing to overwrite"),
            ("/", "folder"),
            (".", "folder"),
            ("folder.bvh", "folder"),
            ("out/", "folder"),
            ("/dev/null", "character device"),
            ("fifo.bvh", "FIFO"),
            ("zero.bvh", "character device"),
            ("dangling.bvh", "does not exist"),
            ("no/such/folder/out.bvh", "does not exist"),
            ("", "a value is required"),
        ] {
            let mut inputs = keep.clone();
            inputs.push(dir.join("fifo.bvh"));
            case(
                "output paths",
                &format!("{sub} -o '{target}'"),
                vec![os(sub), os(&input), os("-o"), os(target)],
                inputs,
                None,
                Expect::Error(why),
                None,
            );
        }
        let target = file(&format!("copy-{sub}.bvh"), &walker_text);
        let link = dir.join(format!("to-copy-{sub}.bvh"));
        symlink(&target, &link).unwrap();
        case(
            "output paths",
            &format!("{sub} -o a symlink to another clip (written through)"),
            vec![os(sub), os(&input), os("-o"), os(&link)],
            vec![input.clone()],
            Some(link),
            Expect::Success,
            None,
        );
    }
    case(
        "output paths",
        "loop -o the --events file",
        vec![os("loop"), os(&input), os("--events"), os(&events_json), os("-o"), os(&events_json)],
        keep.clone(),
        None,
        Expect::Error("refusing to overwrite"),
        None,
    );
    case(
        "output paths",
        "events --curve the clip",
        vec![os("events"), os(&input), os("--curve"), os(&input)],
        keep.clone(),
        None,
        Expect::Error("refusing to write over"),
        None,
    );
    case(
        "output paths",
        "events --curve a symlink to the clip",
        vec![os("events"), os(&input), os("--curve"), os("to-input.bvh")],
        keep.clone(),
        None,
        Expect::Error("refusing to write over"),
        None,
    );
    case(
        "output paths",
        "events --curve a FIFO",
        vec![os("events"), os(&input), os("--curve"), os("fifo.bvh")],
        keep.clone(),
        None,
        Expect::Error("FIFO"),
        None,
    );
    case(
        "output paths",
        "report --csv the clip",
        vec![os("report"), os(&input), os("--csv"), os(&input)],
        keep.clone(),
        None,
        Expect::Error("refusing to write over"),
        None,
    );
    case(
        "output paths",
        "report --csv a clip inside the folder",
        vec![os("report"), os("lib"), os("--csv"), os("lib/a.bvh")],
        vec![dir.join("lib/a.bvh")],
        None,
        Expect::Error("refusing to write over"),
        None,
    );
    case(
        "output paths",
        "report --csv /dev/full",
        vec![os("report"), os(&input), os("--csv"), os("/dev/full")],
        keep.clone(),
        None,
        Expect::Error("character device"),
        None,
    );
    let forced = file("forced.bvh", &walker_text);
    case(
        "output paths",
        "convert --force over its input",
        vec![os("convert"), os(&forced), os("-o"), os(&forced), os("--force")],
        vec![input.clone()],
        Some(forced.clone()),
        Expect::Success,
        None,
    );

    // Arguments.
    for (span, why) in [
        ("0f..1f", "too short"),
        ("0f..4f", "too short"),
        ("1...2", "two dots"),
        ("1..2..3", "not a number"),
        ("2..1", "after the start"),
        ("-1..2", "non-negative"),
        ("0..999", "outside the clip"),
        ("nan..1", "non-negative"),
        ("inf..inf", "not a number"),
        ("1e309..1e310", "non-negative"),
        ("1e400..2", "non-negative"),
        ("abc", "expected auto"),
        ("..", "not a number"),
        ("99", "no candidate 99"),
        ("0.5..2.5", ""),
        ("15f..75f", ""),
    ] {
        let expect = if why.is_empty() { Expect::Success } else { Expect::Error(why) };
        let out = if why.is_empty() { Some(dir.join("span.bvh")) } else { None };
        let out_name = format!("span{}.bvh", cases_len(span));
        let out = out.map(|_| dir.join(&out_name));
        case(
            "arguments",
            &format!("--cycle {span}"),
            vec![os("loop"), os(&w), os("-o"), os(&out_name), os(format!("--cycle={span}"))],
            vec![w.clone()],
            out,
            expect,
            None,
        );
    }
    for (args, why) in [
        (vec!["--repeat", "0"], "0"),
        (vec!["--repeat", "99999999999"], "99999999999"),
        (vec!["--repeat", "-3"], "-3"),
        (vec!["--method", "magic"], "magic"),
        (vec!["--blend", ""], "blend"),
        (vec!["--left-foot", "LeftFoot"], "right-foot"),
        (vec!["--left-foot", "Nope", "--right-foot", "RightFoot"], "Nope"),
        (vec!["--events", "missing.json"], "missing.json"),
        (vec!["--events", "fifo.bvh"], "FIFO"),
        (vec!["--events", "input.bvh"], "input.bvh"),
        (vec!["--no-such-flag"], "no-such-flag"),
    ] {
        let mut a = vec![os("loop"), os(&w), os("-o"), os("args.bvh")];
        a.extend(args.iter().map(os));
        case(
            "arguments",
            &format!("loop {}", args.join(" ")),
            a,
            vec![w.clone(), dir.join("fifo.bvh")],
            None,
            Expect::Error(why),
            None,
        );
    }
    case(
        "arguments",
        "loop --repeat 2000",
        vec![os("loop"), os(&w), os("-o"), os("many.bvh"), os("--repeat"), os("2000")],
        vec![w.clone()],
        Some(dir.join("many.bvh")),
        Expect::Success,
        None,
    );
    case("arguments", "no subcommand arguments", vec![os("loop")], vec![], None, Expect::Error("required"), None);

    // Folders for report.
    let lib = dir.join("lib");
    std::fs::create_dir_all(lib.join("sub")).unwrap();
    std::fs::write(lib.join("a.bvh"), &walker_text).unwrap();
    std::fs::write(lib.join("sub/b.bvh"), &walker_text).unwrap();
    symlink("..", lib.join("sub/up")).unwrap();
    symlink(".", lib.join("self1")).unwrap();
    symlink(".", lib.join("self2")).unwrap();
    let lib_files = vec![lib.join("a.bvh"), lib.join("sub/b.bvh")];
    case(
        "folders (report)",
        "two symlinks to itself and one up",
        vec![os("report"), os("lib")],
        lib_files.clone(),
        None,
        Expect::Success,
        None,
    );
    let mixed = dir.join("mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    std::fs::write(mixed.join("good.bvh"), &walker_text).unwrap();
    std::fs::write(mixed.join("bad.bvh"), "HIERARCHY\nROOT\n").unwrap();
    let _ = Command::new("mkfifo").arg(mixed.join("fifo.bvh")).status();
    symlink("/dev/zero", mixed.join("zero.bvh")).unwrap();
    std::fs::write(mixed.join("tiny-frametime.bvh"), with_frame_time(&walker_text, "1e-300")).unwrap();
    let mixed_files = vec![mixed.join("good.bvh"), mixed.join("bad.bvh")];
    case(
        "folders (report)",
        "good, bad, FIFO, /dev/zero and a 1e-300 frame time",
        vec![os("report"), os("mixed"), os("--csv"), os("mixed.csv")],
        mixed_files,
        None,
        Expect::Error("4 of 5 clips produced no loop"),
        None,
    );
    case(
        "folders (report)",
        "a missing path among good ones",
        vec![os("report"), os(&w), os("missing-folder")],
        vec![w.clone()],
        None,
        Expect::Error("no such file or folder"),
        None,
    );
    case(
        "folders (report)",
        "only a missing path",
        vec![os("report"), os("missing-folder")],
        vec![],
        None,
        Expect::Error("no such file or folder"),
        None,
    );
    case(
        "folders (report)",
        "an empty folder",
        vec![os("report"), os("lib/sub/up/sub/up/sub")],
        vec![],
        None,
        Expect::Either,
        None,
    );
    cases
}

#[test]
fn hostile_corpus_through_the_cli() {
    let dir = scratch("hostile-corpus");
    let files = hostile_files();
    let mut cases = Vec::new();
    for (k, (class, name, bytes)) in files.iter().enumerate() {
        let path = dir.join(format!("case{k:03}.bvh"));
        std::fs::write(&path, bytes).unwrap();
        let input = path.file_name().unwrap().to_owned();
        let read = read_expectation(class, name);
        for sub in ["events", "convert", "loop"] {
            let mut args = vec![os(sub), input.clone()];
            let out = dir.join(format!("case{k:03}.{sub}.out.bvh"));
            if sub != "events" {
                args.extend([os("-o"), os(out.file_name().unwrap())]);
            }
            let expect = match read {
                Read::Yes if sub != "loop" => Expect::Success,
                Read::No => Expect::Error(": line"),
                _ => Expect::Either,
            };
            cases.push(Case {
                class,
                name: format!("{name} [{sub}]"),
                args,
                inputs: vec![path.clone()],
                output: (sub != "events").then_some(out),
                expect,
                names: Some(path.file_name().unwrap().to_string_lossy().into_owned()),
                prefix: Vec::new(),
            });
        }
    }
    let walker = dir.join("walker.bvh");
    std::fs::write(&walker, walker_bvh()).unwrap();
    cases.extend(path_cases(&dir, &walker));
    let results = run_all(&cases, &dir);
    let failed = print_table(&format!("{} files", files.len()), &results);
    assert!(files.len() >= 150, "the corpus has {} files", files.len());
    // No run left a temporary file behind.
    let strays = temporary_files(&dir);
    assert!(strays.is_empty(), "temporary files left behind: {strays:?}");
    assert!(failed == 0, "{failed} of {} runs failed the standard (listed above)", results.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Prints the table of runs by class and outcome, then the failures; returns how many failed.
fn print_table(label: &str, results: &[(&'static str, String, Outcome, String)]) -> usize {
    let mut table: BTreeMap<&str, BTreeMap<Outcome, usize>> = BTreeMap::new();
    for (class, _, outcome, _) in results {
        *table.entry(class).or_default().entry(*outcome).or_default() += 1;
    }
    let mut outcomes: Vec<Outcome> = results.iter().map(|r| r.2).collect();
    outcomes.sort();
    outcomes.dedup();
    println!("\n{label}, {} runs", results.len());
    print!("| class |");
    for o in &outcomes {
        print!(" {} |", o.name());
    }
    println!(" runs |");
    println!("|---|{}---|", "---|".repeat(outcomes.len()));
    for (class, counts) in &table {
        print!("| {class} |");
        for o in &outcomes {
            print!(" {} |", counts.get(o).copied().unwrap_or(0));
        }
        println!(" {} |", counts.values().sum::<usize>());
    }
    let failures: Vec<_> = results.iter().filter(|r| !r.2.ok()).collect();
    for (class, name, outcome, detail) in &failures {
        println!("\n{class} / {name}: {}\n{detail}", outcome.name());
    }
    failures.len()
}

/// The scene-file classes (see `hostile/scene.rs`): every run ends cleanly, no input changes,
/// and no file written holds the bytes of the canary two folders above every glTF.
#[test]
fn scene_corpus_through_the_cli() {
    assert!(
        Command::new("prlimit").arg("--version").output().is_ok_and(|o| o.status.success()),
        "this test needs prlimit (util-linux) to cap the memory cases' address space"
    );
    let dir = scratch("hostile-scene");
    let cases = scene::cases(&dir);
    let scenarios: std::collections::BTreeSet<&str> =
        cases.iter().map(|c| c.name.split(" [").next().unwrap_or(&c.name)).collect();
    let results = run_all(&cases, &dir);
    let failed = print_table(&format!("{} scene-file cases", scenarios.len()), &results);
    // No written file holds the canary's bytes.
    let mut leaks = Vec::new();
    let mut stack = vec![dir.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let (p, t) = (e.path(), e.file_type().unwrap());
            if t.is_dir() {
                stack.push(p);
            } else if t.is_file()
                && p.file_name().is_none_or(|n| n != scene::CANARY_NAME)
                && e.metadata().is_ok_and(|m| m.len() < 1 << 30)
                && std::fs::read(&p).is_ok_and(|b| b.windows(scene::CANARY.len()).any(|w| w == scene::CANARY))
            {
                leaks.push(p);
            }
        }
    }
    assert!(leaks.is_empty(), "files holding the canary's bytes: {leaks:?}");
    assert!(scenarios.len() >= 60, "the scene classes have {} cases", scenarios.len());
    let strays = temporary_files(&dir);
    assert!(strays.is_empty(), "temporary files left behind: {strays:?}");
    assert!(failed == 0, "{failed} of {} runs failed the standard (listed above)", results.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A write stopped by SIGTERM or SIGINT leaves no temporary file, and the output is either
/// absent or the previous one, whole.
#[test]
fn a_stopped_write_leaves_nothing_behind() {
    let dir = scratch("hostile-signals");
    // A take long enough that writing it takes a while: the walker for 20 minutes at 120 fps.
    let take = common::Walker { frames: 144_000, fps: 120.0, ..Default::default() }.clip();
    let input = dir.join("take.bvh");
    cyclify::io::write_clip(&input, &take, &cyclify::io::WriteOptions::default()).unwrap();
    let output = dir.join("out.bvh");
    std::fs::write(&output, "previous").unwrap();
    let mut stopped = 0;
    for signal in ["TERM", "INT"] {
        let mut child = Command::new(BIN)
            .args([os("convert"), os(&input), os("-o"), os(&output)])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Wait for the temporary file to appear, then stop the program.
        let start = Instant::now();
        let temp = loop {
            let found = std::fs::read_dir(&dir)
                .unwrap()
                .flatten()
                .find(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
                .map(|e| e.path());
            if let Some(t) = found {
                break Some(t);
            }
            if child.try_wait().unwrap().is_some() || start.elapsed() > TIME_LIMIT {
                break None;
            }
            std::thread::sleep(Duration::from_millis(2));
        };
        let Some(temp) = temp else {
            // The machine wrote the whole file before the test saw it: nothing to stop.
            let _ = child.wait();
            continue;
        };
        let _ = Command::new("kill").arg(format!("-{signal}")).arg(child.id().to_string()).status();
        let status = child.wait().unwrap();
        stopped += 1;
        use std::os::unix::process::ExitStatusExt;
        assert!(!temp.exists(), "{} left behind after SIG{signal}", temp.display());
        if status.signal().is_some() {
            assert_eq!(std::fs::read_to_string(&output).unwrap(), "previous");
        }
        let strays = temporary_files(&dir);
        assert!(strays.is_empty(), "{strays:?}");
    }
    assert!(stopped > 0, "no write was caught in progress");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Hidden temporary files (`.NAME.PID.N.tmp`) below a folder, links not followed.
fn temporary_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let t = e.file_type().unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            if t.is_dir() {
                stack.push(e.path());
            } else if name.starts_with('.') && name.ends_with(".tmp") {
                out.push(e.path());
            }
        }
    }
    out
}

/// Output piped into a reader that goes away ends quietly, as `cat` does: no panic message,
/// killed by SIGPIPE, no temporary file left behind, and the rest of the work skipped.
#[test]
fn a_closed_pipe_ends_quietly() {
    let dir = scratch("hostile-pipe");
    let text = walker_bvh();
    for k in 0..40 {
        std::fs::write(dir.join(format!("c{k:02}.bvh")), &text).unwrap();
    }
    for args in [vec!["report", ".", "--csv", "table.csv"], vec!["events", "c00.bvh"]] {
        let mut child = Command::new(BIN)
            .args(&args)
            .current_dir(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Read nothing: close the pipe at once.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        use std::os::unix::process::ExitStatusExt;
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked") && !stderr.contains("Broken pipe"), "{args:?}: {stderr}");
        assert!(
            out.status.signal() == Some(13) || out.status.code() == Some(141) || out.status.success(),
            "{args:?}: {:?}",
            out.status
        );
        let strays = temporary_files(&dir);
        assert!(strays.is_empty(), "{strays:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
