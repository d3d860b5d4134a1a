//! The optimisation pipeline on the CPU backend: determinism, resume, non-finite rollouts.

use hyq_gpu::backend::{Backend, CpuBackend};
use hyq_gpu::run::{self, OptimizeOptions};
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::rollout;

/// The built-in task in its nominal world (the pipeline tests; `tests/robust.rs` has the
/// randomised ones).
fn small_task(name: &str, pop: usize, evals: usize) -> Task {
    let mut t = Task::load(name).unwrap();
    t.robust = None;
    t.search.stages.clear();
    t.search.population = pop;
    t.search.max_evals = evals;
    t
}

/// A fresh run of `task` into `out` that keeps going after success (the pipeline tests' options).
fn options(task: &Task, out: std::path::PathBuf, seed: u64) -> OptimizeOptions {
    crate::common::run_options(task, out, seed, 0)
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hyq-gpu-opt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn cpu_backend_costs_are_bit_identical_with_one_and_two_threads() {
    let task = small_task("rear", 8, 8);
    let problem = Problem::new(&task).unwrap();
    let x0 = problem.initial_params();
    let cma = hyq_gpu::cmaes::Cma::new(&x0, 0.1, 12, true, 5);
    let candidates = cma.ask();
    let one = CpuBackend::new(1)
        .unwrap()
        .evaluate(&problem, &candidates)
        .unwrap();
    let two = CpuBackend::new(2)
        .unwrap()
        .evaluate(&problem, &candidates)
        .unwrap();
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.cost.to_bits(), b.cost.to_bits());
        assert_eq!(a, b);
    }
    assert!(one.iter().all(|r| r.cost.is_finite()));
}

#[test]
fn a_non_finite_rollout_gets_an_infinite_cost_and_is_counted() {
    let task = small_task("rear", 8, 8);
    let problem = Problem::new(&task).unwrap();
    // A violent candidate on a step far too long for the contact stiffness blows up.
    let mut unstable = problem.clone();
    unstable.system.cfg.dt = 0.02;
    let mut violent = problem.initial_params();
    for (i, p) in violent.iter_mut().enumerate() {
        *p += if i % 2 == 0 { 1.5 } else { -1.5 };
    }
    let r = CpuBackend::new(2)
        .unwrap()
        .evaluate(&unstable, &[violent])
        .unwrap();
    assert!(
        r[0].non_finite && r[0].cost == f64::INFINITY,
        "{:?}",
        r[0].cost
    );
    // Issue 11: its report fails every check and shows each as non-finite, never as a number.
    let report = hyq_gpu::task::success::judge(&unstable, &r[0], None);
    assert!(!report.success);
    for c in &report.checks {
        assert!(!c.pass, "{}: {}", c.name, c.value);
        if c.name != "finite" {
            assert_eq!(c.value, "non-finite", "{}", c.name);
        }
    }
    let good = CpuBackend::new(2)
        .unwrap()
        .evaluate(&problem, &[problem.initial_params()])
        .unwrap();
    assert!(!good[0].non_finite && good[0].cost.is_finite());
}

#[test]
fn holding_the_pose_costs_what_the_terms_say() {
    // The initial parameters hold the settled pose: no motion, so the cost is the pitch and
    // height shortfall plus effort; an independent recomputation of the main terms.
    let task = small_task("rear", 8, 8);
    let problem = Problem::new(&task).unwrap();
    let (s, _) = hyq_gpu::task::rollout::rollout(&problem, &problem.initial_params(), None);
    let c = &task.cost;
    let pitch_err = s.final_rpy[1] - (-60f64).to_radians();
    assert!((s.terms.pitch - c.pitch * pitch_err * pitch_err).abs() < 1e-9);
    let dz = 0.9 - s.final_position[2];
    assert!((s.terms.height_below - c.height_below * dz * dz).abs() < 1e-9);
    assert!(
        s.final_position[2] > 0.55 && s.final_position[2] < 0.6,
        "standing height"
    );
    // All four feet touch, two of them are not goal feet.
    assert_eq!(s.terms.other_contacts, 2.0 * c.other_contacts);
    assert!(s.cost > 2000.0);
}

