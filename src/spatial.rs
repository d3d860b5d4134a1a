//! Spatial algebra (Featherstone's notation), generic over the scalar.
//!
//! Spatial vectors are ordered **[angular; linear]** everywhere in this crate (and in the WGSL that
//! mirrors it): a motion vector is `(omega, v)`, a force vector is `(n, f)`. A [`Transform`] named
//! `x_a_from_b` maps coordinates of frame `b` into frame `a`: `p_a = rot * p_b + pos`.
//!
//! [`Vec3`], [`Mat3`] and [`Quat`] (in `vectors`) are the small linear algebra the stages need;
//! [`Transform`], [`Motion`], [`Force`], [`RigidInertia`] and [`SpatialMat`] (in `algebra`) are the
//! spatial types. `src/spatial.wgsl` is the WGSL twin of both, function by function.

mod algebra;
mod vectors;

pub use algebra::{Force, Motion, RigidInertia, SpatialMat, Transform};
pub use vectors::{Mat3, Quat, Vec3};

use std::fmt::Debug;
use std::ops::{AddAssign, SubAssign};

/// The floating-point type dynamics are computed in: `f32` (what the GPU computes in) or `f64`
/// (the accuracy reference).
pub trait Scalar:
    num_traits::Float + Debug + Default + Send + Sync + AddAssign + SubAssign + 'static
{
    /// Converts an `f64` constant into this scalar.
    fn of(x: f64) -> Self;
    /// Converts this scalar into `f64`.
    fn as_f64(self) -> f64;
}

impl Scalar for f32 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self as f64
    }
}

impl Scalar for f64 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self
    }
}
