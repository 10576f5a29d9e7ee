"""Runs that fail keep what they computed: divergence, interrupts, atomic writes, thruster failures.

- A run whose state (or controller command) becomes non-finite or leaves ``[sim.envelope]`` ends with
  status ``diverged``, the step and the reason, and keeps its log up to that step; the CLI writes it like
  any other run and exits with status 3.
- Ctrl-C (or an exception in the progress callback) keeps the partial log: ``exc.partial`` from the
  API, files from the CLI (exit status 130).
- Every writer is atomic: a failure in the middle of a write leaves neither a half-written file under the
  final name nor a temporary file, and an older file of that name is kept intact.
- A thruster that dies or sticks during a run is simulated and reported through the status and metrics.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import blucy_cli, interrupt_cli, long_run_files
from typer.testing import CliRunner

import blucy
from blucy import Config, Mission, SimulationResult
from blucy._io import atomic_write_text
from blucy.cli import EXIT_DIVERGED, EXIT_INTERRUPTED, app
from blucy.config import apply_overrides, config_from_toml, parse_thruster_failure

TINY_ENVELOPE = "[sim]\nenvelope.max_speed = 0.1\n"
# Gains absurd enough that the controller's arithmetic overflows (inf - inf = NaN), yet each one finite.
HUGE = "[1e300, 1e300, 1e300]"
ABSURD_NAISMC = (
    f"[controller.naismc]\nk1 = {HUGE}\nlambda1 = {HUGE}\nk0 = {HUGE}\nlambda2 = {HUGE}\n"
    f"k_e = {HUGE}\nk_d = {HUGE}\ngamma = 1e300\nepsilon = [1e-300, 1e-300, 1e-300]\n[sim]\nduration = 50.0\n"
)
ABSURD_ISMC = (
    f"[controller]\nkind = 'ismc'\n[controller.ismc]\nk1 = {HUGE}\nlambda1 = {HUGE}\n[sim]\nduration = 50.0\n"
)


def _consistent(columns: dict[str, np.ndarray]) -> int:
    """Every log column has the same number of rows; returns it."""
    lengths = {name: arr.shape[0] for name, arr in columns.items()}
    assert len(set(lengths.values())) == 1, lengths
    return next(iter(lengths.values()))


_cli = blucy_cli


# ---------------------------------------------------------------------- divergence
def test_leaving_the_envelope_diverges_and_keeps_the_log_up_to_that_step():
    res = blucy.simulate(config=config_from_toml(TINY_ENVELOPE))
    st = res.status
    assert st.kind == "diverged"
    assert "speed" in st.reason
    assert "envelope" in st.reason
    n = _consistent(res.columns)
    # decimation = 1: one row per step, the diverged step included.
    assert n == st.step + 1
    assert res.t[-1] == pytest.approx(st.time)
    assert np.linalg.norm(res.nu[-1, :3]) > 0.1
    assert np.all(np.linalg.norm(res.nu[:-1, :3], axis=1) <= 0.1)
    assert res.metrics()["duration"] == pytest.approx(st.time)


@pytest.mark.parametrize("toml", [ABSURD_NAISMC, ABSURD_ISMC], ids=["naismc", "ismc"])
def test_absurd_but_finite_gains_diverge_instead_of_panicking(toml):
    res = blucy.simulate(config=config_from_toml(toml))
    assert res.status.kind == "diverged"
    assert "non-finite" in res.status.reason
    assert res.status.time < 50.0
    _consistent(res.columns)


def test_huge_gains_that_stay_finite_saturate_and_end_normally():
    res = blucy.simulate(
        config=config_from_toml(f"[controller.naismc]\nk1 = {HUGE}\n[sim]\nduration = 50.0\n")
    )
    assert res.status.kind in {"time_limit", "completed", "diverged"}
    assert np.all(np.isfinite(res.eta))
    assert res.metrics()["saturated_fraction"] > 0.5


def test_a_non_finite_state_diverges_at_the_first_step():
    res = blucy.simulate(config=config_from_toml("[scenario]\ncurrent = [1e300, 0.0, 0.0]\n"))
    assert res.status.kind == "diverged"
    assert res.status.reason == "the state became non-finite"
    assert res.status.step == 1
    assert len(res) == 2
    assert np.all(np.isfinite(res.eta[0]))


def test_cli_writes_a_diverged_run_and_exits_3(tmp_path):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY_ENVELOPE)
    proc = _cli("simulate", "--config", str(config), "--case", "1", cwd=tmp_path)
    assert proc.returncode == EXIT_DIVERGED == 3, proc.stderr
    assert "Traceback" not in proc.stderr
    line = next(ln for ln in proc.stderr.splitlines() if ln.startswith("diverged:"))
    out = tmp_path / "blucy-out"
    doc = json.loads((out / "metrics.json").read_text())
    st = doc["case_1"]["status"]
    assert st["kind"] == "diverged"
    assert f"Case 1 at step {st['step']}" in line
    assert f"t = {st['time']:.2f} s" in line
    assert st["reason"] in line
    res = SimulationResult.from_npz(out / "case_1.npz")
    assert res.status.kind == "diverged"
    assert len(res) == st["step"] + 1
    csv_rows = (out / "case_1.csv").read_text().strip().splitlines()
    assert len(csv_rows) == len(res) + 1  # header
    for fig in ("path", "states", "rpm", "tracking", "weights", "estimate"):
        assert (out / f"{fig}.png").stat().st_size > 0
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


# ---------------------------------------------------------------------- interrupts
def test_an_exception_in_the_callback_carries_the_partial_result():
    def progress(frac: float) -> bool:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt) as info:
        blucy.simulate(case=1, duration=500.0, progress=progress)
    partial = info.value.partial  # type: ignore[attr-defined]
    assert isinstance(partial, SimulationResult)
    assert partial.status.kind == "interrupted"
    n = _consistent(partial.columns)
    assert n == partial.status.step + 1 == len(partial)
    assert 0.0 < partial.t[-1] < 500.0
    assert set(partial.metrics()) >= {"xte_rms_straight", "duration"}
    assert partial.metrics()["duration"] == pytest.approx(partial.t[-1])


def test_cli_ctrl_c_writes_the_finished_and_the_interrupted_runs(tmp_path):
    mission, config = long_run_files(tmp_path)
    args = ["simulate", "--mission", str(mission), "--config", str(config), "--case", "both", "--no-plots"]
    proc = interrupt_cli(*args, cwd=tmp_path, after=4.0, timeout=120)
    err = proc.stderr
    assert proc.returncode == EXIT_INTERRUPTED == 130, err
    assert "Traceback" not in err
    assert "interrupted: Case 1 at step" in err
    assert "not run: Case 2" in err
    out = tmp_path / "blucy-out"
    doc = json.loads((out / "metrics.json").read_text())
    assert list(doc) == ["case_1"]
    st = doc["case_1"]["status"]
    assert st["kind"] == "interrupted"
    assert 0.0 < st["time"] < 2_000_000.0
    res = SimulationResult.from_npz(out / "case_1.npz")
    assert res.status.kind == "interrupted"
    assert res.t[-1] == pytest.approx(st["time"])
    assert len((out / "case_1.csv").read_text().strip().splitlines()) == len(res) + 1
    assert (out / "case_1_config.toml").stat().st_size > 0
    assert not (out / "case_2.npz").exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


# ---------------------------------------------------------------------- atomic writes
@pytest.fixture(scope="module")
def short() -> SimulationResult:
    return blucy.simulate(case=1, duration=5.0)


def _half_written(path: Any, *args: Any, **kwargs: Any) -> None:
    """A writer that gets half way, then fails (a full disk, a kill)."""
    with open(path, "wb") as fh:
        fh.write(b"PK\x03\x04 half a file")
    raise OSError(28, "No space left on device")


def _leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith("."))


def test_npz_failing_mid_write_leaves_no_file(short, tmp_path, monkeypatch):
    monkeypatch.setattr("blucy.results._savez", _half_written)
    with pytest.raises(OSError, match="No space left"):
        short.to_npz(tmp_path / "run.npz")
    assert not (tmp_path / "run.npz").exists()
    assert _leftovers(tmp_path) == []


def test_npz_failing_mid_write_keeps_the_old_file(short, tmp_path, monkeypatch):
    target = tmp_path / "run.npz"
    short.to_npz(target)
    before = target.read_bytes()
    monkeypatch.setattr("blucy.results._savez", _half_written)
    with pytest.raises(OSError):
        short.to_npz(target)
    assert target.read_bytes() == before
    assert SimulationResult.from_npz(target).status == short.status
    assert _leftovers(tmp_path) == []


def test_text_failing_mid_write_keeps_the_old_file(short, tmp_path, monkeypatch):
    target = tmp_path / "run.csv"
    target.write_text("old content\n")

    def csv_fails(path: Path, header: str, columns: list[Any]) -> None:
        with open(path, "w") as fh:
            fh.write(header + "\n0,1")
        raise OSError(5, "Input/output error")

    real_open = open

    class _HalfWritten:
        # A file whose write stores half of the text, then fails (a full disk, an I/O error).
        def __init__(self, fh: Any) -> None:
            self._fh = fh

        def write(self, text: str) -> int:
            self._fh.write(text[: len(text) // 2])
            raise OSError(5, "Input/output error")

        def __enter__(self) -> _HalfWritten:
            return self

        def __exit__(self, *exc: object) -> None:
            self._fh.close()

    # The CSV text is half written to the temporary file when the write fails; so are the small files'.
    monkeypatch.setattr("blucy._core.write_csv", csv_fails)
    monkeypatch.setattr("blucy._io.open", lambda *a, **k: _HalfWritten(real_open(*a, **k)), raising=False)
    with pytest.raises(OSError, match="Input/output"):
        short.to_csv(target)
    assert target.read_text() == "old content\n"
    with pytest.raises(OSError):
        atomic_write_text(tmp_path / "metrics.json", "{}")
    assert not (tmp_path / "metrics.json").exists()
    with pytest.raises(OSError):
        Mission([[0, 0, 0], [10, 0, 1]]).save(tmp_path / "mission.toml")
    assert not (tmp_path / "mission.toml").exists()
    assert _leftovers(tmp_path) == []


def test_png_failing_mid_write_leaves_no_file(short, tmp_path, monkeypatch):
    from blucy import plots

    fig = plots.weights([short])
    monkeypatch.setattr("blucy.figure_files.save_png", lambda fig, path, dpi: _half_written(path))
    with pytest.raises(OSError):
        plots.save(fig, tmp_path / "weights.png")
    assert not (tmp_path / "weights.png").exists()
    assert _leftovers(tmp_path) == []


def test_cli_write_failure_is_one_line_and_leaves_no_half_file(tmp_path, monkeypatch):
    monkeypatch.setattr("blucy.results._savez", _half_written)
    out = tmp_path / "out"
    result = CliRunner().invoke(
        app, ["simulate", "--case", "1", "--duration", "5", "--no-plots", "--out", str(out)]
    )
    assert result.exit_code == 1, result.output
    assert "No space left on device" in result.output
    assert "Traceback" not in result.output
    assert (out / "case_1.csv").stat().st_size > 0  # written before the failure, complete
    assert not (out / "case_1.npz").exists()
    assert _leftovers(out) == []


def test_cli_csv_failure_with_figures_is_one_line_and_the_rest_is_written(tmp_path, monkeypatch):
    # With figures the CSV logs are written first, while matplotlib is imported: their failure is
    # reported as the others are, once the figures and the other files are written.
    def no_space(*_args: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("blucy._core.write_csv", no_space)
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["simulate", "--case", "1", "--duration", "5", "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert "No space left on device" in result.output
    assert "Traceback" not in result.output
    assert not (out / "case_1.csv").exists()
    assert (out / "case_1.npz").stat().st_size > 0
    assert (out / "metrics.json").stat().st_size > 0
    assert (out / "states.png").stat().st_size > 0
    assert _leftovers(out) == []


def test_cli_refuses_a_non_empty_output_directory(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    result = CliRunner().invoke(app, ["simulate", "--case", "1", "--duration", "5", "--out", str(out)])
    assert result.exit_code == 2
    assert "--overwrite" in result.output
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


# ---------------------------------------------------------------------- thruster failures
def _with_failure(*specs: str, **overrides: Any) -> Config:
    failures = [parse_thruster_failure(s) for s in specs]
    return apply_overrides(Config.case1(), thruster_failures=failures, **overrides)


def test_a_dead_lateral_thruster_changes_nothing():
    # The lateral thrusters are not allocated: they are commanded zero rpm anyway, and nothing can see
    # their failure in the rpm feedback.
    nominal = blucy.simulate(case=1, duration=200.0)
    failed = blucy.simulate(config=_with_failure("5@0"), duration=200.0)
    assert failed.status.kind == nominal.status.kind
    assert failed.status.failures == [
        {"thruster": 5, "mode": "dead", "injected_at": 0.0, "detected_at": None}
    ]
    for name in ("eta", "nu", "rpm", "tau_cmd"):
        np.testing.assert_array_equal(failed[name], nominal[name])


def test_a_dead_surge_thruster_is_detected_and_the_mission_goes_on():
    res = blucy.simulate(config=_with_failure("1@300"))
    assert res.status.kind == "completed", res.status
    (f,) = res.status.failures
    assert f["thruster"] == 1 and 300.0 < f["detected_at"] < 301.5
    after = res.t > 301.0  # five time constants after the failure
    assert np.all(np.abs(res.rpm[after, 0]) < 1.0)
    # Before the failure the thruster was working; after it the lateral pair takes over yaw.
    assert np.max(np.abs(res.rpm[res.t < 300.0, 0])) > 100.0
    assert np.max(np.abs(res.rpm[res.t < 300.0, 4])) == 0.0
    assert np.max(np.abs(res.rpm[res.t > 305.0, 4])) > 100.0
    # The log's health column shows the detection.
    assert np.all(res.thruster_ok[res.t < 300.0, 0] == 1.0)
    assert np.all(res.thruster_ok[res.t > f["detected_at"], 0] == 0.0)


def test_a_stuck_vertical_thruster_holds_its_rpm_and_is_detected():
    res = blucy.simulate(config=_with_failure("3@100:stuck=1200"), duration=300.0)
    after = res.t > 101.0
    np.testing.assert_allclose(res.rpm[after, 2], 1200.0, atol=1.0)
    assert res.status.kind in {"completed", "time_limit"}
    assert res.status.failures[0]["detected_at"] is not None


def test_both_vertical_thrusters_dead_engage_the_fail_safe():
    res = blucy.simulate(config=_with_failure("3@60", "4@60"))
    assert res.status.kind == "failsafe", res.status
    assert "thruster 3 at" in res.status.reason and "surfaced" in res.status.reason
    assert 60.0 < res.status.failsafe_at < 62.0
    assert np.all(res.rpm_cmd[res.failsafe == 1.0] == 0.0)
    assert res.eta[-1, 2] < 0.4


def test_failure_spec_round_trips_through_the_configuration():
    import tomllib

    cfg = _with_failure("3@12.5:stuck=-400", "6@1")
    tables = tomllib.loads(cfg.to_toml())["scenario"]["thruster_failures"]
    assert tables == [
        {"thruster": 3, "time": 12.5, "mode": "stuck", "stuck_rpm": -400.0},
        {"thruster": 6, "time": 1.0, "mode": "dead", "stuck_rpm": 0.0},
    ]
    assert parse_thruster_failure(" 1@0:dead ") == {
        "thruster": 1,
        "time": 0.0,
        "mode": "dead",
        "stuck_rpm": 0.0,
    }


def test_cli_dead_surge_thruster_writes_its_log(tmp_path):
    args = ("--fail-thruster", "1@300", "--fail-thruster", "5@0")
    proc = _cli("simulate", "--case", "1", *args, "--no-plots", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    status = doc["case_1"]["status"]
    assert status["kind"] == "completed"
    assert [f["thruster"] for f in status["failures"]] == [1, 5]
    assert status["failures"][0]["detected_at"] > 300.0
    out = tmp_path / "blucy-out"
    assert (out / "case_1_config.toml").read_text().count("[[scenario.thruster_failures]]") == 2
    res = SimulationResult.from_npz(out / "case_1.npz")
    assert np.all(np.abs(res.rpm[res.t > 301.0, 0]) < 1.0)
