// Stages fwd_position and fwd_velocity (src/dynamics/kinematics.rs).

// Stage fwd_position: x_parent_from_body[i] = x_parent_from_joint[i] Rot(axis_i, q_i), world poses down the tree.
fn fwd_position() {
    let base = Transform(quat_to_mat3(base_quat), base_pos);
    x_parent_from_body[0] = base;
    x_world_from_body[0] = base;
    for (var i = 1u; i < NBODY; i++) {
        let b = model.bodies[i];
        let x = Transform(b.rot * axis_angle(b.axis, q[i - 1u]), b.pos);
        x_parent_from_body[i] = x;
        x_world_from_body[i] = compose(x_world_from_body[b.parent], x);
    }
}

// Stage fwd_velocity: v_i = X_i^-1 v_parent + S_i qd_i, c_i = v_i x (S_i qd_i).
fn fwd_velocity() {
    body_vel[0] = base_vel;
    body_bias_acc[0] = motion_zero();
    for (var i = 1u; i < NBODY; i++) {
        let b = model.bodies[i];
        let vj = Motion(b.axis * qd[i - 1u], vec3<f32>(0.0));
        let v = motion_add(motion_to_child(x_parent_from_body[i], body_vel[b.parent]), vj);
        body_vel[i] = v;
        body_bias_acc[i] = cross_motion(v, vj);
    }
}
