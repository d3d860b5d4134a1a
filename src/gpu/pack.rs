//! Packing of states into the WGSL twins of `crate::gpu::layout` and back: a state's base,
//! joints and stiction anchors (pair-major), and a rollout's running cost.

use crate::dynamics::{Anchor, State};
use crate::gpu::layout::{GpuAccum, GpuAnchor, GpuBaseState};
use crate::spatial::{Quat, QuatExt, Vec3};
use crate::task::rollout::RunningCost;

fn v3(v: Vec3<f32>) -> [f32; 3] {
    [v.x, v.y, v.z]
}

/// A state's floating base.
pub fn base_state(s: &State<f32>) -> GpuBaseState {
    GpuBaseState {
        pos: v3(s.base_pos),
        _pad0: 0.0,
        quat: s.base_quat.xyzw(),
        ang: v3(s.base_vel.ang),
        _pad1: 0.0,
        lin: v3(s.base_vel.lin),
        _pad2: 0.0,
    }
}

/// A state's joints: q then qd.
pub fn joint_state(s: &State<f32>) -> Vec<f32> {
    s.q.iter().chain(&s.qd).copied().collect()
}

pub fn anchors(s: &State<f32>) -> Vec<GpuAnchor> {
    s.anchors
        .iter()
        .map(|a| GpuAnchor {
            point: v3(a.point),
            active: a.active as u32,
        })
        .collect()
}

/// Where contact pair `pair` of rollout `r` of `rollouts` sits in a pair-major buffer
/// (`[NPAIR][rollouts]`): the WGSL `pair_slot`.
pub fn pair_slot(pair: usize, rollouts: usize, r: usize) -> usize {
    pair * rollouts + r
}

/// Rebuilds a CPU state from what the GPU holds of one rollout (time: `steps` control steps after
/// `start`).
pub fn unpack_state<'a>(
    start: &State<f32>,
    base: &GpuBaseState,
    joints: &[f32],
    anchors: impl IntoIterator<Item = &'a GpuAnchor>,
    elapsed: f64,
) -> State<f32> {
    let nq = start.q.len();
    let mut s = start.clone();
    s.time = start.time + elapsed;
    s.base_pos = Vec3::new(base.pos[0], base.pos[1], base.pos[2]);
    s.base_quat = Quat::from_xyzw(base.quat[0], base.quat[1], base.quat[2], base.quat[3]);
    s.base_vel.ang = Vec3::new(base.ang[0], base.ang[1], base.ang[2]);
    s.base_vel.lin = Vec3::new(base.lin[0], base.lin[1], base.lin[2]);
    s.q.copy_from_slice(&joints[..nq]);
    s.qd.copy_from_slice(&joints[nq..2 * nq]);
    for (a, g) in s.anchors.iter_mut().zip(anchors) {
        *a = g.to_anchor();
    }
    s
}

impl GpuAnchor {
    pub fn to_anchor(&self) -> Anchor<f32> {
        Anchor {
            point: Vec3::new(self.point[0], self.point[1], self.point[2]),
            active: self.active != 0,
        }
    }
}

impl GpuAccum {
    /// The CPU's running cost of the same rollout.
    pub fn to_running_cost(&self) -> RunningCost {
        RunningCost {
            effort: self.effort,
            excess: self.excess,
            beyond: self.beyond,
            beyond_late: self.beyond_late,
            near_limit: self.near_limit,
            trunk_steps: self.trunk_steps,
            peak_ratio: self.peak_ratio,
            settle: self.settle,
            foot_excess: self.foot_excess,
            peak_foot_force: self.peak_foot_force,
            support_off: self.support_off,
            support_lift: self.support_lift,
            still_speed: self.still_speed,
            still_angular_speed: self.still_angular_speed,
            friction_excess: self.friction_excess,
            airborne: self.airborne,
            stance: self.stance,
            peak_body_force: self.peak_body_force,
            non_finite: self.non_finite != 0,
        }
    }
}
