// One control step as the chain of named stages (src/dynamics/step.rs):
// fwd_position, fwd_velocity, fwd_actuation, fwd_contact, fwd_acceleration, integrate.

fn state_is_finite() -> bool {
    var ok = is_finite_vec3(base_pos) && is_finite_vec3(base_quat.xyz) && is_finite_f32(base_quat.w);
    ok = ok && is_finite_vec3(base_vel.ang) && is_finite_vec3(base_vel.lin);
    for (var j = 0u; j < NQ; j++) {
        ok = ok && is_finite_f32(q[j]) && is_finite_f32(qd[j]);
    }
    return ok;
}

// One control step (src/dynamics/step.rs `step`): the stages, once per physics substep.
fn step() -> bool {
    let h = params.physics_dt;
    for (var sub = 0u; sub < max(params.substeps, 1u); sub++) {
        fwd_position();
        fwd_velocity();
        fwd_actuation();
        fwd_contact();
        if !fwd_acceleration() {
            return false;
        }
        integrate(h);
    }
    return state_is_finite();
}
