//! A run must not report what did not happen: the free surface, thruster failures (detection from rpm
//! feedback, reallocation, the fail-safe), stiff motor dynamics, the derived time limit and the refusal of
//! a run whose log would not fit.

use blucy_core::actuators::allocation::Allocator;
use blucy_core::config::{FailureMode, RunConfig, SimConfig, ThrusterFailure, PAPER_SURVEY};
use blucy_core::guidance::los::GuidanceConfig;
use blucy_core::guidance::path::Path;
use blucy_core::lag_step;
use blucy_core::model::surface::FreeSurface;
use blucy_core::model::VehicleParams;
use blucy_core::sim::{simulate, SimResult, Simulation, StatusKind};
use blucy_core::Error;
use nalgebra::{SVector, Vector3};

fn run_with(vehicle: &VehicleParams, config: &RunConfig) -> SimResult {
    simulate(&PAPER_SURVEY, vehicle, config, &mut |_| true).expect("valid configuration")
}

fn run(config: &RunConfig) -> SimResult {
    run_with(&VehicleParams::blucy_default(), config)
}

fn dead(thruster: usize, time: f64) -> ThrusterFailure {
    ThrusterFailure { thruster, time, mode: FailureMode::Dead, stuck_rpm: 0.0 }
}

fn with_failures(mut cfg: RunConfig, failures: Vec<ThrusterFailure>) -> RunConfig {
    cfg.scenario.thruster_failures = failures;
    cfg
}

fn column<'a>(r: &'a SimResult, name: &str) -> std::borrow::Cow<'a, [f64]> {
    r.log.column(name).expect("column exists")
}

fn last_depth(r: &SimResult) -> f64 {
    let eta = column(r, "eta");
    eta[eta.len() - 4]
}

fn floating_depth(p: &VehicleParams) -> f64 {
    FreeSurface::new(p).floating_depth(p.weight()).expect("positively buoyant")
}

// ---------------------------------------------------------------- the free surface

#[test]
fn all_thrusters_dead_at_10_s_the_vehicle_surfaces_and_floats() {
    for (cfg, nominal) in [(RunConfig::case1(), true), (RunConfig::case2(), false)] {
        let r = run(&with_failures(cfg, (1..=6).map(|k| dead(k, 10.0)).collect()));
        assert_eq!(r.status.kind, StatusKind::FailSafe, "{:?}", r.status);
        assert!(r.status.reason.contains("surfaced at") && r.status.reason.contains("floats"), "{}", r.status.reason);
        let z = last_depth(&r);
        let p = VehicleParams::blucy_default();
        // Case 2 perturbs W and B by up to 5 % and its heave disturbance bobs the hull by a few centimetres:
        // the body origin stays within the hull's half height of the surface (plus that bobbing).
        assert!(z > -0.5 * p.hull_height && z < 0.5 * p.hull_height + 0.05, "final depth {z}");
        if nominal {
            assert!((z - floating_depth(&p)).abs() < 0.02, "final depth {z} vs {}", floating_depth(&p));
        }
        let fs = r.failsafe_at.expect("fail-safe engaged");
        assert!(fs > 10.0 && fs < 12.0, "fail-safe at {fs}");
        assert_eq!(*column(&r, "failsafe").last().unwrap(), 1.0);
    }
}

#[test]
fn a_very_buoyant_vehicle_never_leaves_the_water_and_does_not_complete() {
    for buoyancy in [1100.0, 1200.0, 3000.0] {
        let mut p = VehicleParams::blucy_default();
        p.buoyancy = buoyancy;
        let mut cfg = RunConfig::case1();
        cfg.sim.duration = Some(400.0);
        let r = run_with(&p, &cfg);
        assert_ne!(r.status.kind, StatusKind::Completed, "B = {buoyancy}: {:?}", r.status);
        let eta = column(&r, "eta");
        let min_z = eta.chunks(6).map(|e| e[2]).fold(f64::INFINITY, f64::min);
        // Never more than the hull's half height out of the water (the body origin stays at or below -h/2).
        assert!(min_z > -0.5 * p.hull_height, "B = {buoyancy}: min depth {min_z}");
    }
}

