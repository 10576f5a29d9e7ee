"""Thruster failures, their detection and the fail-safe are marked in the figures, at the times the run's
status gives, and named in the titles; a run without failures has no such marks."""

from __future__ import annotations

import pytest
from conftest import blucy_cli

import blucy
from blucy import plots
from blucy.config import apply_overrides, parse_thruster_failure
from blucy.plot_events import describe, events


def _run(*specs: str, duration: float = 120.0) -> blucy.SimulationResult:
    failures = [parse_thruster_failure(s) for s in specs]
    cfg = apply_overrides(blucy.Config.case1(), thruster_failures=failures, duration=duration)
    return blucy.simulate(config=cfg, label="case $1$")


def _event_lines(fig) -> dict[str, list[float]]:
    """The vertical event lines of every axis: kind -> x positions."""
    out: dict[str, list[float]] = {}
    for ax in fig.axes:
        for line in ax.lines:
            gid = line.get_gid() or ""
            if gid.startswith("event:"):
                out.setdefault(gid.split(":", 1)[1], []).append(float(line.get_xdata()[0]))
    return out


@pytest.fixture(scope="module")
def surge_lost() -> blucy.SimulationResult:
    # Surge thruster 1 dead at 30 s: detected, reallocated, the mission goes on.
    return _run("1@30")


@pytest.fixture(scope="module")
def failsafe() -> blucy.SimulationResult:
    # Both vertical thrusters dead: heave cannot be produced, the fail-safe stops everything.
    return _run("3@20", "4@25", duration=200.0)


def test_events_follow_the_status(surge_lost, failsafe):
    (f,) = surge_lost.status.failures
    kinds = [(e.kind, e.time) for e in events(surge_lost)]
    assert kinds == [("failure", 30.0), ("detected", f["detected_at"])]
    assert f["detected_at"] > 30.0
    assert [e.kind for e in events(failsafe)][-1] == "failsafe"
    assert events(failsafe)[-1].time == failsafe.status.failsafe_at
    text = describe([surge_lost])
    assert "T1 dead at 30.0 s" in text and "detected at" in text


@pytest.mark.parametrize("figure", [plots.rpm, plots.errors, plots.tracking])
def test_time_figures_mark_each_event_at_its_time(figure, surge_lost, failsafe):
    fig = figure([surge_lost])
    marks = _event_lines(fig)
    detected = surge_lost.status.failures[0]["detected_at"]
    assert set(marks) == {"failure", "detected"}
    assert set(marks["failure"]) == {30.0} and set(marks["detected"]) == {detected}
    titles = " ".join(t.get_text() for t in fig.texts) + " ".join(ax.get_title() for ax in fig.axes)
    assert "T1 dead at 30.0 s" in titles
    assert r"case \$1\$" in titles  # the run's name is never read as mathtext
    marks = _event_lines(figure([failsafe]))
    assert marks["failsafe"] and set(marks["failsafe"]) == {failsafe.status.failsafe_at}


def test_the_plan_view_marks_where_the_vehicle_was(surge_lost):
    fig = plots.path([surge_lost])
    plan = fig.axes[1]
    marks = {line.get_gid(): line for line in plan.lines if (line.get_gid() or "").startswith("event:")}
    assert set(marks) == {"event:failure", "event:detected"}
    i = int((surge_lost.t >= 30.0).argmax())
    x = marks["event:failure"]
    assert float(x.get_xdata()[0]) == surge_lost.eta[i, 1] and float(x.get_ydata()[0]) == surge_lost.eta[i, 0]


def test_a_run_without_failures_has_no_marks():
    res = blucy.simulate(case=1, duration=30.0)
    assert events(res) == [] and describe([res]) == ""
    for figure in (plots.rpm, plots.errors, plots.tracking, plots.path):
        assert _event_lines(figure([res])) == {}


def test_the_command_line_draws_the_failures(tmp_path):
    args = ("simulate", "--case", "1", "--duration", "60", "--fail-thruster", "2@20", "--out", "o")
    proc = blucy_cli(*args, cwd=tmp_path)
    assert proc.returncode == 4, proc.stderr  # the time limit: 60 s is not the whole survey
    assert (tmp_path / "o" / "rpm.png").stat().st_size > 0
    assert (tmp_path / "o" / "errors.png").stat().st_size > 0
