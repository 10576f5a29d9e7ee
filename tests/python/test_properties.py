"""Stability and modelling invariants as property-based tests through the Python API.

Every property names the equation or property it checks and states the ranges of its random inputs. The
number of examples and the reproducibility settings come from the hypothesis profile of ``conftest.py``
(``BLUCY_HYPOTHESIS_PROFILE``: ``ci`` by default, ``deep`` for long runs). Shrunk counterexamples found
while writing these tests are kept as ``@example`` regressions.

Notation: ``x = [eta; nu]``, ``eta = [x, y, z, phi, theta, psi]`` (NED, m and rad),
``nu = [u, v, w, p, q, r]`` (body axes, m/s and rad/s), ``M = M_RB + M_A``.
"""

from __future__ import annotations

import math
import os
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pymap3d
import pytest
import tomli_w
from hypothesis import example, given, settings
from hypothesis import strategies as st

import blucy
from blucy import Config, Mission, Origin, Vehicle
from blucy.config import CONTROLLERS, GUIDANCE_MODES
from blucy.errors import MissionError
from blucy.results import COLUMN_WIDTHS

TAU_ZERO = np.zeros(6)

# ---------------------------------------------------------------------- vehicles built from the default TOML
DEFAULT_TOML = Vehicle.default_toml()


def _edit(doc: str, old: str, new: str) -> str:
    """Replace one line of a vehicle TOML document, failing if the line is not there."""
    assert old in doc, old
    return doc.replace(old, new, 1)


def _restoring_off_toml() -> str:
    """The default vehicle with B = W and r_g = r_b = 0: g(eta) = 0 at every attitude (Fossen eq 4.6)."""
    doc = _edit(DEFAULT_TOML, "buoyancy = 985.9", "buoyancy = 981.0")
    return _edit(doc, "r_g = [0.0, 0.0, 0.05]", "r_g = [0.0, 0.0, 0.0]")


RESTORING_OFF = Vehicle.from_toml(_restoring_off_toml())
#: Neutrally buoyant with the default CG 5 cm below the CB: level attitudes are equilibria.
NEUTRAL = Vehicle.from_toml(_edit(DEFAULT_TOML, "buoyancy = 985.9", "buoyancy = 981.0"))
assert RESTORING_OFF.buoyancy == RESTORING_OFF.weight == NEUTRAL.weight == NEUTRAL.buoyancy


def _mass_matrix(v: Vehicle) -> npt.NDArray[np.float64]:
    return v.m_rb() + v.m_a()


def kinetic_energy(m: npt.NDArray[np.float64], nu: npt.NDArray[np.float64]) -> float:
    """T = 1/2 nu^T M nu (Fossen eq 8.4 with M = M_RB + M_A)."""
    return 0.5 * float(nu @ m @ nu)


# ---------------------------------------------------------------------- strategies (ranges stated here)
#: Linear velocities |u|, |v|, |w| <= 1.5 m/s: three times Blucy's 0.5 m/s survey speed, twice u_max.
lin_speed = st.floats(-1.5, 1.5)
#: Angular rates |p|, |q|, |r| <= 1 rad/s: twice the guidance's r_max of 0.45 rad/s.
ang_rate = st.floats(-1.0, 1.0)
velocities = st.tuples(lin_speed, lin_speed, lin_speed, ang_rate, ang_rate, ang_rate).map(np.array)
#: Horizontal positions within 2 km of the origin, depths 0-300 m (the envelope's max_depth).
north_east = st.floats(-2000.0, 2000.0)
depth = st.floats(0.0, 300.0)
#: Headings over several turns either way (the plant does not wrap psi).
heading = st.floats(-4 * math.pi, 4 * math.pi)
#: Roll anywhere; pitch within ±80° (the Euler-angle kinematics are singular at ±90°).
roll = st.floats(-math.pi, math.pi)
pitch = st.floats(-math.radians(80.0), math.radians(80.0))
#: The plant steps in use: the default dt = 0.05 s, a fine 0.01 s and a coarse 0.1 s.
plant_dt = st.sampled_from([0.01, 0.05, 0.1])


