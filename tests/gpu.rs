//! The WGSL backend: the assembled shaders validate (naga, no GPU needed), the struct twins match
//! the WGSL layout, and on an adapter (lavapipe in CI) the stages and whole rollouts agree with the
//! CPU backend.
//!
//! Without an adapter the GPU tests skip, saying so; with `HYQ_GPU_REQUIRE_ADAPTER=1` (set by
//! `.ci/run`) a missing adapter fails them.

use std::sync::Mutex;

use crate::common::{hyq, stdout_of, tmpdir};

use hyq_gpu::State;
use hyq_gpu::backend::{Backend, CpuBackend, LaneWidth};
use hyq_gpu::dynamics::kinematics::{fwd_position, fwd_velocity};
use hyq_gpu::dynamics::{Control, Data};
use hyq_gpu::gpu::layout::{
    GpuAccum, GpuAnchor, GpuBaseState, GpuBody, GpuJoint, GpuSimParams, GpuSphere, GpuTerrainBox,
    GpuWorld, GpuWorldBody, ShaderSizes,
};
use hyq_gpu::gpu::{AdapterChoice, GpuBackend, shaders};
use hyq_gpu::spatial::{Quat, QuatExt, Vec3};
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::RolloutSummary;
use hyq_gpu::task::rollout::{eval_policy, joint_weights_f32, rollout_steps};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// One device for the whole test binary (tests run in parallel threads).
static GPU: Mutex<Option<Result<GpuBackend, String>>> = Mutex::new(None);

/// Without an adapter: fails when `HYQ_GPU_REQUIRE_ADAPTER=1` demands one, else says the test
/// skips.
fn no_adapter(test: &str, why: &str) {
    if std::env::var("HYQ_GPU_REQUIRE_ADAPTER").is_ok_and(|v| v == "1") {
        panic!("{test}: HYQ_GPU_REQUIRE_ADAPTER=1 but no GPU adapter: {why}");
    }
    eprintln!("{test}: skipped, no GPU adapter (install mesa-vulkan-drivers): {why}");
}

pub fn with_gpu(test: &str, f: impl FnOnce(&mut GpuBackend)) {
    let mut guard = GPU.lock().unwrap_or_else(|e| e.into_inner());
    let slot =
        guard.get_or_insert_with(|| GpuBackend::new(AdapterChoice::Any).map_err(|e| e.to_string()));
    match slot {
        Ok(gpu) => f(gpu),
        Err(why) => no_adapter(test, why),
    }
}

pub fn problem(task: &str) -> Problem {
    Problem::new(&Task::load(task).unwrap()).unwrap()
}

/// The rear on ANYmal C (282 contact spheres, 3 substeps), where scripts/fetch-example-robots.sh
/// fetched its URDF (in CI it must have).
fn anymal_c_rear() -> Option<Problem> {
    let urdf = crate::common::example_robots()
        .into_iter()
        .find(|p| p.file_stem().is_some_and(|s| s == "anymal_c"))?;
    let choice = hyq_gpu::task::RobotChoice {
        robot: Some("anymal_c".into()),
        urdf: Some(urdf),
    };
    Some(Problem::new(&Task::load_on("rear", &choice).unwrap()).unwrap())
}

/// HyQ2Max's rear with its collision spheres in reverse order (the trunk's last): the GPU packs
/// them body by body, and its contact pairs must still be the model's.
fn rear_with_spheres_reversed() -> Problem {
    let mut p = problem("rear");
    p.system.model.spheres.reverse();
    p
}

/// Candidates as CMA-ES's first generation draws them: the holding weights plus N(0, sigma^2).
fn candidates(problem: &Problem, n: usize, sigma: f64, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let x0 = problem.initial_params();
    (0..n)
        .map(|_| {
            x0.iter()
                .map(|&x| {
                    // Box-Muller.
                    let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
                    x + sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
                })
                .collect()
        })
        .collect()
}

fn rel(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
    let den: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (num / den.max(1e-30)).sqrt()
}

