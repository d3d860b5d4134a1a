//! Randomised worlds (`[robust]`): drawing, the worlds' physics, aggregation, feasibility checks,
//! resume, replay in one world, the held-out report and bad input.

use hyq_gpu::backend::{Backend, CpuBackend, LaneWidth};
use hyq_gpu::run::{self, OptimizeOptions};
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::robust::{Aggregate, RobustSpec, WorldParams, aggregate, world_seed};
use hyq_gpu::task::rollout::{RolloutSummary, rollout_in};
use hyq_gpu::task::success::judge;

use crate::common::{
    assert_refused_naming, assert_same_checkpoint, brief_optimize, clear_success_checks,
    failure_of, hyq, offset_candidate, optimize_task_file, run_options, short_rear, stdout_of,
    tmpdir,
};

/// The short rear in `ranges`' worlds, population 4, `max_evals` rollouts.
fn short_robust_rear(ranges: RobustSpec, max_evals: usize) -> Task {
    let mut task = short_rear(Some(ranges));
    task.search.population = 4;
    task.search.max_evals = max_evals;
    task
}

/// Ranges of exactly the parameters `replay` has flags for.
fn flag_ranges(k: usize) -> RobustSpec {
    RobustSpec {
        scenarios: k,
        friction: Some([0.6, 1.2]),
        contact_stiffness: Some([5e4, 2e5]),
        contact_damping: Some([5e2, 2e3]),
        trunk_mass_scale: Some([0.95, 1.05]),
        effort_scale: Some([0.9, 1.0]),
        delay_steps: Some([0, 10]),
        ..RobustSpec::nominal()
    }
}

/// Every range of the built-in rear; each generation's pick is its best sample (the tests count
/// rollouts; `keep_mean`, which judges the mean beside them, has a test of its own).
fn all_ranges(k: usize) -> RobustSpec {
    let mut r = Task::load("rear").unwrap().robust.unwrap();
    r.scenarios = k;
    r.keep_mean = false;
    r
}

fn cands(p: &Problem, n: usize) -> Vec<Vec<f64>> {
    p.spread_candidates(n, 0.15)
}

#[test]
fn aggregates_are_the_mean_the_mean_of_the_worst_share_and_the_worst() {
    let costs = [4.0, 1.0, 3.0, 2.0, f64::NAN, 5.0, 0.0, 6.0];
    let clean: Vec<f64> = [4.0, 1.0, 3.0, 2.0, 5.0, 0.0, 6.0].to_vec();
    assert_eq!(aggregate(&clean, Aggregate::Mean, 0.25), 3.0);
    // NaN counts as infinite: the worst, and in every mean it enters.
    assert_eq!(aggregate(&costs, Aggregate::Worst, 0.25), f64::INFINITY);
    assert_eq!(aggregate(&clean, Aggregate::Worst, 0.25), 6.0);
    // The worst quarter of 8 is 2 costs; of 7, ceil(1.75) = 2.
    assert_eq!(aggregate(&clean, Aggregate::Cvar, 0.25), 5.5);
    assert_eq!(aggregate(&[1.0, 2.0, 3.0, 4.0], Aggregate::Cvar, 0.5), 3.5);
    assert_eq!(aggregate(&[7.0], Aggregate::Cvar, 0.1), 7.0);
}

#[test]
fn worlds_are_drawn_within_their_ranges_reproducibly_and_apart_per_generation() {
    let sim = Task::load("rear").unwrap().sim;
    let r = all_ranges(8);
    let a = r.draw(world_seed(1, 3), 5, &sim, 13, 12);
    assert_eq!(a, r.draw(world_seed(1, 3), 5, &sim, 13, 12));
    assert_ne!(a, r.draw(world_seed(1, 4), 5, &sim, 13, 12));
    assert_ne!(a, r.draw(world_seed(2, 3), 5, &sim, 13, 12));
    for w in 0..200 {
        let p = r.draw(world_seed(7, 0), w, &sim, 13, 12);
        assert!((0.6..=1.2).contains(&p.friction));
        assert!((5e4..=2e5).contains(&p.contact_stiffness));
        assert!((0.95..=1.05).contains(&p.trunk_mass_scale));
        assert!(p.trunk_com_offset.iter().all(|c| c.abs() <= 0.02));
        assert_eq!(p.link_mass_scale.len(), 12);
        assert!(p.link_mass_scale.iter().all(|s| (0.9..=1.1).contains(s)));
        assert!(p.delay_steps <= 10);
        assert!(p.joint_noise.iter().all(|n| n.abs() <= 0.02));
    }
    // Every delay of the range is drawn, the ends included.
    let delays: std::collections::BTreeSet<usize> = (0..400)
        .map(|w| r.draw(world_seed(7, 0), w, &sim, 13, 12).delay_steps)
        .collect();
    assert_eq!(delays.len(), 11, "{delays:?}");
    // A range left out stays at its nominal value.
    let fixed = RobustSpec {
        friction: Some([0.5, 0.7]),
        ..RobustSpec::nominal()
    }
    .draw(9, 0, &sim, 13, 12);
    let nominal = WorldParams::nominal(&sim, 13, 12);
    assert_eq!(fixed.contact_stiffness, nominal.contact_stiffness);
    assert_eq!(fixed.trunk_mass_scale, 1.0);
    assert_ne!(fixed.friction, nominal.friction);
}

