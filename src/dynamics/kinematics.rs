//! Stages 1 and 2: forward kinematics (positions) and body velocities.

use crate::dynamics::state::{Data, State};
use crate::model::Model;
use crate::spatial::{Lane, Mat3, Mat3Ext, Motion, Transform, Vec3, splat_mat, splat_vec};

/// Stage `fwd_position`: `x_parent_from_body[i] = x_parent_from_joint[i] * Rot(axis_i, q_i)` and
/// `x_world_from_body` down the tree.
#[inline(always)]
pub fn fwd_position<L: Lane>(model: &Model<L::Elem>, state: &State<L>, data: &mut Data<L>) {
    let base = Transform::new(state.base_rot(), state.base_pos);
    data.x_parent_from_body[0] = base;
    data.x_world_from_body[0] = base;
    for i in 1..model.nbody() {
        let joint_rot = Mat3::axis_angle(splat_vec(model.body_axis[i]), state.q[i - 1]);
        let xj = &model.body_x_parent_from_joint[i];
        let x = Transform::new(splat_mat::<L>(&xj.rot) * joint_rot, splat_vec(xj.pos));
        data.x_parent_from_body[i] = x;
        data.x_world_from_body[i] = data.x_world_from_body[model.body_parent[i]].compose(&x);
    }
}

/// Stage `fwd_velocity`: body twists in body frames, `v_i = X_i^-1 v_parent + S_i qd_i`, and the
/// velocity-product accelerations `c_i = v_i x (S_i qd_i)`.
#[inline(always)]
pub fn fwd_velocity<L: Lane>(model: &Model<L::Elem>, state: &State<L>, data: &mut Data<L>) {
    data.body_vel[0] = state.base_vel;
    data.body_bias_acc[0] = Motion::zero();
    for i in 1..model.nbody() {
        let vj = Motion::new(
            splat_vec::<L>(model.body_axis[i]) * state.qd[i - 1],
            Vec3::zeros(),
        );
        let v =
            data.x_parent_from_body[i].motion_to_child(data.body_vel[model.body_parent[i]]) + vj;
        data.body_vel[i] = v;
        data.body_bias_acc[i] = v.cross_motion(vj);
    }
}
