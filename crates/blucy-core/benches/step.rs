//! Per-step benchmarks of the closed loop: plant derivative, one RK4 step, one guidance update,
//! one NAISMC update, one allocation and the full closed-loop step.
//!
//! Every benchmark replays the same recorded 1024-step window of the Case 1 survey (see `common`), so that
//! the inputs are realistic (straight legs, a corner, learning under way) and deterministic. Stateful
//! components (guidance, controller, simulation) advance through the window and are restored from their
//! snapshot at its end, which costs one copy per 1024 steps.
//!
//! Run with `cargo bench -p blucy-core --bench step` (add `-- --warm-up-time 1 --measurement-time 3` for a
//! short run). Floors on the 2-core CI machine: NAISMC update <= 0.5 µs, closed-loop step <= 2 µs.

mod common;

use std::hint::black_box;

use blucy_core::control::{AnyController, Controller};
use blucy_core::lag_step;
use blucy_core::model::plant::Plant;
use blucy_core::model::VehicleParams;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{SVector, Vector3, Vector6};

use common::{record, Recording, WINDOW};

fn plant(c: &mut Criterion, rec: &Recording) {
    let mut group = c.benchmark_group("plant");
    // The rigid body with its thrusters: 6-DOF plant + hydrodynamics + the six thrusters' wrench at the
    // stage's shaft speeds, i.e. one evaluation of what RK4 integrates (the motor lag is exact).
    let mut k = 0usize;
    group.bench_function("derivative", |b| {
        b.iter(|| {
            let s = &rec.samples[k % WINDOW];
            k = k.wrapping_add(1);
            rec.world.body_derivative(black_box(s.t), black_box(&s.body), black_box(&s.rpm))
        });
    });
    // The bare 6-DOF Fossen plant derivative with the recorded thrust wrench.
    let bare = Plant::new(&VehicleParams::blucy_default()).expect("default vehicle is valid");
    let inputs: Vec<(SVector<f64, 12>, Vector6<f64>)> = rec
        .samples
        .iter()
        .map(|s| (s.x.fixed_rows::<12>(0).into_owned(), rec.world.thruster_wrench(&s.x).tau))
        .collect();
    let current = Vector3::zeros();
    let mut k = 0usize;
    group.bench_function("derivative_6dof", |b| {
        b.iter(|| {
            let (x, tau) = &inputs[k % WINDOW];
            k = k.wrapping_add(1);
            bare.state_derivative(black_box(x), black_box(tau), black_box(&current))
        });
    });
    let mut k = 0usize;
    group.bench_function("rk4_step", |b| {
        b.iter(|| {
            let s = &rec.samples[k % WINDOW];
            k = k.wrapping_add(1);
            lag_step::step(&rec.world, black_box(s.t), black_box(&s.x), black_box(&s.rpm_cmd), black_box(rec.dt))
        });
    });
    group.finish();
}

fn guidance(c: &mut Criterion, rec: &Recording) {
    let mut group = c.benchmark_group("guidance");
    let mut g = rec.guidance.clone();
    let mut k = 0usize;
    group.bench_function("update", |b| {
        b.iter(|| {
            if k == WINDOW {
                g.clone_from(&rec.guidance);
                k = 0;
            }
            let s = &rec.samples[k];
            k += 1;
            g.update(black_box(s.t), black_box(rec.dt), black_box(&s.eta), black_box(&s.nu))
        });
    });
    group.finish();
}

fn control(c: &mut Criterion, rec: &Recording) {
    let mut group = c.benchmark_group("control");
    let AnyController::Naismc(start) = &rec.controller else {
        panic!("Case 1 runs the NAISMC");
    };
    // One NAISMC update: RBF basis (eq 26), sliding surface and control law (eqs 24-29), state estimator
    // (eq 30) and the composite learning laws (eqs 33-34).
    let mut ctrl = start.clone();
    let mut k = 0usize;
    group.bench_function("naismc_update", |b| {
        b.iter(|| {
            if k == WINDOW {
                ctrl.clone_from(start);
                k = 0;
            }
            let input = &rec.samples[k].input;
            k += 1;
            ctrl.update(black_box(input))
        });
    });
    group.finish();
}

fn allocation(c: &mut Criterion, rec: &Recording) {
    let mut group = c.benchmark_group("allocation");
    let mut k = 0usize;
    group.bench_function("allocate", |b| {
        b.iter(|| {
            let s = &rec.samples[k % WINDOW];
            k = k.wrapping_add(1);
            rec.allocator.allocate_with_inflow(black_box(&s.tau), black_box(&s.nu))
        });
    });
    group.finish();
}

fn closed_loop(c: &mut Criterion, rec: &Recording) {
    let mut group = c.benchmark_group("closed_loop");
    // Guidance + controller + allocation + thruster model + RK4 (four closed-loop plant derivatives).
    let mut sim = rec.sim.clone();
    let mut k = 0usize;
    group.bench_function("step", |b| {
        b.iter(|| {
            if k == WINDOW {
                sim.clone_from(&rec.sim);
                k = 0;
            }
            k += 1;
            let g = sim.control_update();
            sim.plant_step();
            black_box(g)
        });
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    let rec = record();
    plant(c, &rec);
    guidance(c, &rec);
    control(c, &rec);
    allocation(c, &rec);
    closed_loop(c, &rec);
}

criterion_group!(step, benches);
criterion_main!(step);
