//! BVH (Biovision hierarchy) reading and writing.
//!
//! Reading accepts tabs, CRLF, LF or CR-only line ends, a UTF-8 byte-order mark, namespaced
//! joint names, missing `End Site` blocks, position channels on any joint and a different
//! rotation order on every joint. Position channels replace the joint's rest offset (the
//! convention of files that put six channels on every joint). Each frame is one line of
//! numbers.
//!
//! # Limits
//! A file beyond any of these is refused with the line where it goes beyond, so that no input
//! makes the reader, or anything after it, allocate without bound or compute on nonsense:
//! - frame time from [`MIN_FRAME_TIME_SECS`] to [`MAX_FRAME_TIME_SECS`] (10,000 to 0.1 fps);
//! - positions and offsets within ±[`MAX_ABS_POSITION`] units, rotations within
//!   ±[`MAX_ABS_DEGREES`] degrees (10,000 turns);
//! - at most [`MAX_JOINTS`] joints, [`MAX_FRAMES`] frames and [`MAX_JOINT_FRAMES`] joint
//!   rotations in all (a 120 fps take of 31 joints for 2.5 hours), and at most
//!   [`MAX_HEADER_WORDS`] words before the frame data, joint names of at most
//!   [`MAX_NAME_BYTES`] bytes.

use crate::math::{Axis, EulerOrder};
use crate::model::{Channel, Clip, Frames, Joint, JointId, ModelError, Skeleton};
use glam::{Quat, Vec3};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::sync::Arc;

/// A parsed file: the clip and what was odd but usable about it.
#[derive(Clone, Debug)]
pub struct BvhFile {
    pub clip: Clip,
    pub warnings: Vec<BvhWarning>,
}

/// Something odd about a file that did not stop it from being read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BvhWarning {
    /// The `Frames:` line disagrees with the number of frame lines; the lines present are used.
    FrameCountMismatch { line: usize, declared: u64, found: usize },
}

impl std::fmt::Display for BvhWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BvhWarning::FrameCountMismatch { line, declared, found } => write!(
                f,
                "line {line}: the header declares {declared} frames but the file holds {found}; using the {found} present"
            ),
        }
    }
}

/// A BVH file that cannot be read, and the line where that became clear (1-based; 0 when the
/// problem is the file as a whole).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("line {line}: {kind}")]
pub struct BvhError {
    pub line: usize,
    pub kind: BvhErrorKind,
}

/// What is wrong with a BVH file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BvhErrorKind {
    #[error("the file is empty")]
    Empty,
    #[error("the file is binary or not UTF-8 text, not BVH")]
    Binary,
    #[error("the file is UTF-16 text; BVH is read as UTF-8 (or ASCII): save it as UTF-8")]
    Utf16,
    #[error("expected {expected}, found {found}")]
    Expected { expected: &'static str, found: String },
    #[error("unknown channel '{0}' (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)")]
    UnknownChannel(String),
    #[error("'{0}' is not a number")]
    BadNumber(String),
    #[error("'{0}' is not a finite number")]
    NonFinite(String),
    #[error("expected {expected} values on this frame line, found {got}")]
    WrongValueCount { expected: usize, got: usize },
    #[error("the file ends inside a block opened on line {0}: a closing brace is missing")]
    UnclosedBrace(usize),
    #[error("a closing brace that closes nothing")]
    ExtraBrace,
    #[error("the hierarchy nests deeper than {0} joints")]
    TooDeep(usize),
    #[error("the file has a MOTION section with no frames")]
    NoFrames,
    #[error("the frame time {0} is not a positive number of seconds")]
    BadFrameTime(f64),
    #[error(
        "the frame time {0} s is outside the range cyclify reads, {MIN_FRAME_TIME_SECS} to {MAX_FRAME_TIME_SECS} s (10000 to 0.1 frames per second)"
    )]
    FrameTimeOutOfRange(String),
    #[error("'{0}' is beyond the limit for a position or an offset, ±{MAX_ABS_POSITION}")]
    PositionOutOfRange(String),
    #[error("the rotation '{0}' degrees is beyond the limit of ±{MAX_ABS_DEGREES} degrees (10000 turns)")]
    RotationOutOfRange(String),
    #[error("the hierarchy has more than {MAX_JOINTS} joints, the limit")]
    TooManyJoints,
    #[error("the file has more than {0} frames, the limit for a skeleton of {1} joints")]
    TooManyFrames(usize, usize),
    #[error("the header holds more than {MAX_HEADER_WORDS} words before the frame data, the limit")]
    HeaderTooLong,
    #[error("the joint name '{0}' holds a control character")]
    ControlInName(String),
    #[error("the joint name '{0}' is longer than {MAX_NAME_BYTES} bytes, the limit")]
    NameTooLong(String),
    #[error("{0}")]
    Model(ModelError),
}

