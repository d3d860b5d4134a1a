//! Spatial algebra (Featherstone's notation), generic over the scalar.
//!
//! Spatial vectors are ordered **[angular; linear]** everywhere in this crate (and in the WGSL that
//! mirrors it): a motion vector is `(omega, v)`, a force vector is `(n, f)`. A [`Transform`] named
//! `x_a_from_b` maps coordinates of frame `b` into frame `a`: `p_a = rot * p_b + pos`.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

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

/// A 3-vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3<T> {
    pub x: T,
    pub y: T,
    pub z: T,
}

impl<T: Scalar> Vec3<T> {
    #[inline(always)]
    pub fn new(x: T, y: T, z: T) -> Self {
        Self { x, y, z }
    }
    #[inline(always)]
    pub fn zero() -> Self {
        Self::new(T::zero(), T::zero(), T::zero())
    }
    pub fn from_f64(a: [f64; 3]) -> Self {
        Self::new(T::of(a[0]), T::of(a[1]), T::of(a[2]))
    }
    pub fn to_f64(self) -> [f64; 3] {
        [self.x.as_f64(), self.y.as_f64(), self.z.as_f64()]
    }
    pub fn cast<U: Scalar>(self) -> Vec3<U> {
        Vec3::from_f64(self.to_f64())
    }
    #[inline(always)]
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    #[inline(always)]
    pub fn norm_squared(self) -> T {
        self.dot(self)
    }
    #[inline(always)]
    pub fn norm(self) -> T {
        self.dot(self).sqrt()
    }
    #[inline(always)]
    pub fn scale(self, s: T) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    pub fn max_abs(self) -> T {
        self.x.abs().max(self.y.abs()).max(self.z.abs())
    }
}

impl<T: Scalar> Add for Vec3<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<T: Scalar> Sub for Vec3<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<T: Scalar> Neg for Vec3<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}
impl<T: Scalar> Mul<T> for Vec3<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: T) -> Self {
        self.scale(s)
    }
}
impl<T: Scalar> AddAssign for Vec3<T> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Scalar> SubAssign for Vec3<T> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

/// A 3x3 matrix, row-major: `m[row][col]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mat3<T> {
    pub m: [[T; 3]; 3],
}

