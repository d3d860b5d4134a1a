//! A run directory: what `hyq-gpu optimize` writes, checkpoints after every generation, and how
//! `--resume`, `replay` and `export` read it back.
//!
//! Files (every one written to a temporary file and renamed, so none is ever half-written):
//! - `task.toml`: the resolved task (command-line overrides applied);
//! - `run.json`: seed, backend, stop-on-success;
//! - `generations.csv`: generation, rollouts, best, median, sigma, axis ratio, wall time, ...;
//! - `checkpoint.json`: the CMA-ES state and the run's bookkeeping after the last generation;
//! - `best.json`: the chosen candidate (the best successful one if any succeeded, else the
//!   lowest cost), with what is needed to replay it;
//! - `best_trajectory.csv`: that candidate's rollout, the phases before the policy included.

pub mod checks;
pub mod export;
pub mod files;
pub mod lock;
pub mod plan;
pub mod replace;
pub mod replay;
pub mod robustness;
mod stats;
pub mod worlds;

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::backend::Backend;
use crate::cmaes::Cma;
use crate::task::Task;
use crate::task::problem::Problem;
use crate::task::robust::{self, RobustSpec};
use crate::task::success::SuccessReport;

pub use checks::{check_best, check_checkpoint};
pub use files::{
    BestFile, Checkpoint, Chosen, GenerationRow, RunError, RunMeta, load_best, load_checkpoint,
    load_meta, load_run_task, parse_best, parse_checkpoint, write_atomic,
};
pub use lock::RunLock;
pub use replay::{Replay, replay_in_world, replay_params};
pub use robustness::{RobustnessReport, evaluate_robustness};
pub use worlds::{build_worlds, draw_worlds, generation_worlds, success_rates, world_lanes};

use replay::write_best;
use robustness::{holdout_ranges, write_holdout};
use stats::{median, stalled};

use files::{read_json, save_checkpoint};

/// Options of `optimize`.
#[derive(Clone, Debug)]
pub struct OptimizeOptions {
    pub task: Task,
    pub out: PathBuf,
    pub seed: u64,
    pub force: bool,
    pub stop_on_success: bool,
    pub active_cma: bool,
    /// Held-out worlds to judge the finished run's motion on (0: none; ignored by tasks without
    /// `[robust]` ranges).
    pub holdout: usize,
    /// A warm start: where CMA-ES starts and restarts, in the task's map (the start map is then
    /// skipped). None: the parameters that hold the initial pose.
    pub initial_params: Option<Vec<f64>>,
}

/// Reads `best.json` and checks it against the run's problem (parameter count, joint names).
pub fn load_best_checked(dir: &Path, problem: &Problem) -> Result<BestFile, RunError> {
    let best = load_best(dir)?;
    check_best(dir, &best, problem)?;
    Ok(best)
}

/// The files a run directory may hold (besides `plots/`): what `optimize` writes, and what
/// `replay`, `export` and `view` add. `--force` removes them all.
pub const RUN_FILES: [&str; 12] = [
    "checkpoint.json",
    "robot.urdf",
    "generations.csv",
    "best.json",
    "best_trajectory.csv",
    "run.json",
    "task.toml",
    "replay.csv",
    "references.csv",
    "references.json",
    "view.html",
    "robustness.json",
];

/// What a finished (or interrupted) run reports.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub dir: PathBuf,
    pub checkpoint: Checkpoint,
    pub report: Option<SuccessReport>,
    /// The held-out evaluation of the kept motion, when the run finished and has one.
    pub robustness: Option<RobustnessReport>,
}

/// Called after every generation (after its checkpoint is saved) with its row and the run's
/// state; returning false interrupts the run, which `resume` can continue.
pub type OnGeneration<'a> = dyn FnMut(&GenerationRow, &Checkpoint) -> bool + 'a;

