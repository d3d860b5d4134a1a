//! `library merge OUT SHARD_DIR...`: the shards' entries gathered into one library directory.
//! Idempotent (merging again, or merging a shard's later state, changes only what changed); the
//! shards must come from one spec, and every entry's record must carry the task hash that spec
//! plans for it.

use std::path::{Path, PathBuf};

use crate::library::LibraryError;
use crate::library::dir::{self, EntryState, LibraryMeta};
use crate::library::plan::PlannedEntry;
use crate::run::{Checkpoint, RunError, write_atomic};

/// What a merge did and what it found missing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MergeReport {
    /// Entries copied into OUT (new there, or further along than OUT's copy).
    pub copied: Vec<String>,
    /// Entries OUT already held as the shards do.
    pub kept: Vec<String>,
    /// Entries no shard has started.
    pub missing: Vec<String>,
    /// Entries whose run failed, and ones started but not finished.
    pub failed: Vec<String>,
    pub unfinished: Vec<String>,
}

/// The parts of a plan entry that must agree between shards (paths may differ by machine).
fn key(e: &PlannedEntry) -> (&str, &str, usize, Option<&str>) {
    (&e.id, &e.task_hash, e.shard, e.source.as_deref())
}

fn merge_error(message: String) -> LibraryError {
    LibraryError::Merge(message)
}

/// An entry's run in one directory: its state and its checkpoint's bytes (what two copies of a
/// run must agree on).
struct Copy {
    from: PathBuf,
    state: EntryState,
    /// Its checkpoint without the wall times (two copies of one run differ only in those).
    checkpoint: Option<Checkpoint>,
    rank: (u8, usize),
}

fn without_wall_times(mut c: Checkpoint) -> Checkpoint {
    c.wall_seconds = 0.0;
    c.first_success_seconds = c.first_success_seconds.map(|_| 0.0);
    for r in &mut c.rows {
        r.wall_seconds = 0.0;
    }
    c
}

fn copy_of(dir: &Path, e: &PlannedEntry) -> Result<Option<Copy>, LibraryError> {
    let record = dir::load_record(dir, &e.id)?;
    if let Some(r) = &record
        && r.task_hash != e.task_hash
    {
        return Err(merge_error(format!(
            "entry '{}' in {} was run for another task (hash {} where the spec plans {}): it \
             does not belong to this library",
            e.id,
            dir.display(),
            short(&r.task_hash),
            short(&e.task_hash)
        )));
    }
    let state = dir::entry_state(dir, e)?;
    if record.is_none() && state == EntryState::NotStarted {
        return Ok(None);
    }
    let run_dir = dir::entry_dir(dir, &e.id);
    let checkpoint = if run_dir.join("checkpoint.json").is_file() {
        Some(without_wall_times(crate::run::load_checkpoint(&run_dir)?))
    } else {
        None
    };
    let rank = match &state {
        EntryState::Finished(r) => (3, r.rollouts),
        EntryState::Going { rollouts } => (2, *rollouts),
        EntryState::Failed(_) => (1, 0),
        EntryState::NotStarted => (0, 0),
    };
    Ok(Some(Copy {
        from: dir.to_path_buf(),
        state,
        checkpoint,
        rank,
    }))
}