impl<T: Scalar> Mat3<T> {
    pub fn zero() -> Self {
        Self {
            m: [[T::zero(); 3]; 3],
        }
    }
    pub fn identity() -> Self {
        Self::diagonal(T::one(), T::one(), T::one())
    }
    pub fn diagonal(a: T, b: T, c: T) -> Self {
        let z = T::zero();
        Self {
            m: [[a, z, z], [z, b, z], [z, z, c]],
        }
    }
    pub fn from_f64(a: [[f64; 3]; 3]) -> Self {
        let mut m = Self::zero();
        for (r, row) in a.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                m.m[r][c] = T::of(*v);
            }
        }
        m
    }
    pub fn to_f64(self) -> [[f64; 3]; 3] {
        let mut a = [[0.0; 3]; 3];
        for (r, row) in self.m.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                a[r][c] = v.as_f64();
            }
        }
        a
    }
    pub fn cast<U: Scalar>(self) -> Mat3<U> {
        Mat3::from_f64(self.to_f64())
    }
    /// Symmetric matrix from the six URDF inertia entries.
    pub fn symmetric(xx: T, xy: T, xz: T, yy: T, yz: T, zz: T) -> Self {
        Self {
            m: [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]],
        }
    }
    /// `skew(v) * u == v.cross(u)`.
    #[inline(always)]
    pub fn skew(v: Vec3<T>) -> Self {
        let z = T::zero();
        Self {
            m: [[z, -v.z, v.y], [v.z, z, -v.x], [-v.y, v.x, z]],
        }
    }
    /// Rotation of `angle` about the unit vector `axis` (Rodrigues).
    pub fn axis_angle(axis: Vec3<T>, angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let k = Self::skew(axis);
        // R = I + sin(a) K + (1 - cos(a)) K^2
        Self::identity() + k * s + (k * k) * (T::one() - c)
    }
    /// URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
    pub fn from_rpy(roll: T, pitch: T, yaw: T) -> Self {
        let (sr, cr) = roll.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (sy, cy) = yaw.sin_cos();
        Self {
            m: [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ],
        }
    }
    /// Roll, pitch, yaw (Z-Y-X Euler angles) of a rotation matrix.
    pub fn to_rpy(self) -> Vec3<T> {
        let m = &self.m;
        let pitch = (-m[2][0]).max(-T::one()).min(T::one()).asin();
        let roll = m[2][1].atan2(m[2][2]);
        let yaw = m[1][0].atan2(m[0][0]);
        Vec3::new(roll, pitch, yaw)
    }
    #[inline(always)]
    pub fn transpose(self) -> Self {
        let m = &self.m;
        Self {
            m: [
                [m[0][0], m[1][0], m[2][0]],
                [m[0][1], m[1][1], m[2][1]],
                [m[0][2], m[1][2], m[2][2]],
            ],
        }
    }
    #[inline(always)]
    pub fn mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.m;
        Vec3::new(
            m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
            m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z,
        )
    }
    /// `self^T * v`.
    #[inline(always)]
    pub fn tr_mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.m;
        Vec3::new(
            m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z,
            m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
            m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z,
        )
    }
    #[inline(always)]
    pub fn col(&self, c: usize) -> Vec3<T> {
        Vec3::new(self.m[0][c], self.m[1][c], self.m[2][c])
    }
    /// Outer product `a b^T`.
    #[inline(always)]
    pub fn outer(a: Vec3<T>, b: Vec3<T>) -> Self {
        Self {
            m: [
                [a.x * b.x, a.x * b.y, a.x * b.z],
                [a.y * b.x, a.y * b.y, a.y * b.z],
                [a.z * b.x, a.z * b.y, a.z * b.z],
            ],
        }
    }
    pub fn trace(&self) -> T {
        self.m[0][0] + self.m[1][1] + self.m[2][2]
    }
    pub fn is_finite(&self) -> bool {
        self.m.iter().flatten().all(|v| v.is_finite())
    }
}

impl<T: Scalar> Add for Mat3<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let mut r = self;
        for i in 0..3 {
            for j in 0..3 {
                r.m[i][j] += o.m[i][j];
            }
        }
        r
    }
}
impl<T: Scalar> Sub for Mat3<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let mut r = self;
        for i in 0..3 {
            for j in 0..3 {
                r.m[i][j] -= o.m[i][j];
            }
        }
        r
    }
}
impl<T: Scalar> Mul<T> for Mat3<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: T) -> Self {
        let mut r = self;
        for row in r.m.iter_mut() {
            for v in row.iter_mut() {
                *v = *v * s;
            }
        }
        r
    }
}
impl<T: Scalar> Mul for Mat3<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut r = Self::zero();
        for i in 0..3 {
            for j in 0..3 {
                r.m[i][j] =
                    self.m[i][0] * o.m[0][j] + self.m[i][1] * o.m[1][j] + self.m[i][2] * o.m[2][j];
            }
        }
        r
    }
}
impl<T: Scalar> Mul<Vec3<T>> for Mat3<T> {
    type Output = Vec3<T>;
    #[inline(always)]
    fn mul(self, v: Vec3<T>) -> Vec3<T> {
        self.mul_vec(v)
    }
}

/// A unit quaternion (x, y, z, w) that rotates body vectors into the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat<T> {
    pub x: T,
    pub y: T,
    pub z: T,
    pub w: T,
}

