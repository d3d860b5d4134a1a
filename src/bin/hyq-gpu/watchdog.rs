//! A time-out on the GPU backend: a batch that a driver does not finish in time ends the process
//! with a message (exit 1) instead of hanging without a word. Some drivers (lavapipe) run the work
//! inside the submission, so no wait with a time-out could return; a thread watches instead. The
//! run directory keeps its last checkpoint, as after any kill.

use std::sync::mpsc;
use std::time::Duration;

use hyq_gpu::State;
use hyq_gpu::backend::{Backend, BackendError, TracedRollout};
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::RolloutSummary;
use hyq_gpu::task::system::System;

/// Seconds one batch may take: `HYQ_GPU_WAIT_TIMEOUT_S`, default 600.
pub fn timeout_seconds() -> u64 {
    std::env::var("HYQ_GPU_WAIT_TIMEOUT_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&s| s > 0)
        .unwrap_or(600)
}

/// A backend whose every call must finish within the time-out.
pub struct Watched {
    pub inner: Box<dyn Backend>,
    pub seconds: u64,
}

/// Ends the process unless dropped within `seconds`.
struct Armed(#[allow(dead_code)] mpsc::Sender<()>);

fn arm(seconds: u64, backend: String, what: String) -> Armed {
    let (tx, rx) = mpsc::channel::<()>();
    std::thread::spawn(move || {
        if let Err(mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(Duration::from_secs(seconds))
        {
            eprintln!(
                "error: the {backend} backend did not finish {what} within {seconds} s (a driver \
                 too slow for this batch, or stuck); the run directory keeps its last checkpoint \
                 (`optimize --resume DIR --backend cpu` continues it on the CPU): use --backend \
                 cpu, a smaller --pop, or raise HYQ_GPU_WAIT_TIMEOUT_S"
            );
            std::process::exit(1);
        }
    });
    Armed(tx)
}

impl Backend for Watched {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn cpu_threads(&self) -> Option<usize> {
        self.inner.cpu_threads()
    }

    fn cpu_lanes(&self) -> Option<hyq_gpu::backend::LaneWidth> {
        self.inner.cpu_lanes()
    }

    fn evaluate_worlds(
        &mut self,
        problem: &Problem,
        worlds: &[System],
        candidates: &[Vec<f64>],
    ) -> Result<Vec<(RolloutSummary, State<f32>)>, BackendError> {
        let what = format!("a batch of {} rollouts", candidates.len() * worlds.len());
        let _armed = arm(self.seconds, self.inner.name(), what);
        self.inner.evaluate_worlds(problem, worlds, candidates)
    }

    fn evaluate_batches(
        &mut self,
        batches: &[hyq_gpu::backend::WorldBatch],
    ) -> Result<Vec<hyq_gpu::backend::Evaluated>, BackendError> {
        let rollouts: usize = batches
            .iter()
            .map(|b| b.candidates.len() * b.worlds.len())
            .sum();
        let what = format!(
            "{} runs' batches of {rollouts} rollouts together",
            batches.len()
        );
        let _armed = arm(self.seconds, self.inner.name(), what);
        self.inner.evaluate_batches(batches)
    }

    fn trajectory_in(
        &mut self,
        problem: &Problem,
        world: &System,
        params: &[f64],
    ) -> Result<TracedRollout, BackendError> {
        let _armed = arm(self.seconds, self.inner.name(), "a traced rollout".into());
        self.inner.trajectory_in(problem, world, params)
    }
}
