//! Backend throughput on the rear task's policy rollouts: 256 candidates x 100 control steps,
//! the CPU backend on every core against the WGSL backend (if wgpu finds an adapter).
//!
//! `cargo bench --bench backends`. For the full table over batch sizes: `hyq-gpu bench`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hyq_gpu::gpu::{AdapterChoice, GpuBackend};
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::rollout_steps;
use rayon::prelude::*;

const BATCH: usize = 256;
const STEPS: usize = 100;

fn bench_backends(c: &mut Criterion) {
    let problem = Problem::new(&Task::load("rear").unwrap()).unwrap();
    let cands = problem.spread_candidates(BATCH, 0.05);
    let mut group = c.benchmark_group("rear_rollouts");
    group.throughput(Throughput::Elements((BATCH * STEPS) as u64));
    group.sample_size(10);
    group.bench_function("cpu_all_threads_256x100", |b| {
        b.iter(|| {
            cands.par_iter().for_each(|p| {
                black_box(rollout_steps(&problem.system, p, STEPS, None));
            })
        })
    });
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

// No plots: criterion's plotters backend panics on a machine without system fonts.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench_backends
}
criterion_main!(benches);
