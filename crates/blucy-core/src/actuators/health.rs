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

use super::thruster::{lag_decays, Thruster};
use crate::control::lanes::{Lanes, Sse2};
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

/// `[a0, a1, a2, a3, a4, a5]` as two packs of four lanes, `[a0, a1, a2, a3]` and `[a4, a5, a4, a5]` (the
/// idle lanes repeat the last two thrusters).
#[allow(clippy::inline_always)] // the AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn pack<L: Lanes>(l: L, a: &[f64; N_THRUSTERS]) -> [L::V; 2] {
    let [a0, a1, a2, a3, a4, a5] = *a;
    [l.load([a0, a1, a2, a3]), l.load([a4, a5, a4, a5])]
}

/// The six real lanes of [`pack`].
#[allow(clippy::inline_always)] // the AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn unpack<L: Lanes>(l: L, v: &[L::V; 2]) -> [f64; N_THRUSTERS] {
    let [a0, a1, a2, a3] = l.store(v[0]);
    let [a4, a5, _, _] = l.store(v[1]);
    [a0, a1, a2, a3, a4, a5]
}

/// `sat(x, -max, max)` ([`crate::math::sat`]) on the lanes as `y = -max > x ? -max : x`, then
/// `max < y ? max : y` ([`Lanes::max`] and [`Lanes::min`]: x86's `maxpd`/`minpd`, one instruction
/// each): for `max >= 0` the same value, NaN passing through.
#[allow(clippy::inline_always)] // the AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn clamp_sym<L: Lanes>(l: L, x: L::V, max: L::V) -> L::V {
    l.min(max, l.max(l.neg(max), x))
}

/// What one check reads besides the constants, and where it writes.
struct Check<'a> {
    dt: f64,
    detection: f64,
    alive: &'a [u64; N_THRUSTERS],
    commanded: &'a [f64; N_THRUSTERS],
    reported: &'a [f64; N_THRUSTERS],
    expected: &'a mut [f64; N_THRUSTERS],
    deviating_for: &'a mut [f64; N_THRUSTERS],
}

