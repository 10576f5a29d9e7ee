"""Run configurations and vehicles from TOML files, and the overrides of the command line.

The configuration itself (``[sim]``, ``[guidance]``, ``[controller]``, ``[scenario]``, ``[metrics]``) is
the Rust core's ``RunConfig``, wrapped as :class:`blucy._core.Config`; its defaults are docs/vehicle.md and
its validation happens in Rust. This module reads files (with size limits and error messages that name
the file and the line), and applies overrides (``controller="pid"``, ``dt=0.02``...) by editing the TOML
document and validating the result again.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from blucy import _core
from blucy._toml import find_line, key_at_line, read_limited
from blucy.errors import BlucyError, ConfigError, ParameterError

__all__ = [
    "CONTROLLERS",
    "GUIDANCES",
    "GUIDANCE_MODES",
    "SENSOR_SUITES",
    "Config",
    "apply_overrides",
    "case_config",
    "load_config",
    "load_vehicle",
    "parse_current",
    "parse_thruster_failure",
    "parse_waves",
    "with_case_scenario",
]

Config = _core.Config

#: Controller kinds (``[controller] kind``).
CONTROLLERS = ("naismc", "ismc", "fel", "pid")
#: Guidance modes (``[guidance] mode``).
GUIDANCE_MODES = ("target", "projection")
#: Named guidances (:meth:`Config.with_guidance`): the default (fillet turns, measured-sideslip crab
#: angle), the paper's plain LOS switching at waypoints, and each drift law on fillet turns.
GUIDANCES = ("default", "paper", "los", "ilos", "alos", "current")
#: What the controller flies on (``[scenario.sensors] suite``): the true state, or the navigation filter's
#: estimate from the typical sensors (docs/navigation.md).
SENSOR_SUITES = ("ideal", "typical")

#: Where each override lives in the run configuration document.
_OVERRIDE_KEYS: dict[str, tuple[str, str]] = {
    "controller": ("controller", "kind"),
    "guidance_mode": ("guidance", "mode"),
    "dt": ("sim", "dt"),
    "duration": ("sim", "duration"),
    "seed": ("sim", "seed"),
    "decimation": ("sim", "decimation"),
    "thruster_failures": ("scenario", "thruster_failures"),
    "current": ("scenario", "current"),
    "waves": ("scenario", "waves"),
}

#: Number of thrusters of a vehicle (``blucy_core::model::N_THRUSTERS``).
N_THRUSTERS = 6


def _locate(err: BlucyError, text: str, file: str | None) -> BlucyError:
    """Name the file, the line of the field (Rust validation errors) or the field at the line (parser)."""
    line = err.line
    if line is None and err.field is not None:
        line = find_line(text, err.field, err.index)
    field = err.field
    if field is None and line is not None:
        field = key_at_line(text, line)
    return err.with_location(file, line, field)


def _to_rust(text: str, parse: Any, file: str | None) -> Any:
    """Call a Rust TOML reader on ``text``, with the errors located in ``file``."""
    try:
        return parse(text)
    except UnicodeEncodeError:
        # A str with lone surrogates cannot cross into Rust (it is not UTF-8).
        raise ConfigError("text is not valid Unicode (lone surrogate characters)", file=file) from None
    except BlucyError as err:
        raise _locate(err, text, file) from None


def case_config(case: int) -> Config:
    """The ready-made configuration of the paper's Case 1 or Case 2, or Case 3 at sea (docs/scenarios.md).

    Parameters
    ----------
    case : {1, 2, 3}
        Case 1: nominal plant, no disturbance. Case 2: seeded ±5 % parameter uncertainty and the
        sinusoidal disturbance. Case 3, "at sea": the Case 2 uncertainty, a Gauss-Markov current of
        0.2 m/s at the survey depth and a JONSWAP sea of Hs 0.5 m, Tp 5 s (docs/sea.md).

    Returns
    -------
    Config
        The configuration.
    """
    if case == 1:
        return Config.case1()
    if case == 2:
        return Config.case2()
    if case == 3:
        return Config.case3()
    raise ConfigError(f"case must be 1, 2 or 3, got {case!r}", field="case")


_KEY_NAME = re.compile(r"\b(?:sim|guidance|controller|scenario|metrics)(?:\.[A-Za-z0-9_]+)+")


def _lookup(doc: dict[str, Any], dotted: str) -> Any:
    node: Any = doc
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _with_values(
    err: BlucyError, text: str, source: str | None, overridden: frozenset[str] = frozenset()
) -> BlucyError:
    """``err`` with the values of the keys it names and where each came from (the file or the default).

    Keys in ``overridden`` are said to come from an override (a command-line option).
    """
    names = [n for n in [err.field, *_KEY_NAME.findall(err.message)] if n and _KEY_NAME.fullmatch(n)]
    if not names:
        return err
    try:
        given = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return err
    defaults = tomllib.loads(Config.case1().to_toml())
    notes = []
    for name in dict.fromkeys(names):
        value = _lookup(given, name)
        if name in overridden:
            notes.append(f"{name} = {value!r} from an override")
        elif value is not None:
            notes.append(f"{name} = {value!r}" + (f" in {source}" if source else ""))
        elif (default := _lookup(defaults, name)) is not None:
            notes.append(f"{name} = {default!r} by default")
    if not notes:
        return err
    return type(err)(
        f"{err.message} ({', '.join(notes)})", file=err.file, field=err.field, index=err.index, line=err.line
    )


def config_from_toml(text: str, *, source: str | None = None) -> Config:
    """Parse and validate a run configuration.

    Parameters
    ----------
    text : str
        TOML text (missing keys take their defaults).
    source : str, optional
        File name for error messages.

    Returns
    -------
    Config
        The validated configuration.

    Raises
    ------
    ParameterError
        A value out of range; the message gives the values of the keys it names and where each came
        from (``sim.dt = 0.1 in run.toml, sim.control_period = 0.05 by default``).
    """
    try:
        return _to_rust(text, Config.from_toml, source)
    except ParameterError as err:
        raise _with_values(err, text, source) from None


def load_config(path: str | os.PathLike[str]) -> Config:
    """Read a run configuration file.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file (``blucy config > run.toml`` writes a commented template).

    Returns
    -------
    Config
        The validated configuration.

    Raises
    ------
    ConfigError
        Unreadable, too large, bad TOML, unknown key, wrong type.
    ParameterError
        A value out of range.
    """
    text = read_limited(Path(path))
    return config_from_toml(text, source=str(path))


def load_vehicle(path: str | os.PathLike[str] | None = None) -> _core.Vehicle:
    """Read a vehicle parameter file, or return the default vehicle.

    Parameters
    ----------
    path : str or os.PathLike, optional
        The TOML file (``blucy params > my_vehicle.toml`` writes the commented default).

    Returns
    -------
    Vehicle
        The validated vehicle.
    """
    if path is None:
        return _core.Vehicle.default()
    text = read_limited(Path(path))
    return _to_rust(text, _core.Vehicle.from_toml, str(path))


def apply_overrides(config: Config, **overrides: Any) -> Config:
    """Return ``config`` with some values replaced, validated again.

    Parameters
    ----------
    config : Config
        The base configuration.
    **overrides
        ``controller`` (one of :data:`CONTROLLERS`), ``guidance`` (one of :data:`GUIDANCES`: the drift
        law and turns, applied first), ``guidance_mode`` (one of :data:`GUIDANCE_MODES`; ``"target"``, the
        paper's moving desired point, also sets ``[guidance] turns = "switch"``),
        ``dt`` (plant step [s]), ``duration`` (time limit [s]), ``seed`` (Case 2 uncertainty seed),
        ``decimation`` (log every N-th plant step), ``sensors`` (one of :data:`SENSOR_SUITES`,
        ``[scenario.sensors] suite``),
        ``thruster_failures`` (a list of ``[[scenario.thruster_failures]]`` tables as dicts, e.g. from
        :func:`parse_thruster_failure`; it replaces the configured list), ``current`` (``(speed,
        direction_deg)`` of the Gauss-Markov current's mean, from :func:`parse_current`), ``waves``
        (``[scenario.waves]`` keys as a dict, from :func:`parse_waves`), ``tether`` (``True``: fly on the
        configured tether, ``[scenario.tether] enabled``; docs/tether.md). ``None`` values are ignored.

    Returns
    -------
    Config
        A new configuration.

    Raises
    ------
    ConfigError
        An unknown override name.
    ParameterError
        A value out of range.
    """
    given = {k: v for k, v in overrides.items() if v is not None}
    if not given:
        return config
    unknown = sorted(set(given) - set(_OVERRIDE_KEYS) - {"guidance", "sensors", "tether"})
    if unknown:
        known = ", ".join([*_OVERRIDE_KEYS, "guidance", "sensors", "tether"])
        raise ConfigError(f"unknown override {unknown[0]!r} (known: {known})")
    if "controller" in given and given["controller"] not in CONTROLLERS:
        raise ConfigError(f"must be one of {', '.join(CONTROLLERS)}", field="controller.kind")
    if "guidance_mode" in given and given["guidance_mode"] not in GUIDANCE_MODES:
        raise ConfigError(f"must be one of {', '.join(GUIDANCE_MODES)}", field="guidance.mode")
    if "guidance" in given:
        if given["guidance"] not in GUIDANCES:
            raise ConfigError(f"must be one of {', '.join(GUIDANCES)}", field="guidance")
        config = config.with_guidance(given.pop("guidance"))
    if "sensors" in given and given["sensors"] not in SENSOR_SUITES:
        raise ConfigError(f"must be one of {', '.join(SENSOR_SUITES)}", field="scenario.sensors.suite")
    quick = _with_overlay(config, given)
    if quick is not None:
        return quick
    return _with_document(config, given)


def _overlay(given: dict[str, Any]) -> dict[str, Any]:
    """The TOML tables that set the overrides ``given`` (``guidance`` applied already; not ``current``).

    Merged into a configuration's document table by table, each other value replacing its own
    (:func:`_merge`, :meth:`Config.with_toml_overlay`).
    """
    doc: dict[str, Any] = {}
    for name, value in given.items():
        if name == "current":
            continue
        if name == "sensors":
            doc.setdefault("scenario", {}).setdefault("sensors", {})["suite"] = value
        elif name == "tether":
            # The configured cable (the documented default unless [scenario.tether] sets it), on or off.
            doc.setdefault("scenario", {}).setdefault("tether", {})["enabled"] = bool(value)
        elif name == "waves":
            doc.setdefault("scenario", {})["waves"] = dict(value)
        else:
            table, key = _OVERRIDE_KEYS[name]
            doc.setdefault(table, {})[key] = _plain(value)
    if given.get("guidance_mode") == "target":
        # Fillet arcs need the projection; the paper's moving target switches at the waypoints.
        doc.setdefault("guidance", {})["turns"] = "switch"
    return doc


def _merge(into: dict[str, Any], overlay: dict[str, Any]) -> None:
    """Merge ``overlay`` into ``into``: a table into the table under its key, any other value replacing."""
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = value


def _with_overlay(config: Config, given: dict[str, Any]) -> Config | None:
    """``config`` with ``given`` set as an overlay of its document (:meth:`Config.with_toml_overlay`).

    The same configuration as :func:`_with_document`'s in about a tenth of its time; ``None`` where the
    overlay does not apply (``current``: its speed range is widened from the configuration's own values)
    or does not validate (the document's way then names what is wrong).
    """
    if "current" in given:
        return None
    try:
        return config.with_toml_overlay(tomli_w.dumps(_overlay(given)))
    except (BlucyError, TypeError, ValueError):
        return None


def _with_document(config: Config, given: dict[str, Any]) -> Config:
    """``config`` with ``given`` set in its TOML document, parsed again (errors name the overrides)."""
    doc = tomllib.loads(config.to_toml())
    _merge(doc, _overlay(given))
    if "current" in given:
        speed, direction = given["current"]
        cur = doc.setdefault("scenario", {}).setdefault("current", {})
        cur.update(speed=float(speed), direction_deg=float(direction))
        cur["speed_min"] = min(float(cur.get("speed_min", 0.0)), float(speed))
        cur["speed_max"] = max(float(cur.get("speed_max", 3.0)), float(speed))
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        bad = next(n for n, v in given.items() if not _serialisable(_plain(v)))
        raise ParameterError(f"unsupported value {given[bad]!r}", field=bad) from None
    try:
        return _to_rust(text, Config.from_toml, None)
    except BlucyError as err:
        # The lines of the generated document mean nothing to the user: name the overrides instead.
        named = [name for name in given if name not in ("sensors", "tether", "current", "waves")]
        overridden = frozenset(".".join(_OVERRIDE_KEYS[name]) for name in named)
        raise _with_values(err.without_line("(overrides)"), text, "the configuration", overridden) from None


def _plain(value: Any) -> Any:
    """Numpy scalars (``np.int64(3)``, ``np.float32(5)``) as the Python numbers TOML can hold."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _serialisable(value: Any) -> bool:
    try:
        tomli_w.dumps({"v": value})
    except (TypeError, ValueError):
        return False
    return True


def parse_thruster_failure(spec: str) -> dict[str, Any]:
    """Parse the command line's thruster failure ``N@T``, ``N@T:dead`` or ``N@T:stuck=RPM``.

    Parameters
    ----------
    spec : str
        Thruster number ``N`` (1-based, the order of ``[[thrusters]]`` in the vehicle file, as in the CSV
        columns ``rpm_1``..``rpm_6``, the figures and ``blucy params``: 1, 2 surge, 3, 4 vertical, 5, 6
        lateral for the default vehicle), failure time ``T`` [s], and the mode: dead (default; the shaft
        stops) or stuck at ``RPM``.

    Returns
    -------
    dict
        One ``[[scenario.thruster_failures]]`` table: ``thruster``, ``time``, ``mode`` and ``stuck_rpm``.

    Raises
    ------
    ConfigError
        If ``spec`` is malformed or out of range; the message names ``--fail-thruster``.

    Examples
    --------
    >>> parse_thruster_failure("1@300")
    {'thruster': 1, 'time': 300.0, 'mode': 'dead', 'stuck_rpm': 0.0}
    >>> parse_thruster_failure("3@10.5:stuck=1200")
    {'thruster': 3, 'time': 10.5, 'mode': 'stuck', 'stuck_rpm': 1200.0}
    """
    field = "--fail-thruster"
    usage = f"expected N@T, N@T:dead or N@T:stuck=RPM (N in 1..{N_THRUSTERS}, T in s), got {spec!r}"
    head, _, mode_part = spec.strip().partition(":")
    n_text, at, t_text = head.partition("@")
    if not at:
        raise ConfigError(usage, field=field)
    try:
        thruster = int(n_text)
        time = float(t_text)
    except ValueError:
        raise ConfigError(usage, field=field) from None
    if not 1 <= thruster <= N_THRUSTERS:
        raise ConfigError(
            f"thruster number {thruster} is not in 1..{N_THRUSTERS} (thrusters are numbered from 1)",
            field=field,
        )
    if not (math.isfinite(time) and time >= 0.0):
        raise ConfigError(f"failure time {t_text!r} must be a finite number of seconds >= 0", field=field)
    mode, stuck_rpm = "dead", 0.0
    if mode_part:
        name, eq, value = mode_part.partition("=")
        name = name.strip().lower()
        if name == "dead" and not eq:
            pass
        elif name == "stuck" and eq:
            try:
                stuck_rpm = float(value)
            except ValueError:
                raise ConfigError(usage, field=field) from None
            if not math.isfinite(stuck_rpm):
                raise ConfigError(f"stuck rpm {value!r} must be a finite number", field=field)
            mode = "stuck"
        else:
            raise ConfigError(usage, field=field)
    return {"thruster": thruster, "time": time, "mode": mode, "stuck_rpm": stuck_rpm}


def parse_current(spec: str) -> tuple[float, float]:
    """Parse the command line's current ``SPEED@DIRECTION``.

    Parameters
    ----------
    spec : str
        Speed [m/s] and the direction the water flows towards [deg, clockwise from north], e.g.
        ``0.2@90`` (eastwards).

    Returns
    -------
    tuple of float
        ``(speed, direction_deg)``: the mean of the Gauss-Markov current (``[scenario.current]``).

    Raises
    ------
    ConfigError
        If ``spec`` is malformed or the speed negative; the message names ``--current``.

    Examples
    --------
    >>> parse_current("0.2@90")
    (0.2, 90.0)
    """
    field = "--current"
    usage = f"expected SPEED@DIRECTION (m/s, degrees the current flows towards), got {spec!r}"
    speed_text, at, dir_text = spec.strip().partition("@")
    if not at:
        raise ConfigError(usage, field=field)
    try:
        speed, direction = float(speed_text), float(dir_text)
    except ValueError:
        raise ConfigError(usage, field=field) from None
    if not (math.isfinite(speed) and speed >= 0.0 and math.isfinite(direction)):
        raise ConfigError(
            f"speed must be a finite number >= 0 and direction finite, got {spec!r}", field=field
        )
    return speed, direction


def parse_waves(spec: str) -> dict[str, float]:
    """Parse the command line's sea state ``HS,TP[,DIRECTION]``.

    Parameters
    ----------
    spec : str
        Significant wave height [m], peak period [s] and optionally the direction the waves travel
        towards [deg, clockwise from north; default 0], e.g. ``0.5,5,30``.

    Returns
    -------
    dict
        ``[scenario.waves]`` keys ``hs``, ``tp`` (and ``direction_deg``).

    Raises
    ------
    ConfigError
        If ``spec`` is malformed or out of range; the message names ``--waves``.

    Examples
    --------
    >>> parse_waves("0.5,5")
    {'hs': 0.5, 'tp': 5.0}
    """
    field = "--waves"
    usage = f"expected HS,TP or HS,TP,DIRECTION (m, s, degrees the waves travel towards), got {spec!r}"
    parts = [p.strip() for p in spec.split(",")]
    if len(parts) not in (2, 3):
        raise ConfigError(usage, field=field)
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ConfigError(usage, field=field) from None
    if not all(math.isfinite(v) for v in values) or values[0] < 0.0 or values[1] <= 0.0:
        raise ConfigError(f"needs HS >= 0 m and TP > 0 s, got {spec!r}", field=field)
    out = {"hs": values[0], "tp": values[1]}
    if len(values) == 3:
        out["direction_deg"] = values[2]
    return out


def with_case_scenario(config: Config, case: int) -> Config:
    """Return ``config`` with its ``[scenario]`` table replaced by that of Case ``case``.

    Parameters
    ----------
    config : Config
        The base configuration (its ``[sim]``, ``[guidance]``, ``[controller]`` and ``[metrics]`` stay).
    case : {1, 2, 3}
        The scenario.

    Returns
    -------
    Config
        A new configuration.
    """
    doc = tomllib.loads(config.to_toml())
    doc["scenario"] = tomllib.loads(case_config(case).to_toml()).get("scenario", {})
    return config_from_toml(tomli_w.dumps(doc), source=f"(scenario of Case {case})")
