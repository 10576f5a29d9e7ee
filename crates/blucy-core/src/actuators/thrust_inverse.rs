//! The allocator's thrust-to-rpm inversion at the thrusters' inflow, four thrusters at a time.
//!
//! Each lane computes exactly what [`Thruster::rpm_for_thrust_at`] computes for its thruster (the cubic
//! in the shaft speed `n` of `n^2 K_T(v / n) = T'`, docs/model.md, solved by three Halley steps from
//! the root of its quadratic part), with the same operations in the same order, so the result is the
//! same to the last bit; only the lanes run side by side (`Lanes`: two SSE2 or one AVX2 register), with the per-thruster
//! constants laid out by lane once, when the allocator is built. Lanes whose case the scalar inverse
//! handles apart (no thrust, no inflow in the propeller's own sense, non-finite input: the bollard
//! inverse) are handed to it.

use nalgebra::Vector6;

use super::thruster::Thruster;
use crate::control::lanes::Lanes;
#[cfg(test)]
use crate::control::lanes::Sse2;
use crate::model::params::N_THRUSTERS;

/// Lanes per group.
const LANES: usize = 4;
/// Groups needed for every thruster.
const GROUPS: usize = N_THRUSTERS.div_ceil(LANES);

/// Four thrusters' constants of the inversion, one per lane.
#[derive(Clone, Debug, PartialEq)]
struct Group {
    /// Thruster index of each lane (`N_THRUSTERS` for an empty lane).
    slot: [usize; LANES],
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
}

/// The inversion for a set of thrusters (those the allocator uses), lanes filled in thruster order.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ThrustInverse {
    groups: [Group; GROUPS],
    /// Groups with at least one thruster.
    used: usize,
}

impl ThrustInverse {
    /// The lanes of the thrusters with `on[i]`.
    pub(crate) fn new(thrusters: &[Thruster; N_THRUSTERS], on: [bool; N_THRUSTERS]) -> Self {
        let empty = Group {
            slot: [N_THRUSTERS; LANES],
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
            for (row, &v) in g.axis.iter_mut().zip(axis.iter()) {
                lane(row, v);
            }
            k += 1;
        }
        Self { groups, used: k.div_ceil(LANES) }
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

    /// [`ThrustInverse::rpm`] for whatever instruction set the caller is compiled for (the allocator
    /// dispatches its whole allocation at once).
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
            let inv = ThrustInverse::new(th, on);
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
