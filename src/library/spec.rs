//! A library spec (TOML): entries listed one by one (`[[entries]]`) and as grids (`[[grids]]`: the
//! cartesian product of task templates, robots, seeds and axes of overrides). Each entry becomes
//! a task, its template with the entry's overrides merged in, and its run an ordinary run.
//!
//! Overrides are partial task files: `goal.pitch_deg = -45.0` (or `"goal.pitch_deg" = -45.0`)
//! replaces that field of the template; tables merge key by key, anything else (numbers,
//! arrays, a `{ stand = x }` quantity) replaces. A grid axis is a list: of values, set at the
//! axis's path (`goal.pitch_deg = [-40.0, -50.0]`), or of partial tasks that change several
//! fields together (`height = [{ name = "low", goal = { height = 0.8 }, success = { height_min
//! = 0.75 } }]`).

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::{Table, Value};

use crate::library::LibraryError;
use crate::library::overrides::{axes, label_of, merge, normalised, point};
use crate::task::{BUILTIN, RobotChoice, Task};

/// The most entries a library may have (a typo in a grid, not a library, beyond it).
pub const MAX_ENTRIES: usize = 100_000;

/// A robot of an entry: a built-in description's name, a description file or a URDF file, and
/// the URDF a built-in description without one describes.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
enum RawRobot {
    Name(String),
    Table {
        robot: String,
        #[serde(default)]
        urdf: Option<PathBuf>,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntry {
    name: String,
    task: String,
    #[serde(default)]
    robot: Option<RawRobot>,
    #[serde(default = "default_seed")]
    seed: u64,
    #[serde(default)]
    worlds: Option<usize>,
    #[serde(default)]
    set: Table,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    name: String,
    #[serde(default)]
    task: Option<String>,
    #[serde(default)]
    tasks: Vec<String>,
    #[serde(default)]
    robots: Vec<RawRobot>,
    #[serde(default)]
    seeds: Vec<u64>,
    #[serde(default)]
    worlds: Option<usize>,
    #[serde(default)]
    set: Table,
    #[serde(default)]
    axes: Table,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default = "default_holdout")]
    holdout: usize,
    #[serde(default = "default_true")]
    warm_start: bool,
    #[serde(default = "default_warm_sigma0")]
    warm_sigma0: f64,
    #[serde(default)]
    shards: Option<usize>,
    #[serde(default)]
    warm_across_shards: bool,
    #[serde(default = "default_solved_success")]
    solved_success: f64,
    #[serde(default)]
    worlds: Option<usize>,
    #[serde(default)]
    defaults: Table,
    #[serde(default)]
    entries: Vec<RawEntry>,
    #[serde(default)]
    grids: Vec<RawGrid>,
}

fn default_seed() -> u64 {
    1
}
fn default_holdout() -> usize {
    200
}
fn default_true() -> bool {
    true
}
fn default_warm_sigma0() -> f64 {
    0.01
}
fn default_solved_success() -> f64 {
    0.9
}

/// A library spec, its grids expanded into entries.
#[derive(Clone, Debug)]
pub struct LibrarySpec {
    pub name: String,
    pub description: String,
    /// Held-out worlds each finished entry's motion is judged on (tasks with `[robust]` ranges).
    pub holdout: usize,
    /// Whether an entry starts from its nearest solved neighbour's motion (no stage wider than
    /// `warm_sigma0`) instead of from scratch.
    pub warm_start: bool,
    pub warm_sigma0: f64,
    /// The shard count the library is planned for (None: the `--shard` count, else 1): an entry
    /// warm-starts only from entries of its own shard, so one machine and N shards give the same
    /// library.
    pub shards: Option<usize>,
    /// Whether the job files of `library slurm` and `k8s` let a shard's entries that its plan
    /// starts from scratch start from what the other shards have solved (`--warm-from`).
    pub warm_across_shards: bool,
    /// The held-out success rate at which an entry counts as robustly solved.
    pub solved_success: f64,
    pub entries: Vec<Entry>,
    /// The spec's folder (task files and robot files are relative to it).
    pub base_dir: PathBuf,
    /// SHA-256 of the spec's text.
    pub hash: String,
}

