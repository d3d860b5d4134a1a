//! The WGSL backend as a [`Backend`]: rollouts on the device, scored by the same
//! [`summarize`] as the CPU backend's.

use crate::backend::{Backend, BackendError, Evaluated, TracedRollout, WorldBatch};
use crate::gpu::GpuBackend;
use crate::gpu::layout::{GpuJob, same_kernel_inputs};
use crate::task::problem::Problem;
use crate::task::rollout::summarize;
use crate::task::system::System;

impl Backend for GpuBackend {
    fn name(&self) -> String {
        format!("gpu ({})", self.device_description())
    }

    fn trajectory_in(
        &mut self,
        problem: &Problem,
        world: &System,
        params: &[f64],
    ) -> Result<TracedRollout, BackendError> {
        let (r, samples) = GpuBackend::trajectory_in(self, &problem.system, world, params)?;
        Ok(TracedRollout {
            summary: summarize(problem, &r.running, &r.state),
            final_state: r.state,
            samples,
        })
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
        let mut out: Vec<Option<Evaluated>> = vec![None; batches.len()];
        let mut left: Vec<usize> = (0..batches.len()).collect();
        while let Some(&first) = left.first() {
            // One dispatch: the batches left that the same kernel inputs serve (one task's
            // stage), as many as the device takes at once.
            let system = &batches[first].problem.system;
            let mut together = vec![];
            let mut rollouts = 0;
            for &i in &left {
                let b = &batches[i];
                let n = b.candidates.len() * b.worlds.len();
                let fits =
                    together.is_empty() || self.check_population(system, rollouts + n).is_ok();
                if fits && same_kernel_inputs(system, &b.problem.system) {
                    together.push(i);
                    rollouts += n;
                }
            }
            left.retain(|i| !together.contains(i));
            let mut worlds = vec![];
            let mut candidates = vec![];
            let mut jobs = vec![];
            for &i in &together {
                let b = &batches[i];
                let (c0, w0) = (candidates.len(), worlds.len());
                jobs.extend(GpuJob::candidate_major(
                    b.candidates.len(),
                    b.worlds.len(),
                    c0,
                    w0,
                ));
                candidates.extend_from_slice(b.candidates);
                worlds.extend_from_slice(b.worlds);
            }
            let mut results = self
                .run_jobs(system, &worlds, &candidates, &jobs, system.steps)?
                .into_iter();
            for &i in &together {
                let b = &batches[i];
                let n = b.candidates.len() * b.worlds.len();
                out[i] = Some(
                    results
                        .by_ref()
                        .take(n)
                        .map(|r| (summarize(b.problem, &r.running, &r.state), r.state))
                        .collect(),
                );
            }
        }
        Ok(out
            .into_iter()
            .map(|r| r.expect("every batch evaluated"))
            .collect())
    }
}
