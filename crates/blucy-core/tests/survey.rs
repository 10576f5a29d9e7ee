//! The paper's results that must hold: Case 1 and Case 2 of the 15-waypoint survey with the default vehicle,
//! the default gains and a 0.05 s step, and the controller comparison of the README.
//!
//! **The floors are set close to what is measured** (each within about 1.5x of the measured value, or an
//! absolute floor where the measured value is zero), so that a real degradation fails — dropping the
//! `X_r_dot` feed-forward (+70 % `r` error), removing the Case 2 disturbance, a weaker estimator — and not
//! only a breakage. Whoever changes a default that moves these figures (guidance, controller, vehicle,
//! metrics) re-measures with `cargo test -p blucy-core --release --test survey -- --nocapture` (every check
//! prints the measured value, its floor and the margin) and sets the floors here, and the README's tables,
//! from the new measurement, keeping the 1.5x rule.

use blucy_core::config::RunConfig;
use blucy_core::control::ControllerKind;
use blucy_core::metrics::Metrics;
use blucy_core::model::VehicleParams;
use blucy_core::sim::{simulate, SimResult, StatusKind};

use blucy_core::config::PAPER_SURVEY as SURVEY;

fn run(config: &RunConfig) -> SimResult {
    simulate(&SURVEY, &VehicleParams::blucy_default(), config, &mut |_| true).expect("valid configuration")
}

fn check(name: &str, value: f64, floor: f64) {
    println!("{name:>28} = {value:>10.5}   floor {floor:<8}  margin x{:.2}", floor / value.max(1e-12));
    assert!(value <= floor, "{name} = {value:.5} exceeds its floor {floor}");
}

/// `value` within `[lo, hi]` (for figures that must not fall either: a completion time that drops means the
/// vehicle skipped part of the survey).
fn within(name: &str, value: f64, lo: f64, hi: f64) {
    println!("{name:>28} = {value:>10.5}   range [{lo}, {hi}]");
    assert!((lo..=hi).contains(&value), "{name} = {value:.5} outside [{lo}, {hi}]");
}

fn completed(config: &RunConfig) -> Metrics {
    let r = run(config);
    assert_eq!(r.status.kind, StatusKind::Completed, "{:?}", r.status);
    for (name, value) in r.metrics.pairs() {
        println!("  measured {name} = {value:.5e}");
    }
    // The mission ends on the last waypoint's 2 m circle of acceptance: 438 m of 440 m.
    within("progress", r.metrics.progress, 0.99, 1.0);
    r.metrics
}

// Measured on main with the default guidance (LOS with the measured sideslip and fillet turns with
// transition spirals; re-measured when they became the default), `-- --nocapture` prints every metric: Case 1
// completes in 821 s, Case 2 in 809 s; the values each floor is set from are in the comment beside it.

#[test]
fn case1_naismc_meets_the_floors() {
    let m = completed(&RunConfig::case1());
    within("duration [s]", m.duration, 795.0, 850.0); // 821.25
    check("xte_rms_straight [m]", m.xte_rms_straight, 0.017); // 0.0111
    check("xte_max_straight [m]", m.xte_max_straight, 0.055); // 0.0361
    check("xte_max_turn [m]", m.xte_max_turn, 0.057); // 0.0379, on the fillet turns
    check("depth_rms [m]", m.depth_rms, 0.11); // 0.0759
    check("heading_rms [rad]", m.heading_rms, 2.9e-4); // 1.92e-4
    check("u_rms [m/s]", m.u_rms, 5.3e-5); // 3.53e-5
    check("w_rms [m/s]", m.w_rms, 2.1e-4); // 1.42e-4
    check("r_rms [rad/s]", m.r_rms, 1.5e-5); // 9.92e-6
    check("u_rms_straight [m/s]", m.u_rms_straight, 7.1e-6); // 4.72e-6
    check("w_rms_straight [m/s]", m.w_rms_straight, 8.0e-6); // 5.31e-6
    check("r_rms_straight [rad/s]", m.r_rms_straight, 1.3e-5); // 8.74e-6
    check("saturated_fraction", m.saturated_fraction, 4.7e-3); // 3.17e-3, all of it in the first 2.6 s
    check("roll_max [deg]", m.roll_max_deg, 0.33); // 0.218
    check("pitch_max [deg]", m.pitch_max_deg, 12.0); // 7.99
}