/// The deepest nesting of joints read.
pub const MAX_DEPTH: usize = 512;

/// The shortest frame time read, seconds (10,000 frames per second).
pub const MIN_FRAME_TIME_SECS: f64 = 1e-4;
/// The longest frame time read, seconds (0.1 frames per second).
pub const MAX_FRAME_TIME_SECS: f64 = 10.0;
/// The largest position or offset read, in the file's units (10 km in centimetres).
pub const MAX_ABS_POSITION: f64 = 1e6;
/// The largest rotation read, degrees: 10,000 turns (writers that keep Euler angles continuous
/// let a spinning joint's angle grow, but not that far).
pub const MAX_ABS_DEGREES: f64 = 3.6e6;
/// The most joints in a hierarchy.
pub const MAX_JOINTS: usize = 1000;
/// The most frames in a file (4.6 hours at 120 frames per second).
pub const MAX_FRAMES: usize = 2_000_000;
/// The most joint rotations (frames times joints) in a file: 512 MiB of rotations.
pub const MAX_JOINT_FRAMES: usize = 1 << 25;
/// The most words in the header (the hierarchy up to the frame time).
pub const MAX_HEADER_WORDS: usize = 1_000_000;
/// The longest joint name read, in bytes.
pub const MAX_NAME_BYTES: usize = 1024;

fn err(line: usize, kind: BvhErrorKind) -> BvhError {
    BvhError { line, kind }
}

/// At most 32 characters of `s` for a message, with control and invisible characters escaped
/// (a NUL byte shows as `\0`, a byte-order mark as `\u{feff}`).
fn shorten(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars().take(32) {
        if is_hidden(c) {
            crate::text::push_escaped(&mut out, c);
        } else {
            out.push(c);
        }
    }
    if s.chars().nth(32).is_some() {
        out.push_str("...");
    }
    out
}

use crate::text::is_hidden;

/// Lines of `text` with their 1-based number and the byte offset just past their end. A line
/// ends at `\n`, `\r\n` or a lone `\r` (files from classic Mac OS tools).
struct Lines<'a> {
    text: &'a str,
    pos: usize,
    number: usize,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Lines<'a> {
        Lines { text, pos: 0, number: 0 }
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = (usize, &'a str, usize);

    fn next(&mut self) -> Option<Self::Item> {
        let rest = self.text.get(self.pos..).filter(|r| !r.is_empty())?;
        let bytes = rest.as_bytes();
        let (len, used) = match memchr::memchr2(b'\n', b'\r', bytes) {
            Some(i) if bytes[i] == b'\r' && bytes.get(i + 1) == Some(&b'\n') => (i, i + 2),
            Some(i) => (i, i + 1),
            None => (bytes.len(), bytes.len()),
        };
        self.pos += used;
        self.number += 1;
        Some((self.number, &rest[..len], self.pos))
    }
}

/// A header token and its 1-based line.
#[derive(Clone, Copy)]
struct Token<'a> {
    text: &'a str,
    line: usize,
}

struct Header<'a> {
    tokens: Vec<Token<'a>>,
    pos: usize,
    /// Line of the last token, for errors at the end of the file.
    last_line: usize,
}

impl<'a> Header<'a> {
    fn peek(&self) -> Option<Token<'a>> {
        self.tokens.get(self.pos).copied()
    }

    fn next(&mut self, expected: &'static str) -> Result<Token<'a>, BvhError> {
        let t = self.peek().ok_or_else(|| {
            err(self.last_line, BvhErrorKind::Expected { expected, found: "the end of the file".into() })
        })?;
        self.pos += 1;
        Ok(t)
    }

    fn keyword(&mut self, word: &'static str) -> Result<Token<'a>, BvhError> {
        let t = self.next(word)?;
        if t.text.eq_ignore_ascii_case(word) {
            Ok(t)
        } else {
            Err(err(t.line, BvhErrorKind::Expected { expected: word, found: format!("'{}'", shorten(t.text)) }))
        }
    }

    fn vec3(&mut self) -> Result<Vec3, BvhError> {
        let mut v = [0.0; 3];
        for c in &mut v {
            let t = self.next("an OFFSET value")?;
            *c = parse_number(t.text).map_err(|k| err(t.line, k))?;
            if c.abs() > MAX_ABS_POSITION {
                return Err(err(t.line, BvhErrorKind::PositionOutOfRange(shorten(t.text))));
            }
        }
        Ok(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32))
    }

    /// The rest of the tokens on the current line, joined by single spaces (a joint name), and
    /// whether a `{` ended the line.
    fn rest_of_line(&mut self, line: usize) -> (String, bool) {
        let mut parts = Vec::new();
        let mut brace = false;
        while let Some(t) = self.peek() {
            if t.line != line {
                break;
            }
            self.pos += 1;
            if t.text == "{" {
                brace = true;
                break;
            }
            parts.push(t.text);
        }
        (parts.join(" "), brace)
    }
}