#[test]
fn an_interrupted_and_resumed_run_ends_with_bit_identical_parameters() {
    let task = small_task("rear", 8, 160);
    let opts = |out| options(&task, out, 9);
    let mut be = CpuBackend::new(2).unwrap();
    let straight = run::optimize(&opts(tmp("straight")), &mut be, &mut |_, _| true).unwrap();
    // Interrupt after 7 generations, then resume (twice, to cross a second checkpoint).
    let dir = tmp("resumed");
    let first = run::optimize(&opts(dir.clone()), &mut be, &mut |row, _| {
        row.generation < 7
    })
    .unwrap();
    assert!(first.checkpoint.stop_reason.is_none());
    let mut be1 = CpuBackend::new(1).unwrap();
    let second = run::resume(&dir, &mut be1, &mut |row, _| row.generation < 13).unwrap();
    assert!(second.checkpoint.stop_reason.is_none());
    let done = run::resume(&dir, &mut be, &mut |_, _| true).unwrap();
    assert_eq!(done.checkpoint.cma, straight.checkpoint.cma);
    let a = run::load_best(&straight.dir).unwrap();
    let b = run::load_best(&dir).unwrap();
    assert_eq!(a.params, b.params);
    assert_eq!(a.cost.to_bits(), b.cost.to_bits());
    // The generation log has every generation once.
    let rows = std::fs::read_to_string(dir.join("generations.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 1 + 20);
    // A finished run is not resumed.
    assert!(run::resume(&dir, &mut be, &mut |_, _| true).is_err());
}

#[test]
fn a_resumed_run_crosses_restarts_identically() {
    resumed_run_crosses_restarts_identically("rear", 120, 3, 1e-13, false);
}

#[test]
fn a_resumed_run_crosses_from_the_start_map_to_the_full_map_identically() {
    // recover's first run searches the shared policies (96), its restarts all 192: interrupted
    // inside the first run, and right after the switch (the checkpoint holds the 192-dim state).
    resumed_run_crosses_restarts_identically("recover", 16, 2, 0.1, false);
    resumed_run_crosses_restarts_identically("recover", 60, 1, 1e-13, false);
}

#[test]
fn restarts_in_the_start_map_stay_in_it_and_resume_identically() {
    // search.restart_in_start_map: every restart searches the 96 shared policies again.
    resumed_run_crosses_restarts_identically("recover", 60, 2, 1e-13, true);
}

#[test]
fn restarts_at_the_same_population_keep_it_and_start_afresh() {
    // sigma0 below tolx: every CMA-ES run stops at once and restarts.
    let mut task = small_task("rear", 4, 24);
    task.search.sigma0 = 1e-13;
    task.search.restart_population_factor = 1;
    let mut be = CpuBackend::new(2).unwrap();
    let done = run::optimize(
        &options(&task, tmp("restarts-same"), 4),
        &mut be,
        &mut |_, _| true,
    )
    .unwrap();
    let rows = &done.checkpoint.rows;
    assert_eq!(rows.len(), 6, "24 rollouts in generations of 4");
    assert!(rows.iter().all(|r| r.population == 4));
    // Each CMA-ES run stops before its first generation (tolx) and is restarted: every
    // generation is the first of a new run.
    assert_eq!(
        rows.iter().map(|r| r.restart).collect::<Vec<_>>(),
        (1..=6).collect::<Vec<_>>()
    );
    // A factor outside 1 to 10 is refused naming the field.
    let mut text = task.to_toml();
    text = text.replace(
        "restart_population_factor = 1",
        "restart_population_factor = 0",
    );
    let err = Task::from_toml(&text, "restarts.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("search.restart_population_factor is 0"),
        "{err}"
    );
}

/// Interrupted after generation `stop_after`, resumed, the run ends exactly as an uninterrupted one.
/// With `sigma0` below tolx every CMA-ES run stops at once: IPOP restarts with populations 4, 8,
/// 16, ... until the budget is spent.
fn resumed_run_crosses_restarts_identically(
    name: &str,
    evals: usize,
    stop_after: usize,
    sigma0: f64,
    restart_in_start_map: bool,
) {
    let mut task = small_task(name, 4, evals);
    task.search.sigma0 = sigma0;
    task.search.restart_in_start_map = restart_in_start_map;
    let opts = |out| options(&task, out, 4);
    let mut be = CpuBackend::new(2).unwrap();
    let straight = run::optimize(
        &opts(tmp(&format!("restarts-straight-{name}-{stop_after}"))),
        &mut be,
        &mut |_, _| true,
    )
    .unwrap();
    assert!(
        sigma0 > 1e-3 || straight.checkpoint.restarts >= 2,
        "{} restarts",
        straight.checkpoint.restarts
    );
    let dir = tmp(&format!("restarts-resumed-{name}-{stop_after}"));
    run::optimize(&opts(dir.clone()), &mut be, &mut |row, _| {
        row.generation < stop_after
    })
    .unwrap();
    let interrupted: run::Checkpoint =
        serde_json::from_str(&std::fs::read_to_string(dir.join("checkpoint.json")).unwrap())
            .unwrap();
    assert_eq!(interrupted.rows.len(), stop_after);
    if name == "recover" {
        let dims = if interrupted.restarts == 0 || restart_in_start_map {
            96
        } else {
            192
        };
        assert_eq!(interrupted.cma.mean.len(), dims);
        assert_eq!(interrupted.restarts == 0, sigma0 > 1e-3);
    }
    let done = run::resume(&dir, &mut be, &mut |_, _| true).unwrap();
    if restart_in_start_map {
        // The last run searched the shared policies too; its candidates are the start's, mirrored.
        let p = Problem::new(&task).unwrap();
        assert_eq!(done.checkpoint.cma.mean.len(), 96);
        assert!(done.checkpoint.restarts >= 2);
        let mirrored = p.expand_start_params(&p.initial_start_params());
        assert_ne!(mirrored, p.initial_params(), "the restarts' start differs");
        let kept = &done.checkpoint.chosen.as_ref().unwrap().params;
        assert!(
            kept.iter()
                .zip(&mirrored)
                .all(|(a, b)| (a - b).abs() < 1e-9)
        );
    }
    assert_eq!(done.checkpoint, {
        let mut c = straight.checkpoint.clone();
        c.wall_seconds = done.checkpoint.wall_seconds;
        for (a, b) in c.rows.iter_mut().zip(&done.checkpoint.rows) {
            a.wall_seconds = b.wall_seconds;
        }
        c.first_success_seconds = done.checkpoint.first_success_seconds;
        c
    });
}

#[test]
fn the_settle_term_over_one_step_equals_the_final_velocity_terms() {
    let mut task = small_task("rear", 8, 8);
    task.cost.settle = 1.0;
    task.cost.settle_window = 0.0;
    task.cost.linear_velocity = 1.0;
    task.cost.angular_velocity = 1.0;
    let problem = Problem::new(&task).unwrap();
    let mut params = problem.initial_params();
    params[20] += 0.3; // some motion
    let (s, _) = hyq_gpu::task::rollout::rollout(&problem, &params, None);
    let want = s.terms.linear_velocity + s.terms.angular_velocity;
    assert!(want > 1e-6);
    assert!(
        (s.terms.settle - want).abs() < 1e-5 * want.max(1.0),
        "{} vs {want}",
        s.terms.settle
    );
}

#[test]
fn a_start_map_searches_mirrored_policies_first_then_every_joint() {
    // recover: every joint its own policy (192), the first run over the mirrored ones (96).
    let task = Task::load("recover").unwrap();
    let p = Problem::new(&task).unwrap();
    assert_eq!(p.nparams(), 192);
    assert_eq!(p.initial_start_params().len(), 96);
    // Expanded, a mirrored vector costs exactly what the same task with the mirrored map says.
    let mut mirrored = task.clone();
    mirrored.policy.map = hyq_gpu::policy::MapKind::MirrorLeftRight;
    mirrored.search.start_map = None;
    let pm = Problem::new(&mirrored).unwrap();
    assert_eq!(pm.nparams(), 96);
    assert_eq!(pm.initial_params(), p.initial_start_params());
    let x: Vec<f64> = pm
        .initial_params()
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.05 * ((i * 37 % 11) as f64 - 5.0) / 5.0)
        .collect();
    let full = p.expand_start_params(&x);
    assert_eq!(
        rollout(&p, &full, None).0.cost,
        rollout(&pm, &x, None).0.cost
    );
    // A run whose CMA-ES stops at once restarts (IPOP) in the full map, unless its restarts
    // search the start map too (as the built-in's).
    assert!(task.search.restart_in_start_map);
    let mut t = small_task("recover", 4, 40);
    t.search.sigma0 = 1e-13;
    t.search.restart_in_start_map = false;
    let opts = options(&t, tmp("start-map"), 2);
    let mut be = CpuBackend::new(2).unwrap();
    let out = run::optimize(&opts, &mut be, &mut |_, _| true).unwrap();
    assert!(out.checkpoint.restarts >= 1);
    assert_eq!(out.checkpoint.cma.mean.len(), 192);
    assert_eq!(out.checkpoint.chosen.unwrap().params.len(), 192);
}

/// A backend that fails its first `fails` evaluations (a kill or a lost device mid-generation),
/// then evaluates on the CPU.
struct FailingBackend {
    fails: usize,
    cpu: CpuBackend,
}

impl Backend for FailingBackend {
    fn name(&self) -> String {
        self.cpu.name()
    }
    fn evaluate_worlds(
        &mut self,
        problem: &Problem,
        worlds: &[hyq_gpu::task::system::System],
        candidates: &[Vec<f64>],
    ) -> Result<
        Vec<(hyq_gpu::task::rollout::RolloutSummary, hyq_gpu::State<f32>)>,
        hyq_gpu::backend::BackendError,
    > {
        if self.fails > 0 {
            self.fails -= 1;
            return Err(hyq_gpu::backend::BackendError::Threads {
                threads: 0,
                message: "killed".into(),
            });
        }
        self.cpu.evaluate_worlds(problem, worlds, candidates)
    }
}

/// Regression: a run stopped during its first generation could never be resumed: the first
/// checkpoint stores `best_cost = inf`, JSON wrote it as `null`, and resume failed with
/// "invalid type: null, expected f64".
#[test]
fn a_run_stopped_in_its_first_generation_resumes_to_the_uninterrupted_result() {
    let task = small_task("rear", 6, 30);
    let opts = |out| options(&task, out, 4);
    let mut cpu = CpuBackend::new(2).unwrap();
    let straight = run::optimize(&opts(tmp("first-straight")), &mut cpu, &mut |_, _| true).unwrap();
    let dir = tmp("first-killed");
    let mut failing = FailingBackend {
        fails: 1,
        cpu: CpuBackend::new(2).unwrap(),
    };
    assert!(run::optimize(&opts(dir.clone()), &mut failing, &mut |_, _| true).is_err());
    let text = std::fs::read_to_string(dir.join("checkpoint.json")).unwrap();
    assert!(
        text.contains("\"best_cost\":\"inf\""),
        "{}",
        &text[..text.len().min(400)]
    );
    let done = run::resume(&dir, &mut cpu, &mut |_, _| true).unwrap();
    assert_eq!(done.checkpoint.cma, straight.checkpoint.cma);
    assert_eq!(
        run::load_best(&dir).unwrap().params,
        run::load_best(&straight.dir).unwrap().params
    );
}

/// Regression: a non-finite cost anywhere in a checkpoint or best.json (a median of blown-up
/// rollouts, a kept candidate that went non-finite) made the file unreadable; they round-trip.
#[test]
fn non_finite_numbers_round_trip_through_checkpoints_and_best_json() {
    let task = small_task("rear", 4, 8);
    let problem = Problem::new(&task).unwrap();
    let mut violent = problem.initial_params();
    for (i, p) in violent.iter_mut().enumerate() {
        *p += if i % 2 == 0 { 3.0 } else { -3.0 };
    }
    let mut unstable = problem.clone();
    unstable.system.cfg.dt = 0.02;
    let summary = CpuBackend::new(1)
        .unwrap()
        .evaluate(&unstable, &[violent])
        .unwrap()[0]
        .clone();
    assert!(summary.non_finite && summary.cost.is_infinite());
    #[derive(serde::Serialize, serde::Deserialize)]
    struct Holder {
        summary: hyq_gpu::task::rollout::RolloutSummary,
    }
    let text = serde_json::to_string(&Holder {
        summary: summary.clone(),
    })
    .unwrap();
    assert!(!text.contains("null"), "{text}");
    let back: Holder = serde_json::from_str(&text).unwrap();
    assert_eq!(back.summary.cost, f64::INFINITY);
    for (a, b) in [
        (back.summary.final_position, summary.final_position),
        (back.summary.final_rpy, summary.final_rpy),
    ] {
        for k in 0..3 {
            assert_eq!(a[k].to_bits(), b[k].to_bits());
        }
    }
}

/// Regression: a kill after the final checkpoint but before best.json was permanent (resume said
/// the run had finished, replay that best.json was missing); resume now writes the results.
#[test]
fn a_finished_run_without_its_results_gets_them_on_resume() {
    let task = small_task("rear", 6, 24);
    let opts = options(&task, tmp("finished-no-best"), 2);
    let mut cpu = CpuBackend::new(2).unwrap();
    let done = run::optimize(&opts, &mut cpu, &mut |_, _| true).unwrap();
    assert!(done.checkpoint.stop_reason.is_some());
    let best = std::fs::read(done.dir.join("best.json")).unwrap();
    let traj = std::fs::read(done.dir.join("best_trajectory.csv")).unwrap();
    std::fs::remove_file(done.dir.join("best.json")).unwrap();
    std::fs::remove_file(done.dir.join("best_trajectory.csv")).unwrap();
    run::resume(&done.dir, &mut cpu, &mut |_, _| true).unwrap();
    assert_eq!(std::fs::read(done.dir.join("best.json")).unwrap(), best);
    assert_eq!(
        std::fs::read(done.dir.join("best_trajectory.csv")).unwrap(),
        traj
    );
    // With its results in place, a finished run is still not run again.
    assert!(run::resume(&done.dir, &mut cpu, &mut |_, _| true).is_err());
}
