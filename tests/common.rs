//! Helpers shared by the test modules.

use std::path::PathBuf;

/// `../shared` beside the repository (CI lays it there).
pub fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared")
}

pub fn reference_urdf() -> PathBuf {
    shared_dir().join("reference/hyq2max/hyq2max.urdf")
}

pub fn oracle(name: &str) -> serde_json::Value {
    let path = shared_dir().join("oracles").join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read oracle {}: {e}", path.display()));
    serde_json::from_str(&text).expect("oracle is valid JSON")
}

pub fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().expect("array");
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

/// Relative error `|a - b| / |b|` of two vectors.
pub fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den.max(1e-300)).sqrt()
}

/// Other robots' URDFs fetched by `scripts/fetch-example-robots.sh` (the original HyQ, Solo12,
/// ANYmal). In CI (`HYQ_GPU_REQUIRE_ROBOTS=1`) their absence is a failure; elsewhere the tests that
/// use them say so and carry on with the HyQ2Max models.
pub fn example_robots() -> Vec<PathBuf> {
    let dir = std::env::var_os("HYQ_GPU_ROBOTS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/example-robots"));
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    if v.is_empty() {
        if std::env::var("HYQ_GPU_REQUIRE_ROBOTS").is_ok_and(|v| v == "1") {
            panic!(
                "no example robots in {}; run scripts/fetch-example-robots.sh",
                dir.display()
            );
        }
        eprintln!(
            "note: no example robots in {} (run scripts/fetch-example-robots.sh); testing HyQ2Max only",
            dir.display()
        );
    }
    v
}

/// The `hyq-gpu` binary of this build.
pub fn hyq() -> assert_cmd::Command {
    assert_cmd::Command::new(assert_cmd::cargo::cargo_bin!("hyq-gpu"))
}

