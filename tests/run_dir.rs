//! Run directories that survive: one writer at a time, durable writes that leave no temporary
//! file, `--force` that leaves nothing of the old run behind.

use std::time::{Duration, Instant};

use crate::common::{brief_optimize, failure_of, hyq, stdout_of, tmpdir};

/// Regression: two `optimize --force` on one directory interleaved their files, and `--resume`
/// was accepted while the first process still ran.
#[test]
fn a_second_writer_on_a_run_directory_exits_2_naming_the_holder() {
    let d = tmpdir("two-writers");
    let run = d.join("run");
    // The first writer replaces an earlier run (--force swaps its new run in): the lock it holds
    // must be the new directory's.
    stdout_of(brief_optimize().args(["--seed", "9", "--out"]).arg(&run));
    let mut first = std::process::Command::new(assert_cmd::cargo::cargo_bin!("hyq-gpu"))
        .args([
            "optimize",
            "--task",
            "rear",
            "--backend",
            "cpu",
            "--threads",
            "1",
            "--force",
        ])
        .args(["--max-evals", "100000", "--no-progress-bar", "--out"])
        .arg(&run)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = first.id().to_string();
    // Wait for its first generation: its own, once its run is swapped in (seed 1), not the
    // earlier run's (seed 9) that the directory holds until then.
    let start = Instant::now();
    while !(std::fs::read_to_string(run.join("run.json")).is_ok_and(|t| t.contains("\"seed\": 1"))
        && std::fs::read_to_string(run.join("generations.csv"))
            .is_ok_and(|t| t.lines().count() > 1))
    {
        assert!(start.elapsed() < Duration::from_secs(60), "no generation");
        std::thread::sleep(Duration::from_millis(50));
    }
    let (code, err) = failure_of(
        hyq()
            .args(["optimize", "--force", "--max-evals", "8", "--out"])
            .arg(&run),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("in use") && err.contains(&pid), "{err}");
    let (code, err) = failure_of(hyq().args(["optimize", "--resume"]).arg(&run));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(&pid), "{err}");
    // Its files are its own: the refused writers changed nothing.
    let meta = std::fs::read_to_string(run.join("run.json")).unwrap();
    assert!(meta.contains("\"seed\": 1"), "{meta}");
    // A lock left by a killed process is taken over.
    first.kill().unwrap();
    first.wait().unwrap();
    stdout_of(
        hyq()
            .args(["optimize", "--force", "--pop", "4", "--max-evals", "8"])
            .args(["--seed", "5", "--no-progress-bar", "--out"])
            .arg(&run),
    );
    let meta = std::fs::read_to_string(run.join("run.json")).unwrap();
    assert!(meta.contains("\"seed\": 5"), "{meta}");
}

/// Regression: `--force` left the old run's references.csv, replay.csv, view.html and plots/
/// beside the new files; and temporary files had fixed names and could stay behind.
#[test]
fn force_leaves_nothing_of_the_old_run_and_no_temporary_file_stays() {
    let d = tmpdir("force-clean");
    let run = d.join("run");
    let optimize = |seed: &str| {
        stdout_of(
            brief_optimize()
                .args(["--seed", seed, "--force", "--out"])
                .arg(&run),
        )
    };
    optimize("1");
    stdout_of(hyq().arg("replay").arg(&run).args(["--balance", "0.2"]));
    stdout_of(hyq().arg("export").arg(&run));
    stdout_of(hyq().arg("export").arg(&run).args(["--format", "json"]));
    stdout_of(hyq().arg("view").arg(&run));
    stdout_of(hyq().arg("plot").arg(&run));
    for f in [
        "replay.csv",
        "references.csv",
        "references.json",
        "view.html",
        "plots",
    ] {
        assert!(run.join(f).exists(), "{f}");
    }
    optimize("2");
    let mut names: Vec<String> = std::fs::read_dir(&run)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".lock",
            "best.json",
            "best_trajectory.csv",
            "checkpoint.json",
            "generations.csv",
            "robustness.json",
            "run.json",
            "task.toml"
        ],
        "only the new run's files, and no temporary file"
    );
}

