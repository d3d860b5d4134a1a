//! `library run`: the shard to take, the library's progress, and the run itself.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Result;

use hyq_gpu::library::dir::{self, EntryState};
use hyq_gpu::library::run::{LibraryEvent, LibraryOptions, Shard, plan_for, shard_entries};
use hyq_gpu::library::spec::LibrarySpec;
use hyq_gpu::task::problem::Problem;

use super::super::make_backend;
use super::super::progress::Interrupts;
use super::{classify, status_table};
use crate::args::BackendArg;
use crate::args::library::LibraryRunArgs;
use crate::{Interrupted, bad_input};

/// The shard from `--shard`, else from a Slurm array task's or an Indexed Job's environment.
fn shard_from(args: &LibraryRunArgs, spec_shards: Option<usize>) -> Result<Option<Shard>> {
    if let Some((index, count)) = args.shard {
        return Ok(Some(Shard { index, count }));
    }
    let var = |name: &str| -> Result<Option<usize>> {
        match std::env::var(name) {
            Err(_) => Ok(None),
            Ok(v) => v
                .trim()
                .parse()
                .map(Some)
                .map_err(|_| bad_input(anyhow::anyhow!("{name} is '{v}', not a whole number"))),
        }
    };
    let positive = |name: &str, n: usize| -> Result<usize> {
        if n == 0 {
            Err(bad_input(anyhow::anyhow!(
                "{name} is 0: there is at least one shard"
            )))
        } else {
            Ok(n)
        }
    };
    if let Some(index) = var("SLURM_ARRAY_TASK_ID")? {
        // The array index is the shard; N is the spec's (or --shards), else the array's size (an
        // array resubmitted for one index, `--array=2`, has a size of 1: name N then).
        let count = match args.shards.or(spec_shards) {
            Some(n) => n,
            None => var("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                bad_input(anyhow::anyhow!(
                    "SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT: give --shard I/N"
                ))
            })?,
        };
        let count = positive("the shard count", count)?;
        eprintln!("shard {index}/{count} (from SLURM_ARRAY_TASK_ID)");
        return Ok(Some(Shard { index, count }));
    }
    if let Some(index) = var("JOB_COMPLETION_INDEX")? {
        let count = args.shards.or(spec_shards).ok_or_else(|| {
            bad_input(anyhow::anyhow!(
                "JOB_COMPLETION_INDEX is set but the shard count is not known: give --shards N \
                 or `shards = N` in the spec"
            ))
        })?;
        let count = positive("the shard count", count)?;
        eprintln!("shard {index}/{count} (from JOB_COMPLETION_INDEX)");
        return Ok(Some(Shard { index, count }));
    }
    Ok(None)
}

/// Progress of a library: one bar over the budgets of the shard's entries (an entry that ends
/// counts its whole budget), or a line per entry started and ended and at most one status line
/// every 10 s.
struct LibraryProgress {
    bar: Option<indicatif::ProgressBar>,
    started: Instant,
    budgets: std::collections::HashMap<String, usize>,
    done_rollouts: std::collections::HashMap<String, usize>,
    finished_budget: usize,
    rollouts_this_run: usize,
    entries: usize,
    ended: usize,
    reached: usize,
    /// Robustly solved: the goal, and held-out success of at least the spec's `solved_success`.
    solved: usize,
    going: usize,
    last_line: Instant,
    planned: std::collections::HashMap<String, hyq_gpu::library::plan::PlannedEntry>,
    solved_success: f64,
}

impl LibraryProgress {
    fn line(&mut self, text: String) {
        match &self.bar {
            Some(b) => b.println(text),
            None => eprintln!("{text}"),
        }
    }

