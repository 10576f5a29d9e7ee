//! The control path allocates nothing on the heap.
//!
//! A counting global allocator (`stats_alloc::StatsAlloc` wrapping `std::alloc::System`: atomic counters
//! of `alloc`, `alloc_zeroed`, `realloc` and `dealloc` calls) is installed as the global allocator.
//! Guidance, controller and allocator are built first (construction may allocate: it is fallible and
//! happens once); then a whole mission's worth of control periods runs — guidance update, controller
//! update, allocation with inflow and one RK4 step of the truth plant — driving the vehicle along the
//! paper's survey (docs/scenarios.md), and the number of allocations and reallocations meanwhile must be zero.
//!
//! The counters are process-wide, so this test binary has **no test harness** (`harness = false` in
//! `Cargo.toml`): `main` runs on the only thread of the process, and nothing else can allocate while a
//! region is counted (libtest's own threads, its output capture and its result channel did, which made
//! the earlier `#[test]` version fail at random). Each flight is flown once uncounted first (warm-up),
//! so that a one-time lazy initialisation in `std` is not mistaken for a per-step allocation; the
//! counted flight then starts from freshly built values, exactly as a vehicle does.
//!
//! Covered: the four controllers through the `Autopilot` (the onboard path), and the simulator's
//! per-step calls in non-default configurations as well — Case 2, a dead and a stuck thruster, the
//! paper's target-mode guidance, ILOS + ALOS + time-varying look-ahead, and the paper's exact
//! adaptation laws, the tether on a moving support vessel — so that an allocation in a rarely taken branch
//! fails too. The onboard sensors and the
//! navigation filter are counted in a loop of their own: every sensor sampled, every reading fused (the
//! USBL fixes through their clones), with dropouts and a frozen DVL.
//!
//! The counting allocator comes from `stats_alloc` instead of a `GlobalAlloc` impl in this file, because
//! the workspace lints forbid `unsafe_code` in every target of the package, tests included.

use std::alloc::System;
use std::process::ExitCode;

use blucy_core::actuators::allocation::Allocator;
use blucy_core::actuators::thruster::ThrusterSet;
use blucy_core::autopilot::Autopilot;
use blucy_core::config::{FailureMode, RunConfig, ThrusterFailure, PAPER_SURVEY as SURVEY};
use blucy_core::control::{AnyController, ControllerConfig, ControllerKind, NaismcConfig};
use blucy_core::guidance::drift::Drift;
use blucy_core::guidance::los::{GuidanceConfig, GuidanceMode, LosGuidance, Turns};
use blucy_core::guidance::path::Path;
use blucy_core::integrate::rk4_step;
use blucy_core::model::design::DesignModel;
use blucy_core::model::plant::Plant;
use blucy_core::model::surface::FreeSurface;
use blucy_core::model::uncertainty::Disturbance;
use blucy_core::model::VehicleParams;
use blucy_core::navigation::{NavConfig, NavFilter};
use blucy_core::sensors::{SensorSuite, Sensors, Truth};
use blucy_core::sim::{ClosedLoopPlant, Simulation, STATE_DIM};
use nalgebra::{SVector, Vector3, Vector6};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Runs `f` and returns how many allocations and reallocations were made meanwhile.
fn allocations_during<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let region = Region::new(GLOBAL);
    let r = f();
    let change = region.change();
    (change.allocations + change.reallocations, r)
}

/// A whole mission's worth of control periods at 0.05 s (1000 s; the survey takes about half of it).
const STEPS: usize = 20_000;
const DT: f64 = 0.05;

/// What the loop reports, to check that it really flew the mission.
struct Flight {
    finished: bool,
    last_segment: usize,
    finite: bool,
    max_abs_rpm: f64,
}

/// The onboard loop on the survey, its waypoints borrowed.
type Onboard = Autopilot<&'static [[f64; 3]]>;

/// Builds the onboard loop and its truth plant (may allocate).
fn build(kind: ControllerKind) -> (Onboard, ClosedLoopPlant, SVector<f64, STATE_DIM>) {
    let vehicle = VehicleParams::blucy_default();
    let path = Path::new(&SURVEY[..]).expect("the survey is a valid path");
    let psi0 = path.segment(0).map_or(0.0, |s| s.psi_p);
    let guidance = LosGuidance::new(GuidanceConfig::default(), path).expect("default guidance is valid");
    let config = ControllerConfig { kind, ..ControllerConfig::default() };
    let controller = AnyController::new(&config, DesignModel::from_params(&vehicle)).expect("default gains are valid");
    let allocator = Allocator::new(&vehicle).expect("default vehicle is valid");
    let autopilot = Autopilot::new(guidance, controller, allocator);
    // The truth: the Case 2 disturbance and a weak current exercise every term of the plant.
    let world = ClosedLoopPlant {
        plant: Plant::new(&vehicle).expect("default vehicle is valid"),
        thrusters: ThrusterSet::new(&vehicle),
        disturbance: Disturbance::case2(),
        current: Vector3::new(0.05, -0.03, 0.0),
        accelerating_water: None,
        surface_elevation: 0.0,
        failures: Vec::new(),
        surface: FreeSurface::new(&vehicle),
        tether_tau: nalgebra::Vector6::zeros(),
    };
    let mut x = SVector::<f64, STATE_DIM>::zeros();
    if let Some(e) = x.get_mut(5) {
        *e = psi0;
    }
    (autopilot, world, x)
}

