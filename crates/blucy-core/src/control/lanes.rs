//! Four `f64` lanes on whatever instruction set the caller is compiled for: what the NAISMC's weight pass
//! and its exponentials ([`super::vexp`]) and the allocator's thrust inversion need of a vector type.
//!
//! [`Sse2`] is `wide::f64x4` (two SSE2 registers on baseline x86-64, whatever `wide` picks elsewhere).
//! On x86-64 with `std`, `pulp::x86::V3` (AVX2, detected at run time by the callers' dispatch) is one
//! 256-bit register. Both do the same IEEE operations on the same lanes (no fused multiply-add; `max` and
//! `min` with the x86 rule "the second operand when either is NaN"), so every kernel written on [`Lanes`]
//! gives the same bits on both (tested where the kernels are), in about half the instructions on AVX2.

use wide::{f64x4, u64x4};

/// The sign bit of a double.
const SIGN: u64 = 0x8000_0000_0000_0000;

/// Four `f64` lanes and the operations the kernels use; masks are all-ones or all-zeros per lane.
pub(crate) trait Lanes: Copy {
    /// The vector of four lanes.
    type V: Copy;
    /// A lane mask (the result of a comparison).
    type M: Copy;
    /// `x` in every lane.
    fn splat(self, x: f64) -> Self::V;
    /// The lanes from an array.
    fn load(self, x: [f64; 4]) -> Self::V;
    /// The lanes as an array.
    fn store(self, v: Self::V) -> [f64; 4];
    /// `a + b`.
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a - b`.
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a * b`.
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a / b`.
    fn div(self, a: Self::V, b: Self::V) -> Self::V;
    /// The correctly rounded square root.
    fn sqrt(self, a: Self::V) -> Self::V;
    /// `-a` (the sign bit flipped).
    fn neg(self, a: Self::V) -> Self::V;
    /// `|a|` (the sign bit cleared).
    fn abs(self, a: Self::V) -> Self::V;
    /// `a > b ? a : b`, so `b` when either is NaN (x86's `maxpd`).
    fn max(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a < b ? a : b`, so `b` when either is NaN (x86's `minpd`).
    fn min(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a < b` (false for NaN).
    fn lt(self, a: Self::V, b: Self::V) -> Self::M;
    /// `a > b` (false for NaN).
    fn gt(self, a: Self::V, b: Self::V) -> Self::M;
    /// `a <= b` (false for NaN).
    fn le(self, a: Self::V, b: Self::V) -> Self::M;
    /// `a == b` (false for NaN).
    fn eq(self, a: Self::V, b: Self::V) -> Self::M;
    /// Whether `a` is NaN.
    fn is_nan(self, a: Self::V) -> Self::M;
    /// Whether `a` is infinite or NaN.
    fn not_finite(self, a: Self::V) -> Self::M;
    /// `a | b`.
    fn or(self, a: Self::M, b: Self::M) -> Self::M;
    /// `a & b`.
    fn and(self, a: Self::M, b: Self::M) -> Self::M;
    /// Bit `k` set where lane `k` of `m` is set.
    fn bits(self, m: Self::M) -> u32;
    /// `m ? t : f` per lane.
    fn select(self, m: Self::M, t: Self::V, f: Self::V) -> Self::V;
    /// The bits of `a` shifted left by 52 (the biased exponent field of a double built from its low bits).
    fn shl52(self, a: Self::V) -> Self::V;
    /// `|mag|` with the sign of `sign`.
    fn copy_sign(self, mag: Self::V, sign: Self::V) -> Self::V;
    /// `floor(a)` for `0 <= a < 2^51` (exact, so the same bits however it is computed); by default the
    /// nearest integer `(a + 1.5 2^52) - 1.5 2^52`, less one where it is above `a`.
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn floor_small(self, a: Self::V) -> Self::V {
        let shift = self.splat(ROUND_SHIFT);
        let near = self.sub(self.add(a, shift), shift);
        self.sub(near, self.select(self.gt(near, a), self.splat(1.0), self.splat(0.0)))
    }
}

/// `1.5 2^52`: adding and subtracting it rounds a double of magnitude below `2^51` to the nearest integer.
const ROUND_SHIFT: f64 = 6_755_399_441_055_744.0;

/// A value that is not `Copy`, for a closure handed to `pulp`'s AVX2 dispatch to consume: a closure that
/// consumes it is `FnOnce` only, so that its body is the `call_once` the dispatch inlines (the `call_once`
/// shim of an `Fn` closure may be kept out of line, outside the AVX2 context, and every intrinsic in it
/// becomes a call).
#[cfg(all(feature = "std", target_arch = "x86_64"))]
pub(crate) struct Once;

#[cfg(all(feature = "std", target_arch = "x86_64"))]
impl Once {
    /// Consumes the token (nothing else).
    #[allow(clippy::inline_always, clippy::unused_self)] // taking `self` is the point; inlined into AVX2.
    #[inline(always)]
    pub(crate) fn consume(self) {}
}

/// Baseline x86-64 (and any other target): `wide::f64x4`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sse2;

#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
impl Lanes for Sse2 {
    type V = f64x4;
    type M = f64x4;
    #[inline(always)]
    fn splat(self, x: f64) -> f64x4 {
        f64x4::splat(x)
    }
    #[inline(always)]
    fn load(self, x: [f64; 4]) -> f64x4 {
        f64x4::from(x)
    }
    #[inline(always)]
    fn store(self, v: f64x4) -> [f64; 4] {
        v.to_array()
    }
    #[inline(always)]
    fn add(self, a: f64x4, b: f64x4) -> f64x4 {
        a + b
    }
    #[inline(always)]
    fn sub(self, a: f64x4, b: f64x4) -> f64x4 {
        a - b
    }
    #[inline(always)]
    fn mul(self, a: f64x4, b: f64x4) -> f64x4 {
        a * b
    }
    #[inline(always)]
    fn div(self, a: f64x4, b: f64x4) -> f64x4 {
        a / b
    }
    #[inline(always)]
    fn sqrt(self, a: f64x4) -> f64x4 {
        a.sqrt()
    }
    #[inline(always)]
    fn neg(self, a: f64x4) -> f64x4 {
        -a
    }
    #[inline(always)]
    fn abs(self, a: f64x4) -> f64x4 {
        a.abs()
    }
    #[inline(always)]
    fn max(self, a: f64x4, b: f64x4) -> f64x4 {
        a.fast_max(b)
    }
    #[inline(always)]
    fn min(self, a: f64x4, b: f64x4) -> f64x4 {
        a.fast_min(b)
    }
    #[inline(always)]
    fn lt(self, a: f64x4, b: f64x4) -> f64x4 {
        a.simd_lt(b)
    }
    #[inline(always)]
    fn gt(self, a: f64x4, b: f64x4) -> f64x4 {
        a.simd_gt(b)
    }
    #[inline(always)]
    fn le(self, a: f64x4, b: f64x4) -> f64x4 {
        a.simd_le(b)
    }
    #[inline(always)]
    fn eq(self, a: f64x4, b: f64x4) -> f64x4 {
        a.simd_eq(b)
    }
    #[inline(always)]
    fn is_nan(self, a: f64x4) -> f64x4 {
        a.is_nan()
    }
    #[inline(always)]
    fn not_finite(self, a: f64x4) -> f64x4 {
        !a.is_finite()
    }
    #[inline(always)]
    fn or(self, a: f64x4, b: f64x4) -> f64x4 {
        a | b
    }
    #[inline(always)]
    fn and(self, a: f64x4, b: f64x4) -> f64x4 {
        a & b
    }
    #[inline(always)]
    fn bits(self, m: f64x4) -> u32 {
        m.to_bitmask()
    }
    #[inline(always)]
    fn select(self, m: f64x4, t: f64x4, f: f64x4) -> f64x4 {
        m.bitselect(t, f)
    }
    #[inline(always)]
    fn shl52(self, a: f64x4) -> f64x4 {
        f64x4::from_bits(a.to_bits() << 52_u32)
    }
    #[inline(always)]
    fn copy_sign(self, mag: f64x4, sign: f64x4) -> f64x4 {
        let s = u64x4::splat(SIGN);
        f64x4::from_bits((mag.to_bits() & !s) | (sign.to_bits() & s))
    }
}

/// AVX2: one 256-bit register.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
impl Lanes for pulp::x86::V3 {
    type V = pulp::f64x4;
    type M = pulp::m64x4;
    #[inline(always)]
    fn splat(self, x: f64) -> pulp::f64x4 {
        self.splat_f64x4(x)
    }
    #[inline(always)]
    fn load(self, [a, b, c, d]: [f64; 4]) -> pulp::f64x4 {
        pulp::f64x4(a, b, c, d)
    }
    #[inline(always)]
    fn store(self, v: pulp::f64x4) -> [f64; 4] {
        [v.0, v.1, v.2, v.3]
    }
    #[inline(always)]
    fn add(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::f64x4 {
        self.add_f64x4(a, b)
    }
    #[inline(always)]
    fn sub(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::f64x4 {
        self.sub_f64x4(a, b)
    }
    #[inline(always)]
    fn mul(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::f64x4 {
        self.mul_f64x4(a, b)
    }
    #[inline(always)]
    fn div(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::f64x4 {
        self.div_f64x4(a, b)
    }
    #[inline(always)]
    fn sqrt(self, a: pulp::f64x4) -> pulp::f64x4 {
        self.sqrt_f64x4(a)
    }
    #[inline(always)]
    fn neg(self, a: pulp::f64x4) -> pulp::f64x4 {
        self.xor_f64x4(a, self.splat_f64x4(-0.0))
    }
    #[inline(always)]
    fn abs(self, a: pulp::f64x4) -> pulp::f64x4 {
        self.andnot_f64x4(self.splat_f64x4(-0.0), a)
    }
    #[inline(always)]
    fn max(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::f64x4 {
        self.max_f64x4(a, b)
    }
    #[inline(always)]
    fn min(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::f64x4 {
        self.min_f64x4(a, b)
    }
    #[inline(always)]
    fn lt(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::m64x4 {
        self.cmp_lt_f64x4(a, b)
    }
    #[inline(always)]
    fn gt(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::m64x4 {
        self.cmp_gt_f64x4(a, b)
    }
    #[inline(always)]
    fn le(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::m64x4 {
        self.cmp_le_f64x4(a, b)
    }
    #[inline(always)]
    fn eq(self, a: pulp::f64x4, b: pulp::f64x4) -> pulp::m64x4 {
        self.cmp_eq_f64x4(a, b)
    }
    #[inline(always)]
    fn is_nan(self, a: pulp::f64x4) -> pulp::m64x4 {
        self.is_nan_f64x4(a)
    }
    #[inline(always)]
    fn not_finite(self, a: pulp::f64x4) -> pulp::m64x4 {
        // Not below infinity in magnitude: infinite, or NaN (unordered).
        self.cmp_not_lt_f64x4(self.abs(a), self.splat_f64x4(f64::INFINITY))
    }
    #[inline(always)]
    fn or(self, a: pulp::m64x4, b: pulp::m64x4) -> pulp::m64x4 {
        self.or_m64x4(a, b)
    }
    #[inline(always)]
    fn and(self, a: pulp::m64x4, b: pulp::m64x4) -> pulp::m64x4 {
        self.and_m64x4(a, b)
    }
    #[inline(always)]
    fn bits(self, m: pulp::m64x4) -> u32 {
        self.avx._mm256_movemask_pd(pulp::cast(m)).unsigned_abs()
    }
    #[inline(always)]
    fn select(self, m: pulp::m64x4, t: pulp::f64x4, f: pulp::f64x4) -> pulp::f64x4 {
        self.select_f64x4(m, t, f)
    }
    #[inline(always)]
    fn shl52(self, a: pulp::f64x4) -> pulp::f64x4 {
        pulp::cast(self.shl_const_u64x4::<52>(pulp::cast(a)))
    }
    #[inline(always)]
    fn copy_sign(self, mag: pulp::f64x4, sign: pulp::f64x4) -> pulp::f64x4 {
        let s = self.splat_f64x4(-0.0);
        self.or_f64x4(self.andnot_f64x4(s, mag), self.and_f64x4(sign, s))
    }
    /// One `vroundpd` (toward negative infinity) instead of the default's five operations.
    #[inline(always)]
    fn floor_small(self, a: pulp::f64x4) -> pulp::f64x4 {
        self.floor_f64x4(a)
    }
}
