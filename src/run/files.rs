//! The files of a run directory, each written to a temporary file and renamed: their types
//! (`run.json`, `generations.csv`, `checkpoint.json`, `best.json`), how they are written and read.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::backend::BackendError;
use crate::cmaes::CmaState;
use crate::policy::{KernelPolicy, ParamMap};
use crate::task::rollout::RolloutSummary;
use crate::task::{Task, TaskError};

pub use crate::run::chosen::Chosen;
use crate::run::chosen::unrecorded;

/// Errors of a run directory.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0} exists; pass --force to overwrite it, or --resume {0} to continue it")]
    Exists(PathBuf),
    #[error(
        "{dir} is not a run directory ({what} is missing); `hyq-gpu optimize --out DIR` writes one"
    )]
    NotARun { dir: PathBuf, what: &'static str },
    #[error(
        "{dir} holds {name}, which is not a run's file; --force replaces only a run directory (move {name} away, or pick another --out)"
    )]
    NotOnlyARun { dir: PathBuf, name: String },
    #[error("cannot read {path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("cannot write {path}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Task(#[from] TaskError),
    #[error(transparent)]
    Backend(#[from] BackendError),
    #[error(
        "{dir} is in use by another hyq-gpu process (pid {holder}); wait for it to finish or stop it"
    )]
    Locked { dir: PathBuf, holder: String },
    #[error("the run in {0} already finished ({1}); start a new one with --force")]
    Finished(PathBuf, String),
}

/// Writes `bytes` to `path` atomically and durably ([`crate::durable::write`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    crate::durable::write(path, bytes).map_err(|source| RunError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// The text of a run directory's file `name` (a missing one: the directory is not a run).
fn read_text(dir: &Path, name: &'static str) -> Result<(String, PathBuf), RunError> {
    let path = dir.join(name);
    if !path.exists() {
        return Err(RunError::NotARun {
            dir: dir.to_path_buf(),
            what: name,
        });
    }
    let text = std::fs::read_to_string(&path).map_err(|e| RunError::Corrupt {
        path: path.clone(),
        message: e.to_string(),
    })?;
    Ok((text, path))
}

pub(crate) fn read_json<T: for<'de> Deserialize<'de>>(
    dir: &Path,
    name: &'static str,
) -> Result<T, RunError> {
    let (text, path) = read_text(dir, name)?;
    parse_json(&text, &path)
}

