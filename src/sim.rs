//! Scenarios on top of the step: standing, dropping, lying on the side; trajectory recording.

use std::path::Path;

use crate::dynamics::kinematics::fwd_position;
use crate::dynamics::{Control, Data, SimConfig, State, World, advance};
use crate::model::Model;
use crate::spatial::{Quat, QuatExt, Real, Vec3, Vec3Ext};

/// The robot description's nominal standing pose (`crate::robot`; HyQ2Max: HAA -0.075,
/// HFE +-0.63, KFE -+1.32 front/hind).
pub fn nominal_pose<T: Real>(model: &Model<T>) -> Vec<f64> {
    model.nominal_pose.clone()
}

/// The bottom of every collision sphere (centre z minus radius), relative to the base origin, for
/// a base at the origin with orientation `quat` and joint angles `q`.
pub fn sphere_bottoms<T: Real>(model: &Model<T>, q: &[T], quat: Quat<T>) -> Vec<T> {
    let mut state = State::new(model, 1);
    state.q.copy_from_slice(q);
    state.base_quat = quat;
    let mut data = Data::new(model, 1);
    fwd_position(model, &state, &mut data);
    model
        .spheres
        .iter()
        .map(|s| data.x_world_from_body[s.body].point(s.center).z - s.radius)
        .collect()
}

/// Lowest point of the collision spheres, relative to the base origin, for a base at the origin
/// with orientation `quat` and joint angles `q`.
pub fn lowest_sphere_point<T: Real>(model: &Model<T>, q: &[T], quat: Quat<T>) -> T {
    sphere_bottoms(model, q, quat)
        .into_iter()
        .fold(T::infinity(), |a, b| a.min(b))
}

/// How a simulation starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scenario {
    /// Nominal pose, feet just touching the ground.
    Stand,
    /// Nominal pose, lowest point `height` m above the ground.
    Drop { height: f64 },
    /// Rolled 90 degrees onto the left side, nominal pose, lowest point 1 cm above the ground.
    Side,
}

/// The initial state of a scenario, and the joint targets that hold its pose.
pub fn initial_state<T: Real>(
    model: &Model<T>,
    cfg: &SimConfig<T>,
    scenario: Scenario,
) -> (State<T>, Vec<T>) {
    let pose: Vec<T> = nominal_pose(model).into_iter().map(T::of).collect();
    let mut state = State::new(model, cfg.terrain.ngeom());
    state.q.copy_from_slice(&pose);
    let (quat, clearance) = match scenario {
        Scenario::Stand => (Quat::identity(), 0.0),
        Scenario::Drop { height } => (Quat::identity(), height),
        Scenario::Side => (
            Quat::from_rpy(T::of(-std::f64::consts::FRAC_PI_2), T::zero(), T::zero()),
            0.01,
        ),
    };
    state.base_quat = quat;
    let low = lowest_sphere_point(model, &pose, quat);
    // A model without collision spheres has nothing to stand on: start its base 1 m up.
    let low = if low.is_finite() { low } else { T::of(-1.0) };
    state.base_pos = Vec3::new(T::zero(), T::zero(), T::of(clearance) - low);
    (state, pose)
}

/// One recorded instant of a simulation.
#[derive(Clone, Debug)]
pub struct Sample {
    pub time: f64,
    pub base_pos: [f64; 3],
    pub base_rpy: [f64; 3],
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub tau: Vec<f64>,
    /// Sum of the normal contact forces, N.
    pub normal_force: f64,
    /// Deepest penetration of any sphere, m.
    pub max_penetration: f64,
    /// PD targets of the joints (empty where the run has none to record). `[nq]`
    pub q_target: Vec<f64>,
    /// Contact force on each foot sphere, world frame, N. `[nfeet]`
    pub foot_forces: Vec<[f64; 3]>,
    /// |sum of the contact forces on every sphere not among those feet| (trunk, hips, knees), N.
    pub body_force: f64,
}

impl Sample {
    pub fn record<T: Real>(state: &State<T>, data: &Data<T>) -> Self {
        Self::record_with(state, data, &[], &[], 1)
    }

    /// Records the PD targets and the contact forces on the given foot spheres too (`ngeom`
    /// terrain geometries per sphere).
    pub fn record_with<T: Real>(
        state: &State<T>,
        data: &Data<T>,
        q_target: &[T],
        feet: &[usize],
        ngeom: usize,
    ) -> Self {
        let f = |v: &[T]| v.iter().map(|x| x.as_f64()).collect();
        let slot_force = |i: usize| {
            data.contact_force
                .get(i)
                .map(|c| [c.x.as_f64(), c.y.as_f64(), c.z.as_f64()])
        };
        Self {
            q_target: f(q_target),
            foot_forces: feet
                .iter()
                .map(|&s| sphere_force(s, ngeom, slot_force))
                .collect(),
            body_force: body_force(
                data.contact_force.len() / ngeom.max(1),
                feet,
                ngeom,
                slot_force,
            ),
            time: state.time,
            base_pos: state.base_pos.to_f64(),
            base_rpy: state.base_rpy().to_f64(),
            q: f(&state.q),
            qd: f(&state.qd),
            tau: f(&data.tau_actuator),
            normal_force: data.total_normal_force.as_f64(),
            max_penetration: data
                .contact_depth
                .iter()
                .fold(0.0f64, |a, d| a.max(d.as_f64())),
        }
    }
}

