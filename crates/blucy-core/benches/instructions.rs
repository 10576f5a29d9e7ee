//! Instruction counts of the closed loop and its parts, measured with callgrind through iai-callgrind
//! (`cargo bench -p blucy-core --bench instructions`; needs valgrind and `iai-callgrind-runner` of the
//! same version as the `iai-callgrind` dev-dependency on PATH).
//!
//! Unlike the wall-clock benchmarks of `step.rs` these do not depend on the machine's load: a regression
//! shows as a different number. Each benchmark replays the same recorded 1024-step window of the Case 1
//! survey as `step.rs` (see `common`); the figure per step is the total divided by [`WINDOW`]. The
//! recording (the set-up) is not counted, and it is handed over boxed, so that moving it in and out of the
//! measured function costs a pointer, not a copy of the simulation (about 120 instructions per step of the
//! window otherwise).

// The harness's macros generate undocumented modules.
#![allow(missing_docs)]

mod common;

use std::hint::black_box;

use blucy_core::config::RunConfig;
use blucy_core::control::{AnyController, Controller};
use blucy_core::lag_step;
use blucy_core::model::VehicleParams;
use blucy_core::sim::simulate;
use iai_callgrind::{library_benchmark, library_benchmark_group, main};

use common::{record_boxed, Recording, SURVEY, WINDOW};

// The whole closed loop, `WINDOW` control periods: guidance, NAISMC, allocation with inflow, thrusters
// and RK4 (four closed-loop plant derivatives).
#[library_benchmark]
#[bench::window_1024(setup = record_boxed)]
fn closed_loop_step(mut rec: Box<Recording>) -> Box<Recording> {
    for _ in 0..WINDOW {
        black_box(rec.sim.control_update());
        rec.sim.plant_step();
    }
    rec
}

// `WINDOW` NAISMC updates (basis, control law, estimator, learning laws).
#[library_benchmark]
#[bench::window_1024(setup = record_boxed)]
fn naismc_update(mut rec: Box<Recording>) -> Box<Recording> {
    let AnyController::Naismc(ctrl) = &mut rec.controller else { return rec };
    for s in &rec.samples {
        black_box(ctrl.update(black_box(&s.input)));
    }
    rec
}

// `WINDOW` allocations of `[X, Z, N]` to rpm at the thrusters' inflow.
#[library_benchmark]
#[bench::window_1024(setup = record_boxed)]
fn allocate(rec: Box<Recording>) -> Box<Recording> {
    for s in &rec.samples {
        black_box(rec.allocator.allocate_with_inflow(black_box(&s.tau), black_box(&s.nu)));
    }
    rec
}

// `WINDOW` evaluations of the rigid body's derivative with thrusters (6-DOF plant, thruster wrench,
// free surface), what each RK4 stage of the plant step evaluates.
#[library_benchmark]
#[bench::window_1024(setup = record_boxed)]
fn plant_derivative(rec: Box<Recording>) -> Box<Recording> {
    for s in &rec.samples {
        black_box(rec.world.body_derivative(black_box(s.t), black_box(&s.body), black_box(&s.rpm)));
    }
    rec
}

// `WINDOW` plant steps (`lag_step::step`: RK4 on the rigid body, the motor lag in closed form).
#[library_benchmark]
#[bench::window_1024(setup = record_boxed)]
fn plant_rk4_step(rec: Box<Recording>) -> Box<Recording> {
    for s in &rec.samples {
        black_box(lag_step::step(&rec.world, black_box(s.t), black_box(&s.x), black_box(&s.rpm_cmd), rec.dt));
    }
    rec
}

// `WINDOW` guidance updates.
#[library_benchmark]
#[bench::window_1024(setup = record_boxed)]
fn guidance_update(mut rec: Box<Recording>) -> Box<Recording> {
    for s in &rec.samples {
        black_box(rec.guidance.update(black_box(s.t), rec.dt, black_box(&s.eta), black_box(&s.nu)));
    }
    rec
}

// Case 1 end to end (`sim::simulate`: set-up, every step with its log row, the metrics).
#[library_benchmark]
fn mission_case1() -> usize {
    let vehicle = VehicleParams::blucy_default();
    let config = RunConfig::case1();
    let r = simulate(black_box(&SURVEY), &vehicle, &config, &mut |_| true);
    black_box(r.map_or(0, |r| r.status.step))
}

library_benchmark_group!(
    name = per_step;
    benchmarks = closed_loop_step, naismc_update, allocate, plant_derivative, plant_rk4_step, guidance_update,
        mission_case1
);

main!(library_benchmark_groups = per_step);