/// Parses the JSON text of the run file at `path` (named in the error).
pub fn parse_json<T: for<'de> Deserialize<'de>>(text: &str, path: &Path) -> Result<T, RunError> {
    serde_json::from_str(text).map_err(|e| RunError::Corrupt {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Parses a `checkpoint.json`'s text (the reader of [`load_checkpoint`], for tests and fuzzing).
pub fn parse_checkpoint(text: &str, path: &Path) -> Result<Checkpoint, RunError> {
    let mut ck: Checkpoint = parse_json(text, path)?;
    if let Some(c) = &mut ck.chosen {
        rate_or_success(&mut c.success_rate, c.success);
    }
    Ok(ck)
}

/// Parses a `best.json`'s text (the reader of [`load_best`]).
pub fn parse_best(text: &str, path: &Path) -> Result<BestFile, RunError> {
    let mut best: BestFile = parse_json(text, path)?;
    rate_or_success(&mut best.success_rate, best.success);
    Ok(best)
}

/// Reads `run.json` of a run directory.
pub fn load_meta(dir: &Path) -> Result<RunMeta, RunError> {
    read_json(dir, "run.json")
}

/// Reads `checkpoint.json` of a run directory (the CMA-ES state after the last generation).
pub fn load_checkpoint(dir: &Path) -> Result<Checkpoint, RunError> {
    let (text, path) = read_text(dir, "checkpoint.json")?;
    parse_checkpoint(&text, &path)
}

/// Reads the resolved `task.toml` of a run directory.
pub fn load_run_task(dir: &Path) -> Result<Task, RunError> {
    let path = dir.join("task.toml");
    if !path.exists() {
        return Err(RunError::NotARun {
            dir: dir.to_path_buf(),
            what: "task.toml",
        });
    }
    let text = std::fs::read_to_string(&path).map_err(|e| RunError::Corrupt {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let mut task = Task::from_toml(&text, &path.display().to_string())?;
    let meta: RunMeta = read_json(dir, "run.json")?;
    if let Some(hash) = &meta.task_hash
        && *hash != text_hash(&text)
    {
        return Err(RunError::Corrupt {
            path,
            message: "it was edited after the run started (its SHA-256 differs from run.json's \
                      task_hash): restore it, or start a new run from the edited task with --force"
                .into(),
        });
    }
    task.base_dir = match &meta.urdf_hash {
        // The run's own URDF copy, checked like task.toml.
        Some(hash) => {
            let urdf = dir.join(ROBOT_URDF);
            let text = std::fs::read_to_string(&urdf).map_err(|e| RunError::Corrupt {
                path: urdf.clone(),
                message: format!("the run's copy of its robot cannot be read: {e}"),
            })?;
            if *hash != text_hash(&text) {
                return Err(RunError::Corrupt {
                    path: urdf,
                    message: "it was edited after the run started (its SHA-256 differs from \
                              run.json's urdf_hash): restore it, or start a new run with --force"
                        .into(),
                });
            }
            Some(dir.to_path_buf())
        }
        None => meta.task_dir.map(PathBuf::from),
    };
    Ok(task)
}

/// Settings of a run that are not in the task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    pub seed: u64,
    pub backend: String,
    pub stop_on_success: bool,
    pub active_cma: bool,
    /// Where the task file was (for model paths relative to it).
    pub task_dir: Option<String>,
    pub version: String,
    /// SHA-256 of the run's task.toml as written: an edited task is refused, not used silently.
    /// (None in runs from before it was recorded.)
    #[serde(default)]
    pub task_hash: Option<String>,
    /// Held-out worlds the finished run's motion is judged on (`robustness.json`); 0: none.
    #[serde(default)]
    pub holdout: usize,
    /// Where CMA-ES starts and restarts (a warm start: another run's kept parameters, in the
    /// task's map); None: the parameters that hold the initial pose.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_params: Option<Vec<f64>>,
    /// SHA-256 of the run's copy of its robot's URDF (`robot.urdf`, which the stored task's
    /// `model` names); None: the embedded HyQ2Max, or a run from before runs kept their URDF.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf_hash: Option<String>,
}

/// The run's copy of its robot's URDF.
pub const ROBOT_URDF: &str = "robot.urdf";

/// The folder of a run directory that holds its copies of the robot's collision meshes.
pub const ROBOT_MESHES: &str = "meshes";

/// What a run keeps of its robot: the URDF's text (its collision meshes renamed to the copies)
/// and the collision mesh files, by their name in the run directory.
pub struct StoredRobot {
    pub urdf: String,
    pub meshes: Vec<(String, Vec<u8>)>,
}

/// The task as a run stores it, and what it keeps of its robot beside it: a task on a URDF file
/// gets `model = "robot.urdf"` (the copy, in the run directory), and the collision meshes that
/// were found are copied into `meshes/` (the copy's `filename`s name them), so the run's contact
/// spheres are the same from anywhere; one on the embedded HyQ2Max is stored as it is.
pub fn self_contained(task: &Task) -> Result<(Task, Option<StoredRobot>), RunError> {
    if task.model == "hyq2max" {
        return Ok((task.clone(), None));
    }
    let path = match &task.base_dir {
        Some(d) => d.join(&task.model),
        None => PathBuf::from(&task.model),
    };
    let read_error = |source| {
        RunError::Task(crate::task::TaskError::Read {
            path: path.clone(),
            source,
        })
    };
    let mut text = std::fs::read_to_string(&path).map_err(read_error)?;
    let mut meshes = vec![];
    let uses_meshes = task.robot.as_ref().is_none_or(|r| r.collision_meshes);
    if uses_meshes {
        let dir = path.parent().unwrap_or(Path::new("."));
        let packages = crate::urdf::mesh::package_path();
        for (filename, found) in crate::urdf::mesh::collision_mesh_files(&text, dir, &packages) {
            let bytes = std::fs::read(&found).map_err(read_error)?;
            let base = found
                .file_name()
                .map(|n| n.to_string_lossy().replace(['"', '\'', '&', '<', '>'], "_"))
                .unwrap_or_default();
            let copy = format!("{ROBOT_MESHES}/{}-{base}", meshes.len() + 1);
            for quote in ['"', '\''] {
                text = text.replace(
                    &format!("filename={quote}{filename}{quote}"),
                    &format!("filename={quote}{copy}{quote}"),
                );
            }
            meshes.push((copy, bytes));
        }
    }
    let mut stored = task.clone();
    stored.model = ROBOT_URDF.to_string();
    stored.base_dir = None;
    Ok((stored, Some(StoredRobot { urdf: text, meshes })))
}

/// Hex SHA-256 of a file's text.
pub fn text_hash(text: &str) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// One line of `generations.csv`.
#[serde_with::serde_as]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationRow {
    pub generation: usize,
    pub rollouts: usize,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub best: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub median: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub best_so_far: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub sigma: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub axis_ratio: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub wall_seconds: f64,
    pub non_finite: usize,
    pub success: bool,
    /// The highest success rate over the generation's worlds of any of its candidates.
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub success_rate: f64,
    /// Which CMA-ES restart (0 for the first run) produced this generation.
    pub restart: usize,
    pub population: usize,
    /// The success rate of the generation's best candidate in the validation worlds, where it
    /// was judged there.
    #[serde(default)]
    #[serde_as(as = "Option<crate::lossless::Lossless>")]
    pub validation_rate: Option<f64>,
    /// The stage of the search (`search.stages`; 0 for the first).
    #[serde(default)]
    pub stage: usize,
    /// The success rate of that candidate in the confirmation worlds, where it was judged there.
    #[serde(default)]
    #[serde_as(as = "Option<crate::lossless::Lossless>")]
    pub confirmation_rate: Option<f64>,
}

const GENERATIONS_HEADER: [&str; 16] = [
    "generation",
    "rollouts",
    "best",
    "median",
    "best_so_far",
    "sigma",
    "axis_ratio",
    "wall_seconds",
    "non_finite",
    "success",
    "success_rate",
    "restart",
    "population",
    "validation_rate",
    "stage",
    "confirmation_rate",
];

impl GenerationRow {
    fn csv_fields(&self) -> Vec<String> {
        vec![
            self.generation.to_string(),
            self.rollouts.to_string(),
            format!("{:.6}", self.best),
            format!("{:.6}", self.median),
            format!("{:.6}", self.best_so_far),
            format!("{:.6e}", self.sigma),
            format!("{:.4}", self.axis_ratio),
            format!("{:.3}", self.wall_seconds),
            self.non_finite.to_string(),
            (self.success as u8).to_string(),
            format!("{:.4}", self.success_rate),
            self.restart.to_string(),
            self.population.to_string(),
            // NaN where the generation's best was not judged in the validation worlds.
            rate_field(self.validation_rate),
            self.stage.to_string(),
            rate_field(self.confirmation_rate),
        ]
    }
}

/// A rate as a CSV field: NaN where there is none.
fn rate_field(rate: Option<f64>) -> String {
    rate.map_or("NaN".to_string(), |v| format!("{v:.4}"))
}

/// Records as CSV text (RFC 4180 quoting, through the csv crate).
pub fn csv_bytes<R, F>(records: impl IntoIterator<Item = R>) -> Vec<u8>
where
    R: IntoIterator<Item = F>,
    F: AsRef<[u8]>,
{
    let mut w = csv::Writer::from_writer(vec![]);
    for r in records {
        w.write_record(r).expect("CSV into memory cannot fail");
    }
    w.into_inner().expect("CSV into memory cannot fail")
}

/// A rate left unrecorded becomes the success itself (one world: 1 or 0).
fn rate_or_success(rate: &mut f64, success: bool) {
    if rate.is_nan() {
        *rate = if success { 1.0 } else { 0.0 };
    }
}

/// Everything to continue a run exactly.
#[serde_with::serde_as]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub cma: CmaState,
    pub population: usize,
    pub max_evals: usize,
    pub rows: Vec<GenerationRow>,
    pub chosen: Option<Chosen>,
    /// Rollouts when the goal was first reached.
    pub first_success_rollouts: Option<usize>,
    #[serde_as(as = "Option<crate::lossless::Lossless>")]
    pub first_success_seconds: Option<f64>,
    /// Wall time spent so far, s.
    #[serde_as(as = "crate::lossless::Lossless")]
    pub wall_seconds: f64,
    /// Set when the run has ended.
    pub stop_reason: Option<String>,
    /// CMA-ES restarts so far, and the candidate evaluations before the current one (each one
    /// rollout per world).
    #[serde(default)]
    pub restarts: usize,
    #[serde(default)]
    pub evals_before: usize,
    /// Rollouts besides CMA-ES's samples: in the validation worlds (`search.validation_worlds`)
    /// and of the mean in the generations' worlds (`robust.keep_mean`).
    #[serde(default, alias = "validation_rollouts")]
    pub extra_rollouts: usize,
    /// The stage of the search (`search.stages`), the rollouts spent before it, and where it
    /// started: the kept motion of the stage before (None in the first stage). `restarts`,
    /// `evals_before` and `extra_rollouts` count within the stage.
    #[serde(default)]
    pub stage: usize,
    #[serde(default)]
    pub stage_rollouts_before: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage_start: Option<Vec<f64>>,
}

/// What `best.json` holds.
#[serde_with::serde_as]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestFile {
    pub task: String,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub cost: f64,
    pub success: bool,
    pub rollouts: usize,
    pub generation: usize,
    pub params: Vec<f64>,
    pub policy: KernelPolicy,
    pub map: ParamMap,
    pub joint_names: Vec<String>,
    /// Kernel weights per joint (rad), `[nq][M]`.
    pub joint_weights: Vec<Vec<f64>>,
    /// Control gains of the policy phase.
    pub kp: f64,
    pub kd: f64,
    /// Control step, s.
    pub dt: f64,
    pub summary: RolloutSummary,
    pub stop_reason: Option<String>,
    pub first_success_rollouts: Option<usize>,
    /// Its success rate over the worlds of the generation that found it (1 world: the nominal).
    #[serde(default = "unrecorded")]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub success_rate: f64,
}

pub(crate) fn save_checkpoint(dir: &Path, c: &Checkpoint) -> Result<(), RunError> {
    let header = GENERATIONS_HEADER.map(String::from).to_vec();
    let csv = csv_bytes(std::iter::once(header).chain(c.rows.iter().map(|r| r.csv_fields())));
    write_atomic(&dir.join("generations.csv"), &csv)?;
    write_atomic(
        &dir.join("checkpoint.json"),
        serde_json::to_string(c).unwrap().as_bytes(),
    )
}

/// Reads `best.json` of a run directory.
pub fn load_best(dir: &Path) -> Result<BestFile, RunError> {
    let (text, path) = read_text(dir, "best.json")?;
    parse_best(&text, &path)
}
