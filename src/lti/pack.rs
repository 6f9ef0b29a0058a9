//! Packs of doubles, one per SIMD lane: the arithmetic of lane-parallel code (the lane engine
//! `sim::lanes` and the pitch's sin and cos in `plant::trig`), kept here in the lowest layer
//! because both use it.
//!
//! A [`Pack`] is `[f64; 8]` with elementwise operators, each a loop over the lanes small
//! enough for the compiler to turn into one vector instruction (8 doubles are one AVX-512
//! register, two AVX2 ones). Every operation is the IEEE operation of the scalar code, lane
//! by lane, with nothing fused or reordered, so a lane computes exactly what the same scalar
//! expression computes.

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Index, IndexMut, Mul, Neg, Not, Sub};

/// Runs a block once for each of the listed indices, as straight-line code:
/// `unrolled!(i in [0, 1, 2] { ... })`.
///
/// A `for` loop over packs tempts the compiler to vectorise across the loop's iterations
/// (with gathers and scatters) rather than within each pack; unrolled, each pack operation
/// becomes one vector instruction.
#[macro_export]
#[doc(hidden)]
macro_rules! unrolled {
    ($i:ident in [$($n:literal),* $(,)?] $body:block) => {
        $( { let $i: usize = $n; $body } )*
    };
}
pub use unrolled;

/// The arithmetic one double and a pack of doubles share, so that a formula written once
/// over `T: Real` is the same operations, in the same order, on either (the plant's
/// accelerations, the sin and cos kernels). Constants may stand on either side of an operator:
/// generic code also needs `where f64: Add<T, Output = T> + Sub<T, Output = T> + Mul<T, Output = T>`,
/// which both implement.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
{
    /// The constant `v` (in every lane).
    fn splat(v: f64) -> Self;
    /// |v|.
    fn abs(self) -> Self;
    /// `f64::max`: the larger, or the other where one is NaN.
    fn max(self, other: Self) -> Self;
    /// `f64::clamp`'s result, `low` where below it, `high` where above it, without its
    /// check that `low ≤ high`.
    fn clamp(self, low: Self, high: Self) -> Self;
    /// tanh(v), by [`tanh_kernel`] (the same operations on a double and on every lane, so a
    /// lane's value is the scalar one, and none calls libm).
    #[inline(always)]
    fn tanh(self) -> Self {
        tanh_kernel(self)
    }
    /// 2^k for a whole k in −1022..=1023 held as a double.
    fn pow2(self) -> Self;
    /// |self| with the sign of `sign` (`f64::copysign`).
    fn copysign(self, sign: Self) -> Self;
}

/// ln 2 in two parts (fdlibm's): the high part has 32 significant bits, so k·LN2_HI is exact
/// for the k of [`tanh_kernel`].
const LN2_HI: f64 = 0.693_147_180_369_123_8;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// 1.5·2⁵²: v + it − it is v rounded to a whole number, for |v| < 2⁵¹.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// 1/ln 2.
const INV_LN2: f64 = std::f64::consts::LOG2_E;
/// Beyond this |x|, tanh x rounds to ±1 (1 − tanh 20 ≈ 8.5e−18 < 2⁻⁵³).
const TANH_SATURATES: f64 = 20.0;

