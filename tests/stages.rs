//! A search in stages (`[[search.stages]]`): the hand-over from one stage to the next, budgets,
//! resume across a change of stage, the command-line flags on a staged task and bad stages.

use hyq_gpu::backend::CpuBackend;
use hyq_gpu::run;
use hyq_gpu::task::Task;
use hyq_gpu::task::stages::StageSpec;

use crate::common::{
    assert_resumes_bit_identically, assert_same_checkpoint, clear_success_checks, failure_of,
    first_randomised_stage, hyq, optimize_task_file, run_options, run_to_goal, stdout_of, tmpdir,
};

/// The built-in rear cut short (0.2 s settle, 0.3 s policy), judged only on staying finite and
/// within the joint limits (a candidate near the standing pose passes every world), in three
/// stages: the nominal world, then 3 worlds at sigma0 0.05, then 3 worlds at 0.02.
pub(crate) fn staged_rear() -> Task {
    let mut t = Task::load("rear").unwrap();
    t.scenario.phases[0].duration = 0.2;
    t.policy.horizon = 0.3;
    clear_success_checks(&mut t);
    t.search.population = 4;
    t.search.validation_worlds = 0;
    t.search.confirmation_worlds = 0;
    t.search.max_evals = 60;
    t.robust.as_mut().unwrap().scenarios = 3;
    // Each generation's pick is its best sample: the tests count rollouts.
    t.robust.as_mut().unwrap().keep_mean = false;
    t.search.stages = vec![
        StageSpec {
            worlds: Some(1),
            max_evals: Some(12),
            ..stage()
        },
        StageSpec {
            sigma0: Some(0.05),
            max_evals: Some(24),
            ..stage()
        },
        StageSpec {
            sigma0: Some(0.02),
            ..stage()
        },
    ];
    t
}

/// The stage of each generation of `ck`, in order.
fn stage_of_each_row(ck: &run::Checkpoint) -> Vec<usize> {
    ck.rows.iter().map(|r| r.stage).collect()
}

fn stage() -> StageSpec {
    StageSpec {
        worlds: None,
        sigma0: None,
        population: None,
        restart_population_factor: None,
        max_evals: None,
        cost: None,
        range_scale: None,
        require_goal: false,
        success_scale: None,
        handover_success: None,
        only_after_miss: false,
    }
}

#[test]
fn each_stage_starts_from_the_motion_the_one_before_kept_within_its_own_budget() {
    let task = staged_rear();
    let mut be = CpuBackend::new(2).unwrap();
    // Past the nominal stage's goal, so that every stage runs to its budget.
    let mut seen: Vec<run::Checkpoint> = vec![];
    let done = run::optimize(
        &run_options(&task, tmpdir("stages-straight"), 5, 0),
        &mut be,
        &mut |_, ck| {
            seen.push(ck.clone());
            true
        },
    )
    .unwrap();
    let ck = &done.checkpoint;
    let stages = stage_of_each_row(ck);
    assert_eq!(stages.first(), Some(&0));
    assert_eq!(ck.stage, 2, "{stages:?}");
    // The nominal stage: one rollout per candidate, 12 rollouts (3 generations of 4).
    let nominal: Vec<_> = ck.rows.iter().filter(|r| r.stage == 0).collect();
    assert_eq!(nominal.last().unwrap().rollouts, 12);
    // The second: 3 worlds per candidate, its 24 rollouts (2 generations of 4 x 3).
    let second: Vec<_> = ck.rows.iter().filter(|r| r.stage == 1).collect();
    assert_eq!(second.len(), 2);
    assert_eq!(second.last().unwrap().rollouts, 12 + 24);
    // The last takes what is left of the run's 60.
    let last = ck.rows.last().unwrap();
    assert!(
        last.rollouts >= 60 && last.rollouts < 60 + 12,
        "{}",
        last.rollouts
    );
    assert_eq!(ck.stage_rollouts_before, 36);
    // Each stage starts from the kept motion of the one before, at its own step size.
    let end_of = |s: usize| seen.iter().rev().find(|c| c.stage == s).unwrap();
    let first_of = |s: usize| seen.iter().find(|c| c.stage == s).unwrap();
    for s in 1..=2 {
        let kept = end_of(s - 1).chosen.as_ref().unwrap().params.clone();
        let start = first_of(s).stage_start.clone().unwrap();
        assert_eq!(start, kept, "stage {s}");
    }
    // The nominal stage's kept candidate (one world) does not carry over into the randomised
    // stage; the two randomised stages judge alike, so the second's kept one is the better.
    let second_kept = end_of(1).chosen.clone().unwrap();
    assert!(second_kept.world_costs.len() == 3);
    let kept = ck.chosen.clone().unwrap();
    assert!(kept == second_kept || kept.beats(&second_kept));
    let csv = std::fs::read_to_string(done.dir.join("generations.csv")).unwrap();
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .ends_with(",stage,confirmation_rate")
    );
    assert!(csv.lines().last().unwrap().ends_with(",2,NaN"), "{csv}");
}

