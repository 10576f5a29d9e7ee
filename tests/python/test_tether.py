"""The tether from Python and the command line: --tether, [scenario.tether], its log columns and figure."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from conftest import blucy_cli

import blucy
from blucy.config import apply_overrides, case_config, config_from_toml
from blucy.errors import ConfigError, MissionError, ParameterError
from blucy.schema import SIGNALS, header

_cli = blucy_cli


def test_tether_override_switches_on_the_configured_cable():
    cfg = apply_overrides(config_from_toml("[scenario.tether.cable]\nlength = 120.0\n"), tether=True)
    doc = tomllib.loads(cfg.to_toml())["scenario"]["tether"]
    assert doc["enabled"] is True
    assert doc["cable"]["length"] == 120.0
    assert tomllib.loads(case_config(1).to_toml())["scenario"]["tether"]["enabled"] is False


def test_the_tether_columns_have_names_and_units():
    assert header("tether_n") == "tether_n [N]"
    assert header("N_tether") == "N_tether [N·m]"
    assert header("d_tether_r") == "d_tether_r [rad/s²]"
    assert SIGNALS["tether_d"].column == "tether_force"


@pytest.mark.parametrize(
    ("text", "field", "line"),
    [
        ("[scenario.tether]\nenabled = true\n[scenario.tether.cable]\nsegments = 1\n", "segments", 4),
        ("[scenario.tether]\nenabled = true\nlenght = 150.0\n", "lenght", 3),
        ('[scenario.tether]\n\nattachment = "boat"\n', "attachment", 3),
        ("[scenario.tether]\nvessel_velocity = [0.0, 0.1, 0.0]\n", "vessel_velocity", 2),
    ],
)
def test_bad_tether_input_names_the_field_file_and_line(text, field, line):
    with pytest.raises((ConfigError, ParameterError)) as e:
        config_from_toml(text, source="tether.toml")
    msg = str(e.value)
    assert field in msg and "tether.toml" in msg, msg
    assert e.value.line == line, msg


def test_a_survey_out_of_the_cables_reach_is_refused():
    cfg = config_from_toml("[scenario.tether]\nenabled = true\n[scenario.tether.cable]\nlength = 60.0\n")
    with pytest.raises(MissionError) as e:
        blucy.simulate(config=cfg)
    assert "scenario.tether.cable.length" in str(e.value)


def test_a_tethered_run_keeps_shapes_and_is_deterministic():
    cfg = apply_overrides(case_config(2), tether=True, current=(0.2, 90.0), duration=150.0)
    a = blucy.simulate(config=cfg)
    b = blucy.simulate(config=cfg)
    for name in ("eta", "tether_force", "tether_tau", "d_tether", "estimate"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    times, nodes = a.tether_shapes
    assert times[0] == 0.0 and times[-1] == pytest.approx(a.t[-1])
    assert nodes.shape == (len(times), 21, 3)
    # The vehicle's end of the cable follows the vehicle (within the attachment point's offset).
    assert np.linalg.norm(nodes[-1, -1] - a.eta[-1, :3]) < 1.0
    assert blucy.simulate(config=case_config(1), duration=5.0).tether_shapes is None


def test_simulate_tether_runs_end_to_end_from_the_cli(tmp_path):
    proc = _cli("simulate", "--case", "1", "--tether", "--duration", "200", cwd=tmp_path)
    # A 200 s time limit ends the survey early (exit status 4); the files are written all the same.
    assert proc.returncode == 4, proc.stderr
    out = tmp_path / "blucy-out"
    assert (out / "tether.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    head = (out / "case_1.csv").read_text().splitlines()[0].split(",")
    assert {"tether_n [N]", "tether_e [N]", "tether_d [N]", "X_tether [N]", "d_tether_u [m/s²]"} <= set(head)
    data = np.load(out / "case_1.npz")
    assert np.linalg.norm(data["tether_force"], axis=1).max() > 0.5
    assert tomllib.loads((out / "case_1_config.toml").read_text())["scenario"]["tether"]["enabled"] is True
    bad = tmp_path / "bad.toml"
    bad.write_text("[scenario.tether]\nenabled = true\n\n[scenario.tether.cable]\ndiameter = -1.0\n")
    proc = _cli("simulate", "--config", str(bad), "--tether", "--no-plots", cwd=tmp_path)
    assert proc.returncode == 2
    assert "scenario.tether.cable.diameter" in proc.stderr and "bad.toml" in proc.stderr, proc.stderr
