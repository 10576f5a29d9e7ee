"""Names, units and descriptions of everything a run produces: the log's signals and the metrics.

The metrics' schema comes from the core (``Metrics::SCHEMA``, one place for the table, the JSON, the CSV
and ``docs/metrics.md``); the log's column layout too (``Log::columns()``). This module adds the flat
(CSV) name, unit and meaning of each scalar signal of the log, described in ``docs/metrics.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

from blucy import _core

__all__ = [
    "COLUMN_WIDTHS",
    "METRICS",
    "SIGNALS",
    "MetricInfo",
    "SignalInfo",
    "column_names",
    "header",
]


@dataclass(frozen=True)
class MetricInfo:
    """One metric: its name, unit (``"1"`` for a ratio) and what it measures."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True)
class SignalInfo:
    """One scalar signal of the log: flat name, the log column it belongs to, unit and meaning."""

    name: str
    column: str
    unit: str
    description: str


#: The metrics in the core's order, by name.
METRICS: dict[str, MetricInfo] = {n: MetricInfo(n, u, d) for n, u, d in _core.metric_schema()}

#: The log columns of the core (name, width) in their order (``Log::columns()``).
COLUMN_WIDTHS: dict[str, int] = dict(_core.log_columns())

_DOF = ("x", "y", "z", "phi", "theta", "psi")
_NU = ("u", "v", "w", "p", "q", "r")
_CH = ("u", "w", "r")
_CH_UNITS = ("m/s", "m/s", "rad/s")
_ACC_UNITS = ("m/s²", "m/s²", "rad/s²")
_TAU = ("X", "Z", "N")
_TAU_UNITS = ("N", "N", "N·m")

