//! A stage's goal with a margin (`search.stages[].success_scale`): the stage judges its goal at a
//! share of the success checks' tolerances, the stages after it at the tolerances themselves.

use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::rollout_in;
use hyq_gpu::task::success::judge_with_balance;

use crate::common::{assert_refused_naming, fixture_params, passes, tmpdir};

/// The nominal stage's motion of the built-in recover at seed 4 (our own run's parameters): it
/// passes the nominal world at the edges of its checks and 1 of 200 held-out worlds.
fn seed_4_nominal_edge() -> Vec<f64> {
    fixture_params("recover-seed-4-nominal-edge")
}

#[test]
fn recover_seed_4s_nominal_pass_at_the_edge_of_its_checks_is_no_goal_with_a_margin() {
    // The bug: recover's nominal stage handed its robust stages a motion at 0.580 m (0.61 +- 0.03)
    // moving at 0.098 m/s (< 0.1) over the last 0.5 s; in the worlds of the next stages it failed
    // everywhere, and no candidate of 65000 rollouts from it passed a single world.
    let mut task = Task::load("recover").unwrap();
    // The task as it was then: the motion also knocks its body with 4.2 kN, which recover checks
    // now (tests/flight.rs); what this test reads is the margin on the other checks.
    task.success.max_body_force = None;
    task.cost.body_force_peak = 0.0;
    let params = seed_4_nominal_edge();
    let own = Problem::new(&task.stage_task(0, 0)).unwrap();
    let (s, end) = rollout_in(&own, &own.system, &params, None);
    let r = judge_with_balance(&own, &own.system, &s, &end);
    assert!(r.success, "at the checks' own tolerances it passes: {r}");

    task.search.stages[0].success_scale = Some(0.8);
    let margin = Problem::new(&task.stage_task(0, 0)).unwrap();
    let r = judge_with_balance(&margin, &margin.system, &s, &end);
    assert!(!r.success, "{r}");
    assert!(!passes(&r, "trunk height at T"), "{r}");
    assert!(!passes(&r, "|v| over the last 0.5 s"), "{r}");
    assert!(passes(&r, "roll at T") && passes(&r, "pitch at T"), "{r}");
    // The report gives the stage's limits as numbers, not as f64 products.
    let text = r.to_string();
    assert!(
        text.contains("< 0.08 m/s") && text.contains("0 +- 2.4 deg"),
        "{r}"
    );
    let tolerances = |t: &Task| {
        let s = &t.success;
        [
            s.roll_tolerance_deg,
            s.pitch_tolerance_deg,
            s.height_tolerance,
            s.max_linear_velocity,
            s.balance_tilt_deg,
        ]
        .map(Option::unwrap)
    };
    let scaled = tolerances(&margin.task);
    for (a, b) in scaled.iter().zip(tolerances(&own.task)) {
        assert!((a - 0.8 * b).abs() < 1e-12, "{scaled:?}");
    }
    // The stages after it judge at the task's own tolerances.
    for i in 1..task.stage_count() {
        assert_eq!(task.stage_task(i, 0).success, task.success, "stage {i}");
    }
}

#[test]
fn the_plan_names_a_stage_whose_checks_have_a_margin() {
    let mut task = Task::load("recover").unwrap();
    task.search.stages[0].success_scale = Some(0.8);
    let lines = task.stage_lines();
    assert!(
        lines[0].contains("checks at x0.8 of their tolerances"),
        "{lines:?}"
    );
    assert!(!lines[1].contains("checks at"), "{lines:?}");
}

#[test]
fn a_success_scale_outside_0_to_1_exits_2_naming_it() {
    for (i, bad) in [0.0, -0.5, 1.5, f64::NAN].into_iter().enumerate() {
        let mut task = Task::load("recover").unwrap();
        task.search.stages[0].success_scale = Some(bad);
        let d = tmpdir(&format!("success-scale-bad-{i}"));
        assert_refused_naming(&task, "search.stages[0].success_scale", &d);
    }
}