fn parse_number(text: &str) -> Result<f64, BvhErrorKind> {
    match fast_float2::parse_partial::<f64, _>(text.as_bytes()) {
        Ok((v, n)) if n == text.len() => {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(BvhErrorKind::NonFinite(shorten(text)))
            }
        }
        _ => Err(BvhErrorKind::BadNumber(shorten(text))),
    }
}

/// Reads a BVH file from its bytes.
pub fn read_bvh(bytes: &[u8]) -> Result<BvhFile, BvhError> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(err(0, BvhErrorKind::Empty));
    }
    if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
        return Err(err(0, BvhErrorKind::Utf16));
    }
    let probe = &bytes[..bytes.len().min(4096)];
    if probe.contains(&0) {
        return Err(err(0, BvhErrorKind::Binary));
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let upto = &bytes[..e.valid_up_to()];
        let text = std::str::from_utf8(upto).unwrap_or_default();
        // The bad byte is on the line after the last complete one.
        let complete = Lines::new(text).count();
        let line = if complete == 0 || text.ends_with(['\n', '\r']) { complete + 1 } else { complete };
        err(line, BvhErrorKind::Binary)
    })?;
    // A byte-order mark is not part of the first word.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);

    // Tokenise the header up to and including the frame time; remember where the data starts.
    let mut tokens = Vec::new();
    let mut data_offset = text.len();
    let mut data_line = 0;
    let mut seen_motion = false;
    let mut frame_time_line = None;
    for (line, raw, end) in Lines::new(text) {
        for word in raw.split_ascii_whitespace() {
            if word.eq_ignore_ascii_case("MOTION") {
                seen_motion = true;
            }
            if seen_motion && (word.eq_ignore_ascii_case("Time:") || word.eq_ignore_ascii_case("Time")) {
                frame_time_line = Some(line);
            }
            // Split braces glued to names ("Hips{").
            let mut w = word;
            while let Some(p) = w.find(['{', '}']) {
                if p > 0 {
                    tokens.push(Token { text: &w[..p], line });
                }
                tokens.push(Token { text: &w[p..p + 1], line });
                w = &w[p + 1..];
            }
            if !w.is_empty() {
                tokens.push(Token { text: w, line });
            }
        }
        if tokens.len() > MAX_HEADER_WORDS {
            return Err(err(line, BvhErrorKind::HeaderTooLong));
        }
        if frame_time_line == Some(line) {
            data_offset = end;
            data_line = line;
            break;
        }
    }
    let last_line = tokens.last().map_or(1, |t| t.line);
    let mut h = Header { tokens, pos: 0, last_line };
    h.keyword("HIERARCHY")?;
    let root = h.keyword("ROOT")?;
    let mut joints = Vec::new();
    parse_joint(&mut h, root.line, None, &mut joints, 0)?;
    if let Some(t) = h.peek()
        && t.text == "}"
    {
        return Err(err(t.line, BvhErrorKind::ExtraBrace));
    }
    h.keyword("MOTION")?;
    let frames_tok = h.next("Frames:")?;
    let declared = match frames_tok.text.to_ascii_lowercase().as_str() {
        "frames:" => h.next("a frame count")?,
        "frames" => {
            h.keyword(":")?;
            h.next("a frame count")?
        }
        _ => {
            return Err(err(
                frames_tok.line,
                BvhErrorKind::Expected { expected: "Frames:", found: format!("'{}'", shorten(frames_tok.text)) },
            ));
        }
    };
    let declared_frames: u64 = declared.text.parse().map_err(|_| {
        err(
            declared.line,
            BvhErrorKind::Expected {
                expected: "a whole number of frames",
                found: format!("'{}'", shorten(declared.text)),
            },
        )
    })?;
    h.keyword("Frame")?;
    let time_tok = h.next("Time:")?;
    if !time_tok.text.eq_ignore_ascii_case("Time:") {
        if time_tok.text.eq_ignore_ascii_case("Time") {
            h.keyword(":")?;
        } else {
            return Err(err(
                time_tok.line,
                BvhErrorKind::Expected { expected: "Time:", found: format!("'{}'", shorten(time_tok.text)) },
            ));
        }
    }
    let dt_tok = h.next("a frame time")?;
    let dt = parse_number(dt_tok.text).map_err(|k| err(dt_tok.line, k))?;
    if dt <= 0.0 {
        return Err(err(dt_tok.line, BvhErrorKind::BadFrameTime(dt)));
    }
    if !(MIN_FRAME_TIME_SECS..=MAX_FRAME_TIME_SECS).contains(&dt) {
        return Err(err(dt_tok.line, BvhErrorKind::FrameTimeOutOfRange(shorten(dt_tok.text))));
    }
    if let Some(t) = h.peek() {
        return Err(err(
            t.line,
            BvhErrorKind::Expected { expected: "the end of the header line", found: format!("'{}'", shorten(t.text)) },
        ));
    }

    let skeleton = Arc::new(Skeleton::new(joints).map_err(|e| err(root.line, BvhErrorKind::Model(e)))?);
    let plan = FramePlan::new(&skeleton);
    let nj = skeleton.len();
    let nt = skeleton.translated_joints().len();

    // Frame lines: one per non-blank line after the header, at most the limits allow.
    let max_frames = MAX_FRAMES.min(MAX_JOINT_FRAMES / nj);
    let mut lines: Vec<(usize, &str)> = Vec::new();
    for (i, line, _) in Lines::new(&text[data_offset.min(text.len())..]) {
        if line.trim_ascii().is_empty() {
            continue;
        }
        if lines.len() == max_frames {
            return Err(err(data_line + i, BvhErrorKind::TooManyFrames(max_frames, nj)));
        }
        lines.push((data_line + i, line));
    }
    if lines.is_empty() {
        return Err(err(data_line, BvhErrorKind::NoFrames));
    }
    // Frames are independent: chunks of lines are parsed in parallel straight into the clip's
    // arrays; the error reported is the one on the first bad line.
    const CHUNK: usize = 64;
    let mut rotations = vec![Quat::IDENTITY; lines.len() * nj];
    let mut translations = vec![Vec3::ZERO; lines.len() * nt];
    let mut trans_chunks: Vec<&mut [Vec3]> = if nt == 0 {
        (0..lines.len().div_ceil(CHUNK)).map(|_| <&mut [Vec3]>::default()).collect()
    } else {
        translations.chunks_mut(CHUNK * nt).collect()
    };
    let first_error = lines
        .par_chunks(CHUNK)
        .zip(rotations.par_chunks_mut(CHUNK * nj))
        .zip(trans_chunks.par_iter_mut())
        .filter_map(|((chunk, rot), trans)| {
            let mut values = Vec::with_capacity(plan.values_per_frame);
            for (k, (line_no, line)) in chunk.iter().enumerate() {
                let tr = &mut trans[k * nt..(k + 1) * nt];
                if let Err(e) = plan.parse_line(line, *line_no, &mut values, &mut rot[k * nj..(k + 1) * nj], tr) {
                    return Some(e);
                }
            }
            None
        })
        .min_by_key(|e| e.line);
    if let Some(e) = first_error {
        return Err(e);
    }
    drop(trans_chunks);
    let mut warnings = Vec::new();
    if declared_frames != lines.len() as u64 {
        warnings.push(BvhWarning::FrameCountMismatch {
            line: frames_tok.line,
            declared: declared_frames,
            found: lines.len(),
        });
    }
    let clip = Clip::new(skeleton, dt, rotations, translations).map_err(|e| err(data_line, BvhErrorKind::Model(e)))?;
    Ok(BvhFile { clip, warnings })
}

