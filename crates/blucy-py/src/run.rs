//! `blucy._core.Config` (the core's `RunConfig`) and `blucy._core.simulate`: one call into Rust per run,
//! with the GIL released while the closed loop runs.

use blucy_core::config::{FailureMode, RunConfig};
use blucy_core::log::LogColumn;
use blucy_core::sim::{simulate as core_simulate, simulate_with_log_thread, SimResult};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::waypoints_arg;
use crate::errors::{blucy_error, catch_panic, catch_panic_detached, CoreResultExt};
use crate::vehicle::Vehicle;

/// A validated run configuration: `[sim]`, `[guidance]`, `[controller]`, `[scenario]`, `[metrics]`.
#[pyclass(name = "Config", module = "blucy._core", frozen)]
#[derive(Clone, Debug)]
pub struct Config {
    /// The validated core configuration.
    pub(crate) inner: RunConfig,
}

#[pymethods]
impl Config {
    /// The paper's Case 1 (docs/scenarios.md): nominal plant, no disturbance, no current.
    #[staticmethod]
    fn case1() -> Self {
        Self { inner: RunConfig::case1() }
    }

    /// The paper's Case 2 (docs/scenarios.md): seeded ±5 % parameter uncertainty and the sinusoidal disturbance.
    #[staticmethod]
    fn case2() -> Self {
        Self { inner: RunConfig::case2() }
    }

    /// Case 3, "at sea": the Case 2 parameter uncertainty, a Gauss–Markov current of 0.2 m/s at the
    /// survey depth and a JONSWAP sea of Hs 0.5 m, Tp 5 s in 10 m of water (docs/sea.md).
    #[staticmethod]
    fn case3() -> Self {
        Self { inner: RunConfig::case3() }
    }

    /// Parses and validates a configuration from TOML text (missing keys take the defaults).
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: &str) -> PyResult<Self> {
        let inner = catch_panic(py, "Config.from_toml", || RunConfig::from_toml_str(text))?.py_err(py)?;
        Ok(Self { inner })
    }

    /// The configuration of Case `case` (1, 2 or 3) as TOML, with a header comment, for users to edit.
    #[staticmethod]
    #[pyo3(signature = (case=1))]
    fn default_toml(py: Python<'_>, case: u8) -> PyResult<String> {
        let cfg = match case {
            1 => RunConfig::case1(),
            2 => RunConfig::case2(),
            3 => RunConfig::case3(),
            _ => return Err(blucy_error(py, "ConfigError", "must be 1, 2 or 3", Some("case"), None)),
        };
        Ok(format!(
            "# blucy run configuration, Case {case} of the paper (docs/vehicle.md, docs/scenarios.md defaults).\n\
             # Edit and pass with `blucy simulate --config FILE`; keys left out take these defaults.\n\n{}",
            cfg.to_toml_string()
        ))
    }

    /// This configuration with the named guidance (`default`, `paper`, `los`, `ilos`, `alos`, `current`):
    /// its drift law and turns replaced, every gain kept.
    fn with_guidance(&self, py: Python<'_>, name: &str) -> PyResult<Self> {
        let mut inner = self.inner.clone();
        inner.guidance = inner.guidance.with_preset(name).py_err(py)?;
        inner.validate().py_err(py)?;
        Ok(Self { inner })
    }

    /// This configuration with the keys of the TOML document `overlay` set (its tables merged key by key,
    /// any other value replacing the one under its key), validated again: `from_toml` of this
    /// configuration's document with those keys set, without the round trip through text.
    fn with_toml_overlay(&self, py: Python<'_>, overlay: &str) -> PyResult<Self> {
        let inner =
            catch_panic(py, "Config.with_toml_overlay", || self.inner.with_toml_overlay(overlay))?.py_err(py)?;
        Ok(Self { inner })
    }

    /// Serialises the configuration as TOML.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Self>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!("Config(controller={:?}, guidance={:?})", self.inner.controller.kind, self.inner.guidance.mode)
    }
}

