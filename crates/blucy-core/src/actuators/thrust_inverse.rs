//! The allocator's thrust-to-rpm inversion at the thrusters' inflow, four thrusters at a time, and the
//! allocation's other per-thruster steps on the same lanes.
//!
//! Each lane computes exactly what [`Thruster::rpm_for_thrust_at`] computes for its thruster (the cubic
//! in the shaft speed `n` of `n^2 K_T(v / n) = T'`, docs/model.md, solved by three Halley steps from
//! the root of its quadratic part), with the same operations in the same order, so the result is the
//! same to the last bit; only the lanes run side by side (`Lanes`: two SSE2 or one AVX2 register), with the per-thruster
//! constants laid out by lane once, when the allocator is built. Lanes whose case the scalar inverse
//! handles apart (no thrust, no inflow in the propeller's own sense, non-finite input: the bollard
//! inverse) are handed to it.
//!
//! The same lanes carry the rest of the allocation's per-step work on the allocated thrusters: for the
//! usual command, the interval test that the priority stages reduce to
//! ([`ThrustInverse::full_scale_here`]), then the clamp of the thrust to its limits and the saturation
//! flags ([`ThrustInverse::finish_here`]); the same operations on the same values as the allocator's
//! scalar code, so the same bits.

use nalgebra::Vector6;

use super::thruster::Thruster;
use crate::control::lanes::Lanes;
#[cfg(test)]
use crate::control::lanes::Sse2;
use crate::model::params::N_THRUSTERS;

/// Lanes per group.
const LANES: usize = 4;
/// Groups needed for every thruster.
pub(crate) const GROUPS: usize = N_THRUSTERS.div_ceil(LANES);

/// Four thrusters' constants of the inversion, one per lane.
#[derive(Clone, Debug, PartialEq)]
struct Group {
    /// Thruster index of each lane (`N_THRUSTERS` for an empty lane).
    slot: [usize; LANES],
    /// `Some(f)` when the lanes hold the thrusters `f` to `f + 3`, in order.
    first: Option<usize>,
    /// `K_T(J) = a_0 + a_1 J + a_2 J^2 + a_3 J^3` at each thruster's pitch ratio.
    a0: [f64; LANES],
    a1: [f64; LANES],
    a2: [f64; LANES],
    a3: [f64; LANES],
    /// Diameter `D` [m].
    d: [f64; LANES],
    /// `J_0`, where `K_T` vanishes.
    j_zero: [f64; LANES],
    /// `rho D^4 thrust_factor` ahead and `reverse_efficiency rho D^4 thrust_factor` astern [N s^2].
    den_ahead: [f64; LANES],
    den_astern: [f64; LANES],
    /// `(1 - w) [e_i; l_i x e_i]` by component: the map from `nu` to the axial inflow.
    axis: [[f64; LANES]; 6],
    /// `max_rpm`, the limit of the result [rpm].
    max_rpm: [f64; LANES],
    /// The thrust limits `lo <= T <= hi` [N] ([`Thruster::thrust_limits`]; zero in an empty lane).
    lo: [f64; LANES],
    hi: [f64; LANES],
    /// `lo - 1e-12 max(|lo|, 1)`, `hi + 1e-12 max(|hi|, 1)`: how far a thruster the surge share does not
    /// move may be off its limits and still count as within.
    lo_tol: [f64; LANES],
    hi_tol: [f64; LANES],
    /// The allocation matrix's columns for `X`, `Z`, `N` (zero in an empty lane).
    a: [[f64; LANES]; 3],
    /// `hi (1 - tol)`, `lo (1 - tol)` and `max_rpm (1 - tol)`: where a thruster counts as saturated.
    hi_sat: [f64; LANES],
    lo_sat: [f64; LANES],
    rpm_sat: [f64; LANES],
}

/// The inversion for a set of thrusters (those the allocator uses), lanes filled in thruster order.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ThrustInverse {
    groups: [Group; GROUPS],
    /// Groups with at least one thruster.
    used: usize,
    /// `max_i |A_X,i|`: the surge column's largest entry in magnitude.
    a_x_max: f64,
}

