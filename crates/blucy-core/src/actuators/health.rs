//! Thruster health from rpm feedback, as onboard software sees it.
//!
//! The monitor knows only what the autopilot commanded and what the motor controllers report (the shaft
//! speeds). It runs each thruster's nominal first-order motor lag on the commands (the exact solution,
//! [`Thruster::rpm_after`]) and declares the thruster failed when the reported rpm stays further than
//! `threshold` from that expectation for `detection_time` seconds in a row. A dead motor (rpm decaying to
//! 0 while commanded) and a stuck one (rpm held whatever the command) are both caught as soon as the command
//! differs from what the motor does by more than the threshold; a failure that never shows in the rpm (a
//! motor stuck at exactly its command, a lateral thruster that is never commanded) is not, which is what
//! onboard software could know as well.
//!
//! A failed thruster stays failed (no recovery within a run).

use wide::f64x2;

use super::thruster::{lag_decays, Thruster};
use crate::error::{positive, Result};
use crate::model::N_THRUSTERS;

/// When a thruster counts as failed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HealthConfig {
    /// Largest tolerated |reported - expected| shaft speed, as a fraction of the thruster's `max_rpm`.
    pub threshold: f64,
    /// How long the deviation must last before the thruster is declared failed [s].
    pub detection_time: f64,
}

impl Default for HealthConfig {
    fn default() -> Self {
        Self { threshold: 0.15, detection_time: 0.5 }
    }
}

impl HealthConfig {
    /// Validates the settings (both positive, the threshold at most 1).
    pub fn validate(&self) -> Result<()> {
        positive("health.threshold", self.threshold)?;
        if self.threshold > 1.0 {
            return Err(crate::Error::param("health.threshold", "must be a fraction of max_rpm, at most 1"));
        }
        positive("health.detection_time", self.detection_time)
    }
}

/// Per-thruster failure detection from rpm feedback (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterMonitor {
    config: HealthConfig,
    expected: [f64; N_THRUSTERS],
    deviating_for: [f64; N_THRUSTERS],
    failed_at: [Option<f64>; N_THRUSTERS],
    /// Per thruster all bits set while it is healthy, 0 once it is declared failed (`failed_at` as the
    /// lane masks a check selects with).
    alive: [u64; N_THRUSTERS],
    /// What a check takes from the thrusters and the period: their lag decays ([`lag_decays`]), limits
    /// and thresholds, with the bits they were evaluated from (the autopilot checks at a fixed period on
    /// the same thrusters: one evaluation per run, not per check).
    constants: Constants,
}

/// The lag decays of one check period `dt`, the thrusters' rpm limits and deviation thresholds
/// (`threshold * max_rpm`), with the bits of `dt` and of the thrusters' time constants and limits.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Constants {
    /// Whether the rest was evaluated at all (not yet at the first check).
    valid: bool,
    dt: u64,
    time_constant_bits: [u64; N_THRUSTERS],
    max_rpm_bits: [u64; N_THRUSTERS],
    decays: [f64; N_THRUSTERS],
    max: [f64; N_THRUSTERS],
    limit: [f64; N_THRUSTERS],
}

/// `[a0, a1, a2, a3, a4, a5]` as three 2-lane vectors.
#[inline]
fn pack(a: &[f64; N_THRUSTERS]) -> [f64x2; N_THRUSTERS / 2] {
    let [a0, a1, a2, a3, a4, a5] = *a;
    [f64x2::new([a0, a1]), f64x2::new([a2, a3]), f64x2::new([a4, a5])]
}

/// The inverse of [`pack`].
#[inline]
fn unpack(v: &[f64x2; N_THRUSTERS / 2]) -> [f64; N_THRUSTERS] {
    let [[a0, a1], [a2, a3], [a4, a5]] = v.map(f64x2::to_array);
    [a0, a1, a2, a3, a4, a5]
}

