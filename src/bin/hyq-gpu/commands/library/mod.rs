//! `hyq-gpu library`: run a library spec (or a shard of it: [`run`]), its status, a pick by
//! goal, the gallery, merging shards, and the Slurm and Kubernetes job files ([`jobs`]).

mod jobs;
mod run;

use std::path::Path;

use anyhow::Result;

use hyq_gpu::library::dir::{self, EntryState};
use hyq_gpu::library::{LibraryError, merge, pick};

use super::classify_run_error;
use crate::args::library::*;
use crate::bad_input;

pub fn run(args: LibraryArgs) -> Result<()> {
    match args.command {
        LibraryCommand::Run(a) => run::run_library(a),
        LibraryCommand::Status(a) => status(a),
        LibraryCommand::Pick(a) => pick_one(a),
        LibraryCommand::View(a) => view(a),
        LibraryCommand::Merge(a) => merge_shards(a),
        LibraryCommand::Slurm(a) => jobs::slurm(a),
        LibraryCommand::K8s(a) => jobs::k8s(a),
    }
}

/// A library error as the binary reports it: the user's input exits 2, a failure to write 1.
pub(super) fn classify(e: LibraryError) -> anyhow::Error {
    match e {
        LibraryError::Run(r) => classify_run_error(r),
        LibraryError::Report(r) => super::classify_report_error(*r),
        other if other.is_bad_input() => bad_input(other),
        other => other.into(),
    }
}

/// The status table of the entries of `plan` in `dir` that `dir` holds or that are its to run.
pub(super) fn status_table(
    dir: &Path,
    plan: &[hyq_gpu::library::plan::PlannedEntry],
    solved_success: f64,
) -> Result<String> {
    let meta = dir::load_meta(dir).map_err(classify)?;
    let mut lines = vec![format!(
        "{:<40} {:<9} {:>9} {:>9} {:>8} {:>9} {:<7} warm start from",
        "entry", "state", "rollouts", "goal at", "wall s", "held-out", "solved"
    )];
    let (mut finished, mut solved, mut goal, mut started, mut pending, mut failed) =
        (0, 0, 0, 0, 0, 0);
    let (mut rollouts, mut wall) = (0usize, 0.0f64);
    for e in plan {
        if meta.shard.is_some_and(|s| s != e.shard) {
            continue;
        }
        let state = dir::entry_state(dir, e).map_err(classify)?;
        let record = dir::load_record(dir, &e.id).map_err(classify)?;
        let warm = record
            .and_then(|r| r.warm_from)
            .unwrap_or_else(|| "-".into());
        let is_solved = state.solved(e, solved_success);
        let line = match &state {
            EntryState::Finished(r) => {
                finished += 1;
                rollouts += r.rollouts;
                wall += r.wall_seconds;
                goal += usize::from(r.goal);
                solved += usize::from(is_solved);
                format!(
                    "{:<40} {:<9} {:>9} {:>9} {:>8.1} {:>9} {:<7} {warm}",
                    e.id,
                    "finished",
                    r.rollouts,
                    r.first_success_rollouts
                        .map_or("-".into(), |n| n.to_string()),
                    r.wall_seconds,
                    r.holdout
                        .map_or("-".into(), |h| format!("{:.1}%", h * 100.0)),
                    if is_solved { "yes" } else { "no" }
                )
            }
            EntryState::Going { rollouts: n } => {
                started += 1;
                rollouts += n;
                format!(
                    "{:<40} {:<9} {:>9} {:>9} {:>8} {:>9} {:<7} {warm}",
                    e.id, "started", n, "-", "-", "-", "-"
                )
            }
            EntryState::NotStarted => {
                pending += 1;
                format!("{:<40} {:<9}", e.id, "pending")
            }
            EntryState::Failed(err) => {
                failed += 1;
                format!("{:<40} {:<9} {err}", e.id, "failed")
            }
        };
        lines.push(line);
    }
    let total = finished + started + pending + failed;
    lines.push(format!(
        "library '{}' ({}): {total} entries: {finished} finished ({goal} reached the goal, {solved} \
         solved{}), {started} started, {pending} pending, {failed} failed; {rollouts} rollouts, \
         {wall:.0} s of runs",
        meta.name,
        dir::describe_shard(meta.shard, meta.shards),
        if solved_success > 0.0 {
            format!(", held-out success >= {:.0}% where randomised", solved_success * 100.0)
        } else {
            String::new()
        }
    ));
    Ok(lines.join("\n"))
}