    /// The status: on the bar, or as a line at most every 10 s and after every entry that ends.
    fn refresh(&mut self, entry_ended: bool) {
        let rate = self.rollouts_this_run as f64 / self.started.elapsed().as_secs_f64().max(1e-3);
        let position = self.finished_budget + self.done_rollouts.values().sum::<usize>();
        let total: usize = self.budgets.values().sum();
        // Entries stop at their goals, most before their budgets: an upper bound.
        let seconds = total.saturating_sub(position) as f64 / rate;
        let left = if self.rollouts_this_run > 0 && seconds.is_finite() {
            format!(", at most {:.0} min left", (seconds / 60.0).ceil())
        } else {
            String::new()
        };
        let message = format!(
            "{}/{} entries ended ({} reached the goal, {} solved), {} going, {:.0} rollouts/s{left}",
            self.ended, self.entries, self.reached, self.solved, self.going, rate
        );
        match &self.bar {
            Some(b) => {
                b.set_position(position as u64);
                b.set_message(message);
            }
            None => {
                if entry_ended || self.last_line.elapsed().as_secs_f64() >= 10.0 {
                    self.last_line = Instant::now();
                    eprintln!("{message}");
                }
            }
        }
    }

    fn event(&mut self, event: LibraryEvent) {
        let ended = matches!(event, LibraryEvent::Ended { .. });
        match event {
            LibraryEvent::Started {
                id,
                warm_from,
                resumed,
            } => {
                self.going += 1;
                let how = match (resumed, warm_from) {
                    (true, _) => "resumed".to_string(),
                    (false, Some(w)) => format!("started from {w}'s motion"),
                    (false, None) => "started from scratch".to_string(),
                };
                self.line(format!("{id}: {how}"));
            }
            LibraryEvent::Generation { id, row } => {
                let before = self.done_rollouts.insert(id.to_string(), row.rollouts);
                self.rollouts_this_run += row.rollouts - before.unwrap_or(row.rollouts);
            }
            LibraryEvent::Ended { id, state } => {
                self.going = self.going.saturating_sub(1);
                self.done_rollouts.remove(id);
                self.count(id, state);
                self.line(format!("{id}: {}", describe(state)));
            }
        }
        self.refresh(ended);
    }

    /// Counts a finished entry (one that ended now, or before this library run started).
    fn count(&mut self, id: &str, state: &EntryState) {
        if let EntryState::Finished(r) = state {
            self.ended += 1;
            self.finished_budget += self.budgets.get(id).copied().unwrap_or(0);
            self.reached += usize::from(r.goal);
            if let Some(e) = self.planned.get(id) {
                self.solved += usize::from(state.solved(e, self.solved_success));
            }
        }
    }
}

fn describe(state: &EntryState) -> String {
    match state {
        EntryState::NotStarted => "pending".into(),
        EntryState::Going { rollouts } => format!("stopped at {rollouts} rollouts (resumable)"),
        EntryState::Failed(e) => format!("failed: {e}"),
        EntryState::Finished(r) => format!(
            "{} after {} rollouts ({:.1} s){}",
            if r.goal {
                "goal reached"
            } else {
                "goal not reached"
            },
            r.rollouts,
            r.wall_seconds,
            r.holdout.map_or(String::new(), |h| format!(
                ", held-out success {:.1}%",
                h * 100.0
            ))
        ),
    }
}

