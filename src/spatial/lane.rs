//! Lanes: the scalar the dynamics stages are written over. A lane type is either one number (`f32`,
//! `f64`: one rollout) or a short vector of `f32` ([`F32x4`], [`F32x8`], [`F32x16`]: one rollout
//! per lane, stepped together in SIMD registers).
//!
//! Lane operations are named with a `v` prefix (`vmax`, `vlt`, ...) so that they never collide
//! with `RealField`'s methods in code over [`Real`]. Comparisons give masks, and a branch that
//! may go different ways in different lanes is written as [`Lane::select`] of both arms; on one
//! number a select is the `if` it replaces, so the scalar results are unchanged.
//!
//! Each vector operation is the scalar operation lane by lane (`f32::max`, `f32::sqrt`,
//! `f32::sin_cos`, IEEE `+ - * /`, no fused multiply-adds), so a rollout in lane `i` gives the
//! same bits as the same rollout stepped alone in `f32`. The arrays are written so that LLVM turns
//! each operation into one SIMD instruction inside a function compiled for the processor's vector
//! width (see `crate::backend::lanes`).

use std::fmt::Debug;
use std::ops::SubAssign;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, DivAssign, Mul, MulAssign, Neg, Not, Sub};

use num_traits::{One, Zero};

use crate::spatial::{Mat3, Real, Transform, Vec3};

/// A scalar of the dynamics: one number, or one number per lane.
pub trait Lane:
    nalgebra::Scalar
    + Copy
    + Default
    + Send
    + Sync
    + Zero
    + One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// The number in each lane.
    type Elem: Real;
    /// One truth value per lane (`bool` for one number).
    type Mask: Copy
        + Default
        + PartialEq
        + Debug
        + Send
        + Sync
        + 'static
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// How many rollouts one value carries.
    const LANES: usize;
    /// `x` in every lane.
    fn splat(x: Self::Elem) -> Self;
    /// An `f64` constant in every lane.
    fn of(x: f64) -> Self;
    fn vsqrt(self) -> Self;
    fn vabs(self) -> Self;
    /// `f32::max` lane by lane (the other operand where one is NaN).
    fn vmax(self, o: Self) -> Self;
    fn vmin(self, o: Self) -> Self;
    fn vsin_cos(self) -> (Self, Self);
    fn vlt(self, o: Self) -> Self::Mask;
    fn vgt(self, o: Self) -> Self::Mask;
    fn vle(self, o: Self) -> Self::Mask;
    fn visfinite(self) -> Self::Mask;
    /// `if m { a } else { b }`, lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether the mask holds in some lane.
    fn any(m: Self::Mask) -> bool;
    /// Whether the mask holds in every lane.
    fn all(m: Self::Mask) -> bool;
    fn mask(b: bool) -> Self::Mask;
    fn lane(self, i: usize) -> Self::Elem;
    fn set_lane(&mut self, i: usize, x: Self::Elem);
    fn mask_lane(m: Self::Mask, i: usize) -> bool;
    fn set_mask_lane(m: &mut Self::Mask, i: usize, b: bool);
}

