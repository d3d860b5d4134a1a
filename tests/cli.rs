//! The `hyq-gpu` binary: output, files written, error messages and exit codes.

use crate::common::{failure_of, hyq, optimize_task_file, stdout_of, tmpdir};

/// Regression: `hyq-gpu tasks | head -1` panicked in `println!` ("failed printing to stdout:
/// Broken pipe") once the reader had gone.
#[test]
fn output_into_a_closed_pipe_ends_without_a_panic() {
    for args in [vec!["model"], vec!["tasks"]] {
        let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin!("hyq-gpu"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn model_prints_the_embedded_robot() {
    let out = stdout_of(hyq().arg("model"));
    assert!(out.contains("total mass 80.510 kg"), "{out}");
    assert!(out.contains("lf_kfe_joint") && out.contains("-2.9147"));
    assert!(out.contains("21 collision spheres"));
}

#[test]
fn simulate_writes_a_csv_trajectory() {
    let d = tmpdir("simulate");
    let csv = d.join("stand.csv");
    let out = stdout_of(
        hyq()
            .args(["simulate", "--duration", "0.5", "--out"])
            .arg(&csv),
    );
    assert!(out.contains("wrote"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    for col in [
        "time",
        "base_z",
        "roll",
        "pitch",
        "yaw",
        "q_lf_haa_joint",
        "qd_rh_kfe_joint",
        "tau_lh_hfe_joint",
        "contact_normal_force",
        "body_contact_force",
    ] {
        assert!(header.split(',').any(|c| c == col), "missing column {col}");
    }
    assert_eq!(lines.count(), 501);
}

#[test]
fn simulate_drop_and_side_run() {
    let d = tmpdir("scenarios");
    for s in ["drop", "side"] {
        let csv = d.join(format!("{s}.csv"));
        stdout_of(
            hyq()
                .args(["simulate", "--scenario", s, "--duration", "0.3", "--out"])
                .arg(&csv),
        );
        assert!(csv.exists());
    }
}

#[test]
fn an_existing_output_is_not_overwritten_without_force() {
    let d = tmpdir("force");
    let csv = d.join("t.csv");
    std::fs::write(&csv, "precious").unwrap();
    let (code, err) = failure_of(
        hyq()
            .args(["simulate", "--duration", "0.1", "--out"])
            .arg(&csv),
    );
    assert_eq!(code, 2);
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "precious");
    stdout_of(
        hyq()
            .args(["simulate", "--duration", "0.1", "--force", "--out"])
            .arg(&csv),
    );
    assert_ne!(std::fs::read_to_string(&csv).unwrap(), "precious");
}

#[test]
fn a_broken_urdf_is_a_clear_error_with_exit_code_2() {
    let d = tmpdir("broken");
    let urdf = d.join("broken.urdf");
    std::fs::write(&urdf, r#"<robot name="x"><link name="a"></robot>"#).unwrap();
    let (code, err) = failure_of(hyq().arg("model").arg(&urdf));
    assert_eq!(code, 2);
    assert!(err.starts_with("error: loading"), "{err}");
    assert!(err.contains("not valid XML"), "{err}");
    let (code, err) = failure_of(hyq().arg("model").arg(d.join("missing.urdf")));
    assert_eq!(code, 2);
    assert!(err.contains("missing.urdf"), "{err}");
}

#[test]
fn impossible_options_are_rejected_with_exit_code_2() {
    for args in [
        vec!["simulate", "--duration=-1"],
        vec!["simulate", "--dt", "0"],
        vec!["simulate", "--substeps", "0"],
        vec!["simulate", "--friction", "nan"],
    ] {
        let (code, err) = failure_of(hyq().args(&args));
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("must be") || err.contains("at least"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn tasks_lists_the_builtin_tasks() {
    let out = stdout_of(hyq().arg("tasks"));
    for t in ["rear", "recover", "recover-side"] {
        assert!(out.contains(t), "{out}");
    }
}

#[test]
fn every_task_optimises_replays_and_exports_end_to_end() {
    let d = tmpdir("pipeline");
    for task in ["rear", "recover", "recover-side"] {
        let run = d.join(task);
        let out = stdout_of(
            hyq()
                .args([
                    "optimize",
                    "--task",
                    task,
                    "--pop",
                    "6",
                    // Two randomised worlds per candidate: 3 generations of 12 rollouts.
                    "--worlds",
                    "2",
                    "--max-evals",
                    "36",
                    "--holdout",
                    "3",
                    "--no-progress-bar",
                    "--out",
                ])
                .arg(&run),
        );
        assert!(
            out.contains("stopped: maxevals: 36 rollouts"),
            "{task}: {out}"
        );
        assert!(out.contains("held-out worlds:"), "{task}: {out}");
        for f in [
            "task.toml",
            "run.json",
            "generations.csv",
            "checkpoint.json",
            "best.json",
            "best_trajectory.csv",
            "robustness.json",
        ] {
            assert!(run.join(f).exists(), "{task}: {f} missing");
        }
        let gens = std::fs::read_to_string(run.join("generations.csv")).unwrap();
        // The rear's and recover's first stages are their nominal world alone (6 generations of
        // 6 rollouts).
        let generations = if task == "recover-side" { 3 } else { 6 };
        assert_eq!(gens.lines().count(), generations + 1, "{task}: {gens}");
        assert!(gens.starts_with(
            "generation,rollouts,best,median,best_so_far,sigma,axis_ratio,wall_seconds"
        ));
        let traj = std::fs::read_to_string(run.join("best_trajectory.csv")).unwrap();
        let header = traj.lines().next().unwrap();
        for col in [
            "base_z",
            "pitch",
            "target_lf_kfe_joint",
            "q_lf_kfe_joint",
            "tau_rh_hfe_joint",
            "force_lf_foot_z",
        ] {
            assert!(
                header.split(',').any(|c| c == col),
                "{task}: no column {col}"
            );
        }
        let out = stdout_of(hyq().arg("replay").arg(&run).args(["--balance", "0.5"]));
        assert!(
            out.contains("at T = 3.00 s") && out.contains("=>"),
            "{task}: {out}"
        );
        assert!(run.join("replay.csv").exists());
        for (fmt, file) in [("csv", "references.csv"), ("json", "references.json")] {
            stdout_of(
                hyq()
                    .arg("export")
                    .arg(&run)
                    .args(["--rate", "500", "--format", fmt]),
            );
            let text = std::fs::read_to_string(run.join(file)).unwrap();
            if fmt == "csv" {
                // 3 s at 500 Hz: 1501 samples and a header.
                assert_eq!(text.lines().count(), 1502, "{task}");
                assert!(text.starts_with("time,q_ref_lf_haa_joint"));
            } else {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                assert_eq!(v["position"].as_array().unwrap().len(), 1501);
                assert_eq!(v["torque"][0].as_array().unwrap().len(), 12);
            }
        }
    }
}

#[test]
fn bad_optimize_input_is_a_clear_error_with_exit_code_2() {
    let d = tmpdir("badopt");
    // Unknown task.
    let (code, err) = failure_of(hyq().args(["optimize", "--task", "moonwalk"]));
    assert_eq!(code, 2);
    assert!(
        err.contains("unknown task 'moonwalk'") && err.contains("hyq-gpu tasks"),
        "{err}"
    );
    // A task file with a misspelt field: the message names the field and the line.
    let rear = hyq_gpu::task::BUILTIN
        .iter()
        .find(|(n, _)| *n == "rear")
        .unwrap()
        .1;
    let bad = d.join("bad.toml");
    std::fs::write(&bad, rear.replace("kernels = 16", "kernals = 16")).unwrap();
    let (code, err) = failure_of(hyq().args(["optimize", "--task"]).arg(&bad));
    assert_eq!(code, 2);
    assert!(err.contains("kernals") && err.contains("line"), "{err}");
    // A missing field.
    std::fs::write(&bad, rear.replace("horizon = 3.0\n", "")).unwrap();
    let (code, err) = failure_of(hyq().args(["optimize", "--task"]).arg(&bad));
    assert_eq!(code, 2);
    assert!(err.contains("missing field `horizon`"), "{err}");
    // A wrong type.
    std::fs::write(
        &bad,
        rear.replace(
            "kp = { robot = 1.0 }\nkd = { robot = 1.0 }\n\n[goal]",
            "kp = \"stiff\"\nkd = { robot = 1.0 }\n\n[goal]",
        ),
    )
    .unwrap();
    let (code, err) = failure_of(hyq().args(["optimize", "--task"]).arg(&bad));
    assert_eq!(code, 2);
    assert!(err.contains("line") && err.contains("kp"), "{err}");
    // A non-finite value in the task file, and on the command line.
    std::fs::write(&bad, rear.replace("sigma = 0.1", "sigma = nan")).unwrap();
    let (code, err) = failure_of(hyq().args(["optimize", "--task"]).arg(&bad));
    assert_eq!(code, 2);
    assert!(err.contains("policy.sigma"), "{err}");
    let (code, err) = failure_of(hyq().args(["optimize", "--sigma0", "inf"]));
    assert_eq!(code, 2);
    assert!(err.contains("--sigma0"), "{err}");
    // --pop below 2.
    let (code, err) = failure_of(hyq().args(["optimize", "--pop", "1"]));
    assert_eq!(code, 2);
    assert!(err.contains("--pop must be at least 2"), "{err}");
    // An existing run directory is not overwritten without --force.
    let run = d.join("run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("best.json"), "precious").unwrap();
    let (code, err) = failure_of(
        hyq()
            .args(["optimize", "--max-evals", "8", "--out"])
            .arg(&run),
    );
    assert_eq!(code, 2);
    assert!(err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(run.join("best.json")).unwrap(),
        "precious"
    );
    // replay, export and resume of something that is not a run directory.
    for sub in [vec!["replay"], vec!["export"], vec!["optimize", "--resume"]] {
        let (code, err) = failure_of(hyq().args(&sub).arg(d.join("nowhere")));
        assert_eq!(code, 2, "{sub:?}: {err}");
        assert!(err.contains("not a run directory"), "{sub:?}: {err}");
    }
}

/// Fraction of pixels that are not (near) white.
fn ink(png: &std::path::Path) -> (u32, u32, f64) {
    let img = image::open(png).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    let inked = img
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c < 200))
        .count();
    (w, h, inked as f64 / (w * h) as f64)
}

#[test]
fn plot_writes_figures_of_a_run_and_of_a_simulation() {
    let d = tmpdir("plot");
    let run = d.join("run");
    stdout_of(
        hyq()
            .args([
                "optimize",
                "--task",
                "rear",
                "--pop",
                "6",
                "--max-evals",
                "12",
                "--no-progress-bar",
                "--out",
            ])
            .arg(&run),
    );
    let out = stdout_of(hyq().arg("plot").arg(&run));
    for (name, w, h) in [
        ("trunk", 1000, 700),
        ("policy", 1400, 1000),
        ("torques", 1400, 1000),
        ("contacts", 1000, 500),
        ("convergence", 1000, 700),
    ] {
        let png = run.join("plots").join(format!("{name}.png"));
        assert!(out.contains(&format!("{name}.png")), "{out}");
        let (pw, ph, frac) = ink(&png);
        assert_eq!((pw, ph), (w, h), "{name}");
        assert!(
            frac > 0.02 && frac < 0.9,
            "{name}: {:.1}% inked",
            frac * 100.0
        );
        let svg = std::fs::read_to_string(run.join("plots").join(format!("{name}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("<polyline") && svg.len() > 5000,
            "{name}.svg"
        );
    }
    let csv = d.join("sim").join("stand.csv");
    std::fs::create_dir_all(csv.parent().unwrap()).unwrap();
    stdout_of(
        hyq()
            .args(["simulate", "--duration", "0.5", "--out"])
            .arg(&csv),
    );
    stdout_of(hyq().arg("plot").arg(&csv));
    let (_, _, frac) = ink(&d.join("sim/plots/trunk.png"));
    assert!(frac > 0.02);
    // A missing path, and a corrupt run directory.
    let (code, err) = failure_of(hyq().arg("plot").arg(d.join("nothing")));
    assert_eq!(code, 2);
    assert!(err.contains("does not exist"), "{err}");
    std::fs::write(run.join("best.json"), "{ not json").unwrap();
    let (code, err) = failure_of(hyq().arg("plot").arg(&run));
    assert_eq!(code, 2);
    assert!(err.contains("best.json"), "{err}");
}

/// Debian's Chromium, if installed; `.ci/run` installs it and sets HYQ_GPU_REQUIRE_BROWSER=1.
pub fn chromium() -> Option<std::path::PathBuf> {
    let found = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(std::path::PathBuf::from)
        .find(|p| p.exists());
    if found.is_none() {
        if std::env::var("HYQ_GPU_REQUIRE_BROWSER").is_ok_and(|v| v == "1") {
            panic!("no Chromium found; install Debian's chromium package");
        }
        eprintln!("note: Chromium not installed; the browser test is skipped");
    }
    found
}

/// Runs headless Chromium on `url` with extra arguments; returns (stdout, stderr).
pub fn headless(browser: &std::path::Path, url: &str, args: &[&str]) -> (String, String) {
    let profile = tmpdir(&format!("chrome-{}", args.len()));
    let out = std::process::Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            // WebGL (the replay's three.js) on the software rasteriser, without the warning that
            // Chromium prints when it falls back to it by itself.
            "--enable-unsafe-swiftshader",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=2000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(url)
        .output()
        .unwrap();
    (
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// The console messages of a page in `headless`'s log, less the software WebGL driver's notes on
/// its own performance (read-backs of the canvas for the screenshot), which no page causes.
pub fn page_messages(log: &str) -> Vec<&str> {
    log.lines()
        .filter(|l| l.contains(":CONSOLE") && !l.contains("GL Driver Message"))
        .collect()
}

#[test]
fn the_replay_runs_in_a_real_browser_without_console_errors() {
    let Some(browser) = chromium() else { return };
    let d = tmpdir("view");
    let run = d.join("run");
    stdout_of(
        hyq()
            .args([
                "optimize",
                "--task",
                "rear",
                "--pop",
                "6",
                "--max-evals",
                "12",
                "--no-progress-bar",
                "--out",
            ])
            .arg(&run),
    );
    let out = stdout_of(hyq().arg("view").arg(&run));
    assert!(out.contains("view.html"), "{out}");
    let html = std::fs::read_to_string(run.join("view.html")).unwrap();
    // No address but the XHTML namespace's, a name that three.js creates elements in (the
    // Content-Security-Policy, default-src 'none', is what keeps the page off the network).
    let addresses = html.replace("http://www.w3.org/1999/xhtml", "");
    assert!(
        !addresses.contains("http://")
            && !addresses.contains("https://")
            && !html.contains("<script src"),
        "the page must be self-contained"
    );
    assert!(html.contains("default-src 'none'"));
    let url = format!("file://{}", run.join("view.html").display());
    let (dom, log) = headless(&browser, &format!("{url}#t=1"), &["--dump-dom"]);
    assert!(
        dom.contains("data-status=\"ok\""),
        "page did not finish: {}",
        &dom[..dom.len().min(300)]
    );
    let console = page_messages(&log);
    assert!(console.is_empty(), "console messages: {console:?}");
    // Screenshots at two times: not blank, and different.
    let mut shots = vec![];
    for t in ["0.5", "3.5"] {
        let png = d.join(format!("shot-{t}.png"));
        headless(
            &browser,
            &format!("{url}#t={t}"),
            &[
                "--window-size=1000,600",
                &format!("--screenshot={}", png.display()),
            ],
        );
        let img = image::open(&png).unwrap().to_rgb8();
        let first = *img.get_pixel(0, 0);
        let varied = img.pixels().filter(|p| **p != first).count() as f64
            / (img.width() * img.height()) as f64;
        assert!(
            varied > 0.2,
            "screenshot at {t} s is nearly blank ({:.1}% varied)",
            varied * 100.0
        );
        shots.push(img);
    }
    let differ = shots[0]
        .pixels()
        .zip(shots[1].pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differ > 2000,
        "screenshots at two times are the same ({differ} pixels differ)"
    );
    // The replay works for `simulate` output too.
    let csv = d.join("drop.csv");
    stdout_of(
        hyq()
            .args(["simulate", "--scenario", "drop", "--duration", "1", "--out"])
            .arg(&csv),
    );
    stdout_of(hyq().arg("view").arg(&csv));
    let (dom, _) = headless(
        &browser,
        &format!("file://{}#t=0.5", d.join("drop.html").display()),
        &["--dump-dom"],
    );
    assert!(dom.contains("data-status=\"ok\""));
}

#[test]
fn view_of_a_missing_or_corrupt_run_is_a_clear_error() {
    let d = tmpdir("view-bad");
    let (code, err) = failure_of(hyq().arg("view").arg(d.join("nothing")));
    assert_eq!(code, 2);
    assert!(err.contains("does not exist"), "{err}");
    let csv = d.join("x.csv");
    std::fs::write(&csv, "time,foo\n0,1\n").unwrap();
    let (code, err) = failure_of(hyq().arg("view").arg(&csv));
    assert_eq!(code, 2);
    assert!(err.contains("no base_x column"), "{err}");
}

/// Regression (issue 10): a robot with no collision shapes fell through the ground for the
/// whole run and exited 0.
#[test]
fn a_robot_with_no_collision_shapes_is_refused_by_optimize() {
    let d = tmpdir("no-collisions");
    let urdf = std::fs::read_to_string(hyq_gpu_model_path()).unwrap();
    // Every <collision>...</collision> element removed.
    let mut stripped = String::new();
    let mut rest = urdf.as_str();
    while let Some(a) = rest.find("<collision") {
        stripped.push_str(&rest[..a]);
        let b = rest[a..].find("</collision>").unwrap() + a + "</collision>".len();
        rest = &rest[b..];
    }
    stripped.push_str(rest);
    let urdf = stripped;
    let (code, err) = optimize_task_file(&rear_on_robot(&d, &urdf), &d.join("run"));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no collision shapes"), "{err}");
}

/// The built-in rear on the robot `urdf` (written to `d/robot.urdf`), as a task file in `d`.
fn rear_on_robot(d: &std::path::Path, urdf: &str) -> std::path::PathBuf {
    std::fs::write(d.join("robot.urdf"), urdf).unwrap();
    let task = hyq_gpu::task::Task::load("rear")
        .unwrap()
        .to_toml()
        .replace("model = \"hyq2max\"", "model = \"robot.urdf\"");
    std::fs::write(d.join("task.toml"), task).unwrap();
    d.join("task.toml")
}

fn hyq_gpu_model_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hyq2max.urdf")
}

/// Issue 10: a run whose one generation would take more than a day on the CPU threads it has is
/// refused before it starts, with the estimate; the estimate is printed for every run. (80000
/// rollouts of 1.2e6 steps on one thread in one lane: days at the measured rate of any processor
/// of today, about 4 on the 2-core Xeon.)
#[test]
fn a_generation_longer_than_a_day_is_refused_with_the_estimate() {
    let d = tmpdir("plan-time");
    let mut task = hyq_gpu::task::Task::load("rear").unwrap();
    task.policy.horizon = 600.0;
    std::fs::write(d.join("long.toml"), task.to_toml()).unwrap();
    let start = std::time::Instant::now();
    let (code, err) = failure_of(
        hyq()
            .arg("optimize")
            .arg("--task")
            .arg(d.join("long.toml"))
            .args(["--pop", "80000", "--max-evals", "100000", "--worlds", "1"])
            .args(["--backend", "cpu"])
            .args(["--threads", "1", "--lanes", "1", "--out"])
            .arg(d.join("run")),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("one generation (80000 rollouts of 1200000 physics steps) would take about")
            && err.contains("days"),
        "{err}"
    );
    assert!(err.contains("steps/s a thread measured"), "{err}");
    assert!(err.contains("plan: "), "{err}");
    assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
    assert!(!d.join("run").join("checkpoint.json").exists());
}

/// Issue 10: the memory a run's largest generation needs is estimated and checked against what
/// the machine has (here a machine of 1 GiB).
#[test]
fn a_generation_that_does_not_fit_in_memory_is_refused_with_the_estimate() {
    let mut task = hyq_gpu::task::Task::load("rear").unwrap();
    task.search.population = 1_000_000;
    task.search.max_evals = 1_000_000;
    task.robust = None;
    let problem = hyq_gpu::task::problem::Problem::new(&task).unwrap();
    let plan = hyq_gpu::run::plan::Plan::new(&problem, 0);
    // 1e6 candidates of 96 parameters: 2.3 GB of samples alone.
    assert!(plan.memory_bytes > 2_000_000_000, "{plan:?}");
    let err = plan
        .check(&task, None, Some(1 << 30))
        .unwrap_err()
        .to_string();
    assert!(err.contains("of memory") && err.contains("GB"), "{err}");
    let cpu = hyq_gpu::run::plan::CpuSpeed::nominal(2, hyq_gpu::backend::LaneWidth::One);
    plan.check(&task, Some(&cpu), Some(1 << 40)).unwrap();
}

/// Issue 11: the plan counts the phases before the policy of every world a run builds (recover's
/// two phases of 2 s are more steps than its 3 s policy), checked against the recorded prelude;
/// issue 9: and the balance holds after the policy, which its estimate had left out (a recover
/// planned for about 8 minutes took 18).
#[test]
fn the_plan_counts_the_phases_of_every_world_the_run_builds() {
    let task = hyq_gpu::task::Task::load("recover").unwrap();
    let problem = hyq_gpu::task::problem::Problem::new(&task).unwrap();
    let plan = hyq_gpu::run::plan::Plan::new(&problem, 200);
    // The prelude records the initial state, then one sample per control step of the phases.
    let phase_control_steps = problem.prelude.samples.len() as u64 - 1;
    assert_eq!(
        plan.phase_steps,
        phase_control_steps * task.sim.substeps as u64
    );
    let k = task.robust.as_ref().unwrap().scenarios;
    let generations = task.search.max_evals / (task.search.population * k);
    assert!(
        plan.worlds_built >= generations * k + task.search.validation_worlds + 200,
        "{plan:?}"
    );
    let rollout_steps = (plan.rollouts + plan.holdout) as f64 * plan.steps_per_rollout as f64;
    assert_eq!(
        plan.physics_steps() - rollout_steps,
        (plan.worlds_built as u64 * plan.phase_steps) as f64
    );
    // The balance hold after the policy, counted apart (it follows only the rollouts that pass at
    // T): recover's 2 s at 1 ms, two substeps each; the rear has none.
    assert_eq!(plan.hold_steps, 4000);
    let cpu = hyq_gpu::run::plan::CpuSpeed::nominal(2, hyq_gpu::backend::LaneWidth::One);
    let line = plan.describe(Some(&cpu));
    assert!(
        line.contains("up to") && line.contains("4000 steps"),
        "{line}"
    );
    let rear =
        hyq_gpu::task::problem::Problem::new(&hyq_gpu::task::Task::load("rear").unwrap()).unwrap();
    let rear_plan = hyq_gpu::run::plan::Plan::new(&rear, 200);
    assert_eq!(rear_plan.hold_steps, 0);
    assert!(!rear_plan.describe(Some(&cpu)).contains("up to"));
    // A nominal run builds no world but its own.
    let mut nominal = task.clone();
    nominal.robust = None;
    let p = hyq_gpu::task::problem::Problem::new(&nominal).unwrap();
    assert_eq!(hyq_gpu::run::plan::Plan::new(&p, 0).worlds_built, 0);
}

/// Regression (issue 10): IPOP restarts overspent the budget (40 asked, 56 run); a run now starts
/// a generation only while rollouts remain, so it overspends by less than its last generation.
#[test]
fn ipop_restarts_overspend_the_budget_by_less_than_one_generation() {
    let d = tmpdir("ipop-budget");
    for budget in [24usize, 40, 100] {
        let run = d.join(format!("run-{budget}"));
        // sigma0 1e-13: every CMA-ES run stops at once (tolx), so IPOP restarts every generation.
        stdout_of(
            hyq()
                .args(["optimize", "--task", "rear", "--pop", "4", "--worlds", "1"])
                .args(["--holdout", "2", "--sigma0", "1e-13", "--backend", "cpu"])
                .args([
                    "--no-progress-bar",
                    "--max-evals",
                    &budget.to_string(),
                    "--out",
                ])
                .arg(&run),
        );
        let text = std::fs::read_to_string(run.join("generations.csv")).unwrap();
        let rows: Vec<Vec<&str>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect())
            .collect();
        let spent: usize = rows.last().unwrap()[1].parse().unwrap();
        let last: usize = rows.last().unwrap()[12].parse().unwrap();
        let before: usize = if rows.len() > 1 {
            rows[rows.len() - 2][1].parse().unwrap()
        } else {
            0
        };
        assert!(
            before < budget,
            "budget {budget}: a generation began after it was spent"
        );
        assert!(
            spent < budget + last,
            "budget {budget}: {spent} rollouts, the last generation {last}"
        );
    }
}

/// Issue 10: a task's terrain boxes are bounded (every sphere meets every box at each step).
#[test]
fn a_task_with_too_many_boxes_is_refused() {
    let d = tmpdir("many-boxes");
    let mut task = hyq_gpu::task::Task::load("rear").unwrap();
    task.scenario.boxes = (0..300)
        .map(|i| hyq_gpu::task::BoxSpec {
            center: [i as f64 + 10.0, 5.0, 0.05],
            size: [0.5, 0.5, 0.1],
        })
        .collect();
    let task = task.to_toml();
    std::fs::write(d.join("boxes.toml"), task).unwrap();
    let (code, err) = optimize_task_file(&d.join("boxes.toml"), &d.join("run"));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("300 boxes, at most 256"), "{err}");
}

/// Issue 11 (contact geometry): a robot whose contact spheres include no foot is refused by a
/// task before any rollout, saying so.
#[test]
fn a_robot_without_foot_spheres_is_refused_by_optimize() {
    let d = tmpdir("no-feet");
    let urdf = std::fs::read_to_string(hyq_gpu_model_path())
        .unwrap()
        .replace("foot", "toe");
    let (code, err) = optimize_task_file(&rear_on_robot(&d, &urdf), &d.join("run"));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no contact sphere of the robot is a foot"),
        "{err}"
    );
}

/// Issue 11 (simulation settings): a physics step past the largest stable one for the robot (a
/// settle phase that blew up, before) is refused up front, naming the `[sim]` settings to change.
#[test]
fn a_step_past_the_stable_one_is_refused_naming_the_sim_settings() {
    let d = tmpdir("settle-blows-up");
    let mut task = hyq_gpu::task::Task::load("rear").unwrap();
    task.sim.dt = 0.02;
    task.sim.substeps = 1;
    std::fs::write(d.join("coarse.toml"), task.to_toml()).unwrap();
    let (code, err) = optimize_task_file(&d.join("coarse.toml"), &d.join("run"));
    assert_eq!(code, 2, "{err}");
    for words in [
        "past the largest stable one",
        "sim.dt = 0.02 s",
        "sim.substeps = 1",
        "set substeps = 29 or more",
        "[sim]",
    ] {
        assert!(err.contains(words), "{words}: {err}");
    }
}
