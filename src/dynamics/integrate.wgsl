// Stage integrate (src/dynamics/integrate.rs).

// Stage integrate: semi-implicit Euler, velocities first, then positions with the new velocities.
fn integrate(h: f32) {
    base_vel = motion_add(base_vel, Motion(base_acc.ang * h, base_acc.lin * h));
    for (var j = 0u; j < NQ; j++) {
        qd[j] += qdd[j] * h;
    }
    let rot = quat_to_mat3(base_quat);
    base_pos += (rot * base_vel.lin) * h;
    base_quat = quat_integrate_local(base_quat, base_vel.ang, h);
    for (var j = 0u; j < NQ; j++) {
        q[j] += qd[j] * h;
    }
}