#[test]
fn a_nominal_stage_hands_over_at_its_goal_and_a_randomised_one_ends_the_run_at_its_goal() {
    let task = staged_rear();
    let done = run_to_goal(&task, "stages-goal", 5, &mut |_, _| true);
    let ck = &done.checkpoint;
    // The first generation passes the nominal world: the next stage starts at rollout 4; its
    // first generation passes all 3 worlds, which ends the run.
    assert_eq!(ck.rows.len(), 2, "{:?}", ck.rows);
    assert_eq!((ck.rows[0].stage, ck.rows[1].stage), (0, 1));
    assert_eq!(ck.rows[1].rollouts, 4 + 4 * 3);
    assert_eq!(ck.stage, 1);
    let reason = ck.stop_reason.as_deref().unwrap();
    assert!(reason.contains("of 3 worlds after 16 rollouts"), "{reason}");
    assert_eq!(ck.first_success_rollouts, Some(16));
}

#[test]
fn a_stage_of_narrowed_ranges_hands_over_at_its_goal_and_its_kept_candidate_is_not_the_runs() {
    let mut task = staged_rear();
    task.search.stages[1].range_scale = Some(0.5);
    let done = run_to_goal(&task, "stages-narrowed", 5, &mut |_, _| true);
    let ck = &done.checkpoint;
    // Nominal goal at rollout 4, the narrowed worlds' at 16: both hand over; the full worlds'
    // first generation passes all 3 and ends the run, keeping its own candidate.
    let stages = stage_of_each_row(ck);
    assert_eq!(stages, [0, 1, 2], "{:?}", ck.rows);
    assert_eq!(ck.rows[2].rollouts, 4 + 12 + 12);
    assert_eq!(ck.stage, 2);
    assert_eq!(ck.chosen.as_ref().unwrap().generation, 3);
    assert_eq!(ck.first_success_rollouts, Some(28), "the full ranges' goal");
}

#[test]
fn a_run_interrupted_in_any_stage_or_at_a_change_of_stage_resumes_bit_identically() {
    // Every generation: the last of a stage (the checkpoint then in the next), the first of one.
    let straight = assert_resumes_bit_identically(&staged_rear(), "stages-resume", 7, usize::MAX);
    assert!(straight.rows.len() >= 6);
}

#[test]
fn the_flags_of_optimize_on_a_staged_task_and_its_plan_lines() {
    let dir = tmpdir("stages-cli");
    let file = dir.join("staged.toml");
    std::fs::write(&file, staged_rear().to_toml()).unwrap();
    let run = |extra: &[&str], out: &str| {
        stdout_of(
            hyq()
                .args([
                    "optimize",
                    "--backend",
                    "cpu",
                    "--no-progress-bar",
                    "--holdout",
                    "0",
                ])
                .arg("--task")
                .arg(&file)
                .arg("--out")
                .arg(dir.join(out))
                .args(extra),
        );
        let task = run::load_run_task(&dir.join(out)).unwrap();
        let ck = run::load_checkpoint(&dir.join(out)).unwrap();
        (task, ck)
    };
    // --worlds 1: the nominal stage alone, with its own budget.
    let (task, ck) = run(&["--worlds", "1", "--keep-going"], "nominal");
    assert!(task.robust.is_none());
    assert!(task.search.stages.is_empty());
    assert_eq!(task.search.max_evals, 12);
    assert!(ck.rows.iter().all(|r| r.stage == 0));
    // --init-from: the warm start stands for the nominal stage; --sigma0 is the first stage's,
    // --pop every stage's.
    let (task, ck) = run(
        &[
            "--init-from",
            dir.join("nominal").to_str().unwrap(),
            "--sigma0",
            "0.04",
            "--pop",
            "5",
        ],
        "warm",
    );
    assert_eq!(task.search.stages.len(), 2);
    assert_eq!(task.search.stages[0].sigma0, Some(0.04));
    assert_eq!(task.search.stages[1].sigma0, Some(0.02));
    assert_eq!(task.search.population, 5);
    assert!(task.search.stages.iter().all(|s| s.population.is_none()));
    assert_eq!(task.search.max_evals, 48);
    assert_eq!(
        ck.rows[0].rollouts, 15,
        "5 candidates in 3 worlds from the first generation"
    );
    // The plan names the stages.
    let out = hyq()
        .args([
            "optimize",
            "--backend",
            "cpu",
            "--no-progress-bar",
            "--holdout",
            "0",
            "--force",
        ])
        .arg("--task")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("plan"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("stage 1 of 3: the nominal world, sigma0 0.1, population 4, up to 12 rollouts, until the goal"),
        "{stderr}"
    );
    assert!(
        stderr.contains("stage 3 of 3: 3 worlds, sigma0 0.02, population 4, the rest of the run's 60 rollouts (at least 24)"),
        "{stderr}"
    );
}

