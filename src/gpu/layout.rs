//! `#[repr(C)]` twins of the WGSL structs in `src/gpu/layout.wgsl` (beside this file), and the
//! packing of a system and its worlds into them (states: `crate::gpu::pack`). Sizes are asserted here and compared with naga's layout in a test.

use bytemuck::{Pod, Zeroable};

use crate::dynamics::SimConfig;
use crate::spatial::{Mat3, Vec3};
use crate::task::system::System;

/// WGSL `mat3x3<f32>`: three columns, each padded to 16 bytes.
pub type GpuMat3 = [[f32; 4]; 3];

/// A CPU `Mat3` (row-major `m[row][col]`) as WGSL columns.
pub fn gpu_mat3(m: &Mat3<f32>) -> GpuMat3 {
    let c = |j: usize| [m[(0, j)], m[(1, j)], m[(2, j)], 0.0];
    [c(0), c(1), c(2)]
}

fn v3(v: Vec3<f32>) -> [f32; 3] {
    [v.x, v.y, v.z]
}

/// WGSL `Body`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuBody {
    pub rot: GpuMat3,
    pub pos: [f32; 3],
    pub parent: u32,
    pub axis: [f32; 3],
    pub mass: f32,
    pub com: [f32; 3],
    /// One past its last sphere in the packed spheres (ordered body by body).
    pub sphere_end: u32,
    pub inertia_origin: GpuMat3,
}

/// WGSL `Joint`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuJoint {
    pub lower: f32,
    pub upper: f32,
    pub effort: f32,
    pub damping: f32,
    pub policy: u32,
    /// The sign it takes its policy with (the map's mirror sign).
    pub sign: f32,
    pub _pad: [u32; 2],
}

/// WGSL `Sphere`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuSphere {
    pub center: [f32; 3],
    pub body: u32,
    pub radius: f32,
    /// [`SPHERE_FOOT`] and [`SPHERE_SUPPORT`] bits.
    pub role: u32,
    /// Its index in `Model::spheres` (its contact pairs: `index * NGEOM + g`).
    pub index: u32,
    pub _pad: u32,
}

/// `GpuSphere::role` bit of a foot (its contact force is tracked).
pub const SPHERE_FOOT: u32 = 1;
/// `GpuSphere::role` bit of a support foot (it must stay on the ground during the policy).
pub const SPHERE_SUPPORT: u32 = 2;

/// WGSL `TerrainBox`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuTerrainBox {
    pub center: [f32; 3],
    pub _pad0: f32,
    pub half_extents: [f32; 3],
    pub _pad1: f32,
}

/// WGSL `SimParams` (the uniform of a dispatch).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuSimParams {
    pub gravity: [f32; 3],
    pub physics_dt: f32,
    pub substeps: u32,
    pub steps: u32,
    pub first_step: u32,
    pub chunk_steps: u32,
    pub population: u32,
    pub ground: u32,
    pub nbox: u32,
    pub settle_steps: u32,
    pub contact_stiffness: f32,
    pub contact_damping: f32,
    pub friction: f32,
    pub tangential_stiffness: f32,
    pub tangential_damping: f32,
    pub stop_stiffness: f32,
    pub stop_damping: f32,
    pub kp: f32,
    pub kd: f32,
    /// The candidate whose steps go to the trace buffer ([`NO_TRACE`]: none).
    pub trace_candidate: u32,
    /// Candidates whose weights the `weights` buffer holds (its row length); the jobs buffer
    /// names each rollout's candidate and world ([`GpuJob`]).
    pub candidates: u32,
    /// Contact force a foot may take, N.
    pub foot_force_limit: f32,
    /// Control steps whose joint-limit violations the success check forgives.
    pub limit_grace_steps: u32,
    /// Control steps at the end of the horizon over which the trunk's peak speeds are tracked.
    pub still_steps: u32,
    /// Margin inside the joint limits from which the limit cost counts, rad.
    pub limit_margin: f32,
    /// Friction coefficient a foot may use before the friction cost counts (0: off).
    pub friction_ratio: f32,
    /// The stance cost's pose error ([`crate::task::system::Stance`]).
    pub stance_up: [f32; 3],
    pub stance_steps: u32,
    pub stance_tilt_scale: f32,
    pub stance_height: f32,
    pub stance_height_scale: f32,
    pub stance_height_min: f32,
    pub stance_below_scale: f32,
    pub _pad: [u32; 3],
}

