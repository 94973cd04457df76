//! Playback time and its two readings: seconds into the played loops (the corrected loop and
//! the raw cut, each played several times in a row) and the take's own time (frame and
//! seconds of the file), which the plot, the timeline and the view all show. Every key, the
//! timeline strip and the time field move within the same range ([`Timing::range`]).

use super::EditorApp;
use super::state::Document;
use super::worker::Computed;

/// What the playhead runs through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The loops played in a row (the corrected loop against the raw cut).
    Loops,
    /// The take itself (scrubbed outside the chosen cycle): the original as captured, the
    /// corrected loop shown where the playhead is inside the cycle.
    Take,
}

/// Playback state.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    pub playing: bool,
    pub speed: f32,
    /// Seconds into the played loops ([`Source::Loops`]) or into the take ([`Source::Take`]).
    pub t_secs: f64,
    pub repeats: usize,
    /// Play and scrub only the half second either side of the first wrap.
    pub seam_mode: bool,
    pub source: Source,
    /// The clock (egui seconds) at the last frame drawn while playing.
    last_tick: Option<f64>,
    /// Frames drawn per second while playing (smoothed), `None` until measured.
    pub drawn_fps: Option<f64>,
}

impl Default for Playback {
    fn default() -> Self {
        Playback {
            playing: true,
            speed: 1.0,
            t_secs: 0.0,
            repeats: 3,
            seam_mode: false,
            source: Source::Loops,
            last_tick: None,
            drawn_fps: None,
        }
    }
}

/// A pause longer than this between two drawn frames (a window hidden, a machine suspended)
/// is not played through.
pub const MAX_FRAME_GAP_SECS: f64 = 2.0;

impl Playback {
    /// Back to the start of the loops (a new clip).
    pub fn reset(&mut self) {
        self.t_secs = 0.0;
        self.source = Source::Loops;
        self.stop_clock();
    }

    /// The clock reading of a frame drawn while playing; returns the seconds since the last
    /// one (0 on the first), which playback advances by whatever the frame rate, and
    /// measures the rate drawn.
    pub fn tick(&mut self, now: f64) -> f64 {
        let dt = self.last_tick.map_or(0.0, |last| (now - last).max(0.0));
        self.last_tick = Some(now);
        if dt <= 0.0 || dt > MAX_FRAME_GAP_SECS {
            return 0.0;
        }
        let fps = 1.0 / dt;
        // Smoothed over about ten frames.
        self.drawn_fps = Some(self.drawn_fps.map_or(fps, |f| f + 0.15 * (fps - f)));
        dt
    }

    /// Playback stopped: the next frame played starts the clock again.
    pub fn stop_clock(&mut self) {
        self.last_tick = None;
        self.drawn_fps = None;
    }

    /// The rate drawn, when playing below `clip_fps` (frames of the clip are being dropped):
    /// what the transport shows.
    pub fn dropping_frames(&self, clip_fps: f64) -> Option<f64> {
        self.drawn_fps.filter(|f| self.playing && *f < 0.9 * clip_fps)
    }
}

/// Half the seam window, seconds.
pub const SEAM_HALF_SECS: f64 = 0.5;

/// The time facts of a result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    pub dt: f64,
    /// Frames of the corrected loop, and how many loops are played.
    pub loop_frames: usize,
    pub loops: usize,
    /// The chosen cycle in the take (seconds; in the doubled clip when it was wrapped).
    pub cycle: (f64, f64),
    pub take_frames: usize,
    pub wrapped: bool,
}

impl Timing {
    pub fn of(doc: &Document, c: &Computed) -> Timing {
        let loop_frames = c.report.result.clip.frame_count().max(1);
        Timing {
            dt: doc.clip.frame_time_secs(),
            loop_frames,
            loops: (c.corrected_stream.frame_count() / loop_frames).max(1),
            cycle: (c.report.cycle.start(), c.report.cycle.end()),
            take_frames: doc.clip.frame_count(),
            wrapped: c.wrapped,
        }
    }

    pub fn loop_secs(&self) -> f64 {
        self.loop_frames as f64 * self.dt
    }

    pub fn take_secs(&self) -> f64 {
        self.take_frames as f64 * self.dt
    }

