//! The six thrusters' thrust, torque and wrench (eqs 4-5) evaluated side by side.
//!
//! [`Thruster::thrust_torque`] evaluates one thruster with two branches (no inflow when the shaft stands
//! still, the astern gain when it turns backwards) and the coefficients of one thruster next to each other.
//! Here every per-thruster coefficient is an array over the six thrusters ("lanes"), every step of the
//! evaluation a pass over all six, and each branch a select: the compiler can keep the lanes in vector
//! registers, and nothing depends on the data's signs. The arithmetic is exactly that of
//! [`Thruster::thrust_torque`] and [`Thruster::inflow`] (the same operations in the same order), so the
//! results are identical to the last bit; the tests check this.
//!
//! [`Thruster::thrust_torque`]: super::thruster::Thruster::thrust_torque
//! [`Thruster::inflow`]: super::thruster::Thruster::inflow

use nalgebra::Vector6;

use super::thruster::{Thruster, KQ_LEN, KT_LEN};
use crate::math::sat;
use crate::model::params::N_THRUSTERS;

/// One value per thruster.
pub type Lanes = [f64; N_THRUSTERS];

/// `f(a_i, b_i)` for every lane.
#[inline]
fn zip_with(a: &Lanes, b: &Lanes, f: impl Fn(f64, f64) -> f64) -> Lanes {
    let mut out = *a;
    for (o, &bi) in out.iter_mut().zip(b) {
        *o = f(*o, bi);
    }
    out
}

/// `Σ_k c_k(i) j_i^k` for every lane by Horner's rule, the coefficients `c[k]` of `j^k` (the same
/// operations as the single thruster's `horner` for finite `j`: its first step `0 j + c_last` is `c_last`).
#[inline]
fn horner_lanes<const L: usize>(c: &[Lanes; L], j: &Lanes) -> Lanes {
    let mut rev = c.iter().rev();
    let mut p = rev.next().copied().unwrap_or([0.0; N_THRUSTERS]);
    for ck in rev {
        for ((pi, &ji), &ci) in p.iter_mut().zip(j).zip(ck) {
            *pi = *pi * ji + ci;
        }
    }
    p
}

/// The per-thruster coefficients of a [`super::thruster::ThrusterSet`], one array over the thrusters each.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterLanes {
    /// `inflow[k][i]`: entry `k` of thruster `i`'s inflow axis `(1 - w_i) [e_i; l_i × e_i]`.
    inflow: [Lanes; 6],
    /// Propeller diameters `D_i` [m].
    diameter: Lanes,
    /// Advance ratios `J_0,i` where `K_T = 0`.
    j_zero: Lanes,
    /// `rho D_i^4 thrust_factor_i` ahead [N s^2].
    thrust_gain: Lanes,
    /// The same times `reverse_efficiency_i`, astern [N s^2].
    thrust_gain_astern: Lanes,
    /// `rho D_i^5` [N m s^2].
    torque_gain: Lanes,
    /// `kt[k][i]`: coefficient of `J^k` in thruster `i`'s `K_T(J)`.
    kt: [Lanes; KT_LEN],
    /// `kq[k][i]`: coefficient of `J^k` in thruster `i`'s `K_Q(J)`.
    kq: [Lanes; KQ_LEN],
    /// `unit_wrench[k][i]`: entry `k` of thruster `i`'s unit wrench `[e_i; l_i × e_i]`.
    unit_wrench: [Lanes; 6],
    /// `reaction[k][i]`: entry `k` of `spin_i e_i` (the shaft-torque reaction per unit torque, eq 5).
    reaction: [Lanes; 3],
}

