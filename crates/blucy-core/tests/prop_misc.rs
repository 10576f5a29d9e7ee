//! Property-based tests of the small invariants every module relies on: angle wrapping
//! (`ssa`, docs/model.md, docs/pitfalls.md), determinism of seeded runs (docs/scenarios.md) and TOML round trips of the
//! vehicle and the run configuration.
//!
//! Number of cases: `BLUCY_PROPTEST_CASES` (default 64). Shrunk counterexamples are persisted in
//! `proptest-regressions/prop_misc.txt` and replayed first on every run.

use core::f64::consts::{PI, TAU};

use blucy_core::config::RunConfig;
use blucy_core::control::ControllerKind;
use blucy_core::guidance::los::{GuidanceMode, Turns};
use blucy_core::log::Log;
use blucy_core::math::ssa;
use blucy_core::model::uncertainty::perturbation;
use blucy_core::model::{ThrusterRole, VehicleParams};
use blucy_core::sim::simulate;
use proptest::prelude::*;

mod common;
use common::config;

const REGRESSIONS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/proptest-regressions/prop_misc.txt");

/// A short mission for the determinism runs: a dive and a 90° turn (docs/scenarios.md style).
const MISSION: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [20.0, 0.0, 3.0], [40.0, 0.0, 3.0], [40.0, 20.0, 3.0]];

/// Whether `x` is an integer multiple of `2 pi` up to the rounding of numbers of magnitude `scale`.
fn is_multiple_of_tau(x: f64, scale: f64) -> bool {
    let k = (x / TAU).round();
    (x - k * TAU).abs() <= 8.0 * f64::EPSILON * scale.max(1.0) * (1.0 + k.abs())
}

/// Angles spanning many turns, with the wrap points `k pi` and their neighbours over-represented.
fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![
        -100.0..100.0_f64,
        (-30i32..30).prop_map(|k| f64::from(k) * PI),
        ((-30i32..30), -1e-9..1e-9_f64).prop_map(|(k, d)| f64::from(k) * PI + d),
    ]
}

/// Scales `x` by a factor in `[1 - f, 1 + f]` drawn from `r` in `[-1, 1]`.
fn vary(x: f64, r: f64, f: f64) -> f64 {
    x * (1.0 + f * r)
}

/// A valid vehicle: every continuous parameter of the Blucy default within ±30 %, the CG within 5 cm of
/// the default, thruster spins and the lateral thrusters' `allocate` flags random.
fn vehicle() -> impl Strategy<Value = VehicleParams> {
    (
        proptest::collection::vec(-1.0..1.0_f64, 40),
        proptest::collection::vec(any::<bool>(), 8),
        proptest::collection::vec(-1.0..1.0_f64, 6 * 6),
    )
        .prop_map(|(r, b, t)| {
            let mut p = VehicleParams::blucy_default();
            let f = 0.3;
            p.mass = vary(p.mass, r[0], f);
            p.gravity = vary(p.gravity, r[1], 0.01);
            p.rho = vary(p.rho, r[2], 0.03);
            p.buoyancy = vary(p.buoyancy, r[3], f);
            for i in 0..3 {
                p.r_g[i] += 0.05 * r[4 + i];
                p.inertia[i] = vary(p.inertia[i], r[7 + i], f);
            }
            for i in 0..6 {
                p.added_mass[i] = vary(p.added_mass[i], r[10 + i], f);
                p.linear_damping[i] = vary(p.linear_damping[i], r[16 + i], f);
                p.quadratic_damping[i] = vary(p.quadratic_damping[i], r[22 + i], f);
            }
            for (i, th) in p.thrusters.iter_mut().enumerate() {
                let t = &t[6 * i..6 * i + 6];
                th.position[0] = vary(th.position[0], t[0], f);
                th.position[1] = vary(th.position[1], t[1], f);
                th.diameter = vary(th.diameter, t[2], f);
                th.pitch_ratio = 1.0 + 0.4 * t[3];
                th.max_rpm = vary(th.max_rpm, t[4], f);
                th.max_thrust = vary(th.max_thrust, t[5], f);
                th.time_constant = vary(th.time_constant, r[28 + i % 6], f);
                th.spin = if b[i] { 1.0 } else { -1.0 };
                if th.role == ThrusterRole::Lateral {
                    th.allocate = b[6 + i % 2];
                }
            }
            p
        })
}