    /// The first and last time the playhead may take: every key and field stays inside.
    pub fn range(&self, pb: &Playback) -> (f64, f64) {
        let last_loops = (self.loop_frames * self.loops).saturating_sub(1) as f64 * self.dt;
        match pb.source {
            Source::Take => (0.0, self.take_frames.saturating_sub(1) as f64 * self.dt),
            Source::Loops if pb.seam_mode => {
                // On whole frames, so that stepping from either end stays inside.
                let seam = self.loop_frames as f64;
                let half = (SEAM_HALF_SECS / self.dt).round();
                (((seam - half).max(0.0)) * self.dt, ((seam + half) * self.dt).min(last_loops))
            }
            Source::Loops => (0.0, last_loops),
        }
    }

    /// The take's own time at the playhead.
    pub fn take_time(&self, pb: &Playback) -> f64 {
        match pb.source {
            Source::Take => pb.t_secs,
            Source::Loops => {
                let k = (pb.t_secs / self.dt).rem_euclid(self.loop_frames as f64);
                let t = self.cycle.0 + k / self.loop_frames as f64 * (self.cycle.1 - self.cycle.0);
                if self.wrapped { t.rem_euclid(self.take_secs()) } else { t }
            }
        }
    }

    /// The take frame at the playhead.
    pub fn take_frame(&self, pb: &Playback) -> usize {
        ((self.take_time(pb) / self.dt).round() as usize).min(self.take_frames.saturating_sub(1))
    }

    /// The frame of the played loops at the playhead (as the view shows it), when playing
    /// the loops.
    pub fn loop_frame(&self, pb: &Playback) -> Option<usize> {
        let last = (self.loop_frames * self.loops).saturating_sub(1);
        (pb.source == Source::Loops).then(|| ((pb.t_secs / self.dt + 1e-6).floor().max(0.0) as usize).min(last))
    }

    /// Which loop the playhead is in (0-based), when playing the loops: the loop of the frame
    /// shown, never past the last one.
    pub fn loop_index(&self, pb: &Playback) -> Option<usize> {
        self.loop_frame(pb).map(|f| f / self.loop_frames)
    }

    /// The phase (0..1) within the chosen cycle of take time `t`, if it lies inside it.
    pub fn phase_of(&self, t: f64) -> Option<f64> {
        let len = self.cycle.1 - self.cycle.0;
        let candidates = if self.wrapped { vec![t, t + self.take_secs()] } else { vec![t] };
        candidates.into_iter().find(|x| *x >= self.cycle.0 && *x < self.cycle.1).map(|x| (x - self.cycle.0) / len)
    }

    fn wrap(&self, pb: &Playback, t: f64) -> f64 {
        let (lo, hi) = self.range(pb);
        let span = hi - lo + self.dt;
        if t > hi + 1e-9 || t < lo - 1e-9 { lo + (t - lo).rem_euclid(span.max(1e-6)) } else { t }
    }
}

/// The timing of what is shown, when something is.
pub fn timing(app: &EditorApp) -> Option<Timing> {
    Some(Timing::of(app.document.as_ref()?, app.computed.as_ref()?))
}

/// Keeps the playhead inside the range of what is shown (after a new result, whose loop may
/// be shorter than the last one's).
pub fn keep_in_range(app: &mut EditorApp) {
    let Some(tm) = timing(app) else { return };
    let pb = &mut app.playback;
    let (lo, hi) = tm.range(pb);
    if pb.t_secs > hi + 1e-9 || pb.t_secs < lo - 1e-9 {
        pb.t_secs = if pb.playing { tm.wrap(pb, pb.t_secs) } else { pb.t_secs.clamp(lo, hi) };
    }
}

/// Moves the playhead on by `dt` seconds, wrapping within the range.
pub fn advance(app: &mut EditorApp, dt: f64) {
    let Some(tm) = timing(app) else { return };
    let pb = &mut app.playback;
    pb.t_secs = tm.wrap(pb, pb.t_secs + dt);
}

/// `n` frames on (back when negative), wrapping within the range; stops playback.
pub fn step_frames(app: &mut EditorApp, n: i64) {
    let Some(tm) = timing(app) else { return };
    let pb = &mut app.playback;
    pb.playing = false;
    let t = ((pb.t_secs / tm.dt).round() + n as f64) * tm.dt;
    pb.t_secs = tm.wrap(pb, t);
}

