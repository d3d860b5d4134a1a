//! Physics throughput on HyQ2Max standing under PD (dt 1 ms, one substep, 21 contact spheres).
//!
//! `cargo bench --bench physics`. Each iteration simulates one second (1000 steps) from a settled
//! standing state restored before every iteration, so the figures read as wall time per simulated
//! second; the summary line prints simulated seconds per wall second (median).

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group};

mod flops;
use hyq_gpu::Model;
use hyq_gpu::backend::LaneWidth;
use hyq_gpu::dynamics::aba::fwd_acceleration;
use hyq_gpu::dynamics::actuation::fwd_actuation;
use hyq_gpu::dynamics::contact::fwd_contact;
use hyq_gpu::dynamics::integrate::integrate;
use hyq_gpu::dynamics::kinematics::{fwd_position, fwd_velocity};
use hyq_gpu::dynamics::{Control, Data, SimConfig, State, World, advance, step, step_batch};
use hyq_gpu::sim::{Scenario, initial_state};
use hyq_gpu::spatial::Real;
use hyq_gpu::spatial::{F32x4, F32x8, F32x16, Lane};

/// A standing robot settled for 1 s, and the control that holds it.
fn settled<T: Real>(model: &Model<T>, cfg: &SimConfig<T>) -> (State<T>, Control<T>) {
    let (mut state, pose) = initial_state(model, cfg, Scenario::Stand);
    let control = Control::pd(pose, T::of(600.0), T::of(10.0));
    let mut data = Data::new(model, 1);
    for _ in 0..1000 {
        step(model, cfg, &mut state, &control, &mut data);
    }
    (state, control)
}

fn one_second<T: Real>(
    model: &Model<T>,
    cfg: &SimConfig<T>,
    start: &State<T>,
    control: &Control<T>,
    data: &mut Data<T>,
) -> State<T> {
    let mut state = start.clone();
    // What `step` does, with the world built once (as the rollouts build it).
    let world = World::of(model, cfg);
    for _ in 0..1000 {
        advance(model, cfg, &world, &mut state, control, data);
        black_box(state.is_finite());
    }
    state
}

fn bench_standing(c: &mut Criterion) {
    let mut group = c.benchmark_group("standing_one_thread");
    group.throughput(Throughput::Elements(1000));
    group.sample_size(30);
    let m32: Model<f32> = Model::hyq2max().cast();
    let cfg32 = SimConfig::<f32>::default();
    let (s32, c32) = settled(&m32, &cfg32);
    let mut d32 = Data::new(&m32, 1);
    group.bench_function("f32_1s", |b| {
        b.iter(|| black_box(one_second(&m32, &cfg32, &s32, &c32, &mut d32)))
    });
    let m64 = Model::hyq2max();
    let cfg64 = SimConfig::<f64>::default();
    let (s64, c64) = settled(&m64, &cfg64);
    let mut d64 = Data::new(&m64, 1);
    group.bench_function("f64_1s", |b| {
        b.iter(|| black_box(one_second(&m64, &cfg64, &s64, &c64, &mut d64)))
    });
    group.finish();
}

/// `L::LANES` standing robots, each a little off the settled pose (lane i: every joint +0.001 i
/// rad), for one simulated second each.
fn lanes_start<L: Lane<Elem = f32>>(
    start: &State<f32>,
    control: &Control<f32>,
) -> (State<L>, Control<L>) {
    let states: Vec<State<f32>> = (0..L::LANES)
        .map(|i| {
            let mut s = start.clone();
            s.q.iter_mut().for_each(|q| *q += 0.001 * i as f32);
            s
        })
        .collect();
    let splat = |v: &[f32]| v.iter().map(|&x| L::splat(x)).collect::<Vec<L>>();
    let c = Control {
        q_target: splat(&control.q_target),
        kp: splat(&control.kp),
        kd: splat(&control.kd),
        push: None,
    };
    (State::from_lanes(&states), c)
}

#[inline(always)]
fn one_second_lanes<L: Lane<Elem = f32>>(
    model: &Model<f32>,
    cfg: &SimConfig<f32>,
    start: &State<L>,
    control: &Control<L>,
    data: &mut Data<L>,
) -> State<L> {
    let mut state = start.clone();
    let world = World::of(model, cfg);
    for _ in 0..1000 {
        advance(model, cfg, &world, &mut state, control, data);
    }
    state
}

