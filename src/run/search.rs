//! The search loop of a run: CMA-ES generations, IPOP restarts, the kept candidate, and the
//! stages of a staged task (`[[search.stages]]`), each one warm-started from the motion the
//! stage before it kept. Every generation ends in a checkpoint, and every change of stage is made
//! before that checkpoint is written, so a run killed anywhere resumes exactly.

use std::path::Path;
use std::time::Instant;

use crate::backend::Backend;
use crate::cmaes::{Cma, StopReason};
use crate::task::Task;
use crate::task::problem::Problem;
use crate::task::robust;

use crate::run::files::save_checkpoint;
use crate::run::replay::write_best;
use crate::run::robustness::write_holdout;
use crate::run::stage::{Stage, advance};
use crate::run::stats::{median, stalled};
use crate::run::worlds::{self, generation_worlds, success_rates};
use crate::run::{Checkpoint, Chosen, GenerationRow, OnGeneration, RunError, RunMeta, RunOutcome};

/// Runs the search from `ck` until the last stage ends, the goal is reached or `on_generation`
/// interrupts it; then writes the results.
pub(super) fn run_stages(
    dir: &Path,
    task: &Task,
    meta: &RunMeta,
    mut ck: Checkpoint,
    backend: &mut dyn Backend,
    on_generation: &mut OnGeneration,
) -> Result<RunOutcome, RunError> {
    let started = Instant::now();
    let wall0 = ck.wall_seconds;
    let (mut stage, mut cma) = Stage::enter(task, meta, &ck, backend)?;
    loop {
        let search = &stage.search;
        // A stall counts in the nominal world only: in randomised worlds a generation's best cost
        // is as much its worlds' luck as its candidates', and the lowest of them stops falling
        // while the search still gains (the rear's seeds 2 and 3 restarted robust stages on it).
        let stalled = search.restarts && stage.k == 1 && stalled(&cma, search.stall_rollouts);
        let reason = cma.stop();
        let budget_left = stage.spent(&ck, &cma) - ck.stage_rollouts_before < search.max_evals;
        let restart = budget_left
            && search.restarts
            && (stalled
                || stage.missed_handover(&ck)
                || matches!(reason, Some(ref r) if !matches!(r, StopReason::MaxEvals(_) | StopReason::TargetCost(_))));
        if restart {
            // IPOP: start again from the stage's start with a larger population (twice, by
            // default); a randomised stage from its kept motion, not to lose what it has gained.
            ck.evals_before += cma.evaluations;
            ck.restarts += 1;
            ck.population *= search.restart_population_factor;
            let seed = meta
                .seed
                .wrapping_add(1_000_003 * ck.restarts as u64)
                .wrapping_add(7_000_003 * ck.stage as u64);
            let kept = stage.kept(&ck).filter(|_| stage.k > 1);
            let x0 = if stage.uses_start_map(ck.restarts) {
                stage.problem.initial_start_params()
            } else if let Some(kept) = kept {
                kept.params.clone()
            } else {
                stage
                    .start
                    .clone()
                    .unwrap_or_else(|| stage.problem.initial_params())
            };
            cma = Cma::new(&x0, search.sigma0, ck.population, meta.active_cma, seed);
            stage.set_limits(&mut cma, &ck);
        } else if let Some(reason) = reason {
            let spent = stage.spent(&ck, &cma);
            let required = task
                .search
                .stages
                .get(ck.stage)
                .is_some_and(|s| s.require_goal);
            let reached = ck
                .rows
                .iter()
                .any(|r| r.stage == ck.stage && stage.gave_next(r));
            if task.stage_has_next(ck.stage) && spent < ck.max_evals {
                if required && !reached {
                    ck.stop_reason = Some(format!(
                        "stage {} of {} ended after {spent} rollouts without its goal, which the \
                         stages after it need (search.stages[{}].require_goal); try another --seed",
                        ck.stage + 1,
                        task.stage_count(),
                        ck.stage
                    ));
                    break;
                }
                // The stage's budget (or a CMA-ES criterion) ends it: the next one starts from
                // its kept motion; past the stages that only mend a miss where it reached its
                // goal and searched on (`--keep-going`).
                let goal = ck.rows.iter().any(|r| r.stage == ck.stage && r.success);
                let next = if goal {
                    task.stage_after_goal(ck.stage)
                } else {
                    Some(ck.stage + 1)
                };
                if let Some(next) = next {
                    ck.cma = cma.state();
                    let fallback = stage.problem.initial_params();
                    advance(task, meta, &mut ck, next, spent, &fallback);
                    save_checkpoint(dir, &ck)?;
                    (stage, cma) = Stage::enter(task, meta, &ck, backend)?;
                    continue;
                }
            }
            ck.stop_reason = Some(match reason {
                StopReason::MaxEvals(_) => format!("maxevals: {spent} rollouts"),
                other => other.to_string(),
            });
            break;
        }
        let (row, reached) = generation(&stage, meta, &mut ck, &mut cma, backend, wall0, started)?;
        let mut next_stage = None;
        if reached && meta.stop_on_success {
            // Past the stages that only mend a miss (`only_after_miss`).
            next_stage = task.stage_after_goal(ck.stage).filter(|_| stage.hands_over);
            if next_stage.is_none() {
                ck.stop_reason = Some(goal_reason(&stage, &row));
            }
        }
        ck.cma = cma.state();
        if let Some(next) = next_stage {
            // The stage's goal: the next stage starts from it, in this checkpoint.
            let fallback = stage.problem.initial_params();
            advance(task, meta, &mut ck, next, row.rollouts, &fallback);
        }
        save_checkpoint(dir, &ck)?;
        let go_on = on_generation(&row, &ck);
        if ck.stop_reason.is_some() {
            break;
        }
        if next_stage.is_some() {
            (stage, cma) = Stage::enter(task, meta, &ck, backend)?;
        }
        if !go_on {
            // Interrupted: the checkpoint stands, best.json shows the best so far.
            let report = write_best(dir, &stage.problem, &ck, backend)?;
            return Ok(RunOutcome {
                dir: dir.to_path_buf(),
                checkpoint: ck,
                report,
                robustness: None,
            });
        }
    }
    save_checkpoint(dir, &ck)?;
    let report = write_best(dir, &stage.problem, &ck, backend)?;
    let last = final_problem(task, &stage)?;
    let holdout_problem = last.as_ref().unwrap_or(&stage.problem);
    let robustness = write_holdout(dir, holdout_problem, meta, &ck, backend)?;
    Ok(RunOutcome {
        dir: dir.to_path_buf(),
        checkpoint: ck,
        report,
        robustness,
    })
}

