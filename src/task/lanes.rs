//! Rollouts of several candidates at once, one per lane of a [`Lane`] vector, each lane in a
//! world of its own (or all in one): the same stage chain as [`crate::task::rollout`], stepped for
//! all lanes together, with the running cost and the summary taken lane by lane from the same
//! functions. Lane `i` gives the bits the one-lane rollout of the same candidate in the same world
//! gives. The balance holds after the policy (recover's) are stepped in lanes the same way.

use crate::dynamics::{Control, Data, State, World, advance};
use crate::spatial::{Lane, gather};
use crate::task::problem::Problem;
use crate::task::rollout::{RolloutSummary, RunningCost, joint_weights_f32, summarize};
use crate::task::success::BalanceOutcome;
use crate::task::system::System;

/// One lane's rollout: a candidate's parameters in one world of the problem (`problem.world(..)`
/// or the problem's own system).
pub type LaneJob<'a> = (&'a System, &'a [f64]);

/// Stage `eval_policy` for lanes: `f_j(t_k) = sum_i w_ij basis_i(t_k)` in every lane, summed in
/// the one-lane order (from -0, as `f32`'s `Sum`).
#[inline(always)]
fn eval_policy_lanes<L: Lane<Elem = f32>>(
    system: &System,
    weights: &[L],
    k: usize,
    q_target: &mut [L],
) {
    let m = system.policy.kernels;
    let b = &system.basis[k * m..(k + 1) * m];
    for (j, target) in q_target.iter_mut().enumerate() {
        let w = &weights[j * m..(j + 1) * m];
        let mut sum = L::of(-0.0);
        for (w, b) in w.iter().zip(b) {
            sum += *w * L::splat(*b);
        }
        *target = sum;
    }
}

/// [`eval_policy_lanes`] where the lanes' delays differ: lane `l` tracks the policy's target of
/// step `k - delays[l]`, or its held target before the policy.
#[inline(always)]
fn eval_policy_delayed<L: Lane<Elem = f32>>(
    system: &System,
    weights: &[L],
    delays: &[usize],
    k: usize,
    held: &[L],
    basis: &mut [L],
    q_target: &mut [L],
) {
    let m = system.policy.kernels;
    let row = |l: usize| k.checked_sub(delays[l]);
    let mut before = L::mask(false);
    for l in 0..L::LANES {
        L::set_mask_lane(&mut before, l, row(l).is_none());
    }
    // Each lane's basis row (zeros before the policy), gathered into the scratch `basis`.
    for (i, b) in basis.iter_mut().enumerate() {
        *b = gather(L::LANES, |l| {
            row(l).map_or(0.0, |r| system.basis[r * m + i])
        });
    }
    for (j, target) in q_target.iter_mut().enumerate() {
        let w = &weights[j * m..(j + 1) * m];
        let mut sum = L::of(-0.0);
        for (w, b) in w.iter().zip(basis.iter()) {
            sum += *w * *b;
        }
        *target = L::select(before, held[j], sum);
    }
}

/// Rollouts `jobs` (one to `L::LANES` of them) simulated together, each from its world's start:
/// one summary and final state per job, as [`crate::task::rollout::rollout_in`] gives them.
#[inline(always)]
pub fn rollout_lanes<L: Lane<Elem = f32>>(
    problem: &Problem,
    jobs: &[LaneJob],
) -> Vec<(RolloutSummary, State<f32>)> {
    let (running, states) = rollout_steps_lanes::<L>(jobs, jobs[0].0.steps);
    running
        .iter()
        .zip(states)
        .map(|(r, s)| (summarize(problem, r, &s), s))
        .collect()
}

