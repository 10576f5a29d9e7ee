"""Monte Carlo study (API, binding, CLI) and the ``blucy bench`` smoke test."""

from __future__ import annotations

import csv
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import blucy_cli, interrupt_cli

import blucy
from blucy import _core
from blucy.bench import NumpyPlant, fit_exponent
from blucy.bench_floors import BATCH_STATES, COMPONENT_WINDOW, FLOORS, STEP_STEPS
from blucy.montecarlo import HIGHER_IS_BETTER, KEY_METRICS, MonteCarloResult

RUNS = 8


def run_cli(*args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess[str]:
    return blucy_cli(*args, cwd=cwd, expect=0 if check else None)


@pytest.fixture(scope="module")
def one_thread() -> MonteCarloResult:
    return blucy.montecarlo(runs=RUNS, seed=11, threads=1, random_current=0.1)


@pytest.fixture(scope="module")
def two_threads() -> MonteCarloResult:
    return blucy.montecarlo(runs=RUNS, seed=11, threads=2, random_current=0.1)


def test_identical_metrics_whatever_the_thread_count(one_thread, two_threads):
    assert len(one_thread) == len(two_threads) == RUNS
    np.testing.assert_array_equal(one_thread.seeds, np.arange(11, 11 + RUNS, dtype=np.uint64))
    np.testing.assert_array_equal(one_thread.seeds, two_threads.seeds)
    assert one_thread.status == two_threads.status
    assert one_thread.metric_names == two_threads.metric_names
    for name in one_thread.metric_names:
        np.testing.assert_array_equal(one_thread[name], two_threads[name], err_msg=name)


def test_runs_differ_by_seed_and_arrays_have_one_value_per_run(one_thread):
    assert not one_thread.interrupted
    assert one_thread.requested == RUNS
    assert set(KEY_METRICS) <= set(one_thread.metric_names)
    for name in one_thread.metric_names:
        assert one_thread[name].shape == (RUNS,)
        assert one_thread[name].dtype == np.float64
    # The seeds draw different uncertainty, phase and current: the runs are not copies of each other.
    assert len(np.unique(one_thread["xte_rms_straight"])) == RUNS
    # Every Case 2 variant (uncertainty, phase, a current up to 0.1 m/s) completes the survey.
    assert list(one_thread.status) == ["completed"] * RUNS


def test_seed_shift_moves_the_same_runs(one_thread):
    """Run i depends only on its seed: a study starting 4 seeds later repeats the last 4 runs."""
    later = blucy.montecarlo(runs=4, seed=15, threads=2, random_current=0.1)
    for name in one_thread.metric_names:
        np.testing.assert_array_equal(later[name], one_thread[name][4:], err_msg=name)


def test_summary_worst_seed_is_the_arg_max(one_thread):
    summary = one_thread.summary()
    assert set(summary) == set(one_thread.metric_names)
    for name, s in summary.items():
        values = one_thread[name]
        finite = np.isfinite(values)
        if not finite.any():
            assert s.worst_seed is None
            continue
        if name in HIGHER_IS_BETTER:
            i = int(np.nanargmin(values))
            assert s.worst == np.nanmin(values)
            assert s.p95 == pytest.approx(np.percentile(values[finite], 5))
        else:
            i = int(np.nanargmax(values))
            assert s.worst == np.nanmax(values)
            assert s.p95 == pytest.approx(np.percentile(values[finite], 95))
        assert s.worst_seed == int(one_thread.seeds[i]), name
        assert s.median == pytest.approx(np.median(values[finite]))
        assert s.count == int(finite.sum())


def test_csv_written_and_read_back(one_thread, tmp_path):
    path = tmp_path / "mc.csv"
    one_thread.to_csv(path)
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == RUNS
    assert [int(r["seed"]) for r in rows] == [int(s) for s in one_thread.seeds]
    assert [r["status"] for r in rows] == one_thread.status
    back = MonteCarloResult.from_csv(path)
    for name in one_thread.metric_names:
        np.testing.assert_allclose(back[name], one_thread[name], rtol=1e-9, err_msg=name)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_histograms_png(one_thread, tmp_path):
    one_thread.plot_histograms(tmp_path / "h.png")
    assert (tmp_path / "h.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_resimulation_reproduces_a_run_with_random_phase_and_current():
    mc = blucy.montecarlo(runs=3, seed=5, threads=2, random_phase=True, random_current=0.2)
    seed = mc.worst_seed("xte_rms_straight")
    res = mc.resimulate(seed)
    i = int(np.flatnonzero(mc.seeds == seed)[0])
    for name, value in res.metrics().items():
        np.testing.assert_equal(value, mc[name][i], err_msg=name)


def test_resimulation_is_exact_without_random_phase_or_current():
    mc = blucy.montecarlo(runs=3, seed=5, threads=2, random_phase=False)
    seed = mc.worst_seed("xte_rms_straight")
    res = mc.resimulate(seed)
    i = int(np.flatnonzero(mc.seeds == seed)[0])
    for name, value in res.metrics().items():
        np.testing.assert_equal(value, mc[name][i], err_msg=name)
    # The same run through blucy.simulate with the seed, as a user would.
    again = blucy.simulate(case=2, seed=seed)
    assert again.metrics()["xte_rms_straight"] == mc["xte_rms_straight"][i]


def test_progress_callback_and_early_stop():
    calls: list[tuple[int, int]] = []

    def progress(done: int, total: int) -> bool:
        calls.append((done, total))
        return True

    mc = blucy.montecarlo(runs=6, threads=2, progress=progress)
    assert calls, "progress was never called"
    assert all(total == 6 for _, total in calls)
    assert calls[-1][0] == 6
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    assert len(mc) == 6

    # Returning False stops the study: fewer runs than asked, flagged as interrupted.
    stopped = blucy.montecarlo(runs=200, threads=1, progress=lambda done, total: False)
    assert stopped.interrupted
    assert len(stopped) < 200
    assert len(stopped.status) == len(stopped.seeds) == len(stopped["xte_rms_straight"])


def test_callback_exception_propagates():
    def boom(done: int, total: int) -> bool:
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        blucy.montecarlo(runs=50, threads=1, progress=boom)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"runs": 0}, "runs"),
        ({"threads": -1}, "threads"),
        ({"seed": -3}, "seed"),
        ({"random_current": -0.5}, "random_current"),
        ({"random_current": float("inf")}, "random_current"),
    ],
)
def test_bad_arguments(kwargs, field):
    with pytest.raises(blucy.ParameterError) as info:
        blucy.montecarlo(**kwargs)
    assert info.value.field == field


