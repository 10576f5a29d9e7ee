//! The exponential and the hyperbolic tangent on four lanes at a time ([`Lanes`]), for the NAISMC's
//! Gaussian basis (eq 26) and its smoothed switching term (paper §4.2).
//!
//! The reduction and the kernel are those of fdlibm's `e_exp.c` (Sun Microsystems, 1993; musl's `exp.c` of
//! 2013 and earlier): `x = k ln2 + r` with `k` the nearest integer to `x / ln2` and `ln2 = ln2_hi + ln2_lo`
//! (Cody and Waite: `k ln2_hi` is exact), `|r| <= ln2 / 2`, and on that interval the Remez polynomial
//! `c(r) = r - r^2 (P1 + r^2 (P2 + ... + r^2 P5))` gives `exp(r) = 1 + r + r c / (2 - c)` (error below
//! 2^-59). Here `r c / (2 - c)` is also kept apart so that the same evaluation gives `exp(x) - 1` without
//! cancellation, from which `tanh(y) = -expm1(-2|y|) / (expm1(-2|y|) + 2)` with the sign of `y`.
//!
//! `2^k` is built from the bits of `k + 1023` (two factors `2^k1 2^k2`, `k = k1 + k2`, so that the whole
//! range from the subnormals to the overflow at `x > 709.78` needs no branch: the first product is exact,
//! the second rounds once). Only additions, subtractions, multiplications, one division, bit operations and
//! selects, no fused multiply-add: the same bits on every instruction set that runs the lanes (on
//! x86-64 with AVX2, one 256-bit register instead of two SSE2 ones).
//!
//! Accuracy, tested against the platform's `exp` and `tanh` (`libm` without `std`): `exp` within 1 ulp,
//! `tanh` within 3 ulps (the quotient adds two roundings to `expm1`'s, and the library's `tanh` is not
//! correctly rounded either).

// fdlibm's constants with the digits it publishes (each rounds to the double it means).
#![allow(clippy::excessive_precision)]

use super::lanes::Lanes;

/// `1 / ln 2`.
const LOG2E: f64 = core::f64::consts::LOG2_E;
/// The leading bits of `ln 2` (its last 32 bits zero: `k ln2_hi` is exact for `|k| < 2^20`).
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
/// `ln 2 - LN2_HI`.
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
/// `1.5 2^52`: adding and subtracting it rounds a double of magnitude below `2^51` to the nearest integer.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// `2^52 + 1023`: the low bits of `k + BIAS` hold the biased exponent of `2^k`.
const BIAS: f64 = 4_503_599_627_371_519.0;
/// fdlibm's Remez coefficients of `c(r)` on `[-ln2/2, ln2/2]`.
const P1: f64 = 1.666_666_666_666_660_190_37e-1;
const P2: f64 = -2.777_777_777_701_559_338_42e-3;
const P3: f64 = 6.613_756_321_437_934_361_17e-5;
const P4: f64 = -1.653_390_220_546_525_153_90e-6;
const P5: f64 = 4.138_136_797_057_238_460_39e-8;
/// The arguments are clamped to `[X_MIN, X_MAX]` first: `exp` is 0 below (it rounds to 0 from -745.2) and
/// infinite above (from 709.79); the clamp keeps `k` within the two factors' range.
const X_MIN: f64 = -746.0;
const X_MAX: f64 = 710.0;

/// `exp(r) - 1` of the reduced argument and the two factors of `2^k`, for `x` in every lane.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn reduce<L: Lanes>(l: L, x: L::V) -> (L::V, L::V, L::V) {
    let [out] = reduce_n(l, [x]);
    out
}

/// `f(a[i], b[i])` for each `i`.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn zip_with<V: Copy, const N: usize>(a: [V; N], b: [V; N], f: impl Fn(V, V) -> V) -> [V; N] {
    let mut out = a;
    for (o, b) in out.iter_mut().zip(b) {
        *o = f(*o, b);
    }
    out
}

