//! The six thrusters' thrust, torque and wrench (eqs 4-5) evaluated side by side.
//!
//! [`Thruster::thrust_torque`] evaluates one thruster with two branches (no inflow when the shaft stands
//! still, the astern gain when it turns backwards) and the coefficients of one thruster next to each other.
//! Here every per-thruster coefficient is an array over the six thrusters ("lanes") in two packs of four
//! (thrusters `0..4` and `[4, 5, 4, 5]`: the padding lanes repeat real ones, so that they hold finite
//! values and are never built from zeros), every step of the evaluation a pass over the packs on the
//! four-lane registers of [`crate::control::lanes`] (one AVX2 register per pack inside the plant's
//! dispatch, two SSE2 registers elsewhere), and each branch a select: nothing depends on the data's
//! signs. The arithmetic is exactly that of [`Thruster::thrust_torque`] and [`Thruster::inflow`] (the
//! same operations in the same order on every lane), so the results are identical to the last bit on
//! either instruction set; the tests check this.
//!
//! [`Thruster::thrust_torque`]: super::thruster::Thruster::thrust_torque
//! [`Thruster::inflow`]: super::thruster::Thruster::inflow

use nalgebra::Vector6;

use super::thruster::{Thruster, KQ_LEN, KT_LEN};
use crate::control::lanes::{Lanes, Sse2};
use crate::model::params::N_THRUSTERS;

/// One value per thruster.
pub type PerThruster = [f64; N_THRUSTERS];

/// Six lanes as two packs of four: thrusters `0..4`, then `[4, 5, 4, 5]`.
type Packs = [[f64; 4]; 2];

/// The part of the thrusters' evaluation that depends on the shaft speeds alone, two packs each
/// ([`ThrusterLanes::shafts`]): `n D` with `n = rpm / 60`, the lanes where it is zero, and the thrust's
/// and the torque's gains times `n |n|` (eq 4).
#[derive(Clone, Copy)]
pub(crate) struct Shafts<L: Lanes> {
    nd: [L::V; 2],
    at_rest: [L::M; 2],
    thrust: [L::V; 2],
    torque: [L::V; 2],
}

// The packing below is written out for six thrusters.
const _: () = assert!(N_THRUSTERS == 6);

/// `[a0, a1, a2, a3, a4, a5]` as two packs of four, the second padded with copies of its real lanes.
#[inline]
fn pack(a: &PerThruster) -> Packs {
    [[a[0], a[1], a[2], a[3]], [a[4], a[5], a[4], a[5]]]
}

/// The six real lanes of two packs (the inverse of [`pack`]).
#[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn unpack<L: Lanes>(l: L, v: &[L::V; 2]) -> PerThruster {
    let [a0, a1, a2, a3] = l.store(v[0]);
    let [a4, a5, _, _] = l.store(v[1]);
    [a0, a1, a2, a3, a4, a5]
}

/// A 6-vector `[X, Y, Z, K, M, N]` packed as the thrusters are ([`pack`]): `[X, Y, Z, K]`, `[M, N, M, N]`.
/// (Every lane of the first pack is used: a pack with an idle lane is loaded by LLVM as a narrower load, a
/// broadcast and a blend.)
fn pack6(v: &Vector6<f64>) -> Packs {
    pack(&[v.x, v.y, v.z, v.w, v.a, v.b])
}

/// `Σ_k c_k j^k` for every lane of one pack by Horner's rule, the coefficients `c[k][pack]` of `j^k`
/// (the same operations as the single thruster's `horner` for finite `j`: its first step `0 j + c_last`
/// is `c_last`).
#[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn horner_lanes<L: Lanes, const K: usize>(l: L, c: &[Packs; K], pack: usize, j: L::V) -> L::V {
    let mut rev = c.iter().rev().filter_map(|ck| ck.get(pack));
    let mut p = rev.next().map_or(l.splat(0.0), |&c| l.load(c));
    for &ck in rev {
        p = l.add(l.mul(p, j), l.load(ck));
    }
    p
}

/// Which products of the inflow and the wrench [`ThrusterLanes`] evaluates: per pack, the coefficients
/// that are not exactly zero, found in [`ThrusterLanes::new`] from the thrusters' parameters (any
/// vehicle). Bit `2 k + p` of `inflow`: entry `k` of the inflow axes is non-zero in pack `p` (thrusters
/// `0..4` or `4, 5`); bit `2 i + q` of `wrench` and `reaction`: thruster `i`'s unit wrench and shaft-torque
/// reaction are non-zero in pack `q` of `tau` (`[X, Y, Z, K]` or `[M, N]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Sparsity {
    inflow: u32,
    wrench: u32,
    reaction: u32,
}