/// Whether this process may run on more than one core (asked once: the answer reads the cgroup's files).
static TWO_CORES: std::sync::OnceLock<bool> = std::sync::OnceLock::new();

/// Runs one closed-loop mission (`blucy_core::sim::simulate`) with the GIL released, the log's share of the
/// work on a second thread where the machine has a second core (`simulate_with_log_thread`, the same
/// result). `log_thread` decides instead: `True` a second thread whatever the cores, `False` one thread (for
/// a caller that keeps every core busy with runs of its own).
///
/// `progress(fraction)` (optional) is called every few thousand steps with the GIL re-acquired; Ctrl-C is
/// checked at the same moments. Returns a dict with `columns` (name -> numpy array, moved from the log
/// without copying), `status` (kind, step, time, reason) and `metrics` (name -> float).
///
/// If a signal handler (Ctrl-C: `KeyboardInterrupt`) or the callback raises, the run stops there and that
/// exception propagates, carrying what was simulated up to then as its attribute `partial` (the same dict,
/// with status `interrupted`), so that nothing computed is lost. A panic in the core (a bug) becomes
/// `blucy.SimulationError`.
#[pyfunction]
#[pyo3(signature = (waypoints, vehicle, config, progress=None, log_thread=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    waypoints: &Bound<'py, PyAny>,
    vehicle: &Vehicle,
    config: &Config,
    progress: Option<Py<PyAny>>,
    log_thread: Option<bool>,
) -> PyResult<Bound<'py, PyDict>> {
    let wps = waypoints_arg(py, "waypoints", waypoints)?;
    let params = vehicle.inner.clone();
    let cfg = config.inner.clone();
    let progress = progress.filter(|p| !p.is_none(py));
    let mut callback_error: Option<PyErr> = None;
    let result = py.detach(|| {
        let mut on_progress = |fraction: f64| -> bool {
            Python::attach(|py| {
                if let Err(e) = py.check_signals() {
                    callback_error = Some(e);
                    return false;
                }
                let Some(cb) = &progress else { return true };
                match cb.call1(py, (fraction,)) {
                    // `None` (a callback without a return value) means "go on"; only `False` stops.
                    Ok(ret) => ret.is_none(py) || ret.is_truthy(py).unwrap_or(true),
                    Err(e) => {
                        callback_error = Some(e);
                        false
                    }
                }
            })
        };
        // A single run: its log's share (the metrics, the columns' writes) on a second core where there is
        // one, beside the closed loop (the same result to the bit).
        let log_thread = log_thread.unwrap_or_else(|| {
            *TWO_CORES.get_or_init(|| std::thread::available_parallelism().is_ok_and(|n| n.get() > 1))
        });
        catch_panic_detached("simulate", || {
            if log_thread {
                simulate_with_log_thread(&wps, &params, &cfg, &mut on_progress)
            } else {
                core_simulate(&wps, &params, &cfg, &mut on_progress)
            }
        })
    });
    let result = result.map_err(|msg| blucy_error(py, "SimulationError", &msg, None, None))?;
    let res = match (result, callback_error) {
        (Ok(res), Some(err)) => {
            // Keep what was simulated: attach it to the exception (best effort; the exception wins).
            if let Ok(partial) = result_dict(py, res) {
                let _ = err.value(py).setattr("partial", partial);
            }
            return Err(err);
        }
        (Err(_), Some(err)) => return Err(err),
        (res, None) => res.py_err(py)?,
    };
    result_dict(py, res)
}

