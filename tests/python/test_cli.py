"""The command line end to end, in temporary directories, as a user runs it."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import blucy_cli, interrupt_cli, long_run_files

import blucy
from blucy import Config, Mission, Vehicle
from blucy.cli import EXIT_TIME_LIMIT

FIGURES = ("path", "states", "rpm", "tracking", "weights", "estimate")
CASE_FILES = ("{c}.csv", "{c}.npz", "{c}_config.toml")
COMMON = ("metrics.json", "vehicle.toml", "mission.toml")


def run(
    *args: str, cwd: Path, check: bool = True, expect: int = 0, columns: int = 300
) -> subprocess.CompletedProcess[str]:
    return blucy_cli(*args, cwd=cwd, expect=expect if check else None, timeout=900, columns=columns)


@pytest.fixture(scope="module")
def survey(tmp_path_factory) -> Path:
    """`blucy simulate` with no arguments, in an empty directory: the paper's Case 1 and Case 2."""
    cwd = tmp_path_factory.mktemp("simulate")
    proc = run("simulate", cwd=cwd)
    assert "Case 1" in proc.stdout
    assert "Case 2" in proc.stdout
    return cwd / "blucy-out"


def test_every_promised_file_exists_and_is_non_empty(survey):
    expected = [f"{f}.png" for f in FIGURES] + list(COMMON)
    expected += [p.format(c=c) for c in ("case_1", "case_2") for p in CASE_FILES]
    for name in expected:
        path = survey / name
        assert path.is_file(), name
        assert path.stat().st_size > 0, name
    # PNG signature.
    for f in FIGURES:
        assert (survey / f"{f}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Nothing half-written is left behind.
    assert not [p for p in survey.iterdir() if p.name.startswith(".")]


def test_metrics_json_parses(survey):
    doc = json.loads((survey / "metrics.json").read_text())
    assert set(doc) == {"case_1", "case_2"}
    for case in doc.values():
        # The default survey completes in both cases (the core's survey tests pin the figures).
        assert case["status"]["kind"] == "completed", case["status"]
        assert "xte_rms_straight" in case["metrics"]


def test_written_configuration_is_exact(survey):
    assert Config.from_toml((survey / "case_1_config.toml").read_text()) == Config.case1()
    assert Config.from_toml((survey / "case_2_config.toml").read_text()) == Config.case2()
    assert Vehicle.from_toml((survey / "vehicle.toml").read_text()) == Vehicle.default()
    assert Mission.load(survey / "mission.toml") == blucy.bundled_mission("paper_survey")


def test_logs_match_the_json(survey):
    res = blucy.SimulationResult.from_npz(survey / "case_1.npz")
    doc = json.loads((survey / "metrics.json").read_text())
    assert res.metrics() == doc["case_1"]["metrics"]
    header = (survey / "case_1.csv").read_text().split("\n", 1)[0]
    assert header.split(",")[:7] == [
        "t [s]",
        "x [m]",
        "y [m]",
        "z [m]",
        "phi [rad]",
        "theta [rad]",
        "psi [rad]",
    ]


# Coarse floors of the paper's results through the CLI, default vehicle and mission, 0.05 s step (the close
# ones, within 1.5x of the measurements in README "Results", are crates/blucy-core/tests/survey.rs).
CASE1_FLOORS = {
    "xte_rms_straight": 0.05,
    "xte_max_turn": 2.5,
    "u_rms": 5e-3,
    "w_rms": 5e-3,
    "r_rms": 5e-2,
    "saturated_fraction": 0.02,
    "roll_max_deg": 15.0,
    "pitch_max_deg": 15.0,
}
CASE2_FLOORS = {"xte_rms_straight": 1.0, "u_rms": 1e-2, "w_rms": 1e-2, "r_rms": 5e-2}


@pytest.mark.parametrize("case", ["case_1", "case_2"])
def test_missions_complete(survey, case):
    doc = json.loads((survey / "metrics.json").read_text())
    assert doc[case]["status"]["kind"] == "completed"


@pytest.mark.parametrize(
    ("case", "metric", "floor"),
    [("case_1", k, v) for k, v in CASE1_FLOORS.items()] + [("case_2", k, v) for k, v in CASE2_FLOORS.items()],
)
def test_metrics_within_the_cli_floors(survey, case, metric, floor):
    value = json.loads((survey / "metrics.json").read_text())[case]["metrics"][metric]
    assert value <= floor, f"{case} {metric} = {value:.4g} > floor {floor:g}"


def test_refuses_to_mix_into_a_non_empty_directory(survey):
    proc = run(
        "simulate", "--no-plots", "--duration", "5", "--out", str(survey), cwd=survey.parent, check=False
    )
    assert proc.returncode == 2
    assert "--overwrite" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) <= 2


