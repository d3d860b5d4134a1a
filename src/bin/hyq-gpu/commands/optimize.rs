//! `hyq-gpu optimize`: a new run (or several seeds' runs together), or `--resume` of runs, with a
//! progress bar or plain lines.

use std::path::PathBuf;

use anyhow::Result;

use hyq_gpu::backend::LaneWidth;
use hyq_gpu::run::many::RunStart;
use hyq_gpu::run::{self, OptimizeOptions};
use hyq_gpu::task::RobotChoice;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;

use super::{classify_run_error, make_backend, together};
use crate::args::{BackendArg, OptimizeArgs};
use crate::bad_input;

pub fn run(args: OptimizeArgs) -> Result<()> {
    if !args.resume.is_empty() {
        return resume(&args);
    }
    let choice = RobotChoice {
        robot: args.robot.clone(),
        urdf: args.urdf.clone(),
    };
    let mut task = Task::load_on(&args.task, &choice).map_err(bad_input)?;
    // A warm start stands for the nominal stages of a staged task.
    if args.init_from.is_some() {
        task.skip_nominal_stages();
    }
    match args.worlds {
        Some(1) => task.nominal_only(),
        Some(k) => {
            if task.robust.is_none() {
                return Err(bad_input(anyhow::anyhow!(
                    "--worlds {k}: task '{}' has no [robust] ranges to draw worlds from; add a \
                     [robust] table to the task file",
                    task.name
                )));
            }
            task.set_worlds(k);
        }
        None => {}
    }
    if let Some(s) = args.sigma0 {
        task.set_first_sigma0(s);
    }
    if let Some(p) = args.pop {
        task.set_population(p);
    }
    if let Some(m) = args.max_evals {
        task.search.max_evals = m;
    }
    task.validate().map_err(bad_input)?;
    let seeds = args.seeds.as_ref().map_or(vec![args.seed], |s| s.0.clone());
    // One seed: --out, or runs/TASK-seedS; several: each its own directory, in --out or runs/.
    let outs: Vec<PathBuf> = match (&args.out, &args.seeds) {
        (Some(out), None) => vec![out.clone()],
        (Some(out), Some(_)) => seeds.iter().map(|s| out.join(format!("seed{s}"))).collect(),
        (None, _) => seeds
            .iter()
            .map(|s| format!("runs/{}-seed{s}", task.name).into())
            .collect(),
    };
    // Several runs: an existing run directory is refused before any of them starts.
    if outs.len() > 1
        && !args.force
        && let Some(taken) = outs.iter().find(|o| run::is_taken(o))
    {
        return Err(classify_run_error(run::RunError::Exists(taken.clone())));
    }
    let problem_check = Problem::new(&task).map_err(bad_input)?;
    for w in &problem_check.system.model.warnings {
        eprintln!("warning: {w}");
    }
    let holdout = match &task.robust {
        Some(r) if r.randomises() => args.holdout,
        _ => 0,
    };
    // Memory first (a backend sized for a generation that cannot fit must not be made), then
    // the time on the backend chosen.
    let plan = run::plan::Plan::new(&problem_check, holdout).times(seeds.len());
    plan.check(&task, None, run::plan::available_memory())
        .map_err(bad_input)?;
    let mut backend = make_backend(
        args.backend.unwrap_or(BackendArg::Auto),
        args.cpu.threads,
        args.cpu.lanes,
        &problem_check,
        // One run's largest generation: the GPU backend splits several runs' batches into as
        // many dispatches as they need.
        run::plan::largest_batch(&task),
    )?;
    let worlds = match &task.robust {
        Some(r) if r.randomises() => format!(
            ", {} worlds per candidate ({:?} of the costs)",
            r.scenarios, r.aggregate
        ),
        _ => String::new(),
    };
    let writing = match &outs[..] {
        [one] => one.display().to_string(),
        _ => format!(
            "{} runs together (seeds {}) in {}",
            outs.len(),
            seeds
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            outs.iter()
                .map(|o| o.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    eprintln!(
        "task {}: {} parameters, population {}{worlds}, sigma0 {}, budget {} rollouts{}, {} backend; writing {writing}",
        task.name,
        problem_check.nparams(),
        task.search.population,
        task.search.sigma0,
        task.search.max_evals,
        if outs.len() > 1 { " each" } else { "" },
        backend.name(),
    );
    for line in task.stage_lines() {
        eprintln!("  {line}");
    }
    let cpu = backend.cpu_threads().map(|t| {
        let lanes = backend.cpu_lanes().unwrap_or(LaneWidth::One);
        run::plan::CpuSpeed::measure(&problem_check, t, lanes)
    });
    eprintln!("{}", plan.describe(cpu.as_ref()));
    plan.check(&task, cpu.as_ref(), None).map_err(bad_input)?;
    let initial_params = match &args.init_from {
        None => None,
        Some(dir) => {
            let best = run::load_best(dir).map_err(classify_run_error)?;
            // The same joints and the same map, signs included (a right HAA that flips under
            // one description and not under another would take its weights mirrored).
            if best.joint_names != problem_check.prelude.joint_names
                || best.params.len() != problem_check.nparams()
                || best.map != problem_check.system.map
            {
                return Err(bad_input(anyhow::anyhow!(
                    "--init-from {}: its motion has {} parameters for joints [{}]; task '{}' needs {} for [{}]",
                    dir.display(),
                    best.params.len(),
                    best.joint_names.join(", "),
                    task.name,
                    problem_check.nparams(),
                    problem_check.prelude.joint_names.join(", ")
                )));
            }
            eprintln!(
                "warm start from {} (cost {:.4} there)",
                dir.display(),
                best.cost
            );
            Some(best.params)
        }
    };
    drop(problem_check);
    let options = |seed: u64, out: &PathBuf| OptimizeOptions {
        task: task.clone(),
        out: out.clone(),
        seed,
        force: args.force,
        stop_on_success: !args.keep_going,
        active_cma: true,
        holdout: args.holdout,
        initial_params: initial_params.clone(),
    };
    let runs: Vec<together::Run> = seeds
        .iter()
        .zip(&outs)
        .map(|(&seed, out)| together::Run {
            label: format!("seed {seed}"),
            start: RunStart::New(Box::new(options(seed, out))),
            dir: out.clone(),
            budget: task.search.max_evals,
            done: 0,
        })
        .collect();
    together::run(runs, backend.as_mut(), args.no_progress_bar)
}

/// `--resume DIR...`: the runs continue from their checkpoints, several of them together.
fn resume(args: &OptimizeArgs) -> Result<()> {
    let mut seen = std::collections::BTreeSet::new();
    for dir in &args.resume {
        let canonical = dir.canonicalize().unwrap_or_else(|_| dir.clone());
        if !seen.insert(canonical) {
            return Err(bad_input(anyhow::anyhow!(
                "--resume: {} is named twice",
                dir.display()
            )));
        }
    }
    let mut runs = vec![];
    let mut backends = vec![];
    let mut largest = 0;
    let mut first_problem = None;
    for dir in &args.resume {
        let task = run::load_run_task(dir).map_err(classify_run_error)?;
        let meta = run::load_meta(dir).map_err(classify_run_error)?;
        // The run's own backend by default: the backends differ in the last bits, so another one
        // would not continue the run exactly.
        backends.push(args.backend.unwrap_or(if meta.backend.starts_with("gpu") {
            BackendArg::Gpu
        } else {
            BackendArg::Cpu
        }));
        largest = largest.max(run::plan::largest_batch(&task));
        if first_problem.is_none() {
            first_problem = Some(Problem::new(&task).map_err(bad_input)?);
        }
        // A run killed before its first checkpoint starts from the beginning (`run::resume`).
        let (done, budget) = if dir.join("checkpoint.json").exists() {
            let ck = run::load_checkpoint(dir).map_err(classify_run_error)?;
            (ck.rows.last().map_or(0, |r| r.rollouts), ck.max_evals)
        } else {
            (0, task.search.max_evals)
        };
        eprintln!("resuming {} at {} rollouts", dir.display(), done);
        runs.push(together::Run {
            label: format!("seed {}", meta.seed),
            start: RunStart::Resume(dir.clone()),
            dir: dir.clone(),
            budget,
            done,
        });
    }
    if backends.iter().any(|b| *b != backends[0]) {
        return Err(bad_input(anyhow::anyhow!(
            "--resume: the runs were made on different backends (cpu and gpu), and each continues \
             exactly only on its own: resume them separately, or name one with --backend"
        )));
    }
    let problem = first_problem.expect("at least one run");
    let mut backend = make_backend(
        backends[0],
        args.cpu.threads,
        args.cpu.lanes,
        &problem,
        largest,
    )?;
    drop(problem);
    together::run(runs, backend.as_mut(), args.no_progress_bar)
}
