//! The model as flat `f32` arrays, laid out for a GPU storage buffer (uploaded once).
//!
//! Every record is a whole number of 16-byte rows, so the WGSL side can read them as arrays of
//! `vec4<f32>` without padding surprises.

use crate::model::Model;
use crate::spatial::Scalar;

/// Floats per body record: parent (as f32), joint axis (3) | rotation of x_parent_from_joint,
/// row-major (9), translation (3) | mass, COM (3) | inertia about the body origin
/// (xx, yy, zz, xy, xz, yz), 2 unused.
pub const BODY_FLOATS: usize = 28;
/// Floats per joint record: lower, upper, effort, damping.
pub const JOINT_FLOATS: usize = 4;
/// Floats per sphere record: body (as f32), centre (3) | radius, is_foot, 2 unused.
pub const SPHERE_FLOATS: usize = 8;

/// The model in plain arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatModel {
    pub nbody: usize,
    pub nq: usize,
    pub nsphere: usize,
    /// `[nbody * BODY_FLOATS]`
    pub bodies: Vec<f32>,
    /// `[nq * JOINT_FLOATS]`
    pub joints: Vec<f32>,
    /// `[nsphere * SPHERE_FLOATS]`
    pub spheres: Vec<f32>,
}

/// Large finite stand-in for an infinite limit (WGSL has no portable infinity).
const BIG: f64 = 1e30;

impl<T: Scalar> Model<T> {
    /// Flattens the model into `f32` arrays (see the `*_FLOATS` constants for the layout).
    pub fn flatten(&self) -> FlatModel {
        let mut bodies = Vec::with_capacity(self.nbody() * BODY_FLOATS);
        for i in 0..self.nbody() {
            let x = self.body_x_parent_from_joint[i];
            let a = self.body_axis[i];
            let b = self.body_inertia[i];
            let io = self.body_inertia_origin[i];
            let mut rec = vec![self.body_parent[i] as f64];
            rec.extend(a.to_f64());
            rec.extend(x.rot.to_f64().iter().flatten());
            rec.extend(x.pos.to_f64());
            rec.push(b.mass.as_f64());
            rec.extend(b.com.to_f64());
            let m = io.to_f64();
            rec.extend([
                m[0][0], m[1][1], m[2][2], m[0][1], m[0][2], m[1][2], 0.0, 0.0,
            ]);
            debug_assert_eq!(rec.len(), BODY_FLOATS);
            bodies.extend(rec.iter().map(|v| *v as f32));
        }
        let clamp = |v: f64| v.clamp(-BIG, BIG) as f32;
        let joints = self
            .joints
            .iter()
            .flat_map(|j| {
                [
                    clamp(j.lower),
                    clamp(j.upper),
                    clamp(j.effort),
                    j.damping as f32,
                ]
            })
            .collect();
        let spheres = self
            .spheres
            .iter()
            .flat_map(|s| {
                let c = s.center.to_f64();
                [
                    s.body as f32,
                    c[0] as f32,
                    c[1] as f32,
                    c[2] as f32,
                    s.radius.as_f64() as f32,
                    if s.is_foot { 1.0 } else { 0.0 },
                    0.0,
                    0.0,
                ]
            })
            .collect();
        FlatModel {
            nbody: self.nbody(),
            nq: self.nq(),
            nsphere: self.spheres.len(),
            bodies,
            joints,
            spheres,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_records_have_the_documented_sizes_and_values() {
        let m = Model::hyq2max();
        let f = m.flatten();
        assert_eq!(f.bodies.len(), f.nbody * BODY_FLOATS);
        assert_eq!(f.joints.len(), f.nq * JOINT_FLOATS);
        assert_eq!(f.spheres.len(), f.nsphere * SPHERE_FLOATS);
        assert_eq!(BODY_FLOATS % 4, 0);
        assert_eq!(SPHERE_FLOATS % 4, 0);
        // Body 2 (lf_upperleg): parent 1, mass 4.95.
        let b = &f.bodies[2 * BODY_FLOATS..3 * BODY_FLOATS];
        assert_eq!(b[0], 1.0);
        assert_eq!(b[16], 4.95);
        // Joint 2 (lf_kfe): corrected limits, 250 N m.
        assert_eq!(&f.joints[8..12], &[-2.9147, -0.0349, 250.0, 0.1]);
    }
}
