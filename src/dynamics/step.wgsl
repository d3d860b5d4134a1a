// One control step as the chain of named stages (src/dynamics/step.rs): fwd_actuation, then
// fwd_position, fwd_velocity and fwd_contact body by body in one sweep (fwd_tree), then
// fwd_acceleration, integrate. The CPU runs each stage over the whole tree in turn; the GPU runs
// the same arithmetic per body, keeping only the body in hand and its parent's values.

fn state_is_finite() -> bool {
    var ok = is_finite_vec3(base_pos) && is_finite_vec3(base_quat.xyz) && is_finite_f32(base_quat.w);
    ok = ok && is_finite_vec3(base_vel.ang) && is_finite_vec3(base_vel.lin);
    for (var j = 0u; j < NQ; j++) {
        ok = ok && is_finite_f32(q[j]) && is_finite_f32(qd[j]);
    }
    return ok;
}

// Stages fwd_position, fwd_velocity and fwd_contact, and the bias forces of fwd_acceleration's
// first pass, from the base to the feet: a body's pose and twist follow from its parent's, the
// base's or the body before's (a leg's bodies are consecutive: src/gpu/mod.rs checks it). What
// fwd_acceleration needs of a body goes to the scratch buffer; its world pose too in the last
// substep (for the running cost and the probe).
fn fwd_tree(last_substep: bool) {
    total_normal_force = 0.0;
    let x0 = base_transform();
    let ext0 = fwd_contact_body(0u, x0, base_vel);
    scratch_write_force(0u, SCRATCH_BIAS_FORCE, articulated_bias(0u, base_vel, ext0));
    if last_substep {
        scratch_write_pose(0u, x0);
    }
    var x_prev = x0;
    var v_prev = base_vel;
    for (var i = 1u; i < NBODY; i++) {
        if model.bodies[i].parent == 0u {
            x_prev = x0;
            v_prev = base_vel;
        }
        let x = joint_transform(i);
        let x_world = compose(x_prev, x);
        let vj = joint_motion(i);
        let v = body_velocity(x, v_prev, vj);
        // c_i = v_i x (S_i qd_i)
        scratch_write_motion(i, SCRATCH_BIAS_ACC, cross_motion(v, vj));
        let ext = fwd_contact_body(i, x_world, v);
        scratch_write_force(i, SCRATCH_BIAS_FORCE, articulated_bias(i, v, ext));
        if last_substep {
            scratch_write_pose(i, x_world);
        }
        x_prev = x_world;
        v_prev = v;
    }
}

// One control step (src/dynamics/step.rs `step`): the stages, once per physics substep.
fn step() -> bool {
    let h = params.physics_dt;
    let substeps = max(params.substeps, 1u);
    for (var sub = 0u; sub < substeps; sub++) {
        fwd_actuation();
        fwd_tree(sub + 1u == substeps);
        if !fwd_acceleration() {
            return false;
        }
        integrate(h);
    }
    return state_is_finite();
}