#[test]
fn case2_naismc_meets_the_floors() {
    let m = completed(&RunConfig::case2());
    within("duration [s]", m.duration, 785.0, 835.0); // 808.5
    check("xte_rms_straight [m]", m.xte_rms_straight, 0.071); // 0.0471
    check("xte_max_straight [m]", m.xte_max_straight, 0.16); // 0.105
    check("xte_max_turn [m]", m.xte_max_turn, 0.15); // 0.0993
    check("depth_rms [m]", m.depth_rms, 0.19); // 0.124
    check("heading_rms [rad]", m.heading_rms, 1.1e-3); // 7.49e-4
    check("u_rms [m/s]", m.u_rms, 1.2e-4); // 7.93e-5
    check("w_rms [m/s]", m.w_rms, 2.1e-4); // 1.38e-4
    check("r_rms [rad/s]", m.r_rms, 1.0e-4); // 6.68e-5
    check("u_rms_straight [m/s]", m.u_rms_straight, 1.14e-4); // 7.59e-5
    check("w_rms_straight [m/s]", m.w_rms_straight, 1.1e-4); // 7.28e-5
    check("r_rms_straight [rad/s]", m.r_rms_straight, 9.4e-5); // 6.28e-5
    check("saturated_fraction", m.saturated_fraction, 5.2e-3); // 3.46e-3
    check("roll_max [deg]", m.roll_max_deg, 2.4); // 1.63
    check("pitch_max [deg]", m.pitch_max_deg, 15.0); // 9.91
}

#[test]
fn case2_is_harder_than_case1() {
    // Removing the Case 2 disturbance (or the parameter uncertainty) must show: the sway disturbance still
    // leaves more cross-track error than the nominal case, and the straight-leg velocity errors grow
    // (measured with the default guidance: x4.26, x16.1, x13.7). On the whole run the heave error is no
    // larger in Case 2 (x0.97): outside the straight legs it is the dive and the depth changes, the same
    // in both cases.
    let (c1, c2) = (completed(&RunConfig::case1()), completed(&RunConfig::case2()));
    let ratio = |a: f64, b: f64| a / b.max(1e-12);
    within("xte_rms_straight case2/case1", ratio(c2.xte_rms_straight, c1.xte_rms_straight), 2.8, 6.4);
    within("u_rms_straight case2/case1", ratio(c2.u_rms_straight, c1.u_rms_straight), 10.7, 24.0);
    within("w_rms_straight case2/case1", ratio(c2.w_rms_straight, c1.w_rms_straight), 9.1, 20.6);
}

#[test]
fn case2_estimates_stay_bounded_over_three_missions() {
    // Three laps of the survey: the same lawnmower flown three times in a row.
    let mut wps = SURVEY.to_vec();
    for lap in 1..3 {
        let back: Vec<[f64; 3]> =
            if lap % 2 == 1 { SURVEY[1..].iter().rev().copied().collect() } else { SURVEY[1..].to_vec() };
        // Skip the repeated turning waypoint at the joint.
        wps.extend(back.into_iter().skip(1));
    }
    let mut cfg = RunConfig::case2();
    cfg.sim.duration = Some(4500.0);
    let r = simulate(&wps, &VehicleParams::blucy_default(), &cfg, &mut |_| true).unwrap();
    assert_eq!(r.status.kind, StatusKind::Completed, "{:?}", r.status);
    // Three laps at U_d, less what the fillet turns save at each corner (2T - R theta, about 2 m).
    let nominal = r.metrics.path_length / cfg.guidance.u_d;
    assert!(r.metrics.duration > 0.85 * nominal, "three laps should take about {nominal:.0} s: {}", r.metrics.duration);
    let naismc = &cfg.controller.naismc;
    let d_max = naismc.d_max.iter().copied().fold(0.0, f64::max);
    assert!(r.metrics.d_hat_max <= d_max + 1e-12, "D_hat left its bound: {} > {d_max}", r.metrics.d_hat_max);
    assert!(
        r.metrics.w_norm_max <= naismc.w_max + 1e-9,
        "||W_hat|| left its bound: {} > {}",
        r.metrics.w_norm_max,
        naismc.w_max
    );
    // And it does not creep: the last lap's mean norm is no larger than the first lap's by much (measured
    // 0.0467, 0.0488, 0.0491 over the three laps). The mean, not the peak: a lap's peak is one transient
    // (measured 0.080, 0.115, 0.107), bounded by the projection checked above.
    let n = r.log.n;
    let mean = |a: usize, b: usize| r.log.w_norm[a..b].iter().sum::<f64>() / (b - a) as f64;
    let (first, last) = (mean(0, n / 3), mean(2 * n / 3, n));
    assert!(last <= 1.2 * first + 1e-6, "||W_hat|| creeps up: first third {first:.4}, last third {last:.4}");
}

#[test]
fn same_seed_same_log_bit_for_bit() {
    let mut cfg = RunConfig::case2();
    cfg.sim.duration = Some(120.0);
    let a = run(&cfg);
    let b = run(&cfg);
    assert_eq!(a.log, b.log);
    cfg.sim.seed += 1;
    let c = run(&cfg);
    assert_ne!(a.log.eta, c.log.eta, "a different seed must give a different Case 2 plant");
}