impl<T: Scalar> Quat<T> {
    pub fn identity() -> Self {
        Self {
            x: T::zero(),
            y: T::zero(),
            z: T::zero(),
            w: T::one(),
        }
    }
    pub fn from_xyzw(a: [f64; 4]) -> Self {
        Self {
            x: T::of(a[0]),
            y: T::of(a[1]),
            z: T::of(a[2]),
            w: T::of(a[3]),
        }
    }
    pub fn to_xyzw(self) -> [f64; 4] {
        [
            self.x.as_f64(),
            self.y.as_f64(),
            self.z.as_f64(),
            self.w.as_f64(),
        ]
    }
    /// Rotation of `angle` about the unit `axis`.
    pub fn from_axis_angle(axis: Vec3<T>, angle: T) -> Self {
        let (s, c) = (angle * T::of(0.5)).sin_cos();
        Self {
            x: axis.x * s,
            y: axis.y * s,
            z: axis.z * s,
            w: c,
        }
    }
    pub fn from_rpy(roll: T, pitch: T, yaw: T) -> Self {
        let qz = Self::from_axis_angle(Vec3::new(T::zero(), T::zero(), T::one()), yaw);
        let qy = Self::from_axis_angle(Vec3::new(T::zero(), T::one(), T::zero()), pitch);
        let qx = Self::from_axis_angle(Vec3::new(T::one(), T::zero(), T::zero()), roll);
        qz.mul(qy).mul(qx)
    }
    /// Hamilton product `self * o`.
    #[inline(always)]
    #[allow(clippy::should_implement_trait)]
    pub fn mul(self, o: Self) -> Self {
        Self {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        }
    }
    pub fn norm(self) -> T {
        (self.x * self.x + self.y * self.y + self.z * self.z + self.w * self.w).sqrt()
    }
    pub fn normalized(self) -> Self {
        let n = self.norm();
        Self {
            x: self.x / n,
            y: self.y / n,
            z: self.z / n,
            w: self.w / n,
        }
    }
    #[inline(always)]
    pub fn to_mat3(self) -> Mat3<T> {
        let (x, y, z, w) = (self.x, self.y, self.z, self.w);
        let one = T::one();
        let two = T::of(2.0);
        Mat3 {
            m: [
                [
                    one - two * (y * y + z * z),
                    two * (x * y - w * z),
                    two * (x * z + w * y),
                ],
                [
                    two * (x * y + w * z),
                    one - two * (x * x + z * z),
                    two * (y * z - w * x),
                ],
                [
                    two * (x * z - w * y),
                    two * (y * z + w * x),
                    one - two * (x * x + y * y),
                ],
            ],
        }
    }
    /// Integrates a body-frame angular velocity over `dt`: `q * exp(omega dt / 2)`.
    #[inline(always)]
    pub fn integrate_local(self, omega: Vec3<T>, dt: T) -> Self {
        let angle = omega.norm() * dt;
        let dq = if angle > T::of(1e-12) {
            Self::from_axis_angle(omega.scale(T::one() / omega.norm()), angle)
        } else {
            let h = dt * T::of(0.5);
            Self {
                x: omega.x * h,
                y: omega.y * h,
                z: omega.z * h,
                w: T::one(),
            }
        };
        self.mul(dq).normalized()
    }
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite() && self.w.is_finite()
    }
}

/// A rigid transform `x_a_from_b`: `p_a = rot * p_b + pos`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform<T> {
    pub rot: Mat3<T>,
    pub pos: Vec3<T>,
}

impl<T: Scalar> Default for Transform<T> {
    fn default() -> Self {
        Self::identity()
    }
}

