// Spatial algebra, [angular; linear] order, mirroring src/spatial/ (vectors.rs, algebra.rs; f32).
// WGSL matrices are column-major: `m * v` is the CPU's `mul_vec`, `transpose(m) * v` its `tr_mul_vec`.

struct Motion {
    ang: vec3<f32>,
    lin: vec3<f32>,
}

struct Force {
    ang: vec3<f32>,
    lin: vec3<f32>,
}

// x_a_from_b: p_a = rot p_b + pos.
struct Transform {
    rot: mat3x3<f32>,
    pos: vec3<f32>,
}

// Symmetric 6x6 [[a, b], [b^T, c]].
struct SpatialMat {
    a: mat3x3<f32>,
    b: mat3x3<f32>,
    c: mat3x3<f32>,
}

fn motion_zero() -> Motion {
    return Motion(vec3<f32>(0.0), vec3<f32>(0.0));
}

fn force_zero() -> Force {
    return Force(vec3<f32>(0.0), vec3<f32>(0.0));
}

fn motion_add(a: Motion, b: Motion) -> Motion {
    return Motion(a.ang + b.ang, a.lin + b.lin);
}

fn force_add(a: Force, b: Force) -> Force {
    return Force(a.ang + b.ang, a.lin + b.lin);
}

fn force_sub(a: Force, b: Force) -> Force {
    return Force(a.ang - b.ang, a.lin - b.lin);
}

fn force_scale(f: Force, s: f32) -> Force {
    return Force(f.ang * s, f.lin * s);
}

fn skew(v: vec3<f32>) -> mat3x3<f32> {
    // Columns of [[0, -z, y], [z, 0, -x], [-y, x, 0]].
    return mat3x3<f32>(
        vec3<f32>(0.0, v.z, -v.y),
        vec3<f32>(-v.z, 0.0, v.x),
        vec3<f32>(v.y, -v.x, 0.0),
    );
}

// Outer product a b^T.
fn outer(a: vec3<f32>, b: vec3<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(a * b.x, a * b.y, a * b.z);
}

// Rodrigues: R = I + sin(a) K + (1 - cos(a)) K^2.
fn axis_angle(axis: vec3<f32>, angle: f32) -> mat3x3<f32> {
    let k = skew(axis);
    let identity = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    return identity + k * sin(angle) + (k * k) * (1.0 - cos(angle));
}

// Unit quaternion (x, y, z, w) to a rotation matrix.
fn quat_to_mat3(q: vec4<f32>) -> mat3x3<f32> {
    let x = q.x;
    let y = q.y;
    let z = q.z;
    let w = q.w;
    return mat3x3<f32>(
        vec3<f32>(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)),
        vec3<f32>(2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x)),
        vec3<f32>(2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)),
    );
}

// Hamilton product a b.
fn quat_mul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    );
}

// q exp(omega dt / 2), normalised (body-frame angular velocity).
fn quat_integrate_local(q: vec4<f32>, omega: vec3<f32>, dt: f32) -> vec4<f32> {
    let n = length(omega);
    let angle = n * dt;
    // Below 1e-12 rad the first-order quaternion (no division by the norm); both, one selected.
    let half = angle * 0.5;
    let exact = vec4<f32>(omega * (1.0 / n) * sin(half), cos(half));
    let small = vec4<f32>(omega * (dt * 0.5), 1.0);
    let dq = select(small, exact, angle > 1e-12);
    let r = quat_mul(q, dq);
    return r / length(r);
}

// x_a_from_c = x_a_from_b x_b_from_c.
fn compose(a: Transform, b: Transform) -> Transform {
    return Transform(a.rot * b.rot, a.rot * b.pos + a.pos);
}

fn transform_point(x: Transform, p: vec3<f32>) -> vec3<f32> {
    return x.rot * p + x.pos;
}

