//! Kills at every file operation and at random instants: each leaves a directory that
//! `--resume` completes to exactly the uninterrupted result (issue 10).

use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, ExitStatus, Output, Stdio};

use crate::common::{first_randomised_stage, tmpdir};

fn hyq_gpu() -> Command {
    Command::new(assert_cmd::cargo::cargo_bin!("hyq-gpu"))
}

/// `optimize` with `args` into `dir`, on the CPU, to the end of its budget.
fn optimize_command(dir: &Path, args: &[&str]) -> Command {
    let mut c = hyq_gpu();
    c.arg("optimize")
        .args(args)
        .args([
            "--keep-going",
            "--backend",
            "cpu",
            "--no-progress-bar",
            "--out",
        ])
        .arg(dir);
    c
}

/// `optimize --resume dir`.
fn resume_command(dir: &Path) -> Command {
    let mut c = hyq_gpu();
    c.args(["optimize", "--no-progress-bar", "--resume"])
        .arg(dir);
    c
}

/// `optimize` with `args` into `dir`, aborted at kill point `kill_at` if given.
fn optimize(dir: &Path, args: &[&str], kill_at: Option<usize>) -> ExitStatus {
    let mut c = optimize_command(dir, args);
    c.stdout(Stdio::null()).stderr(Stdio::null());
    if let Some(n) = kill_at {
        c.env(hyq_gpu::durable::KILL_AT_ENV, n.to_string());
    }
    c.status().unwrap()
}

fn resume(dir: &Path) -> Output {
    resume_command(dir).output().unwrap()
}

/// A short run: 4 generations of 4 candidates in the rear's first stage (its nominal world),
/// 2 held-out worlds of its ranges.
const SHORT: [&str; 12] = [
    "--task",
    "rear",
    "--pop",
    "4",
    "--worlds",
    "2",
    "--holdout",
    "2",
    "--max-evals",
    "16",
    "--seed",
    "3",
];

/// What a run directory holds, wall times aside: every file's content (JSON parsed, the
/// `wall_seconds` column of generations.csv dropped) and whether a temporary file is left.
fn run_contents(dir: &Path) -> Vec<(String, String)> {
    let mut out = vec![];
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n != ".lock")
        .collect();
    names.sort();
    for name in names {
        let text = std::fs::read_to_string(dir.join(&name)).unwrap_or_default();
        let text = match name.as_str() {
            "checkpoint.json" => {
                let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
                v["wall_seconds"] = 0.into();
                v["first_success_seconds"] = serde_json::Value::Null;
                for r in v["rows"].as_array_mut().unwrap() {
                    r["wall_seconds"] = 0.into();
                }
                v.to_string()
            }
            "generations.csv" => text
                .lines()
                .map(|l| {
                    let mut f: Vec<&str> = l.split(',').collect();
                    f.remove(7);
                    f.join(",")
                })
                .collect::<Vec<_>>()
                .join("\n"),
            _ => text,
        };
        out.push((name, text));
    }
    out
}

/// Asserts that `dir` holds the same files as `expected`, with the same contents.
fn assert_same_run(dir: &Path, expected: &[(String, String)], what: &str) {
    let got = run_contents(dir);
    let names = |c: &[(String, String)]| c.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&got), names(expected), "{what}");
    for (g, e) in got.iter().zip(expected) {
        assert!(g.1 == e.1, "{what}: {} differs", g.0);
    }
}

/// Kills the run of `args` at each of the kill points `points` (stopping at the first it outlives)
/// and resumes it; returns the first kill point past the run's last.
fn kill_and_resume_at(
    d: &Path,
    args: &[&str],
    expected: &[(String, String)],
    points: impl Iterator<Item = usize>,
) -> usize {
    for n in points {
        let dir = d.join(format!("killed-{n}"));
        if optimize(&dir, args, Some(n)).success() {
            // No kill point left: the run ended before its n-th.
            return n;
        }
        let resumed = resume(&dir);
        if !dir.join("run.json").exists() {
            // Killed before the run existed (at most task.toml written): nothing to resume,
            // and resume says so with exit 2.
            assert_eq!(resumed.status.code(), Some(2), "kill point {n}");
            continue;
        }
        let what = format!(
            "kill point {n}: {}",
            String::from_utf8_lossy(&resumed.stderr)
        );
        assert_same_run(&dir, expected, &what);
        let _ = std::fs::remove_dir_all(&dir);
    }
    panic!("the run outlived none of the kill points tried");
}