pub fn run_library(args: LibraryRunArgs) -> Result<()> {
    let spec = LibrarySpec::load(&args.spec).map_err(classify)?;
    let shard = shard_from(&args, spec.shards)?;
    let (plan, text) = plan_for(&args.spec, shard).map_err(classify)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/library-{}", spec.name)));
    let mine = shard_entries(&plan, shard);
    // The backend for the largest generation of any entry, on the robot of the first.
    let first = mine.first().map(|&i| &plan.tasks[i]);
    let Some(first) = first else {
        // An empty shard still leaves its directory, for `library merge`.
        dir::prepare(&out, &plan, shard.map(|s| s.index), &text).map_err(classify)?;
        println!(
            "{}: no entries of {} entries fall in {}",
            spec.name,
            plan.entries.len(),
            dir::describe_shard(shard.map(|s| s.index), plan.shards)
        );
        return Ok(());
    };
    let problem = Problem::new(first).map_err(bad_input)?;
    let largest = mine
        .iter()
        .map(|&i| hyq_gpu::run::plan::largest_batch(&plan.tasks[i]))
        .max()
        .unwrap_or(1);
    let mut backend = make_backend(
        args.backend.unwrap_or(BackendArg::Auto),
        args.cpu.threads,
        args.cpu.lanes,
        &problem,
        largest,
    )?;
    drop(problem);
    eprintln!(
        "library {}: {} of {} entries ({}), at most {} at once, {} backend; writing {}",
        spec.name,
        mine.len(),
        plan.entries.len(),
        dir::describe_shard(shard.map(|s| s.index), plan.shards),
        args.parallel,
        backend.name(),
        out.display()
    );
    let budgets = mine
        .iter()
        .map(|&i| (plan.entries[i].id.clone(), plan.tasks[i].search.max_evals))
        .collect::<std::collections::HashMap<_, _>>();
    let total: usize = budgets.values().sum();
    use std::io::IsTerminal;
    let bar = (!args.no_progress_bar && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(total as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30.cyan/blue} {pos}/{len} rollouts of the budgets  {msg}  ETA {eta}",
            )
            .expect("valid template"),
        );
        b
    });
    let mut progress = LibraryProgress {
        bar,
        started: Instant::now(),
        budgets,
        done_rollouts: Default::default(),
        finished_budget: 0,
        rollouts_this_run: 0,
        entries: mine.len(),
        ended: 0,
        reached: 0,
        solved: 0,
        going: 0,
        last_line: Instant::now(),
        planned: mine
            .iter()
            .map(|&i| (plan.entries[i].id.clone(), plan.entries[i].clone()))
            .collect(),
        solved_success: spec.solved_success,
    };
    // Entries a library run before this one finished count from the start (a resumed library).
    for &i in &mine {
        let e = &plan.entries[i];
        if let Ok(state) = dir::entry_state(&out, e) {
            progress.count(&e.id, &state);
        }
    }
    let progress = Mutex::new(progress);
    drop(plan);
    let interrupts = Interrupts::install()?;
    let opts = LibraryOptions {
        spec: args.spec.clone(),
        out: out.clone(),
        shard,
        parallel: args.parallel,
        warm_from: args.warm_from.clone(),
    };
    let result = hyq_gpu::library::run::run_library(
        &opts,
        backend.as_mut(),
        &|event| {
            progress
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .event(event)
        },
        &|| interrupts.caught().is_some(),
    );
    if let Some(b) = &progress.lock().unwrap_or_else(|e| e.into_inner()).bar {
        b.finish_and_clear();
    }
    let states = result.map_err(classify)?;
    // The plan as the run wrote it (entries.json), not planned a third time.
    let entries = dir::load_plan(&out).map_err(classify)?;
    println!("{}", status_table(&out, &entries, spec.solved_success)?);
    if let Some((name, code)) = interrupts.caught() {
        let shard_flag = args
            .shard
            .map_or(String::new(), |(i, n)| format!(" --shard {i}/{n}"));
        return Err(anyhow::Error::new(Interrupted {
            code,
            message: format!(
                "interrupted by {name}: every entry going wrote its checkpoint; continue with \
                 `hyq-gpu library run {} --out {}{shard_flag}`",
                args.spec.display(),
                out.display()
            ),
        }));
    }
    let failed = states
        .iter()
        .filter(|(_, s)| matches!(s, EntryState::Failed(_)))
        .count();
    if failed > 0 {
        anyhow::bail!(
            "{failed} entr{} failed (see above); `library run` again tries them again",
            if failed == 1 { "y" } else { "ies" }
        );
    }
    Ok(())
}