fn naga_module(source: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("WGSL does not parse:\n{}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("WGSL does not validate:\n{}", e.emit_to_string(source)));
    module
}

#[test]
fn assembled_wgsl_validates_and_struct_twins_match_its_layout() {
    for task in ["rear", "recover"] {
        let p = problem(task);
        let source = shaders::assemble(&ShaderSizes::of(&p.system));
        let module = naga_module(&source);
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let size_of_wgsl = |name: &str| {
            let (handle, _) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("no WGSL struct {name}"));
            layouter[handle].size as usize
        };
        assert_eq!(size_of_wgsl("Body"), size_of::<GpuBody>());
        assert_eq!(size_of_wgsl("Joint"), size_of::<GpuJoint>());
        assert_eq!(size_of_wgsl("Sphere"), size_of::<GpuSphere>());
        assert_eq!(size_of_wgsl("TerrainBox"), size_of::<GpuTerrainBox>());
        assert_eq!(size_of_wgsl("SimParams"), size_of::<GpuSimParams>());
        assert_eq!(size_of_wgsl("BaseState"), size_of::<GpuBaseState>());
        assert_eq!(size_of_wgsl("Anchor"), size_of::<GpuAnchor>());
        assert_eq!(size_of_wgsl("Accum"), size_of::<GpuAccum>());
        assert_eq!(size_of_wgsl("World"), size_of::<GpuWorld>());
        assert_eq!(size_of_wgsl("WorldBody"), size_of::<GpuWorldBody>());
        // Member by member: naga's offsets equal the twins' (same names, same order).
        let offsets_of_wgsl = |name: &str| -> Vec<(String, u32)> {
            let (_, ty) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .unwrap();
            match &ty.inner {
                naga::TypeInner::Struct { members, .. } => members
                    .iter()
                    .map(|m| (m.name.clone().unwrap(), m.offset))
                    .collect(),
                _ => panic!("{name} is not a struct"),
            }
        };
        macro_rules! offsets {
            ($t:ty, $($f:ident),*) => {
                vec![$((stringify!($f).to_string(), std::mem::offset_of!($t, $f) as u32)),*]
            };
        }
        let strip = |v: Vec<(String, u32)>| -> Vec<(String, u32)> {
            // Padding members are named _pad* on both sides (Rust groups some into arrays).
            v.into_iter()
                .filter(|(n, _)| !n.starts_with("_pad"))
                .collect()
        };
        assert_eq!(
            strip(offsets_of_wgsl("Body")),
            offsets!(
                GpuBody,
                rot,
                pos,
                parent,
                axis,
                mass,
                com,
                sphere_end,
                inertia_origin
            )
        );
        assert_eq!(
            strip(offsets_of_wgsl("Joint")),
            offsets!(GpuJoint, lower, upper, effort, damping, policy, sign)
        );
        assert_eq!(
            strip(offsets_of_wgsl("Sphere")),
            offsets!(GpuSphere, center, body, radius, role, index)
        );
        assert_eq!(
            strip(offsets_of_wgsl("TerrainBox")),
            offsets!(GpuTerrainBox, center, half_extents)
        );
        assert_eq!(
            strip(offsets_of_wgsl("SimParams")),
            offsets!(
                GpuSimParams,
                gravity,
                physics_dt,
                substeps,
                steps,
                first_step,
                chunk_steps,
                population,
                ground,
                nbox,
                settle_steps,
                contact_stiffness,
                contact_damping,
                friction,
                tangential_stiffness,
                tangential_damping,
                stop_stiffness,
                stop_damping,
                kp,
                kd,
                trace_candidate,
                candidates,
                foot_force_limit,
                limit_grace_steps,
                still_steps,
                limit_margin,
                friction_ratio,
                stance_up,
                stance_steps,
                stance_tilt_scale,
                stance_height,
                stance_height_scale,
                stance_height_min,
                stance_below_scale
            )
        );
        assert_eq!(
            strip(offsets_of_wgsl("BaseState")),
            offsets!(GpuBaseState, pos, quat, ang, lin)
        );
        assert_eq!(
            strip(offsets_of_wgsl("Anchor")),
            vec![
                ("point".into(), 0),
                (
                    "is_active".into(),
                    std::mem::offset_of!(GpuAnchor, active) as u32
                )
            ]
        );
        assert_eq!(
            strip(offsets_of_wgsl("Accum")),
            offsets!(
                GpuAccum,
                effort,
                excess,
                beyond,
                trunk_steps,
                peak_ratio,
                settle,
                non_finite,
                steps_done,
                foot_excess,
                peak_foot_force,
                support_off,
                beyond_late,
                support_lift,
                still_speed,
                still_angular_speed,
                near_limit,
                friction_excess,
                airborne,
                stance,
                peak_body_force
            )
        );
        assert_eq!(
            strip(offsets_of_wgsl("World")),
            offsets!(
                GpuWorld,
                friction,
                contact_stiffness,
                contact_damping,
                kp,
                kd,
                effort_scale,
                delay_steps
            )
        );
        assert_eq!(
            strip(offsets_of_wgsl("WorldBody")),
            offsets!(GpuWorldBody, inertia_origin, com, mass)
        );
        // The model buffer the Rust side packs has exactly the WGSL ModelBuffer's size.
        assert_eq!(
            size_of_wgsl("ModelBuffer"),
            hyq_gpu::gpu::layout::model_buffer(&p.system).len(),
            "{task}"
        );
        // Both entry points exist.
        for entry in [shaders::ROLLOUT_ENTRY, shaders::PROBE_ENTRY] {
            assert!(
                module.entry_points.iter().any(|e| e.name == entry),
                "{entry}"
            );
        }
    }
}

/// Random states near and in contact: joints within their limits, the trunk tilted and moving,
/// some anchors already active (displaced from the contact point).
fn random_states(problem: &Problem, n: usize, seed: u64) -> Vec<State<f32>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let model = &problem.system.model;
    let mut u = |lo: f32, hi: f32| lo + (hi - lo) * rng.random::<f32>();
    (0..n)
        .map(|_| {
            let mut s = problem.system.start.clone();
            for (j, joint) in model.joints.iter().enumerate() {
                s.q[j] = u(joint.lower as f32, joint.upper as f32);
                s.qd[j] = u(-3.0, 3.0);
            }
            s.base_quat = Quat::from_rpy(u(-0.5, 0.5), u(-0.5, 0.5), u(-3.0, 3.0));
            s.base_pos = Vec3::new(u(-0.3, 0.3), u(-0.3, 0.3), u(0.3, 0.7));
            s.base_vel.ang = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
            s.base_vel.lin = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
            for a in s.anchors.iter_mut() {
                a.active = u(0.0, 1.0) < 0.5;
                a.point = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), 0.0);
            }
            s
        })
        .collect()
}

