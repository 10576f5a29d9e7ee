"""A run never lies and never falls over: exit statuses, strict JSON, arrays of the wrong length,
bounded resources, thruster failures and the free surface seen from Python and the command line."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from conftest import blucy_cli, interrupt_cli, long_run_files

import blucy
from blucy import _json
from blucy.cli import EXIT_BAD_INPUT, EXIT_FAILSAFE, EXIT_TIME_LIMIT
from blucy.config import config_from_toml, load_config, load_vehicle
from blucy.errors import BlucyError, ConfigError, ParameterError

_cli = blucy_cli


def _strict_loads(text: str) -> object:
    def refuse(name: str) -> object:
        raise AssertionError(f"non-RFC 8259 constant {name} in JSON")

    return json.loads(text, parse_constant=refuse)


# ---------------------------------------------------------------------- strict JSON
@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (math.nan, None),
        (math.inf, None),
        (-math.inf, None),
        (np.float32("nan"), None),
        (np.float64(2.5), 2.5),
        ({"a": [1.0, math.nan, {"b": math.inf}]}, {"a": [1.0, None, {"b": None}]}),
        ((np.int64(3), np.array([1.0, np.nan])), [3, [1.0, None]]),
    ],
)
def test_strict_json_writes_null_for_non_finite_values(value, expected):
    text = _json.dumps(value)
    assert _strict_loads(text) == expected


def test_json_on_stdout_and_in_metrics_json_is_strict(tmp_path):
    # 5 s: no turn reached, so the turn metrics have no samples (NaN in Python, null in JSON).
    proc = _cli("simulate", "--case", "1", "--duration", "5", "--no-plots", "--json", cwd=tmp_path)
    assert proc.returncode == EXIT_TIME_LIMIT, proc.stderr
    for text in (proc.stdout, (tmp_path / "blucy-out" / "metrics.json").read_text()):
        doc = _strict_loads(text)
        assert doc["case_1"]["metrics"]["xte_max_turn"] is None
        assert isinstance(doc["case_1"]["metrics"]["duration"], float)
        assert doc["case_1"]["metrics"]["u_rms"] is None  # no samples after the 20 s settle time
    # The npz keeps them as NaN for Python users.
    res = blucy.SimulationResult.from_npz(tmp_path / "blucy-out" / "case_1.npz")
    assert math.isnan(res.metrics()["xte_max_turn"])


# ---------------------------------------------------------------------- exit statuses
def test_a_time_limit_is_exit_4_with_a_message_saying_what_to_change(tmp_path):
    proc = _cli("simulate", "--case", "2", "--duration", "30", "--no-plots", cwd=tmp_path)
    assert proc.returncode == EXIT_TIME_LIMIT == 4
    assert "time limit" in proc.stderr and "sim.duration" in proc.stderr and "% of the path" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_losing_both_vertical_thrusters_is_exit_5_and_the_vehicle_surfaces(tmp_path):
    args = ("--fail-thruster", "3@40", "--fail-thruster", "4@40")
    proc = _cli("simulate", "--case", "1", *args, "--no-plots", "--json", cwd=tmp_path)
    assert proc.returncode == EXIT_FAILSAFE == 5, proc.stderr
    status = json.loads(proc.stdout)["case_1"]["status"]
    assert status["kind"] == "failsafe"
    assert 40.0 < status["failsafe_at"] < 42.0
    assert [f["thruster"] for f in status["failures"]] == [3, 4]
    assert "surfaced" in proc.stderr
    res = blucy.SimulationResult.from_npz(tmp_path / "blucy-out" / "case_1.npz")
    assert res.eta[-1, 2] < 0.5 and np.all(res.eta[:, 2] > -0.35)
    assert res.emerged[-1] >= 0.0 and np.max(res.emerged) > 0.0


def test_all_thrusters_dead_from_python_report_the_fail_safe():
    cfg = config_from_toml(
        "".join(
            f"[[scenario.thruster_failures]]\nthruster = {k}\ntime = 10.0\nmode = 'dead'\n"
            for k in range(1, 7)
        )
    )
    res = blucy.simulate(config=cfg)
    assert res.status.kind == "failsafe", res.status
    assert "floats" in res.status.reason
    assert 0.0 < res.eta[-1, 2] < 0.4  # at the surface (the body origin 0.35 m below it), bobbing


# ---------------------------------------------------------------------- arrays of the wrong length
@pytest.mark.parametrize(
    ("text", "field", "fragment"),
    [
        ("[scenario]\ncurrent = [0, 0, 0, 5]\n", "scenario.current", "expected 3 values, got 4"),
        ("[scenario]\ncurrent = [0, 0]\n", "scenario.current", "expected 3 values, got 2"),
        ("[controller.naismc]\nk1 = [3, 3, 3, -1]\n", "controller.naismc.k1", "expected 3 values, got 4"),
        ("[guidance]\nrate_limits = [0.1, 0.1, 0.1, 0.1]\n", "guidance.rate_limits", "expected 3 values"),
    ],
)
def test_config_arrays_of_the_wrong_length_are_refused(tmp_path, text, field, fragment):
    path = tmp_path / "run.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as exc:
        load_config(path)
    assert fragment in str(exc.value)
    assert exc.value.field == field
    assert exc.value.line == text.count("\n")
    assert "run.toml" in str(exc.value)


def test_a_seventh_thruster_is_refused(tmp_path):
    text = blucy.Vehicle.default_toml()
    start = text.index("[[thrusters]]")
    block = text[start : text.index("[[thrusters]]", start + 1)]
    path = tmp_path / "v.toml"
    path.write_text(text + "\n" + block)
    with pytest.raises(ParameterError, match="expected 6 values, got 7"):
        load_vehicle(path)
    path.write_text(text.replace("r_b = [0.0, 0.0, 0.0]", "r_b = [0.0, 0.0, 0.0, 0.0]"))
    with pytest.raises(ParameterError, match="r_b: expected 3 values, got 4"):
        load_vehicle(path)


# ---------------------------------------------------------------------- bounded resources
@pytest.mark.parametrize("duration", ["5e7", "1e7"])
def test_a_run_whose_log_would_not_fit_is_refused_with_exit_2(tmp_path, duration):
    config = tmp_path / "long.toml"
    config.write_text(f"[sim]\nduration = {duration}\n")
    proc = _cli("simulate", "--case", "1", "--config", str(config), "--no-plots", cwd=tmp_path)
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "sim.duration" in proc.stderr and "sim.decimation" in proc.stderr
    assert "Traceback" not in proc.stderr and "memory allocation" not in proc.stderr


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("--runs", "9223372036854775808"), "runs"),
        (("--runs", "100000000"), "runs"),
        (("--threads", "3000"), "threads"),
    ],
)
def test_montecarlo_refuses_absurd_sizes_cleanly(tmp_path, args, fragment):
    proc = _cli("montecarlo", *args, "--no-plots", cwd=tmp_path)
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert fragment in proc.stderr
    assert "Traceback" not in proc.stderr and "panic" not in proc.stderr


@pytest.mark.parametrize(("runs", "threads"), [(2**64, 0), (10**8, 0), (2, 3000), (2, 2**70)])
def test_montecarlo_from_python_refuses_absurd_sizes_with_a_blucy_error(runs, threads):
    with pytest.raises(BlucyError):
        blucy.montecarlo(runs=runs, threads=threads)


def test_the_time_limit_is_derived_from_the_mission_when_not_set():
    cfg = config_from_toml("")
    assert "duration" not in cfg.to_toml().split("[guidance]")[0]
    long = blucy.Mission(
        [[0, 0, 0]] + [[100.0 * (k % 2), 10.0 * k, 5.0] for k in range(1, 16)], name="lawnmower"
    )
    res = blucy.simulate(long, config=cfg)
    assert res.status.kind == "completed", res.status
    with pytest.raises(ConfigError):
        config_from_toml("[sim]\nduration = 'auto'\n")


# ---------------------------------------------------------------------- one run per directory
def test_overwrite_leaves_exactly_one_run(tmp_path):
    out = tmp_path / "out"
    first = _cli("simulate", "--case", "both", "--duration", "5", "--out", str(out), cwd=tmp_path)
    assert first.returncode == EXIT_TIME_LIMIT, first.stderr
    assert (out / "case_2.csv").exists() and (out / "path.png").exists()
    (out / "notes.txt").write_text("mine")
    second = _cli(
        "simulate",
        "--case",
        "1",
        "--duration",
        "5",
        "--no-plots",
        "--out",
        str(out),
        "--overwrite",
        cwd=tmp_path,
    )
    assert second.returncode == EXIT_TIME_LIMIT, second.stderr
    names = {p.name for p in out.iterdir()}
    assert not any(n.startswith("case_2") for n in names), names
    assert not any(n.endswith(".png") for n in names), names
    assert "case_1.csv" in names and "notes.txt" in names  # the user's own file is left alone
    assert list(json.loads((out / "metrics.json").read_text())) == ["case_1"]
    assert not any(n.startswith(".") for n in names)


def test_a_second_run_into_a_held_directory_is_refused(tmp_path):
    import fcntl

    from blucy.cli.outdir import LOCK

    out = tmp_path / "out"
    out.mkdir()
    # Another run holds the directory's lock.
    fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        proc = _cli(
            "simulate", "--case", "1", "--duration", "5", "--out", str(out), "--overwrite", cwd=tmp_path
        )
    finally:
        os.close(fd)
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "another blucy run is writing" in proc.stderr
    assert not (out / "case_1.csv").exists()
    # A lock left behind by a run that died does not block the next one.
    proc = _cli("simulate", "--case", "1", "--duration", "5", "--out", str(out), "--overwrite", cwd=tmp_path)
    assert proc.returncode == EXIT_TIME_LIMIT, proc.stderr
    assert not (out / LOCK).exists()


# ---------------------------------------------------------------------- small ones
# Not earlier than ~0.2 s: before that the interpreter itself is still importing `site`, outside blucy.
@pytest.mark.parametrize("delay", [0.3, 1.0])
def test_ctrl_c_during_start_up_is_exit_130_without_a_traceback(tmp_path, delay):
    # A long mission, so that the command is still going at either delay (the survey's Case 1 alone, logs
    # included, is over in less than a second on a quiet machine).
    mission, config = long_run_files(tmp_path)
    args = ["simulate", "--mission", str(mission), "--config", str(config), "--no-plots", "--out", "o"]
    proc = interrupt_cli(*args, cwd=tmp_path, after=delay, timeout=120)
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "interrupted" in proc.stderr


NAMES = ["[/]", "[bold]x[/bold", "Survey $$ costs", "$\\frac{1}{0}$", "a\\b[red]"]


@pytest.mark.parametrize("name", NAMES)
def test_user_text_is_never_interpreted(tmp_path, name):
    mission = tmp_path / "m.toml"
    blucy.Mission([[0, 0, 0], [20, 0, 2], [20, 20, 2]], name=name).save(mission)
    png = tmp_path / "plan.png"
    proc = _cli("mission", "show", str(mission), "--plot", str(png), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert name in proc.stdout
    assert png.stat().st_size > 0
    out = tmp_path / "out"
    proc = _cli(
        "simulate",
        "--case",
        "1",
        "--mission",
        str(mission),
        "--duration",
        "3",
        "--out",
        str(out),
        cwd=tmp_path,
    )
    assert proc.returncode == EXIT_TIME_LIMIT, proc.stderr
    assert "Traceback" not in proc.stderr
    assert (out / "path.png").stat().st_size > 0


@pytest.mark.parametrize("target", ["x.txt", "plan.pdf", "noext"])
def test_mission_show_plot_must_be_a_png(tmp_path, target):
    proc = _cli("mission", "show", "paper_survey", "--plot", str(tmp_path / target), cwd=tmp_path)
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "--plot" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / target).exists()


def test_numpy_scalars_are_accepted():
    res = blucy.simulate(case=np.int64(2), seed=np.int64(3), duration=np.float32(5), dt=np.float64(0.05))
    assert res.status.time == pytest.approx(5.0, abs=0.06)
    mc = blucy.montecarlo(runs=np.int32(2), threads=np.int64(1), seed=np.uint8(4))
    assert len(mc) == 2


@pytest.mark.parametrize(
    "call",
    [
        lambda: blucy.simulate(dt="fast"),
        lambda: blucy.simulate(dt=object()),
        lambda: blucy.simulate(seed=[1, 2]),
        lambda: blucy.simulate(duration={"s": 5}),
        lambda: blucy.simulate(controller=3),
        lambda: blucy.montecarlo(runs="3"),
        lambda: blucy.montecarlo(runs=2.5),
    ],
)
def test_every_wrong_type_is_a_blucy_error(call):
    with pytest.raises(BlucyError):
        call()


@pytest.mark.parametrize("dt", [1e300, 1e30])
def test_rk4_step_with_an_absurd_step_is_an_error_not_nan(dt):
    veh = blucy.Vehicle.default()
    x = np.zeros(12)
    x[2] = 5.0
    x[6] = 0.5
    with pytest.raises(ParameterError, match="dt"):
        veh.rk4_step(x, np.zeros(6), dt=dt)
    assert np.all(np.isfinite(veh.rk4_step(x, np.zeros(6), dt=0.05)))


@pytest.mark.parametrize(
    ("waypoints", "fragment"),
    [
        ([[0, 0, 0], [1e308, 0, 1], [-1e308, 0, 1]], "infinitely long"),
        ([[-1.5e308, 0, 0], [1.5e308, 0, 0]], "infinitely long"),
        ([[0, 0, 0], [10, 0, 1], [10 + 1e-9, 0, 1]], "1e-09 m long"),
        ([[0, 0, 0], [10, 0, 1], [10, 3e-8, 1]], "shorter than"),
    ],
)
def test_infinite_and_tiny_legs_are_refused_for_what_they_are(waypoints, fragment):
    with pytest.raises(blucy.MissionError) as exc:
        blucy.Mission(waypoints)
    assert fragment in str(exc.value)
    assert "vertical" not in str(exc.value)


@pytest.mark.parametrize("kind", ["mission", "config", "vehicle"])
def test_a_utf8_bom_is_accepted_in_every_input_file(tmp_path, kind):
    path = tmp_path / f"{kind}.toml"
    text = {
        "mission": "waypoints = [[0, 0, 0], [10, 0, 1]]\n",
        "config": "[sim]\ndt = 0.05\n",
        "vehicle": blucy.Vehicle.default_toml(),
    }[kind]
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    loaded = {"mission": blucy.Mission.load, "config": load_config, "vehicle": load_vehicle}[kind](path)
    assert loaded is not None


@pytest.mark.parametrize("stem", ["!!!", "___", "."])
def test_a_config_named_with_punctuation_gives_no_hidden_files(tmp_path, stem):
    config = tmp_path / f"{stem}.toml" if stem != "." else tmp_path / "..toml"
    config.write_text("[sim]\nduration = 3.0\n")
    out = tmp_path / "out"
    proc = _cli("simulate", "--config", str(config), "--no-plots", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == EXIT_TIME_LIMIT, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert not [n for n in names if n.startswith(".")], names
    assert "run.csv" in names
