//! BVH (Biovision hierarchy) reading and writing.
//!
//! Reading accepts tabs, CRLF line ends, namespaced joint names, missing `End Site` blocks,
//! position channels on any joint and a different rotation order on every joint. Position
//! channels replace the joint's rest offset (the convention of files that put six channels on
//! every joint). Each frame is one line of numbers.

use crate::math::{Axis, EulerOrder};
use crate::model::{Channel, Clip, Joint, JointId, ModelError, Skeleton};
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
    #[error("{0}")]
    Model(ModelError),
}

const MAX_DEPTH: usize = 512;

fn err(line: usize, kind: BvhErrorKind) -> BvhError {
    BvhError { line, kind }
}

fn shorten(s: &str) -> String {
    let mut out: String = s.chars().take(32).collect();
    if s.chars().count() > 32 {
        out.push_str("...");
    }
    out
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

    fn number(&mut self, expected: &'static str) -> Result<f64, BvhError> {
        let t = self.next(expected)?;
        parse_number(t.text).map_err(|k| err(t.line, k))
    }

    fn vec3(&mut self) -> Result<Vec3, BvhError> {
        let x = self.number("an OFFSET value")?;
        let y = self.number("an OFFSET value")?;
        let z = self.number("an OFFSET value")?;
        Ok(Vec3::new(x as f32, y as f32, z as f32))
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
    let probe = &bytes[..bytes.len().min(4096)];
    if probe.contains(&0) {
        return Err(err(0, BvhErrorKind::Binary));
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count();
        err(line, BvhErrorKind::Binary)
    })?;

    // Tokenise the header up to and including the frame time; remember where the data starts.
    let mut tokens = Vec::new();
    let mut data_offset = text.len();
    let mut data_line = 0;
    let mut offset = 0;
    let mut seen_motion = false;
    let mut frame_time_line = None;
    for (i, raw) in text.split_inclusive('\n').enumerate() {
        let line = i + 1;
        offset += raw.len();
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
        if frame_time_line == Some(line) {
            data_offset = offset;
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
    if let Some(t) = h.peek() {
        return Err(err(
            t.line,
            BvhErrorKind::Expected { expected: "the end of the header line", found: format!("'{}'", shorten(t.text)) },
        ));
    }

    let skeleton = Arc::new(Skeleton::new(joints).map_err(|e| err(root.line, BvhErrorKind::Model(e)))?);
    let plan = FramePlan::new(&skeleton);

    // Frame lines: one per non-blank line after the header.
    let data = &text[data_offset.min(text.len())..];
    let lines: Vec<(usize, &str)> = data
        .split('\n')
        .enumerate()
        .map(|(i, l)| (data_line + 1 + i, l))
        .filter(|(_, l)| !l.trim_ascii().is_empty())
        .collect();
    if lines.is_empty() {
        return Err(err(data_line, BvhErrorKind::NoFrames));
    }
    let nj = skeleton.len();
    let nt = skeleton.translated_joints().len();
    // Frames are independent: parse chunks of lines in parallel, then join them in order.
    const CHUNK: usize = 64;
    let chunks = lines
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut rot = vec![Quat::IDENTITY; chunk.len() * nj];
            let mut trans = vec![Vec3::ZERO; chunk.len() * nt];
            let mut values = Vec::with_capacity(plan.values_per_frame);
            for (k, (line_no, line)) in chunk.iter().enumerate() {
                let tr = &mut trans[k * nt..(k + 1) * nt];
                plan.parse_line(line, *line_no, &mut values, &mut rot[k * nj..(k + 1) * nj], tr)?;
            }
            Ok((rot, trans))
        })
        .collect::<Result<Vec<_>, BvhError>>()?;
    let mut rotations = Vec::with_capacity(lines.len() * nj);
    let mut translations = Vec::with_capacity(lines.len() * nt);
    for (r, t) in chunks {
        rotations.extend_from_slice(&r);
        translations.extend_from_slice(&t);
    }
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
                let a = (values[k] as f32).to_radians();
                q *= match axis {
                    Axis::X => Quat::from_rotation_x(a),
                    Axis::Y => Quat::from_rotation_y(a),
                    Axis::Z => Quat::from_rotation_z(a),
                };
            }
            rot[j] = q;
            if let Some((slot, comps, rest)) = plan.translation {
                let c = |axis: usize, rest: f32| comps[axis].map_or(rest, |k| values[k] as f32);
                trans[slot] = Vec3::new(c(0, rest.x), c(1, rest.y), c(2, rest.z));
            }
        }
        Ok(())
    }
}

fn token_at(line: &str, start: usize) -> String {
    let rest = &line[start..];
    let end = rest.find(|c: char| c.is_ascii_whitespace()).unwrap_or(rest.len());
    shorten(&rest[..end])
}

/// Writes a clip as BVH text: the skeleton with each joint's channels in their original order,
/// and each frame's Euler angles chosen continuous with the frame before (no +/-180 flips).
pub fn write_bvh(clip: &Clip) -> String {
    let skeleton = clip.skeleton();
    let mut out = String::with_capacity(clip.frame_count() * skeleton.len() * 30 + 4096);
    out.push_str("HIERARCHY\n");
    write_joint(&mut out, skeleton, JointId(0), 0);
    let _ = writeln!(out, "MOTION\nFrames: {}\nFrame Time: {}", clip.frame_count(), clip.frame_time_secs());
    let mut previous: Vec<Option<[f64; 3]>> = vec![None; skeleton.len()];
    for f in 0..clip.frame_count() {
        let mut first = true;
        for (j, joint) in skeleton.joints().iter().enumerate() {
            let id = JointId(j);
            let angles = euler_for(skeleton, id, clip.rotation(f, id), previous[j]);
            previous[j] = Some(angles);
            let t = clip.translation(f, id);
            let mut rot_index = 0;
            for c in &joint.channels {
                if !first {
                    out.push(' ');
                }
                first = false;
                if c.is_rotation() {
                    let _ = write!(out, "{:.6}", angles[rot_index].to_degrees());
                    rot_index += 1;
                } else {
                    let _ = write!(out, "{}", t[c.axis().index()]);
                }
            }
        }
        out.push('\n');
    }
    out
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