def test_json_output_and_options(tmp_path):
    proc = run(
        "simulate",
        *("--case", "1", "--controller", "pid", "--guidance-mode", "projection"),
        *("--dt", "0.025", "--duration", "20", "--seed", "3", "--no-plots", "--json"),
        cwd=tmp_path,
        expect=EXIT_TIME_LIMIT,
    )
    # The time limit is not success: its own exit status, and a line that says what to change.
    assert "time limit" in proc.stderr and "sim.duration" in proc.stderr
    doc = json.loads(proc.stdout)
    assert list(doc) == ["case_1"]
    assert doc["case_1"]["status"]["kind"] == "time_limit"
    cfg = tomllib.loads((tmp_path / "blucy-out" / "case_1_config.toml").read_text())
    assert cfg["controller"]["kind"] == "pid"
    assert cfg["guidance"]["mode"] == "projection"
    assert cfg["sim"]["dt"] == 0.025
    assert cfg["sim"]["duration"] == 20.0
    assert cfg["sim"]["seed"] == 3
    assert not list((tmp_path / "blucy-out").glob("*.png"))


def test_overwrite_and_custom_files(tmp_path):
    mission = tmp_path / "m.toml"
    Mission([[0, 0, 0], [20, 0, 2], [20, 20, 2]], name="tiny").save(mission)
    vehicle = tmp_path / "v.toml"
    vehicle.write_text(Vehicle.default_toml())
    config = tmp_path / "run.toml"
    config.write_text("[sim]\nduration = 15.0\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("x")
    args = ["simulate", "--mission", str(mission), "--vehicle", str(vehicle), "--config", str(config)]
    proc = run(*args, "--out", str(out), "--overwrite", "--no-plots", cwd=tmp_path, expect=EXIT_TIME_LIMIT)
    assert "run" in proc.stdout
    assert (out / "run.csv").stat().st_size > 0
    assert Mission.load(out / "mission.toml").name == "tiny"


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("waypoints = [[0, 0, 0],\n  [0, 0, 5]]\n", "m.toml:1: waypoints[0]"),
        ("waypoints = [[0, 0, 0], [1, 0]\n", "m.toml"),
        ('colour = "red"\nwaypoints = [[0, 0, 0], [10, 0, 0]]\n', "m.toml:1: colour"),
    ],
)
def test_bad_mission_is_one_line_and_status_2(tmp_path, content, needle):
    path = tmp_path / "m.toml"
    path.write_text(content)
    proc = run("simulate", "--mission", str(path), "--no-plots", cwd=tmp_path, check=False)
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "blucy-out").exists()


