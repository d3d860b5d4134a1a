// Test entry points (src/gpu/probe.rs): `probe_stages` runs the stages once on given states, for
// the parity tests against the CPU stages; `probe_spatial` runs each spatial function.

// Stage outputs of `probe_stages`, [population][PROBE_FLOATS].
@group(0) @binding(8) var<storage, read_write> probe: array<f32>;

// Per candidate: world pose of every body (rotation row-major, then translation), contact force
// and depth of every pair, base acceleration [angular; linear], qdd, tau.
const PROBE_FLOATS: u32 = NBODY * 12u + NPAIR * 4u + 6u + 2u * NQ;

@compute @workgroup_size(WORKGROUP_SIZE)
fn probe_stages(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.x;
    if r >= params.population {
        return;
    }
    load_world(r);
    load_state(r);
    eval_policy(params.first_step);
    fwd_actuation();
    fwd_tree(true);
    let ok = fwd_acceleration();
    store_state(r);
    var o = r * PROBE_FLOATS;
    for (var i = 0u; i < NBODY; i++) {
        let x = body_pose(i);
        for (var row = 0u; row < 3u; row++) {
            for (var col = 0u; col < 3u; col++) {
                probe[o] = x.rot[col][row];
                o++;
            }
        }
        for (var c = 0u; c < 3u; c++) {
            probe[o] = x.pos[c];
            o++;
        }
    }
    for (var p = 0u; p < NPAIR; p++) {
        let c = contacts[pair_slot(p)];
        for (var i = 0u; i < 4u; i++) {
            probe[o] = c[i];
            o++;
        }
    }
    var acc6 = array<f32, 6>(base_acc.ang.x, base_acc.ang.y, base_acc.ang.z, base_acc.lin.x, base_acc.lin.y, base_acc.lin.z);
    for (var c = 0u; c < 6u; c++) {
        probe[o] = select(0.0, acc6[c], ok);
        o++;
    }
    for (var j = 0u; j < NQ; j++) {
        probe[o] = qdd[j];
        o++;
    }
    for (var j = 0u; j < NQ; j++) {
        probe[o] = tau[j];
        o++;
    }
}

// `probe_spatial`: every function of src/spatial.wgsl on one case of random inputs per invocation,
// the outputs in a fixed order (src/gpu/probe.rs `SPATIAL_OUTPUTS` names them), for the
// per-function tests against the Rust spatial types.
// Inputs per case (SPATIAL_IN_FLOATS, set by the loader): vectors a, b, c, d; unit quaternions qa,
// qb; scalars s, t; a rotation r and a general matrix m (row-major); a symmetric positive-definite
// spatial matrix (blocks a, b, c, row-major); three values for the finiteness checks.
@group(0) @binding(10) var<storage, read> spatial_in: array<f32>;
@group(0) @binding(11) var<storage, read_write> spatial_out: array<f32>;

var<private> sp_i: u32;
var<private> sp_o: u32;

fn sp_f(k: u32) -> f32 {
    return spatial_in[sp_i + k];
}

fn sp_v3(k: u32) -> vec3<f32> {
    return vec3<f32>(sp_f(k), sp_f(k + 1u), sp_f(k + 2u));
}

fn sp_v4(k: u32) -> vec4<f32> {
    return vec4<f32>(sp_f(k), sp_f(k + 1u), sp_f(k + 2u), sp_f(k + 3u));
}

// A row-major 3x3 input as a (column-major) WGSL matrix.
fn sp_mat(k: u32) -> mat3x3<f32> {
    return transpose(mat3x3<f32>(sp_v3(k), sp_v3(k + 3u), sp_v3(k + 6u)));
}

fn put_f(v: f32) {
    spatial_out[sp_o] = v;
    sp_o++;
}

fn put_v3(v: vec3<f32>) {
    put_f(v.x);
    put_f(v.y);
    put_f(v.z);
}

fn put_v4(v: vec4<f32>) {
    put_v3(v.xyz);
    put_f(v.w);
}

// Row-major, as the inputs.
fn put_mat(m: mat3x3<f32>) {
    let t = transpose(m);
    put_v3(t[0]);
    put_v3(t[1]);
    put_v3(t[2]);
}

fn put_motion(m: Motion) {
    put_v3(m.ang);
    put_v3(m.lin);
}

fn put_force(f: Force) {
    put_v3(f.ang);
    put_v3(f.lin);
}

fn put_spatial(m: SpatialMat) {
    put_mat(m.a);
    put_mat(m.b);
    put_mat(m.c);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn probe_spatial(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.x;
    if r >= arrayLength(&spatial_in) / SPATIAL_IN_FLOATS {
        return;
    }
    sp_i = r * SPATIAL_IN_FLOATS;
    sp_o = r * SPATIAL_OUT_FLOATS;
    let a = sp_v3(0u);
    let b = sp_v3(3u);
    let c = sp_v3(6u);
    let d = sp_v3(9u);
    let qa = sp_v4(12u);
    let qb = sp_v4(16u);
    let s = sp_f(20u);
    let t = sp_f(21u);
    let x = Transform(sp_mat(22u), a);
    let m = sp_mat(31u);
    let sm = SpatialMat(sp_mat(40u), sp_mat(49u), sp_mat(58u));
    put_mat(skew(a));
    put_mat(outer(a, b));
    put_mat(axis_angle(normalize(b), s));
    put_mat(quat_to_mat3(qa));
    put_v4(quat_mul(qa, qb));
    put_v4(quat_integrate_local(qa, c, t));
    // Below 1e-12 rad: the first-order quaternion.
    put_v4(quat_integrate_local(qa, c * 1e-14, t));
    let xc = compose(x, Transform(m, b));
    put_mat(xc.rot);
    put_v3(xc.pos);
    put_v3(transform_point(x, c));
    put_motion(motion_to_child(x, Motion(b, c)));
    put_force(force_to_parent(x, Force(b, c)));
    put_motion(cross_motion(Motion(a, b), Motion(c, d)));
    put_force(cross_force(Motion(a, b), Force(c, d)));
    put_force(force_at_point(a, b));
    put_force(rigid_mul_motion(abs(s) + 0.1, d, m, Motion(b, c)));
    put_force(spatial_mul_motion(sm, Motion(a, b)));
    put_force(spatial_mul_angular(sm, c));
    put_spatial(spatial_sub_outer_scaled(sm, Force(a, b), t));
    put_spatial(spatial_to_parent(sm, x));
    put_spatial(spatial_add(sm, SpatialMat(m, x.rot, m)));
    let solved = spatial_solve(sm, Force(c, d));
    put_motion(solved.x);
    put_f(select(0.0, 1.0, solved.ok));
    put_motion(motion_add(Motion(a, b), Motion(c, d)));
    put_force(force_add(Force(a, b), Force(c, d)));
    put_force(force_sub(Force(a, b), Force(c, d)));
    put_force(force_scale(Force(a, b), s));
    put_f(select(0.0, 1.0, is_finite_f32(sp_f(67u))));
    put_f(select(0.0, 1.0, is_finite_f32(sp_f(68u))));
    put_f(select(0.0, 1.0, is_finite_f32(sp_f(69u))));
    put_f(select(0.0, 1.0, is_finite_vec3(vec3<f32>(sp_f(67u), sp_f(68u), sp_f(69u)))));
    // A box about a with half extents |b| + 0.1 and the point c: outside or inside it.
    let hit = box_hit(TerrainBox(a, 0.0, abs(b) + vec3<f32>(0.1), 0.0), c);
    put_v3(hit.normal);
    put_f(hit.distance);
}
