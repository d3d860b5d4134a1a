//! The `hyq-gpu` binary: parses the command line, runs it, prints the error chain on failure.

mod bench;
mod cli;

use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Parser;

use cli::{
    BackendArg, Cli, Command, ExportArgs, FormatArg, ModelArgs, OptimizeArgs, PlotArgs,
    PrecisionArg, ReplayArgs, ScenarioArg, SimulateArgs, ViewArgs,
};
use hyq_gpu::backend::{Backend, CpuBackend};
use hyq_gpu::dynamics::ContactParams;
use hyq_gpu::gpu::{AdapterChoice, GpuBackend, list_adapters};
use hyq_gpu::model::urdf::load_from_file;
use hyq_gpu::run::{self, Checkpoint, GenerationRow, OptimizeOptions, RunError};
use hyq_gpu::sim::{Scenario, initial_state, simulate_pd};
use hyq_gpu::spatial::Scalar;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::{BUILTIN, Task};
use hyq_gpu::{Model, SimConfig};

/// An error caused by the user's input (exit code 2), as opposed to a failure while running (1).
/// It shows as the error it wraps.
#[derive(Debug)]
struct BadInput(anyhow::Error);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(&self.0, f)
    }
}

impl std::error::Error for BadInput {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

fn bad_input(e: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(BadInput(e.into()))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let mut chain = e.chain();
            if let Some(first) = chain.next() {
                eprintln!("error: {first}");
            }
            for cause in chain {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(if e.downcast_ref::<BadInput>().is_some() {
                2
            } else {
                1
            })
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Model(args) => cmd_model(args),
        Command::Simulate(args) => cmd_simulate(args),
        Command::Optimize(args) => cmd_optimize(args),
        Command::Replay(args) => cmd_replay(args),
        Command::Export(args) => cmd_export(args),
        Command::Tasks => cmd_tasks(),
        Command::Plot(args) => cmd_plot(args),
        Command::View(args) => cmd_view(args),
        Command::Info => cmd_info(),
        Command::Bench(args) => bench::cmd_bench(args),
    }
}

fn load_model(urdf: &Option<std::path::PathBuf>) -> Result<Model<f64>> {
    let model = match urdf {
        Some(path) => load_from_file(path)
            .map_err(bad_input)
            .with_context(|| format!("loading {}", path.display()))?,
        None => Model::hyq2max(),
    };
    for w in &model.warnings {
        eprintln!("warning: {w}");
    }
    Ok(model)
}

fn fmt_limit(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        "-".to_string()
    }
}

fn cmd_model(args: ModelArgs) -> Result<()> {
    let m = load_model(&args.urdf)?;
    println!("robot '{}'", m.name);
    println!(
        "{} bodies, {} joints, {} collision spheres, total mass {:.3} kg",
        m.nbody(),
        m.nq(),
        m.spheres.len(),
        m.total_mass()
    );
    println!("\nbodies (merged links included):");
    println!(
        "  {:>3} {:<28} {:<28} {:>9} {:>28}",
        "#", "body", "parent", "mass kg", "COM in body frame (m)"
    );
    for i in 0..m.nbody() {
        let b = &m.body_inertia[i];
        let parent = if i == 0 {
            "(floating base)".to_string()
        } else {
            m.body_name[m.body_parent[i]].clone()
        };
        println!(
            "  {:>3} {:<28} {:<28} {:>9.4} {:>28}",
            i,
            m.body_name[i],
            parent,
            b.mass,
            format!("({:.4}, {:.4}, {:.4})", b.com.x, b.com.y, b.com.z)
        );
    }
    println!("\njoints:");
    println!(
        "  {:>3} {:<24} {:<11} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "#", "joint", "kind", "lower", "upper", "effort", "velocity", "damping"
    );
    for (j, jt) in m.joints.iter().enumerate() {
        println!(
            "  {:>3} {:<24} {:<11} {:>9} {:>9} {:>9} {:>9} {:>8.3}",
            j,
            jt.name,
            format!("{:?}", jt.kind).to_lowercase(),
            fmt_limit(jt.lower),
            fmt_limit(jt.upper),
            fmt_limit(jt.effort),
            fmt_limit(jt.velocity),
            jt.damping
        );
    }
    println!("\ncollision spheres:");
    println!(
        "  {:>3} {:<24} {:<24} {:>8} {:>28}",
        "#", "link", "body", "radius", "centre in body frame (m)"
    );
    for (k, s) in m.spheres.iter().enumerate() {
        println!(
            "  {:>3} {:<24} {:<24} {:>8.4} {:>28}{}",
            k,
            s.link,
            m.body_name[s.body],
            s.radius,
            format!("({:.4}, {:.4}, {:.4})", s.center.x, s.center.y, s.center.z),
            if s.is_foot { "  foot" } else { "" }
        );
    }
    Ok(())
}

