//! `blucy._core.time_components`: the closed loop's parts timed in Rust on the recorded Case 1 window
//! (`blucy_core::replay`), what `cargo bench -p blucy-core --bench step` measures, from an installed wheel.

use std::hint::black_box;
use std::time::Instant;

use blucy_core::control::Controller;
use blucy_core::lag_step;
use blucy_core::replay::{record, Recording, WARMUP_STEPS};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{parameter_error, CoreResultExt};

/// Nanoseconds per call of `pass` over the window, the best of `repeat` passes (each pass on state
/// restored from the window's start by `reset`, which is not timed).
fn best_ns<S>(repeat: usize, calls: usize, mut reset: impl FnMut() -> S, mut pass: impl FnMut(&mut S)) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..repeat {
        let mut state = reset();
        let start = Instant::now();
        pass(&mut state);
        best = best.min(start.elapsed().as_secs_f64());
        black_box(state);
    }
    best / calls.max(1) as f64 * 1e9
}

/// The five parts timed on `rec`: ns per call, best of `repeat` passes over the window.
fn time_parts(rec: &Recording, repeat: usize) -> [(&'static str, f64); 6] {
    let n = rec.samples.len();
    let guidance = best_ns(
        repeat,
        n,
        || rec.guidance.clone(),
        |g| {
            for s in &rec.samples {
                black_box(g.update(black_box(s.t), rec.dt, black_box(&s.eta), black_box(&s.nu)));
            }
        },
    );
    let naismc = best_ns(
        repeat,
        n,
        || rec.controller.clone(),
        |c| {
            for s in &rec.samples {
                black_box(c.update(black_box(&s.input)));
            }
        },
    );
    let allocation = best_ns(
        repeat,
        n,
        || (),
        |()| {
            for s in &rec.samples {
                black_box(rec.allocator.allocate_with_inflow(black_box(&s.tau), black_box(&s.nu)));
            }
        },
    );
    let derivative = best_ns(
        repeat,
        n,
        || (),
        |()| {
            for s in &rec.samples {
                black_box(rec.world.body_derivative(black_box(s.t), black_box(&s.body), black_box(&s.rpm)));
            }
        },
    );
    let plant_step = best_ns(
        repeat,
        n,
        || (),
        |()| {
            for s in &rec.samples {
                black_box(lag_step::step(&rec.world, black_box(s.t), black_box(&s.x), black_box(&s.rpm_cmd), rec.dt));
            }
        },
    );
    let closed_loop = best_ns(
        repeat,
        n,
        || rec.sim.clone(),
        |sim| {
            for _ in 0..n {
                black_box(sim.control_update());
                sim.plant_step();
            }
        },
    );
    [
        ("guidance_ns", guidance),
        ("naismc_update_ns", naismc),
        ("allocation_ns", allocation),
        ("plant_derivative_ns", derivative),
        ("plant_step_ns", plant_step),
        ("closed_loop_step_ns", closed_loop),
    ]
}

/// Times the closed loop's parts in Rust on `window` recorded control periods of Case 1 (after the
/// 400-period warm-up), with the GIL released: the guidance update, the NAISMC update, the allocation
/// with the Ka 4-70 inverse at the inflow, one plant derivative (an RK4 stage), one plant step and the
/// whole closed-loop step (the simulation's own calls, without its log). Each figure is ns per call, the
/// best of `repeat` passes over the window. Returns a dict of the figures with `window` and `repeat`.
#[pyfunction]
#[pyo3(signature = (window=1024, repeat=20))]
pub fn time_components(py: Python<'_>, window: usize, repeat: usize) -> PyResult<Bound<'_, PyDict>> {
    if window == 0 || window > 100_000 {
        return Err(parameter_error(py, "window", "must be between 1 and 100000 control periods"));
    }
    if repeat == 0 || repeat > 10_000 {
        return Err(parameter_error(py, "repeat", "must be between 1 and 10000"));
    }
    let rec = py.detach(|| record(WARMUP_STEPS, window)).py_err(py)?;
    let parts = py.detach(|| time_parts(&rec, repeat));
    let out = PyDict::new(py);
    for (name, ns) in parts {
        out.set_item(name, ns)?;
    }
    out.set_item("window", window)?;
    out.set_item("repeat", repeat)?;
    Ok(out)
}