#[test]
fn with_no_thrust_a_buoyant_hull_settles_at_its_floating_depth_and_a_heavy_one_sinks() {
    for (buoyancy, floats) in [(985.9, true), (1050.0, true), (1500.0, true), (970.0, false)] {
        let mut p = VehicleParams::blucy_default();
        p.buoyancy = buoyancy;
        let mut cfg = RunConfig::case1();
        cfg.sim.envelope.max_depth = 1e4;
        let mut sim = Simulation::new(&PAPER_SURVEY, &p, &cfg).unwrap();
        let mut x = SVector::<f64, 18>::zeros();
        x[2] = 3.0;
        let dt = 0.05;
        for k in 0..6000 {
            x = lag_step::step(&sim.world, f64::from(k) * dt, &x, &[0.0; 6], dt);
        }
        sim.x = x;
        if floats {
            let expect = FreeSurface::new(&p).floating_depth(p.weight()).unwrap();
            assert!((x[2] - expect).abs() < 5e-3, "B = {buoyancy}: z = {} vs {expect}", x[2]);
            assert!(x[8].abs() < 1e-3, "B = {buoyancy}: still moving, w = {}", x[8]);
        } else {
            assert!(x[2] > 20.0 && x[8] > 0.1, "B = {buoyancy}: a heavy hull sinks, z = {}", x[2]);
        }
    }
}

#[test]
fn a_thruster_out_of_the_water_gives_no_thrust() {
    let p = VehicleParams::blucy_default();
    let sim = Simulation::new(&PAPER_SURVEY, &p, &RunConfig::case1()).unwrap();
    let mut x = SVector::<f64, 18>::zeros();
    for r in 12..18 {
        x[r] = 1500.0;
    }
    for (z, wet) in [(5.0, true), (-0.5, false), (-2.0, false)] {
        x[2] = z;
        let w = sim.world.thruster_wrench(&x);
        if wet {
            assert!(w.thrust.iter().all(|&t| t > 10.0), "z = {z}: {:?}", w.thrust);
        } else {
            assert_eq!(w.thrust, [0.0; 6], "z = {z}");
            assert_eq!(w.tau.norm(), 0.0);
        }
    }
}

#[test]
fn the_envelope_has_a_minimum_depth() {
    let mut cfg = RunConfig::case1();
    // A minimum depth below the surveyed depth: the dive ends the run as soon as it starts climbing out.
    cfg.sim.envelope.min_depth = 0.5;
    let r = run(&cfg);
    assert_eq!(r.status.kind, StatusKind::Diverged, "{:?}", r.status);
    assert!(r.status.reason.contains("sim.envelope.min_depth"), "{}", r.status.reason);
    cfg.sim.envelope.min_depth = 400.0;
    assert!(matches!(cfg.validate(), Err(Error::InvalidParameter { field: "sim.envelope.min_depth", .. })));
}

// ---------------------------------------------------------------- thruster failures

#[test]
fn one_surge_thruster_dead_is_detected_and_the_mission_completes_with_the_lateral_pair() {
    for (thruster, case2) in [(1, false), (2, false), (1, true)] {
        let base = if case2 { RunConfig::case2() } else { RunConfig::case1() };
        let r = run(&with_failures(base, vec![dead(thruster, 100.0)]));
        assert_eq!(r.status.kind, StatusKind::Completed, "thruster {thruster}: {:?}", r.status);
        let f = &r.failures[0];
        let detected = f.detected_at.expect("detected");
        assert!(detected > 100.0 && detected < 101.5, "thruster {thruster} detected at {detected}");
        // The lateral pair (5, 6) now works: it was idle before the failure.
        let rpm = column(&r, "rpm");
        let t = column(&r, "t");
        let lateral_after = rpm
            .chunks(6)
            .zip(t.iter())
            .filter(|(_, &t)| t > detected + 5.0)
            .map(|(r, _)| r[4].abs())
            .fold(0.0, f64::max);
        let lateral_before =
            rpm.chunks(6).zip(t.iter()).filter(|(_, &t)| t < 100.0).map(|(r, _)| r[4].abs()).fold(0.0, f64::max);
        assert_eq!(lateral_before, 0.0);
        assert!(lateral_after > 100.0, "lateral thruster unused after the failure: {lateral_after} rpm");
        assert!(r.metrics.xte_rms_straight < 1.0, "xte {}", r.metrics.xte_rms_straight);
        // The log shows the thruster unhealthy from its detection on.
        let ok = column(&r, "thruster_ok");
        assert_eq!(ok[ok.len() - 6 + thruster - 1], 0.0);
    }
}

