//! Command-line interface (clap). Every range check is a value parser, so a bad value is
//! refused by clap (exit code 2) before any command runs.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

pub mod library;
mod parse;
use parse::*;

/// hyq-gpu: dynamic-motion synthesis for legged robots.
///
/// Simulates a URDF quadruped (IIT's HyQ2Max by default, embedded) with floating-base
/// articulated-body dynamics and penalty ground contact.
#[derive(Debug, Parser)]
#[command(name = "hyq-gpu", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// A folder holding the ROS packages that a URDF's `package://PKG/...` collision meshes name
    /// (PKG/ inside it, or the folder is PKG itself); repeatable, searched before
    /// ROS_PACKAGE_PATH's. A mesh found becomes contact spheres; one not found is skipped with a
    /// warning.
    #[arg(long, global = true, value_name = "DIR")]
    pub package_path: Vec<std::path::PathBuf>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a robot model: bodies, masses, joints with limits, collision spheres.
    Model(ModelArgs),
    /// Simulate the robot holding its nominal pose under PD and write a CSV trajectory.
    Simulate(SimulateArgs),
    /// Synthesise a motion: CMA-ES over kernel policies, every candidate simulated.
    Optimize(OptimizeArgs),
    /// Re-simulate a run's best motion, hand over to the balancing controller, print the task's
    /// success metrics.
    Replay(ReplayArgs),
    /// Judge a run's motion on randomised held-out worlds and write a robustness report.
    Evaluate(EvaluateArgs),
    /// Write a run's joint position and torque references for a robot's controller.
    Export(ExportArgs),
    /// List the built-in tasks.
    Tasks,
    /// Write PNG and SVG figures of a run directory or of a `simulate` trajectory CSV.
    Plot(PlotArgs),
    /// Write a self-contained HTML file that replays the motion in 3D (three.js, WebGL; opens
    /// from file://). The robot's visual meshes are drawn where found (give --package-path for
    /// package:// meshes); other bodies show their contact spheres.
    View(ViewArgs),
    /// List the GPU adapters wgpu can see, with their backend, type and limits.
    Info,
    /// Physics throughput of each backend on HyQ2Max rollouts, for batches of candidates.
    Bench(BenchArgs),
    /// A motion library: many motions from one spec (grids of goals, falls, robots, seeds), run
    /// together and warm-started from each other, in shards on Slurm or Kubernetes.
    Library(library::LibraryArgs),
}

#[derive(Debug, Args)]
pub struct CpuArgs {
    /// Worker threads of the CPU backend (0: every core).
    #[arg(long, default_value_t = 0, value_parser = threads)]
    pub threads: usize,
    /// Rollouts per CPU thread in SIMD lanes: 1 (scalar), 4, 8, 16, 0 (widest); same bits at each.
    #[arg(long, default_value = "0")]
    pub lanes: hyq_gpu::backend::LaneWidth,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Task whose rollouts are measured.
    #[arg(long, default_value = "rear")]
    pub task: String,
    /// Batch sizes (rollouts simulated together).
    #[arg(long, value_delimiter = ',', value_parser = at_least_one, default_values_t = [64, 256, 1024, 4096, 16384, 65536])]
    pub batches: Vec<usize>,
    /// Control steps (1 ms each) simulated per rollout.
    #[arg(long, default_value_t = 100, value_parser = at_least_one)]
    pub steps: usize,
    /// Backends to measure.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [BenchBackend::Cpu1, BenchBackend::Cpu, BenchBackend::Gpu])]
    pub backends: Vec<BenchBackend>,
    /// Lane widths of the CPU backends (1: scalar, 4, 8, 16; 0: the widest there is).
    #[arg(long, value_delimiter = ',', default_values = ["1", "0"])]
    pub lanes: Vec<hyq_gpu::backend::LaneWidth>,
    /// Timed repetitions per measurement (the median is reported).
    #[arg(long, default_value_t = 3, value_parser = at_least_one)]
    pub repeat: usize,
    /// Also time a whole `optimize --task rear --pop 256` run per backend (minutes on a CPU).
    #[arg(long)]
    pub optimize: bool,
    /// Write the results as JSON to this file too.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BenchBackend {
    /// The CPU backend on one thread.
    Cpu1,
    /// The CPU backend on every core.
    Cpu,
    /// The WGSL backend (a hardware GPU, else a software one).
    Gpu,
}

impl BenchBackend {
    /// The name on the command line and in the report.
    pub fn label(self) -> &'static str {
        match self {
            Self::Cpu1 => "cpu1",
            Self::Cpu => "cpu",
            Self::Gpu => "gpu",
        }
    }
}

