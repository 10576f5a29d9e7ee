"""Figures in the spirit of the paper's Figures 5-10, for one or several runs (e.g. Case 1 and Case 2).

Figures are built with :class:`matplotlib.figure.Figure` and the Agg canvas, without pyplot, so they
work headless and never touch the global pyplot state; save them with ``fig.savefig(path)``.
"""

from __future__ import annotations

import functools
import math
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from blucy.plot_events import describe, mark_plan, mark_times
from blucy.plot_layout import GridLayout

if TYPE_CHECKING:
    from blucy.mission import Mission

__all__ = [
    "Run",
    "comparison",
    "environment",
    "errors",
    "estimate",
    "has_sea",
    "mission_plan",
    "path",
    "rpm",
    "save",
    "states",
    "tracking",
    "weights",
]

_STYLES = ("-", "--", "-.", ":")


class Run(Protocol):
    """What a figure reads from a run (a :class:`blucy.SimulationResult`, which this module does not import).

    Attributes
    ----------
    label : str
        Name for legends.
    mission : Mission or None
        The mission flown.
    config_toml, vehicle_toml : str
        The configuration and vehicle used, as TOML (for limits and bounds; may be empty).
    """

    label: str
    mission: Mission | None
    config_toml: str
    vehicle_toml: str

    def __getattr__(self, name: str) -> np.ndarray:
        """A log column by name (``t``, ``eta``, ``rpm``...)."""
        ...


#: Most samples of a run a figure draws; a longer log is drawn every k-th sample. A figure 12 inches
#: wide at 120 dpi has 1440 pixels across: 20,000 samples per line stay much finer than the pixels, and a
#: 30 km survey's million-step log plots in a second instead of tens of seconds.
MAX_PLOT_SAMPLES = 20_000

#: Most waypoint labels a plan view writes; denser missions label every k-th waypoint (and the last).
MAX_WAYPOINT_LABELS = 20


class _Thinned:
    """A run seen through every ``step``-th row of its log (everything else passed through)."""

    def __init__(self, run: Run, step: int) -> None:
        self._run = run
        self._step = step
        self._n = len(run.t)

    def _cut(self, value: object) -> object:
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == self._n:
            return value[:: self._step]
        return value

    def __getattr__(self, name: str) -> object:
        return self._cut(getattr(self._run, name))

    def __getitem__(self, name: str) -> object:
        return self._cut(self._run[name])


def _thin_runs(fn: Callable[..., Figure]) -> Callable[..., Figure]:
    """Decorate a figure function so that its runs are drawn from at most :data:`MAX_PLOT_SAMPLES` rows."""

    @functools.wraps(fn)
    def wrapper(results: Sequence[Run], *args: object, **kwargs: object) -> Figure:
        thinned = [
            r if len(r.t) <= MAX_PLOT_SAMPLES else _Thinned(r, math.ceil(len(r.t) / MAX_PLOT_SAMPLES))
            for r in results
        ]
        return fn(thinned, *args, **kwargs)

    return wrapper


def _figure(width: float, height: float) -> Figure:
    """A figure on an Agg canvas, laid out by :class:`blucy.plot_layout.GridLayout` when it is drawn."""
    fig = Figure(figsize=(width, height), layout=GridLayout())
    FigureCanvasAgg(fig)
    return fig


def plain(text: str) -> str:
    """User text (a mission or run name) as matplotlib shows it literally: ``$`` never starts mathtext."""
    return text.replace("$", r"\$")


def _label(res: Run, i: int) -> str:
    return plain(res.label) if res.label else f"run {i + 1}"


def _style(i: int) -> str:
    return _STYLES[i % len(_STYLES)]


def _events_title(results: Sequence[Run]) -> str:
    """Thruster failures, their detection and the fail-safe, as a title line (``""`` without any)."""
    text = describe(results)
    return plain(f"thruster failures: {text}") if text else ""


def _plan_axes(ax, title: str) -> None:
    """Label ``ax`` as a plan view: east on the horizontal axis, north up, equal scales."""
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)


