"""The sea from Python and the command line: Case 3, --current, --waves, the log, the environment figure."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import blucy_cli

import blucy
from blucy.cli.common import EXIT_TIME_LIMIT
from blucy.config import apply_overrides, case_config, config_from_toml, parse_current, parse_waves
from blucy.errors import ConfigError, ParameterError

_cli = blucy_cli


def test_current_and_waves_options_parse_and_refuse_bad_input():
    assert parse_current("0.2@90") == (0.2, 90.0)
    assert parse_waves("0.5,5,30") == {"hs": 0.5, "tp": 5.0, "direction_deg": 30.0}
    for bad in ("0.2", "x@1", "-0.1@0", "0.2@nan"):
        with pytest.raises(ConfigError) as e:
            parse_current(bad)
        assert e.value.field == "--current"
    for bad in ("0.5", "0.5,0", "a,b", "1,2,3,4", "-1,5"):
        with pytest.raises(ConfigError) as e:
            parse_waves(bad)
        assert e.value.field == "--waves"


def test_overrides_set_the_gauss_markov_mean_and_the_sea_state():
    cfg = apply_overrides(case_config(1), current=(0.4, 90.0), waves={"hs": 0.3, "tp": 4.0})
    doc = tomllib.loads(cfg.to_toml())
    assert doc["scenario"]["current"]["speed"] == 0.4
    assert doc["scenario"]["current"]["direction_deg"] == 90.0
    assert doc["scenario"]["waves"]["hs"] == 0.3 and doc["scenario"]["waves"]["tp"] == 4.0
    # A sea too steep for its period is refused, naming the field.
    with pytest.raises(ParameterError) as e:
        apply_overrides(case_config(1), waves={"hs": 3.0, "tp": 2.0})
    assert e.value.field == "scenario.waves.hs"


def test_a_steady_current_is_logged_at_the_vehicle_and_drifts_it():
    # The paper's plain LOS does not compensate a cross current: the vehicle is pushed east, off the path.
    cfg = apply_overrides(case_config(1), guidance="paper", current=(0.2, 90.0), duration=60.0)
    res = blucy.simulate(config=cfg)
    assert np.allclose(res.current[:, 0], 0.0, atol=1e-12)
    assert np.allclose(res.current[:, 1], 0.2)
    assert np.all(res.wave_velocity == 0.0)
    calm = blucy.simulate(config=apply_overrides(case_config(1), guidance="paper", duration=60.0))
    assert res.eta[-1, 1] > calm.eta[-1, 1] + 0.5
    # The default guidance turns the measured sideslip out of its heading command and stays on the path.
    held = blucy.simulate(config=apply_overrides(case_config(1), current=(0.2, 90.0), duration=60.0))
    assert np.allclose(held.current[:, 1], 0.2)
    assert abs(held.y_e[-1]) < 0.2 * abs(res.y_e[-1])


def test_old_array_form_of_the_current_still_reads_as_a_constant_current():
    cfg = config_from_toml("[scenario]\ncurrent = [0.1, 0.0, 0.0]\n")
    assert tomllib.loads(cfg.to_toml())["scenario"]["current"]["constant"] == [0.1, 0.0, 0.0]


def test_unknown_sea_key_names_the_field_and_line():
    with pytest.raises(ConfigError) as e:
        config_from_toml("[scenario.waves]\nhs = 0.5\nperiod = 5.0\n", source="sea.toml")
    assert "period" in str(e.value)
    assert e.value.line == 3


@pytest.fixture(scope="module")
def case3(tmp_path_factory) -> Path:
    cwd = tmp_path_factory.mktemp("case3")
    proc = _cli("simulate", "--case", "3", "--duration", "120", cwd=cwd)
    # A 120 s time limit ends the survey early (exit status 4); the files are written all the same.
    assert proc.returncode == EXIT_TIME_LIMIT, proc.stderr
    return cwd / "blucy-out"


def test_case3_writes_the_environment_figure_and_logs_the_sea(case3):
    assert (case3 / "environment.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = np.load(case3 / "case_3.npz")
    current, waves = data["current"], data["wave_velocity"]
    speed = np.hypot(current[:, 0], current[:, 1])
    # Gauss-Markov speed within [0.1, 0.3] m/s at 5 m; the power law gives up to 2^(1/7) more at the surface.
    assert speed.min() >= 0.1 - 1e-9
    assert speed.max() <= 0.3 * 2 ** (1 / 7) + 1e-9
    assert np.std(np.linalg.norm(waves, axis=1)) > 0.01
    header = (case3 / "case_3.csv").read_text().splitlines()[0].split(",")
    names = {f"{v}_{c} [m/s]" for v in ("current", "wave") for c in "ned"}
    assert names <= set(header)
    assert json.loads((case3 / "metrics.json").read_text())["case_3"]["metrics"]["duration"] > 0


def test_current_and_waves_options_reach_the_run(tmp_path):
    proc = _cli(
        "simulate",
        "--case",
        "1",
        "--current",
        "0.15@45",
        "--waves",
        "0.4,4.5,90",
        "--duration",
        "20",
        "--no-plots",
        cwd=tmp_path,
    )
    assert proc.returncode == EXIT_TIME_LIMIT, proc.stderr  # 20 s of the survey, then the time limit
    doc = tomllib.loads((tmp_path / "blucy-out" / "case_1_config.toml").read_text())
    assert doc["scenario"]["current"]["speed"] == 0.15
    assert doc["scenario"]["waves"] == {
        **doc["scenario"]["waves"],
        "hs": 0.4,
        "tp": 4.5,
        "direction_deg": 90.0,
    }
    bad = _cli("simulate", "--current", "fast", cwd=tmp_path)
    assert bad.returncode == 2 and "--current" in bad.stderr and "Traceback" not in bad.stderr


def test_montecarlo_draws_a_sea_state_per_run_and_resimulates_it():
    mc = blucy.montecarlo(runs=3, threads=1, random_waves=(0.5, 4.0, 6.0), random_current=0.2, case=3)
    assert len(mc) == 3
    hs = set()
    for seed in mc.seeds:
        cfg = blucy._core.montecarlo_run_config(
            mc.config, int(seed), random_current=0.2, random_waves=(0.5, 4.0, 6.0)
        )
        waves = tomllib.loads(cfg.to_toml())["scenario"]["waves"]
        assert 0.0 <= waves["hs"] <= 0.5 and 4.0 <= waves["tp"] <= 6.0
        hs.add(waves["hs"])
    assert len(hs) == 3
    again = mc.resimulate(int(mc.seeds[0]))
    assert math.isclose(again.metrics()["xte_rms_straight"], mc["xte_rms_straight"][0], rel_tol=0, abs_tol=0)
    with pytest.raises(ParameterError):
        blucy.montecarlo(runs=1, random_waves=(0.5, 6.0, 4.0))
