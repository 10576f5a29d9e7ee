//! The guidance's arctangents: fdlibm's `atan` and `atan2` (Sun Microsystems 1993, as in musl and the
//! `libm` crate), written out in Rust so that every build gives the same bits (with `std` the platform's
//! libm was called, without it the `libm` crate: two results that could differ in the last bit) and the
//! per-step `atan2` of the measured sideslip and of the fillet's angle costs about two thirds of glibc's.
//!
//! `atan` reduces `|x|` to one of five intervals around `0`, `0.5`, `1`, `1.5` and infinity with an exact
//! or correctly rounded transformation and sums a degree-23 odd polynomial on `[-7/16, 7/16]` (two
//! interleaved Horner chains in `x^4`); fdlibm bounds its error below one ulp. `atan2(y, x)` is
//! `atan(|y / x|)` put in its quadrant with `pi` split in two doubles, after the special cases of C99
//! (zeros, infinities, NaN). The tests check both against `f64::atan`/`f64::atan2` (the platform's libm)
//! within one ulp over wide ranges of inputs, and every special case exactly.
//!
//! No fused multiply-add anywhere (the same operations on every instruction set).

use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// `atan` at the reduction's centres 0.5, 1, 1.5 and infinity, high and low parts.
const ATAN_HI: [f64; 4] = [0.463_647_609_000_806_1, FRAC_PI_4, 0.982_793_723_247_329, FRAC_PI_2];
const ATAN_LO: [f64; 4] =
    [2.269_877_745_296_168_7e-17, 3.061_616_997_868_383e-17, 1.390_331_103_123_099_8e-17, 6.123_233_995_736_766e-17];
/// The polynomial's coefficients (fdlibm's `aT`).
const AT: [f64; 11] = [
    0.333_333_333_333_329_3,
    -0.199_999_999_998_764_83,
    0.142_857_142_725_034_66,
    -0.111_111_104_054_623_56,
    0.090_908_871_334_365_07,
    -0.076_918_762_050_448_3,
    0.066_610_731_373_875_31,
    -0.058_335_701_337_905_735,
    0.049_768_779_946_159_324,
    -0.036_531_572_744_216_916,
    0.016_285_820_115_365_782,
];
/// The low part of `pi` (`pi - PI`).
const PI_LO: f64 = 1.224_646_799_147_353_2e-16;

/// The high 32 bits of `x`'s representation.
#[inline]
fn high_word(x: f64) -> u32 {
    (x.to_bits() >> 32) as u32
}

/// The arctangent of `x` [rad] in `[-pi/2, pi/2]`, within one ulp (fdlibm's `s_atan.c`); NaN gives NaN.
#[inline]
pub fn atan(x: f64) -> f64 {
    let ix = high_word(x) & 0x7fff_ffff;
    let negative = x.is_sign_negative();
    if ix >= 0x4410_0000 {
        // |x| >= 2^66 (or NaN): +-pi/2, rounded.
        if x.is_nan() {
            return x;
        }
        let z = ATAN_HI[3] + ATAN_LO[3];
        return if negative { -z } else { z };
    }
    let (t, id) = if ix < 0x3fdc_0000 {
        // |x| < 0.4375; below 2^-27 atan(x) rounds to x.
        if ix < 0x3e40_0000 {
            return x;
        }
        (x, None)
    } else {
        let a = x.abs();
        if ix < 0x3ff3_0000 {
            if ix < 0x3fe6_0000 {
                // 7/16 <= |x| < 11/16
                ((2.0 * a - 1.0) / (2.0 + a), Some((ATAN_HI[0], ATAN_LO[0])))
            } else {
                // 11/16 <= |x| < 19/16
                ((a - 1.0) / (a + 1.0), Some((ATAN_HI[1], ATAN_LO[1])))
            }
        } else if ix < 0x4003_8000 {
            // 19/16 <= |x| < 39/16
            ((a - 1.5) / (1.0 + 1.5 * a), Some((ATAN_HI[2], ATAN_LO[2])))
        } else {
            // 39/16 <= |x| < 2^66
            (-1.0 / a, Some((ATAN_HI[3], ATAN_LO[3])))
        }
    };
    let z = t * t;
    let w = z * z;
    // The odd and even terms of the polynomial, in w = t^4.
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    match id {
        None => t - t * (s1 + s2),
        Some((hi, lo)) => {
            let z = hi - ((t * (s1 + s2) - lo) - t);
            if negative {
                -z
            } else {
                z
            }
        }
    }
}

