"""Every figure's decorations stay inside the figure and off the other axes, whichever engine lays it out."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

import blucy
from blucy import plots, plots_tether
from blucy.config import apply_overrides, parse_thruster_failure
from blucy.plot_layout import GridLayout, _plain_grid


@pytest.fixture(scope="module")
def runs() -> list[blucy.SimulationResult]:
    # Case 2 with a failed surge thruster: event marks and a suptitle of several lines.
    # A current and waves give the environment figure its panels.
    failed = apply_overrides(
        blucy.Config.case2(),
        thruster_failures=[parse_thruster_failure("1@60")],
        current=(0.2, 90.0),
        waves={"hs": 0.3, "tp": 4.0},
        duration=150.0,
    )
    return [blucy.simulate(case=1, duration=150.0), blucy.simulate(config=failed, label="Case 2")]


def _drawn(fig: Figure) -> object:
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _overlap(a, b) -> float:
    """The area two boxes share (pixels squared)."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def _check_layout(fig: Figure) -> None:
    """Each visible axes with its tick labels, axis labels and title lies inside the figure, does not
    reach another axes' decorations, and the suptitle lies above every axes."""
    renderer = _drawn(fig)
    width, height = fig.bbox.width, fig.bbox.height
    axes = [ax for ax in fig.axes if ax.get_visible()]
    boxes = [ax.get_tightbbox(renderer) for ax in axes]
    for ax, box in zip(axes, boxes, strict=True):
        assert box.x0 >= -0.5 and box.y0 >= -0.5, (ax.get_ylabel(), box)
        assert box.x1 <= width + 0.5 and box.y1 <= height + 0.5, (ax.get_ylabel(), box)
    for (a, ba), (b, bb) in itertools.combinations(zip(axes, boxes, strict=True), 2):
        assert _overlap(ba, bb) < 1.0, (a.get_ylabel(), b.get_ylabel(), ba, bb)
    title = fig._suptitle
    if title is not None and title.get_text():
        top = title.get_window_extent(renderer)
        assert top.y1 <= height + 0.5
        for box in boxes:
            assert _overlap(top, box) < 1.0


@pytest.mark.parametrize(
    "make",
    [plots.states, plots.estimate, plots.rpm, plots.tracking, plots.errors, plots.weights, plots.environment],
    ids=lambda f: f.__name__,
)
def test_time_figures_are_laid_out_as_grids_without_overlaps(runs, make):
    fig = make(runs)
    assert isinstance(fig.get_layout_engine(), GridLayout)
    assert _plain_grid(fig) is not None  # laid out by the grid's own measurement, not the fallback
    _check_layout(fig)


def test_comparison_and_mission_plan_are_laid_out_without_overlaps(runs):
    mission = blucy.bundled_mission()
    for fig in (plots.comparison(runs, mission), plots.mission_plan(mission)):
        _check_layout(fig)


def test_the_grid_gives_equal_boxes_per_row_and_column(runs):
    fig = plots.states(runs)
    _drawn(fig)
    pos = np.array([ax.get_position().bounds for ax in fig.axes])  # x0, y0, w, h
    np.testing.assert_allclose(pos[:, 2], pos[0, 2], rtol=1e-12)
    np.testing.assert_allclose(pos[:, 3], pos[0, 3], rtol=1e-12)
    # rows share their bottoms, columns their lefts
    np.testing.assert_allclose(pos.reshape(3, 3, 4)[:, :, 1], pos.reshape(3, 3, 4)[:, :1, 1].repeat(3, 1))
    np.testing.assert_allclose(pos.reshape(3, 3, 4)[:, :, 0], pos.reshape(3, 3, 4)[:1, :, 0].repeat(3, 0))
    # the boxes fill most of the figure: the margins are the decorations, not fixed fractions
    assert pos[0, 2] * 3 > 0.8


def test_figures_with_3d_axes_or_ratios_fall_back_to_constrained_layout(runs):
    fig = plots.path(runs)
    assert _plain_grid(fig) is None
    _check_layout(fig)
    ratios = Figure(figsize=(6, 4), layout=GridLayout())
    FigureCanvasAgg(ratios)
    ratios.subplots(1, 2, width_ratios=[2, 1])
    assert _plain_grid(ratios) is None
    twinned = Figure(figsize=(6, 4), layout=GridLayout())
    FigureCanvasAgg(twinned)
    twinned.subplots().twinx()
    assert _plain_grid(twinned) is None


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e7])
@pytest.mark.parametrize("shape", [(1, 1), (2, 3), (4, 1)])
def test_long_labels_offsets_and_titles_are_given_room(scale, shape):
    fig = Figure(figsize=(9, 6), layout=GridLayout())
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(*shape, sharex=True)).reshape(shape)
    t = np.linspace(0.0, 1000.0, 200)
    for k, ax in enumerate(axes.flat):
        ax.plot(t, scale * (1e3 + np.sin(t / (k + 3))))  # offset texts at the extreme scales
        ax.set_ylabel(f"y{k} [unit]")
        ax.set_title(f"panel {k}", loc="left")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("a suptitle\non two lines")
    _check_layout(fig)


def test_an_axes_with_a_fixed_aspect_box_falls_back():
    fig = Figure(figsize=(6, 4), layout=GridLayout())
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.set_aspect("equal", adjustable="box")
    assert _plain_grid(fig) is None
    ax.plot([0, 1], [0, 2])
    _check_layout(fig)


def test_tether_figure_is_laid_out_without_overlaps():
    res = [blucy.simulate(case=1, duration=60.0, tether=True)]
    assert plots_tether.has_tether(res)
    _check_layout(plots_tether.tether(res))


def test_the_fallback_is_constrained_layout_with_the_same_pads():
    pads = {"w_pad": 0.1, "h_pad": 0.2, "wspace": 0.05, "hspace": 0.06}
    placed = []
    for engine in (GridLayout(**pads), ConstrainedLayoutEngine(**pads)):
        fig = Figure(figsize=(6, 4), layout=engine)
        FigureCanvasAgg(fig)
        ax3 = fig.add_subplot(1, 2, 1, projection="3d")
        ax3.set_title("3D")
        fig.add_subplot(1, 2, 2).set_ylabel("north [m]")
        _drawn(fig)
        placed.append([ax.get_position().bounds for ax in fig.axes])
    np.testing.assert_allclose(placed[0], placed[1], rtol=0, atol=1e-12)