/// `trace_candidate` when no candidate is traced.
pub const NO_TRACE: u32 = u32::MAX;

/// WGSL `BaseState`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuBaseState {
    pub pos: [f32; 3],
    pub _pad0: f32,
    pub quat: [f32; 4],
    pub ang: [f32; 3],
    pub _pad1: f32,
    pub lin: [f32; 3],
    pub _pad2: f32,
}

/// WGSL `Anchor`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuAnchor {
    pub point: [f32; 3],
    pub active: u32,
}

/// WGSL `Accum`: the running cost of one rollout.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuAccum {
    pub effort: f32,
    pub excess: f32,
    pub beyond: f32,
    pub trunk_steps: f32,
    pub peak_ratio: f32,
    pub settle: f32,
    pub non_finite: u32,
    pub steps_done: u32,
    pub foot_excess: f32,
    pub peak_foot_force: f32,
    pub support_off: f32,
    pub beyond_late: f32,
    pub support_lift: f32,
    pub still_speed: f32,
    pub still_angular_speed: f32,
    pub near_limit: f32,
    pub friction_excess: f32,
    pub airborne: f32,
    pub stance: f32,
    pub peak_body_force: f32,
}

/// WGSL `World`: what differs in one world of a candidate, besides its inertias and start.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuWorld {
    pub friction: f32,
    pub contact_stiffness: f32,
    pub contact_damping: f32,
    pub kp: f32,
    pub kd: f32,
    pub effort_scale: f32,
    pub delay_steps: u32,
    pub _pad: u32,
}

/// Whether rollouts of systems `a` and `b` (with their worlds) may share a dispatch: the same
/// shader sizes, simulation parameters, model and kernel basis.
pub fn same_kernel_inputs(a: &System, b: &System) -> bool {
    std::ptr::eq(a, b)
        || (ShaderSizes::of(a) == ShaderSizes::of(b)
            && bytemuck::bytes_of(&sim_params(a, 0, 0, 0))
                == bytemuck::bytes_of(&sim_params(b, 0, 0, 0))
            && a.basis == b.basis
            && model_buffer(a) == model_buffer(b))
}

/// WGSL `jobs[r]` (`vec2<u32>`): rollout `r`'s candidate (its column of the weights) and world.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GpuJob {
    pub candidate: u32,
    pub world: u32,
}

impl GpuJob {
    /// One run's generation: every candidate in every one of `k` worlds, candidate-major
    /// (rollout `c K + w` is candidate `c` in world `w`), from candidate `first_candidate` and
    /// world `first_world` on (where several runs' generations share a dispatch).
    pub fn candidate_major(
        candidates: usize,
        k: usize,
        first_candidate: usize,
        first_world: usize,
    ) -> impl Iterator<Item = GpuJob> {
        (0..candidates * k).map(move |r| GpuJob {
            candidate: (first_candidate + r / k) as u32,
            world: (first_world + r % k) as u32,
        })
    }
}

/// WGSL `WorldBody`: one body's inertia in one world.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuWorldBody {
    pub inertia_origin: GpuMat3,
    pub com: [f32; 3],
    pub mass: f32,
}

const _: () = assert!(size_of::<GpuBody>() == 144);
const _: () = assert!(size_of::<GpuJoint>() == 32);
const _: () = assert!(size_of::<GpuSphere>() == 32);
const _: () = assert!(size_of::<GpuTerrainBox>() == 32);
const _: () = assert!(size_of::<GpuSimParams>() == 160);
const _: () = assert!(size_of::<GpuBaseState>() == 64);
const _: () = assert!(size_of::<GpuAnchor>() == 16);
const _: () = assert!(size_of::<GpuAccum>() == 80);
const _: () = assert!(size_of::<GpuWorld>() == 32);
const _: () = assert!(size_of::<GpuWorldBody>() == 64);
const _: () = assert!(size_of::<GpuJob>() == 8);

