//! Instruction counts of the tether, measured with callgrind through iai-callgrind
//! (`cargo bench -p blucy-core --bench tether_instructions`; needs valgrind and `iai-callgrind-runner` of
//! the same version as the `iai-callgrind` dev-dependency on PATH): `STEPS` steps of the default cable
//! alone, and `STEPS` closed-loop steps of Case 1 from the start of the survey with and without the tether.
//! The figure per step is the total divided by `STEPS`; the set-up is not counted.

// The harness's macros generate undocumented modules.
#![allow(missing_docs)]

use std::hint::black_box;

use blucy_core::config::{RunConfig, ScenarioConfig, PAPER_SURVEY};
use blucy_core::model::tether::{Tether, TetherParams};
use blucy_core::model::VehicleParams;
use blucy_core::sim::Simulation;
use blucy_core::tether_coupling::TetherConfig;
use iai_callgrind::{library_benchmark, library_benchmark_group, main};
use nalgebra::Vector3;

const STEPS: usize = 200;

fn cable() -> Tether {
    Tether::new(&TetherParams::default(), &Vector3::zeros(), &Vector3::new(60.0, 0.0, 5.0)).expect("valid cable")
}

fn simulation(tether: bool) -> Simulation {
    let mut cfg = RunConfig::case1();
    if tether {
        cfg.scenario = ScenarioConfig { tether: TetherConfig::default_cable(), ..cfg.scenario };
    }
    Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &cfg).expect("valid run")
}

// `STEPS` steps of the default cable at dt = 0.05 s (25 sub-steps each), towed at 0.5 m/s across a
// 0.2 m/s current.
#[library_benchmark]
#[bench::default_cable(setup = cable)]
fn cable_step(mut t: Tether) -> Tether {
    let (v, current) = (Vector3::new(0.0, 0.5, 0.0), Vector3::new(0.0, 0.2, 0.0));
    for k in 1..=STEPS {
        let bottom = Vector3::new(60.0, 0.0, 5.0) + v * (k as f64 * 0.05);
        black_box(t.step(0.05, &Vector3::zeros(), &Vector3::zeros(), &bottom, &v, &current));
    }
    t
}

// `STEPS` closed-loop steps (control update, RK4, and the cable when it is on).
#[library_benchmark]
#[bench::without_tether(args = (false), setup = simulation)]
#[bench::with_tether(args = (true), setup = simulation)]
fn closed_loop_step(mut sim: Simulation) -> Simulation {
    for _ in 0..STEPS {
        black_box(sim.control_update());
        sim.plant_step();
    }
    sim
}

library_benchmark_group!(name = tether; benchmarks = cable_step, closed_loop_step);
main!(library_benchmark_groups = tether);
