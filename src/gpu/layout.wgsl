// Buffer structs shared by the entry points. Every one has a `#[repr(C)]` twin in src/gpu/layout.rs,
// and a test compares their sizes with naga's layout of this file.
//
// The loader (src/gpu/shaders.rs) prepends the model's sizes as constants:
// NBODY, NQ, NSPHERE, NGEOM (ground + boxes), NBOX_SLOTS (max(boxes, 1)), NKERNEL, NPARAM, NPAIR.

// One body of the tree (body 0: the floating base).
struct Body {
    // Rotation of x_parent_from_joint (q = 0).
    rot: mat3x3<f32>,
    // Translation of x_parent_from_joint.
    pos: vec3<f32>,
    parent: u32,
    // Unit joint axis in the body frame.
    axis: vec3<f32>,
    mass: f32,
    com: vec3<f32>,
    // One past its last sphere in `ModelBuffer.spheres`, which holds the spheres body by body
    // (its first: the body before's `sphere_end`, 0 for the base).
    sphere_end: u32,
    // Rotational inertia about the body origin.
    inertia_origin: mat3x3<f32>,
}

// One actuated joint (joint j moves body j + 1).
struct Joint {
    lower: f32,
    upper: f32,
    effort: f32,
    damping: f32,
    // Which kernel policy drives it (the parameter map).
    policy: u32,
    // The sign it takes its policy with (the map's mirror sign).
    sign: f32,
    _pad1: u32,
    _pad2: u32,
}

struct Sphere {
    center: vec3<f32>,
    body: u32,
    radius: f32,
    // SPHERE_FOOT | SPHERE_SUPPORT bits.
    role: u32,
    // Its index in the model (`Model::spheres`): its contact pairs are index * NGEOM + g.
    index: u32,
    _pad2: u32,
}

const SPHERE_FOOT: u32 = 1u;
const SPHERE_SUPPORT: u32 = 2u;

struct TerrainBox {
    center: vec3<f32>,
    _pad0: f32,
    half_extents: vec3<f32>,
    _pad1: f32,
}

// The immutable model, uploaded once.
struct ModelBuffer {
    bodies: array<Body, NBODY>,
    joints: array<Joint, NQ>,
    spheres: array<Sphere, NSPHERE>,
    boxes: array<TerrainBox, NBOX_SLOTS>,
}

// Settings of a dispatch (uniform).
struct SimParams {
    gravity: vec3<f32>,
    // Physics step h = dt / substeps.
    physics_dt: f32,
    substeps: u32,
    // Control steps in the policy's horizon.
    steps: u32,
    // First control step of this dispatch, and how many it runs.
    first_step: u32,
    chunk_steps: u32,
    population: u32,
    ground: u32,
    nbox: u32,
    // Control steps at the end of the horizon that the settle cost accumulates over.
    settle_steps: u32,
    contact_stiffness: f32,
    contact_damping: f32,
    friction: f32,
    tangential_stiffness: f32,
    tangential_damping: f32,
    stop_stiffness: f32,
    stop_damping: f32,
    kp: f32,
    kd: f32,
    // The candidate whose every step is written to the trace buffer (NO_TRACE: none).
    trace_candidate: u32,
    // Candidates whose weights the `weights` buffer holds (its row length); `jobs` names each
    // rollout's candidate and world.
    candidates: u32,
    // Contact force a foot may take, N.
    foot_force_limit: f32,
    // Control steps whose joint-limit violations the success check forgives.
    limit_grace_steps: u32,
    // Control steps at the end of the horizon over which the trunk's peak speeds are tracked.
    still_steps: u32,
    // Margin inside the joint limits from which the limit cost counts, rad.
    limit_margin: f32,
    // Friction coefficient a foot may use before the friction cost counts (0: off).
    friction_ratio: f32,
    // The stance cost's pose error (Rust's `Stance`): over the last stance_steps control steps,
    // stance_tilt_scale |u - stance_up|^2 + stance_height_scale (z - stance_height)^2
    // + stance_below_scale max(0, stance_height_min - z)^2, u the world's vertical in the trunk.
    stance_up: vec3<f32>,
    stance_steps: u32,
    stance_tilt_scale: f32,
    stance_height: f32,
    stance_height_scale: f32,
    stance_height_min: f32,
    stance_below_scale: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// What differs in one world of a candidate, besides its inertias (WorldBody) and start state.
struct World {
    friction: f32,
    contact_stiffness: f32,
    contact_damping: f32,
    kp: f32,
    kd: f32,
    effort_scale: f32,
    // The PD at step k tracks the policy's target of step k - delay_steps.
    delay_steps: u32,
    _pad0: u32,
}

// One body's inertia in one world.
struct WorldBody {
    inertia_origin: mat3x3<f32>,
    com: vec3<f32>,
    mass: f32,
}

// The floating base of one rollout.
struct BaseState {
    pos: vec3<f32>,
    _pad0: f32,
    // Unit quaternion (x, y, z, w), base -> world.
    quat: vec4<f32>,
    // Base twist in the base frame.
    ang: vec3<f32>,
    _pad1: f32,
    lin: vec3<f32>,
    _pad2: f32,
}

// Stiction anchor of one (sphere, geometry) pair.
struct Anchor {
    point: vec3<f32>,
    is_active: u32,
}

// Running-cost accumulators of one rollout.
struct Accum {
    // Sum of |tau| over joints and steps.
    effort: f32,
    // Sum of max(|tau demand| / limit - 1, 0).
    excess: f32,
    // Joint-steps beyond a position limit.
    beyond: f32,
    // Steps with a trunk sphere touching.
    trunk_steps: f32,
    peak_ratio: f32,
    // Sum of |v|^2 + |omega|^2 over the settle window.
    settle: f32,
    non_finite: u32,
    steps_done: u32,
    // Sum over steps and feet of max(|F_foot| / limit - 1, 0).
    foot_excess: f32,
    peak_foot_force: f32,
    // Foot-steps a support foot spent off the ground.
    support_off: f32,
    // Joint-steps beyond a limit after the success check's grace period.
    beyond_late: f32,
    // Sum over steps and support feet of their height above the terrain, m.
    support_lift: f32,
    // Peak |v| and |omega| of the trunk over the still window.
    still_speed: f32,
    still_angular_speed: f32,
    // Joint-steps beyond a limit less the cost's margin (what the limit cost counts).
    near_limit: f32,
    // Sum over steps and foot contacts of max(0, |F_t| - friction_ratio F_n), N.
    friction_excess: f32,
    // Steps with no sphere of the robot touching anything.
    airborne: f32,
    // Sum of the trunk's pose error in tolerances^2 over the stance window.
    stance: f32,
    // Largest |sum of the contact forces on every sphere not a foot's| over steps, N.
    peak_body_force: f32,
}
