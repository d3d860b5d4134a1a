//! 3-vectors, 3x3 matrices and unit quaternions: nalgebra's `Vector3`, `Matrix3` and
//! `UnitQuaternion`, with the few operations the stages need that nalgebra does not have (or has
//! with another formula) as extension traits. The formulas here are the WGSL's (`src/spatial.wgsl`),
//! operation for operation, so that the CPU's f32 results equal the GPU's.

use nalgebra::{Quaternion, Unit};

use crate::spatial::{Lane, Real};

/// A 3-vector.
pub type Vec3<T> = nalgebra::Vector3<T>;
/// A 3x3 matrix (column-major storage, as in WGSL; indexed `m[(row, col)]`).
pub type Mat3<T> = nalgebra::Matrix3<T>;
/// A unit quaternion (coordinates x, y, z, w) that rotates body vectors into the world.
pub type Quat<T> = nalgebra::UnitQuaternion<T>;

/// What the stages need of a 3-vector beyond nalgebra's own methods.
pub trait Vec3Ext<T: Lane> {
    fn from_f64(a: [f64; 3]) -> Self
    where
        T: Real;
    fn to_f64(&self) -> [f64; 3]
    where
        T: Real;
    /// The same vector in another scalar type.
    fn cast_to<U: Real>(&self) -> Vec3<U>
    where
        T: Real;
    fn is_finite(&self) -> bool
    where
        T: Real;
    fn max_abs(&self) -> T
    where
        T: Real;
    /// `self x o`, nalgebra's `cross` written out so that it inlines for lanes too.
    fn vcross(&self, o: &Self) -> Self;
}

