//! `hyq-gpu optimize`: a new run, or `--resume` of one, with a progress bar or plain lines.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;
use signal_hook::consts::{SIGINT, SIGTERM};

use hyq_gpu::backend::LaneWidth;
use hyq_gpu::run::{self, Checkpoint, GenerationRow, OptimizeOptions};
use hyq_gpu::task::RobotChoice;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;

use super::{classify_run_error, make_backend};
use crate::args::{BackendArg, OptimizeArgs};
use crate::{Interrupted, bad_input};

/// Ctrl-C (SIGINT) and SIGTERM: the generation in flight finishes, its checkpoint and the best so
/// far are written, and the command exits 130 or 143. A second signal of the same kind exits at
/// once; the run directory stays resumable (every file is written atomically).
struct Interrupts {
    int: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

impl Interrupts {
    fn install() -> Result<Self> {
        let int = Arc::new(AtomicBool::new(false));
        let term = Arc::new(AtomicBool::new(false));
        for (signal, flag, code) in [(SIGINT, &int, 130), (SIGTERM, &term, 143)] {
            // The exit is checked before the flag is set, so it only fires on the second signal.
            signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(flag))?;
            signal_hook::flag::register(signal, Arc::clone(flag))?;
        }
        Ok(Self { int, term })
    }

    /// The signal caught so far, as (name, exit code).
    fn caught(&self) -> Option<(&'static str, u8)> {
        if self.int.load(Ordering::SeqCst) {
            Some(("Ctrl-C", 130))
        } else if self.term.load(Ordering::SeqCst) {
            Some(("SIGTERM", 143))
        } else {
            None
        }
    }

    /// After a run: an error that exits with the signal's code and says how to go on.
    fn check(&self, dir: &Path) -> Result<()> {
        match self.caught() {
            None => Ok(()),
            Some((name, code)) => Err(anyhow::Error::new(Interrupted {
                code,
                message: format!(
                    "interrupted by {name}: the checkpoint and the best candidate so far are written; continue with `hyq-gpu optimize --resume {}`",
                    dir.display()
                ),
            })),
        }
    }
}

/// Progress: a bar on a terminal, otherwise a plain line at most every second.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    last_line: std::time::Instant,
    start_rollouts: usize,
    start: std::time::Instant,
    /// The stage of the last generation shown.
    stage: Option<usize>,
}

impl Progress {
    fn new(total: usize, plain: bool, done: usize) -> Self {
        use std::io::IsTerminal;
        let bar = (!plain && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30.cyan/blue} {pos}/{len} rollouts  {msg}  ETA {eta}",
                )
                .expect("valid template"),
            );
            b.set_position(done as u64);
            b
        });
        Self {
            bar,
            last_line: std::time::Instant::now() - std::time::Duration::from_secs(10),
            start_rollouts: done,
            start: std::time::Instant::now(),
            stage: None,
        }
    }

    /// Shows a generation; always asks the run to go on.
    fn update(&mut self, row: &GenerationRow, ck: &Checkpoint) -> bool {
        let rate = (row.rollouts - self.start_rollouts) as f64
            / self.start.elapsed().as_secs_f64().max(1e-9);
        if self.stage.is_some_and(|s| s != row.stage) {
            let line = format!(
                "stage {}: from the kept motion of stage {}",
                row.stage + 1,
                row.stage
            );
            match &self.bar {
                Some(b) => b.println(line),
                None => eprintln!("{line}"),
            }
        }
        self.stage = Some(row.stage);
        let msg = format!(
            "{}gen {} best {:.3} median {:.3} sigma {:.4} success {:.0}%{} {:.0} rollouts/s{}",
            if row.stage > 0 {
                format!("stage {} ", row.stage + 1)
            } else {
                String::new()
            },
            row.generation,
            row.best_so_far,
            row.median,
            row.sigma,
            row.success_rate * 100.0,
            match ck.chosen.as_ref().and_then(|c| c.validation_rate) {
                Some(v) => format!(" (kept: {:.0}% validated)", v * 100.0),
                None => String::new(),
            },
            rate,
            match ck.first_success_rollouts {
                Some(n) => format!(" goal reached at {n}"),
                None => String::new(),
            }
        );
        match &self.bar {
            Some(b) => {
                b.set_position(row.rollouts as u64);
                b.set_message(msg);
            }
            None => {
                if self.last_line.elapsed().as_secs_f64() >= 1.0 || ck.stop_reason.is_some() {
                    eprintln!("rollouts {}/{}: {msg}", row.rollouts, ck.max_evals);
                    self.last_line = std::time::Instant::now();
                }
            }
        }
        true
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

fn print_outcome(outcome: &run::RunOutcome) {
    let ck = &outcome.checkpoint;
    println!(
        "\nstopped: {}",
        ck.stop_reason.as_deref().unwrap_or("interrupted")
    );
    let last = ck.rows.last();
    println!(
        "{} rollouts, {} generations, {:.1} s",
        last.map_or(0, |r| r.rollouts),
        last.map_or(0, |r| r.generation),
        ck.wall_seconds
    );
    // A staged run: what each stage did (its goal, where it reached one).
    if ck.rows.iter().any(|r| r.stage > 0) {
        for stage in 0..=ck.stage {
            let rows: Vec<_> = ck.rows.iter().filter(|r| r.stage == stage).collect();
            let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
                continue;
            };
            let goal = rows.iter().find(|r| r.success).map_or(String::new(), |r| {
                format!(", goal reached at rollout {}", r.rollouts)
            });
            let validated = rows
                .iter()
                .filter_map(|r| r.validation_rate)
                .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))))
                .map_or(String::new(), |v| {
                    format!(", best validated {:.0}%", v * 100.0)
                });
            println!(
                "stage {}: generations {} to {}, rollouts to {}{goal}{validated}",
                stage + 1,
                first.generation,
                last.generation,
                last.rollouts
            );
        }
    }
    match (ck.first_success_rollouts, &ck.chosen) {
        (Some(n), _) => println!(
            "goal first reached after {n} rollouts ({:.1} s)",
            ck.first_success_seconds.unwrap_or(0.0)
        ),
        (None, Some(c)) if c.validation_rate.is_some() => println!(
            "goal not reached: the kept motion passes {:.0}% of the validation worlds, short of \
             search.target_success",
            c.validation_rate.unwrap_or(0.0) * 100.0
        ),
        (None, _) => println!("goal not reached"),
    }
    if let Some(c) = &ck.chosen {
        println!(
            "kept candidate: cost {:.4} (rollout {}), success in {:.0}% of its {} worlds",
            c.cost,
            c.rollouts,
            c.success_rate * 100.0,
            c.world_costs.len().max(1)
        );
        if let Some(v) = c.validation_rate {
            println!("  and in {:.0}% of the run's validation worlds", v * 100.0);
        }
    }
    if let Some(r) = &outcome.report {
        println!("in the nominal world:\n{r}");
    }
    if let Some(r) = &outcome.robustness {
        println!("{r}");
    }
    println!("run directory: {}", outcome.dir.display());
}

