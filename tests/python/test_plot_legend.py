"""Legends placed once on thinned data (blucy.plot_legend) land where the data are not."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from blucy.plot_legend import CANDIDATES, MAX_VERTICES, best_location, place_legends


def _axes_with(x: np.ndarray, y: np.ndarray):
    fig = Figure(figsize=(6, 4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(x, y, label="trace")
    ax.plot(x, 0.5 * y, label="half")
    ax.legend()
    return fig, ax


def _matplotlib_best(fig, ax) -> str:
    """Where matplotlib's own search put the legend after a draw (the candidate nearest its corner)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = ax.get_window_extent(renderer)
    leg = ax.get_legend().get_window_extent(renderer)
    fx = (leg.x0 - box.x0) / max(box.width - leg.width, 1e-9)
    fy = (leg.y0 - box.y0) / max(box.height - leg.height, 1e-9)
    return min(CANDIDATES, key=lambda c: (c[1] - fx) ** 2 + (c[2] - fy) ** 2)[0]


@pytest.mark.parametrize(
    ("shape", "avoid"),
    [
        # A rising ramp fills the upper right and lower left corners.
        (lambda t: t, {"upper right", "lower left"}),
        # A falling ramp fills the upper left and lower right corners.
        (lambda t: 1.0 - t, {"upper left", "lower right"}),
    ],
)
def test_legend_avoids_the_data_as_best_does(shape, avoid):
    t = np.linspace(0.0, 1.0, 20 * MAX_VERTICES)
    fig, ax = _axes_with(t, shape(t))
    renderer = fig.canvas.get_renderer()
    ax.get_legend().set_loc("upper right")
    chosen = best_location(ax, ax.get_legend(), renderer)
    assert chosen not in avoid
    fig_ref, ax_ref = _axes_with(t, shape(t))
    assert _matplotlib_best(fig_ref, ax_ref) not in avoid
    place_legends(fig)
    assert ax.get_legend()._get_loc() != 0


def test_an_explicit_location_is_kept():
    t = np.linspace(0.0, 1.0, 100)
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(t, t, label="trace")
    ax.legend(loc="upper left")
    place_legends(fig)
    assert ax.get_legend()._get_loc() == 2  # matplotlib's code of "upper left"


def test_the_weights_stand_for_the_thinned_vertices():
    from blucy.plot_legend import _points

    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    n = 50 * MAX_VERTICES + 7
    ax.plot(np.linspace(0, 1, n), np.linspace(0, 1, n))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    xy, weight = _points(ax)
    assert len(xy) <= MAX_VERTICES
    assert abs(weight.sum() - n) < weight.max()
    # In axes fractions: the limits are the axes' edges.
    np.testing.assert_allclose(xy[0], [0.0, 0.0], atol=1e-12)


def test_placing_and_drawing_never_run_matplotlibs_search(monkeypatch):
    from matplotlib.legend import Legend

    t = np.linspace(0.0, 1.0, 5000)
    fig, ax = _axes_with(t, np.sin(6 * t))

    def searched(*_args, **_kwargs):
        raise AssertionError("matplotlib searched for the best place")

    monkeypatch.setattr(Legend, "_find_best_position", searched)
    place_legends(fig)
    fig.canvas.draw()
    assert ax.get_legend()._get_loc() != 0
