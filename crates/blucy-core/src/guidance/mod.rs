//! Guidance: the waypoint path and line-of-sight look-ahead guidance (eqs 8-20).

pub(crate) mod atan;
pub mod drift;
pub mod fillet;
pub mod los;
pub mod path;

/// [`crate::math::ssa`], with the angles already in `(-pi, pi]` returned as they are first (the same
/// value: `angle % 2 pi` is `angle` there) without the remainder's division.
#[inline]
pub(crate) fn wrap_angle(angle: f64) -> f64 {
    // |angle| < pi: in (-pi, pi]; ssa gives pi for +-pi and passes NaN through, as for the rest.
    if angle.abs() < core::f64::consts::PI {
        angle
    } else {
        crate::math::ssa(angle)
    }
}
