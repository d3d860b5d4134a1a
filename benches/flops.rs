//! What a physics step costs in arithmetic, and what one core can do: the operands of
//! `benches/physics.rs`'s "fraction of peak" line.
//!
//! [`Counted`] is a one-lane scalar that counts its arithmetic: the stage chain stepped over it
//! counts the floating-point operations of one step (add, subtract, multiply, divide, square
//! root; comparisons, selects, min/max and sin/cos apart), independently of how the lanes are
//! compiled. [`fma_peak`] times independent chains of fused multiply-adds in the widest vector
//! registers the processor has: the f32 FMA peak of one core, 2 flops per lane per FMA.

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use hyq_gpu::backend::LaneWidth;
use hyq_gpu::spatial::Lane;

static FLOPS: AtomicU64 = AtomicU64::new(0);
static OTHER: AtomicU64 = AtomicU64::new(0);
static SIN_COS: AtomicU64 = AtomicU64::new(0);

fn flop() {
    FLOPS.fetch_add(1, Ordering::Relaxed);
}
fn other() {
    OTHER.fetch_add(1, Ordering::Relaxed);
}

/// Operation counts since the last call: (flops, other operations, sin/cos pairs).
pub fn take_counts() -> (u64, u64, u64) {
    (
        FLOPS.swap(0, Ordering::Relaxed),
        OTHER.swap(0, Ordering::Relaxed),
        SIN_COS.swap(0, Ordering::Relaxed),
    )
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counted(pub f32);

macro_rules! binary {
    ($tr:ident, $f:ident, $as:ident, $af:ident, $op:tt) => {
        impl $tr for Counted {
            type Output = Self;
            fn $f(self, o: Self) -> Self {
                flop();
                Counted(self.0 $op o.0)
            }
        }
        impl $as for Counted {
            fn $af(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}
binary!(Add, add, AddAssign, add_assign, +);
binary!(Sub, sub, SubAssign, sub_assign, -);
binary!(Mul, mul, MulAssign, mul_assign, *);
binary!(Div, div, DivAssign, div_assign, /);

impl Neg for Counted {
    type Output = Self;
    fn neg(self) -> Self {
        Counted(-self.0)
    }
}
impl num_traits::Zero for Counted {
    fn zero() -> Self {
        Counted(0.0)
    }
    fn is_zero(&self) -> bool {
        self.0 == 0.0
    }
}
impl num_traits::One for Counted {
    fn one() -> Self {
        Counted(1.0)
    }
}

impl Lane for Counted {
    type Elem = f32;
    type Mask = bool;
    const LANES: usize = 1;
    fn splat(x: f32) -> Self {
        Counted(x)
    }
    fn of(x: f64) -> Self {
        Counted(x as f32)
    }
    fn vsqrt(self) -> Self {
        flop();
        Counted(self.0.sqrt())
    }
    fn vabs(self) -> Self {
        other();
        Counted(self.0.abs())
    }
    fn vmax(self, o: Self) -> Self {
        other();
        Counted(self.0.max(o.0))
    }
    fn vmin(self, o: Self) -> Self {
        other();
        Counted(self.0.min(o.0))
    }
    fn vsin_cos(self) -> (Self, Self) {
        SIN_COS.fetch_add(1, Ordering::Relaxed);
        let (s, c) = self.0.sin_cos();
        (Counted(s), Counted(c))
    }
    fn vlt(self, o: Self) -> bool {
        other();
        self.0 < o.0
    }
    fn vgt(self, o: Self) -> bool {
        other();
        self.0 > o.0
    }
    fn vle(self, o: Self) -> bool {
        other();
        self.0 <= o.0
    }
    fn visfinite(self) -> bool {
        self.0.is_finite()
    }
    fn select(m: bool, a: Self, b: Self) -> Self {
        other();
        if m { a } else { b }
    }
    fn any(m: bool) -> bool {
        m
    }
    fn all(m: bool) -> bool {
        m
    }
    fn mask(b: bool) -> bool {
        b
    }
    fn lane(self, _: usize) -> f32 {
        self.0
    }
    fn set_lane(&mut self, _: usize, x: f32) {
        self.0 = x;
    }
    fn mask_lane(m: bool, _: usize) -> bool {
        m
    }
    fn set_mask_lane(m: &mut bool, _: usize, b: bool) {
        *m = b;
    }
}

const CHAINS: usize = 12;

/// The chains in scalar f32 (a processor without AVX2).
fn chains_scalar(iterations: usize) -> f32 {
    let mut acc = [1.0f32; CHAINS];
    for _ in 0..iterations {
        for a in acc.iter_mut() {
            *a = a.mul_add(0.999_999, 1e-7);
        }
    }
    acc.iter().sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma,avx512f")]
fn chains_avx512(iterations: usize) -> f32 {
    use std::arch::x86_64::*;
    let mut acc = [_mm512_set1_ps(1.0); CHAINS];
    let b = _mm512_set1_ps(std::hint::black_box(0.999_999));
    let c = _mm512_set1_ps(1e-7);
    for _ in 0..iterations {
        for a in acc.iter_mut() {
            *a = _mm512_fmadd_ps(*a, b, c);
        }
    }
    acc.iter().map(|&a| _mm512_reduce_add_ps(a)).sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma")]
fn chains_avx2(iterations: usize) -> f32 {
    use std::arch::x86_64::*;
    let mut acc = [_mm256_set1_ps(1.0); CHAINS];
    let b = _mm256_set1_ps(std::hint::black_box(0.999_999));
    let c = _mm256_set1_ps(1e-7);
    for _ in 0..iterations {
        for a in acc.iter_mut() {
            *a = _mm256_fmadd_ps(*a, b, c);
        }
    }
    let mut out = [0.0f32; 8];
    for a in acc {
        let mut v = [0.0f32; 8];
        // SAFETY: `v` holds 8 f32.
        unsafe { _mm256_storeu_ps(v.as_mut_ptr(), a) };
        for (o, x) in out.iter_mut().zip(v) {
            *o += x;
        }
    }
    out.iter().sum()
}

/// One core's f32 FMA peak in flop/s: `CHAINS` independent FMA chains in the widest registers
/// (12 chains cover the FMA latency of 4 cycles on 2 ports), the best of 5 timed runs.
pub fn fma_peak() -> (f64, &'static str) {
    // Opaque to the optimiser, so that the chains are run, not folded.
    let iterations = std::hint::black_box(20_000_000);
    let (lanes, what): (usize, &'static str) = match LaneWidth::detect() {
        LaneWidth::Sixteen => (16, "AVX-512 FMA, 16 lanes"),
        LaneWidth::Eight => (8, "AVX2 FMA, 8 lanes"),
        _ => (1, "scalar f32 mul_add"),
    };
    let best = (0..5)
        .map(|_| {
            let t = Instant::now();
            #[cfg(target_arch = "x86_64")]
            let r = match lanes {
                // SAFETY: detect() found the instructions.
                16 => unsafe { chains_avx512(iterations) },
                8 => unsafe { chains_avx2(iterations) },
                _ => chains_scalar(iterations),
            };
            #[cfg(not(target_arch = "x86_64"))]
            let r = chains_scalar(iterations);
            std::hint::black_box(r);
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    let flops = (iterations * CHAINS * lanes * 2) as f64;
    (flops / best, what)
}
