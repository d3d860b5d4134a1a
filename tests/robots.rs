//! Robot descriptions: the built-ins apply to their URDFs, tasks in terms of the robot resolve
//! to HyQ2Max's numbers unchanged, and a description names what it gets wrong.

use hyq_gpu::Model;
use hyq_gpu::task::Task;

/// Every built-in task, written relative to the robot, resolves on HyQ2Max to the very numbers
/// the task had when it was written in HyQ2Max's (tests/fixtures/hyq2max-tasks: the tasks before
/// they were made relative), so HyQ2Max's runs are unchanged bit for bit.
#[test]
fn builtin_tasks_resolve_to_hyq2max_numbers() {
    for name in ["rear", "recover", "recover-side"] {
        let relative = Task::load(name).unwrap();
        let path = format!("tests/fixtures/hyq2max-tasks/{name}.toml");
        let mut absolute = Task::load(&path).unwrap();
        absolute.base_dir = None;
        let mut relative = relative;
        assert_eq!(
            relative.robot.as_ref().map(|r| r.name.as_str()),
            None,
            "{name}: the built-in task runs on the task's own robot"
        );
        relative.description = absolute.description.clone();
        assert_eq!(relative, absolute, "{name}");
    }
}

#[test]
fn hyq2max_description_is_the_models_own() {
    let m = Model::hyq2max();
    assert_eq!(m.description, "hyq2max");
    assert_eq!(m.foot_spheres().len(), 4);
    assert_eq!(m.mirror_pairs.len(), 6);
}

use std::path::PathBuf;

use hyq_gpu::dynamics::{Control, Data, SimConfig, step};
use hyq_gpu::robot::RobotSpec;
use hyq_gpu::robot::stability::{Springs, stable_step};
use hyq_gpu::sim::{Scenario, initial_state};
use hyq_gpu::task::RobotChoice;
use hyq_gpu::task::problem::Problem;

use crate::common::{example_robots, failure_of, hyq, optimize_task_file, stdout_of, tmpdir};

/// The example-robot-data URDF named `name` (None where they were not fetched; CI requires them).
fn example(name: &str) -> Option<PathBuf> {
    example_robots()
        .into_iter()
        .find(|p| p.file_stem().is_some_and(|s| s == name))
}

/// The built-in description `name` on its example-robot-data URDF (None where not fetched).
fn example_choice(name: &str) -> Option<RobotChoice> {
    example(name).map(|urdf| RobotChoice {
        robot: Some(name.into()),
        urdf: Some(urdf),
    })
}

/// A description with one field changed, applied to HyQ2Max: the error it gives.
fn hyq2max_description_error(edit: impl Fn(&mut RobotSpec)) -> String {
    let mut spec = RobotSpec::builtin("hyq2max").unwrap();
    edit(&mut spec);
    let mut model = Model::hyq2max();
    spec.apply(&mut model).unwrap_err().to_string()
}