/// The task's last stage, whose `[robust]` ranges judge the kept motion on held-out worlds also
/// where the run ended earlier (its goal in a stage before, or the budget in the nominal one).
pub(super) fn last_stage_task(task: &Task) -> Task {
    task.stage_task(task.stage_count() - 1, 0)
}

/// The last stage's problem where the run ended in another stage with other ranges (None: the
/// stage's own will do).
fn final_problem(task: &Task, stage: &Stage) -> Result<Option<Problem>, RunError> {
    let last = last_stage_task(task);
    if last.robust == stage.problem.task.robust {
        return Ok(None);
    }
    Ok(Some(Problem::new(&last)?))
}

/// Why the run stops at its goal, reached by `row`'s generation.
fn goal_reason(stage: &Stage, row: &GenerationRow) -> String {
    let total = row.rollouts;
    match (row.validation_rate, row.confirmation_rate) {
        (Some(v), Some(c)) => format!(
            "goal reached in {:.0}% of {} validation and {:.0}% of {} confirmation worlds after \
             {total} rollouts",
            v * 100.0,
            stage.validation.len(),
            c * 100.0,
            stage.confirmation.len()
        ),
        (Some(v), None) => format!(
            "goal reached in {:.0}% of {} validation worlds after {total} rollouts",
            v * 100.0,
            stage.validation.len()
        ),
        (None, _) if stage.k > 1 => format!(
            "goal reached in {:.0}% of {} worlds after {total} rollouts",
            row.success_rate * 100.0,
            stage.k
        ),
        (None, _) => format!("goal reached after {total} rollouts"),
    }
}

