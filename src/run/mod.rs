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

pub mod export;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::backend::{Backend, BackendError, TracedRollout};
use crate::cmaes::{Cma, CmaState};
use crate::policy::{KernelPolicy, ParamMap};
use crate::sim::Trajectory;
use crate::task::problem::Problem;
use crate::task::rollout::RolloutSummary;
use crate::task::success::{BalanceOutcome, SuccessReport, balance, judge, judge_with_balance};
use crate::task::{Task, TaskError};

/// Errors of a run directory.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0} exists; pass --force to overwrite it, or --resume {0} to continue it")]
    Exists(PathBuf),
    #[error(
        "{dir} is not a run directory ({what} is missing); `hyq-gpu optimize --out DIR` writes one"
    )]
    NotARun { dir: PathBuf, what: &'static str },
    #[error("cannot read {path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Task(#[from] TaskError),
    #[error(transparent)]
    Backend(#[from] BackendError),
    #[error("the run in {0} already finished ({1}); start a new one with --force")]
    Finished(PathBuf, String),
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let wrap = |source| RunError::Write {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(wrap)?;
    std::fs::rename(&tmp, path).map_err(wrap)
}

fn read_json<T: for<'de> Deserialize<'de>>(dir: &Path, name: &'static str) -> Result<T, RunError> {
    let path = dir.join(name);
    if !path.exists() {
        return Err(RunError::NotARun {
            dir: dir.to_path_buf(),
            what: name,
        });
    }
    let text = std::fs::read_to_string(&path).map_err(|e| RunError::Corrupt {
        path: path.clone(),
        message: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| RunError::Corrupt {
        path,
        message: e.to_string(),
    })
}

/// Reads `run.json` of a run directory.
pub fn load_meta(dir: &Path) -> Result<RunMeta, RunError> {
    read_json(dir, "run.json")
}

/// Reads `checkpoint.json` of a run directory (the CMA-ES state after the last generation).
pub fn load_checkpoint(dir: &Path) -> Result<Checkpoint, RunError> {
    read_json(dir, "checkpoint.json")
}

/// Reads the resolved `task.toml` of a run directory.
pub fn load_run_task(dir: &Path) -> Result<Task, RunError> {
    let path = dir.join("task.toml");
    if !path.exists() {
        return Err(RunError::NotARun {
            dir: dir.to_path_buf(),
            what: "task.toml",
        });
    }
    let text = std::fs::read_to_string(&path).map_err(|e| RunError::Corrupt {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let mut task = Task::from_toml(&text, &path.display().to_string())?;
    let meta: RunMeta = read_json(dir, "run.json")?;
    task.base_dir = meta.task_dir.map(PathBuf::from);
    Ok(task)
}

/// Settings of a run that are not in the task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    pub seed: u64,
    pub backend: String,
    pub stop_on_success: bool,
    pub active_cma: bool,
    /// Where the task file was (for model paths relative to it).
    pub task_dir: Option<String>,
    pub version: String,
}

/// One line of `generations.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationRow {
    pub generation: usize,
    pub rollouts: usize,
    pub best: f64,
    pub median: f64,
    pub best_so_far: f64,
    pub sigma: f64,
    pub axis_ratio: f64,
    pub wall_seconds: f64,
    pub non_finite: usize,
    pub success: bool,
    /// Which CMA-ES restart (0 for the first run) produced this generation.
    pub restart: usize,
    pub population: usize,
}

const GENERATIONS_HEADER: &str = "generation,rollouts,best,median,best_so_far,sigma,axis_ratio,wall_seconds,non_finite,success,restart,population";

impl GenerationRow {
    fn csv(&self) -> String {
        format!(
            "{},{},{:.6},{:.6},{:.6},{:.6e},{:.4},{:.3},{},{},{},{}",
            self.generation,
            self.rollouts,
            self.best,
            self.median,
            self.best_so_far,
            self.sigma,
            self.axis_ratio,
            self.wall_seconds,
            self.non_finite,
            self.success as u8,
            self.restart,
            self.population
        )
    }
}

/// The candidate a run keeps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chosen {
    pub params: Vec<f64>,
    pub cost: f64,
    pub rollouts: usize,
    pub generation: usize,
    pub success: bool,
    pub summary: RolloutSummary,
}

/// Everything to continue a run exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub cma: CmaState,
    pub population: usize,
    pub max_evals: usize,
    pub rows: Vec<GenerationRow>,
    pub chosen: Option<Chosen>,
    /// Rollouts when the goal was first reached.
    pub first_success_rollouts: Option<usize>,
    pub first_success_seconds: Option<f64>,
    /// Wall time spent so far, s.
    pub wall_seconds: f64,
    /// Set when the run has ended.
    pub stop_reason: Option<String>,
    /// CMA-ES restarts so far, and the rollouts spent before the current one.
    #[serde(default)]
    pub restarts: usize,
    #[serde(default)]
    pub evals_before: usize,
}

/// What `best.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestFile {
    pub task: String,
    pub cost: f64,
    pub success: bool,
    pub rollouts: usize,
    pub generation: usize,
    pub params: Vec<f64>,
    pub policy: KernelPolicy,
    pub map: ParamMap,
    pub joint_names: Vec<String>,
    /// Kernel weights per joint (rad), `[nq][M]`.
    pub joint_weights: Vec<Vec<f64>>,
    /// Control gains of the policy phase.
    pub kp: f64,
    pub kd: f64,
    /// Control step, s.
    pub dt: f64,
    pub summary: RolloutSummary,
    pub stop_reason: Option<String>,
    pub first_success_rollouts: Option<usize>,
}

