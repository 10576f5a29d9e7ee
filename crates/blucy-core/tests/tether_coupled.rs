//! The tether coupled into the closed loop (docs/tether.md, "Coupled into the simulation"): its wrench
//! reaches the plant as an external force, the controller's network-plus-observer estimate follows it,
//! a coupled run is deterministic, and bad `[scenario.tether]` input is refused naming its field.

use blucy_core::config::{RunConfig, PAPER_SURVEY};
use blucy_core::model::VehicleParams;
use blucy_core::sim::{simulate, SimResult, StatusKind};
use blucy_core::tether_coupling::{AttachmentKind, TetherConfig};

fn run(config: &RunConfig) -> SimResult {
    simulate(&PAPER_SURVEY, &VehicleParams::blucy_default(), config, &mut |_| true).expect("valid run")
}

fn tethered(mut config: RunConfig) -> RunConfig {
    config.scenario.tether = TetherConfig::default_cable();
    config
}

/// Column `name`, component `j` of width `w`, from row `from` on.
fn series(res: &SimResult, name: &str, w: usize, j: usize, from: usize) -> Vec<f64> {
    let col = res.log.column(name).expect("logged column");
    col.chunks(w).skip(from).map(|r| r[j]).collect()
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let ma = a.iter().sum::<f64>() / n as f64;
    let mb = b.iter().sum::<f64>() / n as f64;
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn the_tether_wrench_is_the_plants_external_force() {
    let res = run(&tethered(RunConfig::case1()));
    assert_eq!(res.status.kind, StatusKind::Completed, "{}", res.status.reason);
    let log = &res.log;
    // Case 1 has no other disturbance: everything external is the tether's.
    assert_eq!(log.tau_dist, log.tether_tau);
    assert_eq!(log.d_true, log.d_tether);
    // The cable pulls: its weight in water alone, half the paid-out length hanging from the vehicle's end
    // at most, bounds the vertical pull from below on average (drag adds to it).
    let params = &TetherConfig::default_cable().cable;
    let fz: Vec<f64> = series(&res, "tether_force", 3, 2, 0);
    let mean_fz = fz.iter().sum::<f64>() / fz.len() as f64;
    assert!(mean_fz > 0.0 && mean_fz < params.weight_in_water * params.length, "mean down pull {mean_fz} N");
    let fmax = log.tether_force.chunks(3).map(|f| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()).fold(0.0, f64::max);
    assert!(fmax > 1.0 && fmax < 100.0, "largest pull {fmax} N");
    // Snapshots of the shape: the first at the start, the last at the end, the surface end at the anchor.
    let first = res.tether_shapes.first().expect("snapshots");
    let last = res.tether_shapes.last().expect("snapshots");
    assert_eq!(first.t, 0.0);
    assert!((last.t - res.status.time).abs() < 1e-9);
    assert_eq!(first.nodes.len(), params.segments + 1);
    assert_eq!(first.nodes[0], [0.0, 0.0, 0.0]);
    // Without a tether nothing of it is logged: its columns are zeros, not stored.
    let free = run(&RunConfig::case1());
    assert!(free.log.zeros.tether_tau && free.log.tether_tau.is_empty() && free.tether_shapes.is_empty());
    let tau = free.log.column("tether_tau").expect("logged column");
    assert!(tau.len() == 6 * free.log.n && tau.iter().all(|&x| x.to_bits() == 0));
}

#[test]
fn the_estimate_follows_the_tether_force() {
    // NAISMC on the survey (Case 1: no other disturbance), after its first 60 s (the dive and the
    // network's first learning). The network-plus-observer estimate is the lumped uncertainty of the
    // design model (docs/model.md): with the tether it is the tether's wrench plus the design model's own
    // error, so it cannot match the tether exactly. Measured (docs/tether.md): correlations 0.92 (u),
    // 0.69 (w), 0.91 (r) with the tether, and 0.00, 0.14, -0.03 between the same tether series and the
    // estimate of the same survey flown without a tether (the path alone does not correlate them). The
    // thresholds 0.7 in u and r and 0.5 in w sit below the first and well above the second: a controller
    // whose estimate ignored the tether, or a tether force that did not reach the plant, fails. In w the
    // design model's heave error (a steady -0.02 m/s²) is ten times the tether's share, hence the lower
    // threshold.
    let from = 1200; // 60 s at 0.05 s
    let with = run(&tethered(RunConfig::case1()));
    let without = run(&RunConfig::case1());
    for (j, (channel, threshold)) in [("u", 0.7), ("w", 0.5), ("r", 0.7)].into_iter().enumerate() {
        let d = series(&with, "d_tether", 3, j, from);
        let c_with = correlation(&d, &series(&with, "estimate", 3, j, from));
        let c_without = correlation(&d, &series(&without, "estimate", 3, j, from));
        println!("{channel}: correlation with the tether {c_with:.3}, estimate without a tether {c_without:.3}");
        assert!(c_with > threshold, "{channel}: correlation {c_with:.3} <= {threshold}");
        assert!(c_without < 0.3, "{channel}: the untethered estimate correlates {c_without:.3}");
    }
}

#[test]
fn a_coupled_run_is_deterministic() {
    let mut config = tethered(RunConfig::case2());
    config.scenario.tether.attachment = AttachmentKind::Vessel;
    config.scenario.tether.vessel_velocity = [0.0, 0.07, 0.0];
    config.scenario.current = [0.1, 0.15, 0.0].into();
    config.sim.duration = Some(200.0);
    let a = run(&config);
    let b = run(&config);
    assert_eq!(a.log, b.log);
    assert_eq!(a.tether_shapes, b.tether_shapes);
    // The vessel carried the surface end along.
    let last = a.tether_shapes.last().expect("snapshots");
    assert!((last.nodes[0][1] - 0.07 * last.t).abs() < 1e-9, "{:?}", last.nodes[0]);
}

fn error_of(toml: &str) -> String {
    RunConfig::from_toml_str(toml).map(|_| ()).expect_err(toml).to_string()
}

#[test]
fn bad_tether_input_is_refused_naming_the_field() {
    for (toml, field) in [
        (
            "[scenario.tether]\nenabled = true\n[scenario.tether.cable]\nsegments = 1\n",
            "scenario.tether.cable.segments",
        ),
        ("[scenario.tether.cable]\nlength = -3.0\n", "scenario.tether.cable.length"),
        ("[scenario.tether.cable]\naxial_damping_ratio = 1.5\n", "scenario.tether.cable.axial_damping_ratio"),
        ("[scenario.tether]\nvessel_velocity = [0.0, 0.1, 0.0]\n", "scenario.tether.vessel_velocity"),
        (
            "[scenario.tether]\nattachment = \"vessel\"\nvessel_velocity = [9.0, 0.0, 0.0]\n",
            "scenario.tether.vessel_velocity",
        ),
        ("[scenario.tether]\nvehicle_point = [0.0, 40.0, 0.0]\n", "scenario.tether.vehicle_point"),
        ("[scenario.tether]\nsnapshot_interval = 0.0\n", "scenario.tether.snapshot_interval"),
        ("[scenario.tether]\nanchor = [0.0, 0.0, 0.0, 1.0]\n", "scenario.tether.anchor"),
        (
            "[scenario.tether]\nenabled = true\n[scenario.tether.cable]\naxial_stiffness = 1e12\nsegments = 64\n",
            "scenario.tether.cable.axial_stiffness",
        ),
    ] {
        let e = error_of(toml);
        assert!(e.contains(field), "{toml:?}: {e}");
    }
    // Misspelt keys and unknown attachments are refused by the parser, with their line.
    for (toml, word) in [
        ("[scenario.tether]\nenabled = true\nlenght = 3.0\n", "lenght"),
        ("[scenario.tether]\nattachment = \"boat\"\n", "boat"),
        ("[scenario.tether.cable]\nsegmnts = 3\n", "segmnts"),
    ] {
        let e = error_of(toml);
        assert!(e.contains(word) && e.contains("line"), "{toml:?}: {e}");
    }
}

#[test]
fn a_survey_beyond_the_cables_reach_is_refused() {
    let mut config = tethered(RunConfig::case1());
    config.scenario.tether.cable.length = 60.0; // the survey's far corner is 100 m from the launch point
    let err = simulate(&PAPER_SURVEY, &VehicleParams::blucy_default(), &config, &mut |_| true)
        .map(|_| ())
        .expect_err("out of reach");
    let text = err.to_string();
    assert!(text.contains("waypoints[2]") && text.contains("scenario.tether.cable.length"), "{text}");
    // Carried by a vessel, the same cable is accepted (the vessel can follow the vehicle).
    config.scenario.tether.attachment = AttachmentKind::Vessel;
    config.sim.duration = Some(5.0);
    assert!(simulate(&PAPER_SURVEY, &VehicleParams::blucy_default(), &config, &mut |_| true).is_ok());
}

#[test]
fn a_drifting_vehicle_is_held_by_a_taut_cable_stably_at_the_plant_step() {
    // Thrusters off in a 0.3 m/s current flowing east: the vehicle drifts downstream until the 30 m cable
    // is taut and then hangs on it. The coupling is explicit (the cable's pull held over each 0.05 s
    // step), so this is where it would go unstable: the last segment's stiffness EA / l0 acts on the
    // vehicle at once. It must settle, with the cable's pull balancing the drag of the current, for the
    // default 20 segments and for the stiffest discretisation, 64.
    for segments in [20, 64] {
        let mut config = tethered(RunConfig::case1());
        config.scenario.tether.cable.length = 30.0;
        config.scenario.tether.cable.segments = segments;
        config.scenario.current = [0.0, 0.3, 0.0].into();
        let wps = [[0.0, 0.0, 5.0], [20.0, 0.0, 5.0]];
        let mut sim = blucy_core::sim::Simulation::new(&wps, &VehicleParams::blucy_default(), &config).expect("valid");
        let mut east_max: f64 = 0.0;
        for _ in 0..(400.0 / config.sim.dt) as usize {
            sim.plant_step_with(&[0.0; 6]);
            east_max = east_max.max(sim.eta().y);
            assert!(sim.x.iter().all(|v| v.is_finite()), "{segments} segments: the state became non-finite");
        }
        let tether = sim.tether.as_ref().expect("tethered");
        let top = tether.anchor(sim.t);
        let bottom = *tether.cable().nodes().last().expect("nodes");
        let dist = (bottom - top).norm();
        let speed = sim.nu().fixed_rows::<3>(0).norm();
        let pull = tether.force();
        println!("{segments} segments: {dist:.3} m from the anchor, speed {speed:.2e} m/s, pull {pull:?} N");
        // Taut: as far as the cable reaches (stretched by at most 0.1 %), never beyond.
        assert!(dist > 29.0 && dist < 30.0 * 1.001, "{segments}: {dist} m");
        assert!(east_max < 30.0 * 1.001 + 1.0, "{segments}: overshot to {east_max} m east");
        // At rest on the cable, which pulls upstream (west) against the current's drag.
        assert!(speed < 1e-3, "{segments}: still moving at {speed} m/s");
        assert!(pull.y < -1.0, "{segments}: pull {pull:?}");
    }
}