/// To the first (`end` false) or last frame of the range; stops playback.
pub fn to_end(app: &mut EditorApp, end: bool) {
    let Some(tm) = timing(app) else { return };
    let pb = &mut app.playback;
    pb.playing = false;
    let (lo, hi) = tm.range(pb);
    pb.t_secs = if end { hi } else { lo };
}

/// Sets the playhead at take time `t` (a click in the plot, the frame field): inside the
/// chosen cycle it stays on the loops (in the same loop, or in seam mode the side of the
/// seam that is in the window); outside it the take is shown.
pub fn scrub_take(app: &mut EditorApp, t: f64) {
    let Some(tm) = timing(app) else { return };
    let pb = &mut app.playback;
    pb.playing = false;
    match tm.phase_of(t) {
        Some(phase) => {
            let within = phase * tm.loop_secs();
            if pb.seam_mode {
                pb.source = Source::Loops;
                let (lo, hi) = tm.range(pb);
                // The end of the first loop or the start of the second: whichever is nearer.
                let options = [within, within + tm.loop_secs()];
                let best = options
                    .iter()
                    .copied()
                    .min_by(|a, b| dist_to(*a, lo, hi).total_cmp(&dist_to(*b, lo, hi)))
                    .unwrap_or(within);
                pb.t_secs = best.clamp(lo, hi);
            } else {
                let loop_index = tm.loop_index(pb).unwrap_or(0).min(tm.loops - 1);
                pb.source = Source::Loops;
                pb.t_secs = loop_index as f64 * tm.loop_secs() + within;
            }
        }
        None => {
            pb.seam_mode = false;
            pb.source = Source::Take;
            let (lo, hi) = tm.range(pb);
            pb.t_secs = t.clamp(lo, hi);
        }
    }
}

fn dist_to(t: f64, lo: f64, hi: f64) -> f64 {
    if t < lo {
        lo - t
    } else if t > hi {
        t - hi
    } else {
        0.0
    }
}

/// Turns seam mode on or off; on, the playhead goes to the seam.
pub fn set_seam_mode(app: &mut EditorApp, on: bool) {
    app.playback.seam_mode = on;
    if on {
        app.playback.source = Source::Loops;
        if let Some(tm) = timing(app) {
            let (lo, hi) = tm.range(&app.playback);
            if app.playback.t_secs < lo || app.playback.t_secs > hi {
                app.playback.t_secs = lo;
            }
        }
    }
}

/// The frames the view shows, and what they are.
#[derive(Clone, Debug, PartialEq)]
pub struct Frames {
    /// True: `original` is a frame of the take (the document's poses); false: of the raw
    /// cut's stream.
    pub take: bool,
    pub original: usize,
    /// A frame of the corrected stream, when the playhead is on it.
    pub corrected: Option<usize>,
    pub label: String,
}

pub fn frames(doc: &Document, c: &Computed, pb: &Playback) -> Frames {
    let tm = Timing::of(doc, c);
    let take_frame = tm.take_frame(pb);
    let take_secs = tm.take_time(pb);
    match pb.source {
        Source::Take => {
            let corrected =
                tm.phase_of(take_secs).map(|p| ((p * tm.loop_frames as f64).floor() as usize).min(tm.loop_frames - 1));
            let label = format!("take frame {take_frame} ({take_secs:.2} s), {}", take_place(corrected.is_some()));
            Frames { take: true, original: take_frame.min(doc.poses.frame_count().saturating_sub(1)), corrected, label }
        }
        Source::Loops => {
            let shown = tm.loop_frame(pb).unwrap_or(0);
            let f = |n: usize| shown.min(n.saturating_sub(1));
            let fc = f(c.corrected_poses.frame_count());
            let label = format!(
                "loop {} of {}, frame {} of {}   (take frame {take_frame}, {take_secs:.2} s)",
                fc / tm.loop_frames + 1,
                tm.loops,
                fc % tm.loop_frames,
                tm.loop_frames,
            );
            Frames { take: false, original: f(c.original_poses.frame_count()), corrected: Some(fc), label }
        }
    }
}

/// Where in the take the playhead is, when it plays the take: the words the view and the
/// transport both use.
pub fn take_place(inside_cycle: bool) -> &'static str {
    if inside_cycle { "inside the chosen cycle" } else { "outside the chosen cycle" }
}