#[test]
fn a_world_scales_masses_exactly_and_moves_the_trunks_centre_of_mass() {
    let p = Problem::new(&short_rear(None)).unwrap();
    let m = &p.system.model;
    let mut w = WorldParams::nominal(&p.task.sim, m.nbody(), m.nq());
    w.trunk_mass_scale = 1.05;
    w.trunk_com_offset = [0.02, -0.01, 0.005];
    w.link_mass_scale[3] = 0.9;
    let world = p.world(&w).unwrap();
    let (a, b) = (&m.body_inertia[0], &world.model.body_inertia[0]);
    assert!((b.mass as f64 - 1.05 * a.mass as f64).abs() < 1e-5);
    let moved = [
        a.com.x as f64 + 0.02,
        a.com.y as f64 - 0.01,
        a.com.z as f64 + 0.005,
    ];
    assert!((b.com.x as f64 - moved[0]).abs() < 1e-6);
    assert!((b.com.y as f64 - moved[1]).abs() < 1e-6);
    assert!((b.com.z as f64 - moved[2]).abs() < 1e-6);
    // The rotational inertia about the body origin, by the parallel-axis theorem by hand: about
    // the origin's x axis, I_xx = s I_c,xx + s m (c_y^2 + c_z^2).
    let ixx = 1.05 * a.inertia_com[(0, 0)] as f64
        + 1.05 * a.mass as f64 * (moved[1] * moved[1] + moved[2] * moved[2]);
    let got = world.model.body_inertia_origin[0][(0, 0)] as f64;
    assert!((got - ixx).abs() < 1e-5 * ixx, "{got} vs {ixx}");
    // Body 4 (link_mass_scale[3]) scales, the others do not.
    assert!(
        (world.model.body_inertia[4].mass as f64 - 0.9 * m.body_inertia[4].mass as f64).abs()
            < 1e-6
    );
    assert_eq!(world.model.body_inertia[5], m.body_inertia[5]);
    // The nominal world is the problem's system, bit for bit.
    let nominal = p
        .world(&WorldParams::nominal(&p.task.sim, m.nbody(), m.nq()))
        .unwrap();
    assert_eq!(nominal.model.body_inertia, m.body_inertia);
    assert_eq!(nominal.model.body_inertia_origin, m.body_inertia_origin);
    assert_eq!(nominal.start, p.system.start);
    let c = cands(&p, 1).remove(0);
    assert_eq!(
        rollout_in(&p, &nominal, &c, None).0.cost.to_bits(),
        rollout_in(&p, &p.system, &c, None).0.cost.to_bits()
    );
}

#[test]
fn a_delayed_world_tracks_the_targets_of_d_steps_ago() {
    let p = Problem::new(&short_rear(None)).unwrap();
    let m = &p.system.model;
    let mut w = WorldParams::nominal(&p.task.sim, m.nbody(), m.nq());
    w.delay_steps = 7;
    let world = p.world(&w).unwrap();
    let c = cands(&p, 1).remove(0);
    let mut now = hyq_gpu::sim::Trajectory::default();
    let mut late = hyq_gpu::sim::Trajectory::default();
    rollout_in(&p, &p.system, &c, Some(&mut now));
    rollout_in(&p, &world, &c, Some(&mut late));
    for k in 0..now.samples.len() {
        let expected = if k >= 7 {
            now.samples[k - 7].q_target.clone()
        } else {
            p.initial_pose.clone()
        };
        assert_eq!(late.samples[k].q_target, expected, "step {k}");
    }
}

#[test]
fn each_world_of_a_candidate_reproduces_when_replayed_alone_with_the_replay_flags() {
    let k = 4;
    let task = short_rear(Some(flag_ranges(k)));
    let p = Problem::new(&task).unwrap();
    let robust = task.robust.clone().unwrap();
    let worlds = run::generation_worlds(&p, &robust, 11, 2, LaneWidth::detect()).unwrap();
    assert_eq!(worlds.len(), k);
    let cs = cands(&p, 3);
    let mut cpu = CpuBackend::new(2).unwrap();
    let results = cpu.evaluate_worlds(&p, &worlds, &cs).unwrap();
    let m = &p.system.model;
    for w in 0..k {
        let drawn = robust.draw(world_seed(11, 2), w, &task.sim, m.nbody(), m.nq());
        // Only what the flags set, on the nominal world.
        let mut alone = WorldParams::nominal(&task.sim, m.nbody(), m.nq());
        alone.friction = drawn.friction;
        alone.contact_stiffness = drawn.contact_stiffness;
        alone.contact_damping = drawn.contact_damping;
        alone.trunk_mass_scale = drawn.trunk_mass_scale;
        alone.effort_scale = drawn.effort_scale;
        alone.delay_steps = drawn.delay_steps;
        for (c, params) in cs.iter().enumerate() {
            let replay = run::replay_in_world(&mut cpu, &p, &alone, params, 0.0).unwrap();
            assert_eq!(
                replay.summary.cost.to_bits(),
                results[c * k + w].0.cost.to_bits(),
                "world {w}, candidate {c}"
            );
        }
    }
    // The same through the command line: the kept candidate's cost in world 0 of its generation.
    let d = tmpdir("robust-replay-flags");
    let file = d.join("task.toml");
    std::fs::write(&file, task.to_toml()).unwrap();
    let dir = d.join("run");
    stdout_of(
        brief_optimize()
            .args([
                "--backend",
                "cpu",
                "--seed",
                "5",
                "--holdout",
                "0",
                "--task",
            ])
            .arg(&file)
            .arg("--out")
            .arg(&dir),
    );
    let ck = run::load_checkpoint(&dir).unwrap();
    let chosen = ck.chosen.unwrap();
    assert_eq!(chosen.world_costs.len(), k);
    let drawn = robust.draw(
        world_seed(5, chosen.generation - 1),
        0,
        &task.sim,
        m.nbody(),
        m.nq(),
    );
    let out = stdout_of(
        hyq()
            .arg("replay")
            .arg(&dir)
            .args(["--backend", "cpu", "--balance", "0"])
            .args(["--friction", &drawn.friction.to_string()])
            .args(["--stiffness", &drawn.contact_stiffness.to_string()])
            .args(["--damping", &drawn.contact_damping.to_string()])
            .args(["--trunk-mass-scale", &drawn.trunk_mass_scale.to_string()])
            .args(["--effort-scale", &drawn.effort_scale.to_string()])
            .args(["--delay-steps", &drawn.delay_steps.to_string()]),
    );
    assert!(
        out.contains(&format!("cost {:.4}", chosen.world_costs[0])),
        "{out}\nexpected cost {:.4}",
        chosen.world_costs[0]
    );
}

#[test]
fn resume_after_an_interrupt_is_bit_identical_with_randomised_worlds() {
    let task = short_robust_rear(all_ranges(3), 40);
    let opts = |out| run_options(&task, out, 3, 4);
    let mut be = CpuBackend::new(2).unwrap();
    let straight = run::optimize(
        &opts(tmpdir("robust-resume-straight")),
        &mut be,
        &mut |_, _| true,
    )
    .unwrap();
    let dir = tmpdir("robust-resume");
    run::optimize(&opts(dir.clone()), &mut be, &mut |row, _| {
        row.generation < 4
    })
    .unwrap();
    assert!(!dir.join("robustness.json").exists());
    let mut be1 = CpuBackend::new(1).unwrap();
    let done = run::resume(&dir, &mut be1, &mut |_, _| true).unwrap();
    assert_same_checkpoint(&straight.checkpoint, &done.checkpoint);
    // The held-out report of both is the same, world by world.
    let a = run::robustness::load_report(&straight.dir.join("robustness.json")).unwrap();
    let b = run::robustness::load_report(&dir.join("robustness.json")).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.worlds, 4);
}

