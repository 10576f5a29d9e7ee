//! Cost of the sea per plant step: stepping the Gauss–Markov current and evaluating the waves at the
//! vehicle (`Sea::advance`), the fluid-inertia force, and a whole closed-loop step (`Simulation`: control
//! update, sea, RK4) in Case 1, in Case 3 and in Case 1 on the default tether (docs/tether.md).
//!
//! Run with `cargo bench -p blucy-core --bench sea` (add `-- --warm-up-time 1 --measurement-time 3` for a
//! short run).

use std::hint::black_box;

use blucy_core::config::{RunConfig, PAPER_SURVEY};
use blucy_core::environment::{FluidInertia, Sea, WavesConfig};
use blucy_core::model::kinematics::EulerTrig;
use blucy_core::model::plant::Plant;
use blucy_core::model::VehicleParams;
use blucy_core::sim::Simulation;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;

fn sea(c: &mut Criterion) {
    let mut group = c.benchmark_group("sea");
    let s3 = RunConfig::case3().scenario;
    let position = Vector3::new(50.0, 20.0, 5.0);
    for (name, waves) in [
        ("advance_case3", s3.waves.clone()),
        ("advance_case3_64_components", WavesConfig { components: 64, ..s3.waves.clone() }),
        ("advance_current_only", WavesConfig::default()),
    ] {
        let mut sea = Sea::new(&s3.current, &waves, s3.water_depth, 9.81, 0.05, 1).expect("valid sea");
        let mut t = 0.0;
        group.bench_function(name, |b| {
            b.iter(|| {
                t += 0.05;
                sea.advance(black_box(t), 0.05, black_box(&position))
            });
        });
    }
    let plant = Plant::new(&VehicleParams::blucy_default()).expect("default vehicle is valid");
    let inertia = FluidInertia::new(&plant);
    let trig = EulerTrig::new(0.02, -0.05, 1.0);
    group.bench_function("fluid_inertia_force", |b| {
        b.iter(|| inertia.force(black_box(&trig), black_box(&Vector3::new(0.1, -0.05, 0.08))));
    });
    group.finish();

    let mut group = c.benchmark_group("closed_loop_step");
    let mut tethered = RunConfig::case1();
    tethered.scenario.tether = blucy_core::tether_coupling::TetherConfig::default_cable();
    for (name, cfg) in [("case1", RunConfig::case1()), ("case3", RunConfig::case3()), ("case1_tether", tethered)] {
        let start = Simulation::new(&PAPER_SURVEY, &VehicleParams::blucy_default(), &cfg).expect("valid run");
        let mut sim = start.clone();
        group.bench_function(name, |b| {
            b.iter(|| {
                if sim.step >= 10_000 {
                    sim = start.clone();
                }
                sim.control_update();
                sim.plant_step();
            });
        });
    }
    group.finish();
}

criterion_group!(benches, sea);
criterion_main!(benches);
