//! Several runs evaluated together (`run::many`, `optimize --seeds`): each is the run it would
//! be alone, checkpoint for checkpoint, however the others end; they stop, resume and fail apart.

use hyq_gpu::backend::{CpuBackend, WorldBatch};
use hyq_gpu::run::many::{RunStart, run_together};
use hyq_gpu::run::{self, OptimizeOptions, load_best};
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;

use crate::common::{
    assert_batches_equal_alone, assert_same_checkpoint, brief_optimize, hyq, run_options,
    short_rear, tmpdir,
};

/// The short rear in three randomised worlds per candidate with validation worlds, population 4.
fn robust_rear(max_evals: usize) -> Task {
    let mut r = Task::load("rear").unwrap().robust.unwrap();
    r.scenarios = 3;
    let mut task = short_rear(Some(r));
    task.search.population = 4;
    task.search.max_evals = max_evals;
    task.search.validation_worlds = 4;
    task
}

fn alone(opts: &OptimizeOptions) -> run::RunOutcome {
    let mut be = CpuBackend::new(2).unwrap();
    run::optimize(opts, &mut be, &mut |_, _| true).unwrap()
}

/// What a finished run wrote that must not depend on the company it kept.
fn assert_same_run(a: &run::RunOutcome, b: &run::RunOutcome) {
    assert_same_checkpoint(&a.checkpoint, &b.checkpoint);
    let (x, y) = (load_best(&a.dir).unwrap(), load_best(&b.dir).unwrap());
    assert_eq!(x.params, y.params);
    assert_eq!(x.cost.to_bits(), y.cost.to_bits());
    let trajectory =
        |o: &run::RunOutcome| std::fs::read(o.dir.join("best_trajectory.csv")).unwrap();
    assert_eq!(trajectory(a), trajectory(b));
    assert_eq!(
        a.robustness.as_ref().map(|r| r.success_rate.to_bits()),
        b.robustness.as_ref().map(|r| r.success_rate.to_bits())
    );
}

#[test]
fn runs_evaluated_together_equal_the_same_runs_one_at_a_time() {
    // Three seeds of one robust task, one of them with a smaller budget (it ends first and the
    // others go on), and a run of another problem (a nominal rear: other worlds, other batches).
    let task = robust_rear(90);
    let mut short = task.clone();
    short.search.max_evals = 40;
    let mut nominal = short_rear(None);
    nominal.search.population = 5;
    nominal.search.max_evals = 50;
    let opts = [
        run_options(&task, tmpdir("together-a"), 1, 12),
        run_options(&short, tmpdir("together-b"), 2, 12),
        run_options(&task, tmpdir("together-c"), 3, 12),
        run_options(&nominal, tmpdir("together-d"), 4, 0),
    ];
    let starts: Vec<RunStart> = opts
        .iter()
        .map(|o| RunStart::New(Box::new(o.clone())))
        .collect();
    let mut be = CpuBackend::new(2).unwrap();
    let together: Vec<run::RunOutcome> = run_together(&starts, &mut be, &|_, _, _| true)
        .into_iter()
        .map(Result::unwrap)
        .collect();
    for (o, t) in opts.iter().zip(&together) {
        let mut single = o.clone();
        single.out = tmpdir(&format!(
            "{}-alone",
            o.out.file_name().unwrap().to_string_lossy()
        ));
        assert_same_run(&alone(&single), t);
    }
    assert!(together[0].robustness.is_some());
    assert!(together[1].checkpoint.rows.len() < together[0].checkpoint.rows.len());
}

#[test]
fn a_run_interrupted_among_others_resumes_with_new_company_to_its_straight_result() {
    let task = robust_rear(60);
    let opts: Vec<OptimizeOptions> = (0..3)
        .map(|i| run_options(&task, tmpdir(&format!("together-stop-{i}")), 10 + i, 0))
        .collect();
    let starts: Vec<RunStart> = opts
        .iter()
        .map(|o| RunStart::New(Box::new(o.clone())))
        .collect();
    let mut be = CpuBackend::new(2).unwrap();
    // Run 1 stops after its third generation, the others go on to their budgets.
    let first = run_together(&starts, &mut be, &|i, row, _| i != 1 || row.generation < 3);
    let stopped = first[1].as_ref().unwrap();
    assert!(stopped.checkpoint.stop_reason.is_none());
    assert_eq!(stopped.checkpoint.rows.len(), 3);
    // Resumed beside a new run of another seed, on one thread.
    let other = run_options(&task, tmpdir("together-stop-new"), 20, 0);
    let again = [
        RunStart::Resume(opts[1].out.clone()),
        RunStart::New(Box::new(other)),
    ];
    let mut be1 = CpuBackend::new(1).unwrap();
    let resumed = run_together(&again, &mut be1, &|_, _, _| true);
    let mut single = opts[1].clone();
    single.out = tmpdir("together-stop-alone");
    assert_same_run(&alone(&single), resumed[0].as_ref().unwrap());
}

