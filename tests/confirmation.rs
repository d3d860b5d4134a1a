//! Confirmation worlds (`search.confirmation_worlds`): a validated candidate judged again in
//! worlds of their own, the kept one chosen by its rate there, their rollouts in the budget,
//! resume, and bad input.

use hyq_gpu::backend::{CpuBackend, LaneWidth};
use hyq_gpu::run::worlds::{confirmation_seed, draw_worlds, validation_seed};
use hyq_gpu::run::{self, Chosen, GenerationRow, OptimizeOptions};
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::rollout_in;

use crate::common::{
    assert_refused_naming, assert_resumes_bit_identically, clear_success_checks, run_options,
    short_rear, tmpdir,
};

/// The short rear in 3 worlds of the built-in ranges a generation, population 4, judged on
/// staying finite and within the joint limits, with `validation` and `confirmation` worlds.
fn judged_rear(validation: usize, confirmation: usize) -> Task {
    let mut ranges = Task::load("rear").unwrap().robust.unwrap();
    ranges.scenarios = 3;
    ranges.keep_mean = false;
    let mut task = short_rear(Some(ranges));
    clear_success_checks(&mut task);
    task.search.population = 4;
    task.search.validation_worlds = validation;
    task.search.confirmation_worlds = confirmation;
    task
}

#[test]
fn a_confirmed_candidate_beats_one_only_validated_then_the_higher_confirmation_rate() {
    let p = Problem::new(&judged_rear(5, 4)).unwrap();
    let (summary, _) = rollout_in(&p, &p.system, &p.initial_params(), None);
    let chosen = |validation: Option<f64>, confirmation: Option<f64>, cost: f64| Chosen {
        params: p.initial_params(),
        cost,
        rollouts: 1,
        generation: 1,
        success: false,
        success_rate: 1.0,
        world_costs: vec![cost],
        summary: summary.clone(),
        validation_rate: validation,
        confirmation_rate: confirmation,
    };
    // 100% of the validation worlds alone loses to 50% of them confirmed in 50%.
    assert!(chosen(Some(0.5), Some(0.5), 9.0).beats(&chosen(Some(1.0), None, 1.0)));
    // The confirmation rate decides before the validation rate ...
    assert!(chosen(Some(0.8), Some(0.9), 9.0).beats(&chosen(Some(1.0), Some(0.85), 1.0)));
    // ... which decides at an equal confirmation rate, then the cost.
    assert!(chosen(Some(1.0), Some(0.9), 9.0).beats(&chosen(Some(0.9), Some(0.9), 1.0)));
    assert!(chosen(Some(1.0), Some(0.9), 1.0).beats(&chosen(Some(1.0), Some(0.9), 2.0)));
    // What a candidate must reach to beat one: its confirmation rate where it has one.
    assert_eq!(chosen(Some(1.0), Some(0.75), 1.0).rate_to_beat(), 0.75);
    assert_eq!(chosen(Some(0.5), None, 1.0).rate_to_beat(), 0.5);
    assert_eq!(chosen(None, None, 1.0).rate_to_beat(), 0.0);
}

#[test]
fn the_confirmation_worlds_are_not_the_validation_worlds() {
    let task = judged_rear(4, 4);
    let p = Problem::new(&task).unwrap();
    let ranges = task.robust.as_ref().unwrap();
    for seed in [0, 1, 5] {
        assert_ne!(validation_seed(seed), confirmation_seed(seed));
        let v = draw_worlds(&p, ranges, validation_seed(seed), 4, LaneWidth::One).unwrap();
        let c = draw_worlds(&p, ranges, confirmation_seed(seed), 4, LaneWidth::One).unwrap();
        for (a, b) in v.iter().zip(&c) {
            assert_ne!(
                a.cfg.contact.friction, b.cfg.contact.friction,
                "seed {seed}"
            );
        }
    }
}

#[test]
fn confirmation_worlds_judge_the_validated_candidate_count_in_the_budget_and_name_the_goal() {
    let mut task = judged_rear(5, 4);
    task.search.max_evals = 100;
    let opts = OptimizeOptions {
        stop_on_success: true,
        ..run_options(&task, tmpdir("confirmation-stop"), 4, 0)
    };
    let mut be = CpuBackend::new(2).unwrap();
    let done = run::optimize(&opts, &mut be, &mut |_, _| true).unwrap();
    let ck = &done.checkpoint;
    assert_eq!(ck.rows.len(), 1, "{:?}", ck.stop_reason);
    // 4 candidates in 3 worlds, then the best in the 5 validation and the 4 confirmation worlds.
    assert_eq!(ck.extra_rollouts, 5 + 4);
    assert_eq!(ck.rows[0].rollouts, 4 * 3 + 5 + 4);
    assert_eq!(ck.rows[0].confirmation_rate, Some(1.0));
    let chosen = ck.chosen.as_ref().unwrap();
    assert_eq!(chosen.confirmation_rate, Some(1.0));
    assert!(chosen.success);
    let reason = ck.stop_reason.as_deref().unwrap();
    assert!(
        reason.contains("of 5 validation and 100% of 4 confirmation worlds after 21 rollouts"),
        "{reason}"
    );
    let csv = std::fs::read_to_string(done.dir.join("generations.csv")).unwrap();
    assert!(
        csv.lines().nth(1).unwrap().ends_with(",1.0000,0,1.0000"),
        "{csv}"
    );
}

