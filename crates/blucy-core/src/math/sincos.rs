//! The sines and cosines of three angles evaluated side by side (one 4-lane vector, the fourth lane idle).
//!
//! The per-step path needs `sin` and `cos` of the three Euler angles at every RK4 stage (`R(Theta)`,
//! `T(Theta)`, the restoring forces; Fossen 2021, eqs 2.18, 2.28, 4.6): six calls of the scalar `libm`
//! functions, each with its own argument reduction and branches. Here the three angles go through the
//! same steps in the lanes of one vector:
//!
//! - the argument reduction `x = n pi/2 + (y0 + y1)` of fdlibm's `__rem_pio2` for medium arguments:
//!   `n = rint(x 2/pi)`, then Cody-Waite with `pi/2` in three parts (33 + 33 + 53 bits), the reduced
//!   argument as the double-double `y0 + y1`, good to about 118 bits (its "second round"), in every lane;
//! - fdlibm's minimax kernels `__kernel_sin(y0, y1)` and `__kernel_cos(y0, y1)` on `|y| <= pi/4` (errors
//!   below one ulp; the coefficients are fdlibm's, Sun Microsystems 1993, in musl's evaluation order);
//! - the quadrant `n mod 4` as selects between the two kernels and their negatives.
//!
//! The operations are plain IEEE additions and multiplications (no fused multiply-add), so the results
//! are the same on every target and instruction set ([`Lanes`]: SSE2 pairs or one AVX2 register), with or
//! without `std`. A lane whose argument is beyond `|x| < 2^20` (where `n pi/2` in two 33-bit parts is no
//! longer exact), is not finite, or lies so close to a multiple of `pi/2` that the reduction cancels more
//! than 45 bits (where fdlibm takes a third round) is evaluated by the scalar [`super::sin`] and
//! [`super::cos`] instead. The results are within one ulp of the platform's `libm` (tested over wide
//! ranges); they are not always its bits.

use crate::control::lanes::{Lanes, Sse2};

/// `2 / pi` rounded to a double.
const INV_PIO2: f64 = core::f64::consts::FRAC_2_PI; // 0x3FE45F306DC9C883
/// The first 33 bits of `pi / 2`.
const PIO2_1: f64 = 1.5707963267341256; // 0x3FF921FB54400000
/// The next 33 bits of `pi / 2`.
const PIO2_2: f64 = 6.077100506303966e-11; // 0x3DD0B4611A600000
/// `pi / 2 - PIO2_1 - PIO2_2` rounded to a double.
const PIO2_2T: f64 = 2.0222662487959506e-21; // 0x3BA3198A2E037073
/// `1.5 * 2^52`: adding and subtracting it rounds a double of magnitude below `2^51` to an integer
/// (to nearest, ties to even).
const TO_INT: f64 = 6_755_399_441_055_744.0;
/// Below this magnitude `n < 2^20`, so `n PIO2_1` and `n PIO2_2` are exact (33-bit parts).
const MEDIUM: f64 = 1_048_576.0;
/// A reduced argument below `|x|` times this has cancelled more than the reduction's margin allows.
const CANCELLED: f64 = 2.842_170_943_040_401e-14; // 2^-45

// fdlibm's __kernel_sin coefficients.
const S1: f64 = -0.16666666666666632; // 0xBFC5555555555549
const S2: f64 = 0.00833333333332249; // 0x3F8111111110F8A6
const S3: f64 = -0.0001984126982985795; // 0xBF2A01A019C161D5
const S4: f64 = 2.7557313707070068e-6; // 0x3EC71DE357B1FE7D
const S5: f64 = -2.5050760253406863e-8; // 0xBE5AE5E68A2B9CEB
const S6: f64 = 1.58969099521155e-10; // 0x3DE5D93A5ACFD57C
                                      // fdlibm's __kernel_cos coefficients.
const C1: f64 = 0.0416666666666666; // 0x3FA555555555554C
const C2: f64 = -0.001388888888887411; // 0xBF56C16C16C15177
const C3: f64 = 2.480158728947673e-5; // 0x3EFA01A019CB1590
const C4: f64 = -2.7557314351390663e-7; // 0xBE927E4F809C52AD
const C5: f64 = 2.087572321298175e-9; // 0x3E21EE9EBDB4B1C4
const C6: f64 = -1.1359647557788195e-11; // 0xBDA8FAE9BE8838D4

