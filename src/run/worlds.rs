//! The worlds of a run: each generation's K randomised worlds and the validation worlds, built in
//! groups of lanes, and the success rates of candidates over them. The held-out worlds a finished
//! run's motion is judged on are `crate::run::robustness`'s.

use rayon::prelude::*;

use crate::backend::{Backend, LaneWidth};
use crate::dynamics::State;
use crate::run::files::RunError;
use crate::task::problem::Problem;
use crate::task::robust::{self, RobustSpec, WorldParams};
use crate::task::rollout::RolloutSummary;
use crate::task::success::{SuccessReport, judge, passes_before_balance};
use crate::task::system::System;

/// The worlds of generation `generation`: K drawn from the run's seed and the generation's epoch
/// (`robust.redraw_every` generations share one; the problem's own system when nothing is
/// randomised).
pub fn generation_worlds(
    problem: &Problem,
    robust: &RobustSpec,
    seed: u64,
    generation: usize,
    lanes: LaneWidth,
) -> Result<Vec<System>, RunError> {
    if !robust.randomises() {
        return Ok(vec![problem.system.clone()]);
    }
    let seed = robust::world_seed(seed, robust.world_epoch(generation));
    let m = &problem.system.model;
    let params = robust.draw_generation(seed, &problem.task.sim, m.nbody(), m.nq());
    build_worlds(problem, &params, lanes)
}

/// The seed of a run's validation worlds (apart from its generations' and its held-out ones).
pub fn validation_seed(run_seed: u64) -> u64 {
    robust::mix(run_seed ^ 0x0000_7A11_DA7E_0000, u64::MAX - 1)
}

/// The seed of a run's confirmation worlds (apart from its validation, generations' and held-out
/// ones).
pub fn confirmation_seed(run_seed: u64) -> u64 {
    robust::mix(run_seed ^ 0x0000_C0F1_A3ED_0000, u64::MAX - 2)
}

/// The seed of the worlds nominal stage `stage` is judged in before it hands over
/// (`handover_success`; apart from the next stage's own validation worlds).
pub fn handover_seed(run_seed: u64, stage: usize) -> u64 {
    robust::mix(run_seed ^ 0x0000_4A4D_0FE2_0000, stage as u64)
}

/// The run's validation or confirmation worlds (`search.validation_worlds`,
/// `search.confirmation_worlds`; none where nothing is randomised): `n` drawn once from `seed`
/// ([`validation_seed`], [`confirmation_seed`]), the same after a resume.
pub(crate) fn judging_worlds(
    problem: &Problem,
    robust: &RobustSpec,
    n: usize,
    seed: u64,
    lanes: LaneWidth,
) -> Result<Vec<System>, RunError> {
    if !robust.randomises() || n == 0 {
        return Ok(vec![]);
    }
    draw_worlds(problem, robust, seed, n, lanes)
}

/// The share of `worlds` in which `candidate` passes every check.
pub(crate) fn success_rate_in(
    problem: &Problem,
    backend: &mut dyn Backend,
    worlds: &[System],
    candidate: &[f64],
) -> Result<f64, RunError> {
    let (results, states): (Vec<_>, Vec<_>) = backend
        .evaluate_worlds(problem, worlds, &[candidate.to_vec()])?
        .into_iter()
        .unzip();
    Ok(success_rates(problem, worlds, &results, &states, world_lanes(backend))[0])
}

/// `n` worlds drawn from `ranges` with `seed`, built in parallel in groups of `lanes` (each
/// simulates its phases; every width gives the same worlds).
pub fn draw_worlds(
    problem: &Problem,
    ranges: &RobustSpec,
    seed: u64,
    n: usize,
    lanes: LaneWidth,
) -> Result<Vec<System>, RunError> {
    let params: Vec<WorldParams> = (0..n)
        .map(|w| problem.draw_world(ranges, seed, w))
        .collect();
    build_worlds(problem, &params, lanes)
}

/// [`Problem::world`] of each of `params`, in order: groups of `lanes` worlds (their phases
/// stepped together) on every core.
pub fn build_worlds(
    problem: &Problem,
    params: &[WorldParams],
    lanes: LaneWidth,
) -> Result<Vec<System>, RunError> {
    let built: Vec<Vec<_>> = lanes
        .groups(params.len())
        .into_par_iter()
        .map(|(range, width)| width.worlds(problem, &params[range]))
        .collect();
    built
        .into_iter()
        .flatten()
        .map(|w| w.map_err(RunError::from))
        .collect()
}

/// The lanes worlds are built in on the CPU: the CPU backend's (so `--backend cpu --lanes 1` is
/// scalar throughout), else the widest the processor has.
pub fn world_lanes(backend: &dyn Backend) -> LaneWidth {
    backend.cpu_lanes().unwrap_or_else(LaneWidth::detect)
}

/// The task's checks on each of `jobs` (a world, a rollout's summary in it and its final state):
/// the checks at T, then, where the task has a balance hold, the hold in the world after each
/// rollout whose checks at T pass, in groups of `lanes` on every core. The reports
/// [`crate::task::success::judge_with_balance`] gives one by one.
pub fn judge_all(
    problem: &Problem,
    jobs: &[(&System, &RolloutSummary, &State<f32>)],
    lanes: LaneWidth,
) -> Vec<SuccessReport> {
    let mut reports: Vec<SuccessReport> = jobs
        .par_iter()
        .map(|&(_, summary, _)| judge(problem, summary, None))
        .collect();
    let Some(seconds) = problem.task.success.balance_seconds else {
        return reports;
    };
    let held: Vec<usize> = (0..jobs.len())
        .filter(|&i| passes_before_balance(&reports[i]))
        .collect();
    let outcomes: Vec<Vec<_>> = hold_groups(held.len(), lanes)
        .into_par_iter()
        .map(|(range, width)| {
            let group: Vec<_> = held[range]
                .iter()
                .map(|&i| (jobs[i].0, jobs[i].2))
                .collect();
            width.balances(problem, &group, seconds)
        })
        .collect();
    for (&i, outcome) in held.iter().zip(outcomes.iter().flatten()) {
        reports[i] = judge(problem, jobs[i].1, Some(outcome));
    }
    reports
}

/// Groups of lanes for `n` balance holds: an even share for each core, each share in the groups
/// [`LaneWidth::groups`] gives (5 holds on 2 cores are two groups of 4 lanes side by side, not one
/// of 8 on one core while the other waits).
fn hold_groups(n: usize, lanes: LaneWidth) -> Vec<(std::ops::Range<usize>, LaneWidth)> {
    let share = n.div_ceil(rayon::current_num_threads().max(1)).max(1);
    (0..n)
        .step_by(share)
        .flat_map(|first| {
            lanes
                .groups(share.min(n - first))
                .into_iter()
                .map(move |(r, w)| (first + r.start..first + r.end, w))
        })
        .collect()
}

/// Each candidate's share of worlds in which every check holds ([`judge_all`]). `results` and
/// `final_states` are candidate-major over `worlds`.
pub fn success_rates(
    problem: &Problem,
    worlds: &[System],
    results: &[RolloutSummary],
    final_states: &[State<f32>],
    lanes: LaneWidth,
) -> Vec<f64> {
    let k = worlds.len();
    let jobs: Vec<_> = (0..results.len())
        .map(|r| (&worlds[r % k], &results[r], &final_states[r]))
        .collect();
    let passed: Vec<bool> = judge_all(problem, &jobs, lanes)
        .into_iter()
        .map(|r| r.success)
        .collect();
    passed
        .chunks(k)
        .map(|c| c.iter().filter(|&&p| p).count() as f64 / k as f64)
        .collect()
}
