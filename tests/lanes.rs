//! The lane path against the scalar f32 path (issue 12): every stage on random states with
//! contacts on and off, joint stops engaged and torque clamps saturated, each lane in a world of
//! its own, and whole rollouts of 256 candidates per task and of candidates in drawn worlds. The lanes compute each lane with the scalar operations in the scalar
//! order, so the tests ask for the same numbers, not for a tolerance.

use hyq_gpu::Model;
use hyq_gpu::backend::{Backend, CpuBackend, LaneWidth};
use hyq_gpu::dynamics::aba::fwd_acceleration;
use hyq_gpu::dynamics::actuation::fwd_actuation;
use hyq_gpu::dynamics::contact::fwd_contact;
use hyq_gpu::dynamics::integrate::integrate;
use hyq_gpu::dynamics::kinematics::{fwd_position, fwd_velocity};
use hyq_gpu::dynamics::{Anchor, Control, Data, SimConfig, State, TerrainBox, World};
use hyq_gpu::spatial::{F32x4, F32x8, F32x16, Lane, QuatExt, Vec3};
use hyq_gpu::task::Task;
use hyq_gpu::task::lanes::rollout_lanes;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::{RolloutSummary, rollout_in};
use hyq_gpu::task::success::{balance, judge_with_balance, passes_before_balance};
use hyq_gpu::task::system::System;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// Equal numbers (NaN equal to NaN: a non-finite lane must stay non-finite the same way).
fn same(a: f32, b: f32, what: &str) {
    assert!(
        a == b || (a.is_nan() && b.is_nan()),
        "{what}: lane {a} != scalar {b}"
    );
}

fn same_vec<L: Lane<Elem = f32>>(a: &Vec3<L>, i: usize, b: &Vec3<f32>, what: &str) {
    for k in 0..3 {
        same(a[k].lane(i), b[k], what);
    }
}

/// HyQ2Max in a world with a box to stand on, so that spheres hit it from outside and inside.
fn world() -> (Model<f32>, SimConfig<f32>) {
    let model: Model<f32> = Model::hyq2max().cast();
    let mut cfg = SimConfig::<f32> {
        substeps: 2,
        ..Default::default()
    };
    cfg.terrain.boxes.push(TerrainBox {
        center: Vec3::new(0.4, 0.0, 0.05),
        half_extents: Vec3::new(0.2, 0.5, 0.1),
    });
    (model, cfg)
}

/// Random states around standing height: some feet in the ground or the box, some in the air,
/// joints inside and beyond their limits, stiction anchors set and unset; lane 3 is not finite.
fn random_states(model: &Model<f32>, ngeom: usize, n: usize, seed: u64) -> Vec<State<f32>> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let mut s = State::new(model, ngeom);
            s.base_pos = Vec3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.1..0.1),
                rng.random_range(0.1..0.6),
            );
            s.base_quat = QuatExt::from_rpy(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(-3.0..3.0),
            );
            let mut r3 = |a: f32| {
                Vec3::new(
                    rng.random_range(-a..a),
                    rng.random_range(-a..a),
                    rng.random_range(-a..a),
                )
            };
            s.base_vel.ang = r3(2.0);
            s.base_vel.lin = r3(1.0);
            for (j, joint) in model.joints.iter().enumerate() {
                let (lo, hi) = (joint.lower as f32, joint.upper as f32);
                s.q[j] = rng.random_range(lo - 0.3..hi + 0.3);
                s.qd[j] = rng.random_range(-8.0..8.0);
            }
            for a in &mut s.anchors {
                *a = Anchor {
                    point: Vec3::new(
                        rng.random_range(-0.6..0.6),
                        rng.random_range(-0.5..0.5),
                        0.0,
                    ),
                    active: rng.random_range(0.0..1.0) < 0.5,
                };
            }
            if i == 3 {
                s.qd[2] = f32::NAN;
            }
            s
        })
        .collect()
}

/// Random PD targets and gains, some far enough to saturate the torque clamps.
fn random_controls(model: &Model<f32>, n: usize, seed: u64) -> Vec<Control<f32>> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let nq = model.nq();
            Control {
                q_target: (0..nq).map(|_| rng.random_range(-2.0..2.0)).collect(),
                kp: (0..nq).map(|_| rng.random_range(0.0..3000.0)).collect(),
                kd: (0..nq).map(|_| rng.random_range(0.0..50.0)).collect(),
                push: None,
            }
        })
        .collect()
}