impl Sparsity {
    /// Every product (no zero skipped): what the tests compare against.
    #[cfg(test)]
    const FULL: Self = Self { inflow: (1 << 12) - 1, wrench: (1 << 12) - 1, reaction: (1 << 12) - 1 };
    /// Blucy's arrangement (docs/vehicle.md): the pair `(0, 1)` thrusting along `x` from `z = 0`, `(2, 3)`
    /// along `z` and `(4, 5)` along `y` from `y = z = 0`. Its inflow axes `(1 - w) [e; l x e]` are
    /// non-zero in `(u, r)`, `(w, q)` and `(v, r)` only, the unit wrenches `[e; l x e]` in `(X, N)`,
    /// `(Z, M)` and `(Y, N)` (in both packs of `tau` each), the reactions in `K`, `N` and `M`. The
    /// evaluation is compiled for this pattern as a constant (straight-line code without the skipped
    /// products); any other pattern is evaluated with a test per product.
    const BLUCY: Self = Self {
        // (k, p): (u, 0), (v, 1), (w, 0), (q, 0), (r, 0), (r, 1).
        inflow: 1 << 0 | 1 << 3 | 1 << 4 | 1 << 8 | 1 << 10 | 1 << 11,
        // Every thruster has entries in both packs.
        wrench: (1 << 12) - 1,
        // K (pack 0) for the surge pair, N (pack 1) for the vertical pair, M (pack 1) for the lateral one.
        reaction: 0b1010_1010_0101,
    };

    /// The pattern of the packed coefficients: a bit for every pack with a lane that is not zero (either
    /// sign).
    fn of(inflow: &[Packs; 6], unit_wrench: &[Packs; N_THRUSTERS], reaction: &[Packs; N_THRUSTERS]) -> Self {
        let bits = |rows: &[Packs]| {
            let mut mask = 0;
            for (r, row) in rows.iter().enumerate() {
                for (p, v) in row.iter().enumerate() {
                    if v.iter().any(|&x| x != 0.0) {
                        mask |= 1 << (2 * r + p);
                    }
                }
            }
            mask
        };
        Self { inflow: bits(inflow), wrench: bits(unit_wrench), reaction: bits(reaction) }
    }
}

/// The per-thruster coefficients of a [`super::thruster::ThrusterSet`], two packs of four lanes each.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterLanes {
    /// `inflow[k]`: entry `k` of the thrusters' inflow axes `(1 - w_i) [e_i; l_i × e_i]`.
    inflow: [Packs; 6],
    /// Propeller diameters `D_i` [m].
    diameter: Packs,
    /// Advance ratios `J_0,i` where `K_T = 0`.
    j_zero: Packs,
    /// `rho D_i^4 thrust_factor_i` ahead [N s^2].
    thrust_gain: Packs,
    /// The same times `reverse_efficiency_i`, astern [N s^2].
    thrust_gain_astern: Packs,
    /// `rho D_i^5` [N m s^2].
    torque_gain: Packs,
    /// `kt[k]`: the thrusters' coefficients of `J^k` in `K_T(J)`.
    kt: [Packs; KT_LEN],
    /// `kq[k]`: the thrusters' coefficients of `J^k` in `K_Q(J)`.
    kq: [Packs; KQ_LEN],
    /// `unit_wrench[i]`: thruster `i`'s unit wrench `[e_i; l_i × e_i]` in two packs ([`pack6`]).
    unit_wrench: [Packs; N_THRUSTERS],
    /// `reaction[i]`: `[0; spin_i e_i]` (the shaft-torque reaction per unit torque, eq 5), alike.
    reaction: [Packs; N_THRUSTERS],
    /// Which of the inflow's and the wrench's products are evaluated.
    sparsity: Sparsity,
}

