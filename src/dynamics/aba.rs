//! Stage 5: forward dynamics by Featherstone's articulated-body algorithm, floating base.
//!
//! Gravity is folded into the root (Pinocchio's `a_gf[0] = -gravity`): the passes work with proper
//! accelerations `a' = a - a_g`, `a_g = [0; g]`, so no body needs a gravity force.

use crate::dynamics::config::SimConfig;
use crate::dynamics::kinematics::{fwd_position, fwd_velocity};
use crate::dynamics::state::{Data, State};
use crate::dynamics::world::World;
use crate::model::Model;
use crate::spatial::{Force, Lane, Mat3, Mat3Ext, Motion, Real, RigidInertia, Vec3, splat_vec};

/// Passes 1 and 2: articulated inertias `ia` and bias forces `pa`, from the leaves to the base.
#[inline(always)]
fn articulated_backward<L: Lane>(model: &Model<L::Elem>, world: &World<L>, data: &mut Data<L>) {
    let nb = model.nbody();
    for i in 0..nb {
        let b = &world.bodies[i];
        let inertia = RigidInertia {
            mass: b.mass,
            com: b.com,
            inertia_com: Mat3::zeros(),
        };
        let v = data.body_vel[i];
        data.ia[i] = b.inertia;
        // p_i = v x* (I v) - f_ext
        let h = inertia.mul_motion(&data.ia[i].a, v);
        data.pa[i] = v.cross_force(h) - data.body_ext_force[i];
    }
    for i in (1..nb).rev() {
        let s = splat_vec(model.body_axis[i]);
        let u_force = data.ia[i].mul_angular(s); // U = I^A S
        let d = s.dot(&u_force.ang); // D = S^T U
        let d_inv = L::one() / d;
        let u = data.tau[i - 1] - s.dot(&data.pa[i].ang); // u = tau - S^T p^A
        data.u_force[i] = u_force;
        data.d_inv[i] = d_inv;
        data.u[i] = u;
        // I^a = I^A - U U^T / D;  p^a = p^A + I^a c + U u / D
        let ia = data.ia[i].sub_outer_scaled(u_force, d_inv);
        let pa = data.pa[i] + ia.mul_motion(data.body_bias_acc[i]) + u_force.scale(u * d_inv);
        let x = data.x_parent_from_body[i];
        let parent = model.body_parent[i];
        let ia_parent = ia.to_parent(&x);
        data.ia[parent].add_assign(&ia_parent);
        let pa_parent = x.force_to_parent(pa);
        data.pa[parent] += pa_parent;
    }
}

/// Stage `fwd_acceleration`: base spatial acceleration (`data.base_acc`, base frame) and joint
/// accelerations (`data.qdd`) from the joint torques `data.tau` and external forces
/// `data.body_ext_force`, with the world's inertias. Needs the outputs of `fwd_position` and `fwd_velocity`.
/// Returns false if the base's articulated inertia is singular in every lane (a non-finite
/// state); a lane where it alone is singular gets non-finite accelerations.
#[inline(always)]
pub fn fwd_acceleration<L: Lane>(
    model: &Model<L::Elem>,
    cfg: &SimConfig<L::Elem>,
    world: &World<L>,
    state: &State<L>,
    data: &mut Data<L>,
) -> bool {
    articulated_backward(model, world, data);
    // Pass 3: I^A_0 a'_0 + p^A_0 = 0 for the free base.
    let (a0, invertible) = data.ia[0].solve_lanes(Force::zero() - data.pa[0]);
    if !L::any(invertible) {
        let nan = L::of(f64::NAN);
        data.base_acc = Motion::new(Vec3::zeros(), Vec3::new(nan, nan, nan));
        return false;
    }
    data.acc[0] = a0;
    for i in 1..model.nbody() {
        let parent = model.body_parent[i];
        // a'_i = X a'_parent + c_i;  qdd = (u - U^T a'_i) / D;  a'_i += S qdd
        let a =
            data.x_parent_from_body[i].motion_to_child(data.acc[parent]) + data.body_bias_acc[i];
        let uf = data.u_force[i];
        let qdd = (data.u[i] - (uf.ang.dot(&a.ang) + uf.lin.dot(&a.lin))) * data.d_inv[i];
        data.qdd[i - 1] = qdd;
        data.acc[i] = Motion::new(a.ang + splat_vec::<L>(model.body_axis[i]) * qdd, a.lin);
    }
    // Back from proper to true acceleration: a_0 = a'_0 + [0; R^T g].
    let g_base = state.base_rot().tr_mul_vec(splat_vec(cfg.gravity));
    data.base_acc = Motion::new(a0.ang, a0.lin + g_base);
    true
}

/// Forward dynamics for given joint torques and body-frame external forces (no contact, no
/// actuation model): returns (base acceleration in the base frame, joint accelerations).
pub fn aba<T: Real>(
    model: &Model<T>,
    gravity: Vec3<T>,
    state: &State<T>,
    tau: &[T],
    ext: Option<&[Force<T>]>,
) -> (Motion<T>, Vec<T>) {
    let mut data = Data::new(model, 1);
    let cfg = SimConfig {
        gravity,
        ..SimConfig::default()
    };
    fwd_position(model, state, &mut data);
    fwd_velocity(model, state, &mut data);
    data.tau.copy_from_slice(tau);
    if let Some(ext) = ext {
        data.body_ext_force.copy_from_slice(ext);
    }
    fwd_acceleration(model, &cfg, &World::of(model, &cfg), state, &mut data);
    (data.base_acc, data.qdd)
}

/// `D_j = S_j^T I^A_j S_j` of every joint at q = 0, at rest: the inertia each joint's motor sees.
pub fn joint_space_inertias(model: &Model<f64>) -> Vec<f64> {
    let state = zero_state(model);
    let mut data = Data::new(model, 1);
    fwd_position(model, &state, &mut data);
    fwd_velocity(model, &state, &mut data);
    articulated_backward(model, &World::of(model, &SimConfig::default()), &mut data);
    (1..model.nbody()).map(|i| 1.0 / data.d_inv[i]).collect()
}

/// Whether the floating base's articulated inertia at q = 0 is positive definite.
pub fn base_articulated_inertia_is_invertible(model: &Model<f64>) -> bool {
    let state = zero_state(model);
    let mut data = Data::new(model, 1);
    fwd_position(model, &state, &mut data);
    fwd_velocity(model, &state, &mut data);
    articulated_backward(model, &World::of(model, &SimConfig::default()), &mut data);
    data.ia[0].solve(Force::zero()).is_some()
}

fn zero_state(model: &Model<f64>) -> State<f64> {
    let mut s = State::new(model, 1);
    s.q.iter_mut().for_each(|q| *q = 0.0);
    s
}
