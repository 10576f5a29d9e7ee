"""Legends placed once, on a thinned copy of the data, before a figure is drawn.

A legend at ``loc="best"`` makes matplotlib search its ten candidate places against every vertex of every
line of the axes each time the legend is measured, and a figure with a layout engine measures it about four
times per draw: for the logs' 16,000-point traces that search was an eighth of the drawing time.
:func:`place_legends` makes the same choice once per legend, at most :data:`MAX_VERTICES` vertices per line
(each counting for the vertices it stands for), and fixes the legend there; the figure's content (panels,
traces, labels) is unchanged, only where a legend sits may differ from matplotlib's own search.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.legend import Legend

__all__ = ["CANDIDATES", "MAX_VERTICES", "best_location", "place_legends"]

#: Vertices of a line looked at: every k-th, k chosen so that at most this many are.
MAX_VERTICES = 1000

#: matplotlib's location codes in the order its ``"best"`` search tries them (the first of the least
#: covered wins), with the legend's lower-left corner as ``(fx, fy)``: 0 at the axes' left (bottom) edge
#: plus the pad, 1 at the right (top) edge less the legend and the pad, 0.5 centred.
CANDIDATES: tuple[tuple[str, float, float], ...] = (
    ("upper right", 1.0, 1.0),
    ("upper left", 0.0, 1.0),
    ("lower left", 0.0, 0.0),
    ("lower right", 1.0, 0.0),
    ("right", 1.0, 0.5),
    ("center left", 0.0, 0.5),
    ("center right", 1.0, 0.5),
    ("lower center", 0.5, 0.0),
    ("upper center", 0.5, 1.0),
    ("center", 0.5, 0.5),
)


def _points(ax: Axes) -> tuple[np.ndarray, np.ndarray]:
    """The axes' line vertices and collection offsets in axes fractions (thinned), and their weights."""
    to_axes = ax.transAxes.inverted()
    chunks, weights = [], []
    for line in ax.get_lines():
        xy = np.asarray(line.get_xydata(), dtype=np.float64).reshape(-1, 2)
        step = max(1, -(-len(xy) // MAX_VERTICES))
        thin = xy[::step]
        # A line drawn in axes coordinates (a limit marked with axhline) is transformed as drawn.
        chunks.append(to_axes.transform(line.get_transform().transform(thin)))
        weights.append(np.full(len(thin), float(step)))
    for coll in ax.collections:
        offsets = np.asarray(coll.get_offsets(), dtype=np.float64).reshape(-1, 2)
        if len(offsets):
            chunks.append(to_axes.transform(coll.get_offset_transform().transform(offsets)))
            weights.append(np.ones(len(offsets)))
    if not chunks:
        return np.empty((0, 2)), np.empty(0)
    return np.concatenate(chunks), np.concatenate(weights)


def best_location(ax: Axes, legend: Legend, renderer: object) -> str:
    """The location code ``"best"`` would choose for ``legend`` in ``ax``, judged on thinned data.

    Each candidate place is scored by the (weighted) number of data points the legend's box would cover;
    the first candidate of the lowest score wins, in matplotlib's order (:data:`CANDIDATES`).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (2-D) the legend belongs to.
    legend : matplotlib.legend.Legend
        The legend, at a fixed location (its size is measured, and at ``"best"`` that would run
        matplotlib's search).
    renderer : matplotlib.backend_bases.RendererBase
        The figure canvas's renderer (for the legend's size).

    Returns
    -------
    str
        A matplotlib location code, e.g. ``"upper right"``.
    """
    box = ax.get_window_extent(renderer)
    size = legend.get_window_extent(renderer)
    if box.width <= 0 or box.height <= 0:
        return CANDIDATES[0][0]
    w, h = size.width / box.width, size.height / box.height
    pad_px = legend.borderaxespad * legend.prop.get_size_in_points() * ax.figure.dpi / 72.0
    px, py = pad_px / box.width, pad_px / box.height
    xy, weight = _points(ax)
    best, best_score = CANDIDATES[0][0], np.inf
    for name, fx, fy in CANDIDATES:
        x0 = px + fx * (1.0 - w - 2.0 * px)
        y0 = py + fy * (1.0 - h - 2.0 * py)
        inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x0 + w) & (xy[:, 1] >= y0) & (xy[:, 1] <= y0 + h)
        score = float(weight[inside].sum())
        if score == 0.0:
            return name
        if score < best_score:
            best, best_score = name, score
    return best


def place_legends(fig: Figure) -> None:
    """Fix every legend of ``fig`` left at ``loc="best"`` on 2-D axes where :func:`best_location` puts it.

    The axes' limits are settled first (autoscaling, equal aspect), as the draw would settle them. Legends
    of 3-D axes and figure legends are left to matplotlib.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, on a canvas with a renderer (Agg).
    """
    get_renderer = getattr(fig.canvas, "get_renderer", None)
    if get_renderer is None:
        return
    renderer = get_renderer()
    for ax in fig.axes:
        legend = ax.get_legend()
        # `_get_loc` is matplotlib's own reading of the location (0 is "best"); without it, leave it be.
        get_loc = getattr(legend, "_get_loc", None)
        if legend is None or get_loc is None or get_loc() != 0 or ax.name != "rectilinear":
            continue
        ax.get_xlim()  # settles the autoscaled limits
        ax.apply_aspect()
        # Measured at a fixed place: measuring it at "best" would run matplotlib's own search.
        legend.set_loc(CANDIDATES[0][0])
        legend.set_loc(best_location(ax, legend, renderer))