/// The first `steps` control steps of the jobs' rollouts: running costs and states reached, one
/// per job. The worlds must be of one problem (one model tree, terrain and policy); lanes past
/// the last job repeat it and are dropped.
#[inline(always)]
pub fn rollout_steps_lanes<L: Lane<Elem = f32>>(
    jobs: &[LaneJob],
    steps: usize,
) -> (Vec<RunningCost>, Vec<State<f32>>) {
    let n = jobs.len();
    assert!(
        (1..=L::LANES).contains(&n),
        "{n} rollouts for {} lanes",
        L::LANES
    );
    // What the lanes share: the tree, the terrain, the policy's basis, the cost's settings.
    let system = jobs[0].0;
    let model = &system.model;
    let cfg = &system.cfg;
    debug_assert!(jobs.iter().all(|(w, _)| w.steps == system.steps
        && w.model.nbody() == model.nbody()
        && w.cfg.terrain == cfg.terrain
        && w.cfg.dt == cfg.dt
        && w.cfg.substeps == cfg.substeps));
    let job = |lane: usize| jobs[lane.min(n - 1)];
    let nq = model.nq();
    let ngeom = cfg.terrain.ngeom();
    let mut weights = vec![L::zero(); nq * system.policy.kernels];
    for lane in 0..L::LANES {
        let (world, params) = job(lane);
        for (packed, v) in weights.iter_mut().zip(joint_weights_f32(world, params)) {
            packed.set_lane(lane, v);
        }
    }
    let world = World::<L>::from_lanes(
        &jobs
            .iter()
            .map(|(w, _)| World::of(&w.model, &w.cfg))
            .collect::<Vec<_>>(),
    );
    let starts: Vec<State<f32>> = jobs.iter().map(|(w, _)| w.start.clone()).collect();
    let mut state = State::<L>::from_lanes(&starts);
    let held: Vec<L> = (0..nq).map(|j| gather(n, |i| jobs[i].0.held[j])).collect();
    let delays: Vec<usize> = (0..L::LANES).map(|l| job(l).0.delay_steps).collect();
    let same_delay = delays.iter().all(|&d| d == delays[0]);
    let mut basis = vec![L::zero(); system.policy.kernels];
    let mut data = Data::<L>::new(model, ngeom);
    let mut control = Control::pd(
        vec![L::zero(); nq],
        gather(n, |i| jobs[i].0.kp),
        gather(n, |i| jobs[i].0.kd),
    );
    let mut running = RunningCost::<L>::default();
    // Lanes that went non-finite: their running cost and state where they stopped.
    let mut stopped: Vec<Option<(RunningCost, State<f32>)>> = vec![None; n];
    let mut live = n;
    for k in 0..steps.min(system.steps) {
        // A delayed PD tracks the target of `delay_steps` ago (before the policy: the held one).
        if same_delay {
            match k.checked_sub(delays[0]) {
                Some(kd) => eval_policy_lanes(system, &weights, kd, &mut control.q_target),
                None => control.q_target.copy_from_slice(&held),
            }
        } else {
            eval_policy_delayed(
                system,
                &weights,
                &delays,
                k,
                &held,
                &mut basis,
                &mut control.q_target,
            );
        }
        advance(model, cfg, &world, &mut state, &control, &mut data);
        let finite = state.finite_mask();
        if !L::all(finite) {
            // A lane that goes non-finite stops there, as a one-lane rollout breaks off.
            for (lane, stop) in stopped.iter_mut().enumerate() {
                if stop.is_none() && !L::mask_lane(finite, lane) {
                    let mut r = running.lane(lane);
                    r.non_finite = true;
                    *stop = Some((r, state.lane(lane)));
                    live -= 1;
                }
            }
            if live == 0 {
                break;
            }
        }
        running.accumulate(system, &world, k, &state, &data);
    }
    let (running, states) = stopped
        .into_iter()
        .enumerate()
        .map(|(lane, s)| s.unwrap_or_else(|| (running.lane(lane), state.lane(lane))))
        .unzip();
    (running, states)
}

/// [`crate::task::success::balance`] of each of `jobs` (at most `L::LANES`: a world and the state
/// its rollout ended in), held together, one per lane: the same outcomes, bit for bit.
#[inline(always)]
pub fn balance_lanes<L: Lane<Elem = f32>>(
    problem: &Problem,
    jobs: &[(&System, &State<f32>)],
    seconds: f64,
) -> Vec<BalanceOutcome> {
    let n = jobs.len();
    assert!(
        (1..=L::LANES).contains(&n),
        "{n} holds for {} lanes",
        L::LANES
    );
    let (model, cfg) = (&jobs[0].0.model, &jobs[0].0.cfg);
    let physics = World::<L>::from_lanes(
        &jobs
            .iter()
            .map(|(w, _)| World::of(&w.model, &w.cfg))
            .collect::<Vec<_>>(),
    );
    let starts: Vec<State<f32>> = jobs.iter().map(|&(_, s)| s.clone()).collect();
    let mut state = State::<L>::from_lanes(&starts);
    let b = &problem.task.balance;
    // f32 products per lane, as one hold forms them.
    let gain: L = gather(n, |l| jobs[l].0.gain_scale);
    let control = Control::pd(
        state.q.clone(),
        L::splat(b.kp as f32) * gain,
        L::splat(b.kd as f32) * gain,
    );
    let mut data = Data::<L>::new(model, cfg.terrain.ngeom());
    let mut out = vec![
        BalanceOutcome {
            seconds,
            finite: true,
            ..Default::default()
        };
        n
    ];
    let mut one = starts[0].clone();
    let steps = (seconds / cfg.dt as f64).round() as usize;
    for _ in 0..steps {
        advance(model, cfg, &physics, &mut state, &control, &mut data);
        let finite = state.finite_mask();
        for (lane, o) in out.iter_mut().enumerate().filter(|(_, o)| o.finite) {
            if !L::mask_lane(finite, lane) {
                o.finite = false;
                continue;
            }
            state.lane_into(lane, &mut one);
            o.record_tilt(&one);
        }
        if out.iter().all(|o| !o.finite) {
            break;
        }
    }
    out
}