def _panel(ax, ylabel: str | None, *, fontsize: float | None = None, legend: dict | None = None) -> None:
    """Finish a panel: its y label (``fontsize``), the light grid, a legend (``legend``: its keywords)."""
    if ylabel is not None:
        ax.set_ylabel(ylabel, **({} if fontsize is None else {"fontsize": fontsize}))
    ax.grid(True, lw=0.3)
    if legend is not None:
        ax.legend(**legend)


def _time_label(*axes) -> None:
    """Label the time axis of ``axes`` (the bottom row of a grid sharing it)."""
    for ax in axes:
        ax.set_xlabel("t [s]")


def _time_grid(
    results: Sequence[Run],
    shape: tuple[int, int],
    size: tuple[float, float],
    panels: Sequence[tuple[str, Callable[[Run], np.ndarray | None]]],
    lw: float,
    ylabel_size: float | None = None,
) -> tuple[Figure, np.ndarray]:
    """A grid of time histories with a shared time axis, ``panels`` row by row.

    Each panel is ``(ylabel, series)``; ``series(res)`` is what to plot against ``res.t`` for every run
    (``None`` to skip that run). The bottom row gets the time label, the first panel the legend.
    """
    fig = _figure(*size)
    axes = fig.subplots(*shape, sharex=True)
    for ax, (name, series) in zip(axes.flat, panels, strict=True):
        for i, res in enumerate(results):
            y = series(res)
            if y is not None:
                ax.plot(res.t, y, _style(i), lw=lw, label=_label(res, i))
        _panel(ax, name, fontsize=ylabel_size)
    _time_label(*axes[-1])
    axes[0, 0].legend(fontsize=7)
    return fig, axes


def save(fig: Figure, file: str | Path, dpi: int = 120) -> Path:
    """Save ``fig`` atomically (temporary file + rename): PNG drawn in one pass, or by its suffix's format.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    file : str or pathlib.Path
        Target file.
    dpi : int, optional
        Resolution.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from blucy.figure_files import save as save_file

    return save_file(fig, Path(file), dpi)


def _waypoints(ax_plan, mission: Mission | None, ax_3d=None) -> None:
    if mission is None:
        return
    wp = mission.waypoints
    dense = len(wp) > 200
    ax_plan.plot(wp[:, 1], wp[:, 0], "k:", lw=0.5 if dense else 0.8, label="path")
    ax_plan.plot(wp[:, 1], wp[:, 0], "ko", ms=1 if dense else 3, label="waypoints")
    # Label at most MAX_WAYPOINT_LABELS waypoints: every k-th one and the last.
    every = max(1, math.ceil(len(wp) / MAX_WAYPOINT_LABELS))
    for k in sorted(set(range(0, len(wp), every)) | {len(wp) - 1}):
        n, e = wp[k, 0], wp[k, 1]
        ax_plan.annotate(f"WP{k}", (e, n), fontsize=6, xytext=(2, 2), textcoords="offset points")
    if ax_3d is not None:
        ax_3d.plot(wp[:, 1], wp[:, 0], wp[:, 2], "k:", lw=0.8)
        ax_3d.scatter(wp[:, 1], wp[:, 0], wp[:, 2], c="k", s=1 if dense else 6)


@_thin_runs
def path(results: Sequence[Run], mission: Mission | None = None) -> Figure:
    """3D view and plan view of the vehicle's path with the waypoints (paper Figs 5 and 6).

    With a tether (``[scenario.tether]``), a few snapshots of the cable's shape are drawn in grey.

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay (e.g. Case 1 and Case 2).
    mission : Mission, optional
        Waypoints to draw; by default the first result's mission.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (east on the horizontal axis, north up; depth increases downwards in 3D).
    """
    mission = mission or (results[0].mission if results else None)
    fig = _figure(12, 5.5)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax = fig.add_subplot(1, 2, 2)
    _waypoints(ax, mission, ax3)
    from blucy.plots_tether import draw_shapes

    for i, res in enumerate(results):
        eta = res.eta
        ls = _style(i)
        ax3.plot(eta[:, 1], eta[:, 0], eta[:, 2], ls, lw=1.2, label=_label(res, i))
        ax.plot(eta[:, 1], eta[:, 0], ls, lw=1.2, label=_label(res, i))
        draw_shapes(ax3, ax, res, i)
    ax3.set_xlabel("east [m]")
    ax3.set_ylabel("north [m]")
    ax3.set_zlabel("depth [m]")
    ax3.invert_zaxis()
    ax3.set_title("path (3D)")
    ax3.legend(fontsize=7)
    _plan_axes(ax, "path (plan view)")
    mark_plan(ax, results)
    if events := _events_title(results):
        fig.suptitle(f"{events}\n(x: failure, o: detected, *: fail-safe)", fontsize=8)
    _panel(ax, None, legend={"fontsize": 7})
    return fig


def mission_plan(mission: Mission) -> Figure:
    """Plan view and depth profile of a mission's waypoints (``blucy mission show``).

    Parameters
    ----------
    mission : Mission
        The mission.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig = _figure(11, 4.5)
    ax = fig.add_subplot(1, 2, 1)
    _waypoints(ax, mission)
    _plan_axes(ax, f"{plain(mission.name)}: plan view")
    ax.grid(True, lw=0.3)
    ax2 = fig.add_subplot(1, 2, 2)
    s = np.concatenate([[0.0], np.cumsum([leg.length_xy for leg in mission.legs()])])
    ax2.plot(s, mission.waypoints[:, 2], "ko-", ms=3)
    ax2.invert_yaxis()
    ax2.set_xlabel("horizontal path length [m]")
    ax2.set_ylabel("depth [m]")
    ax2.grid(True, lw=0.3)
    ax2.set_title("depth profile")
    return fig