/// `(sin x_i, cos x_i)` for the three values of `x`, within one ulp of [`super::sin`] and
/// [`super::cos`].
///
/// On x86-64 with AVX2 (detected at run time, with `std`) the same operations run on one 256-bit
/// register (`pulp`'s dispatch; the same results to the bit, tested).
pub fn sin_cos3(x: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if let Some(simd) = pulp::x86::V3::try_new() {
        return simd.vectorize(
            #[inline(always)]
            move || sin_cos3_on(simd, x),
        );
    }
    sin_cos3_on(Sse2, x)
}

/// [`sin_cos3`] on the lanes `l` (for callers already dispatched to an instruction set).
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
pub(crate) fn sin_cos3_on<L: Lanes>(l: L, x: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let c = |v: f64| l.splat(v);
    let add = |a, b| l.add(a, b);
    let sub = |a, b| l.sub(a, b);
    let mul = |a, b| l.mul(a, b);
    let xv = l.load([x[0], x[1], x[2], 0.0]);
    // fdlibm __rem_pio2, medium arguments: n = rint(x 2/pi), x - n pi/2 in two rounds.
    let f_n = sub(add(mul(xv, c(INV_PIO2)), c(TO_INT)), c(TO_INT));
    let t = sub(xv, mul(f_n, c(PIO2_1)));
    let w = mul(f_n, c(PIO2_2));
    let r = sub(t, w);
    let w = sub(mul(f_n, c(PIO2_2T)), sub(sub(t, r), w));
    let y0 = sub(r, w);
    let y1 = sub(sub(r, y0), w);
    // fdlibm __kernel_sin(y0, y1, 1) and __kernel_cos(y0, y1).
    let z = mul(y0, y0);
    let zz = mul(z, z);
    let rs = add(add(c(S2), mul(z, add(c(S3), mul(z, c(S4))))), mul(mul(z, zz), add(c(S5), mul(z, c(S6)))));
    let v = mul(z, y0);
    let ks = sub(y0, sub(sub(mul(z, sub(mul(c(0.5), y1), mul(v, rs))), y1), mul(v, c(S1))));
    let rc = add(
        mul(z, add(c(C1), mul(z, add(c(C2), mul(z, c(C3)))))),
        mul(mul(zz, zz), add(c(C4), mul(z, add(c(C5), mul(z, c(C6)))))),
    );
    let hz = mul(c(0.5), z);
    let wc = sub(c(1.0), hz);
    let kc = add(wc, add(sub(sub(c(1.0), wc), hz), sub(mul(z, rc), mul(y0, y1))));
    // The quadrant: m = n - 4 rint(n / 4) in {-2, -1, 0, 1, 2} is n mod 4 up to the sign of 2 (a tie
    // rounds to even). sin x = [ks, kc, -ks, -kc][n mod 4], cos x = [kc, -ks, -kc, ks][n mod 4].
    let m = sub(f_n, mul(sub(add(mul(f_n, c(0.25)), c(TO_INT)), c(TO_INT)), c(4.0)));
    let odd = l.eq(l.abs(m), c(1.0));
    let negate = l.or(l.lt(c(1.5), m), l.lt(m, c(-0.5)));
    let s = l.select(odd, kc, ks);
    let co = l.select(odd, l.neg(ks), kc);
    let s = l.store(l.select(negate, l.neg(s), s));
    let co = l.store(l.select(negate, l.neg(co), co));
    // Lanes the reduction does not cover: not finite, too large, or cancelled too far.
    let ax = l.abs(xv);
    let uncovered = l.or(l.not_finite(xv), l.or(l.le(c(MEDIUM), ax), l.lt(l.abs(y0), mul(ax, c(CANCELLED)))));
    // One bit per lane (the idle fourth lane, `x = 0`, is always covered): the common case is one test.
    let fallback = l.bits(uncovered);
    let mut out = ([s[0], s[1], s[2]], [co[0], co[1], co[2]]);
    if fallback != 0 {
        for (i, ((si, ci), &xi)) in out.0.iter_mut().zip(out.1.iter_mut()).zip(&x).enumerate() {
            if fallback >> i & 1 != 0 {
                *si = super::sin(xi);
                *ci = super::cos(xi);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{ulps, unit, xorshift};

    fn check(x: [f64; 3]) {
        let (s, c) = sin_cos3(x);
        for i in 0..3 {
            let (es, ec) = (crate::math::sin(x[i]), crate::math::cos(x[i]));
            assert!(ulps(s[i], es) <= 1, "sin({:e}) = {:e}, libm {es:e}", x[i], s[i]);
            assert!(ulps(c[i], ec) <= 1, "cos({:e}) = {:e}, libm {ec:e}", x[i], c[i]);
        }
    }

    #[test]
    fn special_values() {
        let (s, c) = sin_cos3([0.0, -0.0, f64::NAN]);
        assert_eq!(s[0].to_bits(), 0.0f64.to_bits());
        assert_eq!(s[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!((c[0], c[1]), (1.0, 1.0));
        assert!(s[2].is_nan() && c[2].is_nan());
        let (s, c) = sin_cos3([f64::INFINITY, f64::NEG_INFINITY, 1e300]);
        assert!(s[0].is_nan() && c[0].is_nan() && s[1].is_nan() && c[1].is_nan());
        assert_eq!((s[2], c[2]), (crate::math::sin(1e300), crate::math::cos(1e300)));
        // Tiny and subnormal arguments: sin x = x, cos x = 1.
        let (s, c) = sin_cos3([1e-300, -5e-324, 1e-9]);
        assert_eq!((s[0], s[1], c[0], c[1]), (1e-300, -5e-324, 1.0, 1.0));
        assert!(ulps(s[2], 1e-9) <= 1);
        check([f64::MIN_POSITIVE, -f64::MIN_POSITIVE / 3.0, f64::MAX]);
        check([-f64::MAX, 1e-30, -1e-12]);
    }

    #[test]
    fn near_the_multiples_of_half_pi() {
        // The doubles nearest k pi/2 (the reduction's hardest cases), and their neighbours.
        for k in -400_i32..=400 {
            let x = f64::from(k) * core::f64::consts::FRAC_PI_2;
            let up = f64::from_bits(x.to_bits() + 1);
            let down = f64::from_bits(x.to_bits().saturating_sub(1));
            check([x, up, down]);
        }
        // Around the edge of the reduction's range and beyond it: the scalar functions.
        let below = f64::from_bits(MEDIUM.to_bits() - 1);
        check([below, -below, MEDIUM]);
        check([-MEDIUM * 3.0, 1e15, -1e22]);
    }

    #[test]
    fn wide_ranges_stay_within_one_ulp() {
        let mut next = xorshift(0x2545_F491_4F6C_DD1D);
        for _ in 0..20_000 {
            let (a, b, c) = (next(), next(), next());
            // An attitude, a medium argument up to 2^20 and beyond it, a magnitude from 2^-60 to 2^40.
            let sign = if c & 1 == 0 { 1.0 } else { -1.0 };
            check([14.0 * unit(a) - 7.0, 2.2e6 * unit(b) - 1.1e6, sign * (100.0 * unit(c) - 60.0).exp2()]);
        }
    }

    /// The AVX2 and SSE2 evaluations give the same bits, over attitudes, wide ranges, the multiples of
    /// `pi / 2` and special values.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    #[test]
    fn avx2_gives_the_bits_of_sse2() {
        let Some(v3) = pulp::x86::V3::try_new() else { return };
        let bits = |(s, c): ([f64; 3], [f64; 3])| (s.map(f64::to_bits), c.map(f64::to_bits));
        let mut next = xorshift(0x9E37_79B9_7F4A_7C15);
        for k in 0..20_000 {
            let (a, b, c) = (next(), next(), next());
            let x = match k % 4 {
                0 => [14.0 * unit(a) - 7.0, 4.0 * unit(b) - 2.0, 200.0 * unit(c) - 100.0],
                1 => [f64::from_bits(a), f64::from_bits(b), f64::from_bits(c)],
                2 => [(unit(a) * 2e6 - 1e6).round() * core::f64::consts::FRAC_PI_2, 1e-300 * unit(b), -0.0],
                _ => [f64::NAN, f64::INFINITY, 2e6 * unit(c) - 1e6],
            };
            assert_eq!(bits(v3.vectorize(|| sin_cos3_on(v3, x))), bits(sin_cos3_on(Sse2, x)), "{x:?}");
        }
    }

    #[test]
    fn the_lanes_are_independent() {
        // An uncovered lane next to covered ones leaves them as they are alone.
        let (s, c) = sin_cos3([0.3, 1e10, -2.0]);
        let (s1, c1) = sin_cos3([0.3, 0.5, -2.0]);
        assert_eq!((s[0], s[2], c[0], c[2]), (s1[0], s1[2], c1[0], c1[2]));
    }
}