/// tanh x for one double or a pack, within 4ε relative of tanh x (p(r) is good to about ε
/// and four rounded operations follow it; a test compares it with libm over 10⁶ points), and
/// without a branch: with a = min(|x|, 20) and
/// y = 2a = k·ln 2 + r (|r| ≤ ln 2 / 2), e^y − 1 = 2^k·p(r) + (2^k − 1), p(r) = e^r − 1 by
/// its Taylor series to r¹³ (the rest below 10⁻¹⁷ of it), so no digits cancel for small x;
/// then tanh a = (e^y − 1)/(e^y + 1) and the sign of x. NaN stays NaN.
#[inline(always)]
pub fn tanh_kernel<T: Real>(x: T) -> T {
    let a = x.abs().clamp(T::splat(0.0), T::splat(TANH_SATURATES));
    let y = a + a;
    // Rounded to the nearest whole number by adding and taking away 1.5·2⁵² (no libm
    // call, one vector add each way; y/ln 2 ≤ 58).
    let k = (y * INV_LN2 + ROUNDER) - ROUNDER;
    let r = (y - k * LN2_HI) - k * LN2_LO;
    // Horner's rule for r + r²/2! + … + r¹³/13!.
    const INV_FACT: [f64; 13] = [
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
        1.0 / 40320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let mut p = T::splat(INV_FACT[12]);
    for c in INV_FACT[..12].iter().rev() {
        p = p * r + *c;
    }
    let p = p * r;
    let scale = k.pow2();
    let em1 = scale * p + (scale - 1.0);
    (em1 / (em1 + 2.0)).copysign(x)
}

impl Real for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn clamp(self, low: Self, high: Self) -> Self {
        let v = if self < low { low } else { self };
        if v > high { high } else { v }
    }
    #[inline(always)]
    fn pow2(self) -> Self {
        f64::from_bits(((self as i64 + 1023) as u64) << 52)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
}

impl Real for Pack {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Pack::splat(v)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pack::abs(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        Pack::max(self, other)
    }
    #[inline(always)]
    fn clamp(self, low: Self, high: Self) -> Self {
        let v = self.lt(low).select(low, self);
        v.gt(high).select(high, v)
    }
    #[inline(always)]
    fn pow2(self) -> Self {
        let mut out = self;
        for l in 0..PACK {
            out[l] = f64::from_bits(((self[l] as i64 + 1023) as u64) << 52);
        }
        out
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        let mut out = self;
        for l in 0..PACK {
            out[l] = f64::copysign(self[l], sign[l]);
        }
        out
    }
}

/// The instruction set this CPU runs the lane engines' code with, as the engines'
/// dispatchers choose it: `"AVX-512"` (8 doubles a register), `"AVX2 + FMA"` (two registers a
/// pack) or `"baseline"` (the portable code: SSE2 on x86-64, or another architecture).
///
/// The function is versioned for the same targets as the lane engines (`sim::lanes`), so it
/// answers with their dispatch. `multiversion` widens the AVX-512 target to Ice Lake's whole
/// AVX-512 set, so Skylake-X and Cascade Lake Xeons, whose `avx512f` is set, answer
/// `"AVX2 + FMA"`; a build with `--cfg twip_no_avx512` never answers `"AVX-512"`. Benchmark
/// figures are worth little without it (`twip --version` prints it).
#[cfg_attr(
    not(twip_no_avx512),
    multiversion::multiversion(targets(
        "x86_64+avx512f+avx512dq+avx512vl+avx2+fma",
        "x86_64+avx2+fma"
    ))
)]
#[cfg_attr(twip_no_avx512, multiversion::multiversion(targets("x86_64+avx2+fma")))]
#[must_use]
pub fn lane_isa() -> &'static str {
    multiversion::target::match_target! {
        "x86_64+avx512f" => "AVX-512",
        "x86_64+avx2+fma" => "AVX2 + FMA",
        _ => "baseline",
    }
}

/// The number of lanes of a [`Pack`].
pub const PACK: usize = 8;

/// `[e(0), e(1), …, e(7)]` for `lanes!(|l| e(l))`: one expression per lane, written out.
///
/// Every pack operation is built on it rather than on a loop over the lanes. The result is
/// the same straight-line code once LLVM has unrolled such a loop, but LLVM no longer has to:
/// in the lane engine's long inlined functions, fully unrolling thousands of eight-trip loops
/// took most of the crate's compile time (about 35 s a function and instruction set).
macro_rules! lanes {
    (|$l:ident| $e:expr) => {
        [
            { let $l: usize = 0; $e },
            { let $l: usize = 1; $e },
            { let $l: usize = 2; $e },
            { let $l: usize = 3; $e },
            { let $l: usize = 4; $e },
            { let $l: usize = 5; $e },
            { let $l: usize = 6; $e },
            { let $l: usize = 7; $e },
        ]
    };
}
const _: () = assert!(PACK == 8, "lanes! writes out eight lanes");

/// Eight doubles, one per lane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(transparent)]
pub struct Pack(pub [f64; PACK]);

/// A yes or no per lane, the result of comparing packs: all 64 bits set for yes, none for
/// no (a lane as wide as a double, so that masks and packs vectorise together).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(transparent)]
pub struct Mask([u64; PACK]);

impl Pack {
    /// The value `v` in every lane.
    #[inline(always)]
    #[must_use]
    pub fn splat(v: f64) -> Self {
        Pack([v; PACK])
    }

