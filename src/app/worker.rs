//! Runs the cyclification core off the UI thread. Requests carry a revision; the worker always
//! takes the newest request waiting and drops the older ones, and the UI shows a result only
//! for the revision it asked for last, replacing the previous result whole.

use crate::cyclify::{Cyclifier, CyclifyReport, Rig, RootMode, stream};
use crate::events::{Contacts, detect_contacts};
use crate::events::{EventOptions, KeyEvent};
use crate::kinematics::{ModelPoses, forward_kinematics};
use crate::model::Clip;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

/// One request: the clip (shared), its events and the options.
pub struct Job {
    pub revision: u64,
    pub clip: Arc<Clip>,
    /// `None`: detect them.
    pub events: Option<Vec<KeyEvent>>,
    pub options: crate::cyclify::CyclifyOptions,
    pub root_mode: RootMode,
    /// How many loops to play in a row.
    pub repeats: usize,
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
                while let Ok(mut job) = jobs.recv() {
                    // Latest wins: skip everything but the newest waiting request.
                    while let Ok(newer) = jobs.try_recv() {
                        job = newer;
                    }
                    let outcome = Outcome { revision: job.revision, result: compute(&job) };
                    if done.send(outcome).is_err() {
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

/// The computation itself (also used directly by tests).
pub fn compute(job: &Job) -> Result<Computed, String> {
    let start = std::time::Instant::now();
    let c = Cyclifier::new(&job.clip, &EventOptions::default(), job.events.clone()).map_err(|e| e.to_string())?;
    let report = c.run(&job.options).map_err(|e| e.to_string())?;
    let original_stream = stream(&c.rig, &report.raw, job.repeats, job.root_mode).map_err(|e| e.to_string())?;
    let corrected_stream = stream(&c.rig, &report.result, job.repeats, job.root_mode).map_err(|e| e.to_string())?;
    let original_poses = forward_kinematics(&original_stream);
    let corrected_poses = forward_kinematics(&corrected_stream);
    let dt = original_stream.frame_time_secs();
    let original_contacts = detect_contacts(&original_poses, &c.rig.body, dt);
    let corrected_contacts = detect_contacts(&corrected_poses, &c.rig.body, dt);
    Ok(Computed {
        original_contacts,
        corrected_contacts,
        report,
        rig: c.rig,
        original_stream,
        corrected_stream,
        original_poses,
        corrected_poses,
        wrapped: c.wrapped,
        seconds: start.elapsed().as_secs_f64(),
    })
}