macro_rules! scalar_lane {
    ($t:ty) => {
        impl Lane for $t {
            type Elem = $t;
            type Mask = bool;
            const LANES: usize = 1;
            #[inline(always)]
            fn splat(x: $t) -> Self {
                x
            }
            #[inline(always)]
            fn of(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn vsqrt(self) -> Self {
                self.sqrt()
            }
            #[inline(always)]
            fn vabs(self) -> Self {
                self.abs()
            }
            #[inline(always)]
            fn vmax(self, o: Self) -> Self {
                self.max(o)
            }
            #[inline(always)]
            fn vmin(self, o: Self) -> Self {
                self.min(o)
            }
            #[inline(always)]
            fn vsin_cos(self) -> (Self, Self) {
                self.sin_cos()
            }
            #[inline(always)]
            fn vlt(self, o: Self) -> bool {
                self < o
            }
            #[inline(always)]
            fn vgt(self, o: Self) -> bool {
                self > o
            }
            #[inline(always)]
            fn vle(self, o: Self) -> bool {
                self <= o
            }
            #[inline(always)]
            fn visfinite(self) -> bool {
                self.is_finite()
            }
            #[inline(always)]
            fn select(m: bool, a: Self, b: Self) -> Self {
                if m { a } else { b }
            }
            #[inline(always)]
            fn any(m: bool) -> bool {
                m
            }
            #[inline(always)]
            fn all(m: bool) -> bool {
                m
            }
            #[inline(always)]
            fn mask(b: bool) -> bool {
                b
            }
            #[inline(always)]
            fn lane(self, _: usize) -> $t {
                self
            }
            #[inline(always)]
            fn set_lane(&mut self, _: usize, x: $t) {
                *self = x;
            }
            #[inline(always)]
            fn mask_lane(m: bool, _: usize) -> bool {
                m
            }
            #[inline(always)]
            fn set_mask_lane(m: &mut bool, _: usize, b: bool) {
                *m = b;
            }
        }
    };
}

scalar_lane!(f32);
scalar_lane!(f64);

macro_rules! vector_lane {
    ($name:ident, $mask:ident, $n:literal, $align:literal) => {
        #[doc = concat!($n, " `f32` lanes, one rollout each.")]
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[repr(C, align($align))]
        pub struct $name(pub [f32; $n]);

        #[doc = concat!("A truth value per lane of [`", stringify!($name), "`]: all bits set or none.")]
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        #[repr(C, align($align))]
        pub struct $mask(pub [u32; $n]);

        impl Default for $name {
            #[inline(always)]
            fn default() -> Self {
                Self([0.0; $n])
            }
        }

        impl $name {
            #[inline(always)]
            fn map(self, f: impl Fn(f32) -> f32) -> Self {
                let mut r = self.0;
                for x in &mut r {
                    *x = f(*x);
                }
                Self(r)
            }
            #[inline(always)]
            fn zip(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self {
                let mut r = self.0;
                for i in 0..$n {
                    r[i] = f(r[i], o.0[i]);
                }
                Self(r)
            }
            #[inline(always)]
            fn test(self, o: Self, f: impl Fn(f32, f32) -> bool) -> $mask {
                let mut m = [0u32; $n];
                for i in 0..$n {
                    m[i] = 0u32.wrapping_sub(f(self.0[i], o.0[i]) as u32);
                }
                $mask(m)
            }
        }

        impl Add for $name {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                self.zip(o, |a, b| a + b)
            }
        }
        impl Sub for $name {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                self.zip(o, |a, b| a - b)
            }
        }
        impl Mul for $name {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                self.zip(o, |a, b| a * b)
            }
        }
        impl Div for $name {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                self.zip(o, |a, b| a / b)
            }
        }
        impl Neg for $name {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                self.map(|a| -a)
            }
        }
        impl AddAssign for $name {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }
        impl SubAssign for $name {
            #[inline(always)]
            fn sub_assign(&mut self, o: Self) {
                *self = *self - o;
            }
        }
        impl MulAssign for $name {
            #[inline(always)]
            fn mul_assign(&mut self, o: Self) {
                *self = *self * o;
            }
        }
        impl DivAssign for $name {
            #[inline(always)]
            fn div_assign(&mut self, o: Self) {
                *self = *self / o;
            }
        }
        impl Zero for $name {
            #[inline(always)]
            fn zero() -> Self {
                Self([0.0; $n])
            }
            fn is_zero(&self) -> bool {
                self.0.iter().all(|x| *x == 0.0)
            }
        }
        impl One for $name {
            #[inline(always)]
            fn one() -> Self {
                Self([1.0; $n])
            }
        }
        impl BitAnd for $mask {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                let mut r = self.0;
                for i in 0..$n {
                    r[i] &= o.0[i];
                }
                Self(r)
            }
        }
        impl BitOr for $mask {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                let mut r = self.0;
                for i in 0..$n {
                    r[i] |= o.0[i];
                }
                Self(r)
            }
        }
        impl Not for $mask {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                let mut r = self.0;
                for x in &mut r {
                    *x = !*x;
                }
                Self(r)
            }
        }

        impl Lane for $name {
            type Elem = f32;
            type Mask = $mask;
            const LANES: usize = $n;
            #[inline(always)]
            fn splat(x: f32) -> Self {
                Self([x; $n])
            }
            #[inline(always)]
            fn of(x: f64) -> Self {
                Self([x as f32; $n])
            }
            #[inline(always)]
            fn vsqrt(self) -> Self {
                self.map(f32::sqrt)
            }
            #[inline(always)]
            fn vabs(self) -> Self {
                self.map(f32::abs)
            }
            #[inline(always)]
            fn vmax(self, o: Self) -> Self {
                self.zip(o, f32::max)
            }
            #[inline(always)]
            fn vmin(self, o: Self) -> Self {
                self.zip(o, f32::min)
            }
            #[inline(always)]
            fn vsin_cos(self) -> (Self, Self) {
                let (mut s, mut c) = ([0.0; $n], [0.0; $n]);
                for i in 0..$n {
                    (s[i], c[i]) = self.0[i].sin_cos();
                }
                (Self(s), Self(c))
            }
            #[inline(always)]
            fn vlt(self, o: Self) -> $mask {
                self.test(o, |a, b| a < b)
            }
            #[inline(always)]
            fn vgt(self, o: Self) -> $mask {
                self.test(o, |a, b| a > b)
            }
            #[inline(always)]
            fn vle(self, o: Self) -> $mask {
                self.test(o, |a, b| a <= b)
            }
            #[inline(always)]
            fn visfinite(self) -> $mask {
                self.test(self, |a, _| a.is_finite())
            }
            #[inline(always)]
            fn select(m: $mask, a: Self, b: Self) -> Self {
                let mut r = [0.0f32; $n];
                for i in 0..$n {
                    r[i] = f32::from_bits((a.0[i].to_bits() & m.0[i]) | (b.0[i].to_bits() & !m.0[i]));
                }
                Self(r)
            }
            #[inline(always)]
            fn any(m: $mask) -> bool {
                m.0.iter().fold(0, |a, b| a | b) != 0
            }
            #[inline(always)]
            fn all(m: $mask) -> bool {
                m.0.iter().fold(u32::MAX, |a, b| a & b) != 0
            }
            #[inline(always)]
            fn mask(b: bool) -> $mask {
                $mask([0u32.wrapping_sub(b as u32); $n])
            }
            #[inline(always)]
            fn lane(self, i: usize) -> f32 {
                self.0[i]
            }
            #[inline(always)]
            fn set_lane(&mut self, i: usize, x: f32) {
                self.0[i] = x;
            }
            #[inline(always)]
            fn mask_lane(m: $mask, i: usize) -> bool {
                m.0[i] != 0
            }
            #[inline(always)]
            fn set_mask_lane(m: &mut $mask, i: usize, b: bool) {
                m.0[i] = 0u32.wrapping_sub(b as u32);
            }
        }
    };
}

