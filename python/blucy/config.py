"""Run configurations and vehicles from TOML files, and the overrides of the command line.

The configuration itself (``[sim]``, ``[guidance]``, ``[controller]``, ``[scenario]``, ``[metrics]``) is
the Rust core's ``RunConfig``, wrapped as :class:`blucy._core.Config`; its defaults are DESIGN §4 and
its validation happens in Rust. This module reads files (with size limits and error messages that name
the file and the line), and applies overrides (``controller="pid"``, ``dt=0.02``...) by editing the TOML
document and validating the result again.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from blucy import _core
from blucy._toml import find_line, read_limited
from blucy.errors import BlucyError, ConfigError

__all__ = [
    "CONTROLLERS",
    "GUIDANCE_MODES",
    "Config",
    "apply_overrides",
    "case_config",
    "load_config",
    "load_vehicle",
    "with_case_scenario",
]

Config = _core.Config

#: Controller kinds (``[controller] kind``).
CONTROLLERS = ("naismc", "ismc", "fel", "pid")
#: Guidance modes (``[guidance] mode``).
GUIDANCE_MODES = ("target", "projection")

#: Where each override lives in the run configuration document.
_OVERRIDE_KEYS: dict[str, tuple[str, str]] = {
    "controller": ("controller", "kind"),
    "guidance_mode": ("guidance", "mode"),
    "dt": ("sim", "dt"),
    "duration": ("sim", "duration"),
    "seed": ("sim", "seed"),
}


def _locate(err: BlucyError, text: str, file: str | None) -> BlucyError:
    line = err.line
    if line is None and err.field is not None:
        line = find_line(text, err.field, err.index)
    return err.with_location(file, line)


def case_config(case: int) -> Config:
    """The ready-made configuration of the paper's Case 1 or Case 2 (DESIGN §5).

    Parameters
    ----------
    case : {1, 2}
        Case 1: nominal plant, no disturbance. Case 2: seeded ±5 % parameter uncertainty and the
        sinusoidal disturbance.

    Returns
    -------
    Config
        The configuration.
    """
    if case == 1:
        return Config.case1()
    if case == 2:
        return Config.case2()
    raise ConfigError(f"case must be 1 or 2, got {case!r}", field="case")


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
    """
    try:
        return Config.from_toml(text)
    except BlucyError as err:
        raise _locate(err, text, source) from None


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
    try:
        return _core.Vehicle.from_toml(text)
    except BlucyError as err:
        raise _locate(err, text, str(path)) from None


def apply_overrides(config: Config, **overrides: Any) -> Config:
    """Return ``config`` with some values replaced, validated again.

    Parameters
    ----------
    config : Config
        The base configuration.
    **overrides
        ``controller`` (one of :data:`CONTROLLERS`), ``guidance_mode`` (one of :data:`GUIDANCE_MODES`),
        ``dt`` (plant step [s]), ``duration`` (time limit [s]), ``seed`` (Case 2 uncertainty seed).
        ``None`` values are ignored.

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
    unknown = sorted(set(given) - set(_OVERRIDE_KEYS))
    if unknown:
        raise ConfigError(f"unknown override {unknown[0]!r} (known: {', '.join(_OVERRIDE_KEYS)})")
    if "controller" in given and given["controller"] not in CONTROLLERS:
        raise ConfigError(f"must be one of {', '.join(CONTROLLERS)}", field="controller.kind")
    if "guidance_mode" in given and given["guidance_mode"] not in GUIDANCE_MODES:
        raise ConfigError(f"must be one of {', '.join(GUIDANCE_MODES)}", field="guidance.mode")
    doc = tomllib.loads(config.to_toml())
    for name, value in given.items():
        table, key = _OVERRIDE_KEYS[name]
        doc.setdefault(table, {})[key] = value
    return config_from_toml(tomli_w.dumps(doc), source="(command-line overrides)")


def with_case_scenario(config: Config, case: int) -> Config:
    """Return ``config`` with its ``[scenario]`` table replaced by that of Case ``case``.

    Parameters
    ----------
    config : Config
        The base configuration (its ``[sim]``, ``[guidance]``, ``[controller]`` and ``[metrics]`` stay).
    case : {1, 2}
        The paper's scenario.

    Returns
    -------
    Config
        A new configuration.
    """
    doc = tomllib.loads(config.to_toml())
    doc["scenario"] = tomllib.loads(case_config(case).to_toml()).get("scenario", {})
    return config_from_toml(tomli_w.dumps(doc), source=f"(scenario of Case {case})")