fn short(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// Merges `shards` into `out` (made if new; a library directory of the same spec otherwise).
pub fn merge(out: &Path, shards: &[PathBuf]) -> Result<MergeReport, LibraryError> {
    if shards.is_empty() {
        return Err(merge_error("no shard directories given".into()));
    }
    let metas: Vec<LibraryMeta> = shards
        .iter()
        .map(|s| dir::load_meta(s))
        .collect::<Result<_, _>>()?;
    let plan = dir::load_plan(&shards[0])?;
    for (s, m) in shards.iter().zip(&metas).skip(1) {
        if m.spec_hash != metas[0].spec_hash || m.shards != metas[0].shards {
            return Err(merge_error(format!(
                "{} holds library '{}' ({} shards, spec {}), {} library '{}' ({} shards, spec {}): \
                 merge the shards of one spec",
                shards[0].display(),
                metas[0].name,
                metas[0].shards,
                short(&metas[0].spec_hash),
                s.display(),
                m.name,
                m.shards,
                short(&m.spec_hash)
            )));
        }
        let other = dir::load_plan(s)?;
        if other.iter().map(key).ne(plan.iter().map(key)) {
            return Err(merge_error(format!(
                "{} and {} hold different plans of the same spec",
                shards[0].display(),
                s.display()
            )));
        }
    }
    let write_error = |path: &Path, source: std::io::Error| {
        LibraryError::Run(RunError::Write {
            path: path.to_path_buf(),
            source,
        })
    };
    if out.join(dir::LIBRARY_FILE).exists() {
        let m = dir::load_meta(out)?;
        if m.spec_hash != metas[0].spec_hash {
            return Err(LibraryError::OtherSpec {
                dir: out.to_path_buf(),
                name: m.name,
            });
        }
        if m.shards != metas[0].shards || m.shard.is_some() {
            return Err(merge_error(format!(
                "{} holds {}, not a merge of {} shards",
                out.display(),
                dir::describe_shard(m.shard, m.shards),
                metas[0].shards
            )));
        }
    } else {
        if crate::run::is_taken(out) {
            return Err(LibraryError::NotALibrary(out.to_path_buf()));
        }
        let entries = out.join(dir::ENTRIES_DIR);
        std::fs::create_dir_all(&entries).map_err(|e| write_error(&entries, e))?;
        let spec = std::fs::read(shards[0].join(dir::SPEC_COPY)).map_err(|e| {
            merge_error(format!("{}: {e}", shards[0].join(dir::SPEC_COPY).display()))
        })?;
        write_atomic(&out.join(dir::SPEC_COPY), &spec)?;
        dir::write_json(&out.join(dir::PLAN_FILE), &plan)?;
        dir::write_json(
            &out.join(dir::LIBRARY_FILE),
            &LibraryMeta {
                shard: None,
                ..metas[0].clone()
            },
        )?;
    }
    let mut report = MergeReport::default();
    for e in &plan {
        let mut copies = vec![];
        for s in shards {
            if let Some(c) = copy_of(s, e)? {
                copies.push(c);
            }
        }
        // Two finished copies of one entry are one run: they must agree.
        let finished: Vec<&Copy> = copies.iter().filter(|c| c.rank.0 == 3).collect();
        if let Some(w) = finished
            .windows(2)
            .find(|w| w[0].checkpoint != w[1].checkpoint)
        {
            return Err(merge_error(format!(
                "entry '{}' finished differently in {} and {}",
                e.id,
                w[0].from.display(),
                w[1].from.display()
            )));
        }
        let here = copy_of(out, e)?;
        let best = copies.into_iter().max_by_key(|c| c.rank);
        let state = match (best, &here) {
            (None, None) => {
                report.missing.push(e.id.clone());
                continue;
            }
            (None, Some(h)) => h.state.clone(),
            (Some(b), Some(h)) if h.rank >= b.rank => {
                if h.rank.0 == 3 && b.rank.0 == 3 && h.checkpoint != b.checkpoint {
                    return Err(merge_error(format!(
                        "entry '{}' finished differently in {} and {}",
                        e.id,
                        out.display(),
                        b.from.display()
                    )));
                }
                report.kept.push(e.id.clone());
                h.state.clone()
            }
            (Some(b), here) => {
                if let Some(h) = here
                    && h.rank.0 == 3
                    && b.rank.0 == 3
                    && h.checkpoint != b.checkpoint
                {
                    return Err(merge_error(format!(
                        "entry '{}' finished differently in {} and {}",
                        e.id,
                        out.display(),
                        b.from.display()
                    )));
                }
                replace_entry(&b.from, out, &e.id)?;
                report.copied.push(e.id.clone());
                b.state
            }
        };
        match state {
            EntryState::Failed(_) => report.failed.push(e.id.clone()),
            EntryState::Going { .. } => report.unfinished.push(e.id.clone()),
            EntryState::NotStarted => report.missing.push(e.id.clone()),
            EntryState::Finished(_) => {}
        }
    }
    Ok(report)
}

/// Copies entry `id` (its run directory and record) from library `from` into `to`, replacing
/// what `to` held: built beside it and renamed into place.
fn replace_entry(from: &Path, to: &Path, id: &str) -> Result<(), LibraryError> {
    let entries = to.join(dir::ENTRIES_DIR);
    let staging = entries.join(format!(".{id}.merging"));
    let old = entries.join(format!(".{id}.replaced"));
    let io = |path: &Path, source: std::io::Error| {
        LibraryError::Run(RunError::Write {
            path: path.to_path_buf(),
            source,
        })
    };
    for leftover in [&staging, &old] {
        if leftover.exists() {
            std::fs::remove_dir_all(leftover).map_err(|e| io(leftover, e))?;
        }
    }
    let src = dir::entry_dir(from, id);
    if src.is_dir() {
        copy_dir(&src, &staging)?;
    }
    let target = dir::entry_dir(to, id);
    if target.exists() {
        std::fs::rename(&target, &old).map_err(|e| io(&target, e))?;
    }
    if staging.exists() {
        std::fs::rename(&staging, &target).map_err(|e| io(&target, e))?;
    }
    let record = dir::record_path(from, id);
    if record.is_file() {
        let bytes = std::fs::read(&record).map_err(|e| io(&record, e))?;
        write_atomic(&dir::record_path(to, id), &bytes)?;
    }
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(|e| io(&old, e))?;
    }
    Ok(())
}

/// A run directory's files, copied (its lock and temporaries left out).
fn copy_dir(src: &Path, dst: &Path) -> Result<(), LibraryError> {
    let io = |path: &Path, source: std::io::Error| {
        LibraryError::Run(RunError::Write {
            path: path.to_path_buf(),
            source,
        })
    };
    std::fs::create_dir_all(dst).map_err(|e| io(dst, e))?;
    for item in std::fs::read_dir(src).map_err(|e| io(src, e))? {
        let item = item.map_err(|e| io(src, e))?;
        let name = item.file_name();
        let name_text = name.to_string_lossy();
        if name_text == crate::run::lock::LOCK_FILE || crate::durable::is_temporary(&name_text) {
            continue;
        }
        let kind = item.file_type().map_err(|e| io(&item.path(), e))?;
        if kind.is_dir() {
            copy_dir(&item.path(), &dst.join(&name))?;
        } else if kind.is_file() {
            let bytes = std::fs::read(item.path()).map_err(|e| io(&item.path(), e))?;
            write_atomic(&dst.join(&name), &bytes)?;
        }
    }
    Ok(())
}
