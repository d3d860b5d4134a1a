//! The scenario before the policy: the initial state of a world (the task's pose and tilt with
//! the world's noise on top) and the phases simulated from it (settle, fall), which give the state
//! where the policy starts and the joint targets held then. One world at a time (recorded, for
//! the prelude and replays), or several worlds in lanes (one per lane, the same bits).

use crate::dynamics::{Control, Data, SimConfig, State, World, advance};
use crate::model::Model;
use crate::sim::{Sample, Trajectory, lowest_sphere_point, nominal_pose};
use crate::spatial::{Lane, Quat, QuatExt, gather};
use crate::task::robust::WorldParams;
use crate::task::{Height, PhaseTarget, Pose, Task, TaskError};

/// Where the policy starts in a world and the joint targets held then.
pub(crate) type Start = (State<f32>, Vec<f32>);

/// The scenario's initial state in a world and the pose it holds (the task's pose with the
/// world's joint noise).
fn initial_state(
    task: &Task,
    model: &Model<f32>,
    cfg: &SimConfig<f32>,
    world: &WorldParams,
) -> Result<(State<f32>, Vec<f32>), TaskError> {
    // Initial pose: nominal, with the task's joint angles on top.
    let mut pose = nominal_pose(model);
    if let Pose::Joints(joints) = &task.scenario.pose {
        for (name, v) in joints {
            let j = model.joint_index(name).ok_or_else(|| {
                task.invalid(format!("scenario.pose names unknown joint '{name}'"))
            })?;
            pose[j] = *v;
        }
    }
    for (p, noise) in pose.iter_mut().zip(&world.joint_noise) {
        *p += noise;
    }
    let mut state = State::new(model, cfg.terrain.ngeom());
    for (q, p) in state.q.iter_mut().zip(&pose) {
        *q = *p as f32;
    }
    let [r, p, y] = task.scenario.rpy_deg;
    let [r, p, y] =
        [r + world.roll_offset_deg, p + world.pitch_offset_deg, y].map(|d| (d as f32).to_radians());
    state.base_quat = Quat::from_rpy(r, p, y);
    let q32: Vec<f32> = pose.iter().map(|&v| v as f32).collect();
    state.base_pos.z = match &task.scenario.height {
        Height::Metres(h) => *h as f32,
        _ => {
            let low = lowest_sphere_point(model, &q32, state.base_quat);
            if low.is_finite() { -low } else { 1.0 }
        }
    } + world.height_offset as f32;
    Ok((state, q32))
}

/// A phase that went non-finite: what to change in the task.
fn phase_blew_up(task: &Task, phase: &str) -> TaskError {
    task.invalid(format!(
        "the simulation of phase '{phase}' became non-finite at sim.dt = {} s with \
             sim.substeps = {} (a physics step of {:.2e} s): the step is too long for this \
             robot's contact stiffness and light bodies; raise substeps or lower dt in the task's \
             [sim] table (`hyq-gpu simulate --urdf ... --substeps N` shows which step stands it)",
        task.sim.dt,
        task.sim.substeps,
        task.sim.physics_dt()
    ))
}

/// The state where the policy starts and the joint targets held then: the scenario's initial state
/// (with a world's noise on top) and its phases, simulated in `model` and `cfg` with the world's
/// gain scale. With `record`, every step from the initial state is appended to it.
pub(crate) fn scenario_start(
    task: &Task,
    model: &Model<f32>,
    cfg: &SimConfig<f32>,
    world: &WorldParams,
    mut record: Option<&mut Trajectory>,
) -> Result<Start, TaskError> {
    let (mut state, q32) = initial_state(task, model, cfg, world)?;
    let ngeom = cfg.terrain.ngeom();
    let mut data = Data::new(model, ngeom);
    let feet = model.foot_spheres();
    if let Some(t) = record.as_deref_mut() {
        t.samples
            .push(Sample::record_with(&state, &data, &q32, &feet, ngeom));
    }
    let gain = world.gain_scale as f32;
    let physics = World::of(model, cfg);
    let mut held = q32.clone();
    for phase in &task.scenario.phases {
        held = match phase.target {
            PhaseTarget::Pose => q32.clone(),
            PhaseTarget::Current => state.q.clone(),
        };
        let control = Control::pd(held.clone(), phase.kp as f32 * gain, phase.kd as f32 * gain);
        let n = (phase.duration / cfg.dt as f64).round() as usize;
        for _ in 0..n {
            advance(model, cfg, &physics, &mut state, &control, &mut data);
            if !state.is_finite() {
                return Err(phase_blew_up(task, &phase.name));
            }
            if let Some(t) = record.as_deref_mut() {
                t.samples
                    .push(Sample::record_with(&state, &data, &held, &feet, ngeom));
            }
        }
    }
    Ok((state, held))
}

