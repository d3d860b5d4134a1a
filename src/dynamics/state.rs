//! Per-rollout state, control input and scratch data.

use crate::model::Model;
use crate::spatial::{
    Force, Lane, Mat3, Mat3Ext, Motion, Quat, QuatExt, Real, SpatialMat, Transform, Vec3, Vec3Ext,
    set_vec_lane, splat_vec, vec_lane,
};

/// Anchor of a contact's tangential (stiction) spring, in world coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Anchor<T: Lane> {
    pub point: Vec3<T>,
    /// Whether the pair touches (one truth value per lane).
    pub active: T::Mask,
}

/// The state of one rollout.
#[derive(Clone, Debug, PartialEq)]
pub struct State<T: Lane> {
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
}

impl<T: Lane> State<T> {
    /// Rotation base -> world.
    #[inline(always)]
    pub fn base_rot(&self) -> Mat3<T> {
        self.base_quat.to_mat3()
    }
    /// Clears every stiction anchor (after teleporting the robot, say).
    pub fn reset_contacts(&mut self) {
        for a in &mut self.anchors {
            a.active = T::mask(false);
        }
    }
    /// Per lane: whether the pose and velocities are all finite.
    #[inline(always)]
    pub fn finite_mask(&self) -> T::Mask {
        let mut m = T::mask(true);
        let b = &self.base_pos;
        let q = self.base_quat.as_ref().coords;
        let (w, v) = (&self.base_vel.ang, &self.base_vel.lin);
        for x in [
            b.x, b.y, b.z, q.x, q.y, q.z, q.w, w.x, w.y, w.z, v.x, v.y, v.z,
        ] {
            m = m & x.visfinite();
        }
        for x in self.q.iter().chain(&self.qd) {
            m = m & x.visfinite();
        }
        m
    }
    /// The same one-lane state in every lane.
    pub fn splat(one: &State<T::Elem>) -> Self {
        let s = |x: &[T::Elem]| x.iter().map(|&v| T::splat(v)).collect();
        let [x, y, z, w] = one.base_quat.xyzw();
        Self {
            time: one.time,
            base_pos: splat_vec(one.base_pos),
            base_quat: Quat::from_xyzw(T::splat(x), T::splat(y), T::splat(z), T::splat(w)),
            base_vel: Motion::new(splat_vec(one.base_vel.ang), splat_vec(one.base_vel.lin)),
            q: s(&one.q),
            qd: s(&one.qd),
            anchors: one
                .anchors
                .iter()
                .map(|a| Anchor {
                    point: splat_vec(a.point),
                    active: T::mask(a.active),
                })
                .collect(),
        }
    }
    /// One state per lane (lanes past the last state repeat it).
    pub fn from_lanes(states: &[State<T::Elem>]) -> Self {
        let mut packed = Self::splat(&states[states.len() - 1]);
        for (i, one) in states.iter().enumerate().take(T::LANES) {
            let [x, y, z, w] = one.base_quat.xyzw();
            let c = packed.base_quat.as_mut_unchecked();
            c.coords.x.set_lane(i, x);
            c.coords.y.set_lane(i, y);
            c.coords.z.set_lane(i, z);
            c.coords.w.set_lane(i, w);
            set_vec_lane(&mut packed.base_pos, i, one.base_pos);
            set_vec_lane(&mut packed.base_vel.ang, i, one.base_vel.ang);
            set_vec_lane(&mut packed.base_vel.lin, i, one.base_vel.lin);
            for (p, v) in packed.q.iter_mut().zip(&one.q) {
                p.set_lane(i, *v);
            }
            for (p, v) in packed.qd.iter_mut().zip(&one.qd) {
                p.set_lane(i, *v);
            }
            for (p, a) in packed.anchors.iter_mut().zip(&one.anchors) {
                set_vec_lane(&mut p.point, i, a.point);
                T::set_mask_lane(&mut p.active, i, a.active);
            }
        }
        packed
    }
    /// Lane `i` as a state of its own.
    pub fn lane(&self, i: usize) -> State<T::Elem> {
        let mut one = State {
            time: self.time,
            base_pos: Vec3::zeros(),
            base_quat: Quat::identity(),
            base_vel: Motion::zero(),
            q: vec![<T::Elem as Lane>::of(0.0); self.q.len()],
            qd: vec![<T::Elem as Lane>::of(0.0); self.qd.len()],
            anchors: vec![Anchor::default(); self.anchors.len()],
        };
        self.lane_into(i, &mut one);
        one
    }
    /// Copies lane `i` into `out` (of the same model and terrain).
    pub fn lane_into(&self, i: usize, out: &mut State<T::Elem>) {
        let c = self.base_quat.as_ref().coords;
        out.time = self.time;
        out.base_pos = vec_lane(&self.base_pos, i);
        out.base_quat = Quat::from_xyzw(c.x.lane(i), c.y.lane(i), c.z.lane(i), c.w.lane(i));
        out.base_vel = Motion::new(
            vec_lane(&self.base_vel.ang, i),
            vec_lane(&self.base_vel.lin, i),
        );
        for (o, v) in out.q.iter_mut().zip(&self.q) {
            *o = v.lane(i);
        }
        for (o, v) in out.qd.iter_mut().zip(&self.qd) {
            *o = v.lane(i);
        }
        for (o, a) in out.anchors.iter_mut().zip(&self.anchors) {
            o.point = vec_lane(&a.point, i);
            o.active = T::mask_lane(a.active, i);
        }
    }
}

/// An external force on the base: `force` (world frame, N) applied at the world point `point`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push<T: Lane> {
    pub force: Vec3<T>,
    pub point: Vec3<T>,
}

/// Joint-space PD targets and gains for one control step.
#[derive(Clone, Debug, PartialEq)]
pub struct Control<T: Lane> {
    /// Desired joint angles. `[nq]`
    pub q_target: Vec<T>,
    /// Proportional gains in N m/rad. `[nq]`
    pub kp: Vec<T>,
    /// Derivative gains in N m s/rad. `[nq]`
    pub kd: Vec<T>,
    /// Optional external push on the base.
    pub push: Option<Push<T>>,
}

impl<T: Lane> Control<T> {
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
pub struct Data<T: Lane> {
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

impl<T: Lane> Data<T> {
    pub fn new(model: &Model<T::Elem>, ngeom: usize) -> Self {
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
