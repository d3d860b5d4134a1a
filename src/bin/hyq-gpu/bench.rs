//! `hyq-gpu bench`: physics throughput of each backend on a task's rollouts, for batches of
//! candidates, as a table and as JSON; optionally the wall time of a whole optimisation.

use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::args::{BenchArgs, BenchBackend};
use hyq_gpu::backend::{Backend, CpuBackend};
use hyq_gpu::gpu::{AdapterChoice, GpuBackend};
use hyq_gpu::run::{self, OptimizeOptions};
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;

/// Simulates a batch of candidates once; returns the device's own time for it, seconds, where
/// the backend measures one (a GPU's timestamps).
type Measure<'a> = Box<dyn FnMut(&[Vec<f64>]) -> Result<Option<f64>> + 'a>;

#[derive(Debug, Serialize)]
struct Row {
    backend: String,
    device: String,
    batch: usize,
    steps_per_rollout: usize,
    median_seconds: f64,
    /// Physics steps (rollouts x control steps x substeps) per second.
    steps_per_second: f64,
    simulated_seconds_per_second: f64,
    /// Whole-horizon rollouts per second at this rate.
    rollouts_per_second: f64,
    /// The device's own time (GPU timestamps, first dispatch's start to last one's end), median
    /// seconds, and the physics steps per second at it; None without timestamps.
    device_seconds: Option<f64>,
    device_steps_per_second: Option<f64>,
}

#[derive(Debug, Serialize)]
struct OptimizeRow {
    backend: String,
    device: String,
    rollouts: usize,
    generations: usize,
    wall_seconds: f64,
    goal_reached: bool,
}

#[derive(Debug, Serialize)]
struct Report {
    task: String,
    machine: String,
    throughput: Vec<Row>,
    optimize: Vec<OptimizeRow>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!(
        "{cpu}, {} threads",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    )
}

