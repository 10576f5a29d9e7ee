//! Drift compensation for LOS guidance: the laws that cancel the crab angle a current, a sway
//! disturbance or the vehicle's own sideslip in a turn cause (plain LOS steers the heading, not the
//! course, and leaves a standing cross-track offset of about `Delta v / U`).
//!
//! Every law turns eq 16 into
//!
//! `psi_d = psi_p - beta + atan(-y_s / Delta)`,
//!
//! with a crab-angle offset `beta` and a steering error `y_s` (`y_e` except for ILOS), and supplies the
//! rates the exact `psi_d_dot` of eq 20 needs. The laws ([`Drift`]):
//!
//! * `none`: the paper's eq 16 (`beta = 0`, `y_s = y_e`).
//! * `ilos`, integral LOS (Borhaug, Pavlov and Pettersen 2008; Fossen 2021, §12.4): `y_s = y_e + kappa y_int`,
//!   `y_int_dot = Delta y_e / (Delta^2 + y_s^2)`.
//! * `alos`, adaptive LOS (Fossen 2023): `beta = beta_hat`, `beta_hat_dot = gamma Delta y_e / sqrt(Delta^2 + y_e^2)`,
//!   with the projection of Fossen and Aguiar (2024) keeping `|beta_hat| <= crab_max`.
//! * `sideslip`: the measured crab angle. With the velocity over ground `(u, v)` in body axes (what a
//!   DVL in bottom lock measures, and what `nu` is here), the course is `chi = psi + beta_m` with
//!   `beta_m = atan2(v, u)` (Fossen 2021, §12.4, course versus heading); steering the heading to
//!   `chi_d - beta_m` makes the course follow eq 16's `chi_d`, whatever causes the sideslip. `beta` is
//!   `beta_m` through a first-order filter of time constant `sideslip_time_constant`.
//! * `current`: the crab angle from an estimate of the current in the earth frame, `V_c_hat` (NED), so
//!   that it is right for any leg direction, including the reversed next line of a lawnmower. On a
//!   straight leg an underactuated vehicle has no relative sway, so the measured sway over ground is the
//!   current's lateral component, `v = n(psi) . V_c` with `n(psi) = (-sin psi, cos psi)`; the estimate
//!   follows it by `V_c_hat_dot = g n(psi) (v - n(psi) . V_c_hat)` while the vehicle is on a straight leg
//!   and not turning (`|r| < current_gate_rate`). The crab angle is the one that keeps the ground track on
//!   the path: `U_w sin(psi - psi_p) + n(psi_p) . V_c_hat = 0`, `beta = asin(n(psi_p) . V_c_hat / U_w)`,
//!   with the water-relative surge `U_w = u - (cos psi, sin psi) . V_c_hat`.
//!
//! ILOS and ALOS estimate in the path frame, so their states restart at each waypoint switch (the
//! relative current changes side on a lawnmower) and are frozen on fillet arcs; both are bounded (anti-
//! windup: `|kappa y_int| <= Delta tan(crab_max)`, projection: `|beta_hat| <= crab_max`).

use serde::{Deserialize, Serialize};

use crate::guidance::atan::atan2;
use crate::math::{asin, cos, exp, sin, sqrt, tan};

/// Which drift compensation the LOS guidance uses (see the module documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Drift {
    /// The paper's eq 16: no compensation.
    None,
    /// Integral LOS (`integral_gain`).
    Ilos,
    /// Adaptive LOS (`crab_adaptation_gain`, projected onto `|beta_hat| <= crab_max`).
    Alos,
    /// The measured crab angle `atan2(v, u)` of the velocity over ground (`sideslip_time_constant`).
    /// The default.
    #[default]
    Sideslip,
    /// The crab angle from an earth-frame current estimate (`current_observer_gain`).
    Current,
}

impl Drift {
    /// Lower-case name, as in the configuration file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Ilos => "ilos",
            Self::Alos => "alos",
            Self::Sideslip => "sideslip",
            Self::Current => "current",
        }
    }
}

/// The parameters of the drift laws (part of `[guidance]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriftParams {
    /// The law.
    pub law: Drift,
    /// ILOS gain `kappa`.
    pub integral_gain: f64,
    /// ALOS gain `gamma` [1/(m s)].
    pub crab_adaptation_gain: f64,
    /// Largest crab-angle correction [rad] (ILOS anti-windup, ALOS projection, clamp of the others).
    pub crab_max: f64,
    /// Time constant of the measured-sideslip filter [s].
    pub sideslip_time_constant: f64,
    /// Gain `g` of the current observer [1/s].
    pub current_observer_gain: f64,
    /// Largest |yaw rate| [rad/s] at which the current observer updates.
    pub current_gate_rate: f64,
}