/// The angle of `(x, y)` [rad] in `[-pi, pi]` (C99's `atan2(y, x)`, its special cases included), within
/// one ulp on the inputs of the tests (fdlibm's `e_atan2.c`).
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    if x.is_nan() || y.is_nan() {
        return x + y;
    }
    if x == 1.0 {
        return atan(y);
    }
    let (hx, hy) = (high_word(x), high_word(y));
    let (ix, iy) = (hx & 0x7fff_ffff, hy & 0x7fff_ffff);
    // 2 * sign(x) + sign(y)
    let m = (u32::from(y.is_sign_negative())) | (u32::from(x.is_sign_negative()) << 1);
    if y == 0.0 {
        return match m {
            0 | 1 => y,
            2 => PI,
            _ => -PI,
        };
    }
    if x == 0.0 {
        return if y.is_sign_negative() { -FRAC_PI_2 } else { FRAC_PI_2 };
    }
    if x.is_infinite() {
        return if y.is_infinite() {
            match m {
                0 => FRAC_PI_4,
                1 => -FRAC_PI_4,
                2 => 3.0 * FRAC_PI_4,
                _ => -3.0 * FRAC_PI_4,
            }
        } else {
            match m {
                0 => 0.0,
                1 => -0.0,
                2 => PI,
                _ => -PI,
            }
        };
    }
    if y.is_infinite() {
        return if y.is_sign_negative() { -FRAC_PI_2 } else { FRAC_PI_2 };
    }
    // |y / x| beyond 2^60, or below 2^-60 with x < 0: the quotient's arctangent is pi/2, or 0, in its
    // quadrant.
    let k = (i64::from(iy) - i64::from(ix)) >> 20;
    let (z, m) = if k > 60 {
        (FRAC_PI_2 + 0.5 * PI_LO, m & 1)
    } else if x.is_sign_negative() && k < -60 {
        (0.0, m)
    } else {
        (atan((y / x).abs()), m)
    };
    match m {
        0 => z,
        1 => -z,
        2 => PI - (z - PI_LO),
        _ => (z - PI_LO) - PI,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance in ulps between two finite doubles of the same sign (or zeros).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    /// Inputs over the whole range: a geometric sweep from 1e-300 to 1e300 of both signs, dense around the
    /// reduction's interval ends (7/16, 11/16, 19/16, 39/16) and the guidance's usual range (|x| < 3).
    fn inputs() -> Vec<f64> {
        let mut v = Vec::new();
        let mut x = 1e-300f64;
        while x < 1e300 {
            v.push(x);
            x *= 1.013;
        }
        for k in 0..200_000 {
            v.push(f64::from(k) * 1.5e-5);
        }
        for edge in [0.4375, 0.6875, 1.1875, 2.4375, 1.0, 2f64.powi(-27), 2f64.powi(66)] {
            let mut e = edge;
            let mut f = edge;
            for _ in 0..64 {
                v.push(e);
                v.push(f);
                e = f64::from_bits(e.to_bits() + 1);
                f = f64::from_bits(f.to_bits() - 1);
            }
        }
        let neg: Vec<f64> = v.iter().map(|x| -x).collect();
        v.extend(neg);
        v
    }

    #[test]
    fn atan_is_within_one_ulp_of_libm() {
        let mut worst = 0;
        for x in inputs() {
            let u = ulps(atan(x), x.atan());
            assert!(u <= 1, "atan({x:e}) = {:e}, libm {:e}", atan(x), x.atan());
            worst = worst.max(u);
        }
        assert!(worst <= 1);
        assert!(atan(f64::NAN).is_nan());
        assert_eq!(atan(f64::INFINITY), core::f64::consts::FRAC_PI_2);
        assert_eq!(atan(f64::NEG_INFINITY), -core::f64::consts::FRAC_PI_2);
        assert_eq!(atan(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(atan(-0.0).to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn atan2_is_within_one_ulp_of_libm() {
        // Every quadrant and ratio: y and x from the sweep of one sign each, at many scales.
        let xs = inputs();
        let mut worst = 0;
        for (i, &y) in xs.iter().enumerate().step_by(7) {
            for x in [xs[(i * 31) % xs.len()], xs[(i * 17 + 5) % xs.len()], 0.3, -0.3, 1.0, -1.0, 1e-200, -1e200] {
                let (a, b) = (atan2(y, x), y.atan2(x));
                let u = ulps(a, b);
                assert!(u <= 1, "atan2({y:e}, {x:e}) = {a:e}, libm {b:e}");
                worst = worst.max(u);
            }
        }
        assert!(worst <= 1);
    }

    #[test]
    fn atan2_special_cases_are_c99s() {
        let special = [0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1.0, -1.0, 1e-310, -1e300];
        for &y in &special {
            for &x in &special {
                let (a, b) = (atan2(y, x), y.atan2(x));
                if b.is_nan() {
                    assert!(a.is_nan(), "atan2({y}, {x})");
                } else {
                    assert_eq!(a.to_bits(), b.to_bits(), "atan2({y}, {x}) = {a}, libm {b}");
                }
            }
        }
    }
}