/// The contact force on sphere `s`: the sum over its `ngeom` (sphere, geometry) slots, each slot's
/// force given by `slot_force` (`None` for a slot that is not there).
pub fn sphere_force(
    s: usize,
    ngeom: usize,
    slot_force: impl Fn(usize) -> Option<[f64; 3]>,
) -> [f64; 3] {
    let mut acc = [0.0; 3];
    for g in 0..ngeom {
        if let Some(c) = slot_force(s * ngeom + g) {
            for k in 0..3 {
                acc[k] += c[k];
            }
        }
    }
    acc
}

/// |sum of the contact forces on the `nspheres` spheres but `feet`|, each as [`sphere_force`].
pub fn body_force(
    nspheres: usize,
    feet: &[usize],
    ngeom: usize,
    slot_force: impl Fn(usize) -> Option<[f64; 3]>,
) -> f64 {
    let mut acc = [0.0f64; 3];
    for s in (0..nspheres).filter(|s| !feet.contains(s)) {
        let f = sphere_force(s, ngeom, &slot_force);
        for k in 0..3 {
            acc[k] += f[k];
        }
    }
    acc.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// A recorded simulation.
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    pub joint_names: Vec<String>,
    /// Names of the feet whose contact forces the samples carry.
    pub foot_names: Vec<String>,
    pub samples: Vec<Sample>,
    /// Whether the simulation stayed finite to the end.
    pub finite: bool,
}

/// Holds the pose `targets` under PD (`kp`, `kd`) for `duration` s from `state`, recording every
/// control step. Stops early if the state goes non-finite.
pub fn simulate_pd<T: Real>(
    model: &Model<T>,
    cfg: &SimConfig<T>,
    state: &mut State<T>,
    targets: &[T],
    kp: f64,
    kd: f64,
    duration: f64,
) -> Trajectory {
    let control = Control::pd(targets.to_vec(), T::of(kp), T::of(kd));
    simulate_with(model, cfg, state, duration, |_| control.clone())
}

/// Simulates `duration` s, asking `control_at(state)` for the control of each step.
pub fn simulate_with<T: Real>(
    model: &Model<T>,
    cfg: &SimConfig<T>,
    state: &mut State<T>,
    duration: f64,
    mut control_at: impl FnMut(&State<T>) -> Control<T>,
) -> Trajectory {
    let mut data = Data::new(model, cfg.terrain.ngeom());
    let steps = (duration / cfg.dt.as_f64()).round() as usize;
    let mut traj = Trajectory {
        joint_names: model.joints.iter().map(|j| j.name.clone()).collect(),
        foot_names: vec![],
        samples: Vec::with_capacity(steps + 1),
        finite: true,
    };
    traj.samples.push(Sample::record(state, &data));
    let world = World::of(model, cfg);
    for _ in 0..steps {
        let control = control_at(state);
        advance(model, cfg, &world, state, &control, &mut data);
        if !state.is_finite() {
            traj.finite = false;
            break;
        }
        traj.samples.push(Sample::record(state, &data));
    }
    traj
}

impl Trajectory {
    /// Writes the trajectory as CSV: time, base position, roll/pitch/yaw, q, qd, tau per joint,
    /// total normal contact force, deepest penetration. Written atomically and durably
    /// ([`crate::durable`]), so an existing file is never left half-written.
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        crate::durable::write_with(path, |_, file| {
            // RFC 4180 quoting: joint and link names may hold commas, quotes or spaces.
            let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
            let mut header = vec![
                "time".to_string(),
                "base_x".into(),
                "base_y".into(),
                "base_z".into(),
                "roll".into(),
                "pitch".into(),
                "yaw".into(),
            ];
            for kind in ["q", "qd", "tau"] {
                for n in &self.joint_names {
                    header.push(format!("{kind}_{n}"));
                }
            }
            header.push("contact_normal_force".into());
            header.push("max_penetration".into());
            header.push("body_contact_force".into());
            let first = self.samples.first();
            let has_targets = first.is_some_and(|s| !s.q_target.is_empty());
            if has_targets {
                for n in &self.joint_names {
                    header.push(format!("target_{n}"));
                }
            }
            let nfeet = first.map_or(0, |s| s.foot_forces.len());
            for k in 0..nfeet {
                let name = self
                    .foot_names
                    .get(k)
                    .cloned()
                    .unwrap_or(format!("foot{k}"));
                for axis in ["x", "y", "z"] {
                    header.push(format!("force_{name}_{axis}"));
                }
            }
            w.write_record(&header)?;
            for s in &self.samples {
                let mut row: Vec<String> = vec![format!("{:.4}", s.time)];
                row.extend(s.base_pos.iter().map(|v| format!("{v:.6}")));
                row.extend(s.base_rpy.iter().map(|v| format!("{v:.6}")));
                for v in s.q.iter().chain(&s.qd).chain(&s.tau) {
                    row.push(format!("{v:.6}"));
                }
                row.push(format!("{:.3}", s.normal_force));
                row.push(format!("{:.6}", s.max_penetration));
                row.push(format!("{:.3}", s.body_force));
                if has_targets {
                    row.extend(s.q_target.iter().map(|v| format!("{v:.6}")));
                }
                for f in &s.foot_forces {
                    row.extend(f.iter().map(|v| format!("{v:.3}")));
                }
                w.write_record(&row)?;
            }
            w.flush()
        })
    }
}