@_thin_runs
def states(results: Sequence[Run]) -> Figure:
    """Body velocities and attitude: u, v, w, p, q, r, phi, theta, psi (paper Fig 7).

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay.

    Returns
    -------
    matplotlib.figure.Figure
        A 3 x 3 grid.
    """
    deg = 180 / math.pi
    specs = [
        ("nu", 0, "u [m/s]", 1.0),
        ("nu", 1, "v [m/s]", 1.0),
        ("nu", 2, "w [m/s]", 1.0),
        ("nu", 3, "p [deg/s]", deg),
        ("nu", 4, "q [deg/s]", deg),
        ("nu", 5, "r [deg/s]", deg),
        ("eta", 3, "phi [deg]", deg),
        ("eta", 4, "theta [deg]", deg),
        ("eta", 5, "psi [deg]", deg),
    ]
    panels = [
        (name, lambda res, col=col, j=j, scale=scale: res[col][:, j] * scale) for col, j, name, scale in specs
    ]
    return _time_grid(results, (3, 3), (12, 8), panels, lw=0.9)[0]


@functools.lru_cache(maxsize=8)
def _toml(text: str) -> dict:
    """``text`` parsed (``{}`` if empty or invalid); cached, as several figures read the same runs' TOML.

    The dictionary is shared between callers: read it, never change it.
    """
    try:
        return tomllib.loads(text) if text else {}
    except tomllib.TOMLDecodeError:
        return {}


def _thrusters(results: Sequence[Run]) -> list[dict]:
    """The ``[[thrusters]]`` tables of the first run's vehicle (names and limits), or ``[]``."""
    for res in results:
        th = _toml(getattr(res, "vehicle_toml", "")).get("thrusters")
        if th:
            return list(th)
    return []


_ROLE_NAMES = ("surge stbd", "surge port", "vertical fore", "vertical aft", "lateral fore", "lateral aft")


def _saturation_marks(ax, res: Run) -> None:
    """Shade the times at which some thruster was at its limit."""
    sat = np.asarray(res.saturated) > 0.5
    if not sat.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate(([0], sat.astype(np.int8), [0]))))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(res.t[a], res.t[min(b, len(res.t) - 1)], color="tab:red", alpha=0.15, lw=0)