/// A write that fails half-way leaves the earlier file as it was and no temporary file.
#[test]
fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary_file() {
    let d = tmpdir("durable");
    let path = d.join("best.json");
    hyq_gpu::durable::write(&path, b"good").unwrap();
    let err = hyq_gpu::durable::write_with(&path, |_, file| {
        std::io::Write::write_all(file, b"half")?;
        Err(std::io::Error::other("disk full"))
    })
    .unwrap_err();
    assert_eq!(err.to_string(), "disk full");
    assert_eq!(std::fs::read(&path).unwrap(), b"good");
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["best.json"]);
}

/// The bug: every result file was readable by its owner alone (tempfile's 0600), so a library
/// written on a cluster could not be read or merged by a collaborator, nor its gallery served.
#[cfg(unix)]
#[test]
fn a_written_file_has_the_permissions_of_any_file_its_user_creates() {
    use std::os::unix::fs::PermissionsExt;
    let d = tmpdir("durable-mode");
    let ours = d.join("best.json");
    hyq_gpu::durable::write(&ours, b"{}").unwrap();
    // A file created the ordinary way: 0666 less the process's umask.
    let plain = d.join("plain.txt");
    std::fs::write(&plain, b"x").unwrap();
    let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(
        mode(&ours),
        mode(&plain),
        "{:o} against {:o}",
        mode(&ours),
        mode(&plain)
    );
}