/// [`reduce`] of `N` vectors, every step taken on each before the next, so that their dependency chains
/// are side by side in the instruction stream and overlap (the same operations on each: the same bits as
/// `N` separate reductions).
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn reduce_n<L: Lanes, const N: usize>(l: L, x: [L::V; N]) -> [(L::V, L::V, L::V); N] {
    let s = |c: f64| l.splat(c);
    let (add, sub, mul) = (|a, b| l.add(a, b), |a, b| l.sub(a, b), |a, b| l.mul(a, b));
    let x = x.map(|x| l.min(l.max(x, s(X_MIN)), s(X_MAX)));
    let kf = x.map(|x| sub(add(mul(x, s(LOG2E)), s(SHIFT)), s(SHIFT)));
    let hi = zip_with(x, kf, |x, k| sub(x, mul(k, s(LN2_HI))));
    let lo = kf.map(|k| mul(k, s(LN2_LO)));
    let r = zip_with(hi, lo, sub);
    let t = r.map(|r| mul(r, r));
    // P1 + t (P2 + t (P3 + t (P4 + t P5))), by Horner.
    let mut p = t.map(|t| mul(t, s(P5)));
    for coef in [P4, P3, P2] {
        p = zip_with(t, p, |t, p| mul(t, add(s(coef), p)));
    }
    let p = p.map(|p| add(s(P1), p));
    let c = zip_with(r, zip_with(t, p, mul), sub);
    // exp(r) - 1 = r + r c / (2 - c), with r = hi - lo (fdlibm's `1 - ((lo - r c / (2 - c)) - hi)` less the 1).
    let q = zip_with(zip_with(r, c, mul), c.map(|c| sub(s(2.0), c)), |a, b| l.div(a, b));
    let em = zip_with(hi, zip_with(lo, q, sub), sub);
    let k1 = kf.map(|k| sub(add(mul(k, s(0.5)), s(SHIFT)), s(SHIFT)));
    let k2 = zip_with(kf, k1, sub);
    let pow2 = |k| l.shl52(add(k, s(BIAS)));
    let mut out = [(s(0.0), s(0.0), s(0.0)); N];
    for (o, ((&em, &k1), &k2)) in out.iter_mut().zip(em.iter().zip(&k1).zip(&k2)) {
        *o = (em, pow2(k1), pow2(k2));
    }
    out
}

/// `exp(x)` from [`reduce`]'s parts.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn exp_of<L: Lanes>(l: L, x: L::V, (em, s1, s2): (L::V, L::V, L::V)) -> L::V {
    let y = l.mul(l.mul(l.add(l.splat(1.0), em), s1), s2);
    l.select(l.is_nan(x), x, y)
}

/// `tanh(y)` from [`reduce`]'s parts of `x = -2 |y|`.
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn tanh_of<L: Lanes>(l: L, y: L::V, x: L::V, (em_r, s1, s2): (L::V, L::V, L::V)) -> L::V {
    // expm1(x) = 2^k (expm1(r) + 1) - 1 = 2^k expm1(r) + (2^k - 1); 2^k - 1 is exact for k > -54 and
    // the sum does not cancel (k != 0 only where |expm1(x)| > 0.29).
    let s = l.mul(s1, s2);
    let em = l.add(l.mul(em_r, s), l.sub(s, l.splat(1.0)));
    let t = l.div(l.neg(em), l.add(em, l.splat(2.0)));
    let t = l.copy_sign(t, y);
    l.select(l.is_nan(x), y, t)
}

/// `exp(x)` in every lane (NaN for NaN, 0 for `-inf`, `+inf` for `+inf` and beyond 709.78).
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
pub(crate) fn exp<L: Lanes>(l: L, x: L::V) -> L::V {
    exp_of(l, x, reduce(l, x))
}

