//! Ducted thruster model (Ka 4-70 in nozzle 19A), first-order rpm dynamics and the thrusters' wrench on
//! the hull (eqs 4-5).
//!
//! # Thrust and torque
//! For shaft speed `n` [rev/s] (from rpm, `n = rpm / 60`), propeller diameter `D` and water density `rho`,
//! the standard open-water relations (docs/model.md; Fossen 2021, Ch. 9) with the Ka 4-70 coefficients of
//! [`super::ka470`]:
//!
//! * `T = rho n|n| D^4 K_T(J)`, `Q = rho n|n| D^5 K_Q(J)`, advance ratio `J = V_a / (|n| D)`;
//! * axial inflow `V_a = (1 - w) (v_p . e_i)`, with `w` the wake fraction and `v_p` the water-relative
//!   velocity of the propeller, see [`Thruster::inflow`].
//!
//! # What the Ka 4-70 table does not cover, and how it is modelled here
//! The regression is valid in the first quadrant only (`n > 0`, `0 <= J <= J_0` with `K_T(J_0) = 0`).
//!
//! * **Negative inflow** (`J < 0`, the propeller pushed backwards through the water): `J` is clamped to
//!   0, i.e. the bollard value is used. The true second-quadrant thrust is somewhat larger; the
//!   difference is small at the speeds of this vehicle.
//! * **Beyond `J_0`**: `J` is clamped to `J_0`, which gives zero thrust and the (positive) torque at
//!   `J_0`. The windmilling/braking regime (negative thrust at `J > J_0`) is **not modelled**.
//! * **Reverse rotation** (`n < 0`): the forward formulas are used with the inflow sign flipped
//!   (`J = -V_a / (|n| D)`, the inflow as seen by the reversed propeller), clamped as above, and the
//!   thrust is multiplied by `reverse_efficiency` (a forward-optimised blade in a 19A duct delivers
//!   roughly half its forward thrust astern) with a negative sign. The torque is not reduced: the
//!   reversed blade absorbs about the same torque for less thrust. Torque keeps the sign of `n`.
//! * `n = 0` gives zero thrust and torque (no division by zero: `J` is then taken as 0).
//!
//! `max_thrust` is **not** a hard limit here: physically the thrust follows from the rpm, limited by
//! `max_rpm` (through [`Thruster::rpm_rate`]). `max_thrust` is the allocator's limit.
//!
//! # Shaft-torque reaction (eq 5)
//! A propeller with `spin = +1` is right-handed about `e_i`: positive `n` turns it in the positive
//! (right-hand) sense about `e_i`, i.e. with angular velocity `spin * 2 pi n * e_i`. The motor, fixed to
//! the hull, drives it against the water's drag torque, so the reaction on the hull is opposite to the
//! rotation: `M_Q,i = -spin_i * Q_i * e_i`, with `Q_i` signed like `n_i`. Hence eq 5 reads here
//! `M = Σ l_i × (T_i e_i) - spin_i Q_i e_i` (the paper's `+ Q_i` with the sign made explicit, docs/model.md).
//! A counter-rotating pair (`spin = ±1`) at equal rpm cancels its shaft torques.

use core::f64::consts::PI;

use nalgebra::{Vector3, Vector6};

use super::ka470;
use super::thruster_lanes::{Shafts, ThrusterLanes};
use crate::control::lanes::Lanes;
use crate::math::{exp, powi, sat, sqrt};
use crate::model::params::{ThrusterParams, VehicleParams, N_THRUSTERS};

/// Highest power of `J` in a Ka 4-70 polynomial.
const fn j_degree(terms: &[ka470::Term]) -> usize {
    let mut rest = terms;
    let mut deg = 0;
    while let [(_, _, y), tail @ ..] = rest {
        if *y as usize > deg {
            deg = *y as usize;
        }
        rest = tail;
    }
    deg
}

/// Number of coefficients of `K_T` as a polynomial in `J` alone.
pub(super) const KT_LEN: usize = j_degree(&ka470::KT_TERMS) + 1;
// The closed-form inverse of `rpm_for_thrust_at` relies on `K_T` being a cubic in `J`.
const _: () = assert!(KT_LEN == 4);

/// Number of coefficients of `K_Q` as a polynomial in `J` alone.
pub(super) const KQ_LEN: usize = j_degree(&ka470::KQ_TERMS) + 1;

/// A Ka 4-70 polynomial `Σ c (P/D)^x J^y` at a fixed pitch ratio, as coefficients `a_k` of `Σ a_k J^k`
/// (the `(P/D)^x` factors folded in once at construction). Same polynomial as [`ka470::polynomial`],
/// evaluated by Horner's rule: a few multiply-adds instead of a power per term (performance only; the
/// values agree to rounding).
fn in_j<const L: usize>(terms: &[ka470::Term], pd: f64) -> [f64; L] {
    let mut a = [0.0; L];
    for &(c, x, y) in terms {
        if let Some(ak) = a.get_mut(y as usize) {
            *ak += c * powi(pd, x);
        }
    }
    a
}

/// `Σ a_k J^k` by Horner's rule.
#[inline]
fn horner(a: &[f64], j: f64) -> f64 {
    a.iter().rev().fold(0.0, |p, &c| p * j + c)
}

/// `(Σ a_k J^k, d/dJ Σ a_k J^k)` by Horner's rule (the tests' check of the coefficients).
#[cfg(test)]
fn horner_with_derivative(a: &[f64], j: f64) -> (f64, f64) {
    a.iter().rev().fold((0.0, 0.0), |(p, dp), &c| (p * j + c, dp * j + p))
}

/// Density used by a [`Thruster`] built on its own (sea water, kg/m^3); [`ThrusterSet::new`] sets the
/// vehicle's `rho`.
pub const DEFAULT_RHO: f64 = 1025.0;