/// Waits until the run in `dir` has logged more than `rows` generations.
fn wait_for_generations(dir: &std::path::Path, rows: usize) {
    let start = Instant::now();
    while !std::fs::read_to_string(dir.join("generations.csv"))
        .is_ok_and(|t| t.lines().count() > rows + 1)
    {
        assert!(start.elapsed() < Duration::from_secs(60), "no generation");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn signal(child: &std::process::Child, sig: i32) {
    // SAFETY: sending a signal to our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

/// Regression: Ctrl-C and SIGTERM had no handler, and nothing of the best so far was written.
#[test]
fn ctrl_c_and_sigterm_write_the_best_so_far_and_exit_130_and_143() {
    let d = tmpdir("signals");
    let run = d.join("run");
    let spawn = |args: &[&str]| {
        std::process::Command::new(assert_cmd::cargo::cargo_bin!("hyq-gpu"))
            .args(args)
            .arg(&run)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let first = spawn(&[
        "optimize",
        "--backend",
        "cpu",
        "--max-evals",
        "100000",
        "--no-progress-bar",
        "--out",
    ]);
    wait_for_generations(&run, 1);
    signal(&first, libc::SIGINT);
    let out = first.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted by Ctrl-C") && err.contains("--resume"),
        "{err}"
    );
    let best = hyq_gpu::run::load_best(&run).unwrap();
    assert!(best.stop_reason.is_none(), "marked as not finished");
    let done = hyq_gpu::run::load_checkpoint(&run).unwrap().rows.len();
    // The run resumes where it stopped; SIGTERM stops it the same way.
    let second = spawn(&["optimize", "--no-progress-bar", "--resume"]);
    wait_for_generations(&run, done + 1);
    signal(&second, libc::SIGTERM);
    let out = second.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{err}");
    assert!(err.contains("interrupted by SIGTERM"), "{err}");
    let ck = hyq_gpu::run::load_checkpoint(&run).unwrap();
    assert!(ck.rows.len() > done && ck.stop_reason.is_none());
}

/// An edit of a loaded JSON file.
type JsonEdit = fn(&mut serde_json::Value);

fn short_run(name: &str) -> std::path::PathBuf {
    let run = tmpdir(name).join("run");
    stdout_of(
        brief_optimize()
            .args(["--backend", "cpu", "--out"])
            .arg(&run),
    );
    run
}

/// Regression: a task.toml edited to disagree with the checkpoint was used silently (16 kernels
/// to 8: resume and export exited 0 with wrong-sized parameters; 16 to 32: a panic).
#[test]
fn an_edited_task_toml_is_refused_naming_the_file() {
    let run = short_run("edited-task");
    let path = run.join("task.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("kernels = 16"), "{text}");
    std::fs::write(&path, text.replace("kernels = 16", "kernels = 8")).unwrap();
    for args in [
        vec!["optimize", "--resume"],
        vec!["export"],
        vec!["replay"],
        vec!["plot"],
    ] {
        let (code, err) = failure_of(hyq().args(&args).arg(&run));
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("task.toml") && err.contains("edited"),
            "{args:?}: {err}"
        );
    }
}

/// Regression: a checkpoint with a mean of the wrong length, a population of 0 or 1e9, or a
/// negative sigma (or one of 1e308) panicked, aborted or ran with NaN instead of being refused.
#[test]
fn a_checkpoint_that_does_not_fit_the_task_is_refused_naming_the_field() {
    let run = short_run("bad-checkpoint");
    let path = run.join("checkpoint.json");
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let edits: [(&str, JsonEdit); 5] = [
        ("cma.mean", |c| {
            c["cma"]["mean"].as_array_mut().unwrap().truncate(3);
        }),
        ("population", |c| c["population"] = 0.into()),
        ("population", |c| c["population"] = 1_000_000_000u64.into()),
        ("cma.sigma", |c| c["cma"]["sigma"] = (-1.0).into()),
        ("cma.sigma", |c| c["cma"]["sigma"] = 1e308.into()),
    ];
    for (field, edit) in edits {
        let mut ck = good.clone();
        ck["stop_reason"] = serde_json::Value::Null;
        edit(&mut ck);
        std::fs::write(&path, ck.to_string()).unwrap();
        let (code, err) = failure_of(hyq().args(["optimize", "--resume"]).arg(&run));
        assert_eq!(code, 2, "{field}: {err}");
        assert!(
            err.contains("checkpoint.json") && err.contains(field),
            "{field}: {err}"
        );
    }
}

/// Regression: best.json with 3 parameters or an extra joint name panicked in export and plot.
#[test]
fn a_best_json_that_does_not_fit_the_task_is_refused_naming_the_field() {
    let run = short_run("bad-best");
    let path = run.join("best.json");
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let edits: [(&str, JsonEdit); 2] = [
        ("params", |b| {
            b["params"] = serde_json::json!([0.1, 0.2, 0.3])
        }),
        ("joint_names", |b| {
            b["joint_names"]
                .as_array_mut()
                .unwrap()
                .push("extra".into());
        }),
    ];
    for (field, edit) in edits {
        let mut best = good.clone();
        edit(&mut best);
        std::fs::write(&path, best.to_string()).unwrap();
        for cmd in ["export", "plot", "replay"] {
            let (code, err) = failure_of(hyq().arg(cmd).arg(&run));
            assert_eq!(code, 2, "{cmd} {field}: {err}");
            assert!(
                err.contains("best.json") && err.contains(field),
                "{cmd} {field}: {err}"
            );
        }
    }
}

/// Regression (issue 10, break 11): write errors printed their cause twice, in the message and
/// again as its cause.
#[test]
fn a_write_error_names_the_path_and_prints_its_cause_once() {
    let d = tmpdir("write-cause");
    let file = d.join("a-file");
    std::fs::write(&file, b"not a directory").unwrap();
    let out = file.join("run");
    let (code, err) = failure_of(
        hyq()
            .args(["optimize", "--pop", "4", "--max-evals", "8", "--out"])
            .arg(&out),
    );
    assert_ne!(code, 0, "{err}");
    assert!(
        err.contains(&format!("cannot write {}", out.display())),
        "{err}"
    );
    assert_eq!(err.matches("Not a directory").count(), 1, "{err}");
    assert_ne!(code, 101, "{err}");
}

/// `--force` where the run cannot be built beside and swapped (review of issue 10): over the
/// working directory (`--out .`) and through a symlink, the old run is replaced in place, the
/// link stays a link, and nothing is left beside either.
#[test]
fn force_over_the_working_directory_or_a_symlink_replaces_the_run_in_place() {
    let d = tmpdir("force-in-place");
    let run = d.join("run");
    let seed_of = |dir: &std::path::Path| -> serde_json::Value {
        serde_json::from_str::<serde_json::Value>(
            &std::fs::read_to_string(dir.join("run.json")).unwrap(),
        )
        .unwrap()["seed"]
            .clone()
    };
    stdout_of(brief_optimize().args(["--seed", "1", "--out"]).arg(&run));
    stdout_of(
        brief_optimize()
            .current_dir(&run)
            .args(["--seed", "2", "--force", "--out", "."]),
    );
    assert_eq!(seed_of(&run), 2);
    let link = d.join("link");
    std::os::unix::fs::symlink(&run, &link).unwrap();
    stdout_of(
        brief_optimize()
            .args(["--seed", "3", "--force", "--out"])
            .arg(&link),
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(seed_of(&run), 3);
    let mut names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(names, ["link", "run"], "nothing beside the run");
}