fn check_positive(what: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(bad_input(anyhow::anyhow!(
            "{what} must be a positive finite number, got {v}"
        )));
    }
    Ok(())
}

fn cmd_simulate(args: SimulateArgs) -> Result<()> {
    check_positive("--duration", args.duration)?;
    check_positive("--dt", args.dt)?;
    check_positive("--stiffness", args.stiffness)?;
    for (what, v) in [
        ("--kp", args.kp),
        ("--kd", args.kd),
        ("--damping", args.damping),
        ("--friction", args.friction),
        ("--height", args.height),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad_input(anyhow::anyhow!(
                "{what} must be a finite number >= 0, got {v}"
            )));
        }
    }
    if args.substeps == 0 {
        return Err(bad_input(anyhow::anyhow!("--substeps must be at least 1")));
    }
    if args.out.exists() && !args.force {
        return Err(bad_input(anyhow::anyhow!(
            "{} exists; pass --force to overwrite it",
            args.out.display()
        )));
    }
    let model = load_model(&args.urdf)?;
    match (args.backend, args.precision) {
        (BackendArg::Gpu, PrecisionArg::F64) => Err(bad_input(anyhow::anyhow!(
            "--backend gpu computes in f32: use --precision f32 or --backend cpu"
        ))),
        (_, PrecisionArg::F64) | (BackendArg::Cpu, _) => match args.precision {
            PrecisionArg::F32 => simulate_in::<f32>(&model.cast(), &args),
            PrecisionArg::F64 => simulate_in::<f64>(&model, &args),
        },
        (arg, PrecisionArg::F32) => {
            let model32: Model<f32> = model.cast();
            let (cfg, state, pose) = simulate_setup(&model32, &args);
            let problem = Problem::holding(
                model32.clone(),
                cfg,
                state,
                &pose,
                args.kp,
                args.kd,
                args.duration,
            );
            let choice = if arg == BackendArg::Gpu {
                AdapterChoice::Any
            } else {
                AdapterChoice::Hardware
            };
            match (GpuBackend::for_problem(choice, &problem, 1), arg) {
                (Ok(mut g), _) => {
                    eprintln!("backend: {}", g.name());
                    simulate_gpu(&problem, &args, &mut g)
                }
                (Err(e), BackendArg::Gpu) => {
                    Err(bad_input(anyhow::Error::new(e).context("--backend gpu")))
                }
                (Err(e), _) => {
                    eprintln!("backend: auto -> cpu ({e})");
                    simulate_in::<f32>(&model32, &args)
                }
            }
        }
    }
}

/// The simulation's settings, start state and held pose, from the command line.
fn simulate_setup<T: Scalar>(
    model: &Model<T>,
    args: &SimulateArgs,
) -> (SimConfig<T>, hyq_gpu::State<T>, Vec<T>) {
    let cfg = SimConfig::<f64> {
        dt: args.dt,
        substeps: args.substeps,
        contact: ContactParams {
            stiffness: args.stiffness,
            damping: args.damping,
            friction: args.friction,
            ..ContactParams::default()
        },
        ..SimConfig::default()
    }
    .cast::<T>();
    let scenario = match args.scenario {
        ScenarioArg::Stand => Scenario::Stand,
        ScenarioArg::Drop => Scenario::Drop {
            height: args.height,
        },
        ScenarioArg::Side => Scenario::Side,
    };
    let (state, pose) = initial_state(model, &cfg, scenario);
    (cfg, state, pose)
}

