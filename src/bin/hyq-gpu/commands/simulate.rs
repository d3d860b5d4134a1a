//! `hyq-gpu simulate`: the robot holding its nominal pose under PD, written as a trajectory CSV.

use anyhow::{Context, Result, bail};

use hyq_gpu::backend::Backend;
use hyq_gpu::dynamics::ContactParams;
use hyq_gpu::gpu::{AdapterChoice, GpuBackend};
use hyq_gpu::sim::{Scenario, initial_state, simulate_pd};
use hyq_gpu::spatial::Real;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::{Model, SimConfig};

use super::load_model;
use crate::args::{BackendArg, PrecisionArg, ScenarioArg, SimulateArgs};
use crate::bad_input;

pub fn run(args: SimulateArgs) -> Result<()> {
    let steps = args.duration / args.dt;
    if steps > hyq_gpu::task::MAX_CONTROL_STEPS {
        return Err(bad_input(anyhow::anyhow!(
            "--duration {} s at --dt {:e} s is {steps:.3e} control steps; at most {:.0}",
            args.duration,
            args.dt,
            hyq_gpu::task::MAX_CONTROL_STEPS
        )));
    }
    if args.out.exists() && !args.force {
        return Err(bad_input(anyhow::anyhow!(
            "{} exists; pass --force to overwrite it",
            args.out.display()
        )));
    }
    let model = load_model(&args.urdf, &args.robot)?;
    if model.spheres.is_empty() {
        return Err(bad_input(anyhow::anyhow!(
            "the robot has no contact spheres, so it would fall through the ground: give it \
             sphere, box or cylinder <collision> shapes, or a robot description with [[spheres]] \
             (--robot NAME|FILE; `hyq-gpu model --robot solo12 URDF` shows one)"
        )));
    }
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
                args.kp.unwrap_or(model.gains.kp),
                args.kd.unwrap_or(model.gains.kd),
                args.duration,
            );
            let choice = if arg == BackendArg::Gpu {
                AdapterChoice::Any
            } else {
                AdapterChoice::Hardware
            };
            match (GpuBackend::for_system(choice, &problem.system, 1), arg) {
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
fn simulate_setup<T: Real>(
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
    let (rollout, samples) = gpu.trajectory(&problem.system, &problem.initial_params())?;
    let mut traj = problem.prelude.clone();
    traj.samples.extend(samples.into_iter().map(|mut s| {
        // As the CPU's `simulate` records: no targets, no per-foot forces.
        s.q_target.clear();
        s.foot_forces.clear();
        s
    }));
    traj.finite = !rollout.running.non_finite;
    report_simulation(
        &problem.system.model,
        args,
        &traj,
        start.elapsed().as_secs_f64(),
    )
}

fn simulate_in<T: Real>(model: &Model<T>, args: &SimulateArgs) -> Result<()> {
    let (cfg, mut state, pose) = simulate_setup(model, args);
    let start = std::time::Instant::now();
    let traj = simulate_pd(
        model,
        &cfg,
        &mut state,
        &pose,
        args.kp.unwrap_or(model.gains.kp),
        args.kd.unwrap_or(model.gains.kd),
        args.duration,
    );
    report_simulation(model, args, &traj, start.elapsed().as_secs_f64())
}

fn report_simulation<T: Real>(
    model: &Model<T>,
    args: &SimulateArgs,
    traj: &hyq_gpu::sim::Trajectory,
    wall: f64,
) -> Result<()> {
    // The robot beside the CSV first, so that `view` draws the robot that ran.
    let choice = hyq_gpu::task::RobotChoice {
        robot: args.robot.clone(),
        urdf: args.urdf.clone(),
    };
    hyq_gpu::report::sidecar::write(&args.out, &choice)
        .with_context(|| format!("cannot record the robot of {}", args.out.display()))?;
    traj.write_csv(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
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