#[test]
fn optimize_worlds_1_dropped_the_nominal_stage_cost_weights() {
    let mut task = staged_rear();
    let mut weights = toml::Table::new();
    weights.insert("support_flight".into(), toml::Value::Float(0.0));
    task.search.stages[0].cost = Some(weights);
    task.search.stages[0].population = Some(6);
    let nominal_stage = task.stage_task(0, 0);
    assert_eq!(nominal_stage.cost.support_flight, 0.0);
    task.nominal_only();
    assert!(task.search.stages.is_empty());
    assert_eq!(task.cost, nominal_stage.cost);
    assert_eq!(task.search, nominal_stage.search);
}

#[test]
fn a_stage_range_scale_draws_its_worlds_within_the_ranges_shrunk_about_the_nominal_world() {
    let mut task = Task::load("rear").unwrap();
    let first_randomised = first_randomised_stage(&task);
    task.search.stages[first_randomised].range_scale = Some(0.5);
    let stage = task.stage_task(first_randomised, 0);
    let r = stage.robust.as_ref().unwrap();
    // Friction 0.6 to 1.2 about the nominal 0.9; effort 0.9 to 1.0 about its upper end 1.0;
    // delay 0 to 10 steps about 0; stiffness 5e4 to 2e5 N/m about 1e5.
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
    assert!(close(r.friction.unwrap(), [0.75, 1.05]), "{:?}", r.friction);
    assert!(
        close(r.effort_scale.unwrap(), [0.95, 1.0]),
        "{:?}",
        r.effort_scale
    );
    assert!(close(r.trunk_com_offset.unwrap(), [-0.01, 0.01]));
    assert_eq!(r.delay_steps, Some([0, 5]));
    let k = r.contact_stiffness.unwrap();
    assert!(
        (k[0] / 7.5e4 - 1.0).abs() < 1e-3 && (k[1] / 1.5e5 - 1.0).abs() < 1e-3,
        "{k:?}"
    );
    for i in 0..64 {
        let w = r.draw(7, i, &stage.sim, 13, 12);
        assert!((0.75..=1.05).contains(&w.friction), "{}", w.friction);
        assert!(w.delay_steps <= 5);
    }
    // The other stages keep the full ranges, and scale 1 changes nothing.
    assert_eq!(task.stage_task(first_randomised + 1, 0).robust, task.robust);
    task.search.stages[first_randomised].range_scale = Some(1.0);
    assert_eq!(task.stage_task(first_randomised, 0).robust, task.robust);
}

