//! Collision spheres and visual primitives.
//!
//! Contact is computed for spheres only. URDF collision shapes become spheres as follows:
//! - `sphere`: used as it is;
//! - `box`: a grid of spheres of radius r = half the box's smallest side, centres inset by r from
//!   the faces and spaced at most r apart along each axis, so the spheres fill the box and touch
//!   its faces (edges and corners are rounded by r); at most [`MAX_PER_AXIS`] spheres along an
//!   axis, so a long thin plate gets gaps (describe such parts with spheres or capsules instead);
//! - `cylinder` (axis z of its frame): spheres of the cylinder's radius along the axis, spaced at
//!   most r apart (at most [`MAX_PER_AXIS`]) and inset by r from the end caps; a disc shorter than its
//!   diameter becomes a ring of at most 12 spheres of radius length/2 around the axis;
//! - `capsule`: spheres of its radius along the axis from one cap centre to the other;
//! - `mesh`: skipped with a warning (the replay draws nothing for it either).

use crate::spatial::{Scalar, Transform, Vec3};

/// The most spheres a box or cylinder gets along one axis.
pub const MAX_PER_AXIS: usize = 6;

/// Number of evenly spaced centres covering `span` at most `spacing` apart, capped.
fn count(span: f64, spacing: f64) -> usize {
    ((span / spacing).ceil() as usize + 1).min(MAX_PER_AXIS)
}

/// A contact sphere rigidly attached to a body.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionSphere<T> {
    pub body: usize,
    /// Centre in the body frame.
    pub center: Vec3<T>,
    pub radius: T,
    /// The URDF link it came from.
    pub link: String,
    /// Whether the link is a foot (its name contains "foot").
    pub is_foot: bool,
}

impl<T: Scalar> CollisionSphere<T> {
    pub fn cast<U: Scalar>(&self) -> CollisionSphere<U> {
        CollisionSphere {
            body: self.body,
            center: self.center.cast(),
            radius: U::of(self.radius.as_f64()),
            link: self.link.clone(),
            is_foot: self.is_foot,
        }
    }
}

/// A geometric primitive, in its own frame (cylinders and capsules along z).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Sphere { radius: f64 },
    Box { size: [f64; 3] },
    Cylinder { radius: f64, length: f64 },
    Capsule { radius: f64, length: f64 },
    Mesh { filename: String, scale: [f64; 3] },
}

/// A visual primitive rigidly attached to a body.
#[derive(Clone, Debug, PartialEq)]
pub struct VisualShape {
    pub body: usize,
    pub link: String,
    pub x_body_from_shape: Transform<f64>,
    pub shape: Shape,
    /// RGBA colour, from the URDF material where it has one.
    pub rgba: [f64; 4],
}

/// Sphere centres (in the shape's frame) and radius that stand in for a shape; `None` for meshes.
pub fn spheres_for_shape(shape: &Shape) -> Option<(Vec<Vec3<f64>>, f64)> {
    match shape {
        Shape::Sphere { radius } => Some((vec![Vec3::zero()], *radius)),
        Shape::Box { size } => {
            let r = 0.5 * size.iter().cloned().fold(f64::INFINITY, f64::min);
            let axis_points = |len: f64| -> Vec<f64> {
                let span = (len - 2.0 * r).max(0.0);
                let n = count(span, r);
                if n == 1 || span <= 0.0 {
                    return vec![0.0];
                }
                (0..n)
                    .map(|i| -0.5 * span + span * i as f64 / (n - 1) as f64)
                    .collect()
            };
            let (xs, ys, zs) = (
                axis_points(size[0]),
                axis_points(size[1]),
                axis_points(size[2]),
            );
            let mut c = Vec::new();
            for &x in &xs {
                for &y in &ys {
                    for &z in &zs {
                        c.push(Vec3::new(x, y, z));
                    }
                }
            }
            Some((c, r))
        }
        Shape::Cylinder { radius, length } => {
            if *length >= 2.0 * radius {
                let span = length - 2.0 * radius;
                let n = if span > 0.0 { count(span, *radius) } else { 1 };
                let c = (0..n)
                    .map(|i| {
                        let z = if n == 1 {
                            0.0
                        } else {
                            -0.5 * span + span * i as f64 / (n - 1) as f64
                        };
                        Vec3::new(0.0, 0.0, z)
                    })
                    .collect();
                Some((c, *radius))
            } else {
                let r = 0.5 * length;
                let ring = radius - r;
                let n = ((2.0 * std::f64::consts::PI * ring / r).ceil() as usize).clamp(1, 12);
                let c = (0..n)
                    .map(|i| {
                        let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                        Vec3::new(ring * a.cos(), ring * a.sin(), 0.0)
                    })
                    .collect();
                Some((c, r))
            }
        }
        Shape::Capsule { radius, length } => {
            let n = if *length > 0.0 {
                count(*length, *radius)
            } else {
                1
            };
            let c = (0..n)
                .map(|i| {
                    let z = if n == 1 {
                        0.0
                    } else {
                        -0.5 * length + length * i as f64 / (n - 1) as f64
                    };
                    Vec3::new(0.0, 0.0, z)
                })
                .collect();
            Some((c, *radius))
        }
        Shape::Mesh { .. } => None,
    }
}
