//! sin and cos of the pitch angle, one value at a time ([`sincos`]) or several at once
//! ([`sincos_pack`]), both bit for bit equal to `libm::sincos` (the function the plant used
//! before).
//!
//! `libm` (a port of FreeBSD's msun, itself Sun's fdlibm) computes sin and cos with two fixed
//! polynomials on |r| ≤ π/4, after reducing x to r = x − n·π/2. For the pitch of a pendulum that
//! has not fallen, |x| < π/2, only two reductions occur: n = 0 for |x| ≲ π/4 and n = ±1 (one
//! Cody–Waite step with π/2 split in two parts) up to 3π/4. This module evaluates exactly those
//! operations, in the same order, without a call and, for [`sincos_pack`], without a branch per
//! lane, so that several pitch angles vectorise. Every other argument (|x| ≳ 3π/4, x ≈ ±π/2
//! where libm switches to a more careful reduction, non-finite x) goes to `libm::sincos`
//! itself, so no result changes anywhere: a test compares all three bit for bit.

use crate::lti::pack::{Mask, PACK, Pack, Real};

/// The coefficients of the sine kernel on [−π/4, π/4]: sin r ≈ r + r³·(S1 + r²·(S2 + …)),
/// as bit patterns (fdlibm's `__kernel_sin`).
const S: [f64; 6] = [
    f64::from_bits(0xBFC5_5555_5555_5549),
    f64::from_bits(0x3F81_1111_1110_F8A6),
    f64::from_bits(0xBF2A_01A0_19C1_61D5),
    f64::from_bits(0x3EC7_1DE3_57B1_FE7D),
    f64::from_bits(0xBE5A_E5E6_8A2B_9CEB),
    f64::from_bits(0x3DE5_D93A_5ACF_D57C),
];
/// The coefficients of the cosine kernel on [−π/4, π/4]: cos r ≈ 1 − r²/2 + r⁴·(C1 + …)
/// (fdlibm's `__kernel_cos`).
const C: [f64; 6] = [
    f64::from_bits(0x3FA5_5555_5555_554C),
    f64::from_bits(0xBF56_C16C_16C1_5177),
    f64::from_bits(0x3EFA_01A0_19CB_1590),
    f64::from_bits(0xBE92_7E4F_809C_52AD),
    f64::from_bits(0x3E21_EE9E_BDB4_B1C4),
    f64::from_bits(0xBDA8_FAE9_BE88_38D4),
];
/// π/2 in two parts: the first 33 bits, and the rest.
const PIO2_HI: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
const PIO2_LO: f64 = f64::from_bits(0x3DD0_B461_1A62_6331);

/// The upper 32 bits of |x| at or below which no reduction is needed (|x| ≲ π/4).
const NO_REDUCTION: u32 = 0x3fe9_21fb;
/// The upper 32 bits of |x| at or below which one step of π/2 suffices (|x| ≲ 3π/4).
const ONE_STEP: u32 = 0x4002_d97c;
/// The upper 32 bits of |x| below which sin x = x and cos x = 1 (|x| < 2⁻²⁷·√2).
const TINY: u32 = 0x3e46_a09e;

/// The upper 32 bits of |x|.
#[inline(always)]
fn high_word(x: f64) -> u32 {
    ((x.to_bits() >> 32) as u32) & 0x7fff_ffff
}

/// The kernels' constants as values of `T`: the coefficients, ½ and 1 (for packs, the same in
/// every lane: see [`TrigPacks`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Kernels<T> {
    s: [T; 6],
    c: [T; 6],
    half: T,
    one: T,
}

/// The scalar kernels' constants.
const SCALAR: Kernels<f64> = Kernels {
    s: S,
    c: C,
    half: 0.5,
    one: 1.0,
};