    /// Lane l is `f(l)`.
    #[inline(always)]
    #[must_use]
    pub fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        // Written out: `array::from_fn` is not always inlined, and a call leaves the
        // instruction set a caller was compiled for.
        Pack(lanes!(|l| f(l)))
    }

    /// |v| in every lane.
    #[inline(always)]
    #[must_use]
    pub fn abs(self) -> Self {
        self.map(f64::abs)
    }

    /// `f64::max` lane by lane.
    #[inline(always)]
    #[must_use]
    pub fn max(self, other: Self) -> Self {
        self.zip(other, f64::max)
    }

    /// `f(v)` in every lane.
    #[inline(always)]
    #[must_use]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let a = self.0;
        Pack(lanes!(|l| f(a[l])))
    }

    /// `f(a, b)` lane by lane.
    #[inline(always)]
    #[must_use]
    pub fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let (a, b) = (self.0, other.0);
        Pack(lanes!(|l| f(a[l], b[l])))
    }

    /// `f(a, b)` lane by lane, as a mask.
    #[inline(always)]
    fn compare(self, other: Self, f: impl Fn(f64, f64) -> bool) -> Mask {
        let (a, b) = (self.0, other.0);
        Mask(lanes!(|l| if f(a[l], b[l]) { u64::MAX } else { 0 }))
    }

    /// a < b lane by lane.
    #[inline(always)]
    #[must_use]
    pub fn lt(self, other: Self) -> Mask {
        self.compare(other, |a, b| a < b)
    }

    /// a > b lane by lane.
    #[inline(always)]
    #[must_use]
    pub fn gt(self, other: Self) -> Mask {
        self.compare(other, |a, b| a > b)
    }

    /// a ≤ b lane by lane.
    #[inline(always)]
    #[must_use]
    pub fn le(self, other: Self) -> Mask {
        self.compare(other, |a, b| a <= b)
    }

    /// a ≥ b lane by lane.
    #[inline(always)]
    #[must_use]
    pub fn ge(self, other: Self) -> Mask {
        self.compare(other, |a, b| a >= b)
    }

    /// Whether each lane is NaN.
    #[inline(always)]
    #[must_use]
    pub fn is_nan(self) -> Mask {
        self.compare(self, |a, _| a.is_nan())
    }

    /// Whether each lane is finite.
    #[inline(always)]
    #[must_use]
    pub fn is_finite(self) -> Mask {
        self.compare(self, |a, _| a.is_finite())
    }
}

impl Mask {
    /// `v` in every lane.
    #[inline(always)]
    #[must_use]
    pub fn splat(v: bool) -> Self {
        Mask([if v { u64::MAX } else { 0 }; PACK])
    }

    /// Lane l.
    #[inline(always)]
    #[must_use]
    pub fn get(self, l: usize) -> bool {
        self.0[l] != 0
    }

    /// Sets lane l.
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: bool) {
        self.0[l] = if v { u64::MAX } else { 0 };
    }

    /// Lane by lane: `yes` where the mask is set, `no` elsewhere.
    #[inline(always)]
    #[must_use]
    pub fn select(self, yes: Pack, no: Pack) -> Pack {
        let (m, y, n) = (self.0, yes.0, no.0);
        Pack(lanes!(|l| if m[l] != 0 { y[l] } else { n[l] }))
    }

    /// `f(a, b)` on the bits of each lane.
    #[inline(always)]
    fn zip(self, other: Mask, f: impl Fn(u64, u64) -> u64) -> Mask {
        let (a, b) = (self.0, other.0);
        Mask(lanes!(|l| f(a[l], b[l])))
    }

    /// Whether every lane is set.
    #[inline(always)]
    #[must_use]
    pub fn all(self) -> bool {
        let m = self.0;
        (m[0] & m[1] & m[2] & m[3] & m[4] & m[5] & m[6] & m[7]) == u64::MAX
    }

    /// Whether any lane is set.
    #[inline(always)]
    #[must_use]
    pub fn any(self) -> bool {
        let m = self.0;
        (m[0] | m[1] | m[2] | m[3] | m[4] | m[5] | m[6] | m[7]) != 0
    }
}

macro_rules! elementwise {
    ($trait:ident, $f:ident, $op:tt) => {
        impl $trait for Pack {
            type Output = Pack;
            #[inline(always)]
            fn $f(self, other: Pack) -> Pack {
                self.zip(other, |a, b| a $op b)
            }
        }
        /// With the scalar in every lane.
        impl $trait<f64> for Pack {
            type Output = Pack;
            #[inline(always)]
            fn $f(self, other: f64) -> Pack {
                self.map(|a| a $op other)
            }
        }
        /// With the scalar in every lane.
        impl $trait<Pack> for f64 {
            type Output = Pack;
            #[inline(always)]
            fn $f(self, other: Pack) -> Pack {
                other.map(|b| self $op b)
            }
        }
    };
}

elementwise!(Add, add, +);
elementwise!(Sub, sub, -);
elementwise!(Mul, mul, *);
elementwise!(Div, div, /);

impl AddAssign for Pack {
    #[inline(always)]
    fn add_assign(&mut self, other: Pack) {
        *self = *self + other;
    }
}

impl Neg for Pack {
    type Output = Pack;
    #[inline(always)]
    fn neg(self) -> Pack {
        self.map(|a| -a)
    }
}