/// What one step of the drift law needs.
#[derive(Clone, Copy, Debug)]
pub struct DriftInput {
    /// Cross-track error `y_e` [m] and its rate [m/s].
    pub y_e: f64,
    /// Look-ahead distance `Delta` [m].
    pub delta: f64,
    /// Heading `psi` and path tangent `psi_p` [rad], and the tangent's rate [rad/s].
    pub psi: f64,
    /// Path tangent angle [rad].
    pub psi_p: f64,
    /// Rate of the path tangent [rad/s] (non-zero on fillet arcs).
    pub psi_p_dot: f64,
    /// Body velocities over ground: surge, sway [m/s] and yaw rate [rad/s].
    pub u: f64,
    /// Sway over ground [m/s].
    pub v: f64,
    /// Yaw rate [rad/s].
    pub r: f64,
    /// The desired point is on a fillet arc.
    pub on_arc: bool,
    /// The first update since construction or reset: every estimate starts afresh.
    pub first: bool,
    /// Restart the path-frame estimates (ILOS, ALOS): the first update or a waypoint switch.
    pub restart: bool,
    /// Time step [s]; not positive or not finite: the estimates hold.
    pub dt: f64,
}

/// The correction the drift law applies to eq 16.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriftOutput {
    /// Steering error `y_s` [m] in `atan(-y_s / Delta)`.
    pub y_s: f64,
    /// `y_s_dot - y_e_dot` [m/s] (ILOS: `kappa y_int_dot`).
    pub y_s_rate_extra: f64,
    /// Crab-angle offset `beta` [rad].
    pub beta: f64,
    /// Its rate [rad/s].
    pub beta_dot: f64,
}

/// The state of the drift laws (one struct for all of them; only the selected law's part moves).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriftState {
    /// ILOS integral `y_int` [m].
    pub y_int: f64,
    /// ALOS estimate, or the filtered measured sideslip [rad].
    pub beta_hat: f64,
    /// Earth-frame current estimate `(north, east)` [m/s].
    pub current: (f64, f64),
    /// The sideslip filter's `exp(-dt / T)` for the `(dt, T)` it was last evaluated at (the guidance runs
    /// at a fixed period: one `exp` per run, not per step).
    decay: (f64, f64, f64),
    /// The sideslip filter's time constant `T` it was last evaluated at and its [`exact_reciprocal`]: the
    /// rate `(measured - beta) / T` as a multiplication where that is the same (the default `T = 1 s`).
    recip: (f64, f64),
}

/// The reciprocal of `d` when the product with it is the quotient by `d` exactly, for every dividend: `d`
/// a power of two whose reciprocal is a normal double (`x 2^-k` correctly rounded either way, the same
/// bits); 0 otherwise.
fn exact_reciprocal(d: f64) -> f64 {
    let bits = d.to_bits();
    // The biased exponent (with the sign bit: a negative `d` is above 2045); 2^-k has 2046 - it.
    let e = bits >> 52;
    if bits & ((1 << 52) - 1) == 0 && (1..=2045).contains(&e) {
        f64::from_bits((2046 - e) << 52)
    } else {
        0.0
    }
}

/// Below this ground speed [m/s] the measured sideslip is undefined and taken as 0.
const MIN_SPEED: f64 = 0.05;