/// Large finite stand-in for an infinite limit (WGSL has no portable infinity).
const BIG: f64 = 1e30;

/// The sizes the shaders are specialised for (prepended to the WGSL as constants).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ShaderSizes {
    pub nbody: usize,
    pub nq: usize,
    pub nsphere: usize,
    /// Ground plane plus terrain boxes.
    pub ngeom: usize,
    pub nkernel: usize,
    pub nparam: usize,
}

impl ShaderSizes {
    pub fn of(system: &System) -> Self {
        Self {
            nbody: system.model.nbody(),
            nq: system.model.nq(),
            nsphere: system.model.spheres.len(),
            ngeom: system.cfg.terrain.ngeom(),
            nkernel: system.policy.kernels,
            nparam: system.nparams(),
        }
    }
    /// (sphere, geometry) contact pairs per rollout.
    pub fn npair(&self) -> usize {
        self.nsphere * self.ngeom
    }
    /// Floats per control step written to the trace.
    pub fn trace_floats(&self) -> usize {
        7 + 4 * self.nq + 4 * self.npair() + 1
    }
    /// Floats per candidate written by `probe_stages`.
    pub fn probe_floats(&self) -> usize {
        self.nbody * 12 + self.npair() * 4 + 6 + 2 * self.nq
    }
}

/// The model's sphere indices body by body (in the model's order within a body): the order of
/// `ModelBuffer.spheres`, so that the step's sweep finds a body's spheres together.
pub fn spheres_by_body(m: &crate::model::Model<f32>) -> Vec<usize> {
    let mut order: Vec<usize> = (0..m.spheres.len()).collect();
    order.sort_by_key(|&s| m.spheres[s].body);
    order
}

/// The WGSL `ModelBuffer` of a system: bodies, joints (with their policy index), spheres (body by
/// body), boxes.
pub fn model_buffer(system: &System) -> Vec<u8> {
    let m = &system.model;
    let sphere_end = |i: usize| m.spheres.iter().filter(|s| s.body <= i).count() as u32;
    let bodies: Vec<GpuBody> = (0..m.nbody())
        .map(|i| {
            let x = m.body_x_parent_from_joint[i];
            let b = m.body_inertia[i];
            GpuBody {
                rot: gpu_mat3(&x.rot),
                pos: v3(x.pos),
                parent: m.body_parent[i] as u32,
                axis: v3(m.body_axis[i]),
                mass: b.mass,
                com: v3(b.com),
                sphere_end: sphere_end(i),
                inertia_origin: gpu_mat3(&m.body_inertia_origin[i]),
            }
        })
        .collect();
    let clamp = |v: f64| v.clamp(-BIG, BIG) as f32;
    let joints: Vec<GpuJoint> = m
        .joints
        .iter()
        .zip(&system.map.policy_of_joint)
        .enumerate()
        .map(|(index, (j, &policy))| GpuJoint {
            lower: clamp(j.lower),
            upper: clamp(j.upper),
            effort: clamp(j.effort),
            damping: j.damping as f32,
            policy: policy as u32,
            sign: system.map.sign(index) as f32,
            _pad: [0; 2],
        })
        .collect();
    let spheres: Vec<GpuSphere> = spheres_by_body(m)
        .into_iter()
        .map(|i| (i, &m.spheres[i]))
        .map(|(i, s)| GpuSphere {
            center: v3(s.center),
            body: s.body as u32,
            radius: s.radius,
            role: if system.feet.contains(&i) {
                SPHERE_FOOT
            } else {
                0
            } | if system.support_feet.contains(&i) {
                SPHERE_SUPPORT
            } else {
                0
            },
            index: i as u32,
            _pad: 0,
        })
        .collect();
    let mut boxes: Vec<GpuTerrainBox> = system
        .cfg
        .terrain
        .boxes
        .iter()
        .map(|b| GpuTerrainBox {
            center: v3(b.center),
            _pad0: 0.0,
            half_extents: v3(b.half_extents),
            _pad1: 0.0,
        })
        .collect();
    if boxes.is_empty() {
        boxes.push(GpuTerrainBox::zeroed());
    }
    let mut out = Vec::new();
    out.extend_from_slice(bytemuck::cast_slice(&bodies));
    out.extend_from_slice(bytemuck::cast_slice(&joints));
    out.extend_from_slice(bytemuck::cast_slice(&spheres));
    out.extend_from_slice(bytemuck::cast_slice(&boxes));
    out
}