/// One motion of the library.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Unique, and a file name: the grid's name and each axis's value.
    pub id: String,
    /// A built-in task's name or a task file's absolute path.
    pub template: String,
    pub robot: RobotChoice,
    pub seed: u64,
    /// Randomised worlds per candidate, as `optimize --worlds` (1: the nominal task); None: the
    /// task's.
    pub worlds: Option<usize>,
    /// The overrides, merged (the spec's defaults, the grid's, the axes', the entry's own), as
    /// nested tables.
    pub set: Table,
    /// (axis, value) of a grid entry, for tables and figures.
    pub labels: Vec<(String, String)>,
}

impl LibrarySpec {
    /// Reads a spec file; every entry's task is built (and so checked) by [`Entry::task`].
    pub fn load(path: &Path) -> Result<Self, LibraryError> {
        let text = std::fs::read_to_string(path).map_err(|source| LibraryError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let base = path
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    p
                }
            })
            .unwrap_or(Path::new("."));
        let base = std::path::absolute(base).unwrap_or_else(|_| base.to_path_buf());
        Self::parse(&text, &path.display().to_string(), &base)
    }

    /// Parses a spec's text; `origin` names it in errors, `base_dir` resolves its paths.
    pub fn parse(text: &str, origin: &str, base_dir: &Path) -> Result<Self, LibraryError> {
        let bad = |message: String| LibraryError::Spec {
            path: origin.to_string(),
            message,
        };
        let raw: RawSpec =
            toml::from_str(text).map_err(|e| bad(e.to_string().trim_end().to_string()))?;
        if !(raw.warm_sigma0.is_finite() && raw.warm_sigma0 > 0.0) {
            return Err(bad(format!(
                "warm_sigma0 is {}; it must be a positive step size (rad)",
                raw.warm_sigma0
            )));
        }
        if !(0.0..=1.0).contains(&raw.solved_success) {
            return Err(bad(format!(
                "solved_success is {}; it must be a share between 0 and 1",
                raw.solved_success
            )));
        }
        file_name(&raw.name).map_err(|m| bad(format!("name: {m}")))?;
        if raw.shards == Some(0) {
            return Err(bad(
                "shards is 0; a library runs in at least one shard".into()
            ));
        }
        if raw.entries.is_empty() && raw.grids.is_empty() {
            return Err(bad(
                "the spec has no entries: add [[entries]] or [[grids]] tables".into(),
            ));
        }
        let defaults = normalised(&raw.defaults).map_err(|m| bad(format!("defaults: {m}")))?;
        let mut entries = vec![];
        for e in &raw.entries {
            let mut set = defaults.clone();
            merge(&mut set, &e.set).map_err(|m| bad(format!("entry '{}': {m}", e.name)))?;
            entries.push(Entry {
                id: file_name(&e.name).map_err(|m| bad(format!("entry '{}': {m}", e.name)))?,
                template: template(&e.task, base_dir),
                robot: robot_choice(e.robot.as_ref(), base_dir),
                seed: e.seed,
                worlds: e.worlds.or(raw.worlds),
                set,
                labels: vec![],
            });
        }
        for g in &raw.grids {
            expand_grid(g, &defaults, raw.worlds, base_dir, &mut entries)
                .map_err(|m| bad(format!("grid '{}': {m}", g.name)))?;
            if entries.len() > MAX_ENTRIES {
                return Err(bad(format!(
                    "more than {MAX_ENTRIES} entries; check the grids' axes"
                )));
            }
        }
        let mut seen = std::collections::BTreeSet::new();
        for e in &entries {
            if !seen.insert(e.id.as_str()) {
                return Err(bad(format!(
                    "two entries are named '{}'; every entry needs a name of its own",
                    e.id
                )));
            }
        }
        Ok(Self {
            name: raw.name,
            description: raw.description,
            holdout: raw.holdout,
            warm_start: raw.warm_start,
            warm_sigma0: raw.warm_sigma0,
            shards: raw.shards,
            warm_across_shards: raw.warm_across_shards,
            solved_success: raw.solved_success,
            entries,
            base_dir: base_dir.to_path_buf(),
            hash: crate::run::files::text_hash(text),
        })
    }
}