#[test]
fn bad_stages_exit_2_naming_the_stage_and_write_nothing() {
    let dir = tmpdir("stages-bad");
    let base = staged_rear().to_toml();
    for (i, (from, to, says)) in [
        ("worlds = 1", "worlds = 0", "search.stages[0].worlds is 0"),
        (
            "worlds = 1",
            "worlds = 1\nonly_after_miss = true",
            "search.stages[0].only_after_miss is set on the first stage",
        ),
        (
            "max_evals = 12\n",
            "max_evals = 12\nrequire_goal = true\n\n[[search.stages]]\nworlds = 1\n\
             max_evals = 8\nonly_after_miss = true\n",
            "search.stages[1].only_after_miss is set, but search.stages[0].require_goal",
        ),
        (
            "sigma0 = 0.05",
            "sigma0 = -0.05",
            "search.stages[1].sigma0 is -0.05",
        ),
        (
            "sigma0 = 0.05",
            "sigma0 = 0.05\npopulation = 1",
            "search.stages[1].population is 1",
        ),
        (
            "sigma0 = 0.05",
            "sigma0 = 0.05\nrestart_population_factor = 11",
            "search.stages[1].restart_population_factor is 11",
        ),
        (
            "sigma0 = 0.05",
            "sigma0 = 0.05\ncost = { no_such_term = 1.0 }",
            "search.stages[1].cost: unknown field `no_such_term`",
        ),
        (
            "sigma0 = 0.05",
            "sigma0 = 0.05\ncost = { effort = -1.0 }",
            "search.stages[1].cost: cost.effort",
        ),
        (
            "sigma0 = 0.05",
            "sigma0 = 0.05\nrange_scale = 1.5",
            "search.stages[1].range_scale is 1.5",
        ),
        (
            "sigma0 = 0.05",
            "sigma0 = 0.05\nlanes = 3",
            "unknown field `lanes`",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        assert!(base.contains(from), "{from}");
        let file = dir.join(format!("bad{i}.toml"));
        std::fs::write(&file, base.replacen(from, to, 1)).unwrap();
        let out = dir.join(format!("out{i}"));
        let (code, stderr) = optimize_task_file(&file, &out);
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains(says), "{says}: {stderr}");
        assert!(!out.exists(), "{}", out.display());
    }
    // Worlds in a stage of a task without [robust].
    let mut t = staged_rear();
    t.robust = None;
    t.search.stages[1].worlds = Some(3);
    let file = dir.join("no-robust.toml");
    std::fs::write(&file, t.to_toml()).unwrap();
    let (code, stderr) = failure_of(
        hyq()
            .args(["optimize", "--backend", "cpu", "--task"])
            .arg(&file)
            .arg("--out")
            .arg(dir.join("no-robust")),
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("no [robust] ranges"), "{stderr}");
}

/// Regression: a stage whose budget is below one candidate's worlds runs no generation; the
/// change of stage then had no kept candidate of its own to start from (a panic), and the kept
/// motion of the stage before was dropped.
#[test]
fn a_stage_with_a_budget_below_one_candidate_neither_panics_nor_loses_the_kept_motion() {
    let mut task = staged_rear();
    // The second stage gets 2 rollouts (less than its 3 worlds), and so does the last: what is
    // left of the run's budget.
    task.search.stages[1].max_evals = Some(2);
    task.search.max_evals = 12 + 2;
    let done = run_to_end(&task, "stages-tiny", 0);
    let ck = &done.checkpoint;
    assert_eq!(ck.stage, 2);
    assert!(ck.rows.iter().all(|r| r.stage == 0));
    let kept = ck.chosen.as_ref().expect("the nominal stage's kept motion");
    assert_eq!(ck.stage_start.as_ref(), Some(&kept.params));
    assert!(done.dir.join("best.json").is_file());
    assert!(done.report.is_some());
}

#[test]
fn a_stage_that_requires_its_goal_ends_the_run_when_its_budget_ends_without_it() {
    let mut task = staged_rear();
    // A goal no candidate reaches in a 0.3 s policy: the trunk 1.3 m up at T.
    task.success.height_min = Some(1.3);
    task.search.stages[0].require_goal = true;
    let done = run_to_end(&task, "stages-require", 2);
    let ck = &done.checkpoint;
    assert_eq!(ck.stage, 0);
    assert_eq!(ck.rows.len(), 3, "the nominal stage's 12 rollouts, no more");
    let reason = ck.stop_reason.as_deref().unwrap();
    assert!(
        reason.contains("stage 1 of 3 ended after 12 rollouts without its goal"),
        "{reason}"
    );
    // Its motion is still kept and judged in the held-out worlds of the task's ranges.
    assert!(done.dir.join("best.json").is_file());
    assert_eq!(done.robustness.as_ref().map(|r| r.worlds), Some(2));
    // Without the flag the next stages run from it.
    task.search.stages[0].require_goal = false;
    let done = run_to_end(&task, "stages-require-not", 0);
    assert_eq!(done.checkpoint.stage, 2);
}