fn summary_with(f: impl FnOnce(&mut RolloutSummary)) -> (Problem, RolloutSummary) {
    let p = Problem::new(&Task::load("rear").unwrap()).unwrap();
    let c = p.initial_params();
    let (mut s, _) = rollout_in(&p, &p.system, &c, None);
    f(&mut s);
    (p, s)
}

fn check<'a>(
    r: &'a hyq_gpu::task::success::SuccessReport,
    name: &str,
) -> &'a hyq_gpu::task::success::Check {
    r.checks
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no check '{name}' in {r}"))
}

#[test]
fn a_motion_leaning_on_the_stops_jumping_or_landing_hard_is_not_a_success() {
    let (p, s) = summary_with(|_| {});
    assert!(s.late_limit_seconds == 0.0 && s.support_flight_seconds == 0.0);
    let r = judge(&p, &s, None);
    assert!(check(&r, "within joint limits").pass);
    assert!(check(&r, "support feet down").pass);
    assert!(check(&r, "peak foot force").pass, "{r}");
    let (p, s) = summary_with(|s| s.late_limit_seconds = 0.001);
    assert!(!check(&judge(&p, &s, None), "within joint limits").pass);
    let (p, s) = summary_with(|s| s.support_flight_seconds = 0.001);
    assert!(!check(&judge(&p, &s, None), "support feet down").pass);
    let limit = Task::load("rear").unwrap().success.max_foot_force.unwrap();
    let (p, s) = summary_with(|s| s.peak_foot_force = limit + 0.5);
    assert!(!check(&judge(&p, &s, None), "peak foot force").pass);
}

#[test]
fn a_standing_robot_keeps_its_hind_feet_down_and_its_foot_forces_near_its_weight() {
    // Holding the pose: the support feet never leave the ground, no joint leaves its range, and
    // the largest foot force is about a quarter of the weight (80 kg), independent of the code.
    let p = Problem::new(&short_rear(None)).unwrap();
    let (s, _) = rollout_in(&p, &p.system, &p.initial_params(), None);
    assert_eq!(s.support_flight_seconds, 0.0);
    assert_eq!(s.late_limit_seconds, 0.0);
    let quarter = 80.51 * 9.81 / 4.0;
    assert!(
        s.peak_foot_force > 0.8 * quarter && s.peak_foot_force < 1.6 * quarter,
        "{} N",
        s.peak_foot_force
    );
}

