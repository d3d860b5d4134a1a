//! What a library run does before any rollout: every entry's task (built, so checked), its
//! shard, its place in goal space, and where it warm-starts from.
//!
//! Warm starts are planned, not raced: an entry's source is the nearest entry in goal space
//! among the entries listed before it in the same group (the same task template, robot, seed and
//! overrides outside `[goal]` and `[success]`) and the same shard. When the entry starts, it takes
//! the motion of the first solved one of its source, its source's source, and so on (none: from
//! scratch). So which motion an entry starts from follows from the spec alone, whatever ran
//! when, and a library run on one machine equals the same spec run in shards.

use serde::{Deserialize, Serialize};
use sha2::Digest;

use crate::library::LibraryError;
use crate::library::spec::{Entry, LibrarySpec};
use crate::task::Task;

/// An entry's goal: the trunk's final roll, pitch and yaw (deg) and height (m).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalPoint {
    pub roll_deg: f64,
    pub pitch_deg: f64,
    pub yaw_deg: f64,
    pub height: f64,
}

/// Goal space's units: 10 deg of an angle counts as much as 0.1 m of height.
pub const ANGLE_UNIT_DEG: f64 = 10.0;
pub const HEIGHT_UNIT_M: f64 = 0.1;

impl GoalPoint {
    pub fn of(task: &Task) -> Self {
        Self {
            roll_deg: task.goal.roll_deg,
            pitch_deg: task.goal.pitch_deg,
            yaw_deg: task.goal.yaw_deg,
            height: task.goal.height,
        }
    }

    /// The distance in goal space's units.
    pub fn distance(&self, other: &GoalPoint) -> f64 {
        let a = |x: f64, y: f64| ((x - y) / ANGLE_UNIT_DEG).powi(2);
        (a(self.roll_deg, other.roll_deg)
            + a(self.pitch_deg, other.pitch_deg)
            + a(self.yaw_deg, other.yaw_deg)
            + ((self.height - other.height) / HEIGHT_UNIT_M).powi(2))
        .sqrt()
    }
}

/// One entry, planned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannedEntry {
    pub id: String,
    /// The task template (a built-in's name or a task file's path).
    pub template: String,
    pub task_name: String,
    pub robot: String,
    pub seed: u64,
    pub labels: Vec<(String, String)>,
    pub goal: GoalPoint,
    /// Its shard, of the plan's shard count.
    pub shard: usize,
    /// What decides which entries may warm-start each other.
    pub group: String,
    /// The entry it warm-starts from if that one is solved (else from that one's source...).
    pub source: Option<String>,
    /// SHA-256 of the entry's task as planned (before a warm start drops its nominal stages).
    pub task_hash: String,
    /// Whether the task draws randomised worlds (then "solved" asks for held-out success).
    pub robust: bool,
}

/// The plan of a library: its entries in the spec's order.
#[derive(Clone, Debug)]
pub struct Plan {
    pub spec: LibrarySpec,
    pub shards: usize,
    pub entries: Vec<PlannedEntry>,
    /// Each entry's task, as planned.
    pub tasks: Vec<Task>,
}

/// The shard (of `n`) that entry `id` lands in: from its name alone, so an entry stays in its
/// shard however the spec around it changes.
pub fn shard_of(id: &str, n: usize) -> usize {
    let digest = sha2::Sha256::digest(id.as_bytes());
    let x = u64::from_le_bytes(digest[..8].try_into().expect("8 bytes"));
    (x % n as u64) as usize
}

/// The group key: template, robot, seed and every override outside `goal` and `success`.
fn group_of(e: &Entry) -> String {
    let mut rest = e.set.clone();
    rest.remove("goal");
    rest.remove("success");
    format!(
        "{}|{:?}|{}|{}",
        e.template,
        e.robot,
        e.seed,
        toml::to_string(&rest).unwrap_or_default()
    )
}

impl Plan {
    /// Plans `spec` for `shards` shards (the spec's own count if it has one: a different one is
    /// refused by the caller).
    pub fn new(spec: LibrarySpec, shards: usize) -> Result<Self, LibraryError> {
        let mut entries: Vec<PlannedEntry> = vec![];
        let mut tasks = vec![];
        for e in &spec.entries {
            let task = e.task()?;
            let (stored, _) =
                crate::run::files::self_contained(&task).map_err(|err| LibraryError::Entry {
                    entry: e.id.clone(),
                    message: err.to_string(),
                })?;
            let robust = task.robust.as_ref().is_some_and(|r| r.randomises());
            let goal = GoalPoint::of(&task);
            let group = group_of(e);
            let shard = shard_of(&e.id, shards);
            // The nearest earlier entry of its group and shard (the first of equals).
            let source = entries
                .iter()
                .filter(|p| p.group == group && p.shard == shard)
                .map(|p| (p.goal.distance(&goal), p))
                .fold(None::<(f64, &PlannedEntry)>, |best, (d, p)| match best {
                    Some((bd, _)) if bd <= d => best,
                    _ => Some((d, p)),
                })
                .map(|(_, p)| p.id.clone());
            entries.push(PlannedEntry {
                id: e.id.clone(),
                template: e.template.clone(),
                task_name: task.name.clone(),
                robot: if e.robot == crate::task::RobotChoice::default() {
                    // The task's own robot: the embedded HyQ2Max, or its URDF's name.
                    std::path::Path::new(&task.model)
                        .file_stem()
                        .map_or(task.model.clone(), |s| s.to_string_lossy().to_string())
                } else {
                    e.robot_label()
                },
                seed: e.seed,
                labels: e.labels.clone(),
                goal,
                shard,
                group,
                source: if spec.warm_start { source } else { None },
                task_hash: crate::run::files::text_hash(&stored.to_toml()),
                robust,
            });
            tasks.push(task);
        }
        Ok(Self {
            spec,
            shards,
            entries,
            tasks,
        })
    }

    pub fn index(&self, id: &str) -> Option<usize> {
        self.entries.iter().position(|e| e.id == id)
    }
}
