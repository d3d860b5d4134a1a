// Entry point `rollout`: advances every candidate of the population by up to `chunk_steps`
// control steps of its kernel policy, accumulating the running cost (src/task/rollout.rs).
// One invocation per candidate; buffers are population-major.

@group(0) @binding(0) var<uniform> params: SimParams;
// The model in a uniform buffer: every invocation reads the same bodies, joints and spheres, which
// a GPU serves from its constant cache as one broadcast.
@group(0) @binding(1) var<uniform> model: ModelBuffer;
// Normalised kernel basis at every control step, [steps][NKERNEL].
@group(0) @binding(2) var<storage, read> basis: array<f32>;
// Kernel weights (CMA-ES parameters), parameter-major: [NPARAM][params.candidates], so that adjacent
// invocations (one candidate's K worlds, then the next candidate) read the same or adjacent floats.
@group(0) @binding(3) var<storage, read> weights: array<f32>;
@group(0) @binding(4) var<storage, read_write> bases: array<BaseState>;
// q then qd, [population][2 NQ].
@group(0) @binding(5) var<storage, read_write> joint_states: array<f32>;
// Stiction anchors, pair-major: [NPAIR][population] (`pair_slot`).
@group(0) @binding(6) var<storage, read_write> anchors: array<Anchor>;
// The last substep's contact force (xyz) and depth (w) of every pair, pair-major like `anchors`.
@group(0) @binding(15) var<storage, read_write> contacts: array<vec4<f32>>;
// What the step's passes hand each other per body, [NBODY][SCRATCH_VEC4][population] vec4s
// (`scratch_slot`, src/dynamics/state.wgsl): written and read within a step, not read back.
@group(0) @binding(17) var<storage, read_write> bodies_scratch: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> accums: array<Accum>;
// Every control step of candidate `params.trace_candidate`, [steps][TRACE_FLOATS] (a one-element
// placeholder when nothing is traced).
@group(0) @binding(9) var<storage, read_write> trace: array<f32>;
// Each rollout's candidate and world, [population] (`GpuJob`): candidate-major in one run's
// generation (rollout r is candidate r / K in world r % K), several runs' generations one after
// another when they are evaluated together.
@group(0) @binding(16) var<storage, read> jobs: array<vec2<u32>>;
// The worlds the rollouts meet.
@group(0) @binding(12) var<storage, read> worlds: array<World>;
// Their inertias, [worlds][NBODY].
@group(0) @binding(13) var<storage, read> world_bodies: array<WorldBody>;
// Their targets held before the policy (what a delayed PD sees first), [worlds][NQ].
@group(0) @binding(14) var<storage, read> world_held: array<f32>;

// Whether this pipeline writes the trace: `rollout_traced` sets it at pipeline creation; in the
// `rollout` pipeline of every generation it is false and the trace code is compiled out.
override TRACE: bool = false;
const NO_TRACE: u32 = 0xffffffffu;
// Per step: base position, quaternion (x, y, z, w), q, qd, actuator torque, PD target, contact force
// and depth of every pair, total normal force.
const TRACE_FLOATS: u32 = 7u + 4u * NQ + 4u * NPAIR + 1u;


// Rollout r's candidate and world (its job).
fn load_world(r: u32) {
    let job = jobs[r];
    candidate_index = job.x;
    world_index = job.y;
    world = worlds[world_index];
}

fn load_state(r: u32) {
    rollout_index = r;
    let b = bases[r];
    base_pos = b.pos;
    base_quat = b.quat;
    base_vel = Motion(b.ang, b.lin);
    for (var j = 0u; j < NQ; j++) {
        q[j] = joint_states[r * 2u * NQ + j];
        qd[j] = joint_states[r * 2u * NQ + NQ + j];
    }
}

fn store_state(r: u32) {
    bases[r] = BaseState(base_pos, 0.0, base_quat, base_vel.ang, 0.0, base_vel.lin, 0.0);
    for (var j = 0u; j < NQ; j++) {
        joint_states[r * 2u * NQ + j] = q[j];
        joint_states[r * 2u * NQ + NQ + j] = qd[j];
    }
}

