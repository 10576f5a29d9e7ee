//! Euler-angle kinematics (Fossen 2021, §2.2.1): the rotation matrix `R(Theta)` from body to NED (eq 2.18),
//! the angular-velocity transformation `T(Theta)` (eq 2.28), and the 6-DOF transformation
//! `J(eta) = diag(R, T)` of `eta_dot = J(eta) nu` (eq 2.40, the paper's eq 3a).
//!
//! ZYX convention: `Theta = [phi, theta, psi]` (roll, pitch, yaw). `T` is singular at `theta = ±90°`; there
//! the functions return non-finite numbers (no panic), which the simulation detects as divergence.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::control::lanes::{Lanes, Sse2};
use crate::math::{cos, sin, sin_cos3_on};

/// The sines and cosines of the three Euler angles, computed once and shared by every quantity that needs
/// them (`R`, `T`, the restoring forces) on the per-step path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerTrig {
    /// `sin(phi)`.
    pub sphi: f64,
    /// `cos(phi)`.
    pub cphi: f64,
    /// `sin(theta)`.
    pub sth: f64,
    /// `cos(theta)`.
    pub cth: f64,
    /// `sin(psi)`.
    pub spsi: f64,
    /// `cos(psi)`.
    pub cpsi: f64,
}

impl EulerTrig {
    /// Evaluates the six trigonometric functions of `(phi, theta, psi)`.
    #[inline]
    pub fn new(phi: f64, theta: f64, psi: f64) -> Self {
        Self { sphi: sin(phi), cphi: cos(phi), sth: sin(theta), cth: cos(theta), spsi: sin(psi), cpsi: cos(psi) }
    }

    /// [`EulerTrig::new`] with the three angles side by side ([`crate::math::sin_cos3`]: within one ulp of the scalar
    /// `sin` and `cos`, the same bits on every instruction set): what the plant's per-step path uses.
    pub fn side_by_side(phi: f64, theta: f64, psi: f64) -> Self {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            return simd.vectorize(
                #[inline(always)]
                move || Self::side_by_side_on(simd, phi, theta, psi),
            );
        }
        Self::side_by_side_on(Sse2, phi, theta, psi)
    }

    /// [`EulerTrig::side_by_side`] on the lanes `l` (for a caller already dispatched to an instruction
    /// set).
    #[allow(clippy::inline_always)] // the plant's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    pub(crate) fn side_by_side_on<L: Lanes>(l: L, phi: f64, theta: f64, psi: f64) -> Self {
        let ([sphi, sth, spsi], [cphi, cth, cpsi]) = sin_cos3_on(l, [phi, theta, psi]);
        Self { sphi, cphi, sth, cth, spsi, cpsi }
    }

    /// The trigonometric functions of the attitude part `eta[3..6]` of `eta = [x, y, z, phi, theta, psi]`.
    #[inline]
    pub fn from_eta(eta: &Vector6<f64>) -> Self {
        // Fields w, a, b of a 6-vector are its entries 3, 4, 5 (checked-free access).
        Self::new(eta.w, eta.a, eta.b)
    }

    /// `R(Theta)`, body to NED, ZYX (Fossen 2021, eq 2.18).
    #[inline]
    pub fn rotation(&self) -> Matrix3<f64> {
        let Self { sphi, cphi, sth, cth, spsi, cpsi } = *self;
        Matrix3::new(
            cpsi * cth,
            -spsi * cphi + cpsi * sth * sphi,
            spsi * sphi + cpsi * cphi * sth,
            spsi * cth,
            cpsi * cphi + sphi * sth * spsi,
            -cpsi * sphi + sth * spsi * cphi,
            -sth,
            cth * sphi,
            cth * cphi,
        )
    }

    /// `T(Theta)` with `Theta_dot = T(Theta) omega` (Fossen 2021, eq 2.28); singular at `cos(theta) = 0`.
    #[inline]
    pub fn t_theta(&self) -> Matrix3<f64> {
        let Self { sphi, cphi, sth, cth, .. } = *self;
        let tth = sth / cth;
        Matrix3::new(1.0, sphi * tth, cphi * tth, 0.0, cphi, -sphi, 0.0, sphi / cth, cphi / cth)
    }

    /// The NED down axis in body coordinates, `R^T e_z = [-s theta, c theta s phi, c theta c phi]` (the third
    /// row of eq 2.18): the direction in which weight acts on the body (Fossen 2021, eq 4.5).
    #[inline]
    pub fn down_in_body(&self) -> Vector3<f64> {
        Vector3::new(-self.sth, self.cth * self.sphi, self.cth * self.cphi)
    }
}