/// One ducted thruster with everything cached that the per-step evaluation needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Thruster {
    direction: Vector3<f64>,
    position: Vector3<f64>,
    diameter: f64,
    pitch_ratio: f64,
    max_rpm: f64,
    max_thrust: f64,
    time_constant: f64,
    spin: f64,
    wake_fraction: f64,
    reverse_efficiency: f64,
    allocate: bool,
    rho: f64,
    thrust_factor: f64,
    kt0: f64,
    kq0: f64,
    j_zero: f64,
    /// `[e_i; l_i × e_i]`: the wrench of a unit thrust (eqs 4-5), also the map from `nu_r` to the
    /// propeller's axial velocity, `v_p . e_i = (v + omega × l_i) . e_i = v . e_i + omega . (l_i × e_i)`.
    unit_wrench: Vector6<f64>,
    /// `spin_i e_i`: the shaft-torque reaction per unit torque is `-spin_i Q_i e_i` (eq 5).
    reaction_axis: Vector3<f64>,
    /// `(1 - w) [e_i; l_i × e_i]`: the map from `nu_r` to the axial inflow `V_a` ([`Thruster::inflow`]).
    inflow_axis: Vector6<f64>,
    /// `rho D^4 thrust_factor`: thrust per `n|n| K_T` ahead [N s^2].
    thrust_gain: f64,
    /// `reverse_efficiency rho D^4 thrust_factor`: thrust per `n|n| K_T` astern [N s^2].
    thrust_gain_astern: f64,
    /// `rho D^5`: shaft torque per `n|n| K_Q` [N m s^2].
    torque_gain: f64,
    /// `K_T(J)` at this pitch ratio, coefficients of `J^k`.
    kt_j: [f64; KT_LEN],
    /// `K_Q(J)` at this pitch ratio, coefficients of `J^k`.
    kq_j: [f64; KQ_LEN],
}

impl Thruster {
    /// Builds the thruster from its (already validated, see `VehicleParams::validate`) parameters, with
    /// the density [`DEFAULT_RHO`] and the thrust factor of its `thrust_scale`. Invalid parameters do not panic but give
    /// meaningless (possibly NaN) outputs.
    pub fn new(p: &ThrusterParams) -> Self {
        let d = Vector3::from(p.direction);
        let e = d / d.norm();
        let l = Vector3::from(p.position);
        let arm = l.cross(&e);
        let pd = p.pitch_ratio;
        let unit_wrench = Vector6::new(e.x, e.y, e.z, arm.x, arm.y, arm.z);
        Self {
            direction: e,
            position: l,
            unit_wrench,
            inflow_axis: unit_wrench * (1.0 - p.wake_fraction),
            thrust_gain: 0.0,
            thrust_gain_astern: 0.0,
            torque_gain: 0.0,
            reaction_axis: e * p.spin,
            diameter: p.diameter,
            pitch_ratio: pd,
            max_rpm: p.max_rpm,
            max_thrust: p.max_thrust,
            time_constant: p.time_constant,
            spin: p.spin,
            wake_fraction: p.wake_fraction,
            reverse_efficiency: p.reverse_efficiency,
            allocate: p.allocate,
            rho: DEFAULT_RHO,
            thrust_factor: p.thrust_scale,
            kt0: ka470::k_t(0.0, pd),
            kq0: ka470::k_q(0.0, pd),
            j_zero: ka470::j_zero(pd),
            kt_j: in_j(&ka470::KT_TERMS, pd),
            kq_j: in_j(&ka470::KQ_TERMS, pd),
        }
        .with_gains()
    }

    /// The gains of [`Thruster::thrust_torque`] from `rho`, `D`, the thrust factor and the reverse
    /// efficiency (after any of them changed).
    fn with_gains(mut self) -> Self {
        let d = self.diameter;
        let d4 = d * d * d * d;
        self.thrust_gain = self.rho * d4 * self.thrust_factor;
        self.thrust_gain_astern = self.reverse_efficiency * self.thrust_gain;
        self.torque_gain = self.rho * d4 * d;
        self
    }

    /// The same thruster in water of density `rho` [kg/m^3].
    #[must_use]
    pub fn with_density(mut self, rho: f64) -> Self {
        self.rho = rho;
        self.with_gains()
    }

    /// The same thruster with its thrust coefficient `K_T` scaled once more by `factor` (Case 2
    /// uncertainty on the thrust coefficients, docs/scenarios.md), on top of the vehicle's
    /// `thrust_scale`. The torque coefficient is left unchanged.
    #[must_use]
    pub fn with_thrust_factor(mut self, factor: f64) -> Self {
        self.thrust_factor *= factor;
        self.with_gains()
    }

    /// Unit direction `e_i` of positive thrust (body axes).
    pub fn direction(&self) -> Vector3<f64> {
        self.direction
    }

    /// Position `l_i` of the propeller from the body origin [m].
    pub fn position(&self) -> Vector3<f64> {
        self.position
    }

    /// Propeller diameter `D` [m].
    pub fn diameter(&self) -> f64 {
        self.diameter
    }

    /// Pitch ratio `P/D`.
    pub fn pitch_ratio(&self) -> f64 {
        self.pitch_ratio
    }

    /// Maximum shaft speed [rpm] (both directions).
    pub fn max_rpm(&self) -> f64 {
        self.max_rpm
    }

    /// The allocator's thrust limit `max_thrust` [N] (not applied by [`Thruster::thrust_torque`]).
    pub fn max_thrust(&self) -> f64 {
        self.max_thrust
    }

    /// Time constant of the first-order rpm response [s].
    pub fn time_constant(&self) -> f64 {
        self.time_constant
    }

    /// Sense of rotation for positive thrust (`+1` right-handed about `e_i`, `-1` left-handed).
    pub fn spin(&self) -> f64 {
        self.spin
    }

    /// Wake fraction `w`.
    pub fn wake_fraction(&self) -> f64 {
        self.wake_fraction
    }

    /// Reverse-thrust efficiency (fraction of forward thrust delivered at the same |rpm| astern).
    pub fn reverse_efficiency(&self) -> f64 {
        self.reverse_efficiency
    }

    /// Whether the allocator commands this thruster.
    pub fn allocate(&self) -> bool {
        self.allocate
    }