#[test]
fn losing_heave_or_surge_engages_the_fail_safe_and_the_vehicle_surfaces() {
    for pair in [[3, 4], [1, 2]] {
        let r = run(&with_failures(RunConfig::case1(), pair.iter().map(|&k| dead(k, 150.0)).collect()));
        assert_eq!(r.status.kind, StatusKind::FailSafe, "{pair:?}: {:?}", r.status);
        assert!(r.status.reason.contains(&format!("thruster {} at", pair[0])), "{}", r.status.reason);
        assert!(r.failures.iter().all(|f| f.detected_at.is_some()), "{:?}", r.failures);
        // After the fail-safe every command is zero.
        let cmd = column(&r, "rpm_cmd");
        let fs = column(&r, "failsafe");
        assert!(cmd.chunks(6).zip(fs.iter()).filter(|(_, &f)| f == 1.0).all(|(c, _)| c.iter().all(|&v| v == 0.0)));
        assert!(last_depth(&r) < 0.5 * VehicleParams::blucy_default().hull_height);
    }
}

#[test]
fn several_failures_in_one_run_are_each_detected() {
    // A vertical thruster at 80 s (the other one carries heave alone, with a pitch moment), then a surge
    // thruster stuck at 300 rpm at 250 s: the mission goes on with what is left.
    let stuck = ThrusterFailure { thruster: 2, time: 250.0, mode: FailureMode::Stuck, stuck_rpm: 300.0 };
    let r = run(&with_failures(RunConfig::case1(), vec![dead(4, 80.0), stuck]));
    assert_eq!(r.failures.len(), 2);
    for f in &r.failures {
        let d = f.detected_at.unwrap_or_else(|| panic!("thruster {} not detected: {:?}", f.thruster, r.status));
        assert!(d >= f.injected_at && d < f.injected_at + 2.0, "{f:?}");
    }
    assert_ne!(r.status.kind, StatusKind::Diverged, "{:?}", r.status);
    assert!(r.metrics.progress > 0.9, "{:?}, progress {}", r.status, r.metrics.progress);
}

#[test]
fn a_failure_of_an_idle_thruster_is_not_invented() {
    // The lateral thrusters are not commanded in nominal operation: their failure cannot be seen in the rpm,
    // and the run must neither report it detected nor fail.
    let r = run(&with_failures(RunConfig::case1(), vec![dead(5, 50.0), dead(6, 50.0)]));
    assert_eq!(r.status.kind, StatusKind::Completed, "{:?}", r.status);
    assert!(r.failures.iter().all(|f| f.detected_at.is_none()));
}

#[test]
fn reconfigured_allocator_produces_yaw_with_the_lateral_pair() {
    let al = Allocator::new(&VehicleParams::blucy_default()).unwrap();
    assert_eq!(al.producible(), [true; 3]);
    for (usable, expect) in [
        ([false, true, true, true, true, true], [true, true, true]),
        ([true, false, true, true, true, true], [true, true, true]),
        ([true, true, false, true, true, true], [true, true, true]),
        ([false, false, true, true, true, true], [false, true, true]),
        ([true, true, false, false, true, true], [true, false, true]),
        ([false, true, true, true, false, false], [false, true, false]),
        ([false; 6], [false; 3]),
    ] {
        let r = al.reconfigured(usable).unwrap();
        assert_eq!(r.producible(), expect, "{usable:?}");
        // A failed thruster gets nothing, whatever the command.
        let out = r.allocate(&Vector3::new(10.0, 5.0, 1.0));
        for (i, &u) in usable.iter().enumerate() {
            if !u {
                assert_eq!(out.rpm[i], 0.0, "{usable:?}: thruster {}", i + 1);
            }
        }
    }
    // With surge thruster 1 out, a pure yaw moment comes from the lateral pair and surge 2, without sway.
    let r = al.reconfigured([false, true, true, true, true, true]).unwrap();
    let out = r.allocate(&Vector3::new(0.0, 0.0, 2.0));
    let w = r.wrench_of(&out.thrust);
    assert!((w[5] - 2.0).abs() < 1e-9 && w[1].abs() < 1e-9 && w[0].abs() < 1e-9, "{w:?}");
    assert!(out.thrust[4].abs() > 0.1 && (out.thrust[4] + out.thrust[5]).abs() < 1e-9, "{:?}", out.thrust);
}

