//! A library directory: what `library run` writes and `status`, `pick`, `view` and `merge` read.
//!
//! - `library.json`: the spec's name and hash, the shard count it was planned for, and which
//!   shard this directory holds (none: every entry, or a merge of shards);
//! - `spec.toml`: the spec as given;
//! - `entries.json`: the plan, every entry of the spec (shard, goal, warm-start source, task hash);
//! - `entries/ID/`: entry ID's run directory, an ordinary run (`replay`, `export`, `view`,
//!   `optimize --resume` read it);
//! - `entries/ID.json`: the entry's record: its task hash, the entry whose motion it started from,
//!   and the error it failed with, if it failed.
//!
//! Every file is written to a temporary file and renamed: none is ever half-written.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::library::LibraryError;
use crate::library::plan::{Plan, PlannedEntry};
use crate::run::{self, RunError, write_atomic};

pub const LIBRARY_FILE: &str = "library.json";
pub const PLAN_FILE: &str = "entries.json";
pub const SPEC_COPY: &str = "spec.toml";
pub const ENTRIES_DIR: &str = "entries";

/// `library.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LibraryMeta {
    pub name: String,
    pub spec_hash: String,
    /// The shard count the plan is for.
    pub shards: usize,
    /// The shard this directory holds; None: all of them.
    pub shard: Option<usize>,
    /// The held-out success rate at which an entry counts as robustly solved.
    pub solved_success: f64,
    pub version: String,
}

/// `entries/ID.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EntryRecord {
    pub id: String,
    pub task_hash: String,
    /// The entry whose kept motion this one started from (None: from scratch).
    pub warm_from: Option<String>,
    /// Set when the entry's run failed (the library run goes on with the others).
    pub error: Option<String>,
}

/// What a finished entry's run kept.
#[derive(Clone, Debug, PartialEq)]
pub struct EntryResult {
    /// Rollouts of the whole run, and when the goal was first reached.
    pub rollouts: usize,
    pub first_success_rollouts: Option<usize>,
    pub wall_seconds: f64,
    /// Whether the kept motion reaches the goal (in the nominal world).
    pub goal: bool,
    /// Its held-out success rate, where it has one.
    pub holdout: Option<f64>,
    pub stop_reason: String,
    pub cost: f64,
}

/// Where an entry stands.
#[derive(Clone, Debug, PartialEq)]
pub enum EntryState {
    NotStarted,
    /// Started and not finished (going, or interrupted: `library run` resumes it).
    Going {
        rollouts: usize,
    },
    Finished(EntryResult),
    Failed(String),
}

impl EntryState {
    /// Whether it is finished with a motion that reaches its goal (a warm start's source).
    pub fn reached_goal(&self) -> bool {
        matches!(self, EntryState::Finished(r) if r.goal)
    }

    /// Whether it is robustly solved: the goal reached and, for a task with randomised worlds,
    /// held-out success of at least `solved_success`.
    pub fn solved(&self, entry: &PlannedEntry, solved_success: f64) -> bool {
        match self {
            EntryState::Finished(r) if r.goal => match (entry.robust, r.holdout) {
                (true, Some(rate)) => rate >= solved_success,
                _ => true,
            },
            _ => false,
        }
    }

    pub fn word(&self) -> &'static str {
        match self {
            EntryState::NotStarted => "pending",
            EntryState::Going { .. } => "started",
            EntryState::Finished(_) => "finished",
            EntryState::Failed(_) => "failed",
        }
    }
}

pub fn entry_dir(dir: &Path, id: &str) -> PathBuf {
    dir.join(ENTRIES_DIR).join(id)
}