/// The check of [`ThrusterMonitor::update`] on the lanes `l`: every thruster evaluated without branches, a
/// failed one's state then kept as it was (the same operations on the same values as a loop that skips
/// the failed thrusters). Returns bit `i` set for thruster `i` failing now.
#[allow(clippy::inline_always)] // the AVX2 dispatch compiles only what is inlined into it.
#[inline(always)]
fn check_on<L: Lanes>(l: L, k: &Constants, check: Check<'_>) -> u32 {
    let Check { dt, detection, alive, commanded, reported, expected, deviating_for } = check;
    // A live thruster's bits are all ones (a NaN), a failed one's zero.
    let alive = pack(l, &alive.map(f64::from_bits));
    let (dt, detection, zero) = (l.splat(dt), l.splat(detection), l.splat(0.0));
    let (max, limit, decays) = (pack(l, &k.max), pack(l, &k.limit), pack(l, &k.decays));
    let (cmd, rep) = (pack(l, commanded), pack(l, reported));
    let (e, dev) = (pack(l, expected), pack(l, deviating_for));
    let (mut e_out, mut dev_out, mut now) = ([zero; 2], [zero; 2], [0u32; 2]);
    for p in 0..2 {
        let (Some(&max), Some(&alive), Some(&cmd), Some(&r), Some(&e), Some(&dev), Some(&limit), Some(&decay)) =
            (max.get(p), alive.get(p), cmd.get(p), rep.get(p), e.get(p), dev.get(p), limit.get(p), decays.get(p))
        else {
            continue; // unreachable: p < 2
        };
        let (Some(e_out), Some(dev_out), Some(now)) = (e_out.get_mut(p), dev_out.get_mut(p), now.get_mut(p)) else {
            continue;
        };
        let alive = l.is_nan(alive);
        // The lag's exact response over dt (`Thruster::rpm_decayed`, its decay shared by equal motors).
        let cmd = clamp_sym(l, cmd, max);
        let expected = l.add(cmd, l.mul(l.sub(e, cmd), decay));
        // A non-finite report is a failed sensor or motor controller: it counts as deviating (a NaN
        // difference is never within the threshold, an infinite one beyond it).
        let d = l.sub(r, expected);
        let off = l.or(l.is_nan(d), l.gt(l.abs(d), limit));
        let deviating = l.select(off, l.add(dev, dt), zero);
        *now = l.bits(l.and(alive, l.le(detection, deviating)));
        // Keep the expectation bounded by what the motor can do.
        *e_out = l.select(alive, clamp_sym(l, expected, max), e);
        *dev_out = l.select(alive, deviating, dev);
    }
    *expected = unpack(l, &e_out);
    *deviating_for = unpack(l, &dev_out);
    let [n0, n1] = now;
    (n0 & 0b1111) | (n1 & 0b11) << 4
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
        let c = Check {
            dt,
            detection,
            alive: &self.alive,
            commanded,
            reported,
            expected: &mut self.expected,
            deviating_for: &mut self.deviating_for,
        };
        // On x86-64 with AVX2 (detected at run time, with `std`) the check is compiled for it, two packs of
        // four thrusters instead of SSE2 pairs (the same operations: the same bits, tested).
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        let now = if let Some(simd) = pulp::x86::V3::try_new() {
            // The closure consumes the token, so that it is `FnOnce` only (see `Once`).
            let once = crate::control::lanes::Once;
            simd.vectorize(
                #[inline(always)]
                move || {
                    once.consume();
                    check_on(simd, k, c)
                },
            )
        } else {
            check_on(Sse2, k, c)
        };
        #[cfg(not(all(feature = "std", target_arch = "x86_64")))]
        let now = check_on(Sse2, k, c);
        let newly: [bool; N_THRUSTERS] = core::array::from_fn(|i| now >> i & 1 != 0);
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

    /// The baseline lanes give the bits of the dispatched check (AVX2 where the machine has it): reports
    /// off by more and less than the threshold, NaN and infinite ones, thrusters failing and failed.
    #[test]
    fn the_baseline_check_gives_the_dispatched_bits() {
        let th = thrusters();
        let mut m = ThrusterMonitor::new(HealthConfig::default());
        let dt = 0.05;
        for k in 0..300usize {
            let f = k as f64;
            let cmd: [f64; 6] = core::array::from_fn(|i| 4000.0 * (0.07 * f + i as f64).sin());
            let mut rep: [f64; 6] =
                core::array::from_fn(|i| m.expected[i] + 900.0 * (0.3 * f * (i as f64 + 1.0)).cos());
            if k % 29 == 3 {
                rep[k % 6] = f64::NAN;
            }
            if k % 41 == 9 {
                rep[(k + 3) % 6] = f64::NEG_INFINITY;
            }
            let mut base = m.clone();
            let consts = *constants_for(&mut base.constants, base.config.threshold, &th, dt);
            let check = Check {
                dt,
                detection: base.config.detection_time * (1.0 - 1e-9),
                alive: &base.alive,
                commanded: &cmd,
                reported: &rep,
                expected: &mut base.expected,
                deviating_for: &mut base.deviating_for,
            };
            let now = check_on(Sse2, &consts, check);
            let newly = m.update(f * dt, dt, &th, &cmd, &rep);
            assert_eq!(newly, core::array::from_fn(|i| now >> i & 1 != 0), "check {k}");
            assert_eq!(m.expected.map(f64::to_bits), base.expected.map(f64::to_bits), "check {k}");
            assert_eq!(m.deviating_for.map(f64::to_bits), base.deviating_for.map(f64::to_bits), "check {k}");
        }
        assert!(m.healthy().iter().any(|&h| !h), "some thrusters failed on the way");
    }

    #[test]
    fn invalid_settings_are_refused() {
        assert!(HealthConfig { threshold: 0.0, ..HealthConfig::default() }.validate().is_err());
        assert!(HealthConfig { threshold: 1.5, ..HealthConfig::default() }.validate().is_err());
        assert!(HealthConfig { detection_time: -1.0, ..HealthConfig::default() }.validate().is_err());
        assert!(HealthConfig::default().validate().is_ok());
    }
}