#[test]
fn a_description_names_what_it_gets_wrong_with_the_valid_names() {
    let err = hyq2max_description_error(|s| {
        let angle = s.pose.remove("lf_haa_joint").unwrap();
        s.pose.insert("LF_HAA_JOINT".into(), angle);
    });
    for words in [
        "pose names joint 'LF_HAA_JOINT'",
        "case-sensitive: 'lf_haa_joint' is there",
        "its joints: lf_haa_joint, lf_hfe_joint",
    ] {
        assert!(err.contains(words), "{words}: {err}");
    }
    let err = hyq2max_description_error(|s| {
        s.mirror.remove("lh_kfe_joint");
    });
    assert!(
        err.contains("mirror has no partner for joint 'lh_kfe_joint'"),
        "{err}"
    );
    let err = hyq2max_description_error(|s| s.feet[0] = "lf_toe".into());
    assert!(
        err.contains("feet[0] names link 'lf_toe'") && err.contains("its links: trunk"),
        "{err}"
    );
    let m = Model::hyq2max();
    let bare = m
        .frames
        .iter()
        .find(|f| !m.spheres.iter().any(|s| s.link == f.name))
        .unwrap()
        .name
        .clone();
    let err = hyq2max_description_error(|s| s.feet[0] = bare.clone());
    assert!(
        err.contains(&format!("link '{bare}' has no contact sphere")),
        "{err}"
    );
    let err = hyq2max_description_error(|s| {
        s.pose.insert("lf_kfe_joint".into(), 0.5);
    });
    assert!(err.contains("outside the joint's limits"), "{err}");
    let err = hyq2max_description_error(|s| {
        s.limits.insert("lf_knee".into(), [-2.0, 0.0]);
    });
    assert!(
        err.contains("limits names joint 'lf_knee'") && err.contains("its joints: lf_haa_joint"),
        "{err}"
    );
    let err = hyq2max_description_error(|s| {
        s.limits.insert("lf_kfe_joint".into(), [0.0, -2.0]);
    });
    assert!(
        err.contains("limits.lf_kfe_joint = [0, -2]") && err.contains("lower < upper"),
        "{err}"
    );
    // Limits that leave the nominal pose outside: the pose is checked against the new ones.
    let err = hyq2max_description_error(|s| {
        s.limits.insert("lf_kfe_joint".into(), [-1.0, 0.0]);
    });
    assert!(
        err.contains("pose.lf_kfe_joint") && err.contains("outside the joint's limits [-1, 0]"),
        "{err}"
    );
}

/// Solo12's URDF gives every joint +-10 rad: the kept recovers of its description without
/// limits folded the knees to 4.1 rad, the lower leg through the thigh (no self-collision in the
/// simulation). Its description stops the knees at +-3.14 rad; the URDF's other limits stay.
#[test]
#[allow(clippy::approx_constant)] // 3.14 rad is the description's number, not pi
fn solo12_knees_do_not_fold_through_the_thigh() {
    let Some(urdf) = example("solo12") else {
        return;
    };
    let spec = RobotSpec::builtin("solo12").unwrap();
    let mut model = hyq_gpu::urdf::load_from_file(&urdf).unwrap();
    spec.apply(&mut model).unwrap();
    for j in &model.joints {
        let (lower, upper) = if j.name.ends_with("_KFE") {
            (-3.14, 3.14)
        } else {
            (-10.0, 10.0)
        };
        assert_eq!((j.lower, j.upper), (lower, upper), "{}", j.name);
    }
    // And on the command line: a description file whose limits are reversed is refused.
    let d = tmpdir("solo-limits");
    let mut bad = spec.clone();
    bad.limits.insert("HL_KFE".into(), [1.0, -1.0]);
    std::fs::write(d.join("solo.toml"), toml::to_string(&bad).unwrap()).unwrap();
    let (code, err) = failure_of(
        hyq()
            .arg("model")
            .arg(&urdf)
            .arg("--robot")
            .arg(d.join("solo.toml")),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("limits.HL_KFE = [1, -1]"), "{err}");
}

/// The mirror signs: the parameters that hold the nominal pose give every joint its nominal
/// angle on ANYmal C, whose right HAA joints mirror the left ones with a sign flip (a sign-free
/// map would hold the right HAA at the left's angle, and a non-zero HAA pose rolls the robot).
#[test]
fn mirrored_policies_hold_each_robots_nominal_pose_through_the_signs() {
    let Some(choice) = example_choice("anymal_c") else {
        return;
    };
    let mut task = Task::load_on("rear", &choice).unwrap();
    // A pose with the HAA joints splayed, mirrored: left +0.1, right -0.1.
    let mut pose = std::collections::BTreeMap::new();
    for (joint, angle) in [
        ("LF_HAA", 0.1),
        ("RF_HAA", -0.1),
        ("LH_HAA", 0.1),
        ("RH_HAA", -0.1),
    ] {
        pose.insert(joint.to_string(), angle);
    }
    task.scenario.pose = hyq_gpu::task::Pose::Joints(pose);
    task.scenario.phases.clear();
    let problem = Problem::new(&task).unwrap();
    let map = &problem.system.map;
    assert_eq!(map.nparams(), 6 * 16);
    let weights = map.joint_weights(&problem.initial_params());
    for (j, w) in weights.iter().enumerate() {
        let q = problem.initial_pose[j];
        assert!(w.iter().all(|&x| x == q), "joint {j}: {w:?} != {q}");
    }
    assert_eq!(problem.initial_pose[0], 0.1f32 as f64);
    assert_eq!(problem.initial_pose[3], -0.1f32 as f64);
}

