// Stage fwd_acceleration (src/dynamics/aba.rs).

// Body i's inertia in this invocation's world.
fn world_body(i: u32) -> WorldBody {
    return world_bodies[world_index * NBODY + i];
}

fn body_spatial_inertia(i: u32) -> SpatialMat {
    let b = world_body(i);
    let identity = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    return SpatialMat(b.inertia_origin, skew(b.com) * b.mass, identity * b.mass);
}

// Stage fwd_acceleration: Featherstone's articulated-body algorithm with a floating base, gravity
// folded into the root (proper accelerations). Returns false if the base inertia is singular.
fn fwd_acceleration() -> bool {
    // Passes 1 and 2: articulated inertias and bias forces, leaves to base.
    for (var i = 0u; i < NBODY; i++) {
        let b = world_body(i);
        let v = body_vel[i];
        ia[i] = body_spatial_inertia(i);
        // p_i = v x* (I v) - f_ext
        let h = rigid_mul_motion(b.mass, b.com, b.inertia_origin, v);
        pa[i] = force_sub(cross_force(v, h), body_ext_force[i]);
    }
    for (var ii = 1u; ii < NBODY; ii++) {
        let i = NBODY - ii;
        let b = model.bodies[i];
        let s = b.axis;
        let uf = spatial_mul_angular(ia[i], s); // U = I^A S
        let d = dot(s, uf.ang); // D = S^T U
        let di = 1.0 / d;
        let ui = tau[i - 1u] - dot(s, pa[i].ang); // u = tau - S^T p^A
        u_force[i] = uf;
        d_inv[i] = di;
        u[i] = ui;
        // I^a = I^A - U U^T / D;  p^a = p^A + I^a c + U u / D
        let ia_i = spatial_sub_outer_scaled(ia[i], uf, di);
        let pa_i = force_add(force_add(pa[i], spatial_mul_motion(ia_i, body_bias_acc[i])), force_scale(uf, ui * di));
        let x = x_parent_from_body[i];
        ia[b.parent] = spatial_add(ia[b.parent], spatial_to_parent(ia_i, x));
        pa[b.parent] = force_add(pa[b.parent], force_to_parent(x, pa_i));
    }
    // Pass 3: I^A_0 a'_0 + p^A_0 = 0 for the free base, then down the tree.
    let solved = spatial_solve(ia[0], force_sub(force_zero(), pa[0]));
    if !solved.ok {
        return false;
    }
    let a0 = solved.x;
    acc[0] = a0;
    for (var i = 1u; i < NBODY; i++) {
        let b = model.bodies[i];
        // a'_i = X a'_parent + c_i;  qdd = (u - U^T a'_i) / D;  a'_i += S qdd
        let a = motion_add(motion_to_child(x_parent_from_body[i], acc[b.parent]), body_bias_acc[i]);
        let uf = u_force[i];
        let qddi = (u[i] - (dot(uf.ang, a.ang) + dot(uf.lin, a.lin))) * d_inv[i];
        qdd[i - 1u] = qddi;
        acc[i] = Motion(a.ang + b.axis * qddi, a.lin);
    }
    // Proper to true acceleration: a_0 = a'_0 + [0; R^T g].
    let g_base = transpose(quat_to_mat3(base_quat)) * params.gravity;
    base_acc = Motion(a0.ang, a0.lin + g_base);
    return true;
}
