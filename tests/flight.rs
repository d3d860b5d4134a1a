//! Flights and hard landings: the seconds with nothing of the robot touching, the knocks the body
//! takes, their costs and checks, and the built-in recover's verdict on a motion that hops and on
//! one that drops onto its trunk.

use hyq_gpu::sim::Trajectory;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::{RolloutSummary, rollout_in};
use hyq_gpu::task::success::{SuccessReport, judge_with_balance};

use crate::common::{assert_refused_naming, fixture_params, passes, tmpdir};

/// The kept recover of seed 5 before recover checked flights (our own run's parameters): it
/// throws itself off the ground for about 0.31 s and lands with 3.2 kN on one foot.
pub fn seed_5_hop() -> Vec<f64> {
    fixture_params("recover-seed-5-hop")
}

/// The kept recover of seed 5 before recover checked the body's contact force (our own run's
/// parameters): it passes every other check but drops onto its trunk and knees at 4.9 s.
fn seed_5_trunk_drop() -> Vec<f64> {
    fixture_params("recover-seed-5-trunk-drop")
}

/// `params` rolled out in `task`'s nominal world and judged with its balancing hold.
fn judged(task: &Task, params: &[f64]) -> (RolloutSummary, SuccessReport) {
    let p = Problem::new(task).unwrap();
    let (s, end) = rollout_in(&p, &p.system, params, None);
    let r = judge_with_balance(&p, &p.system, &s, &end);
    (s, r)
}

/// The rear's start held: the robot standing still in its nominal pose.
fn standing_rear() -> RolloutSummary {
    let rear = Problem::new(&Task::load("rear").unwrap()).unwrap();
    rollout_in(&rear, &rear.system, &rear.initial_params(), None).0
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
    let still = standing_rear();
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
    let (s, r) = judged(&task, &hop);
    assert!(!r.success, "{r}");
    assert!(!passes(&r, "off the ground in the policy"), "{r}");
    assert!(!passes(&r, "peak foot force"), "{r}");
    assert!(s.peak_foot_force > 3100.0, "{r}");
    // Everything else about it holds: these checks are what fails it (and the knock its trunk
    // takes as it lands).
    task.success.max_airborne = None;
    task.success.max_foot_force = None;
    task.success.max_body_force = None;
    task.cost.body_force_peak = 0.0;
    let (_, r) = judged(&task, &hop);
    assert!(r.success, "{r}");
}

#[test]
fn a_bad_airborne_or_body_force_limit_or_weight_exits_2_naming_it() {
    let d = tmpdir("landing-limits-bad");
    type Edit = fn(&mut Task);
    let edits: [(&str, Edit); 8] = [
        ("success.max_airborne", |t| {
            t.success.max_airborne = Some(-0.01)
        }),
        ("cost.airborne", |t| t.cost.airborne = -1.0),
        ("success.max_body_force", |t| {
            t.success.max_body_force = Some(-1.0)
        }),
        ("success.max_body_force", |t| {
            t.success.max_body_force = Some(0.0)
        }),
        ("cost.body_force_peak", |t| t.cost.body_force_peak = -1.0),
        // A weight with no limit to count from.
        ("success.max_body_force", |t| {
            t.success.max_body_force = None
        }),
        ("cost.force_margin", |t| t.cost.force_margin = 1.0),
        ("cost.force_margin", |t| t.cost.force_margin = -0.1),
    ];
    for (field, edit) in edits {
        let mut task = Task::load("recover").unwrap();
        edit(&mut task);
        assert_refused_naming(&task, field, &d);
    }
}

