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
//! - `mesh`: the spheres of its bounding box that reach its surface (`urdf::mesh`), where its
//!   file is found; skipped with a warning where it is not.

use crate::spatial::{Real, Transform, Vec3, Vec3Ext};

/// What the warning about a collision mesh whose file is not found says (a robot description
/// with `collision_meshes = false` drops it with the meshes).
pub const MESH_SKIPPED: &str = "collision mesh skipped";

/// The most spheres a box or cylinder gets along one axis.
pub const MAX_PER_AXIS: usize = 6;

/// Evenly spaced centres over `[-span/2, span/2]`, at most `spacing` apart and at most
/// [`MAX_PER_AXIS`] of them (one, at 0, for an empty span).
fn axis_centres(span: f64, spacing: f64) -> Vec<f64> {
    if span <= 0.0 {
        return vec![0.0];
    }
    let n = ((span / spacing).ceil() as usize + 1).min(MAX_PER_AXIS);
    (0..n)
        .map(|i| -0.5 * span + span * i as f64 / (n - 1) as f64)
        .collect()
}

/// A contact sphere rigidly attached to a body.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionSphere<T: Real> {
    pub body: usize,
    /// Centre in the body frame.
    pub center: Vec3<T>,
    pub radius: T,
    /// The URDF link it came from.
    pub link: String,
    /// Whether the sphere is a foot's contact (the robot description's feet).
    pub is_foot: bool,
    /// Whether it stands in for a collision mesh (a robot description may drop those).
    pub from_mesh: bool,
}

impl<T: Real> CollisionSphere<T> {
    pub fn cast<U: Real>(&self) -> CollisionSphere<U> {
        CollisionSphere {
            body: self.body,
            center: self.center.cast_to(),
            radius: U::of(self.radius.as_f64()),
            link: self.link.clone(),
            is_foot: self.is_foot,
            from_mesh: self.from_mesh,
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
    /// Where a mesh visual's file is (None: a primitive, or the file was not found).
    pub mesh_file: Option<std::path::PathBuf>,
}

/// Sphere centres (in the shape's frame) and radius that stand in for a shape; `None` for meshes
/// (whose spheres come from their file, `urdf::mesh`).
pub fn spheres_for_shape(shape: &Shape) -> Option<(Vec<Vec3<f64>>, f64)> {
    match shape {
        Shape::Sphere { radius } => Some((vec![Vec3::zeros()], *radius)),
        Shape::Box { size } => {
            let r = 0.5 * size.iter().cloned().fold(f64::INFINITY, f64::min);
            let along = |k: usize| axis_centres(size[k] - 2.0 * r, r);
            let mut c = Vec::new();
            for &x in &along(0) {
                for &y in &along(1) {
                    for &z in &along(2) {
                        c.push(Vec3::new(x, y, z));
                    }
                }
            }
            Some((c, r))
        }
        Shape::Cylinder { radius, length } if *length >= 2.0 * radius => {
            let c = axis_centres(length - 2.0 * radius, *radius)
                .into_iter()
                .map(|z| Vec3::new(0.0, 0.0, z))
                .collect();
            Some((c, *radius))
        }
        Shape::Cylinder { radius, length } => {
            // A disc: a ring of spheres of radius length/2.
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
        Shape::Capsule { radius, length } => {
            let c = axis_centres(*length, *radius)
                .into_iter()
                .map(|z| Vec3::new(0.0, 0.0, z))
                .collect();
            Some((c, *radius))
        }
        Shape::Mesh { .. } => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_becomes_a_grid_that_touches_its_faces() {
        // 0.6 x 0.2 x 0.2: r = 0.1, centres along x over [-0.2, 0.2] at most 0.1 apart.
        let (c, r) = spheres_for_shape(&Shape::Box {
            size: [0.6, 0.2, 0.2],
        })
        .unwrap();
        assert_eq!(r, 0.1);
        assert_eq!(c.len(), 5);
        let max_x = c.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
        assert!((max_x + r - 0.3).abs() < 1e-12);
    }

    #[test]
    fn cylinders_capsules_and_discs() {
        let (c, r) = spheres_for_shape(&Shape::Cylinder {
            radius: 0.05,
            length: 0.3,
        })
        .unwrap();
        assert_eq!((c.len(), r), (5, 0.05));
        assert!((c[4].z - 0.1).abs() < 1e-12);
        let (c, _) = spheres_for_shape(&Shape::Capsule {
            radius: 0.05,
            length: 0.1,
        })
        .unwrap();
        assert_eq!(c.len(), 3);
        let (c, r) = spheres_for_shape(&Shape::Cylinder {
            radius: 0.1,
            length: 0.02,
        })
        .unwrap();
        assert_eq!(r, 0.01);
        assert_eq!(c.len(), 12);
        assert!(
            spheres_for_shape(&Shape::Mesh {
                filename: "x.stl".into(),
                scale: [1.0; 3]
            })
            .is_none()
        );
    }
}