    /// Water density `rho` used [kg/m^3].
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// Multiplier on `K_T` (1 for the nominal thruster).
    pub fn thrust_factor(&self) -> f64 {
        self.thrust_factor
    }

    /// Bollard (`J = 0`) thrust coefficient `K_T(0, P/D)` (without the thrust factor).
    pub fn bollard_kt(&self) -> f64 {
        self.kt0
    }

    /// Bollard (`J = 0`) torque coefficient `K_Q(0, P/D)`.
    pub fn bollard_kq(&self) -> f64 {
        self.kq0
    }

    /// Advance ratio `J_0` where `K_T = 0` (see [`ka470::j_zero`]).
    pub fn j_zero(&self) -> f64 {
        self.j_zero
    }

    /// `K_T(J)` at this pitch ratio as coefficients of `J^k`.
    pub(super) fn kt_j(&self) -> &[f64; KT_LEN] {
        &self.kt_j
    }

    /// `K_Q(J)` at this pitch ratio as coefficients of `J^k`.
    pub(super) fn kq_j(&self) -> &[f64; KQ_LEN] {
        &self.kq_j
    }

    /// `spin_i e_i`, the shaft-torque reaction per unit torque (negated, eq 5).
    pub(super) fn reaction_axis(&self) -> Vector3<f64> {
        self.reaction_axis
    }

    /// `[e_i; l_i × e_i]`, the wrench of a unit thrust (eqs 4-5).
    pub(super) fn unit_wrench(&self) -> Vector6<f64> {
        self.unit_wrench
    }

    /// `(thrust gain ahead, thrust gain astern, torque gain)` of [`Thruster::thrust_torque`].
    pub(super) fn gains(&self) -> (f64, f64, f64) {
        (self.thrust_gain, self.thrust_gain_astern, self.torque_gain)
    }

    /// Bollard thrust per `n|n|`: `rho D^4 K_T(0) * thrust_factor` [N s^2].
    fn bollard_gain(&self) -> f64 {
        self.rho * self.diameter * self.diameter * self.diameter * self.diameter * self.kt0 * self.thrust_factor
    }

    /// Largest forward and astern bollard thrust magnitudes reachable within `max_rpm`
    /// (`rho n_max^2 D^4 K_T(0)`, times `reverse_efficiency` astern) [N].
    pub fn bollard_thrust_at_max_rpm(&self) -> (f64, f64) {
        let n = self.max_rpm / 60.0;
        let fwd = self.bollard_gain() * n * n;
        (fwd, self.reverse_efficiency * fwd)
    }

    /// Thrust limits `(lo, hi)` [N] for the allocator: `hi = min(max_thrust, forward bollard thrust at
    /// max_rpm)`, `lo = -min(max_thrust, astern bollard thrust at max_rpm)`.
    pub fn thrust_limits(&self) -> (f64, f64) {
        let (fwd, rev) = self.bollard_thrust_at_max_rpm();
        (-self.max_thrust.min(rev), self.max_thrust.min(fwd))
    }

    /// The coefficients `[a_0, a_1, a_2, a_3]` of `K_T(J) = a_0 + a_1 J + a_2 J^2 + a_3 J^3` at this pitch
    /// ratio (the Ka 4-70 regression with the `(P/D)^x` factors folded in).
    pub fn kt_coefficients(&self) -> [f64; 4] {
        self.kt_j
    }

    /// `(1 - w) [e_i; l_i × e_i]`, the map from `nu_r` to the axial inflow of [`Thruster::inflow`].
    pub fn inflow_axis(&self) -> Vector6<f64> {
        self.inflow_axis
    }

    /// Axial inflow `V_a = (1 - w) (v_p . e_i)` [m/s] from the water-relative body velocity
    /// `nu_r = [u_r, v_r, w_r, p, q, r]`.
    ///
    /// Deviation from the plain `(nu_r linear) . e_i` of docs/model.md: the propeller's velocity includes
    /// the rotational part, `v_p = v_r + omega × l_i` (velocity of a body-fixed point of a rigid body),
    /// which matters for off-centre thrusters while turning; at zero angular rate both agree.
    pub fn inflow(&self, nu_r: &Vector6<f64>) -> f64 {
        // v_p . e_i = v . e_i + (omega × l_i) . e_i = v . e_i + omega . (l_i × e_i) (scalar triple
        // product), i.e. `[e_i; l_i × e_i] . nu_r` with the vector cached at construction.
        self.inflow_axis.dot(nu_r)
    }

    /// Thrust `T` [N] and shaft torque `Q` [N m] at shaft speed `rpm` and axial inflow `v_a` [m/s]
    /// (`T = rho n|n| D^4 K_T(J)`, `Q = rho n|n| D^5 K_Q(J)`, docs/model.md; reverse and out-of-table
    /// operation as described in the module documentation). Both carry the sign of `rpm`; NaN inputs give NaN.
    #[inline]
    pub fn thrust_torque(&self, rpm: f64, v_a: f64) -> (f64, f64) {
        let n = rpm / 60.0;
        // J = V_own / (|n| D) with the inflow as seen by the propeller in its own sense of thrust (flipped
        // for reverse rotation): V_own / |n| = V_a / n, so no branch on the sign of n.
        let nd = n * self.diameter;
        let j_raw = if nd == 0.0 { 0.0 } else { v_a / nd };
        // Outside the first quadrant: clamp (module docs). `sat` lets NaN through.
        let j = sat(j_raw, 0.0, self.j_zero);
        let nn = n * n.abs();
        let gain = if n < 0.0 { self.thrust_gain_astern } else { self.thrust_gain };
        let thrust = gain * nn * horner(&self.kt_j, j);
        let torque = self.torque_gain * nn * horner(&self.kq_j, j);
        (thrust, torque)
    }

    /// First-order rpm dynamics `d rpm / dt = (sat(rpm_cmd, ±max_rpm) - rpm) / time_constant`
    /// [rpm/s] (a first-order motor lag, docs/model.md; the paper gives no motor model).
    pub fn rpm_rate(&self, rpm: f64, rpm_cmd: f64) -> f64 {
        (sat(rpm_cmd, -self.max_rpm, self.max_rpm) - rpm) / self.time_constant
    }