/// Flies `STEPS` control periods of the onboard loop (nothing here may allocate).
fn fly_loop(autopilot: &mut Onboard, world: &ClosedLoopPlant, mut x: SVector<f64, STATE_DIM>) -> Flight {
    let mut flight = Flight { finished: false, last_segment: 0, finite: true, max_abs_rpm: 0.0 };
    for k in 0..STEPS {
        let t = k as f64 * DT;
        let eta: Vector6<f64> = x.fixed_rows::<6>(0).into_owned();
        let nu: Vector6<f64> = x.fixed_rows::<6>(6).into_owned();
        let out = autopilot.update(t, DT, &eta, &nu);
        let (g, a) = (out.guidance, out.allocation);
        x = rk4_step(world, t, &x, &a.rpm, DT);
        flight.finished |= g.finished;
        flight.last_segment = g.segment;
        flight.finite &= x.iter().all(|v| v.is_finite());
        flight.max_abs_rpm = a.rpm.iter().fold(flight.max_abs_rpm, |m, r| m.max(r.abs()));
    }
    flight
}

/// Warm-up flight, then a counted flight from freshly built values.
fn fly(kind: ControllerKind) -> (usize, Flight) {
    let (mut autopilot, world, x) = build(kind);
    let _ = fly_loop(&mut autopilot, &world, x);
    let (mut autopilot, world, x) = build(kind);
    allocations_during(move || fly_loop(&mut autopilot, &world, x))
}

/// The simulator's own per-step calls (what `Simulation::run` does between log rows).
fn sim_loop(sim: &mut Simulation) -> bool {
    for _ in 0..STEPS / 4 {
        sim.control_update();
        sim.plant_step();
    }
    sim.x.iter().all(|v| v.is_finite())
}

/// Warm-up, then counted simulation steps with `config`.
fn simulation_steps(config: &RunConfig) -> (usize, bool) {
    let vehicle = VehicleParams::blucy_default();
    let mut warm = Simulation::new(&SURVEY, &vehicle, config).expect("the configuration is valid");
    let _ = sim_loop(&mut warm);
    let mut sim = Simulation::new(&SURVEY, &vehicle, config).expect("the configuration is valid");
    allocations_during(move || sim_loop(&mut sim))
}

/// The sensors and the navigation filter on the true states of the closed loop (nothing in the sensor and
/// filter calls may allocate; the simulation steps that make the truth are counted as well, they do not
/// allocate either). Returns the number of USBL fixes fused and whether the estimate stayed finite.
fn navigation_loop(sim: &mut Simulation, sensors: &mut Sensors, filter: &mut NavFilter) -> (u32, bool) {
    let dt = sim.config.sim.dt;
    let mut finite = true;
    for _ in 0..STEPS / 4 {
        sim.control_update();
        let v_ned = |s: &Simulation| {
            let e = s.eta();
            blucy_core::model::kinematics::rotation(e.w, e.a, e.b) * s.nu().fixed_rows::<3>(0)
        };
        let v0 = v_ned(sim);
        sim.plant_step();
        let truth = Truth {
            t: sim.t,
            dt,
            eta: sim.eta(),
            nu: sim.nu(),
            accel_ned: (v_ned(sim) - v0) / dt,
            seabed_depth: 30.0,
            gravity: 9.81,
        };
        let readings = sensors.sample(&truth);
        let out = filter.update(&readings);
        finite &= out.eta.iter().chain(out.nu.iter()).all(|v| v.is_finite());
    }
    (filter.status().usbl.accepted, finite)
}

/// Warm-up, then counted steps of the sensors and the filter.
fn navigation_steps() -> (usize, (u32, bool)) {
    let vehicle = VehicleParams::blucy_default();
    let config = RunConfig::case2();
    let mut suite = SensorSuite::typical();
    suite.dvl.dropout_probability = 0.3;
    suite.dvl.freeze_at = Some(400.0);
    let build = || {
        let sim = Simulation::new(&SURVEY, &vehicle, &config).expect("the configuration is valid");
        let sensors = Sensors::new(&suite, 3, 0.0).expect("the suite is valid");
        let filter = NavFilter::new(&suite, &NavConfig::default(), 0.0, &sim.eta(), &sim.nu(), 9.81)
            .expect("the filter is valid");
        (sim, sensors, filter)
    };
    let (mut sim, mut sensors, mut filter) = build();
    let _ = navigation_loop(&mut sim, &mut sensors, &mut filter);
    let (mut sim, mut sensors, mut filter) = build();
    allocations_during(move || navigation_loop(&mut sim, &mut sensors, &mut filter))
}

