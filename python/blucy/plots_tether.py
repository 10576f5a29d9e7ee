"""Figures of the fibre-optic tether: its shape beside the path and its pull on the vehicle over time.

The tether (``[scenario.tether]``, ``blucy simulate --tether``; docs/tether.md) is logged as the force at
the vehicle (``tether_force``, NED), its body wrench (``tether_tau``) and that wrench as accelerations of
the controlled channels (``d_tether``); a run also keeps snapshots of the cable's shape
(:attr:`blucy.SimulationResult.tether_shapes`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from blucy import plots

__all__ = ["draw_shapes", "has_tether", "tether"]

#: Most snapshots of the cable drawn per run (evenly spaced over the kept ones, the last always).
MAX_SNAPSHOTS = 6


def has_tether(results: Sequence[plots.Run]) -> bool:
    """Whether any of ``results`` flew on a tether.

    Parameters
    ----------
    results : sequence of Run
        The runs.

    Returns
    -------
    bool
        True if a run kept snapshots of a tether's shape.
    """
    return any(getattr(res, "tether_shapes", None) is not None for res in results)


def _snapshots(res: plots.Run) -> list[tuple[float, np.ndarray]]:
    shapes = getattr(res, "tether_shapes", None)
    if shapes is None:
        return []
    times, nodes = shapes
    k = len(times)
    if k == 0:
        return []
    pick = np.unique(np.round(np.linspace(0, k - 1, min(k, MAX_SNAPSHOTS))).astype(int))
    return [(float(times[i]), nodes[i]) for i in pick]


def draw_shapes(ax3: Any, ax: Any, res: plots.Run, i: int) -> None:
    """Draw a few snapshots of ``res``'s tether on the 3-D axes ``ax3`` and the plan view ``ax``.

    Parameters
    ----------
    ax3 : mpl_toolkits.mplot3d.Axes3D
        The 3-D path axes (east, north, depth).
    ax : matplotlib.axes.Axes
        The plan view (east, north).
    res : Run
        A run; nothing is drawn without a tether.
    i : int
        The run's index (for its line style).
    """
    snaps = _snapshots(res)
    for k, (t, nodes) in enumerate(snaps):
        shade = 0.3 + 0.5 * k / max(len(snaps) - 1, 1)
        lab = f"tether at {t:.0f} s" if len(snaps) <= MAX_SNAPSHOTS and i == 0 else None
        color = (shade, shade, shade)
        ax3.plot(nodes[:, 1], nodes[:, 0], nodes[:, 2], plots._style(i), color=color, lw=0.7, label=lab)
        ax.plot(nodes[:, 1], nodes[:, 0], plots._style(i), color=color, lw=0.7)
        ax.plot(nodes[-1, 1], nodes[-1, 0], "o", color=color, ms=2)
    if snaps:
        anchor = snaps[0][1][0]
        ax.plot(anchor[1], anchor[0], "s", color="tab:brown", ms=5, label="tether anchor" if i == 0 else None)


@plots._thin_runs
def tether(results: Sequence[plots.Run]) -> Figure:
    """The tether's pull on the vehicle over time, and the controller's estimate against it.

    Top left: the magnitude of the force at the vehicle's attachment point (the cable's tension there,
    with the weight and drag of the half segment it carries). The other three panels: the tether's wrench
    as accelerations of the controlled channels u, w, r (``d_tether``, thin black) beside the network plus
    observer estimate (``estimate``), which also carries the design model's own error.

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay (those without a tether draw a zero force).

    Returns
    -------
    matplotlib.figure.Figure
        Two rows, two columns.
    """
    deg = 180 / math.pi
    panels = [("tether force at the vehicle [N]", lambda res: np.linalg.norm(res.tether_force, axis=1))]
    for j, ch in enumerate(("u", "w", "r")):
        scale, unit = (deg, "deg/s²") if ch == "r" else (1.0, "m/s²")
        panels.append((f"{ch} channel [{unit}]", lambda res, j=j, s=scale: res.estimate[:, j] * s))
    fig, axes = plots._time_grid(results, (2, 2), (12, 6.5), panels, lw=0.8, ylabel_size=8)
    for j, ax in enumerate(axes.flat[1:]):
        scale = deg if j == 2 else 1.0
        for i, res in enumerate(results):
            style = plots._style(i)
            label = f"tether ({plots._label(res, i)})"
            ax.plot(res.t, res.d_tether[:, j] * scale, style, color="k", lw=0.6, alpha=0.7, label=label)
        ax.legend(fontsize=6, ncol=2)
    axes[0, 0].set_title("pull of the tether at the vehicle")
    axes[0, 1].set_title("estimate (network + observer) vs the tether's wrench")
    return fig
