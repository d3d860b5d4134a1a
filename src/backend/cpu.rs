//! The CPU backend: rollouts (candidates in worlds) stepped in groups of lanes
//! (`crate::backend::lanes`), the groups spread over every core with rayon. Each rollout is sequential and independent, and a lane's
//! bits do not depend on its neighbours, so results depend neither on the thread count nor on
//! the lane width.

use rayon::prelude::*;

use crate::backend::lanes::LaneWidth;
use crate::backend::{Backend, BackendError, Evaluated, WorldBatch};
use crate::task::lanes::LaneJob;
use crate::task::problem::Problem;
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
    ) -> Result<Evaluated, BackendError> {
        let batch = WorldBatch {
            problem,
            worlds,
            candidates,
        };
        Ok(self.evaluate_batches(&[batch])?.remove(0))
    }

    fn evaluate_batches(&mut self, batches: &[WorldBatch]) -> Result<Vec<Evaluated>, BackendError> {
        // Every batch's groups of lanes in one parallel pass (a group holds one problem's
        // rollouts), so that no batch waits for another's stragglers.
        let groups: Vec<_> = batches
            .iter()
            .enumerate()
            .flat_map(|(i, b)| {
                self.lanes
                    .groups(b.candidates.len() * b.worlds.len())
                    .into_iter()
                    .map(move |(range, width)| (i, range, width))
            })
            .collect();
        let results: Vec<(usize, Evaluated)> = self.pool.install(|| {
            groups
                .into_par_iter()
                .map(|(i, range, width)| {
                    let b = &batches[i];
                    (i, rollouts_of(b, range, width))
                })
                .collect()
        });
        let mut out: Vec<Evaluated> = vec![Vec::new(); batches.len()];
        for (i, r) in results {
            out[i].extend(r);
        }
        Ok(out)
    }
}

/// Rollouts `range` of a batch (candidate-major: rollout r is candidate r / K in world r % K),
/// stepped together in lanes of `width`.
fn rollouts_of(b: &WorldBatch, range: std::ops::Range<usize>, width: LaneWidth) -> Evaluated {
    let k = b.worlds.len();
    let jobs: Vec<LaneJob> = range
        .map(|r| (&b.worlds[r % k], b.candidates[r / k].as_slice()))
        .collect();
    width.rollouts(b.problem, &jobs)
}