impl ThrustInverse {
    /// The lanes of the thrusters with `on[i]`, with their rows of the allocation matrix (`a_cols`, by
    /// column), a thruster counting as saturated within the relative tolerance `tol` of its thrust
    /// limits or of `max_rpm`.
    pub(crate) fn new(
        thrusters: &[Thruster; N_THRUSTERS],
        on: [bool; N_THRUSTERS],
        a_cols: &[[f64; N_THRUSTERS]; 3],
        tol: f64,
    ) -> Self {
        let empty = Group {
            slot: [N_THRUSTERS; LANES],
            first: None,
            a0: [1.0; LANES],
            a1: [0.0; LANES],
            a2: [0.0; LANES],
            a3: [0.0; LANES],
            d: [1.0; LANES],
            j_zero: [1.0; LANES],
            den_ahead: [1.0; LANES],
            den_astern: [1.0; LANES],
            axis: [[0.0; LANES]; 6],
            max_rpm: [0.0; LANES],
            lo: [0.0; LANES],
            hi: [0.0; LANES],
            lo_tol: [-1e-12; LANES],
            hi_tol: [1e-12; LANES],
            a: [[0.0; LANES]; 3],
            hi_sat: [0.0; LANES],
            lo_sat: [0.0; LANES],
            rpm_sat: [0.0; LANES],
        };
        let mut groups = [empty.clone(), empty];
        let mut k = 0;
        for (i, th) in thrusters.iter().enumerate().filter(|(i, _)| on.get(*i).copied().unwrap_or(false)) {
            let (Some(g), l) = (groups.get_mut(k / LANES), k % LANES) else { break };
            let [a0, a1, a2, a3] = th.kt_coefficients();
            let d = th.diameter();
            let (rho, tf, eff) = (th.rho(), th.thrust_factor(), th.reverse_efficiency());
            // The same products, in the same order, as `Thruster::rpm_for_thrust_at`.
            let den = |e: f64| e * rho * d * d * d * d * tf;
            let axis = th.inflow_axis();
            let lane = |arr: &mut [f64; LANES], v: f64| {
                if let Some(x) = arr.get_mut(l) {
                    *x = v;
                }
            };
            if let Some(s) = g.slot.get_mut(l) {
                *s = i;
            }
            lane(&mut g.a0, a0);
            lane(&mut g.a1, a1);
            lane(&mut g.a2, a2);
            lane(&mut g.a3, a3);
            lane(&mut g.d, d);
            lane(&mut g.j_zero, th.j_zero());
            lane(&mut g.den_ahead, den(1.0));
            lane(&mut g.den_astern, den(eff));
            lane(&mut g.max_rpm, th.max_rpm());
            let (lo, hi) = th.thrust_limits();
            lane(&mut g.lo, lo);
            lane(&mut g.hi, hi);
            lane(&mut g.lo_tol, lo - 1e-12 * lo.abs().max(1.0));
            lane(&mut g.hi_tol, hi + 1e-12 * hi.abs().max(1.0));
            for (row, col) in g.a.iter_mut().zip(a_cols) {
                lane(row, col.get(i).copied().unwrap_or(0.0));
            }
            lane(&mut g.hi_sat, hi * (1.0 - tol));
            lane(&mut g.lo_sat, lo * (1.0 - tol));
            lane(&mut g.rpm_sat, th.max_rpm() * (1.0 - tol));
            for (row, &v) in g.axis.iter_mut().zip(axis.iter()) {
                lane(row, v);
            }
            k += 1;
        }
        for g in &mut groups {
            let f = g.slot[0];
            g.first = (g.slot == [f, f + 1, f + 2, f + 3]).then_some(f);
        }
        let a_x_max = a_cols.first().map_or(0.0, |c| c.iter().fold(0.0_f64, |m, a| m.max(a.abs())));
        Self { groups, used: k.div_ceil(LANES), a_x_max }
    }

