"""Results of a closed-loop run: named numpy arrays, status, metrics, file output and plots.

In the spirit of python-control's ``TimeResponseData``: one object holds the time base and every logged
signal as a named array (the ``Log`` columns of the Rust core), with the run's status and its metrics
(computed once, in Rust, from the log). Every column (``result.eta``) and every scalar signal
(``result.u``, ``result.psi``, ``result.rpm_3``) is an attribute; :mod:`blucy.schema` gives their units,
described in ``docs/metrics.md``.
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from blucy import _json
from blucy._io import atomic_path
from blucy.log_columns import LogColumns
from blucy.schema import COLUMN_WIDTHS, METRICS, SIGNALS, column_names, header

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from blucy.mission import Mission

__all__ = ["COLUMN_WIDTHS", "SimulationResult", "Status", "column_names"]


@dataclass(frozen=True)
class Status:
    """How a run ended (``blucy_core::sim::Status``).

    Attributes
    ----------
    kind : str
        ``"completed"``, ``"time_limit"``, ``"diverged"``, ``"failsafe"`` (thruster failures: every thruster
        stopped, the vehicle surfaced) or ``"interrupted"``.
    step : int
        The step at which it ended.
    time : float
        Simulated time at the end [s].
    reason : str
        Human-readable explanation.
    failures : list of dict
        The injected thruster failures: ``thruster`` (1-based), ``mode``, ``injected_at`` [s] and
        ``detected_at`` [s] (``None``: the autopilot never saw it, e.g. an idle thruster).
    failsafe_at : float or None
        When the fail-safe stopped every thruster [s] (status ``"failsafe"``), else ``None``.
    """

    kind: str
    step: int
    time: float
    reason: str
    failures: list[dict[str, Any]] = field(default_factory=list)
    failsafe_at: float | None = None

    @property
    def completed(self) -> bool:
        """Whether the path was completed."""
        return self.kind == "completed"


class SimulationResult:
    """A closed-loop run: every log column as a named numpy array, the status and the metrics.

    Parameters
    ----------
    columns : mapping of str to numpy.ndarray
        The log columns (``t`` of shape (n,), ``eta`` of shape (n, 6), ...); a :class:`LogColumns` is kept
        as it is (the columns a run did not store made when they are first read).
    status : Status
        How the run ended.
    metrics : mapping of str to float
        The metrics computed by the core from the log (``docs/metrics.md``).
    label : str, optional
        Name for tables and legends (e.g. ``"Case 1"``).
    mission : Mission, optional
        The mission flown.
    config_toml : str, optional
        The exact run configuration used, as TOML.
    vehicle_toml : str, optional
        The exact vehicle used, as TOML.

    Attributes
    ----------
    t : numpy.ndarray
        Time [s], shape (n,). Every other column is also an attribute (``result.eta``, ``result.w_norm``...),
        and so is every scalar signal by its flat name (``result.u``, ``result.y_e``, ``result.rpm_3``;
        see :meth:`flat_names` and :meth:`unit`).
    tether_shapes : tuple of numpy.ndarray or None
        With a tether (``[scenario.tether]``), snapshots of the cable's shape: times [s] of shape (k,) and
        node positions (NED [m], surface first) of shape (k, segments + 1, 3); ``None`` without one.
    """

    def __init__(
        self,
        columns: Mapping[str, npt.NDArray[np.float64]],
        status: Status,
        metrics: Mapping[str, float],
        *,
        legs: Sequence[Mapping[str, Any]] = (),
        label: str = "",
        mission: Mission | None = None,
        config_toml: str = "",
        vehicle_toml: str = "",
    ) -> None:
        self._columns = columns if isinstance(columns, LogColumns) else LogColumns(columns)
        self.status = status
        self._metrics = {k: math.nan if v is None else float(v) for k, v in metrics.items()}
        self._legs = [_leg(row) for row in legs]
        self.label = label
        self.mission = mission
        self.config_toml = config_toml
        self.vehicle_toml = vehicle_toml
        self.tether_shapes: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None

    # ------------------------------------------------------------------ access
    def __getattr__(self, name: str) -> npt.NDArray[np.float64]:
        cols = self.__dict__.get("_columns", {})
        if name in cols:
            return cols[name]
        if not name.startswith("_") and cols:
            try:
                return self.signal(name)
            except KeyError:
                pass
        raise AttributeError(f"{type(self).__name__} has no attribute, log column or signal {name!r}")

    def __getitem__(self, name: str) -> npt.NDArray[np.float64]:
        return self._columns[name]

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(self._columns) | set(self.flat_names()))

    def __len__(self) -> int:
        return int(self._columns["t"].shape[0]) if "t" in self._columns else 0

    def __repr__(self) -> str:
        return (
            f"SimulationResult(label={self.label!r}, status={self.status.kind!r}, "
            f"steps={len(self)}, t_end={self.status.time:.1f} s)"
        )

    @property
    def columns(self) -> dict[str, npt.NDArray[np.float64]]:
        """All log columns by name (the arrays themselves, not copies)."""
        return dict(self._columns)

    def signal(self, flat_name: str) -> npt.NDArray[np.float64]:
        """One scalar signal by its flat name (``"u"``, ``"psi"``, ``"rpm_3"``, ``"u_r"``...).

        Parameters
        ----------
        flat_name : str
            A name from :meth:`flat_names`.

        Returns
        -------
        numpy.ndarray, shape (n,)
            The signal.
        """
        for name in self._columns:
            width = self._columns.width(name)
            names = column_names(name, width)
            if flat_name in names:
                arr = self._columns[name]
                return arr if width == 1 else arr[:, names.index(flat_name)]
        raise KeyError(flat_name)

    def flat_names(self) -> list[str]:
        """The CSV header: every scalar signal's name, in log order."""
        out: list[str] = []
        for name in self._columns:
            out += column_names(name, self._columns.width(name))
        return out

    def geodetic_columns(self) -> dict[str, npt.NDArray[np.float64]]:
        """``latitude`` and ``longitude`` [deg] of the logged positions, for a mission with an origin.

        Written after the log's own columns by :meth:`to_csv` and :meth:`to_npz` (see
        :func:`blucy.export.latlon`); empty without a mission origin.
        """
        origin = getattr(self.mission, "origin", None)
        if origin is None or "eta" not in self._columns:
            return {}
        from blucy.export import latlon

        lat, lon = latlon(self._columns["eta"][:, 0], self._columns["eta"][:, 1], origin)
        return {"latitude": lat, "longitude": lon}

    @staticmethod
    def unit(name: str) -> str:
        """The unit of a signal (``"u"``: ``"m/s"``) or a metric (``"energy"``: ``"J"``).

        Parameters
        ----------
        name : str
            A flat signal name (:meth:`flat_names`) or a metric name (:meth:`metrics`).

        Returns
        -------
        str
            The unit, ``"1"`` for a ratio or a count.

        Raises
        ------
        KeyError
            For an unknown name.
        """
        if name in SIGNALS:
            return SIGNALS[name].unit
        return METRICS[name].unit

    def to_dataframe(self) -> Any:
        """The log as a pandas DataFrame, one column per scalar signal, indexed by time.

        Needs the optional dependency pandas (``pip install 'blucy[pandas]'``). The units are in
        ``df.attrs["units"]`` (flat name -> unit); the status and metrics in ``df.attrs["status"]`` and
        ``df.attrs["metrics"]``.

        Returns
        -------
        pandas.DataFrame
            Columns ``x, y, z, phi, ...`` (the CSV's), index ``t`` [s].

        Raises
        ------
        ImportError
            When pandas is not installed.
        """
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                "SimulationResult.to_dataframe needs pandas: pip install 'blucy[pandas]'"
            ) from exc
        names = self.flat_names()
        arrays = [a.reshape(len(self), -1) for a in self._columns.values()]
        table = np.hstack(arrays) if arrays else np.zeros((0, 0))
        df = pd.DataFrame(table, columns=names)
        df = df.set_index("t") if "t" in df.columns else df
        df.attrs["units"] = {n: SIGNALS[n].unit if n in SIGNALS else "" for n in names}
        df.attrs["status"] = asdict(self.status)
        df.attrs["metrics"] = dict(self._metrics)
        df.attrs["label"] = self.label
        return df

    def metrics(self) -> dict[str, float]:
        """The metrics of this run (computed in Rust from the log; units in ``docs/metrics.md``).

        Returns
        -------
        dict of str to float
            E.g. ``xte_rms_straight``, ``u_rms``, ``saturated_fraction``, ``roll_max_deg``...
        """
        return dict(self._metrics)

    # ------------------------------------------------------------------ output
    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the log as CSV, atomically: a header of flat names with units, one row per logged step.

        The header names each signal with its unit, ``t [s],x [m],...,u [m/s],...,segment,...``; a mission
        with a geodetic origin adds ``latitude [deg],longitude [deg]`` at the end.

        Parameters
        ----------
        path : str or os.PathLike
            Target file.
        """
        self._write_csv(path, self.geodetic_columns())

    def _write_csv(self, path: str | os.PathLike[str], geo: Mapping[str, npt.NDArray[np.float64]]) -> None:
        """:meth:`to_csv` with the :meth:`geodetic_columns` given (made once for several files)."""
        from blucy import _core

        head = ",".join([*(header(n) for n in self.flat_names()), *(f"{g} [deg]" for g in geo)])
        columns = [np.asarray(a, dtype=np.float64) for a in [*self._columns.values(), *geo.values()]]
        # Formatted in Rust as numpy.savetxt(fmt="%.10g") would, with the GIL released.
        with atomic_path(Path(path)) as tmp:
            _core.write_csv(tmp, head, columns)

    def to_npz(self, path: str | os.PathLike[str], compressed: bool = False) -> None:
        """Write the log columns, status and metrics to an ``.npz``, atomically.

        The arrays keep their shapes (``eta`` is (n, 6)); ``status`` and ``metrics`` are JSON strings,
        ``config`` and ``vehicle`` the TOML used. By default the archive is stored as ``numpy.savez``
        stores it (the members uncompressed: a log of floats deflates to only about half its size, at
        about ten times the cost of writing it); ``compressed=True`` deflates it as
        ``numpy.savez_compressed`` does, at zlib level :data:`NPZ_COMPRESSLEVEL`.

        Parameters
        ----------
        path : str or os.PathLike
            Target file (``.npz``).
        compressed : bool, optional
            Deflate the members.
        """
        self._write_npz(path, self.geodetic_columns(), compressed)

    def _write_npz(
        self,
        path: str | os.PathLike[str],
        geo: Mapping[str, npt.NDArray[np.float64]],
        compressed: bool = False,
    ) -> None:
        """:meth:`to_npz` with the :meth:`geodetic_columns` given (made once for several files)."""
        extra = {
            "status": np.array(_json.dumps(asdict(self.status))),
            "metrics": np.array(_json.dumps(self._metrics)),
            "legs": np.array(_json.dumps(self._legs)),
            "label": np.array(self.label),
            "config": np.array(self.config_toml),
            "vehicle": np.array(self.vehicle_toml),
        }
        with atomic_path(Path(path), suffix=".npz") as tmp:
            _savez(tmp, {**self._columns, **geo, **extra}, compressed)

    @classmethod
    def from_npz(cls, path: str | os.PathLike[str]) -> SimulationResult:
        """Read a result written by :meth:`to_npz`.

        Parameters
        ----------
        path : str or os.PathLike
            The ``.npz`` file.

        Returns
        -------
        SimulationResult
            The result (without its mission).
        """
        with np.load(path, allow_pickle=False) as data:
            special = {"status", "metrics", "legs", "label", "config", "vehicle"}
            cols = {k: data[k] for k in data.files if k not in special}
            status = Status(**json.loads(str(data["status"])))
            metrics = json.loads(str(data["metrics"]))
            legs = json.loads(str(data["legs"])) if "legs" in data.files else []
            return cls(
                cols,
                status,
                metrics,
                legs=legs,
                label=str(data["label"]),
                config_toml=str(data["config"]),
                vehicle_toml=str(data["vehicle"]),
            )

    def legs(self) -> list[dict[str, Any]]:
        """The depth and cross-track errors of each straight leg (docs/metrics.md, computed in Rust).

        Returns
        -------
        list of dict
            One entry per leg ``WP_leg -> WP_leg+1`` in order: ``leg``, ``samples`` (logged rows on its
            straight part, outside the turn windows, after the settle time), ``depth_rms``, ``depth_max``,
            ``xte_rms``, ``xte_max`` [m]; NaN for a leg never flown straight.
        """
        return [dict(row) for row in self._legs]

    def summary(self) -> dict[str, Any]:
        """Status, metrics, the metrics' units and the per-leg errors as one JSON-ready dict."""
        metrics = self.metrics()
        units = {k: METRICS[k].unit for k in metrics if k in METRICS}
        return {
            "label": self.label,
            "status": asdict(self.status),
            "metrics": metrics,
            "units": units,
            "legs": self.legs(),
        }

    # ------------------------------------------------------------------ plots
    def plot_path(self, **kwargs: Any) -> Figure:
        """3D and plan view of the path with the waypoints (paper Figs 5-6); see :func:`blucy.plots.path`."""
        from blucy import plots

        return plots.path([self], mission=self.mission, **kwargs)

    def plot_errors(self, **kwargs: Any) -> Figure:
        """Cross-track and depth error over time; see :func:`blucy.plots.errors`."""
        from blucy import plots

        return plots.errors([self], **kwargs)

    def plot_states(self, **kwargs: Any) -> Figure:
        """Velocities and attitude (paper Fig 7); see :func:`blucy.plots.states`."""
        from blucy import plots

        return plots.states([self], **kwargs)

    def plot_rpm(self, **kwargs: Any) -> Figure:
        """Thruster rpm (paper Fig 8); see :func:`blucy.plots.rpm`."""
        from blucy import plots

        return plots.rpm([self], **kwargs)

    def plot_tracking(self, **kwargs: Any) -> Figure:
        """Controlled states u, w, r, psi against their references (paper Fig 9)."""
        from blucy import plots

        return plots.tracking([self], **kwargs)

    def plot_weights(self, **kwargs: Any) -> Figure:
        """Norm of the RBF weights ``||W_hat||`` (paper Fig 10)."""
        from blucy import plots

        return plots.weights([self], **kwargs)

    def plot_estimate(self, **kwargs: Any) -> Figure:
        """The estimated lumped uncertainty and ``D_hat`` per channel."""
        from blucy import plots

        return plots.estimate([self], **kwargs)

    def plot_environment(self, **kwargs: Any) -> Figure:
        """The current and the wave particle velocity at the vehicle."""
        from blucy import plots

        return plots.environment([self], **kwargs)