/// Starts a new run in `opts.out`.
pub fn optimize(
    opts: &OptimizeOptions,
    backend: &mut dyn Backend,
    on_generation: &mut OnGeneration,
) -> Result<RunOutcome, RunError> {
    let dir = &opts.out;
    let non_empty = dir.exists()
        && std::fs::read_dir(dir)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .any(|e| e.file_name() != lock::LOCK_FILE)
            })
            .unwrap_or(true);
    if non_empty && !opts.force {
        return Err(RunError::Exists(dir.clone()));
    }
    std::fs::create_dir_all(dir).map_err(|source| RunError::Write {
        path: dir.clone(),
        source,
    })?;
    // The task and the robot's URDF are read before anything of an old run is touched (a task
    // may be that run's own, on its copy of the URDF).
    let problem = Problem::new(&opts.task)?;
    // The run keeps its own copy of the robot's URDF (the description is in task.toml), so it
    // replays, exports and resumes from anywhere, also after it is moved.
    let (stored, urdf) = files::self_contained(&opts.task)?;
    // One writer at a time; held until this run returns.
    let dir_lock = RunLock::acquire(dir)?;
    crate::durable::remove_stale_temporaries(dir);
    replace::remove_leftover(dir);
    // Over an existing run (--force), the new run is built beside it and swapped in once its
    // first checkpoint is on disk: until then the old run stays as it was.
    let staging = if non_empty {
        replace::check_only_run_files(dir)?;
        let staging = replace::Staging::create(dir)?;
        if staging.is_none() {
            // `--out .`, a symlink, an unwritable parent: replaced in place, as before.
            replace::clear_in_place(dir);
        }
        staging
    } else {
        None
    };
    let build_dir = staging.as_ref().map_or(dir.as_path(), |s| s.dir.as_path());
    let meta = RunMeta {
        seed: opts.seed,
        backend: backend.name(),
        stop_on_success: opts.stop_on_success,
        active_cma: opts.active_cma,
        task_dir: match &urdf {
            Some(_) => None,
            None => opts.task.base_dir.as_ref().map(|d| d.display().to_string()),
        },
        version: env!("CARGO_PKG_VERSION").to_string(),
        task_hash: Some(files::text_hash(&stored.to_toml())),
        holdout: opts.holdout,
        initial_params: opts.initial_params.clone(),
        urdf_hash: urdf.as_deref().map(files::text_hash),
    };
    if let Some(x) = &opts.initial_params
        && x.len() != problem.nparams()
    {
        return Err(RunError::Task(crate::task::TaskError::Invalid {
            task: opts.task.name.clone(),
            message: format!(
                "the warm start has {} parameters, the task's map {}",
                x.len(),
                problem.nparams()
            ),
        }));
    }
    if let Some(text) = &urdf {
        write_atomic(&build_dir.join(files::ROBOT_URDF), text.as_bytes())?;
    }
    write_atomic(&build_dir.join("task.toml"), stored.to_toml().as_bytes())?;
    write_atomic(
        &build_dir.join("run.json"),
        serde_json::to_string_pretty(&meta).unwrap().as_bytes(),
    )?;
    let checkpoint = initial_checkpoint(&opts.task, &problem, &meta);
    save_checkpoint(build_dir, &checkpoint)?;
    // Held until the run returns: `dir`'s lock, and after a swap the new run's own.
    let _locks = match staging {
        Some(s) => (dir_lock, s.swap_into(dir)?),
        None => (dir_lock, None),
    };
    run_loop(dir, &problem, &meta, checkpoint, backend, on_generation)
}

/// The checkpoint before the first generation: it follows from the task and the run's settings
/// alone, so a run killed before writing it resumes from the same one.
fn initial_checkpoint(task: &Task, problem: &Problem, meta: &RunMeta) -> Checkpoint {
    let s = &task.search;
    let x0 = meta
        .initial_params
        .clone()
        .unwrap_or_else(|| problem.initial_start_params());
    let cma = Cma::new(&x0, s.sigma0, s.population, meta.active_cma, meta.seed);
    Checkpoint {
        cma: cma.state(),
        population: s.population,
        max_evals: s.max_evals,
        rows: vec![],
        chosen: None,
        first_success_rollouts: None,
        first_success_seconds: None,
        wall_seconds: 0.0,
        stop_reason: None,
        restarts: 0,
        evals_before: 0,
        validation_rollouts: 0,
    }
}