def _pose(n: float, e: float, d: float, phi: float, theta: float, psi: float) -> npt.NDArray[np.float64]:
    return np.array([n, e, d, phi, theta, psi])


poses = st.builds(_pose, north_east, north_east, depth, roll, pitch, heading)


@st.composite
def local_waypoints(draw: st.DrawFn, min_legs: int = 1, max_legs: int = 6) -> npt.NDArray[np.float64]:
    """Waypoints [north, east, down] of a valid mission.

    The start lies within 100 m of the origin at 0-20 m depth; each leg has a horizontal length of
    1-40 m (never zero, never purely vertical) in any direction (course in [-pi, pi], so turns of up to
    180° occur), and each waypoint a depth of 0-20 m (z >= 0, at or below the surface).
    """
    legs = draw(st.integers(min_legs, max_legs))
    start = [draw(st.floats(-100.0, 100.0)), draw(st.floats(-100.0, 100.0)), draw(st.floats(0.0, 20.0))]
    wp = [start]
    for _ in range(legs):
        length = draw(st.floats(1.0, 40.0))
        course = draw(st.floats(-math.pi, math.pi))
        n, e, _ = wp[-1]
        wp.append([n + length * math.cos(course), e + length * math.sin(course), draw(st.floats(0.0, 20.0))])
    return np.array(wp, dtype=np.float64)


#: Mission names and descriptions: any printable text TOML can hold (no surrogates, which UTF-8 cannot).
#: Printable text: no control characters, which a mission's name and description refuse (a terminal would
#: obey them), nor bidirectional-text overrides; a description may have newlines and tabs.
_BIDI = "\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069"
names = st.text(
    st.characters(codec="utf-8", exclude_categories=("Cc",), exclude_characters=_BIDI), max_size=30
)
descriptions = st.text(
    st.characters(
        codec="utf-8", exclude_categories=("Cc",), exclude_characters=_BIDI, include_characters="\n\t"
    ),
    max_size=30,
)
#: Geodetic origins off any coast: latitudes within ±80° (away from the poles), any longitude.
origins = st.builds(Origin, st.floats(-80.0, 80.0), st.floats(-180.0, 180.0))


# ====================================================================== model
@given(nu0=velocities, eta0=poses, dt=plant_dt)
def test_kinetic_energy_never_increases_without_forcing_or_restoring(nu0, eta0, dt):
    """Passivity of damping: with tau = 0, no current and g(eta) = 0, dT/dt = -nu^T D(nu) nu <= 0.

    Fossen eq 8.4-8.5: M nu_dot + C(nu) nu + D(nu) nu = 0 with C skew-symmetric (C_RB of eq 3.57, C_A
    of eq 6.43) gives dT/dt = -nu^T D(nu) nu, and D = diag(linear) + diag(quadratic) |nu| is positive
    definite. Checked along 8 s of RK4 steps of the plant (restoring off: B = W, r_g = r_b = 0) from
    random velocities and poses; the energy may grow only by rounding (1e-12 of its initial value).
    """
    m = _mass_matrix(RESTORING_OFF)
    x = np.concatenate([eta0, nu0])
    e0 = kinetic_energy(m, nu0)
    tol = 1e-12 * e0 + 1e-300
    prev = e0
    for _ in range(round(8.0 / dt)):
        x = RESTORING_OFF.rk4_step(x, TAU_ZERO, None, dt)
        e = kinetic_energy(m, x[6:])
        assert e <= prev + tol, (prev, e)
        prev = e
    if e0 > 1e-6:
        # And the damping does take energy out: the slowest linear time constant is surge's
        # m11 / d_u = 110 / 10 = 11 s, so after 8 s at most exp(-2 * 8 / 11) = 23 % of it is left.
        assert prev < 0.5 * e0