/// Issue 10: a kill between any two file operations (before or after each rename) leaves a
/// directory that `--resume` completes to the uninterrupted result: every kill point of a short
/// run, its first checkpoint, both generations and the final results included.
#[test]
fn every_kill_point_of_a_short_run_resumes_to_the_uninterrupted_result() {
    let d = tmpdir("kill-points");
    let straight = d.join("straight");
    assert!(optimize(&straight, &SHORT, None).success());
    let expected = run_contents(&straight);
    let points = kill_and_resume_at(&d, &SHORT, &expected, 0..200);
    // task.toml, run.json, 3 checkpoints of 2 files, best.json, best_trajectory.csv,
    // robustness.json: at least 2 kill points each.
    eprintln!("{points} kill points, each resumed to the uninterrupted result");
    assert!(points >= 2 * 11, "only {points} kill points");
}

/// The rear cut to a few control steps, without validation worlds.
fn few_steps_rear() -> hyq_gpu::task::Task {
    let mut task = hyq_gpu::task::Task::load("rear").unwrap();
    task.scenario.phases[0].duration = 0.005;
    task.policy.horizon = 0.02;
    task.cost.settle_window = 0.005;
    task.search.validation_worlds = 0;
    task.search.confirmation_worlds = 0;
    task
}

/// Every kill point of a run that changes stage: 2 generations of 4 in the nominal world, then
/// 2 of 4 candidates in 2 worlds from the kept motion (the change of stage is written with the
/// last checkpoint of the first stage, or at the start of the second), and the held-out worlds.
#[test]
fn every_kill_point_across_a_change_of_stage_resumes_to_the_uninterrupted_result() {
    let d = tmpdir("kill-points-stages");
    let mut task = few_steps_rear();
    // The first nominal stage and the first randomised one.
    let randomised = task.search.stages[first_randomised_stage(&task)].clone();
    task.search.stages = vec![task.search.stages[0].clone(), randomised];
    task.search.stages[0].max_evals = Some(8);
    task.search.stages[0].population = None;
    // The short rear never reaches its goal: the second stage runs from the first's best.
    task.search.stages[0].require_goal = false;
    let task_file = d.join("staged-rear.toml");
    std::fs::write(&task_file, task.to_toml()).unwrap();
    let task_arg = task_file.to_string_lossy().to_string();
    let args = [
        "--task",
        &task_arg,
        "--pop",
        "4",
        "--worlds",
        "2",
        "--holdout",
        "2",
        "--max-evals",
        "24",
        "--seed",
        "3",
    ];
    let straight = d.join("straight");
    assert!(optimize(&straight, &args, None).success());
    let ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(straight.join("checkpoint.json")).unwrap())
            .unwrap();
    let stages: Vec<u64> = ck["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["stage"].as_u64().unwrap())
        .collect();
    assert_eq!(stages, [0, 0, 1, 1]);
    let expected = run_contents(&straight);
    let points = kill_and_resume_at(&d, &args, &expected, 0..200);
    assert!(points >= 2 * 12, "only {points} kill points");
}

/// Issue 10: the kill points around an IPOP restart (the checkpoints of the last generations of
/// the first CMA-ES run, of the restarted run with twice the population, and the final results).
/// The task is rear cut to a few control steps, so that a stall (30 generations) comes quickly.
#[test]
fn every_kill_point_around_an_ipop_restart_resumes_to_the_uninterrupted_result() {
    let d = tmpdir("kill-points-ipop");
    let mut task = few_steps_rear();
    // A stall: no 1% gain over 30 generations, the least the check looks back.
    task.search.stall_rollouts = 0;
    // IPOP's doubled population (the built-in nominal stage tries again at the same one).
    task.search.stages[0].restart_population_factor = None;
    let task_file = d.join("short-rear.toml");
    std::fs::write(&task_file, task.to_toml()).unwrap();
    let task_arg = task_file.to_string_lossy().to_string();
    // 31 generations of 4 stall (sigma0 1e-9 moves nothing), then 2 of 8 after the restart.
    let args = [
        "--task",
        &task_arg,
        "--pop",
        "4",
        "--sigma0",
        "1e-9",
        "--worlds",
        "1",
        "--holdout",
        "2",
        "--max-evals",
        "140",
        "--seed",
        "5",
    ];
    let straight = d.join("straight");
    assert!(optimize(&straight, &args, None).success());
    let ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(straight.join("checkpoint.json")).unwrap())
            .unwrap();
    assert_eq!(ck["restarts"], 1, "the run restarted once: {ck}");
    assert_eq!(ck["population"], 8);
    let expected = run_contents(&straight);
    // 6 kill points before the first generation, 4 per generation (checkpoint.json and
    // generations.csv): from the 29th generation on.
    let first = 6 + 4 * 28;
    let points = kill_and_resume_at(&d, &args, &expected, first..first + 200);
    eprintln!(
        "kill points {first}..{points} of a run with an IPOP restart, each resumed to the uninterrupted result"
    );
    assert!(points >= first + 4 * 4, "only up to {points}");
}