pub fn record_path(dir: &Path, id: &str) -> PathBuf {
    dir.join(ENTRIES_DIR).join(format!("{id}.json"))
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, LibraryError> {
    let text = std::fs::read_to_string(path).map_err(|e| LibraryError::Corrupt {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| LibraryError::Corrupt {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), LibraryError> {
    let text = serde_json::to_string_pretty(value).expect("library files serialise");
    write_atomic(path, text.as_bytes()).map_err(LibraryError::Run)
}

pub fn load_meta(dir: &Path) -> Result<LibraryMeta, LibraryError> {
    let path = dir.join(LIBRARY_FILE);
    if !path.is_file() {
        return Err(LibraryError::NotALibrary(dir.to_path_buf()));
    }
    read_json(&path)
}

pub fn load_plan(dir: &Path) -> Result<Vec<PlannedEntry>, LibraryError> {
    read_json(&dir.join(PLAN_FILE))
}

pub fn load_record(dir: &Path, id: &str) -> Result<Option<EntryRecord>, LibraryError> {
    let path = record_path(dir, id);
    if !path.exists() {
        return Ok(None);
    }
    read_json(&path).map(Some)
}

/// Makes (or checks) the library directory for `plan` and `shard`: a directory of another spec
/// or another shard is refused.
pub fn prepare(
    dir: &Path,
    plan: &Plan,
    shard: Option<usize>,
    spec_text: &str,
) -> Result<(), LibraryError> {
    let meta = LibraryMeta {
        name: plan.spec.name.clone(),
        spec_hash: plan.spec.hash.clone(),
        shards: plan.shards,
        shard,
        solved_success: plan.spec.solved_success,
        version: env!("CARGO_PKG_VERSION").to_string(),
    };
    if dir.join(LIBRARY_FILE).exists() {
        let old = load_meta(dir)?;
        if old.spec_hash != meta.spec_hash {
            return Err(LibraryError::OtherSpec {
                dir: dir.to_path_buf(),
                name: old.name,
            });
        }
        if old.shard != shard || old.shards != meta.shards {
            return Err(LibraryError::OtherShard {
                dir: dir.to_path_buf(),
                holds: describe_shard(old.shard, old.shards),
                asked: describe_shard(shard, meta.shards),
            });
        }
        return Ok(());
    }
    if run::is_taken(dir) && !holds_only_library_files(dir) {
        return Err(LibraryError::NotALibrary(dir.to_path_buf()));
    }
    let entries = dir.join(ENTRIES_DIR);
    std::fs::create_dir_all(&entries).map_err(|source| {
        LibraryError::Run(RunError::Write {
            path: entries.clone(),
            source,
        })
    })?;
    write_atomic(&dir.join(SPEC_COPY), spec_text.as_bytes()).map_err(LibraryError::Run)?;
    write_json(&dir.join(PLAN_FILE), &plan.entries)?;
    // Last: a directory with library.json is a library whose plan is on disk.
    write_json(&dir.join(LIBRARY_FILE), &meta)
}

/// Whether `dir` holds nothing but what `prepare` writes before `library.json` (a library run
/// killed while it made the directory), so that it may be made again.
pub fn holds_only_library_files(dir: &Path) -> bool {
    let Ok(items) = std::fs::read_dir(dir) else {
        return false;
    };
    items.flatten().all(|item| {
        let name = item.file_name().to_string_lossy().to_string();
        let empty_dir = |p: &Path| std::fs::read_dir(p).is_ok_and(|mut d| d.next().is_none());
        match name.as_str() {
            ENTRIES_DIR => empty_dir(&item.path()),
            SPEC_COPY | PLAN_FILE | crate::run::lock::LOCK_FILE => true,
            other => crate::durable::is_temporary(other),
        }
    })
}

pub fn describe_shard(shard: Option<usize>, shards: usize) -> String {
    match shard {
        Some(i) => format!("shard {i}/{shards}"),
        None if shards == 1 => "every entry".into(),
        None => format!("every entry (planned for {shards} shards)"),
    }
}

/// Where entry `e` stands in library directory `dir` (failed, if its record says so).
pub fn entry_state(dir: &Path, e: &PlannedEntry) -> Result<EntryState, LibraryError> {
    let record = load_record(dir, &e.id)?;
    if let Some(r) = &record
        && let Some(err) = &r.error
    {
        return Ok(EntryState::Failed(err.clone()));
    }
    run_state(dir, e)
}

/// Where entry `e`'s run stands, whatever its record says (a failed entry is tried again from
/// here: started if its run has begun, else not).
pub fn run_state(dir: &Path, e: &PlannedEntry) -> Result<EntryState, LibraryError> {
    let run_dir = entry_dir(dir, &e.id);
    if !run_dir.join("run.json").is_file() {
        return Ok(EntryState::NotStarted);
    }
    if !run_dir.join("checkpoint.json").is_file() {
        return Ok(EntryState::Going { rollouts: 0 });
    }
    let ck = run::load_checkpoint(&run_dir).map_err(LibraryError::Run)?;
    let rollouts = ck.rows.last().map_or(0, |r| r.rollouts);
    let Some(reason) = ck.stop_reason.clone() else {
        return Ok(EntryState::Going { rollouts });
    };
    if ck.chosen.is_none() {
        // It ended with no candidate kept (a staged run whose nominal stage missed its goal).
        return Ok(EntryState::Finished(EntryResult {
            rollouts,
            first_success_rollouts: ck.first_success_rollouts,
            wall_seconds: ck.wall_seconds,
            goal: false,
            holdout: None,
            stop_reason: reason,
            cost: f64::INFINITY,
        }));
    }
    // Its results are written after the last checkpoint: until they are, it is not finished.
    let holdout_path = run_dir.join("robustness.json");
    if !run_dir.join("best.json").is_file() || !run_dir.join("best_trajectory.csv").is_file() {
        return Ok(EntryState::Going { rollouts });
    }
    let best = run::load_best(&run_dir).map_err(LibraryError::Run)?;
    if best.stop_reason.as_ref() != Some(&reason) {
        // The best of an earlier interruption: the finished run's is not written yet.
        return Ok(EntryState::Going { rollouts });
    }
    let meta = run::load_meta(&run_dir).map_err(LibraryError::Run)?;
    let holdout = if holdout_path.is_file() {
        Some(
            run::robustness::load_report(&holdout_path)
                .map_err(LibraryError::Run)?
                .success_rate,
        )
    } else {
        if e.robust && meta.holdout > 0 {
            return Ok(EntryState::Going { rollouts });
        }
        None
    };
    Ok(EntryState::Finished(EntryResult {
        rollouts,
        first_success_rollouts: ck.first_success_rollouts,
        wall_seconds: ck.wall_seconds,
        goal: best.success,
        holdout,
        stop_reason: reason,
        cost: best.cost,
    }))
}