impl<T: Scalar> Transform<T> {
    pub fn identity() -> Self {
        Self {
            rot: Mat3::identity(),
            pos: Vec3::zero(),
        }
    }
    pub fn new(rot: Mat3<T>, pos: Vec3<T>) -> Self {
        Self { rot, pos }
    }
    pub fn cast<U: Scalar>(self) -> Transform<U> {
        Transform {
            rot: self.rot.cast(),
            pos: self.pos.cast(),
        }
    }
    /// `x_a_from_c = x_a_from_b * x_b_from_c`.
    #[inline(always)]
    pub fn compose(&self, b_from_c: &Self) -> Self {
        Self {
            rot: self.rot * b_from_c.rot,
            pos: self.rot.mul_vec(b_from_c.pos) + self.pos,
        }
    }
    pub fn inverse(&self) -> Self {
        let rt = self.rot.transpose();
        Self {
            rot: rt,
            pos: -(rt.mul_vec(self.pos)),
        }
    }
    #[inline(always)]
    pub fn point(&self, p: Vec3<T>) -> Vec3<T> {
        self.rot.mul_vec(p) + self.pos
    }
    /// Motion vector from frame b to frame a: `omega_a = R omega_b`, `v_a = R v_b + p x (R omega_b)`.
    #[inline(always)]
    pub fn motion_to_parent(&self, m: Motion<T>) -> Motion<T> {
        let ang = self.rot.mul_vec(m.ang);
        Motion {
            ang,
            lin: self.rot.mul_vec(m.lin) + self.pos.cross(ang),
        }
    }
    /// Motion vector from frame a to frame b: `omega_b = R^T omega_a`, `v_b = R^T (v_a - p x omega_a)`.
    #[inline(always)]
    pub fn motion_to_child(&self, m: Motion<T>) -> Motion<T> {
        Motion {
            ang: self.rot.tr_mul_vec(m.ang),
            lin: self.rot.tr_mul_vec(m.lin - self.pos.cross(m.ang)),
        }
    }
    /// Force vector from frame b to frame a: `f_a = R f_b`, `n_a = R n_b + p x f_a`.
    #[inline(always)]
    pub fn force_to_parent(&self, f: Force<T>) -> Force<T> {
        let lin = self.rot.mul_vec(f.lin);
        Force {
            ang: self.rot.mul_vec(f.ang) + self.pos.cross(lin),
            lin,
        }
    }
    /// Force vector from frame a to frame b: `f_b = R^T f_a`, `n_b = R^T (n_a - p x f_a)`.
    #[inline(always)]
    pub fn force_to_child(&self, f: Force<T>) -> Force<T> {
        Force {
            ang: self.rot.tr_mul_vec(f.ang - self.pos.cross(f.lin)),
            lin: self.rot.tr_mul_vec(f.lin),
        }
    }
}

/// A spatial motion vector `[omega; v]` (velocity or acceleration).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion<T> {
    pub ang: Vec3<T>,
    pub lin: Vec3<T>,
}

/// A spatial force vector `[n; f]` (moment about the frame origin, force).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force<T> {
    pub ang: Vec3<T>,
    pub lin: Vec3<T>,
}

impl<T: Scalar> Motion<T> {
    pub fn zero() -> Self {
        Self {
            ang: Vec3::zero(),
            lin: Vec3::zero(),
        }
    }
    pub fn new(ang: Vec3<T>, lin: Vec3<T>) -> Self {
        Self { ang, lin }
    }
    /// Motion cross product `self x_m m = [w x m_w; w x m_v + v x m_w]`.
    #[inline(always)]
    pub fn cross_motion(&self, m: Motion<T>) -> Motion<T> {
        Motion {
            ang: self.ang.cross(m.ang),
            lin: self.ang.cross(m.lin) + self.lin.cross(m.ang),
        }
    }
    /// Force cross product `self x_f f = [w x n + v x f; w x f]`.
    #[inline(always)]
    pub fn cross_force(&self, f: Force<T>) -> Force<T> {
        Force {
            ang: self.ang.cross(f.ang) + self.lin.cross(f.lin),
            lin: self.ang.cross(f.lin),
        }
    }
    #[inline(always)]
    pub fn dot(&self, f: Force<T>) -> T {
        self.ang.dot(f.ang) + self.lin.dot(f.lin)
    }
    pub fn scale(&self, s: T) -> Self {
        Self {
            ang: self.ang.scale(s),
            lin: self.lin.scale(s),
        }
    }
}

impl<T: Scalar> Add for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}
impl<T: Scalar> Sub for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            ang: self.ang - o.ang,
            lin: self.lin - o.lin,
        }
    }
}

