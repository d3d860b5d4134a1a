//! The `hyq-gpu` binary: parses the command line, runs it, prints the error chain on failure.

mod cli;

use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Parser;

use cli::{Cli, Command, ModelArgs, PrecisionArg, ScenarioArg, SimulateArgs};
use hyq_gpu::dynamics::ContactParams;
use hyq_gpu::model::urdf::load_from_file;
use hyq_gpu::sim::{Scenario, initial_state, simulate_pd};
use hyq_gpu::spatial::Scalar;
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
    match args.precision {
        PrecisionArg::F32 => simulate_in::<f32>(&model.cast(), &args),
        PrecisionArg::F64 => simulate_in::<f64>(&model, &args),
    }
}

fn simulate_in<T: Scalar>(model: &Model<T>, args: &SimulateArgs) -> Result<()> {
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
    let (mut state, pose) = initial_state(model, &cfg, scenario);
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
    let wall = start.elapsed().as_secs_f64();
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
