"""The Python entry point of a closed-loop run: :func:`simulate`.

One call into Rust runs the whole closed loop (guidance, controller, allocation, thrusters, 6-DOF plant)
with the GIL released; Python only prepares the inputs and wraps the log into a
:class:`~blucy.results.SimulationResult`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy.typing as npt

from blucy import _core
from blucy.config import Config, apply_overrides, case_config, load_config, load_vehicle, with_case_scenario
from blucy.errors import ConfigError
from blucy.log_columns import LogColumns
from blucy.mission import Mission, bundled_mission
from blucy.results import SimulationResult, Status

__all__ = ["as_mission", "as_vehicle", "run", "simulate"]

ProgressCallback = Callable[[float], bool | None]


def as_mission(mission: Mission | str | os.PathLike[str] | npt.ArrayLike | None) -> Mission:
    """Turn a mission-like value into a :class:`Mission`.

    Parameters
    ----------
    mission : Mission, path, array_like or None
        A mission, a mission file (or the name of a bundled one), an (n, 3) array of local NED waypoints,
        or None for the paper's survey.

    Returns
    -------
    Mission
        The validated mission.
    """
    if mission is None:
        return bundled_mission("paper_survey")
    if isinstance(mission, Mission):
        return mission
    if isinstance(mission, str | os.PathLike):
        return Mission.load(Path(mission))
    return Mission(mission)


def as_vehicle(vehicle: _core.Vehicle | str | os.PathLike[str] | None) -> _core.Vehicle:
    """Turn a vehicle-like value into a :class:`blucy.Vehicle`.

    Parameters
    ----------
    vehicle : Vehicle, path or None
        A vehicle, a vehicle TOML file, or None for the default (docs/vehicle.md).

    Returns
    -------
    Vehicle
        The validated vehicle.
    """
    if vehicle is None or isinstance(vehicle, _core.Vehicle):
        return vehicle or _core.Vehicle.default()
    return load_vehicle(vehicle)


def _as_config(config: Config | str | os.PathLike[str] | None, case: int | None) -> Config:
    if config is None:
        return case_config(case or 1)
    if isinstance(config, str | os.PathLike):
        config = load_config(config)
    if not isinstance(config, Config):
        raise ConfigError(f"config must be a blucy.Config or a file, got {type(config).__name__}")
    if case is not None:
        config = with_case_scenario(config, case)
    return config


def simulate(
    mission: Mission | str | os.PathLike[str] | npt.ArrayLike | None = None,
    vehicle: _core.Vehicle | str | os.PathLike[str] | None = None,
    config: Config | str | os.PathLike[str] | None = None,
    *,
    case: int | None = None,
    controller: str | None = None,
    guidance: str | None = None,
    guidance_mode: str | None = None,
    dt: float | None = None,
    duration: float | None = None,
    seed: int | None = None,
    sensors: str | None = None,
    tether: bool | None = None,
    progress: ProgressCallback | None = None,
    label: str | None = None,
    log_thread: bool | None = None,
) -> SimulationResult:
    """Run one closed-loop mission in Rust and return its log, status and metrics.

    Parameters
    ----------
    mission : Mission, path, array_like or None, optional
        The waypoints (default: the paper's survey, docs/scenarios.md).
    vehicle : Vehicle or path, optional
        The plant's parameters (default: the Blucy-class vehicle, docs/vehicle.md).
    config : Config or path, optional
        The run configuration; by default the ready-made configuration of ``case``.
    case : {1, 2, 3}, optional
        The scenario: 1 nominal, 2 with parameter uncertainty and disturbances, 3 at sea (current and
        waves, docs/sea.md). With ``config``
        given, replaces its ``[scenario]`` table; without, selects the ready-made configuration (default 1).
    controller : {"naismc", "ismc", "fel", "pid"}, optional
        Overrides ``[controller] kind``.
    guidance : {"default", "paper", "los", "ilos", "alos", "current"}, optional
        The named guidance: its drift law and turns (``"paper"``: the paper's plain LOS, switching at
        the waypoints).
    guidance_mode : {"target", "projection"}, optional
        Overrides ``[guidance] mode`` (``"target"`` also switches at the waypoints).
    dt : float, optional
        Overrides the plant's integration step [s].
    duration : float, optional
        Overrides the time limit [s].
    seed : int, optional
        Overrides the seed of the Case 2 parameter uncertainty (and of the sensors' noise).
    sensors : {"ideal", "typical"}, optional
        Overrides ``[scenario.sensors] suite``: the controller flies on the true state (``"ideal"``) or on
        the navigation filter's estimate from the typical sensors (``"typical"``; docs/navigation.md).
    tether : bool, optional
        Overrides ``[scenario.tether] enabled``: ``True`` flies on the configured tether (by default the
        documented fibre-optic cable from the surface above the first waypoint; docs/tether.md).
    progress : callable, optional
        Called from time to time with the fraction of the time limit simulated; returning ``False``
        interrupts the run (the status is then ``"interrupted"``).
    label : str, optional
        Name of the run in tables and legends (default ``"Case N"`` or ``"run"``).
    log_thread : bool, optional
        Whether the log's share of the work (the metrics over every row, the columns' writes) runs on a
        second thread beside the closed loop. By default it does where the machine has a second core;
        ``False`` keeps the run on one thread (for a caller that keeps every core busy with runs of its
        own). The result is the same to the bit either way.

    Returns
    -------
    SimulationResult
        Named arrays of the log, the status and the metrics.

    Raises
    ------
    MissionError, ParameterError, ConfigError
        On bad input.
    KeyboardInterrupt
        On Ctrl-C during the run.

    Examples
    --------
    >>> import blucy
    >>> res = blucy.simulate(case=1)  # doctest: +SKIP
    >>> res.status.completed, res.metrics()["xte_rms_straight"]  # doctest: +SKIP
    """
    mission = as_mission(mission)
    vehicle = as_vehicle(vehicle)
    cfg = _as_config(config, case)
    cfg = apply_overrides(
        cfg,
        controller=controller,
        guidance=guidance,
        guidance_mode=guidance_mode,
        dt=dt,
        duration=duration,
        seed=seed,
        sensors=sensors,
        tether=tether,
    )
    if label is None:
        label = f"Case {case}" if case is not None else ("Case 1" if config is None else "run")
    return run(mission, vehicle, cfg, progress=progress, label=label, log_thread=log_thread)


def run(
    mission: Mission,
    vehicle: _core.Vehicle,
    config: Config,
    *,
    progress: ProgressCallback | None = None,
    label: str = "run",
    log_thread: bool | None = None,
) -> SimulationResult:
    """Run validated inputs through the core (the step under :func:`simulate`, without conversions).

    Parameters
    ----------
    mission : Mission
        The waypoints.
    vehicle : Vehicle
        The plant's parameters.
    config : Config
        The run configuration, used as is.
    progress : callable, optional
        As for :func:`simulate`.
    label : str, optional
        Name of the run.
    log_thread : bool, optional
        As for :func:`simulate`.

    Returns
    -------
    SimulationResult
        The result.
    """

    def result(raw: dict[str, Any]) -> SimulationResult:
        res = SimulationResult(
            LogColumns(raw["columns"], raw.get("unstored")),
            Status(**raw["status"]),
            raw["metrics"],
            legs=raw.get("legs", ()),
            label=label,
            mission=mission,
            config_toml=config.to_toml(),
            vehicle_toml=vehicle.to_toml(),
        )
        shapes = raw.get("tether_shapes")
        if shapes is not None:
            res.tether_shapes = (shapes["t"], shapes["nodes"])
        return res

    try:
        raw = _core.simulate(mission.waypoints, vehicle, config, progress, log_thread)
    except BaseException as exc:
        # Ctrl-C or a raising callback: what was simulated rides on the exception, as a result object.
        partial = getattr(exc, "partial", None)
        if isinstance(partial, dict):
            exc.partial = result(partial)  # type: ignore[attr-defined]
        raise
    return result(raw)