fn parse_joint(
    h: &mut Header<'_>,
    line: usize,
    parent: Option<JointId>,
    joints: &mut Vec<Joint>,
    depth: usize,
) -> Result<(), BvhError> {
    if depth > MAX_DEPTH {
        return Err(err(line, BvhErrorKind::TooDeep(MAX_DEPTH)));
    }
    let (name, mut brace) = h.rest_of_line(line);
    if name.is_empty() {
        return Err(err(line, BvhErrorKind::Expected { expected: "a joint name", found: "nothing".into() }));
    }
    if name.chars().any(is_hidden) {
        return Err(err(line, BvhErrorKind::ControlInName(shorten(&name))));
    }
    if name.len() > MAX_NAME_BYTES {
        return Err(err(line, BvhErrorKind::NameTooLong(shorten(&name))));
    }
    if joints.len() == MAX_JOINTS {
        return Err(err(line, BvhErrorKind::TooManyJoints));
    }
    if !brace {
        h.keyword("{")?;
    }
    brace = true;
    let id = JointId(joints.len());
    joints.push(Joint { name, parent, offset: Vec3::ZERO, channels: Vec::new(), end_site: None });
    while brace {
        let t = h.peek().ok_or_else(|| err(h.last_line, BvhErrorKind::UnclosedBrace(line)))?;
        let word = t.text.to_ascii_lowercase();
        match word.as_str() {
            "offset" => {
                h.pos += 1;
                joints[id.0].offset = h.vec3()?;
            }
            "channels" => {
                h.pos += 1;
                let n_tok = h.next("a channel count")?;
                let n: usize = n_tok.text.parse().ok().filter(|n| *n <= 6).ok_or_else(|| {
                    err(
                        n_tok.line,
                        BvhErrorKind::Expected {
                            expected: "a channel count from 0 to 6",
                            found: format!("'{}'", shorten(n_tok.text)),
                        },
                    )
                })?;
                let mut channels = Vec::with_capacity(n);
                for _ in 0..n {
                    let c = h.next("a channel name")?;
                    channels.push(
                        Channel::from_bvh_name(c.text)
                            .ok_or_else(|| err(c.line, BvhErrorKind::UnknownChannel(shorten(c.text))))?,
                    );
                }
                joints[id.0].channels = channels;
            }
            "joint" => {
                h.pos += 1;
                parse_joint(h, t.line, Some(id), joints, depth + 1)?;
            }
            "end" => {
                h.pos += 1;
                h.keyword("Site")?;
                h.keyword("{")?;
                h.keyword("OFFSET")?;
                let end = h.vec3()?;
                let close = h.next("}")?;
                if close.text != "}" {
                    return Err(err(
                        close.line,
                        BvhErrorKind::Expected {
                            expected: "} after the End Site offset",
                            found: format!("'{}'", shorten(close.text)),
                        },
                    ));
                }
                joints[id.0].end_site = Some(end);
            }
            "}" => {
                h.pos += 1;
                brace = false;
            }
            "motion" => return Err(err(t.line, BvhErrorKind::UnclosedBrace(line))),
            _ => {
                return Err(err(
                    t.line,
                    BvhErrorKind::Expected {
                        expected: "OFFSET, CHANNELS, JOINT, End Site or }",
                        found: format!("'{}'", shorten(t.text)),
                    },
                ));
            }
        }
    }
    Ok(())
}