/// [`sincos_pack`]'s constants, every lane alike: the kernels' coefficients, ½ and 1, and the
/// bounds of its branches.
///
/// They are data, not literals: a lane engine keeps a `TrigPacks` among its fields, so that
/// each multiplication by a coefficient reads it from memory as an operand. With literals the
/// compiler re-broadcasts each constant into a register before each use (AVX2 has no broadcast
/// operand), about a tenth of the plant's instructions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrigPacks {
    kernels: Kernels<Pack>,
    /// |x| below which sin x = x, no reduction is needed, one step suffices, and the range
    /// near π/2 libm reduces more carefully.
    tiny: Pack,
    small: Pack,
    one_step: Pack,
    near_pio2: [Pack; 2],
    /// π/2 in two parts ([`PIO2_HI`], [`PIO2_LO`]), and −1: the one-step reduction's.
    pio2: [Pack; 2],
    minus_one: Pack,
}

impl Default for TrigPacks {
    fn default() -> Self {
        TrigPacks::new()
    }
}

impl TrigPacks {
    /// The constants.
    #[must_use]
    pub fn new() -> Self {
        TrigPacks {
            kernels: Kernels {
                s: S.map(Pack::splat),
                c: C.map(Pack::splat),
                half: Pack::splat(0.5),
                one: Pack::splat(1.0),
            },
            tiny: Pack::splat(bound(TINY)),
            small: Pack::splat(bound(NO_REDUCTION + 1)),
            one_step: Pack::splat(bound(ONE_STEP + 1)),
            near_pio2: [bound(PIO2_WORD), bound(PIO2_WORD + 1)].map(Pack::splat),
            pio2: [PIO2_HI, PIO2_LO].map(Pack::splat),
            minus_one: Pack::splat(-1.0),
        }
    }
}

/// The sine kernel's terms at r: z = r², v = r³ and the polynomial p(z) after S1.
#[inline(always)]
fn sin_terms<T: Real>(r: T, k: &Kernels<T>) -> (T, T, T) {
    let s = &k.s;
    let z = r * r;
    let w = z * z;
    let p = s[1] + z * (s[2] + z * s[3]) + z * w * (s[4] + z * s[5]);
    (z, z * r, p)
}

/// The sine kernel at r, |r| ≤ π/4, with no reduction, for one value or a pack.
#[inline(always)]
fn sin_kernel<T: Real>(r: T, k: &Kernels<T>) -> T {
    let (z, v, p) = sin_terms(r, k);
    r + v * (k.s[0] + z * p)
}

/// The sine kernel at r in both its final forms, sharing the polynomial: plain (as
/// [`sin_kernel`], for an argument that needed no reduction) and at r + tail for a reduced
/// argument (the tail carries the bits of x − n·π/2 below r).
#[inline(always)]
fn sin_forms<T: Real>(r: T, tail: T, k: &Kernels<T>) -> (T, T) {
    let (z, v, p) = sin_terms(r, k);
    (
        r + v * (k.s[0] + z * p),
        r - ((z * (k.half * tail - v * p) - tail) - v * k.s[0]),
    )
}

/// The cosine kernel at r + tail, |r| ≤ π/4, for one value or a pack.
#[inline(always)]
fn cos_kernel<T: Real>(r: T, tail: T, k: &Kernels<T>) -> T {
    let c = &k.c;
    let z = r * r;
    let w = z * z;
    let p = z * (c[0] + z * (c[1] + z * c[2])) + w * w * (c[3] + z * (c[4] + z * c[5]));
    let hz = k.half * z;
    let one_minus = k.one - hz;
    one_minus + (((k.one - one_minus) - hz) + (z * p - r * tail))
}

/// (sin x, cos x) of one double ([`sincos`]) or of a pack ([`sincos_pack`], with the
/// constants `k`), for code written once over both.
pub trait SinCos: Real {
    /// (sin x, cos x), equal bit for bit to `libm::sincos` in every lane.
    fn sincos(self, k: &TrigPacks) -> (Self, Self);
}

impl SinCos for f64 {
    #[inline(always)]
    fn sincos(self, _: &TrigPacks) -> (f64, f64) {
        sincos(self)
    }
}

impl SinCos for Pack {
    #[inline(always)]
    fn sincos(self, k: &TrigPacks) -> (Pack, Pack) {
        sincos_pack(self, k)
    }
}