fn status(args: LibraryStatusArgs) -> Result<()> {
    let meta = dir::load_meta(&args.dir).map_err(classify)?;
    let plan = dir::load_plan(&args.dir).map_err(classify)?;
    if args.json {
        let mut rows = vec![];
        for e in &plan {
            if meta.shard.is_some_and(|s| s != e.shard) {
                continue;
            }
            let state = dir::entry_state(&args.dir, e).map_err(classify)?;
            let record = dir::load_record(&args.dir, &e.id).map_err(classify)?;
            let (rollouts, goal_at, wall, holdout, goal) = match &state {
                EntryState::Finished(r) => (
                    r.rollouts,
                    r.first_success_rollouts,
                    Some(r.wall_seconds),
                    r.holdout,
                    r.goal,
                ),
                EntryState::Going { rollouts } => (*rollouts, None, None, None, false),
                _ => (0, None, None, None, false),
            };
            rows.push(serde_json::json!({
                "id": e.id,
                "state": state.word(),
                "robot": e.robot,
                "task": e.task_name,
                "seed": e.seed,
                "goal": e.goal,
                "labels": e.labels,
                "rollouts": rollouts,
                "goal_reached_at": goal_at,
                "wall_seconds": wall,
                "holdout_success": holdout,
                "goal_reached": goal,
                "solved": state.solved(e, meta.solved_success),
                "warm_from": record.as_ref().and_then(|r| r.warm_from.clone()),
                "error": match &state { EntryState::Failed(m) => Some(m.clone()), _ => None },
            }));
        }
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!("{}", status_table(&args.dir, &plan, meta.solved_success)?);
    Ok(())
}

fn pick_one(args: LibraryPickArgs) -> Result<()> {
    let picked = pick::pick(
        &args.dir,
        &args.goal,
        args.robot.as_deref(),
        args.task.as_deref(),
    )
    .map_err(classify)?;
    let path = args
        .references
        .export(&picked.run_dir)
        .map_err(classify_run_error)?;
    let g = &picked.entry.goal;
    println!(
        "picked {} (robot {}, task {}: roll {} deg, pitch {} deg, yaw {} deg, height {} m; \
         distance {:.3}{})",
        picked.entry.id,
        picked.entry.robot,
        picked.entry.task_name,
        g.roll_deg,
        g.pitch_deg,
        g.yaw_deg,
        g.height,
        picked.distance,
        picked.holdout.map_or(String::new(), |h| format!(
            ", held-out success {:.1}%",
            h * 100.0
        ))
    );
    println!("wrote {}", path.display());
    Ok(())
}

fn view(args: LibraryViewArgs) -> Result<()> {
    let path = hyq_gpu::library::gallery::gallery(&args.dir, args.out).map_err(classify)?;
    println!("wrote {}", path.display());
    Ok(())
}

fn merge_shards(args: LibraryMergeArgs) -> Result<()> {
    let report = merge::merge(&args.out, &args.shards).map_err(classify)?;
    println!(
        "merged {} shard director{} into {}: {} entries copied, {} already there",
        args.shards.len(),
        if args.shards.len() == 1 { "y" } else { "ies" },
        args.out.display(),
        report.copied.len(),
        report.kept.len()
    );
    for (what, ids) in [
        ("missing (no shard has started them)", &report.missing),
        ("failed", &report.failed),
        ("not finished", &report.unfinished),
    ] {
        if !ids.is_empty() {
            println!("{} {what}: {}", ids.len(), ids.join(", "));
        }
    }
    Ok(())
}