#[test]
fn stages_on_the_gpu_equal_the_cpu_f32_stages() {
    with_gpu("stages_on_the_gpu_equal_the_cpu_f32_stages", |gpu| {
        let mut problems = vec![
            ("rear".to_string(), problem("rear")),
            ("recover".to_string(), problem("recover")),
            (
                "rear, spheres in reverse order".to_string(),
                rear_with_spheres_reversed(),
            ),
        ];
        problems.extend(anymal_c_rear().map(|p| ("rear on ANYmal C".to_string(), p)));
        for (task, p) in problems {
            let n = 128;
            let states = random_states(&p, n, 7);
            let cands = candidates(&p, n, 0.3, 11);
            let k = p.system.steps / 3;
            let probes = gpu.probe_stages(&p.system, &states, &cands, k).unwrap();
            let mut worst = [0.0f64; 4];
            let mut touching = 0;
            for r in 0..n {
                // The CPU f32 stages on the same state and targets.
                let mut state = states[r].clone();
                let mut data = Data::new(&p.system.model, p.system.cfg.terrain.ngeom());
                let mut targets = vec![0.0f32; p.system.model.nq()];
                eval_policy(
                    &p.system,
                    &joint_weights_f32(&p.system, &cands[r]),
                    k,
                    &mut targets,
                );
                let control =
                    Control::pd(targets, p.task.policy.kp as f32, p.task.policy.kd as f32);
                let world = hyq_gpu::dynamics::World::of(&p.system.model, &p.system.cfg);
                fwd_position(&p.system.model, &state, &mut data);
                fwd_velocity(&p.system.model, &state, &mut data);
                hyq_gpu::dynamics::actuation::fwd_actuation(
                    &p.system.model,
                    &p.system.cfg,
                    &world,
                    &state,
                    &control,
                    &mut data,
                );
                hyq_gpu::dynamics::contact::fwd_contact(
                    &p.system.model,
                    &p.system.cfg,
                    &world,
                    &mut state,
                    &mut data,
                );
                hyq_gpu::dynamics::aba::fwd_acceleration(
                    &p.system.model,
                    &p.system.cfg,
                    &world,
                    &state,
                    &mut data,
                );
                let g = &probes[r];
                let pose = |x: &[hyq_gpu::spatial::Transform<f32>]| -> Vec<f32> {
                    x.iter()
                        .flat_map(|t| {
                            t.rot
                                .transpose()
                                .iter()
                                .copied()
                                .chain([t.pos.x, t.pos.y, t.pos.z])
                                .collect::<Vec<_>>()
                        })
                        .collect()
                };
                let forces = |f: &[Vec3<f32>]| -> Vec<f32> {
                    f.iter().flat_map(|v| [v.x, v.y, v.z]).collect()
                };
                let acc = |a: &hyq_gpu::spatial::Motion<f32>, qdd: &[f32]| -> Vec<f32> {
                    [a.ang.x, a.ang.y, a.ang.z, a.lin.x, a.lin.y, a.lin.z]
                        .into_iter()
                        .chain(qdd.iter().copied())
                        .collect()
                };
                let errs = [
                    rel(&pose(&g.x_world_from_body), &pose(&data.x_world_from_body)),
                    rel(&forces(&g.contact_force), &forces(&data.contact_force)),
                    rel(&acc(&g.base_acc, &g.qdd), &acc(&data.base_acc, &data.qdd)),
                    rel(&g.tau, &data.tau),
                ];
                for (w, e) in worst.iter_mut().zip(errs) {
                    *w = w.max(e);
                }
                if data.contact_force.iter().any(|f| f.norm() > 0.0) {
                    touching += 1;
                }
                assert_eq!(
                    g.anchors.iter().map(|a| a.active).collect::<Vec<_>>(),
                    state.anchors.iter().map(|a| a.active).collect::<Vec<_>>(),
                    "{task} state {r}: contact sets differ"
                );
            }
            eprintln!(
                "{task}: worst relative error over {n} states ({touching} touching): kinematics {:.1e}, contact forces {:.1e}, accelerations {:.1e}, torques {:.1e}",
                worst[0], worst[1], worst[2], worst[3]
            );
            assert!(touching > n / 4, "too few states touch: {touching}");
            for (what, e) in ["kinematics", "contact forces", "accelerations", "torques"]
                .iter()
                .zip(worst)
            {
                assert!(e <= 1e-5, "{task}: {what} differ by {e:.2e} relative");
            }
        }
    });
}

/// The CPU backend's state after `k` control steps of a candidate's policy.
fn cpu_state_after(p: &Problem, params: &[f64], k: usize) -> State<f32> {
    rollout_steps(&p.system, params, k, None).1
}

fn state_vector(s: &State<f32>) -> Vec<f32> {
    let mut v = vec![s.base_pos.x, s.base_pos.y, s.base_pos.z];
    v.extend(s.base_quat.xyzw());
    v.extend([
        s.base_vel.ang.x,
        s.base_vel.ang.y,
        s.base_vel.ang.z,
        s.base_vel.lin.x,
        s.base_vel.lin.y,
        s.base_vel.lin.z,
    ]);
    v.extend(&s.q);
    v.extend(&s.qd);
    v
}

#[test]
fn rollouts_on_the_gpu_agree_with_the_cpu_backend() {
    with_gpu("rollouts_on_the_gpu_agree_with_the_cpu_backend", |gpu| {
        let mut cpu = CpuBackend::new(0).unwrap();
        // Each with its rollouts and the largest configuration error allowed within 100 steps.
        let mut problems: Vec<(String, Problem, usize, f64)> = ["rear", "recover", "recover-side"]
            .into_iter()
            .map(|t| (t.to_string(), problem(t), 256, 1e-4))
            .collect();
        // ANYmal C (282 spheres, 3 substeps): 64 rollouts, of which one leaves 1e-4 at 1.1e-4
        // (its stages agree to 3e-6, like HyQ2Max's: a contact that sticks on one backend and
        // slides on the other within the first 100 steps).
        problems.extend(anymal_c_rear().map(|p| ("rear on ANYmal C".to_string(), p, 64, 1e-3)));
        for (task, p, n, config_tolerance) in problems {
            let cands = candidates(&p, n, 0.1, 5);
            // States over the first 100 steps (every candidate, against the CPU f32 step):
            // per candidate, the worst relative error of the configuration (base pose, q) and of
            // the whole state (velocities too) over the checkpoints.
            let checked: Vec<usize> = (0..n).collect();
            let mut worst_config = vec![0.0f64; checked.len()];
            let mut worst_state = vec![0.0f64; checked.len()];
            for k in [1, 10, 50, 100] {
                let g = gpu
                    .run(&p.system, std::slice::from_ref(&p.system.start), &cands, k)
                    .unwrap();
                for (i, &r) in checked.iter().enumerate() {
                    let cpu_state = cpu_state_after(&p, &cands[r], k);
                    let (gv, cv) = (state_vector(&g[r].state), state_vector(&cpu_state));
                    worst_state[i] = worst_state[i].max(rel(&gv, &cv));
                    let config = |s: &State<f32>| -> Vec<f32> {
                        let v = state_vector(s);
                        v[..7].iter().chain(&s.q).copied().collect()
                    };
                    worst_config[i] =
                        worst_config[i].max(rel(&config(&g[r].state), &config(&cpu_state)));
                }
            }
            let max_config = worst_config.iter().copied().fold(0.0, f64::max);
            let max_state = worst_state.iter().copied().fold(0.0, f64::max);
            let states_within = worst_state.iter().filter(|e| **e <= 1e-4).count();
            // Full-horizon costs.
            let g = gpu.evaluate(&p, &cands).unwrap();
            let c = cpu.evaluate(&p, &cands).unwrap();
            let mut errs: Vec<f64> = g
                .iter()
                .zip(&c)
                .map(|(g, c)| ((g.cost - c.cost) / c.cost.abs().max(1e-12)).abs())
                .collect();
            errs.sort_by(f64::total_cmp);
            let within = errs.iter().filter(|e| **e <= 1e-3).count();
            let q = |f: f64| errs[((n - 1) as f64 * f) as usize];
            eprintln!(
                "{task}: first 100 steps: configuration worst rel {max_config:.1e}, whole state worst {max_state:.1e}, {states_within}/{} within 1e-4; full-horizon cost rel err median {:.1e}, p90 {:.1e}, p95 {:.1e}, max {:.1e}; {within}/{n} within 1e-3",
                checked.len(),
                q(0.5),
                q(0.9),
                q(0.95),
                q(1.0)
            );
            assert!(
                max_config <= config_tolerance,
                "{task}: configurations differ by {max_config:.2e} within 100 steps"
            );
            // Velocities can jump apart where a contact switches between sticking and sliding on
            // one backend and not the other.
            assert!(
                states_within * 100 >= 95 * checked.len(),
                "{task}: only {states_within}/{} states within 1e-4",
                checked.len()
            );
            assert!(
                within * 100 >= 95 * n,
                "{task}: only {within}/{n} costs within 1e-3"
            );
        }
    });
}

