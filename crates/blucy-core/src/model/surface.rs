//! The free surface at depth `z = 0` (NED, depth positive down): buoyancy lost as the hull emerges, and
//! thrusters that leave the water.
//!
//! # Buoyancy of a hull that breaks the surface
//! Buoyancy is the weight of the displaced water, `B = rho g nabla` (Fossen 2021, §4.1). The hull is modelled as a prism of height `h = hull_height` along `z_b`, centred on the
//! body origin (the centre of buoyancy), whose cross-section does not change with height. With the origin
//! at depth `z`, the fraction of the hull height above the water is
//!
//! `f(z) = sat((h / 2 - z) / h, 0, 1)`,
//!
//! and the displaced volume, hence the buoyancy, falls to `B (1 - f(z))`. This is the underwater
//! vehicle's counterpart of a surface vessel's heave restoring force `Z = -rho g delta_nabla(z)`, linear in
//! the waterplane area for a wall-sided hull (Fossen 2021, §4.2.1, with a constant waterplane area `A_wp`).
//! Substituting `B (1 - f)` for `B` in the restoring vector of eqs 4.5-4.6,
//!
//! `g'(eta) = g(eta) - f B [k; r_b x k]`, `k = R^T e_z` (NED down in body axes),
//!
//! so the plant sees the extra generalised force `+f B [k; r_b x k]` on the right-hand side of eq 3b (the
//! lost buoyancy acts like extra weight at the centre of buoyancy). A vehicle with `B > W` therefore
//! floats where `f = 1 - W / B` (3.5 mm of the default hull out of the water) instead of climbing on.
//!
//! Simplifications, stated here and in `docs/surface.md`: the emerged fraction uses the depth of the
//! origin only (roll and pitch are small at the surface: `BG` keeps them so), the centre of buoyancy stays
//! at `r_b`, and added mass and damping keep their submerged values (no wave-making resistance).
//!
//! # Thrusters out of the water
//! Thruster `i` at body position `l_i` is at depth `z_i = z + (R l_i) . e_z = z + k . l_i`. Its thrust and
//! shaft torque are scaled by the submerged fraction of its disc, `sat(z_i / D + 1/2, 0, 1)`: a propeller
//! above the water gives no thrust.

use nalgebra::{Vector3, Vector6};

use super::params::{VehicleParams, N_THRUSTERS};
use crate::math::sat;

/// The free surface as the plant sees it (buoyancy loss and thruster immersion).
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSurface {
    hull_height: f64,
    buoyancy: f64,
    r_b: Vector3<f64>,
    thruster_position: [Vector3<f64>; N_THRUSTERS],
    thruster_diameter: [f64; N_THRUSTERS],
    /// Depth of the body origin below which every thruster disc is under water whatever the attitude:
    /// `max_i (|l_i| + D_i / 2)`, with a margin for the rounding of `k = R^T e_z` (`|k . l_i| <= |l_i|`).
    all_wet_below: f64,
}

impl FreeSurface {
    /// The surface model of the (validated) vehicle `params`.
    pub fn new(params: &VehicleParams) -> Self {
        Self {
            hull_height: params.hull_height,
            buoyancy: params.buoyancy,
            r_b: Vector3::from(params.r_b),
            thruster_position: params.thrusters.each_ref().map(|t| Vector3::from(t.position)),
            thruster_diameter: params.thrusters.each_ref().map(|t| t.diameter),
            all_wet_below: params
                .thrusters
                .iter()
                .map(|t| Vector3::from(t.position).norm() + 0.5 * t.diameter)
                .fold(0.0, f64::max)
                * (1.0 + 1e-9)
                + 1e-12,
        }
    }

    /// Height of the hull [m].
    pub fn hull_height(&self) -> f64 {
        self.hull_height
    }

    /// Fraction `f(z)` of the hull height above the water with the body origin at depth `z` [m] (module
    /// docs); 0 when fully submerged, 1 when clear of the water.
    #[inline]
    pub fn emerged_fraction(&self, z: f64) -> f64 {
        sat((0.5 * self.hull_height - z) / self.hull_height, 0.0, 1.0)
    }

