//! The runs of `optimize`: one (a bar or plain lines, its outcome), or several going together
//! (`--seeds`, `--resume DIR DIR...`: a bar or labelled lines per run, each run's outcome, and a
//! table of them all).

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Result;

use hyq_gpu::backend::Backend;
use hyq_gpu::run::RunOutcome;
use hyq_gpu::run::many::{RunStart, run_together};

use super::classify_run_error;
use super::progress::{Interrupts, Progress, print_outcome};

/// One of the runs.
pub struct Run {
    /// What its lines start with ("seed 3").
    pub label: String,
    pub start: RunStart,
    pub dir: PathBuf,
    /// Its budget and the rollouts it has done, for its bar.
    pub budget: usize,
    pub done: usize,
}

/// Runs them all together on `backend`, then shows each one's outcome (and with several, a
/// summary).
pub fn run(mut runs: Vec<Run>, backend: &mut dyn Backend, plain: bool) -> Result<()> {
    if runs.len() == 1 {
        return run_one(runs.remove(0), backend, plain);
    }
    let bars = indicatif::MultiProgress::new();
    let progress: Vec<Mutex<Progress>> = runs
        .iter()
        .map(|r| {
            Mutex::new(Progress::of_run(
                r.budget,
                plain,
                r.done,
                Some((&bars, r.label.clone())),
            ))
        })
        .collect();
    let interrupts = Interrupts::install()?;
    let starts: Vec<RunStart> = runs.iter().map(|r| r.start.clone()).collect();
    let started = Instant::now();
    let outcomes = run_together(&starts, backend, &|i, row, ck| {
        let mut p = progress[i].lock().unwrap_or_else(|e| e.into_inner());
        p.update(row, ck) && interrupts.caught().is_none()
    });
    let wall = started.elapsed().as_secs_f64();
    for p in &progress {
        p.lock().unwrap_or_else(|e| e.into_inner()).finish();
    }
    let mut first_error = None;
    for (run, outcome) in runs.iter().zip(&outcomes) {
        println!("\n== {} ({}) ==", run.label, run.dir.display());
        match outcome {
            Ok(o) => print_outcome(o),
            Err(e) => println!("error: {e}"),
        }
    }
    println!("\n{}", summary(&runs, &outcomes, wall));
    for outcome in outcomes {
        if let Err(e) = outcome {
            first_error.get_or_insert(e);
        }
    }
    if let Some(e) = first_error {
        return Err(classify_run_error(e).context("one or more runs failed (see above)"));
    }
    let dirs: Vec<PathBuf> = runs.iter().map(|r| r.dir.clone()).collect();
    interrupts.check(&dirs)
}

/// One run alone, on the calling thread.
fn run_one(run: Run, backend: &mut dyn Backend, plain: bool) -> Result<()> {
    let mut progress = Progress::new(run.budget, plain, run.done);
    let interrupts = Interrupts::install()?;
    let mut on_row = |row: &hyq_gpu::run::GenerationRow, ck: &hyq_gpu::run::Checkpoint| {
        progress.update(row, ck) && interrupts.caught().is_none()
    };
    let outcome = match &run.start {
        RunStart::New(opts) => hyq_gpu::run::optimize(opts, backend, &mut on_row),
        RunStart::Resume(dir) => hyq_gpu::run::resume(dir, backend, &mut on_row),
    }
    .map_err(classify_run_error)?;
    progress.finish();
    print_outcome(&outcome);
    interrupts.check(std::slice::from_ref(&outcome.dir))
}

/// One line per run (rollouts, where the goal was first reached, its wall time, why it stopped)
/// and the wall time of them all.
fn summary(
    runs: &[Run],
    outcomes: &[Result<RunOutcome, hyq_gpu::run::RunError>],
    wall: f64,
) -> String {
    let mut lines = vec![format!(
        "{:<10} {:>9} {:>10} {:>8} {:>9}  stopped",
        "run", "rollouts", "goal at", "wall s", "robust"
    )];
    for (run, outcome) in runs.iter().zip(outcomes) {
        lines.push(match outcome {
            Ok(o) => {
                let ck = &o.checkpoint;
                format!(
                    "{:<10} {:>9} {:>10} {:>8.1} {:>9}  {}",
                    run.label,
                    ck.rows.last().map_or(0, |r| r.rollouts),
                    ck.first_success_rollouts
                        .map_or("-".to_string(), |n| n.to_string()),
                    ck.wall_seconds,
                    o.robustness.as_ref().map_or("-".to_string(), |r| format!(
                        "{:.1}%",
                        r.success_rate * 100.0
                    )),
                    ck.stop_reason.as_deref().unwrap_or("interrupted")
                )
            }
            Err(e) => format!("{:<10} error: {e}", run.label),
        });
    }
    lines.push(format!(
        "{} runs together in {wall:.1} s (each run's wall time is the time it was going, beside the others)",
        runs.len()
    ));
    lines.join("\n")
}
