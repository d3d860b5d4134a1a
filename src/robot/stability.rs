//! The largest physics step the explicit integration stays stable at, for a robot and its
//! contact, joint-stop and PD settings.
//!
//! Every penalty spring of the simulation (a sphere's contact normal and stiction springs, a
//! joint's PD and its stop) is, on its own, a damped oscillator `m x'' = -k x - c x'` on the mass
//! the spring sees. Semi-implicit Euler (`integrate`) keeps such an oscillator stable while
//! `h < 2 / (c/2m + sqrt(c^2/4m^2 + k/m))` (the Jury conditions of its step matrix; `2/omega`
//! undamped, `2m/c` for a damper alone). The mass a sphere's contact sees is its effective mass
//! along the direction, `1 / (J H^-1 J^T)` with `H` the mass matrix (CRBA) and `J` the point's
//! Jacobian, in the nominal pose; a joint's spring sees `1 / (H^-1)_jj` (its stop only where its
//! range is under a full turn). The step limit is the
//! smallest over every spring. The light lower legs and feet of small robots are what limit it.

use nalgebra::DMatrix;

use crate::dynamics::crba::crba;
use crate::dynamics::kinematics::{fwd_position, fwd_velocity};
use crate::dynamics::{ContactParams, Data, JointStopParams, State};
use crate::model::Model;
use crate::spatial::{Mat3Ext, Motion, Vec3};

/// The step limit and the spring that sets it.
#[derive(Clone, Debug, PartialEq)]
pub struct StepLimit {
    /// Largest stable physics step, s.
    pub step: f64,
    /// What limits it, in words.
    pub limited_by: String,
}

/// The largest stable step of a damped oscillator under semi-implicit Euler, s.
pub fn oscillator_limit(stiffness: f64, damping: f64, mass: f64) -> f64 {
    let a = damping / (2.0 * mass);
    let rate = a + (a * a + stiffness / mass).sqrt();
    if rate > 0.0 {
        2.0 / rate
    } else {
        f64::INFINITY
    }
}

/// The springs' settings a task simulates with: contact, joint stops and its PD gain pairs.
pub struct Springs<'a> {
    pub contact: &'a ContactParams<f64>,
    pub joint_stop: &'a JointStopParams<f64>,
    /// (kp, kd) of every controller the task runs (phases, policy, balance).
    pub gains: &'a [(f64, f64)],
}

/// The share of the linear bound that is reported as stable: the contact is one-sided and the
/// effective masses change with the pose. Standing, Solo12 chatters from 0.95 of its bound (at 0.8
/// it is at rest: tests/robots.rs); HyQ2Max's scan (`examples/stable_step.rs`: standing, dropped,
/// on its side) chatters at 1.4 ms against a contact bound of 1.77 ms (0.79).
pub const NONLINEAR_MARGIN: f64 = 0.75;

/// The largest stable physics step for `model` in its nominal pose under `springs`: the
/// smallest linear bound over its springs, times [`NONLINEAR_MARGIN`].
pub fn stable_step(model: &Model<f64>, springs: &Springs) -> StepLimit {
    let mut limit = linear_bound(model, springs);
    limit.step *= NONLINEAR_MARGIN;
    limit
}