/// Continues the run in `dir` from its last checkpoint.
pub fn resume(
    dir: &Path,
    backend: &mut dyn Backend,
    on_generation: &mut OnGeneration,
) -> Result<RunOutcome, RunError> {
    let task = load_run_task(dir)?;
    let _lock = RunLock::acquire(dir)?;
    // What a writer killed mid-write, or a killed --force, left behind.
    crate::durable::remove_stale_temporaries(dir);
    replace::remove_leftover(dir);
    let meta: RunMeta = read_json(dir, "run.json")?;
    // Killed after run.json but before the first checkpoint: the run starts from the beginning.
    let checkpoint = if dir.join("checkpoint.json").exists() {
        load_checkpoint(dir)?
    } else {
        initial_checkpoint(&task, &Problem::new(&task)?, &meta)
    };
    if let Some(reason) = &checkpoint.stop_reason {
        // The results derive from the checkpoint: a run killed (or out of disk) after its final
        // checkpoint but before them is completed here instead of being refused.
        let wants_holdout = holdout_ranges(&task, &meta).is_some();
        let complete = ["best.json", "best_trajectory.csv"]
            .iter()
            .all(|f| dir.join(f).is_file())
            && (!wants_holdout || dir.join("robustness.json").is_file());
        if complete || checkpoint.chosen.is_none() {
            return Err(RunError::Finished(dir.to_path_buf(), reason.clone()));
        }
        let problem = Problem::new(&task)?;
        let report = write_best(dir, &problem, &checkpoint, backend)?;
        let robustness = write_holdout(dir, &problem, &meta, &checkpoint, backend)?;
        return Ok(RunOutcome {
            dir: dir.to_path_buf(),
            checkpoint,
            report,
            robustness,
        });
    }
    let problem = Problem::new(&task)?;
    // The first CMA-ES run may search the start map's smaller space.
    let dims = match (&problem.start_map, checkpoint.restarts) {
        (Some(m), 0) if meta.initial_params.is_none() => m.nparams(),
        _ => problem.nparams(),
    };
    checks::check_checkpoint(dir, &checkpoint, dims, task.search.population)?;
    run_loop(dir, &problem, &meta, checkpoint, backend, on_generation)
}