def test_binding_rejects_bad_arguments():
    mission = blucy.bundled_mission("paper_survey")
    with pytest.raises(blucy.ParameterError):
        _core.montecarlo(mission.waypoints, blucy.Vehicle.default(), blucy.Config.case2(), 0)
    with pytest.raises(blucy.ParameterError):
        _core.montecarlo(
            mission.waypoints, blucy.Vehicle.default(), blucy.Config.case2(), 2, random_current=float("nan")
        )
    with pytest.raises(blucy.MissionError):
        _core.montecarlo([[0.0, 0.0, 1.0]], blucy.Vehicle.default(), blucy.Config.case2(), 2)


def test_cli_end_to_end(tmp_path):
    proc = run_cli("montecarlo", "--runs", str(RUNS), "--threads", "2", "--current", "0.05", cwd=tmp_path)
    out = tmp_path / "blucy-montecarlo"
    for name in ("montecarlo.csv", "summary.json", "histograms.png", "worst_path.png"):
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 0, name
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    for metric in ("xte_rms_straight", "depth_rms", "peak_rpm"):
        assert metric in proc.stdout
    with (out / "montecarlo.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == RUNS
    doc = json.loads((out / "summary.json").read_text())
    assert doc["runs"] == RUNS
    assert doc["random_current"] == 0.05
    xte = [float(r["xte_rms_straight [m]"]) for r in rows]
    worst = doc["metrics"]["xte_rms_straight"]
    assert worst["worst"] == pytest.approx(max(xte), rel=1e-9)
    assert worst["worst_seed"] == int(rows[int(np.argmax(xte))]["seed"])

    # A second run into the same, non-empty directory needs --overwrite.
    again = run_cli("montecarlo", "--runs", "2", cwd=tmp_path, check=False)
    assert again.returncode == 2
    assert "--overwrite" in again.stderr

    js = run_cli(
        "montecarlo", "--runs", "3", "--case", "1", "--no-plots", "--json", "--out", "j", cwd=tmp_path
    )
    doc = json.loads(js.stdout)
    assert doc["runs"] == 3
    assert not (tmp_path / "j" / "histograms.png").exists()


def test_numpy_plant_matches_the_core():
    """The plain-Python baseline of the bench integrates the same equations as the Rust plant."""
    vehicle = blucy.Vehicle.default()
    plant = NumpyPlant(vehicle)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.normal(scale=0.3, size=12)
        tau = rng.normal(scale=20.0, size=6)
        np.testing.assert_allclose(plant.derivative(x, tau), vehicle.derivative(x, tau), atol=1e-12)
        np.testing.assert_allclose(
            plant.rk4_step(x, tau, 0.05), vehicle.rk4_step(x, tau, None, 0.05), atol=1e-12
        )


def test_fit_exponent():
    x = [1e4, 1e5, 1e6]
    assert fit_exponent(x, [2 * v for v in x]) == pytest.approx(1.0)
    assert fit_exponent(x, [v**2 for v in x]) == pytest.approx(2.0)


def test_bench_quick(tmp_path):
    proc = run_cli("bench", "--quick", "--python-steps", "50", "--json", cwd=tmp_path)
    report = json.loads(proc.stdout)
    assert {"case1", "scaling", "fit", "python_loop", "ratio"} <= set(report)
    assert report["case1"]["status"] == "completed"
    steps = sorted({r["steps"] for r in report["scaling"]})
    assert steps == [10_000, 30_000, 100_000]
    assert sorted({r["decimation"] for r in report["scaling"]}) == [1, 10]
    for row in report["scaling"]:
        assert row["status"] == "time_limit"
        # One log row per `decimation` steps, plus the initial one.
        assert row["log_rows"] == row["steps"] // row["decimation"] + 1
    # Linear growth of the log with mission length is a property of the algorithm (timings may be noisy
    # on a loaded machine; they are reported, not asserted).
    for fit in report["fit"].values():
        assert 0.95 < fit["nbytes_exponent"] < 1.05
    by = {(r["steps"], r["decimation"]): r["log_nbytes"] for r in report["scaling"]}
    assert by[(100_000, 1)] == pytest.approx(10 * by[(100_000, 10)], rel=1e-3)
    # The floors: every figure measured (a positive, finite time), the commands wrote their files.
    floors = report["floors"]
    assert set(floors["values"]) == set(FLOORS)
    assert all(math.isfinite(v) and v > 0 for v in floors["values"].values())
    assert floors["closed_loop_step"]["steps"] == STEP_STEPS
    assert floors["simulate"]["files"] > floors["simulate_no_plots"]["files"] > 0
    assert floors["derivative"]["batch_states"] == BATCH_STATES
    parts = floors["components"]
    assert (parts["window"], parts["repeat"]) == (COMPONENT_WINDOW, 5)
    assert all(math.isfinite(v) and v > 0 for k, v in parts.items() if k.endswith("_ns"))
    assert floors["repeat"] == 1
    assert floors["load"]["cpus"] >= 1
    assert all(v is None or v >= 0 for v in (floors["load"]["before"], floors["load"]["after"]))
    steal = floors["load"]["steal"]
    assert steal is None or 0.0 <= steal <= 1.0
    if Path("/proc/stat").exists():
        assert steal is not None  # Linux reports it

    table = run_cli("bench", "--quick", "--python-steps", "50", cwd=tmp_path).stdout
    rows = ("case1 end to end", "decimation=1", "decimation=10", "growth exponent", "plain-Python loop")
    rows += ("closed-loop step from Python", "blucy simulate --no-plots", "Vehicle.derivative per call")
    rows += ("NAISMC update", "allocation", "closed-loop step in Rust", "instructions per step")
    rows += ("Vehicle.derivative_batch", "machine load while measuring", "CPU time stolen by the host")
    for row in rows:
        assert row in table, row


@pytest.mark.parametrize(("kwargs", "field"), [({"window": 0}, "window"), ({"repeat": 0}, "repeat")])
def test_component_timing_names_a_bad_argument(kwargs, field):
    with pytest.raises(blucy.ParameterError) as err:
        _core.time_components(**kwargs)
    assert err.value.field == field


def test_ctrl_c_stops_the_study_and_keeps_the_finished_runs(tmp_path):
    args = ("montecarlo", "--runs", "5000", "--threads", "2", "--no-plots")
    proc = interrupt_cli(*args, cwd=tmp_path, after=4.0, timeout=30)
    err = proc.stderr
    assert proc.returncode == 130
    assert "interrupted" in err
    assert "Traceback" not in err
    with (tmp_path / "blucy-montecarlo" / "montecarlo.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert 0 < len(rows) < 5000
    assert all(r["status"] != "interrupted" for r in rows)