/// (sin x, cos x), equal bit for bit to `libm::sincos(x)`; inline for |x| ≲ π/4.
#[inline(always)]
#[must_use]
pub fn sincos(x: f64) -> (f64, f64) {
    let ix = high_word(x);
    if ix <= NO_REDUCTION {
        if ix < TINY {
            return (x, 1.0);
        }
        return (sin_kernel(x, &SCALAR), cos_kernel(x, 0.0, &SCALAR));
    }
    libm::sincos(x)
}

/// (sin x, cos x) of every lane, each equal bit for bit to `libm::sincos`, with the
/// constants `k`.
///
/// The lanes are computed together for |x| ≲ 3π/4 (each lane's kernels at its own argument,
/// x or x ∓ π/2, chosen by vector blends); a lane outside that range, or at x ≈ ±π/2, is
/// recomputed by `libm::sincos` after the vector part. libm's branches on the upper 32 bits
/// of |x| are comparisons of |x| with the doubles where those bits change, which is the same
/// test for every non-NaN x (NaN fails every comparison and goes to libm).
#[inline(always)]
#[must_use]
pub fn sincos_pack(x: Pack, k: &TrigPacks) -> (Pack, Pack) {
    let kernels = &k.kernels;
    let a = x.abs();
    let tiny = a.lt(k.tiny);
    let small = a.lt(k.small);
    let one_step = a.lt(k.one_step);
    let near_pio2 = a.ge(k.near_pio2[0]) & a.lt(k.near_pio2[1]);
    let zero = Pack::splat(0.0);
    if small.all() {
        // The usual case for a pendulum near upright: no lane needs a reduction.
        let (s0, c0) = (sin_kernel(x, kernels), cos_kernel(x, zero, kernels));
        return (tiny.select(x, s0), tiny.select(kernels.one, c0));
    }
    // r + tail = x − n·π/2 with n = ±1 where a reduction is needed: sin x = ±cos r, cos x =
    // ∓sin r. Elsewhere n = 0, and r = x, tail = 0 exactly (x is finite: the other lanes go
    // to libm), so each lane's kernels run once, at its own argument, with no blend to choose
    // it; the sine's polynomial is shared by its two final forms (plain and reduced).
    let n = small.select(zero, x.lt(zero).select(k.minus_one, kernels.one));
    let z = x - n * k.pio2[0];
    let r = z - n * k.pio2[1];
    let tail = (z - r) - n * k.pio2[1];
    let (sin_plain, sin_red) = sin_forms(r, tail, kernels);
    let cos_k = cos_kernel(r, tail, kernels);
    // ±cos r and ∓sin r: a product with ±1 and a negation, both exact.
    let sin = tiny.select(x, small.select(sin_plain, n * cos_k));
    let cos = tiny.select(kernels.one, small.select(cos_k, -(n * sin_red)));
    let outside = !one_step | near_pio2;
    if outside.any() {
        return fix_outside(x, outside, sin, cos);
    }
    (sin, cos)
}

/// 2/π to 53 bits, and 1.5·2⁵² (adding it rounds a double of magnitude below 2⁵¹ to an
/// integer): libm's constants for n = rint(x·2/π).
const INV_PIO2: f64 = f64::from_bits(0x3FE4_5F30_6DC9_C883);
const TO_INT: f64 = 1.5 / f64::EPSILON;
/// The upper 32 bits of |x| at or below which libm reduces by hand-written multiples of π/2
/// (|x| ≲ 9π/4); the medium reduction covers the arguments above, up to [`LARGE`].
const BY_HAND: u32 = 0x401c_463b;
/// The upper 32 bits of |x| from which libm reduces with its large-argument algorithm
/// (|x| ≳ 2²⁰·π/2).
const LARGE: u32 = 0x4139_21fb;
/// 2⁻¹⁶: libm's reduction needs a second round when x − n·π/2 lost more than 16 bits of
/// exponent to cancellation.
const CANCELLED: f64 = 1.0 / 65_536.0;

