//! The WGSL backend as a [`Backend`]: rollouts on the device, scored by the same
//! [`summarize`] as the CPU backend's.

use crate::backend::{Backend, BackendError, TracedRollout};
use crate::dynamics::State;
use crate::gpu::GpuBackend;
use crate::task::problem::Problem;
use crate::task::rollout::{RolloutSummary, summarize};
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
    ) -> Result<Vec<(RolloutSummary, State<f32>)>, BackendError> {
        let rollouts =
            self.run_worlds(&problem.system, worlds, candidates, problem.system.steps)?;
        Ok(rollouts
            .into_iter()
            .map(|r| (summarize(problem, &r.running, &r.state), r.state))
            .collect())
    }
}