/// The non-default configurations the simulator's per-step path is counted in.
fn configurations() -> Vec<(&'static str, RunConfig)> {
    let failure = |mode, stuck_rpm| {
        let mut c = RunConfig::case2();
        c.scenario.thruster_failures = vec![ThrusterFailure { thruster: 1, time: 60.0, mode, stuck_rpm }];
        c
    };
    let mut target = RunConfig::case2();
    target.guidance.mode = GuidanceMode::Target;
    target.guidance.turns = Turns::Switch; // the target mode switches at the waypoints
    let drift = |law| {
        let mut c = RunConfig::case2();
        c.guidance.drift = law;
        c.guidance.lookahead_min = 1.5;
        c.scenario.current = [0.05, 0.08, 0.0].into();
        c
    };
    let mut exact = RunConfig::case2();
    exact.controller.naismc = NaismcConfig::paper_exact();
    let mut navigated = RunConfig::case2();
    navigated.scenario.sensors = blucy_core::sensors::SensorsConfig::typical();
    navigated.scenario.sensors.latency = 0.1;
    // The default tether from a support vessel moving across the survey, in a current.
    let mut tethered = RunConfig::case2();
    tethered.scenario.tether = blucy_core::tether_coupling::TetherConfig::default_cable();
    tethered.scenario.tether.attachment = blucy_core::tether_coupling::AttachmentKind::Vessel;
    tethered.scenario.tether.vessel_velocity = [0.0, 0.07, 0.0];
    tethered.scenario.current = [0.05, 0.15, 0.0].into();
    vec![
        ("case 2", RunConfig::case2()),
        ("dead thruster", failure(FailureMode::Dead, 0.0)),
        ("stuck thruster", failure(FailureMode::Stuck, 800.0)),
        ("target-mode guidance", target),
        ("ILOS + varying look-ahead, current", drift(Drift::Ilos)),
        ("ALOS + varying look-ahead, current", drift(Drift::Alos)),
        ("current estimate + varying look-ahead, current", drift(Drift::Current)),
        ("paper-exact adaptation", exact),
        ("typical sensors and the navigation filter", navigated),
        ("the tether on a moving vessel, current", tethered),
    ]
}

fn main() -> ExitCode {
    let mut failures: Vec<String> = Vec::new();
    let mut check = |ok: bool, what: String| {
        println!("{} {what}", if ok { "ok  " } else { "FAIL" });
        if !ok {
            failures.push(what);
        }
    };

    // The counter counts: without this the test could pass with an allocator that never counts.
    let (n, v) = allocations_during(|| std::hint::black_box(vec![1.0f64; 16]));
    check(n >= 1, format!("a Vec allocation is counted ({n})"));
    drop(v);
    let (n, ()) = allocations_during(|| ());
    check(n == 0, format!("an empty region counts nothing ({n})"));

    for kind in [ControllerKind::Naismc, ControllerKind::Fel, ControllerKind::Ismc, ControllerKind::Pid] {
        let (n, flight) = fly(kind);
        check(n == 0, format!("{kind:?}: {n} heap allocations in {STEPS} control periods"));
        // The loop really flew the survey: it reached the last segment and stayed finite.
        check(flight.finite, format!("{kind:?}: the state stayed finite"));
        check(flight.max_abs_rpm > 0.0, format!("{kind:?}: the thrusters were commanded"));
        check(
            flight.last_segment == SURVEY.len() - 2 && flight.finished,
            format!("{kind:?}: completed the survey (last segment {})", flight.last_segment),
        );
    }

    for (name, config) in configurations() {
        let (n, finite) = simulation_steps(&config);
        check(n == 0, format!("simulator, {name}: {n} heap allocations in {} steps", STEPS / 4));
        check(finite, format!("simulator, {name}: the state stayed finite"));
    }

    let (n, (fixes, finite)) = navigation_steps();
    check(n == 0, format!("sensors and navigation filter: {n} heap allocations in {} steps", STEPS / 4));
    check(fixes > 100, format!("sensors and navigation filter: {fixes} USBL fixes fused"));
    check(finite, "sensors and navigation filter: the estimate stayed finite".to_string());

    if failures.is_empty() {
        println!("\nno_alloc: all checks passed");
        ExitCode::SUCCESS
    } else {
        eprintln!("\nno_alloc: {} check(s) failed:\n  {}", failures.len(), failures.join("\n  "));
        ExitCode::FAILURE
    }
}