fn pack_control<L: Lane<Elem = f32>>(controls: &[Control<f32>]) -> Control<L> {
    let nq = controls[0].q_target.len();
    let mut c = Control::pd(vec![L::zero(); nq], L::zero(), L::zero());
    for (i, one) in controls.iter().enumerate() {
        for j in 0..nq {
            c.q_target[j].set_lane(i, one.q_target[j]);
            c.kp[j].set_lane(i, one.kp[j]);
            c.kd[j].set_lane(i, one.kd[j]);
        }
    }
    c
}

fn check_state<L: Lane<Elem = f32>>(lanes: &State<L>, i: usize, one: &State<f32>, stage: &str) {
    let l = lanes.lane(i);
    let what = |f: &str| format!("{stage}, lane {i}, {f}");
    for k in 0..3 {
        same(l.base_pos[k], one.base_pos[k], &what("base_pos"));
        same(
            l.base_vel.ang[k],
            one.base_vel.ang[k],
            &what("base_vel.ang"),
        );
        same(
            l.base_vel.lin[k],
            one.base_vel.lin[k],
            &what("base_vel.lin"),
        );
    }
    for (a, b) in l.base_quat.xyzw().iter().zip(one.base_quat.xyzw()) {
        same(*a, b, &what("base_quat"));
    }
    for j in 0..one.q.len() {
        same(l.q[j], one.q[j], &what("q"));
        same(l.qd[j], one.qd[j], &what("qd"));
    }
    for (a, b) in l.anchors.iter().zip(&one.anchors) {
        assert_eq!(a.active, b.active, "{}", what("anchor.active"));
        for k in 0..3 {
            same(a.point[k], b.point[k], &what("anchor.point"));
        }
    }
}

fn check_data<L: Lane<Elem = f32>>(lanes: &Data<L>, i: usize, one: &Data<f32>, stage: &str) {
    let what = |f: &str| format!("{stage}, lane {i}, {f}");
    for b in 0..one.x_world_from_body.len() {
        same_vec(
            &lanes.x_world_from_body[b].pos,
            i,
            &one.x_world_from_body[b].pos,
            &what("x_world.pos"),
        );
        for r in 0..3 {
            for c in 0..3 {
                let (a, o) = (
                    lanes.x_world_from_body[b].rot[(r, c)],
                    one.x_world_from_body[b].rot[(r, c)],
                );
                same(a.lane(i), o, &what("x_world.rot"));
            }
        }
        same_vec(
            &lanes.body_vel[b].ang,
            i,
            &one.body_vel[b].ang,
            &what("body_vel.ang"),
        );
        same_vec(
            &lanes.body_vel[b].lin,
            i,
            &one.body_vel[b].lin,
            &what("body_vel.lin"),
        );
        same_vec(
            &lanes.body_bias_acc[b].lin,
            i,
            &one.body_bias_acc[b].lin,
            &what("body_bias_acc"),
        );
        same_vec(
            &lanes.body_ext_force[b].ang,
            i,
            &one.body_ext_force[b].ang,
            &what("ext.ang"),
        );
        same_vec(
            &lanes.body_ext_force[b].lin,
            i,
            &one.body_ext_force[b].lin,
            &what("ext.lin"),
        );
    }
    for j in 0..one.tau.len() {
        same(
            lanes.tau_demand[j].lane(i),
            one.tau_demand[j],
            &what("tau_demand"),
        );
        same(
            lanes.tau_actuator[j].lane(i),
            one.tau_actuator[j],
            &what("tau_actuator"),
        );
        same(lanes.tau[j].lane(i), one.tau[j], &what("tau"));
        same(lanes.qdd[j].lane(i), one.qdd[j], &what("qdd"));
    }
    for p in 0..one.contact_depth.len() {
        same(
            lanes.contact_depth[p].lane(i),
            one.contact_depth[p],
            &what("contact_depth"),
        );
        same_vec(
            &lanes.contact_force[p],
            i,
            &one.contact_force[p],
            &what("contact_force"),
        );
    }
    same(
        lanes.total_normal_force.lane(i),
        one.total_normal_force,
        &what("total_normal_force"),
    );
    same_vec(
        &lanes.base_acc.ang,
        i,
        &one.base_acc.ang,
        &what("base_acc.ang"),
    );
    same_vec(
        &lanes.base_acc.lin,
        i,
        &one.base_acc.lin,
        &what("base_acc.lin"),
    );
}