/// Regression: ANYmal C's foot links carry six spheres of the shank adapter besides the foot
/// ball, and a task's feet took the first of them, 3.5 cm above the ball, so the hind feet of
/// rear counted as off the ground all along. A foot is its foot sphere: the lowest in the nominal
/// pose.
#[test]
fn anymal_feet_are_its_foot_balls_not_its_shank_adapter() {
    let Some(choice) = example_choice("anymal_c") else {
        return;
    };
    let task = Task::load_on("rear", &choice).unwrap();
    let problem = Problem::new(&task).unwrap();
    let model = &problem.system.model;
    assert_eq!(model.foot_spheres().len(), 4);
    for &s in &problem.system.support_feet {
        let sphere = &model.spheres[s];
        assert!(sphere.is_foot && sphere.radius == 0.03, "{sphere:?}");
    }
    // Standing, the support feet touch the ground (within 1 mm).
    let clearance = problem
        .system
        .sphere_clearance(&problem.system.start, &mut Data::new(model, 1));
    for &s in &problem.system.support_feet {
        assert!(clearance[s] < 1e-3, "sphere {s}: {} m up", clearance[s]);
    }
}

/// The stable-step estimate against the simulation itself: Solo12 (its light feet set the limit;
/// its knee stops as stiff as the built-in tasks make them, in proportion to its gains) comes to
/// rest at 95% of the estimated step and chatters at 150% of it.
#[test]
fn the_stable_step_estimate_separates_steps_at_rest_from_steps_that_chatter() {
    let Some(choice) = example_choice("solo12") else {
        return;
    };
    let model = choice.load_model().unwrap();
    let gains = (model.gains.kp, model.gains.kd);
    let joint_stop = Task::load_on("recover", &choice)
        .unwrap()
        .sim
        .config()
        .joint_stop;
    let cfg = SimConfig::<f64> {
        joint_stop,
        ..SimConfig::default()
    };
    let limit = stable_step(
        &model,
        &Springs {
            contact: &cfg.contact,
            joint_stop: &cfg.joint_stop,
            gains: &[gains],
        },
    );
    assert!(limit.limited_by.contains("FOOT"), "{}", limit.limited_by);
    // The largest step-to-step change of the total normal force over the last 0.2 s, as a share
    // of the weight: a stable stance is at rest, an unstable contact chatters (a unilateral
    // spring cannot grow without bound: the foot bounces off instead).
    let weight = model.total_mass() * 9.81;
    let chatter = |h: f64| {
        let cfg = SimConfig::<f64> {
            dt: h,
            substeps: 1,
            joint_stop,
            ..SimConfig::default()
        };
        let (mut state, pose) = initial_state(&model, &cfg, Scenario::Drop { height: 0.005 });
        let control = Control::pd(pose, gains.0, gains.1);
        let mut data = Data::new(&model, 1);
        let steps = (1.0 / h) as usize;
        let (mut last, mut worst) = (0.0f64, 0.0f64);
        for k in 0..steps {
            if !step(&model, &cfg, &mut state, &control, &mut data) {
                return f64::INFINITY;
            }
            let f = data.total_normal_force;
            if k * 5 >= steps * 4 {
                worst = worst.max((f - last).abs() / weight);
            }
            last = f;
        }
        worst
    };
    assert!(
        chatter(0.95 * limit.step) < 1e-3,
        "at 0.95 x {:.3e} s",
        limit.step
    );
    assert!(
        chatter(1.5 * limit.step) > 0.1,
        "at 1.5 x {:.3e} s",
        limit.step
    );
}