/// `staged_rear` with a second nominal stage (8 rollouts at sigma0 0.05) that runs only where
/// the first missed its goal (`only_after_miss`): four stages.
fn staged_rear_with_a_mending_stage() -> Task {
    let mut task = staged_rear();
    task.search.stages.insert(
        1,
        StageSpec {
            worlds: Some(1),
            sigma0: Some(0.05),
            max_evals: Some(8),
            only_after_miss: true,
            ..stage()
        },
    );
    task.search.max_evals += 8;
    task
}

#[test]
fn a_stage_only_after_a_miss_is_passed_over_at_the_goal_of_the_stage_before() {
    let task = staged_rear_with_a_mending_stage();
    assert_eq!(task.stage_after_goal(0), Some(2));
    assert_eq!(task.stage_after_goal(1), Some(2));
    assert_eq!(task.stage_after_goal(3), None);
    // At the nominal goal the checkpoint moves on to the randomised stage, from its motion.
    let mut at_goal = None;
    let done = run_to_goal(&task, "stages-mend-passed", 5, &mut |row, ck| {
        if row.stage == 0 {
            at_goal = Some(ck.clone());
        }
        true
    });
    let at_goal = at_goal.unwrap();
    assert_eq!(at_goal.stage, 2);
    assert_eq!(
        at_goal.stage_start.as_ref(),
        Some(&at_goal.chosen.as_ref().unwrap().params)
    );
    let ck = &done.checkpoint;
    // The nominal goal in the first generation goes straight to the randomised worlds, whose
    // first generation (3 worlds) ends the run.
    let stages = stage_of_each_row(ck);
    assert_eq!(stages, [0, 2], "{:?}", ck.rows);
    assert_eq!(ck.rows[1].rollouts, 4 + 4 * 3);
    let reason = ck.stop_reason.as_deref().unwrap();
    assert!(reason.contains("of 3 worlds after 16 rollouts"), "{reason}");
}

#[test]
fn a_stage_only_after_a_miss_runs_where_the_stage_before_ended_at_its_budget() {
    let mut task = staged_rear_with_a_mending_stage();
    // A goal no candidate reaches in a 0.3 s policy: the trunk 1.3 m up at T.
    task.success.height_min = Some(1.3);
    let done = run_to_end(&task, "stages-mend-runs", 0);
    let ck = &done.checkpoint;
    let rollouts_of = |s: usize| {
        ck.rows
            .iter()
            .filter(|r| r.stage == s)
            .map(|r| r.rollouts)
            .collect::<Vec<_>>()
    };
    assert_eq!(rollouts_of(0), [4, 8, 12]);
    // The mending stage's own 8 rollouts, one world each, then the randomised stages.
    assert_eq!(rollouts_of(1), [16, 20]);
    assert_eq!(rollouts_of(2).first(), Some(&(20 + 12)));
    assert_eq!(ck.stage, 3);
}

#[test]
fn keep_going_past_a_goal_ran_the_stage_that_only_mends_a_miss() {
    // The bug: with `--keep-going` (no stop at the goal) the nominal stage that reached its goal
    // in its first generation searched on to its budget and then handed over to the mending
    // stage, as after a miss.
    let task = staged_rear_with_a_mending_stage();
    let done = run_to_end(&task, "stages-mend-keep-going", 0);
    let ck = &done.checkpoint;
    assert!(ck.rows[0].success, "{:?}", ck.rows[0]);
    let stages = stage_of_each_row(ck);
    assert_eq!(stages[..3], [0, 0, 0], "{stages:?}");
    assert!(!stages.contains(&1), "{stages:?}");
    // The randomised stage starts after the nominal stage's 12 rollouts, with 3 worlds each.
    assert_eq!((ck.rows[3].stage, ck.rows[3].rollouts), (2, 12 + 12));
    assert_eq!(ck.stage, 3);
}

#[test]
fn a_run_interrupted_at_a_goal_that_passes_over_a_stage_resumes_bit_identically() {
    // Interrupted at the nominal goal, the checkpoint already in the stage after the passed-over
    // one: the resumed run goes on there, as the run straight through did.
    let task = staged_rear_with_a_mending_stage();
    let mut opts = run_options(&task, tmpdir("stages-mend-resume-straight"), 5, 0);
    opts.stop_on_success = true;
    let mut be = CpuBackend::new(2).unwrap();
    let straight = run::optimize(&opts, &mut be, &mut |_, _| true).unwrap();
    for stop_after in 1..straight.checkpoint.rows.len().max(2) {
        opts.out = tmpdir(&format!("stages-mend-resume-{stop_after}"));
        run::optimize(&opts, &mut be, &mut |row, _| row.generation < stop_after).unwrap();
        let mut be1 = CpuBackend::new(1).unwrap();
        let done = run::resume(&opts.out, &mut be1, &mut |_, _| true).unwrap();
        assert_eq!(done.checkpoint.stage, 2, "stopped after {stop_after}");
        assert_same_checkpoint(&straight.checkpoint, &done.checkpoint);
    }
}