/// A fresh, empty temporary folder for one test (names are unique across test modules).
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hyq-gpu-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the command, requires success (showing its stderr otherwise) and returns its stdout.
pub fn stdout_of(cmd: &mut assert_cmd::Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs the command, which must fail; returns its exit code and stderr.
pub fn failure_of(cmd: &mut assert_cmd::Command) -> (i32, String) {
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// `hyq-gpu optimize` for a few generations (population 4, 8 rollouts, plain progress lines);
/// the caller adds the task, the run directory and any other flag.
pub fn brief_optimize() -> assert_cmd::Command {
    let mut cmd = hyq();
    cmd.args([
        "optimize",
        "--pop",
        "4",
        "--max-evals",
        "8",
        "--no-progress-bar",
    ]);
    cmd
}

/// Options of a run of `task` that goes on after success (the budget ends it).
pub fn run_options(
    task: &hyq_gpu::task::Task,
    out: std::path::PathBuf,
    seed: u64,
    holdout: usize,
) -> hyq_gpu::run::OptimizeOptions {
    hyq_gpu::run::OptimizeOptions {
        task: task.clone(),
        out,
        seed,
        force: true,
        stop_on_success: false,
        active_cma: true,
        holdout,
        initial_params: None,
    }
}

/// `optimize --task FILE --out OUT` on the CPU, expected to fail: its exit code and stderr.
pub fn optimize_task_file(file: &std::path::Path, out: &std::path::Path) -> (i32, String) {
    failure_of(
        hyq()
            .args(["optimize", "--backend", "cpu", "--task"])
            .arg(file)
            .arg("--out")
            .arg(out),
    )
}

/// `task` written to `dir` and optimised: refused with exit code 2 naming `field`, and no run
/// directory written.
pub fn assert_refused_naming(task: &hyq_gpu::task::Task, field: &str, dir: &std::path::Path) {
    let file = dir.join("task.toml");
    std::fs::write(&file, task.to_toml()).unwrap();
    let out = dir.join("run");
    let (code, err) = optimize_task_file(&file, &out);
    assert_eq!(code, 2, "{field}: {err}");
    assert!(err.contains(field), "{field}: {err}");
    assert!(!out.exists(), "{field}: a run directory was written");
}

/// A resumed run's checkpoint equals the straight run's, wall times aside.
pub fn assert_same_checkpoint(
    straight: &hyq_gpu::run::Checkpoint,
    resumed: &hyq_gpu::run::Checkpoint,
) {
    let mut expected = straight.clone();
    expected.wall_seconds = resumed.wall_seconds;
    for (a, b) in expected.rows.iter_mut().zip(&resumed.rows) {
        a.wall_seconds = b.wall_seconds;
    }
    expected.first_success_seconds = resumed.first_success_seconds;
    assert_eq!(*resumed, expected);
}

/// The `params` of a run's motion kept as a fixture (tests/fixtures/NAME.json).
pub fn fixture_params(name: &str) -> Vec<f64> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(format!("{name}.json"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["params"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Whether the check called `name` of a success report passes (a missing check panics).
pub fn passes(r: &hyq_gpu::task::success::SuccessReport, name: &str) -> bool {
    r.checks
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no check '{name}' in {r}"))
        .pass
}

/// A run of `task` at `seed` interrupted after each of its first `at_most` generations (all but
/// the last where it has fewer) and resumed on another thread count ends as the straight run
/// does; returns the straight run's checkpoint.
pub fn assert_resumes_bit_identically(
    task: &hyq_gpu::task::Task,
    name: &str,
    seed: u64,
    at_most: usize,
) -> hyq_gpu::run::Checkpoint {
    use hyq_gpu::backend::CpuBackend;
    let opts = |out| run_options(task, out, seed, 0);
    let mut be = CpuBackend::new(2).unwrap();
    let straight = hyq_gpu::run::optimize(
        &opts(tmpdir(&format!("{name}-straight"))),
        &mut be,
        &mut |_, _| true,
    )
    .unwrap();
    let generations = straight.checkpoint.rows.len();
    for stop_after in 1..generations.min(at_most.saturating_add(1)) {
        let dir = tmpdir(&format!("{name}-{stop_after}"));
        hyq_gpu::run::optimize(&opts(dir.clone()), &mut be, &mut |row, _| {
            row.generation < stop_after
        })
        .unwrap();
        let mut be1 = CpuBackend::new(1).unwrap();
        let done = hyq_gpu::run::resume(&dir, &mut be1, &mut |_, _| true).unwrap();
        assert_same_checkpoint(&straight.checkpoint, &done.checkpoint);
    }
    straight.checkpoint
}

/// A run of `task` at `seed` that stops at its goal (`stop_on_success`), on two CPU threads;
/// `on_generation` sees every generation.
pub fn run_to_goal(
    task: &hyq_gpu::task::Task,
    name: &str,
    seed: u64,
    on_generation: &mut hyq_gpu::run::OnGeneration,
) -> hyq_gpu::run::RunOutcome {
    let mut opts = run_options(task, tmpdir(name), seed, 0);
    opts.stop_on_success = true;
    let mut be = hyq_gpu::backend::CpuBackend::new(2).unwrap();
    hyq_gpu::run::optimize(&opts, &mut be, on_generation).unwrap()
}

/// The built-in rear, cut short (0.2 s settle, 0.3 s policy), with `robust` as its `[robust]`.
pub fn short_rear(robust: Option<hyq_gpu::task::robust::RobustSpec>) -> hyq_gpu::task::Task {
    let mut t = hyq_gpu::task::Task::load("rear").unwrap();
    t.scenario.phases[0].duration = 0.2;
    t.policy.horizon = 0.3;
    t.robust = robust;
    // One stage: these tests are of the search within it (tests/stages.rs has the stages).
    t.search.stages.clear();
    t
}

/// `task` judged on nothing but staying finite and within the joint limits: the success checks at
/// their defaults, and with them the body's cost, which counts from `success.max_body_force`.
pub fn clear_success_checks(task: &mut hyq_gpu::task::Task) {
    task.success = hyq_gpu::task::SuccessSpec::default();
    task.cost.body_force_peak = 0.0;
}

/// The index of `task`'s first stage that randomises its worlds (after the nominal ones).
pub fn first_randomised_stage(task: &hyq_gpu::task::Task) -> usize {
    task.search
        .stages
        .iter()
        .position(|s| !s.nominal())
        .expect("a randomised stage")
}

/// The initial pose with every joint policy's targets moved by `amplitude`, alternately up and
/// down (a kernel-by-kernel spread averages out over the kernels' width).
pub fn offset_candidate(p: &hyq_gpu::task::problem::Problem, amplitude: f64) -> Vec<f64> {
    let m = p.system.policy.kernels;
    p.initial_params()
        .iter()
        .enumerate()
        .map(|(i, x)| {
            x + if (i / m).is_multiple_of(2) {
                amplitude
            } else {
                -amplitude
            }
        })
        .collect()
}

/// `backend`'s batches evaluated together (`evaluate_batches`) against each batch alone
/// (`evaluate_worlds`): the rollouts each batch has (`sizes`), and every cost and final state
/// bit for bit.
pub fn assert_batches_equal_alone(
    backend: &mut dyn hyq_gpu::backend::Backend,
    batches: &[hyq_gpu::backend::WorldBatch],
    sizes: &[usize],
) {
    let together = backend.evaluate_batches(batches).unwrap();
    assert_eq!(together.iter().map(Vec::len).collect::<Vec<_>>(), sizes);
    for (i, (b, t)) in batches.iter().zip(&together).enumerate() {
        let single = backend
            .evaluate_worlds(b.problem, b.worlds, b.candidates)
            .unwrap();
        assert_eq!(single.len(), t.len(), "batch {i}");
        for (r, ((s, sf), (x, xf))) in single.iter().zip(t).enumerate() {
            assert_eq!(s.cost.to_bits(), x.cost.to_bits(), "batch {i} rollout {r}");
            assert_eq!(sf, xf, "batch {i} rollout {r}");
        }
    }
}