#: zlib level of a compressed ``.npz``'s members: level 1 compresses a log to within 1 % of the default
#: level's size in about half the time.
NPZ_COMPRESSLEVEL = 1


def _savez(path: Path, arrays: Mapping[str, Any], compressed: bool = False) -> None:
    """Write ``arrays`` as an ``.npz`` for :func:`numpy.load`, as ``numpy.savez`` does.

    The same archive layout as numpy's (one ``NAME.npy`` member per array, zip64); with ``compressed``
    deflated at zlib level :data:`NPZ_COMPRESSLEVEL` (zlib releases the GIL while it compresses), as
    ``numpy.savez_compressed`` does, otherwise stored.
    """
    if compressed:
        zf = zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=NPZ_COMPRESSLEVEL)
    else:
        zf = zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED)
    with zf:
        for name, value in arrays.items():
            arr = np.asanyarray(value)
            with zf.open(f"{name}.npy", "w", force_zip64=True) as member:
                header = _npy_header(arr)
                if header is None:
                    np.lib.format.write_array(member, arr, allow_pickle=False)
                else:
                    # The array's own memory handed to the member (its CRC and the file write release the
                    # GIL), not copied chunk by chunk into new bytes as write_array does for a member.
                    member.write(header)
                    member.write(memoryview(arr).cast("B"))