/// `simulate` on the GPU backend: the pose held by a one-kernel policy, traced on the device.
fn simulate_gpu(problem: &Problem, args: &SimulateArgs, gpu: &mut GpuBackend) -> Result<()> {
    let start = std::time::Instant::now();
    let (rollout, samples) = gpu.trajectory(problem, &problem.initial_params())?;
    let mut traj = problem.prelude.clone();
    traj.samples.extend(samples.into_iter().map(|mut s| {
        // As the CPU's `simulate` records: no targets, no per-foot forces.
        s.q_target.clear();
        s.foot_forces.clear();
        s
    }));
    traj.finite = !rollout.running.non_finite;
    report_simulation(&problem.model, args, &traj, start.elapsed().as_secs_f64())
}

fn simulate_in<T: Scalar>(model: &Model<T>, args: &SimulateArgs) -> Result<()> {
    let (cfg, mut state, pose) = simulate_setup(model, args);
    let start = std::time::Instant::now();
    let traj = simulate_pd(
        model,
        &cfg,
        &mut state,
        &pose,
        args.kp,
        args.kd,
        args.duration,
    );
    report_simulation(model, args, &traj, start.elapsed().as_secs_f64())
}

fn report_simulation<T: Scalar>(
    model: &Model<T>,
    args: &SimulateArgs,
    traj: &hyq_gpu::sim::Trajectory,
    wall: f64,
) -> Result<()> {
    traj.write_csv(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let last = traj.samples.last().expect("at least the initial sample");
    println!(
        "simulated {:.3} s in {:.3} s ({:.0} simulated s per s); wrote {} ({} rows)",
        last.time,
        wall,
        last.time / wall.max(1e-9),
        args.out.display(),
        traj.samples.len()
    );
    println!(
        "final: base ({:.4}, {:.4}, {:.4}) m, roll/pitch/yaw ({:.2}, {:.2}, {:.2}) deg, normal force {:.1} N (m g = {:.1} N), deepest penetration {:.4} m",
        last.base_pos[0],
        last.base_pos[1],
        last.base_pos[2],
        last.base_rpy[0].to_degrees(),
        last.base_rpy[1].to_degrees(),
        last.base_rpy[2].to_degrees(),
        last.normal_force,
        model.total_mass().as_f64() * 9.81,
        last.max_penetration
    );
    if !traj.finite {
        bail!(
            "the simulation became non-finite at t = {:.4} s; try a smaller --dt or more --substeps",
            last.time
        );
    }
    Ok(())
}

/// Task and run-directory errors caused by the user's input get exit code 2.
fn classify_run_error(e: RunError) -> anyhow::Error {
    match e {
        RunError::Exists(_)
        | RunError::NotARun { .. }
        | RunError::Corrupt { .. }
        | RunError::Finished(..)
        | RunError::Task(_) => bad_input(e),
        other => other.into(),
    }
}

fn cmd_tasks() -> Result<()> {
    for (name, text) in BUILTIN {
        let t = Task::from_toml(text, name).map_err(bad_input)?;
        println!("{name:<14} {}", t.description);
        println!(
            "{:<14} population {}, sigma0 {}, budget {} rollouts, {} parameters ({:?} map)",
            "",
            t.search.population,
            t.search.sigma0,
            t.search.max_evals,
            t.policy.kernels
                * if t.policy.map == hyq_gpu::policy::MapKind::Independent {
                    12
                } else {
                    6
                },
            t.policy.map
        );
    }
    println!(
        "\nA task file (TOML) with the same fields can be passed to --task; `hyq-gpu optimize` stores the resolved task in its run directory as task.toml."
    );
    Ok(())
}

/// The backend for `arg`. Auto takes a hardware GPU when there is one and the population fits
/// it, else the CPU backend, and says which; an explicit `gpu` that cannot run is bad input.
fn make_backend(
    arg: BackendArg,
    threads: usize,
    problem: &Problem,
    population: usize,
) -> Result<Box<dyn Backend>> {
    let cpu = || -> Result<Box<dyn Backend>> { Ok(Box::new(CpuBackend::new(threads)?)) };
    match arg {
        BackendArg::Cpu => cpu(),
        BackendArg::Gpu => {
            let gpu = GpuBackend::for_problem(AdapterChoice::Any, problem, population)
                .map_err(|e| bad_input(anyhow::Error::new(e).context("--backend gpu")))?;
            if gpu.is_software() {
                eprintln!(
                    "backend: gpu on a software adapter ({}); expect CPU-like speed",
                    gpu.device_description()
                );
            }
            Ok(Box::new(gpu))
        }
        BackendArg::Auto => {
            match GpuBackend::for_problem(AdapterChoice::Hardware, problem, population) {
                Ok(gpu) => {
                    eprintln!("backend: auto -> {}", gpu.name());
                    Ok(Box::new(gpu))
                }
                Err(e) => {
                    let be = cpu()?;
                    eprintln!("backend: auto -> {} ({e})", be.name());
                    Ok(be)
                }
            }
        }
    }
}

fn cmd_info() -> Result<()> {
    let adapters = list_adapters();
    if adapters.is_empty() {
        println!(
            "no GPU adapters: the GPU backend is unavailable (on Debian, `apt install mesa-vulkan-drivers` gives the lavapipe software driver); the CPU backend has {} threads",
            rayon::current_num_threads()
        );
        return Ok(());
    }
    println!("{} adapter(s):", adapters.len());
    for (i, a) in adapters.iter().enumerate() {
        println!("[{i}] {}", a.name);
        println!(
            "    backend {}, type {}, driver {}",
            a.backend, a.device_type, a.driver
        );
        println!(
            "    max storage buffer binding {} MiB, max buffer {} MiB, {} storage buffers per stage, {} invocations per workgroup, {} workgroups per dimension",
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_storage_buffers_per_shader_stage,
            a.max_compute_invocations_per_workgroup,
            a.max_compute_workgroups_per_dimension
        );
    }
    match GpuBackend::new(AdapterChoice::Hardware) {
        Ok(g) => println!("--backend auto takes: {}", g.name()),
        Err(e) => println!("--backend auto takes the CPU backend ({e})"),
    }
    Ok(())
}

/// Progress: a bar on a terminal, otherwise a plain line at most every second.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    last_line: std::time::Instant,
    start_rollouts: usize,
    start: std::time::Instant,
}

