//! A run's candidate simulated again from the very start, recorded step by step.

use crate::backend::{Backend, BackendError, TracedRollout};
use crate::sim::Trajectory;
use crate::task::problem::Problem;
use crate::task::rollout::RolloutSummary;
use crate::task::success::{BalanceOutcome, SuccessReport, balance, judge};

/// A candidate simulated again from the very start: prelude, policy, then the balancing hold.
pub struct Replay {
    pub trajectory: Trajectory,
    pub summary: RolloutSummary,
    pub balance: Option<BalanceOutcome>,
    pub report: SuccessReport,
}

/// Re-simulates `params`: the task's phases (as simulated once per run), the policy on `backend`,
/// then `balance_seconds` of the balancing controller (0 for none, on the CPU), recording
/// everything.
pub fn replay_params(
    backend: &mut dyn Backend,
    problem: &Problem,
    params: &[f64],
    balance_seconds: f64,
) -> Result<Replay, BackendError> {
    let mut trajectory = problem.prelude.clone();
    trajectory.foot_names = problem
        .system
        .model
        .foot_spheres()
        .iter()
        .map(|&s| problem.system.model.spheres[s].link.clone())
        .collect();
    let TracedRollout {
        summary,
        final_state,
        samples,
    } = backend.trajectory(problem, params)?;
    trajectory.samples.extend(samples);
    let balance_outcome = (balance_seconds > 0.0 && !summary.non_finite).then(|| {
        balance(
            problem,
            &final_state,
            balance_seconds,
            Some(&mut trajectory),
        )
    });
    let report = judge(problem, &summary, balance_outcome.as_ref());
    trajectory.finite = !summary.non_finite;
    Ok(Replay {
        trajectory,
        summary,
        balance: balance_outcome,
        report,
    })
}