/// A world per lane: body masses (and their inertias) scaled, torque limits scaled, friction and
/// the normal contact spring drawn, as `robust` ranges draw them and wider.
fn random_worlds(model: &Model<f32>, cfg: &SimConfig<f32>, n: usize, seed: u64) -> Vec<World<f32>> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let mut w = World::of(model, cfg);
            w.friction = rng.random_range(0.3..1.3);
            w.contact_stiffness = rng.random_range(3e4..3e5);
            w.contact_damping = rng.random_range(3e2..3e3);
            let effort = rng.random_range(0.5..1.1);
            for e in &mut w.effort {
                *e *= effort;
            }
            for b in &mut w.bodies {
                let s = rng.random_range(0.8..1.2);
                b.mass *= s;
                b.inertia.a *= s;
                b.inertia.b *= s;
                b.inertia.c *= s;
            }
            w
        })
        .collect()
}

/// Runs the six stages on lanes and on each lane's state alone, each lane in its own world,
/// checking after every stage.
fn stages_match<L: Lane<Elem = f32>>(seed: u64) {
    let (model, cfg) = world();
    let ngeom = cfg.terrain.ngeom();
    let n = L::LANES;
    let mut ones = random_states(&model, ngeom, n, seed);
    let controls = random_controls(&model, n, seed + 1);
    let mut lanes = State::<L>::from_lanes(&ones);
    let control = pack_control::<L>(&controls);
    let worlds = random_worlds(&model, &cfg, n, seed + 2);
    let world = World::<L>::from_lanes(&worlds);
    let mut data = Data::<L>::new(&model, ngeom);
    let mut datas: Vec<Data<f32>> = (0..n).map(|_| Data::new(&model, ngeom)).collect();
    let h = cfg.physics_dt();
    let mut touching = 0;
    let mut beyond = 0;
    let mut saturated = 0;
    for (stage, run) in [
        "fwd_position",
        "fwd_velocity",
        "fwd_actuation",
        "fwd_contact",
        "fwd_acceleration",
        "integrate",
    ]
    .iter()
    .enumerate()
    {
        match stage {
            0 => fwd_position(&model, &lanes, &mut data),
            1 => fwd_velocity(&model, &lanes, &mut data),
            2 => fwd_actuation(&model, &cfg, &world, &lanes, &control, &mut data),
            3 => fwd_contact(&model, &cfg, &world, &mut lanes, &mut data),
            4 => {
                fwd_acceleration(&model, &cfg, &world, &lanes, &mut data);
            }
            _ => integrate(&mut lanes, &data, h),
        }
        for i in 0..n {
            let (s, d, c, w) = (&mut ones[i], &mut datas[i], &controls[i], &worlds[i]);
            match stage {
                0 => fwd_position(&model, s, d),
                1 => fwd_velocity(&model, s, d),
                2 => fwd_actuation(&model, &cfg, w, s, c, d),
                3 => fwd_contact(&model, &cfg, w, s, d),
                4 => {
                    fwd_acceleration(&model, &cfg, w, s, d);
                }
                _ => integrate(s, d, h),
            }
            check_state(&lanes, i, s, run);
            check_data(&data, i, d, run);
        }
    }
    for ((s, d), w) in ones.iter().zip(&datas).zip(&worlds) {
        touching += d.contact_depth.iter().filter(|&&x| x > 0.0).count();
        saturated += (0..d.tau.len())
            .filter(|&j| d.tau_demand[j].abs() > w.effort[j])
            .count();
        beyond += (0..s.q.len())
            .filter(|&j| {
                let joint = &model.joints[j];
                s.q[j] < joint.lower as f32 || s.q[j] > joint.upper as f32
            })
            .count();
    }
    // The random states exercise every branch the selects replace.
    assert!(
        touching > 0 && saturated > 0 && beyond > 0,
        "{touching} {saturated} {beyond}"
    );
    let pairs = datas[0].contact_depth.len() * n;
    assert!(touching < pairs, "every pair touches");
}

