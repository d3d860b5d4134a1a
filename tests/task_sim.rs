//! `[sim]` in a task file: the simulation settings optimize, replay and the success checks use.

use hyq_gpu::backend::{Backend, CpuBackend};
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::{SimSpec, Task};

use crate::common::{brief_optimize, failure_of, hyq, stdout_of, tmpdir};

#[test]
fn sim_defaults_are_the_engine_defaults_and_a_task_without_sim_is_unchanged() {
    // The built-in rear without its [sim] table (it asks for two substeps).
    let text = hyq_gpu::task::BUILTIN
        .iter()
        .find(|(n, _)| *n == "rear")
        .unwrap()
        .1;
    let start = text.find("[sim]").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let without = format!("{}{}", &text[..start], &text[end..]);
    let mut rear = Task::from_toml(&without, "rear without [sim]").unwrap();
    assert_eq!(rear.sim, SimSpec::default());
    assert_eq!(Task::load("rear").unwrap().sim.substeps, 2);
    // In the nominal world: the stiffest of rear's [robust] worlds needs the two substeps.
    rear.robust = None;
    let p = Problem::new(&rear).unwrap();
    let d = hyq_gpu::SimConfig::<f32>::default();
    assert_eq!(p.system.cfg.dt, d.dt);
    assert_eq!(p.system.cfg.substeps, d.substeps);
    assert_eq!(p.system.cfg.contact, d.contact);
    assert_eq!(p.system.cfg.joint_stop, d.joint_stop);
}

#[test]
fn sim_settings_reach_the_rollouts_and_the_stored_task() {
    // In the nominal world only: the kept cost is then the one replay shows.
    let mut task = Task::load("rear").unwrap();
    task.robust = None;
    task.sim.friction = 0.3;
    task.sim.substeps = 2;
    task.sim.contact_stiffness = 2e5;
    let p = Problem::new(&task).unwrap();
    assert_eq!(p.system.cfg.substeps, 2);
    assert_eq!(p.system.cfg.contact.friction, 0.3f32);
    assert_eq!(p.system.cfg.contact.stiffness, 2e5f32);
    // Another world gives another rollout from the same parameters.
    let nominal = Problem::new(&Task::load("rear").unwrap()).unwrap();
    let params = vec![nominal.spread_candidates(1, 0.2).remove(0)];
    let mut cpu = CpuBackend::new(1).unwrap();
    let a = cpu.evaluate(&nominal, &params).unwrap();
    let b = cpu.evaluate(&p, &params).unwrap();
    assert_ne!(a[0].cost, b[0].cost);
    // The run directory stores the settings; replay simulates with them and gets the kept cost.
    let d = tmpdir("task-sim");
    let file = d.join("task.toml");
    std::fs::write(&file, task.to_toml()).unwrap();
    let run = d.join("run");
    stdout_of(
        brief_optimize()
            .args(["--backend", "cpu", "--task"])
            .arg(&file)
            .arg("--out")
            .arg(&run),
    );
    let stored = std::fs::read_to_string(run.join("task.toml")).unwrap();
    assert!(
        stored.contains("[sim]") && stored.contains("substeps = 2"),
        "{stored}"
    );
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("best.json")).unwrap()).unwrap();
    let out = stdout_of(
        hyq()
            .arg("replay")
            .arg(&run)
            .args(["--backend", "cpu", "--balance", "0"]),
    );
    let kept = best["cost"].as_f64().unwrap();
    assert!(out.contains(&format!("cost {kept:.4}")), "{out}");
    let replayed = Problem::new(&hyq_gpu::run::load_run_task(&run).unwrap()).unwrap();
    let params: Vec<f64> = best["params"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let again = cpu.evaluate(&replayed, &[params]).unwrap();
    assert_eq!(again[0].cost, kept);
}

#[test]
fn bad_sim_settings_are_refused_naming_the_field() {
    let d = tmpdir("task-sim-bad");
    let rear = Task::load("rear").unwrap().to_toml();
    for (sim, field) in [
        ("dt = 0.0", "sim.dt"),
        ("substeps = 0", "sim.substeps"),
        ("substeps = 100000", "sim.substeps"),
        ("friction = -0.1", "sim.friction"),
        ("contact_stiffness = nan", "sim.contact_stiffness"),
        ("dt = 10.0", "sim.dt"),
        ("frction = 0.5", "frction"),
    ] {
        let text = if rear.contains("[sim]") {
            rear.replacen("[sim]", &format!("[sim]\n{sim}"), 1)
        } else {
            format!("{rear}\n[sim]\n{sim}\n")
        };
        // A field given twice is a TOML error too: keep only the line under test.
        let file = d.join("bad.toml");
        std::fs::write(&file, dedupe_sim(&text, sim)).unwrap();
        let (code, err) = failure_of(hyq().args(["optimize", "--task"]).arg(&file));
        assert_eq!(code, 2, "{sim}: {err}");
        assert!(err.contains(field), "{sim}: {err}");
    }
}

