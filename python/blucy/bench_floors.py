"""The speed floors ``blucy bench`` measures from Python, beside the floor each must stay under.

- **closed-loop step**: Case 1 run for :data:`STEP_STEPS` plant steps with the log kept every
  :data:`STEP_DECIMATION`-th step, so that the time per step is guidance, NAISMC, allocation, thrusters
  and RK4 (and the call from Python).
- **Case 1**: ``blucy.simulate(case=1)`` end to end (:func:`blucy.bench.bench_case1`).
- **simulate** and **simulate --no-plots**: the command ``blucy simulate`` with its defaults (both
  cases, logs, maps and, without ``--no-plots``, the figures), a fresh process each time, wall clock from
  start to exit.
- **derivative**: the statement ``vehicle.derivative(x, tau)`` in a Python loop (numpy arrays in and out), and
  ``Vehicle.derivative_batch`` per state for :data:`BATCH_STATES` states at once.
- **components**: the NAISMC update and the allocation (and the closed loop's other parts) timed in Rust on
  a recorded window of Case 1 (:func:`blucy._core.time_components`, what ``cargo bench --bench step``
  times), so that an installed wheel shows them without a Rust toolchain.

Each figure is the best of a few rounds spread over the measurement (:func:`bench_floors`). The
instructions per step are counted by ``cargo bench --bench instructions`` (valgrind), not from here.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "BATCH_STATES",
    "COMPONENT_WINDOW",
    "FLOORS",
    "STEP_DECIMATION",
    "STEP_STEPS",
    "bench_components",
    "bench_derivative",
    "bench_floors",
    "bench_simulate_command",
    "bench_step",
    "cpu_times",
    "floor_rows",
    "steal_fraction",
]

#: The floors: measurement -> (floor, unit). The values are compared in the table, never asserted.
FLOORS: dict[str, tuple[float, str]] = {
    "closed_loop_step_us": (0.8, "µs"),
    "case1_ms": (15.0, "ms"),
    "simulate_s": (2.0, "s"),
    "simulate_no_plots_s": (0.5, "s"),
    "derivative_us": (0.3, "µs"),
    "naismc_update_us": (0.2, "µs"),
    "allocation_us": (0.15, "µs"),
}

#: Plant steps of the closed-loop step measurement.
STEP_STEPS = 100_000
#: Its log decimation (one row in a thousand: the log's cost out of the per-step time).
STEP_DECIMATION = 1000
#: Control periods of the recorded window the components are timed on (the instruction benchmarks' window).
COMPONENT_WINDOW = 1024
#: States of one ``derivative_batch`` call.
BATCH_STATES = 10_000

#: A state and wrench of a vehicle under way (surge 0.5 m/s, a little heave and yaw), for the derivative.
_X = np.array([10.0, -3.0, 5.0, 0.01, 0.05, 0.7, 0.5, 0.01, 0.05, 0.002, 0.004, 0.02])
_TAU = np.array([20.0, 0.0, 4.0, 0.0, 0.5, 1.0])


def bench_step(repeat: int = 3) -> dict[str, Any]:
    """Time the closed loop per plant step from Python (Case 1, log decimated by :data:`STEP_DECIMATION`).

    Parameters
    ----------
    repeat : int, optional
        Runs; the best is kept.

    Returns
    -------
    dict
        ``steps``, ``time_s``, ``us_per_step``, ``decimation``.
    """
    import blucy
    from blucy.bench import scaling_config

    cfg = scaling_config(STEP_STEPS, STEP_DECIMATION)
    mission = blucy.bundled_mission("paper_survey")
    vehicle = blucy.Vehicle.default()
    best, steps = math.inf, 0
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        res = blucy.simulate(mission, vehicle, cfg)
        best = min(best, time.perf_counter() - t0)
        steps = int(res.status.step)
    per_step = best / max(steps, 1) * 1e6
    return {"steps": steps, "time_s": best, "us_per_step": per_step, "decimation": STEP_DECIMATION}


def bench_simulate_command(no_plots: bool, repeat: int = 3) -> dict[str, Any]:
    """Time ``blucy simulate`` with its defaults (``--no-plots`` if asked) as a user runs it.

    Parameters
    ----------
    no_plots : bool
        Add ``--no-plots``.
    repeat : int, optional
        Runs, each a fresh process writing into a fresh directory; the best wall-clock time is kept.

    Returns
    -------
    dict
        ``time_s`` (best), ``times_s`` (every run), ``files`` (written by the last run).

    Raises
    ------
    RuntimeError
        If the command fails.
    """
    times = []
    files = 0
    for _ in range(max(1, repeat)):
        with tempfile.TemporaryDirectory(prefix="blucy-bench-") as tmp:
            out = Path(tmp) / "out"
            args = [sys.executable, "-m", "blucy", "simulate", "--out", str(out)]
            args += ["--no-plots"] if no_plots else []
            t0 = time.perf_counter()
            proc = subprocess.run(args, capture_output=True, text=True, check=False)
            times.append(time.perf_counter() - t0)
            if proc.returncode != 0:
                raise RuntimeError(f"blucy simulate failed ({proc.returncode}):\n{proc.stderr}")
            files = sum(1 for _ in out.iterdir())
    return {"time_s": min(times), "times_s": times, "files": files}


def bench_derivative(calls: int = 20_000, repeat: int = 5) -> dict[str, Any]:
    """Time ``Vehicle.derivative`` per call from a Python loop, and ``derivative_batch`` per state.

    Parameters
    ----------
    calls : int, optional
        Calls per timing of the single-state form.
    repeat : int, optional
        Timings; the best is kept.

    Returns
    -------
    dict
        ``per_call_us`` (loop included), ``batch_per_state_us`` and ``batch_states``.
    """
    import blucy

    vehicle = blucy.Vehicle.default()
    x, tau = _X.copy(), _TAU.copy()
    # The statement itself in timeit's loop (no wrapping function call).
    timer = timeit.Timer("derivative(x, tau)", globals={"derivative": vehicle.derivative, "x": x, "tau": tau})
    per_call = min(timer.repeat(number=calls, repeat=repeat)) / calls
    xs = np.tile(_X, (BATCH_STATES, 1))
    xs[:, 6] += np.linspace(0.0, 0.5, BATCH_STATES)
    taus = np.tile(_TAU, (BATCH_STATES, 1))
    batch = min(timeit.repeat(lambda: vehicle.derivative_batch(xs, taus), number=1, repeat=repeat))
    return {
        "per_call_us": per_call * 1e6,
        "batch_per_state_us": batch / BATCH_STATES * 1e6,
        "batch_states": BATCH_STATES,
    }


def bench_components(repeat: int = 20) -> dict[str, float]:
    """Time the closed loop's parts in Rust on :data:`COMPONENT_WINDOW` recorded Case 1 control periods.

    Parameters
    ----------
    repeat : int, optional
        Passes over the window; the best is kept for each part.

    Returns
    -------
    dict
        ns per call of ``guidance_ns``, ``naismc_update_ns``, ``allocation_ns``, ``plant_derivative_ns``,
        ``plant_step_ns`` and ``closed_loop_step_ns``, with ``window`` and ``repeat``
        (:func:`blucy._core.time_components`).
    """
    from blucy import _core

    return dict(_core.time_components(window=COMPONENT_WINDOW, repeat=max(1, repeat)))


def bench_floors(case1: dict[str, Any], quick: bool = False) -> dict[str, Any]:
    """Every floor measurable from Python, with ``case1`` (from :func:`blucy.bench.bench_case1`).

    The measurements run in rounds, each round every measurement once, and each figure is the best over
    the rounds: the runs of one figure are spread over the whole measurement instead of made one after
    another. A virtual machine's speed can drift by half over a few seconds (its host's other work, which
    the load average does not show), and a figure whose runs all fall into one slow spell would be that
    spell's.

    Parameters
    ----------
    case1 : dict
        The Case 1 end-to-end measurement; each round runs Case 1 once more, and the best counts.
    quick : bool, optional
        One round and fewer repeats (a smoke test).

    Returns
    -------
    dict
        ``closed_loop_step``, ``simulate``, ``simulate_no_plots``, ``derivative``, ``components``,
        ``values`` (each figure of :data:`FLOORS` by name), ``repeat`` (the rounds) and ``load`` (the
        1-minute load average ``before`` and ``after``, the number of ``cpus``, and the fraction of
        the CPUs' time the host ``steal``-s meanwhile, :func:`steal_fraction`, ``None`` off Linux:
        wall-clock figures measured beside other work, or while the host runs other guests, are not
        the machine's).
    """
    from blucy.bench import bench_case1

    rounds = 1 if quick else 3
    load_before, times_before = _load(), _cpu_times_now()
    steps, sims, sims_np, ders, parts, case1s = [], [], [], [], [], [case1]
    for _ in range(rounds):
        steps.append(bench_step(repeat=1))
        case1s.append(bench_case1(repeat=1))
        ders.append(bench_derivative(calls=2_000 if quick else 20_000, repeat=3 if quick else 5))
        parts.append(bench_components(repeat=5 if quick else 20))
        sims.append(bench_simulate_command(no_plots=False, repeat=1))
        sims_np.append(bench_simulate_command(no_plots=True, repeat=1))
    step = min(steps, key=lambda r: r["us_per_step"])
    best_case1 = min(case1s, key=lambda r: r["time_s"])
    der = {
        **min(ders, key=lambda r: r["per_call_us"]),
        "batch_per_state_us": min(r["batch_per_state_us"] for r in ders),
    }
    # Each part of the closed loop its own best (they are timed one after another within a round).
    components = {k: (min(p[k] for p in parts) if k.endswith("_ns") else v) for k, v in parts[0].items()}

    def best_command(runs: list[dict[str, Any]]) -> dict[str, Any]:
        times = [t for r in runs for t in r["times_s"]]
        return {"time_s": min(times), "times_s": times, "files": runs[-1]["files"]}

    sim, sim_np = best_command(sims), best_command(sims_np)
    return {
        "repeat": rounds,
        "load": {
            "before": load_before,
            "after": _load(),
            "cpus": os.cpu_count() or 1,
            "steal": steal_fraction(times_before, _cpu_times_now()),
        },
        "closed_loop_step": step,
        "simulate": sim,
        "simulate_no_plots": sim_np,
        "derivative": der,
        "components": components,
        "values": {
            "closed_loop_step_us": step["us_per_step"],
            "case1_ms": best_case1["time_s"] * 1e3,
            "simulate_s": sim["time_s"],
            "simulate_no_plots_s": sim_np["time_s"],
            "derivative_us": der["per_call_us"],
            "naismc_update_us": components["naismc_update_ns"] * 1e-3,
            "allocation_us": components["allocation_ns"] * 1e-3,
        },
    }


def _load() -> float | None:
    """The 1-minute load average (None where the system does not report it)."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return None


def cpu_times(stat: str) -> tuple[int, int] | None:
    """``(steal, total)`` clock ticks of all CPUs from the text of Linux's ``/proc/stat``.

    The first line, ``cpu  user nice system idle iowait irq softirq steal ...``, adds up the time of
    every CPU since boot; *steal* is the time a virtual CPU was ready to run while its host ran another
    guest. The total is the first eight fields (``guest`` and ``guest_nice`` are already counted in
    ``user`` and ``nice``). ``None`` for a text without that line (another system, an older kernel
    without the steal field).

    Parameters
    ----------
    stat : str
        The contents of ``/proc/stat``.

    Returns
    -------
    tuple of int or None
        The steal and total ticks.
    """
    for line in stat.splitlines():
        fields = line.split()
        if fields[:1] != ["cpu"]:
            continue
        try:
            ticks = [int(f) for f in fields[1:9]]
        except ValueError:
            return None
        return (ticks[7], sum(ticks)) if len(ticks) == 8 else None
    return None


def steal_fraction(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float | None:
    """The fraction of the CPUs' time stolen by the host between two :func:`cpu_times` readings.

    Parameters
    ----------
    before, after : tuple of int or None
        ``(steal, total)`` at the start and at the end.

    Returns
    -------
    float or None
        In ``[0, 1]``; ``None`` if either reading is missing or no time passed between them.
    """
    if before is None or after is None:
        return None
    steal, total = after[0] - before[0], after[1] - before[1]
    if total <= 0 or steal < 0:
        return None
    return min(steal / total, 1.0)


def _cpu_times_now() -> tuple[int, int] | None:
    """:func:`cpu_times` of this system now (``None`` without a readable ``/proc/stat``)."""
    try:
        return cpu_times(Path("/proc/stat").read_text(encoding="ascii", errors="replace"))
    except OSError:
        return None


def floor_rows(floors: dict[str, Any]) -> list[tuple[str, str, str]]:
    """The floors as ``(measurement, value, note)`` table rows.

    Parameters
    ----------
    floors : dict
        From :func:`bench_floors`.

    Returns
    -------
    list of tuple of str
        One row per figure, its floor and whether it holds in the note.
    """
    notes = {
        "closed_loop_step_us": (
            "closed-loop step from Python",
            f"Case 1, {floors['closed_loop_step']['steps']} steps, log every {STEP_DECIMATION}th",
        ),
        "case1_ms": ("Case 1 (blucy.simulate)", "end to end, full log"),
        "simulate_s": ("blucy simulate", f"defaults, {floors['simulate']['files']} files with figures"),
        "simulate_no_plots_s": ("blucy simulate --no-plots", f"{floors['simulate_no_plots']['files']} files"),
        "derivative_us": ("Vehicle.derivative per call", "from a Python loop"),
        "naismc_update_us": ("NAISMC update", "in Rust, on the recorded Case 1 window"),
        "allocation_us": ("allocation", "in Rust, with the thrust curve's inverse at the inflow"),
    }
    rows = []
    for key, value in floors["values"].items():
        floor, unit = FLOORS[key]
        name, note = notes[key]
        digits = 2 if value < 10 else 1
        verdict = "holds" if value <= floor else "over"
        rows.append((name, f"{value:.{digits}f} {unit}", f"{note}; floor <= {floor:g} {unit}: {verdict}"))
    der = floors["derivative"]
    load = floors["load"]

    def fmt_load(value: float | None) -> str:
        return "n/a" if value is None else f"{value:.2f}"

    rows.append(
        (
            "machine load while measuring",
            f"{fmt_load(load['before'])} -> {fmt_load(load['after'])}",
            f"1-minute load average before and after, {load['cpus']} CPUs; each figure is the best of "
            f"{floors['repeat']} round(s) spread over the measurement; a load above about half the CPUs "
            "means other work inflated them",
        )
    )
    steal = load.get("steal")
    rows.append(
        (
            "CPU time stolen by the host",
            "n/a" if steal is None else f"{100 * steal:.1f} %",
            "of the CPUs' time while measuring, a virtual machine's CPUs ready to run while the host ran "
            "other guests (/proc/stat); the load average does not show it, and above a few per cent the "
            "wall-clock figures are the host's slow phase as much as blucy's",
        )
    )
    parts = floors["components"]
    rows.append(
        (
            "closed-loop step in Rust",
            f"{parts['closed_loop_step_ns'] * 1e-3:.2f} µs",
            f"guidance {parts['guidance_ns']:.0f} ns, plant step {parts['plant_step_ns']:.0f} ns "
            f"(derivative {parts['plant_derivative_ns']:.0f} ns), without the log; floor <= 0.8 µs",
        )
    )
    rows.append(
        (
            "instructions per step",
            "cargo bench",
            "counted by valgrind: cargo bench -p blucy-core --bench instructions",
        )
    )
    rows.append(
        (
            "Vehicle.derivative_batch",
            f"{der['batch_per_state_us']:.3f} µs/state",
            f"{der['batch_states']} states in one call (GIL released)",
        )
    )
    return rows