#[test]
fn robot_choices_that_cannot_run_are_refused_with_exit_code_2() {
    let d = tmpdir("robot-choices");
    // A built-in description of a robot that is not embedded, without its URDF.
    let (code, err) = failure_of(hyq().args(["optimize", "--robot", "anymal_c"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("give its path with --urdf PATH"), "{err}");
    // An unknown robot.
    let (code, err) = failure_of(hyq().args(["optimize", "--robot", "spot"]));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("unknown robot 'spot'") && err.contains("hyq2max, hyq, anymal_c, solo12"),
        "{err}"
    );
    // A goal out of reach: 2 m on HyQ2Max, whose trunk reaches 1.33 m at most.
    let mut task = Task::load("rear").unwrap();
    task.goal.height = 2.0;
    std::fs::write(d.join("high.toml"), task.to_toml()).unwrap();
    let (code, err) = optimize_task_file(&d.join("high.toml"), &d.join("run"));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("goal.height = 2 m is out of the robot's reach")
            && err.contains("give a height in (0, 1.333] m"),
        "{err}"
    );
    // A relative quantity where it does not belong.
    let text = hyq_gpu::task::BUILTIN[0]
        .1
        .replace("sigma = 0.1\n", "sigma = { robot = 1.0 }\n");
    std::fs::write(d.join("sigma.toml"), text).unwrap();
    let (code, err) = optimize_task_file(&d.join("sigma.toml"), &d.join("run"));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("policy.sigma = { robot = 1 }"), "{err}");
    // A mesh-only robot without a description: the warning, and the refusal to simulate or
    // optimise (not a fall through the floor).
    let Some(solo) = example("solo12") else {
        return;
    };
    let (code, err) = failure_of(
        hyq()
            .args(["simulate", "--out"])
            .arg(d.join("s.csv"))
            .arg("--urdf")
            .arg(&solo),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the robot has no contact spheres") && err.contains("--robot"),
        "{err}"
    );
    let (code, err) = failure_of(
        hyq()
            .args(["optimize", "--backend", "cpu", "--out"])
            .arg(d.join("solo"))
            .arg("--robot")
            .arg(&solo),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("has no feet") && err.contains("--robot"),
        "{err}"
    );
}

/// The built-in tasks run on every built-in robot: a few rollouts of rear and recover each, with
/// the description's feet in the report and enough substeps for a stable step.
#[test]
fn builtin_tasks_run_on_every_builtin_robot() {
    let d = tmpdir("every-robot");
    for (robot, foot) in [
        ("hyq", "lh_foot"),
        ("anymal_c", "LH_FOOT"),
        ("solo12", "HL_FOOT"),
    ] {
        let Some(urdf) = example(robot) else {
            return;
        };
        for task in ["rear", "recover"] {
            let out = d.join(format!("{robot}-{task}"));
            let text = stdout_of(
                crate::common::brief_optimize()
                    .args([
                        "--backend",
                        "cpu",
                        "--holdout",
                        "0",
                        "--task",
                        task,
                        "--robot",
                        robot,
                    ])
                    .arg("--urdf")
                    .arg(&urdf)
                    .arg("--out")
                    .arg(&out),
            );
            assert!(text.contains(foot), "{robot} {task}: {text}");
            let stored = std::fs::read_to_string(out.join("task.toml")).unwrap();
            assert!(stored.contains(&format!("name = \"{robot}\"")), "{stored}");
        }
    }
}

