"""Completion in 3-D seen from Python and the command line: the last waypoint at its depth, each leg flown
at its depth, and the per-leg errors in the result, ``metrics.json``, the ``.npz`` and ``lines.csv``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import blucy_cli

import blucy
from blucy import export
from blucy.cli import EXIT_BAD_INPUT, EXIT_TIME_LIMIT
from blucy.config import config_from_toml
from blucy.errors import ConfigError, ParameterError
from blucy.results import SimulationResult

TO_THE_SURFACE = [[0.0, 0.0, 6.0], [40.0, 0.0, 6.0], [46.0, 0.0, 0.0]]
DEEP = [[0.0, 0.0, 0.0], [10.0, 0.0, 10.0], [60.0, 0.0, 10.0], [60.0, 10.0, 10.0], [10.0, 10.0, 10.0]]


_cli = blucy_cli


def _strict(text: str) -> object:
    def refuse(name: str) -> object:
        raise AssertionError(f"non-RFC 8259 constant {name}")

    return json.loads(text, parse_constant=refuse)


def test_a_mission_ending_at_the_surface_completes_at_the_surface():
    res = blucy.simulate(blucy.Mission(TO_THE_SURFACE, name="up"), case=1)
    assert res.status.kind == "completed", res.status
    tol = float(config_from_toml("").to_toml().split("depth_acceptance = ")[1].split()[0])
    assert abs(res.eta[-1, 2]) <= tol


def test_legs_are_flown_at_their_depth_and_reported():
    mission = blucy.Mission(DEEP, name="deep")
    res = blucy.simulate(mission, case=1)
    assert res.status.completed, res.status
    legs = res.legs()
    assert [leg["leg"] for leg in legs] == list(range(len(DEEP) - 1))
    first_line = legs[1]
    assert first_line["samples"] > 100 and first_line["depth_max"] < 0.1, first_line
    shallow = blucy.simulate(mission, config=config_from_toml("[guidance]\ndepth_first = false\n"), case=1)
    assert shallow.legs()[1]["depth_max"] > 3.0, shallow.legs()[1]
    # One definition: lines.csv reports the core's per-leg errors.
    for row, leg in zip(export.line_report(res, mission), legs, strict=True):
        for ours, core in (("depth_err_rms_m", "depth_rms"), ("xte_max_m", "xte_max")):
            assert row[ours] == leg[core] or (math.isnan(row[ours]) and math.isnan(leg[core]))


def test_legs_survive_the_npz_and_reach_metrics_json(tmp_path):
    res = blucy.simulate(blucy.Mission(DEEP, name="deep"), case=1, duration=120.0)
    res.to_npz(tmp_path / "r.npz")
    back = SimulationResult.from_npz(tmp_path / "r.npz")
    assert [leg["leg"] for leg in back.legs()] == [leg["leg"] for leg in res.legs()]
    np.testing.assert_array_equal(
        [leg["depth_rms"] for leg in back.legs()], [leg["depth_rms"] for leg in res.legs()]
    )
    (tmp_path / "m.toml").write_text(blucy.Mission(DEEP, name="deep").to_toml())
    proc = _cli(
        "simulate",
        "--case",
        "1",
        "--mission",
        "m.toml",
        "--duration",
        "60",
        "--no-plots",
        "--out",
        "o",
        cwd=tmp_path,
    )
    assert proc.returncode == EXIT_TIME_LIMIT, proc.stderr
    doc = _strict((tmp_path / "o" / "metrics.json").read_text())
    legs = doc["case_1"]["legs"]
    assert len(legs) == len(DEEP) - 1
    # Legs not reached in 60 s have no samples: null, not NaN.
    assert legs[-1]["samples"] == 0 and legs[-1]["depth_rms"] is None


def test_arriving_off_depth_is_a_time_limit_that_says_so(tmp_path):
    (tmp_path / "up.toml").write_text(blucy.Mission(TO_THE_SURFACE, name="up").to_toml())
    (tmp_path / "slow.toml").write_text("[guidance]\nw_max = 0.002\n")
    proc = _cli(
        "simulate",
        "--case",
        "1",
        "--mission",
        "up.toml",
        "--config",
        "slow.toml",
        "--duration",
        "200",
        "--no-plots",
        "--out",
        "o",
        cwd=tmp_path,
    )
    assert proc.returncode == EXIT_TIME_LIMIT, proc.stderr
    assert "last waypoint horizontally" in proc.stderr.replace("\n", " ")


@pytest.mark.parametrize(
    ("text", "error", "fragment"),
    [
        ("[guidance]\ndepth_acceptance = 0\n", ParameterError, "guidance.depth_acceptance"),
        ("[guidance]\ndepth_acceptance = -1\n", ParameterError, "guidance.depth_acceptance"),
        ("[guidance]\ndepth_acceptance = nan\n", ParameterError, "guidance.depth_acceptance"),
        ("[guidance]\ndepth_acceptance = inf\n", ParameterError, "guidance.depth_acceptance"),
        ('[guidance]\ndepth_first = "yes"\n', ConfigError, "depth_first"),
        ("[guidance]\ndepth_first = 1\n", ConfigError, "depth_first"),
    ],
)
def test_bad_depth_settings_are_refused_naming_the_field(text, error, fragment):
    with pytest.raises(error) as info:
        config_from_toml(text)
    assert fragment in str(info.value)


def test_bad_depth_settings_on_the_command_line_are_exit_2(tmp_path):
    (tmp_path / "c.toml").write_text("[guidance]\ndepth_acceptance = 0\n")
    proc = _cli("simulate", "--case", "1", "--config", "c.toml", "--no-plots", "--out", "o", cwd=tmp_path)
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "c.toml" in proc.stderr and "guidance.depth_acceptance" in proc.stderr
    assert "Traceback" not in proc.stderr