impl Entry {
    /// The entry's task: its template with its overrides, on its robot.
    pub fn task(&self) -> Result<Task, LibraryError> {
        let bad = |message: String| LibraryError::Entry {
            entry: self.id.clone(),
            message,
        };
        let (text, dir) = match BUILTIN.iter().find(|(n, _)| *n == self.template) {
            Some((_, text)) => (text.to_string(), None),
            None => {
                let path = Path::new(&self.template);
                let text = std::fs::read_to_string(path)
                    .map_err(|e| bad(format!("cannot read task file {}: {e}", path.display())))?;
                (text, path.parent().map(Path::to_path_buf))
            }
        };
        let mut value: Value = toml::from_str(&text).map_err(|e| {
            bad(format!(
                "task {}: {}",
                self.template,
                e.to_string().trim_end()
            ))
        })?;
        let table = value
            .as_table_mut()
            .ok_or_else(|| bad("a task is a table".into()))?;
        merge(table, &self.set).map_err(bad)?;
        let merged = toml::to_string(&value).map_err(|e| bad(e.to_string()))?;
        let mut task = Task::from_toml_in(
            &merged,
            &format!("task {} with the entry's overrides", self.template),
            dir.as_deref(),
            &self.robot,
        )
        .map_err(|e| bad(e.to_string()))?;
        match self.worlds {
            None => {}
            Some(0) => return Err(bad("worlds is 0; give 1 (the nominal world) or more".into())),
            Some(1) => task.nominal_only(),
            Some(k) => {
                if task.robust.is_none() {
                    return Err(bad(format!(
                        "worlds = {k}, but task {} has no [robust] ranges to draw worlds from",
                        self.template
                    )));
                }
                task.set_worlds(k);
            }
        }
        // A budget the entry sets stands, as `optimize --max-evals` does beside `--worlds`.
        if let Some(Value::Integer(n)) = self.set.get("search").and_then(|s| s.get("max_evals"))
            && let Ok(n) = usize::try_from(*n)
        {
            task.search.max_evals = n;
        }
        task.validate().map_err(|e| bad(e.to_string()))?;
        Ok(task)
    }

    /// The robot's name for tables: the description's or the file's stem (hyq2max: none given).
    pub fn robot_label(&self) -> String {
        match &self.robot.robot {
            None => match &self.robot.urdf {
                None => "default".into(),
                Some(u) => stem(u.to_string_lossy().as_ref()),
            },
            Some(r) => stem(r),
        }
    }
}

fn stem(s: &str) -> String {
    Path::new(s)
        .file_stem()
        .map_or(s.to_string(), |f| f.to_string_lossy().to_string())
}

/// A built-in task's name as is; a task file's path made absolute against the spec's folder.
fn template(task: &str, base: &Path) -> String {
    if BUILTIN.iter().any(|(n, _)| *n == task) {
        task.to_string()
    } else {
        base.join(task).display().to_string()
    }
}

fn robot_choice(robot: Option<&RawRobot>, base: &Path) -> RobotChoice {
    let file = |r: &str| {
        if r.ends_with(".toml") || r.ends_with(".urdf") || r.ends_with(".xml") {
            base.join(r).display().to_string()
        } else {
            r.to_string()
        }
    };
    match robot {
        None => RobotChoice::default(),
        Some(RawRobot::Name(r)) => RobotChoice {
            robot: Some(file(r)),
            urdf: None,
        },
        Some(RawRobot::Table { robot, urdf }) => RobotChoice {
            robot: Some(file(robot)),
            urdf: urdf.as_ref().map(|u| base.join(u)),
        },
    }
}