/// (sin x, cos x) of every lane, each equal bit for bit to `libm::sincos`, for arguments
/// anywhere: computed in lanes for 9π/4 ≲ |x| ≲ 2²⁰·π/2 (libm's "medium" reduction), every
/// other lane by `libm::sincos` itself. Meant for ω·t + φ of a disturbance, which is in that
/// range after the first seconds of a run; [`sincos_pack`] is the one for a pitch angle.
///
/// Each lane does libm's operations in libm's order: n = rint(x·2/π) by adding and
/// subtracting 1.5·2⁵², r = x − n·(π/2)₁, w = n·(π/2)₁ₜ, y0 = r − w, y1 = (r − y0) − w, the
/// kernels at (y0, y1), and the quadrant n mod 4 (the low bits of x·2/π + 1.5·2⁵²). A lane
/// whose y0 lost more than 16 bits of exponent, where libm goes on to a second round, is
/// recomputed by libm, as are the lanes out of range (NaN and ±∞ among them).
#[inline(always)]
#[must_use]
pub fn sincos_pack_medium(x: Pack, k: &TrigPacks) -> (Pack, Pack) {
    let kernels = &k.kernels;
    let a = x.abs();
    let in_range = a.ge(Pack::splat(bound(BY_HAND + 1))) & a.lt(Pack::splat(bound(LARGE)));
    let to_int = Pack::splat(TO_INT);
    let rounded = x * INV_PIO2 + to_int;
    let f_n = rounded - to_int;
    let r = x - f_n * PIO2_HI;
    let w = f_n * PIO2_LO;
    let y0 = r - w;
    // ex − ey > 16 for the biased exponents of x and y0 ⇔ |y0| < 2^(exponent of x − 16).
    let exponent = a.map(|v| f64::from_bits(v.to_bits() & 0x7ff0_0000_0000_0000));
    let second_round = y0.abs().lt(exponent * CANCELLED);
    let y1 = (r - y0) - w;
    let (_, s) = sin_forms(y0, y1, kernels);
    let c = cos_kernel(y0, y1, kernels);
    // n mod 4 from the two low bits of the rounded sum, each as 0.0 or its value.
    let bit = |b: u64| rounded.map(|v| f64::from_bits((v.to_bits() & b) | TO_INT_BITS) - TWO_52);
    let odd = bit(1).gt(kernels.half);
    let upper = bit(2).gt(kernels.one);
    // n mod 4 = 0: (s, c); 1: (c, −s); 2: (−s, −c); 3: (−c, s).
    let (sin_base, cos_base) = (odd.select(c, s), odd.select(s, c));
    let cos_negated = (odd & !upper) | (!odd & upper);
    let sin = upper.select(-sin_base, sin_base);
    let cos = cos_negated.select(-cos_base, cos_base);
    let outside = !in_range | second_round;
    if outside.any() {
        return fix_outside(x, outside, sin, cos);
    }
    (sin, cos)
}

/// 2⁵² and its bit pattern: `from_bits(TO_INT_BITS | b) − 2⁵²` is the small integer b.
const TWO_52: f64 = 4_503_599_627_370_496.0;
const TO_INT_BITS: u64 = 0x4330_0000_0000_0000;

/// The upper 32 bits of |x| that starts near ±π/2 (libm's "medium" reduction).
const PIO2_WORD: u32 = 0x3ff9_21fb;

/// The smallest double whose upper 32 bits are `word`.
const fn bound(word: u32) -> f64 {
    f64::from_bits((word as u64) << 32)
}

