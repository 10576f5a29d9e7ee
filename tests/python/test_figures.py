"""The figures show what an engineer checks first, without empty panels, with one unit per quantity."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blucy
from blucy import plots


@pytest.fixture(scope="module")
def runs() -> list[blucy.SimulationResult]:
    return [blucy.simulate(case=c, duration=200.0) for c in (1, 2)]


def _labels(fig) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes if ax.get_visible()]


def test_rpm_figure_names_idle_thrusters_instead_of_drawing_them(runs):
    fig = plots.rpm(runs)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 4  # the surge and vertical pairs; the lateral pair idles
    title = fig._suptitle.get_text()
    assert "idle" in title and "T5 lateral fore" in title and "T6 lateral aft" in title
    for ax in visible:
        # actual and commanded for each run, and the two rpm-limit lines
        assert len(ax.get_lines()) == 2 * len(runs) + 2
        limits = sorted({line.get_ydata()[0] for line in ax.get_lines()[-2:]})
        assert limits == [-1800.0, 1800.0]


def test_errors_figure_has_cross_track_and_depth_for_both_cases(runs):
    fig = plots.errors(runs)
    assert _labels(fig) == ["cross-track error y_e [m]", "depth error z_e [m]"]
    for ax in fig.axes:
        assert len([ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]) == len(runs)
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(), runs[0].y_e)


def test_estimate_figure_draws_the_true_disturbance_and_the_bound(runs):
    fig = plots.estimate(runs)
    texts = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert any("true disturbance (Case 2)" in t for t in texts)
    assert not any("true disturbance (Case 1)" in t for t in texts)  # Case 1 has none
    assert any(t.startswith("bound d_max") for t in texts)


def test_one_unit_per_quantity_across_figures(runs):
    labels = _labels(plots.states(runs)) + _labels(plots.tracking(runs)) + _labels(plots.estimate(runs))
    assert "r [deg/s]" in labels
    assert not any("rad/s" in lab for lab in labels)


def test_tracking_figure_draws_the_desired_heading_wrapped_about_the_heading(runs):
    # psi_d is drawn as the unwrapped heading plus the heading error wrapped to [-pi, pi), element by
    # element as Python's float remainder wraps it: the vectorised form gives the same bits.
    fig = plots.tracking(runs)
    lines = {line.get_label(): line for line in fig.axes[3].get_lines()}
    deg = 180 / math.pi
    for i, res in enumerate(runs):
        lab = plots._label(res, i)
        psi = np.unwrap(res.eta[:, 5])
        wrapped = [
            (a - b + math.pi) % (2 * math.pi) - math.pi for a, b in zip(res.psi_d, res.eta[:, 5], strict=True)
        ]
        expected = (psi + np.asarray(wrapped)) * deg
        drawn = np.asarray(lines[f"psi_d ({lab})"].get_ydata())
        assert drawn.tobytes() == expected.tobytes()
