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
pub mod chosen;
pub mod export;
pub mod files;
pub mod lock;
pub mod many;
pub mod plan;
pub mod replace;
pub mod replay;
pub mod robustness;
mod search;
mod stage;
mod stats;
pub mod worlds;

use std::path::{Path, PathBuf};

use crate::backend::Backend;
use crate::cmaes::Cma;
use crate::task::Task;
use crate::task::problem::Problem;
use crate::task::success::SuccessReport;

pub use checks::{check_best, check_checkpoint};
pub use files::{
    BestFile, Checkpoint, Chosen, GenerationRow, RunError, RunMeta, load_best, load_checkpoint,
    load_meta, load_run_task, parse_best, parse_checkpoint, write_atomic,
};
pub use lock::RunLock;
pub use replay::{Replay, replay_in_world, replay_params};
pub use robustness::{RobustnessReport, evaluate_robustness};
pub use worlds::{
    build_worlds, draw_worlds, generation_worlds, judge_all, success_rates, world_lanes,
};

use replay::write_best;
use robustness::{holdout_ranges, write_holdout};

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

/// The files a run directory may hold (besides `plots/` and `meshes/`): what `optimize` writes, and what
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

/// Whether a new run in `dir` needs `--force`: it holds anything but a lock (or cannot be
/// listed).
pub fn is_taken(dir: &Path) -> bool {
    dir.exists()
        && std::fs::read_dir(dir)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .any(|e| e.file_name() != lock::LOCK_FILE)
            })
            .unwrap_or(true)
}

/// Starts a new run in `opts.out`.
pub fn optimize(
    opts: &OptimizeOptions,
    backend: &mut dyn Backend,
    on_generation: &mut OnGeneration,
) -> Result<RunOutcome, RunError> {
    let dir = &opts.out;
    let non_empty = is_taken(dir);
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
        urdf_hash: urdf.as_ref().map(|r| files::text_hash(&r.urdf)),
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
    if let Some(robot) = &urdf {
        if !robot.meshes.is_empty() {
            let meshes = build_dir.join(files::ROBOT_MESHES);
            std::fs::create_dir_all(&meshes).map_err(|source| RunError::Write {
                path: meshes.clone(),
                source,
            })?;
        }
        for (name, bytes) in &robot.meshes {
            write_atomic(&build_dir.join(name), bytes)?;
        }
        write_atomic(&build_dir.join(files::ROBOT_URDF), robot.urdf.as_bytes())?;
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
    search::run_stages(dir, &opts.task, &meta, checkpoint, backend, on_generation)
}

/// The checkpoint before the first generation: it follows from the task and the run's settings
/// alone, so a run killed before writing it resumes from the same one.
fn initial_checkpoint(task: &Task, problem: &Problem, meta: &RunMeta) -> Checkpoint {
    let first = task.stage_task(0, 0);
    let s = &first.search;
    let x0 = meta
        .initial_params
        .clone()
        .unwrap_or_else(|| problem.initial_start_params());
    let cma = Cma::new(&x0, s.sigma0, s.population, meta.active_cma, meta.seed);
    Checkpoint {
        cma: cma.state(),
        population: s.population,
        max_evals: task.search.max_evals,
        rows: vec![],
        chosen: None,
        first_success_rollouts: None,
        first_success_seconds: None,
        wall_seconds: 0.0,
        stop_reason: None,
        restarts: 0,
        evals_before: 0,
        extra_rollouts: 0,
        stage: 0,
        stage_rollouts_before: 0,
        stage_start: None,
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
    if checkpoint.stage >= task.stage_count() {
        return Err(checks::mismatch(
            dir,
            "checkpoint.json",
            format!(
                "stage is {}, but the task has {} stage(s)",
                checkpoint.stage,
                task.stage_count()
            ),
        ));
    }
    // The stage the checkpoint is in: what its CMA-ES state and kept candidate belong to.
    let stage_task = task.stage_task(checkpoint.stage, checkpoint.stage_rollouts_before);
    if let Some(reason) = &checkpoint.stop_reason {
        // The results derive from the checkpoint: a run killed (or out of disk) after its final
        // checkpoint but before them is completed here instead of being refused.
        let last = search::last_stage_task(&task);
        let wants_holdout = holdout_ranges(&last, &meta).is_some();
        // best.json of an earlier interruption (no stop reason) is not the finished run's.
        let complete = ["best.json", "best_trajectory.csv"]
            .iter()
            .all(|f| dir.join(f).is_file())
            && load_best(dir).is_ok_and(|b| b.stop_reason.as_ref() == Some(reason))
            && (!wants_holdout || dir.join("robustness.json").is_file());
        if complete || checkpoint.chosen.is_none() {
            return Err(RunError::Finished(dir.to_path_buf(), reason.clone()));
        }
        let problem = Problem::new(&stage_task)?;
        let report = write_best(dir, &problem, &checkpoint, backend)?;
        let robustness = write_holdout(dir, &Problem::new(&last)?, &meta, &checkpoint, backend)?;
        return Ok(RunOutcome {
            dir: dir.to_path_buf(),
            checkpoint,
            report,
            robustness,
        });
    }
    let problem = Problem::new(&stage_task)?;
    // The first CMA-ES run of a search from scratch may search the start map's smaller space.
    let from_scratch = checkpoint.stage == 0 && meta.initial_params.is_none();
    let dims = problem
        .searched_start_map(&stage_task.search, from_scratch, checkpoint.restarts)
        .map_or(problem.nparams(), |m| m.nparams());
    let search = &stage_task.search;
    let factor = search.restart_population_factor;
    checks::check_checkpoint(dir, &checkpoint, dims, search.population, factor)?;
    if let Some(start) = &checkpoint.stage_start
        && start.len() != problem.nparams()
    {
        return Err(checks::mismatch(
            dir,
            "checkpoint.json",
            format!(
                "stage_start has {} values, the task's map {}",
                start.len(),
                problem.nparams()
            ),
        ));
    }
    search::run_stages(dir, &task, &meta, checkpoint, backend, on_generation)
}