/// A run on a URDF file keeps a copy of it (and the description in task.toml): replay and export
/// work after the run directory is moved and the URDF deleted, from another working directory;
/// an edited copy is refused.
#[test]
fn a_run_directory_keeps_its_robot_and_works_after_a_move() {
    let d = tmpdir("self-contained");
    let urdf = d.join("my_robot.urdf");
    std::fs::write(&urdf, hyq_gpu::urdf::HYQ2MAX_URDF).unwrap();
    let first = d.join("first");
    stdout_of(
        crate::common::brief_optimize()
            .args(["--backend", "cpu", "--holdout", "0", "--robot"])
            .arg(&urdf)
            .arg("--out")
            .arg(&first),
    );
    let stored = std::fs::read_to_string(first.join("task.toml")).unwrap();
    assert!(stored.contains("model = \"robot.urdf\""), "{stored}");
    let moved = d.join("elsewhere/moved");
    std::fs::create_dir_all(moved.parent().unwrap()).unwrap();
    std::fs::rename(&first, &moved).unwrap();
    std::fs::remove_file(&urdf).unwrap();
    let cwd = d.join("cwd");
    std::fs::create_dir_all(&cwd).unwrap();
    for command in ["replay", "export"] {
        stdout_of(hyq().current_dir(&cwd).arg(command).arg(&moved));
    }
    assert!(moved.join("references.csv").exists());
    // An edited copy is refused like an edited task.toml.
    let copy = moved.join("robot.urdf");
    let text = std::fs::read_to_string(&copy).unwrap();
    std::fs::write(&copy, format!("{text}<!-- edited -->\n")).unwrap();
    let (code, err) = failure_of(hyq().arg("replay").arg(&moved));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("robot.urdf") && err.contains("edited"),
        "{err}"
    );
}

/// The GPU backend on a robot with hundreds of spheres: ANYmal C's 282 (refused before the kernel
/// kept its contact pairs out of private memory and its dispatches within lavapipe's loop limit;
/// before that, minutes on lavapipe without a word) optimises a generation; a robot whose limb
/// branches is refused with the body and what to do; and a GPU that does not finish a dispatch in
/// time is an error naming the time-out, not a silent hang.
#[test]
fn anymal_c_optimizes_on_the_gpu_a_branched_limb_is_refused_and_a_stuck_dispatch_times_out() {
    let mut available = false;
    crate::gpu::with_gpu("gpu-limits", |_| available = true);
    if !available {
        return;
    }
    let d = tmpdir("gpu-limits");
    if let Some(urdf) = example("anymal_c") {
        let out = stdout_of(
            hyq()
                .args([
                    "optimize",
                    "--backend",
                    "gpu",
                    "--robot",
                    "anymal_c",
                    "--pop",
                    "17",
                    "--max-evals",
                    "17",
                    "--holdout",
                    "0",
                    "--no-progress-bar",
                    "--urdf",
                ])
                .arg(&urdf)
                .arg("--out")
                .arg(d.join("anymal")),
        );
        assert!(out.contains("17 rollouts, 1 generations"), "{out}");
    }
    // The front right leg hung from the front left hip: a tree the step's sweep does not take.
    let branched = d.join("branched.urdf");
    let text = hyq_gpu::urdf::HYQ2MAX_URDF.replacen(
        "<parent link=\"trunk\"/>\n    <child link=\"rf_hipassembly\"/>",
        "<parent link=\"lf_hipassembly\"/>\n    <child link=\"rf_hipassembly\"/>",
        1,
    );
    assert_ne!(text, hyq_gpu::urdf::HYQ2MAX_URDF);
    std::fs::write(&branched, text).unwrap();
    let (code, err) = failure_of(
        hyq()
            .args([
                "optimize",
                "--backend",
                "gpu",
                "--robot",
                "hyq2max",
                "--urdf",
            ])
            .arg(&branched)
            .arg("--out")
            .arg(d.join("branched")),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("'rf_hipassembly' hangs from 'lf_hipassembly'")
            && err.contains("--backend cpu"),
        "{err}"
    );
    assert!(!d.join("branched").join("best.json").exists());
    // 2048 x 8 rollouts of one dispatch's control steps take lavapipe seconds (recover-side:
    // its first generation meets its 8 worlds; the rear's and recover's first stages are their
    // nominal world alone).
    let (code, err) = failure_of(
        hyq()
            .env("HYQ_GPU_WAIT_TIMEOUT_S", "1")
            .args([
                "optimize",
                "--task",
                "recover-side",
                "--backend",
                "gpu",
                "--pop",
                "2048",
                "--no-progress-bar",
                "--out",
            ])
            .arg(d.join("slow")),
    );
    assert_ne!(code, 0, "{err}");
    assert!(
        err.contains("did not finish a batch of 16384 rollouts within 1 s")
            && err.contains("HYQ_GPU_WAIT_TIMEOUT_S"),
        "{err}"
    );
}

