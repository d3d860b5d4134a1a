//! The stance cost: the trunk's pose error, in the success check's tolerances, over the last
//! seconds of the policy (recover's motions stood up in the policy's last 0.5 to 0.7 s, so in a
//! world with a delay or less friction they were still moving in the still check's window).

use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::rollout_in;
use nalgebra::{Rotation3, Vector3};

use crate::common::{assert_refused_naming, offset_candidate, short_rear, tmpdir};

/// The angle between the world's vertical seen from a trunk at `rpy` and from one at the goal's
/// roll and pitch, rad (nalgebra's rotations: independent of the engine's own).
fn tilt_from_goal(rpy: [f64; 3], goal_roll: f64, goal_pitch: f64) -> f64 {
    let up =
        |r: f64, p: f64, y: f64| Rotation3::from_euler_angles(r, p, y).inverse() * Vector3::z();
    up(rpy[0], rpy[1], rpy[2]).angle(&up(goal_roll, goal_pitch, 0.0))
}

/// The task's rollout of the offset candidate.
fn stance_rollout(task: &hyq_gpu::task::Task) -> hyq_gpu::task::rollout::RolloutSummary {
    let p = Problem::new(task).unwrap();
    rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), None).0
}

#[test]
fn the_stance_cost_is_the_mean_pose_error_in_tolerances_over_its_window() {
    let mut task = short_rear(None);
    task.cost.stance = 2.0;
    task.cost.stance_window = 0.1;
    task.success.roll_tolerance_deg = Some(2.0);
    task.success.pitch_tolerance_deg = Some(3.0);
    task.success.height_tolerance = Some(0.05);
    task.success.height_min = None;
    let p = Problem::new(&task).unwrap();
    assert_eq!(p.system.stance.steps, 100);
    let mut traj = hyq_gpu::sim::Trajectory::default();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), Some(&mut traj));
    let window = &traj.samples[traj.samples.len() - 100..];
    let goal_pitch = task.goal.pitch_deg.to_radians();
    // The tilt in chords, squared: a tilt of the smaller tolerance (2 deg) counts 1.
    let chord = |angle: f64| 2.0 * (angle / 2.0).sin();
    let tilt = |x: &hyq_gpu::sim::Sample| {
        (chord(tilt_from_goal(x.base_rpy, 0.0, goal_pitch)) / chord(2f64.to_radians())).powi(2)
    };
    let error = |x: &hyq_gpu::sim::Sample| {
        let dz = (x.base_pos[2] - task.goal.height) / 0.05;
        tilt(x) + dz * dz
    };
    let expected = 2.0 * window.iter().map(error).sum::<f64>() / 100.0;
    assert!(expected > 10.0, "the pose is off its goal ({expected})");
    assert!(
        (s.terms.stance - expected).abs() <= 1e-3 * expected,
        "{} against {expected}",
        s.terms.stance
    );
    assert!(s.cost >= s.terms.stance);
    // A height_min in place of the tolerance counts the shortfall in (goal - min).
    task.success.height_tolerance = None;
    let min = task.goal.height - 0.1;
    task.success.height_min = Some(min);
    let s = stance_rollout(&task);
    let error = |x: &hyq_gpu::sim::Sample| {
        let below = (min - x.base_pos[2]).max(0.0) / 0.1;
        tilt(x) + below * below
    };
    let expected = 2.0 * window.iter().map(error).sum::<f64>() / 100.0;
    assert!(
        (s.terms.stance - expected).abs() <= 1e-3 * expected,
        "{} against {expected} with height_min",
        s.terms.stance
    );
    // Without its weight, nothing.
    task.cost.stance = 0.0;
    assert_eq!(stance_rollout(&task).terms.stance, 0.0);
}

#[test]
fn a_stance_cost_without_a_window_or_a_tolerance_is_refused_naming_the_field() {
    let dir = tmpdir("stance-refused");
    let mut task = short_rear(None);
    task.cost.stance = 1.0;
    task.cost.stance_window = 0.0;
    assert_refused_naming(&task, "cost.stance_window", &dir);
    task.cost.stance_window = 1.0;
    task.success.pitch_tolerance_deg = None;
    task.success.height_min = None;
    assert_refused_naming(&task, "cost.stance counts the pose error", &dir);
    task.cost.stance = -1.0;
    assert_refused_naming(&task, "cost.stance", &dir);
}
