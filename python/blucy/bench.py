"""Measurements from Python (``blucy bench``): timings, scaling, memory and the plain-Python ratio.

A whole mission end to end, its scaling with mission length and log decimation, the ratio to a
plain-Python loop, and (optionally) the Monte Carlo speed-up.

These are measurements, not tests: they print numbers for the README and the issue's floors.

- **Case 1 end to end**: ``blucy.simulate(case=1)`` (the paper's survey at ``dt = 0.05`` s), best of a few.
- **Scaling**: Case 1 with ``[sim] stop_at_end = false`` and ``duration = steps * dt``, from 1e4 to 1e6 plant
  steps, with ``decimation`` 1 and 10. Each point runs in a fresh Python process so that its peak RSS is
  its own; the log's ``nbytes`` is reported too. A least-squares fit of ``log(time)`` and
  ``log(nbytes)`` against ``log(steps)`` gives the growth exponents (1 = linear).
- **Plain-Python loop**: a trivial proportional control law and an RK4 step of the same 6-DOF plant per
  step, written in numpy (:class:`NumpyPlant`), for a few hundred to thousand steps; and the same loop
  calling the Rust plant step (``Vehicle.rk4_step``) from Python. Their µs per step against the Rust
  closed loop's (guidance, NAISMC, allocation, thrusters, RK4 and logging) and the ratios.
- **Floors** (:mod:`blucy.bench_floors`): the closed-loop step, ``blucy simulate`` with and without its
  figures, ``Vehicle.derivative`` (per call and batched), and the NAISMC update and the allocation timed in
  Rust on a recorded Case 1 window, each beside its floor.
- **Monte Carlo** (``--montecarlo N``): N Case 2 runs on 1 thread and on all cores, the speed-up and the
  time of 1000 runs extrapolated from the all-core rate.
"""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import time
import tomllib
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import tomli_w

from blucy import _json

__all__ = [
    "FULL_STEPS",
    "QUICK_STEPS",
    "NumpyPlant",
    "bench_case1",
    "bench_montecarlo",
    "bench_python_loop",
    "bench_scaling",
    "fit_exponent",
    "format_report",
    "run_bench",
    "scaling_config",
]

#: Mission lengths (plant steps) of the scaling study.
FULL_STEPS: tuple[int, ...] = (10_000, 30_000, 100_000, 300_000, 1_000_000)
#: The same for ``--quick``.
QUICK_STEPS: tuple[int, ...] = (10_000, 30_000, 100_000)
#: Log decimations compared.
DECIMATIONS: tuple[int, ...] = (1, 10)


def _best(fn: Any, repeat: int) -> tuple[float, Any]:
    best, out = math.inf, None
    for _ in range(max(1, repeat)):
        out = None  # free the previous result first: one log alive at a time (peak RSS)
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _log_nbytes(result: Any) -> int:
    return int(sum(a.nbytes for a in result.columns.values()))


def _per_step(steps: int, t: float) -> dict[str, Any]:
    """``steps``, ``time_s`` and ``us_per_step`` of ``steps`` steps that took ``t`` seconds."""
    return {"steps": steps, "time_s": t, "us_per_step": t / max(steps, 1) * 1e6}


def _run_row(t: float, res: Any) -> dict[str, Any]:
    """:func:`_per_step` of a simulation result timed at ``t`` s, with its log size and status."""
    return {**_per_step(int(res.status.step), t), "log_nbytes": _log_nbytes(res), "status": res.status.kind}