#[test]
fn the_rears_second_nominal_stage_runs_only_after_a_miss_and_worlds_1_ends_at_the_first_goal() {
    let task = Task::load("rear").unwrap();
    assert!(task.search.stages[1].only_after_miss);
    // At its goal the first stage hands over to the narrowed worlds, judged in their ranges.
    assert_eq!(task.stage_after_goal(0), Some(2));
    assert_eq!(task.search.stages[2].range_scale, Some(0.5));
    let narrowed = task.stage_task(2, 0).robust.unwrap();
    assert_eq!(task.next_stage_ranges(0), Some(narrowed));
    assert!(task.stage_lines()[1].ends_with(", only where the stage before missed its goal"));
    // `--worlds 1`: both nominal stages, the run's end at the first one's goal.
    let mut nominal = task.clone();
    nominal.nominal_only();
    assert_eq!(nominal.search.stages.len(), 2);
    assert_eq!(nominal.stage_after_goal(0), None);
    nominal.validate().unwrap();
    // A warm start drops the first and leaves the second, which then runs: none is before it.
    nominal.skip_nominal_stages();
    assert_eq!(nominal.search.stages.len(), 1);
    assert!(!nominal.search.stages[0].only_after_miss);
    nominal.validate().unwrap();
}

/// The run of `task` (seed 5, `holdout` held-out worlds) from start to end, uninterrupted.
fn run_to_end(task: &Task, name: &str, holdout: usize) -> run::RunOutcome {
    let mut be = CpuBackend::new(2).unwrap();
    run::optimize(
        &run_options(task, tmpdir(name), 5, holdout),
        &mut be,
        &mut |_, _| true,
    )
    .unwrap()
}

/// The staged recover-side of BENCHMARKS.md ("Recover in stages"), shipped as an example task
/// file, loads and is the built-in recover-side but for the built-in recover's stages, budget and
/// `still_peak`.
#[test]
fn the_staged_recover_side_example_is_the_builtin_recover_side_with_recovers_stages() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/tasks/recover-side-staged.toml"
    );
    let file = Task::load(path).unwrap();
    let recover = Task::load("recover").unwrap();
    assert_eq!(file.search.stages, recover.search.stages);
    assert_eq!(file.search.max_evals, recover.search.max_evals);
    assert_eq!(file.cost.still_peak, recover.cost.still_peak);
    assert_eq!(
        file.search.restart_in_start_map,
        recover.search.restart_in_start_map
    );
    let mut builtin = Task::load("recover-side").unwrap();
    assert!(builtin.search.stages.is_empty());
    builtin.name = file.name.clone();
    builtin.cost.still_peak = file.cost.still_peak;
    builtin.search.stages = file.search.stages.clone();
    builtin.search.max_evals = file.search.max_evals;
    builtin.search.restart_in_start_map = recover.search.restart_in_start_map;
    builtin.base_dir = file.base_dir.clone();
    assert_eq!(builtin, file);
}

/// The rear with margins in its randomised stages of BENCHMARKS.md ("Margins on the checks at
/// T ..."), shipped as an example task file, loads and is the built-in rear but for those stages'
/// cost tables.
#[test]
fn the_rear_margins_example_is_the_builtin_rear_with_margins_in_its_randomised_stages() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/tasks/rear-margins.toml"
    );
    let mut file = Task::load(path).unwrap();
    let builtin = Task::load("rear").unwrap();
    assert_eq!(file.search.stages.len(), builtin.search.stages.len());
    for stage in file.search.stages.iter_mut().filter(|s| !s.nominal()) {
        let cost = stage
            .cost
            .take()
            .expect("every randomised stage has its margins");
        for key in ["still_margin", "pose_margin", "force_margin", "stance"] {
            assert!(cost.contains_key(key), "{key} in {cost:?}");
        }
    }
    assert_eq!(file.search.stages, builtin.search.stages);
    file.name = builtin.name.clone();
    file.base_dir = builtin.base_dir.clone();
    assert_eq!(file, builtin);
}