#: Arrays from this size on are written by :func:`_savez` from their own memory.
_NPY_DIRECT_BYTES = 1 << 16


def _npy_header(arr: np.ndarray) -> bytes | None:
    """The ``.npy`` header :func:`numpy.lib.format.write_array` writes before ``arr``'s data, or ``None``.

    ``None`` (left to ``write_array``) for a small array, one not C-contiguous, and one whose data are not
    plain bytes in memory (objects, user-defined dtypes); also when the header does not fit format 1.0,
    the version ``write_array`` picks when it does.
    """
    if (
        arr.nbytes < _NPY_DIRECT_BYTES
        or not arr.flags.c_contiguous
        or arr.dtype.hasobject
        or not getattr(type(arr.dtype), "_legacy", True)
    ):
        return None
    head = io.BytesIO()
    try:
        np.lib.format.write_array_header_1_0(head, np.lib.format.header_data_from_array_1_0(arr))
    except (ValueError, UnicodeEncodeError):
        return None
    return head.getvalue()


def _leg(row: Mapping[str, Any]) -> dict[str, Any]:
    """One leg's errors with plain types (``null`` from JSON read back as NaN)."""
    out: dict[str, Any] = {}
    for key, value in row.items():
        if key in ("leg", "samples"):
            out[key] = int(value)
        else:
            out[key] = math.nan if value is None else float(value)
    return out