/// Rotation matrix `R(Theta)` from body to NED for ZYX Euler angles (Fossen 2021, eq 2.18).
#[inline]
pub fn rotation(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    EulerTrig::new(phi, theta, psi).rotation()
}

/// `R(Theta)^T v`: a NED vector (the water's velocity) in body axes, with `rot = R(Theta)` (Fossen 2021,
/// eq 10.4), the sums in the order of nalgebra's `rot.transpose() * v` written out.
#[inline]
pub fn ned_to_body(rot: &Matrix3<f64>, v: &Vector3<f64>) -> [f64; 3] {
    [
        (rot.m11 * v.x + rot.m21 * v.y) + rot.m31 * v.z,
        (rot.m12 * v.x + rot.m22 * v.y) + rot.m32 * v.z,
        (rot.m13 * v.x + rot.m23 * v.y) + rot.m33 * v.z,
    ]
}

/// Angular-velocity transformation `T(Theta)`, `Theta_dot = T(Theta) omega` (Fossen 2021, eq 2.28).
/// Independent of `psi`; singular at `theta = ±90°`.
#[inline]
pub fn t_theta(phi: f64, theta: f64) -> Matrix3<f64> {
    EulerTrig::new(phi, theta, 0.0).t_theta()
}

/// The 6-DOF kinematic transformation `J(eta) = diag(R(Theta), T(Theta))` of `eta_dot = J(eta) nu`
/// (Fossen 2021, eq 2.40; the paper's eq 3a). The per-step path uses [`eta_dot`] instead, which avoids the
/// 6 x 6 matrix.
pub fn j_theta(eta: &Vector6<f64>) -> Matrix6<f64> {
    let trig = EulerTrig::from_eta(eta);
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&trig.rotation());
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&trig.t_theta());
    j
}

/// `eta_dot = J(eta) nu` (Fossen 2021, eq 2.40) evaluated block-wise from precomputed trigonometric values.
#[inline]
pub fn eta_dot(trig: &EulerTrig, nu: &Vector6<f64>) -> Vector6<f64> {
    let v = Vector3::new(nu.x, nu.y, nu.z);
    let w = Vector3::new(nu.w, nu.a, nu.b);
    let p = trig.rotation() * v;
    let a = trig.t_theta() * w;
    Vector6::new(p.x, p.y, p.z, a.x, a.y, a.z)
}

