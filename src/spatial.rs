//! Spatial algebra (Featherstone's notation), generic over the scalar.
//!
//! Spatial vectors are ordered **[angular; linear]** everywhere in this crate (and in the WGSL that
//! mirrors it): a motion vector is `(omega, v)`, a force vector is `(n, f)`. A [`Transform`] named
//! `x_a_from_b` maps coordinates of frame `b` into frame `a`: `p_a = rot * p_b + pos`.
//!
//! [`Vec3`], [`Mat3`] and [`Quat`] (in `vectors`) are nalgebra's, with extension traits for the
//! operations the stages need in the WGSL's formulas;
//! [`Transform`], [`Motion`], [`Force`], [`RigidInertia`] and [`SpatialMat`] (in `algebra`) are the
//! spatial types. `src/spatial.wgsl` is the WGSL twin of both, function by function.

mod algebra;
mod lane;
mod vectors;

pub use algebra::{Force, Motion, RigidInertia, SpatialMat, Transform};
pub use lane::{
    F32x4, F32x8, F32x16, Lane, M32x4, M32x8, M32x16, gather, norm, select_vec, set_vec_lane,
    splat_mat, splat_transform, splat_vec, vec_lane,
};
pub use vectors::{Mat3, Mat3Ext, Quat, QuatExt, Vec3, Vec3Ext};

/// The floating-point type dynamics are computed in: `f32` (what the GPU computes in) or `f64`
/// (the accuracy reference). Real maths comes from nalgebra's `RealField`; constants come in
/// through [`Lane::of`] (one number is one lane).
pub trait Real:
    nalgebra::RealField + Lane<Elem = Self, Mask = bool> + Copy + Default + Send + Sync + 'static
{
    /// Converts this scalar into `f64`.
    fn as_f64(self) -> f64;
    fn infinity() -> Self;
    fn nan() -> Self;
}

impl Real for f32 {
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self as f64
    }
    fn infinity() -> Self {
        f32::INFINITY
    }
    fn nan() -> Self {
        f32::NAN
    }
}

impl Real for f64 {
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self
    }
    fn infinity() -> Self {
        f64::INFINITY
    }
    fn nan() -> Self {
        f64::NAN
    }
}