/// The uniform of a dispatch that runs `chunk_steps` control steps from `first_step`.
pub fn sim_params(
    system: &System,
    population: usize,
    first_step: usize,
    chunk_steps: usize,
) -> GpuSimParams {
    let cfg: &SimConfig<f32> = &system.cfg;
    GpuSimParams {
        gravity: v3(cfg.gravity),
        physics_dt: cfg.physics_dt(),
        substeps: cfg.substeps.max(1) as u32,
        steps: system.steps as u32,
        first_step: first_step as u32,
        chunk_steps: chunk_steps as u32,
        population: population as u32,
        ground: cfg.terrain.ground as u32,
        nbox: cfg.terrain.boxes.len() as u32,
        settle_steps: system.settle_steps() as u32,
        contact_stiffness: cfg.contact.stiffness,
        contact_damping: cfg.contact.damping,
        friction: cfg.contact.friction,
        tangential_stiffness: cfg.contact.tangential_stiffness,
        tangential_damping: cfg.contact.tangential_damping,
        stop_stiffness: cfg.joint_stop.stiffness,
        stop_damping: cfg.joint_stop.damping,
        kp: system.kp,
        kd: system.kd,
        trace_candidate: NO_TRACE,
        candidates: 1,
        foot_force_limit: (system.foot_force_limit as f64).clamp(-BIG, BIG) as f32,
        limit_grace_steps: system.limit_grace_steps.min(u32::MAX as usize) as u32,
        still_steps: system.still_steps as u32,
        limit_margin: system.limit_margin,
        friction_ratio: system.friction_ratio,
        stance_up: system.stance.up,
        stance_steps: system.stance.steps as u32,
        stance_tilt_scale: system.stance.tilt_scale,
        stance_height: system.stance.height,
        stance_height_scale: system.stance.height_scale,
        stance_height_min: system.stance.height_min,
        stance_below_scale: system.stance.below_scale,
        _pad: [0; 3],
    }
}

/// The per-world buffers of `worlds` (systems that differ from the prepared one only in what a
/// world changes): their `World`s, their inertias `[K][NBODY]`, and their held targets `[K][NQ]`.
pub fn world_buffers(worlds: &[System]) -> (Vec<GpuWorld>, Vec<GpuWorldBody>, Vec<f32>) {
    let records = worlds
        .iter()
        .map(|w| GpuWorld {
            friction: w.cfg.contact.friction,
            contact_stiffness: w.cfg.contact.stiffness,
            contact_damping: w.cfg.contact.damping,
            kp: w.kp,
            kd: w.kd,
            effort_scale: w.effort_scale,
            delay_steps: w.delay_steps as u32,
            _pad: 0,
        })
        .collect();
    let bodies = worlds
        .iter()
        .flat_map(|w| {
            (0..w.model.nbody()).map(|i| GpuWorldBody {
                inertia_origin: gpu_mat3(&w.model.body_inertia_origin[i]),
                com: v3(w.model.body_inertia[i].com),
                mass: w.model.body_inertia[i].mass,
            })
        })
        .collect();
    let held = worlds.iter().flat_map(|w| w.held.iter().copied()).collect();
    (records, bodies, held)
}
