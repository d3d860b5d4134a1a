//! A run's candidate simulated again from the very start, recorded step by step.

use crate::backend::{Backend, BackendError, TracedRollout};
use std::path::Path;

use crate::run::RunError;
use crate::run::files::{BestFile, Checkpoint, write_atomic};
use crate::sim::Trajectory;
use crate::task::problem::Problem;
use crate::task::robust::WorldParams;
use crate::task::rollout::RolloutSummary;
use crate::task::success::{BalanceOutcome, SuccessReport, balance, judge};
use crate::task::system::System;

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
    replay_in(
        backend,
        problem,
        &problem.system,
        problem.prelude.clone(),
        params,
        balance_seconds,
    )
}

/// [`replay_params`] in one drawn world: its phases simulated again, then the policy and the hold
/// in it.
pub fn replay_in_world(
    backend: &mut dyn Backend,
    problem: &Problem,
    world: &WorldParams,
    params: &[f64],
    balance_seconds: f64,
) -> Result<Replay, RunError> {
    let mut prelude = Trajectory {
        joint_names: problem.prelude.joint_names.clone(),
        foot_names: problem.prelude.foot_names.clone(),
        samples: vec![],
        finite: true,
    };
    let system = problem.world_recorded(world, Some(&mut prelude))?;
    Ok(replay_in(
        backend,
        problem,
        &system,
        prelude,
        params,
        balance_seconds,
    )?)
}

fn replay_in(
    backend: &mut dyn Backend,
    problem: &Problem,
    world: &System,
    prelude: Trajectory,
    params: &[f64],
    balance_seconds: f64,
) -> Result<Replay, BackendError> {
    let mut trajectory = prelude;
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
    } = backend.trajectory_in(problem, world, params)?;
    trajectory.samples.extend(samples);
    let balance_outcome = (balance_seconds > 0.0 && !summary.non_finite).then(|| {
        balance(
            problem,
            world,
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

/// Writes `best.json` and `best_trajectory.csv` for the chosen candidate; returns its report.
pub(crate) fn write_best(
    dir: &Path,
    problem: &Problem,
    ck: &Checkpoint,
    backend: &mut dyn Backend,
) -> Result<Option<SuccessReport>, RunError> {
    let Some(chosen) = &ck.chosen else {
        return Ok(None);
    };
    let replayed = replay_params(
        backend,
        problem,
        &chosen.params,
        problem.task.success.balance_seconds.unwrap_or(0.0),
    )?;
    let best = BestFile {
        task: problem.task.name.clone(),
        cost: chosen.cost,
        success: replayed.report.success,
        rollouts: chosen.rollouts,
        generation: chosen.generation,
        params: chosen.params.clone(),
        policy: problem.system.policy.clone(),
        map: problem.system.map.clone(),
        joint_names: problem.prelude.joint_names.clone(),
        joint_weights: problem.system.map.joint_weights(&chosen.params),
        kp: problem.task.policy.kp,
        kd: problem.task.policy.kd,
        dt: problem.system.cfg.dt as f64,
        summary: chosen.summary.clone(),
        stop_reason: ck.stop_reason.clone(),
        first_success_rollouts: ck.first_success_rollouts,
        success_rate: chosen.success_rate,
    };
    write_atomic(
        &dir.join("best.json"),
        serde_json::to_string_pretty(&best).unwrap().as_bytes(),
    )?;
    let path = dir.join("best_trajectory.csv");
    replayed
        .trajectory
        .write_csv(&path)
        .map_err(|source| RunError::Write { path, source })?;
    Ok(Some(replayed.report))
}