/// The median, 90th percentile and largest of sorted errors.
fn median_p90_max(sorted: &[f64]) -> (f64, f64, f64) {
    let n = sorted.len();
    (sorted[n / 2], sorted[n * 9 / 10], sorted[n - 1])
}

#[test]
fn rollouts_in_randomised_worlds_on_the_gpu_agree_with_the_cpu_backend() {
    with_gpu(
        "rollouts_in_randomised_worlds_on_the_gpu_agree_with_the_cpu_backend",
        |gpu| {
            let mut cpu = CpuBackend::new(0).unwrap();
            for task in ["rear", "recover"] {
                let p = problem(task);
                // Every range of the built-in rear (masses, COM, contact, gains, delay, noise).
                let ranges = Task::load("rear").unwrap().robust.unwrap();
                let k = 8;
                let worlds =
                    hyq_gpu::run::draw_worlds(&p, &ranges, 21, k, LaneWidth::detect()).unwrap();
                assert!(worlds.iter().any(|w| w.delay_steps > 0));
                let cands = candidates(&p, 16, 0.1, 8);
                // States over the first 100 steps, every rollout against the CPU f32 step in its
                // world (as the nominal parity test).
                let n = cands.len() * k;
                let mut worst_config = vec![0.0f64; n];
                let mut worst_state = vec![0.0f64; n];
                for steps in [1, 20, 100] {
                    let gs = gpu.run_worlds(&p.system, &worlds, &cands, steps).unwrap();
                    for (r, gr) in gs.iter().enumerate() {
                        let (_, cs) = rollout_steps(&worlds[r % k], &cands[r / k], steps, None);
                        worst_state[r] =
                            worst_state[r].max(rel(&state_vector(&gr.state), &state_vector(&cs)));
                        let config = |s: &State<f32>| -> Vec<f32> {
                            let v = state_vector(s);
                            v[..7].iter().chain(&s.q).copied().collect()
                        };
                        worst_config[r] =
                            worst_config[r].max(rel(&config(&gr.state), &config(&cs)));
                    }
                }
                let max_config = worst_config.iter().copied().fold(0.0, f64::max);
                let states_within = worst_state.iter().filter(|e| **e <= 1e-4).count();
                let g = gpu.evaluate_worlds(&p, &worlds, &cands).unwrap();
                let c = cpu.evaluate_worlds(&p, &worlds, &cands).unwrap();
                assert_eq!(g.len(), n);
                let mut errs: Vec<f64> = g
                    .iter()
                    .zip(&c)
                    .map(|((g, _), (c, _))| ((g.cost - c.cost) / c.cost.abs().max(1e-12)).abs())
                    .collect();
                errs.sort_by(f64::total_cmp);
                let within = errs.iter().filter(|e| **e <= 1e-3).count();
                // The peak speeds over the still window (what the success check reads) agree like
                // the costs: a peak is one instant of the last 0.5 s, where rollouts that switched
                // contact differently have parted most.
                let mut still_errs: Vec<f64> = g
                    .iter()
                    .zip(&c)
                    .map(|((g, _), (c, _))| {
                        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-2);
                        rel(g.still_linear_velocity, c.still_linear_velocity)
                            .max(rel(g.still_angular_velocity, c.still_angular_velocity))
                    })
                    .collect();
                still_errs.sort_by(f64::total_cmp);
                let still_within = still_errs.iter().filter(|e| **e <= 1e-2).count();
                let (median, p90, max) = median_p90_max(&still_errs);
                eprintln!(
                    "{task}: still-window peak rel err median {median:.1e}, p90 {p90:.1e}, max {max:.1e}; {still_within}/{n} within 1e-2"
                );
                assert!(
                    still_within * 100 >= 95 * n,
                    "{task}: only {still_within}/{n} still-window peaks within 1e-2"
                );
                let (median, p90, max) = median_p90_max(&errs);
                eprintln!(
                    "{task}, {k} randomised worlds x 16 candidates: first 100 steps: configuration worst rel {max_config:.1e}, {states_within}/{n} states within 1e-4; cost rel err median {median:.1e}, p90 {p90:.1e}, max {max:.1e}; {within}/{n} within 1e-3"
                );
                assert!(
                    max_config <= 1e-4,
                    "{task}: configurations differ by {max_config:.2e} within 100 steps"
                );
                assert!(
                    states_within * 100 >= 95 * n,
                    "{task}: only {states_within}/{n} states within 1e-4"
                );
                assert!(
                    within * 100 >= 95 * n,
                    "{task}: only {within}/{n} costs within 1e-3"
                );
            }
        },
    );
}

