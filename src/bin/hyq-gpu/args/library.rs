//! `hyq-gpu library ...`: a motion library's command line.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::parse::at_least_one;
use super::{BackendArg, CpuArgs};

#[derive(Debug, Args)]
pub struct LibraryArgs {
    #[command(subcommand)]
    pub command: LibraryCommand,
}

#[derive(Debug, Subcommand)]
pub enum LibraryCommand {
    /// Run every entry of a library spec (or one shard of it), many at once, each warm-started
    /// from its nearest solved neighbour; run it again to resume after an interruption.
    Run(LibraryRunArgs),
    /// One line per entry of a library directory: where it stands, rollouts, held-out success.
    Status(LibraryStatusArgs),
    /// The solved entry nearest to a goal, exported as `export` does.
    Pick(LibraryPickArgs),
    /// One self-contained HTML gallery of every entry: its 3D replay and its figures.
    View(LibraryViewArgs),
    /// Gather shard directories into one library directory (idempotent).
    Merge(LibraryMergeArgs),
    /// Write a Slurm array script: one array task per shard.
    Slurm(LibrarySlurmArgs),
    /// Write a Kubernetes Indexed Job manifest: one completion index per shard.
    K8s(LibraryK8sArgs),
}

#[derive(Debug, Args)]
pub struct LibraryRunArgs {
    /// The library spec (TOML): `[[entries]]` and `[[grids]]` of tasks with overrides.
    pub spec: PathBuf,
    /// The library directory (default: runs/library-NAME, NAME the spec's).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only shard I of N (0 <= I < N): the entries whose names hash to it. Default: from
    /// SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT, or Kubernetes' JOB_COMPLETION_INDEX (N from
    /// --shards or the spec's `shards`), when set; else every entry.
    #[arg(long, value_name = "I/N", value_parser = shard)]
    pub shard: Option<(usize, usize)>,
    /// The shard count for JOB_COMPLETION_INDEX when the spec has no `shards`.
    #[arg(long, value_name = "N", value_parser = at_least_one)]
    pub shards: Option<usize>,
    /// Entries going at once (their generations evaluated together).
    #[arg(long, default_value_t = 16, value_parser = at_least_one)]
    pub parallel: usize,
    /// Another library directory, or a folder of them (a cluster run's OUT/shards), whose solved
    /// entries may warm-start an entry that this run's plan starts from scratch: the nearest of
    /// its group solved there when it starts (repeatable). The library then depends on what the
    /// others had finished, not on the spec alone (the job files pass OUT/shards when the spec
    /// says `warm_across_shards = true`).
    #[arg(long, value_name = "DIR")]
    pub warm_from: Vec<PathBuf>,
    /// Backend that simulates the candidates (default: auto).
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    #[command(flatten)]
    pub cpu: CpuArgs,
    /// Plain progress lines even on a terminal.
    #[arg(long)]
    pub no_progress_bar: bool,
}

#[derive(Debug, Args)]
pub struct LibraryStatusArgs {
    /// A library directory (`library run`'s, a shard's or a merge's).
    pub dir: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct LibraryPickArgs {
    /// A library directory.
    pub dir: PathBuf,
    /// The goal: roll, pitch, yaw (deg) and height (m), those that matter, e.g. pitch=-45,height=0.8.
    #[arg(long, value_parser = goal)]
    pub goal: hyq_gpu::library::pick::GoalQuery,
    /// Only entries on this robot (the name `library status` shows).
    #[arg(long)]
    pub robot: Option<String>,
    /// Only entries of this task (its name).
    #[arg(long)]
    pub task: Option<String>,
    #[command(flatten)]
    pub references: super::ReferencesArgs,
}

#[derive(Debug, Args)]
pub struct LibraryViewArgs {
    /// A library directory.
    pub dir: PathBuf,
    /// HTML file to write (default: DIR/gallery.html).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct LibraryMergeArgs {
    /// The merged library directory (made if new).
    pub out: PathBuf,
    /// The shards' library directories.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
}

#[derive(Debug, Args)]
pub struct LibrarySlurmArgs {
    /// The library spec.
    pub spec: PathBuf,
    /// The library's folder on the shared file system: shards in OUT/shards/I, logs in OUT/logs.
    #[arg(long)]
    pub out: PathBuf,
    /// Shards (array tasks); default: the spec's `shards`, else 4.
    #[arg(long, value_parser = at_least_one)]
    pub shards: Option<usize>,
    /// CPUs per array task (the CPU backend's threads).
    #[arg(long, default_value_t = 2, value_parser = at_least_one)]
    pub cpus: usize,
    /// Each task's time limit (sbatch --time, e.g. 2:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// The partition (sbatch --partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// One GPU per task (--gres=gpu:1) and the GPU backend.
    #[arg(long)]
    pub gpu: bool,
    /// Where to write the script (default: OUT/library.sbatch).
    #[arg(long)]
    pub script: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct LibraryK8sArgs {
    /// The library spec.
    pub spec: PathBuf,
    /// The library's folder on the volume (under /data): shards in /data/OUT/shards/I.
    #[arg(long)]
    pub out: String,
    /// Shards (completion indexes); default: the spec's `shards`, else 4.
    #[arg(long, value_parser = at_least_one)]
    pub shards: Option<usize>,
    /// A container image with hyq-gpu on its PATH.
    #[arg(long, default_value = "hyq-gpu:latest")]
    pub image: String,
    /// The PersistentVolumeClaim mounted at /data in every pod (ReadWriteMany).
    #[arg(long, default_value = "hyq-gpu-library")]
    pub claim: String,
    /// CPUs each pod requests (the CPU backend's threads).
    #[arg(long, default_value_t = 2, value_parser = at_least_one)]
    pub cpus: usize,
    /// One GPU per pod (nvidia.com/gpu) and the GPU backend.
    #[arg(long)]
    pub gpu: bool,
    /// Where to write the manifest (default: standard output).
    #[arg(long)]
    pub manifest: Option<PathBuf>,
}

/// `--shard I/N`.
fn shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("'{s}' is not I/N (shard I of N, 0 <= I < N, e.g. 0/4)"))?;
    let num = |t: &str| {
        t.trim()
            .parse::<usize>()
            .map_err(|_| format!("'{t}' in '{s}' is not a whole number"))
    };
    let (i, n) = (num(i)?, num(n)?);
    if n == 0 {
        return Err("N is 0: there is at least one shard".into());
    }
    if i >= n {
        return Err(format!(
            "shard {i} of {n} does not exist: shards are numbered 0 to {}",
            n - 1
        ));
    }
    Ok((i, n))
}

fn goal(s: &str) -> Result<hyq_gpu::library::pick::GoalQuery, String> {
    s.parse()
}