#[test]
fn failure_numbers_are_one_based_and_checked() {
    for bad in [0, 7, 100] {
        let cfg = with_failures(RunConfig::case1(), vec![dead(bad, 1.0)]);
        match cfg.validate() {
            Err(Error::InvalidParameter { field, index: Some(0), .. }) => {
                assert_eq!(field, "scenario.thruster_failures.thruster");
            }
            other => panic!("thruster {bad}: {other:?}"),
        }
    }
    let text = "[[scenario.thruster_failures]]\nthruster = 6\ntime = 1.0\nmode = \"dead\"\n\n\
                [[scenario.thruster_failures]]\nthruster = 1\ntime = 2.0\nmode = \"stuck\"\nstuck_rpm = 500.0\n";
    let cfg = RunConfig::from_toml_str(text).unwrap();
    assert_eq!(cfg.scenario.thruster_failures.len(), 2);
    assert_eq!(cfg.scenario.thruster_failures[0].index(), 5);
    assert_eq!(RunConfig::from_toml_str(&cfg.to_toml_string()).unwrap(), cfg);
}

// ---------------------------------------------------------------- stiff motor dynamics

#[test]
fn any_positive_motor_time_constant_is_stable_at_the_default_step() {
    for tau in [0.1, 0.015, 0.001, 1e-6] {
        let mut p = VehicleParams::blucy_default();
        for t in &mut p.thrusters {
            t.time_constant = tau;
        }
        let r = run_with(&p, &RunConfig::case1());
        assert_eq!(r.status.kind, StatusKind::Completed, "T_m = {tau}: {:?}", r.status);
        assert!(r.metrics.peak_rpm <= 1800.0 + 1e-9, "T_m = {tau}: {}", r.metrics.peak_rpm);
        assert!(r.metrics.xte_rms_straight < 0.1, "T_m = {tau}: {}", r.metrics.xte_rms_straight);
    }
}

#[test]
fn the_motor_lag_is_solved_exactly_whatever_the_step() {
    let p = VehicleParams::blucy_default();
    let sim = Simulation::new(&PAPER_SURVEY, &p, &RunConfig::case1()).unwrap();
    let tm = p.thrusters[0].time_constant;
    for dt in [0.001, 0.05, 0.5, 5.0] {
        let mut x = SVector::<f64, 18>::zeros();
        x[2] = 5.0;
        let cmd = [1000.0, -600.0, 0.0, 0.0, 0.0, 0.0];
        let x1 = lag_step::step(&sim.world, 0.0, &x, &cmd, dt);
        let exact = 1000.0 * (1.0 - (-dt / tm).exp());
        assert!((x1[12] - exact).abs() < 1e-9 * 1000.0, "dt = {dt}: {} vs {exact}", x1[12]);
        assert!(x1[13] <= 0.0 && x1[13] >= -600.0);
    }
}

// ---------------------------------------------------------------- time limit