#[test]
fn every_stage_in_4_8_and_16_lanes_gives_each_lane_the_scalar_numbers() {
    for seed in 0..4 {
        stages_match::<F32x4>(seed * 10);
        stages_match::<F32x8>(seed * 10 + 1);
        stages_match::<F32x16>(seed * 10 + 2);
    }
}

/// Summaries and final states of `candidates` on each lane width, against one at a time.
fn rollouts_match(task: &str, n: usize) {
    let mut t = Task::load(task).unwrap();
    t.robust = None;
    let problem = Problem::new(&t).unwrap();
    let candidates = problem.spread_candidates(n, 0.2);
    let scalar = CpuBackend::with_lanes(0, LaneWidth::One)
        .unwrap()
        .evaluate_with_states(&problem, &candidates)
        .unwrap();
    assert!(scalar.iter().all(|(s, _)| s.cost.is_finite()));
    let widths = [LaneWidth::Four, LaneWidth::Eight, LaneWidth::Sixteen];
    for width in widths.into_iter().filter(|w| w.supported()) {
        let lanes = CpuBackend::with_lanes(0, width)
            .unwrap()
            .evaluate_with_states(&problem, &candidates)
            .unwrap();
        for (c, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
            assert_eq!(
                a.0.cost.to_bits(),
                b.0.cost.to_bits(),
                "{task}, {width} lanes, candidate {c}"
            );
            assert_eq!(a, b, "{task}, {width} lanes, candidate {c}");
        }
    }
}

#[test]
fn rear_rollouts_of_256_candidates_in_lanes_equal_the_scalar_ones() {
    rollouts_match("rear", 256);
}

#[test]
fn recover_rollouts_of_256_candidates_in_lanes_equal_the_scalar_ones() {
    rollouts_match("recover", 256);
}

/// `n` candidates in `k` worlds drawn from the task's ranges, on each lane width, against one
/// rollout at a time.
fn world_rollouts_match(task: &str, n: usize, k: usize) {
    let t = Task::load(task).unwrap();
    let problem = Problem::new(&t).unwrap();
    let ranges = t.robust.clone().expect("the task randomises its worlds");
    let params: Vec<_> = (0..k).map(|w| problem.draw_world(&ranges, 7, w)).collect();
    // The draws differ in what the lanes carry: delays, masses, friction, gains.
    let delays: std::collections::BTreeSet<_> = params.iter().map(|p| p.delay_steps).collect();
    assert!(k < 8 || delays.len() > 2, "{delays:?}");
    let worlds: Vec<_> = params.iter().map(|p| problem.world(p).unwrap()).collect();
    let candidates = problem.spread_candidates(n, 0.2);
    let scalar = CpuBackend::with_lanes(0, LaneWidth::One)
        .unwrap()
        .evaluate_worlds(&problem, &worlds, &candidates)
        .unwrap();
    // Independent of the backend's grouping: each rollout alone in its world.
    for (r, (summary, _)) in scalar.iter().enumerate() {
        let one = rollout_in(&problem, &worlds[r % k], &candidates[r / k], None);
        assert_eq!(summary.cost.to_bits(), one.0.cost.to_bits(), "rollout {r}");
    }
    let costs: std::collections::BTreeSet<u64> =
        scalar.iter().map(|(s, _)| s.cost.to_bits()).collect();
    assert_eq!(costs.len(), scalar.len(), "worlds that change nothing");
    for width in [LaneWidth::Four, LaneWidth::Eight, LaneWidth::Sixteen]
        .into_iter()
        .filter(|w| w.supported())
    {
        let lanes = CpuBackend::with_lanes(0, width)
            .unwrap()
            .evaluate_worlds(&problem, &worlds, &candidates)
            .unwrap();
        assert_eq!(lanes.len(), n * k);
        for (r, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
            assert_eq!(
                a,
                b,
                "{task}, {width} lanes, candidate {} in world {}",
                r / k,
                r % k
            );
        }
    }
}

#[test]
fn one_candidate_in_40_drawn_worlds_in_lanes_equals_each_world_alone() {
    world_rollouts_match("rear", 1, 40);
}

#[test]
fn candidates_and_worlds_mixed_in_one_group_of_lanes_equal_each_rollout_alone() {
    // 3 x 7 = 21 rollouts: groups that hold several candidates and several worlds.
    world_rollouts_match("recover", 3, 7);
}