/// `tanh(y)` in every lane (NaN for NaN, `±1` for `±inf`, the sign of zero kept).
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
pub(crate) fn tanh<L: Lanes>(l: L, y: L::V) -> L::V {
    let x = l.mul(l.splat(-2.0), l.abs(y));
    tanh_of(l, y, x, reduce(l, x))
}

/// `(exp(x), tanh(y), exp(g))`: `exp` in every lane of `x`, `tanh` in the first three lanes of `y` (the
/// fourth a copy of the third) and `exp(g)` evaluated in `tanh`'s fourth lane, the two vectors' steps
/// interleaved ([`reduce_n`]) so that their latencies overlap: the same bits as [`exp`] and [`tanh`]
/// (tested).
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
pub(crate) fn exp_tanh_g<L: Lanes>(l: L, x: L::V, y: L::V, g: f64) -> (L::V, L::V, f64) {
    let [a, b, c, _] = l.store(l.mul(l.splat(-2.0), l.abs(y)));
    let xt = l.load([a, b, c, g]);
    let [re, rt] = reduce_n(l, [x, xt]);
    let [.., eg] = l.store(exp_of(l, xt, rt));
    let [t0, t1, t2, _] = l.store(tanh_of(l, y, xt, rt));
    (exp_of(l, x, re), l.load([t0, t1, t2, t2]), eg)
}

#[cfg(test)]
mod tests {
    use super::super::lanes::Sse2;
    use super::*;
    use crate::test_util::ulps;
    use wide::f64x4;

    fn exp(x: f64x4) -> f64x4 {
        super::exp(Sse2, x)
    }

    fn tanh(x: f64x4) -> f64x4 {
        super::tanh(Sse2, x)
    }

    fn lanes(f: fn(f64x4) -> f64x4, x: f64) -> f64 {
        f(f64x4::from([0.25, x, -1.0, 3.0])).to_array()[1]
    }