@_thin_runs
def rpm(results: Sequence[Run]) -> Figure:
    """Thruster speeds, commanded against actual, with the rpm limits and the saturated times (paper Fig 8).

    One panel per thruster that turned; thrusters that stayed at 0 rpm in every run (the lateral pair,
    which the allocation leaves idle in underactuated path following) are named in the title instead of
    drawn as empty panels. Dashed red lines are each thruster's ``max_rpm``; red shading marks the times
    at which some thruster was at its thrust or rpm limit (in any of the runs).

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per active thruster, two columns.
    """
    thrusters = _thrusters(results)
    n = max((res.rpm.shape[1] for res in results), default=0)
    active = [k for k in range(n) if any(np.max(np.abs(res.rpm[:, k]), initial=0.0) > 1.0 for res in results)]
    idle = [k for k in range(n) if k not in active]
    rows = max(1, math.ceil(len(active) / 2))
    fig = _figure(12, 2.4 * rows + 1.2)
    axes = np.atleast_1d(fig.subplots(rows, 2, sharex=True, squeeze=False)).reshape(rows, 2)
    for ax, k in zip(axes.flat, active, strict=False):
        for i, res in enumerate(results):
            ls = _style(i)
            lab = _label(res, i)
            line = ax.plot(res.t, res.rpm[:, k], ls, lw=1.0, label=f"actual ({lab})")[0]
            ax.plot(
                res.t,
                res.rpm_cmd[:, k],
                ls,
                lw=0.6,
                color=line.get_color(),
                alpha=0.5,
                label=f"commanded ({lab})",
            )
        for res in results:
            _saturation_marks(ax, res)
        mark_times(ax, results)
        limit = thrusters[k].get("max_rpm") if k < len(thrusters) else None
        if limit:
            for sign in (1, -1):
                ax.axhline(sign * limit, color="tab:red", ls="--", lw=0.8)
        name = _ROLE_NAMES[k] if k < len(_ROLE_NAMES) else ""
        _panel(ax, f"T{k + 1} {name}\n[rpm]", fontsize=8)
    for ax in list(axes.flat)[len(active) :]:
        ax.set_visible(False)
    _time_label(*axes[-1])
    if active:
        axes.flat[0].legend(fontsize=6, ncol=2)
    title = (
        "thruster speeds: thick actual, thin commanded; dashed red: rpm limit; red band: a thruster saturated"
    )
    sat = [
        f"{_label(res, i)} {100 * float(np.mean(np.asarray(res.saturated) > 0.5)):.2f} %"
        for i, res in enumerate(results)
    ]
    if sat:
        title += f"\ntime with a saturated thruster: {', '.join(sat)}"
    if idle:
        names = ", ".join(f"T{k + 1} {_ROLE_NAMES[k] if k < len(_ROLE_NAMES) else ''}".strip() for k in idle)
        title += f"\nidle throughout (0 rpm in every run): {names}"
    if events := _events_title(results):
        title += f"\n{events} (red dashed: failure, orange dotted: detected, black: fail-safe)"
    fig.suptitle(title, fontsize=9)
    return fig


@_thin_runs
def errors(results: Sequence[Run]) -> Figure:
    """Cross-track error ``y_e`` and depth error ``z_e`` over time, the first thing to check of a run.

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay (e.g. Case 1 and Case 2).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels sharing the time axis; the legend gives each run's RMS values (``docs/metrics.md``).
    """
    fig = _figure(12, 6)
    ax_y, ax_z = fig.subplots(2, 1, sharex=True)
    for i, res in enumerate(results):
        ls = _style(i)
        lab = _label(res, i)
        m = res.metrics() if hasattr(res, "metrics") else {}
        xte = m.get("xte_rms_straight", math.nan)
        depth = m.get("depth_rms", math.nan)
        ax_y.plot(res.t, res.y_e, ls, lw=0.9, label=f"{lab}: RMS on straight legs {xte:.3f} m")
        ax_z.plot(res.t, res.z_e, ls, lw=0.9, label=f"{lab}: RMS after settling {depth:.3f} m")
    for ax, name in ((ax_y, "cross-track error y_e [m]"), (ax_z, "depth error z_e [m]")):
        ax.axhline(0.0, color="k", lw=0.5)
        _panel(ax, name, legend={"fontsize": 7})
    _time_label(ax_z)
    for ax in (ax_y, ax_z):
        mark_times(ax, results)
    title = "path-following errors (positive y_e: starboard of the path; positive z_e: too deep)"
    if events := _events_title(results):
        title += f"\n{events}"
    ax_y.set_title(title)
    return fig


