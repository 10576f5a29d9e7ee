//! The three-lane sine and cosine of the attitude (`math::sin_cos3`) against the scalar `libm` functions:
//! within one ulp over the attitudes a vehicle takes, over the whole reduction range, at tiny and huge
//! magnitudes (subnormal to near the largest double, both signs) and for arbitrary bit patterns (NaN,
//! infinities, subnormals, zeros of either sign).
//!
//! Number of cases: `BLUCY_PROPTEST_CASES` (default 640, each case is three evaluations). Shrunk
//! counterexamples are persisted in `proptest-regressions/prop_sincos.txt` and replayed first on every run.

use blucy_core::math::{cos, sin, sin_cos3};
use proptest::prelude::*;

mod common;
use common::config;

const REGRESSIONS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/proptest-regressions/prop_sincos.txt");

/// The distance in units in the last place between two doubles (0 for equal values, both NaN included).
fn ulps(a: f64, b: f64) -> u64 {
    if a == b || (a.is_nan() && b.is_nan()) {
        return 0;
    }
    // The bits as an order-preserving unsigned key (negatives reversed below the positives).
    let key = |x: f64| {
        let bits = x.to_bits();
        if bits >> 63 == 1 {
            !bits
        } else {
            bits | (1 << 63)
        }
    };
    key(a).abs_diff(key(b))
}

fn within_one_ulp(x: [f64; 3]) -> Result<(), TestCaseError> {
    let (s, c) = sin_cos3(x);
    for i in 0..3 {
        let (es, ec) = (sin(x[i]), cos(x[i]));
        prop_assert!(ulps(s[i], es) <= 1, "sin({:e}) = {:e}, libm {:e}", x[i], s[i], es);
        prop_assert!(ulps(c[i], ec) <= 1, "cos({:e}) = {:e}, libm {:e}", x[i], c[i], ec);
    }
    Ok(())
}

/// Arguments near the multiples of `pi / 2`, where the reduction cancels.
fn near_half_pi() -> impl Strategy<Value = f64> {
    ((-100_000i32..100_000), -1e-6..1e-6_f64).prop_map(|(k, d)| f64::from(k) * core::f64::consts::FRAC_PI_2 + d)
}

proptest! {
    #![proptest_config(config(640, REGRESSIONS))]

    #[test]
    fn attitudes(phi in -7.0..7.0_f64, theta in -2.0..2.0_f64, psi in -100.0..100.0_f64) {
        within_one_ulp([phi, theta, psi])?;
    }

    #[test]
    fn the_whole_reduction_range(a in -1.1e6..1.1e6_f64, k in near_half_pi(), e in -80.0..25.0_f64) {
        within_one_ulp([a, k, -e.exp2()])?;
    }

    #[test]
    fn tiny_and_huge_magnitudes(a in -1074.0..-60.0_f64, b in 20.0..1023.0_f64, c in -1.0e18..1.0e18_f64) {
        within_one_ulp([a.exp2(), -b.exp2(), c])?;
    }

    #[test]
    fn any_bits(a in any::<u64>(), b in any::<u64>(), c in any::<u64>()) {
        within_one_ulp([f64::from_bits(a), f64::from_bits(b), f64::from_bits(c)])?;
    }
}
