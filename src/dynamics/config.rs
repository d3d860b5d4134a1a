//! Simulation settings: time step, gravity, contact and joint-stop parameters, terrain.

use crate::spatial::{Real, Vec3, Vec3Ext};

/// Penalty contact between collision spheres and the terrain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams<T: Real> {
    /// Normal spring stiffness in N/m.
    pub stiffness: T,
    /// Normal damping in N s/m.
    pub damping: T,
    /// Coulomb friction coefficient.
    pub friction: T,
    /// Tangential (stiction) spring stiffness in N/m.
    pub tangential_stiffness: T,
    /// Tangential damping in N s/m.
    pub tangential_damping: T,
}

/// One-sided spring-damper that stops a joint at its position limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointStopParams<T: Real> {
    /// N m/rad beyond the limit.
    pub stiffness: T,
    /// N m s/rad while beyond the limit.
    pub damping: T,
}

/// A static axis-aligned box (a step in the ground, an obstacle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TerrainBox<T: Real> {
    pub center: Vec3<T>,
    pub half_extents: Vec3<T>,
}

/// What the robot can touch: the ground plane z = 0 (if `ground`) and static boxes.
#[derive(Clone, Debug, PartialEq)]
pub struct Terrain<T: Real> {
    pub ground: bool,
    pub boxes: Vec<TerrainBox<T>>,
}

impl<T: Real> Terrain<T> {
    pub fn flat() -> Self {
        Self {
            ground: true,
            boxes: vec![],
        }
    }
    /// Number of contact geometries: the ground plane (always counted, active or not) and the boxes.
    pub fn ngeom(&self) -> usize {
        1 + self.boxes.len()
    }
}

/// Everything a step needs besides the model, the state and the control.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig<T: Real> {
    /// Control step in s (policies and PD targets change at this rate).
    pub dt: T,
    /// Physics substeps per control step.
    pub substeps: usize,
    /// Gravity in the world frame, m/s^2.
    pub gravity: Vec3<T>,
    pub contact: ContactParams<T>,
    pub joint_stop: JointStopParams<T>,
    pub terrain: Terrain<T>,
}

impl<T: Real> Default for ContactParams<T> {
    /// Normal: the authors' ODE values (method.md), 1e5 N/m, 1e3 N s/m, friction 0.9.
    /// Tangential: the same stiffness, 1e5 N/m, and 300 N s/m of damping: 1e3 N s/m makes a standing
    /// foot chatter at a 1 ms step (explicit damping on the foot's ~1 kg effective mass needs
    /// h c / m < 1), 300 keeps a margin of about 2.5.
    fn default() -> Self {
        Self {
            stiffness: T::of(1e5),
            damping: T::of(1e3),
            friction: T::of(0.9),
            tangential_stiffness: T::of(1e5),
            tangential_damping: T::of(300.0),
        }
    }
}

impl<T: Real> Default for JointStopParams<T> {
    fn default() -> Self {
        Self {
            stiffness: T::of(1e4),
            damping: T::of(50.0),
        }
    }
}

impl<T: Real> Default for SimConfig<T> {
    /// 1 ms control step, one physics substep, standard gravity, flat ground.
    fn default() -> Self {
        Self {
            dt: T::of(1e-3),
            substeps: 1,
            gravity: Vec3::new(T::zero(), T::zero(), T::of(-9.81)),
            contact: ContactParams::default(),
            joint_stop: JointStopParams::default(),
            terrain: Terrain::flat(),
        }
    }
}

impl<T: Real> SimConfig<T> {
    /// Physics time step: `dt / substeps`.
    pub fn physics_dt(&self) -> T {
        self.dt / T::of(self.substeps.max(1) as f64)
    }
    pub fn cast<U: Real>(&self) -> SimConfig<U> {
        let c = |v: T| U::of(v.as_f64());
        SimConfig {
            dt: c(self.dt),
            substeps: self.substeps,
            gravity: self.gravity.cast_to(),
            contact: ContactParams {
                stiffness: c(self.contact.stiffness),
                damping: c(self.contact.damping),
                friction: c(self.contact.friction),
                tangential_stiffness: c(self.contact.tangential_stiffness),
                tangential_damping: c(self.contact.tangential_damping),
            },
            joint_stop: JointStopParams {
                stiffness: c(self.joint_stop.stiffness),
                damping: c(self.joint_stop.damping),
            },
            terrain: Terrain {
                ground: self.terrain.ground,
                boxes: self
                    .terrain
                    .boxes
                    .iter()
                    .map(|b| TerrainBox {
                        center: b.center.cast_to(),
                        half_extents: b.half_extents.cast_to(),
                    })
                    .collect(),
            },
        }
    }
}