/// The Python view of a [`SimResult`]: `{"columns": {name: array}, "unstored": {name: ("zeros", width) |
/// ("copy", source)}, "status": {...}, "metrics": {...}, "legs": [{...}, ...]}`, and with a tether
/// `"tether_shapes": {"t": (k,), "nodes": (k, n + 1, 3)}`.
fn result_dict(py: Python<'_>, res: SimResult) -> PyResult<Bound<'_, PyDict>> {
    let columns = PyDict::new(py);
    let mut out_tether = None;
    let n = res.log.n;
    // The log's values are moved into the arrays. A column the run did not store is described instead
    // (`"unstored": {name: ("zeros", width) | ("copy", source)}`), for the result to make when it is read.
    let unstored = PyDict::new(py);
    for (name, width, column) in res.log.into_stored_columns() {
        match column {
            LogColumn::Values(data) if width == 1 => columns.set_item(name, PyArray1::from_vec(py, data))?,
            LogColumn::Values(data) => {
                let arr = Array2::from_shape_vec((n, width), data).map_err(|e| {
                    blucy_error(py, "SimulationError", &format!("log column {name}: {e}"), Some(name), None)
                })?;
                columns.set_item(name, arr.into_pyarray(py))?;
            }
            LogColumn::Zeros => unstored.set_item(name, ("zeros", width))?,
            LogColumn::SameAs(source) => unstored.set_item(name, ("copy", source))?,
        }
    }
    let status = PyDict::new(py);
    status.set_item("kind", res.status.kind.as_str())?;
    status.set_item("step", res.status.step)?;
    status.set_item("time", res.status.time)?;
    status.set_item("reason", &res.status.reason)?;
    let metrics = PyDict::new(py);
    for (name, value) in res.metrics.pairs() {
        metrics.set_item(name, value)?;
    }
    let failures = pyo3::types::PyList::empty(py);
    for f in &res.failures {
        let d = PyDict::new(py);
        d.set_item("thruster", f.thruster)?;
        d.set_item("mode", if f.mode == FailureMode::Dead { "dead" } else { "stuck" })?;
        d.set_item("injected_at", f.injected_at)?;
        d.set_item("detected_at", f.detected_at)?;
        failures.append(d)?;
    }
    status.set_item("failures", failures)?;
    status.set_item("failsafe_at", res.failsafe_at)?;
    // The depth and cross-track errors of each straight leg (blucy_core::leg_metrics).
    let legs = pyo3::types::PyList::empty(py);
    for l in &res.legs {
        let d = PyDict::new(py);
        d.set_item("leg", l.leg)?;
        d.set_item("samples", l.samples)?;
        d.set_item("depth_rms", l.depth_rms)?;
        d.set_item("depth_max", l.depth_max)?;
        d.set_item("xte_rms", l.xte_rms)?;
        d.set_item("xte_max", l.xte_max)?;
        legs.append(d)?;
    }
    // Snapshots of the tether's shape: times (k,) and nodes (k, segments + 1, 3), NED [m].
    if let Some(first) = res.tether_shapes.first() {
        let (k, m) = (res.tether_shapes.len(), first.nodes.len());
        let times: Vec<f64> = res.tether_shapes.iter().map(|s| s.t).collect();
        let flat: Vec<f64> = res.tether_shapes.iter().flat_map(|s| s.nodes.iter().flatten().copied()).collect();
        let nodes = numpy::ndarray::Array3::from_shape_vec((k, m, 3), flat)
            .map_err(|e| blucy_error(py, "SimulationError", &format!("tether shapes: {e}"), None, None))?;
        let shapes = PyDict::new(py);
        shapes.set_item("t", PyArray1::from_vec(py, times))?;
        shapes.set_item("nodes", nodes.into_pyarray(py))?;
        out_tether = Some(shapes);
    }
    let out = PyDict::new(py);
    if let Some(shapes) = out_tether {
        out.set_item("tether_shapes", shapes)?;
    }
    out.set_item("columns", columns)?;
    out.set_item("unstored", unstored)?;
    out.set_item("status", status)?;
    out.set_item("metrics", metrics)?;
    out.set_item("legs", legs)?;
    Ok(out)
}