/// Where each joint's values sit on a frame line.
struct FramePlan {
    values_per_frame: usize,
    joints: Vec<JointPlan>,
}

struct JointPlan {
    /// (axis, value index) in file order.
    rotations: Vec<(Axis, usize)>,
    /// (slot, per-component value index, rest offset for the components without a channel).
    translation: Option<(usize, [Option<usize>; 3], Vec3)>,
}

impl FramePlan {
    fn new(skeleton: &Skeleton) -> FramePlan {
        let mut index = 0;
        let mut joints = Vec::with_capacity(skeleton.len());
        for (j, joint) in skeleton.joints().iter().enumerate() {
            let mut rotations = Vec::new();
            let mut comps = [None; 3];
            for c in &joint.channels {
                if c.is_rotation() {
                    rotations.push((c.axis(), index));
                } else {
                    comps[c.axis().index()] = Some(index);
                }
                index += 1;
            }
            let translation = skeleton.translation_slot(JointId(j)).map(|s| (s, comps, joint.offset));
            joints.push(JointPlan { rotations, translation });
        }
        FramePlan { values_per_frame: index, joints }
    }

    fn parse_line(
        &self,
        line: &str,
        line_no: usize,
        values: &mut Vec<f64>,
        rot: &mut [Quat],
        trans: &mut [Vec3],
    ) -> Result<(), BvhError> {
        values.clear();
        let bytes = line.as_bytes();
        let mut i = 0;
        let n = bytes.len();
        loop {
            while i < n && bytes[i].is_ascii_whitespace() {
                i += 1;
            }
            if i >= n {
                break;
            }
            match fast_float2::parse_partial::<f64, _>(&bytes[i..]) {
                Ok((v, used)) if used > 0 && (i + used == n || bytes[i + used].is_ascii_whitespace()) => {
                    if !v.is_finite() {
                        return Err(err(line_no, BvhErrorKind::NonFinite(token_at(line, i))));
                    }
                    values.push(v);
                    i += used;
                }
                _ => return Err(err(line_no, BvhErrorKind::BadNumber(token_at(line, i)))),
            }
        }
        if values.len() != self.values_per_frame {
            return Err(err(
                line_no,
                BvhErrorKind::WrongValueCount { expected: self.values_per_frame, got: values.len() },
            ));
        }
        for (j, plan) in self.joints.iter().enumerate() {
            let mut q = Quat::IDENTITY;
            for &(axis, k) in &plan.rotations {
                let mut degrees = values[k];
                if degrees.abs() > 720.0 {
                    if degrees.abs() > MAX_ABS_DEGREES {
                        return Err(err(line_no, BvhErrorKind::RotationOutOfRange(nth_token(line, k))));
                    }
                    // Whole turns taken off in double precision, so that the angle keeps its
                    // precision in single.
                    degrees %= 360.0;
                }
                let a = (degrees as f32).to_radians();
                q *= match axis {
                    Axis::X => Quat::from_rotation_x(a),
                    Axis::Y => Quat::from_rotation_y(a),
                    Axis::Z => Quat::from_rotation_z(a),
                };
            }
            rot[j] = q;
            if let Some((slot, comps, rest)) = plan.translation {
                for k in comps.into_iter().flatten() {
                    if values[k].abs() > MAX_ABS_POSITION {
                        return Err(err(line_no, BvhErrorKind::PositionOutOfRange(nth_token(line, k))));
                    }
                }
                let c = |axis: usize, rest: f32| comps[axis].map_or(rest, |k| values[k] as f32);
                trans[slot] = Vec3::new(c(0, rest.x), c(1, rest.y), c(2, rest.z));
            }
        }
        Ok(())
    }
}

