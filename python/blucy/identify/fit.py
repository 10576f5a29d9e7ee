"""Identifying a vehicle's model from trial logs: an equation-error fit of the 6-DOF plant.

For every sample of every log the measured acceleration ``nu_dot`` (a Savitzky-Golay derivative of the
logged velocities) is compared with the plant's acceleration at the logged state and shaft speeds,
computed in Rust for the whole log at once (:func:`blucy._core.plant_accelerations`: Fossen 2021, eq 6.1
with eqs 4-5 for the thrust). :func:`scipy.optimize.least_squares` adjusts the parameters that matter for
control: added mass, linear and quadratic damping per DOF, the buoyancy ``B`` (hence ``B - W``), the height
of the centre of gravity ``z_g`` (hence the restoring moment ``W BG``) and a thrust scale per thruster
group. Residuals are weighted per DOF by the spread of the measured acceleration.

Timing: a navigation solution reports its velocities a little late against the shaft speeds (a
delta-angle gyro measures the mean rate over its sample interval, centred half a sample back; a filter adds
its own lag). Fitted at the wrong time, the fast changes of a zig-zag read as a larger inertia and a
smaller quadratic damping. By default the fit therefore also estimates two delays, of the linear and of the
angular velocities (the velocities are read that much later, from cubic splines of the smoothed
signals), between 0 and ``max_delay`` samples; with exact timing they come out zero.

Uncertainty: the covariance ``s^2 (J^T J)^+`` of the weighted residuals at the solution, with ``s^2``
inflated by the residuals' autocorrelation (``1 + 2 sum rho_k``: neighbouring samples are not
independent), gives a standard error per parameter. A parameter whose relative standard error exceeds
``max_rel_se`` (default 10 %), or that the logs do not move at all, is reported as *not identified*: it
keeps its prior value in the output vehicle and its comment says so.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import tomli_w

from blucy import _core
from blucy.errors import ParameterError
from blucy.identify.trials import TrialLog

__all__ = ["PARAMETERS", "Estimate", "IdentificationResult", "identify", "prepare"]

_DOF = ("u", "v", "w", "p", "q", "r")
_GROUPS = ("surge", "vertical", "lateral")


@dataclass(frozen=True)
class _Param:
    name: str  # e.g. "added_mass[0]", "buoyancy", "thrust_scale[surge]"
    key: str
    index: int | str | None
    description: str


def _params() -> tuple[_Param, ...]:
    out = []
    for i, d in enumerate(_DOF):
        out.append(_Param(f"added_mass[{i}]", "added_mass", i, f"added mass in {d}"))
    for i, d in enumerate(_DOF):
        out.append(_Param(f"linear_damping[{i}]", "linear_damping", i, f"linear damping in {d}"))
    for i, d in enumerate(_DOF):
        out.append(_Param(f"quadratic_damping[{i}]", "quadratic_damping", i, f"quadratic damping in {d}"))
    out.append(_Param("buoyancy", "buoyancy", None, "buoyancy B (net buoyancy B - W)"))
    out.append(_Param("r_g[2]", "r_g", 2, "CG below the origin z_g (restoring moment W BG)"))
    for g in _GROUPS:
        out.append(_Param(f"thrust_scale[{g}]", "thrust_scale", g, f"thrust scale of the {g} thrusters"))
    return tuple(out)


#: The parameters identified, in the order of the fit's vector.
PARAMETERS = _params()


def _get(doc: dict[str, Any], p: _Param) -> float:
    if p.key == "thrust_scale":
        vals = [float(t.get("thrust_scale", 1.0)) for t in doc["thrusters"] if t["role"] == p.index]
        return vals[0] if vals else math.nan
    v = doc[p.key]
    return float(v if p.index is None else v[p.index])


def _set(doc: dict[str, Any], p: _Param, value: float) -> None:
    if p.key == "thrust_scale":
        for t in doc["thrusters"]:
            if t["role"] == p.index:
                t["thrust_scale"] = value
    elif p.index is None:
        doc[p.key] = value
    else:
        doc[p.key][p.index] = value


@dataclass(frozen=True)
class Estimate:
    """One identified parameter.

    Attributes
    ----------
    name : str
        The parameter (``added_mass[0]``, ``buoyancy``, ``thrust_scale[surge]``, ...).
    description : str
        What it is.
    prior : float
        The value in the prior vehicle.
    value : float
        The estimate (the prior when not identified).
    std_error : float
        Its standard error (inf when the logs do not excite it).
    identified : bool
        Whether the logs determine it to within ``max_rel_se``.
    """

    name: str
    description: str
    prior: float
    value: float
    std_error: float
    identified: bool

    @property
    def rel_se(self) -> float:
        """Standard error relative to the value."""
        return self.std_error / abs(self.value) if self.value else math.inf


@dataclass
class IdentificationResult:
    """The outcome of :func:`identify`.

    Attributes
    ----------
    vehicle : Vehicle
        The identified vehicle (not-identified parameters at their prior values).
    estimates : list of Estimate
        Every parameter with its estimate and standard error.
    prior : Vehicle
        The prior vehicle.
    logs : list of str
        Names of the logs fitted.
    rms_residual : float
        RMS of the weighted residuals at the solution.
    cost_prior : float
        The same at the prior (how much the fit improved).
    """

    vehicle: _core.Vehicle
    estimates: list[Estimate]
    prior: _core.Vehicle
    logs: list[str]
    rms_residual: float
    cost_prior: float
    extra: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Estimate:
        for e in self.estimates:
            if e.name == name:
                return e
        raise KeyError(name)

    def to_toml(self) -> str:
        """The identified vehicle as a vehicle file whose comments give each estimate and its origin."""
        lines = [
            "# Vehicle identified by `blucy identify` from the logs: " + ", ".join(self.logs) + ".",
            "# Equation-error fit of the 6-DOF plant (scipy.optimize.least_squares); standard errors",
            "# from the fit's Jacobian. Parameters the logs do not determine keep the prior value.",
        ]
        if "delays" in self.extra:
            lin, ang = self.extra["delays"]
            lines.append(
                f"# Velocities read {1e3 * lin:.4g} ms (linear) and {1e3 * ang:.4g} ms (angular) later than"
                " logged, to align them with the shaft speeds."
            )
        lines.append("#")
        width = max(len(e.name) for e in self.estimates)
        for e in self.estimates:
            if e.identified:
                lines.append(
                    f"# {e.name:<{width}} = {e.value:12.6g} +/- {e.std_error:.3g}  (prior {e.prior:.6g})"
                )
            else:
                lines.append(
                    f"# {e.name:<{width}} = {e.value:12.6g}  not identified (prior kept; the logs do "
                    "not excite it)"
                )
        return "\n".join(lines) + "\n\n" + self.vehicle.to_toml()

    def table(self) -> list[dict[str, Any]]:
        """The estimates as rows (name, prior, value, std_error, identified)."""
        return [
            {
                "name": e.name,
                "description": e.description,
                "prior": e.prior,
                "value": e.value,
                "std_error": e.std_error,
                "identified": e.identified,
            }
            for e in self.estimates
        ]


def _savgol(x: npt.NDArray[np.float64], dt: float, window_s: float, deriv: int) -> npt.NDArray[np.float64]:
    from scipy.signal import savgol_filter

    n = max(5, round(window_s / dt) | 1)
    n = min(n, len(x) - (1 - len(x) % 2))
    return savgol_filter(x, n, 3, deriv=deriv, delta=dt, axis=0)


class _Smoothed:
    """The logs checked, smoothed and differentiated once; :meth:`at` shifts the velocities in time."""

    def __init__(self, logs: Sequence[TrialLog], window: float, trim: float, max_delay: float) -> None:
        from scipy.interpolate import CubicSpline

        self.parts: list[tuple[npt.NDArray[np.float64], ...]] = []
        self.slices: list[slice] = []
        for log in logs:
            name = log.source or log.name
            if len(log) < 50:
                raise ParameterError(
                    f"too short to identify from ({len(log)} samples; at least 50)", field=name
                )
            dt = log.dt
            steps = np.diff(log.t)
            if not (dt > 0 and np.all(np.abs(steps - dt) < 1e-6 + 1e-3 * dt)):
                raise ParameterError("time must increase in even steps (resample the log first)", field=name)
            for label, arr in (("eta", log.eta), ("nu", log.nu), ("rpm", log.rpm)):
                if not np.all(np.isfinite(arr)):
                    row = int(np.argwhere(~np.isfinite(arr))[0, 0])
                    raise ParameterError(
                        f"{label} is not finite at sample {row} (t = {log.t[row]:g} s)", field=name
                    )
            k = max(round(trim / dt), math.ceil(max_delay / dt) + 1)
            if len(log) <= 2 * k + 10:
                raise ParameterError(
                    f"too short to identify from ({len(log)} samples, {2 * k} trimmed at the ends)",
                    field=name,
                )
            x = np.column_stack([log.eta, log.nu, log.rpm])
            xs, nd = _savgol(x, dt, window, 0), _savgol(log.nu, dt, window, 1)
            t = log.t - log.t[0]
            # Cubic splines of the velocities and accelerations: a shift between samples is smooth in the
            # delay (linear interpolation would kink at every sample and low-pass the signal).
            spline = CubicSpline(t, np.column_stack([xs[:, 6:12], nd]), axis=0) if max_delay > 0 else None
            self.parts.append((t, xs, nd, spline))
            self.slices.append(slice(k, len(log) - k))

    def at(self, delays: tuple[float, float]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """States and accelerations, ``(u, v, w)`` read ``delays[0]`` later, ``(p, q, r)`` ``delays[1]``."""
        states, acc = [], []
        for (t, xs, nd, spline), sl in zip(self.parts, self.slices, strict=True):
            x, a = xs[sl].copy(), nd[sl].copy()
            for group, d in enumerate(delays):
                if d != 0.0 and spline is not None:
                    cols = slice(3 * group, 3 * group + 3)
                    both = spline(t[sl] + d)
                    x[:, 6 + 3 * group : 9 + 3 * group] = both[:, cols]
                    a[:, cols] = both[:, 6 + 3 * group : 9 + 3 * group]
            states.append(x)
            acc.append(a)
        return np.vstack(states), np.vstack(acc)


def prepare(
    logs: Sequence[TrialLog],
    *,
    window: float = 0.25,
    trim: float = 1.0,
    delays: tuple[float, float] = (0.0, 0.0),
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """States and measured accelerations of the logs, stacked: the data of the fit.

    Parameters
    ----------
    logs : sequence of TrialLog
        The logs.
    window : float, optional
        Length of the Savitzky-Golay window [s] (cubic) for the derivative and the smoothing.
    trim : float, optional
        Seconds dropped at each end of a log (filter edge effects).
    delays : (float, float), optional
        How late [s] the logs report the linear ``(u, v, w)`` and the angular ``(p, q, r)`` velocities
        against the shaft speeds: the velocities are read that much later (cubic splines).

    Returns
    -------
    states : numpy.ndarray, shape (n, 18)
        ``[eta, nu, rpm]`` per sample (smoothed).
    nu_dot : numpy.ndarray, shape (n, 6)
        The measured accelerations.

    Raises
    ------
    ParameterError
        A log that is too short, not evenly sampled, or has NaNs.
    """
    return _Smoothed(logs, window, trim, max(abs(d) for d in delays)).at(delays)


def _correlation_inflation(res: npt.NDArray[np.float64], max_lag: int = 400) -> float:
    """The factor ``1 + 2 sum_k rho_k`` by which correlated residuals make a white-noise covariance small.

    The autocorrelations ``rho_k`` are summed until they drop below 0.05; the largest factor over the DOFs
    is returned.
    """
    factors = []
    for col in res.T:
        c = col - col.mean()
        var = float(c @ c)
        if var <= 0.0:
            continue
        total = 0.0
        for k in range(1, min(max_lag, len(c) // 4)):
            rho = float(c[:-k] @ c[k:]) / var
            if rho < 0.05:
                break
            total += rho
        factors.append(1.0 + 2.0 * total)
    return max(factors) if factors else 1.0


def _vehicle(doc: dict[str, Any]) -> _core.Vehicle:
    return _core.Vehicle.from_toml(tomli_w.dumps(doc))


def identify(
    logs: Sequence[TrialLog],
    prior: _core.Vehicle | None = None,
    *,
    max_rel_se: float = 0.10,
    window: float = 0.25,
    delays: str | tuple[float, float] = "estimate",
    max_delay: float = 4.0,
) -> IdentificationResult:
    """Estimate the control-relevant parameters of a vehicle from its trial logs.

    Parameters
    ----------
    logs : sequence of TrialLog
        Trial logs (:func:`blucy.identify.fly_trials`, :func:`blucy.identify.read_log`).
    prior : Vehicle, optional
        Starting point and source of the parameters not identified (default: the Blucy-class vehicle).
    max_rel_se : float, optional
        A parameter counts as identified when its relative standard error is at most this.
    window : float, optional
        Savitzky-Golay window [s] for the measured accelerations: short for clean logs (the default suits
        simulated trials at 20 Hz), longer for noisy ones.
    delays : "estimate" or (float, float), optional
        How late [s] the logs report the linear and the angular velocities against the shaft speeds:
        ``"estimate"`` (default) fits them with the parameters; a pair fixes them (``(0, 0)``: the logs'
        times as they are). The values used are in ``extra["delays"]``.
    max_delay : float, optional
        With ``delays="estimate"``, the largest delay, in sample intervals (delays are never negative).

    Returns
    -------
    IdentificationResult
        The identified vehicle, the estimates with standard errors, and the fit's residuals.

    Raises
    ------
    ParameterError
        No logs, bad logs, logs that excite nothing (no motion and no thrust), or bad ``delays``.
    """
    from scipy.optimize import least_squares

    if not logs:
        raise ParameterError("at least one log is needed", field="logs")
    prior = prior or _core.Vehicle.default()
    base = tomllib.loads(prior.to_toml())
    fixed: tuple[float, float] | None = None
    if isinstance(delays, str):
        if delays != "estimate":
            raise ParameterError(f'must be "estimate" or a pair of seconds, not {delays!r}', field="delays")
    else:
        try:
            fixed = (float(delays[0]), float(delays[1]))
        except (TypeError, ValueError, IndexError):
            raise ParameterError(
                f"must be a pair of seconds (linear, angular), not {delays!r}", field="delays"
            ) from None
        if not all(math.isfinite(d) for d in fixed):
            raise ParameterError(f"must be finite, not {delays!r}", field="delays")
    if not (math.isfinite(max_delay) and 0.0 <= max_delay <= 50.0):
        raise ParameterError(f"must be between 0 and 50 samples, not {max_delay!r}", field="max_delay")
    dt = min(log.dt for log in logs) if all(len(log) > 1 for log in logs) else 1.0
    reach = max(abs(d) for d in fixed) if fixed is not None else max_delay * dt
    data = _Smoothed(logs, window, 1.0, reach)
    states, meas = data.at(fixed or (0.0, 0.0))
    if np.ptp(states[:, 6:12], axis=0).max() < 1e-4 and np.abs(states[:, 12:]).max() < 1.0:
        raise ParameterError("the logs show no motion and no thrust: nothing to identify from", field="logs")
    n_par = len(PARAMETERS)
    p0 = np.array([_get(base, p) for p in PARAMETERS])
    scale = np.where(np.abs(p0) > 1e-9, np.abs(p0), 1.0)
    weight = 1.0 / np.maximum(meas.std(axis=0), 1e-6)
    # Signs are physics: added mass <= 0 (Fossen's derivatives), damping >= 0, B > 0, thrust scale > 0.
    lo = (
        np.array(
            [
                -np.inf
                if p.key == "added_mass"
                else (1e-6 if p.key in ("buoyancy", "thrust_scale") else (-np.inf if p.key == "r_g" else 0.0))
                for p in PARAMETERS
            ]
        )
        / scale
    )
    hi = np.array([0.0 if p.key == "added_mass" else np.inf for p in PARAMETERS]) / scale
    if fixed is None:
        # The two delays join the fit, in sample intervals, never negative: a log reports a velocity late
        # (sensor, filter, logger), not before the shaft speeds that cause it.
        lo, hi = np.r_[lo, 0.0, 0.0], np.r_[hi, max_delay, max_delay]

    def model(theta: npt.NDArray[np.float64]) -> _core.Vehicle:
        doc = copy.deepcopy(base)
        for p, v in zip(PARAMETERS, theta[:n_par] * scale, strict=True):
            _set(doc, p, float(v))
        return _vehicle(doc)

    def residual(theta: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        if fixed is None:
            x, m = data.at((float(theta[n_par]) * dt, float(theta[n_par + 1]) * dt))
        else:
            x, m = states, meas
        try:
            pred = _core.plant_accelerations(model(theta), x)
        except (ValueError, RuntimeError):
            return np.full(m.size, 1e3)
        return ((pred - m) * weight).ravel()

    x0 = np.clip(p0 / scale, lo[:n_par] + 1e-9, hi[:n_par] - 1e-9)
    if fixed is None:
        x0 = np.r_[x0, 0.25, 0.25]  # strictly inside the bounds, as the trust region needs
    r0 = residual(x0)
    sol = least_squares(
        residual,
        x0,
        bounds=(lo, hi),
        x_scale="jac",
        method="trf",
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=200 * len(x0),
    )
    jac, res = sol.jac, sol.fun
    used = fixed if fixed is not None else (float(sol.x[n_par]) * dt, float(sol.x[n_par + 1]) * dt)
    dof = max(1, res.size - len(x0))
    # Residuals of neighbouring samples are correlated (smoothing, unmodelled dynamics): inflate the
    # variance by 1 + 2 sum(rho_k), the ratio of samples to effectively independent ones.
    s2 = float(res @ res) / dof * _correlation_inflation(res.reshape(-1, 6))
    col = np.linalg.norm(jac, axis=0)
    cov = np.linalg.pinv(jac.T @ jac, rcond=1e-12) * s2
    se = np.sqrt(np.maximum(np.diag(cov)[:n_par], 0.0)) * scale
    est = sol.x[:n_par] * scale
    estimates, final = [], []
    for i, p in enumerate(PARAMETERS):
        moved = col[i] > 1e-8 * max(col.max(), 1e-300)
        rel = se[i] / abs(est[i]) if est[i] else math.inf
        ok = bool(moved and math.isfinite(rel) and rel <= max_rel_se)
        value = float(est[i]) if ok else float(p0[i])
        final.append(value)
        estimates.append(
            Estimate(p.name, p.description, float(p0[i]), value, float(se[i]) if moved else math.inf, ok)
        )
    vehicle = model(np.array(final) / scale)
    return IdentificationResult(
        vehicle=vehicle,
        estimates=estimates,
        prior=prior,
        logs=[log.source or log.name for log in logs],
        rms_residual=float(np.sqrt(np.mean(res**2))),
        cost_prior=float(np.sqrt(np.mean(r0**2))),
        extra={"nfev": int(sol.nfev), "samples": int(states.shape[0]), "delays": used},
    )


def prediction_error(vehicle: _core.Vehicle, log: TrialLog) -> dict[str, float]:
    """How well ``vehicle`` predicts a log it was not fitted on: fly the log's rpm commands again.

    Parameters
    ----------
    vehicle : Vehicle
        The model.
    log : TrialLog
        A measured log with its rpm commands.

    Returns
    -------
    dict of str to float
        Per velocity (``u`` .. ``r``), the RMS of predicted minus measured, normalised by the RMS of the
        measured signal (NRMSE; NaN for a velocity that does not move).
    """
    pred = simulate_log(vehicle, log)
    out = {}
    for i, d in enumerate(_DOF):
        scale = float(np.sqrt(np.mean(log.nu[:, i] ** 2)))
        err = float(np.sqrt(np.mean((pred.nu[:, i] - log.nu[:, i]) ** 2)))
        out[d] = err / scale if scale > 1e-3 else math.nan
    return out


def simulate_log(vehicle: _core.Vehicle, log: TrialLog) -> TrialLog:
    """Fly ``vehicle`` through the rpm commands of ``log`` from its first pose (the model's prediction)."""
    if not np.all(np.isfinite(log.rpm_cmd)):
        raise ParameterError("the log has no rpm commands to replay", field=log.source or log.name)
    change = np.r_[True, np.any(np.diff(log.rpm_cmd, axis=0) != 0.0, axis=1)]
    schedule = np.column_stack([log.t[change] - log.t[0], log.rpm_cmd[change]])
    raw = _core.fly_trial(vehicle, schedule, float(log.t[-1] - log.t[0]), log.dt, log.eta[0])
    n = min(len(raw["t"]), len(log))
    return TrialLog(
        log.name, raw["t"][:n] + log.t[0], raw["eta"][:n], raw["nu"][:n], raw["rpm"][:n], raw["rpm_cmd"][:n]
    )
