//! Runs the cyclification core off the UI thread. Requests carry a revision; the worker always
//! takes the newest request waiting and drops the older ones, and the UI shows a result only
//! for the revision it asked for last, replacing the previous result whole.
//!
//! Each request is answered in two steps: first the method the user sees (the one chosen, or
//! the one `auto` picked last time), so an edit shows at once; then, unless a newer request
//! came in meanwhile, every method, for the comparison table and `auto`'s own choice. The
//! clip's rig and detected events are kept between requests for the same clip.

use crate::cyclify::{Cyclifier, CyclifyOptions, CyclifyReport, Method, Rig, RootMode, stream};
use crate::events::{Contacts, EventOptions, KeyEvent, detect_contacts, foot_distance};
use crate::kinematics::{ModelPoses, forward_kinematics};
use crate::model::Clip;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

/// One request: the clip (shared), its events and the options.
#[derive(Clone)]
pub struct Job {
    pub revision: u64,
    pub clip: Arc<Clip>,
    /// `None`: detect them.
    pub events: Option<Vec<KeyEvent>>,
    pub options: CyclifyOptions,
    pub root_mode: RootMode,
    /// How many loops to play in a row.
    pub repeats: usize,
    /// With `auto`: the method it picked last time, run first so the result shows at once.
    pub hint: Option<Method>,
}

/// What the UI shows for one revision.
pub struct Outcome {
    pub revision: u64,
    pub result: Result<Computed, String>,
}

/// A finished computation with everything the viewport and plots need.
pub struct Computed {
    pub report: CyclifyReport,
    pub rig: Rig,
    /// The raw cut and the result, each played `repeats` times with the root carried on.
    pub original_stream: Clip,
    pub corrected_stream: Clip,
    pub original_poses: ModelPoses,
    pub corrected_poses: ModelPoses,
    pub original_contacts: Contacts,
    pub corrected_contacts: Contacts,
    /// The times of the clip the loop was cut from (the doubled clip when it was wrapped).
    pub wrapped: bool,
    /// False while only the shown method has been run (the comparison methods follow).
    pub complete: bool,
    /// The root mode the streams were made with.
    pub root_mode: RootMode,
    /// Auto's choice and its reason, once every method has run (with a method chosen by hand
    /// the report's reason says so, and this says what auto would keep).
    pub auto_choice: Option<(Method, String)>,
    /// The corrected loop's foot distance per frame (the clip's units), low-passed as the
    /// take's curve is (the loop played cyclically), so that the plot compares like with like.
    pub corrected_distance: Vec<f32>,
    pub seconds: f64,
}

pub struct Worker {
    requests: Sender<Job>,
    pub results: Receiver<Outcome>,
}

impl Worker {
    /// Starts the worker thread; `wake` is called when a result is ready (to repaint).
    pub fn start(wake: impl Fn() + Send + 'static) -> Worker {
        let (requests, jobs) = channel::<Job>();
        let (done, results) = channel();
        std::thread::Builder::new()
            .name("cyclify-core".into())
            .spawn(move || {
                let mut cache = Cache::default();
                let mut next: Option<Job> = None;
                loop {
                    let mut job = match next.take() {
                        Some(j) => j,
                        None => match jobs.recv() {
                            Ok(j) => j,
                            Err(_) => break,
                        },
                    };
                    // Latest wins: skip everything but the newest waiting request.
                    while let Ok(newer) = jobs.try_recv() {
                        job = newer;
                    }
                    let first = compute_shown(&mut cache, &job);
                    let finished = first.as_ref().is_ok_and(|c| c.complete) || first.is_err();
                    if done.send(Outcome { revision: job.revision, result: first }).is_err() {
                        break;
                    }
                    wake();
                    if finished {
                        continue;
                    }
                    if let Ok(newer) = jobs.try_recv() {
                        next = Some(newer);
                        continue;
                    }
                    let all = compute_all(&mut cache, &job);
                    if done.send(Outcome { revision: job.revision, result: all }).is_err() {
                        break;
                    }
                    wake();
                }
            })
            .map(|_| ())
            .unwrap_or_else(|e| eprintln!("warning: the background worker could not start: {e}"));
        Worker { requests, results }
    }

    pub fn request(&self, job: Job) {
        let _ = self.requests.send(job);
    }
}

/// The rig and detected events of the last clip, kept while requests are for the same clip.
#[derive(Default)]
pub struct Cache {
    clip: Option<Arc<Clip>>,
    /// The event joints the detected events were found with.
    feet: crate::kinematics::FootChoice,
    detected: Option<Cyclifier>,
    detected_events: Vec<KeyEvent>,
    detected_gait: bool,
    /// For edited events of a clip taken as a loop (they refer to the clip itself, not to
    /// the doubled one).
    edited: Option<Cyclifier>,
}