#[derive(Debug, Args)]
pub struct ViewArgs {
    /// A run directory (from `hyq-gpu optimize`) or a trajectory CSV (from `hyq-gpu simulate`).
    pub path: PathBuf,
    /// HTML file to write (default: PATH/view.html, or the CSV's name with .html).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A run directory (from `hyq-gpu optimize`) or a trajectory CSV (from `hyq-gpu simulate`).
    pub path: PathBuf,
    /// Folder for the figures (default: PATH/plots, or plots/ beside the CSV).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// A hardware GPU if there is one (and the population fits it), else the CPU backend.
    Auto,
    /// The WGSL backend on a GPU (a software one such as lavapipe if no hardware GPU); fails if
    /// there is none.
    Gpu,
    /// Rust on every core.
    Cpu,
}

#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// Built-in task name (`hyq-gpu tasks`) or a task file (TOML).
    #[arg(long, default_value = "rear")]
    pub task: String,
    /// The robot: a built-in description (hyq2max, hyq, anymal_c, solo12), a robot description
    /// file (.toml) or a URDF file (its description derived from the names). Default: the
    /// task's robot (the built-in tasks: the embedded HyQ2Max).
    #[arg(long, value_name = "NAME|FILE")]
    pub robot: Option<String>,
    /// The URDF a built-in description describes (hyq, anymal_c and solo12 are not embedded:
    /// example-robot-data has them).
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// CMA-ES population size, of every stage of a staged task (default: the task's).
    #[arg(long, value_parser = population)]
    pub pop: Option<usize>,
    /// Initial step size in rad, of the first stage of a staged task (default: the task's).
    #[arg(long, value_parser = positive)]
    pub sigma0: Option<f64>,
    /// Evaluation budget in rollouts, all stages together (default: the task's).
    #[arg(long, value_parser = budget)]
    pub max_evals: Option<usize>,
    /// Random seed; the same seed gives the same run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Several independent runs, one per seed (e.g. 1-5 or 1,3,8), whose generations are
    /// evaluated together: one backend pass for all of them. Each run is the one `--seed S` makes,
    /// in its own directory (runs/TASK-seedS, or DIR/seedS with --out DIR).
    #[arg(long, value_name = "LIST", value_parser = seed_list, conflicts_with = "seed")]
    pub seeds: Option<SeedList>,
    /// Backend that simulates the candidates (default: auto; with --resume, the run's own, so that
    /// it continues exactly).
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    #[command(flatten)]
    pub cpu: CpuArgs,
    /// Run directory (default: runs/TASK-seedS).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite an existing run directory.
    #[arg(long)]
    pub force: bool,
    /// Continue the run in DIR from its last checkpoint (other options come from the run);
    /// several directories (the runs of --seeds) continue together.
    #[arg(long, value_name = "DIR", num_args = 1.., conflicts_with_all = ["task", "robot", "urdf", "pop", "sigma0", "max_evals", "seed", "seeds", "out", "force", "worlds", "holdout", "init_from"])]
    pub resume: Vec<PathBuf>,
    /// Keep optimising after the goal is reached (until the budget or another criterion stops it).
    #[arg(long)]
    pub keep_going: bool,
    /// Plain progress lines even on a terminal.
    #[arg(long)]
    pub no_progress_bar: bool,
    /// Randomised worlds per candidate (default: the task's `robust.scenarios`); 1 judges every
    /// candidate in the nominal world only (the task without its `[robust]` table).
    #[arg(long, value_parser = worlds)]
    pub worlds: Option<usize>,
    /// Held-out worlds the kept motion is judged on when the run finishes (robustness.json, with
    /// a seed of their own); 0 for none.
    #[arg(long, default_value_t = 200, value_parser = holdout)]
    pub holdout: usize,
    /// Warm start: begin (and restart) CMA-ES from the kept parameters of the run in DIR, which
    /// must have the same robot and map (the nominal motion of a task, say).
    #[arg(long, value_name = "DIR")]
    pub init_from: Option<PathBuf>,
}