    /// A deterministic spread of arguments: uniform in `[lo, hi]` by a Weyl sequence, plus the ends.
    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        let phi = 0.618_033_988_749_894_9_f64;
        (0..n).map(move |i| lo + (hi - lo) * ((i as f64) * phi).fract()).chain([lo, hi])
    }

    #[test]
    fn exp_is_within_one_ulp_of_the_library() {
        let mut worst = 0;
        for (lo, hi, n) in
            [(-1.0, 1.0, 400_000), (-30.0, 30.0, 400_000), (-708.0, 709.7, 400_000), (-1e-9, 1e-9, 50_000)]
        {
            for x in grid(lo, hi, n) {
                let (got, want) = (lanes(exp, x), crate::math::exp(x));
                let d = ulps(got, want);
                worst = worst.max(d);
                assert!(d <= 1, "exp({x:e}) = {got:e}, library {want:e}");
            }
        }
        assert!(worst <= 1);
    }

    #[test]
    fn exp_at_the_ends_of_its_range() {
        assert_eq!(lanes(exp, 0.0), 1.0);
        assert_eq!(lanes(exp, -0.0), 1.0);
        assert_eq!(lanes(exp, f64::NEG_INFINITY), 0.0);
        assert_eq!(lanes(exp, -746.0), 0.0);
        assert_eq!(lanes(exp, f64::INFINITY), f64::INFINITY);
        assert_eq!(lanes(exp, 709.8), f64::INFINITY);
        assert_eq!(lanes(exp, 1e300), f64::INFINITY);
        assert!(lanes(exp, f64::NAN).is_nan());
        // The subnormals: the factors' second product rounds once, as the library's does.
        for x in grid(-745.0, -708.5, 20_000) {
            let (got, want) = (lanes(exp, x), crate::math::exp(x));
            assert!((got - want).abs() <= f64::from_bits(1), "exp({x}) = {got:e}, library {want:e}");
        }
        let near_max = lanes(exp, 709.78);
        assert!(near_max.is_finite() && ulps(near_max, crate::math::exp(709.78)) <= 1);
    }

    #[test]
    fn tanh_is_within_three_ulps_of_the_library() {
        for (lo, hi, n) in [(-1e-6, 1e-6, 50_000), (-0.5, 0.5, 400_000), (-5.0, 5.0, 400_000), (-40.0, 40.0, 200_000)] {
            for x in grid(lo, hi, n) {
                let (got, want) = (lanes(tanh, x), crate::math::tanh(x));
                assert!(ulps(got, want) <= 3, "tanh({x:e}) = {got:e}, library {want:e}");
            }
        }
        for x in [0.0, -0.0, 1e-300, -1e-300, f64::MIN_POSITIVE, 5e-324] {
            assert_eq!(lanes(tanh, x).to_bits(), x.to_bits(), "tanh({x:e})");
        }
        assert_eq!(lanes(tanh, f64::INFINITY), 1.0);
        assert_eq!(lanes(tanh, f64::NEG_INFINITY), -1.0);
        assert_eq!(lanes(tanh, 800.0), 1.0);
        assert!(lanes(tanh, f64::NAN).is_nan());
    }

    /// `exp` of four arguments and `tanh` of three, side by side (two vectors of four lanes), on the
    /// lanes `l`, by [`super::exp_tanh_g`] (`INTERLEAVED`, with `exp` of the first argument again in
    /// the tanh's spare lane, which must equal the first lane) or by [`super::exp`] and [`super::tanh`].
    /// The fourth lane repeats the third (a constant there would have the upper half zeroed by a `vmovq`
    /// that valgrind 3.19, which measures the instruction counts, cannot decode).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    fn exp_tanh<L: Lanes, const INTERLEAVED: bool>(
        l: L,
        exp_args: [f64; 4],
        [t0, t1, t2]: [f64; 3],
    ) -> ([f64; 4], [f64; 3]) {
        let (x, y) = (l.load(exp_args), l.load([t0, t1, t2, t2]));
        let (e, t) = if INTERLEAVED {
            let (e, t, eg) = super::exp_tanh_g(l, x, y, exp_args[0]);
            let [_, e1, e2, e3] = l.store(e);
            (l.load([eg, e1, e2, e3]), t)
        } else {
            (super::exp(l, x), super::tanh(l, y))
        };
        let [a, b, c, d] = l.store(t);
        assert_eq!(c.to_bits(), d.to_bits(), "the fourth lane is a copy of the third");
        (l.store(e), [a, b, c])
    }

    /// The AVX2 path (where the machine has it) gives the bits of the baseline one, and the interleaved
    /// `exp_tanh` those of `exp` and `tanh` apart.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let Some(v3) = pulp::x86::V3::try_new() else { return };
        let special = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, 5e-324, -1e-300, 0.5, -0.0, 3.0];
        let xs: Vec<f64> = grid(-750.0, 750.0, 20_000).chain(grid(-3.0, 3.0, 20_000)).chain(special).collect();
        for w in xs.windows(7) {
            let (e, t) = ([w[0], w[1], w[2], w[3]], [w[4], w[5], w[6]]);
            let base = (exp(f64x4::from(e)).to_array(), tanh(f64x4::from([t[0], t[1], t[2], 0.0])).to_array());
            let (ve, vt) = v3.vectorize(|| exp_tanh::<_, false>(v3, e, t));
            let (vie, vit) = v3.vectorize(|| exp_tanh::<_, true>(v3, e, t));
            let (se, st) = exp_tanh::<_, false>(Sse2, e, t);
            let (sie, sit) = exp_tanh::<_, true>(Sse2, e, t);
            let want_t = [base.1[0], base.1[1], base.1[2]].map(f64::to_bits);
            for got in [se, ve, sie, vie] {
                assert_eq!(got.map(f64::to_bits), base.0.map(f64::to_bits));
            }
            for got in [st, vt, sit, vit] {
                assert_eq!(got.map(f64::to_bits), want_t);
            }
        }
    }
}