/// Recomputes by `libm::sincos` the lanes [`sincos_pack`] does not cover.
#[cold]
#[inline(never)]
fn fix_outside(x: Pack, outside: Mask, mut sin: Pack, mut cos: Pack) -> (Pack, Pack) {
    for l in 0..PACK {
        if outside.get(l) {
            (sin[l], cos[l]) = libm::sincos(x[l]);
        }
    }
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smallest and the largest double whose upper 32 bits are `word`: the edges of one of
    /// libm's branches.
    fn word_edges(word: u32) -> [f64; 2] {
        [
            bound(word),
            f64::from_bits((u64::from(word) << 32) | 0xffff_ffff),
        ]
    }

    /// `base` and the doubles up to `ulps` from it, each with its negative.
    fn push_neighbours(xs: &mut Vec<f64>, base: f64, ulps: i64) {
        for d in -ulps..=ulps {
            let v = f64::from_bits((base.to_bits() as i64 + d) as u64);
            xs.extend([v, -v]);
        }
    }

    /// `n` pseudo-random doubles uniform on [−half_width, half_width), from `seed`.
    fn push_spread(xs: &mut Vec<f64>, seed: u64, n: usize, half_width: f64) {
        let mut z = seed;
        for _ in 0..n {
            z = z.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            xs.push(((z >> 11) as f64 / (1u64 << 53) as f64) * (2.0 * half_width) - half_width);
        }
    }

    /// Arguments over the pitch range and beyond: a fine grid, the edges of each branch of
    /// libm, and a pseudo-random spread over [−4, 4].
    fn arguments() -> Vec<f64> {
        let mut xs: Vec<f64> = (-40_000..=40_000).map(|k| k as f64 * 1e-4).collect();
        for edge in [NO_REDUCTION, TINY, ONE_STEP, 0x3ff9_21fb] {
            for base in word_edges(edge) {
                push_neighbours(&mut xs, base, 3);
            }
        }
        push_spread(&mut xs, 0x9E37_79B9_7F4A_7C15, 100_000, 4.0);
        xs.extend([
            0.0,
            -0.0,
            1e-300,
            -5e-324,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            f64::NAN,
            f64::INFINITY,
            1e6,
        ]);
        xs
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn scalar_equals_libm_bit_for_bit() {
        for x in arguments() {
            let (s, c) = sincos(x);
            let (ls, lc) = libm::sincos(x);
            assert!(
                same(s, ls) && same(c, lc),
                "x = {x:e}: {s:e} {c:e} vs {ls:e} {lc:e}"
            );
        }
    }

    /// Arguments of a disturbance's ω·t + φ: a grid over ±60, the doubles next to the
    /// multiples of π/2 up to 10⁴ (where libm's reduction cancels and goes on to a second
    /// round), the edges of the medium range, and a pseudo-random spread up to ±2²¹.
    fn far_arguments() -> Vec<f64> {
        let mut xs: Vec<f64> = (-600_000..=600_000).map(|k| k as f64 * 1e-4).collect();
        for n in 1..6_400 {
            push_neighbours(&mut xs, f64::from(n) * std::f64::consts::FRAC_PI_2, 2);
        }
        for edge in [BY_HAND, BY_HAND + 1, LARGE - 1, LARGE] {
            for base in word_edges(edge) {
                push_neighbours(&mut xs, base, 2);
            }
        }
        push_spread(&mut xs, 0x2545_F491_4F6C_DD1D, 200_000, 2_097_152.0);
        xs.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, 1e300]);
        while !xs.len().is_multiple_of(PACK) {
            xs.push(7.5);
        }
        xs
    }

    #[test]
    fn medium_lanes_equal_libm_bit_for_bit() {
        let k = TrigPacks::new();
        let (mut checked, mut medium) = (0, 0);
        for chunk in far_arguments().chunks_exact(PACK) {
            let lanes = Pack::from_fn(|l| chunk[l]);
            let (s, c) = sincos_pack_medium(lanes, &k);
            for (i, x) in lanes.0.iter().enumerate() {
                let (ls, lc) = libm::sincos(*x);
                assert!(same(s[i], ls) && same(c[i], lc), "x = {x:e}: lane {i}");
                checked += 1;
                let ix = high_word(*x);
                medium += usize::from(ix > BY_HAND && ix < LARGE);
            }
        }
        // Most lanes go through the packed reduction, not the fallback.
        assert!(
            checked > 1_400_000 && medium > 1_000_000,
            "{checked} {medium}"
        );
    }

    #[test]
    fn lanes_equal_libm_bit_for_bit() {
        let xs = arguments();
        for chunk in xs.chunks_exact(PACK) {
            let lanes = Pack::from_fn(|l| chunk[l]);
            let (s, c) = sincos_pack(lanes, &TrigPacks::new());
            for (i, x) in lanes.0.iter().enumerate() {
                let (ls, lc) = libm::sincos(*x);
                assert!(same(s[i], ls) && same(c[i], lc), "x = {x:e}: lane {i}");
            }
        }
    }
}
