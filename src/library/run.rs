//! `library run`: every entry of a spec (or of one shard of it), many at once on one backend
//! (`run::many::run_fed`: their generations evaluated together), each warm-started from the
//! planned source once that has finished. A killed library run, started again, resumes: finished
//! entries are kept, interrupted ones continue from their checkpoints, the rest start as planned.

use std::path::{Path, PathBuf};

use crate::backend::Backend;
use crate::library::LibraryError;
use crate::library::dir::{self, EntryRecord, EntryState};
use crate::library::plan::{Plan, PlannedEntry};
use crate::library::spec::LibrarySpec;
use crate::run::many::{Feed, RunStart, run_fed};
use crate::run::{Checkpoint, GenerationRow, OptimizeOptions, RunError, RunOutcome};

/// Which entries a run takes: all, or shard `index` of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// Options of `library run`.
#[derive(Clone, Debug)]
pub struct LibraryOptions {
    pub spec: PathBuf,
    pub out: PathBuf,
    pub shard: Option<Shard>,
    /// Entries going at once.
    pub parallel: usize,
    /// Other library directories (or folders of them, such as a cluster run's OUT/shards) whose
    /// solved entries may warm-start an entry that this plan would start from scratch.
    pub warm_from: Vec<PathBuf>,
}

/// What happens during a library run, for a progress display.
pub enum LibraryEvent<'a> {
    /// An entry started (or resumed), with the entry whose motion it starts from.
    Started {
        id: &'a str,
        warm_from: Option<&'a str>,
        resumed: bool,
    },
    Generation {
        id: &'a str,
        row: &'a GenerationRow,
    },
    Ended {
        id: &'a str,
        state: &'a EntryState,
    },
}

/// Reads the spec and plans it for `shard`: the shard count is the spec's (a different
/// `--shard` count is refused), else the shard's, else 1.
pub fn plan_for(spec_path: &Path, shard: Option<Shard>) -> Result<(Plan, String), LibraryError> {
    let text = std::fs::read_to_string(spec_path).map_err(|source| LibraryError::Read {
        path: spec_path.to_path_buf(),
        source,
    })?;
    let spec = LibrarySpec::load(spec_path)?;
    let count = match (spec.shards, shard) {
        (Some(n), Some(s)) if n != s.count => {
            return Err(LibraryError::BadShard(format!(
                "the spec is planned for {n} shards (its `shards`), not {}",
                s.count
            )));
        }
        (Some(n), _) => n,
        (None, Some(s)) => s.count,
        (None, None) => 1,
    };
    if let Some(s) = shard
        && s.index >= s.count
    {
        return Err(LibraryError::BadShard(format!(
            "shard {} of {}: shards are numbered 0 to {}",
            s.index,
            s.count,
            s.count - 1
        )));
    }
    Ok((Plan::new(spec, count)?, text))
}

/// The entries of `plan` that `shard` takes, as indices.
pub fn shard_entries(plan: &Plan, shard: Option<Shard>) -> Vec<usize> {
    (0..plan.entries.len())
        .filter(|&i| shard.is_none_or(|s| plan.entries[i].shard == s.index))
        .collect()
}

