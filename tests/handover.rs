//! A nominal stage that hands over only a motion some perturbed worlds pass
//! (`search.stages[].handover_success`): judged in worlds of the next stage's ranges before it
//! hands over, it starts its search again from a pass at the edge of its checks.

use hyq_gpu::backend::{Backend, CpuBackend, LaneWidth};
use hyq_gpu::run::worlds;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::robust::RobustSpec;

use crate::common::{
    assert_refused_naming, assert_resumes_bit_identically, fixture_params, run_to_goal, tmpdir,
};
use crate::stages::staged_rear;

/// The share of the worlds nominal stage 0 of `task` is judged in before it hands over, at run
/// seed `seed`, that `params` passes.
fn handover_rate(task: &Task, seed: u64, params: &[f64]) -> f64 {
    let own = Problem::new(&task.stage_task(0, 0)).unwrap();
    let next = task.next_stage_ranges(0).unwrap();
    let n = task.search.validation_worlds;
    let mut be = CpuBackend::new(2).unwrap();
    let lanes = worlds::world_lanes(&be);
    let w = worlds::draw_worlds(&own, &next, worlds::handover_seed(seed, 0), n, lanes).unwrap();
    let (results, states): (Vec<_>, Vec<_>) = be
        .evaluate_worlds(&own, &w, &[params.to_vec()])
        .unwrap()
        .into_iter()
        .unzip();
    worlds::success_rates(&own, &w, &results, &states, LaneWidth::detect())[0]
}

#[test]
fn recover_seed_4s_nominal_pass_at_the_edge_of_its_checks_is_not_handed_over() {
    // The bug: recover's nominal stage handed its robust stages, at seed 4, a motion that passes
    // the nominal world at the edges of its checks (tests/goal_margin.rs) and 1 of 200 held-out
    // worlds; no candidate of 65000 rollouts from it passed a single world.
    let task = Task::load("recover").unwrap();
    let share = task.search.stages[0].handover_success.unwrap();
    let rate = handover_rate(&task, 4, &fixture_params("recover-seed-4-nominal-edge"));
    assert!(rate < share, "{rate} of the worlds, the share is {share}");
}

/// `staged_rear` whose worlds move the joints' start by up to 0.6 rad: some of them start a
/// joint beyond its limits, which fails the check; 4 validation worlds.
fn staged_rear_with_handover(share: f64) -> Task {
    let mut task = staged_rear();
    task.search.validation_worlds = 4;
    task.search.confirmation_worlds = 0;
    task.search.stages[0].handover_success = Some(share);
    let r = task.robust.as_mut().unwrap();
    r.joint_noise = Some([-0.6, 0.6]);
    task
}

/// `staged_rear_with_handover` at a share none of its passes meets (every world), its nominal
/// stage 40 rollouts at population 4 in every try.
fn staged_rear_missing_its_handover() -> Task {
    let mut task = staged_rear_with_handover(1.0);
    task.search.stages[0].max_evals = Some(40);
    task.search.stages[0].restart_population_factor = Some(1);
    task.search.max_evals = 88;
    task
}

#[test]
fn a_nominal_stage_hands_over_once_its_pick_passes_the_share_of_the_next_stages_worlds() {
    // At a share every pass meets: the first nominal pass hands over, judged in the 4 worlds.
    let task = staged_rear_with_handover(0.25);
    let done = run_to_goal(&task, "handover-met", 5, &mut |_, _| true);
    let ck = &done.checkpoint;
    let first = &ck.rows[0];
    assert_eq!(first.stage, 0);
    let rate = first.validation_rate.unwrap();
    assert!(rate >= 0.25, "{:?}", ck.rows);
    assert_eq!(ck.rows[1].stage, 1, "{:?}", ck.rows);
    // Its 4 worlds count in the budget: the next stage starts after 4 + 4 rollouts, and its
    // first generation (4 candidates in 3 worlds, its pick in its own 4 validation worlds) ends
    // at 24.
    assert_eq!(ck.rows[1].rollouts, 4 + 4 + 4 * 3 + 4, "{:?}", ck.rows);
}