/// One simulated second of `L::LANES` robots, compiled for the width's instructions (the CPU
/// backend's dispatch, `hyq_gpu::backend::lanes`).
fn one_second_in_lanes<L: Lane<Elem = f32>>(
    model: &Model<f32>,
    cfg: &SimConfig<f32>,
    start: &State<L>,
    control: &Control<L>,
    data: &mut Data<L>,
) -> State<L> {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx,avx2")]
        fn avx2<L: Lane<Elem = f32>>(
            m: &Model<f32>,
            c: &SimConfig<f32>,
            s: &State<L>,
            u: &Control<L>,
            d: &mut Data<L>,
        ) -> State<L> {
            one_second_lanes(m, c, s, u, d)
        }
        #[target_feature(enable = "avx,avx2,avx512f")]
        fn avx512<L: Lane<Elem = f32>>(
            m: &Model<f32>,
            c: &SimConfig<f32>,
            s: &State<L>,
            u: &Control<L>,
            d: &mut Data<L>,
        ) -> State<L> {
            one_second_lanes(m, c, s, u, d)
        }
        // SAFETY: each runs only where the processor reports its instructions.
        if L::LANES == 16 && LaneWidth::Sixteen.supported() {
            return unsafe { avx512(model, cfg, start, control, data) };
        }
        if L::LANES == 8 && LaneWidth::Eight.supported() {
            return unsafe { avx2(model, cfg, start, control, data) };
        }
    }
    one_second_lanes(model, cfg, start, control, data)
}

fn bench_lanes<L: Lane<Elem = f32>>(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    m: &Model<f32>,
    cfg: &SimConfig<f32>,
    s32: &State<f32>,
    c32: &Control<f32>,
) {
    let (start, control) = lanes_start::<L>(s32, c32);
    let mut data = Data::new(m, 1);
    group.throughput(Throughput::Elements(1000 * L::LANES as u64));
    group.bench_function(format!("f32_x{}_lanes_1s_each", L::LANES), |b| {
        b.iter(|| black_box(one_second_in_lanes(m, cfg, &start, &control, &mut data)))
    });
}

fn bench_standing_lanes(c: &mut Criterion) {
    let mut group = c.benchmark_group("standing_one_thread_lanes");
    group.sample_size(30);
    let m: Model<f32> = Model::hyq2max().cast();
    let cfg = SimConfig::<f32>::default();
    let (s32, c32) = settled(&m, &cfg);
    bench_lanes::<F32x4>(&mut group, &m, &cfg, &s32, &c32);
    if LaneWidth::Eight.supported() {
        bench_lanes::<F32x8>(&mut group, &m, &cfg, &s32, &c32);
    }
    if LaneWidth::Sixteen.supported() {
        bench_lanes::<F32x16>(&mut group, &m, &cfg, &s32, &c32);
    }
    group.finish();
}

fn bench_aba(c: &mut Criterion) {
    let m: Model<f32> = Model::hyq2max().cast();
    let cfg = SimConfig::<f32>::default();
    let (state, _) = settled(&m, &cfg);
    let mut data = Data::new(&m, 1);
    fwd_position(&m, &state, &mut data);
    fwd_velocity(&m, &state, &mut data);
    c.bench_function("aba_f32", |b| {
        let world = World::of(&m, &cfg);
        b.iter(|| black_box(fwd_acceleration(&m, &cfg, &world, &state, &mut data)))
    });
}

fn bench_batch(c: &mut Criterion) {
    let m: Model<f32> = Model::hyq2max().cast();
    let cfg = SimConfig::<f32>::default();
    let (state, control) = settled(&m, &cfg);
    let n = 256;
    let mut group = c.benchmark_group("batch_all_threads");
    group.throughput(Throughput::Elements(n as u64 * 100));
    group.sample_size(20);
    let controls = vec![control; n];
    group.bench_function("256_rollouts_x_100_steps_f32", |b| {
        b.iter(|| {
            let mut states = vec![state.clone(); n];
            for _ in 0..100 {
                step_batch(&m, &cfg, &mut states, &controls);
            }
            black_box(states)
        })
    });
    group.finish();
}

/// Median simulated seconds per wall second (per lane, summed) of `L::LANES` robots at once.
fn lanes_rate<L: Lane<Elem = f32>>(
    m: &Model<f32>,
    cfg: &SimConfig<f32>,
    s32: &State<f32>,
    c32: &Control<f32>,
) -> f64 {
    let (start, control) = lanes_start::<L>(s32, c32);
    let mut data = Data::new(m, 1);
    let mut rates: Vec<f64> = (0..31)
        .map(|_| {
            let t = Instant::now();
            black_box(one_second_in_lanes(m, cfg, &start, &control, &mut data));
            L::LANES as f64 / t.elapsed().as_secs_f64()
        })
        .collect();
    rates.sort_by(|a, b| a.partial_cmp(b).unwrap());
    rates[15]
}