fn run_loop(
    dir: &Path,
    problem: &Problem,
    meta: &RunMeta,
    mut ck: Checkpoint,
    backend: &mut dyn Backend,
    on_generation: &mut OnGeneration,
) -> Result<RunOutcome, RunError> {
    let search = problem.task.search.clone();
    let robust = problem
        .task
        .robust
        .clone()
        .unwrap_or_else(RobustSpec::nominal);
    // Rollouts per candidate evaluation: the budget (`max_evals`) and every count the run reports
    // are rollouts, CMA-ES counts candidates.
    let k = RobustSpec::worlds_per_candidate(Some(&robust));
    // The budget left to this CMA-ES run, in candidates (set again after every validation).
    let make_limits = |cma: &mut Cma, ck: &Checkpoint| {
        cma.stop_criteria.max_evals = ck
            .max_evals
            .saturating_sub(ck.evals_before * k + ck.validation_rollouts)
            / k;
        if let Some(t) = search.target_cost {
            cma.stop_criteria.target_cost = t;
        }
    };
    let validation = worlds::validation_worlds(
        problem,
        &robust,
        search.validation_worlds,
        meta.seed,
        worlds::world_lanes(backend),
    )?;
    let spent = |ck: &Checkpoint, cma: &Cma| {
        (ck.evals_before + cma.evaluations) * k + ck.validation_rollouts
    };
    let mut cma = Cma::from_state(&ck.cma, ck.population, meta.active_cma);
    make_limits(&mut cma, &ck);
    let started = Instant::now();
    let wall0 = ck.wall_seconds;
    loop {
        let stalled = search.restarts && stalled(&cma, search.stall_rollouts);
        let reason = cma.stop();
        let budget_left = spent(&ck, &cma) < ck.max_evals;
        let restart = budget_left
            && search.restarts
            && (stalled
                || matches!(reason, Some(ref r) if !matches!(r, crate::cmaes::StopReason::MaxEvals(_) | crate::cmaes::StopReason::TargetCost(_))));
        if restart {
            // IPOP: start again from the initial pose (or the warm start) with twice the population.
            ck.evals_before += cma.evaluations;
            ck.restarts += 1;
            ck.population *= 2;
            let seed = meta.seed.wrapping_add(1_000_003 * ck.restarts as u64);
            let x0 = meta
                .initial_params
                .clone()
                .unwrap_or_else(|| problem.initial_params());
            cma = Cma::new(&x0, search.sigma0, ck.population, meta.active_cma, seed);
            make_limits(&mut cma, &ck);
        } else if let Some(reason) = reason {
            ck.stop_reason = Some(match reason {
                crate::cmaes::StopReason::MaxEvals(_) => {
                    format!("maxevals: {} rollouts", spent(&ck, &cma))
                }
                other => other.to_string(),
            });
            break;
        }
        let searched = cma.ask();
        // The first run may search a smaller map (`search.start_map`); candidates are evaluated,
        // kept and reported in the task's map.
        let candidates: Vec<Vec<f64>> = if ck.restarts == 0 && meta.initial_params.is_none() {
            searched
                .iter()
                .map(|x| problem.expand_start_params(x))
                .collect()
        } else {
            searched.clone()
        };
        // Every candidate in the generation's worlds (common random numbers).
        let generation = ck.rows.len();
        let worlds = generation_worlds(
            problem,
            &robust,
            meta.seed,
            generation,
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
        let rates = success_rates(problem, &worlds, &results, &final_states);
        // What CMA-ES ranks: the aggregate of the K costs, plus the penalty per share failed.
        let costs: Vec<f64> = world_costs
            .iter()
            .zip(&rates)
            .map(|(c, rate)| {
                robust::aggregate(c, robust.aggregate, robust.alpha)
                    + robust.failure_penalty * (1.0 - rate)
            })
            .collect();
        cma.tell(&searched, &costs);
        let mut order: Vec<usize> = (0..costs.len()).collect();
        order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]));
        // The generation's pick: the highest success rate, then the lowest cost.
        let pick = *order
            .iter()
            .max_by(|&&a, &&b| {
                rates[a]
                    .total_cmp(&rates[b])
                    .then(costs[b].total_cmp(&costs[a]))
            })
            .expect("a non-empty generation");
        // The pick in the validation worlds, where it may beat the kept candidate there.
        let kept_rate = ck
            .chosen
            .as_ref()
            .and_then(|c| c.validation_rate)
            .unwrap_or(0.0);
        let validation_rate =
            if !validation.is_empty() && rates[pick] >= 0.5 && rates[pick] >= kept_rate {
                let v = worlds::success_rate_in(problem, backend, &validation, &candidates[pick])?;
                ck.validation_rollouts += validation.len();
                make_limits(&mut cma, &ck);
                Some(v)
            } else {
                None
            };
        let rate = if validation.is_empty() {
            Some(rates[pick])
        } else {
            validation_rate
        };
        let reached = rate.is_some_and(|r| r > 0.0 && r >= search.target_success);
        let wall = wall0 + started.elapsed().as_secs_f64();
        let total = spent(&ck, &cma);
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
        };
        if ck.chosen.as_ref().is_none_or(|c| candidate.beats(c)) {
            ck.chosen = Some(candidate);
        }
        let gen_success = reached.then_some(pick);
        let best_so_far = ck
            .rows
            .last()
            .map_or(f64::INFINITY, |r| r.best_so_far)
            .min(cma.best_cost);
        let row = GenerationRow {
            generation: ck.rows.len() + 1,
            rollouts: total,
            best: costs[order[0]],
            median: median(&costs),
            best_so_far,
            sigma: cma.sigma,
            axis_ratio: cma.axis_ratio(),
            wall_seconds: wall,
            non_finite: results.iter().filter(|r| r.non_finite).count(),
            success: gen_success.is_some(),
            success_rate: rates[pick],
            restart: ck.restarts,
            population: ck.population,
            validation_rate,
        };
        ck.rows.push(row.clone());
        ck.cma = cma.state();
        ck.wall_seconds = wall;
        if gen_success.is_some() && meta.stop_on_success {
            ck.stop_reason = Some(if let Some(v) = validation_rate {
                format!(
                    "goal reached in {:.0}% of {} validation worlds after {total} rollouts",
                    v * 100.0,
                    validation.len()
                )
            } else if k > 1 {
                format!(
                    "goal reached in {:.0}% of {k} worlds after {total} rollouts",
                    rates[pick] * 100.0
                )
            } else {
                format!("goal reached after {total} rollouts")
            });
        }
        save_checkpoint(dir, &ck)?;
        let go_on = on_generation(&row, &ck);
        if ck.stop_reason.is_some() {
            break;
        }
        if !go_on {
            // Interrupted: the checkpoint stands, best.json shows the best so far.
            let report = write_best(dir, problem, &ck, backend)?;
            return Ok(RunOutcome {
                dir: dir.to_path_buf(),
                checkpoint: ck,
                report,
                robustness: None,
            });
        }
    }
    save_checkpoint(dir, &ck)?;
    let report = write_best(dir, problem, &ck, backend)?;
    let robustness = write_holdout(dir, problem, meta, &ck, backend)?;
    Ok(RunOutcome {
        dir: dir.to_path_buf(),
        checkpoint: ck,
        report,
        robustness,
    })
}