impl DriftState {
    /// Back to zero.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// One guidance step of the law in `p`: returns the correction for this step (from the state at its
    /// start) and advances the state by `dt`.
    #[inline]
    pub fn step(&mut self, p: &DriftParams, i: &DriftInput) -> DriftOutput {
        let dt_ok = i.dt > 0.0 && i.dt < f64::INFINITY; // finite and positive
        let bound = p.crab_max;
        if i.first {
            self.reset();
        }
        match p.law {
            Drift::None => DriftOutput { y_s: i.y_e, ..DriftOutput::default() },
            Drift::Ilos => {
                if i.restart {
                    self.y_int = 0.0;
                }
                let kappa = p.integral_gain;
                let y_s = i.y_e + kappa * self.y_int;
                let d2 = i.delta * i.delta;
                let mut y_int_dot = if i.on_arc { 0.0 } else { i.delta * i.y_e / (d2 + y_s * y_s) };
                // Anti-windup: |kappa y_int| <= Delta tan(crab_max); the integral stops at the bound.
                let limit = if kappa > 0.0 { i.delta * tan(bound) / kappa } else { 0.0 };
                if (self.y_int >= limit && y_int_dot > 0.0) || (self.y_int <= -limit && y_int_dot < 0.0) {
                    y_int_dot = 0.0;
                }
                if dt_ok {
                    self.y_int = (self.y_int + y_int_dot * i.dt).clamp(-limit, limit);
                }
                DriftOutput { y_s, y_s_rate_extra: kappa * y_int_dot, beta: 0.0, beta_dot: 0.0 }
            }
            Drift::Alos => {
                if i.restart {
                    self.beta_hat = 0.0;
                }
                let beta = self.beta_hat;
                let raw = p.crab_adaptation_gain * i.delta * i.y_e / sqrt(i.delta * i.delta + i.y_e * i.y_e);
                // Projection (Fossen and Aguiar 2024): no adaptation out of |beta_hat| <= crab_max.
                let beta_dot =
                    if i.on_arc || (beta >= bound && raw > 0.0) || (beta <= -bound && raw < 0.0) { 0.0 } else { raw };
                if dt_ok {
                    self.beta_hat = (beta + beta_dot * i.dt).clamp(-bound, bound);
                }
                DriftOutput { y_s: i.y_e, y_s_rate_extra: 0.0, beta, beta_dot }
            }
            Drift::Sideslip => {
                let measured = if i.u * i.u + i.v * i.v > MIN_SPEED * MIN_SPEED {
                    atan2(i.v, i.u).clamp(-bound, bound)
                } else {
                    0.0
                };
                if i.first {
                    self.beta_hat = measured;
                }
                let tc = p.sideslip_time_constant;
                let beta = self.beta_hat;
                if self.recip.0 != tc {
                    self.recip = (tc, exact_reciprocal(tc));
                }
                let beta_dot = if tc > 0.0 {
                    if self.recip.1 == 0.0 {
                        (measured - beta) / tc
                    } else {
                        (measured - beta) * self.recip.1
                    }
                } else {
                    0.0
                };
                if dt_ok {
                    // The exact discretisation of the first-order filter (stable for any dt).
                    self.beta_hat = if tc > 0.0 {
                        if self.decay.0 != i.dt || self.decay.1 != tc {
                            self.decay = (i.dt, tc, exp(-i.dt / tc));
                        }
                        measured + (beta - measured) * self.decay.2
                    } else {
                        measured
                    };
                }
                if tc > 0.0 {
                    DriftOutput { y_s: i.y_e, y_s_rate_extra: 0.0, beta, beta_dot }
                } else {
                    DriftOutput { y_s: i.y_e, y_s_rate_extra: 0.0, beta: measured, beta_dot: 0.0 }
                }
            }
            Drift::Current => {
                let (cn, ce) = self.current;
                let (c, s) = (cos(i.psi), sin(i.psi));
                // Lateral component of the estimate in body axes, against the measured sway.
                let (nx, ny) = (-s, c);
                if dt_ok && !i.on_arc && i.r.abs() < p.current_gate_rate {
                    let innovation = i.v - (nx * cn + ny * ce);
                    let k = p.current_observer_gain * i.dt;
                    self.current = (cn + k * nx * innovation, ce + k * ny * innovation);
                }
                let (cp, sp) = (cos(i.psi_p), sin(i.psi_p));
                let v_n = -sp * cn + cp * ce; // n(psi_p) . V_c_hat
                let v_t = cp * cn + sp * ce; // t(psi_p) . V_c_hat
                let u_w = (i.u - (c * cn + s * ce)).max(MIN_SPEED);
                let ratio = (v_n / u_w).clamp(-sin(bound), sin(bound));
                let beta = asin(ratio);
                // On an arc n(psi_p) turns: d(n . V_c)/dt = -(t . V_c) psi_p_dot.
                let beta_dot = -v_t * i.psi_p_dot / (u_w * sqrt(1.0 - ratio * ratio));
                DriftOutput { y_s: i.y_e, y_s_rate_extra: 0.0, beta, beta_dot }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::exact_reciprocal;
    use crate::test_util::xorshift;

    /// A product with the exact reciprocal gives the division's bits for any dividend (normal, subnormal,
    /// overflowing, zeros, infinities, NaN); divisors that are not powers of two with a normal reciprocal
    /// have none.
    #[test]
    fn the_exact_reciprocal_multiplies_to_the_quotient_bits() {
        let mut next = xorshift(0xBB67_AE85_84CA_A73B);
        let powers = [1.0, 2.0, 0.5, 4.0, 0.25, 1024.0, 2f64.powi(1022), 2f64.powi(-1022), 2f64.powi(-1000)];
        let others = [2f64.powi(1023), f64::from_bits(1), f64::MIN_POSITIVE / 2.0, f64::INFINITY, 3.0, 0.2];
        let others2 = [1.0 + f64::EPSILON, -1.0, -2.0, f64::MAX, 0.0, -0.0, f64::NAN, 1.0 - f64::EPSILON / 2.0];
        for d in others.iter().chain(&others2) {
            assert_eq!(exact_reciprocal(*d), 0.0, "{d:e}");
        }
        let mut dividends = vec![0.0, -0.0, 1.0, -1.0, f64::MAX, -f64::MAX, f64::MIN_POSITIVE, f64::from_bits(1)];
        dividends.extend([f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 0.3, -7.5e-310]);
        for _ in 0..20_000 {
            dividends.push(f64::from_bits(next()));
        }
        for &d in &powers {
            let r = exact_reciprocal(d);
            assert_eq!(r * d, 1.0, "{d:e}");
            for &x in &dividends {
                let (q, e) = (x * r, x / d);
                assert!(q.to_bits() == e.to_bits() || (q.is_nan() && e.is_nan()), "{x:e} / {d:e}: {q:e} vs {e:e}");
            }
        }
    }
}