#[test]
fn worlds_whose_phases_are_stepped_in_lanes_equal_worlds_built_one_at_a_time() {
    // recover has two phases of 2 s before its policy (a target of the current pose among them),
    // rear one of 1 s.
    for task in ["recover", "rear"] {
        let t = Task::load(task).unwrap();
        let problem = Problem::new(&t).unwrap();
        let ranges = t.robust.clone().unwrap();
        let params: Vec<_> = (0..21).map(|w| problem.draw_world(&ranges, 3, w)).collect();
        let one: Vec<String> = params
            .iter()
            .map(|p| format!("{:?}", problem.world(p).unwrap()))
            .collect();
        for width in [LaneWidth::Four, LaneWidth::Eight, LaneWidth::Sixteen]
            .into_iter()
            .filter(|w| w.supported())
        {
            let built = hyq_gpu::run::build_worlds(&problem, &params, width).unwrap();
            assert_eq!(built.len(), params.len());
            for (w, (a, b)) in built.iter().zip(&one).enumerate() {
                assert_eq!(&format!("{a:?}"), b, "{task}, {width} lanes, world {w}");
            }
        }
    }
}

#[test]
fn a_population_that_does_not_fill_its_last_group_of_lanes_is_padded_not_changed() {
    // 19 candidates: 16 + 3 padded with copies of the last, or 4 x 4 + 3.
    rollouts_match("rear", 19);
}

#[test]
fn lanes_that_blow_up_stop_where_a_one_lane_rollout_stops() {
    let mut t = Task::load("rear").unwrap();
    t.robust = None;
    let mut problem = Problem::new(&t).unwrap();
    // A step far too long for the contact stiffness: violent candidates blow up, at different
    // steps in different lanes.
    problem.system.cfg.dt = 0.02;
    problem.system.steps = 60;
    let candidates = problem.spread_candidates(8, 1.5);
    let jobs: Vec<_> = candidates
        .iter()
        .map(|c| (&problem.system, c.as_slice()))
        .collect();
    let lanes = rollout_lanes::<F32x8>(&problem, &jobs);
    let mut blown = 0;
    for (c, (lane, p)) in lanes.iter().zip(&candidates).enumerate() {
        let one = rollout_in(&problem, &problem.system, p, None);
        blown += one.0.non_finite as usize;
        assert_eq!(lane.0.non_finite, one.0.non_finite, "candidate {c}");
        assert_eq!(lane.0.cost.to_bits(), one.0.cost.to_bits(), "candidate {c}");
        assert_eq!(
            format!("{:?}", lane.1),
            format!("{:?}", one.1),
            "candidate {c}"
        );
    }
    assert!(blown > 0, "no candidate blew up");
}

#[test]
fn lanes_option_refuses_a_width_that_is_not_one() {
    let (code, stderr) = crate::common::failure_of(crate::common::hyq().args([
        "optimize",
        "--lanes",
        "3",
        "--max-evals",
        "8",
    ]));
    assert_eq!(code, 2);
    assert!(stderr.contains("lanes are 1, 4, 8 or 16"), "{stderr}");
}

#[test]
fn a_batch_splits_into_full_groups_and_a_remainder_that_wastes_few_lanes() {
    let four = LaneWidth::Four;
    let counts = |n: usize| four.split(n).iter().map(|w| w.count()).collect::<Vec<_>>();
    assert_eq!(counts(17), [4, 4, 4, 4, 1]);
    assert_eq!(counts(3), [4]);
    assert_eq!(counts(0), Vec::<usize>::new());
    assert_eq!(LaneWidth::One.split(3), [LaneWidth::One; 3]);
    let widest = LaneWidth::detect();
    for n in 0..100 {
        let lanes: usize = widest.split(n).iter().map(|w| w.count()).sum();
        assert!(
            lanes >= n && lanes < n + widest.count(),
            "{n}: {lanes} lanes"
        );
    }
    if widest == LaneWidth::Sixteen {
        assert_eq!(widest.split(17), [LaneWidth::Sixteen, LaneWidth::One]);
    }
    // The groups as ranges cover every item once, in order, none empty or wider than its lanes.
    for width in [LaneWidth::Four, widest] {
        for n in 0..100 {
            let groups = width.groups(n);
            let covered: Vec<usize> = groups.iter().flat_map(|(r, _)| r.clone()).collect();
            assert_eq!(covered, (0..n).collect::<Vec<_>>(), "{width} lanes, {n}");
            assert!(
                groups
                    .iter()
                    .all(|(r, w)| !r.is_empty() && r.len() <= w.count()),
                "{groups:?}"
            );
        }
    }
}

