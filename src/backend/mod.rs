//! Backends evaluate a whole population of candidates into costs and summaries.

pub mod cpu;

pub use cpu::CpuBackend;

use crate::task::problem::Problem;
use crate::task::rollout::RolloutSummary;

/// Errors of a backend.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    #[error("cannot start {threads} worker threads: {message}")]
    Threads { threads: usize, message: String },
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
}

/// Evaluates batches of parameter vectors for one problem.
pub trait Backend {
    /// Human-readable name and device, e.g. "cpu (2 threads)".
    fn name(&self) -> String;
    /// One summary per candidate, in order. A rollout that goes non-finite has an infinite cost.
    fn evaluate(
        &mut self,
        problem: &Problem,
        candidates: &[Vec<f64>],
    ) -> Result<Vec<RolloutSummary>, BackendError>;
}