/// One generation: every candidate in the generation's worlds, CMA-ES told, the kept candidate
/// updated and the row recorded. Returns the row and whether the generation reached the goal.
fn generation(
    stage: &Stage,
    meta: &RunMeta,
    ck: &mut Checkpoint,
    cma: &mut Cma,
    backend: &mut dyn Backend,
    wall0: f64,
    started: Instant,
) -> Result<(GenerationRow, bool), RunError> {
    let (problem, robust, k) = (&stage.problem, &stage.robust, stage.k);
    let samples = cma.ask();
    // With `robust.keep_mean` the mean is judged beside the samples, last; CMA-ES is not told.
    let mut searched = samples.clone();
    if robust.keep_mean {
        searched.push(cma.mean.as_slice().to_vec());
    }
    // The first run may search a smaller map (`search.start_map`); candidates are evaluated,
    // kept and reported in the task's map.
    let candidates: Vec<Vec<f64>> = if stage.uses_start_map(ck.restarts) {
        searched
            .iter()
            .map(|x| problem.expand_start_params(x))
            .collect()
    } else {
        searched.clone()
    };
    // Every candidate in the generation's worlds (common random numbers).
    let worlds = generation_worlds(
        problem,
        robust,
        meta.seed,
        ck.rows.len(),
        worlds::world_lanes(backend),
    )?;
    debug_assert_eq!(worlds.len(), k);
    let (results, final_states): (Vec<_>, Vec<_>) = backend
        .evaluate_worlds(problem, &worlds, &candidates)?
        .into_iter()
        .unzip();
    let world_costs: Vec<Vec<f64>> = results
        .chunks(k)
        .map(|c| c.iter().map(|r| r.cost).collect())
        .collect();
    let rates = success_rates(
        problem,
        &worlds,
        &results,
        &final_states,
        worlds::world_lanes(backend),
    );
    // What CMA-ES ranks: the aggregate of the K costs, plus the penalty per share failed.
    let costs: Vec<f64> = world_costs
        .iter()
        .zip(&rates)
        .map(|(c, rate)| {
            robust::aggregate(c, robust.aggregate, robust.alpha)
                + robust.failure_penalty * (1.0 - rate)
        })
        .collect();
    let lambda = samples.len();
    cma.tell(&samples, &costs[..lambda]);
    let mut order: Vec<usize> = (0..lambda).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]));
    let pick = if robust.keep_mean {
        // The mean, whose rollouts count beside the samples'.
        stage.spend_extra(k, cma, ck);
        lambda
    } else {
        // The generation's pick: the highest success rate, then the lowest cost.
        *order
            .iter()
            .max_by(|&&a, &&b| {
                rates[a]
                    .total_cmp(&rates[b])
                    .then(costs[b].total_cmp(&costs[a]))
            })
            .expect("a non-empty generation")
    };
    // The pick in the validation worlds, where it may beat the kept candidate there.
    let kept_rate = stage.kept(ck).map_or(0.0, Chosen::rate_to_beat);
    let (validation, confirmation) = (&stage.validation, &stage.confirmation);
    let validation_rate =
        if !validation.is_empty() && rates[pick] >= 0.5 && rates[pick] >= kept_rate {
            let v = worlds::success_rate_in(problem, backend, validation, &candidates[pick])?;
            stage.spend_extra(validation.len(), cma, ck);
            Some(v)
        } else {
            None
        };
    // A pick that passes as many validation worlds as the kept one's rate, judged in the
    // confirmation worlds too: the kept one is the best of many judged in the validation worlds.
    let confirmation_rate = match validation_rate {
        Some(v) if !confirmation.is_empty() && v >= kept_rate => {
            let c = worlds::success_rate_in(problem, backend, confirmation, &candidates[pick])?;
            stage.spend_extra(confirmation.len(), cma, ck);
            Some(c)
        }
        _ => None,
    };
    let rate = if validation.is_empty() {
        Some(rates[pick])
    } else if confirmation.is_empty() {
        validation_rate
    } else {
        // The goal asks both shares.
        confirmation_rate
            .zip(validation_rate)
            .map(|(c, v)| c.min(v))
    };
    let reached = rate.is_some_and(|r| r > 0.0 && r >= stage.goal_share);
    let wall = wall0 + started.elapsed().as_secs_f64();
    let total = stage.spent(ck, cma);
    if reached && ck.first_success_rollouts.is_none() {
        ck.first_success_rollouts = Some(total);
        ck.first_success_seconds = Some(wall);
    }
    // Keep the highest success rate (in the validation worlds, where judged), then the
    // lowest cost.
    let candidate = Chosen {
        params: candidates[pick].clone(),
        cost: costs[pick],
        rollouts: total,
        generation: ck.rows.len() + 1,
        success: reached,
        success_rate: rates[pick],
        world_costs: world_costs[pick].clone(),
        summary: results[pick * k].clone(),
        validation_rate,
        confirmation_rate,
    };
    if stage.kept(ck).is_none_or(|c| candidate.beats(c)) {
        ck.chosen = Some(candidate);
    }
    // Costs of different stages are not alike: the best so far starts again with each stage.
    let best_so_far = ck
        .rows
        .last()
        .filter(|r| r.stage == ck.stage)
        .map_or(f64::INFINITY, |r| r.best_so_far)
        .min(cma.best_cost);
    let row = GenerationRow {
        generation: ck.rows.len() + 1,
        rollouts: total,
        best: costs[order[0]],
        median: median(&costs[..lambda]),
        best_so_far,
        sigma: cma.sigma,
        axis_ratio: cma.axis_ratio(),
        wall_seconds: wall,
        non_finite: results.iter().filter(|r| r.non_finite).count(),
        success: reached,
        success_rate: rates[pick],
        restart: ck.restarts,
        population: ck.population,
        validation_rate,
        stage: ck.stage,
        confirmation_rate,
    };
    ck.rows.push(row.clone());
    ck.wall_seconds = wall;
    Ok((row, reached))
}
