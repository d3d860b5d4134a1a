// Stages fwd_position and fwd_velocity (src/dynamics/kinematics.rs), one body at a time: the sweep
// of src/dynamics/step.wgsl calls them from the base to the feet with its parent's values.

fn base_transform() -> Transform {
    return Transform(quat_to_mat3(base_quat), base_pos);
}

// Stage fwd_position, body i: x_parent_from_body[i] = x_parent_from_joint[i] Rot(axis_i, q_i).
fn joint_transform(i: u32) -> Transform {
    let b = model.bodies[i];
    return Transform(b.rot * axis_angle(b.axis, q[i - 1u]), b.pos);
}

// The motion its joint adds, S_i qd_i.
fn joint_motion(i: u32) -> Motion {
    return Motion(model.bodies[i].axis * qd[i - 1u], vec3<f32>(0.0));
}

// Stage fwd_velocity, body i: v_i = X_i^-1 v_parent + S_i qd_i.
fn body_velocity(x: Transform, v_parent: Motion, vj: Motion) -> Motion {
    return motion_add(motion_to_child(x, v_parent), vj);
}