/// The `k`-th (0-based) whitespace-separated word of a line, shortened for a message.
fn nth_token(line: &str, k: usize) -> String {
    shorten(line.split_ascii_whitespace().nth(k).unwrap_or_default())
}

fn token_at(line: &str, start: usize) -> String {
    let rest = &line[start..];
    let end = rest.find(|c: char| c.is_ascii_whitespace()).unwrap_or(rest.len());
    shorten(&rest[..end])
}

/// Writes a clip as BVH text: the skeleton with each joint's channels in their original order,
/// and each frame's Euler angles chosen continuous with the frame before (no +/-180 flips).
pub fn write_bvh(clip: &Clip) -> String {
    let mut out = Vec::with_capacity(clip.frame_count() * clip.skeleton().len() * 30 + 4096);
    write_bvh_to(clip, &mut out).expect("writing to memory does not fail");
    // Every byte written is ASCII or comes from the joint names, which are UTF-8.
    String::from_utf8(out).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

/// [`write_bvh`] into a writer, block by block: each joint's angles are found in order (the
/// joints in parallel), then the block's lines are formatted in parallel. Memory stays that of
/// one block, whatever the length of the clip.
pub fn write_bvh_to<W: std::io::Write>(clip: &dyn Frames, out: &mut W) -> std::io::Result<()> {
    const BLOCK: usize = 4096;
    const LINES: usize = 256;
    let skeleton = clip.skeleton();
    let mut header = String::from("HIERARCHY\n");
    write_joint(&mut header, skeleton, JointId(0), 0);
    let _ = writeln!(header, "MOTION\nFrames: {}\nFrame Time: {}", clip.frame_count(), clip.frame_time_secs());
    out.write_all(header.as_bytes())?;
    let joints = skeleton.len();
    let mut previous: Vec<Option<[f64; 3]>> = vec![None; joints];
    // Text buffers reused from block to block (fresh large buffers cost page faults).
    let mut texts: Vec<Vec<u8>> = vec![Vec::new(); BLOCK / LINES];
    let mut start = 0;
    while start < clip.frame_count() {
        let end = (start + BLOCK).min(clip.frame_count());
        let angles: Vec<Vec<[f64; 3]>> = (0..joints)
            .into_par_iter()
            .map(|j| {
                let id = JointId(j);
                if skeleton.rotation_axes(id).is_empty() {
                    return Vec::new();
                }
                let mut prev = previous[j];
                (start..end)
                    .map(|f| {
                        let a = euler_for(skeleton, id, clip.rotation(f, id), prev);
                        prev = Some(a);
                        a
                    })
                    .collect()
            })
            .collect();
        for (p, a) in previous.iter_mut().zip(&angles) {
            if let Some(last) = a.last() {
                *p = Some(*last);
            }
        }
        let used = (end - start).div_ceil(LINES);
        texts[..used].par_iter_mut().enumerate().for_each(|(i, text)| {
            text.clear();
            let mut last = LastText::default();
            for f in start + i * LINES..(start + (i + 1) * LINES).min(end) {
                write_frame(text, clip, &angles, f - start, f, &mut last);
            }
        });
        for t in &texts[..used] {
            out.write_all(t)?;
        }
        start = end;
    }
    Ok(())
}

/// The text of the last value written in each position channel of a frame line: a channel
/// that holds the same value frame after frame (the rest offset of files with six channels on
/// every joint) is formatted once.
#[derive(Default)]
struct LastText {
    values: Vec<(u32, usize, usize)>,
    text: Vec<u8>,
}

/// One frame line: `angles[joint][k]` are the joint's angles on this frame (radians).
fn write_frame(
    out: &mut Vec<u8>,
    clip: &dyn Frames,
    angles: &[Vec<[f64; 3]>],
    k: usize,
    frame: usize,
    last: &mut LastText,
) {
    let mut first = true;
    let mut slot = 0;
    for (j, joint) in clip.skeleton().joints().iter().enumerate() {
        let mut rot_index = 0;
        for c in &joint.channels {
            if !first {
                out.push(b' ');
            }
            first = false;
            if c.is_rotation() {
                push_fixed6(out, angles[j][k][rot_index].to_degrees());
                rot_index += 1;
            } else {
                let v = clip.translation(frame, JointId(j))[c.axis().index()];
                match last.values.get(slot) {
                    Some(&(bits, start, end)) if bits == v.to_bits() => out.extend_from_slice(&last.text[start..end]),
                    _ => {
                        let start = last.text.len();
                        push_shortest(&mut last.text, v);
                        let entry = (v.to_bits(), start, last.text.len());
                        out.extend_from_slice(&last.text[start..]);
                        if slot < last.values.len() {
                            last.values[slot] = entry;
                        } else {
                            last.values.push(entry);
                        }
                        if last.text.len() > 1 << 16 {
                            // Start again rather than grow: entries point into the text.
                            last.values.clear();
                            last.text.clear();
                        }
                    }
                }
                slot += 1;
            }
        }
    }
    out.push(b'\n');
}

/// `v` as `format!("{v}")` writes it (the shortest decimal that reads back as the same `f32`,
/// never in exponent form), at a fraction of its cost.
fn push_shortest(out: &mut Vec<u8>, v: f32) {
    let a = v.abs();
    if a != 0.0 && !(1e-5..1e15).contains(&a) {
        // Where ryu would use an exponent.
        let _ = std::io::Write::write_fmt(out, format_args!("{v}"));
        return;
    }
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(v);
    out.extend_from_slice(text.strip_suffix(".0").unwrap_or(text).as_bytes());
}

/// `v` with six decimals, as `format!("{v:.6}")` writes it (to within one in the last digit),
/// at a fraction of its cost.
fn push_fixed6(out: &mut Vec<u8>, v: f64) {
    let scaled = v * 1e6;
    if scaled.is_nan() || scaled.abs() >= 1e15 {
        let _ = std::io::Write::write_fmt(out, format_args!("{v:.6}"));
        return;
    }
    // Rounded half away from zero (a cast truncates toward zero; `round` is a library call).
    let n = if scaled >= 0.0 { (scaled + 0.5) as i64 } else { (scaled - 0.5) as i64 };
    if n < 0 {
        out.push(b'-');
    }
    // All the digits at once, the point put in before the last six.
    let mut buf = itoa::Buffer::new();
    let digits = buf.format(n.unsigned_abs()).as_bytes();
    if digits.len() > 6 {
        let (whole, frac) = digits.split_at(digits.len() - 6);
        out.extend_from_slice(whole);
        out.push(b'.');
        out.extend_from_slice(frac);
    } else {
        out.extend_from_slice(b"0.");
        out.extend(std::iter::repeat_n(b'0', 6 - digits.len()));
        out.extend_from_slice(digits);
    }
}

/// Angles (radians) for the joint's rotation channels, in their order; unused entries are 0.
fn euler_for(skeleton: &Skeleton, id: JointId, q: Quat, previous: Option<[f64; 3]>) -> [f64; 3] {
    let axes = skeleton.rotation_axes(id);
    match *axes {
        [a, b, c] => EulerOrder::new([a, b, c]).map_or([0.0; 3], |o| o.from_quat(q, previous)),
        [a, b] => {
            let c = Axis::from_index(3 - a.index() - b.index());
            EulerOrder::new([a, b, c]).map_or([0.0; 3], |o| {
                let v = o.from_quat(q, previous.map(|p| [p[0], p[1], 0.0]));
                [v[0], v[1], 0.0]
            })
        }
        [a] => {
            let axis = a.unit().as_vec3();
            let twist = 2.0 * (q.xyz().dot(axis) as f64).atan2(q.w as f64);
            let prev = previous.map_or(0.0, |p| p[0]);
            let tau = std::f64::consts::TAU;
            [twist + tau * ((prev - twist) / tau).round(), 0.0, 0.0]
        }
        _ => [0.0; 3],
    }
}

fn write_joint(out: &mut String, skeleton: &Skeleton, id: JointId, depth: usize) {
    let joint = skeleton.joint(id);
    let indent = "\t".repeat(depth);
    let kind = if depth == 0 { "ROOT" } else { "JOINT" };
    let o = joint.offset;
    let _ = writeln!(out, "{indent}{kind} {}\n{indent}{{\n{indent}\tOFFSET {} {} {}", joint.name, o.x, o.y, o.z);
    let names: Vec<&str> = joint.channels.iter().map(|c| c.bvh_name()).collect();
    let _ = writeln!(out, "{indent}\tCHANNELS {} {}", names.len(), names.join(" "));
    for &child in skeleton.children(id) {
        write_joint(out, skeleton, child, depth + 1);
    }
    if let Some(e) = joint.end_site {
        let _ =
            writeln!(out, "{indent}\tEnd Site\n{indent}\t{{\n{indent}\t\tOFFSET {} {} {}\n{indent}\t}}", e.x, e.y, e.z);
    }
    let _ = writeln!(out, "{indent}}}");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_number_formatting_matches_std() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f32::from_bits(x as u32);
            if !v.is_finite() {
                continue;
            }
            let mut ours = Vec::new();
            push_shortest(&mut ours, v);
            let ours = String::from_utf8(ours).unwrap();
            // Both are shortest round trips; on a tie they may pick different last digits.
            assert_eq!(ours.parse::<f32>().unwrap(), v, "{ours} for {v}");
            assert!(ours.len() <= format!("{v}").len(), "{ours} longer than {v}");
            let d = ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 7.2e6;
            let mut fixed = Vec::new();
            push_fixed6(&mut fixed, d);
            let fixed: f64 = String::from_utf8(fixed).unwrap().parse().unwrap();
            let std: f64 = format!("{d:.6}").parse().unwrap();
            assert!((fixed - std).abs() <= 1.01e-6, "{fixed} against {std}");
        }
        for (v, text) in [
            (0.0, "0.000000"),
            (0.5, "0.500000"),
            (-0.000123, "-0.000123"),
            (12.345678, "12.345678"),
            (-1.0, "-1.000000"),
            (123456.0000004, "123456.000000"),
        ] {
            let mut fixed = Vec::new();
            push_fixed6(&mut fixed, v);
            assert_eq!(String::from_utf8(fixed).unwrap(), text);
        }
    }

    #[test]
    fn constant_channels_are_written_like_changing_ones() {
        // Six channels on every joint, offsets constant: the cached text is the same text.
        let text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nJOINT B\n{\nOFFSET 0 1 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n}\n}\nMOTION\nFrames: 3\nFrame Time: 0.1\n1 2 3 0 0 0 0.5 1.25 -7 10 0 0\n1.5 2 3 0 0 0 0.5 1.25 -7 20 0 0\n1 2 3 0 0 0 0.5 1.25 -7 30 0 0\n";
        let written = write_bvh(&read_bvh(text.as_bytes()).unwrap().clip);
        let frames: Vec<&str> = written.lines().skip_while(|l| !l.starts_with("Frame Time")).skip(1).collect();
        assert_eq!(frames.len(), 3);
        for (f, expected_x) in frames.iter().zip(["1", "1.5", "1"]) {
            let v: Vec<&str> = f.split(' ').collect();
            assert_eq!((v[0], v[6], v[7], v[8]), (expected_x, "0.5", "1.25", "-7"), "{f}");
        }
    }

    #[test]
    fn joint_names_are_read_up_to_the_limit_and_refused_beyond_it() {
        let file = |name: &str| {
            format!(
                "HIERARCHY\nROOT A\n{{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nJOINT {name}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}}\n}}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0\n"
            )
        };
        let longest = "n".repeat(MAX_NAME_BYTES);
        let clip = read_bvh(file(&longest).as_bytes()).unwrap().clip;
        assert_eq!(clip.skeleton().joints()[1].name, longest);
        let e = read_bvh(file(&"n".repeat(MAX_NAME_BYTES + 1)).as_bytes()).unwrap_err();
        assert_eq!(e.line, 6, "{e}");
        assert!(matches!(e.kind, BvhErrorKind::NameTooLong(_)), "{e}");
        assert!(e.to_string().contains("longer than 1024 bytes"), "{e}");
    }
}