pub fn run(args: OptimizeArgs) -> Result<()> {
    if let Some(dir) = &args.resume {
        let task = run::load_run_task(dir).map_err(classify_run_error)?;
        let meta = run::load_meta(dir).map_err(classify_run_error)?;
        let problem = Problem::new(&task).map_err(bad_input)?;
        // The run's own backend by default: the backends differ in the last bits, so another one
        // would not continue the run exactly.
        let arg = args.backend.unwrap_or(if meta.backend.starts_with("gpu") {
            BackendArg::Gpu
        } else {
            BackendArg::Cpu
        });
        let mut backend = make_backend(
            arg,
            args.cpu.threads,
            args.cpu.lanes,
            &problem,
            run::plan::largest_batch(&task),
        )?;
        drop(problem);
        // A run killed before its first checkpoint starts from the beginning (`run::resume`).
        let (done, budget) = if dir.join("checkpoint.json").exists() {
            let ck = run::load_checkpoint(dir).map_err(classify_run_error)?;
            (ck.rows.last().map_or(0, |r| r.rollouts), ck.max_evals)
        } else {
            (0, task.search.max_evals)
        };
        let mut progress = Progress::new(budget, args.no_progress_bar, done);
        eprintln!("resuming {} at {} rollouts", dir.display(), done);
        let interrupts = Interrupts::install()?;
        let outcome = run::resume(dir, backend.as_mut(), &mut |row, ck| {
            progress.update(row, ck) && interrupts.caught().is_none()
        })
        .map_err(classify_run_error)?;
        progress.finish();
        print_outcome(&outcome);
        return interrupts.check(dir);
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
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| format!("runs/{}-seed{}", task.name, args.seed).into());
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
    let plan = run::plan::Plan::new(&problem_check, holdout);
    plan.check(&task, None, run::plan::available_memory())
        .map_err(bad_input)?;
    let mut backend = make_backend(
        args.backend.unwrap_or(BackendArg::Auto),
        args.cpu.threads,
        args.cpu.lanes,
        &problem_check,
        run::plan::largest_batch(&task),
    )?;
    let worlds = match &task.robust {
        Some(r) if r.randomises() => format!(
            ", {} worlds per candidate ({:?} of the costs)",
            r.scenarios, r.aggregate
        ),
        _ => String::new(),
    };
    eprintln!(
        "task {}: {} parameters, population {}{worlds}, sigma0 {}, budget {} rollouts, {} backend; writing {}",
        task.name,
        problem_check.nparams(),
        task.search.population,
        task.search.sigma0,
        task.search.max_evals,
        backend.name(),
        out.display()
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
    let opts = OptimizeOptions {
        task: task.clone(),
        out,
        seed: args.seed,
        force: args.force,
        stop_on_success: !args.keep_going,
        active_cma: true,
        holdout: args.holdout,
        initial_params,
    };
    let mut progress = Progress::new(task.search.max_evals, args.no_progress_bar, 0);
    let interrupts = Interrupts::install()?;
    let outcome = run::optimize(&opts, backend.as_mut(), &mut |row, ck| {
        progress.update(row, ck) && interrupts.caught().is_none()
    })
    .map_err(classify_run_error)?;
    progress.finish();
    print_outcome(&outcome);
    interrupts.check(&outcome.dir)
}