/// A valid run configuration: Case 1 or 2, any controller and guidance mode, step and control period
/// (an integer multiple) in the ranges of docs/model.md, gains within ±30 % of docs/vehicle.md, any `u64` seed.
fn run_config() -> impl Strategy<Value = RunConfig> {
    (
        any::<bool>(),
        0usize..4,
        any::<bool>(),
        (0.01..0.05_f64, 1usize..5, 10.0..3000.0_f64, 1usize..20),
        any::<u64>(),
        proptest::collection::vec(-1.0..1.0_f64, 12),
        0.0..0.3_f64,
    )
        .prop_map(|(case2, kind, target, (dt, ratio, duration, decimation), seed, r, unc)| {
            let mut c = if case2 { RunConfig::case2() } else { RunConfig::case1() };
            c.controller.kind =
                [ControllerKind::Naismc, ControllerKind::Ismc, ControllerKind::Fel, ControllerKind::Pid]
                    .get(kind)
                    .copied()
                    .unwrap_or_default();
            c.guidance.mode = if target { GuidanceMode::Target } else { GuidanceMode::Projection };
            if target {
                c.guidance.turns = Turns::Switch; // the target mode switches at the waypoints
            }
            c.sim.dt = dt;
            c.sim.control_period = dt * ratio as f64;
            c.sim.duration = Some(duration);
            c.sim.decimation = decimation;
            c.sim.seed = seed;
            c.scenario.uncertainty = unc;
            let f = 0.3;
            c.guidance.u_d = vary(c.guidance.u_d, r[0], f);
            c.guidance.u_max = c.guidance.u_d * 1.4;
            c.guidance.lookahead = vary(c.guidance.lookahead, r[1], f);
            c.guidance.gamma3 = vary(c.guidance.gamma3, r[2], f);
            c.controller.naismc.gamma = vary(c.controller.naismc.gamma, r[3], f);
            c.controller.naismc.k1[0] = vary(c.controller.naismc.k1[0], r[4], f);
            c.controller.naismc.epsilon[2] = vary(c.controller.naismc.epsilon[2], r[5], f);
            c.controller.ismc.k1[1] = vary(c.controller.ismc.k1[1], r[6], f);
            c.controller.pid.heading_kp = vary(c.controller.pid.heading_kp, r[7], f);
            c.scenario.disturbance.omega = vary(c.scenario.disturbance.omega, r[8], f);
            c.scenario.disturbance.phase = PI * r[9];
            c.scenario.current = [0.2 * r[10], 0.2 * r[11], 0.0].into();
            c.metrics.settle_time = vary(c.metrics.settle_time, r[10], f);
            c
        })
}

/// Compares two logs bit for bit (NaN-safe: equal bit patterns), naming the first differing column.
fn assert_logs_identical(a: &Log, b: &Log) {
    assert_eq!(a.n, b.n, "row counts differ");
    for &(name, _) in Log::columns() {
        let (x, y) = (a.column(name).unwrap_or_default(), b.column(name).unwrap_or_default());
        assert_eq!(x.len(), y.len(), "column {name}: lengths differ");
        if let Some(k) = x.iter().zip(y.iter()).position(|(p, q)| p.to_bits() != q.to_bits()) {
            panic!("column {name} differs first at element {k}: {} vs {}", x[k], y[k]);
        }
    }
}