/// Options of `optimize`.
#[derive(Clone, Debug)]
pub struct OptimizeOptions {
    pub task: Task,
    pub out: PathBuf,
    pub seed: u64,
    pub force: bool,
    pub stop_on_success: bool,
    pub active_cma: bool,
}

/// What a finished (or interrupted) run reports.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub dir: PathBuf,
    pub checkpoint: Checkpoint,
    pub report: Option<SuccessReport>,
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
    if dir.exists() {
        let non_empty = std::fs::read_dir(dir)
            .map(|mut d| d.next().is_some())
            .unwrap_or(true);
        if non_empty && !opts.force {
            return Err(RunError::Exists(dir.clone()));
        }
        if non_empty {
            for name in [
                "checkpoint.json",
                "generations.csv",
                "best.json",
                "best_trajectory.csv",
                "run.json",
                "task.toml",
            ] {
                let _ = std::fs::remove_file(dir.join(name));
            }
        }
    }
    std::fs::create_dir_all(dir).map_err(|source| RunError::Write {
        path: dir.clone(),
        source,
    })?;
    let problem = Problem::new(&opts.task)?;
    let meta = RunMeta {
        seed: opts.seed,
        backend: backend.name(),
        stop_on_success: opts.stop_on_success,
        active_cma: opts.active_cma,
        task_dir: opts.task.base_dir.as_ref().map(|d| d.display().to_string()),
        version: env!("CARGO_PKG_VERSION").to_string(),
    };
    write_atomic(&dir.join("task.toml"), opts.task.to_toml().as_bytes())?;
    write_atomic(
        &dir.join("run.json"),
        serde_json::to_string_pretty(&meta).unwrap().as_bytes(),
    )?;
    let s = &opts.task.search;
    let cma = Cma::new(
        &problem.initial_start_params(),
        s.sigma0,
        s.population,
        opts.active_cma,
        opts.seed,
    );
    let checkpoint = Checkpoint {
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
    };
    save_checkpoint(dir, &checkpoint)?;
    run_loop(dir, &problem, &meta, checkpoint, backend, on_generation)
}

/// Continues the run in `dir` from its last checkpoint.
pub fn resume(
    dir: &Path,
    backend: &mut dyn Backend,
    on_generation: &mut OnGeneration,
) -> Result<RunOutcome, RunError> {
    let task = load_run_task(dir)?;
    let meta: RunMeta = read_json(dir, "run.json")?;
    let checkpoint = load_checkpoint(dir)?;
    if let Some(reason) = &checkpoint.stop_reason {
        return Err(RunError::Finished(dir.to_path_buf(), reason.clone()));
    }
    let problem = Problem::new(&task)?;
    run_loop(dir, &problem, &meta, checkpoint, backend, on_generation)
}

fn save_checkpoint(dir: &Path, c: &Checkpoint) -> Result<(), RunError> {
    let mut csv = String::with_capacity(c.rows.len() * 80 + 100);
    csv.push_str(GENERATIONS_HEADER);
    csv.push('\n');
    for r in &c.rows {
        csv.push_str(&r.csv());
        csv.push('\n');
    }
    write_atomic(&dir.join("generations.csv"), csv.as_bytes())?;
    write_atomic(
        &dir.join("checkpoint.json"),
        serde_json::to_string(c).unwrap().as_bytes(),
    )
}

/// Whether the current CMA-ES run's best cost improved by less than 1% over the last
/// `stall_rollouts` rollouts (at least 30 generations).
fn stalled(cma: &Cma, stall_rollouts: usize) -> bool {
    let gens = (stall_rollouts / cma.params.lambda).max(30);
    let h = cma.best_history();
    if h.len() <= gens {
        return false;
    }
    let before = h[..h.len() - gens]
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let now = h.iter().cloned().fold(f64::INFINITY, f64::min);
    // NaN-safe: a history without any finite cost counts as stalled.
    now.is_nan() || now >= before - 0.01 * before.abs()
}

fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v
        .iter()
        .map(|c| if c.is_nan() { f64::INFINITY } else { *c })
        .collect();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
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
    let make_limits = |cma: &mut Cma, ck: &Checkpoint| {
        cma.stop_criteria.max_evals = ck.max_evals.saturating_sub(ck.evals_before);
        if let Some(t) = search.target_cost {
            cma.stop_criteria.target_cost = t;
        }
    };
    let mut cma = Cma::from_state(&ck.cma, ck.population, meta.active_cma);
    make_limits(&mut cma, &ck);
    let started = Instant::now();
    let wall0 = ck.wall_seconds;
    loop {
        let stalled = search.restarts && stalled(&cma, search.stall_rollouts);
        let reason = cma.stop();
        let budget_left = ck.evals_before + cma.evaluations < ck.max_evals;
        let restart = budget_left
            && search.restarts
            && (stalled
                || matches!(reason, Some(ref r) if !matches!(r, crate::cmaes::StopReason::MaxEvals(_) | crate::cmaes::StopReason::TargetCost(_))));
        if restart {
            // IPOP: start again from the initial pose with twice the population.
            ck.evals_before += cma.evaluations;
            ck.restarts += 1;
            ck.population *= 2;
            let seed = meta.seed.wrapping_add(1_000_003 * ck.restarts as u64);
            cma = Cma::new(
                &problem.initial_params(),
                search.sigma0,
                ck.population,
                meta.active_cma,
                seed,
            );
            make_limits(&mut cma, &ck);
        } else if let Some(reason) = reason {
            ck.stop_reason = Some(match reason {
                crate::cmaes::StopReason::MaxEvals(_) => {
                    format!("maxevals: {} rollouts", ck.evals_before + cma.evaluations)
                }
                other => other.to_string(),
            });
            break;
        }
        let searched = cma.ask();
        // The first run may search a smaller map (`search.start_map`); candidates are evaluated,
        // kept and reported in the task's map.
        let candidates: Vec<Vec<f64>> = if ck.restarts == 0 {
            searched
                .iter()
                .map(|x| problem.expand_start_params(x))
                .collect()
        } else {
            searched.clone()
        };
        let (results, final_states): (Vec<_>, Vec<_>) = backend
            .evaluate_with_states(problem, &candidates)?
            .into_iter()
            .unzip();
        let costs: Vec<f64> = results.iter().map(|r| r.cost).collect();
        cma.tell(&searched, &costs);
        // Success: judge the candidates whose checks at T pass, best first.
        let mut order: Vec<usize> = (0..costs.len()).collect();
        order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]));
        let mut gen_success = None;
        for &k in &order {
            if !judge(problem, &results[k], None)
                .checks
                .iter()
                .filter(|c| !c.name.starts_with("upright"))
                .all(|c| c.pass)
            {
                continue;
            }
            // The hold under the balancing controller, from the generation's own final state.
            if judge_with_balance(problem, &results[k], &final_states[k]).success {
                gen_success = Some(k);
                break;
            }
        }
        let wall = wall0 + started.elapsed().as_secs_f64();
        let total = ck.evals_before + cma.evaluations;
        if gen_success.is_some() && ck.first_success_rollouts.is_none() {
            ck.first_success_rollouts = Some(total);
            ck.first_success_seconds = Some(wall);
        }
        // Keep the best successful candidate, else the lowest cost.
        let pick = gen_success.unwrap_or(order[0]);
        let better = match &ck.chosen {
            None => true,
            Some(c) => match (gen_success.is_some(), c.success) {
                (true, false) => true,
                (false, true) => false,
                _ => costs[pick] < c.cost,
            },
        };
        if better {
            ck.chosen = Some(Chosen {
                params: candidates[pick].clone(),
                cost: costs[pick],
                rollouts: total,
                generation: ck.rows.len() + 1,
                success: gen_success.is_some(),
                summary: results[pick].clone(),
            });
        }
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
            restart: ck.restarts,
            population: ck.population,
        };
        ck.rows.push(row.clone());
        ck.cma = cma.state();
        ck.wall_seconds = wall;
        if gen_success.is_some() && meta.stop_on_success {
            ck.stop_reason = Some(format!("goal reached after {total} rollouts"));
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
            });
        }
    }
    save_checkpoint(dir, &ck)?;
    let report = write_best(dir, problem, &ck, backend)?;
    Ok(RunOutcome {
        dir: dir.to_path_buf(),
        checkpoint: ck,
        report,
    })
}

/// Writes `best.json` and `best_trajectory.csv` for the chosen candidate; returns its report.
fn write_best(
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

/// Reads `best.json` of a run directory.
pub fn load_best(dir: &Path) -> Result<BestFile, RunError> {
    read_json(dir, "best.json")
}