/// `sat(x, -max, max)` ([`crate::math::sat`]) on two lanes as `y = x < -max ? -max : x`, then
/// `y > max ? max : y`: for `max >= 0` the same value, NaN passing through. On x86
/// SSE2's `maxpd`/`minpd` are exactly these selects (`max_pd(a, b)` is `a > b ? a : b`, the second operand
/// when either is NaN), one instruction each.
#[inline]
fn clamp_sym2(x: f64x2, max: f64x2) -> f64x2 {
    #[cfg(any(target_arch = "x86_64", all(target_arch = "x86", target_feature = "sse2")))]
    {
        // `-max > x ? -max : x`, then `max < y ? max : y`.
        max.fast_min((-max).fast_max(x))
    }
    #[cfg(not(any(target_arch = "x86_64", all(target_arch = "x86", target_feature = "sse2"))))]
    {
        let y = x.simd_lt(-max).select(-max, x);
        y.simd_gt(max).select(max, y)
    }
}

impl ThrusterMonitor {
    /// A monitor with every thruster healthy and at rest.
    pub fn new(config: HealthConfig) -> Self {
        Self {
            config,
            expected: [0.0; N_THRUSTERS],
            deviating_for: [0.0; N_THRUSTERS],
            failed_at: [None; N_THRUSTERS],
            alive: [u64::MAX; N_THRUSTERS],
            constants: Constants::default(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &HealthConfig {
        &self.config
    }

    /// One check at time `t` [s]: `commanded` was held over the last `dt` seconds, `reported` are the shaft
    /// speeds now. Returns which thrusters were declared failed by this call.
    pub fn update(
        &mut self,
        t: f64,
        dt: f64,
        thrusters: &[Thruster; N_THRUSTERS],
        commanded: &[f64; N_THRUSTERS],
        reported: &[f64; N_THRUSTERS],
    ) -> [bool; N_THRUSTERS] {
        let k = constants_for(&mut self.constants, self.config.threshold, thrusters, dt);
        let detection = self.config.detection_time * (1.0 - 1e-9);
        // Every thruster evaluated without branches, two per SSE2 register, a failed one's state then kept
        // as it was: the same operations on the same values as a loop that skips the failed thrusters.
        let alive = pack(&self.alive.map(f64::from_bits));
        let (dt2, detection2) = (f64x2::splat(dt), f64x2::splat(detection));
        let (max, limit, decays) = (pack(&k.max), pack(&k.limit), pack(&k.decays));
        let (cmd, rep) = (pack(commanded), pack(reported));
        let (e, dev) = (pack(&self.expected), pack(&self.deviating_for));
        // One pair of thrusters: its new expectation and deviation time, and which of the two fail now.
        let check = |j: usize| {
            let (Some(&max), Some(&alive), Some(&c), Some(&r), Some(&e), Some(&dev), Some(&limit), Some(&decay)) =
                (max.get(j), alive.get(j), cmd.get(j), rep.get(j), e.get(j), dev.get(j), limit.get(j), decays.get(j))
            else {
                return (f64x2::ZERO, f64x2::ZERO, 0); // unreachable: j < 3
            };
            // The lag's exact response over dt (`Thruster::rpm_decayed`, its decay shared by equal motors).
            let c = clamp_sym2(c, max);
            let expected = c + (e - c) * decay;
            // A non-finite report is a failed sensor or motor controller: it counts as deviating (a NaN
            // difference is never within the threshold, an infinite one beyond it).
            let d = r - expected;
            let off = d.is_nan() | d.abs().simd_gt(limit);
            let deviating = off.select(dev + dt2, f64x2::ZERO);
            let now = (alive & deviating.simd_ge(detection2)).to_bitmask();
            // Keep the expectation bounded by what the motor can do.
            (alive.select(clamp_sym2(expected, max), e), alive.select(deviating, dev), now)
        };
        let ((e0, d0, n0), (e1, d1, n1), (e2, d2, n2)) = (check(0), check(1), check(2));
        let (e, dev) = ([e0, e1, e2], [d0, d1, d2]);
        self.expected = unpack(&e);
        self.deviating_for = unpack(&dev);
        let newly = [n0 & 1 != 0, n0 & 2 != 0, n1 & 1 != 0, n1 & 2 != 0, n2 & 1 != 0, n2 & 2 != 0];
        if newly.iter().any(|&n| n) {
            for ((failed, alive), &new) in self.failed_at.iter_mut().zip(&mut self.alive).zip(&newly) {
                if new {
                    *failed = Some(t);
                    *alive = 0;
                }
            }
        }
        newly
    }

    /// Which thrusters are healthy (not declared failed).
    pub fn healthy(&self) -> [bool; N_THRUSTERS] {
        self.failed_at.map(|f| f.is_none())
    }

    /// When each thruster was declared failed [s] (`None`: healthy).
    pub fn failed_at(&self) -> &[Option<f64>; N_THRUSTERS] {
        &self.failed_at
    }

    /// Back to every thruster healthy and at rest.
    pub fn reset(&mut self) {
        *self = Self::new(self.config);
    }
}

/// The decays ([`lag_decays`]) of `thrusters` over `dt`, their limits and thresholds (`threshold` of the
/// limit), kept in `cache` and evaluated again only when `dt`, a time constant or a limit differs from the
/// last call's.
fn constants_for<'a>(
    cache: &'a mut Constants,
    threshold: f64,
    thrusters: &[Thruster; N_THRUSTERS],
    dt: f64,
) -> &'a Constants {
    // Every bit compared, without an early exit (a few instructions per thruster).
    let mut same = cache.valid & (cache.dt == dt.to_bits());
    for ((th, &tc), &max) in thrusters.iter().zip(&cache.time_constant_bits).zip(&cache.max_rpm_bits) {
        same &= (th.time_constant().to_bits() == tc) & (th.max_rpm().to_bits() == max);
    }
    if !same {
        rebuild(cache, threshold, thrusters, dt);
    }
    cache
}

/// The evaluation of [`constants_for`] (once per run: out of the check's line).
#[cold]
#[inline(never)]
fn rebuild(cache: &mut Constants, threshold: f64, thrusters: &[Thruster; N_THRUSTERS], dt: f64) {
    let time_constant_bits = thrusters.each_ref().map(|th| th.time_constant().to_bits());
    let max_rpm_bits = thrusters.each_ref().map(|th| th.max_rpm().to_bits());
    let max = thrusters.each_ref().map(Thruster::max_rpm);
    *cache = Constants {
        valid: true,
        dt: dt.to_bits(),
        time_constant_bits,
        max_rpm_bits,
        decays: lag_decays(thrusters, dt),
        max,
        limit: max.map(|m| threshold * m),
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuators::thruster::ThrusterSet;
    use crate::model::VehicleParams;

    fn thrusters() -> [Thruster; N_THRUSTERS] {
        ThrusterSet::new(&VehicleParams::blucy_default()).thrusters().clone()
    }

    /// Runs `steps` checks of `dt` with the motors following `motor(k, expected_cmd)`.
    fn run(dt: f64, steps: usize, cmd: [f64; 6], motor: impl Fn(usize, f64, f64) -> f64) -> ThrusterMonitor {
        let th = thrusters();
        let mut m = ThrusterMonitor::new(HealthConfig::default());
        let mut rpm = [0.0; 6];
        for k in 1..=steps {
            for (i, r) in rpm.iter_mut().enumerate() {
                *r = motor(i, *r, th[i].rpm_after(*r, cmd[i], dt));
            }
            m.update(k as f64 * dt, dt, &th, &cmd, &rpm);
        }
        m
    }

    #[test]
    fn healthy_motors_are_never_flagged() {
        let m = run(0.05, 400, [1500.0, -900.0, 600.0, 600.0, 0.0, 0.0], |_, _, next| next);
        assert_eq!(m.healthy(), [true; 6]);
    }

    #[test]
    fn a_dead_motor_is_detected_after_the_detection_time() {
        // Thruster 2 (index 1) dead from the start: its rpm stays 0 while commanded 1200.
        let dt = 0.05;
        let m = run(dt, 40, [1200.0; 6], |i, _, next| if i == 1 { 0.0 } else { next });
        assert_eq!(m.healthy(), [true, false, true, true, true, true]);
        let t = m.failed_at()[1].unwrap();
        // The expected rpm passes the 270 rpm threshold within the first step; 0.5 s later it is declared.
        assert!((0.5..=0.5 + 2.0 * dt).contains(&t), "{t}");
    }

    #[test]
    fn a_stuck_motor_is_detected_and_an_uncommanded_one_is_not() {
        let m = run(0.05, 40, [1000.0, 1000.0, -800.0, 0.0, 0.0, 0.0], |i, r, next| match i {
            2 => 500.0, // stuck at 500 rpm while commanded -800
            3 => 0.0,   // dead, but commanded 0: nothing to see
            _ => {
                let _ = r;
                next
            }
        });
        assert_eq!(m.healthy(), [true, true, false, true, true, true]);
    }

    #[test]
    fn a_short_glitch_is_not_a_failure_a_long_one_is() {
        let th = thrusters();
        let cmd = [1000.0; 6];
        // Thruster 1 reads 0 for `glitch` checks of 0.05 s from check 100 on.
        for (glitch, fails) in [(4, false), (9, false), (10, true), (30, true)] {
            let mut m = ThrusterMonitor::new(HealthConfig::default());
            let mut rpm = [0.0; 6];
            for k in 1..=200 {
                for (i, r) in rpm.iter_mut().enumerate() {
                    *r = th[i].rpm_after(*r, cmd[i], 0.05);
                }
                let mut reported = rpm;
                if (100..100 + glitch).contains(&k) {
                    reported[0] = 0.0;
                }
                m.update(f64::from(k) * 0.05, 0.05, &th, &cmd, &reported);
            }
            assert_eq!(m.healthy()[0], !fails, "glitch of {glitch} checks");
            assert_eq!(&m.healthy()[1..], &[true; 5]);
        }
    }

    /// The check as it was written on `Thruster::rpm_decayed` and `sat`: the same expectations, deviation
    /// times and failures to the bit, with reports that are NaN, infinite, beyond the limits and astern.
    #[test]
    fn the_check_gives_the_reference_formulas_bits() {
        // Halfway through, other thrusters (slower motors, lower limits): the monitor's constants follow.
        let mut other = VehicleParams::blucy_default();
        for t in &mut other.thrusters {
            t.time_constant *= 2.0;
            t.max_rpm *= 0.9;
        }
        let other = ThrusterSet::new(&other).thrusters().clone();
        let cfg = HealthConfig::default();
        let mut m = ThrusterMonitor::new(cfg);
        let (mut e, mut dev, mut failed) = ([0.0f64; 6], [0.0f64; 6], [None; 6]);
        let dt = 0.05;
        for k in 0..400usize {
            let th = if k < 200 { thrusters() } else { other.clone() };
            let decays = lag_decays(&th, dt);
            let f = k as f64;
            let cmd: [f64; 6] = core::array::from_fn(|i| 4000.0 * (0.07 * f + i as f64).sin());
            let mut rep: [f64; 6] = core::array::from_fn(|i| e[i] + 600.0 * (0.3 * f * (i as f64 + 1.0)).cos());
            if k % 37 == 5 {
                rep[k % 6] = f64::NAN;
            }
            if k % 53 == 7 {
                rep[(k + 2) % 6] = f64::INFINITY;
            }
            let t = f * dt;
            let newly = m.update(t, dt, &th, &cmd, &rep);
            for i in 0..6 {
                if failed[i].is_some() {
                    assert!(!newly[i]);
                    continue;
                }
                let max = th[i].max_rpm();
                let x = th[i].rpm_decayed(e[i], cmd[i], decays[i]);
                let d = rep[i] - x;
                let off = !d.is_finite() || d.abs() > cfg.threshold * max;
                dev[i] = if off { dev[i] + dt } else { 0.0 };
                let now = dev[i] >= cfg.detection_time * (1.0 - 1e-9);
                if now {
                    failed[i] = Some(t);
                }
                assert_eq!(newly[i], now, "check {k}, thruster {i}");
                e[i] = crate::math::sat(x, -max, max);
            }
            assert_eq!(m.expected.map(f64::to_bits), e.map(f64::to_bits), "check {k}");
            assert_eq!(m.deviating_for.map(f64::to_bits), dev.map(f64::to_bits), "check {k}");
            assert_eq!(m.failed_at, failed);
        }
    }

    #[test]
    fn invalid_settings_are_refused() {
        assert!(HealthConfig { threshold: 0.0, ..HealthConfig::default() }.validate().is_err());
        assert!(HealthConfig { threshold: 1.5, ..HealthConfig::default() }.validate().is_err());
        assert!(HealthConfig { detection_time: -1.0, ..HealthConfig::default() }.validate().is_err());
        assert!(HealthConfig::default().validate().is_ok());
    }
}