/// Runs the library; returns every entry's state at the end (in the spec's order, the shard's
/// entries only). `stop` is asked after every generation: true interrupts every entry going (each
/// resumable) and starts no more.
pub fn run_library(
    opts: &LibraryOptions,
    backend: &mut dyn Backend,
    on_event: &(dyn Fn(LibraryEvent) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<(String, EntryState)>, LibraryError> {
    let (plan, text) = plan_for(&opts.spec, opts.shard)?;
    // A folder of something else is refused before anything (a lock file) is put in it.
    if !opts.out.join(dir::LIBRARY_FILE).exists()
        && crate::run::is_taken(&opts.out)
        && !dir::holds_only_library_files(&opts.out)
    {
        return Err(LibraryError::NotALibrary(opts.out.clone()));
    }
    std::fs::create_dir_all(&opts.out).map_err(|source| {
        LibraryError::Run(RunError::Write {
            path: opts.out.clone(),
            source,
        })
    })?;
    // One library run per directory at a time (each entry's run has its own lock besides).
    let _lock = crate::run::RunLock::acquire(&opts.out)?;
    dir::prepare(&opts.out, &plan, opts.shard.map(|s| s.index), &text)?;
    let mine = shard_entries(&plan, opts.shard);
    let mut states = vec![None; plan.entries.len()];
    for &i in &mine {
        // An entry that failed in an earlier library run is tried again.
        states[i] = Some(dir::run_state(&opts.out, &plan.entries[i])?);
    }
    let mut feed = LibraryFeed {
        plan: &plan,
        out: &opts.out,
        warm_from: &opts.warm_from,
        mine: &mine,
        states,
        queued: vec![false; plan.entries.len()],
        runs: vec![],
        stop,
        on_event,
        error: None,
    };
    let ids: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(vec![]);
    let on_generation = |i: usize, row: &GenerationRow, _: &Checkpoint| {
        let id = ids.lock().unwrap_or_else(|e| e.into_inner())[i].clone();
        on_event(LibraryEvent::Generation { id: &id, row });
        !stop()
    };
    // The feed names each run it starts; the callback needs the names by run number.
    let mut named = NamedFeed {
        inner: &mut feed,
        ids: &ids,
    };
    run_fed(&mut named, opts.parallel.max(1), backend, &on_generation);
    if let Some(e) = feed.error.take() {
        return Err(e);
    }
    Ok(mine
        .iter()
        .map(|&i| {
            (
                plan.entries[i].id.clone(),
                feed.states[i].clone().expect("a shard's entry has a state"),
            )
        })
        .collect())
}

struct NamedFeed<'a, 'b> {
    inner: &'a mut LibraryFeed<'b>,
    ids: &'a std::sync::Mutex<Vec<String>>,
}

impl Feed for NamedFeed<'_, '_> {
    fn next(&mut self) -> Option<RunStart> {
        let start = self.inner.next()?;
        let entry = *self.inner.runs.last().expect("next records its entry");
        self.ids
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(self.inner.plan.entries[entry].id.clone());
        Some(start)
    }

    fn ended(&mut self, i: usize, outcome: Result<RunOutcome, RunError>) {
        self.inner.ended(i, outcome)
    }
}

struct LibraryFeed<'a> {
    plan: &'a Plan,
    out: &'a Path,
    /// `--warm-from`'s directories.
    warm_from: &'a [PathBuf],
    /// The entries this run takes.
    mine: &'a [usize],
    states: Vec<Option<EntryState>>,
    /// Entries handed to a run (going or ended in this library run).
    queued: Vec<bool>,
    /// Each run's entry.
    runs: Vec<usize>,
    stop: &'a (dyn Fn() -> bool + Sync),
    on_event: &'a (dyn Fn(LibraryEvent) + Sync),
    /// A failure of the library itself (not of an entry's run), which ends it.
    error: Option<LibraryError>,
}

/// Where an entry starts: from scratch, from an entry's motion, or not yet (its source has not
/// finished).
enum Warm {
    Cold,
    From(usize),
    Wait,
}

impl LibraryFeed<'_> {
    fn source(&self, i: usize) -> Warm {
        let mut at = i;
        while let Some(src) = &self.plan.entries[at].source {
            let s = self.plan.index(src).expect("a planned source is an entry");
            match &self.states[s] {
                Some(state @ EntryState::Finished(_)) if state.reached_goal() => {
                    return Warm::From(s);
                }
                Some(EntryState::Finished(_)) | Some(EntryState::Failed(_)) => at = s,
                // Outside this shard: the plan has no such source.
                None => at = s,
                Some(_) => return Warm::Wait,
            }
        }
        Warm::Cold
    }

    fn start(&mut self, i: usize) -> Result<Option<RunStart>, LibraryError> {
        let e = &self.plan.entries[i];
        let run_dir = dir::entry_dir(self.out, &e.id);
        match &self.states[i] {
            Some(EntryState::Going { .. }) => {
                let record = dir::load_record(self.out, &e.id)?;
                let warm = record.as_ref().and_then(|r| r.warm_from.clone());
                // A failure recorded by an earlier library run is tried again: cleared here.
                if let Some(r) = record.filter(|r| r.error.is_some()) {
                    dir::write_json(
                        &dir::record_path(self.out, &e.id),
                        &EntryRecord { error: None, ..r },
                    )?;
                }
                (self.on_event)(LibraryEvent::Started {
                    id: &e.id,
                    warm_from: warm.as_deref(),
                    resumed: true,
                });
                return Ok(Some(RunStart::Resume(run_dir)));
            }
            Some(EntryState::NotStarted) => {}
            _ => return Ok(None),
        }
        let mut task = self.plan.tasks[i].clone();
        let mut initial_params = None;
        let mut warm_from = None;
        match self.source(i) {
            Warm::Wait => return Ok(None),
            Warm::From(s) => {
                let id = &self.plan.entries[s].id;
                let best = crate::run::load_best(&dir::entry_dir(self.out, id))
                    .map_err(LibraryError::Run)?;
                initial_params = Some(best.params);
                warm_from = Some(id.clone());
            }
            Warm::Cold if self.plan.spec.warm_start && !self.warm_from.is_empty() => {
                // The nearest solved entry of another shard (or library), as it stands now.
                let libraries = crate::library::neighbours::libraries(self.warm_from, self.out);
                let found = crate::library::neighbours::nearest_solved(&libraries, e);
                // One whose kept motion cannot be read (yet) is as none found; the record names
                // its run directory.
                if let Some((run_dir, best)) =
                    found.and_then(|d| crate::run::load_best(&d).ok().map(|b| (d, b)))
                {
                    initial_params = Some(best.params);
                    warm_from = Some(run_dir.display().to_string());
                }
            }
            Warm::Cold => {}
        }
        if initial_params.is_some() {
            // The source's motion stands for the stages that lead up to the full ranges.
            task.warm_start(self.plan.spec.warm_sigma0);
        }
        // A failure recorded by an earlier library run is tried again.
        dir::write_json(
            &dir::record_path(self.out, &e.id),
            &EntryRecord {
                id: e.id.clone(),
                task_hash: e.task_hash.clone(),
                warm_from: warm_from.clone(),
                error: None,
            },
        )?;
        (self.on_event)(LibraryEvent::Started {
            id: &e.id,
            warm_from: warm_from.as_deref(),
            resumed: false,
        });
        let force = run_dir.exists();
        Ok(Some(RunStart::New(Box::new(OptimizeOptions {
            task,
            out: run_dir,
            seed: e.seed,
            // A run killed before its run.json left some of its files: they are replaced
            // (`optimize` still refuses a folder with anything else in it).
            force,
            stop_on_success: true,
            active_cma: true,
            holdout: self.plan.spec.holdout,
            initial_params,
        }))))
    }
}