/// The smallest linear bound over the springs.
fn linear_bound(model: &Model<f64>, springs: &Springs) -> StepLimit {
    let n = 6 + model.nq();
    let mut state = State::new(model, 1);
    state.q.copy_from_slice(&model.nominal_pose);
    let h = crba(model, &state);
    let h = DMatrix::from_fn(n, n, |r, c| h[r][c]);
    let Some(h_inv) = h.clone().cholesky().map(|c| c.inverse()) else {
        return StepLimit {
            step: 0.0,
            limited_by: "a mass matrix that is not positive definite".into(),
        };
    };
    let mut best = StepLimit {
        step: f64::INFINITY,
        limited_by: "nothing".into(),
    };
    let mut consider = |step: f64, what: &dyn Fn() -> String| {
        if step < best.step {
            best = StepLimit {
                step,
                limited_by: what(),
            };
        }
    };
    // Joints: PD and stops on the inertia each joint sees.
    for (j, joint) in model.joints.iter().enumerate() {
        let inertia = 1.0 / h_inv[(6 + j, 6 + j)];
        for &(kp, kd) in springs.gains {
            consider(oscillator_limit(kp, kd + joint.damping, inertia), &|| {
                format!(
                    "the PD (kp {kp}, kd {kd}) on joint '{}' ({inertia:.3e} kg m^2)",
                    joint.name
                )
            });
        }
        // A joint whose range spans a full turn has no stop it can reach in practice (its URDF
        // limits are placeholders: Solo12's +-10 rad, ANYmal's HFE and KFE +-3 pi).
        if joint.upper - joint.lower >= std::f64::consts::TAU {
            continue;
        }
        consider(
            oscillator_limit(
                springs.joint_stop.stiffness,
                springs.joint_stop.damping + joint.damping,
                inertia,
            ),
            &|| {
                format!(
                    "the joint stop on joint '{}' ({inertia:.3e} kg m^2)",
                    joint.name
                )
            },
        );
    }
    // Spheres: the contact point's Jacobian column by column (a unit generalised velocity each).
    let mut data = Data::new(model, 1);
    fwd_position(model, &state, &mut data);
    let mut columns: Vec<Vec<Motion<f64>>> = Vec::with_capacity(n);
    for i in 0..n {
        let mut s = state.clone();
        let mut e = [0.0; 6];
        if i < 6 {
            e[i] = 1.0;
        }
        s.base_vel = Motion::new(Vec3::new(e[0], e[1], e[2]), Vec3::new(e[3], e[4], e[5]));
        for (k, qd) in s.qd.iter_mut().enumerate() {
            *qd = if i == 6 + k { 1.0 } else { 0.0 };
        }
        fwd_velocity(model, &s, &mut data);
        columns.push(data.body_vel.clone());
    }
    for sphere in &model.spheres {
        let x = data.x_world_from_body[sphere.body];
        // The bottom of the sphere, in the body frame.
        let bottom = sphere.center - x.rot.tr_mul_vec(Vec3::new(0.0, 0.0, sphere.radius));
        let jacobian: Vec<Vec3<f64>> = columns
            .iter()
            .map(|v| {
                let v = v[sphere.body];
                x.rot.mul_vec(v.lin + v.ang.cross(&bottom))
            })
            .collect();
        let mass_along = |axis: usize| {
            let j = DMatrix::from_fn(1, n, |_, c| jacobian[c][axis]);
            1.0 / (&j * &h_inv * j.transpose())[(0, 0)]
        };
        let (normal, tangential) = (mass_along(2), mass_along(0).min(mass_along(1)));
        let c = springs.contact;
        consider(oscillator_limit(c.stiffness, c.damping, normal), &|| {
            format!(
                "the ground contact of a sphere on '{}' ({normal:.3} kg effective mass)",
                sphere.link
            )
        });
        consider(
            oscillator_limit(c.tangential_stiffness, c.tangential_damping, tangential),
            &|| {
                format!(
                    "the stiction spring of a sphere on '{}' ({tangential:.3} kg effective mass)",
                    sphere.link
                )
            },
        );
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound against a direct simulation of the oscillator: stable just below it, growing
    /// just above it.
    #[test]
    fn oscillator_limit_separates_stable_from_unstable_steps() {
        for (k, c, m) in [
            (1e5, 1e3, 1.0),
            (1e5, 0.0, 0.5),
            (0.0, 300.0, 0.2),
            (2e5, 2e3, 3.0),
        ] {
            let limit = oscillator_limit(k, c, m);
            let grows = |h: f64| {
                let (mut x, mut v) = (1e-3f64, 0.1f64);
                for _ in 0..20000 {
                    v += h * (-k * x - c * v) / m;
                    x += h * v;
                }
                !x.is_finite() || x.abs() >= 1.0
            };
            assert!(!grows(limit * 0.99), "k {k} c {c} m {m}: below {limit}");
            assert!(grows(limit * 1.01), "k {k} c {c} m {m}: above {limit}");
        }
    }
}