    /// Depth of the body origin at which a vehicle of weight `weight` [N] floats in equilibrium
    /// (`B (1 - f(z)) = W`), or `None` if it does not float (`W >= B`).
    pub fn floating_depth(&self, weight: f64) -> Option<f64> {
        (weight < self.buoyancy).then(|| self.hull_height * (weight / self.buoyancy - 0.5))
    }

    /// The generalised force `+f B [k; r_b x k]` that turns the fully submerged restoring vector of
    /// eqs 4.5-4.6 into the one with buoyancy `B (1 - f(z))` (module docs). `down` is `k = R^T e_z`.
    #[inline]
    pub fn buoyancy_loss(&self, z: f64, down: &Vector3<f64>) -> Vector6<f64> {
        // At or below the depth where the hull's top reaches the surface, `0.5 h - z <= 0` and the
        // fraction is a zero (either sign): the zeros below, without the division on the plant's path.
        if z >= 0.5 * self.hull_height {
            return Vector6::zeros();
        }
        let lost = self.emerged_fraction(z) * self.buoyancy;
        if lost == 0.0 {
            return Vector6::zeros();
        }
        let f = down * lost;
        let m = self.r_b.cross(&f);
        Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
    }

    /// Whether the body origin at depth `z` is deep enough for every thruster disc to be under water at
    /// any attitude: then every fraction of [`FreeSurface::thruster_immersion`] is exactly 1.
    #[inline]
    pub fn every_thruster_wet(&self, z: f64) -> bool {
        z > self.all_wet_below
    }