#[test]
fn every_baseline_completes_both_cases_and_the_table_prints() {
    let mut rows: Vec<(String, String, Metrics)> = Vec::new();
    for (case_name, base) in [("case1", RunConfig::case1()), ("case2", RunConfig::case2())] {
        let variants: Vec<(&str, RunConfig)> = vec![
            ("NAISMC", base.clone()),
            ("NAISMC w/o network", {
                let mut c = base.clone();
                c.controller.naismc.use_network = false;
                c
            }),
            ("NAISMC w/o observer", {
                let mut c = base.clone();
                c.controller.naismc.use_observer = false;
                c
            }),
            ("NAISMC w/o composite", {
                let mut c = base.clone();
                c.controller.naismc.use_composite = false;
                c.controller.kind = ControllerKind::Naismc;
                c
            }),
            ("ISMC", {
                let mut c = base.clone();
                c.controller.kind = ControllerKind::Ismc;
                c
            }),
            ("FEL", {
                let mut c = base.clone();
                c.controller.kind = ControllerKind::Fel;
                c
            }),
            ("PID", {
                let mut c = base.clone();
                c.controller.kind = ControllerKind::Pid;
                c
            }),
        ];
        for (name, cfg) in variants {
            let r = run(&cfg);
            assert_eq!(r.status.kind, StatusKind::Completed, "{name} on {case_name}: {:?}", r.status);
            rows.push((case_name.to_string(), name.to_string(), r.metrics));
        }
    }
    println!(
        "\n{:<6} {:<22} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7} {:>8}",
        "case", "controller", "xte_str", "xte_turn", "u_rms", "w_rms", "r_rms", "depth", "sat%", "time"
    );
    for (case, name, m) in &rows {
        println!(
            "{case:<6} {name:<22} {:>9.4} {:>9.3} {:>9.5} {:>9.5} {:>9.4} {:>9.4} {:>7.2} {:>8.1}",
            m.xte_rms_straight,
            m.xte_max_turn,
            m.u_rms,
            m.w_rms,
            m.r_rms,
            m.depth_rms,
            100.0 * m.saturated_fraction,
            m.duration
        );
    }
    assert_eq!(rows.len(), 14);

    // The README's comparison (Case 2, RMS after 20 s), asserted: who beats whom, by at least what.
    let get = |case: &str, name: &str| {
        rows.iter().find(|r| r.0 == case && r.1 == name).map(|r| r.2.clone()).expect("every row was run")
    };
    let (naismc, ismc, fel, pid) =
        (get("case2", "NAISMC"), get("case2", "ISMC"), get("case2", "FEL"), get("case2", "PID"));
    let beats = |what: &str, a: f64, b: f64, factor: f64| {
        println!("{what:>28}: {a:.3e} vs {b:.3e}, x{:.2} (at least x{factor})", b / a);
        assert!(a * factor <= b, "{what}: {a:.3e} does not beat {b:.3e} by x{factor}");
    };
    // Composite learning against the fixed-gain ISMC (measured x9.00 in u and x5.14 in w).
    beats("NAISMC vs ISMC, u_rms", naismc.u_rms, ismc.u_rms, 6.0);
    beats("NAISMC vs ISMC, w_rms", naismc.w_rms, ismc.w_rms, 3.4);
    // ... and against FEL, the same network and observer without the estimator (measured x1.16).
    beats("NAISMC vs FEL, w_rms", naismc.w_rms, fel.w_rms, 1.05);
    // Every sliding-mode controller beats the PID autopilots by an order of magnitude (measured x20-x72).
    for (name, m) in [("NAISMC", &naismc), ("ISMC", &ismc), ("FEL", &fel)] {
        beats(&format!("{name} vs PID, u_rms"), m.u_rms, pid.u_rms, 10.0);
        beats(&format!("{name} vs PID, w_rms"), m.w_rms, pid.w_rms, 10.0);
        beats(&format!("{name} vs PID, r_rms"), m.r_rms, pid.r_rms, 10.0);
    }
    // The yaw loops: NAISMC leads FEL (the same network and observer without the estimator) and the
    // fixed-gain ISMC (measured x1.19 and x5.84).
    beats("NAISMC vs FEL, r_rms", naismc.r_rms, fel.r_rms, 1.05);
    beats("NAISMC vs ISMC, r_rms", naismc.r_rms, ismc.r_rms, 3.9);
    // Each ablation does worse than the full NAISMC in Case 2 heave, where the disturbance acts (measured:
    // x4.66 without the network, x1.51 without the observer, x1.16 without the estimator).
    for (name, factor) in [("NAISMC w/o network", 3.1), ("NAISMC w/o observer", 1.25), ("NAISMC w/o composite", 1.08)] {
        beats(&format!("NAISMC vs {name}, w_rms"), naismc.w_rms, get("case2", name).w_rms, factor);
    }
}