impl Feed for LibraryFeed<'_> {
    fn next(&mut self) -> Option<RunStart> {
        if (self.stop)() || self.error.is_some() {
            return None;
        }
        for k in 0..self.mine.len() {
            let i = self.mine[k];
            if self.queued[i] {
                continue;
            }
            match self.start(i) {
                Ok(Some(start)) => {
                    self.queued[i] = true;
                    self.runs.push(i);
                    return Some(start);
                }
                Ok(None) => {}
                Err(e) => {
                    self.error = Some(e);
                    return None;
                }
            }
        }
        None
    }

    fn ended(&mut self, run: usize, outcome: Result<RunOutcome, RunError>) {
        let i = self.runs[run];
        let e = &self.plan.entries[i];
        let state = match outcome {
            Ok(_) | Err(RunError::Finished(..)) => dir::entry_state(self.out, e),
            Err(err) => {
                let message = anyhow_chain(&err);
                let record =
                    dir::load_record(self.out, &e.id)
                        .ok()
                        .flatten()
                        .unwrap_or(EntryRecord {
                            id: e.id.clone(),
                            task_hash: e.task_hash.clone(),
                            warm_from: None,
                            error: None,
                        });
                let written = dir::write_json(
                    &dir::record_path(self.out, &e.id),
                    &EntryRecord {
                        error: Some(message.clone()),
                        ..record
                    },
                );
                written.map(|_| EntryState::Failed(message))
            }
        };
        match state {
            Ok(state) => {
                (self.on_event)(LibraryEvent::Ended {
                    id: &e.id,
                    state: &state,
                });
                // An interrupted entry is not queued again in this library run (`stop` ends it).
                self.states[i] = Some(state);
            }
            Err(err) => {
                self.error.get_or_insert(err);
            }
        }
    }
}

/// An error and its causes, one line.
fn anyhow_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// The entries of `plan` with their states in library directory `dir` (every entry of the
/// plan; entries of other shards as `NotStarted` where the directory holds no run of theirs).
pub fn states(dir: &Path, plan: &[PlannedEntry]) -> Result<Vec<EntryState>, LibraryError> {
    plan.iter().map(|e| dir::entry_state(dir, e)).collect()
}