    /// Submerged fraction of each thruster's disc, in `[0, 1]` (module docs), with the body origin at depth
    /// `z` and `down = R^T e_z`.
    #[inline]
    pub fn thruster_immersion(&self, z: f64, down: &Vector3<f64>) -> [f64; N_THRUSTERS] {
        let mut out = [1.0; N_THRUSTERS];
        if self.every_thruster_wet(z) {
            return out;
        }
        for ((o, l), &d) in out.iter_mut().zip(&self.thruster_position).zip(&self.thruster_diameter) {
            let zi = z + down.dot(l);
            *o = sat(zi / d + 0.5, 0.0, 1.0);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emerged_fraction_is_zero_below_one_at_top_and_linear_between() {
        let s = FreeSurface::new(&VehicleParams::blucy_default());
        let h = s.hull_height();
        assert_eq!(s.emerged_fraction(h), 0.0);
        assert_eq!(s.emerged_fraction(0.5 * h), 0.0);
        assert_eq!(s.emerged_fraction(-0.5 * h), 1.0);
        assert_eq!(s.emerged_fraction(-10.0), 1.0);
        assert!((s.emerged_fraction(0.0) - 0.5).abs() < 1e-15);
        assert!((s.emerged_fraction(0.25 * h) - 0.25).abs() < 1e-15);
    }

    #[test]
    fn the_buoyancy_loss_is_the_formulas_at_and_around_the_submerged_depth() {
        // Below `h / 2` the loss is left out without the division; around that depth and far from it the
        // values are the formula's, bit for bit (zeros where the fraction is a zero of either sign).
        let s = FreeSurface::new(&VehicleParams::blucy_default());
        let h = s.hull_height();
        let formula = |z: f64, k: &Vector3<f64>| -> Vector6<f64> {
            let lost = s.emerged_fraction(z) * s.buoyancy;
            if lost == 0.0 {
                return Vector6::zeros();
            }
            let f = k * lost;
            let m = s.r_b.cross(&f);
            Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
        };
        let half = 0.5 * h;
        let around = [half, f64::from_bits(half.to_bits() + 1), f64::from_bits(half.to_bits() - 1)];
        let k = Vector3::new(-0.2, 0.3, 0.93);
        for z in
            around.into_iter().chain([0.0, -0.0, 0.25 * h, -h, h, 50.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN])
        {
            let (got, want) = (s.buoyancy_loss(z, &k), formula(z, &k));
            for i in 0..6 {
                assert_eq!(got[i].to_bits(), want[i].to_bits(), "z = {z}, entry {i}");
            }
        }
    }

    #[test]
    fn floating_depth_balances_weight_and_remaining_buoyancy() {
        let p = VehicleParams::blucy_default();
        let s = FreeSurface::new(&p);
        let w = p.weight();
        let z = s.floating_depth(w).unwrap();
        let level = Vector3::z();
        // Remaining buoyancy B - lost = W at the floating depth.
        let lost = s.buoyancy_loss(z, &level).z;
        assert!((p.buoyancy - lost - w).abs() < 1e-9, "{z}");
        assert!(z < 0.5 * p.hull_height && z > 0.0);
        assert!(s.floating_depth(p.buoyancy + 1.0).is_none());
    }

    #[test]
    fn deep_enough_every_disc_is_wet_at_any_attitude() {
        // Just below the depth of the shortcut and just above it, at many attitudes, the shortcut and the
        // per-thruster formula agree (the formula is exactly 1 wherever the shortcut applies).
        let p = VehicleParams::blucy_default();
        let s = FreeSurface::new(&p);
        let formula = |z: f64, k: &Vector3<f64>| -> [f64; N_THRUSTERS] {
            let mut out = [0.0; N_THRUSTERS];
            for (o, t) in out.iter_mut().zip(&p.thrusters) {
                *o = sat((z + k.dot(&Vector3::from(t.position))) / t.diameter + 0.5, 0.0, 1.0);
            }
            out
        };
        for i in 0..40 {
            let a = f64::from(i) * 0.157;
            for j in 0..40 {
                let b = f64::from(j) * 0.0785 - 1.57;
                let k = Vector3::new(-b.sin(), a.sin() * b.cos(), a.cos() * b.cos());
                for z in [s.all_wet_below * (1.0 - 1e-6), s.all_wet_below * 1.000_001, 0.0, -0.05, 2.0] {
                    assert_eq!(s.thruster_immersion(z, &k), formula(z, &k), "z = {z}, k = {k:?}");
                }
            }
        }
        // The bound is tight: with the farthest disc straight up, 1 cm above the bound it is partly dry.
        let far = p
            .thrusters
            .iter()
            .max_by(|a, b| {
                let reach =
                    |t: &crate::model::params::ThrusterParams| Vector3::from(t.position).norm() + 0.5 * t.diameter;
                reach(a).total_cmp(&reach(b))
            })
            .unwrap();
        let l = Vector3::from(far.position);
        let up = -l / l.norm();
        let idx = p.thrusters.iter().position(|t| core::ptr::eq(t, far)).unwrap();
        assert!(s.thruster_immersion(s.all_wet_below - 0.01, &up)[idx] < 1.0);
    }

    #[test]
    fn thrusters_above_the_water_are_dry() {
        let p = VehicleParams::blucy_default();
        let s = FreeSurface::new(&p);
        let level = Vector3::z();
        assert_eq!(s.thruster_immersion(1.0, &level), [1.0; N_THRUSTERS]);
        assert_eq!(s.thruster_immersion(-1.0, &level), [0.0; N_THRUSTERS]);
        // Half of a 0.1 m disc under water with the thruster axis at the surface.
        let half = s.thruster_immersion(0.0, &level);
        assert!(half.iter().all(|&f| (f - 0.5).abs() < 1e-12), "{half:?}");
        // Pitched nose-up 30 deg at the surface: the fore vertical thruster (x = +0.45) is out, the aft in.
        let theta: f64 = 0.5;
        let k = Vector3::new(-theta.sin(), 0.0, theta.cos());
        let imm = s.thruster_immersion(0.0, &k);
        assert_eq!(imm[2], 0.0);
        assert_eq!(imm[3], 1.0);
    }
}
