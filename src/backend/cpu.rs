//! The CPU backend: one rollout per candidate, candidates spread over every core with rayon.
//! Each rollout is sequential and independent, so results do not depend on the thread count.

use rayon::prelude::*;

use crate::backend::{Backend, BackendError};
use crate::dynamics::State;
use crate::task::problem::Problem;
use crate::task::rollout::{RolloutSummary, rollout_in};
use crate::task::system::System;

pub struct CpuBackend {
    pool: rayon::ThreadPool,
}

impl CpuBackend {
    /// `threads = 0` uses every core.
    pub fn new(threads: usize) -> Result<Self, BackendError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| BackendError::Threads {
                threads,
                message: e.to_string(),
            })?;
        Ok(Self { pool })
    }
}

impl Backend for CpuBackend {
    fn name(&self) -> String {
        format!("cpu ({} threads)", self.pool.current_num_threads())
    }

    fn cpu_threads(&self) -> Option<usize> {
        Some(self.pool.current_num_threads())
    }

    fn evaluate_worlds(
        &mut self,
        problem: &Problem,
        worlds: &[System],
        candidates: &[Vec<f64>],
    ) -> Result<Vec<(RolloutSummary, State<f32>)>, BackendError> {
        let k = worlds.len();
        Ok(self.pool.install(|| {
            (0..candidates.len() * k)
                .into_par_iter()
                .map(|r| rollout_in(problem, &worlds[r % k], &candidates[r / k], None))
                .collect()
        }))
    }
}