/// Median simulated seconds per wall second over `runs` one-second simulations.
fn summary() {
    let m: Model<f32> = Model::hyq2max().cast();
    let cfg = SimConfig::<f32>::default();
    let (start, control) = settled(&m, &cfg);
    let mut data = Data::new(&m, 1);
    let mut rates: Vec<f64> = (0..31)
        .map(|_| {
            let t = Instant::now();
            black_box(one_second(&m, &cfg, &start, &control, &mut data));
            1.0 / t.elapsed().as_secs_f64()
        })
        .collect();
    rates.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "summary: HyQ2Max standing, f32, one thread: median {:.0} simulated s per wall s ({:.0} steps/s; min {:.0}, max {:.0}, 31 runs)",
        rates[15],
        rates[15] * 1000.0,
        rates[0],
        rates[30]
    );
    let widest = LaneWidth::detect();
    let lanes = match widest {
        LaneWidth::Sixteen => lanes_rate::<F32x16>(&m, &cfg, &start, &control),
        LaneWidth::Eight => lanes_rate::<F32x8>(&m, &cfg, &start, &control),
        _ => lanes_rate::<F32x4>(&m, &cfg, &start, &control),
    };
    let lanes_n = widest.count().max(4);
    println!(
        "summary: the same in {lanes_n} lanes, one thread: median {lanes:.0} simulated s per wall s ({:.0} steps/s), {:.2}x the scalar path",
        lanes * 1000.0,
        lanes / rates[15]
    );
    // The arithmetic of one standing step, counted on a counting scalar.
    let mut state = State::<flops::Counted>::splat(&start);
    let counted = Control {
        q_target: control
            .q_target
            .iter()
            .map(|&x| flops::Counted(x))
            .collect(),
        kp: control.kp.iter().map(|&x| flops::Counted(x)).collect(),
        kd: control.kd.iter().map(|&x| flops::Counted(x)).collect(),
        push: None,
    };
    let mut data = Data::new(&m, 1);
    let world = World::of(&m, &cfg);
    flops::take_counts();
    advance(&m, &cfg, &world, &mut state, &counted, &mut data);
    let (per_step, other, sin_cos) = flops::take_counts();
    // The same step stage by stage (one substep: the standing bench's), for the GPU kernel's
    // design (docs/gpu-kernel.md): which stages hold the arithmetic.
    let mut state = State::<flops::Counted>::splat(&start);
    let h = cfg.physics_dt();
    let mut stages = vec![];
    let mut count = |name: &'static str| stages.push((name, flops::take_counts()));
    fwd_position(&m, &state, &mut data);
    count("fwd_position");
    fwd_velocity(&m, &state, &mut data);
    count("fwd_velocity");
    fwd_actuation(&m, &cfg, &world, &state, &counted, &mut data);
    count("fwd_actuation");
    fwd_contact(&m, &cfg, &world, &mut state, &mut data);
    count("fwd_contact");
    fwd_acceleration(&m, &cfg, &world, &state, &mut data);
    count("fwd_acceleration");
    integrate(&mut state, &data, h);
    count("integrate");
    println!(
        "summary: flops by stage (compares etc., sin/cos): {}",
        stages
            .iter()
            .map(|(name, (f, o, s))| format!("{name} {f} ({o}, {s})"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let (peak, how) = flops::fma_peak();
    let achieved = |rate: f64| rate * 1000.0 * per_step as f64;
    println!(
        "summary: one standing step is {per_step} flops (+{other} compares, selects, min/max, abs; {sin_cos} sin/cos); one core's f32 peak {:.1} GFLOP/s ({how}, 12 independent FMA chains); scalar path {:.2} GFLOP/s = {:.1}% of peak, {lanes_n} lanes {:.2} GFLOP/s = {:.1}% of peak",
        peak / 1e9,
        achieved(rates[15]) / 1e9,
        100.0 * achieved(rates[15]) / peak,
        achieved(lanes) / 1e9,
        100.0 * achieved(lanes) / peak,
    );
}

// No plots: criterion's plotters backend panics on a machine without system fonts.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench_standing, bench_standing_lanes, bench_aba, bench_batch
}

fn main() {
    summary();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