    /// The shaft speed `h` seconds after `rpm0` with `rpm_cmd` held: the exact solution of the first-order
    /// lag of [`Thruster::rpm_rate`], `c + (rpm0 - c) exp(-h / time_constant)` with `c = sat(rpm_cmd,
    /// ±max_rpm)`. Unlike an explicit integrator it is stable for any positive time constant and any step.
    #[inline]
    pub fn rpm_after(&self, rpm0: f64, rpm_cmd: f64, h: f64) -> f64 {
        self.rpm_decayed(rpm0, rpm_cmd, self.lag_decay(h))
    }

    /// The lag's decay `exp(-h / time_constant)` over `h` seconds, the factor of [`Thruster::rpm_after`]
    /// (computed once per step length by a caller that advances several shaft speeds over it).
    #[inline]
    pub fn lag_decay(&self, h: f64) -> f64 {
        exp(-h / self.time_constant)
    }

    /// [`Thruster::rpm_after`] with its decay `exp(-h / time_constant)` given ([`Thruster::lag_decay`]):
    /// `c + (rpm0 - c) decay`, `c = sat(rpm_cmd, ±max_rpm)`.
    #[inline]
    pub fn rpm_decayed(&self, rpm0: f64, rpm_cmd: f64, decay: f64) -> f64 {
        let c = sat(rpm_cmd, -self.max_rpm, self.max_rpm);
        c + (rpm0 - c) * decay
    }

    /// The rpm that produces `thrust` at the axial inflow `v_a` (same sign convention as
    /// [`Thruster::thrust_torque`]): the inverse of `T = rho n|n| D^4 K_T(J)`, `J = V_a / (|n| D)` (docs/model.md:
    /// "the inverse of the current-J characteristic"). With no inflow in the propeller's own sense it is
    /// the bollard inverse. Clamped to `±max_rpm`.
    ///
    /// `K_T` is a cubic in `J` (`a_0 + a_1 J + a_2 J^2 + a_3 J^3` at this pitch ratio), so with `v = V / D`
    /// (that is `J = v / n`) the thrust equation `n^2 K_T(v / n) = T'` (`T'` the thrust over
    /// `eff rho D^4 thrust_factor`) times `n` is the cubic
    /// `f(n) = a_0 n^3 + a_1 v n^2 + (a_2 v^2 - T') n + a_3 v^3 = 0`, valid on the first quadrant
    /// `n >= n_min = v / J_0`, where `n^2 K_T` increases monotonically (`K_T' < 0`). It is solved by three
    /// Halley steps (cubic convergence) from the root of its quadratic part (the `a_3` term dropped), which
    /// is within about 20 % on the whole operating range (the error cubed, roughly, at each step): the result
    /// is the root to rounding (checked against bisection to 1e-12 by the tests), with a fixed amount of work
    /// and no data-dependent branch.
    pub fn rpm_for_thrust_at(&self, thrust: f64, v_a: f64) -> f64 {
        if thrust == 0.0 || !thrust.is_finite() || !v_a.is_finite() {
            return self.rpm_for_thrust(thrust);
        }
        let reverse = thrust < 0.0;
        let v_own = if reverse { -v_a } else { v_a };
        if v_own <= 0.0 {
            return self.rpm_for_thrust(thrust);
        }
        let eff = if reverse { self.reverse_efficiency } else { 1.0 };
        let d = self.diameter;
        let target = thrust.abs() / (eff * self.rho * d * d * d * d * self.thrust_factor);
        let [a0, a1, a2, a3] = self.kt_j;
        let v = v_own / d;
        // Below n_min the propeller is at or beyond J = j_zero and gives no thrust.
        let n_min = (v / self.j_zero) * (1.0 + 1e-9);
        let (b, c, e) = (a1 * v, a2 * v * v - target, a3 * v * v * v);
        // Root of a0 n^2 + b n + c (the quadratic part; no real root: its vertex).
        let disc = (b * b - 4.0 * a0 * c).max(0.0);
        let mut n = ((-b + sqrt(disc)) / (2.0 * a0)).max(n_min);
        for _ in 0..3 {
            let f = ((a0 * n + b) * n + c) * n + e;
            let f1 = (3.0 * a0 * n + 2.0 * b) * n + c;
            let f2 = 6.0 * a0 * n + 2.0 * b;
            let step = 2.0 * f * f1 / (2.0 * f1 * f1 - f * f2);
            // A vanishing denominator (never on the first quadrant) must not poison the result.
            n = if step.is_finite() { (n - step).max(n_min) } else { n };
        }
        let rpm = 60.0 * if reverse { -n } else { n };
        sat(rpm, -self.max_rpm, self.max_rpm)
    }

    /// Shaft speed [rpm] that gives `thrust` [N] at bollard (`J = 0`): the inverse of
    /// `T = rho n|n| D^4 K_T(0)` (times `reverse_efficiency` for `T < 0`), clamped to `±max_rpm`.
    /// NaN gives NaN.
    pub fn rpm_for_thrust(&self, thrust: f64) -> f64 {
        let g = self.bollard_gain();
        let n = if thrust < 0.0 { -sqrt(-thrust / (self.reverse_efficiency * g)) } else { sqrt(thrust / g) };
        sat(60.0 * n, -self.max_rpm, self.max_rpm)
    }
}

/// The motor-lag decays `exp(-h / T_i)` of every thruster over `h` seconds ([`Thruster::lag_decay`]), the
/// exponential evaluated once per run of equal time constants (the thrusters usually share one).
pub fn lag_decays(thrusters: &[Thruster; N_THRUSTERS], h: f64) -> [f64; N_THRUSTERS] {
    let mut out = [0.0; N_THRUSTERS];
    let mut last: Option<(u64, f64)> = None;
    for (o, th) in out.iter_mut().zip(thrusters) {
        let tc = th.time_constant().to_bits();
        let decay = match last {
            Some((prev, d)) if prev == tc => d,
            _ => th.lag_decay(h),
        };
        last = Some((tc, decay));
        *o = decay;
    }
    out
}