def test_bad_config_value_names_file_and_line(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[sim]\n\ndt = -0.05\n")
    proc = run("simulate", "--config", str(path), cwd=tmp_path, check=False)
    assert proc.returncode == 2
    assert "run.toml:3" in proc.stderr
    assert "sim.dt" in proc.stderr


def test_debug_shows_traceback(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[sim]\ndt = -0.05\n")
    proc = run("simulate", "--config", str(path), "--debug", cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr


def test_params_prints_the_default_vehicle(tmp_path):
    proc = run("params", cwd=tmp_path)
    assert proc.stdout == Vehicle.default_toml()


def test_config_prints_a_loadable_default(tmp_path):
    for case, expected in (("1", Config.case1()), ("2", Config.case2())):
        proc = run("config", "--case", case, cwd=tmp_path)
        assert Config.from_toml(proc.stdout) == expected


def test_mission_show(tmp_path, repo):
    png = tmp_path / "plan.png"
    proc = run(
        "mission",
        "show",
        str(repo / "python" / "blucy" / "data" / "paper_survey.toml"),
        "--plot",
        str(png),
        cwd=tmp_path,
    )
    assert "WP13->WP14" in proc.stdout
    assert "440.0 m" in proc.stdout
    assert png.stat().st_size > 0
    proc = run("mission", "show", "paper_survey_geodetic", "--json", cwd=tmp_path)
    doc = json.loads(proc.stdout)
    assert len(doc["legs"]) == 14
    assert doc["length_xy"] == pytest.approx(440.0, abs=1e-3)


def test_mission_convert_round_trip(tmp_path, repo):
    src = repo / "python" / "blucy" / "data" / "paper_survey.toml"
    geo = tmp_path / "geo.toml"
    run("mission", "convert", str(src), "--to", "geodetic", "-o", str(geo), cwd=tmp_path)
    assert 'frame = "geodetic"' in geo.read_text()
    proc = run("mission", "convert", str(geo), "--to", "local", cwd=tmp_path)
    back = Mission.from_toml(proc.stdout)
    assert np.abs(back.waypoints - Mission.load(src).waypoints).max() < 1e-3


def test_mission_convert_needs_an_origin(tmp_path):
    src = tmp_path / "m.toml"
    Mission([[0, 0, 0], [10, 0, 1]]).save(src)
    proc = run("mission", "convert", str(src), "--to", "geodetic", cwd=tmp_path, check=False)
    assert proc.returncode == 2
    assert "origin" in proc.stderr
    proc = run("mission", "convert", str(src), "--to", "geodetic", "--origin", "45.7,13.71", cwd=tmp_path)
    assert "latitude = 45.7" in proc.stdout


def test_compare(tmp_path):
    proc = run("compare", "--duration", "30", "--json", cwd=tmp_path, expect=EXIT_TIME_LIMIT)
    doc = json.loads(proc.stdout)
    assert set(doc) == {"naismc", "ismc", "fel", "pid"}
    out = tmp_path / "blucy-compare"
    assert (out / "comparison.png").stat().st_size > 0
    assert (out / "metrics.json").stat().st_size > 0


def test_console_script_is_installed():
    exe = shutil.which("blucy")
    if exe is None:
        pytest.skip("the blucy console script is not on PATH (package not installed with pip)")
    proc = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    for command in ("simulate", "compare", "mission", "params", "config"):
        assert command in proc.stdout


def test_ctrl_c_interrupts_a_run(tmp_path):
    # Decimated log and no figures: the interrupted run's partial log is written, and it should be small.
    mission, config = long_run_files(tmp_path)
    args = ["simulate", "--mission", str(mission), "--config", str(config), "--no-plots"]
    proc = interrupt_cli(*args, cwd=tmp_path, after=3.0, timeout=30)
    assert proc.returncode == 130
    assert "interrupted" in proc.stderr
    assert "Traceback" not in proc.stderr


def _assert_fits_80_columns(text: str, names: list[str], labels: list[str]) -> None:
    from rich.cells import cell_len

    assert "…" not in text
    assert max(cell_len(line) for line in text.splitlines()) <= 80
    for name in [*names, *labels]:
        assert name in text, name


def test_the_metrics_table_stays_whole_on_an_80_column_terminal():
    from rich.console import Console

    from blucy.cli.runner import _metrics_tables

    labels = ["naismc", "ismc", "fel", "pid", "a rather long run label"]
    results = []
    for label in labels:
        res = blucy.simulate(case=1, duration=5.0)
        res.label = label
        results.append(res)
    tables = _metrics_tables(results, "metrics", 80)
    assert len(tables) > 1  # five runs do not fit beside the names: split, not squeezed
    console = Console(width=80, file=io.StringIO())
    for table in tables:
        console.print(table)
    _assert_fits_80_columns(console.file.getvalue(), list(results[0].metrics()), labels)
    # Two runs fit: one table.
    assert len(_metrics_tables(results[:2], "metrics", 80)) == 1


def test_compare_on_an_80_column_terminal(tmp_path):
    proc = run("compare", "--duration", "10", "--no-plots", cwd=tmp_path, expect=EXIT_TIME_LIMIT, columns=80)
    summary = json.loads((tmp_path / "blucy-compare" / "metrics.json").read_text())
    assert len(summary) > 2  # several controllers: more columns than 80 characters hold
    _assert_fits_80_columns(proc.stdout, list(next(iter(summary.values()))["metrics"]), [])