#[test]
fn the_peak_body_force_is_the_recorded_force_on_every_sphere_not_a_foot() {
    // Read here from the trajectory recorder's per-sphere forces (a copy of the model with every
    // sphere recorded as a foot: the dynamics do not look at the tag), summed in f64.
    let task = Task::load("recover").unwrap();
    let p = Problem::new(&task).unwrap();
    let drop = seed_5_trunk_drop();
    let (s, _) = rollout_in(&p, &p.system, &drop, None);
    let body: Vec<usize> = (0..p.system.model.spheres.len())
        .filter(|&i| !p.system.model.spheres[i].is_foot)
        .collect();
    assert!(
        body.len() >= 8,
        "trunk, hips, knees: {} spheres",
        body.len()
    );
    let mut every = p.system.clone();
    for sphere in &mut every.model.spheres {
        sphere.is_foot = true;
    }
    let mut traj = Trajectory::default();
    rollout_in(&p, &every, &drop, Some(&mut traj));
    let peak = traj
        .samples
        .iter()
        .map(|x| {
            let f = body.iter().fold([0.0f64; 3], |a, &i| {
                let g = x.foot_forces[i];
                [a[0] + g[0], a[1] + g[1], a[2] + g[2]]
            });
            (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()
        })
        .fold(0.0f64, f64::max);
    assert!(peak > 4000.0, "it drops onto its trunk ({peak:.0} N)");
    assert!(
        (s.peak_body_force - peak).abs() <= 1e-3 * peak,
        "{} N against {peak} N recorded",
        s.peak_body_force
    );
    // The trajectory's own column (best_trajectory.csv's body_contact_force) reads the same.
    let mut own = Trajectory::default();
    rollout_in(&p, &p.system, &drop, Some(&mut own));
    let column = own.samples.iter().map(|x| x.body_force).fold(0.0, f64::max);
    assert!(
        (column - peak).abs() <= 1e-9 * peak,
        "{column} N against {peak} N"
    );
    let limit = task.success.max_body_force.unwrap();
    let expected = task.cost.body_force_peak * (s.peak_body_force / limit - 1.0);
    assert!((s.terms.body_force_peak - expected).abs() <= 1e-9 * expected);
    // Standing still in the nominal pose, only the feet touch.
    assert_eq!(standing_rear().peak_body_force, 0.0);
}

#[test]
fn recover_seed_5s_drop_onto_its_trunk_is_not_a_recovery() {
    // The bug: recover checked the forces on the feet but not on the rest of the robot, so a
    // motion that dropped from 0.32 m onto its trunk and knees (4.8 kN there) passed every check
    // and counted in 94.5% of the held-out worlds.
    let mut task = Task::load("recover").unwrap();
    let drop = seed_5_trunk_drop();
    let (s, r) = judged(&task, &drop);
    assert!(!r.success, "{r}");
    assert!(!passes(&r, "peak body force"), "{r}");
    assert!(s.peak_body_force > 4000.0, "{r}");
    // Everything else about it holds: this check is what fails it.
    task.success.max_body_force = None;
    task.cost.body_force_peak = 0.0;
    let (_, r) = judged(&task, &drop);
    assert!(r.success, "{r}");
}

#[test]
fn the_force_costs_count_from_their_margin_below_the_limits_and_the_checks_do_not() {
    // With a margin m the peak costs count per limit over from (1 - m) of it; the checks, and
    // everything else of the cost, stay as they were.
    let drop = seed_5_trunk_drop();
    let task = Task::load("recover").unwrap();
    let (plain, plain_report) = judged(&task, &drop);
    let mut margined = task.clone();
    margined.cost.force_margin = 0.2;
    let (s, r) = judged(&margined, &drop);
    let body_limit = task.success.max_body_force.unwrap();
    let foot_limit = Problem::new(&task).unwrap().system.foot_force_limit as f64;
    let body = task.cost.body_force_peak * (s.peak_body_force / body_limit - 0.8);
    let foot = task.cost.foot_force_peak * (s.peak_foot_force / foot_limit - 0.8).max(0.0);
    assert!(
        (s.terms.body_force_peak - body).abs() <= 1e-9 * body,
        "{s:?}"
    );
    assert!(
        (s.terms.foot_force_peak - foot).abs() <= 1e-9 * foot.max(1.0),
        "{s:?}"
    );
    assert!(s.terms.body_force_peak > plain.terms.body_force_peak);
    assert_eq!(s.peak_body_force, plain.peak_body_force);
    assert_eq!(r.to_string(), plain_report.to_string());
    // A foot peak between 80% of the limit and the limit costs only with the margin.
    let mut soft = task.clone();
    soft.success.max_foot_force = Some(s.peak_foot_force / 0.9);
    soft.cost.force_margin = 0.2;
    let (f, _) = judged(&soft, &drop);
    assert!(f.terms.foot_force_peak > 0.0, "{f:?}");
    soft.cost.force_margin = 0.0;
    assert_eq!(judged(&soft, &drop).0.terms.foot_force_peak, 0.0);
}

#[test]
fn rear_seed_5s_kneel_on_its_front_knees_is_not_a_rear() {
    // The bug: the rear checked the trunk's contacts during the policy but the knees' only at T,
    // so a motion that knelt on its front knees for 0.4 s with 5.7 kN there passed every check
    // and counted in 91% of the held-out worlds.
    let mut task = Task::load("rear").unwrap();
    let kneel = fixture_params("rear-seed-5-knee-knock");
    let (s, r) = judged(&task, &kneel);
    assert!(!r.success, "{r}");
    assert!(!passes(&r, "peak body force"), "{r}");
    assert!(s.peak_body_force > 5000.0, "{r}");
    assert!(s.terms.body_force_peak > 0.0, "{s:?}");
    // Everything else about it holds: this check is what fails it.
    task.success.max_body_force = None;
    task.cost.body_force_peak = 0.0;
    let (_, r) = judged(&task, &kneel);
    assert!(r.success, "{r}");
}