/// The worst peak foot force of the initial candidate over `n` of `task`'s worlds, sorted.
fn peak_foot_forces(task: &Task, n: usize) -> Vec<f64> {
    let p = Problem::new(task).unwrap();
    let worlds = draw_worlds(&p, task.robust.as_ref().unwrap(), 77, n, LaneWidth::One).unwrap();
    let c = p.initial_params();
    let mut f: Vec<f64> = worlds
        .iter()
        .map(|w| rollout_in(&p, w, &c, None).0.peak_foot_force)
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

#[test]
fn the_kept_candidate_has_the_highest_confirmation_rate_of_the_run_and_each_judged_on_the_rule() {
    // A foot-force limit at the median over worlds: candidates pass some worlds and not others.
    let mut task = judged_rear(6, 8);
    let forces = peak_foot_forces(&task, 16);
    task.success.max_foot_force = Some(forces[8]);
    task.search.max_evals = 400;
    task.search.population = 6;
    let opts = run_options(&task, tmpdir("confirmation-rule"), 3, 0);
    let mut be = CpuBackend::new(2).unwrap();
    let done = run::optimize(&opts, &mut be, &mut |_, _| true).unwrap();
    let ck = &done.checkpoint;
    let rows: &[GenerationRow] = &ck.rows;
    let validated = rows.iter().filter(|r| r.validation_rate.is_some()).count();
    let confirmed: Vec<&GenerationRow> = rows
        .iter()
        .filter(|r| r.confirmation_rate.is_some())
        .collect();
    assert!(
        confirmed.len() >= 2,
        "{validated} validated, {} confirmed",
        confirmed.len()
    );
    assert!(
        validated > confirmed.len(),
        "every validated pick was confirmed"
    );
    assert_eq!(ck.extra_rollouts, 6 * validated + 8 * confirmed.len());
    // Only a validated pick at or above the rate to beat is confirmed: replay the rule.
    let mut best: Option<(f64, f64)> = None;
    for r in rows {
        if let Some(v) = r.validation_rate {
            let to_beat = best.map_or(0.0, |(c, _)| c);
            assert_eq!(
                r.confirmation_rate.is_some(),
                v >= to_beat,
                "generation {}",
                r.generation
            );
            if let Some(c) = r.confirmation_rate
                && best.is_none_or(|b| (c, v) > b)
            {
                best = Some((c, v));
            }
        }
    }
    let chosen = ck.chosen.as_ref().unwrap();
    let (c, v) = best.unwrap();
    assert_eq!(chosen.confirmation_rate, Some(c));
    assert_eq!(chosen.validation_rate, Some(v));
}

#[test]
fn resume_is_bit_identical_with_confirmation_worlds() {
    let mut task = judged_rear(2, 3);
    task.search.max_evals = 60;
    // Interrupted after its first and its second generation.
    let ck = assert_resumes_bit_identically(&task, "confirmation-resume", 6, 2);
    // Every pick passes every world, so every one is validated and confirmed.
    assert!(ck.rows.len() >= 3);
    assert_eq!(ck.extra_rollouts, (2 + 3) * ck.rows.len());
}

#[test]
fn confirmation_worlds_without_validation_worlds_or_too_many_exit_2_naming_the_field() {
    let d = tmpdir("confirmation-bad");
    let task = judged_rear(0, 8);
    assert_refused_naming(&task, "search.confirmation_worlds", &d);
    let task = judged_rear(8, 1_000_000);
    assert_refused_naming(&task, "search.confirmation_worlds", &d);
}

#[test]
fn a_randomised_stage_restarted_from_its_start_on_a_stall_of_its_noisy_best_costs() {
    // The bug: a stage of randomised worlds counted a stall on its generations' best costs, the
    // lowest of which is the luckiest draw of worlds, and started its CMA-ES again from the
    // stage's start with twice the population; the rear's seeds 2 and 3 lost their robust
    // stages' progress that way. A stall counts in the nominal world only.
    let mut task = judged_rear(0, 0);
    task.search.max_evals = 4 * 3 * 200;
    task.search.stall_rollouts = 1;
    let opts = run_options(&task, tmpdir("noisy-stall"), 2, 0);
    let mut be = CpuBackend::new(2).unwrap();
    let done = run::optimize(&opts, &mut be, &mut |_, _| true).unwrap();
    let rows = &done.checkpoint.rows;
    assert!(rows.len() >= 195, "{}", rows.len());
    assert!(
        rows.iter().all(|r| r.restart == 0 && r.population == 4),
        "restarted at generation {:?}",
        rows.iter().find(|r| r.restart > 0).map(|r| r.generation)
    );
    // ... though its best costs stalled by the nominal world's rule: the lowest of them improved
    // by less than 1% over 30 generations.
    let best: Vec<f64> = rows.iter().map(|r| r.best).collect();
    let lowest = |n: usize| best[..n].iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(
        (31..=best.len()).any(|g| lowest(g) >= lowest(g - 30) - 0.01 * lowest(g - 30).abs()),
        "{best:?}"
    );
}
