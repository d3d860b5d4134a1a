//! Per-rollout state, control input and scratch data.

use crate::model::Model;
use crate::spatial::{
    Force, Mat3, Mat3Ext, Motion, Quat, QuatExt, Real, SpatialMat, Transform, Vec3, Vec3Ext,
};

/// Anchor of a contact's tangential (stiction) spring, in world coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Anchor<T: Real> {
    pub point: Vec3<T>,
    pub active: bool,
}

/// The state of one rollout.
#[derive(Clone, Debug, PartialEq)]
pub struct State<T: Real> {
    /// Simulated time in s.
    pub time: f64,
    /// Position of the base frame's origin in the world.
    pub base_pos: Vec3<T>,
    /// Unit quaternion rotating base-frame vectors into the world.
    pub base_quat: Quat<T>,
    /// Base twist `[omega; v]` in the base frame (v: velocity of the base origin).
    pub base_vel: Motion<T>,
    /// Joint angles in rad. `[nq]`
    pub q: Vec<T>,
    /// Joint velocities in rad/s. `[nq]`
    pub qd: Vec<T>,
    /// Stiction anchors, one per (sphere, terrain geometry) pair. `[nsphere * ngeom]`
    pub anchors: Vec<Anchor<T>>,
}

impl<T: Real> State<T> {
    /// The model at rest: base at the origin, level, every joint at 0 (clamped into its limits).
    pub fn new(model: &Model<T>, ngeom: usize) -> Self {
        let q = model
            .joints
            .iter()
            .map(|j| T::of(0.0f64.max(j.lower).min(j.upper)))
            .collect();
        Self {
            time: 0.0,
            base_pos: Vec3::zeros(),
            base_quat: Quat::identity(),
            base_vel: Motion::zero(),
            q,
            qd: vec![T::zero(); model.nq()],
            anchors: vec![Anchor::default(); model.spheres.len() * ngeom],
        }
    }
    /// Rotation base -> world.
    pub fn base_rot(&self) -> Mat3<T> {
        self.base_quat.to_mat3()
    }
    /// Roll, pitch, yaw of the base (Z-Y-X Euler angles).
    pub fn base_rpy(&self) -> Vec3<T> {
        self.base_rot().to_rpy()
    }
    /// Base linear velocity in the world frame.
    pub fn base_linear_velocity_world(&self) -> Vec3<T> {
        self.base_rot().mul_vec(self.base_vel.lin)
    }
    /// Base angular velocity in the world frame.
    pub fn base_angular_velocity_world(&self) -> Vec3<T> {
        self.base_rot().mul_vec(self.base_vel.ang)
    }
    pub fn is_finite(&self) -> bool {
        self.base_pos.is_finite()
            && self.base_quat.is_finite()
            && self.base_vel.ang.is_finite()
            && self.base_vel.lin.is_finite()
            && self.q.iter().all(|v| v.is_finite())
            && self.qd.iter().all(|v| v.is_finite())
    }
    /// Clears every stiction anchor (after teleporting the robot, say).
    pub fn reset_contacts(&mut self) {
        for a in &mut self.anchors {
            a.active = false;
        }
    }
}

/// An external force on the base: `force` (world frame, N) applied at the world point `point`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push<T: Real> {
    pub force: Vec3<T>,
    pub point: Vec3<T>,
}

/// Joint-space PD targets and gains for one control step.
#[derive(Clone, Debug, PartialEq)]
pub struct Control<T: Real> {
    /// Desired joint angles. `[nq]`
    pub q_target: Vec<T>,
    /// Proportional gains in N m/rad. `[nq]`
    pub kp: Vec<T>,
    /// Derivative gains in N m s/rad. `[nq]`
    pub kd: Vec<T>,
    /// Optional external push on the base.
    pub push: Option<Push<T>>,
}

impl<T: Real> Control<T> {
    /// PD towards `q_target` with the same gains on every joint.
    pub fn pd(q_target: Vec<T>, kp: T, kd: T) -> Self {
        let n = q_target.len();
        Self {
            q_target,
            kp: vec![kp; n],
            kd: vec![kd; n],
            push: None,
        }
    }
    /// No actuation at all (zero gains).
    pub fn passive(nq: usize) -> Self {
        Self::pd(vec![T::zero(); nq], T::zero(), T::zero())
    }
}

/// Scratch data of one step (Pinocchio's `Data`), reused between steps.
#[derive(Clone, Debug)]
pub struct Data<T: Real> {
    /// `[nbody]`
    pub x_parent_from_body: Vec<Transform<T>>,
    /// `[nbody]`
    pub x_world_from_body: Vec<Transform<T>>,
    /// Body twist in the body frame. `[nbody]`
    pub body_vel: Vec<Motion<T>>,
    /// Velocity-product acceleration `v x S qd`. `[nbody]`
    pub body_bias_acc: Vec<Motion<T>>,
    /// External (contact, push) force on each body, in the body frame. `[nbody]`
    pub body_ext_force: Vec<Force<T>>,
    /// Torque the actuators deliver (PD, clamped). `[nq]`
    pub tau_actuator: Vec<T>,
    /// Torque the PD law asked for before the clamp. `[nq]`
    pub tau_demand: Vec<T>,
    /// Total joint torque: actuator + damping + joint stops. `[nq]`
    pub tau: Vec<T>,
    /// Joint accelerations. `[nq]`
    pub qdd: Vec<T>,
    /// Base spatial acceleration in the base frame (derivative of `State::base_vel`).
    pub base_acc: Motion<T>,
    /// Contact force on each (sphere, geometry) pair in the world frame. `[nsphere * ngeom]`
    pub contact_force: Vec<Vec3<T>>,
    /// Penetration depth of each pair (<= 0: no contact). `[nsphere * ngeom]`
    pub contact_depth: Vec<T>,
    /// Sum of the normal force magnitudes over all contacts.
    pub total_normal_force: T,
    // ABA scratch. `[nbody]`
    pub(crate) ia: Vec<SpatialMat<T>>,
    pub(crate) pa: Vec<Force<T>>,
    pub(crate) u_force: Vec<Force<T>>,
    pub(crate) d_inv: Vec<T>,
    pub(crate) u: Vec<T>,
    pub(crate) acc: Vec<Motion<T>>,
}

impl<T: Real> Data<T> {
    pub fn new(model: &Model<T>, ngeom: usize) -> Self {
        let nb = model.nbody();
        let nq = model.nq();
        let npair = model.spheres.len() * ngeom;
        Self {
            x_parent_from_body: vec![Transform::identity(); nb],
            x_world_from_body: vec![Transform::identity(); nb],
            body_vel: vec![Motion::zero(); nb],
            body_bias_acc: vec![Motion::zero(); nb],
            body_ext_force: vec![Force::zero(); nb],
            tau_actuator: vec![T::zero(); nq],
            tau_demand: vec![T::zero(); nq],
            tau: vec![T::zero(); nq],
            qdd: vec![T::zero(); nq],
            base_acc: Motion::zero(),
            contact_force: vec![Vec3::zeros(); npair],
            contact_depth: vec![T::zero(); npair],
            total_normal_force: T::zero(),
            ia: vec![SpatialMat::zero(); nb],
            pa: vec![Force::zero(); nb],
            u_force: vec![Force::zero(); nb],
            d_inv: vec![T::zero(); nb],
            u: vec![T::zero(); nb],
            acc: vec![Motion::zero(); nb],
        }
    }
}
