//! The CPU backend: rollouts (candidates in worlds) stepped in groups of lanes
//! (`crate::backend::lanes`), the groups spread over every core with rayon. Each rollout is sequential and independent, and a lane's
//! bits do not depend on its neighbours, so results depend neither on the thread count nor on
//! the lane width.

use rayon::prelude::*;

use crate::backend::lanes::LaneWidth;
use crate::backend::{Backend, BackendError};
use crate::dynamics::State;
use crate::task::lanes::LaneJob;
use crate::task::problem::Problem;
use crate::task::rollout::RolloutSummary;
use crate::task::system::System;

pub struct CpuBackend {
    pool: rayon::ThreadPool,
    lanes: LaneWidth,
}

impl CpuBackend {
    /// `threads = 0` uses every core; the widest lanes the processor has.
    pub fn new(threads: usize) -> Result<Self, BackendError> {
        Self::with_lanes(threads, LaneWidth::detect())
    }

    /// `threads = 0` uses every core.
    pub fn with_lanes(threads: usize, lanes: LaneWidth) -> Result<Self, BackendError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| BackendError::Threads {
                threads,
                message: e.to_string(),
            })?;
        Ok(Self { pool, lanes })
    }

    pub fn lanes(&self) -> LaneWidth {
        self.lanes
    }
}

impl Backend for CpuBackend {
    fn name(&self) -> String {
        format!(
            "cpu ({} threads, {} lanes)",
            self.pool.current_num_threads(),
            self.lanes
        )
    }

    fn cpu_threads(&self) -> Option<usize> {
        Some(self.pool.current_num_threads())
    }

    fn cpu_lanes(&self) -> Option<LaneWidth> {
        Some(self.lanes)
    }

    fn evaluate_worlds(
        &mut self,
        problem: &Problem,
        worlds: &[System],
        candidates: &[Vec<f64>],
    ) -> Result<Vec<(RolloutSummary, State<f32>)>, BackendError> {
        let k = worlds.len();
        // Rollout r is candidate r / K in world r % K (candidate-major, as returned); groups of
        // lanes take consecutive rollouts, worlds and candidates mixed.
        let groups = self.lanes.groups(candidates.len() * k);
        let results: Vec<Vec<_>> = self.pool.install(|| {
            groups
                .into_par_iter()
                .map(|(range, width)| {
                    let jobs: Vec<LaneJob> = range
                        .map(|r| (&worlds[r % k], candidates[r / k].as_slice()))
                        .collect();
                    width.rollouts(problem, &jobs)
                })
                .collect()
        });
        Ok(results.into_iter().flatten().collect())
    }
}