#[test]
fn the_gpu_trace_of_a_candidate_follows_the_cpu_rollout() {
    with_gpu(
        "the_gpu_trace_of_a_candidate_follows_the_cpu_rollout",
        |gpu| {
            let p = problem("recover");
            let cands = candidates(&p, 4, 0.1, 3);
            let (traced, samples) = gpu.trajectory(&p.system, &cands[2]).unwrap();
            assert_eq!(samples.len(), p.system.steps);
            // Tracing does not change the rollout: the same cost as in a population.
            let in_population = gpu.evaluate(&p, &cands).unwrap();
            let alone = hyq_gpu::task::rollout::summarize(&p, &traced.running, &traced.state);
            assert_eq!(alone.cost, in_population[2].cost);
            // Step by step against the CPU's recording, over the first 100 steps.
            let mut cpu = hyq_gpu::sim::Trajectory::default();
            hyq_gpu::task::rollout::rollout(&p, &cands[2], Some(&mut cpu));
            for (k, (g, c)) in samples.iter().zip(&cpu.samples).take(100).enumerate() {
                assert!(
                    (g.time - c.time).abs() < 1e-9,
                    "step {k}: time {} vs {}",
                    g.time,
                    c.time
                );
                for (a, b) in g
                    .base_pos
                    .iter()
                    .zip(&c.base_pos)
                    .chain(g.q.iter().zip(&c.q))
                {
                    assert!((a - b).abs() < 1e-4, "step {k}: {a} vs {b}");
                }
                for (a, b) in g.q_target.iter().zip(&c.q_target) {
                    assert!((a - b).abs() < 1e-5, "step {k}: target {a} vs {b}");
                }
                assert!(
                    (g.normal_force - c.normal_force).abs() <= 1e-3 * c.normal_force.abs().max(1.0),
                    "step {k}: normal force {} vs {}",
                    g.normal_force,
                    c.normal_force
                );
                assert_eq!(g.foot_forces.len(), c.foot_forces.len());
            }
        },
    );
}

// ---- The binary with the GPU backend ----

/// Whether wgpu sees an adapter (failing when `HYQ_GPU_REQUIRE_ADAPTER=1` demands one).
fn adapter_present(test: &str) -> bool {
    let present = !hyq_gpu::gpu::list_adapters().is_empty();
    if !present {
        no_adapter(test, "wgpu lists none");
    }
    present
}

#[test]
fn optimize_on_the_gpu_backend_improves_its_best_cost() {
    if !adapter_present("optimize_on_the_gpu_backend_improves_its_best_cost") {
        return;
    }
    let run = tmpdir("gpu-optimize").join("rear");
    let out = hyq()
        .args([
            "optimize",
            "--task",
            "rear",
            "--backend",
            "gpu",
            "--pop",
            "8",
            "--worlds",
            "1",
        ])
        .args(["--max-evals", "64", "--no-progress-bar", "--out"])
        .arg(&run)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("gpu ("), "{stderr}");
    let meta = std::fs::read_to_string(run.join("run.json")).unwrap();
    assert!(meta.contains("\"backend\": \"gpu ("), "{meta}");
    let gens = std::fs::read_to_string(run.join("generations.csv")).unwrap();
    let best_so_far: Vec<f64> = gens
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
        .collect();
    assert_eq!(best_so_far.len(), 8, "{gens}");
    assert!(
        best_so_far[7] < best_so_far[0],
        "best cost did not improve: {best_so_far:?}"
    );
    // The best trajectory (prelude, then 3000 policy steps) and a replay on the GPU.
    let traj = std::fs::read_to_string(run.join("best_trajectory.csv")).unwrap();
    assert!(traj.lines().count() > 3000, "{}", traj.lines().count());
    let stdout = stdout_of(
        hyq()
            .args(["replay", "--backend", "gpu", "--balance", "0.2"])
            .arg(&run),
    );
    assert!(stdout.contains("at T = 3.00 s"), "{stdout}");
}

/// Bytes of private memory one invocation of `entry` holds, from naga's layout of the assembled
/// WGSL: the module's private globals (the state of `src/dynamics/state.wgsl`), and the `var`
/// locals of the deepest call chain from the entry point (the functions on it, each with its
/// locals), which are live together. `let` values and arguments are not counted: the compiler
/// keeps them in registers or drops them as it schedules; what spills is the driver's to report.
fn private_memory(module: &naga::Module, entry: &str) -> (usize, usize, Vec<(String, usize)>) {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let globals = module
        .global_variables
        .iter()
        .filter(|(_, g)| g.space == naga::AddressSpace::Private)
        .map(|(_, g)| layouter[g.ty].size as usize)
        .sum();
    fn calls(block: &naga::Block, out: &mut Vec<naga::Handle<naga::Function>>) {
        for statement in block.iter() {
            match statement {
                naga::Statement::Call { function, .. } => out.push(*function),
                naga::Statement::Block(b) => calls(b, out),
                naga::Statement::If { accept, reject, .. } => {
                    calls(accept, out);
                    calls(reject, out);
                }
                naga::Statement::Switch { cases, .. } => {
                    cases.iter().for_each(|c| calls(&c.body, out))
                }
                naga::Statement::Loop {
                    body, continuing, ..
                } => {
                    calls(body, out);
                    calls(continuing, out);
                }
                _ => {}
            }
        }
    }
    let locals = |f: &naga::Function| -> usize {
        f.local_variables
            .iter()
            .map(|(_, l)| layouter[l.ty].size as usize)
            .sum()
    };
    // The deepest chain below a function: its locals, then its heaviest callee's chain.
    fn chain(
        module: &naga::Module,
        f: &naga::Function,
        locals: &dyn Fn(&naga::Function) -> usize,
    ) -> (usize, Vec<(String, usize)>) {
        let mut callees = vec![];
        calls(&f.body, &mut callees);
        let below = callees
            .iter()
            .map(|&h| chain(module, &module.functions[h], locals))
            .max_by_key(|(bytes, _)| *bytes)
            .unwrap_or_default();
        let own = locals(f);
        let mut path = vec![(f.name.clone().unwrap_or_default(), own)];
        path.extend(below.1);
        (own + below.0, path)
    }
    let entry = module
        .entry_points
        .iter()
        .find(|e| e.name == entry)
        .expect("the entry point");
    let (bytes, path) = chain(module, &entry.function, &locals);
    (globals, bytes, path)
}

