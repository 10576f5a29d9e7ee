"""Type stubs of the extension module ``blucy._core`` (Rust, PyO3 + rust-numpy)."""

import os
from collections.abc import Callable, Sequence
from typing import Any, Final

import numpy as np
import numpy.typing as npt

__version__: Final[str]

_Vec = npt.NDArray[np.float64] | Sequence[float]

class Vehicle:
    """A validated vehicle parameter set with its 6-DOF plant."""

    @staticmethod
    def default() -> Vehicle:
        """The Blucy-class default vehicle (docs/vehicle.md)."""
    @staticmethod
    def from_toml(text: str) -> Vehicle:
        """Parse and validate a vehicle from TOML text (raises ConfigError / ParameterError)."""
    @staticmethod
    def default_toml() -> str:
        """The default vehicle as the commented TOML file users copy and edit."""
    def to_toml(self) -> str:
        """Serialise the vehicle as TOML (without comments)."""
    @property
    def mass(self) -> float:
        """Mass m [kg]."""
    @property
    def weight(self) -> float:
        """Weight W = m g [N]."""
    @property
    def buoyancy(self) -> float:
        """Buoyancy B [N]."""
    @property
    def added_mass(self) -> list[float]:
        """Added-mass derivatives [X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot]."""
    def m_rb(self) -> npt.NDArray[np.float64]:
        """Rigid-body inertia matrix M_RB, shape (6, 6)."""
    def m_a(self) -> npt.NDArray[np.float64]:
        """Added-mass matrix M_A, shape (6, 6)."""
    def derivative(self, x: _Vec, tau: _Vec, current: _Vec | None = None) -> npt.NDArray[np.float64]:
        """State derivative x_dot (12) at x = [eta; nu] for the body wrench tau (6) and NED current (3)."""
    def derivative_batch(
        self,
        x: npt.NDArray[np.float64],
        tau: npt.NDArray[np.float64],
        current: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """State derivatives (n, 12) at states x (n, 12); tau (n, 6) or (6,); current (n, 3), (3,) or None."""
    def rk4_step(
        self, x: _Vec, tau: _Vec, current: _Vec | None = None, dt: float = 0.05
    ) -> npt.NDArray[np.float64]:
        """One RK4 step of length dt from x with tau and current held."""
    def __eq__(self, other: object) -> bool: ...

class Config:
    """A validated run configuration ([sim], [guidance], [controller], [scenario], [metrics])."""

    @staticmethod
    def case1() -> Config:
        """The paper's Case 1: nominal plant, no disturbance, no current."""
    @staticmethod
    def case2() -> Config:
        """The paper's Case 2: seeded ±5 % parameter uncertainty and the sinusoidal disturbance."""
    @staticmethod
    def case3() -> Config:
        """Case 3, "at sea": Case 2 uncertainty, a Gauss-Markov current and a JONSWAP sea (docs/sea.md)."""
    @staticmethod
    def from_toml(text: str) -> Config:
        """Parse and validate a configuration (missing keys take the defaults)."""
    @staticmethod
    def default_toml(case: int = 1) -> str:
        """The configuration of Case 1, 2 or 3 as TOML with a header comment."""
    def with_guidance(self, name: str) -> Config:
        """Return the configuration with the named guidance (its drift law and turns), gains kept.

        ``name`` is one of ``default``, ``paper``, ``los``, ``ilos``, ``alos``, ``current``; raises
        ``ParameterError`` (field ``guidance``) otherwise.
        """
    def with_toml_overlay(self, overlay: str) -> Config:
        """Return the configuration with the keys of the TOML document ``overlay`` set, validated again.

        Its tables are merged key by key into the configuration's, any other value replaces the one under
        its key: what ``from_toml`` gives for ``to_toml()`` with those keys set. Raises ``ConfigError`` or
        ``ParameterError`` as ``from_toml`` does.
        """
    def to_toml(self) -> str:
        """Serialise the configuration as TOML."""
    def __eq__(self, other: object) -> bool: ...

def simulate(
    waypoints: npt.NDArray[np.float64] | Sequence[Sequence[float]],
    vehicle: Vehicle,
    config: Config,
    progress: Callable[[float], bool | None] | None = None,
    log_thread: bool | None = None,
) -> dict[str, Any]:
    """Run one closed loop in Rust (GIL released): {"columns", "unstored", "status", "metrics", "legs"}.

    The log's share of the work (the metrics, the columns' writes) runs on a second thread where the
    machine has a second core; ``log_thread`` decides instead (``False``: one thread). The result is the
    same to the bit either way.

    ``"unstored"`` describes the log columns the run did not store, by name: ``("zeros", width)`` for a
    column of zeros, ``("copy", source)`` for a copy of another column (``eta_nav`` of ``eta`` on the true
    state). With a tether also "tether_shapes": {"t": (k,), "nodes": (k, segments + 1, 3)}, NED m.
    """

def metric_schema() -> list[tuple[str, str, str]]:
    """``(name, unit, description)`` of every metric, in the core's order (docs/metrics.md)."""

def log_columns() -> list[tuple[str, int]]:
    """``(name, width)`` of every log column, in the core's order."""

def write_csv(path: str | os.PathLike[str], header: str, columns: Sequence[npt.NDArray[np.float64]]) -> None:
    """Write a table as CSV: ``header``, then the rows of ``columns`` side by side, each value as ``%.10g``.

    ``columns`` are float64 arrays of shape ``(n,)`` or ``(n, k)``; the text is byte for byte
    ``numpy.savetxt(fmt="%.10g")``'s, formatted and written with the GIL released. A bad column raises
    ``ParameterError`` naming ``columns[i]``.
    """

def encode_png(rgba: npt.NDArray[np.uint8], dpi: float, software: str) -> bytes:
    """Encode a ``(height, width, 4)`` uint8 RGBA image (row 0 at the top) as PNG; return the file's bytes.

    8-bit RGBA, ``dpi`` recorded as pixels per metre, ``software`` as the ``Software`` text; encoded with
    the GIL released (the pixels are copied first). A bad shape or resolution raises ``ParameterError``
    naming ``rgba`` or ``dpi``.
    """

def time_components(window: int = 1024, repeat: int = 20) -> dict[str, float]:
    """Time the closed loop's parts in Rust on ``window`` recorded Case 1 control periods (GIL released).

    Returns ns per call of ``guidance_ns``, ``naismc_update_ns``, ``allocation_ns``,
    ``plant_derivative_ns``, ``plant_step_ns`` and ``closed_loop_step_ns`` (each the best of ``repeat``
    passes over the window), with ``window`` and ``repeat``. Raises ``ParameterError`` naming ``window`` or
    ``repeat`` outside 1..100000 and 1..10000.
    """

def montecarlo_run_config(
    config: Config,
    seed: int,
    random_phase: bool = True,
    random_current: float = 0.0,
    random_waves: tuple[float, float, float] | None = None,
) -> Config:
    """The configuration of one Monte Carlo run.

    ``config`` with ``sim.seed = seed`` and the disturbance phase, current and sea state (``random_waves =
    (hs_max, tp_min, tp_max)``) the study drew for that seed;
    simulating it reproduces the run exactly.
    """

def montecarlo(
    waypoints: npt.NDArray[np.float64] | Sequence[Sequence[float]],
    vehicle: Vehicle,
    config: Config,
    runs: int,
    seed0: int = 1,
    threads: int = 0,
    random_phase: bool = True,
    random_current: float = 0.0,
    progress: Callable[[int, int], bool | None] | None = None,
    random_waves: tuple[float, float, float] | None = None,
) -> dict[str, Any]:
    """Run seeded variants of one configuration in parallel in Rust (rayon, GIL released).

    Run ``i`` uses seed ``seed0 + i``. ``progress(done, total)`` is called about every 100 ms; returning
    False (or Ctrl-C) stops the study and the finished runs are returned. Returns {"seeds" (uint64 array),
    "status" (list of str), "metrics" (name -> float64 array), "requested" (int), "interrupted" (bool)}.
    """

def run_batch(
    waypoints: npt.NDArray[np.float64] | Sequence[Sequence[float]],
    vehicle: Vehicle,
    configs: Sequence[Config],
    threads: int = 0,
    progress: Callable[[int, int], bool | None] | None = None,
) -> dict[str, Any]:
    """Run many configurations of one mission and vehicle in parallel in Rust (rayon, GIL released).

    A run's outcome depends on its configuration only. ``progress(done, total)`` is called about every
    100 ms; returning False (or Ctrl-C) stops the runs not yet started. Returns {"index" (uint64 array:
    position in ``configs`` of each finished run), "status" (list of str), "metrics" (name -> float64
    array), "requested" (int), "interrupted" (bool)}.
    """

def metric_names() -> list[str]:
    """The names of the metrics every run reports, in the core's order."""

def fly_trial(
    vehicle: Vehicle,
    schedule: npt.NDArray[np.float64],
    duration: float,
    dt: float = 0.05,
    eta0: _Vec | None = None,
    current: _Vec | None = None,
    sensors: Config | None = None,
    settle: float = 30.0,
) -> dict[str, npt.NDArray[np.float64]]:
    """Fly ``vehicle`` open loop through an rpm schedule ((m, 7) rows ``[t, rpm_1..rpm_6]``, each held).

    Starts from rest at ``eta0`` (default 5 m deep). With ``sensors``, a run configuration whose
    ``[scenario.sensors] suite`` is ``"typical"``, ``eta`` and ``nu`` are the navigation filter's estimate
    (noise seeded by its ``sim.seed``; the filter first runs ``settle`` s on the vehicle held at ``eta0``).
    Returns {"t" (n,), "eta", "nu", "rpm", "rpm_cmd", "eta_true",
    "nu_true" (n, 6)}.
    """

def plant_accelerations(
    vehicle: Vehicle, states: npt.NDArray[np.float64], current: _Vec | None = None
) -> npt.NDArray[np.float64]:
    """The plant's ``nu_dot`` (n, 6) at each row ``[eta, nu, rpm]`` of ``states`` (n, 18), thrust included."""