@_thin_runs
def tracking(results: Sequence[Run]) -> Figure:
    """Controlled states against their references: u vs u_r, w vs w_r, r vs r_r, psi vs psi_d (Fig 9).

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay.

    Returns
    -------
    matplotlib.figure.Figure
        Four panels.
    """
    fig = _figure(12, 8)
    axes = fig.subplots(4, 1, sharex=True)
    deg = 180 / math.pi
    for i, res in enumerate(results):
        ls = _style(i)
        lab = _label(res, i)
        axes[0].plot(res.t, res.nu[:, 0], ls, lw=1.0, label=f"u ({lab})")
        axes[0].plot(res.t, res.x_r[:, 0], ls, lw=0.7, color="k", alpha=0.6, label=f"u_r ({lab})")
        axes[1].plot(res.t, res.nu[:, 2], ls, lw=1.0, label=f"w ({lab})")
        axes[1].plot(res.t, res.x_r[:, 1], ls, lw=0.7, color="k", alpha=0.6, label=f"w_r ({lab})")
        axes[2].plot(res.t, res.nu[:, 5] * deg, ls, lw=1.0, label=f"r ({lab})")
        axes[2].plot(res.t, res.x_r[:, 2] * deg, ls, lw=0.7, color="k", alpha=0.6, label=f"r_r ({lab})")
        psi = np.unwrap(res.eta[:, 5])
        # The heading error wrapped to [-pi, pi): numpy's float remainder is Python's (fmod, then the
        # divisor's sign), so these are the values the element-by-element loop gave, bit for bit.
        psi_d = psi + (np.remainder(np.asarray(res.psi_d) - res.eta[:, 5] + math.pi, 2 * math.pi) - math.pi)
        axes[3].plot(res.t, psi * deg, ls, lw=1.0, label=f"psi ({lab})")
        axes[3].plot(res.t, psi_d * deg, ls, lw=0.7, color="k", alpha=0.6, label=f"psi_d ({lab})")
    for ax, name in zip(axes, ("u [m/s]", "w [m/s]", "r [deg/s]", "psi [deg] (unwrapped)"), strict=True):
        _panel(ax, name, legend={"fontsize": 6, "ncol": 4})
        mark_times(ax, results)
    _time_label(axes[-1])
    if events := _events_title(results):
        fig.suptitle(events, fontsize=8)
    return fig


@_thin_runs
def weights(results: Sequence[Run]) -> Figure:
    """Norm of the RBF network's weights ``||W_hat||`` over time (paper Fig 10).

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay.

    Returns
    -------
    matplotlib.figure.Figure
        One panel.
    """
    fig = _figure(10, 4)
    ax = fig.add_subplot(1, 1, 1)
    for i, res in enumerate(results):
        ax.plot(res.t, res.w_norm, _style(i), lw=1.0, label=_label(res, i))
    _time_label(ax)
    _panel(ax, "||W_hat||", legend={"fontsize": 7})
    ax.set_title("RBF network weights")
    return fig


@_thin_runs
def estimate(results: Sequence[Run]) -> Figure:
    """The controller's uncertainty estimate against the true disturbance, and ``D_hat`` with its bound.

    Left: ``Delta_hat + D_hat tanh(E_x / eps)`` (the network plus observer estimate of the lumped
    uncertainty) and, thin black, the true external disturbance as an acceleration of the same channel
    (``d_true``; the estimate also carries the model error, so the two differ by it). Right: the observer
    gains ``D_hat`` with the projection bound ``d_max`` of the configuration (dashed red).

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay.

    Returns
    -------
    matplotlib.figure.Figure
        Three rows (u, w, r), two columns.
    """
    fig = _figure(12, 7)
    axes = fig.subplots(3, 2, sharex=True)
    deg = 180 / math.pi
    for j, ch in enumerate(("u", "w", "r")):
        scale, unit = (deg, "deg/s²") if ch == "r" else (1.0, "m/s²")
        ax_e, ax_d = axes[j]
        for i, res in enumerate(results):
            ls = _style(i)
            lab = _label(res, i)
            ax_e.plot(res.t, res.estimate[:, j] * scale, ls, lw=0.9, label=f"estimate ({lab})")
            if "d_true" in getattr(res, "columns", {}) and np.any(res.d_true[:, j] != 0.0):
                ax_e.plot(
                    res.t,
                    res.d_true[:, j] * scale,
                    ls,
                    lw=0.7,
                    color="k",
                    alpha=0.7,
                    label=f"true disturbance ({lab})",
                )
            ax_d.plot(res.t, res.d_hat[:, j] * scale, ls, lw=0.9, label=_label(res, i))
        bounds = set()
        for res in results:
            d_max = (
                _toml(getattr(res, "config_toml", "")).get("controller", {}).get("naismc", {}).get("d_max")
            )
            if isinstance(d_max, list) and len(d_max) > j and d_max[j] > 0:
                bounds.add(float(d_max[j]))
        for b in sorted(bounds):
            ax_d.axhline(b * scale, color="tab:red", ls="--", lw=0.8, label=f"bound d_max = {b * scale:.3g}")
        _panel(ax_e, f"{ch} channel [{unit}]", fontsize=8, legend={"fontsize": 6, "ncol": 2})
        _panel(ax_d, f"D_hat {ch} [{unit}]", fontsize=8, legend={"fontsize": 6})
    _time_label(*axes[-1])
    axes[0, 0].set_title("estimated uncertainty vs true external disturbance")
    axes[0, 1].set_title("observer gains D_hat and their bound")
    return fig


