"""The ``blucy`` command line (typer + rich), one module per command group.

``blucy simulate`` runs the paper's survey (Case 1 and Case 2 with NAISMC) and writes figures, logs,
metrics and the exact configuration into ``./blucy-out/`` (:mod:`blucy.cli.simulate`); ``blucy compare``
runs the controllers on one scenario (:mod:`blucy.cli.compare`); ``blucy mission show|convert`` inspects
and converts missions (:mod:`blucy.cli.mission`); ``blucy params`` and ``blucy config`` print the default
vehicle and run configuration as TOML to edit (:mod:`blucy.cli.defaults`); ``blucy montecarlo`` and
``blucy bench`` run seeded studies and time the simulator (:mod:`blucy.cli.montecarlo`,
:mod:`blucy.cli.bench`); ``blucy campaign`` runs multi-factor campaigns, locally or on Dask
(:mod:`blucy.cli.campaign`). The options and error handling they share live in :mod:`blucy.cli.common`, the
run/write/report tail of ``simulate`` and ``compare`` in :mod:`blucy.cli.runner`.

Errors are one readable line on stderr (``--debug`` shows the traceback). Exit statuses:

====  ==============================================================================================
0     every run completed its path
1     an operating-system error (a file could not be written, ...) or an internal error
2     bad input: a mission, vehicle or configuration file or an option is refused (nothing is run)
3     a run diverged (its state became non-finite or left ``[sim.envelope]``); its log, metrics and
      figures are written like any other run's, and a line on stderr names the case, step, time, reason
4     a run reached its time limit before its path was complete (files written; the line on stderr
      says how much of the path was done and to raise ``[sim] duration``, or leave it unset so that it
      is derived from the mission)
5     thruster failures left the healthy thrusters unable to produce surge, heave and yaw: the
      fail-safe stopped every thruster and the vehicle surfaced (files written; the line on stderr
      names the failed thrusters and when they were detected)
130   interrupted by Ctrl-C: the runs that finished, and the interrupted run's log up to the moment of
      the interrupt, are written first (a second Ctrl-C aborts at once)
====  ==============================================================================================

Every file is written atomically (a temporary file beside it, then a rename): an interrupted or failed
run never leaves a half-written file under its final name. An output directory that is not empty is
refused unless ``--overwrite`` is given.

Thruster failures are injected with ``--fail-thruster N@T`` (thruster ``N``, numbered from 1, dead from
time ``T`` s) or ``--fail-thruster N@T:stuck=RPM`` (stuck at ``RPM``), repeated for several, or with
``[[scenario.thruster_failures]]`` tables in the configuration file (``thruster``, ``time``,
``mode = "dead" | "stuck"``, ``stuck_rpm``). The autopilot detects them from the rpm feedback and
reallocates; the status says when each was detected.

When several runs end differently, the exit status is the most severe: 130, then 3, 5, 4, 0.
"""

from __future__ import annotations

import functools
import gc
import importlib
import sys
from collections.abc import Callable
from typing import Any

import typer

from blucy import _startup
from blucy.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_ERROR,
    EXIT_FAILSAFE,
    EXIT_INTERRUPTED,
    EXIT_TIME_LIMIT,
)

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_DIVERGED",
    "EXIT_ERROR",
    "EXIT_FAILSAFE",
    "EXIT_INTERRUPTED",
    "EXIT_TIME_LIMIT",
    "app",
    "main",
]

#: The commands and command groups in the order ``blucy --help`` lists them: name, ``(module, attribute)``,
#: whether it is a group. A module is imported only when its command runs (or the whole application is built),
#: so that ``blucy simulate`` does not import what ``blucy bench`` or ``blucy campaign`` need.
_COMMANDS: tuple[tuple[str, str, str, bool], ...] = (
    ("simulate", "blucy.cli.simulate", "simulate", False),
    ("compare", "blucy.cli.compare", "compare", False),
    ("mission", "blucy.cli.mission", "mission_app", True),
    ("params", "blucy.cli.defaults", "params", False),
    ("config", "blucy.cli.defaults", "config_cmd", False),
    ("montecarlo", "blucy.cli.montecarlo", "montecarlo", False),
    ("bench", "blucy.cli.bench", "bench", False),
    ("trials", "blucy.cli.identify", "trials_cmd", False),
    ("identify", "blucy.cli.identify", "identify_cmd", False),
    ("campaign", "blucy.cli.campaign", "campaign_app", True),
)


