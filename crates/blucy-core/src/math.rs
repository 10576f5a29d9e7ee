//! Small maths helpers shared by every module: the skew-symmetric matrix `S(a)` (Fossen 2021, eq 2.10,
//! `Smtrx` in the MSS toolbox), angle wrapping (`ssa`), saturation, and floating-point functions that work
//! with or without `std` (through `libm`), and the sines and cosines of three angles side by side
//! ([`sin_cos3`]).

use nalgebra::{Matrix3, Vector3};

mod sincos;
pub use sincos::sin_cos3;
pub(crate) use sincos::sin_cos3_on;

macro_rules! float_fn {
    ($(#[$doc:meta] $name:ident),* $(,)?) => {$(
        #[$doc]
        #[inline]
        pub fn $name(x: f64) -> f64 {
            #[cfg(feature = "std")]
            { x.$name() }
            #[cfg(not(feature = "std"))]
            { libm::$name(x) }
        }
    )*};
}

float_fn!(
    /// Sine.
    sin,
    /// Cosine.
    cos,
    /// Tangent.
    tan,
    /// Hyperbolic tangent.
    tanh,
    /// Exponential.
    exp,
    /// Square root.
    sqrt,
    /// Arc tangent.
    atan,
    /// Arc sine.
    asin,
    /// Arc cosine.
    acos,
);

/// Four-quadrant arc tangent of `y / x`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        y.atan2(x)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::atan2(y, x)
    }
}

/// `x` raised to the real power `y`.
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.powf(y)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::pow(x, y)
    }
}

/// Natural logarithm.
#[inline]
pub fn ln(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.ln()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::log(x)
    }
}

/// `x` raised to the integer power `n` (by repeated multiplication, exact for the small powers of the
/// propeller polynomials).
#[inline]
pub fn powi(x: f64, n: u32) -> f64 {
    let mut r = 1.0;
    let mut i = 0;
    while i < n {
        r *= x;
        i += 1;
    }
    r
}

/// Smallest signed angle: wraps `angle` to the half-open interval `(-pi, pi]` (`ssa` in Fossen's MSS).
///
/// Unlike the common `(a + pi) % (2 pi) - pi`, `+pi` stays `+pi` and the result is idempotent.
#[inline]
pub fn ssa(angle: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    if !angle.is_finite() {
        return angle;
    }
    let mut a = angle % TAU; // in (-2pi, 2pi)
    if a > PI {
        a -= TAU;
    } else if a <= -PI {
        a += TAU;
    }
    a
}

/// Saturates `x` to `[lo, hi]` (NaN passes through, so that a diverging state is detected, not hidden).
#[inline]
pub fn sat(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// Skew-symmetric matrix `S(a)` with `S(a) b = a x b` (Fossen 2021, eq 2.10; `Smtrx` in MSS).
#[inline]
pub fn smtrx(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn ssa_keeps_pi_and_is_idempotent() {
        assert_eq!(ssa(PI), PI);
        assert_eq!(ssa(-PI), PI);
        assert!((ssa(3.0 * PI) - PI).abs() < 1e-12);
        for k in -50..50 {
            let a = f64::from(k) * 0.37;
            let w = ssa(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert_eq!(ssa(w), w);
            assert!(
                ((a - w) / core::f64::consts::TAU).fract().abs() < 1e-9
                    || ((a - w) / core::f64::consts::TAU).fract().abs() > 1.0 - 1e-9
            );
        }
    }

    #[test]
    fn smtrx_is_cross_product() {
        let a = Vector3::new(0.3, -1.2, 2.0);
        let b = Vector3::new(-0.7, 0.4, 1.1);
        assert!((smtrx(&a) * b - a.cross(&b)).norm() < 1e-15);
        assert!((smtrx(&a) + smtrx(&a).transpose()).norm() == 0.0);
    }
}