/// The private memory of one invocation of `rollout` measured with naga, against the arithmetic
/// of docs/gpu-kernel.md (design B): no private memory per body or contact pair (what the step's
/// passes hand each other per body goes through the pair-major and body-major scratch buffers),
/// 24 bytes per joint (q, qd, the PD target, demand, torque, acceleration) and 148 besides (the
/// trunk's state 60, the world 32, the rollout's, world's and candidate's indices 12, the base
/// acceleration 32, the normal force 4, the spatial probe's 8); and the locals of the deepest call
/// chain, led by fwd_acceleration's running values (the trunk's articulated inertia and bias
/// force, the leg's carried into it, the parent's acceleration). Together within the design's
/// budget of 1 KB per thread, for any number of bodies and spheres.
#[test]
fn private_memory_per_invocation_is_measured_against_the_kernel_budget() {
    const BUDGET: usize = 1024;
    for task in ["rear", "recover"] {
        let p = problem(task);
        let sizes = ShaderSizes::of(&p.system);
        let module = naga_module(&shaders::assemble(&sizes));
        let (globals, locals, chain) = private_memory(&module, shaders::ROLLOUT_ENTRY);
        let arithmetic = 24 * sizes.nq + 148;
        eprintln!(
            "{task}: {} bodies, {} joints, {} contact pairs: {globals} bytes of private state per \
             invocation and {locals} of locals on the deepest call chain {chain:?}: {} bytes, \
             {:.2}x the {BUDGET}-byte budget",
            sizes.nbody,
            sizes.nq,
            sizes.npair(),
            globals + locals,
            (globals + locals) as f64 / BUDGET as f64
        );
        assert_eq!(
            globals, arithmetic,
            "{task}: the private state changed: update docs/gpu-kernel.md"
        );
        assert!(
            globals + locals <= BUDGET,
            "{task}: {globals} + {locals} bytes of private memory per invocation, over the \
             {BUDGET}-byte budget"
        );
    }
}

/// Regression: with timestamps, a generation of three or more dispatches asked its middle passes
/// for timestamp writes with no index, which wgpu refuses (the pass invalid, the encoder a panic).
/// On a software adapter 300 control steps at two substeps are six dispatches.
#[test]
fn a_generation_of_many_dispatches_records_its_device_time_without_an_invalid_pass() {
    with_gpu(
        "a_generation_of_many_dispatches_records_its_device_time",
        |gpu| {
            let p = problem("rear");
            let c = candidates(&p, 3, 0.05, 11);
            let rollouts = gpu
                .run(&p.system, std::slice::from_ref(&p.system.start), &c, 300)
                .unwrap();
            assert!(rollouts.iter().all(|r| r.steps_done == 300));
            match gpu.last_device_seconds() {
                Some(s) => assert!(s > 0.0, "{s}"),
                None => eprintln!("the adapter writes no timestamps"),
            }
        },
    );
}

/// A batch that one dispatch cannot reach is refused before anything is dispatched.
#[test]
fn more_rollouts_than_one_dispatch_reaches_are_refused_with_the_limit() {
    with_gpu("more_rollouts_than_one_dispatch_reaches", |gpu| {
        let p = problem("rear");
        let max = gpu.max_rollouts_per_dispatch();
        let err = gpu
            .check_population(&p.system, max + 1)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("workgroups") && err.contains("use a smaller --pop"),
            "{err}"
        );
    });
}

