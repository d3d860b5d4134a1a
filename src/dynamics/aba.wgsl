// Stage fwd_acceleration (src/dynamics/aba.rs), with the bias forces of its first pass computed in
// the sweep from the base (`articulated_bias`, called by src/dynamics/step.wgsl's `fwd_tree`).

// Body i's inertia in this invocation's world.
fn world_body(i: u32) -> WorldBody {
    return world_bodies[world_index * NBODY + i];
}

fn body_spatial_inertia(i: u32) -> SpatialMat {
    let b = world_body(i);
    let identity = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    return SpatialMat(b.inertia_origin, skew(b.com) * b.mass, identity * b.mass);
}

// Pass 1, body i (twist v, external force ext): p_i = v x* (I v) - f_ext.
fn articulated_bias(i: u32, v: Motion, ext: Force) -> Force {
    let b = world_body(i);
    let h = rigid_mul_motion(b.mass, b.com, b.inertia_origin, v);
    return force_sub(cross_force(v, h), ext);
}

// Stage fwd_acceleration: Featherstone's articulated-body algorithm with a floating base, gravity
// folded into the root (proper accelerations). Needs fwd_tree's bias accelerations and forces.
// Returns false if the base inertia is singular.
fn fwd_acceleration() -> bool {
    // Pass 2, from the feet up: a body's articulated inertia is its own plus its child's, carried
    // body to body up a leg (zero below a foot); a leg's top body folds into the trunk's before the
    // next leg's is built.
    var trunk_ia = body_spatial_inertia(0u);
    var trunk_pa = scratch_read_force(0u, SCRATCH_BIAS_FORCE);
    var carry_ia: SpatialMat;
    var carry_pa = force_zero();
    for (var ii = 1u; ii < NBODY; ii++) {
        let i = NBODY - ii;
        let b = model.bodies[i];
        let s = b.axis;
        let ia = spatial_add(body_spatial_inertia(i), carry_ia);
        let pa = force_add(scratch_read_force(i, SCRATCH_BIAS_FORCE), carry_pa);
        let uf = spatial_mul_angular(ia, s); // U = I^A S
        let d = dot(s, uf.ang); // D = S^T U
        let di = 1.0 / d;
        let ui = tau[i - 1u] - dot(s, pa.ang); // u = tau - S^T p^A
        scratch_write_force(i, SCRATCH_U_FORCE, uf);
        bodies_scratch[scratch_slot(i, SCRATCH_D_INV_U)] = vec4<f32>(di, ui, 0.0, 0.0);
        // I^a = I^A - U U^T / D;  p^a = p^A + I^a c + U u / D
        let ia_i = spatial_sub_outer_scaled(ia, uf, di);
        let c = scratch_read_motion(i, SCRATCH_BIAS_ACC);
        let pa_i = force_add(force_add(pa, spatial_mul_motion(ia_i, c)), force_scale(uf, ui * di));
        let x = joint_transform(i);
        carry_ia = spatial_to_parent(ia_i, x);
        carry_pa = force_to_parent(x, pa_i);
        if b.parent == 0u {
            trunk_ia = spatial_add(trunk_ia, carry_ia);
            trunk_pa = force_add(trunk_pa, carry_pa);
            carry_ia = SpatialMat();
            carry_pa = force_zero();
        }
    }
    // Pass 3: I^A_0 a'_0 + p^A_0 = 0 for the free base, then down the tree, a leg's bodies each from
    // the one before.
    let solved = spatial_solve(trunk_ia, force_sub(force_zero(), trunk_pa));
    if !solved.ok {
        return false;
    }
    let a0 = solved.x;
    // The parent's a' (the body before's, or the base's at a leg's top).
    var a_parent = a0;
    for (var i = 1u; i < NBODY; i++) {
        let b = model.bodies[i];
        if b.parent == 0u {
            a_parent = a0;
        }
        // a'_i = X a'_parent + c_i;  qdd = (u - U^T a'_i) / D;  a'_i += S qdd
        let a = motion_add(motion_to_child(joint_transform(i), a_parent), scratch_read_motion(i, SCRATCH_BIAS_ACC));
        let uf = scratch_read_force(i, SCRATCH_U_FORCE);
        let du = bodies_scratch[scratch_slot(i, SCRATCH_D_INV_U)];
        let qddi = (du.y - (dot(uf.ang, a.ang) + dot(uf.lin, a.lin))) * du.x;
        qdd[i - 1u] = qddi;
        a_parent = Motion(a.ang + b.axis * qddi, a.lin);
    }
    // Proper to true acceleration: a_0 = a'_0 + [0; R^T g].
    let g_base = transpose(quat_to_mat3(base_quat)) * params.gravity;
    base_acc = Motion(a0.ang, a0.lin + g_base);
    return true;
}