/// `name` if it is a usable file name: letters, digits and `._=+-`, not starting with a dot.
fn file_name(name: &str) -> Result<String, String> {
    let ok = !name.is_empty()
        && !name.starts_with('.')
        && name.len() <= 200
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "._=+-".contains(c));
    if ok {
        Ok(name.to_string())
    } else {
        Err(format!(
            "the name '{name}' is not a file name: use letters, digits and ._=+- (at most 200, \
             not starting with a dot)"
        ))
    }
}

fn expand_grid(
    g: &RawGrid,
    defaults: &Table,
    worlds: Option<usize>,
    base: &Path,
    out: &mut Vec<Entry>,
) -> Result<(), String> {
    file_name(&g.name)?;
    let tasks: Vec<String> = match (&g.task, g.tasks.is_empty()) {
        (Some(t), true) => vec![t.clone()],
        (None, false) => g.tasks.clone(),
        (Some(_), false) => return Err("give `task` or `tasks`, not both".into()),
        (None, true) => return Err("no task: give `task` (or `tasks`, a list)".into()),
    };
    let robots: Vec<Option<&RawRobot>> = if g.robots.is_empty() {
        vec![None]
    } else {
        g.robots.iter().map(Some).collect()
    };
    let seeds = if g.seeds.is_empty() {
        vec![1]
    } else {
        g.seeds.clone()
    };
    let mut grid_axes = vec![];
    axes(&g.axes, "", &mut grid_axes)?;
    let mut points: Vec<Vec<(String, String, Table)>> = vec![];
    for (axis, values) in &grid_axes {
        let leaf = axis.rsplit('.').next().unwrap_or(axis).to_string();
        let mut ps = vec![];
        for (i, v) in values.iter().enumerate() {
            let (label, set) = point(axis, i, v)?;
            ps.push((leaf.clone(), label, set));
        }
        points.push(ps);
    }
    let mut grid_set = defaults.clone();
    merge(&mut grid_set, &g.set)?;
    // Every combination of the axes' points, the first axis slowest.
    let mut combos: Vec<Vec<usize>> = vec![vec![]];
    for ps in &points {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                (0..ps.len()).map(move |i| {
                    let mut c = c.clone();
                    c.push(i);
                    c
                })
            })
            .collect();
        if combos.len() > MAX_ENTRIES {
            return Err(format!("more than {MAX_ENTRIES} combinations"));
        }
    }
    for task in &tasks {
        for robot in &robots {
            for &seed in &seeds {
                for combo in &combos {
                    let mut set = grid_set.clone();
                    let mut name = g.name.clone();
                    let mut labels = vec![];
                    if tasks.len() > 1 {
                        name.push_str(&format!("-task={}", label_of(&Value::String(stem(task)))));
                        labels.push(("task".into(), stem(task)));
                    }
                    let choice = robot_choice(*robot, base);
                    for (axis, &i) in points.iter().zip(combo) {
                        let (leaf, label, over) = &axis[i];
                        merge(&mut set, over)?;
                        name.push_str(&format!("-{leaf}={label}"));
                        labels.push((leaf.clone(), label.clone()));
                    }
                    let mut entry = Entry {
                        id: String::new(),
                        template: template(task, base),
                        robot: choice,
                        seed,
                        worlds: g.worlds.or(worlds),
                        set,
                        labels,
                    };
                    if robots.len() > 1 {
                        let r = entry.robot_label();
                        name.push_str(&format!("-robot={}", label_of(&Value::String(r.clone()))));
                        entry.labels.push(("robot".into(), r));
                    }
                    if seeds.len() > 1 {
                        name.push_str(&format!("-seed={seed}"));
                        entry.labels.push(("seed".into(), seed.to_string()));
                    }
                    entry.id = file_name(&name)?;
                    out.push(entry);
                }
            }
        }
    }
    Ok(())
}