@given(
    nu0=velocities,
    eta0=poses,
    dt=plant_dt,
    bg=st.floats(0.0, 0.15),
    lateral=st.tuples(st.floats(-0.02, 0.02), st.floats(-0.02, 0.02)),
    net_buoyancy=st.floats(-20.0, 20.0),
)
def test_mechanical_energy_never_increases_with_restoring(nu0, eta0, dt, bg, lateral, net_buoyancy):
    """Passivity with restoring: E = T + V is non-increasing with tau = 0 and no current.

    The restoring forces g(eta) of Fossen eq 4.6 derive from the potential
    V(eta) = (B - W) z - (W r_g - B r_b) . k(phi, theta), k = R(Theta)^T e_z the NED down axis in body
    axes (gravity at the CG, buoyancy at the CB), so that dE/dt = -nu^T D(nu) nu <= 0 (roll and pitch
    oscillations about the level attitude decay when the CG is below the CB). Ranges: CG 0-15 cm below
    the CB with up to 2 cm lateral offsets, net buoyancy B - W within ±20 N (about 2 % of W).
    """
    r_g = [lateral[0], lateral[1], bg]
    doc = _edit(DEFAULT_TOML, "r_g = [0.0, 0.0, 0.05]", f"r_g = [{r_g[0]!r}, {r_g[1]!r}, {r_g[2]!r}]")
    doc = _edit(doc, "buoyancy = 985.9", f"buoyancy = {981.0 + net_buoyancy!r}")
    v = Vehicle.from_toml(doc)
    w, b = v.weight, v.buoyancy
    arm = w * np.array(r_g)  # r_b = 0 in the default vehicle
    m = _mass_matrix(v)

    def energy(x: npt.NDArray[np.float64]) -> float:
        phi, theta = x[3], x[4]
        k = np.array([-math.sin(theta), math.cos(theta) * math.sin(phi), math.cos(theta) * math.cos(phi)])
        return kinetic_energy(m, x[6:]) + (b - w) * x[2] - float(arm @ k)

    x = np.concatenate([eta0, nu0])
    e_prev = energy(x)
    scale = kinetic_energy(m, nu0) + abs(b - w) * (abs(x[2]) + 10.0) + float(np.linalg.norm(arm)) + 1e-9
    for _ in range(round(8.0 / dt)):
        x = v.rk4_step(x, TAU_ZERO, None, dt)
        if abs(x[4]) > math.radians(85.0):
            break  # near the Euler singularity the RK4 truncation error, not the physics, dominates
        e = energy(x)
        assert e <= e_prev + 1e-9 * scale, (e_prev, e)
        e_prev = e


@given(pose=st.tuples(north_east, north_east, depth, heading))
def test_neutral_vehicle_at_rest_and_level_is_an_equilibrium(pose):
    """Equilibrium: x_dot = 0 at nu = 0, phi = theta = 0 for B = W and the CG straight below the CB.

    Fossen eq 4.6 gives g(eta) = 0 at a level attitude when B = W and r_g - r_b is along z, and
    C(0) = D(0) = 0, J(eta) 0 = 0: the derivative vanishes at any position (within 2 km, 0-300 m deep)
    and any heading (several turns either way).
    """
    n, e, d, psi = pose
    x = np.array([n, e, d, 0.0, 0.0, psi, 0, 0, 0, 0, 0, 0], dtype=np.float64)
    np.testing.assert_allclose(NEUTRAL.derivative(x, TAU_ZERO), 0.0, atol=1e-12)
    np.testing.assert_allclose(NEUTRAL.derivative(x, TAU_ZERO, [0.0, 0.0, 0.0]), 0.0, atol=1e-12)


@given(eta=poses)
def test_restoring_off_vehicle_at_rest_is_an_equilibrium_at_any_attitude(eta):
    """Equilibrium: with B = W and r_g = r_b = 0, g(eta) = 0 at every attitude, so rest is an equilibrium.

    Poses: within 2 km, 0-300 m deep, any roll, pitch within ±80°, any heading. One RK4 step stays put too.
    """
    x = np.concatenate([eta, np.zeros(6)])
    np.testing.assert_allclose(RESTORING_OFF.derivative(x, TAU_ZERO), 0.0, atol=1e-12)
    np.testing.assert_array_equal(RESTORING_OFF.rk4_step(x, TAU_ZERO, None, 0.05), x)