impl<T: Lane> Vec3Ext<T> for Vec3<T> {
    #[inline(always)]
    fn vcross(&self, o: &Self) -> Self {
        let (a, b) = (self, o);
        Vec3::new(
            a.y * b.z - a.z * b.y,
            a.z * b.x - a.x * b.z,
            a.x * b.y - a.y * b.x,
        )
    }
    fn from_f64(a: [f64; 3]) -> Self
    where
        T: Real,
    {
        Vec3::new(T::of(a[0]), T::of(a[1]), T::of(a[2]))
    }
    fn to_f64(&self) -> [f64; 3]
    where
        T: Real,
    {
        [self.x.as_f64(), self.y.as_f64(), self.z.as_f64()]
    }
    fn cast_to<U: Real>(&self) -> Vec3<U>
    where
        T: Real,
    {
        Vec3::from_f64(self.to_f64())
    }
    fn is_finite(&self) -> bool
    where
        T: Real,
    {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    fn max_abs(&self) -> T
    where
        T: Real,
    {
        self.x.abs().max(self.y.abs()).max(self.z.abs())
    }
}

/// What the stages need of a 3x3 matrix beyond nalgebra's own methods.
pub trait Mat3Ext<T: Lane> {
    fn from_f64(a: [[f64; 3]; 3]) -> Self
    where
        T: Real;
    fn to_f64(&self) -> [[f64; 3]; 3]
    where
        T: Real;
    /// The same matrix in another scalar type.
    fn cast_to<U: Real>(&self) -> Mat3<U>
    where
        T: Real;
    /// Symmetric matrix from the six URDF inertia entries.
    fn symmetric(xx: T, xy: T, xz: T, yy: T, yz: T, zz: T) -> Self;
    /// `skew(v) * u == v.cross(&u)`.
    fn skew(v: Vec3<T>) -> Self;
    /// Rotation of `angle` about the unit vector `axis` (Rodrigues).
    fn axis_angle(axis: Vec3<T>, angle: T) -> Self;
    /// URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
    fn from_rpy(roll: T, pitch: T, yaw: T) -> Self
    where
        T: Real;
    /// Roll, pitch, yaw (Z-Y-X Euler angles) of a rotation matrix.
    fn to_rpy(&self) -> Vec3<T>
    where
        T: Real;
    /// `self * o`, summed as nalgebra sums it (`(a_i0 b_0j + a_i1 b_1j) + a_i2 b_2j`), written
    /// out so that it inlines for lanes too.
    fn mul_mat(&self, o: &Self) -> Self;
    /// `self^T`.
    fn transposed(&self) -> Self;
    /// `self * v`.
    fn mul_vec(&self, v: Vec3<T>) -> Vec3<T>;
    /// `self^T * v`.
    fn tr_mul_vec(&self, v: Vec3<T>) -> Vec3<T>;
    fn col(&self, c: usize) -> Vec3<T>;
    /// Outer product `a b^T`.
    fn outer(a: Vec3<T>, b: Vec3<T>) -> Self;
    fn is_finite(&self) -> bool
    where
        T: Real;
}

impl<T: Lane> Mat3Ext<T> for Mat3<T> {
    fn from_f64(a: [[f64; 3]; 3]) -> Self
    where
        T: Real,
    {
        Mat3::from_fn(|r, c| T::of(a[r][c]))
    }
    fn to_f64(&self) -> [[f64; 3]; 3]
    where
        T: Real,
    {
        [0, 1, 2].map(|r| [0, 1, 2].map(|c| self[(r, c)].as_f64()))
    }
    fn cast_to<U: Real>(&self) -> Mat3<U>
    where
        T: Real,
    {
        Mat3::from_f64(self.to_f64())
    }
    fn symmetric(xx: T, xy: T, xz: T, yy: T, yz: T, zz: T) -> Self {
        Mat3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }
    #[inline(always)]
    fn skew(v: Vec3<T>) -> Self {
        let z = T::zero();
        Mat3::new(z, -v.z, v.y, v.z, z, -v.x, -v.y, v.x, z)
    }
    #[inline(always)]
    fn axis_angle(axis: Vec3<T>, angle: T) -> Self {
        let (s, c) = angle.vsin_cos();
        let k = Self::skew(axis);
        // R = I + sin(a) K + (1 - cos(a)) K^2
        Mat3::identity() + k * s + k.mul_mat(&k) * (T::one() - c)
    }
    fn from_rpy(roll: T, pitch: T, yaw: T) -> Self
    where
        T: Real,
    {
        let (sr, cr) = roll.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (sy, cy) = yaw.sin_cos();
        Mat3::new(
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        )
    }
    fn to_rpy(&self) -> Vec3<T>
    where
        T: Real,
    {
        let m = self;
        let pitch = (-m[(2, 0)]).max(-T::one()).min(T::one()).asin();
        let roll = m[(2, 1)].atan2(m[(2, 2)]);
        let yaw = m[(1, 0)].atan2(m[(0, 0)]);
        Vec3::new(roll, pitch, yaw)
    }
    #[inline(always)]
    fn mul_mat(&self, o: &Self) -> Self {
        let a = self;
        macro_rules! e {
            ($i:literal, $j:literal) => {
                a[($i, 0)] * o[(0, $j)] + a[($i, 1)] * o[(1, $j)] + a[($i, 2)] * o[(2, $j)]
            };
        }
        Mat3::new(
            e!(0, 0),
            e!(0, 1),
            e!(0, 2),
            e!(1, 0),
            e!(1, 1),
            e!(1, 2),
            e!(2, 0),
            e!(2, 1),
            e!(2, 2),
        )
    }
    #[inline(always)]
    fn transposed(&self) -> Self {
        let m = self;
        Mat3::new(
            m[(0, 0)],
            m[(1, 0)],
            m[(2, 0)],
            m[(0, 1)],
            m[(1, 1)],
            m[(2, 1)],
            m[(0, 2)],
            m[(1, 2)],
            m[(2, 2)],
        )
    }
    #[inline(always)]
    fn mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let a = self;
        Vec3::new(
            a[(0, 0)] * v.x + a[(0, 1)] * v.y + a[(0, 2)] * v.z,
            a[(1, 0)] * v.x + a[(1, 1)] * v.y + a[(1, 2)] * v.z,
            a[(2, 0)] * v.x + a[(2, 1)] * v.y + a[(2, 2)] * v.z,
        )
    }
    #[inline(always)]
    fn tr_mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let a = self;
        Vec3::new(
            a[(0, 0)] * v.x + a[(1, 0)] * v.y + a[(2, 0)] * v.z,
            a[(0, 1)] * v.x + a[(1, 1)] * v.y + a[(2, 1)] * v.z,
            a[(0, 2)] * v.x + a[(1, 2)] * v.y + a[(2, 2)] * v.z,
        )
    }
    #[inline(always)]
    fn col(&self, c: usize) -> Vec3<T> {
        self.column(c).into_owned()
    }
    #[inline(always)]
    fn outer(a: Vec3<T>, b: Vec3<T>) -> Self {
        Mat3::new(
            a.x * b.x,
            a.x * b.y,
            a.x * b.z,
            a.y * b.x,
            a.y * b.y,
            a.y * b.z,
            a.z * b.x,
            a.z * b.y,
            a.z * b.z,
        )
    }
    fn is_finite(&self) -> bool
    where
        T: Real,
    {
        self.iter().all(|v| v.is_finite())
    }
}