    /// The rpm of each lane's thruster for `thrust` [N] at the inflow the body velocity `nu` gives it:
    /// [`Thruster::rpm_for_thrust_at`] of every used thruster, written into `rpm` (other entries
    /// untouched).
    ///
    /// On x86-64 with AVX2 (detected at run time, with `std`) the same code is compiled for it (`pulp`'s
    /// dispatch; no fused multiply-add, so the same results to the bit) in fewer instructions. (The
    /// allocator calls [`ThrustInverse::rpm_here`] within its own dispatch; this is what the tests run.)
    #[cfg(test)]
    pub(crate) fn rpm(
        &self,
        thrusters: &[Thruster; N_THRUSTERS],
        thrust: &[f64; N_THRUSTERS],
        nu: &Vector6<f64>,
        rpm: &mut [f64; N_THRUSTERS],
    ) {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if let Some(simd) = pulp::x86::V3::try_new() {
            return simd.vectorize(
                #[inline(always)]
                move || self.rpm_here(simd, thrusters, thrust, nu, rpm),
            );
        }
        self.rpm_here(Sse2, thrusters, thrust, nu, rpm);
    }

    /// The allocation's last part for every thruster of the first `U` groups, on the lanes `l`: its thrust `t` (by lane,
    /// [`ThrustInverse::to_lanes`]) clamped to
    /// `[lo, hi]` (`sat`, against the last-ulp overshoot of the stages) into `thrust`; its rpm into
    /// `rpm`, at the inflow of `nu` ([`Thruster::rpm_for_thrust_at`], the lanes as in
    /// [`ThrustInverse::rpm`]) or without it ([`Thruster::rpm_for_thrust`]); and into `saturated` whether
    /// the thrust is within `tol` of a limit or the rpm within `tol` of `max_rpm` (other entries
    /// untouched).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    pub(crate) fn finish_here<L: Lanes, const U: usize>(
        &self,
        l: L,
        thrusters: &[Thruster; N_THRUSTERS],
        t: &[[f64; LANES]; GROUPS],
        nu: Option<&Vector6<f64>>,
        (thrust, rpm, saturated): (&mut [f64; N_THRUSTERS], &mut [f64; N_THRUSTERS], &mut [bool; N_THRUSTERS]),
    ) {
        for (g, &t) in self.groups.iter().zip(t).take(U) {
            let tv = l.load(t);
            // `sat(t, lo, hi)` in every lane.
            let (lo, hi) = (l.load(g.lo), l.load(g.hi));
            let tv = l.select(l.lt(tv, lo), lo, l.select(l.gt(tv, hi), hi, tv));
            let ta = l.store(tv);
            let n = match nu {
                Some(nu) => {
                    let n = lanes_rpm(l, g, tv, nu);
                    let hi = l.load(g.max_rpm);
                    let lo = l.neg(hi);
                    l.select(l.lt(n, lo), lo, l.select(l.gt(n, hi), hi, n))
                }
                None => l.load(core::array::from_fn(|k| {
                    let th = g.slot.get(k).and_then(|&i| thrusters.get(i));
                    th.map_or(0.0, |th| th.rpm_for_thrust(ta.get(k).copied().unwrap_or(0.0)))
                })),
            };
            // `T >= hi_sat || T <= lo_sat || |rpm| >= rpm_sat` (false for a NaN rpm), bit `k` for lane `k`.
            let (hs, ls, rs) = (l.load(g.hi_sat), l.load(g.lo_sat), l.load(g.rpm_sat));
            let flags = l.bits(l.or(l.or(l.le(hs, tv), l.le(tv, ls)), l.le(rs, l.abs(n))));
            // The lanes the scalar inverse takes (NaN from `lanes_rpm`).
            let special = if nu.is_some() { l.bits(l.is_nan(n)) } else { 0 };
            let n = l.store(n);
            // A group of four consecutive thrusters (the first four on the usual layout) is written as a
            // block; the others lane by lane.
            let block = g.first.and_then(|f| {
                let r = f..f + LANES;
                Some((thrust.get_mut(r.clone())?, rpm.get_mut(r.clone())?, saturated.get_mut(r)?))
            });
            if let Some((to, ro, so)) = block {
                to.copy_from_slice(&ta);
                ro.copy_from_slice(&n);
                for (k, s) in so.iter_mut().enumerate() {
                    *s = flags & (1 << k) != 0;
                }
                if special == 0 {
                    continue;
                }
            }
            for (k, &i) in g.slot.iter().enumerate() {
                let (Some(to), Some(ro), Some(so), Some(&ti), Some(&ni)) =
                    (thrust.get_mut(i), rpm.get_mut(i), saturated.get_mut(i), ta.get(k), n.get(k))
                else {
                    continue;
                };
                *to = ti;
                *ro = ni;
                *so = flags & (1 << k) != 0;
                if special & (1 << k) != 0 {
                    if let (Some(th), Some(nu)) = (thrusters.get(i), nu) {
                        let r = th.rpm_for_thrust_at(ti, th.inflow(nu));
                        let at = |a: &[f64; LANES]| a.get(k).copied().unwrap_or(0.0);
                        *ro = r;
                        *so = ti >= at(&g.hi_sat) || ti <= at(&g.lo_sat) || r.abs() >= at(&g.rpm_sat);
                    }
                }
            }
        }
    }

    /// Groups with at least one thruster (the `U` the lane steps take: at least one, at most [`GROUPS`];
    /// a group beyond the used ones has no thruster, and its lanes change nothing).
    pub(crate) fn used(&self) -> usize {
        self.used
    }

    /// The thrust of every thruster by lane.
    pub(crate) fn to_lanes(&self, t: &[f64; N_THRUSTERS]) -> [[f64; LANES]; GROUPS] {
        self.groups.each_ref().map(|g| g.slot.map(|i| t.get(i).copied().unwrap_or(0.0)))
    }

    /// The allocation's stages for the usual command (`crate::actuators::allocation`), by lane: the
    /// heave and yaw part at full scale, `0 + 1 (T_Z + 1 T_N)`, and the largest share `alpha` in `[0, 1]` of the
    /// surge part `T_X` that keeps every thruster within its limits on top of it (the interval test of
    /// the stages, its bounds folded over the lanes). Returns `0 + 1 T_ZN + alpha T_X` by lane, or `None`
    /// when no share fits (the full stages must run). The same operations on the same values as the
    /// stages on arrays (over the first `U` groups; the thrusters the allocator does not use have zero rows of `A` and take no
    /// part; the bounds' `min`/`max` are exact in any order; a zero bound's sign does not reach the
    /// result, `t + 0 T_X` being `t` for a `t` that is never `-0`).
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    pub(crate) fn full_scale_here<L: Lanes, const U: usize>(
        &self,
        l: L,
        x: f64,
        z: f64,
        n: f64,
    ) -> Option<[[f64; LANES]; GROUPS]> {
        let zero = l.splat(0.0);
        let (sx, sz, sn) = (l.splat(x), l.splat(z), l.splat(n));
        let mut parts = [(zero, zero); GROUPS];
        for (g, p) in self.groups.iter().zip(parts.iter_mut()).take(U) {
            let [ax, az, an] = &g.a;
            let (ax, az, an) = (l.load(*ax), l.load(*az), l.load(*an));
            let t_x = l.mul(ax, sx);
            let t = l.add(zero, l.add(l.mul(az, sz), l.mul(an, sn)));
            *p = (t, t_x);
        }
        // `1e-12 max_i |A_X,i X|`, with `max_i |A_X,i X| = max_i |A_X,i| |X|` exactly (rounding is monotone).
        let negligible = 1e-12 * (self.a_x_max * x.abs());
        let (neg_v, pos_v) = (l.splat(-negligible), l.splat(negligible));
        let (mut a_min, mut a_max) = (0.0_f64, 1.0_f64);
        let mut out = [[0.0; LANES]; GROUPS];
        for ((g, &(t, t_x)), o) in self.groups.iter().zip(&parts).zip(out.iter_mut()).take(U) {
            let (lo, hi) = (l.load(g.lo), l.load(g.hi));
            let (up, down) = (l.gt(t_x, pos_v), l.lt(t_x, neg_v));
            let (to_lo, to_hi) = (l.div(l.sub(lo, t), t_x), l.div(l.sub(hi, t), t_x));
            let low = l.store(l.select(up, to_lo, l.select(down, to_hi, zero)));
            let high = l.store(l.select(up, to_hi, l.select(down, to_lo, l.splat(1.0))));
            // A thruster the share does not move must already be within its limits.
            let off = l.or(l.lt(t, l.load(g.lo_tol)), l.gt(t, l.load(g.hi_tol)));
            if l.bits(l.and(l.le(l.abs(t_x), pos_v), off)) != 0 {
                return None;
            }
            a_min = low.iter().fold(a_min, |m, &v| m.max(v));
            a_max = high.iter().fold(a_max, |m, &v| m.min(v));
            *o = l.store(t);
        }
        if a_min > a_max {
            return None;
        }
        let alpha = l.splat(a_max);
        for (&(t, t_x), o) in parts.iter().zip(out.iter_mut()).take(U) {
            *o = l.store(l.add(t, l.mul(alpha, t_x)));
        }
        Some(out)
    }

    /// [`ThrustInverse::rpm`] for whatever instruction set the caller is compiled for.
    #[cfg(test)]
    #[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
    #[inline(always)]
    pub(crate) fn rpm_here<L: Lanes>(
        &self,
        l: L,
        thrusters: &[Thruster; N_THRUSTERS],
        thrust: &[f64; N_THRUSTERS],
        nu: &Vector6<f64>,
        rpm: &mut [f64; N_THRUSTERS],
    ) {
        for g in self.groups.iter().take(self.used) {
            let t = g.slot.map(|i| thrust.get(i).copied().unwrap_or(0.0));
            let n = lanes_rpm(l, g, l.load(t), nu);
            // `sat(n, -max_rpm, max_rpm)` in every lane: below, above, or as it is (NaN, the lanes the scalar
            // inverse takes, stays NaN).
            let hi = l.load(g.max_rpm);
            let lo = l.neg(hi);
            let n = l.store(l.select(l.lt(n, lo), lo, l.select(l.gt(n, hi), hi, n)));
            for ((&i, &ti), &ni) in g.slot.iter().zip(&t).zip(&n) {
                if let (Some(r), Some(th)) = (rpm.get_mut(i), thrusters.get(i)) {
                    *r = if ni.is_nan() { th.rpm_for_thrust_at(ti, th.inflow(nu)) } else { ni };
                }
            }
        }
    }
}

