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
use wide::f64x2;

use super::thruster::{Thruster, KQ_LEN, KT_LEN};
use crate::model::params::N_THRUSTERS;

/// One value per thruster.
pub type Lanes = [f64; N_THRUSTERS];

/// Six lanes as three 2-lane vectors (one SSE2 register each).
type Packed = [f64x2; 3];

// The packing below is written out for six thrusters.
const _: () = assert!(N_THRUSTERS == 6);

/// `[a0, a1, a2, a3, a4, a5]` as three 2-lane vectors.
#[inline]
fn pack(a: &Lanes) -> Packed {
    [f64x2::new([a[0], a[1]]), f64x2::new([a[2], a[3]]), f64x2::new([a[4], a[5]])]
}

/// The inverse of [`pack`].
#[inline]
fn unpack(v: &Packed) -> Lanes {
    let [a, b, c] = v.map(f64x2::to_array);
    [a[0], a[1], b[0], b[1], c[0], c[1]]
}

/// `f(a_i, b_i)` for the three vectors.
#[inline]
fn zip_with(a: &Packed, b: &Packed, f: impl Fn(f64x2, f64x2) -> f64x2) -> Packed {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
}

/// `Σ_k c_k j^k` for every lane by Horner's rule, the coefficients `c[k]` of `j^k` (the same operations
/// as the single thruster's `horner` for finite `j`: its first step `0 j + c_last` is `c_last`).
#[inline]
fn horner_lanes<const L: usize>(c: &[Packed; L], j: &Packed) -> Packed {
    let mut rev = c.iter().rev();
    let mut p = rev.next().copied().unwrap_or([f64x2::ZERO; 3]);
    for ck in rev {
        p = zip_with(&zip_with(&p, j, |p, j| p * j), ck, |pj, c| pj + c);
    }
    p
}

/// Which products of the inflow and the wrench [`ThrusterLanes`] evaluates: per pack, the coefficients
/// that are not exactly zero, found in [`ThrusterLanes::new`] from the thrusters' parameters (any
/// vehicle). Bit `3 k + p` of `inflow`: entry `k` of the inflow axes is non-zero in pack `p` (thrusters
/// `2p`, `2p + 1`); bit `3 i + q` of `wrench` and `reaction`: thruster `i`'s unit wrench and shaft-torque
/// reaction are non-zero in pack `q` of `tau` (entries `2q`, `2q + 1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Sparsity {
    inflow: u32,
    wrench: u32,
    reaction: u32,
}

impl Sparsity {
    /// Every product (no zero skipped): what the tests compare against.
    #[cfg(test)]
    const FULL: Self = Self { inflow: (1 << 18) - 1, wrench: (1 << 18) - 1, reaction: (1 << 18) - 1 };
    /// Blucy's arrangement (docs/vehicle.md): the pair `(0, 1)` thrusting along `x` from `z = 0`, `(2, 3)`
    /// along `z` and `(4, 5)` along `y` from `y = z = 0`. Its inflow axes `(1 - w) [e; l x e]` are
    /// non-zero in `(u, r)`, `(w, q)` and `(v, r)` only, the unit wrenches `[e; l x e]` in `(X, N)`,
    /// `(Z, M)` and `(Y, N)`, the reactions in `K`, `N` and `M`. The evaluation is compiled for this
    /// pattern as a constant (straight-line code without the skipped products); any other pattern is
    /// evaluated with a test per product.
    const BLUCY: Self = Self {
        // (k, p): (u, 0), (v, 2), (w, 1), (q, 1), (r, 0), (r, 2).
        inflow: 1 << 0 | 1 << 5 | 1 << 7 | 1 << 13 | 1 << 15 | 1 << 17,
        // (i, q): the surge and lateral thrusters in packs 0 and 2, the vertical ones in 1 and 2.
        wrench: 0b101 | 0b101 << 3 | 0b110 << 6 | 0b110 << 9 | 0b101 << 12 | 0b101 << 15,
        // K (pack 1) for the surge pair, N (pack 2) for the vertical pair, M (pack 2) for the lateral one.
        reaction: 0b010 | 0b010 << 3 | 0b100 << 6 | 0b100 << 9 | 0b100 << 12 | 0b100 << 15,
    };