impl<T: Scalar> Force<T> {
    pub fn zero() -> Self {
        Self {
            ang: Vec3::zero(),
            lin: Vec3::zero(),
        }
    }
    /// The force `f` applied at the point `p` (both in this frame), as a spatial force about the origin.
    #[inline(always)]
    pub fn at_point(f: Vec3<T>, p: Vec3<T>) -> Self {
        Self {
            ang: p.cross(f),
            lin: f,
        }
    }
    pub fn scale(&self, s: T) -> Self {
        Self {
            ang: self.ang.scale(s),
            lin: self.lin.scale(s),
        }
    }
}

impl<T: Scalar> Add for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}
impl<T: Scalar> Sub for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            ang: self.ang - o.ang,
            lin: self.lin - o.lin,
        }
    }
}
impl<T: Scalar> AddAssign for Force<T> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Scalar> SubAssign for Force<T> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

/// Rigid-body inertia: mass, centre of mass `com` and rotational inertia `inertia_com` about the COM,
/// both in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidInertia<T> {
    pub mass: T,
    pub com: Vec3<T>,
    pub inertia_com: Mat3<T>,
}

impl<T: Scalar> RigidInertia<T> {
    pub fn zero() -> Self {
        Self {
            mass: T::zero(),
            com: Vec3::zero(),
            inertia_com: Mat3::zero(),
        }
    }
    pub fn cast<U: Scalar>(self) -> RigidInertia<U> {
        RigidInertia {
            mass: U::of(self.mass.as_f64()),
            com: self.com.cast(),
            inertia_com: self.inertia_com.cast(),
        }
    }
    /// Rotational inertia about the frame origin: `I_o = I_c + m (|c|^2 1 - c c^T)` (parallel axes).
    pub fn inertia_origin(&self) -> Mat3<T> {
        let c = self.com;
        self.inertia_com + (Mat3::identity() * c.norm_squared() - Mat3::outer(c, c)) * self.mass
    }
    /// Momentum `I v = [I_o w + m c x v; m (v - c x w)]`.
    #[inline(always)]
    pub fn mul_motion(&self, io: &Mat3<T>, v: Motion<T>) -> Force<T> {
        let mc = self.com.scale(self.mass);
        Force {
            ang: io.mul_vec(v.ang) + mc.cross(v.lin),
            lin: v.lin.scale(self.mass) - mc.cross(v.ang),
        }
    }
    /// The same inertia seen from the frame `x_a_from_b` maps into (this inertia given in frame b).
    pub fn transformed(&self, x_a_from_b: &Transform<T>) -> Self {
        let r = x_a_from_b.rot;
        Self {
            mass: self.mass,
            com: x_a_from_b.point(self.com),
            inertia_com: r * self.inertia_com * r.transpose(),
        }
    }
    /// Sum of two inertias given in the same frame.
    pub fn combined(&self, o: &Self) -> Self {
        let m = self.mass + o.mass;
        if m <= T::zero() {
            return Self {
                mass: T::zero(),
                com: Vec3::zero(),
                inertia_com: self.inertia_com + o.inertia_com,
            };
        }
        let com = (self.com.scale(self.mass) + o.com.scale(o.mass)).scale(T::one() / m);
        let shift = |i: &Self| {
            let d = i.com - com;
            i.inertia_com + (Mat3::identity() * d.norm_squared() - Mat3::outer(d, d)) * i.mass
        };
        Self {
            mass: m,
            com,
            inertia_com: shift(self) + shift(o),
        }
    }
    /// As a 6x6 spatial inertia about the frame origin.
    pub fn to_spatial(&self) -> SpatialMat<T> {
        let mcx = Mat3::skew(self.com) * self.mass;
        SpatialMat {
            a: self.inertia_origin(),
            b: mcx,
            c: Mat3::identity() * self.mass,
        }
    }
}

/// A symmetric 6x6 spatial matrix (a spatial or articulated-body inertia) in 3x3 blocks
/// `[[a, b], [b^T, c]]`, angular rows and columns first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialMat<T> {
    pub a: Mat3<T>,
    pub b: Mat3<T>,
    pub c: Mat3<T>,
}