class NumpyPlant:
    """The core's 6-DOF plant written in plain Python + numpy: the baseline of the plain-Python loop.

    The same equations as ``blucy_core::model::plant`` (docs/model.md; Fossen 2021, eqs 2.40 and 6.43-6.51,
    4.6), without current: ``nu_dot = M^-1 (tau - C_RB(nu) nu - C_A(nu) nu - D(nu) nu - g(eta))``. Its
    :meth:`derivative` equals :meth:`blucy.Vehicle.derivative` to rounding (checked by the tests).

    Parameters
    ----------
    vehicle : blucy.Vehicle
        The vehicle.
    """

    def __init__(self, vehicle: Any) -> None:
        doc = tomllib.loads(vehicle.to_toml())
        mrb, ma = vehicle.m_rb(), vehicle.m_a()
        self.mass = float(doc["mass"])
        self.i_b = mrb[3:, 3:]
        self.r_g = np.array(doc["r_g"], dtype=np.float64)
        r_b = np.array(doc["r_b"], dtype=np.float64)
        self.a11, self.a12, self.a21, self.a22 = ma[:3, :3], ma[:3, 3:], ma[3:, :3], ma[3:, 3:]
        self.m_inv = np.linalg.inv(mrb + ma)
        self.d_lin = np.array(doc["linear_damping"], dtype=np.float64)
        self.d_quad = np.array(doc["quadratic_damping"], dtype=np.float64)
        self.w_minus_b = vehicle.weight - vehicle.buoyancy
        self.arm = vehicle.weight * self.r_g - vehicle.buoyancy * r_b

    def derivative(self, x: npt.NDArray[np.float64], tau: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The state derivative ``[J(eta) nu; nu_dot]`` at ``x = [eta; nu]`` (12) for the wrench ``tau`` (6).

        Parameters
        ----------
        x : numpy.ndarray
            The state, shape (12,).
        tau : numpy.ndarray
            The body wrench, shape (6,).

        Returns
        -------
        numpy.ndarray
            ``x_dot``, shape (12,).
        """
        cf, sf = math.cos(x[3]), math.sin(x[3])
        ct, st = math.cos(x[4]), math.sin(x[4])
        cp, sp = math.cos(x[5]), math.sin(x[5])
        nu = x[6:]
        v, w = nu[:3], nu[3:]
        rot = np.array(
            [
                [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
                [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
                [-st, ct * sf, ct * cf],
            ]
        )
        t_theta = np.array([[1.0, sf * st / ct, cf * st / ct], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])
        p = (v + np.cross(w, self.r_g)) * self.mass
        h = self.mass * np.cross(self.r_g, v) + self.i_b @ w
        c_rb = np.concatenate([np.cross(w, p), np.cross(v, p) + np.cross(w, h)])
        a = self.a11 @ v + self.a12 @ w
        b = self.a21 @ v + self.a22 @ w
        c_a = np.concatenate([np.cross(w, a), np.cross(v, a) + np.cross(w, b)])
        damping = (self.d_lin + self.d_quad * np.abs(nu)) * nu
        k = np.array([-st, ct * sf, ct * cf])
        restoring = -np.concatenate([k * self.w_minus_b, np.cross(self.arm, k)])
        nu_dot = self.m_inv @ (tau - c_rb - c_a - damping - restoring)
        return np.concatenate([rot @ v, t_theta @ w, nu_dot])

    def rk4_step(
        self, x: npt.NDArray[np.float64], tau: npt.NDArray[np.float64], dt: float
    ) -> npt.NDArray[np.float64]:
        """One classical RK4 step of length ``dt`` with ``tau`` held.

        Parameters
        ----------
        x : numpy.ndarray
            The state, shape (12,).
        tau : numpy.ndarray
            The body wrench, shape (6,).
        dt : float
            Step [s].

        Returns
        -------
        numpy.ndarray
            The state after ``dt``.
        """
        k1 = self.derivative(x, tau)
        k2 = self.derivative(x + 0.5 * dt * k1, tau)
        k3 = self.derivative(x + 0.5 * dt * k2, tau)
        k4 = self.derivative(x + dt * k3, tau)
        return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _p_law(x: npt.NDArray[np.float64], tau: npt.NDArray[np.float64]) -> None:
    # Surge towards 0.5 m/s, heave towards 5 m depth, yaw towards heading 0.
    tau[0] = 40.0 * (0.5 - x[6])
    tau[2] = 20.0 * (5.0 - x[2]) - 40.0 * x[8]
    tau[5] = -10.0 * x[5] - 20.0 * x[11]


def bench_case1(repeat: int = 5) -> dict[str, Any]:
    """Time ``blucy.simulate(case=1)`` end to end (Python call, Rust closed loop, result wrapping).

    Parameters
    ----------
    repeat : int, optional
        Runs; the best time is kept.

    Returns
    -------
    dict
        ``steps``, ``time_s``, ``us_per_step``, ``log_nbytes``, ``status``.
    """
    import blucy

    t, res = _best(lambda: blucy.simulate(case=1), repeat)
    return _run_row(t, res)


def scaling_config(steps: int, decimation: int = 1) -> Any:
    """Case 1 running for exactly ``steps`` plant steps (``stop_at_end = false``).

    Every ``decimation``-th step is logged.

    Parameters
    ----------
    steps : int
        Plant steps (the time limit is ``steps * dt``).
    decimation : int, optional
        ``[sim] decimation``.

    Returns
    -------
    blucy.Config
        The configuration.
    """
    import blucy
    from blucy.config import config_from_toml

    doc = tomllib.loads(blucy.Config.case1().to_toml())
    dt = float(doc["sim"]["dt"])
    # A hair under steps * dt so that rounding never adds a step: n_max = ceil(duration / dt).
    doc["sim"].update(stop_at_end=False, duration=(steps - 0.5) * dt, decimation=int(decimation))
    return config_from_toml(tomli_w.dumps(doc), source="(bench scaling)")


def _peak_rss() -> int:
    """Peak resident set size of this process [bytes]: ``VmHWM`` on Linux, else ``ru_maxrss``."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    # ru_maxrss is in KiB on Linux, bytes on macOS.
    return int(peak if sys.platform == "darwin" else peak * 1024)


def _reset_peak_rss() -> int:
    """Reset the peak RSS to the current RSS where the OS allows it (Linux ``clear_refs``); return it."""
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")
    except OSError:
        pass
    return _peak_rss()


def _point(steps: int, decimation: int, repeat: int) -> dict[str, Any]:
    """One scaling point, in this process (run by :func:`bench_scaling` in a child process)."""
    import blucy

    cfg = scaling_config(steps, decimation)
    mission = blucy.bundled_mission("paper_survey")
    vehicle = blucy.Vehicle.default()
    rss0 = _reset_peak_rss()
    t, res = _best(lambda: blucy.simulate(mission, vehicle, cfg), repeat)
    rss1 = _peak_rss()
    return {
        **_run_row(t, res),
        "decimation": decimation,
        "log_rows": len(res),
        "peak_rss_mb": rss1 / 1e6,
        "peak_rss_delta_mb": max(rss1 - rss0, 0) / 1e6,
    }


def _point_main() -> None:
    steps, decimation, repeat = (int(a) for a in sys.argv[1:4])
    sys.stdout.write(_json.dumps(_point(steps, decimation, repeat)) + "\n")


def bench_scaling(
    steps: Sequence[int] = FULL_STEPS,
    decimations: Sequence[int] = DECIMATIONS,
    repeat: int = 2,
    isolate: bool = True,
) -> list[dict[str, Any]]:
    """Time and memory of Case 1 against mission length, for each log decimation.

    Parameters
    ----------
    steps : sequence of int, optional
        Mission lengths in plant steps.
    decimations : sequence of int, optional
        ``[sim] decimation`` values.
    repeat : int, optional
        Runs per point up to 1e5 steps (longer points run once); the best time is kept.
    isolate : bool, optional
        Run each point in a fresh Python process, so that its peak RSS is its own.

    Returns
    -------
    list of dict
        One row per (decimation, steps): ``time_s``, ``us_per_step``, ``log_rows``, ``log_nbytes``,
        ``peak_rss_mb`` (the child process's peak), ``peak_rss_delta_mb`` (the peak during the runs over
        the RSS before them; on Linux the peak is reset first), ``status``.
    """
    rows = []
    for dec in decimations:
        for n in steps:
            rep = repeat if n <= 100_000 else 1
            if not isolate:
                rows.append(_point(n, dec, rep))
                continue
            code = "from blucy.bench import _point_main; _point_main()"
            proc = subprocess.run(
                [sys.executable, "-c", code, str(n), str(dec), str(rep)],
                capture_output=True,
                text=True,
                check=False,
                env=dict(os.environ),
            )
            if proc.returncode != 0:
                raise RuntimeError(f"bench point steps={n} decimation={dec} failed:\n{proc.stderr}")
            rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return rows


def fit_exponent(x: Sequence[float], y: Sequence[float]) -> float:
    """Least-squares slope of ``log(y)`` against ``log(x)`` (1 = linear growth).

    Parameters
    ----------
    x, y : sequence of float
        Positive values, at least two.

    Returns
    -------
    float
        The exponent ``p`` of ``y ~ x**p`` (NaN with fewer than two positive points).
    """
    xa, ya = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    ok = (xa > 0) & (ya > 0)
    if ok.sum() < 2:
        return math.nan
    slope, _ = np.polyfit(np.log(xa[ok]), np.log(ya[ok]), 1)
    return float(slope)


def bench_python_loop(steps: int = 5000, numpy_steps: int = 1000) -> dict[str, Any]:
    """Plain-Python closed loops: per step a trivial control law and one RK4 plant step.

    Two variants: ``numpy`` integrates :class:`NumpyPlant` (the same 6-DOF equations in Python + numpy),
    ``binding`` calls the Rust plant step :meth:`blucy.Vehicle.rk4_step` from Python. The law is
    proportional (surge to 0.5 m/s, depth to 5 m, heading to 0); neither has guidance, NAISMC, allocation,
    thruster dynamics or logging, so both do less per step than the Rust closed loop.

    Parameters
    ----------
    steps : int, optional
        Steps of the ``binding`` variant at ``dt = 0.05`` s.
    numpy_steps : int, optional
        Steps of the ``numpy`` variant.

    Returns
    -------
    dict
        ``numpy`` and ``binding``: each ``steps``, ``time_s``, ``us_per_step``.
    """
    import blucy

    vehicle = blucy.Vehicle.default()
    plant = NumpyPlant(vehicle)
    dt = 0.05
    out: dict[str, Any] = {}
    for name, n, step in (
        ("numpy", numpy_steps, lambda x, tau: plant.rk4_step(x, tau, dt)),
        ("binding", steps, lambda x, tau: vehicle.rk4_step(x, tau, None, dt)),
    ):
        x = np.zeros(12)
        tau = np.zeros(6)
        t0 = time.perf_counter()
        for _ in range(n):
            _p_law(x, tau)
            x = step(x, tau)
        t = time.perf_counter() - t0
        if not np.all(np.isfinite(x)):
            raise RuntimeError(f"the plain-Python loop ({name}) diverged")
        out[name] = _per_step(n, t)
    return out


def bench_montecarlo(runs: int = 100, threads: int = 0) -> dict[str, Any]:
    """Time a Case 2 Monte Carlo study on 1 thread and on ``threads`` (0: all cores).

    Parameters
    ----------
    runs : int, optional
        Runs per measurement.
    threads : int, optional
        The parallel measurement's worker threads.

    Returns
    -------
    dict
        ``runs``, ``cores``, ``time_1_s``, ``time_n_s``, ``speedup``, ``per_1000_runs_s`` (extrapolated from
        the parallel rate), ``identical`` (the metrics match between the two).
    """
    import blucy

    mc1 = blucy.montecarlo(runs=runs, threads=1)
    mcn = blucy.montecarlo(runs=runs, threads=threads)
    same = all(np.array_equal(mc1[k], mcn[k], equal_nan=True) for k in mc1.metric_names) and np.array_equal(
        mc1.seeds, mcn.seeds
    )
    return {
        "runs": runs,
        "cores": threads or (os.cpu_count() or 1),
        "time_1_s": mc1.elapsed,
        "time_n_s": mcn.elapsed,
        "speedup": mc1.elapsed / mcn.elapsed,
        "per_1000_runs_s": mcn.elapsed / runs * 1000,
        "identical": bool(same),
    }


def run_bench(
    quick: bool = False,
    montecarlo_runs: int = 0,
    python_steps: int | None = None,
    isolate: bool = True,
    floors: bool = True,
) -> dict[str, Any]:
    """All the measurements of this module.

    Parameters
    ----------
    quick : bool, optional
        Short version (scaling up to 1e5 steps, fewer repeats; a smoke test).
    montecarlo_runs : int, optional
        Also time a Monte Carlo study of this many runs (0: skip).
    python_steps : int, optional
        Steps of the plain-Python loops (default 500 quick, 2000 otherwise; the binding variant runs 5x as
        many).
    isolate : bool, optional
        Run each scaling point in its own process (for its peak RSS).
    floors : bool, optional
        Also measure the speed floors (:func:`blucy.bench_floors.bench_floors`: the closed-loop step, the
        ``blucy simulate`` command with and without figures, ``Vehicle.derivative``).

    Returns
    -------
    dict
        ``case1``, ``scaling`` (rows), ``fit`` (exponents per decimation), ``python_loop`` (``numpy``,
        ``binding``), ``ratio`` (numpy-loop µs per step over the Rust closed loop's), ``ratio_binding``
        and, if asked, ``floors`` and ``montecarlo``.
    """
    case1 = bench_case1(repeat=3 if quick else 5)
    scaling = bench_scaling(QUICK_STEPS if quick else FULL_STEPS, repeat=2 if quick else 3, isolate=isolate)
    fit: dict[str, dict[str, float]] = {}
    for dec in DECIMATIONS:
        rows = [r for r in scaling if r["decimation"] == dec]
        xs = [r["steps"] for r in rows]
        fit[str(dec)] = {
            "time_exponent": fit_exponent(xs, [r["time_s"] for r in rows]),
            "nbytes_exponent": fit_exponent(xs, [r["log_nbytes"] for r in rows]),
            "rss_exponent": fit_exponent(xs, [r["peak_rss_delta_mb"] for r in rows]),
        }
    n_py = python_steps or (500 if quick else 2000)
    loop = bench_python_loop(steps=5 * n_py, numpy_steps=n_py)
    report: dict[str, Any] = {
        "quick": quick,
        "case1": case1,
        "scaling": scaling,
        "fit": fit,
        "python_loop": loop,
        "ratio": loop["numpy"]["us_per_step"] / case1["us_per_step"],
        "ratio_binding": loop["binding"]["us_per_step"] / case1["us_per_step"],
    }
    if floors:
        from blucy.bench_floors import bench_floors

        report["floors"] = bench_floors(case1, quick=quick)
    if montecarlo_runs > 0:
        report["montecarlo"] = bench_montecarlo(montecarlo_runs)
    return report


def format_report(report: dict[str, Any]) -> list[tuple[str, str, str]]:
    """The report as ``(measurement, value, note)`` rows for a table.

    Parameters
    ----------
    report : dict
        From :func:`run_bench`.

    Returns
    -------
    list of tuple of str
        The rows.
    """
    c1 = report["case1"]
    rows = [
        (
            "case1 end to end",
            f"{c1['time_s'] * 1e3:.1f} ms",
            f"{c1['steps']} steps, {c1['us_per_step']:.2f} µs/step, log {c1['log_nbytes'] / 1e6:.1f} MB",
        )
    ]
    for r in report["scaling"]:
        rows.append(
            (
                f"steps={r['steps']:.0e} decimation={r['decimation']}",
                f"{r['time_s'] * 1e3:.1f} ms",
                f"{r['us_per_step']:.2f} µs/step, log {r['log_rows']} rows {r['log_nbytes'] / 1e6:.1f} MB, "
                f"peak RSS +{r['peak_rss_delta_mb']:.1f} MB",
            )
        )
    for dec, f in report["fit"].items():
        rows.append(
            (
                f"growth exponent decimation={dec}",
                f"{f['time_exponent']:.3f}",
                f"time ~ steps^p; log nbytes p={f['nbytes_exponent']:.3f}, "
                f"peak RSS p={f['rss_exponent']:.3f}",
            )
        )
    lp = report["python_loop"]
    rows.append(
        (
            "plain-Python loop (numpy plant)",
            f"{lp['numpy']['us_per_step']:.1f} µs/step",
            f"{lp['numpy']['steps']} steps: P law + RK4 of the 6-DOF plant in numpy",
        )
    )
    rows.append(
        (
            "ratio numpy loop / rust",
            f"{report['ratio']:.0f}x",
            f"over the Rust closed loop's {c1['us_per_step']:.2f} µs/step (guidance, NAISMC, allocation...)",
        )
    )
    rows.append(
        (
            "Python loop (Vehicle.rk4_step)",
            f"{lp['binding']['us_per_step']:.1f} µs/step",
            f"{lp['binding']['steps']} steps: P law in Python + the Rust plant step per call",
        )
    )
    rows.append(
        (
            "ratio binding loop / rust",
            f"{report['ratio_binding']:.2f}x",
            "Python-driven plant-only step over the whole Rust closed-loop step",
        )
    )
    if "floors" in report:
        from blucy.bench_floors import floor_rows

        rows += floor_rows(report["floors"])
    mc = report.get("montecarlo")
    if mc:
        rows.append(
            (
                "montecarlo speed-up",
                f"{mc['speedup']:.2f}x",
                f"{mc['runs']} Case 2 runs: {mc['time_1_s']:.2f} s on 1 thread, {mc['time_n_s']:.2f} s on "
                f"{mc['cores']}; identical metrics: {mc['identical']}",
            )
        )
        rows.append(
            ("montecarlo 1000 runs", f"{mc['per_1000_runs_s']:.1f} s", f"extrapolated, {mc['cores']} cores")
        )
    return rows
