//! The WGSL backend as a [`Backend`]: rollouts on the device, scored by the same
//! [`summarize`] as the CPU backend's.

use crate::backend::{Backend, BackendError, TracedRollout};
use crate::dynamics::State;
use crate::gpu::GpuBackend;
use crate::task::problem::Problem;
use crate::task::rollout::{RolloutSummary, summarize};

impl Backend for GpuBackend {
    fn name(&self) -> String {
        format!("gpu ({})", self.device_description())
    }

    fn trajectory(
        &mut self,
        problem: &Problem,
        params: &[f64],
    ) -> Result<TracedRollout, BackendError> {
        let (r, samples) = GpuBackend::trajectory(self, &problem.system, params)?;
        Ok(TracedRollout {
            summary: summarize(problem, &r.running, &r.state),
            final_state: r.state,
            samples,
        })
    }

    fn evaluate_with_states(
        &mut self,
        problem: &Problem,
        candidates: &[Vec<f64>],
    ) -> Result<Vec<(RolloutSummary, State<f32>)>, BackendError> {
        let rollouts = self.run(
            &problem.system,
            std::slice::from_ref(&problem.system.start),
            candidates,
            problem.system.steps,
        )?;
        Ok(rollouts
            .into_iter()
            .map(|r| (summarize(problem, &r.running, &r.state), r.state))
            .collect())
    }
}