#[test]
fn a_finished_robust_run_writes_its_held_out_report_and_evaluate_and_plot_read_it() {
    let d = tmpdir("robust-holdout");
    let file = d.join("task.toml");
    std::fs::write(&file, short_rear(Some(all_ranges(2))).to_toml()).unwrap();
    let dir = d.join("run");
    let out = stdout_of(
        brief_optimize()
            .args(["--backend", "cpu", "--holdout", "6", "--task"])
            .arg(&file)
            .arg("--out")
            .arg(&dir),
    );
    assert!(out.contains("held-out worlds"), "{out}");
    let report = run::robustness::load_report(&dir.join("robustness.json")).unwrap();
    assert_eq!(report.worlds, 6);
    assert_eq!(report.outcomes.len(), 6);
    assert_eq!(
        report.successes,
        report.outcomes.iter().filter(|o| o.success).count()
    );
    assert_eq!(report.bins.len(), 12);
    for b in &report.bins {
        assert_eq!(b.worlds.iter().sum::<usize>(), 6, "{}", b.parameter);
    }
    // A failed world names at least one check that ran and failed.
    for o in &report.outcomes {
        assert_eq!(o.success, o.failed.is_empty(), "{o:?}");
    }
    // evaluate: the same worlds again give the same report; wider ranges a report of their own.
    stdout_of(
        hyq()
            .arg("evaluate")
            .arg(&dir)
            .args(["--worlds", "6", "--backend", "cpu"]),
    );
    assert_eq!(
        run::robustness::load_report(&dir.join("robustness.json")).unwrap(),
        report
    );
    let wide = d.join("wide.toml");
    std::fs::write(&wide, "friction = [0.2, 1.5]\ndelay_steps = [0, 20]\n").unwrap();
    let out = stdout_of(
        hyq()
            .arg("evaluate")
            .arg(&dir)
            .args(["--worlds", "5", "--backend", "cpu", "--ranges"])
            .arg(&wide),
    );
    assert!(out.contains("robustness-wide.json"), "{out}");
    // --substeps judges the same worlds at another physics step, and the report names the step
    // (a world whose verdict changes with the step is the integrator's, not the motion's).
    let run_task = run::load_run_task(&dir).unwrap();
    let sim = &run_task.sim;
    assert_eq!(
        report.physics_step,
        Some(sim.dt / sim.substeps as f64),
        "the run's own step"
    );
    let fine = d.join("fine.json");
    let out = stdout_of(
        hyq()
            .arg("evaluate")
            .arg(&dir)
            .args(["--worlds", "6", "--backend", "cpu", "--substeps"])
            .arg((4 * sim.substeps).to_string())
            .arg("--out")
            .arg(&fine),
    );
    assert!(out.contains("physics step"), "{out}");
    let fine = run::robustness::load_report(&fine).unwrap();
    assert_eq!(fine.physics_step, Some(sim.dt / (4 * sim.substeps) as f64));
    for (a, b) in fine.outcomes.iter().zip(&report.outcomes) {
        assert_eq!(a.params, b.params, "the same worlds");
    }
    let (code, err) = failure_of(hyq().arg("evaluate").arg(&dir).args(["--substeps", "0"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--substeps"), "{err}");
    // A step past the stable one is refused as the task's would be, naming the flag.
    let limit =
        hyq_gpu::task::step_check::task_step_limit(&run_task, &run_task.load_model().unwrap());
    let coarse = ((sim.dt / limit.step).ceil() as usize)
        .saturating_sub(1)
        .max(1);
    assert!(
        sim.dt / coarse as f64 > limit.step,
        "{coarse} substeps, {limit:?}"
    );
    let (code, err) = failure_of(
        hyq()
            .arg("evaluate")
            .arg(&dir)
            .args(["--substeps", &coarse.to_string()]),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--substeps") && err.contains("past the largest stable"),
        "{err}"
    );
    let w = run::robustness::load_report(&dir.join("robustness-wide.json")).unwrap();
    assert_eq!(w.worlds, 5);
    assert_eq!(w.bins.len(), 2);
    // Ranges relative to the robot's weight, as in a task file, resolve for the run's robot
    // (HyQ2Max: 790 N, so 5e4 and 2e5 N/m); a bad one is refused naming the file's line.
    let relative = d.join("relative.toml");
    let evaluate_ranges = |text: &str| {
        std::fs::write(&relative, text).unwrap();
        let mut cmd = hyq();
        cmd.arg("evaluate")
            .arg(&dir)
            .args(["--worlds", "2", "--backend", "cpu", "--ranges"])
            .arg(&relative);
        cmd
    };
    stdout_of(&mut evaluate_ranges(
        "[robust]\ncontact_stiffness = [{ weight = 63.3069 }, { weight = 253.2277 }]\n",
    ));
    let r = run::robustness::load_report(&dir.join("robustness-relative.json")).unwrap();
    let [lo, hi] = r.ranges.contact_stiffness.unwrap();
    assert!(
        (lo / 5e4 - 1.0).abs() < 1e-3 && (hi / 2e5 - 1.0).abs() < 1e-3,
        "{lo} {hi}"
    );
    let (code, err) = failure_of(&mut evaluate_ranges(
        "[robust]\nfriction = [0.6, 1.2]\ncontact_stiffness = [{ weight = 253.2 }, { weight = 63.3 }]\n",
    ));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("line 3: robust.contact_stiffness"), "{err}");
    let (code, err) = failure_of(&mut evaluate_ranges(
        "[robust]\nfriction = [0.6, 1.2]\nfrction = [{ weight = 1.0 }, { weight = 2.0 }]\n",
    ));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("line 3") && err.contains("frction"), "{err}");
    // replay in the worst held-out world; plot draws the robustness figure.
    stdout_of(hyq().arg("replay").arg(&dir).args([
        "--backend",
        "cpu",
        "--balance",
        "0",
        "--holdout-world",
        "3",
    ]));
    let (code, err) = failure_of(hyq().arg("replay").arg(&dir).args([
        "--backend",
        "cpu",
        "--holdout-world",
        "6",
    ]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("holds 6 worlds"), "{err}");
    stdout_of(hyq().arg("plot").arg(&dir));
    assert!(dir.join("plots/robustness.png").is_file());
}

#[test]
fn bad_robust_tables_exit_2_naming_the_field_and_its_line_and_write_nothing() {
    let d = tmpdir("robust-bad");
    let base = short_rear(None).to_toml();
    for (table, field) in [
        ("scenarios = 0\n", "robust.scenarios"),
        ("friction = [1.2, 0.6]\n", "robust.friction"),
        (
            "contact_stiffness = [-1.0, 2e5]\n",
            "robust.contact_stiffness",
        ),
        (
            "trunk_mass_scale = [-0.5, 1.0]\n",
            "robust.trunk_mass_scale",
        ),
        ("link_mass_scale = [-0.1, 1.0]\n", "robust.link_mass_scale"),
        ("delay_steps = [0, 300]\n", "robust.delay_steps"),
        ("alpha = 0.0\n", "robust.alpha"),
        ("failure_penalty = -5.0\n", "robust.failure_penalty"),
        ("frictoin = [0.6, 1.2]\n", "frictoin"),
    ] {
        let file = d.join("task.toml");
        let text = format!("{base}\n[robust]\nscenarios = 4\n{table}");
        // The bad line is the last one (a repeated `scenarios` replaces the first).
        let text = if table.starts_with("scenarios") {
            text.replace("scenarios = 4\n", "")
        } else {
            text
        };
        let line = text.lines().count();
        std::fs::write(&file, &text).unwrap();
        let out = d.join("run");
        let (code, err) = optimize_task_file(&file, &out);
        assert_eq!(code, 2, "{table}: {err}");
        assert!(err.contains(field), "{table}: {err}");
        assert!(
            err.contains(&format!("line {line}")),
            "{table}: line {line}: {err}"
        );
        assert!(!out.exists(), "{table}: a run directory was written");
    }
    // --worlds on a task without ranges, and out of range.
    let (code, err) = failure_of(
        hyq()
            .args(["optimize", "--backend", "cpu", "--worlds", "4", "--task"])
            .arg({
                let f = d.join("plain.toml");
                std::fs::write(&f, &base).unwrap();
                f
            })
            .arg("--out")
            .arg(d.join("run2")),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no [robust] ranges"), "{err}");
    let (code, _) = failure_of(hyq().args(["optimize", "--worlds", "0"]));
    assert_eq!(code, 2);
}

/// Regression: the held-out report counted the balancing hold as failed in every world whose
/// motion had already failed at T (the hold is not run then), so "upright for 2 s after T failed
/// in 200 worlds" hid where the motion really failed.
#[test]
fn a_world_that_fails_at_t_does_not_count_as_failing_the_balancing_hold() {
    let mut task = Task::load("recover").unwrap();
    task.scenario.phases[0].duration = 0.3;
    task.scenario.phases[1].duration = 0.1;
    task.policy.horizon = 0.2;
    task.success.balance_seconds = Some(0.2);
    let ranges = task.robust.clone().unwrap();
    let p = Problem::new(&task).unwrap();
    let mut cpu = CpuBackend::new(2).unwrap();
    let report =
        run::evaluate_robustness(&p, &mut cpu, &p.initial_params(), &ranges, 4, 5).unwrap();
    for o in &report.outcomes {
        // Half a second after the start of a fall the robot is nowhere near standing.
        assert!(!o.success);
        assert!(
            !o.failed.iter().any(|c| c.starts_with("upright")),
            "{:?}",
            o.failed
        );
        assert!(!o.failed.is_empty());
    }
    assert!(
        !report
            .failures_per_check
            .keys()
            .any(|c| c.starts_with("upright")),
        "{:?}",
        report.failures_per_check
    );
}

#[test]
fn the_pose_excess_cost_counts_the_final_pose_beyond_the_success_tolerances() {
    // The bug: recover's nominal search stalled at stances pitched 4.9 and 7.7 deg against a
    // 3 deg tolerance, which its 1000 rad^-2 pitch cost priced at 7 and 18. The pose is read here
    // from the recorded last sample, the tolerances set so that each binds.
    let mut task = short_rear(None);
    task.goal.roll_deg = 0.0;
    task.goal.pitch_deg = 0.0;
    task.success.roll_tolerance_deg = Some(1e-3);
    task.success.pitch_tolerance_deg = Some(1e-3);
    task.success.height_tolerance = Some(1e-3);
    task.cost.pose_excess = 10.0;
    let p = Problem::new(&task).unwrap();
    let mut traj = hyq_gpu::sim::Trajectory::default();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), Some(&mut traj));
    let last = traj.samples.last().unwrap();
    let (roll, pitch) = (last.base_rpy[0].to_degrees(), last.base_rpy[1].to_degrees());
    let dz = last.base_pos[2] - task.goal.height;
    assert!(roll.abs() > 2e-3 && pitch.abs() > 2e-3 && dz.abs() > 2e-3);
    let expected =
        10.0 * ((roll.abs() / 1e-3 - 1.0) + (pitch.abs() / 1e-3 - 1.0) + (dz.abs() / 1e-3 - 1.0));
    assert!(
        (s.terms.pose_excess - expected).abs() <= 1e-3 * expected,
        "{} against {expected}",
        s.terms.pose_excess
    );
    assert!(s.cost >= s.terms.pose_excess);
    // Within the tolerances it costs nothing; without its weight, nothing.
    task.success.roll_tolerance_deg = Some(roll.abs() + 1.0);
    task.success.pitch_tolerance_deg = Some(pitch.abs() + 1.0);
    task.success.height_tolerance = Some(dz.abs() + 0.01);
    let p = Problem::new(&task).unwrap();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), None);
    assert_eq!(s.terms.pose_excess, 0.0);
    // With a margin it counts from that share of each tolerance inside it: the same pose, now
    // beyond 0.3 of tolerances it is within (a rear 2.9 deg off passes, and fails a little
    // heavier).
    task.cost.pose_margin = 0.7;
    let p = Problem::new(&task).unwrap();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), None);
    let from = |e: f64, tol: f64| (e.abs() / tol - 0.3).max(0.0);
    let expected = 10.0
        * (from(roll, roll.abs() + 1.0)
            + from(pitch, pitch.abs() + 1.0)
            + from(dz, dz.abs() + 0.01));
    assert!(expected > 0.0, "the margin binds");
    assert!(
        (s.terms.pose_excess - expected).abs() <= 1e-3 * expected,
        "{} against {expected} with the margin",
        s.terms.pose_excess
    );
    task.cost.pose_margin = 0.0;
    task.success.roll_tolerance_deg = Some(1e-3);
    task.cost.pose_excess = 0.0;
    let p = Problem::new(&task).unwrap();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), None);
    assert_eq!(s.terms.pose_excess, 0.0);
}