/// A rollout's summary and final state.
type RolloutEnd = (RolloutSummary, State<f32>);

/// Recover's worlds and the states 2 x 13 of its candidates end in there (each rollout alone).
fn recover_rollouts_in_worlds() -> (Problem, Vec<System>, Vec<RolloutEnd>) {
    let t = Task::load("recover").unwrap();
    let problem = Problem::new(&t).unwrap();
    let ranges = t.robust.clone().unwrap();
    let worlds: Vec<_> = (0..13)
        .map(|w| problem.world(&problem.draw_world(&ranges, 5, w)).unwrap())
        .collect();
    let candidates = problem.spread_candidates(2, 0.1);
    let ends = CpuBackend::with_lanes(0, LaneWidth::One)
        .unwrap()
        .evaluate_worlds(&problem, &worlds, &candidates)
        .unwrap();
    (problem, worlds, ends)
}

#[test]
fn balance_holds_in_lanes_equal_each_hold_alone() {
    let (problem, worlds, ends) = recover_rollouts_in_worlds();
    let k = worlds.len();
    let jobs: Vec<_> = ends
        .iter()
        .enumerate()
        .map(|(r, (_, state))| (&worlds[r % k], state))
        .collect();
    // 0.6 s of recover's 2 s hold: long enough for the holds to differ from world to world.
    let seconds = 0.6;
    let one: Vec<_> = jobs
        .iter()
        .map(|&(w, s)| balance(&problem, w, s, seconds, None))
        .collect();
    let pitches: std::collections::BTreeSet<u64> =
        one.iter().map(|b| b.max_pitch_deg.to_bits()).collect();
    assert!(pitches.len() > jobs.len() / 2, "{one:?}");
    for width in [LaneWidth::Four, LaneWidth::Eight, LaneWidth::Sixteen]
        .into_iter()
        .filter(|w| w.supported())
    {
        // 26 holds: full groups and a padded remainder.
        for (range, w) in width.groups(jobs.len()) {
            let held = w.balances(&problem, &jobs[range.clone()], seconds);
            for (i, b) in range.zip(&held) {
                assert_eq!(b.finite, one[i].finite, "{width} lanes, hold {i}");
                assert_eq!(
                    b.max_roll_deg.to_bits(),
                    one[i].max_roll_deg.to_bits(),
                    "{width} lanes, hold {i}"
                );
                assert_eq!(
                    b.max_pitch_deg.to_bits(),
                    one[i].max_pitch_deg.to_bits(),
                    "{width} lanes, hold {i}"
                );
            }
        }
    }
}

#[test]
fn judging_many_rollouts_with_holds_in_lanes_gives_each_rollouts_own_report() {
    let (mut problem, worlds, ends) = recover_rollouts_in_worlds();
    // Checks that some of these rollouts pass at T and some do not (they end at 26.5 to 29.4 deg of
    // roll, on the step), and a hold that some of those pass.
    problem.task.success = hyq_gpu::task::SuccessSpec {
        roll_tolerance_deg: Some(28.0),
        joint_limits: false,
        balance_seconds: Some(0.4),
        balance_tilt_deg: Some(26.7),
        ..Default::default()
    };
    problem.goal_feet.clear();
    let k = worlds.len();
    let jobs: Vec<_> = ends
        .iter()
        .enumerate()
        .map(|(r, (summary, state))| (&worlds[r % k], summary, state))
        .collect();
    let one: Vec<_> = jobs
        .iter()
        .map(|&(w, summary, state)| judge_with_balance(&problem, w, summary, state))
        .collect();
    let held = one.iter().filter(|r| passes_before_balance(r)).count();
    let passed = one.iter().filter(|r| r.success).count();
    assert!(
        held > 0 && held < jobs.len(),
        "{held} of {} held: {:?}",
        jobs.len(),
        one[0]
    );
    assert!(
        passed > 0 && passed < held,
        "{passed} of {held} held upright"
    );
    let lanes = hyq_gpu::run::judge_all(&problem, &jobs, LaneWidth::detect());
    assert_eq!(lanes, one);
}
