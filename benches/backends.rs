//! Backend throughput on the rear task's policy rollouts: 256 candidates x 100 control steps,
//! the CPU backend on one core (scalar and in lanes) and on every core, against the WGSL backend
//! (if wgpu finds an adapter); and one recover candidate judged in 16 drawn worlds on one core
//! (the worlds' phases and the rollouts), scalar against lanes carrying worlds; and recover's 2 s
//! balance hold after the policy in those 16 worlds on one core, one at a time against lanes.
//!
//! `cargo bench --bench backends`. For the full table over batch sizes: `hyq-gpu bench`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hyq_gpu::backend::{Backend, CpuBackend, LaneWidth};
use hyq_gpu::gpu::{AdapterChoice, GpuBackend};
use hyq_gpu::run::build_worlds;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::robust::WorldParams;

const BATCH: usize = 256;
const STEPS: usize = 100;

fn bench_backends(c: &mut Criterion) {
    let problem = Problem::new(&Task::load("rear").unwrap()).unwrap();
    let cands = problem.spread_candidates(BATCH, 0.05);
    let mut group = c.benchmark_group("rear_rollouts");
    group.throughput(Throughput::Elements((BATCH * STEPS) as u64));
    group.sample_size(10);
    // One core, one rollout at a time against the widest lanes (the first 100 control steps).
    let mut prefix = problem.clone();
    prefix.system.steps = STEPS;
    for lanes in [LaneWidth::One, LaneWidth::detect()] {
        let mut cpu = CpuBackend::with_lanes(1, lanes).unwrap();
        group.bench_function(format!("cpu_1_thread_{lanes}_lanes_256x100"), |b| {
            b.iter(|| black_box(cpu.evaluate(&prefix, &cands).unwrap()))
        });
    }
    let mut cpu = CpuBackend::new(0).unwrap();
    group.bench_function(
        format!("cpu_all_threads_{}_lanes_256x100", cpu.lanes()),
        |b| b.iter(|| black_box(cpu.evaluate(&prefix, &cands).unwrap())),
    );
    match GpuBackend::new(AdapterChoice::Any) {
        Ok(mut gpu) => {
            let name = format!("gpu_256x100 ({})", gpu.device_description());
            gpu.run(
                &problem.system,
                std::slice::from_ref(&problem.system.start),
                &cands,
                STEPS,
            )
            .unwrap();
            group.bench_function(name, |b| {
                b.iter(|| {
                    black_box(
                        gpu.run(
                            &problem.system,
                            std::slice::from_ref(&problem.system.start),
                            &cands,
                            STEPS,
                        )
                        .unwrap(),
                    )
                })
            });
        }
        Err(e) => eprintln!("gpu benchmark skipped: {e}"),
    }
    group.finish();
}

const WORLDS: usize = 16;

/// The recover task and `WORLDS` worlds drawn from its ranges.
fn recover_worlds() -> (Task, Problem, Vec<WorldParams>) {
    let task = Task::load("recover").unwrap();
    let problem = Problem::new(&task).unwrap();
    let ranges = task.robust.clone().expect("recover randomises its worlds");
    let params = (0..WORLDS)
        .map(|w| problem.draw_world(&ranges, 1, w))
        .collect();
    (task, problem, params)
}

fn bench_worlds(c: &mut Criterion) {
    let (_, problem, params) = recover_worlds();
    let candidate = vec![problem.initial_params()];
    let one_core = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("recover_one_candidate_in_16_worlds");
    group.sample_size(10);
    for lanes in [LaneWidth::One, LaneWidth::detect()] {
        let mut cpu = CpuBackend::with_lanes(1, lanes).unwrap();
        group.bench_function(format!("cpu_1_thread_{lanes}_lanes_build_and_roll"), |b| {
            b.iter(|| {
                one_core.install(|| {
                    let worlds = build_worlds(&problem, &params, lanes).unwrap();
                    black_box(cpu.evaluate_worlds(&problem, &worlds, &candidate).unwrap())
                })
            })
        });
    }
    group.finish();
}

fn bench_holds(c: &mut Criterion) {
    let (task, problem, params) = recover_worlds();
    let worlds = build_worlds(&problem, &params, LaneWidth::detect()).unwrap();
    // Each hold from where its world's fall left the robot (on the step, its feet and body in
    // contact): a hold's cost is its steps, whatever the pose.
    let jobs: Vec<_> = worlds.iter().map(|w| (w, &w.start)).collect();
    let seconds = task
        .success
        .balance_seconds
        .expect("recover holds its pose after T");
    let mut group = c.benchmark_group("recover_balance_holds_in_16_worlds");
    group.sample_size(10);
    for lanes in [LaneWidth::One, LaneWidth::detect()] {
        group.bench_function(format!("cpu_1_thread_{lanes}_lanes"), |b| {
            b.iter(|| {
                let held: Vec<_> = lanes
                    .groups(jobs.len())
                    .into_iter()
                    .flat_map(|(range, width)| width.balances(&problem, &jobs[range], seconds))
                    .collect();
                black_box(held)
            })
        });
    }
    group.finish();
}

// No plots: criterion's plotters backend panics on a machine without system fonts.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench_backends, bench_worlds, bench_holds
}
criterion_main!(benches);