proptest! {
    #![proptest_config(config(64, REGRESSIONS))]

    /// `ssa` (Fossen's smallest signed angle, docs/model.md) maps any angle in ±100 rad, including the
    /// wrap points `k pi`, into `(-pi, pi]`, is idempotent, leaves angles already in `(-pi, pi]` unchanged
    /// and only removes whole turns (`a - ssa(a)` is a multiple of `2 pi`).
    #[test]
    fn ssa_wraps_into_half_open_interval_and_is_idempotent(a in angle()) {
        let w = ssa(a);
        prop_assert!(w > -PI && w <= PI, "ssa({a}) = {w}");
        prop_assert_eq!(ssa(w).to_bits(), w.to_bits(), "not idempotent at {}", a);
        prop_assert!(is_multiple_of_tau(a - w, a.abs()), "a - ssa(a) = {} is not a whole number of turns", a - w);
        if a > -PI && a <= PI {
            prop_assert_eq!(w, a);
        }
    }

    /// The difference of two headings in ±100 rad wrapped by `ssa` is the short way round (docs/pitfalls.md):
    /// `|ssa(a - b)| <= pi`, `a - b - ssa(a - b)` is a whole number of turns, and no other
    /// representative `ssa(a - b) ± 2 pi` is shorter. Headings straddling ±pi (e.g. 179° and -179°) give
    /// a 2° difference, not 358°.
    #[test]
    fn ssa_difference_is_the_short_way(a in angle(), b in angle(), gap in 0.0..0.4_f64) {
        let d = ssa(a - b);
        prop_assert!(d.abs() <= PI, "ssa({a} - {b}) = {d}");
        prop_assert!(is_multiple_of_tau(a - b - d, (a - b).abs()), "{a} - {b} - {d}");
        prop_assert!(d.abs() <= (d + TAU).abs() && d.abs() <= (d - TAU).abs());
        // Across the wrap: from just below +pi to just above -pi is `gap` the positive way round.
        let (x, y) = (-PI + 0.5 * gap, PI - 0.5 * gap);
        prop_assert!((ssa(x - y) - gap).abs() < 1e-12, "ssa({x} - {y}) = {}, expected {gap}", ssa(x - y));
    }

    /// TOML round trip of the vehicle: `to_toml_string` then `from_toml_str` gives back exactly the same
    /// parameters (every float is written in its shortest round-trip form) for random valid vehicles
    /// (±30 % around the Blucy default).
    #[test]
    fn vehicle_params_toml_round_trip(p in vehicle()) {
        prop_assume!(p.validate().is_ok());
        let text = p.to_toml_string();
        let back = VehicleParams::from_toml_str(&text);
        prop_assert_eq!(back, Ok(p), "text:\n{}", text);
    }

    /// TOML round trip of the whole run configuration (`[sim]`, `[guidance]`, `[controller]`,
    /// `[scenario]`, `[metrics]`) for random valid variations, including any `u64` seed.
    #[test]
    fn run_config_toml_round_trip(c in run_config()) {
        prop_assert!(c.validate().is_ok(), "{:?}", c.validate());
        let text = c.to_toml_string();
        prop_assert!(!text.is_empty(), "to_toml_string gave an empty document for {c:?}");
        let back = RunConfig::from_toml_str(&text);
        prop_assert_eq!(back, Ok(c), "text:\n{}", text);
    }

    /// Different seeds give different Case 2 plants (docs/scenarios.md: ±5 % uniform uncertainty, seeded): the
    /// perturbed parameters and thrust factors differ, and the same seed reproduces them exactly.
    #[test]
    fn different_seeds_give_different_case2_plants(s1 in any::<u64>(), s2 in any::<u64>()) {
        prop_assume!(s1 != s2);
        let p = VehicleParams::blucy_default();
        let a = perturbation(&p, 0.05, s1);
        let b = perturbation(&p, 0.05, s2);
        prop_assert_ne!(&a.params, &b.params);
        prop_assert_ne!(a.thrust_factor, b.thrust_factor);
        prop_assert_eq!(perturbation(&p, 0.05, s1), a);
    }
}

proptest! {
    #![proptest_config(config(8, REGRESSIONS))]

    /// Determinism: a short Case 2 run (`RunConfig::case2()`, `sim.duration = 30`) with the same seed
    /// gives the same log bit for bit; a different seed (a different perturbed plant) gives a different
    /// log. Fewer cases than the other properties (each case is three closed-loop runs of 600 steps).
    #[test]
    fn same_seed_same_log_bit_for_bit(seed in any::<u64>(), other in any::<u64>()) {
        prop_assume!(seed != other);
        let mut c = RunConfig::case2();
        c.sim.duration = Some(30.0);
        c.sim.seed = seed;
        let v = VehicleParams::blucy_default();
        let a = simulate(&MISSION, &v, &c, &mut |_| true).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let b = simulate(&MISSION, &v, &c, &mut |_| true).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(a.log.n > 100, "only {} rows", a.log.n);
        assert_logs_identical(&a.log, &b.log);
        prop_assert_eq!(&a.status, &b.status);
        c.sim.seed = other;
        let d = simulate(&MISSION, &v, &c, &mut |_| true).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(d.log.nu != a.log.nu, "seeds {} and {} gave the same velocities", seed, other);
    }
}