#[test]
fn recover_thrown_through_the_goal_at_t_is_not_at_rest_over_the_still_window() {
    // Regression: recover's kept motions sat on the ground until 0.5 s before T, then stood up
    // at up to 1.4 m/s and swept through 0.61 m at T with |v| 0.08 m/s: every check at T passed.
    let mut task = Task::load("recover").unwrap();
    let p = Problem::new(&task).unwrap();
    let (mut s, _) = rollout_in(&p, &p.system, &p.initial_params(), None);
    s.final_linear_velocity = [0.05, 0.0, 0.03];
    s.final_angular_velocity = [0.0, 0.0, 0.0];
    s.still_linear_velocity = 1.4;
    s.still_angular_velocity = 0.01;
    task.success.still_window = 0.0;
    let at_t = Problem::new(&task).unwrap();
    assert!(check(&judge(&at_t, &s, None), "|v| at T").pass);
    task.success.still_window = 0.5;
    task.success.max_angular_velocity = Some(0.5);
    let still = Problem::new(&task).unwrap();
    let r = judge(&still, &s, None);
    let v = check(&r, "|v| over the last 0.5 s");
    assert!(!v.pass && v.value == "1.400 m/s", "{r}");
    assert!(check(&r, "|omega| over the last 0.5 s").pass, "{r}");
}

#[test]
fn still_window_peaks_are_the_largest_trunk_speeds_of_the_recorded_window() {
    let mut task = short_rear(None);
    task.success.still_window = 0.1;
    let p = Problem::new(&task).unwrap();
    let n = p.system.still_steps;
    assert_eq!(n, 100);
    let dt = p.system.cfg.dt as f64;
    for amplitude in [0.2, -0.4] {
        let c = &offset_candidate(&p, amplitude);
        let mut traj = hyq_gpu::sim::Trajectory::default();
        let (s, _) = rollout_in(&p, &p.system, c, Some(&mut traj));
        let samples = &traj.samples;
        assert_eq!(samples.len(), p.system.steps);
        // The trunk's speed by finite differences of its recorded positions, an independent
        // estimate (the mean over the step's substeps).
        let fd_peak = (samples.len() - n..samples.len())
            .map(|k| {
                let (a, b) = (samples[k - 1].base_pos, samples[k].base_pos);
                ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt() / dt
            })
            .fold(0.0, f64::max);
        assert!(fd_peak > 0.05, "the candidate moves ({fd_peak})");
        assert!(
            (s.still_linear_velocity - fd_peak).abs() <= 0.1 * fd_peak + 0.02,
            "peak {} against finite differences {fd_peak}",
            s.still_linear_velocity
        );
        let final_v = s
            .final_linear_velocity
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt();
        assert!(s.still_linear_velocity >= final_v - 1e-6);
    }
}