impl Progress {
    fn new(total: usize, plain: bool, done: usize) -> Self {
        use std::io::IsTerminal;
        let bar = (!plain && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30.cyan/blue} {pos}/{len} rollouts  {msg}  ETA {eta}",
                )
                .expect("valid template"),
            );
            b.set_position(done as u64);
            b
        });
        Self {
            bar,
            last_line: std::time::Instant::now() - std::time::Duration::from_secs(10),
            start_rollouts: done,
            start: std::time::Instant::now(),
        }
    }

    /// Shows a generation; always asks the run to go on.
    fn update(&mut self, row: &GenerationRow, ck: &Checkpoint) -> bool {
        let rate = (row.rollouts - self.start_rollouts) as f64
            / self.start.elapsed().as_secs_f64().max(1e-9);
        let msg = format!(
            "gen {} best {:.3} median {:.3} sigma {:.4} {:.0} rollouts/s{}",
            row.generation,
            row.best_so_far,
            row.median,
            row.sigma,
            rate,
            match ck.first_success_rollouts {
                Some(n) => format!(" goal reached at {n}"),
                None => String::new(),
            }
        );
        match &self.bar {
            Some(b) => {
                b.set_position(row.rollouts as u64);
                b.set_message(msg);
            }
            None => {
                if self.last_line.elapsed().as_secs_f64() >= 1.0 || ck.stop_reason.is_some() {
                    eprintln!("rollouts {}/{}: {msg}", row.rollouts, ck.max_evals);
                    self.last_line = std::time::Instant::now();
                }
            }
        }
        true
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

fn print_outcome(outcome: &run::RunOutcome) {
    let ck = &outcome.checkpoint;
    println!(
        "\nstopped: {}",
        ck.stop_reason.as_deref().unwrap_or("interrupted")
    );
    let last = ck.rows.last();
    println!(
        "{} rollouts, {} generations, {:.1} s",
        last.map_or(0, |r| r.rollouts),
        last.map_or(0, |r| r.generation),
        ck.wall_seconds
    );
    match ck.first_success_rollouts {
        Some(n) => println!(
            "goal first reached after {n} rollouts ({:.1} s)",
            ck.first_success_seconds.unwrap_or(0.0)
        ),
        None => println!("goal not reached"),
    }
    if let Some(c) = &ck.chosen {
        println!(
            "kept candidate: cost {:.4} (rollout {})",
            c.cost, c.rollouts
        );
    }
    if let Some(r) = &outcome.report {
        println!("{r}");
    }
    println!("run directory: {}", outcome.dir.display());
}

/// The largest population a run of `task` can reach: IPOP doubles it at each restart while the
/// budget allows one generation of it (the backend must fit that one too).
fn largest_population(task: &Task) -> usize {
    let s = &task.search;
    let mut p = s.population;
    while s.restarts && p.saturating_mul(2) <= s.max_evals {
        p *= 2;
    }
    p
}

fn cmd_optimize(args: OptimizeArgs) -> Result<()> {
    if let Some(dir) = &args.resume {
        let task = run::load_run_task(dir).map_err(classify_run_error)?;
        let meta = run::load_meta(dir).map_err(classify_run_error)?;
        let problem = Problem::new(&task).map_err(bad_input)?;
        // The run's own backend by default: the backends differ in the last bits, so another one
        // would not continue the run exactly.
        let arg = args.backend.unwrap_or(if meta.backend.starts_with("gpu") {
            BackendArg::Gpu
        } else {
            BackendArg::Cpu
        });
        let mut backend = make_backend(arg, args.threads, &problem, largest_population(&task))?;
        drop(problem);
        let ck: Checkpoint = serde_json::from_str(
            &std::fs::read_to_string(dir.join("checkpoint.json")).map_err(|_| {
                classify_run_error(RunError::NotARun {
                    dir: dir.clone(),
                    what: "checkpoint.json",
                })
            })?,
        )
        .map_err(|e| {
            bad_input(anyhow::anyhow!(
                "{}: {e}",
                dir.join("checkpoint.json").display()
            ))
        })?;
        let done = ck.rows.last().map_or(0, |r| r.rollouts);
        let mut progress = Progress::new(ck.max_evals, args.no_progress_bar, done);
        eprintln!("resuming {} at {} rollouts", dir.display(), done);
        let outcome = run::resume(dir, backend.as_mut(), &mut |row, ck| {
            progress.update(row, ck)
        })
        .map_err(classify_run_error)?;
        progress.finish();
        print_outcome(&outcome);
        return Ok(());
    }
    let mut task = Task::load(&args.task).map_err(bad_input)?;
    if let Some(p) = args.pop {
        if p < 2 {
            return Err(bad_input(anyhow::anyhow!(
                "--pop must be at least 2, got {p}"
            )));
        }
        task.search.population = p;
    }
    if let Some(s) = args.sigma0 {
        if !(s.is_finite() && s > 0.0) {
            return Err(bad_input(anyhow::anyhow!(
                "--sigma0 must be a positive finite number, got {s}"
            )));
        }
        task.search.sigma0 = s;
    }
    if let Some(m) = args.max_evals {
        if m < 1 {
            return Err(bad_input(anyhow::anyhow!("--max-evals must be at least 1")));
        }
        task.search.max_evals = m;
    }
    task.validate().map_err(bad_input)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| format!("runs/{}-seed{}", task.name, args.seed).into());
    let problem_check = Problem::new(&task).map_err(bad_input)?;
    let mut backend = make_backend(
        args.backend.unwrap_or(BackendArg::Auto),
        args.threads,
        &problem_check,
        largest_population(&task),
    )?;
    eprintln!(
        "task {}: {} parameters, population {}, sigma0 {}, budget {} rollouts, {} backend; writing {}",
        task.name,
        problem_check.nparams(),
        task.search.population,
        task.search.sigma0,
        task.search.max_evals,
        backend.name(),
        out.display()
    );
    drop(problem_check);
    let opts = OptimizeOptions {
        task: task.clone(),
        out,
        seed: args.seed,
        force: args.force,
        stop_on_success: !args.keep_going,
        active_cma: true,
    };
    let mut progress = Progress::new(task.search.max_evals, args.no_progress_bar, 0);
    let outcome = run::optimize(&opts, backend.as_mut(), &mut |row, ck| {
        progress.update(row, ck)
    })
    .map_err(classify_run_error)?;
    progress.finish();
    print_outcome(&outcome);
    Ok(())
}