/// The task text with every `[sim]` key that `line` sets removed except `line` itself.
fn dedupe_sim(text: &str, line: &str) -> String {
    let key = line.split('=').next().unwrap().trim();
    let mut in_sim = false;
    let mut out = vec![];
    for l in text.lines() {
        if l.starts_with('[') {
            in_sim = l.trim() == "[sim]";
        }
        if in_sim && l.trim() != line && l.split('=').next().unwrap().trim() == key {
            continue;
        }
        out.push(l);
    }
    out.join("\n")
}

/// Regression: `success.balance_seconds = inf` (TOML takes it) was never checked, and `replay`
/// then held the balancing controller for usize::MAX steps; NaN silently skipped the hold.
#[test]
fn non_finite_success_thresholds_are_refused_naming_the_field() {
    let d = tmpdir("task-success-bad");
    for (set, field) in [
        (
            (|t: &mut Task| t.success.balance_seconds = Some(f64::INFINITY)) as fn(&mut Task),
            "success.balance_seconds",
        ),
        (
            |t: &mut Task| t.success.balance_tilt_deg = Some(f64::NAN),
            "success.balance_tilt_deg",
        ),
        (
            |t: &mut Task| t.success.height_tolerance = Some(-1.0),
            "success.height_tolerance",
        ),
        (
            |t: &mut Task| t.search.target_cost = Some(f64::NAN),
            "search.target_cost",
        ),
    ] {
        let mut task = Task::load("recover").unwrap();
        set(&mut task);
        let file = d.join("bad.toml");
        std::fs::write(&file, task.to_toml()).unwrap();
        let (code, err) = failure_of(hyq().args(["optimize", "--task"]).arg(&file));
        assert_eq!(code, 2, "{field}: {err}");
        assert!(err.contains(field), "{field}: {err}");
    }
}

/// An edit of a task.
type TaskEdit = fn(&mut Task);

/// Regression: sizes and durations without an upper bound hung with no end or aborted (kernels
/// 100000, a horizon, phase or balancing hold of 1e9 s, a population of 1e7 on a budget of 8,
/// `--max-evals 18446744073709551615`, `--threads 100000`, `simulate --duration 1e9` or
/// `--dt 1e-300`, `replay --balance 1e9`, `export --rate 1e9`, `--substeps 1e9`).
#[test]
fn sizes_and_durations_past_their_limits_exit_2_at_once() {
    let d = tmpdir("limits");
    let edits: [(&str, TaskEdit); 6] = [
        ("search.validation_worlds", |t| {
            t.search.validation_worlds = 1_000_000
        }),
        ("policy.kernels", |t| t.policy.kernels = 100_000),
        ("policy.horizon", |t| t.policy.horizon = 1e9),
        ("scenario.phases[0].duration", |t| {
            t.scenario.phases[0].duration = 1e9
        }),
        ("success.balance_seconds", |t| {
            t.success.balance_seconds = Some(1e9)
        }),
        ("search.population", |t| {
            t.search.population = 10_000_000;
            t.search.max_evals = 8;
        }),
    ];
    for (field, edit) in edits {
        let mut task = Task::load("rear").unwrap();
        edit(&mut task);
        let file = d.join("big.toml");
        std::fs::write(&file, task.to_toml()).unwrap();
        let (code, err) = failure_of(
            hyq()
                .args(["optimize", "--task"])
                .arg(&file)
                .timeout(std::time::Duration::from_secs(20)),
        );
        assert_eq!(code, 2, "{field}: {err}");
        assert!(
            err.contains(field) && err.contains("at most"),
            "{field}: {err}"
        );
    }
    for args in [
        vec!["optimize", "--max-evals", "18446744073709551615"],
        vec!["optimize", "--threads", "100000"],
        vec!["optimize", "--pop", "10000000"],
        vec!["simulate", "--duration", "1e9"],
        vec!["simulate", "--dt", "1e-300"],
        vec!["simulate", "--substeps", "1000000000"],
        vec!["replay", "somewhere", "--balance", "1e9"],
        vec!["export", "somewhere", "--rate", "1e9"],
    ] {
        let (code, err) = failure_of(
            hyq()
                .args(&args)
                .timeout(std::time::Duration::from_secs(20)),
        );
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("at most") || err.contains("between"),
            "{args:?}: {err}"
        );
    }
}