    /// The pattern of the packed coefficients: a bit for every pack with a lane that is not zero (either
    /// sign).
    fn of(inflow: &[Packed; 6], unit_wrench: &[Packed; N_THRUSTERS], reaction: &[Packed; N_THRUSTERS]) -> Self {
        let bits = |rows: &[Packed]| {
            let mut mask = 0;
            for (r, row) in rows.iter().enumerate() {
                for (p, v) in row.iter().enumerate() {
                    if v.to_array() != [0.0; 2] {
                        mask |= 1 << (3 * r + p);
                    }
                }
            }
            mask
        };
        Self { inflow: bits(inflow), wrench: bits(unit_wrench), reaction: bits(reaction) }
    }
}

/// The per-thruster coefficients of a [`super::thruster::ThrusterSet`], one packed array over the
/// thrusters each.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterLanes {
    /// `inflow[k]`: entry `k` of the thrusters' inflow axes `(1 - w_i) [e_i; l_i × e_i]`.
    inflow: [Packed; 6],
    /// Propeller diameters `D_i` [m].
    diameter: Packed,
    /// Advance ratios `J_0,i` where `K_T = 0`.
    j_zero: Packed,
    /// `rho D_i^4 thrust_factor_i` ahead [N s^2].
    thrust_gain: Packed,
    /// The same times `reverse_efficiency_i`, astern [N s^2].
    thrust_gain_astern: Packed,
    /// `rho D_i^5` [N m s^2].
    torque_gain: Packed,
    /// `kt[k]`: the thrusters' coefficients of `J^k` in `K_T(J)`.
    kt: [Packed; KT_LEN],
    /// `kq[k]`: the thrusters' coefficients of `J^k` in `K_Q(J)`.
    kq: [Packed; KQ_LEN],
    /// `unit_wrench[i]`: thruster `i`'s unit wrench `[e_i; l_i × e_i]`, entries 0-5 packed in pairs.
    unit_wrench: [Packed; N_THRUSTERS],
    /// `reaction[i]`: `[0; spin_i e_i]` (the shaft-torque reaction per unit torque, eq 5), packed alike.
    reaction: [Packed; N_THRUSTERS],
    /// Which of the inflow's and the wrench's products are evaluated.
    sparsity: Sparsity,
}

