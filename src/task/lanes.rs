//! Rollouts of several candidates at once, one per lane of a [`Lane`] vector: the same stage
//! chain as [`crate::task::rollout`], stepped for all lanes together, with the running cost and
//! the summary taken lane by lane from the same functions. Lane `i` gives the bits the one-lane
//! rollout of the same candidate gives.

use crate::dynamics::{Control, Data, State, advance};
use crate::spatial::Lane;
use crate::task::problem::Problem;
use crate::task::rollout::{RolloutSummary, RunningCost, joint_weights_f32, summarize};
use crate::task::system::System;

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

/// Candidates `params` (one to `L::LANES` of them) simulated together from the world's start:
/// one summary and final state per candidate, as [`crate::task::rollout::rollout_in`] gives them.
#[inline(always)]
pub fn rollout_lanes<L: Lane<Elem = f32>>(
    problem: &Problem,
    world: &System,
    params: &[&[f64]],
) -> Vec<(RolloutSummary, State<f32>)> {
    let (running, states) = rollout_steps_lanes::<L>(world, params, world.steps);
    running
        .iter()
        .zip(states)
        .map(|(r, s)| (summarize(problem, r, &s), s))
        .collect()
}

/// The first `steps` control steps of the candidates' rollouts: running costs and states
/// reached, one per candidate. Lanes past the last candidate repeat it and are dropped.
#[inline(always)]
pub fn rollout_steps_lanes<L: Lane<Elem = f32>>(
    system: &System,
    params: &[&[f64]],
    steps: usize,
) -> (Vec<RunningCost>, Vec<State<f32>>) {
    let n = params.len();
    assert!(
        (1..=L::LANES).contains(&n),
        "{n} candidates for {} lanes",
        L::LANES
    );
    let model = &system.model;
    let cfg = &system.cfg;
    let nq = model.nq();
    let ngeom = cfg.terrain.ngeom();
    let mut weights = vec![L::zero(); nq * system.policy.kernels];
    for lane in 0..L::LANES {
        let w = joint_weights_f32(system, params[lane.min(n - 1)]);
        for (packed, v) in weights.iter_mut().zip(w) {
            packed.set_lane(lane, v);
        }
    }
    let held: Vec<L> = system.held.iter().map(|&v| L::splat(v)).collect();
    let mut state = State::<L>::splat(&system.start);
    let mut data = Data::<L>::new(model, ngeom);
    let mut control = Control::pd(
        vec![L::zero(); nq],
        L::splat(system.kp),
        L::splat(system.kd),
    );
    let mut running = RunningCost::<L>::default();
    // Lanes that went non-finite: their running cost and state where they stopped.
    let mut stopped: Vec<Option<(RunningCost, State<f32>)>> = vec![None; n];
    let mut live = n;
    for k in 0..steps.min(system.steps) {
        // A delayed PD tracks the target of `delay_steps` ago (before the policy: the held one).
        match k.checked_sub(system.delay_steps) {
            Some(kd) => eval_policy_lanes(system, &weights, kd, &mut control.q_target),
            None => control.q_target.copy_from_slice(&held),
        }
        advance(model, cfg, &mut state, &control, &mut data);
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
        running.accumulate(system, k, &state, &data);
    }
    let (running, states) = stopped
        .into_iter()
        .enumerate()
        .map(|(lane, s)| s.unwrap_or_else(|| (running.lane(lane), state.lane(lane))))
        .unzip();
    (running, states)
}