// Motion from frame a to frame b: omega_b = R^T omega_a, v_b = R^T (v_a - p x omega_a).
fn motion_to_child(x: Transform, m: Motion) -> Motion {
    let rt = transpose(x.rot);
    return Motion(rt * m.ang, rt * (m.lin - cross(x.pos, m.ang)));
}

// Force from frame b to frame a: f_a = R f_b, n_a = R n_b + p x f_a.
fn force_to_parent(x: Transform, f: Force) -> Force {
    let lin = x.rot * f.lin;
    return Force(x.rot * f.ang + cross(x.pos, lin), lin);
}

// Motion cross product v x_m m = [w x m_w; w x m_v + v x m_w].
fn cross_motion(v: Motion, m: Motion) -> Motion {
    return Motion(cross(v.ang, m.ang), cross(v.ang, m.lin) + cross(v.lin, m.ang));
}

// Force cross product v x_f f = [w x n + v x f; w x f].
fn cross_force(v: Motion, f: Force) -> Force {
    return Force(cross(v.ang, f.ang) + cross(v.lin, f.lin), cross(v.ang, f.lin));
}

// A force f applied at point p, as a spatial force about the origin.
fn force_at_point(f: vec3<f32>, p: vec3<f32>) -> Force {
    return Force(cross(p, f), f);
}

// Rigid-body momentum I v = [I_o w + m c x v; m (v - c x w)].
fn rigid_mul_motion(mass: f32, com: vec3<f32>, inertia_origin: mat3x3<f32>, v: Motion) -> Force {
    let mc = com * mass;
    return Force(inertia_origin * v.ang + cross(mc, v.lin), v.lin * mass - cross(mc, v.ang));
}

fn spatial_mul_motion(m: SpatialMat, v: Motion) -> Force {
    return Force(m.a * v.ang + m.b * v.lin, transpose(m.b) * v.ang + m.c * v.lin);
}

// M [s; 0] for a revolute joint's motion subspace.
fn spatial_mul_angular(m: SpatialMat, s: vec3<f32>) -> Force {
    return Force(m.a * s, transpose(m.b) * s);
}

// M - u u^T / d.
fn spatial_sub_outer_scaled(m: SpatialMat, u: Force, inv_d: f32) -> SpatialMat {
    let ua = u.ang * inv_d;
    let ul = u.lin * inv_d;
    return SpatialMat(m.a - outer(ua, u.ang), m.b - outer(ua, u.lin), m.c - outer(ul, u.lin));
}

// F M F^T with F the force transform of x_parent_from_body.
fn spatial_to_parent(m: SpatialMat, x: Transform) -> SpatialMat {
    let r = x.rot;
    let rt = transpose(r);
    let a = r * m.a * rt;
    let b = r * m.b * rt;
    let c = r * m.c * rt;
    let p = skew(x.pos);
    let pc = p * c;
    let bp = b * p;
    return SpatialMat(a + p * transpose(b) - bp - pc * p, b + pc, c);
}

fn spatial_add(a: SpatialMat, b: SpatialMat) -> SpatialMat {
    return SpatialMat(a.a + b.a, a.b + b.b, a.c + b.c);
}

// Solves M x = f by Cholesky; `ok` is false when M is not positive definite.
struct SolveResult {
    x: Motion,
    ok: bool,
}

// fn spatial_solve(m: SpatialMat, f: Force) -> SolveResult: written out by the loader
// (src/gpu/shaders.rs `spatial_solve_wgsl`) from the loops of src/spatial/algebra.rs
// `solve_lanes`, one `let` per entry of the factor: no array, so nothing indexed at run time.

// Whether a float is finite (by its bits: compilers may assume NaN never occurs).
fn is_finite_f32(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7f800000u) != 0x7f800000u;
}

fn is_finite_vec3(v: vec3<f32>) -> bool {
    return is_finite_f32(v.x) && is_finite_f32(v.y) && is_finite_f32(v.z);
}