vector_lane!(F32x4, M32x4, 4, 16);
vector_lane!(F32x8, M32x8, 8, 32);
vector_lane!(F32x16, M32x16, 16, 64);

/// A model's vector in every lane.
#[inline(always)]
pub fn splat_vec<L: Lane>(v: Vec3<L::Elem>) -> Vec3<L> {
    Vec3::new(L::splat(v.x), L::splat(v.y), L::splat(v.z))
}

/// A model's matrix in every lane.
#[inline(always)]
pub fn splat_mat<L: Lane>(m: &Mat3<L::Elem>) -> Mat3<L> {
    Mat3::new(
        L::splat(m[(0, 0)]),
        L::splat(m[(0, 1)]),
        L::splat(m[(0, 2)]),
        L::splat(m[(1, 0)]),
        L::splat(m[(1, 1)]),
        L::splat(m[(1, 2)]),
        L::splat(m[(2, 0)]),
        L::splat(m[(2, 1)]),
        L::splat(m[(2, 2)]),
    )
}

/// A model's transform in every lane.
#[inline(always)]
pub fn splat_transform<L: Lane>(x: &Transform<L::Elem>) -> Transform<L> {
    Transform::new(splat_mat(&x.rot), splat_vec(x.pos))
}

/// `if m { a } else { b }` for 3-vectors, lane by lane.
#[inline(always)]
pub fn select_vec<L: Lane>(m: L::Mask, a: Vec3<L>, b: Vec3<L>) -> Vec3<L> {
    Vec3::new(
        L::select(m, a.x, b.x),
        L::select(m, a.y, b.y),
        L::select(m, a.z, b.z),
    )
}

/// Euclidean norm `sqrt(v . v)` (nalgebra's `norm`, for lanes too).
#[inline(always)]
pub fn norm<L: Lane>(v: &Vec3<L>) -> L {
    v.dot(v).vsqrt()
}

/// Lane `i` of a vector of lanes.
#[inline(always)]
pub fn vec_lane<L: Lane>(v: &Vec3<L>, i: usize) -> Vec3<L::Elem> {
    Vec3::new(v.x.lane(i), v.y.lane(i), v.z.lane(i))
}

/// Writes `x` into lane `i` of a vector of lanes.
#[inline(always)]
pub fn set_vec_lane<L: Lane>(v: &mut Vec3<L>, i: usize, x: Vec3<L::Elem>) {
    v.x.set_lane(i, x.x);
    v.y.set_lane(i, x.y);
    v.z.set_lane(i, x.z);
}

/// Lane `i` of the result is `f(i)` for `i < n`; the lanes after repeat `f(n - 1)` (one value per
/// lane, as from a different rollout or world in each).
#[inline(always)]
pub fn gather<L: Lane>(n: usize, f: impl Fn(usize) -> L::Elem) -> L {
    let mut v = L::splat(f(n - 1));
    for i in 0..n.min(L::LANES) {
        v.set_lane(i, f(i));
    }
    v
}