def has_sea(results: Sequence[Run]) -> bool:
    """Whether any run had moving water (a current or waves) at the vehicle.

    Parameters
    ----------
    results : sequence of Run
        The runs.

    Returns
    -------
    bool
        True if the logged current or wave velocity is nonzero somewhere.
    """
    return any(np.any(res.current != 0.0) or np.any(res.wave_velocity != 0.0) for res in results)


@_thin_runs
def environment(results: Sequence[Run]) -> Figure:
    """The water at the vehicle: current and wave particle velocity (NED), and the current's speed.

    Parameters
    ----------
    results : sequence of Run
        Runs to overlay.

    Returns
    -------
    matplotlib.figure.Figure
        Four rows (north, east, down, horizontal speed), two columns (current, waves).
    """
    panels = []
    for j, axis in enumerate(("north", "east", "down")):
        panels.append((f"current {axis} [m/s]", lambda res, j=j: res.current[:, j]))
        panels.append((f"waves {axis} [m/s]", lambda res, j=j: res.wave_velocity[:, j]))
    panels.append(("current speed [m/s]", lambda res: np.hypot(res.current[:, 0], res.current[:, 1])))
    panels.append(("wave speed [m/s]", lambda res: np.linalg.norm(res.wave_velocity, axis=1)))
    fig, axes = _time_grid(results, (4, 2), (12, 8), panels, lw=0.7, ylabel_size=8)
    axes[0, 0].set_title("current at the vehicle (constant + Gauss-Markov, depth profile)")
    axes[0, 1].set_title("wave particle velocity at the vehicle (Airy)")
    return fig


@_thin_runs
def comparison(results: Sequence[Run], mission: Mission | None = None) -> Figure:
    """One comparison of several controllers on one scenario: plan view, cross-track error, u error.

    Parameters
    ----------
    results : sequence of Run
        One run per controller (their labels name the controllers).
    mission : Mission, optional
        Waypoints to draw.

    Returns
    -------
    matplotlib.figure.Figure
        Three panels.
    """
    mission = mission or (results[0].mission if results else None)
    fig = _figure(13, 5)
    ax0, ax1, ax2 = fig.subplots(1, 3)
    _waypoints(ax0, mission)
    for i, res in enumerate(results):
        ls = _style(i)
        ax0.plot(res.eta[:, 1], res.eta[:, 0], ls, lw=1.0, label=_label(res, i))
        ax1.plot(res.t, res.y_e, ls, lw=0.9, label=_label(res, i))
        ax2.plot(res.t, res.nu[:, 0] - res.x_r[:, 0], ls, lw=0.9, label=_label(res, i))
    _plan_axes(ax0, "path")
    _time_label(ax1, ax2)
    for ax, name in ((ax0, None), (ax1, "cross-track error y_e [m]"), (ax2, "u - u_r [m/s]")):
        _panel(ax, name, legend={"fontsize": 7})
    return fig