// The per-stage passes are forced inline: the release profile (thin LTO) left them out of line, passing the
// packed lanes through memory (measured: 1 408 against 1 376 instructions per plant derivative).
#[allow(clippy::inline_always)]
impl ThrusterLanes {
    /// The coefficients of `thrusters`, transposed into lanes.
    pub fn new(thrusters: &[Thruster; N_THRUSTERS]) -> Self {
        let lane = |f: &dyn Fn(&Thruster) -> f64| -> Packed { pack(&thrusters.each_ref().map(f)) };
        let rows = |f: &dyn Fn(&Thruster, usize) -> f64, out: &mut [Packed]| {
            for (k, row) in out.iter_mut().enumerate() {
                *row = pack(&thrusters.each_ref().map(|t| f(t, k)));
            }
        };
        let entry = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(0.0);
        let mut inflow = [[f64x2::ZERO; 3]; 6];
        rows(&|t, k| entry(t.inflow_axis().as_slice(), k), &mut inflow);
        let mut kt = [[f64x2::ZERO; 3]; KT_LEN];
        rows(&|t, k| entry(t.kt_j(), k), &mut kt);
        let mut kq = [[f64x2::ZERO; 3]; KQ_LEN];
        rows(&|t, k| entry(t.kq_j(), k), &mut kq);
        let packed6 = |v: Vector6<f64>| pack(&[v.x, v.y, v.z, v.w, v.a, v.b]);
        let unit_wrench = thrusters.each_ref().map(|t| packed6(t.unit_wrench()));
        let reaction = thrusters.each_ref().map(|t| {
            let a = t.reaction_axis();
            packed6(Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z))
        });
        Self {
            sparsity: Sparsity::of(&inflow, &unit_wrench, &reaction),
            inflow,
            diameter: lane(&Thruster::diameter),
            j_zero: lane(&Thruster::j_zero),
            thrust_gain: lane(&|t| t.gains().0),
            thrust_gain_astern: lane(&|t| t.gains().1),
            torque_gain: lane(&|t| t.gains().2),
            kt,
            kq,
            unit_wrench,
            reaction,
        }
    }

    /// The axial inflow `V_a,i = (1 - w_i) [e_i; l_i × e_i] . nu_r` of every thruster
    /// ([`Thruster::inflow`], the dot product summed in the same order).
    ///
    /// The products with the axes' zero entries ([`Sparsity`]) are left out: a sum that starts from `+0`
    /// is never `-0`, and adding `±0` to it changes nothing, so for a finite `nu_r` the result is the full
    /// sum's to the last bit (tested). (A non-finite entry of `nu_r` reaches only the thrusters whose axes
    /// have it, not every thruster through `0 x inf`; the state is not finite then either way.)
    #[inline(always)]
    fn inflow(&self, nu_r: &[f64; 6]) -> Packed {
        if self.sparsity.inflow == Sparsity::BLUCY.inflow {
            return self.inflow_masked(Sparsity::BLUCY.inflow, nu_r);
        }
        self.inflow_masked(self.sparsity.inflow, nu_r)
    }

    /// [`ThrusterLanes::inflow`] with the products of the bits of `mask` ([`Sparsity::inflow`]); a
    /// constant `mask` compiles to the products it keeps.
    #[inline(always)]
    fn inflow_masked(&self, mask: u32, nu_r: &[f64; 6]) -> Packed {
        let mut va = [f64x2::ZERO; 3];
        for (k, (axis, &nk)) in self.inflow.iter().zip(nu_r).enumerate() {
            let n = f64x2::splat(nk);
            for (p, (v, &a)) in va.iter_mut().zip(axis).enumerate() {
                if mask >> (3 * k + p) & 1 != 0 {
                    *v += a * n;
                }
            }
        }
        va
    }

    /// Thrust `T_i` and shaft torque `Q_i` of every thruster at shaft speeds `rpm` and water-relative
    /// velocity `nu_r`, each scaled by its submerged fraction `wet_i` ([`Thruster::thrust_torque`]).
    #[inline]
    pub fn thrust_torque(&self, rpm: &Lanes, nu_r: &[f64; 6], wet: &Lanes) -> (Lanes, Lanes) {
        let (thrust, torque) = self.thrust_torque_packed(rpm, nu_r, Some(wet));
        (unpack(&thrust), unpack(&torque))
    }

    /// [`ThrusterLanes::thrust_torque`] in packed form; `wet` `None` when every disc is under water (the
    /// products with a submerged fraction of exactly 1 left out: `x 1 = x` to the bit, NaN included).
    #[inline(always)]
    fn thrust_torque_packed(&self, rpm: &Lanes, nu_r: &[f64; 6], wet: Option<&Lanes>) -> (Packed, Packed) {
        let va = self.inflow(nu_r);
        let n = pack(rpm).map(|r| r / f64x2::splat(60.0));
        let nd = zip_with(&n, &self.diameter, |n, d| n * d);
        // J = V_a / (n D), 0 for a shaft at rest (the quotient masked where n D == 0; a NaN stays NaN).
        let j_raw = zip_with(&va, &nd, |v, nd| (v / nd) & !nd.simd_eq(f64x2::ZERO));
        // Clamped to the first quadrant as `sat(j, 0, J_0)`: MAXPD and MINPD return their second
        // operand when one is NaN, so `0 > j ? 0 : j` then `J_0 < j ? J_0 : j` let NaN through.
        let j = zip_with(&j_raw, &self.j_zero, |j, jz| jz.fast_min(f64x2::ZERO.fast_max(j)));
        let nn = n.map(|n| n * n.abs());
        let astern = n.map(|n| n.simd_lt(f64x2::ZERO));
        let gain = [
            astern[0].bitselect(self.thrust_gain_astern[0], self.thrust_gain[0]),
            astern[1].bitselect(self.thrust_gain_astern[1], self.thrust_gain[1]),
            astern[2].bitselect(self.thrust_gain_astern[2], self.thrust_gain[2]),
        ];
        let kt = horner_lanes(&self.kt, &j);
        let kq = horner_lanes(&self.kq, &j);
        let thrust = zip_with(&zip_with(&gain, &nn, |g, nn| g * nn), &kt, |a, k| a * k);
        let torque = zip_with(&zip_with(&self.torque_gain, &nn, |g, nn| g * nn), &kq, |a, k| a * k);
        if let Some(wet) = wet {
            let wet = pack(wet);
            (zip_with(&thrust, &wet, |t, w| t * w), zip_with(&torque, &wet, |q, w| q * w))
        } else {
            (thrust, torque)
        }
    }

    /// `tau = Σ T_i [e_i; l_i × e_i] - [0; Σ spin_i Q_i e_i]` (eqs 4-5), the sums over the thrusters in
    /// their order.
    #[inline]
    pub fn wrench(&self, thrust: &Lanes, torque: &Lanes) -> [f64; 6] {
        self.wrench_packed(thrust, torque)
    }

    /// [`ThrusterLanes::wrench`] with the six entries of `tau` as the packed accumulators, without the
    /// products with zero entries ([`Sparsity`]; the same bits for finite thrust and torque, as in
    /// [`ThrusterLanes::inflow`]).
    #[inline(always)]
    fn wrench_packed(&self, thrust: &Lanes, torque: &Lanes) -> [f64; 6] {
        let Sparsity { wrench, reaction, .. } = self.sparsity;
        if (wrench, reaction) == (Sparsity::BLUCY.wrench, Sparsity::BLUCY.reaction) {
            return self.wrench_masked(Sparsity::BLUCY.wrench, Sparsity::BLUCY.reaction, thrust, torque);
        }
        self.wrench_masked(wrench, reaction, thrust, torque)
    }

    /// [`ThrusterLanes::wrench_packed`] with the products of the bits of `wrench` and `reaction`
    /// ([`Sparsity`]); constant masks compile to the products they keep. A pack without any reaction is
    /// `tau` as summed (`tau - 0` is `tau`: never `-0`, summed from `+0`).
    #[inline(always)]
    fn wrench_masked(&self, wrench: u32, reaction: u32, thrust: &Lanes, torque: &Lanes) -> [f64; 6] {
        let mut tau = [f64x2::ZERO; 3];
        let mut react = [f64x2::ZERO; 3];
        for (i, (((u, r), &t), &q)) in self.unit_wrench.iter().zip(&self.reaction).zip(thrust).zip(torque).enumerate() {
            let (t, q) = (f64x2::splat(t), f64x2::splat(q));
            for (p, (acc, &u)) in tau.iter_mut().zip(u).enumerate() {
                if wrench >> (3 * i + p) & 1 != 0 {
                    *acc += u * t;
                }
            }
            for (p, (acc, &r)) in react.iter_mut().zip(r).enumerate() {
                if reaction >> (3 * i + p) & 1 != 0 {
                    *acc += r * q;
                }
            }
        }
        let mut out = [f64x2::ZERO; 3];
        for (p, ((o, &t), &r)) in out.iter_mut().zip(&tau).zip(&react).enumerate() {
            // The thrusters' bits of pack p: 0o111111 << p.
            *o = if reaction & (0o111_111 << p) == 0 { t } else { t - r };
        }
        unpack(&out)
    }

    /// The generalised force alone, `tau` of [`ThrusterLanes::wrench`] at the thrust and torque of
    /// [`ThrusterLanes::thrust_torque`].
    #[inline(always)]
    pub fn tau(&self, rpm: &Lanes, nu_r: &[f64; 6], wet: &Lanes) -> [f64; 6] {
        let (t, q) = self.thrust_torque_packed(rpm, nu_r, Some(wet));
        self.wrench_packed(&unpack(&t), &unpack(&q))
    }

    /// [`ThrusterLanes::tau`] with every thruster fully submerged (`wet` all ones, without the products
    /// with them: the same bits).
    #[inline(always)]
    pub fn tau_submerged(&self, rpm: &Lanes, nu_r: &[f64; 6]) -> [f64; 6] {
        let (t, q) = self.thrust_torque_packed(rpm, nu_r, None);
        self.wrench_packed(&unpack(&t), &unpack(&q))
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
    fn the_sparsity_follows_the_layout_and_gives_the_full_bits() {
        let p = VehicleParams::blucy_default();
        let blucy = ThrusterLanes::new(ThrusterSet::new(&p).thrusters());
        assert_eq!(blucy.sparsity, Sparsity::BLUCY);
        // A vertical thruster off the centre line (l_y != 0) adds a roll-rate inflow (one more product, the
        // rest still skipped) and a roll arm (in the pack it already had).
        let mut moved = p.clone();
        moved.thrusters[2].position[1] = 0.05;
        let moved = ThrusterLanes::new(ThrusterSet::new(&moved).thrusters());
        assert_eq!(moved.sparsity.wrench, Sparsity::BLUCY.wrench);
        assert_eq!(moved.sparsity.inflow, Sparsity::BLUCY.inflow | 1 << 10);
        assert_eq!(moved.sparsity.reaction, Sparsity::BLUCY.reaction);
        // A surge thruster pitched down adds a heave component.
        let mut pitched = p;
        pitched.thrusters[0].direction = [1.0, 0.0, 0.1];
        let pitched = ThrusterLanes::new(ThrusterSet::new(&pitched).thrusters());
        assert_ne!(pitched.sparsity, Sparsity::BLUCY);
        assert_ne!(pitched.sparsity, Sparsity::FULL);
        let (nus, rpms) = cases();
        let wet = [1.0, 0.5, 0.0, 1.0, 0.25, 1.0];
        for lanes in [blucy, moved, pitched] {
            let general = ThrusterLanes { sparsity: Sparsity::FULL, ..lanes.clone() };
            check_against(&lanes, &general, &nus, &rpms, &wet);
        }
    }

    /// `lanes` gives the bits of `general` (the same coefficients with every product).
    fn check_against(lanes: &ThrusterLanes, general: &ThrusterLanes, nus: &[[f64; 6]], rpms: &[Lanes], wet: &Lanes) {
        let wet = *wet;
        for nu in nus.iter().chain(&[[-0.0, 0.0, -0.0, 0.0, -0.0, -0.0], [1e-300, -2e5, 7.0, -1e-9, 0.3, -0.0]]) {
            for rpm in rpms {
                let (a, b) = (lanes.thrust_torque(rpm, nu, &wet), general.thrust_torque(rpm, nu, &wet));
                assert_eq!(
                    (a.0.map(f64::to_bits), a.1.map(f64::to_bits)),
                    (b.0.map(f64::to_bits), b.1.map(f64::to_bits))
                );
                let (x, y) = (lanes.wrench(&a.0, &a.1), general.wrench(&b.0, &b.1));
                assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits), "rpm {rpm:?}, nu {nu:?}");
                let (x, y) = (lanes.tau(rpm, nu, &wet), general.tau(rpm, nu, &wet));
                assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits), "rpm {rpm:?}, nu {nu:?}");
                let (x, y) = (lanes.tau_submerged(rpm, nu), general.tau(rpm, nu, &[1.0; 6]));
                assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits), "rpm {rpm:?}, nu {nu:?}");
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
