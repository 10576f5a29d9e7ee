"""The sets of figures the commands write, as ``(file stem, make figure)`` pairs.

This module imports nothing heavy (matplotlib and the figure modules only when a set is listed), so that a
function of it, with its arguments, can be pickled to the process that draws the figures
(:class:`blucy.figure_files.FigureProcess`) and unpickled there without importing the command line.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from blucy.mission import Mission
    from blucy.results import SimulationResult

__all__ = ["standard_figures"]


def standard_figures(
    results: Sequence[SimulationResult], mis: Mission
) -> list[tuple[str, Callable[[], Any]]]:
    """The figures ``blucy simulate`` writes for ``results`` flown on ``mis`` (name, factory) pairs.

    The longest to draw come first: the worker processes take them in this order, so that the short ones
    fill the gaps at the end rather than one long figure drawing alone (the files are the same in any
    order).
    """
    from blucy import plots, plots_tether

    return [
        ("states", lambda: plots.states(results)),
        ("estimate", lambda: plots.estimate(results)),
        ("rpm", lambda: plots.rpm(results)),
        ("tracking", lambda: plots.tracking(results)),
        ("path", lambda: plots.path(results, mis)),
        ("errors", lambda: plots.errors(results)),
        ("weights", lambda: plots.weights(results)),
        *([("environment", lambda: plots.environment(results))] if plots.has_sea(results) else []),
        *([("tether", lambda: plots_tether.tether(results))] if plots_tether.has_tether(results) else []),
    ]