#[test]
fn the_limit_cost_counts_the_joint_steps_within_its_margin_of_a_limit() {
    let mut task = short_rear(None);
    task.cost.limit_margin = 0.3;
    let p = Problem::new(&task).unwrap();
    let dt = p.system.cfg.dt as f64;
    let c = &offset_candidate(&p, 0.6);
    let mut traj = hyq_gpu::sim::Trajectory::default();
    let (s, _) = rollout_in(&p, &p.system, c, Some(&mut traj));
    let (mut near, mut beyond) = (0usize, 0usize);
    for sample in &traj.samples {
        for (j, joint) in p.system.model.joints.iter().enumerate() {
            let q = sample.q[j] as f32;
            let (lo, hi) = (joint.lower as f32, joint.upper as f32);
            near += usize::from(q < lo + 0.3 || q > hi - 0.3);
            beyond += usize::from(q < lo || q > hi);
        }
    }
    assert!(
        near > beyond,
        "the candidate comes near its limits ({near}, {beyond})"
    );
    let w = task.cost.limit_violation;
    assert!((s.terms.limit_violation - w * near as f64 * dt).abs() <= 1e-9 * w);
    // The report and the success check count the limits themselves.
    assert!((s.limit_violation_seconds - beyond as f64 * dt).abs() <= 1e-12);
}

#[test]
fn the_failure_penalty_adds_to_the_ranked_cost_per_share_of_worlds_failed() {
    // A 0.3 s rear fails every world: with a penalty each candidate's ranked cost is its
    // aggregate plus the whole penalty (the same candidates meet the same worlds in generation 1).
    let first_generation = |penalty: f64, name: &str| {
        let mut ranges = all_ranges(3);
        ranges.failure_penalty = penalty;
        let opts = OptimizeOptions {
            task: short_robust_rear(ranges, 12),
            out: tmpdir(name),
            seed: 5,
            force: true,
            stop_on_success: false,
            active_cma: true,
            holdout: 0,
            initial_params: None,
        };
        let mut be = CpuBackend::new(2).unwrap();
        let done = run::optimize(&opts, &mut be, &mut |_, _| true).unwrap();
        let row = done.checkpoint.rows[0].clone();
        assert_eq!(row.success_rate, 0.0);
        (row.best, row.median)
    };
    let (best, median) = first_generation(0.0, "penalty-none");
    let (best_p, median_p) = first_generation(1.0e4, "penalty");
    assert!(
        (best_p - (best + 1.0e4)).abs() <= 1e-9 * 1.0e4,
        "{best} {best_p}"
    );
    assert!((median_p - (median + 1.0e4)).abs() <= 1e-9 * 1.0e4);
}

/// The short rear judged only on staying finite and within the joint limits: a candidate near
/// the standing pose passes every world.
fn easy_rear(k: usize, validation: usize) -> Task {
    let mut task = short_rear(Some(all_ranges(k)));
    clear_success_checks(&mut task);
    task.search.population = 4;
    task.search.validation_worlds = validation;
    task.search.confirmation_worlds = 0;
    task
}

#[test]
fn validation_worlds_judge_the_kept_candidate_count_in_the_budget_and_stop_the_run() {
    let mut task = easy_rear(3, 5);
    task.search.max_evals = 100;
    let opts = OptimizeOptions {
        task,
        out: tmpdir("validation-stop"),
        seed: 4,
        force: true,
        stop_on_success: true,
        active_cma: true,
        holdout: 0,
        initial_params: None,
    };
    let mut be = CpuBackend::new(2).unwrap();
    let done = run::optimize(&opts, &mut be, &mut |_, _| true).unwrap();
    let ck = &done.checkpoint;
    assert_eq!(ck.rows.len(), 1, "{:?}", ck.stop_reason);
    assert_eq!(ck.extra_rollouts, 5);
    // 4 candidates in 3 worlds, then the best in the 5 validation worlds.
    assert_eq!(ck.rows[0].rollouts, 4 * 3 + 5);
    assert_eq!(ck.rows[0].validation_rate, Some(1.0));
    let chosen = ck.chosen.as_ref().unwrap();
    assert_eq!(chosen.validation_rate, Some(1.0));
    assert!(chosen.success);
    let reason = ck.stop_reason.as_deref().unwrap();
    assert!(
        reason.contains("of 5 validation worlds after 17 rollouts"),
        "{reason}"
    );
    let csv = std::fs::read_to_string(done.dir.join("generations.csv")).unwrap();
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .ends_with(",validation_rate,stage,confirmation_rate")
    );
    assert!(
        csv.lines().nth(1).unwrap().ends_with(",1.0000,0,NaN"),
        "{csv}"
    );
}

#[test]
fn resume_is_bit_identical_with_validation_worlds() {
    let mut task = easy_rear(2, 3);
    task.search.max_evals = 60;
    let opts = |out| run_options(&task, out, 6, 0);
    let mut be = CpuBackend::new(2).unwrap();
    let straight = run::optimize(
        &opts(tmpdir("validation-straight")),
        &mut be,
        &mut |_, _| true,
    )
    .unwrap();
    let ck = &straight.checkpoint;
    // Every generation passes its worlds, so every generation's best is validated.
    assert!(ck.rows.len() >= 3);
    assert_eq!(ck.extra_rollouts, 3 * ck.rows.len());
    let last = ck.rows.last().unwrap();
    assert_eq!(last.rollouts, ck.rows.len() * (4 * 2 + 3));
    // The budget stops the run within one generation of it.
    assert!(
        last.rollouts >= 60 && last.rollouts < 60 + 4 * 2 + 3,
        "{}",
        last.rollouts
    );
    let dir = tmpdir("validation-resumed");
    run::optimize(&opts(dir.clone()), &mut be, &mut |row, _| {
        row.generation < 2
    })
    .unwrap();
    let mut be1 = CpuBackend::new(1).unwrap();
    let done = run::resume(&dir, &mut be1, &mut |_, _| true).unwrap();
    assert_same_checkpoint(&straight.checkpoint, &done.checkpoint);
}

#[test]
fn a_validated_candidate_beats_any_unvalidated_one_then_the_higher_rate_then_the_lower_cost() {
    let (p, s) = summary_with(|_| {});
    let chosen = |rate: f64, validation: Option<f64>, cost: f64| run::Chosen {
        params: p.initial_params(),
        cost,
        rollouts: 1,
        generation: 1,
        success: false,
        success_rate: rate,
        world_costs: vec![cost],
        summary: s.clone(),
        validation_rate: validation,
        confirmation_rate: None,
    };
    assert!(chosen(0.5, Some(0.2), 9.0).beats(&chosen(1.0, None, 1.0)));
    assert!(chosen(0.5, Some(0.7), 9.0).beats(&chosen(1.0, Some(0.6), 1.0)));
    assert!(chosen(0.5, Some(0.7), 1.0).beats(&chosen(1.0, Some(0.7), 2.0)));
    assert!(!chosen(0.5, Some(0.7), 2.0).beats(&chosen(1.0, Some(0.7), 2.0)));
    assert!(chosen(0.75, None, 9.0).beats(&chosen(0.5, None, 1.0)));
}

