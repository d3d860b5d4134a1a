// State and scratch of one invocation (src/dynamics/state.rs `State`, `Data`), in private memory.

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
var<private> total_normal_force: f32;
var<private> ia: array<SpatialMat, NBODY>;
var<private> pa: array<Force, NBODY>;
var<private> u_force: array<Force, NBODY>;
var<private> d_inv: array<f32, NBODY>;
var<private> u: array<f32, NBODY>;
var<private> acc: array<Motion, NBODY>;

// Contact pair p of this invocation's rollout in a pair-major buffer ([NPAIR][population]:
// adjacent invocations read adjacent slots).
fn pair_slot(p: u32) -> u32 {
    return p * params.population + rollout_index;
}
