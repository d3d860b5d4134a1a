//! Warm starts from other library directories (`library run --warm-from DIR`): the shards of the
//! same cluster run beside this one, or an earlier library. An entry that its own shard's plan
//! would start from scratch starts instead from the nearest entry (in goal space) of its group
//! that has reached its goal there when it starts. What it finds depends on what the others had
//! finished by then, so such a library is not a function of its spec alone.

use std::path::{Path, PathBuf};

use crate::library::dir;
use crate::library::plan::PlannedEntry;

/// The library directories `dirs` stand for: each one that is a library, and of each that is
/// not, its subfolders that are (a cluster run's OUT/shards), in name order; `own` left out.
pub fn libraries(dirs: &[PathBuf], own: &Path) -> Vec<PathBuf> {
    let own = own.canonicalize().ok();
    let mut found = vec![];
    for d in dirs {
        if d.join(dir::LIBRARY_FILE).is_file() {
            found.push(d.clone());
            continue;
        }
        let mut subs: Vec<PathBuf> = std::fs::read_dir(d)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.join(dir::LIBRARY_FILE).is_file())
            .collect();
        subs.sort();
        found.extend(subs);
    }
    found.retain(|d| d.canonicalize().ok() != own);
    found.dedup();
    found
}

/// The run directory (DIR/entries/ID) of the nearest entry of `entry`'s group (the first of
/// equals) that has reached its goal in one of `libraries`. A library that cannot be read now
/// (being written, another program's folder) is passed over: another shard's trouble is not this
/// one's.
pub fn nearest_solved(libraries: &[PathBuf], entry: &PlannedEntry) -> Option<PathBuf> {
    let mut best: Option<(f64, PathBuf)> = None;
    for lib in libraries {
        let Ok(plan) = dir::load_plan(lib) else {
            continue;
        };
        for p in plan
            .iter()
            .filter(|p| p.group == entry.group && p.robust == entry.robust)
        {
            let d = p.goal.distance(&entry.goal);
            // Only a nearer one is worth reading the state of.
            if best.as_ref().is_none_or(|(bd, _)| d < *bd)
                && dir::entry_state(lib, p).is_ok_and(|s| s.reached_goal())
            {
                best = Some((d, dir::entry_dir(lib, &p.id)));
            }
        }
    }
    best.map(|(_, run_dir)| run_dir)
}