/// `--seeds`: seeds and ranges of seeds, comma-separated ("1-5", "1,3,8", "1-3,10"), each
/// once; at most 256 runs.
fn seed_list(s: &str) -> Result<SeedList, String> {
    let mut seeds = vec![];
    for part in s.split(',').map(str::trim) {
        let number = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| format!("'{t}' is not a seed (a whole number, e.g. 1-5 or 1,3,8)"))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (number(a)?, number(b)?);
                if b < a {
                    return Err(format!("the range {part} runs backwards"));
                }
                if b - a >= MAX_SEEDS as u64 {
                    return Err(format!("the range {part} has more than {MAX_SEEDS} seeds"));
                }
                seeds.extend(a..=b);
            }
            None => seeds.push(number(part)?),
        }
    }
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("seed {} is named twice", w[0]));
    }
    if seeds.len() > MAX_SEEDS {
        return Err(format!(
            "{} seeds: at most {MAX_SEEDS} runs go together",
            seeds.len()
        ));
    }
    Ok(SeedList(seeds))
}

/// The seeds of `--seeds`, in the order given.
#[derive(Clone, Debug)]
pub struct SeedList(pub Vec<u64>);

/// The most runs `--seeds` starts at once (each is a thread and a run directory).
const MAX_SEEDS: usize = 256;

/// `--worlds`: 1 to the task's limit of worlds per candidate.
fn worlds(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|e| format!("{e}"))?;
    if (1..=hyq_gpu::task::robust::MAX_SCENARIOS).contains(&n) {
        Ok(n)
    } else {
        Err(format!(
            "must be between 1 and {}",
            hyq_gpu::task::robust::MAX_SCENARIOS
        ))
    }
}

/// `--holdout`/`--worlds` of evaluate: 0 (or 1) to a million worlds.
fn holdout(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|e| format!("{e}"))?;
    if n <= 1_000_000 {
        Ok(n)
    } else {
        Err("must be at most 1000000".into())
    }
}

#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Run directory written by `hyq-gpu optimize`.
    pub dir: PathBuf,
    /// Held-out worlds to draw.
    #[arg(long, default_value_t = 200, value_parser = worlds)]
    pub worlds: usize,
    /// Seed of the worlds (default: the run's held-out seed, as optimize draws them).
    #[arg(long)]
    pub seed: Option<u64>,
    /// A TOML file of ranges (the keys of a task's [robust] table, at the top level or under
    /// [robust]) to draw from instead of the task's, wider ones say; or a built-in task's name
    /// for its ranges (to judge a nominal run, say).
    #[arg(long, value_name = "FILE.toml")]
    pub ranges: Option<PathBuf>,
    /// Report to write (default: DIR/robustness.json, or DIR/robustness-STEM.json with --ranges).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Physics substeps per control step to judge with instead of the task's [sim] (a finer
    /// step, say: a world whose verdict changes with the step is the integrator's verdict, not
    /// the motion's). The report names the step it judged at.
    #[arg(long, value_parser = substeps)]
    pub substeps: Option<usize>,
    /// Backend that simulates the worlds.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    #[command(flatten)]
    pub cpu: CpuArgs,
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Run directory written by `hyq-gpu optimize`.
    pub dir: PathBuf,
    /// Seconds of the balancing controller after the policy (default: the task's, else 2).
    #[arg(long, value_parser = balance_seconds)]
    pub balance: Option<f64>,
    /// Trajectory CSV to write (default: DIR/replay.csv).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Backend that re-simulates the policy (the balancing hold runs on the CPU).
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    #[command(flatten)]
    pub cpu: CpuArgs,
    #[command(flatten)]
    pub world: WorldArgs,
}

/// One world to replay in (every value left out is the task's nominal one).
#[derive(Debug, Args)]
pub struct WorldArgs {
    /// Replay in held-out world N of the run's robustness.json (every parameter of that world).
    #[arg(long, value_name = "N", help_heading = "World")]
    pub holdout_world: Option<usize>,
    /// Coulomb friction coefficient.
    #[arg(long, value_parser = non_negative, help_heading = "World")]
    pub friction: Option<f64>,
    /// Contact normal stiffness, N/m.
    #[arg(long, value_parser = positive, help_heading = "World")]
    pub stiffness: Option<f64>,
    /// Contact normal damping, N s/m.
    #[arg(long, value_parser = non_negative, help_heading = "World")]
    pub damping: Option<f64>,
    /// Scale of the trunk's mass (and rotational inertia).
    #[arg(long, value_parser = positive, help_heading = "World")]
    pub trunk_mass_scale: Option<f64>,
    /// Control delay in control steps (the PD sees the target of that many steps ago).
    #[arg(long, help_heading = "World")]
    pub delay_steps: Option<usize>,
    /// Scale of every actuator's torque limit.
    #[arg(long, value_parser = non_negative, help_heading = "World")]
    pub effort_scale: Option<f64>,
}

