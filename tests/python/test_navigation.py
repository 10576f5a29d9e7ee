"""Flying on the navigation filter's estimate: the ``sensors`` option, the log's estimate columns, the
navigation metrics, the command line's ``--sensors``."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from conftest import blucy_cli

import blucy
from blucy import ConfigError


@pytest.fixture(scope="module")
def pair() -> tuple[blucy.SimulationResult, blucy.SimulationResult]:
    """The first 120 s of Case 1 on the truth and on the typical sensors."""
    return (
        blucy.simulate(case=1, duration=120.0),
        blucy.simulate(case=1, duration=120.0, sensors="typical"),
    )


def test_ideal_is_the_truth_and_typical_is_an_estimate(pair):
    ideal, typical = pair
    assert np.array_equal(ideal.eta_nav, ideal.eta) and np.array_equal(ideal.nu_nav, ideal.nu)
    assert ideal.metrics()["nav_position_rms"] == 0.0
    err = np.linalg.norm(typical.eta_nav[:, :3] - typical.eta[:, :3], axis=1)
    m = typical.metrics()
    # An estimate, not the truth, and a good one: a few centimetres to decimetres.
    assert 0.0 < m["nav_position_rms"] < 0.5
    assert np.max(err[typical.t > 20.0]) < 1.5
    assert 0.0 < m["nav_velocity_rms"] < 0.02
    assert m["rpm_chatter"] > ideal.metrics()["rpm_chatter"]
    assert "x_nav" in typical.flat_names() and "r_nav" in typical.flat_names()


def test_sensors_are_seeded(pair):
    _, typical = pair
    again = blucy.simulate(case=1, duration=120.0, sensors="typical")
    assert np.array_equal(again.eta_nav, typical.eta_nav)
    other = blucy.simulate(case=1, duration=120.0, sensors="typical", seed=2)
    assert not np.array_equal(other.eta_nav, typical.eta_nav)


def test_bad_suite_names_the_field():
    with pytest.raises(ConfigError) as info:
        blucy.simulate(case=1, duration=1.0, sensors="perfect")
    assert info.value.field == "scenario.sensors.suite"


def test_cli_sensors_option(tmp_path):
    args = ["simulate", "--case", "1", "--sensors", "typical", "--duration", "30", "--no-plots", "--json"]
    proc = blucy_cli(*args, cwd=tmp_path)
    assert proc.returncode != 2, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["case_1"]["metrics"]["nav_position_rms"] > 0.0
    cfg = tomllib.loads((tmp_path / "blucy-out" / "case_1_config.toml").read_text())
    assert cfg["scenario"]["sensors"]["suite"] == "typical"