# column -> [(flat name, unit, description)]
_LAYOUT: dict[str, list[tuple[str, str, str]]] = {
    "t": [("t", "s", "time")],
    "eta": [
        ("x", "m", "north position (NED)"),
        ("y", "m", "east position (NED)"),
        ("z", "m", "depth (NED, positive down)"),
        ("phi", "rad", "roll angle"),
        ("theta", "rad", "pitch angle"),
        ("psi", "rad", "heading (yaw) angle"),
    ],
    "nu": [
        ("u", "m/s", "surge speed (body)"),
        ("v", "m/s", "sway speed (body)"),
        ("w", "m/s", "heave speed (body)"),
        ("p", "rad/s", "roll rate"),
        ("q", "rad/s", "pitch rate"),
        ("r", "rad/s", "yaw rate"),
    ],
    "x_r": [(f"{c}_r", u, f"{c} reference from the guidance") for c, u in zip(_CH, _CH_UNITS, strict=True)],
    "x_r_dot": [
        (f"{c}_r_dot", u, f"derivative of the {c} reference") for c, u in zip(_CH, _ACC_UNITS, strict=True)
    ],
    "psi_d": [("psi_d", "rad", "desired heading (LOS, eq 16)")],
    "psi_p": [("psi_p", "rad", "path tangent angle")],
    "x_e": [("x_e", "m", "along-track error (eq 8)")],
    "y_e": [("y_e", "m", "cross-track error (eq 8)")],
    "z_e": [("z_e", "m", "vertical (depth) error (eq 8)")],
    "psi_e": [("psi_e", "rad", "heading error psi - psi_d, wrapped")],
    "s": [("s", "m", "horizontal path coordinate of the vehicle's projection")],
    "segment": [("segment", "1", "active path segment (0-based)")],
    "tau_cmd": [
        (f"{f}_cmd", u, f"commanded {f} (controller output)") for f, u in zip(_TAU, _TAU_UNITS, strict=True)
    ],
    "tau_achieved": [
        (f"{f}_achieved", u, f"{f} the thrusters deliver") for f, u in zip(_TAU, _TAU_UNITS, strict=True)
    ],
    "rpm": [(f"rpm_{i}", "rpm", f"shaft speed of thruster {i}") for i in range(1, 7)],
    "rpm_cmd": [(f"rpm_cmd_{i}", "rpm", f"commanded shaft speed of thruster {i}") for i in range(1, 7)],
    "thrust": [(f"thrust_{i}", "N", f"thrust of thruster {i}") for i in range(1, 7)],
    "w_norm": [("w_norm", "mixed", "Frobenius norm of the RBF weights ||W_hat||")],
    "d_hat": [
        (f"d_hat_{c}", u, f"observer gain D_hat of the {c} channel (eq 34)")
        for c, u in zip(_CH, _ACC_UNITS, strict=True)
    ],
    "estimate": [
        (f"estimate_{c}", u, f"estimated lumped uncertainty of the {c} channel")
        for c, u in zip(_CH, _ACC_UNITS, strict=True)
    ],
    "x_hat": [(f"{c}_hat", u, f"state estimator's {c} (eq 30)") for c, u in zip(_CH, _CH_UNITS, strict=True)],
    "tau_dist": [
        (f"{f}_dist", u, f"true external disturbance {f} (body axes)")
        for f, u in zip(("X", "Y", "Z", "K", "M", "N"), ("N", "N", "N", "N·m", "N·m", "N·m"), strict=True)
    ],
    "d_true": [
        (f"d_true_{c}", u, f"true external disturbance as an acceleration of the {c} channel")
        for c, u in zip(_CH, _ACC_UNITS, strict=True)
    ],
    "saturated": [("saturated", "1", "1 when a thruster is at its limit")],
    "thruster_ok": [
        (
            f"thruster_ok_{i}",
            "1",
            f"1 while thruster {i} is considered healthy, 0 once its failure is detected",
        )
        for i in range(1, 7)
    ],
    "failsafe": [("failsafe", "1", "1 while the fail-safe holds every thruster stopped")],
    "emerged": [("emerged", "1", "fraction of the hull height above the water (0 submerged)")],
    "power": [("power", "W", "total shaft power")],
    "eta_nav": [
        (f"{d}_nav", u, f"navigation filter's estimate of {d} (the truth with ideal sensors)")
        for d, u in zip(_DOF, ("m", "m", "m", "rad", "rad", "rad"), strict=True)
    ],
    "nu_nav": [
        (f"{n}_nav", u, f"navigation filter's estimate of {n} (the truth with ideal sensors)")
        for n, u in zip(_NU, ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"), strict=True)
    ],
    "current": [
        (f"current_{c}", "m/s", f"velocity of the current at the vehicle, {d} (NED)")
        for c, d in zip("ned", ("north", "east", "down"), strict=True)
    ],
    "wave_velocity": [
        (f"wave_{c}", "m/s", f"velocity of the wave particles at the vehicle, {d} (NED)")
        for c, d in zip("ned", ("north", "east", "down"), strict=True)
    ],
    "tether_force": [
        (f"tether_{c}", "N", f"force of the tether on the vehicle at its attachment point, {d} (NED)")
        for c, d in zip("ned", ("north", "east", "down"), strict=True)
    ],
    "tether_tau": [
        (f"{f}_tether", u, f"the tether's {f} on the vehicle (body axes, about the body origin)")
        for f, u in zip(("X", "Y", "Z", "K", "M", "N"), ("N", "N", "N", "N·m", "N·m", "N·m"), strict=True)
    ],
    "d_tether": [
        (f"d_tether_{c}", u, f"the tether's wrench as an acceleration of the {c} channel")
        for c, u in zip(_CH, _ACC_UNITS, strict=True)
    ],
}


def column_names(name: str, width: int) -> list[str]:
    """Flat (CSV) names of a logged column.

    Parameters
    ----------
    name : str
        Column name, e.g. ``"eta"``.
    width : int
        Its width.

    Returns
    -------
    list of str
        ``["x", "y", ...]`` for the known vectors, ``[name]`` for a scalar column, ``name_1...`` for a
        column this module does not describe.
    """
    layout = _LAYOUT.get(name)
    if layout is not None and len(layout) == width:
        return [flat for flat, _, _ in layout]
    if width == 1:
        return [name]
    return [f"{name}_{i + 1}" for i in range(width)]


def _signals() -> dict[str, SignalInfo]:
    out: dict[str, SignalInfo] = {}
    for col, width in COLUMN_WIDTHS.items():
        layout = _LAYOUT.get(col)
        if layout is None or len(layout) != width:
            layout = [(n, "", "") for n in column_names(col, width)]
        for flat, unit, desc in layout:
            out[flat] = SignalInfo(flat, col, unit, desc)
    return out


#: Every scalar signal of the log by flat name, in log order.
SIGNALS: dict[str, SignalInfo] = _signals()


def header(flat_name: str) -> str:
    """The CSV header of a signal, its name with its unit: ``"u [m/s]"``, ``"segment"``.

    Parameters
    ----------
    flat_name : str
        A key of :data:`SIGNALS` (or any other name, returned as is).

    Returns
    -------
    str
        ``name [unit]``, or the name alone for a dimensionless signal.
    """
    info = SIGNALS.get(flat_name)
    if info is None or info.unit in ("", "1"):
        return flat_name
    return f"{flat_name} [{info.unit}]"