// Stage eval_policy: f_j(t_k) = sum_i w_ij basis_i(t_k) (method.md's normalised kernel average),
// with the weights of this rollout's candidate, times the joint's mirror sign.
fn eval_policy(k: u32) {
    let candidates = params.candidates;
    let c = candidate_index;
    for (var j = 0u; j < NQ; j++) {
        let p0 = model.joints[j].policy * NKERNEL;
        var f = 0.0;
        for (var i = 0u; i < NKERNEL; i++) {
            f += weights[(p0 + i) * candidates + c] * basis[k * NKERNEL + i];
        }
        q_target[j] = model.joints[j].sign * f;
    }
}

// The trunk's pose error in tolerances^2 (Rust's stance_error), from its rotation and height.
fn stance_error(rot: mat3x3<f32>, z: f32) -> f32 {
    // The world's vertical in the trunk's frame: the rotation's third row.
    let tilt = vec3<f32>(rot[0][2], rot[1][2], rot[2][2]) - params.stance_up;
    let dz = z - params.stance_height;
    let below = max(params.stance_height_min - z, 0.0);
    return params.stance_tilt_scale * dot(tilt, tilt) + params.stance_height_scale * dz * dz
        + params.stance_below_scale * below * below;
}

// Stage running_cost: effort, torque beyond the limits, joint-limit violations, trunk contact,
// the trunk's motion over the settle window, and its peak speeds over the still window.
fn running_cost(a: ptr<function, Accum>, k: u32) {
    for (var j = 0u; j < NQ; j++) {
        let joint = model.joints[j];
        (*a).effort += abs(actuator_torque(j, tau_demand[j]));
        let ratio = abs(tau_demand[j]) / joint.effort;
        (*a).excess += max(ratio - 1.0, 0.0);
        (*a).peak_ratio = max((*a).peak_ratio, ratio);
        if q[j] < joint.lower + params.limit_margin || q[j] > joint.upper - params.limit_margin {
            (*a).near_limit += 1.0;
        }
        if q[j] < joint.lower || q[j] > joint.upper {
            (*a).beyond += 1.0;
            if k >= params.limit_grace_steps {
                (*a).beyond_late += 1.0;
            }
        }
    }
    // The trunk's twist in the world frame, once, where a window at the horizon's end needs it.
    let in_settle = k + params.settle_steps >= params.steps;
    let in_still = k + params.still_steps >= params.steps;
    let in_stance = k + params.stance_steps >= params.steps;
    if in_settle || in_still || in_stance {
        let rot = quat_to_mat3(base_quat);
        if in_stance {
            (*a).stance += stance_error(rot, base_pos.z);
        }
        let v = rot * base_vel.lin;
        let w = rot * base_vel.ang;
        if in_settle {
            (*a).settle += dot(v, v) + dot(w, w);
        }
        if in_still {
            (*a).still_speed = max((*a).still_speed, length(v));
            (*a).still_angular_speed = max((*a).still_angular_speed, length(w));
        }
    }
    var trunk = false;
    for (var s = 0u; s < NSPHERE; s++) {
        if model.spheres[s].body == 0u {
            for (var g = 0u; g < NGEOM; g++) {
                trunk = trunk || contacts[pair_slot(model.spheres[s].index * NGEOM + g)].w > 0.0;
            }
        }
    }
    if trunk {
        (*a).trunk_steps += 1.0;
    }
    // The whole robot's contacts in one pass: whether anything touches, and what the trunk,
    // hips, knees and shins take together (a knock the feet do not cushion).
    var touching = false;
    var body = vec3<f32>(0.0);
    for (var s = 0u; s < NSPHERE; s++) {
        let foot = (model.spheres[s].role & SPHERE_FOOT) != 0u;
        for (var g = 0u; g < NGEOM; g++) {
            let c = contacts[pair_slot(model.spheres[s].index * NGEOM + g)];
            touching = touching || c.w > 0.0;
            if !foot {
                body += c.xyz;
            }
        }
    }
    if !touching {
        (*a).airborne += 1.0;
    }
    (*a).peak_body_force = max((*a).peak_body_force, length(body));
    // Foot forces against their limit, and support feet off the ground.
    for (var s = 0u; s < NSPHERE; s++) {
        let role = model.spheres[s].role;
        if role != 0u {
            var f = vec3<f32>(0.0);
            // Depth is the radius minus the distance: negative when apart.
            var depth = -3.0e38;
            for (var g = 0u; g < NGEOM; g++) {
                let c = contacts[pair_slot(model.spheres[s].index * NGEOM + g)];
                f += c.xyz;
                depth = max(depth, c.w);
            }
            if (role & SPHERE_FOOT) != 0u {
                let force = length(f);
                (*a).peak_foot_force = max((*a).peak_foot_force, force);
                (*a).foot_excess += max(force / params.foot_force_limit - 1.0, 0.0);
            }
            if (role & SPHERE_FOOT) != 0u && params.friction_ratio > 0.0 {
                let sphere = model.spheres[s];
                let centre = transform_point(body_pose(sphere.body), sphere.center);
                for (var g = 0u; g < NGEOM; g++) {
                    let c = contacts[pair_slot(model.spheres[s].index * NGEOM + g)];
                    // The surface's normal there, as the contact stage found it.
                    var n = vec3<f32>(0.0, 0.0, 1.0);
                    if g != 0u {
                        n = box_hit(model.boxes[g - 1u], centre).normal;
                    }
                    let fc = c.xyz;
                    let f_n = dot(fc, n);
                    let f_t = length(fc - n * f_n);
                    if c.w > 0.0 {
                        (*a).friction_excess += max(f_t - params.friction_ratio * f_n, 0.0);
                    }
                }
            }
            if (role & SPHERE_SUPPORT) != 0u && depth <= 0.0 {
                (*a).support_off += 1.0;
                (*a).support_lift -= depth;
            }
        }
    }
}