/// [`scenario_start`] of several worlds of one model tree and terrain (at most `L::LANES`, each a
/// model with the world's inertias and limits, its settings and its draw), their phases stepped
/// together, one world per lane: what `scenario_start` gives for each, bit for bit.
#[inline(always)]
pub(crate) fn scenario_starts_lanes<L: Lane<Elem = f32>>(
    task: &Task,
    worlds: &[(&Model<f32>, &SimConfig<f32>, &WorldParams)],
) -> Vec<Result<Start, TaskError>> {
    let n = worlds.len();
    assert!(
        (1..=L::LANES).contains(&n),
        "{n} worlds for {} lanes",
        L::LANES
    );
    // The lanes step the worlds whose initial state is valid; a world that is not keeps its error.
    let mut out: Vec<Option<Result<Start, TaskError>>> = (0..n).map(|_| None).collect();
    let (mut valid, mut starts, mut poses) = (vec![], vec![], vec![]);
    for (i, &(model, cfg, w)) in worlds.iter().enumerate() {
        match initial_state(task, model, cfg, w) {
            Ok((state, pose)) => {
                valid.push(i);
                starts.push(state);
                poses.push(pose);
            }
            Err(e) => out[i] = Some(Err(e)),
        }
    }
    let m = valid.len();
    if m == 0 {
        return out.into_iter().map(|r| r.expect("an error")).collect();
    }
    let (model, cfg) = (worlds[valid[0]].0, worlds[valid[0]].1);
    let physics = World::<L>::from_lanes(
        &valid
            .iter()
            .map(|&i| World::of(worlds[i].0, worlds[i].1))
            .collect::<Vec<_>>(),
    );
    let mut state = State::<L>::from_lanes(&starts);
    let nq = model.nq();
    let pose: Vec<L> = (0..nq).map(|j| gather(m, |l| poses[l][j])).collect();
    let gain: L = gather(m, |l| worlds[valid[l]].2.gain_scale as f32);
    let mut data = Data::<L>::new(model, cfg.terrain.ngeom());
    let mut held = pose.clone();
    let mut blown = vec![false; m];
    'phases: for phase in &task.scenario.phases {
        held = match phase.target {
            PhaseTarget::Pose => pose.clone(),
            PhaseTarget::Current => state.q.clone(),
        };
        // f32 products per lane, as one world forms them.
        let control = Control::pd(
            held.clone(),
            L::splat(phase.kp as f32) * gain,
            L::splat(phase.kd as f32) * gain,
        );
        let steps = (phase.duration / cfg.dt as f64).round() as usize;
        for _ in 0..steps {
            advance(model, cfg, &physics, &mut state, &control, &mut data);
            let finite = state.finite_mask();
            if !L::all(finite) {
                for (lane, b) in blown.iter_mut().enumerate() {
                    if !*b && !L::mask_lane(finite, lane) {
                        *b = true;
                        out[valid[lane]] = Some(Err(phase_blew_up(task, &phase.name)));
                    }
                }
                if blown.iter().all(|&b| b) {
                    break 'phases;
                }
            }
        }
    }
    for (lane, &i) in valid.iter().enumerate() {
        if !blown[lane] {
            let held = held.iter().map(|h| h.lane(lane)).collect();
            out[i] = Some(Ok((state.lane(lane), held)));
        }
    }
    out.into_iter()
        .map(|r| r.expect("every world judged"))
        .collect()
}