/// The shaft speeds [rpm, unsaturated] of one group's lanes on the lanes `l`; NaN in a lane that the
/// scalar inverse must take (no thrust, no inflow in the propeller's own sense, non-finite input).
#[allow(clippy::inline_always)] // pulp's dispatch compiles for AVX2 only what is inlined into it.
#[inline(always)]
fn lanes_rpm<L: Lanes>(l: L, g: &Group, thrust: L::V, nu: &Vector6<f64>) -> L::V {
    let v = |a: [f64; LANES]| l.load(a);
    let s = |c: f64| l.splat(c);
    let (add, sub, mul, div) = (|a, b| l.add(a, b), |a, b| l.sub(a, b), |a, b| l.mul(a, b), |a, b| l.div(a, b));
    // V_a = (1 - w) [e; l x e] . nu, summed from zero in the order of `Thruster::inflow` (nalgebra's dot).
    let [n0, n1, n2, n3, n4, n5] = [nu.x, nu.y, nu.z, nu.w, nu.a, nu.b].map(s);
    let [x0, x1, x2, x3, x4, x5] = g.axis.map(v);
    let zero = s(0.0);
    let v_a = add(
        add(add(add(add(add(zero, mul(x0, n0)), mul(x1, n1)), mul(x2, n2)), mul(x3, n3)), mul(x4, n4)),
        mul(x5, n5),
    );
    let reverse = l.lt(thrust, zero);
    let v_own = l.select(reverse, l.neg(v_a), v_a);
    let special = l.or(l.or(l.eq(thrust, zero), l.not_finite(thrust)), l.or(l.not_finite(v_a), l.le(v_own, zero)));
    let den = l.select(reverse, v(g.den_astern), v(g.den_ahead));
    let target = div(l.abs(thrust), den);
    let (a0, a1, a2, a3) = (v(g.a0), v(g.a1), v(g.a2), v(g.a3));
    let vv = div(v_own, v(g.d));
    let n_min = mul(div(vv, v(g.j_zero)), s(1.0 + 1e-9));
    let (b, c, e) = (mul(a1, vv), sub(mul(mul(a2, vv), vv), target), mul(mul(mul(a3, vv), vv), vv));
    let two = s(2.0);
    // `max(x, y)` is `f64::max` wherever `y` is not NaN (it gives `y` for a NaN `x`), which holds for
    // zero and for `n_min` outside the special lanes.
    let disc = l.max(sub(mul(b, b), mul(mul(s(4.0), a0), c)), zero);
    let mut n = l.max(div(add(l.neg(b), l.sqrt(disc)), mul(two, a0)), n_min);
    let (a0_3, a0_6, b2) = (mul(s(3.0), a0), mul(s(6.0), a0), mul(two, b));
    for _ in 0..3 {
        let f = add(mul(add(mul(add(mul(a0, n), b), n), c), n), e);
        let f1 = add(mul(add(mul(a0_3, n), b2), n), c);
        let f2 = add(mul(a0_6, n), b2);
        let step = div(mul(mul(two, f), f1), sub(mul(mul(two, f1), f1), mul(f, f2)));
        // `0 step` is (signed) zero exactly when `step` is finite (NaN for an infinity or a NaN).
        n = l.select(l.eq(mul(step, zero), zero), l.max(sub(n, step), n_min), n);
    }
    let n = l.select(reverse, l.neg(n), n);
    l.select(special, s(f64::NAN), mul(s(60.0), n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuators::thruster::ThrusterSet;
    use crate::model::params::VehicleParams;

    /// Every lane gives the scalar inverse's rpm to the last bit (on the baseline lanes and on AVX2), on every path of it (ahead, astern,
    /// no thrust, inflow against the propeller, saturation, non-finite input), for any set of thrusters.
    #[test]
    fn lanes_equal_the_scalar_inverse_bit_for_bit() {
        let set = ThrusterSet::with_thrust_factor(&VehicleParams::blucy_default(), [1.04, 0.96, 1.0, 0.9, 1.1, 1.0]);
        let th = set.thrusters();
        let nus = [
            Vector6::zeros(),
            Vector6::new(0.5, 0.0, 0.05, 0.0, 0.0, 0.02),
            Vector6::new(-0.4, 0.1, -0.3, 0.01, -0.02, -0.1),
            Vector6::new(1.4, -0.2, 0.4, 0.1, 0.1, 0.4),
            Vector6::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0),
            Vector6::new(3.0, 0.0, 3.0, 0.0, 0.0, 0.0),
        ];
        let thrusts = [0.0, -0.0, 1e-6, 0.3, 7.0, 25.0, 40.0, 1e3, -1e-6, -2.0, -19.0, -30.0, f64::INFINITY, f64::NAN];
        for on in [[true, true, true, true, false, false], [true; 6], [false, true, true, false, true, true]] {
            let inv = ThrustInverse::new(th, on, &[[0.0; N_THRUSTERS]; 3], 1e-9);
            for nu in &nus {
                for (k, &t0) in thrusts.iter().enumerate() {
                    // A different thrust on every thruster, from the list, with the sign of the lane.
                    let t: [f64; N_THRUSTERS] =
                        core::array::from_fn(|i| thrusts.get((k + 3 * i) % thrusts.len()).copied().unwrap_or(t0));
                    let (mut rpm, mut base) = ([7.0; N_THRUSTERS], [7.0; N_THRUSTERS]);
                    inv.rpm(th, &t, nu, &mut rpm);
                    inv.rpm_here(Sse2, th, &t, nu, &mut base);
                    assert_eq!(rpm.map(f64::to_bits), base.map(f64::to_bits), "T = {t:?}, nu = {nu:?}");
                    for i in 0..N_THRUSTERS {
                        let expect = if on[i] { th[i].rpm_for_thrust_at(t[i], th[i].inflow(nu)) } else { 7.0 };
                        assert!(
                            rpm[i].to_bits() == expect.to_bits() || (rpm[i].is_nan() && expect.is_nan()),
                            "thruster {i}, T = {}, nu = {nu:?}: {} vs {expect}",
                            t[i],
                            rpm[i]
                        );
                    }
                }
            }
        }
    }
}