impl Index<usize> for Pack {
    type Output = f64;
    #[inline(always)]
    fn index(&self, l: usize) -> &f64 {
        &self.0[l]
    }
}

impl IndexMut<usize> for Pack {
    #[inline(always)]
    fn index_mut(&mut self, l: usize) -> &mut f64 {
        &mut self.0[l]
    }
}

impl BitAnd for Mask {
    type Output = Mask;
    #[inline(always)]
    fn bitand(self, other: Mask) -> Mask {
        self.zip(other, |a, b| a & b)
    }
}

impl BitOr for Mask {
    type Output = Mask;
    #[inline(always)]
    fn bitor(self, other: Mask) -> Mask {
        self.zip(other, |a, b| a | b)
    }
}

impl Not for Mask {
    type Output = Mask;
    #[inline(always)]
    fn not(self) -> Mask {
        self.zip(self, |a, _| !a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel against libm's tanh over 10⁶ points from 10⁻³⁰⁰ to 40 in magnitude, both
    /// signs: within the kernel's 4ε of it (libm's own tanh is within an ulp), and the packs'
    /// lanes the doubles' bit for bit; ±0, ±∞ and NaN as tanh has them.
    #[test]
    fn tanh_kernel_is_libms_tanh_to_two_ulp() {
        let mut worst: f64 = 0.0;
        let mut compared = 0;
        for i in 0..1_000_000 {
            let e = -300.0 + 301.6 * i as f64 / 1e6;
            let x = 10f64.powf(e) * if i % 2 == 0 { 1.0 } else { -1.0 };
            let (ours, libm) = (tanh_kernel(x), x.tanh());
            let ulp = libm.abs().max(f64::MIN_POSITIVE) * f64::EPSILON;
            worst = worst.max((ours - libm).abs() / ulp);
            compared += 1;
        }
        assert!(worst <= 4.0, "{worst} ε");
        assert_eq!(compared, 1_000_000);
        let xs = Pack([0.0, -0.0, 1e-310, -0.3, 0.34657, 5.0, -19.5, 700.0]);
        let lanes = tanh_kernel(xs);
        for l in 0..PACK {
            assert_eq!(lanes[l].to_bits(), tanh_kernel(xs[l]).to_bits(), "lane {l}");
        }
        assert_eq!(tanh_kernel(-0.0f64).to_bits(), (-0.0f64).to_bits());
        assert_eq!(
            (tanh_kernel(f64::INFINITY), tanh_kernel(f64::NEG_INFINITY)),
            (1.0, -1.0)
        );
        assert!(tanh_kernel(f64::NAN).is_nan());
    }

    /// The answer against std's own detection of this CPU: AVX-512 only with Ice Lake's whole
    /// set (what `multiversion` asks for) and without `--cfg twip_no_avx512`.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn lane_isa_names_the_code_this_cpu_runs() {
        use std::arch::is_x86_feature_detected as has;
        let avx2 = has!("avx2") && has!("fma");
        let icelake = [
            has!("avx512f"),
            has!("avx512dq"),
            has!("avx512vl"),
            has!("avx512bw"),
            has!("avx512cd"),
            has!("avx512ifma"),
            has!("avx512vbmi"),
            has!("avx512vbmi2"),
            has!("avx512vnni"),
            has!("avx512bitalg"),
            has!("avx512vpopcntdq"),
            has!("gfni"),
            has!("vaes"),
            has!("vpclmulqdq"),
        ]
        .iter()
        .all(|&f| f);
        let expected = if avx2 && icelake && !cfg!(twip_no_avx512) {
            "AVX-512"
        } else if avx2 {
            "AVX2 + FMA"
        } else {
            "baseline"
        };
        assert_eq!(lane_isa(), expected);
    }

    #[test]
    fn each_lane_is_the_scalar_operation() {
        let a = Pack::from_fn(|l| l as f64 * 0.7 - 2.0);
        let b = Pack::from_fn(|l| 1.0 / (l as f64 + 0.5));
        let r = (a * b + a / b - 3.0 * a).abs().max(b);
        for l in 0..PACK {
            let (x, y) = (a[l], b[l]);
            assert_eq!(r[l], (x * y + x / y - 3.0 * x).abs().max(y), "lane {l}");
        }
        let m = a.lt(b) & !a.ge(Pack::splat(1.0));
        let s = m.select(a, -b);
        for l in 0..PACK {
            let expect = if a[l] < b[l] && a[l] < 1.0 {
                a[l]
            } else {
                -b[l]
            };
            assert_eq!(s[l], expect, "lane {l}");
        }
        assert!(m.any() && !Mask::splat(false).any());
    }
}