impl<T: Scalar> SpatialMat<T> {
    pub fn zero() -> Self {
        Self {
            a: Mat3::zero(),
            b: Mat3::zero(),
            c: Mat3::zero(),
        }
    }
    /// `M m` for a motion vector, giving a force vector.
    #[inline(always)]
    pub fn mul_motion(&self, m: Motion<T>) -> Force<T> {
        Force {
            ang: self.a.mul_vec(m.ang) + self.b.mul_vec(m.lin),
            lin: self.b.tr_mul_vec(m.ang) + self.c.mul_vec(m.lin),
        }
    }
    /// `M s` for a purely angular unit motion `[s; 0]` (a revolute joint's motion subspace).
    #[inline(always)]
    pub fn mul_angular(&self, s: Vec3<T>) -> Force<T> {
        Force {
            ang: self.a.mul_vec(s),
            lin: self.b.tr_mul_vec(s),
        }
    }
    /// `M - u u^T / d` for a force vector `u` (ABA's articulated-inertia update).
    #[inline(always)]
    pub fn sub_outer_scaled(&self, u: Force<T>, inv_d: T) -> Self {
        let ua = u.ang.scale(inv_d);
        let ul = u.lin.scale(inv_d);
        Self {
            a: self.a - Mat3::outer(ua, u.ang),
            b: self.b - Mat3::outer(ua, u.lin),
            c: self.c - Mat3::outer(ul, u.lin),
        }
    }
    /// The same inertia expressed in the parent frame: `F M F^T`, with `F` the force transform of
    /// `x_parent_from_body` (`F = [[R, P R], [0, R]]`, `P = skew(pos)`).
    #[inline(always)]
    pub fn to_parent(&self, x: &Transform<T>) -> Self {
        let r = x.rot;
        let rt = r.transpose();
        let a = r * self.a * rt;
        let b = r * self.b * rt;
        let c = r * self.c * rt;
        let p = Mat3::skew(x.pos);
        let pc = p * c;
        let bp = b * p;
        // [[a + P b^T - b P - P c P, b + P c], [., c]]
        Self {
            a: a + p * b.transpose() - bp - pc * p,
            b: b + pc,
            c,
        }
    }
    #[inline(always)]
    pub fn add_assign(&mut self, o: &Self) {
        self.a = self.a + o.a;
        self.b = self.b + o.b;
        self.c = self.c + o.c;
    }
    /// Dense 6x6 copy, `[angular; linear]` order.
    pub fn to_dense(&self) -> [[T; 6]; 6] {
        let mut d = [[T::zero(); 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                d[i][j] = self.a.m[i][j];
                d[i][j + 3] = self.b.m[i][j];
                d[i + 3][j] = self.b.m[j][i];
                d[i + 3][j + 3] = self.c.m[i][j];
            }
        }
        d
    }
    /// Solves `M x = f` for this symmetric positive-definite matrix (Cholesky); `None` if it is not
    /// positive definite.
    pub fn solve(&self, f: Force<T>) -> Option<Motion<T>> {
        let mut l = self.to_dense();
        let n = 6;
        for j in 0..n {
            let mut d = l[j][j];
            for k in 0..j {
                d -= l[j][k] * l[j][k];
            }
            if d.is_nan() || d <= T::zero() {
                return None;
            }
            let d = d.sqrt();
            l[j][j] = d;
            for i in (j + 1)..n {
                let mut s = l[i][j];
                for k in 0..j {
                    s -= l[i][k] * l[j][k];
                }
                l[i][j] = s / d;
            }
        }
        let b = [f.ang.x, f.ang.y, f.ang.z, f.lin.x, f.lin.y, f.lin.z];
        let mut y = [T::zero(); 6];
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        let mut x = [T::zero(); 6];
        for i in (0..n).rev() {
            let mut s = y[i];
            for k in (i + 1)..n {
                s -= l[k][i] * x[k];
            }
            x[i] = s / l[i][i];
        }
        Some(Motion {
            ang: Vec3::new(x[0], x[1], x[2]),
            lin: Vec3::new(x[3], x[4], x[5]),
        })
    }
}