/// Issue 10: `--force` over a finished run builds the new run beside it; a kill at any kill point
/// before the swap leaves the old run exactly as it was, and one after it leaves the new run,
/// which `--resume` completes to the uninterrupted result.
#[test]
fn a_kill_at_any_point_of_force_leaves_the_old_run_or_a_resumable_new_one() {
    let d = tmpdir("kill-points-force");
    let mut old_args = SHORT;
    old_args[11] = "1";
    let straight = d.join("straight");
    assert!(optimize(&straight, &SHORT, None).success());
    let expected = run_contents(&straight);
    let old = d.join("old");
    assert!(optimize(&old, &old_args, None).success());
    let old_contents = run_contents(&old);
    let mut forced = SHORT.to_vec();
    forced.push("--force");
    let (mut kept_old, mut became_new) = (0, 0);
    // task.toml, run.json and the first checkpoint in the staging directory, the swap, and
    // the first generation's files after it.
    for n in 0..16 {
        let dir = d.join(format!("force-{n}"));
        assert!(optimize(&dir, &old_args, None).success());
        assert!(
            !optimize(&dir, &forced, Some(n)).success(),
            "kill point {n}"
        );
        let staging = d.join(format!(".force-{n}.replacing"));
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
        if meta["seed"] == 1 {
            // Killed before the swap: the old run, untouched.
            assert_same_run(&dir, &old_contents, &format!("kill point {n}"));
            kept_old += 1;
        } else {
            let resumed = resume(&dir);
            let what = format!(
                "kill point {n}: {}",
                String::from_utf8_lossy(&resumed.stderr)
            );
            assert_same_run(&dir, &expected, &what);
            assert!(!staging.exists(), "{what}: the old run is still beside it");
            became_new += 1;
        }
    }
    assert!(
        kept_old >= 6 && became_new >= 4,
        "{kept_old} kills kept the old run, {became_new} left the new one"
    );
}

/// Issue 10: 20 kill -9 at random instants of one longer run (pop 8, 2 worlds, a budget of 960
/// rollouts), each followed by `--resume`, end in exactly the files of the run
/// that was never interrupted; so does a double Ctrl-C (exit 130 at once) after them.
#[test]
fn twenty_random_kill_9_of_a_run_resume_to_the_uninterrupted_result() {
    let d = tmpdir("kill9");
    let args = [
        "--task",
        "rear",
        "--pop",
        "8",
        "--worlds",
        "2",
        "--holdout",
        "3",
        "--max-evals",
        "960",
        "--seed",
        "3",
    ];
    let straight = d.join("straight");
    assert!(optimize(&straight, &args, None).success());
    let expected = run_contents(&straight);
    let killed = d.join("killed");
    // Deterministic "random" instants: 20 to 600 ms after each (re)start.
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut delays = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        20 + state % 580
    };
    let mut kills = 0;
    let mut finished = false;
    while kills < 20 {
        let mut c = if kills == 0 {
            optimize_command(&killed, &args)
        } else {
            resume_command(&killed)
        };
        let mut child = c
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delays()));
        child.kill().unwrap();
        let status = child.wait().unwrap();
        if status.signal() == Some(libc::SIGKILL) {
            kills += 1;
        } else {
            assert!(status.success(), "kill {kills}: {status}");
            finished = true;
            break;
        }
    }
    if !finished {
        // And a double Ctrl-C: the second exits at once (130), without finishing the generation,
        // and leaves the directory resumable too.
        let mut child = resume_command(&killed)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Its handlers are installed right after it says where it resumes.
        let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        while !line.starts_with("resuming") {
            line.clear();
            assert!(std::io::BufRead::read_line(&mut stderr, &mut line).unwrap() > 0);
        }
        std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
        std::thread::sleep(std::time::Duration::from_millis(150));
        let pid = child.id() as libc::pid_t;
        // SAFETY: kill(2) on the pid of a child this test spawned and has not waited for.
        unsafe {
            libc::kill(pid, libc::SIGINT);
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
        let second = std::time::Instant::now();
        unsafe {
            libc::kill(pid, libc::SIGINT);
        }
        let status = child.wait().unwrap();
        eprintln!("double Ctrl-C: {status}");
        if status.code() != Some(0) {
            assert_eq!(status.code(), Some(130), "{status}");
            assert!(
                second.elapsed().as_secs_f64() < 1.0,
                "the second Ctrl-C took {:?} to exit",
                second.elapsed()
            );
            // Interrupted: the directory resumes to the end. (Exit 0: the run finished before
            // the signals landed, near its end on a fast machine, and a finished run refuses
            // `--resume`: nothing is left to resume. CI of 2026-12-25 met that race.)
            let resumed = resume(&killed);
            assert!(
                resumed.status.success(),
                "{}",
                String::from_utf8_lossy(&resumed.stderr)
            );
        }
    }
    assert!(
        kills >= 10,
        "only {kills} kills landed before the run ended"
    );
    eprintln!("{kills} kill -9 at random instants, then resumed to the uninterrupted result");
    assert_same_run(&killed, &expected, &format!("after {kills} kill -9"));
}
