// One physics step as the chain of named stages of src/dynamics (read them side by side):
// fwd_position, fwd_velocity, fwd_actuation, fwd_contact, fwd_acceleration, integrate.
// The state and the scratch data live in private (per-invocation) memory.

// State (src/dynamics/state.rs `State`).
var<private> base_pos: vec3<f32>;
var<private> base_quat: vec4<f32>;
var<private> base_vel: Motion;
var<private> q: array<f32, NQ>;
var<private> qd: array<f32, NQ>;
var<private> anchor_point: array<vec3<f32>, NPAIR>;
var<private> anchor_active: array<bool, NPAIR>;

// Control: PD targets of this step.
var<private> q_target: array<f32, NQ>;

// Scratch (src/dynamics/state.rs `Data`).
var<private> x_parent_from_body: array<Transform, NBODY>;
var<private> x_world_from_body: array<Transform, NBODY>;
var<private> body_vel: array<Motion, NBODY>;
var<private> body_bias_acc: array<Motion, NBODY>;
var<private> body_ext_force: array<Force, NBODY>;
var<private> tau_actuator: array<f32, NQ>;
var<private> tau_demand: array<f32, NQ>;
var<private> tau: array<f32, NQ>;
var<private> qdd: array<f32, NQ>;
var<private> base_acc: Motion;
var<private> contact_force: array<vec3<f32>, NPAIR>;
var<private> contact_depth: array<f32, NPAIR>;
var<private> total_normal_force: f32;
var<private> ia: array<SpatialMat, NBODY>;
var<private> pa: array<Force, NBODY>;
var<private> u_force: array<Force, NBODY>;
var<private> d_inv: array<f32, NBODY>;
var<private> u: array<f32, NBODY>;
var<private> acc: array<Motion, NBODY>;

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

// Stage fwd_actuation: tau = clamp(Kp (q* - q) - Kd qd, +-effort) - b qd + one-sided joint stop.
fn fwd_actuation() {
    let ks = params.stop_stiffness;
    let ds = params.stop_damping;
    for (var j = 0u; j < NQ; j++) {
        let joint = model.joints[j];
        let qj = q[j];
        let qdj = qd[j];
        let demand = params.kp * (q_target[j] - qj) - params.kd * qdj;
        let actuator = min(max(demand, -joint.effort), joint.effort);
        var stop = 0.0;
        if qj > joint.upper {
            stop = min(-ks * (qj - joint.upper) - ds * qdj, 0.0);
        } else if qj < joint.lower {
            stop = max(ks * (joint.lower - qj) - ds * qdj, 0.0);
        }
        tau_demand[j] = demand;
        tau_actuator[j] = actuator;
        tau[j] = actuator - joint.damping * qdj + stop;
    }
}

// Closest-surface query of a sphere centre against one terrain geometry.
struct SurfaceHit {
    normal: vec3<f32>,
    distance: f32,
}

// An axis-aligned box: the closest point outside, or the nearest face inside.
fn box_hit(b: TerrainBox, p: vec3<f32>) -> SurfaceHit {
    let l = p - b.center;
    let h = b.half_extents;
    let clamped = min(max(l, -h), h);
    let d = l - clamped;
    let dist = length(d);
    if dist > 1e-9 {
        return SurfaceHit(d * (1.0 / dist), dist);
    }
    // Inside: leave through the nearest face (no dynamic indexing: see spatial_solve's note).
    let gaps = h - abs(l);
    let sign_l = select(vec3<f32>(1.0), vec3<f32>(-1.0), l < vec3<f32>(0.0));
    if gaps.x <= gaps.y && gaps.x <= gaps.z {
        return SurfaceHit(vec3<f32>(sign_l.x, 0.0, 0.0), -gaps.x);
    }
    if gaps.y <= gaps.z {
        return SurfaceHit(vec3<f32>(0.0, sign_l.y, 0.0), -gaps.y);
    }
    return SurfaceHit(vec3<f32>(0.0, 0.0, sign_l.z), -gaps.z);
}

// Stage fwd_contact: penalty normal force f_n = max(0, k d - c v_n), stiction spring
// f_t = -k_t (p - a)_t - c_t v_t limited by |f_t| <= mu f_n (anchor dragged when sliding).
fn fwd_contact() {
    for (var i = 0u; i < NBODY; i++) {
        body_ext_force[i] = force_zero();
    }
    total_normal_force = 0.0;
    for (var s = 0u; s < NSPHERE; s++) {
        let sphere = model.spheres[s];
        let x = x_world_from_body[sphere.body];
        let centre = transform_point(x, sphere.center);
        for (var g = 0u; g < NGEOM; g++) {
            let slot = s * NGEOM + g;
            var hit: SurfaceHit;
            if g == 0u {
                if params.ground == 0u {
                    contact_depth[slot] = 0.0;
                    contact_force[slot] = vec3<f32>(0.0);
                    anchor_active[slot] = false;
                    continue;
                }
                hit = SurfaceHit(vec3<f32>(0.0, 0.0, 1.0), centre.z);
            } else {
                hit = box_hit(model.boxes[g - 1u], centre);
            }
            let depth = sphere.radius - hit.distance;
            contact_depth[slot] = depth;
            if depth <= 0.0 {
                contact_force[slot] = vec3<f32>(0.0);
                anchor_active[slot] = false;
                continue;
            }
            let n = hit.normal;
            let point = centre - n * hit.distance;
            // Velocity of the body's material point there, in the world.
            let v = body_vel[sphere.body];
            let omega_w = x.rot * v.ang;
            let vel = x.rot * v.lin + cross(omega_w, point - x.pos);
            let vn = dot(vel, n);
            let fn_mag = max(params.contact_stiffness * depth - params.contact_damping * vn, 0.0);
            if !anchor_active[slot] {
                anchor_active[slot] = true;
                anchor_point[slot] = point;
            }
            let delta = point - anchor_point[slot];
            let delta_t = delta - n * dot(delta, n);
            let vel_t = vel - n * vn;
            var ft = -(delta_t * params.tangential_stiffness + vel_t * params.tangential_damping);
            let ft_norm = length(ft);
            let limit = params.friction * fn_mag;
            if ft_norm > limit {
                // Sliding: Coulomb force against the motion, anchor dragged to the cone's edge.
                if ft_norm > 0.0 {
                    ft = ft * (limit / ft_norm);
                } else {
                    ft = vec3<f32>(0.0);
                }
                anchor_point[slot] = point + ft * (1.0 / params.tangential_stiffness);
            }
            let f = n * fn_mag + ft;
            contact_force[slot] = f;
            total_normal_force += fn_mag;
            let rt = transpose(x.rot);
            body_ext_force[sphere.body] = force_add(
                body_ext_force[sphere.body],
                force_at_point(rt * f, rt * (point - x.pos)),
            );
        }
    }
}

fn body_spatial_inertia(i: u32) -> SpatialMat {
    let b = model.bodies[i];
    let identity = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    return SpatialMat(b.inertia_origin, skew(b.com) * b.mass, identity * b.mass);
}

// Stage fwd_acceleration: Featherstone's articulated-body algorithm with a floating base, gravity
// folded into the root (proper accelerations). Returns false if the base inertia is singular.
fn fwd_acceleration() -> bool {
    // Passes 1 and 2: articulated inertias and bias forces, leaves to base.
    for (var i = 0u; i < NBODY; i++) {
        let b = model.bodies[i];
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
