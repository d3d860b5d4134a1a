// State and scratch of one invocation (src/dynamics/state.rs `State`, `Data`). Private memory holds
// the rollout's state and its joints' values; what the tree's passes hand each other per body goes
// through the `bodies_scratch` buffer (`scratch_slot`), and each pass keeps only the body it is on
// and the running values of its chain (docs/gpu-kernel.md, design B).

// State (src/dynamics/state.rs `State`).
var<private> base_pos: vec3<f32>;
var<private> base_quat: vec4<f32>;
var<private> base_vel: Motion;
var<private> q: array<f32, NQ>;
var<private> qd: array<f32, NQ>;
// The stiction anchors stay in the `anchors` buffer and each step's contact forces go to the
// `contacts` buffer, both pair-major (`pair_slot`): a rollout's contact pairs take no private
// memory, however many spheres the robot has.

// This invocation's rollout.
var<private> rollout_index: u32;

// The world of this invocation (its physics and gains; its inertias are read from world_bodies).
var<private> world: World;
var<private> world_index: u32;
// The candidate whose weights this invocation's policy reads.
var<private> candidate_index: u32;

// Control: PD targets of this step.
var<private> q_target: array<f32, NQ>;

// Per joint (src/dynamics/state.rs `Data`): the PD demand (the actuator's torque is it clamped,
// `actuator_torque`), the joint torque and the joint acceleration.
var<private> tau_demand: array<f32, NQ>;
var<private> tau: array<f32, NQ>;
var<private> qdd: array<f32, NQ>;
var<private> base_acc: Motion;
var<private> total_normal_force: f32;

// Contact pair p of this invocation's rollout in a pair-major buffer ([NPAIR][population]:
// adjacent invocations read adjacent slots).
fn pair_slot(p: u32) -> u32 {
    return p * params.population + rollout_index;
}

// What one body hands from one pass to the next, in `bodies_scratch` ([NBODY][SCRATCH_VEC4]
// [population] vec4s: adjacent invocations read adjacent slots). Written by the sweep from the
// base (fwd_tree), read by the passes back up and down (fwd_acceleration).
const SCRATCH_BIAS_ACC: u32 = 0u; // c_i = v_i x S_i qd_i (2 vec4s: angular, linear)
// p_i = v_i x* I_i v_i - f_ext,i from the sweep to pass 2, which reads it and writes U_i = I^A_i S_i
// in its place for pass 3 (2)
const SCRATCH_BIAS_FORCE: u32 = 2u;
const SCRATCH_U_FORCE: u32 = 2u;
const SCRATCH_D_INV_U: u32 = 4u; // (1 / D_i, u_i, -, -)
// The world pose of the last substep: the rotation's columns, the position in their w (3).
const SCRATCH_POSE: u32 = 5u;
// SCRATCH_VEC4 (8: the fields above), from the loader (src/gpu/buffers.rs sizes the buffer by it).

fn scratch_slot(body: u32, field: u32) -> u32 {
    return (body * SCRATCH_VEC4 + field) * params.population + rollout_index;
}

fn scratch_write_vec3(body: u32, field: u32, v: vec3<f32>) {
    bodies_scratch[scratch_slot(body, field)] = vec4<f32>(v, 0.0);
}

fn scratch_read_vec3(body: u32, field: u32) -> vec3<f32> {
    return bodies_scratch[scratch_slot(body, field)].xyz;
}

fn scratch_write_motion(body: u32, field: u32, m: Motion) {
    scratch_write_vec3(body, field, m.ang);
    scratch_write_vec3(body, field + 1u, m.lin);
}

fn scratch_read_motion(body: u32, field: u32) -> Motion {
    return Motion(scratch_read_vec3(body, field), scratch_read_vec3(body, field + 1u));
}

fn scratch_write_force(body: u32, field: u32, f: Force) {
    scratch_write_vec3(body, field, f.ang);
    scratch_write_vec3(body, field + 1u, f.lin);
}

fn scratch_read_force(body: u32, field: u32) -> Force {
    return Force(scratch_read_vec3(body, field), scratch_read_vec3(body, field + 1u));
}

fn scratch_write_pose(body: u32, x: Transform) {
    bodies_scratch[scratch_slot(body, SCRATCH_POSE)] = vec4<f32>(x.rot[0], x.pos.x);
    bodies_scratch[scratch_slot(body, SCRATCH_POSE + 1u)] = vec4<f32>(x.rot[1], x.pos.y);
    bodies_scratch[scratch_slot(body, SCRATCH_POSE + 2u)] = vec4<f32>(x.rot[2], x.pos.z);
}

// Body i's world pose in the last substep's sweep (src/dynamics/state.rs `x_world_from_body`).
fn body_pose(body: u32) -> Transform {
    let c0 = bodies_scratch[scratch_slot(body, SCRATCH_POSE)];
    let c1 = bodies_scratch[scratch_slot(body, SCRATCH_POSE + 1u)];
    let c2 = bodies_scratch[scratch_slot(body, SCRATCH_POSE + 2u)];
    return Transform(mat3x3<f32>(c0.xyz, c1.xyz, c2.xyz), vec3<f32>(c0.w, c1.w, c2.w));
}
