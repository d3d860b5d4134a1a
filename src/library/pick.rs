//! `library pick`: the solved entry nearest to a goal (`pitch=-45,height=0.8`), on a robot.

use std::path::{Path, PathBuf};

use crate::library::LibraryError;
use crate::library::dir::{self, EntryState};
use crate::library::plan::{ANGLE_UNIT_DEG, HEIGHT_UNIT_M, PlannedEntry};

/// A goal to pick for: the coordinates given (the others do not count).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GoalQuery {
    pub roll_deg: Option<f64>,
    pub pitch_deg: Option<f64>,
    pub yaw_deg: Option<f64>,
    pub height: Option<f64>,
}

impl std::str::FromStr for GoalQuery {
    type Err = String;

    /// `pitch=-45,height=0.8` (roll, pitch, yaw in degrees, height in m; `pitch_deg` etc. too).
    fn from_str(s: &str) -> Result<Self, String> {
        let mut q = GoalQuery::default();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (k, v) = part
                .split_once('=')
                .ok_or_else(|| format!("'{part}' is not NAME=VALUE (e.g. pitch=-45,height=0.8)"))?;
            let x: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| format!("'{v}' in '{part}' is not a finite number"))?;
            let slot = match k.trim() {
                "roll" | "roll_deg" => &mut q.roll_deg,
                "pitch" | "pitch_deg" => &mut q.pitch_deg,
                "yaw" | "yaw_deg" => &mut q.yaw_deg,
                "height" => &mut q.height,
                other => {
                    return Err(format!(
                        "unknown goal coordinate '{other}': use roll, pitch, yaw (deg) or height (m)"
                    ));
                }
            };
            if slot.replace(x).is_some() {
                return Err(format!("'{}' is given twice", k.trim()));
            }
        }
        if q == GoalQuery::default() {
            return Err("no goal coordinates: give e.g. pitch=-45,height=0.8".into());
        }
        Ok(q)
    }
}

impl GoalQuery {
    /// The distance to an entry's goal in goal space's units, over the coordinates given.
    pub fn distance(&self, e: &PlannedEntry) -> f64 {
        let term = |q: Option<f64>, x: f64, unit: f64| q.map_or(0.0, |q| ((q - x) / unit).powi(2));
        (term(self.roll_deg, e.goal.roll_deg, ANGLE_UNIT_DEG)
            + term(self.pitch_deg, e.goal.pitch_deg, ANGLE_UNIT_DEG)
            + term(self.yaw_deg, e.goal.yaw_deg, ANGLE_UNIT_DEG)
            + term(self.height, e.goal.height, HEIGHT_UNIT_M))
        .sqrt()
    }
}

/// The chosen entry.
#[derive(Clone, Debug)]
pub struct Picked {
    pub entry: PlannedEntry,
    pub run_dir: PathBuf,
    pub distance: f64,
    pub holdout: Option<f64>,
}

/// The solved entry of `dir` nearest to `goal` (of `robot` and `task` where given; ties: the
/// first in the spec).
pub fn pick(
    dir: &Path,
    goal: &GoalQuery,
    robot: Option<&str>,
    task: Option<&str>,
) -> Result<Picked, LibraryError> {
    let meta = dir::load_meta(dir)?;
    let plan = dir::load_plan(dir)?;
    let mut best: Option<Picked> = None;
    let mut solved = 0;
    for e in &plan {
        if robot.is_some_and(|r| r != e.robot) || task.is_some_and(|t| t != e.task_name) {
            continue;
        }
        let state = dir::entry_state(dir, e)?;
        if !state.solved(e, meta.solved_success) {
            continue;
        }
        solved += 1;
        let d = goal.distance(e);
        if best.as_ref().is_none_or(|b| d < b.distance) {
            best = Some(Picked {
                entry: e.clone(),
                run_dir: dir::entry_dir(dir, &e.id),
                distance: d,
                holdout: match state {
                    EntryState::Finished(r) => r.holdout,
                    _ => None,
                },
            });
        }
    }
    best.ok_or_else(|| {
        let robots: std::collections::BTreeSet<&str> =
            plan.iter().map(|e| e.robot.as_str()).collect();
        let tasks: std::collections::BTreeSet<&str> =
            plan.iter().map(|e| e.task_name.as_str()).collect();
        LibraryError::Pick(format!(
            "no solved entry{} in {} ({solved} solved there of {}; robots: {}; tasks: {}); \
             `library status {}` lists them",
            match (robot, task) {
                (Some(r), Some(t)) => format!(" of robot '{r}' and task '{t}'"),
                (Some(r), None) => format!(" of robot '{r}'"),
                (None, Some(t)) => format!(" of task '{t}'"),
                (None, None) => String::new(),
            },
            dir.display(),
            plan.len(),
            robots.into_iter().collect::<Vec<_>>().join(", "),
            tasks.into_iter().collect::<Vec<_>>().join(", "),
            dir.display()
        ))
    })
}
