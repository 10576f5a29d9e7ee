"""Bad input is refused with a clear, located error.

One table of malformed inputs across missions, vehicles, run configurations and arrays, each with the
exception class it must raise, a fragment of its message and, for TOML files, the line it must name; a
sample of them through the command line (one line on stderr, exit status 2); and fuzzing of the mission
and configuration loaders with random text and random TOML documents: the only outcomes allowed are
success and a :class:`blucy.BlucyError`.

The number of hypothesis examples comes from the profile of ``conftest.py`` (``BLUCY_HYPOTHESIS_PROFILE``).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from conftest import blucy_cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import blucy
from blucy import BlucyError, Config, ConfigError, Mission, MissionError, ParameterError, Vehicle
from blucy._toml import MAX_FILE_BYTES, find_line, key_at_line
from blucy.config import config_from_toml, load_config, load_vehicle, parse_thruster_failure

VEHICLE_TOML = Vehicle.default_toml()
LINES = VEHICLE_TOML.splitlines()


def _vline(prefix: str, occurrence: int = 0) -> int:
    """1-based line of the ``occurrence``-th line of the default vehicle file that starts with ``prefix``."""
    hits = [i for i, line in enumerate(LINES, start=1) if line.startswith(prefix)]
    return hits[occurrence]


def _vehicle(old: str, new: str, count: int = 1) -> str:
    """The default vehicle file with ``old`` replaced by ``new`` (``count`` times, -1: all)."""
    assert old in VEHICLE_TOML, old
    return VEHICLE_TOML.replace(old, new, count)


@dataclass(frozen=True)
class Bad:
    """One malformed input."""

    kind: str  # "mission", "vehicle", "config" (TOML text written to a file) or "call" (a callable)
    content: str | bytes | Callable[[], Any]
    exc: type[BaseException]
    fragment: str
    line: int | None = None
    field: str | None = None


_GEO = 'frame = "geodetic"\n'
_ORIGIN = "\n[origin]\nlatitude = 45.7\nlongitude = 13.7\n"
_OK_WP = "waypoints = [[0, 0, 0], [10, 0, 1]]\n"

CASES: dict[str, Bad] = {
    # ------------------------------------------------------------------ missions
    "mission-empty": Bad("mission", "", MissionError, "the file is empty"),
    "mission-blank": Bad("mission", "\n  \n\t\n", MissionError, "the file is empty"),
    "mission-not-toml": Bad("mission", "just some words\n", ConfigError, "TOML syntax error", line=1),
    "mission-syntax-line-3": Bad(
        "mission", 'name = "a"\n\nwaypoints = [[0, 0, 0], [1, 0]\n', ConfigError, "TOML syntax error", line=3
    ),
    "mission-binary": Bad("mission", bytes(range(256)) * 4, ConfigError, "not UTF-8"),
    "mission-nul-bytes": Bad("mission", b"\x00\x00\x00\x00", ConfigError, "TOML syntax error", line=1),
    "mission-too-large": Bad(
        "mission", "#" * (blucy.mission.MAX_FILE_BYTES + 1), ConfigError, "file too large"
    ),
    "mission-one-waypoint": Bad(
        "mission", "waypoints = [[0, 0, 0]]\n", MissionError, "at least two waypoints", 1, "waypoints"
    ),
    "mission-no-waypoints": Bad("mission", 'name = "x"\n', MissionError, "missing", field="waypoints"),
    "mission-repeated": Bad(
        "mission",
        "waypoints = [\n  [0, 0, 0],\n  [10, 0, 1],\n  [10, 0, 1],\n]\n",
        MissionError,
        "zero-length segment",
        3,
        "waypoints",
    ),
    "mission-vertical": Bad(
        "mission", "waypoints = [[0, 0, 0],\n  [0, 0, 5]]\n", MissionError, "purely vertical", 1, "waypoints"
    ),
    "mission-nan": Bad(
        "mission", "waypoints = [[0, 0, 0],\n  [nan, 0, 1]]\n", MissionError, "finite", 2, "waypoints"
    ),
    "mission-inf": Bad(
        "mission", "waypoints = [[0, 0, 0],\n  [10, -inf, 1]]\n", MissionError, "finite", 2, "waypoints"
    ),
    "mission-huge-integer": Bad(
        "mission", f"waypoints = [[0, 0, 0], [{10**400}, 0, 1]]\n", MissionError, "too large", 1, "waypoints"
    ),
    "mission-above-surface": Bad(
        "mission", "waypoints = [[0, 0, 0],\n  [10, 0, -2]]\n", MissionError, "above the surface", 2
    ),
    "mission-latitude": Bad(
        "mission",
        _GEO + "waypoints = [\n  [45.7, 13.7, 0],\n  [91.0, 13.7, 1],\n]\n" + _ORIGIN,
        MissionError,
        "latitude 91.0 outside [-90, 90]",
        4,
    ),
    "mission-longitude": Bad(
        "mission",
        _GEO + "waypoints = [\n  [45.7, 13.7, 0],\n  [45.7, -181.0, 1],\n]\n" + _ORIGIN,
        MissionError,
        "longitude -181.0 outside [-180, 180]",
        4,
    ),
    "mission-geodetic-depth": Bad(
        "mission",
        _GEO + "waypoints = [\n  [45.7, 13.7, 0],\n  [45.71, 13.7, -1],\n]\n" + _ORIGIN,
        MissionError,
        "above the surface",
        4,
    ),
    "mission-origin-latitude": Bad(
        "mission",
        _GEO
        + "waypoints = [[45.7, 13.7, 0], [45.71, 13.7, 1]]\n[origin]\nlatitude = 123.0\nlongitude = 13.7\n",
        MissionError,
        "latitude 123.0",
        4,
        "origin.latitude",
    ),
    "mission-origin-missing": Bad(
        "mission",
        'name = "x"\n' + _GEO + "waypoints = [[45.7, 13.7, 0], [45.71, 13.7, 1]]\n",
        MissionError,
        "needs an [origin] table",
        2,
        "origin",
    ),
    "mission-origin-key-missing": Bad(
        "mission", _OK_WP + "[origin]\nlatitude = 45.0\n", MissionError, "missing", field="origin.longitude"
    ),
    "mission-unknown-key": Bad(
        "mission", _OK_WP + 'colour = "red"\n', ConfigError, "unknown key", 2, "colour"
    ),
    "mission-unknown-origin-key": Bad(
        "mission",
        _OK_WP + "[origin]\nlatitude = 1.0\nlongitude = 2.0\naltitude = 3.0\n",
        ConfigError,
        "unknown key",
        5,
        "origin.altitude",
    ),
    "mission-waypoints-string": Bad(
        "mission", 'waypoints = "north"\n', ConfigError, "array of [x, y, z]", 1, "waypoints"
    ),
    "mission-waypoint-pair": Bad(
        "mission",
        "waypoints = [\n  [0, 0, 0],\n  [1, 0],\n]\n",
        ConfigError,
        "three numbers",
        3,
        "waypoints",
    ),
    "mission-waypoint-bool": Bad(
        "mission", "waypoints = [[0, 0, 0], [1, true, 0]]\n", ConfigError, "three numbers", 1
    ),
    "mission-name-type": Bad("mission", "name = 3\n" + _OK_WP, ConfigError, "must be a str", 1, "name"),
    "mission-frame": Bad("mission", 'frame = "ecef"\n' + _OK_WP, MissionError, "'local' or 'geodetic'", 1),
    "mission-origin-type": Bad("mission", _OK_WP + "origin = 5\n", ConfigError, "must be a table", 2),
    # ------------------------------------------------------------------ vehicles
    "vehicle-mass-zero": Bad(
        "vehicle", _vehicle("mass = 100.0", "mass = 0.0"), ParameterError, "must be positive", _vline("mass")
    ),
    "vehicle-mass-negative": Bad(
        "vehicle", _vehicle("mass = 100.0", "mass = -5.0"), ParameterError, "must be positive", _vline("mass")
    ),
    "vehicle-mass-nan": Bad(
        "vehicle", _vehicle("mass = 100.0", "mass = nan"), ParameterError, "finite", _vline("mass"), "mass"
    ),
    "vehicle-inertia": Bad(
        "vehicle",
        _vehicle("inertia = [8.0, 15.0, 17.0]", "inertia = [8.0, 0.0, 17.0]"),
        ParameterError,
        "inertia[1]: must be positive",
        _vline("inertia"),
    ),
    "vehicle-m-not-pd": Bad(
        "vehicle",
        _vehicle("added_mass = [-10.0, -70.0, -100.0", "added_mass = [-10.0, -70.0, 500.0"),
        ParameterError,
        "not positive definite",
        _vline("added_mass"),
    ),
    "vehicle-zero-direction": Bad(
        "vehicle",
        _vehicle("direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.0, 0.0]"),
        ParameterError,
        "thrusters.direction[2]: must not be the zero vector",
        _vline("direction", 2),
    ),
    "vehicle-no-heave": Bad(
        "vehicle",
        _vehicle("direction = [0.0, 0.0, 1.0]", "direction = [1.0, 0.0, 0.0]", -1),
        ParameterError,
        "cannot produce surge force X, heave force Z and yaw moment N",
        _vline("[[thrusters]]"),
    ),
    "vehicle-nothing-allocated": Bad(
        "vehicle",
        _vehicle("allocate = true", "allocate = false", -1),
        ParameterError,
        "cannot produce surge force X",
    ),
    "vehicle-max-rpm": Bad(
        "vehicle",
        _vehicle("max_rpm = 1800.0", "max_rpm = 0.0"),
        ParameterError,
        "thrusters.max_rpm[0]: must be positive",
        _vline("max_rpm"),
    ),
    "vehicle-max-rpm-4th": Bad(
        "vehicle",
        VEHICLE_TOML.replace("max_rpm = 1800.0", "max_rpm = 1800.00", 3).replace(
            "max_rpm = 1800.0\n", "max_rpm = -1.0\n", 1
        ),
        ParameterError,
        "thrusters.max_rpm[3]",
        _vline("max_rpm", 3),
    ),
    "vehicle-time-constant": Bad(
        "vehicle",
        _vehicle("time_constant = 0.1", "time_constant = 0.0"),
        ParameterError,
        "thrusters.time_constant[0]: must be positive",
        _vline("time_constant"),
    ),
    "vehicle-unknown-key": Bad(
        "vehicle",
        _vehicle("mass = 100.0", "mass = 100.0\ncolour = 1"),
        ConfigError,
        "unknown field `colour`",
        _vline("mass") + 1,
        "colour",
    ),
    "vehicle-unknown-thruster-key": Bad(
        "vehicle",
        _vehicle("spin = -1.0", "spin = -1.0\nblades = 5"),
        ConfigError,
        "unknown field `blades`",
        _vline("spin", 1) + 1,
        "thrusters.blades",
    ),
    "vehicle-wrong-type": Bad(
        "vehicle",
        _vehicle("rho = 1025.0", 'rho = "salty"'),
        ConfigError,
        "invalid type: string",
        _vline("rho"),
        "rho",
    ),
    "vehicle-five-thrusters": Bad(
        "vehicle",
        VEHICLE_TOML[: VEHICLE_TOML.rindex("[[thrusters]]")],
        ParameterError,
        "thrusters: expected 6 values, got 5",
    ),
    # ------------------------------------------------------------------ run configurations
    "config-k1": Bad(
        "config",
        "[controller.naismc]\n\nk1 = [3.0, 0.0, 3.0]\n",
        ParameterError,
        "controller.naismc.k1[1]: must be positive",
        3,
    ),
    "config-k1-dotted-key": Bad(
        "config",
        "[controller]\nkind = 'naismc'\nnaismc.k1 = [3.0, 3.0, -1.0]\n",
        ParameterError,
        "k1[2]: must be positive",
        3,
    ),
    "config-lambda1-inline-table": Bad(
        "config",
        "[controller]\nismc = { k1 = [1.0, 1.0, 1.0], lambda1 = [0.0, 1.0, 1.0] }\n",
        ParameterError,
        "controller.ismc.lambda1[0]",
        2,
    ),
    "config-gamma": Bad(
        "config", "[controller.naismc]\ngamma = -1.0\n", ParameterError, "must be positive", 2
    ),
    "config-pid-gain": Bad(
        "config", "[controller.pid]\nheading_kd = 0.0\n", ParameterError, "controller.pid.heading_kd", 2
    ),
    "config-epsilon-zero": Bad(
        "config",
        "[controller.naismc]\nepsilon = [0.02, 0.02, 0.0]\n",
        ParameterError,
        "controller.naismc.epsilon[2]: must be positive",
        2,
    ),
    "config-ismc-epsilon": Bad(
        "config",
        "[controller.ismc]\nepsilon = [-0.1, 0.02, 0.02]\n",
        ParameterError,
        "controller.ismc.epsilon[0]",
        2,
    ),
    "config-lookahead": Bad(
        "config", "[guidance]\nlookahead = 0.0\n", ParameterError, "guidance.lookahead: must be positive", 2
    ),
    "config-u-d": Bad("config", "[guidance]\nu_d = -0.5\n", ParameterError, "guidance.u_d", 2),
    "config-dt-zero": Bad("config", "[sim]\ndt = 0.0\n", ParameterError, "sim.dt: must be positive", 2),
    "config-dt-above-control-period": Bad(
        "config",
        "[sim]\ncontrol_period = 0.05\ndt = 0.1\n",
        ParameterError,
        "larger than sim.control_period",
        3,
    ),
    "config-duration": Bad(
        "config", "[sim]\nduration = -10.0\n", ParameterError, "sim.duration: must be positive", 2
    ),
    "config-duration-inf": Bad("config", "[sim]\nduration = inf\n", ParameterError, "finite", 2),
    "config-rbf-no-nodes": Bad(
        "config", "[controller.naismc.rbf]\nnodes = [5, 5, 0]\n", ParameterError, "RBF grid has no nodes", 2
    ),
    "config-envelope": Bad("config", "[sim.envelope]\nmax_pitch_deg = 95.0\n", ParameterError, "below 90", 2),
    "config-unknown-key": Bad(
        "config", "[sim]\ndt = 0.05\nwarp = 9\n", ConfigError, "unknown field `warp`", 3, "sim.warp"
    ),
    "config-unknown-table": Bad(
        "config", "[simulation]\ndt = 0.05\n", ConfigError, "unknown field `simulation`", 1, "simulation"
    ),
    "config-wrong-type": Bad(
        "config", '[sim]\n\n\ndt = "fast"\n', ConfigError, "invalid type: string", 4, "sim.dt"
    ),
    "config-wrong-kind": Bad(
        "config", '[controller]\nkind = "lqr"\n', ConfigError, "unknown variant `lqr`", 2, "controller.kind"
    ),
    "config-negative-seed": Bad("config", "[sim]\nseed = -1\n", ConfigError, "expected u64", 2, "sim.seed"),
    "config-syntax": Bad("config", "[sim\ndt = 0.05\n", ConfigError, "expected `]`", 1),
    "config-binary": Bad("config", b"\xff\xfe\x00garbage", ConfigError, "not UTF-8"),
    "config-too-large": Bad("config", "#" * (MAX_FILE_BYTES + 1), ConfigError, "file too large"),
    "config-failure-thruster": Bad(
        "config",
        "[[scenario.thruster_failures]]\nthruster = 7\ntime = 10.0\nmode = 'dead'\n",
        ParameterError,
        "thruster number 1..=6",
        2,
    ),
    "config-failure-thruster-0": Bad(
        "config",
        "[[scenario.thruster_failures]]\nthruster = 0\ntime = 10.0\nmode = 'dead'\n",
        ParameterError,
        "1-based",
        2,
    ),
    "config-failure-second-time": Bad(
        "config",
        "[[scenario.thruster_failures]]\nthruster = 1\ntime = 10.0\nmode = 'dead'\n"
        "[[scenario.thruster_failures]]\nthruster = 2\ntime = -1.0\nmode = 'dead'\n",
        ParameterError,
        "must not be negative",
    ),
    "config-failure-mode": Bad(
        "config",
        "[[scenario.thruster_failures]]\nthruster = 1\ntime = 10.0\nmode = 'tired'\n",
        ConfigError,
        "unknown variant `tired`",
        4,
        "scenario.thruster_failures.mode",
    ),
    # ------------------------------------------------------------------ arrays from Python
    "array-x-short": Bad(
        "call", lambda: Vehicle.default().derivative(np.zeros(11), np.zeros(6)), ParameterError, "shape (12,)"
    ),
    "array-x-2d": Bad(
        "call", lambda: Vehicle.default().derivative(np.zeros((2, 6)), np.zeros(6)), ParameterError, "[2, 6]"
    ),
    "array-x-float32": Bad(
        "call",
        lambda: Vehicle.default().derivative(np.zeros(12, np.float32), np.zeros(6)),
        ParameterError,
        "dtype float32",
    ),
    "array-tau-int": Bad(
        "call",
        lambda: Vehicle.default().derivative(np.zeros(12), np.zeros(6, np.int64)),
        ParameterError,
        "dtype int64",
        field="tau",
    ),
    "array-x-nan": Bad(
        "call",
        lambda: Vehicle.default().derivative(np.r_[np.zeros(11), np.nan], np.zeros(6)),
        ParameterError,
        "element 11 is not finite",
    ),
    "array-x-strings": Bad(
        "call",
        lambda: Vehicle.default().derivative("abcdefghijkl", np.zeros(6)),
        ParameterError,
        "expected a sequence of 12 numbers",
        field="x",
    ),
    "array-rk4-current": Bad(
        "call",
        lambda: Vehicle.default().rk4_step(np.zeros(12), np.zeros(6), np.zeros(2)),
        ParameterError,
        "shape (3,)",
        field="current",
    ),
    "array-rk4-tau-inf": Bad(
        "call",
        lambda: Vehicle.default().rk4_step(np.zeros(12), [0.0, 0.0, math.inf, 0.0, 0.0, 0.0]),
        ParameterError,
        "element 2 is not finite",
    ),
    "array-rk4-dt": Bad(
        "call",
        lambda: Vehicle.default().rk4_step(np.zeros(12), np.zeros(6), dt=0.0),
        ParameterError,
        "must be a positive finite number",
        field="dt",
    ),
    "array-waypoints-shape": Bad(
        "call",
        lambda: blucy._core.simulate(np.zeros((3, 2)), Vehicle.default(), Config.case1()),
        ParameterError,
        "shape (n, 3)",
    ),
    "array-waypoints-float32": Bad(
        "call",
        lambda: blucy._core.simulate(np.zeros((3, 3), np.float32), Vehicle.default(), Config.case1()),
        ParameterError,
        "dtype float32",
    ),
    "array-waypoints-nan": Bad(
        "call",
        lambda: blucy._core.simulate(
            np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 1.0]]), Vehicle.default(), Config.case1()
        ),
        MissionError,
        "non-finite",
    ),
    "array-mission-3d": Bad(
        "call", lambda: Mission(np.zeros((2, 3, 1))), MissionError, "shape (n, 3)", field="waypoints"
    ),
    "array-mission-strings": Bad(
        "call", lambda: Mission([["a", "b", "c"], ["d", "e", "f"]]), MissionError, "array of numbers"
    ),
    "array-mission-ragged": Bad(
        "call", lambda: Mission([[0.0, 0.0, 0.0], [1.0, 2.0]]), MissionError, "array of numbers"
    ),
    "array-mission-inf": Bad(
        "call", lambda: Mission([[0.0, 0.0, 0.0], [1.0, np.inf, 0.0]]), MissionError, "finite"
    ),
    # There is no waypoint limit; a bad waypoint deep in a long mission is still named by its index.
    "array-simulate-long-repeated": Bad(
        "call",
        lambda: blucy.simulate(
            np.repeat(np.cumsum(np.ones((5000, 3)), axis=0), [1] * 3999 + [2] + [1] * 1000, 0)
        ),
        MissionError,
        "waypoints[3999]: repeated waypoint",
    ),
    # ------------------------------------------------------------------ overrides and options
    "override-dt": Bad(
        "call", lambda: blucy.apply_overrides(Config.case1(), dt=-1.0), ParameterError, "sim.dt"
    ),
    "override-controller": Bad(
        "call", lambda: blucy.apply_overrides(Config.case1(), controller="lqr"), ConfigError, "naismc"
    ),
    "fail-thruster-index": Bad(
        "call",
        lambda: parse_thruster_failure("9@10"),
        ConfigError,
        "thruster number 9",
        field="--fail-thruster",
    ),
    "fail-thruster-syntax": Bad(
        "call", lambda: parse_thruster_failure("1:10"), ConfigError, "expected N@T", field="--fail-thruster"
    ),
    "fail-thruster-stuck": Bad(
        "call", lambda: parse_thruster_failure("1@10:stuck=fast"), ConfigError, "expected N@T"
    ),
    "fail-thruster-time": Bad("call", lambda: parse_thruster_failure("1@-5"), ConfigError, "failure time"),
}

_NAMES = {"mission": "mission.toml", "vehicle": "vehicle.toml", "config": "run.toml"}


def _write(tmp_path: Path, bad: Bad) -> Path:
    path = tmp_path / _NAMES[bad.kind]
    content = bad.content
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        assert isinstance(content, str)
        path.write_text(content, encoding="utf-8")
    return path


_LOADERS: dict[str, Callable[[Path], Any]] = {
    "mission": Mission.load,
    "vehicle": load_vehicle,
    "config": load_config,
}


def test_the_table_is_large_and_covers_every_kind():
    kinds = [bad.kind for bad in CASES.values()]
    assert len(CASES) >= 40
    for kind in ("mission", "vehicle", "config", "call"):
        assert kinds.count(kind) >= 8, kind


@pytest.mark.parametrize("name", list(CASES))
def test_malformed_input_is_refused_clearly(name, tmp_path):
    bad = CASES[name]
    if bad.kind == "call":
        assert callable(bad.content)
        with pytest.raises(bad.exc) as info:
            bad.content()
        path = None
    else:
        path = _write(tmp_path, bad)
        with pytest.raises(bad.exc) as info:
            _LOADERS[bad.kind](path)
    err = info.value
    assert isinstance(err, BlucyError)
    msg = str(err)
    assert bad.fragment in msg, msg
    # One line, whatever the parser said.
    assert "\n" not in msg, msg
    if path is not None:
        assert err.file == str(path)
        assert msg.startswith(str(path)), msg
    if bad.line is not None:
        assert err.line == bad.line, msg
        assert f"{path}:{bad.line}: " in msg, msg
    if bad.field is not None:
        assert err.field == bad.field, msg


def test_errors_derive_from_value_error_where_the_input_is_at_fault():
    for cls in (ConfigError, MissionError, ParameterError):
        assert issubclass(cls, BlucyError)
        assert issubclass(cls, ValueError)
    assert issubclass(blucy.SimulationError, BlucyError)
    assert not issubclass(blucy.SimulationError, ValueError)


def test_rust_parser_errors_carry_the_line_without_a_file():
    with pytest.raises(ConfigError) as info:
        Config.from_toml("[sim]\n\nwarp = 1\n")
    assert info.value.line == 3
    assert "\n" not in str(info.value)
    with pytest.raises(ConfigError) as info:
        Vehicle.from_toml("mass = [1]\n")
    assert info.value.line == 1


def test_overrides_name_no_line_of_the_generated_document():
    with pytest.raises(ParameterError) as info:
        blucy.apply_overrides(Config.case1(), duration=0.0)
    assert info.value.line is None
    assert info.value.field == "sim.duration"


# ---------------------------------------------------------------------- key lines
def test_find_line_and_key_at_line_agree():
    text = (
        "[controller]\n"
        "kind = 'naismc'\n"
        "naismc.k1 = [1.0, 2.0, 3.0]\n"
        "pid = { surge_kp = 1.0, depth_kd = 2.0 }\n"
        "\n"
        "[controller.ismc]\n"
        "k1 = [\n"
        "  1.0,\n"
        "  2.0,\n"
        "  3.0,\n"
        "]\n"
        "[[thrusters]]\n"
        "max_rpm = 1.0\n"
        "[[thrusters]]\n"
        "max_rpm = 2.0\n"
    )
    assert find_line(text, "controller.kind") == 2
    assert find_line(text, "controller.naismc.k1") == 3
    assert find_line(text, "controller.pid.depth_kd") == 4
    assert find_line(text, "controller.ismc.k1") == 7
    assert find_line(text, "controller.ismc") == 6
    assert find_line(text, "thrusters.max_rpm", 1) == 15
    assert find_line(text, "controller.pid.nothing") is None
    assert key_at_line(text, 3) == "controller.naismc.k1"
    assert key_at_line(text, 5) is None
    assert key_at_line(text, 9) == "controller.ismc.k1"
    assert key_at_line(text, 14) == "thrusters"
    assert key_at_line(text, 15) == "thrusters.max_rpm"


# ---------------------------------------------------------------------- the command line
_cli = blucy_cli


_CLI_SAMPLE = {
    "mission-repeated": "--mission",
    "mission-binary": "--mission",
    "mission-origin-missing": "--mission",
    "vehicle-m-not-pd": "--vehicle",
    "vehicle-unknown-key": "--vehicle",
    "config-k1": "--config",
    "config-wrong-type": "--config",
    "config-unknown-table": "--config",
}


@pytest.mark.parametrize("name", list(_CLI_SAMPLE))
def test_cli_refuses_bad_files_with_one_line_and_status_2(name, tmp_path):
    bad = CASES[name]
    path = _write(tmp_path, bad)
    proc = _cli("simulate", _CLI_SAMPLE[name], str(path), "--no-plots", "--duration", "1", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: "), proc.stderr
    assert bad.fragment in lines[0], proc.stderr
    if bad.line is not None:
        assert f"{path}:{bad.line}: " in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "blucy-out").exists()


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("--fail-thruster", "8@3"), "--fail-thruster: thruster number 8"),
        (("--fail-thruster", "0@3"), "numbered from 1"),
        (("--fail-thruster", "1@3", "--fail-thruster", "2@x"), "expected N@T"),
        (("--fail-thruster", "x"), "expected N@T"),
        (("--dt", "-1"), "sim.dt: must be positive"),
        (("--duration", "0"), "sim.duration: must be positive"),
    ],
)
def test_cli_refuses_bad_options_with_status_2(args, fragment, tmp_path):
    proc = _cli("simulate", "--no-plots", *args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert fragment in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_cli_message_keeps_square_brackets(tmp_path):
    bad = CASES["mission-origin-missing"]
    path = _write(tmp_path, bad)
    proc = _cli("mission", "show", str(path), cwd=tmp_path)
    assert proc.returncode == 2
    assert "[origin]" in proc.stderr


# ---------------------------------------------------------------------- fuzzing the loaders
def _only_blucy_errors(load: Callable[[], Any]) -> None:
    try:
        load()
    except BlucyError as err:
        assert str(err)
        assert "\n" not in str(err)


_MISSION_WORDS = ["name", "description", "frame", "waypoints", "origin", "latitude", "longitude", "x"]
_toml_text = st.one_of(
    st.text(max_size=300),
    # Text made of TOML-looking pieces reaches deeper than uniform characters.
    st.lists(
        st.sampled_from(
            [
                "[",
                "]",
                "[[",
                "]]",
                "=",
                ",",
                '"',
                "'",
                "\n",
                " ",
                "#",
                "{",
                "}",
                ".",
                "nan",
                "inf",
                "-",
                "1",
                "0.5",
                "1e400",
                "true",
                "geodetic",
                "local",
                "[origin]",
                "[sim]",
                "[controller.naismc]",
                "dt",
                "k1",
                "epsilon",
                "nodes",
                *_MISSION_WORDS,
            ]
        ),
        max_size=60,
    ).map("".join),
)


@given(text=_toml_text)
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_fuzz_mission_text(text):
    _only_blucy_errors(lambda: Mission.from_toml(text, source="fuzz.toml"))


@given(text=_toml_text)
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_fuzz_config_text(text):
    _only_blucy_errors(lambda: config_from_toml(text, source="fuzz.toml"))


@given(data=st.binary(max_size=400))
@settings(suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
def test_fuzz_mission_file_bytes(data, tmp_path):
    path = tmp_path / "fuzz.toml"
    path.write_bytes(data)
    _only_blucy_errors(lambda: Mission.load(path))
    _only_blucy_errors(lambda: load_config(path))


_numbers = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.0, 1e-300, 1e300, 45.0, 200.0]),
)
_scalars = st.one_of(_numbers, st.booleans(), st.text(max_size=10), st.sampled_from(["local", "geodetic"]))
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.sampled_from(_MISSION_WORDS), inner, max_size=3)
    ),
    max_leaves=20,
)
_plausible_waypoints = st.lists(
    st.tuples(st.floats(-200, 200), st.floats(-200, 200), st.one_of(st.floats(0, 50), st.floats(-1, 0))).map(
        list
    ),
    min_size=1,
    max_size=6,
)
_waypoints = st.one_of(
    _plausible_waypoints, st.lists(st.lists(_numbers, min_size=3, max_size=3), min_size=0, max_size=6)
)
_missions = st.fixed_dictionaries(
    {},
    optional={
        "name": _scalars,
        "frame": st.one_of(st.sampled_from(["local", "geodetic"]), _scalars),
        "waypoints": st.one_of(_waypoints, _values),
        "origin": st.one_of(
            st.fixed_dictionaries({}, optional={"latitude": _numbers, "longitude": _numbers, "x": _scalars}),
            _values,
        ),
        "colour": _values,
    },
)


_near_valid_missions = st.one_of(
    st.fixed_dictionaries(
        {"waypoints": _plausible_waypoints},
        optional={"name": st.text(max_size=8), "frame": st.just("local"), "description": st.text(max_size=8)},
    ),
    st.fixed_dictionaries(
        {
            "frame": st.just("geodetic"),
            "waypoints": st.lists(
                st.tuples(st.floats(44.0, 46.0), st.floats(13.0, 14.0), st.floats(-1, 30)).map(list),
                min_size=1,
                max_size=5,
            ),
        },
        optional={
            "origin": st.fixed_dictionaries(
                {"latitude": st.floats(-95, 95), "longitude": st.floats(-185, 185)}
            )
        },
    ),
)


@given(doc=st.one_of(_near_valid_missions, _missions))
def test_fuzz_mission_structures(doc):
    text = tomli_w.dumps(doc)
    _only_blucy_errors(lambda: Mission.from_toml(text, source="fuzz.toml"))


def _schema(doc: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Every key of the default configuration with its default value (tables flattened by path)."""
    out: dict[str, Any] = {}
    for key, value in doc.items():
        if isinstance(value, dict):
            out.update(_schema(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


_CONFIG_KEYS = _schema(tomllib.loads(Config.case2().to_toml()))


def _mutated(value: Any) -> st.SearchStrategy[Any]:
    """Values near the default (scaled, negated, zeroed, wrong type, wrong length)."""
    if isinstance(value, bool):
        return st.one_of(st.booleans(), _scalars)
    if isinstance(value, int | float):
        return st.one_of(
            st.just(value),
            _numbers,
            st.sampled_from([-value, 0 * value, value * 1e6, value * 1e-9]),
            _scalars,
        )
    if isinstance(value, list):
        return st.one_of(st.just(value), st.lists(_numbers, max_size=4), st.lists(_scalars, max_size=3))
    if isinstance(value, str):
        return st.one_of(st.just(value), st.text(max_size=8))
    return _scalars


@st.composite
def _configs(draw: st.DrawFn) -> dict[str, Any]:
    keys = draw(st.lists(st.sampled_from(sorted(_CONFIG_KEYS)), max_size=6, unique=True))
    doc: dict[str, Any] = {}
    for key in keys:
        *tables, leaf = key.split(".")
        node = doc
        for t in tables:
            node = node.setdefault(t, {})
        node[leaf] = draw(_mutated(_CONFIG_KEYS[key]))
    if draw(st.booleans()):
        doc.setdefault(draw(st.sampled_from(["sim", "guidance", "zzz"])), {})[draw(st.text(max_size=5))] = 1
    return doc


@given(doc=_configs())
def test_fuzz_config_structures(doc):
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return  # a structure TOML cannot express (e.g. a table inside a mixed array)
    _only_blucy_errors(lambda: config_from_toml(text, source="fuzz.toml"))


def test_fuzz_structures_reach_valid_configurations():
    # The structure strategy is not only producing errors: defaults and single edits load.
    assert config_from_toml(tomli_w.dumps({"sim": {"dt": 0.025}})) != Config.case1()
    assert config_from_toml("") == Config.case1()