def _main() -> None:
    """Simulate and control Blucy, an underactuated hybrid ROV/AUV."""


def _new_app() -> typer.Typer:
    """An empty application with the ``blucy`` settings and callback."""
    new = typer.Typer(
        name="blucy",
        help="Simulate and control Blucy, an underactuated hybrid ROV/AUV (LOS guidance + NAISMC).",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
    )
    new.callback()(_main)
    return new


def _started(command: Callable[..., Any]) -> Callable[..., Any]:
    """``command`` with the start-up Ctrl-C handler replaced by the default one as it starts."""

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        _startup.command_started()
        return command(*args, **kwargs)

    run._blucy_started = True  # type: ignore[attr-defined]
    return run


def _quiet_until_started(group: typer.Typer) -> None:
    """Every command of ``group`` and its sub-groups takes over Ctrl-C when it starts.

    Until then (the arguments are being parsed) Ctrl-C exits 130 with one line (``blucy._startup``).
    """
    for info in group.registered_commands:
        # A group's commands are the module's own objects: wrapped once, whichever application reaches them.
        if info.callback is not None and not getattr(info.callback, "_blucy_started", False):
            info.callback = _started(info.callback)
    for sub in group.registered_groups:
        if sub.typer_instance is not None:
            _quiet_until_started(sub.typer_instance)


def _add(target: typer.Typer, name: str, module: str, attribute: str, group: bool) -> None:
    """Register command (or group) ``name`` of ``module`` on ``target``."""
    obj = getattr(importlib.import_module(module), attribute)
    if group:
        target.add_typer(obj, name=name)
    else:
        target.command(name)(obj)


@functools.cache
def _whole_app() -> typer.Typer:
    """The application with every command and group (built once, on first use)."""
    whole = _new_app()
    for entry in _COMMANDS:
        _add(whole, *entry)
    _quiet_until_started(whole)
    return whole


def __getattr__(name: str) -> Any:
    # ``app`` is built on first access (PEP 562), so that importing ``blucy.cli`` for its exit statuses, or
    # running one command, does not import every command's module.
    if name == "app":
        return _whole_app()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _app_for(argv: list[str]) -> typer.Typer:
    """The application to run for ``argv``: ``app`` itself, or one with only the command ``argv`` names.

    typer inspects the signature of every command of an application as it starts (34 of them, their
    annotations evaluated from strings), and importing every command's module (Monte Carlo, campaigns on
    Dask, identification, benchmarks) is most of the rest of the start-up of a short command. When the first
    argument is the name of a top-level command (``blucy simulate ...``), an application with the same
    settings, callback and only that command (its module alone imported) parses the same options, prints the
    same help and the same errors; anything else (no command, an option first, a group such as ``mission``,
    a misspelt command, which ``app`` answers with its list of commands) runs on ``app``.
    """
    name = argv[1] if len(argv) > 1 else None
    for entry in _COMMANDS:
        if name is not None and entry[0] == name and not entry[3]:
            single = _new_app()
            _add(single, *entry)
            _quiet_until_started(single)
            return single
    return _whole_app()


def main() -> None:
    """Entry point of the ``blucy`` command and of ``python -m blucy``.

    When the command ends (normally or not) every object left is frozen out of the garbage collector
    (:func:`gc.freeze`): the interpreter's shutdown then no longer walks them all (numpy, typer, rich and a
    run's logs: a tenth of a second of a ``blucy simulate --no-plots``). Every file the command wrote is
    closed and renamed into place by then, and the figure process forked as ``blucy simulate`` started
    (:func:`blucy.figure_files.fork_early`) ended if the command did not take it. A command whose files
    are complete (``blucy simulate``, ``blucy compare``) then ends the process at once, with its exit
    status and its output flushed (:func:`blucy._startup.leave_if_done`).
    """
    status: SystemExit | None = None
    try:
        _app_for(sys.argv)()
    except SystemExit as stop:
        status = stop
        raise
    finally:
        # The figure process forked as the command started, if the command did not take it (an error).
        figure_files = sys.modules.get("blucy.figure_files")
        if figure_files is not None:
            figure_files.end_early()
        gc.freeze()
        if status is not None:
            _startup.leave_if_done(status.code)