fn write_trace(k: u32) {
    var o = k * TRACE_FLOATS;
    for (var c = 0u; c < 3u; c++) {
        trace[o + c] = base_pos[c];
    }
    for (var c = 0u; c < 4u; c++) {
        trace[o + 3u + c] = base_quat[c];
    }
    o += 7u;
    for (var j = 0u; j < NQ; j++) {
        trace[o + j] = q[j];
        trace[o + NQ + j] = qd[j];
        trace[o + 2u * NQ + j] = actuator_torque(j, tau_demand[j]);
        trace[o + 3u * NQ + j] = q_target[j];
    }
    o += 4u * NQ;
    for (var p = 0u; p < NPAIR; p++) {
        let c = contacts[pair_slot(p)];
        for (var i = 0u; i < 4u; i++) {
            trace[o + 4u * p + i] = c[i];
        }
    }
    trace[o + 4u * NPAIR] = total_normal_force;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn rollout(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.x;
    if r >= params.population {
        return;
    }
    var a = accums[r];
    if a.non_finite != 0u {
        return;
    }
    load_world(r);
    load_state(r);
    for (var c = 0u; c < params.chunk_steps; c++) {
        let k = params.first_step + c;
        if k >= params.steps {
            break;
        }
        // A delayed PD tracks the target of delay_steps ago (before the policy: the held one).
        if k >= world.delay_steps {
            eval_policy(k - world.delay_steps);
        } else {
            for (var j = 0u; j < NQ; j++) {
                q_target[j] = world_held[world_index * NQ + j];
            }
        }
        if !step() {
            a.non_finite = 1u;
            break;
        }
        running_cost(&a, k);
        a.steps_done = k + 1u;
        if TRACE && r == params.trace_candidate {
            write_trace(k);
        }
    }
    store_state(r);
    accums[r] = a;
}