// The per-stage passes are forced inline: the release profile (thin LTO) left them out of line, passing the
// packed lanes through memory (measured: 1 408 against 1 376 instructions per plant derivative), and the
// plant step's AVX2 dispatch compiles only what is inlined into it.
#[allow(clippy::inline_always)]
impl ThrusterLanes {
    /// The coefficients of `thrusters`, transposed into lanes.
    pub fn new(thrusters: &[Thruster; N_THRUSTERS]) -> Self {
        let lane = |f: &dyn Fn(&Thruster) -> f64| -> Packs { pack(&thrusters.each_ref().map(f)) };
        let rows = |f: &dyn Fn(&Thruster, usize) -> f64, out: &mut [Packs]| {
            for (k, row) in out.iter_mut().enumerate() {
                *row = pack(&thrusters.each_ref().map(|t| f(t, k)));
            }
        };
        let entry = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(0.0);
        let mut inflow = [[[0.0; 4]; 2]; 6];
        rows(&|t, k| entry(t.inflow_axis().as_slice(), k), &mut inflow);
        let mut kt = [[[0.0; 4]; 2]; KT_LEN];
        rows(&|t, k| entry(t.kt_j(), k), &mut kt);
        let mut kq = [[[0.0; 4]; 2]; KQ_LEN];
        rows(&|t, k| entry(t.kq_j(), k), &mut kq);
        let unit_wrench = thrusters.each_ref().map(|t| pack6(&t.unit_wrench()));
        let reaction = thrusters.each_ref().map(|t| {
            let a = t.reaction_axis();
            pack6(&Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z))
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
    /// ([`Thruster::inflow`], the dot product summed in the same order), as two packs.
    ///
    /// The products of packs whose axes' entries are all zero ([`Sparsity`]) are left out: a sum that
    /// starts from `+0` is never `-0`, and adding `±0` to it changes nothing, so for a finite `nu_r` the
    /// result is the full sum's to the last bit (tested). (A non-finite entry of `nu_r` reaches only the
    /// packs whose axes have it, not every thruster through `0 x inf`; the state is not finite then
    /// either way.)
    #[inline(always)]
    fn inflow<L: Lanes>(&self, l: L, nu_r: &[f64; 6]) -> [L::V; 2] {
        if self.sparsity.inflow == Sparsity::BLUCY.inflow {
            return self.inflow_masked(l, Sparsity::BLUCY.inflow, nu_r);
        }
        self.inflow_masked(l, self.sparsity.inflow, nu_r)
    }

    /// [`ThrusterLanes::inflow`] with the products of the bits of `mask` ([`Sparsity::inflow`]); a
    /// constant `mask` compiles to the products it keeps.
    #[inline(always)]
    fn inflow_masked<L: Lanes>(&self, l: L, mask: u32, nu_r: &[f64; 6]) -> [L::V; 2] {
        let mut va = [l.splat(0.0); 2];
        for (k, (axis, &nk)) in self.inflow.iter().zip(nu_r).enumerate() {
            let n = l.splat(nk);
            for (p, (v, &a)) in va.iter_mut().zip(axis).enumerate() {
                if mask >> (2 * k + p) & 1 != 0 {
                    *v = l.add(*v, l.mul(l.load(a), n));
                }
            }
        }
        va
    }

    /// Thrust `T_i` and shaft torque `Q_i` of every thruster at shaft speeds `rpm` and water-relative
    /// velocity `nu_r`, each scaled by its submerged fraction `wet_i` ([`Thruster::thrust_torque`]).
    #[inline]
    pub fn thrust_torque(&self, rpm: &PerThruster, nu_r: &[f64; 6], wet: &PerThruster) -> (PerThruster, PerThruster) {
        let (thrust, torque) = self.thrust_torque_on(Sse2, rpm, nu_r, Some(wet));
        (unpack(Sse2, &thrust), unpack(Sse2, &torque))
    }

    /// [`ThrusterLanes::thrust_torque`] on the lanes `l`, in packed form; `wet` `None` when every disc is
    /// under water (the products with a submerged fraction of exactly 1 left out: `x 1 = x` to the bit,
    /// NaN included).
    #[inline(always)]
    fn thrust_torque_on<L: Lanes>(
        &self,
        l: L,
        rpm: &PerThruster,
        nu_r: &[f64; 6],
        wet: Option<&PerThruster>,
    ) -> ([L::V; 2], [L::V; 2]) {
        self.thrust_torque_at(l, &self.shafts(l, rpm), nu_r, wet)
    }

    /// What the thrust and torque take from the shaft speeds `rpm` alone ([`Shafts`]), on the lanes `l`:
    /// `n = rpm / 60`, `n D`, whether `n D` is zero, and the gains times `n |n|` (ahead or astern for the
    /// thrust), the operations of [`Thruster::thrust_torque`] on them.
    #[inline(always)]
    pub(crate) fn shafts<L: Lanes>(&self, l: L, rpm: &PerThruster) -> Shafts<L> {
        let rpm = pack(rpm);
        let zero = l.splat(0.0);
        let mut out = Shafts { nd: [zero; 2], at_rest: [l.eq(zero, zero); 2], thrust: [zero; 2], torque: [zero; 2] };
        for (p, &rpm) in rpm.iter().enumerate() {
            let pick = |c: &Packs| l.load(c.get(p).copied().unwrap_or([0.0; 4]));
            let n = l.div(l.load(rpm), l.splat(60.0));
            let nd = l.mul(n, pick(&self.diameter));
            let nn = l.mul(n, l.abs(n));
            let gain = l.select(l.lt(n, zero), pick(&self.thrust_gain_astern), pick(&self.thrust_gain));
            if let (Some(o_nd), Some(o_rest), Some(o_t), Some(o_q)) =
                (out.nd.get_mut(p), out.at_rest.get_mut(p), out.thrust.get_mut(p), out.torque.get_mut(p))
            {
                *o_nd = nd;
                *o_rest = l.eq(nd, zero);
                *o_t = l.mul(gain, nn);
                *o_q = l.mul(pick(&self.torque_gain), nn);
            }
        }
        out
    }

    /// [`ThrusterLanes::thrust_torque_on`] with the shaft speeds' part `shafts` evaluated before
    /// ([`ThrusterLanes::shafts`]; RK4's stages share the shaft speeds of their times).
    #[inline(always)]
    pub(crate) fn thrust_torque_at<L: Lanes>(
        &self,
        l: L,
        shafts: &Shafts<L>,
        nu_r: &[f64; 6],
        wet: Option<&PerThruster>,
    ) -> ([L::V; 2], [L::V; 2]) {
        let va = self.inflow(l, nu_r);
        let wet = wet.map(pack);
        let zero = l.splat(0.0);
        let mut thrust = [zero; 2];
        let mut torque = [zero; 2];
        for (p, ((t_out, q_out), (&va, (((&nd, &at_rest), &thrust_gain), &torque_gain)))) in thrust
            .iter_mut()
            .zip(&mut torque)
            .zip(va.iter().zip(shafts.nd.iter().zip(&shafts.at_rest).zip(&shafts.thrust).zip(&shafts.torque)))
            .enumerate()
        {
            let pick = |c: &Packs| l.load(c.get(p).copied().unwrap_or([0.0; 4]));
            // J = V_a / (n D), 0 for a shaft at rest (the quotient replaced by +0 where n D == 0; a NaN
            // stays NaN).
            let j_raw = l.select(at_rest, zero, l.div(va, nd));
            // Clamped to the first quadrant as `sat(j, 0, J_0)`: MAXPD and MINPD return their second
            // operand when one is NaN, so `0 > j ? 0 : j` then `J_0 < j ? J_0 : j` let NaN through.
            let j = l.min(pick(&self.j_zero), l.max(zero, j_raw));
            let kt = horner_lanes(l, &self.kt, p, j);
            let kq = horner_lanes(l, &self.kq, p, j);
            let thrust = l.mul(thrust_gain, kt);
            let torque = l.mul(torque_gain, kq);
            (*t_out, *q_out) = if let Some(wet) = &wet {
                let w = pick(wet);
                (l.mul(thrust, w), l.mul(torque, w))
            } else {
                (thrust, torque)
            };
        }
        (thrust, torque)
    }

    /// [`ThrusterLanes::thrust_torque`] (`wet` `None` when every disc is under water, the products with
    /// its fractions of exactly 1 left out) and [`ThrusterLanes::wrench`] of them, on the lanes `l`: the
    /// same operations in the same order on every instruction set, so the same bits.
    #[inline(always)]
    pub(crate) fn thrust_torque_wrench_on<L: Lanes>(
        &self,
        l: L,
        rpm: &PerThruster,
        nu_r: &[f64; 6],
        wet: Option<&PerThruster>,
    ) -> (PerThruster, PerThruster, [f64; 6]) {
        let (t, q) = self.thrust_torque_on(l, rpm, nu_r, wet);
        let (t, q) = (unpack(l, &t), unpack(l, &q));
        let tau = self.wrench_on(l, &t, &q);
        (t, q, tau)
    }

    /// `tau = Σ T_i [e_i; l_i × e_i] - [0; Σ spin_i Q_i e_i]` (eqs 4-5), the sums over the thrusters in
    /// their order.
    #[inline]
    pub fn wrench(&self, thrust: &PerThruster, torque: &PerThruster) -> [f64; 6] {
        self.wrench_on(Sse2, thrust, torque)
    }

    /// [`ThrusterLanes::wrench`] on the lanes `l`, the entries of `tau` as two packed accumulators
    /// ([`pack6`]), without the products with zero packs ([`Sparsity`]; the same bits for finite thrust
    /// and torque, as in [`ThrusterLanes::inflow`]).
    #[inline(always)]
    fn wrench_on<L: Lanes>(&self, l: L, thrust: &PerThruster, torque: &PerThruster) -> [f64; 6] {
        let Sparsity { wrench, reaction, .. } = self.sparsity;
        if (wrench, reaction) == (Sparsity::BLUCY.wrench, Sparsity::BLUCY.reaction) {
            return self.wrench_masked(l, Sparsity::BLUCY.wrench, Sparsity::BLUCY.reaction, thrust, torque);
        }
        self.wrench_masked(l, wrench, reaction, thrust, torque)
    }

    /// [`ThrusterLanes::wrench_on`] with the products of the bits of `wrench` and `reaction`
    /// ([`Sparsity`]); constant masks compile to the products they keep. A pack without any reaction is
    /// `tau` as summed; in one with a reaction, the force entries' reactions are sums of `+-0` from `+0`,
    /// `+0` for a finite torque, and `tau - (+0)` is `tau`.
    #[inline(always)]
    fn wrench_masked<L: Lanes>(
        &self,
        l: L,
        wrench: u32,
        reaction: u32,
        thrust: &PerThruster,
        torque: &PerThruster,
    ) -> [f64; 6] {
        let zero = l.splat(0.0);
        let mut tau = [zero; 2];
        let mut react = [zero; 2];
        for (i, (((u, r), &t), &q)) in self.unit_wrench.iter().zip(&self.reaction).zip(thrust).zip(torque).enumerate() {
            let (t, q) = (l.splat(t), l.splat(q));
            for (h, (acc, &u)) in tau.iter_mut().zip(u).enumerate() {
                if wrench >> (2 * i + h) & 1 != 0 {
                    *acc = l.add(*acc, l.mul(l.load(u), t));
                }
            }
            for (h, (acc, &r)) in react.iter_mut().zip(r).enumerate() {
                if reaction >> (2 * i + h) & 1 != 0 {
                    *acc = l.add(*acc, l.mul(l.load(r), q));
                }
            }
        }
        let mut out = [zero; 2];
        for (h, ((o, &t), &r)) in out.iter_mut().zip(&tau).zip(&react).enumerate() {
            // The thrusters' bits of pack h: 0b0101_0101_0101 << h.
            *o = if reaction & (0b0101_0101_0101 << h) == 0 { t } else { l.sub(t, r) };
        }
        unpack(l, &out)
    }

    /// The generalised force alone, `tau` of [`ThrusterLanes::wrench`] at the thrust and torque of
    /// [`ThrusterLanes::thrust_torque`].
    #[inline]
    pub fn tau(&self, rpm: &PerThruster, nu_r: &[f64; 6], wet: &PerThruster) -> [f64; 6] {
        self.tau_on(Sse2, rpm, nu_r, wet)
    }

    /// [`ThrusterLanes::tau`] on the lanes `l`.
    #[inline(always)]
    pub(crate) fn tau_on<L: Lanes>(&self, l: L, rpm: &PerThruster, nu_r: &[f64; 6], wet: &PerThruster) -> [f64; 6] {
        let (t, q) = self.thrust_torque_on(l, rpm, nu_r, Some(wet));
        self.wrench_on(l, &unpack(l, &t), &unpack(l, &q))
    }

    /// [`ThrusterLanes::tau`] with every thruster fully submerged (`wet` all ones, without the products
    /// with them: the same bits).
    #[inline]
    pub fn tau_submerged(&self, rpm: &PerThruster, nu_r: &[f64; 6]) -> [f64; 6] {
        self.tau_submerged_on(Sse2, rpm, nu_r)
    }

    /// [`ThrusterLanes::tau_submerged`] on the lanes `l`.
    #[inline(always)]
    pub(crate) fn tau_submerged_on<L: Lanes>(&self, l: L, rpm: &PerThruster, nu_r: &[f64; 6]) -> [f64; 6] {
        self.tau_submerged_at(l, &self.shafts(l, rpm), nu_r)
    }

    /// [`ThrusterLanes::tau_submerged_on`] with the shaft speeds' part evaluated before.
    #[inline(always)]
    pub(crate) fn tau_submerged_at<L: Lanes>(&self, l: L, shafts: &Shafts<L>, nu_r: &[f64; 6]) -> [f64; 6] {
        let (t, q) = self.thrust_torque_at(l, shafts, nu_r, None);
        self.wrench_on(l, &unpack(l, &t), &unpack(l, &q))
    }

    /// [`ThrusterLanes::tau_on`] with the shaft speeds' part evaluated before.
    #[inline(always)]
    pub(crate) fn tau_at<L: Lanes>(&self, l: L, shafts: &Shafts<L>, nu_r: &[f64; 6], wet: &PerThruster) -> [f64; 6] {
        let (t, q) = self.thrust_torque_at(l, shafts, nu_r, Some(wet));
        self.wrench_on(l, &unpack(l, &t), &unpack(l, &q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuators::thruster::ThrusterSet;
    use crate::model::VehicleParams;

    /// Water-relative velocities with every sign, standing still, and the inflow flipped for reverse
    /// rotation; rpm ahead, astern, zero, tiny and beyond `J_0` (a slow shaft in a fast inflow).
    fn cases() -> (Vec<[f64; 6]>, Vec<PerThruster>) {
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
        assert_eq!(moved.sparsity.inflow, Sparsity::BLUCY.inflow | 1 << 6);
        assert_eq!(moved.sparsity.reaction, Sparsity::BLUCY.reaction);
        // A surge thruster pitched down adds a heave component (a roll arm and a roll-rate inflow), a
        // lateral one rolled a heave force in the second pack.
        let mut pitched = p;
        pitched.thrusters[0].direction = [1.0, 0.0, 0.1];
        pitched.thrusters[5].direction = [0.0, 1.0, 0.2];
        let pitched = ThrusterLanes::new(ThrusterSet::new(&pitched).thrusters());
        assert_ne!(pitched.sparsity, Sparsity::BLUCY);
        assert_ne!(pitched.sparsity, Sparsity::FULL);
        assert_eq!(pitched.sparsity.inflow & (1 << 5 | 1 << 6), 1 << 5 | 1 << 6);
        let (nus, rpms) = cases();
        let wet = [1.0, 0.5, 0.0, 1.0, 0.25, 1.0];
        for lanes in [blucy, moved, pitched] {
            let general = ThrusterLanes { sparsity: Sparsity::FULL, ..lanes.clone() };
            check_against(&lanes, &general, &nus, &rpms, &wet);
        }
    }

    /// `lanes` gives the bits of `general` (the same coefficients with every product).
    fn check_against(
        lanes: &ThrusterLanes,
        general: &ThrusterLanes,
        nus: &[[f64; 6]],
        rpms: &[PerThruster],
        wet: &PerThruster,
    ) {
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

    /// The packs compiled for AVX2 (where the machine has it) give the baseline lanes' bits, for Blucy's
    /// layout and for one the general masks evaluate.
    #[test]
    fn avx2_gives_the_baseline_bits() {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(v3) = pulp::x86::V3::try_new() {
            let mut p = VehicleParams::blucy_default();
            let blucy = ThrusterLanes::new(ThrusterSet::new(&p).thrusters());
            p.thrusters[0].direction = [1.0, 0.0, 0.1];
            p.thrusters[3].position[1] = -0.04;
            let other = ThrusterLanes::new(ThrusterSet::new(&p).thrusters());
            let (nus, rpms) = cases();
            let wet = [1.0, 0.5, 0.0, 1.0, 0.25, 0.75];
            for lanes in [&blucy, &other] {
                for nu in &nus {
                    for rpm in &rpms {
                        let bits = |v: [f64; 6]| v.map(f64::to_bits);
                        let a = v3.vectorize(|| lanes.tau_on(v3, rpm, nu, &wet));
                        assert_eq!(bits(a), bits(lanes.tau(rpm, nu, &wet)), "rpm {rpm:?}, nu {nu:?}");
                        let a = v3.vectorize(|| lanes.tau_submerged_on(v3, rpm, nu));
                        assert_eq!(bits(a), bits(lanes.tau_submerged(rpm, nu)), "rpm {rpm:?}, nu {nu:?}");
                    }
                }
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
        // The surge pair sees the NaN inflow (and the pack it is in); the lateral pair does not.
        assert!(t[0].is_nan() && t[1].is_nan());
        assert!(t[4].is_finite() && t[5].is_finite());
    }
}