#[test]
fn the_time_limit_is_derived_from_the_mission() {
    let g = GuidanceConfig::default();
    let short = Path::new(&PAPER_SURVEY).unwrap();
    let limit = SimConfig::auto_duration(&short, &g);
    let nominal = short.total_length() / g.u_d;
    assert!(limit > 1.4 * nominal && limit < 1.5 * nominal + 200.0, "{limit} vs {nominal}");
    // A 2 km survey gets a limit long enough to fly it.
    let long: Vec<[f64; 3]> =
        (0..21).map(|k| [if k % 2 == 0 { 0.0 } else { 100.0 }, 10.0 * f64::from(k / 2), 5.0]).collect();
    let path = Path::new(&long).unwrap();
    assert!(path.total_length() > 1000.0);
    assert!(SimConfig::auto_duration(&path, &g) > 1.5 * path.total_length() / g.u_d);
    let mut cfg = RunConfig::case1();
    cfg.sim.duration = None;
    let r = simulate(&long, &VehicleParams::blucy_default(), &cfg, &mut |_| true).unwrap();
    assert_eq!(r.status.kind, StatusKind::Completed, "{:?}", r.status);
}

/// The number after `text` in `doc` (e.g. "1440" in "...; 1440 s for the paper's survey").
fn number_before(doc: &str, text: &str) -> f64 {
    let end = doc.find(text).unwrap_or_else(|| panic!("{text:?} not in the doc"));
    let head = &doc[..end];
    let start = head.rfind(|c: char| !c.is_ascii_digit() && c != '.').map_or(0, |i| i + 1);
    head[start..].parse().unwrap_or_else(|_| panic!("no number before {text:?}"))
}

#[test]
fn the_time_limits_in_the_docs_are_the_codes() {
    let doc = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/honest-runs.md"));
    let doc = doc.split_whitespace().collect::<Vec<_>>().join(" ");
    let g = GuidanceConfig::default();
    let paper = SimConfig::auto_duration(&Path::new(&PAPER_SURVEY).unwrap(), &g);
    assert_eq!(number_before(&doc, " s for the paper's survey"), paper);
    // 2 km of level legs: 20 lines of 100 m (the turns between them are not part of it).
    let level: Vec<[f64; 3]> = (0..=20).map(|k| [100.0 * f64::from(k), 0.0, 5.0]).collect();
    let level = Path::new(&level).unwrap();
    assert!((level.total_length() - 2000.0).abs() < 1e-9);
    assert_eq!(number_before(&doc, " s for a 2 km survey of level legs"), SimConfig::auto_duration(&level, &g));
}

#[test]
fn hitting_the_time_limit_says_how_far_it_got_and_what_to_change() {
    for limit in [60.0, 300.0] {
        let mut cfg = RunConfig::case1();
        cfg.sim.duration = Some(limit);
        let r = run(&cfg);
        assert_eq!(r.status.kind, StatusKind::TimeLimit);
        assert!(r.status.reason.contains("sim.duration"), "{}", r.status.reason);
        assert!(r.status.reason.contains('%'), "{}", r.status.reason);
    }
}

// ---------------------------------------------------------------- bounded resources

#[test]
fn a_run_whose_log_would_not_fit_is_refused_before_it_starts() {
    for duration in [5e7, 1e7] {
        let mut cfg = RunConfig::case1();
        cfg.sim.duration = Some(duration);
        let err = Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &cfg).unwrap_err();
        let msg = err.to_string();
        assert_eq!(err.field(), Some("sim.duration"), "{msg}");
        assert!(msg.contains("sim.decimation"), "{msg}");
        // The decimation it names is enough.
        let need: usize = msg.rsplit(">= ").next().unwrap().trim().parse().unwrap();
        cfg.sim.decimation = need;
        assert!(Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &cfg).is_ok(), "{msg}");
    }
}

#[test]
fn the_log_is_not_reserved_for_the_whole_time_limit() {
    // A time limit of 1e6 s (2e7 steps, 9 GB if reserved) with a mission that ends in minutes.
    let mut cfg = RunConfig::case1();
    cfg.sim.duration = Some(1e6);
    cfg.sim.max_log_mb = 1e5;
    let r = run(&cfg);
    assert_eq!(r.status.kind, StatusKind::Completed);
    let rows = r.log.n;
    assert!(r.log.t.capacity() < 4 * rows.max(1 << 14), "{} reserved for {rows} rows", r.log.t.capacity());
}