#[test]
fn a_negative_still_window_or_limit_margin_or_a_window_past_the_horizon_exits_2_naming_it() {
    let d = tmpdir("still-bad");
    type Edit = fn(&mut Task);
    let edits: [(&str, Edit); 3] = [
        ("success.still_window", |t| t.success.still_window = -0.1),
        ("success.still_window", |t| t.success.still_window = 10.0),
        ("cost.limit_margin", |t| t.cost.limit_margin = -0.01),
    ];
    for (field, edit) in edits {
        let mut task = short_rear(None);
        edit(&mut task);
        assert_refused_naming(&task, field, &d);
    }
}

#[test]
fn a_support_foot_skimming_the_ground_costs_its_seconds_off_not_only_its_height() {
    // The bug: `support_lift` weighs the height, so a hind foot hovering a fraction of a millimetre
    // above the ground for half a second cost next to nothing and failed the success check. The
    // flight term counts the seconds, here checked against the feet's recorded contact forces.
    let mut task = short_rear(None);
    task.cost.support_flight = 1000.0;
    let p = Problem::new(&task).unwrap();
    let dt = p.system.cfg.dt as f64;
    let c = &offset_candidate(&p, 0.6);
    let mut traj = hyq_gpu::sim::Trajectory::default();
    let (s, _) = rollout_in(&p, &p.system, c, Some(&mut traj));
    let sys = &p.system;
    let hind: Vec<usize> = (0..sys.feet.len())
        .filter(|&i| sys.support_feet.contains(&sys.feet[i]))
        .collect();
    assert_eq!(hind.len(), 2, "rear's support feet are the hind feet");
    let unloaded: usize = traj
        .samples
        .iter()
        .map(|sample| {
            hind.iter()
                .filter(|&&f| sample.foot_forces[f] == [0.0; 3])
                .count()
        })
        .sum();
    assert!(
        unloaded > 20,
        "the candidate lifts a hind foot ({unloaded} steps)"
    );
    let seconds = s.terms.support_flight / task.cost.support_flight;
    assert!(
        (seconds - unloaded as f64 * dt).abs() <= 0.05 * unloaded as f64 * dt + 2.0 * dt,
        "{seconds} s off against {} s unloaded",
        unloaded as f64 * dt
    );
    assert_eq!(seconds, s.support_flight_seconds);
}

#[test]
fn the_friction_cost_is_the_tangential_force_beyond_the_ratio_of_the_normal_one() {
    // Checked against the feet's recorded contact forces on flat ground (normal z), computed here.
    let mut task = short_rear(None);
    task.cost.friction_excess = 1000.0;
    task.cost.friction_ratio = 0.1;
    let p = Problem::new(&task).unwrap();
    let dt = p.system.cfg.dt as f64;
    let c = &offset_candidate(&p, 0.3);
    let mut traj = hyq_gpu::sim::Trajectory::default();
    let (s, _) = rollout_in(&p, &p.system, c, Some(&mut traj));
    let weight = 80.51 * 9.81;
    let excess: f64 = traj
        .samples
        .iter()
        .flat_map(|sample| sample.foot_forces.iter())
        .map(|f| (f[0].hypot(f[1]) - 0.1 * f[2]).max(0.0))
        .sum::<f64>()
        * dt
        / weight;
    assert!(excess > 1e-3, "the feet push sideways ({excess})");
    let term = s.terms.friction_excess / task.cost.friction_excess;
    assert!(
        (term - excess).abs() <= 0.02 * excess,
        "friction term {term} s against {excess} s from the recorded forces"
    );
    // Off without its weight.
    task.cost.friction_excess = 0.0;
    let p = Problem::new(&task).unwrap();
    assert_eq!(
        rollout_in(&p, &p.system, c, None).0.terms.friction_excess,
        0.0
    );
}

#[test]
fn the_peak_foot_force_cost_counts_the_peak_the_success_check_judges() {
    // The bug: the foot-force cost integrates the excess, so a 1 ms spike of 4.8 kN against a
    // 3 kN limit cost 0.6 and failed the check; the peak term sees it. The peak is found here
    // from the recorded foot forces.
    let mut task = short_rear(None);
    task.success.max_foot_force = Some(150.0);
    task.cost.foot_force_peak = 1000.0;
    let p = Problem::new(&task).unwrap();
    let mut traj = hyq_gpu::sim::Trajectory::default();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), Some(&mut traj));
    let peak = traj
        .samples
        .iter()
        .flat_map(|sample| sample.foot_forces.iter())
        .map(|f| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt())
        .fold(0.0, f64::max);
    assert!(peak > 150.0, "the limit binds ({peak} N)");
    let expected = 1000.0 * (peak / 150.0 - 1.0);
    assert!(
        (s.terms.foot_force_peak - expected).abs() <= 1e-4 * expected,
        "{} against {expected}",
        s.terms.foot_force_peak
    );
}

#[test]
fn the_still_peak_cost_counts_the_peak_speed_the_still_window_check_judges() {
    // The bug: recover's settle cost is a mean square over the window, so stances still moving at
    // 0.45 to 1.1 m/s in the last 0.5 s cost under 25 and failed the 0.1 m/s check. The peak is
    // found here from the recorded trunk positions (finite differences over 1 ms steps).
    let mut task = short_rear(None);
    task.success.still_window = 0.1;
    task.success.max_linear_velocity = Some(0.02);
    task.success.max_angular_velocity = None;
    task.cost.still_peak = 100.0;
    let p = Problem::new(&task).unwrap();
    let mut traj = hyq_gpu::sim::Trajectory::default();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), Some(&mut traj));
    let end = traj.samples.last().unwrap().time;
    let window: Vec<_> = traj
        .samples
        .iter()
        .filter(|x| x.time >= end - 0.1 - 1.5e-3)
        .collect();
    let peak = window
        .windows(2)
        .map(|w| {
            let d: Vec<f64> = (0..3)
                .map(|k| w[1].base_pos[k] - w[0].base_pos[k])
                .collect();
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() / (w[1].time - w[0].time)
        })
        .fold(0.0, f64::max);
    assert!(peak > 0.05, "the limit binds ({peak} m/s)");
    let expected = 100.0 * (peak / 0.02 - 1.0);
    assert!(
        (s.terms.still_peak - expected).abs() <= 0.05 * expected,
        "{} against {expected}",
        s.terms.still_peak
    );
    // It is part of the cost, and nothing without its weight.
    assert!(s.cost >= s.terms.still_peak);
    // With a margin it counts from that share of the limit below it: the kept recovers of seeds
    // 1, 2 and 5 failed held-out worlds at 0.101 to 0.112 m/s against the 0.1 m/s check.
    task.cost.still_margin = 0.5;
    let p = Problem::new(&task).unwrap();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), None);
    let expected = 100.0 * (peak / 0.02 - 0.5);
    assert!(
        (s.terms.still_peak - expected).abs() <= 0.05 * expected,
        "{} against {expected} with the margin",
        s.terms.still_peak
    );
    task.cost.still_peak = 0.0;
    let p = Problem::new(&task).unwrap();
    let (s, _) = rollout_in(&p, &p.system, &offset_candidate(&p, 0.3), None);
    assert_eq!(s.terms.still_peak, 0.0);
}