/// The thrusters' combined effect on the hull at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrusterWrench {
    /// Generalised force `[X, Y, Z, K, M, N]` on the body (eqs 4-5, shaft-torque reaction included).
    pub tau: Vector6<f64>,
    /// Thrust `T_i` of each thruster [N].
    pub thrust: [f64; N_THRUSTERS],
    /// Shaft torque `Q_i` of each thruster [N m], signed like its rpm.
    pub torque: [f64; N_THRUSTERS],
}

/// The vehicle's six thrusters.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterSet {
    thrusters: [Thruster; N_THRUSTERS],
    /// The same thrusters' coefficients side by side, what the per-step wrench evaluates.
    lanes: ThrusterLanes,
    rho: f64,
    /// The motor-lag decays of the plant step the set was prepared for ([`ThrusterSet::with_lag_step`]).
    lag_step: Option<LagStep>,
}

/// The motor-lag decays `exp(-h / T_i)` of one plant step length `dt` at RK4's stage offsets `h = dt / 2`
/// and `h = dt`: constant over a run, so computed once instead of at every step.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LagStep {
    dt: f64,
    half: [f64; N_THRUSTERS],
    full: [f64; N_THRUSTERS],
}

impl ThrusterSet {
    /// The thrusters of `params` (already validated) in water of density `params.rho`.
    pub fn new(params: &VehicleParams) -> Self {
        Self::with_thrust_factor(params, [1.0; N_THRUSTERS])
    }

    /// As [`ThrusterSet::new`], with thruster `i`'s `K_T` scaled by `factor[i]` (Case 2 uncertainty).
    pub fn with_thrust_factor(params: &VehicleParams, factor: [f64; N_THRUSTERS]) -> Self {
        let rho = params.rho;
        let mut k = 0;
        let thrusters = params.thrusters.each_ref().map(|p| {
            let f = factor.get(k).copied().unwrap_or(1.0);
            k += 1;
            Thruster::new(p).with_density(rho).with_thrust_factor(f)
        });
        Self { lanes: ThrusterLanes::new(&thrusters), thrusters, rho, lag_step: None }
    }

    /// The same set with the motor-lag decays of a plant step of `dt` seconds kept
    /// ([`ThrusterSet::step_decays`]), for a simulation that steps at a fixed `dt`.
    #[must_use]
    pub fn with_lag_step(mut self, dt: f64) -> Self {
        self.lag_step =
            Some(LagStep { dt, half: lag_decays(&self.thrusters, 0.5 * dt), full: lag_decays(&self.thrusters, dt) });
        self
    }

    /// The decays `exp(-h / T_i)` ([`lag_decays`]) at `h = dt / 2` and `h = dt`: the kept ones when `dt`
    /// is the step the set was prepared for ([`ThrusterSet::with_lag_step`]), computed otherwise (the same
    /// values either way).
    #[inline]
    pub fn step_decays(&self, dt: f64) -> ([f64; N_THRUSTERS], [f64; N_THRUSTERS]) {
        match &self.lag_step {
            Some(l) if l.dt.to_bits() == dt.to_bits() => (l.half, l.full),
            _ => (lag_decays(&self.thrusters, 0.5 * dt), lag_decays(&self.thrusters, dt)),
        }
    }

    /// The individual thrusters.
    pub fn thrusters(&self) -> &[Thruster; N_THRUSTERS] {
        &self.thrusters
    }

    /// Water density `rho` [kg/m^3].
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// Wrench of all thrusters at shaft speeds `rpm` and water-relative velocity `nu_r`:
    /// eq 4, `F = Σ T_i e_i`, and eq 5, `M = Σ l_i × (T_i e_i) - spin_i Q_i e_i` (reaction sign: module
    /// docs).
    pub fn wrench(&self, rpm: &[f64; N_THRUSTERS], nu_r: &Vector6<f64>) -> ThrusterWrench {
        self.wrench_immersed(rpm, nu_r, &[1.0; N_THRUSTERS])
    }

    /// As [`ThrusterSet::wrench`], with thruster `i`'s thrust and torque scaled by its submerged fraction
    /// `immersion[i]` in `[0, 1]` (0: out of the water, no thrust; see `model::surface`).
    pub fn wrench_immersed(
        &self,
        rpm: &[f64; N_THRUSTERS],
        nu_r: &Vector6<f64>,
        immersion: &[f64; N_THRUSTERS],
    ) -> ThrusterWrench {
        let nu = [nu_r.x, nu_r.y, nu_r.z, nu_r.w, nu_r.a, nu_r.b];
        let (thrust, torque) = self.lanes.thrust_torque(rpm, &nu, immersion);
        ThrusterWrench { tau: Vector6::from(self.lanes.wrench(&thrust, &torque)), thrust, torque }
    }

    /// [`ThrusterSet::wrench_immersed`] on the lanes `l` from `nu_r` as an array, `immersion` `None` when
    /// every disc is under water (every fraction exactly 1: the same bits without the products with it).
    #[allow(clippy::inline_always)] // an AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    #[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
    pub(crate) fn wrench_immersed_on<L: Lanes>(
        &self,
        l: L,
        rpm: &[f64; N_THRUSTERS],
        nu_r: &[f64; 6],
        immersion: Option<&[f64; N_THRUSTERS]>,
    ) -> ThrusterWrench {
        let (thrust, torque, tau) = self.lanes.thrust_torque_wrench_on(l, rpm, nu_r, immersion);
        ThrusterWrench { tau: Vector6::from(tau), thrust, torque }
    }

