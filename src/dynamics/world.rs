//! What a world changes in the robot and its ground, read by the stages: the Rust twin of the
//! WGSL's `World` and `WorldBody` (`src/gpu/layout.wgsl`). A randomised world
//! (`crate::task::robust`) scales masses, moves the trunk's COM, scales the torque limits and
//! draws the contact; everything else (the tree, the shapes, the terrain) is the model's. In lanes
//! each lane may carry a world of its own, so one candidate in 16 worlds is one group of lanes.

use crate::dynamics::config::SimConfig;
use crate::model::Model;
use crate::spatial::{Lane, Mat3, Mat3Ext, SpatialMat, Vec3, gather, splat_mat, splat_vec};

/// Spatial inertia of body `i` about its frame origin.
#[inline(always)]
pub fn body_spatial_inertia<L: Lane>(model: &Model<L::Elem>, i: usize) -> SpatialMat<L> {
    let b = &model.body_inertia[i];
    SpatialMat {
        a: splat_mat(&model.body_inertia_origin[i]),
        b: splat_mat(&(Mat3::skew(b.com) * b.mass)),
        c: splat_mat(&(Mat3::identity() * b.mass)),
    }
}

/// One body's inertia in a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldBody<L: Lane> {
    pub mass: L,
    /// Centre of mass in the body frame.
    pub com: Vec3<L>,
    /// Spatial inertia about the body frame's origin.
    pub inertia: SpatialMat<L>,
}

/// The physics of a world, one per lane.
#[derive(Clone, Debug, PartialEq)]
pub struct World<L: Lane> {
    /// Coulomb friction coefficient.
    pub friction: L,
    /// Normal contact stiffness, N/m, and damping, N s/m.
    pub contact_stiffness: L,
    pub contact_damping: L,
    /// Torque limit of each joint, N m. `[nq]`
    pub effort: Vec<L>,
    /// `[nbody]`
    pub bodies: Vec<WorldBody<L>>,
}

impl<L: Lane> World<L> {
    /// The world `model` and `cfg` describe, in every lane.
    pub fn of(model: &Model<L::Elem>, cfg: &SimConfig<L::Elem>) -> Self {
        let bodies = (0..model.nbody())
            .map(|i| {
                let b = &model.body_inertia[i];
                let m = body_spatial_inertia::<L::Elem>(model, i);
                WorldBody {
                    mass: L::splat(b.mass),
                    com: splat_vec(b.com),
                    inertia: SpatialMat {
                        a: splat_mat(&m.a),
                        b: splat_mat(&m.b),
                        c: splat_mat(&m.c),
                    },
                }
            })
            .collect();
        Self {
            friction: L::splat(cfg.contact.friction),
            contact_stiffness: L::splat(cfg.contact.stiffness),
            contact_damping: L::splat(cfg.contact.damping),
            effort: model.joints.iter().map(|j| L::of(j.effort)).collect(),
            bodies,
        }
    }

    /// One world per lane, from one-lane worlds of one model (lanes past the last repeat it).
    pub fn from_lanes(worlds: &[World<L::Elem>]) -> Self {
        let n = worlds.len();
        assert!(
            (1..=L::LANES).contains(&n),
            "{n} worlds for {} lanes",
            L::LANES
        );
        let scalar = |f: &dyn Fn(&World<L::Elem>) -> L::Elem| gather::<L>(n, |i| f(&worlds[i]));
        let body = |i: usize, b: usize| &worlds[i].bodies[b];
        let first = &worlds[0];
        Self {
            friction: scalar(&|w| w.friction),
            contact_stiffness: scalar(&|w| w.contact_stiffness),
            contact_damping: scalar(&|w| w.contact_damping),
            effort: (0..first.effort.len())
                .map(|j| scalar(&|w| w.effort[j]))
                .collect(),
            bodies: (0..first.bodies.len())
                .map(|b| WorldBody {
                    mass: scalar(&|w| w.bodies[b].mass),
                    com: Vec3::from_fn(|r, _| gather::<L>(n, |i| body(i, b).com[r])),
                    inertia: SpatialMat {
                        a: gather_mat(n, |i| body(i, b).inertia.a),
                        b: gather_mat(n, |i| body(i, b).inertia.b),
                        c: gather_mat(n, |i| body(i, b).inertia.c),
                    },
                })
                .collect(),
        }
    }
}

/// [`gather`] for each entry of a 3x3 matrix.
fn gather_mat<L: Lane>(n: usize, f: impl Fn(usize) -> Mat3<L::Elem>) -> Mat3<L> {
    Mat3::from_fn(|r, c| gather::<L>(n, |i| f(i)[(r, c)]))
}