/// What the stages need of a unit quaternion, in the WGSL's formulas.
pub trait QuatExt<T: Lane>: Sized {
    /// From coordinates (x, y, z, w), taken as they are (no normalisation).
    fn from_xyzw(x: T, y: T, z: T, w: T) -> Self;
    fn from_xyzw_f64(a: [f64; 4]) -> Self
    where
        T: Real;
    fn xyzw(&self) -> [T; 4];
    fn to_xyzw_f64(&self) -> [f64; 4]
    where
        T: Real;
    /// Rotation of `angle` about the unit `axis`.
    fn about_axis(axis: Vec3<T>, angle: T) -> Self;
    /// Rz(yaw) Ry(pitch) Rx(roll).
    fn from_rpy(roll: T, pitch: T, yaw: T) -> Self
    where
        T: Real;
    /// Hamilton product `self * o`.
    fn hamilton(&self, o: &Self) -> Self;
    /// Each coordinate divided by the norm.
    fn renormalized(&self) -> Self;
    fn to_mat3(&self) -> Mat3<T>;
    /// Integrates a body-frame angular velocity over `dt`: `q * exp(omega dt / 2)`.
    fn integrate_local(&self, omega: Vec3<T>, dt: T) -> Self;
    fn is_finite(&self) -> bool
    where
        T: Real;
}

impl<T: Lane> QuatExt<T> for Quat<T> {
    #[inline(always)]
    fn from_xyzw(x: T, y: T, z: T, w: T) -> Self {
        Unit::new_unchecked(Quaternion::new(w, x, y, z))
    }
    fn from_xyzw_f64(a: [f64; 4]) -> Self
    where
        T: Real,
    {
        Self::from_xyzw(T::of(a[0]), T::of(a[1]), T::of(a[2]), T::of(a[3]))
    }
    #[inline(always)]
    fn xyzw(&self) -> [T; 4] {
        let c = &self.as_ref().coords;
        [c.x, c.y, c.z, c.w]
    }
    fn to_xyzw_f64(&self) -> [f64; 4]
    where
        T: Real,
    {
        self.xyzw().map(|v| v.as_f64())
    }
    #[inline(always)]
    fn about_axis(axis: Vec3<T>, angle: T) -> Self {
        let (s, c) = (angle * T::of(0.5)).vsin_cos();
        Self::from_xyzw(axis.x * s, axis.y * s, axis.z * s, c)
    }
    fn from_rpy(roll: T, pitch: T, yaw: T) -> Self
    where
        T: Real,
    {
        let qz = Self::about_axis(Vec3::new(T::zero(), T::zero(), T::one()), yaw);
        let qy = Self::about_axis(Vec3::new(T::zero(), T::one(), T::zero()), pitch);
        let qx = Self::about_axis(Vec3::new(T::one(), T::zero(), T::zero()), roll);
        qz.hamilton(&qy).hamilton(&qx)
    }
    #[inline(always)]
    fn hamilton(&self, o: &Self) -> Self {
        let [x, y, z, w] = self.xyzw();
        let [ox, oy, oz, ow] = o.xyzw();
        Self::from_xyzw(
            w * ox + x * ow + y * oz - z * oy,
            w * oy - x * oz + y * ow + z * ox,
            w * oz + x * oy - y * ox + z * ow,
            w * ow - x * ox - y * oy - z * oz,
        )
    }
    #[inline(always)]
    fn renormalized(&self) -> Self {
        let [x, y, z, w] = self.xyzw();
        let n = (x * x + y * y + z * z + w * w).vsqrt();
        Self::from_xyzw(x / n, y / n, z / n, w / n)
    }
    #[inline(always)]
    fn to_mat3(&self) -> Mat3<T> {
        let [x, y, z, w] = self.xyzw();
        let one = T::one();
        let two = T::of(2.0);
        Mat3::new(
            one - two * (y * y + z * z),
            two * (x * y - w * z),
            two * (x * z + w * y),
            two * (x * y + w * z),
            one - two * (x * x + z * z),
            two * (y * z - w * x),
            two * (x * z - w * y),
            two * (y * z + w * x),
            one - two * (x * x + y * y),
        )
    }
    #[inline(always)]
    fn integrate_local(&self, omega: Vec3<T>, dt: T) -> Self {
        let norm = crate::spatial::norm(&omega);
        let angle = norm * dt;
        let turning = angle.vgt(T::of(1e-12));
        let h = dt * T::of(0.5);
        let small = Self::from_xyzw(omega.x * h, omega.y * h, omega.z * h, T::one());
        // Below 1e-12 rad the first-order quaternion (no division by the norm); lanes take both.
        let dq = if !T::any(turning) {
            small
        } else {
            let exact = Self::about_axis(omega * (T::one() / norm), angle);
            let [ex, ey, ez, ew] = exact.xyzw();
            let [sx, sy, sz, sw] = small.xyzw();
            Self::from_xyzw(
                T::select(turning, ex, sx),
                T::select(turning, ey, sy),
                T::select(turning, ez, sz),
                T::select(turning, ew, sw),
            )
        };
        self.hamilton(&dq).renormalized()
    }
    fn is_finite(&self) -> bool
    where
        T: Real,
    {
        self.xyzw().iter().all(|v| v.is_finite())
    }
}