    /// The generalised force of [`ThrusterSet::wrench_immersed`] alone, `tau = Σ T_i [e_i; l_i × e_i] -
    /// [0; Σ spin_i Q_i e_i]` (eqs 4-5, the same sums as `F = Σ T_i e_i`, `M = Σ l_i × (T_i e_i) - spin_i
    /// Q_i e_i`, with the unit wrenches cached; all six thrusters side by side, [`ThrusterLanes`]), from
    /// `nu_r` as an array `[u_r, v_r, w_r, p, q, r]`: what the plant's derivative needs.
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    pub fn tau_immersed(&self, rpm: &[f64; N_THRUSTERS], nu_r: &[f64; 6], immersion: &[f64; N_THRUSTERS]) -> [f64; 6] {
        self.lanes.tau(rpm, nu_r, immersion)
    }

    /// [`ThrusterSet::tau_immersed`] with every thruster fully under water (immersion exactly 1 for all:
    /// the same bits without the products with it).
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    pub fn tau_submerged(&self, rpm: &[f64; N_THRUSTERS], nu_r: &[f64; 6]) -> [f64; 6] {
        self.lanes.tau_submerged(rpm, nu_r)
    }

    /// What the thrusters' wrench takes from the shaft speeds `rpm` alone, on the four-lane registers `l`
    /// ([`Shafts`]): evaluated once for the RK4 stages that share them.
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    #[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
    pub(crate) fn shafts_on<L: Lanes>(&self, l: L, rpm: &[f64; N_THRUSTERS]) -> Shafts<L> {
        self.lanes.shafts(l, rpm)
    }

    /// [`ThrusterSet::tau_immersed`] on the four-lane registers `l` at the shaft speeds' part `shafts`
    /// ([`ThrusterSet::shafts_on`]; the same bits on every instruction set).
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    #[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
    pub(crate) fn tau_immersed_on<L: Lanes>(
        &self,
        l: L,
        shafts: &Shafts<L>,
        nu_r: &[f64; 6],
        immersion: &[f64; N_THRUSTERS],
    ) -> [f64; 6] {
        self.lanes.tau_at(l, shafts, nu_r, immersion)
    }

    /// [`ThrusterSet::tau_submerged`] on the four-lane registers `l` at the shaft speeds' part `shafts`
    /// ([`ThrusterSet::shafts_on`]; the same bits on every instruction set).
    #[allow(clippy::inline_always)] // the plant step's AVX2 dispatch compiles only what is inlined into it.
    #[inline(always)]
    #[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the simulator, which needs `std`.
    pub(crate) fn tau_submerged_on<L: Lanes>(&self, l: L, shafts: &Shafts<L>, nu_r: &[f64; 6]) -> [f64; 6] {
        self.lanes.tau_submerged_at(l, shafts, nu_r)
    }

    /// First-order rpm dynamics of every thruster (see [`Thruster::rpm_rate`]) [rpm/s].
    pub fn rpm_rates(&self, rpm: &[f64; N_THRUSTERS], rpm_cmd: &[f64; N_THRUSTERS]) -> [f64; N_THRUSTERS] {
        let mut out = [0.0; N_THRUSTERS];
        for (((o, th), &n), &c) in out.iter_mut().zip(&self.thrusters).zip(rpm).zip(rpm_cmd) {
            *o = th.rpm_rate(n, c);
        }
        out
    }

    /// Total shaft power, see [`shaft_power`].
    pub fn shaft_power(&self, rpm: &[f64; N_THRUSTERS], torque: &[f64; N_THRUSTERS]) -> f64 {
        shaft_power(rpm, torque)
    }
}

