//! # blucy-py
//!
//! The Python extension module `blucy._core`: a thin PyO3 + rust-numpy layer over `blucy-core`.
//! It holds no control logic: it validates Python arguments, converts them to core types, calls the core
//! (releasing the GIL for whole simulations) and returns numpy arrays. Errors of the core are mapped onto
//! the `blucy.BlucyError` tree in one place, [`errors`].

mod arrays;
mod batch;
mod csv;
mod detached;
mod errors;
mod montecarlo;
mod png_file;
mod run;
mod schema;
mod timing;
mod trials;
mod vehicle;

use pyo3::prelude::*;

/// The extension's own allocations (the simulation logs, handed to numpy without a copy, and freed by
/// this allocator when the arrays die) come from mimalloc, which keeps the memory of freed logs for the
/// next run instead of returning it to the system: with the platform's allocator each run's ~15 MB of
/// fresh log columns were faulted in and zeroed page by page again.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The extension module `blucy._core`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<vehicle::Vehicle>()?;
    m.add_class::<run::Config>()?;
    m.add_function(wrap_pyfunction!(run::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo::montecarlo, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo::montecarlo_run_config, m)?)?;
    m.add_function(wrap_pyfunction!(batch::run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(batch::metric_names, m)?)?;
    m.add_function(wrap_pyfunction!(trials::fly_trial, m)?)?;
    m.add_function(wrap_pyfunction!(trials::plant_accelerations, m)?)?;
    m.add_function(wrap_pyfunction!(schema::metric_schema, m)?)?;
    m.add_function(wrap_pyfunction!(schema::log_columns, m)?)?;
    m.add_function(wrap_pyfunction!(csv::write_csv, m)?)?;
    m.add_function(wrap_pyfunction!(png_file::encode_png, m)?)?;
    m.add_function(wrap_pyfunction!(timing::time_components, m)?)?;
    Ok(())
}