#[test]
fn a_nominal_stage_whose_passes_miss_the_share_starts_again_and_hands_over_the_best_of_them() {
    let task = staged_rear_missing_its_handover();
    // The kept candidate after each generation of the nominal stage, and where stage 1 began.
    let (mut kept, mut start) = (None, None);
    let done = run_to_goal(&task, "handover-missed", 5, &mut |_, ck| {
        match ck.stage {
            0 => kept = ck.chosen.clone(),
            _ if start.is_none() => start = ck.stage_start.clone(),
            _ => {}
        }
        true
    });
    let ck = &done.checkpoint;
    let nominal: Vec<_> = ck.rows.iter().filter(|r| r.stage == 0).collect();
    let rates: Vec<f64> = nominal.iter().filter_map(|r| r.validation_rate).collect();
    // Every generation passes the nominal world and is judged in the 4 worlds, none passes all
    // of them: each one starts CMA-ES again, until the stage's budget (40 rollouts, 8 a
    // generation) ends; then it hands over.
    assert_eq!(nominal.len(), 5, "{:?}", ck.rows);
    assert_eq!(rates.len(), nominal.len(), "{:?}", ck.rows);
    let restarts: Vec<usize> = nominal.iter().map(|r| r.restart).collect();
    assert_eq!(restarts, [0, 1, 2, 3, 4], "{:?}", ck.rows);
    assert!(rates.iter().all(|&r| r < 1.0), "{rates:?}");
    assert!(rates.iter().any(|&r| r > 0.0), "{rates:?}");
    assert!(nominal.iter().all(|r| !r.success), "{:?}", ck.rows);
    assert!(ck.rows.iter().any(|r| r.stage == 1), "{:?}", ck.rows);
    // It handed over the pass that the most worlds passed.
    let kept = kept.unwrap();
    let best = rates.iter().cloned().fold(0.0, f64::max);
    assert_eq!(kept.validation_rate, Some(best));
    assert_eq!(start.as_deref(), Some(&kept.params[..]));
}

#[test]
fn a_run_interrupted_after_a_restart_at_population_factor_1_resumes_bit_identically() {
    // The bug: resume checked the population against the task's doubling after each restart,
    // not the stage's `restart_population_factor`: the built-in rear and recover, killed after a
    // restart of their nominal stage (factor 1), refused to resume ("population is 48, but the
    // task's 48 after 1 IPOP restarts gives 96"). Here every generation of the nominal stage,
    // waiting to hand over, restarts.
    let straight = assert_resumes_bit_identically(
        &staged_rear_missing_its_handover(),
        "handover-resume",
        7,
        6,
    );
    assert!(straight.rows.len() >= 6);
}

#[test]
fn the_plan_names_the_share_a_nominal_stage_hands_over_at() {
    let task = Task::load("recover").unwrap();
    let share = task.search.stages[0].handover_success.unwrap();
    let lines = task.stage_lines();
    let expected = format!(
        "hands over at {:.0}% of 32 worlds of the next stage's ranges",
        share * 100.0
    );
    assert!(lines[0].contains(&expected), "{lines:?}");
    assert!(!lines[1].contains("hands over at"), "{lines:?}");
}

#[test]
fn a_handover_success_out_of_bounds_or_where_nothing_follows_exits_2_naming_it() {
    let field = "search.stages[0].handover_success";
    for (i, bad) in [0.0, -0.5, 1.5, f64::NAN].into_iter().enumerate() {
        let mut task = Task::load("recover").unwrap();
        task.search.stages[0].handover_success = Some(bad);
        assert_refused_naming(&task, field, &tmpdir(&format!("handover-bad-{i}")));
    }
    // On a stage of randomised worlds.
    let mut task = Task::load("recover").unwrap();
    task.search.stages[1].handover_success = Some(0.5);
    let d = tmpdir("handover-bad-randomised");
    assert_refused_naming(&task, "search.stages[1].handover_success", &d);
    // With no validation worlds to judge it in.
    let mut task = Task::load("recover").unwrap();
    task.search.validation_worlds = 0;
    task.search.confirmation_worlds = 0;
    assert_refused_naming(&task, field, &tmpdir("handover-bad-no-worlds"));
    // With nothing after it.
    let mut task = Task::load("recover").unwrap();
    task.search.stages.truncate(1);
    assert_refused_naming(&task, field, &tmpdir("handover-bad-last"));
}

#[test]
fn optimize_worlds_1_keeps_the_nominal_stages_success_scale_and_drops_its_handover() {
    // The bug: `--worlds 1` made the one nominal stage `[search]` and `[cost]` but left its
    // `success_scale` behind, so the nominal run judged its goal at the full tolerances.
    let mut task = Task::load("recover").unwrap();
    task.search.stages[0].success_scale = Some(0.9);
    let staged = task.stage_task(0, 0);
    task.nominal_only();
    assert_eq!(task.success, staged.success);
    assert!(task.search.stages.is_empty());
    assert!(
        task.robust
            .as_ref()
            .is_none_or(|r: &RobustSpec| !r.randomises())
    );
    task.validate().unwrap();
}