#[test]
fn a_population_too_big_for_the_device_is_a_clear_error_with_exit_code_2() {
    if !adapter_present("a_population_too_big_for_the_device") {
        return;
    }
    let out = hyq()
        .args(["optimize", "--backend", "gpu", "--pop", "200000", "--out"])
        .arg(tmpdir("gpu-too-big").join("run"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("1600000 rollouts at once") && stderr.contains("use a smaller --pop"),
        "{stderr}"
    );
}

#[test]
fn without_an_adapter_gpu_fails_with_exit_code_2_and_auto_falls_back_to_the_cpu() {
    // WGPU_BACKEND=metal: no adapter on Linux (nor on a machine without Metal).
    if cfg!(target_os = "macos") {
        return;
    }
    let d = tmpdir("gpu-no-adapter");
    let out = hyq()
        .env("WGPU_BACKEND", "metal")
        .args([
            "optimize",
            "--backend",
            "gpu",
            "--pop",
            "4",
            "--max-evals",
            "4",
            "--out",
        ])
        .arg(d.join("gpu"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no GPU adapter found"), "{stderr}");
    let out = hyq()
        .env("WGPU_BACKEND", "metal")
        .args([
            "optimize",
            "--pop",
            "4",
            "--max-evals",
            "4",
            "--no-progress-bar",
            "--out",
        ])
        .arg(d.join("auto"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("backend: auto -> cpu ("), "{stderr}");
    let info = hyq()
        .env("WGPU_BACKEND", "metal")
        .arg("info")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&info.stdout).contains("no GPU adapters"));
}

#[test]
fn info_lists_the_adapters_with_backend_type_and_limits() {
    if !adapter_present("info_lists_the_adapters") {
        return;
    }
    let stdout = stdout_of(hyq().arg("info"));
    assert!(
        stdout.contains("adapter(s):") && stdout.contains("backend "),
        "{stdout}"
    );
    assert!(stdout.contains("max storage buffer binding"), "{stdout}");
    assert!(stdout.contains("--backend auto takes"), "{stdout}");
}

#[test]
fn listing_adapters_without_xdg_runtime_dir_prints_no_wayland_error() {
    // Mesa's device-select layer asked libwayland for the compositor, which printed "error:
    // XDG_RUNTIME_DIR is invalid or not set in the environment." twice for every command that
    // listed adapters (issue 13): it read as a failure of the command.
    if !adapter_present("listing_adapters_without_xdg_runtime_dir") {
        return;
    }
    let out = hyq()
        .arg("info")
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .env_remove("MESA_VK_DEVICE_SELECT")
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
    // The adapters are still found.
    assert!(stdout.contains("adapter(s):"), "{stdout}");
}

#[test]
fn bench_prints_a_table_and_writes_json() {
    let d = tmpdir("gpu-bench");
    let json = d.join("bench.json");
    let stdout = stdout_of(
        hyq()
            .args([
                "bench",
                "--batches",
                "8,16",
                "--steps",
                "5",
                "--repeat",
                "1",
                "--json",
            ])
            .arg(&json),
    );
    assert!(
        stdout.contains("steps/s") && stdout.contains("cpu1"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = v["throughput"].as_array().unwrap();
    assert!(rows.len() >= 4, "{rows:?}");
    for r in rows {
        assert!(r["steps_per_second"].as_f64().unwrap() > 0.0);
        // The device's own time: none on the CPU; on a GPU with timestamps, positive and within
        // the wall time it was measured in (the wall time includes uploads and read-back).
        match (r["backend"].as_str().unwrap(), r["device_seconds"].as_f64()) {
            ("gpu", Some(device)) => assert!(
                device > 0.0 && device <= r["median_seconds"].as_f64().unwrap() * 1.5,
                "{r}"
            ),
            ("gpu", None) => eprintln!("bench: the adapter writes no timestamps"),
            (_, device) => assert_eq!(device, None, "{r}"),
        }
    }
}

#[test]
fn simulate_on_the_gpu_backend_ends_where_the_cpu_does() {
    if !adapter_present("simulate_on_the_gpu_backend_ends_where_the_cpu_does") {
        return;
    }
    let d = tmpdir("gpu-simulate");
    let mut finals = vec![];
    for backend in ["gpu", "cpu"] {
        let csv = d.join(format!("{backend}.csv"));
        let stdout = stdout_of(
            hyq()
                .args([
                    "simulate",
                    "--scenario",
                    "drop",
                    "--duration",
                    "1",
                    "--backend",
                    backend,
                ])
                .arg("--out")
                .arg(&csv),
        );
        assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 1002);
        finals.push(
            stdout
                .lines()
                .find(|l| l.starts_with("final:"))
                .unwrap()
                .to_string(),
        );
    }
    // Printed to 0.1 mm, 0.01 deg and 0.1 N: the same after a 0.3 m drop and 1 s of landing.
    assert_eq!(finals[0], finals[1]);
    let out = hyq()
        .args([
            "simulate",
            "--backend",
            "gpu",
            "--precision",
            "f64",
            "--out",
        ])
        .arg(d.join("f64.csv"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("computes in f32"));
}

/// The mirror sign stage for stage: on Solo12, whose right HAA joints take their left partners'
/// policies with a sign flip, the GPU's rollouts (sign applied in `eval_policy`) equal the CPU's
/// (sign applied to the expanded weights) over the first 50 control steps. HyQ2Max's signs are
/// all +1, so the test above cannot tell a missing sign.
#[test]
fn mirror_signs_reach_the_gpu_policy_as_the_cpus() {
    let Some(urdf) = crate::common::example_robots()
        .into_iter()
        .find(|p| p.file_stem().is_some_and(|s| s == "solo12"))
    else {
        return;
    };
    with_gpu("mirror_signs_reach_the_gpu_policy_as_the_cpus", |gpu| {
        let choice = hyq_gpu::task::RobotChoice {
            robot: Some("solo12".into()),
            urdf: Some(urdf),
        };
        let task = hyq_gpu::task::Task::load_on("rear", &choice).unwrap();
        let p = Problem::new(&task).unwrap();
        assert!((0..12).any(|j| p.system.map.sign(j) < 0.0));
        let cands = candidates(&p, 16, 0.3, 11);
        let g = gpu
            .run(&p.system, std::slice::from_ref(&p.system.start), &cands, 50)
            .unwrap();
        for (r, c) in cands.iter().enumerate() {
            let cpu = cpu_state_after(&p, c, 50);
            let err = rel(&state_vector(&g[r].state), &state_vector(&cpu));
            assert!(
                err < 1e-4,
                "candidate {r}: GPU and CPU states differ by {err:.1e}"
            );
        }
    });
}

/// How many rollouts the GPU and the CPU give the same `term` to 1e-3 (relative, absolute below 1).
fn agreeing(
    gpu: &[RolloutSummary],
    cpu: &[RolloutSummary],
    term: impl Fn(&RolloutSummary) -> f64,
) -> usize {
    gpu.iter()
        .zip(cpu)
        .filter(|(g, c)| {
            let (a, b) = (term(g), term(c));
            (a - b).abs() <= 1e-3 * b.abs().max(1.0)
        })
        .count()
}

#[test]
fn the_friction_cost_on_the_gpu_agrees_with_the_cpu_backend_on_ground_and_box() {
    with_gpu(
        "the_friction_cost_on_the_gpu_agrees_with_the_cpu_backend_on_ground_and_box",
        |gpu| {
            let mut cpu = CpuBackend::new(0).unwrap();
            // rear on flat ground; recover with a foot on its box's top and edge.
            for name in ["rear", "recover"] {
                let mut task = hyq_gpu::task::Task::load(name).unwrap();
                task.robust = None;
                task.cost.friction_excess = 1000.0;
                task.cost.friction_ratio = 0.2;
                let p = Problem::new(&task).unwrap();
                let n = 64;
                let cands = candidates(&p, n, 0.1, 9);
                let g = gpu.evaluate(&p, &cands).unwrap();
                let c = cpu.evaluate(&p, &cands).unwrap();
                let used = c.iter().filter(|c| c.terms.friction_excess > 1.0).count();
                assert!(used * 2 >= n, "{name}: the ratio binds ({used}/{n})");
                let within = agreeing(&g, &c, |s| s.terms.friction_excess);
                assert!(within * 100 >= 95 * n, "{name}: {within}/{n} within 1e-3");
            }
        },
    );
}

#[test]
fn the_stance_cost_on_the_gpu_agrees_with_the_cpu_backend() {
    with_gpu(
        "the_stance_cost_on_the_gpu_agrees_with_the_cpu_backend",
        |gpu| {
            let mut cpu = CpuBackend::new(0).unwrap();
            // recover: roll, pitch and height tolerances; rear: pitch and height_min, a goal
            // pitched 60 deg.
            for name in ["recover", "rear"] {
                let mut task = Task::load(name).unwrap();
                task.robust = None;
                task.cost.stance = 1.0;
                task.cost.stance_window = 1.0;
                let p = Problem::new(&task).unwrap();
                let n = 32;
                let cands = candidates(&p, n, 0.1, 11);
                let g = gpu.evaluate(&p, &cands).unwrap();
                let c = cpu.evaluate(&p, &cands).unwrap();
                assert!(c.iter().all(|c| c.terms.stance > 1.0), "{name}: it counts");
                let within = agreeing(&g, &c, |s| s.terms.stance);
                assert!(within * 100 >= 90 * n, "{name}: {within}/{n} within 1e-3");
            }
        },
    );
}

#[test]
fn the_body_force_on_the_gpu_agrees_with_the_cpu_backend() {
    with_gpu(
        "the_body_force_on_the_gpu_agrees_with_the_cpu_backend",
        |gpu| {
            let mut cpu = CpuBackend::new(0).unwrap();
            // recover starts lying on its trunk and knees (on the ground and its box).
            let mut task = Task::load("recover").unwrap();
            task.robust = None;
            let p = Problem::new(&task).unwrap();
            let n = 32;
            let cands = candidates(&p, n, 0.1, 13);
            let g = gpu.evaluate(&p, &cands).unwrap();
            let c = cpu.evaluate(&p, &cands).unwrap();
            assert!(
                c.iter().all(|c| c.peak_body_force > 300.0),
                "the body touches"
            );
            let within = agreeing(&g, &c, |s| s.peak_body_force);
            assert!(within * 100 >= 90 * n, "{within}/{n} within 1e-3");
        },
    );
}

#[test]
fn airborne_seconds_on_the_gpu_agree_with_the_cpu_backend() {
    with_gpu(
        "airborne_seconds_on_the_gpu_agree_with_the_cpu_backend",
        |gpu| {
            let mut cpu = CpuBackend::new(0).unwrap();
            let mut task = Task::load("recover").unwrap();
            task.robust = None;
            let p = Problem::new(&task).unwrap();
            // Seed 5's hop and its neighbours: most of them leave the ground too.
            let hop = crate::flight::seed_5_hop();
            let mut rng = StdRng::seed_from_u64(5);
            let cands: Vec<Vec<f64>> = (0..16)
                .map(|i| {
                    hop.iter()
                        .map(|&x| {
                            let (u1, u2): (f64, f64) =
                                (rng.random::<f64>().max(1e-300), rng.random());
                            let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                            if i == 0 { x } else { x + 0.02 * n }
                        })
                        .collect()
                })
                .collect();
            let g = gpu.evaluate(&p, &cands).unwrap();
            let c = cpu.evaluate(&p, &cands).unwrap();
            let hops = c.iter().filter(|c| c.airborne_seconds > 0.1).count();
            assert!(hops * 2 >= cands.len(), "the candidates hop ({hops})");
            // Chaotic 3 s contact rollouts part in f32: the same seconds to 5 ms on nearly all.
            let within = g
                .iter()
                .zip(&c)
                .filter(|(g, c)| (g.airborne_seconds - c.airborne_seconds).abs() <= 0.005)
                .count();
            assert!(
                within * 100 >= 90 * cands.len(),
                "{within}/{} within 5 ms",
                cands.len()
            );
            assert!((g[0].airborne_seconds - c[0].airborne_seconds).abs() <= 0.002);
        },
    );
}

/// Several runs' generations in one dispatch (`evaluate_batches`: each rollout's candidate and
/// world from the jobs buffer) against each batch alone on the GPU, bit for bit; a batch of
/// another horizon goes to a dispatch of its own.
#[test]
fn gpu_batches_evaluated_together_equal_each_batch_alone() {
    with_gpu(
        "gpu_batches_evaluated_together_equal_each_batch_alone",
        |gpu| {
            use hyq_gpu::backend::WorldBatch;
            let mut ranges = Task::load("rear").unwrap().robust.unwrap();
            ranges.scenarios = 3;
            let rear = Problem::new(&crate::common::short_rear(Some(ranges.clone()))).unwrap();
            let mut other = crate::common::short_rear(None);
            other.policy.horizon = 0.2;
            let other = Problem::new(&other).unwrap();
            let lanes = LaneWidth::detect();
            let w1 = hyq_gpu::run::generation_worlds(&rear, &ranges, 1, 0, lanes).unwrap();
            let w2 = hyq_gpu::run::generation_worlds(&rear, &ranges, 2, 4, lanes).unwrap();
            let own = vec![other.system.clone()];
            let (c1, c2) = (candidates(&rear, 3, 0.1, 1), candidates(&rear, 2, 0.2, 2));
            let c3 = candidates(&other, 4, 0.1, 3);
            let batches = [
                WorldBatch {
                    problem: &rear,
                    worlds: &w1,
                    candidates: &c1,
                },
                WorldBatch {
                    problem: &other,
                    worlds: &own,
                    candidates: &c3,
                },
                WorldBatch {
                    problem: &rear,
                    worlds: &w2,
                    candidates: &c2,
                },
            ];
            crate::common::assert_batches_equal_alone(gpu, &batches, &[9, 4, 6]);
        },
    );
}

/// lavapipe ends an invocation's loops after 65535 iterations of all of them together; with no
/// cap, the rear's rollouts stopped after exactly 200 control steps of one dispatch (about 330
/// iterations a step). The bound dispatches are sized by must not be below that, must not shorten
/// the rear's dispatches below the old cap (100 physics steps: 50 control steps), and must say
/// when one control step cannot fit (2000 spheres against the ground and three boxes, 4 substeps).
#[test]
fn lavapipe_dispatches_are_sized_by_a_bound_above_the_measured_loop_count() {
    use hyq_gpu::gpu::rollout::{chunk_steps, fits_software_dispatch, loop_iterations_per_step};
    let rear = ShaderSizes::of(&problem("rear").system);
    let per_step = loop_iterations_per_step(&rear, 2);
    assert!(per_step * 200 >= 65535, "{per_step} a step");
    let chunk = chunk_steps(256, &rear, 2, true);
    assert!(
        (50..=200).contains(&chunk),
        "{chunk} control steps a dispatch"
    );
    assert!(fits_software_dispatch(&rear, 2));
    let huge = ShaderSizes {
        nsphere: 2000,
        ngeom: 4,
        ..rear
    };
    assert!(!fits_software_dispatch(&huge, 4));
    // Hardware adapters: the rollout-step budget alone (4M: a rear generation's horizon at 256).
    assert_eq!(chunk_steps(256, &rear, 2, false), (1 << 22) / (256 * 2));
}