/// Regression: deriving a description sliced a joint's name by bytes, so a URDF with a joint
/// named `l` and a non-ASCII letter (`lé_haa_joint`) panicked on load.
#[test]
fn a_non_ascii_joint_name_loads_without_a_panic() {
    let text = hyq_gpu::urdf::HYQ2MAX_URDF.replace("\"lf_haa_joint\"", "\"lé_haa_joint\"");
    let model = hyq_gpu::urdf::load_from_str(&text).unwrap();
    assert!(model.joint_index("lé_haa_joint").is_some());
}

/// A derived description lists the feet front-left, front-right, hind-left, hind-right (what
/// tasks' "front" and "hind" take), whatever order the URDF has them in.
#[test]
fn derived_feet_are_ordered_front_left_to_hind_right() {
    let model = hyq_gpu::urdf::load_from_str(hyq_gpu::urdf::HYQ2MAX_URDF).unwrap();
    assert_eq!(
        RobotSpec::derived(&model).feet,
        ["lf_foot", "rf_foot", "lh_foot", "rh_foot"]
    );
    if let Some(urdf) = example("anymal_c") {
        let model = hyq_gpu::urdf::load_from_file(urdf).unwrap();
        assert_eq!(
            RobotSpec::derived(&model).feet,
            ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"]
        );
    }
}

/// `model --task` checks a task's step on the robot: rear on HyQ2Max is stable at its two
/// substeps; at one substep on ANYmal C it names the substeps to set.
#[test]
fn model_checks_a_tasks_step_on_the_robot() {
    let text = stdout_of(hyq().args(["model", "--task", "rear"]));
    assert!(
        text.contains("task 'rear': physics step 5.000e-4 s") && text.contains(": stable"),
        "{text}"
    );
    let Some(urdf) = example("anymal_c") else {
        return;
    };
    let d = tmpdir("model-task");
    let mut task = Task::load("rear").unwrap();
    task.sim.substeps = 1;
    task.name = "coarse".into();
    std::fs::write(d.join("coarse.toml"), task.to_toml()).unwrap();
    let text = stdout_of(
        hyq()
            .arg("model")
            .arg(&urdf)
            .args(["--robot", "anymal_c", "--task"])
            .arg(d.join("coarse.toml")),
    );
    assert!(
        text.contains("task 'coarse'") && text.contains("too long, set substeps = "),
        "{text}"
    );
}

/// Issue 11: `view` of a run on ANYmal C, whose visuals are all meshes, drew nothing of the robot;
/// every body without a visual the page draws now shows its contact spheres.
#[test]
fn the_view_of_a_robot_with_mesh_visuals_draws_its_contact_spheres() {
    let Some(urdf) = example("anymal_c") else {
        return;
    };
    let d = tmpdir("view-anymal");
    let run = d.join("run");
    stdout_of(
        crate::common::brief_optimize()
            .args(["--backend", "cpu", "--holdout", "0", "--robot", "anymal_c"])
            .arg("--urdf")
            .arg(&urdf)
            .arg("--out")
            .arg(&run),
    );
    stdout_of(hyq().arg("view").arg(&run));
    let html = std::fs::read_to_string(run.join("view.html")).unwrap();
    let start = html.find("id=\"view-data\">").unwrap() + "id=\"view-data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    let data: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
    let model = example_choice("anymal_c").unwrap().load_model().unwrap();
    let spheres: Vec<&serde_json::Value> = data["visuals"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["shape"]["kind"] == "sphere")
        .collect();
    // Bodies whose visuals are all primitives draw them; every other body its contact spheres.
    let has_primitive = |body: usize| {
        let mut own = model.visuals.iter().filter(|v| v.body == body).peekable();
        own.peek().is_some() && own.all(|v| !matches!(v.shape, hyq_gpu::model::Shape::Mesh { .. }))
    };
    let mut bodies_by_spheres = 0;
    for body in 0..model.body_name.len() {
        let own = model.spheres.iter().filter(|s| s.body == body).count();
        let drawn = spheres.iter().filter(|v| v["body"] == body).count();
        let want = if has_primitive(body) { 0 } else { own };
        assert_eq!(drawn, want, "body {}", model.body_name[body]);
        bodies_by_spheres += usize::from(want > 0);
    }
    assert!(
        bodies_by_spheres >= 12,
        "the legs are drawn: {bodies_by_spheres} bodies"
    );
}