/// Total shaft power `P = Σ 2 pi |n_i Q_i|` [W] (`n_i = rpm_i / 60` in rev/s; power delivered to the
/// propellers, not the electrical power).
pub fn shaft_power(rpm: &[f64; N_THRUSTERS], torque: &[f64; N_THRUSTERS]) -> f64 {
    rpm.iter().zip(torque).map(|(&n, &q)| 2.0 * PI * (n / 60.0 * q).abs()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> ThrusterSet {
        ThrusterSet::new(&VehicleParams::blucy_default())
    }

    fn surge() -> Thruster {
        set().thrusters()[0].clone()
    }

    #[test]
    fn polynomial_in_j_is_the_ka470_regression() {
        // The per-thruster Horner form must be the same polynomial as the table's, over the valid P/D
        // range and the first quadrant, and its derivative the polynomial's slope.
        for pd in [0.6, 0.8, 1.0, 1.2, 1.4] {
            let kt: [f64; KT_LEN] = in_j(&ka470::KT_TERMS, pd);
            let kq: [f64; KQ_LEN] = in_j(&ka470::KQ_TERMS, pd);
            for i in 0..=50 {
                let j = ka470::j_zero(pd) * f64::from(i) / 50.0;
                assert!((horner(&kt, j) - ka470::k_t(j, pd)).abs() < 1e-14, "K_T at J = {j}, P/D = {pd}");
                assert!((horner(&kq, j) - ka470::k_q(j, pd)).abs() < 1e-14, "K_Q at J = {j}, P/D = {pd}");
                let h = 1e-5;
                let slope = (ka470::k_t(j + h, pd) - ka470::k_t(j - h, pd)) / (2.0 * h);
                let (v, d) = horner_with_derivative(&kt, j);
                assert!((v - ka470::k_t(j, pd)).abs() < 1e-14);
                assert!((d - slope).abs() < 1e-8, "dK_T/dJ at J = {j}: {d} vs {slope}");
            }
        }
    }

    #[test]
    fn kept_lag_decays_are_the_computed_ones() {
        let mut p = VehicleParams::blucy_default();
        p.thrusters[3].time_constant = 0.3;
        let s = ThrusterSet::new(&p);
        let kept = s.clone().with_lag_step(0.05);
        for dt in [0.05, 0.02, 0.1] {
            let (half, full) = kept.step_decays(dt);
            assert_eq!((half, full), s.step_decays(dt), "dt {dt}");
            for ((th, h), f) in s.thrusters().iter().zip(half).zip(full) {
                assert_eq!(h, th.lag_decay(0.5 * dt));
                assert_eq!(f, th.lag_decay(dt));
            }
        }
        assert_ne!(kept.step_decays(0.05).0[3], kept.step_decays(0.05).0[0]);
    }

    #[test]
    fn zero_rpm_gives_zero_thrust_and_torque() {
        let s = set();
        for th in s.thrusters() {
            for v in [-2.0, 0.0, 0.7] {
                let (t, q) = th.thrust_torque(0.0, v);
                assert_eq!((t, q), (0.0, 0.0));
            }
        }
        let w = s.wrench(&[0.0; 6], &Vector6::new(0.5, 0.1, -0.2, 0.1, 0.0, 0.3));
        assert_eq!(w.tau, Vector6::zeros());
    }

    #[test]
    fn bollard_matches_formula_and_scales_with_rpm_squared() {
        let s = set();
        let th = &s.thrusters()[0];
        let (t1, q1) = th.thrust_torque(1000.0, 0.0);
        let n = 1000.0 / 60.0;
        let d = th.diameter();
        assert!((t1 - 1025.0 * n * n * d.powi(4) * ka470::k_t(0.0, 1.0)).abs() < 1e-12 * t1);
        assert!((q1 - 1025.0 * n * n * d.powi(5) * ka470::k_q(0.0, 1.0)).abs() < 1e-12 * q1);
        let (t2, q2) = th.thrust_torque(2000.0, 0.0);
        assert!((t2 / t1 - 4.0).abs() < 1e-12);
        assert!((q2 / q1 - 4.0).abs() < 1e-12);
    }

    #[test]
    fn thrust_decreases_with_inflow_at_fixed_rpm() {
        let th = &surge();
        let rpm = 1500.0;
        let mut prev = f64::INFINITY;
        for k in 0..=40 {
            let v = 0.05 * f64::from(k);
            let (t, _) = th.thrust_torque(rpm, v);
            assert!(t <= prev, "thrust grew with inflow at v = {v}");
            assert!(t >= 0.0);
            prev = t;
        }
        // Beyond J_0 the thrust is zero (windmilling not modelled), torque still positive.
        let v_big = 2.0 * th.j_zero() * rpm / 60.0 * th.diameter() / (1.0 - th.wake_fraction());
        let (t, q) = th.thrust_torque(rpm, v_big);
        assert!(t.abs() < 1e-9, "{t}");
        assert!(q > 0.0);
        // Negative inflow is clamped to the bollard value.
        assert_eq!(th.thrust_torque(rpm, -0.5), th.thrust_torque(rpm, 0.0));
    }

    #[test]
    fn reverse_rotation_is_weaker_and_negative() {
        let th = &surge();
        let (tf, qf) = th.thrust_torque(1500.0, 0.0);
        let (tr, qr) = th.thrust_torque(-1500.0, 0.0);
        assert!((tr + th.reverse_efficiency() * tf).abs() < 1e-12 * tf);
        assert!((qr + qf).abs() < 1e-12 * qf);
        // Astern, moving astern is inflow for the reversed propeller: thrust magnitude drops.
        let (tr_moving, _) = th.thrust_torque(-1500.0, -0.5);
        assert!(tr_moving > tr && tr_moving < 0.0);
        // Moving ahead while reversing is negative inflow for it: clamped to bollard.
        assert_eq!(th.thrust_torque(-1500.0, 0.5).0, tr);
    }

    #[test]
    fn rpm_for_thrust_inverts_bollard_forward_and_reverse() {
        for th in set().thrusters() {
            let (lo, hi) = th.thrust_limits();
            assert!(lo < 0.0 && hi > 0.0);
            for k in -10..=10 {
                let t = if k < 0 { -lo * f64::from(k) / 10.0 } else { hi * f64::from(k) / 10.0 };
                let rpm = th.rpm_for_thrust(t);
                assert!(rpm.abs() <= th.max_rpm() + 1e-9);
                let (t_back, _) = th.thrust_torque(rpm, 0.0);
                assert!((t_back - t).abs() < 1e-9 * (1.0 + t.abs()), "T {t} -> rpm {rpm} -> T {t_back}");
            }
            // Beyond reach the rpm saturates.
            assert_eq!(th.rpm_for_thrust(1e6), th.max_rpm());
            assert_eq!(th.rpm_for_thrust(-1e6), -th.max_rpm());
            assert!(th.rpm_for_thrust(f64::NAN).is_nan());
        }
    }

    #[test]
    fn rpm_for_thrust_at_inverts_the_characteristic_in_motion() {
        let th = surge();
        for &v_a in &[0.0, 0.2, 0.45, 0.8, -0.3] {
            for &t in &[1.0, 5.0, 20.0, 35.0, -3.0, -15.0] {
                let rpm = th.rpm_for_thrust_at(t, v_a);
                let (got, _) = th.thrust_torque(rpm, v_a);
                if rpm.abs() >= th.max_rpm() {
                    // Out of reach at this inflow: the limit rpm gives less than asked, never more.
                    assert!(got.abs() < t.abs(), "T = {t}, V_a = {v_a}: saturated yet {got}");
                } else {
                    assert!((got - t).abs() < 1e-6 * t.abs().max(1.0), "T = {t}, V_a = {v_a}: got {got}");
                }
            }
        }
        // Forward inflow costs rpm: more rpm than at bollard for the same thrust.
        assert!(th.rpm_for_thrust_at(20.0, 0.45) > th.rpm_for_thrust(20.0));
    }

    #[test]
    fn rpm_for_thrust_at_is_the_root_to_rounding() {
        // Reference: bisection on n^2 K_T(v / n) = T' over the first quadrant, to the last bit.
        let s = ThrusterSet::with_thrust_factor(&VehicleParams::blucy_default(), [1.04, 0.96, 1.0, 1.0, 1.0, 1.0]);
        for th in s.thrusters() {
            for &v_a in &[0.01, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, -0.2, -0.5] {
                for &t in &[1e-4, 0.01, 0.1, 0.5, 1.0, 3.0, 8.0, 15.0, 25.0, 39.0, -0.05, -2.0, -9.0, -20.0] {
                    let rpm = th.rpm_for_thrust_at(t, v_a);
                    let reverse = t < 0.0;
                    let v_own = if reverse { -v_a } else { v_a };
                    let delivered = |n: f64| th.thrust_torque(if reverse { -60.0 * n } else { 60.0 * n }, v_a).0.abs();
                    let (mut lo, mut hi) = (v_own.max(0.0) / (th.diameter() * th.j_zero()), 1e3);
                    for _ in 0..200 {
                        let mid = 0.5 * (lo + hi);
                        if delivered(mid) < t.abs() {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    let expect = (60.0 * if reverse { -hi } else { hi }).clamp(-th.max_rpm(), th.max_rpm());
                    assert!(
                        (rpm - expect).abs() <= 1e-12 * expect.abs(),
                        "T = {t}, V_a = {v_a}: {rpm} vs bisection {expect}"
                    );
                }
            }
        }
    }

    #[test]
    fn thrust_factor_scales_thrust_not_torque() {
        let p = VehicleParams::blucy_default();
        let s = ThrusterSet::with_thrust_factor(&p, [1.05, 0.95, 1.0, 1.0, 1.0, 1.0]);
        let nominal = ThrusterSet::new(&p);
        let (t, q) = s.thrusters()[0].thrust_torque(1200.0, 0.2);
        let (t0, q0) = nominal.thrusters()[0].thrust_torque(1200.0, 0.2);
        assert!((t / t0 - 1.05).abs() < 1e-12);
        assert_eq!(q, q0);
        // The inverse accounts for the factor.
        let rpm = s.thrusters()[1].rpm_for_thrust(20.0);
        assert!((s.thrusters()[1].thrust_torque(rpm, 0.0).0 - 20.0).abs() < 1e-9);
    }

    #[test]
    fn rpm_dynamics_converge_to_saturated_command() {
        let th = &surge();
        assert_eq!(th.rpm_rate(500.0, 500.0), 0.0);
        assert!(th.rpm_rate(0.0, 1000.0) > 0.0);
        // Command beyond max_rpm: the equilibrium is max_rpm.
        assert_eq!(th.rpm_rate(th.max_rpm(), 1e5), 0.0);
        assert_eq!(th.rpm_rate(-th.max_rpm(), -1e5), 0.0);
        // Exact first-order rate.
        assert!((th.rpm_rate(100.0, 600.0) - 500.0 / th.time_constant()).abs() < 1e-9);
    }

    #[test]
    fn counter_rotating_surge_pair_has_no_roll_or_yaw_moment() {
        let s = set();
        let rpm = [1400.0, 1400.0, 0.0, 0.0, 0.0, 0.0];
        for nu_r in [Vector6::zeros(), Vector6::new(0.5, 0.0, 0.0, 0.0, 0.0, 0.0)] {
            let w = s.wrench(&rpm, &nu_r);
            assert!(w.thrust[0] > 0.0);
            assert!((w.thrust[0] - w.thrust[1]).abs() < 1e-12);
            // Both shaft torques are there, but opposite spins cancel their reactions.
            assert!(w.torque[0] > 0.0);
            assert!(w.tau[3].abs() < 1e-12, "roll {}", w.tau[3]);
            assert!(w.tau[5].abs() < 1e-12, "yaw {}", w.tau[5]);
            assert!((w.tau[0] - 2.0 * w.thrust[0]).abs() < 1e-12);
        }
        // A single propeller's reaction is opposite to its rotation: spin +1 turning positively about +x
        // rolls the hull negatively.
        let w = s.wrench(&[1400.0, 0.0, 0.0, 0.0, 0.0, 0.0], &Vector6::zeros());
        assert!((w.tau[3] + w.torque[0]).abs() < 1e-12);
        assert!(w.tau[3] < 0.0);
    }

    #[test]
    fn wrench_force_and_lever_moments_follow_configuration_matrix() {
        // With zero torque reaction removed, tau = B T (eqs 4-5) for any rpm set.
        let p = VehicleParams::blucy_default();
        let s = ThrusterSet::new(&p);
        let b = p.configuration_matrix();
        let rpm = [1200.0, -900.0, 700.0, -1600.0, 300.0, 1000.0];
        let nu_r = Vector6::new(0.4, -0.1, 0.05, 0.02, -0.03, 0.2);
        let w = s.wrench(&rpm, &nu_r);
        let t = nalgebra::SVector::<f64, 6>::from(w.thrust);
        let mut reaction = Vector6::zeros();
        for (th, &q) in s.thrusters().iter().zip(&w.torque) {
            let m = -th.direction() * (th.spin() * q);
            reaction += Vector6::new(0.0, 0.0, 0.0, m.x, m.y, m.z);
        }
        assert!((b * t + reaction - w.tau).norm() < 1e-10);
    }

    #[test]
    fn inflow_includes_wake_and_rotation() {
        let s = set();
        let th = &s.thrusters()[0]; // at (-0.6, 0.2, 0), +x
        let v = th.inflow(&Vector6::new(1.0, 0.3, -0.2, 0.0, 0.0, 0.0));
        assert!((v - (1.0 - th.wake_fraction())).abs() < 1e-15);
        // Yaw rate r: point velocity x-component = -r * y.
        let v = th.inflow(&Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.5));
        assert!((v - (1.0 - th.wake_fraction()) * (-0.5 * 0.2)).abs() < 1e-15);
    }

    #[test]
    fn shaft_power_is_non_negative_and_matches_definition() {
        let s = set();
        let rpm = [1200.0, -900.0, 700.0, -1600.0, 0.0, 0.0];
        let w = s.wrench(&rpm, &Vector6::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.0));
        let p = s.shaft_power(&rpm, &w.torque);
        let expect: f64 = rpm.iter().zip(&w.torque).map(|(n, q)| 2.0 * PI * n / 60.0 * q).sum();
        // n Q >= 0 for every thruster (torque signed like rpm), so |.| changes nothing.
        assert!((p - expect).abs() < 1e-9 * p);
        assert!(p > 0.0);
        assert_eq!(shaft_power(&[0.0; 6], &w.torque), 0.0);
    }
}
