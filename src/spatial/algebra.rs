//! Spatial algebra: rigid transforms, motion and force vectors, rigid-body and articulated
//! inertias ([angular; linear] order).

use std::ops::{Add, AddAssign, Sub, SubAssign};

use crate::spatial::{Lane, Mat3, Mat3Ext, Real, Vec3, Vec3Ext};

/// A rigid transform `x_a_from_b`: `p_a = rot * p_b + pos`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform<T: Lane> {
    pub rot: Mat3<T>,
    pub pos: Vec3<T>,
}

impl<T: Lane> Default for Transform<T> {
    fn default() -> Self {
        Self::identity()
    }
}

impl<T: Lane> Transform<T> {
    #[inline(always)]
    pub fn identity() -> Self {
        Self {
            rot: Mat3::identity(),
            pos: Vec3::zeros(),
        }
    }
    #[inline(always)]
    pub fn new(rot: Mat3<T>, pos: Vec3<T>) -> Self {
        Self { rot, pos }
    }
    pub fn cast<U: Real>(self) -> Transform<U>
    where
        T: Real,
    {
        Transform {
            rot: self.rot.cast_to(),
            pos: self.pos.cast_to(),
        }
    }
    /// `x_a_from_c = x_a_from_b * x_b_from_c`.
    #[inline(always)]
    pub fn compose(&self, b_from_c: &Self) -> Self {
        Self {
            rot: self.rot.mul_mat(&b_from_c.rot),
            pos: self.rot.mul_vec(b_from_c.pos) + self.pos,
        }
    }
    #[inline(always)]
    pub fn inverse(&self) -> Self {
        let rt = self.rot.transposed();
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
            lin: self.rot.mul_vec(m.lin) + self.pos.vcross(&ang),
        }
    }
    /// Motion vector from frame a to frame b: `omega_b = R^T omega_a`, `v_b = R^T (v_a - p x omega_a)`.
    #[inline(always)]
    pub fn motion_to_child(&self, m: Motion<T>) -> Motion<T> {
        Motion {
            ang: self.rot.tr_mul_vec(m.ang),
            lin: self.rot.tr_mul_vec(m.lin - self.pos.vcross(&m.ang)),
        }
    }
    /// Force vector from frame b to frame a: `f_a = R f_b`, `n_a = R n_b + p x f_a`.
    #[inline(always)]
    pub fn force_to_parent(&self, f: Force<T>) -> Force<T> {
        let lin = self.rot.mul_vec(f.lin);
        Force {
            ang: self.rot.mul_vec(f.ang) + self.pos.vcross(&lin),
            lin,
        }
    }
    /// Force vector from frame a to frame b: `f_b = R^T f_a`, `n_b = R^T (n_a - p x f_a)`.
    #[inline(always)]
    pub fn force_to_child(&self, f: Force<T>) -> Force<T> {
        Force {
            ang: self.rot.tr_mul_vec(f.ang - self.pos.vcross(&f.lin)),
            lin: self.rot.tr_mul_vec(f.lin),
        }
    }
}

/// A spatial motion vector `[omega; v]` (velocity or acceleration).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion<T: Lane> {
    pub ang: Vec3<T>,
    pub lin: Vec3<T>,
}

/// A spatial force vector `[n; f]` (moment about the frame origin, force).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force<T: Lane> {
    pub ang: Vec3<T>,
    pub lin: Vec3<T>,
}

impl<T: Lane> Motion<T> {
    #[inline(always)]
    pub fn zero() -> Self {
        Self {
            ang: Vec3::zeros(),
            lin: Vec3::zeros(),
        }
    }
    #[inline(always)]
    pub fn new(ang: Vec3<T>, lin: Vec3<T>) -> Self {
        Self { ang, lin }
    }
    /// Motion cross product `self x_m m = [w x m_w; w x m_v + v x m_w]`.
    #[inline(always)]
    pub fn cross_motion(&self, m: Motion<T>) -> Motion<T> {
        Motion {
            ang: self.ang.vcross(&m.ang),
            lin: self.ang.vcross(&m.lin) + self.lin.vcross(&m.ang),
        }
    }
    /// Force cross product `self x_f f = [w x n + v x f; w x f]`.
    #[inline(always)]
    pub fn cross_force(&self, f: Force<T>) -> Force<T> {
        Force {
            ang: self.ang.vcross(&f.ang) + self.lin.vcross(&f.lin),
            lin: self.ang.vcross(&f.lin),
        }
    }
    #[inline(always)]
    pub fn dot(&self, f: Force<T>) -> T {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }
    #[inline(always)]
    pub fn scale(&self, s: T) -> Self {
        Self {
            ang: (self.ang * s),
            lin: (self.lin * s),
        }
    }
}

impl<T: Lane> Add for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}
impl<T: Lane> Sub for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            ang: self.ang - o.ang,
            lin: self.lin - o.lin,
        }
    }
}

impl<T: Lane> Force<T> {
    #[inline(always)]
    pub fn zero() -> Self {
        Self {
            ang: Vec3::zeros(),
            lin: Vec3::zeros(),
        }
    }
    /// The force `f` applied at the point `p` (both in this frame), as a spatial force about the origin.
    #[inline(always)]
    pub fn at_point(f: Vec3<T>, p: Vec3<T>) -> Self {
        Self {
            ang: p.vcross(&f),
            lin: f,
        }
    }
    #[inline(always)]
    pub fn scale(&self, s: T) -> Self {
        Self {
            ang: (self.ang * s),
            lin: (self.lin * s),
        }
    }
}