impl Cache {
    /// The cyclifier for the job's clip and events.
    fn cyclifier(&mut self, job: &Job) -> Result<&Cyclifier, String> {
        let options = &job.options.events;
        if !self.clip.as_ref().is_some_and(|c| Arc::ptr_eq(c, &job.clip))
            || self.detected.is_none()
            || self.feet != options.feet
        {
            self.detected = None;
            let c = Cyclifier::new(&job.clip, options, None).map_err(|e| e.to_string())?;
            self.feet = options.feet.clone();
            self.detected_events = c.events.clone();
            self.detected_gait = c.is_gait;
            self.detected = Some(c);
            self.clip = Some(job.clip.clone());
        }
        let c = self.detected.as_mut().expect("just made");
        match &job.events {
            None => {
                c.events.clone_from(&self.detected_events);
                c.is_gait = self.detected_gait;
            }
            Some(events) if c.wrapped => {
                // Edited events of a clip taken as a loop: they refer to the clip itself.
                let fresh = Cyclifier::new(&job.clip, options, Some(events.clone())).map_err(|e| e.to_string())?;
                return Ok(self.edited.insert(fresh));
            }
            Some(events) => {
                c.events.clone_from(events);
                c.is_gait = events.iter().any(|e| e.kind == crate::events::EventKind::Strike);
            }
        }
        Ok(c)
    }
}

/// The method to run first: the one chosen, or `auto`'s last pick.
fn shown_method(job: &Job) -> Option<Method> {
    match job.options.method {
        Method::Auto => job.hint,
        m => Some(m),
    }
}

/// The shown method only (complete at once when that is all there is to run: `auto` without a
/// hint runs everything here).
pub fn compute_shown(cache: &mut Cache, job: &Job) -> Result<Computed, String> {
    match shown_method(job) {
        Some(m) => {
            let options = CyclifyOptions { method: m, ..job.options.clone() };
            finish(cache, job, &options, false)
        }
        None => compute_all(cache, job),
    }
}

/// Every method; the result is the chosen one (or `auto`'s pick).
pub fn compute_all(cache: &mut Cache, job: &Job) -> Result<Computed, String> {
    let options = CyclifyOptions { method: Method::Auto, ..job.options.clone() };
    finish(cache, job, &options, true)
}

fn finish(cache: &mut Cache, job: &Job, options: &CyclifyOptions, all: bool) -> Result<Computed, String> {
    let start = std::time::Instant::now();
    let c = cache.cyclifier(job)?;
    let mut report = c.run(options).map_err(|e| e.to_string())?;
    let auto_choice = all.then(|| (report.method, report.reason.clone()));
    if job.options.method != Method::Auto {
        report.reason = format!("{} chosen by hand", job.options.method.name());
    }
    if all && job.options.method != Method::Auto {
        // Every method ran for the table; the result stays the one the user chose.
        let chosen = report.results.iter().find(|r| r.method == job.options.method);
        match chosen.map(|r| &r.outcome) {
            Some(Ok((piece, figures))) => {
                report.method = job.options.method;
                report.result = piece.clone();
                report.after = figures.clone();
            }
            Some(Err(e)) => return Err(format!("the {} method: {e}", job.options.method.name())),
            None => return Err(format!("the {} method did not run", job.options.method.name())),
        }
    }
    // Root motion moves the body as travelling does (its root joint is for export only).
    let view_mode = if job.root_mode == RootMode::Motion { RootMode::Travel } else { job.root_mode };
    let original_stream = stream(&c.rig, &report.raw, job.repeats, view_mode).map_err(|e| e.to_string())?;
    let corrected_stream = stream(&c.rig, &report.result, job.repeats, view_mode).map_err(|e| e.to_string())?;
    let original_poses = forward_kinematics(&original_stream);
    let corrected_poses = forward_kinematics(&corrected_stream);
    let dt = original_stream.frame_time_secs();
    let original_contacts = detect_contacts(&original_poses, &c.rig.body, dt);
    let corrected_contacts = detect_contacts(&corrected_poses, &c.rig.body, dt);
    let corrected_distance =
        cyclic_foot_distance(&corrected_poses, report.result.clip.frame_count(), &c.rig.body, &job.options.events, dt);
    Ok(Computed {
        auto_choice,
        corrected_distance,
        original_contacts,
        corrected_contacts,
        report,
        rig: c.rig.clone(),
        original_stream,
        corrected_stream,
        original_poses,
        corrected_poses,
        wrapped: c.wrapped,
        complete: all || job.options.method == Method::Auto && job.hint.is_none(),
        root_mode: job.root_mode,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The foot distance of the first `frames` frames of `poses` (one loop), low-passed as key
/// events low-pass the take's, the loop played three times so that the filter runs across the
/// seam as it does when the loop plays.
pub fn cyclic_foot_distance(
    poses: &ModelPoses,
    frames: usize,
    body: &crate::kinematics::Body,
    options: &EventOptions,
    dt: f64,
) -> Vec<f32> {
    let all = foot_distance(poses, body, options.distance);
    let one = &all[..frames.min(all.len())];
    let three: Vec<f32> = one.iter().chain(one).chain(one).copied().collect();
    let smooth = crate::math::gaussian_smooth(&three, (options.smoothing_secs as f64 / dt) as f32);
    smooth[one.len()..2 * one.len()].to_vec()
}

/// Both steps at once, in place (what the UI tests and benchmarks use).
pub fn compute(job: &Job) -> Result<Computed, String> {
    compute_all(&mut Cache::default(), job)
}
