// State and scratch of one invocation (src/dynamics/state.rs `State`, `Data`), in private memory.

// State (src/dynamics/state.rs `State`).
var<private> base_pos: vec3<f32>;
var<private> base_quat: vec4<f32>;
var<private> base_vel: Motion;
var<private> q: array<f32, NQ>;
var<private> qd: array<f32, NQ>;
var<private> anchor_point: array<vec3<f32>, NPAIR>;
var<private> anchor_active: array<bool, NPAIR>;

// The world of this invocation (its physics and gains; its inertias are read from world_bodies).
var<private> world: World;
var<private> world_index: u32;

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