fn cmd_replay(args: ReplayArgs) -> Result<()> {
    let task = run::load_run_task(&args.dir).map_err(classify_run_error)?;
    let best = run::load_best(&args.dir).map_err(classify_run_error)?;
    let seconds = args.balance.or(task.success.balance_seconds).unwrap_or(2.0);
    if !(seconds.is_finite() && seconds >= 0.0) {
        return Err(bad_input(anyhow::anyhow!(
            "--balance must be a finite number >= 0, got {seconds}"
        )));
    }
    let problem = Problem::new(&task).map_err(bad_input)?;
    if best.params.len() != problem.nparams() {
        return Err(bad_input(anyhow::anyhow!(
            "best.json has {} parameters but the task needs {}",
            best.params.len(),
            problem.nparams()
        )));
    }
    let mut backend = make_backend(args.backend, args.threads, &problem, 1)?;
    let replay = run::replay_params(backend.as_mut(), &problem, &best.params, seconds)?;
    let out = args.out.unwrap_or_else(|| args.dir.join("replay.csv"));
    replay
        .trajectory
        .write_csv(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    let s = &replay.summary;
    println!(
        "task {} (cost {:.4}, kept at rollout {})",
        task.name, s.cost, best.rollouts
    );
    println!(
        "at T = {:.2} s: trunk ({:.3}, {:.3}, {:.3}) m, roll/pitch/yaw ({:.2}, {:.2}, {:.2}) deg, |v| {:.3} m/s, |omega| {:.3} rad/s, peak torque {:.0}% of the limit",
        problem.policy.horizon,
        s.final_position[0],
        s.final_position[1],
        s.final_position[2],
        s.final_rpy[0].to_degrees(),
        s.final_rpy[1].to_degrees(),
        s.final_rpy[2].to_degrees(),
        s.final_linear_velocity
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt(),
        s.final_angular_velocity
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt(),
        s.peak_torque_ratio * 100.0
    );
    if let Some(b) = &replay.balance {
        println!(
            "balancing controller for {:.1} s: max |roll| {:.2} deg, max |pitch| {:.2} deg",
            b.seconds, b.max_roll_deg, b.max_pitch_deg
        );
    }
    println!("{}", replay.report);
    println!("wrote {}", out.display());
    Ok(())
}

fn cmd_export(args: ExportArgs) -> Result<()> {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(bad_input(anyhow::anyhow!(
            "--rate must be a positive number of Hz, got {}",
            args.rate
        )));
    }
    let format = match args.format {
        FormatArg::Csv => run::export::Format::Csv,
        FormatArg::Json => run::export::Format::Json,
    };
    let path =
        run::export::export(&args.dir, args.rate, format, args.out).map_err(classify_run_error)?;
    println!("wrote {}", path.display());
    Ok(())
}

fn cmd_plot(args: PlotArgs) -> Result<()> {
    use hyq_gpu::report::{ReportError, plots};
    let data = plots::PlotData::load(&args.path).map_err(|e| match e {
        ReportError::Draw { .. } => anyhow::Error::new(e),
        other => bad_input(other),
    })?;
    let out = args.out.unwrap_or_else(|| {
        if args.path.is_dir() {
            args.path.join("plots")
        } else {
            args.path
                .parent()
                .unwrap_or(std::path::Path::new("."))
                .join("plots")
        }
    });
    for f in plots::plot(&data, &out)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}

fn cmd_view(args: ViewArgs) -> Result<()> {
    use hyq_gpu::report::{ReportError, view};
    let path = view::view(&args.path, args.out).map_err(|e| match e {
        ReportError::Draw { .. } => anyhow::Error::new(e),
        other => bad_input(other),
    })?;
    println!("wrote {} (open it in a browser)", path.display());
    Ok(())
}
