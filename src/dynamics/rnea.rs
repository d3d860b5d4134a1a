//! Inverse dynamics by the recursive Newton-Euler algorithm (an independent check of ABA).

use crate::dynamics::kinematics::{fwd_position, fwd_velocity};
use crate::dynamics::state::{Data, State};
use crate::dynamics::world::body_spatial_inertia;
use crate::model::Model;
use crate::spatial::{Force, Mat3Ext, Motion, Real, Vec3};

/// The forces needed for the given accelerations: returns (the wrench on the base in its frame,
/// which is zero for a free-floating robot's true motion, and the joint torques).
pub fn rnea<T: Real>(
    model: &Model<T>,
    gravity: Vec3<T>,
    state: &State<T>,
    base_acc: Motion<T>,
    qdd: &[T],
    ext: Option<&[Force<T>]>,
) -> (Force<T>, Vec<T>) {
    let nb = model.nbody();
    let mut data = Data::new(model, 1);
    fwd_position(model, state, &mut data);
    fwd_velocity(model, state, &mut data);
    let g_base = state.base_rot().tr_mul_vec(gravity);
    let mut acc = vec![Motion::zero(); nb];
    let mut f = vec![Force::zero(); nb];
    // Proper accelerations: a' = a - [0; g].
    acc[0] = Motion::new(base_acc.ang, base_acc.lin - g_base);
    for i in 1..nb {
        let s = model.body_axis[i];
        acc[i] = data.x_parent_from_body[i].motion_to_child(acc[model.body_parent[i]])
            + data.body_bias_acc[i]
            + Motion::new(s.scale(qdd[i - 1]), Vec3::zeros());
    }
    for i in 0..nb {
        let inertia = body_spatial_inertia(model, i);
        let v = data.body_vel[i];
        // f_i = I a_i + v x* I v - f_ext
        f[i] = inertia.mul_motion(acc[i]) + v.cross_force(inertia.mul_motion(v));
        if let Some(ext) = ext {
            f[i] -= ext[i];
        }
    }
    let mut tau = vec![T::zero(); model.nq()];
    for i in (1..nb).rev() {
        tau[i - 1] = model.body_axis[i].dot(&f[i].ang);
        let fp = data.x_parent_from_body[i].force_to_parent(f[i]);
        f[model.body_parent[i]] += fp;
    }
    (f[0], tau)
}