impl<T: Lane> Add for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}
impl<T: Lane> Sub for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            ang: self.ang - o.ang,
            lin: self.lin - o.lin,
        }
    }
}
impl<T: Lane> AddAssign for Force<T> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Lane> SubAssign for Force<T> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

/// Rigid-body inertia: mass, centre of mass `com` and rotational inertia `inertia_com` about the COM,
/// both in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidInertia<T: Lane> {
    pub mass: T,
    pub com: Vec3<T>,
    pub inertia_com: Mat3<T>,
}

impl<T: Lane> RigidInertia<T> {
    #[inline(always)]
    pub fn zero() -> Self {
        Self {
            mass: T::zero(),
            com: Vec3::zeros(),
            inertia_com: Mat3::zeros(),
        }
    }
    pub fn cast<U: Real>(self) -> RigidInertia<U>
    where
        T: Real,
    {
        RigidInertia {
            mass: U::of(self.mass.as_f64()),
            com: self.com.cast_to(),
            inertia_com: self.inertia_com.cast_to(),
        }
    }
    /// Rotational inertia about the frame origin: `I_o = I_c + m (|c|^2 1 - c c^T)` (parallel axes).
    pub fn inertia_origin(&self) -> Mat3<T>
    where
        T: Real,
    {
        let c = self.com;
        self.inertia_com + (Mat3::identity() * c.norm_squared() - Mat3::outer(c, c)) * self.mass
    }
    /// Momentum `I v = [I_o w + m c x v; m (v - c x w)]`.
    #[inline(always)]
    pub fn mul_motion(&self, io: &Mat3<T>, v: Motion<T>) -> Force<T> {
        let mc = self.com * self.mass;
        Force {
            ang: io.mul_vec(v.ang) + mc.vcross(&v.lin),
            lin: (v.lin * self.mass) - mc.vcross(&v.ang),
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
    pub fn combined(&self, o: &Self) -> Self
    where
        T: Real,
    {
        let m = self.mass + o.mass;
        if m <= T::zero() {
            return Self {
                mass: T::zero(),
                com: Vec3::zeros(),
                inertia_com: self.inertia_com + o.inertia_com,
            };
        }
        let com = ((self.com * self.mass) + o.com.scale(o.mass)).scale(T::one() / m);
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
    pub fn to_spatial(&self) -> SpatialMat<T>
    where
        T: Real,
    {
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
pub struct SpatialMat<T: Lane> {
    pub a: Mat3<T>,
    pub b: Mat3<T>,
    pub c: Mat3<T>,
}

impl<T: Lane> SpatialMat<T> {
    #[inline(always)]
    pub fn zero() -> Self {
        Self {
            a: Mat3::zeros(),
            b: Mat3::zeros(),
            c: Mat3::zeros(),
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
        let ua = u.ang * inv_d;
        let ul = u.lin * inv_d;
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
        let rt = r.transposed();
        let a = r.mul_mat(&self.a).mul_mat(&rt);
        let b = r.mul_mat(&self.b).mul_mat(&rt);
        let c = r.mul_mat(&self.c).mul_mat(&rt);
        let p = Mat3::skew(x.pos);
        let pc = p.mul_mat(&c);
        let bp = b.mul_mat(&p);
        // [[a + P b^T - b P - P c P, b + P c], [., c]]
        Self {
            a: a + p.mul_mat(&b.transposed()) - bp - pc.mul_mat(&p),
            b: b + pc,
            c,
        }
    }
    #[inline(always)]
    pub fn add_assign(&mut self, o: &Self) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
    /// Dense 6x6 copy, `[angular; linear]` order.
    #[inline(always)]
    pub fn to_dense(&self) -> [[T; 6]; 6] {
        let mut d = [[T::zero(); 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                d[i][j] = self.a[(i, j)];
                d[i][j + 3] = self.b[(i, j)];
                d[i + 3][j] = self.b[(j, i)];
                d[i + 3][j + 3] = self.c[(i, j)];
            }
        }
        d
    }
    /// Solves `M x = f` for this symmetric positive-definite matrix (Cholesky); `None` if it is not
    /// positive definite.
    pub fn solve(&self, f: Force<T>) -> Option<Motion<T>>
    where
        T: Real,
    {
        let (x, positive_definite) = self.solve_lanes(f);
        positive_definite.then_some(x)
    }
    /// [`SpatialMat::solve`] lane by lane: the solution, and per lane whether the matrix is
    /// positive definite (where it is not, the solution is not finite or not meaningful).
    #[inline(always)]
    pub fn solve_lanes(&self, f: Force<T>) -> (Motion<T>, T::Mask) {
        let mut l = self.to_dense();
        let n = 6;
        let mut positive_definite = T::mask(true);
        for j in 0..n {
            let mut d = l[j][j];
            for k in 0..j {
                d -= l[j][k] * l[j][k];
            }
            positive_definite = positive_definite & d.vgt(T::zero());
            let d = d.vsqrt();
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
        let x = Motion {
            ang: Vec3::new(x[0], x[1], x[2]),
            lin: Vec3::new(x[3], x[4], x[5]),
        };
        (x, positive_definite)
    }
}
