//! Flights and hard landings: the seconds with nothing of the robot touching, their cost and
//! check, and the built-in recover's verdict on a motion that hops.

use hyq_gpu::sim::Trajectory;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::rollout_in;
use hyq_gpu::task::success::judge_with_balance;

use crate::common::{assert_refused_naming, fixture_params, passes, tmpdir};

/// The kept recover of seed 5 before recover checked flights (our own run's parameters): it
/// throws itself off the ground for about 0.31 s and lands with 3.2 kN on one foot.
pub fn seed_5_hop() -> Vec<f64> {
    fixture_params("recover-seed-5-hop")
}

#[test]
fn airborne_seconds_are_the_recorded_policy_steps_with_nothing_touching() {
    // Counted here from the recorded trajectory's deepest contact at each control step, an
    // independent reading of the same contact stage.
    let task = Task::load("recover").unwrap();
    let p = Problem::new(&task).unwrap();
    let dt = p.system.cfg.dt as f64;
    let mut traj = Trajectory::default();
    let (s, _) = rollout_in(&p, &p.system, &seed_5_hop(), Some(&mut traj));
    assert_eq!(traj.samples.len(), p.system.steps);
    let free = traj
        .samples
        .iter()
        .filter(|x| x.max_penetration <= 0.0)
        .count();
    assert!(free as f64 * dt > 0.25, "the motion hops ({free} steps)");
    assert!(
        (s.airborne_seconds - free as f64 * dt).abs() < 1e-9,
        "{} s airborne against {free} recorded steps",
        s.airborne_seconds
    );
    assert_eq!(s.terms.airborne, task.cost.airborne * s.airborne_seconds);
    // Standing still in the nominal pose, something always touches.
    let rear = Problem::new(&Task::load("rear").unwrap()).unwrap();
    let (still, _) = rollout_in(&rear, &rear.system, &rear.initial_params(), None);
    assert_eq!(still.airborne_seconds, 0.0);
    assert_eq!(still.terms.airborne, 0.0);
}

#[test]
fn recover_seed_5s_hop_through_the_air_is_not_a_recovery() {
    // The bug: recover checked the pose, stillness and balance but not how the robot got there,
    // so a motion that hopped 0.31 s off the ground and landed with 3.2 kN on one foot passed
    // every check and counted in 83% of the held-out worlds.
    let mut task = Task::load("recover").unwrap();
    let hop = seed_5_hop();
    let p = Problem::new(&task).unwrap();
    let (s, end) = rollout_in(&p, &p.system, &hop, None);
    let r = judge_with_balance(&p, &p.system, &s, &end);
    assert!(!r.success, "{r}");
    assert!(!passes(&r, "off the ground in the policy"), "{r}");
    assert!(!passes(&r, "peak foot force"), "{r}");
    assert!(s.peak_foot_force > 3100.0, "{r}");
    // Everything else about it holds: these two checks are what fails it.
    task.success.max_airborne = None;
    task.success.max_foot_force = None;
    let p = Problem::new(&task).unwrap();
    let r = judge_with_balance(&p, &p.system, &s, &end);
    assert!(r.success, "{r}");
}

#[test]
fn a_negative_airborne_limit_or_weight_exits_2_naming_it() {
    let d = tmpdir("airborne-bad");
    type Edit = fn(&mut Task);
    let edits: [(&str, Edit); 2] = [
        ("success.max_airborne", |t| {
            t.success.max_airborne = Some(-0.01)
        }),
        ("cost.airborne", |t| t.cost.airborne = -1.0),
    ];
    for (field, edit) in edits {
        let mut task = Task::load("recover").unwrap();
        edit(&mut task);
        assert_refused_naming(&task, field, &d);
    }
}