#[test]
fn redraw_every_keeps_a_generations_worlds_for_that_many_generations() {
    let p = Problem::new(&short_rear(None)).unwrap();
    let frictions = |every: usize, generation: usize| -> Vec<f32> {
        let mut r = flag_ranges(3);
        r.redraw_every = every;
        run::generation_worlds(&p, &r, 5, generation, LaneWidth::detect())
            .unwrap()
            .iter()
            .map(|w| w.cfg.contact.friction)
            .collect()
    };
    // Every generation its own draw (the default), every two generations, or one for the run.
    assert_ne!(frictions(1, 0), frictions(1, 1));
    assert_eq!(frictions(2, 0), frictions(2, 1));
    assert_eq!(frictions(2, 2), frictions(2, 3));
    assert_ne!(frictions(2, 1), frictions(2, 2));
    assert_eq!(
        frictions(2, 2),
        frictions(1, 1),
        "epoch 1 is generation 1's draw"
    );
    assert_eq!(frictions(0, 0), frictions(0, 57));
    assert_eq!(RobustSpec::nominal().redraw_every, 1);
}

/// What `validate` says of `task` (empty where it passes).
fn validation_error(task: &Task) -> String {
    task.validate()
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default()
}

#[test]
fn a_friction_cost_without_its_ratio_is_refused_not_silently_off() {
    let mut task = short_rear(None);
    task.cost.friction_excess = 1000.0;
    let err = validation_error(&task);
    assert!(err.contains("cost.friction_ratio"), "{err}");
    task.cost.friction_ratio = 0.5;
    assert!(task.validate().is_ok());
}

/// A cost margin (a share of the limits it counts from) is refused at the whole limit or more and
/// below 0, naming `field`, and accepted at half.
fn assert_margin_refused_outside_0_to_1(field: &str, negative: f64, set: fn(&mut Task, f64)) {
    let mut task = short_rear(None);
    set(&mut task, 1.0);
    let err = validation_error(&task);
    assert!(err.contains(field), "{err}");
    set(&mut task, negative);
    assert!(task.validate().is_err(), "a negative margin");
    set(&mut task, 0.5);
    assert!(task.validate().is_ok());
}

#[test]
fn a_still_margin_of_the_whole_limit_or_more_is_refused() {
    assert_margin_refused_outside_0_to_1("cost.still_margin", -0.5, |t, m| t.cost.still_margin = m);
}

#[test]
fn a_pose_margin_of_the_whole_tolerance_or_more_is_refused() {
    assert_margin_refused_outside_0_to_1("cost.pose_margin", -0.1, |t, m| t.cost.pose_margin = m);
}

#[test]
fn keep_mean_keeps_a_mean_of_cma_es_and_does_not_tell_cma_es_of_it() {
    // The first 3 generations of the short rear in 3 worlds, with and without the mean judged.
    let three_generations = |keep_mean: bool, name: &str| {
        let mut robust = all_ranges(3);
        robust.keep_mean = keep_mean;
        let task = short_robust_rear(robust, 300);
        let mut be = CpuBackend::new(2).unwrap();
        let mut seen: Vec<run::Checkpoint> = vec![];
        let done = run::optimize(
            &run_options(&task, tmpdir(name), 8, 0),
            &mut be,
            &mut |row, ck| {
                seen.push(ck.clone());
                row.generation < 3
            },
        )
        .unwrap();
        (done, seen)
    };
    let (samples_only, plain) = three_generations(false, "keep-mean-off");
    let (with_mean, means) = three_generations(true, "keep-mean-on");
    // CMA-ES sees the same samples and costs: the same means, step sizes and covariances.
    for (a, b) in plain.iter().zip(&means) {
        assert_eq!(a.cma.mean, b.cma.mean);
        assert_eq!(a.cma.sigma, b.cma.sigma);
        assert_eq!(a.cma.cov, b.cma.cov);
    }
    // The mean's 3 rollouts a generation count beside the samples' 4 x 3.
    let ck = &with_mean.checkpoint;
    assert_eq!(ck.extra_rollouts, 3 * 3);
    assert_eq!(ck.rows[2].rollouts, 3 * (4 + 1) * 3);
    // The kept candidate is the mean CMA-ES sampled its generation from: the start for the first,
    // the mean the checkpoint before it holds for the others.
    let task = run::load_run_task(&with_mean.dir).unwrap();
    let kept = ck.chosen.as_ref().unwrap();
    let mean_of = |g: usize| match g {
        1 => Problem::new(&task).unwrap().initial_params(),
        g => means[g - 2].cma.mean.clone(),
    };
    assert_eq!(kept.params, mean_of(kept.generation));
    assert_ne!(
        samples_only.checkpoint.chosen.as_ref().unwrap().params,
        kept.params
    );
    // Resumed, the run ends as one that was not interrupted.
    let mut be = CpuBackend::new(1).unwrap();
    let resumed = run::resume(&with_mean.dir, &mut be, &mut |_, _| true).unwrap();
    let straight = run::optimize(
        &run_options(&task, tmpdir("keep-mean-straight"), 8, 0),
        &mut be,
        &mut |_, _| true,
    )
    .unwrap();
    assert_same_checkpoint(&straight.checkpoint, &resumed.checkpoint);
}