impl ThrusterLanes {
    /// The coefficients of `thrusters`, transposed into lanes.
    pub fn new(thrusters: &[Thruster; N_THRUSTERS]) -> Self {
        let lane = |f: &dyn Fn(&Thruster) -> f64| -> Lanes { thrusters.each_ref().map(f) };
        let rows6 = |f: &dyn Fn(&Thruster) -> Vector6<f64>| -> [Lanes; 6] {
            let mut out = [[0.0; N_THRUSTERS]; 6];
            for (k, row) in out.iter_mut().enumerate() {
                *row = thrusters.each_ref().map(|t| f(t).get(k).copied().unwrap_or(0.0));
            }
            out
        };
        let mut kt = [[0.0; N_THRUSTERS]; KT_LEN];
        for (k, row) in kt.iter_mut().enumerate() {
            *row = thrusters.each_ref().map(|t| t.kt_j().get(k).copied().unwrap_or(0.0));
        }
        let mut kq = [[0.0; N_THRUSTERS]; KQ_LEN];
        for (k, row) in kq.iter_mut().enumerate() {
            *row = thrusters.each_ref().map(|t| t.kq_j().get(k).copied().unwrap_or(0.0));
        }
        let mut reaction = [[0.0; N_THRUSTERS]; 3];
        for (k, row) in reaction.iter_mut().enumerate() {
            *row = thrusters.each_ref().map(|t| t.reaction_axis().get(k).copied().unwrap_or(0.0));
        }
        Self {
            inflow: rows6(&Thruster::inflow_axis),
            diameter: lane(&Thruster::diameter),
            j_zero: lane(&Thruster::j_zero),
            thrust_gain: lane(&|t| t.gains().0),
            thrust_gain_astern: lane(&|t| t.gains().1),
            torque_gain: lane(&|t| t.gains().2),
            kt,
            kq,
            unit_wrench: rows6(&Thruster::unit_wrench),
            reaction,
        }
    }

    /// The axial inflow `V_a,i = (1 - w_i) [e_i; l_i × e_i] . nu_r` of every thruster
    /// ([`Thruster::inflow`], the dot product summed in the same order).
    #[inline]
    pub fn inflow(&self, nu_r: &[f64; 6]) -> Lanes {
        let mut va = [0.0; N_THRUSTERS];
        for (axis, &nk) in self.inflow.iter().zip(nu_r) {
            for (v, &a) in va.iter_mut().zip(axis) {
                *v += a * nk;
            }
        }
        va
    }

    /// Thrust `T_i` and shaft torque `Q_i` of every thruster at shaft speeds `rpm` and water-relative
    /// velocity `nu_r`, each scaled by its submerged fraction `wet_i` ([`Thruster::thrust_torque`]).
    #[inline]
    pub fn thrust_torque(&self, rpm: &Lanes, nu_r: &[f64; 6], wet: &Lanes) -> (Lanes, Lanes) {
        let va = self.inflow(nu_r);
        let n = rpm.map(|r| r / 60.0);
        let nd = zip_with(&n, &self.diameter, |n, d| n * d);
        // J = V_a / (n D), 0 for a shaft at rest; clamped to the first quadrant (`sat` lets NaN through).
        let j_raw = zip_with(&va, &nd, |v, nd| if nd == 0.0 { 0.0 } else { v / nd });
        let j = zip_with(&j_raw, &self.j_zero, |j, jz| sat(j, 0.0, jz));
        let nn = n.map(|n| n * n.abs());
        let mut gain = self.thrust_gain;
        for ((g, &astern), &ni) in gain.iter_mut().zip(&self.thrust_gain_astern).zip(&n) {
            if ni < 0.0 {
                *g = astern;
            }
        }
        let kt = horner_lanes(&self.kt, &j);
        let kq = horner_lanes(&self.kq, &j);
        let mut thrust = zip_with(&zip_with(&gain, &nn, |g, nn| g * nn), &kt, |a, k| a * k);
        let mut torque = zip_with(&zip_with(&self.torque_gain, &nn, |g, nn| g * nn), &kq, |a, k| a * k);
        for ((t, q), &w) in thrust.iter_mut().zip(torque.iter_mut()).zip(wet) {
            *t *= w;
            *q *= w;
        }
        (thrust, torque)
    }