/// Issue 11: `view` of a `simulate` CSV drew HyQ2Max whatever robot ran; the CSV now records its
/// robot beside it (`NAME.robot.urdf`, `NAME.robot.toml`), and a later run on HyQ2Max over the
/// same file removes the record.
#[test]
fn a_simulate_csv_records_its_robot_for_the_view() {
    let Some(urdf) = example("solo12") else {
        return;
    };
    let d = tmpdir("sidecar");
    let csv = d.join("solo.csv");
    stdout_of(
        hyq()
            .args([
                "simulate",
                "--duration",
                "0.2",
                "--substeps",
                "16",
                "--robot",
                "solo12",
            ])
            .arg("--urdf")
            .arg(&urdf)
            .arg("--out")
            .arg(&csv),
    );
    assert!(d.join("solo.robot.urdf").exists() && d.join("solo.robot.toml").exists());
    // The URDF the description names is the copy: the original may go.
    let moved = d.join("moved");
    std::fs::create_dir_all(&moved).unwrap();
    for f in ["solo.csv", "solo.robot.urdf", "solo.robot.toml"] {
        std::fs::rename(d.join(f), moved.join(f)).unwrap();
    }
    let view_data = |csv: &std::path::Path| -> serde_json::Value {
        stdout_of(hyq().arg("view").arg(csv));
        let html = std::fs::read_to_string(csv.with_extension("html")).unwrap();
        let start = html.find("id=\"view-data\">").unwrap() + "id=\"view-data\">".len();
        let end = start + html[start..].find("</script>").unwrap();
        serde_json::from_str(&html[start..end]).unwrap()
    };
    let data = view_data(&moved.join("solo.csv"));
    let solo = example_choice("solo12").unwrap().load_model().unwrap();
    let visuals = data["visuals"].as_array().unwrap();
    // Solo12's visuals are meshes: the page draws its description's contact spheres.
    assert_eq!(visuals.len(), solo.spheres.len(), "{}", data["visuals"]);
    for (v, s) in visuals.iter().zip(&solo.spheres) {
        assert_eq!(v["shape"]["radius"].as_f64().unwrap(), s.radius);
    }
    // Regression: the goal's ghost box was HyQ2Max's trunk (1.22 x 0.29 x 0.30 m) on a robot
    // whose trunk mesh is not at hand; it is the box about Solo12's three trunk spheres (0.05 m
    // at x = -0.15, 0, 0.15).
    let ghost: Vec<f64> = data["trunk_size"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (got, want) in ghost.iter().zip([0.4, 0.1, 0.1]) {
        assert!((got - want).abs() < 1e-9, "ghost {ghost:?}");
    }
    // HyQ2Max over the same file: the record goes, and the page draws HyQ2Max's boxes again.
    let csv = moved.join("solo.csv");
    stdout_of(
        hyq()
            .args(["simulate", "--duration", "0.2", "--force", "--out"])
            .arg(&csv),
    );
    assert!(!moved.join("solo.robot.urdf").exists() && !moved.join("solo.robot.toml").exists());
    let data = view_data(&csv);
    let hyq2max = Model::hyq2max();
    let boxes = hyq2max
        .visuals
        .iter()
        .filter(|v| matches!(v.shape, hyq_gpu::model::Shape::Box { .. }))
        .count();
    let drawn_boxes = data["visuals"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["shape"]["kind"] == "box")
        .count();
    assert_eq!(drawn_boxes, boxes);
}