pub fn run(args: BenchArgs) -> Result<()> {
    let task = Task::load(&args.task)?;
    let mut problem = Problem::new(&task)?;
    let steps = args.steps.min(problem.system.steps);
    // Only the measured steps are simulated (the GPU runs the rollout prefix, like the CPU).
    problem.system.steps = steps;
    problem
        .system
        .basis
        .truncate(steps * problem.system.policy.kernels);
    let repeat = args.repeat;
    let substeps = problem.system.cfg.substeps.max(1);
    let dt = problem.system.cfg.dt as f64;
    let mut rows = vec![];
    let mut gpu: Option<GpuBackend> = None;
    println!(
        "{:<9} {:<44} {:>7} {:>14} {:>12} {:>12} {:>16}",
        "backend", "device", "batch", "steps/s", "sim s/s", "rollouts/s", "device steps/s"
    );
    let mut measured = vec![];
    for &backend in &args.backends {
        match backend {
            BenchBackend::Gpu => measured.push((backend, None)),
            _ => measured.extend(args.lanes.iter().map(|&l| (backend, Some(l)))),
        }
    }
    for (backend, lanes) in measured {
        let name = match lanes {
            Some(l) => format!("{} x{l}", backend.label()),
            None => backend.label().to_string(),
        };
        let name = name.as_str();
        let (device, mut measure): (String, Measure) = match (backend, lanes) {
            (BenchBackend::Cpu1 | BenchBackend::Cpu, Some(lanes)) => {
                let threads = if backend == BenchBackend::Cpu1 { 1 } else { 0 };
                let mut cpu = CpuBackend::with_lanes(threads, lanes)?;
                let device = format!(
                    "{} thread(s), {lanes} lane(s), of {}",
                    cpu.cpu_threads().unwrap_or(1),
                    machine().replace("(R)", "")
                );
                let p = &problem;
                (
                    device,
                    Box::new(move |c: &[Vec<f64>]| {
                        std::hint::black_box(cpu.evaluate(p, c)?);
                        Ok(None)
                    }),
                )
            }
            (BenchBackend::Cpu1 | BenchBackend::Cpu, None) => unreachable!("CPU rows have lanes"),
            (BenchBackend::Gpu, _) => {
                let g = match GpuBackend::new(AdapterChoice::Any) {
                    Ok(g) => g,
                    Err(e) => {
                        println!("{:<9} skipped: {e}", "gpu");
                        continue;
                    }
                };
                let device = g.device_description();
                let g = gpu.insert(g);
                let p = &problem;
                (
                    device,
                    Box::new(move |c: &[Vec<f64>]| {
                        g.run(&p.system, std::slice::from_ref(&p.system.start), c, steps)?;
                        Ok(g.last_device_seconds())
                    }),
                )
            }
        };
        for &batch in &args.batches {
            let c = problem.spread_candidates(batch, 0.05);
            // Warm-up (shader compilation, buffer allocation, thread start).
            measure(&c[..c.len().min(64)]).with_context(|| format!("{name}, batch {batch}"))?;
            measure(&c).with_context(|| format!("{name}, batch {batch}"))?;
            let mut times = vec![];
            let mut device_times = vec![];
            for _ in 0..repeat {
                let t = Instant::now();
                device_times.extend(measure(&c)?);
                times.push(t.elapsed().as_secs_f64());
            }
            let secs = median(times);
            let device_seconds = (!device_times.is_empty()).then(|| median(device_times));
            let physics_steps = (batch * steps * substeps) as f64;
            let row = Row {
                backend: name.to_string(),
                device: device.clone(),
                batch,
                steps_per_rollout: steps,
                median_seconds: secs,
                steps_per_second: physics_steps / secs,
                simulated_seconds_per_second: (batch * steps) as f64 * dt / secs,
                rollouts_per_second: batch as f64 * steps as f64
                    / (secs * problem_steps(&task, dt) as f64),
                device_seconds,
                device_steps_per_second: device_seconds.map(|d| physics_steps / d),
            };
            println!(
                "{:<9} {:<44} {:>7} {:>14.3e} {:>12.0} {:>12.1} {:>16}",
                row.backend,
                truncate(&row.device, 44),
                row.batch,
                row.steps_per_second,
                row.simulated_seconds_per_second,
                row.rollouts_per_second,
                row.device_steps_per_second
                    .map_or("-".into(), |r| format!("{r:.3e}"))
            );
            rows.push(row);
        }
    }
    drop(gpu);
    let mut optimize_rows = vec![];
    if args.optimize {
        for &which in &args.backends {
            let name = which.label();
            if which == BenchBackend::Cpu1 {
                continue;
            }
            let mut backend: Box<dyn Backend> = if which == BenchBackend::Gpu {
                match GpuBackend::new(AdapterChoice::Any) {
                    Ok(g) => Box::new(g),
                    Err(e) => {
                        println!("optimize on gpu skipped: {e}");
                        continue;
                    }
                }
            } else {
                Box::new(CpuBackend::new(0)?)
            };
            let mut t = Task::load("rear")?;
            // One stage from scratch, as the figures in BENCHMARKS.md were measured.
            t.search.stages.clear();
            t.search.population = 256;
            t.search.max_evals = 60_000;
            let dir =
                std::env::temp_dir().join(format!("hyq-gpu-bench-{}-{name}", std::process::id()));
            let opts = OptimizeOptions {
                task: t,
                out: dir.clone(),
                seed: 1,
                force: true,
                stop_on_success: true,
                active_cma: true,
                holdout: 0,
                initial_params: None,
            };
            let start = Instant::now();
            let outcome = run::optimize(&opts, backend.as_mut(), &mut |_, _| true)?;
            let wall = start.elapsed().as_secs_f64();
            let ck = &outcome.checkpoint;
            let row = OptimizeRow {
                backend: name.to_string(),
                device: backend.name(),
                rollouts: ck.rows.last().map_or(0, |r| r.rollouts),
                generations: ck.rows.len(),
                wall_seconds: wall,
                goal_reached: outcome.report.as_ref().is_some_and(|r| r.success),
            };
            println!(
                "optimize --task rear --pop 256 on {}: {} rollouts, {} generations, {:.1} s, goal {}",
                row.device,
                row.rollouts,
                row.generations,
                row.wall_seconds,
                if row.goal_reached {
                    "reached"
                } else {
                    "not reached"
                }
            );
            let _ = std::fs::remove_dir_all(&dir);
            optimize_rows.push(row);
        }
    }
    if let Some(path) = &args.json {
        let report = Report {
            task: task.name.clone(),
            machine: machine(),
            throughput: rows,
            optimize: optimize_rows,
        };
        hyq_gpu::durable::write(path, serde_json::to_string_pretty(&report)?.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn problem_steps(task: &Task, dt: f64) -> usize {
    ((task.policy.horizon / dt).round() as usize).max(1)
}

fn truncate(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}