/// [`eta_dot`] from the rotation `R(Theta)` already evaluated (`rot`, [`EulerTrig::rotation`]) and `nu` as
/// an array: `[R v; T(Theta) omega]` (Fossen 2021, eqs 2.18, 2.28, 2.40) written out, the same operations
/// as the matrix products of [`eta_dot`] without their multiplications by the zeros and ones of `T`.
#[inline]
pub fn eta_dot_rotated(trig: &EulerTrig, rot: &Matrix3<f64>, nu: &[f64; 6]) -> [f64; 6] {
    let [u, v, w, p, q, r] = *nu;
    let EulerTrig { sphi, cphi, sth, cth, .. } = *trig;
    let tth = sth / cth;
    [
        (rot.m11 * u + rot.m12 * v) + rot.m13 * w,
        (rot.m21 * u + rot.m22 * v) + rot.m23 * w,
        (rot.m31 * u + rot.m32 * v) + rot.m33 * w,
        (p + sphi * tth * q) + cphi * tth * r,
        cphi * q + -sphi * r,
        (sphi / cth) * q + (cphi / cth) * r,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::smtrx;

    fn attitudes() -> [(f64, f64, f64); 5] {
        [(0.0, 0.0, 0.0), (0.3, -0.2, 1.1), (-1.2, 0.9, -2.8), (3.0, 1.4, 3.1), (0.01, -1.5, 0.7)]
    }

    #[test]
    fn j_at_zero_is_identity() {
        let j = j_theta(&Vector6::zeros());
        assert!((j - Matrix6::identity()).norm() < 1e-15);
    }

    #[test]
    fn rotation_is_orthonormal_with_unit_determinant() {
        for (phi, theta, psi) in attitudes() {
            let r = rotation(phi, theta, psi);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14, "{phi} {theta} {psi}");
            assert!((r.determinant() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn ned_to_body_is_the_transposed_product_to_the_bit() {
        let vs = [Vector3::new(0.3, -0.25, 0.05), Vector3::new(-1.1, 0.0, -0.2), Vector3::new(-0.0, 2.5e3, 1e-300)];
        for (phi, theta, psi) in attitudes() {
            let r = rotation(phi, theta, psi);
            for v in &vs {
                let want = r.transpose() * v;
                let got = ned_to_body(&r, v);
                for i in 0..3 {
                    assert_eq!(got[i].to_bits(), want[i].to_bits(), "{phi} {theta} {psi} {v}");
                }
            }
        }
    }

    #[test]
    fn rotation_is_the_zyx_product() {
        // R = Rz(psi) Ry(theta) Rx(phi) (Fossen 2021, eq 2.18), built from elementary rotations.
        for (phi, theta, psi) in attitudes() {
            let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cos(phi), -sin(phi), 0.0, sin(phi), cos(phi));
            let ry = Matrix3::new(cos(theta), 0.0, sin(theta), 0.0, 1.0, 0.0, -sin(theta), 0.0, cos(theta));
            let rz = Matrix3::new(cos(psi), -sin(psi), 0.0, sin(psi), cos(psi), 0.0, 0.0, 0.0, 1.0);
            assert!((rotation(phi, theta, psi) - rz * ry * rx).norm() < 1e-14);
            let trig = EulerTrig::new(phi, theta, psi);
            assert!((trig.down_in_body() - rotation(phi, theta, psi).transpose() * Vector3::z()).norm() < 1e-15);
        }
    }

    #[test]
    fn t_theta_is_consistent_with_r_dot() {
        // R_dot = R S(omega) (Fossen 2021, §2.2.1): with Theta_dot = T omega, a finite difference of R along
        // Theta_dot must match R S(omega).
        let omega = Vector3::new(0.4, -0.3, 0.7);
        for (phi, theta, psi) in attitudes().into_iter().take(4) {
            let th_dot = t_theta(phi, theta) * omega;
            let h = 1e-6;
            let rp = rotation(phi + h * th_dot.x, theta + h * th_dot.y, psi + h * th_dot.z);
            let rm = rotation(phi - h * th_dot.x, theta - h * th_dot.y, psi - h * th_dot.z);
            let r_dot = (rp - rm) / (2.0 * h);
            let expected = rotation(phi, theta, psi) * smtrx(&omega);
            assert!((r_dot - expected).norm() < 1e-7, "{phi} {theta} {psi}: {}", (r_dot - expected).norm());
        }
    }

    #[test]
    fn eta_dot_matches_j_times_nu() {
        let nu = Vector6::new(0.5, -0.1, 0.2, 0.05, -0.3, 0.4);
        for (phi, theta, psi) in attitudes() {
            let eta = Vector6::new(1.0, 2.0, 3.0, phi, theta, psi);
            let fast = eta_dot(&EulerTrig::from_eta(&eta), &nu);
            assert!((fast - j_theta(&eta) * nu).norm() < 1e-12 * (1.0 + fast.norm()));
            let trig = EulerTrig::from_eta(&eta);
            let rotated = eta_dot_rotated(&trig, &trig.rotation(), &[nu.x, nu.y, nu.z, nu.w, nu.a, nu.b]);
            assert_eq!(rotated, [fast[0], fast[1], fast[2], fast[3], fast[4], fast[5]], "{phi} {theta} {psi}");
        }
    }
}