#[test]
fn a_failing_run_fails_alone_and_the_others_finish() {
    let task = robust_rear(30);
    let ok = run_options(&task, tmpdir("together-fail-ok"), 1, 0);
    // A directory holding something else than a run: refused before the first generation.
    let foreign = tmpdir("together-fail-foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let mut bad = run_options(&task, foreign.clone(), 2, 0);
    bad.force = false;
    let starts = [
        RunStart::New(Box::new(ok.clone())),
        RunStart::New(Box::new(bad)),
    ];
    let mut be = CpuBackend::new(2).unwrap();
    let out = run_together(&starts, &mut be, &|_, _, _| true);
    assert!(
        matches!(out[1], Err(run::RunError::Exists(_))),
        "{:?}",
        out[1].as_ref().err()
    );
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "mine"
    );
    let mut single = ok;
    single.out = tmpdir("together-fail-alone");
    assert_same_run(&alone(&single), out[0].as_ref().unwrap());
}

/// The CPU backend's batches (one parallel pass over all of them) against each batch alone,
/// bit for bit, with batches of two problems and sizes that split lane groups unevenly.
#[test]
fn cpu_batches_evaluated_together_equal_each_batch_alone() {
    let rear = Problem::new(&robust_rear(10)).unwrap();
    let nominal = Problem::new(&short_rear(None)).unwrap();
    let robust = rear.task.robust.clone().unwrap();
    let lanes = CpuBackend::new(1).unwrap().lanes();
    let w1 = run::generation_worlds(&rear, &robust, 1, 0, lanes).unwrap();
    let w2 = run::generation_worlds(&rear, &robust, 2, 5, lanes).unwrap();
    let own = vec![nominal.system.clone()];
    let c1 = rear.spread_candidates(3, 0.1);
    let c2 = rear.spread_candidates(5, 0.2);
    let c3 = nominal.spread_candidates(7, 0.1);
    let batches = [
        WorldBatch {
            problem: &rear,
            worlds: &w1,
            candidates: &c1,
        },
        WorldBatch {
            problem: &nominal,
            worlds: &own,
            candidates: &c3,
        },
        WorldBatch {
            problem: &rear,
            worlds: &w2,
            candidates: &c2,
        },
    ];
    let mut be = CpuBackend::new(2).unwrap();
    assert_batches_equal_alone(&mut be, &batches, &[9, 7, 15]);
}

#[test]
fn optimize_seeds_writes_one_run_per_seed_equal_to_the_single_seed_runs() {
    let dir = tmpdir("cli-seeds");
    let run = |args: &[&str]| {
        brief_optimize()
            .args(["--task", "rear", "--backend", "cpu", "--threads", "2"])
            .args(args)
            .assert()
            .success()
    };
    let out = run(&["--seeds", "2,5", "--out", dir.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).to_string();
    assert!(stdout.contains("2 runs together in"), "{stdout}");
    assert!(
        stdout.contains("seed 2") && stdout.contains("seed 5"),
        "{stdout}"
    );
    for seed in [2, 5] {
        let single = tmpdir(&format!("cli-seed-{seed}"));
        run(&[
            "--seed",
            &seed.to_string(),
            "--out",
            single.to_str().unwrap(),
        ]);
        let a = load_best(&dir.join(format!("seed{seed}"))).unwrap();
        let b = load_best(&single).unwrap();
        assert_eq!(a.params, b.params, "seed {seed}");
    }
    // An existing run directory is refused before any run starts: exit 2, nothing written.
    let (code, err) = crate::common::failure_of(
        brief_optimize()
            .args([
                "--task",
                "rear",
                "--backend",
                "cpu",
                "--seeds",
                "5,7",
                "--out",
            ])
            .arg(&dir),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("seed5"), "{err}");
    assert!(!dir.join("seed7").exists());
    // A run named twice is refused.
    let (code, err) = crate::common::failure_of(
        hyq()
            .args(["optimize", "--resume"])
            .arg(dir.join("seed2"))
            .arg(dir.join("seed2")),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("named twice"), "{err}");
    // Finished runs are not resumed, together or alone: exit 2, naming the run.
    let seed2 = dir.join("seed2");
    let out = hyq()
        .args(["optimize", "--resume"])
        .arg(&seed2)
        .arg(dir.join("seed5"))
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(stderr.contains("seed2"), "{stderr}");
}

#[test]
fn bad_seed_lists_exit_2_saying_what_is_wrong() {
    for (list, says) in [
        ("3-1", "backwards"),
        ("1,1", "named twice"),
        ("1-2,2", "named twice"),
        ("x", "not a seed"),
        ("0-1000", "more than 256"),
    ] {
        let out = hyq()
            .args(["optimize", "--task", "rear", "--seeds", list])
            .assert()
            .code(2);
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
        assert!(stderr.contains(says), "--seeds {list}: {stderr}");
    }
    let out = hyq()
        .args(["optimize", "--seeds", "1-2", "--seed", "3"])
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(stderr.contains("cannot be used with"), "{stderr}");
}