impl WorldArgs {
    /// Whether any world option is given.
    pub fn any(&self) -> bool {
        self.holdout_world.is_some()
            || self.friction.is_some()
            || self.stiffness.is_some()
            || self.damping.is_some()
            || self.trunk_mass_scale.is_some()
            || self.delay_steps.is_some()
            || self.effort_scale.is_some()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    Csv,
    Json,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Run directory written by `hyq-gpu optimize`.
    pub dir: PathBuf,
    #[command(flatten)]
    pub references: ReferencesArgs,
}

/// How `export` (and `library pick`) writes a run's references.
#[derive(Debug, Args)]
pub struct ReferencesArgs {
    /// Sample rate in Hz.
    #[arg(long, default_value_t = 1000.0, value_parser = rate)]
    pub rate: f64,
    #[arg(long, value_enum, default_value_t = FormatArg::Csv)]
    pub format: FormatArg,
    /// Output file (default: the run directory's references.csv or .json).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl ReferencesArgs {
    /// Writes the references of the run in `dir`; returns the file's path.
    pub fn export(self, dir: &std::path::Path) -> Result<PathBuf, hyq_gpu::run::RunError> {
        let format = match self.format {
            FormatArg::Csv => hyq_gpu::run::export::Format::Csv,
            FormatArg::Json => hyq_gpu::run::export::Format::Json,
        };
        hyq_gpu::run::export::export(dir, self.rate, format, self.out)
    }
}

#[derive(Debug, Args)]
pub struct ModelArgs {
    /// URDF file to load (default: the embedded HyQ2Max); its robot description is derived from
    /// its names unless --robot names one.
    pub urdf: Option<PathBuf>,
    /// A robot description to apply: a built-in (hyq2max, hyq, anymal_c, solo12) or a file
    /// (.toml).
    #[arg(long, value_name = "NAME|FILE")]
    pub robot: Option<String>,
    /// Also check a task's simulation settings on this robot: its physics step against the
    /// largest stable one in the stiffest world of its [robust] ranges.
    #[arg(long, value_name = "TASK")]
    pub task: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ScenarioArg {
    /// Stand in the nominal pose, feet on the ground.
    Stand,
    /// Drop from --height metres (lowest point above the ground).
    Drop,
    /// Lie on the left side (rolled 90 degrees) and settle.
    Side,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PrecisionArg {
    /// 32-bit floats (what the GPU computes in).
    F32,
    /// 64-bit floats (the accuracy reference).
    F64,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// URDF file to load (default: the embedded HyQ2Max).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// A robot description to apply: a built-in (hyq2max, hyq, anymal_c, solo12) or a file
    /// (.toml); it gives the nominal pose, the feet and the contact spheres.
    #[arg(long, value_name = "NAME|FILE")]
    pub robot: Option<String>,
    /// How the simulation starts.
    #[arg(long, value_enum, default_value_t = ScenarioArg::Stand)]
    pub scenario: ScenarioArg,
    /// Drop height in m (for --scenario drop).
    #[arg(long, default_value_t = 0.3, value_parser = non_negative)]
    pub height: f64,
    /// Simulated time in s.
    #[arg(long, default_value_t = 5.0, value_parser = positive)]
    pub duration: f64,
    /// PD proportional gain, N m/rad (default: the robot description's; HyQ2Max's 600).
    #[arg(long, value_parser = non_negative)]
    pub kp: Option<f64>,
    /// PD derivative gain, N m s/rad (default: the robot description's; HyQ2Max's 10).
    #[arg(long, value_parser = non_negative)]
    pub kd: Option<f64>,
    /// Control step in s.
    #[arg(long, default_value_t = 0.001, value_parser = positive)]
    pub dt: f64,
    /// Physics substeps per control step.
    #[arg(long, default_value_t = 1, value_parser = substeps)]
    pub substeps: usize,
    /// Contact normal stiffness, N/m.
    #[arg(long, default_value_t = 1e5, value_parser = positive)]
    pub stiffness: f64,
    /// Contact normal damping, N s/m.
    #[arg(long, default_value_t = 1e3, value_parser = non_negative)]
    pub damping: f64,
    /// Coulomb friction coefficient.
    #[arg(long, default_value_t = 0.9, value_parser = non_negative)]
    pub friction: f64,
    /// Floating-point precision of the simulation.
    #[arg(long, value_enum, default_value_t = PrecisionArg::F32)]
    pub precision: PrecisionArg,
    /// Backend that simulates (gpu needs --precision f32).
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// Output CSV file.
    #[arg(long, short, default_value = "trajectory.csv")]
    pub out: PathBuf,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    pub force: bool,
}