# ====================================================================== angles in the closed loop
def _ssa(a: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Reference wrap to (-pi, pi] (Fossen's ssa), computed independently of the core."""
    w = np.remainder(a + math.pi, 2 * math.pi) - math.pi  # [-pi, pi)
    return np.where(w <= -math.pi, w + 2 * math.pi, w)


def _assert_in_half_open_pi(name: str, a: npt.NDArray[np.float64]) -> None:
    bad = a[~((a > -math.pi) & (a <= math.pi))]
    assert bad.size == 0, f"{name} outside (-pi, pi]: {bad[:5]}"


@given(
    wp=local_waypoints(min_legs=2, max_legs=5),
    controller=st.sampled_from(CONTROLLERS),
    mode=st.sampled_from(GUIDANCE_MODES),
    case=st.sampled_from([1, 2]),
)
def test_heading_angles_in_the_log_are_wrapped(wp, controller, mode, case):
    """Angle wrapping: psi_e = ssa(psi - psi_d) and psi_d (eq 16) lie in (-pi, pi], the short way round.

    Random missions (2-5 legs of 1-40 m in any direction, turns up to 180°, depths 0-20 m), every
    controller and guidance mode, Case 1 or 2, for 45 s (several segment switches and turns). The logged
    psi_e must equal the wrapped difference of the logged psi (unwrapped by the plant) and psi_d.
    """
    res = blucy.simulate(wp, case=case, controller=controller, guidance_mode=mode, duration=45.0)
    ok = np.all(np.isfinite(res.eta), axis=1)
    assert ok[:-1].all(), res.status  # only a diverged run's last row may be non-finite
    psi_e, psi_d, psi = res.psi_e[ok], res.psi_d[ok], res.eta[ok, 5]
    _assert_in_half_open_pi("psi_e", psi_e)
    _assert_in_half_open_pi("psi_d", psi_d)
    assert np.all(np.abs(res.psi_p[ok]) <= math.pi)
    # Same value as an independent wrap (compared modulo 2 pi, so that pi and -pi + 1 ulp agree).
    np.testing.assert_allclose(_ssa(psi_e - _ssa(psi - psi_d)), 0.0, atol=1e-9)


# ====================================================================== determinism
SEEDS = st.integers(0, 2**32 - 1)


@given(seed=SEEDS, offset=st.integers(1, 2**32))
def test_case2_runs_are_deterministic_per_seed(seed, offset):
    """Determinism: the same seed gives the same log bit for bit; different seeds different Case 2 plants.

    Case 2 (±5 % parameter uncertainty drawn from the seed, sinusoidal disturbance), 30 s of the paper's
    survey (the dive and the start of the first leg), seeds of 32 bits and another seed 1 to 2^32 above.
    """
    a = blucy.simulate(case=2, duration=30.0, seed=seed)
    b = blucy.simulate(case=2, duration=30.0, seed=seed)
    assert a.status == b.status
    ma, mb = a.metrics(), b.metrics()
    assert ma.keys() == mb.keys()
    np.testing.assert_array_equal(list(ma.values()), list(mb.values()))  # NaN == NaN here
    for name in COLUMN_WIDTHS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    c = blucy.simulate(case=2, duration=30.0, seed=seed + offset)
    assert not np.array_equal(a.nu, c.nu)


# ====================================================================== round trips
@given(
    wp=local_waypoints(),
    name=names,
    description=descriptions,
    origin=st.none() | origins,
)
def test_mission_saved_and_loaded_is_unchanged(wp, name, description, origin):
    """Round trip: a valid mission written to a local-frame file and read back is equal (bit for bit).

    Missions of 1-6 legs (see ``local_waypoints``), any printable text as name and description, with or
    without a geodetic origin (latitude within ±80°, any longitude).
    """
    m = Mission(wp, name=name, description=description, origin=origin)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mission.toml"
        m.save(path)
        back = Mission.load(path)
    assert back == m
    assert back.description == m.description
    np.testing.assert_array_equal(back.waypoints, wp)
    assert Mission.from_toml(m.to_toml()) == m


@given(wp=local_waypoints(), origin=origins)
def test_mission_saved_geodetically_and_loaded_is_within_a_millimetre(wp, origin):
    """Round trip through a geodetic file (latitude, longitude to 1e-10 degree, depth): within 1 mm."""
    m = Mission(wp, name="geo", origin=origin)
    back = Mission.from_toml(m.to_toml("geodetic"))
    assert back.origin == origin
    assert np.max(np.linalg.norm(back.waypoints - wp, axis=1)) < 1e-3


@st.composite
def geodetic_points(draw: st.DrawFn, radius: float) -> tuple[Origin, npt.NDArray[np.float64]]:
    """An origin and 2-6 geodetic points [lat, lon, depth] within ``radius`` metres of it, 0-300 m deep.

    Consecutive points lie at least 1 m apart horizontally (a mission has no purely vertical segment): a
    point closer than that to its predecessor is replaced by one 1 m from it, radially inwards (or outwards
    next to the origin).
    """
    origin = draw(origins)
    k = draw(st.integers(2, 6))
    ne: list[npt.NDArray[np.float64]] = []
    for _ in range(k):
        r = draw(st.floats(0.0, radius))
        bearing = draw(st.floats(-math.pi, math.pi))
        p = np.array([r * math.cos(bearing), r * math.sin(bearing)])
        if ne and np.hypot(*(p - ne[-1])) < 1.0:
            prev = ne[-1]
            dist = float(np.hypot(*prev))
            p = prev * (1.0 - 1.0 / dist) if dist >= 1.0 else prev + (prev / dist if dist > 0 else [1.0, 0.0])
        ne.append(p)
    n, e = np.array(ne).T
    lat, lon, _h = pymap3d.ned2geodetic(n, e, 0.0, origin.latitude, origin.longitude, 0.0, deg=True)
    depths = [draw(st.floats(0.0, 300.0)) for _ in range(k)]
    return origin, np.column_stack([lat, lon, depths]).astype(np.float64)


def _geodetic_distance(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Distance [m] between geodetic points [lat, lon, depth] (horizontal on WGS-84, plus depth)."""
    n, e, _d = pymap3d.geodetic2ned(b[:, 0], b[:, 1], 0.0, a[:, 0], a[:, 1], 0.0, deg=True)
    return np.sqrt(np.asarray(n) ** 2 + np.asarray(e) ** 2 + (b[:, 2] - a[:, 2]) ** 2)


def _check_geodetic_round_trip(origin: Origin, pts: npt.NDArray[np.float64]) -> None:
    m = Mission.from_geodetic(pts, origin)
    back = m.geodetic()
    assert np.max(_geodetic_distance(pts, back)) < 1e-3
    np.testing.assert_array_equal(back[:, 2], pts[:, 2])


#: Regression example: 4.34 km due north of (0, 0) at the surface came back 1.0001 mm off (fixed).
_FAR_NORTH = (Origin(0.0, 0.0), np.array([[0.03901449, 0.0, 0.0], [0.0, 0.0, 0.0]]))


@example(data=_FAR_NORTH)
@given(data=geodetic_points(radius=5000.0))
def test_geodetic_to_local_and_back_within_a_millimetre_at_5_km(data):
    """Round trip geodetic -> local -> geodetic within 1 mm for points within 5 km of the origin.

    Random origins (latitude within ±80°, any longitude, so the antimeridian is crossed) and points within
    5 km of them, 0-300 m deep. The example is the counterexample that found the bug in Mission.geodetic()
    (the local down is the depth, so the inverse must solve for the tangent-plane down).
    """
    _check_geodetic_round_trip(*data)


def _set(doc: dict[str, Any], dotted: str, value: Any) -> None:
    *tables, key = dotted.split(".")
    for t in tables:
        doc = doc.setdefault(t, {})
    doc[key] = value


def _get(doc: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        doc = doc[part]
    return doc


def _triple(lo: float, hi: float) -> st.SearchStrategy[list[float]]:
    return st.lists(st.floats(lo, hi), min_size=3, max_size=3)


#: Run-configuration fields and their valid, physically meaningful ranges.
CONFIG_FIELDS: dict[str, st.SearchStrategy[Any]] = {
    "sim.duration": st.floats(1.0, 5000.0),  # s
    "sim.seed": st.integers(0, 2**63 - 1),  # TOML integers are i64
    "sim.decimation": st.integers(1, 100),
    "sim.stop_at_end": st.booleans(),
    "sim.envelope.max_roll_deg": st.floats(1.0, 180.0),
    "sim.envelope.max_pitch_deg": st.floats(1.0, 89.0),
    "sim.envelope.max_depth": st.floats(1.0, 1000.0),  # m
    "guidance.mode": st.sampled_from(GUIDANCE_MODES),
    "guidance.lookahead": st.floats(0.5, 20.0),  # m
    "guidance.gamma1": st.floats(0.01, 5.0),
    "guidance.gamma2": st.floats(0.01, 5.0),
    "guidance.gamma3": st.floats(0.01, 5.0),
    "guidance.w_max": st.floats(0.01, 1.0),  # m/s
    "guidance.r_max": st.floats(0.01, 1.0),  # rad/s
    "guidance.cos_min": st.floats(0.05, 1.0),
    "guidance.acceptance_radius": st.floats(0.0, 10.0),  # m
    "guidance.rate_limits": _triple(0.0, 1.0),
    "controller.kind": st.sampled_from(CONTROLLERS),
    "controller.naismc.k1": _triple(0.1, 10.0),
    "controller.naismc.lambda2": _triple(0.1, 10.0),
    "controller.naismc.gamma": st.floats(0.1, 10.0),
    "controller.naismc.epsilon": _triple(0.001, 0.5),
    "controller.naismc.d_max": _triple(0.0, 1.0),
    "controller.ismc.k_s": _triple(0.0, 1.0),
    "controller.pid.surge_kp": st.floats(0.1, 5.0),
    "controller.pid.integral_limit": _triple(0.0, 1.0),
    "scenario.uncertainty": st.floats(0.0, 0.49),  # relative spread, validated below 0.5
    "scenario.current.constant": _triple(-1.0, 1.0),  # m/s, NED
    "scenario.current.speed": st.floats(0.0, 1.0),  # m/s
    "scenario.waves.hs": st.floats(0.0, 0.5),  # m (with the default tp = 5 s)
    "scenario.disturbance.translational_amplitude": st.floats(0.0, 0.2),
    "scenario.disturbance.omega": st.floats(0.0, 1.0),  # rad/s
    "metrics.turn_window": st.floats(0.1, 60.0),  # s
    "metrics.settle_time": st.floats(0.0, 60.0),  # s
}


@given(
    case=st.sampled_from([1, 2]),
    fields=st.lists(st.sampled_from(sorted(CONFIG_FIELDS)), min_size=1, max_size=5, unique=True),
    speeds=st.tuples(st.floats(0.05, 1.5), st.floats(0.0, 1.0)),
    data=st.data(),
)
def test_config_variation_dumped_and_loaded_is_unchanged(case, fields, speeds, data):
    """Round trip: a valid run configuration, perturbed in a few fields, survives to_toml / from_toml.

    Perturbs 1-5 of :data:`CONFIG_FIELDS` (ranges there) and the speed pair u_max in [0.05, 1.5] m/s,
    u_d = u_max * [0, 1] (u_d <= u_max, u_d > 0) of Case 1 or 2. The loaded configuration equals the
    dumped one, the dump is stable, and every perturbed value is in it exactly.
    """
    doc = tomllib.loads(Config.default_toml(case))
    values = {f: data.draw(CONFIG_FIELDS[f], label=f) for f in fields}
    u_max, frac = speeds
    values["guidance.u_max"] = u_max
    values["guidance.u_d"] = max(u_max * frac, 0.01)
    if values.get("guidance.mode") == "target":
        values["guidance.turns"] = "switch"  # fillet arcs need the projection mode (refused otherwise)
    for f, v in values.items():
        _set(doc, f, v)
    cfg = Config.from_toml(tomli_w.dumps(doc))
    text = cfg.to_toml()
    back = Config.from_toml(text)
    assert back == cfg
    assert back.to_toml() == text
    dumped = tomllib.loads(text)
    for f, v in values.items():
        assert _get(dumped, f) == v, f


#: Vehicle fields and valid, physically meaningful ranges (a 20-500 kg vehicle of Blucy's kind).
VEHICLE_FIELDS: dict[str, st.SearchStrategy[Any]] = {
    "mass": st.floats(20.0, 500.0),  # kg
    "rho": st.floats(990.0, 1035.0),  # fresh to salt water, kg/m^3
    "buoyancy": st.floats(100.0, 6000.0),  # N
    "r_g": st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.floats(-0.05, 0.2)).map(list),  # m
    "inertia": _triple(0.5, 100.0),  # kg m^2
    "added_mass": st.lists(st.floats(-300.0, 0.0), min_size=6, max_size=6),
    "linear_damping": st.lists(st.floats(0.0, 200.0), min_size=6, max_size=6),
    "quadratic_damping": st.lists(st.floats(0.0, 1000.0), min_size=6, max_size=6),
}
#: Per-thruster fields (of one thruster, index 0-5).
THRUSTER_FIELDS: dict[str, st.SearchStrategy[Any]] = {
    "diameter": st.floats(0.05, 0.3),  # m
    "pitch_ratio": st.floats(0.6, 1.4),  # the Ka 4-70 polynomials' range
    "max_rpm": st.floats(300.0, 5000.0),
    "max_thrust": st.floats(5.0, 200.0),  # N
    "time_constant": st.floats(0.01, 1.0),  # s
    "wake_fraction": st.floats(0.0, 0.9),
    "reverse_efficiency": st.floats(0.1, 1.0),
}


@given(
    fields=st.lists(st.sampled_from(sorted(VEHICLE_FIELDS)), max_size=4, unique=True),
    thruster=st.integers(0, 5),
    thruster_fields=st.lists(st.sampled_from(sorted(THRUSTER_FIELDS)), max_size=3, unique=True),
    data=st.data(),
)
def test_vehicle_variation_dumped_and_loaded_is_unchanged(fields, thruster, thruster_fields, data):
    """Round trip: a valid vehicle, perturbed in a few fields, survives to_toml / from_toml.

    Perturbs 0-4 of :data:`VEHICLE_FIELDS` and 0-3 of :data:`THRUSTER_FIELDS` of one thruster (ranges
    there). The loaded vehicle equals the dumped one, the dump is stable, every perturbed value is in it
    exactly, M_RB and M_A are unchanged, and M = M_RB + M_A is symmetric positive definite.
    """
    doc = tomllib.loads(DEFAULT_TOML)
    values = {f: data.draw(VEHICLE_FIELDS[f], label=f) for f in fields}
    tvalues = {f: data.draw(THRUSTER_FIELDS[f], label=f"thrusters[{thruster}].{f}") for f in thruster_fields}
    doc.update(values)
    doc["thrusters"][thruster].update(tvalues)
    v = Vehicle.from_toml(tomli_w.dumps(doc))
    text = v.to_toml()
    back = Vehicle.from_toml(text)
    assert back == v
    assert back.to_toml() == text
    np.testing.assert_array_equal(back.m_rb(), v.m_rb())
    np.testing.assert_array_equal(back.m_a(), v.m_a())
    # Fossen eq 3.44 / 6.6: M = M_RB + M_A is symmetric positive definite for every valid vehicle.
    m = _mass_matrix(v)
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
    assert np.linalg.eigvalsh(m).min() > 0
    dumped = tomllib.loads(text)
    for f, val in values.items():
        assert dumped[f] == val, f
    for f, val in tvalues.items():
        assert dumped["thrusters"][thruster][f] == val, f
    assert v.mass == dumped["mass"]


def test_ci_profile_is_bounded_and_reproducible():
    """The CI profile of conftest.py is in force unless BLUCY_HYPOTHESIS_PROFILE selects another."""
    if os.environ.get("BLUCY_HYPOTHESIS_PROFILE", "ci") != "ci":
        pytest.skip("a non-default hypothesis profile is selected")
    s = settings()
    assert s.derandomize
    assert s.deadline is None
    assert s.database is None
    assert 100 <= s.max_examples <= 1000


@given(
    before=names,
    control=st.characters(categories=("Cc",)) | st.sampled_from(_BIDI),
    after=names,
)
def test_a_control_character_anywhere_in_a_mission_name_is_refused(before, control, after):
    """Any C0/C1 control character or bidirectional override, anywhere in a name, is refused by name."""
    with pytest.raises(MissionError, match="name"):
        Mission([[0.0, 0.0, 1.0], [10.0, 0.0, 1.0]], name=before + control + after)
