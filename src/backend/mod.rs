//! Backends evaluate a whole population of candidates into costs and summaries: [`cpu`] on every
//! core with rayon, [`gpu`] with the WGSL backend of `crate::gpu`. The arrow runs one way: this
//! module uses `gpu`, never the other way round.

pub mod cpu;
pub mod gpu;
pub mod lanes;

pub use crate::gpu::GpuBackend;
pub use cpu::CpuBackend;
pub use lanes::LaneWidth;

use crate::dynamics::State;
use crate::sim::{Sample, Trajectory};
use crate::task::problem::Problem;
use crate::task::rollout::{RolloutSummary, rollout_in};
use crate::task::system::System;

/// One candidate's rollout recorded step by step.
#[derive(Clone, Debug)]
pub struct TracedRollout {
    pub summary: RolloutSummary,
    pub final_state: State<f32>,
    /// One sample per control step of the policy.
    pub samples: Vec<Sample>,
}

/// Summaries and final states of one batch of rollouts, as [`Backend::evaluate_worlds`] returns
/// them.
pub type Evaluated = Vec<(RolloutSummary, State<f32>)>;

/// One run's evaluation among several evaluated together ([`Backend::evaluate_batches`]): what
/// [`Backend::evaluate_worlds`] takes.
#[derive(Clone, Copy)]
pub struct WorldBatch<'a> {
    pub problem: &'a Problem,
    pub worlds: &'a [System],
    pub candidates: &'a [Vec<f64>],
}

/// Errors of a backend.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    #[error("cannot start {threads} worker threads: {message}")]
    Threads { threads: usize, message: String },
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
    /// An evaluation shared with other runs failed (the message is the failure's).
    #[error("{0}")]
    Together(String),
}

/// Evaluates batches of parameter vectors for one problem.
pub trait Backend {
    /// Human-readable name and device, e.g. "cpu (2 threads)".
    fn name(&self) -> String;

    /// The CPU threads it simulates on (None: not a CPU backend).
    fn cpu_threads(&self) -> Option<usize> {
        None
    }

    /// The lanes each of its CPU threads steps together (None: not a CPU backend).
    fn cpu_lanes(&self) -> Option<LaneWidth> {
        None
    }
    /// Every candidate in every world (`problem.world(..)`, or `problem.system` itself), in one
    /// go: `candidates.len() x worlds.len()` summaries and final states, candidate-major (entry
    /// `c K + w` is candidate `c` in world `w`). A rollout that goes non-finite has an infinite
    /// cost.
    fn evaluate_worlds(
        &mut self,
        problem: &Problem,
        worlds: &[System],
        candidates: &[Vec<f64>],
    ) -> Result<Evaluated, BackendError>;

    /// Several runs' evaluations at once (independent CMA-ES runs whose generations are
    /// evaluated together): one result per batch, each what `evaluate_worlds` returns for it, bit
    /// for bit (a rollout's bits do not depend on the rollouts beside it). The default evaluates
    /// them one after another; the backends fill their lanes or their dispatch with all of them.
    fn evaluate_batches(&mut self, batches: &[WorldBatch]) -> Result<Vec<Evaluated>, BackendError> {
        batches
            .iter()
            .map(|b| self.evaluate_worlds(b.problem, b.worlds, b.candidates))
            .collect()
    }

    /// One summary and final state per candidate in the problem's own world, in order.
    fn evaluate_with_states(
        &mut self,
        problem: &Problem,
        candidates: &[Vec<f64>],
    ) -> Result<Vec<(RolloutSummary, State<f32>)>, BackendError> {
        self.evaluate_worlds(problem, std::slice::from_ref(&problem.system), candidates)
    }

    /// One summary per candidate, in order.
    fn evaluate(
        &mut self,
        problem: &Problem,
        candidates: &[Vec<f64>],
    ) -> Result<Vec<RolloutSummary>, BackendError> {
        Ok(self
            .evaluate_with_states(problem, candidates)?
            .into_iter()
            .map(|(summary, _)| summary)
            .collect())
    }

    /// One candidate's rollout from the problem's start, every control step recorded (for replay
    /// and the best trajectory). The default simulates it on the CPU.
    fn trajectory(
        &mut self,
        problem: &Problem,
        params: &[f64],
    ) -> Result<TracedRollout, BackendError> {
        self.trajectory_in(problem, &problem.system, params)
    }

    /// [`Backend::trajectory`] in one world of the problem. The default simulates it on the CPU.
    fn trajectory_in(
        &mut self,
        problem: &Problem,
        world: &System,
        params: &[f64],
    ) -> Result<TracedRollout, BackendError> {
        let mut t = Trajectory::default();
        let (summary, final_state) = rollout_in(problem, world, params, Some(&mut t));
        Ok(TracedRollout {
            summary,
            final_state,
            samples: t.samples,
        })
    }
}