    /// `tau = Σ T_i [e_i; l_i × e_i] - [0; Σ spin_i Q_i e_i]` (eqs 4-5), the sums over the thrusters in
    /// their order.
    #[inline]
    pub fn wrench(&self, thrust: &Lanes, torque: &Lanes) -> [f64; 6] {
        let dot = |row: &Lanes, x: &Lanes| row.iter().zip(x).fold(0.0, |acc, (&a, &b)| acc + a * b);
        let mut tau = [0.0; 6];
        for (t, row) in tau.iter_mut().zip(&self.unit_wrench) {
            *t = dot(row, thrust);
        }
        for (t, row) in tau.iter_mut().skip(3).zip(&self.reaction) {
            *t -= dot(row, torque);
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuators::thruster::ThrusterSet;
    use crate::model::VehicleParams;

    /// Water-relative velocities with every sign, standing still, and the inflow flipped for reverse
    /// rotation; rpm ahead, astern, zero, tiny and beyond `J_0` (a slow shaft in a fast inflow).
    fn cases() -> (Vec<[f64; 6]>, Vec<Lanes>) {
        let nus = vec![
            [0.0; 6],
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.6, -0.2, 0.3, 0.1, -0.05, 0.4],
            [-1.2, 0.7, -0.4, -0.6, 0.9, -0.8],
            [3.0, 2.0, -2.5, 0.0, 0.0, 0.0],
        ];
        let rpms = vec![
            [0.0; 6],
            [1500.0, -1500.0, 800.0, -800.0, 2500.0, -2500.0],
            [1e-9, -1e-9, 30.0, -30.0, 5.0, 3000.0],
            [-200.0, 200.0, 0.0, 1200.0, -3100.0, 10.0],
        ];
        (nus, rpms)
    }

    #[test]
    fn lanes_equal_each_thruster_to_the_last_bit() {
        let mut p = VehicleParams::blucy_default();
        // Different gains, wake fractions and pitch ratios per thruster, so that a lane mixed up shows.
        for (k, t) in p.thrusters.iter_mut().enumerate() {
            t.pitch_ratio = 0.8 + 0.1 * k as f64;
            t.wake_fraction = 0.02 * k as f64;
            t.reverse_efficiency = 0.4 + 0.05 * k as f64;
        }
        let set = ThrusterSet::with_thrust_factor(&p, [1.0, 0.97, 1.03, 1.0, 0.95, 1.05]);
        let lanes = ThrusterLanes::new(set.thrusters());
        let wet = [1.0, 0.5, 0.0, 1.0, 0.25, 1.0];
        let (nus, rpms) = cases();
        for nu in &nus {
            for rpm in &rpms {
                let (t, q) = lanes.thrust_torque(rpm, nu, &wet);
                let nu_v = Vector6::from(*nu);
                let mut tau = Vector6::zeros();
                let mut reaction = nalgebra::Vector3::zeros();
                for (i, th) in set.thrusters().iter().enumerate() {
                    let (ti, qi) = th.thrust_torque(rpm[i], th.inflow(&nu_v));
                    let (ti, qi) = (ti * wet[i], qi * wet[i]);
                    assert_eq!(t[i].to_bits(), ti.to_bits(), "thrust {i} at rpm {rpm:?}, nu {nu:?}");
                    assert_eq!(q[i].to_bits(), qi.to_bits(), "torque {i} at rpm {rpm:?}, nu {nu:?}");
                    tau += th.unit_wrench() * ti;
                    reaction += th.reaction_axis() * qi;
                }
                let mut moment = tau.fixed_rows_mut::<3>(3);
                moment -= reaction;
                let got = lanes.wrench(&t, &q);
                for k in 0..6 {
                    assert_eq!(got[k], tau[k], "tau[{k}] at rpm {rpm:?}, nu {nu:?}");
                }
                assert_eq!(set.tau_immersed(rpm, nu, &wet), got);
                assert_eq!(set.wrench_immersed(rpm, &nu_v, &wet).tau, Vector6::from(got));
            }
        }
    }

    #[test]
    fn lanes_propagate_nan() {
        let set = ThrusterSet::new(&VehicleParams::blucy_default());
        let lanes = ThrusterLanes::new(set.thrusters());
        let mut rpm = [1000.0; 6];
        rpm[2] = f64::NAN;
        let (t, q) = lanes.thrust_torque(&rpm, &[0.5, 0.0, 0.0, 0.0, 0.0, 0.0], &[1.0; 6]);
        assert!(t[2].is_nan() && q[2].is_nan());
        assert!(t.iter().enumerate().all(|(i, v)| i == 2 || v.is_finite()));
        let (t, _) = lanes.thrust_torque(&[1000.0; 6], &[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0], &[1.0; 6]);
        // The surge pair sees the NaN inflow; every thruster whose axis has a surge component does.
        assert!(t[0].is_nan() && t[1].is_nan());
    }
}
