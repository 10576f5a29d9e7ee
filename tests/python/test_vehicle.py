"""The vehicle binding: TOML round trips, the plant derivative in cases checkable by hand, RK4, errors."""

from __future__ import annotations

import numpy as np
import pytest

import blucy
from blucy import ConfigError, ParameterError, Vehicle


def test_default_toml_is_the_default_vehicle():
    assert Vehicle.from_toml(Vehicle.default_toml()) == Vehicle.default()
    assert "NOT its measured parameters" in Vehicle.default_toml()


def test_toml_round_trip():
    v = Vehicle.default()
    assert Vehicle.from_toml(v.to_toml()) == v


def test_design_section_4_values():
    v = Vehicle.default()
    assert v.mass == 100.0
    assert v.weight == pytest.approx(981.0)
    assert v.buoyancy - v.weight == pytest.approx(4.9)
    # M = M_RB + M_A: surge 110, sway 170, heave 200 (docs/vehicle.md design-model masses).
    m = v.m_rb() + v.m_a()
    np.testing.assert_allclose(np.diag(m)[:3], [110.0, 170.0, 200.0])
    np.testing.assert_allclose(m, m.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(m) > 0)


def _neutral() -> Vehicle:
    doc = Vehicle.default_toml().replace("buoyancy = 985.9", "buoyancy = 981.0")
    assert doc != Vehicle.default_toml()
    return Vehicle.from_toml(doc)


def test_at_rest_level_neutral_is_an_equilibrium():
    v = _neutral()
    xd = v.derivative(np.zeros(12), np.zeros(6))
    assert xd.shape == (12,)
    assert xd.dtype == np.float64
    np.testing.assert_allclose(xd, 0.0, atol=1e-12)


def test_net_buoyancy_accelerates_upwards_by_b_minus_w_over_m33():
    v = Vehicle.default()
    xd = v.derivative(np.zeros(12), np.zeros(6))
    # At rest and level only heave is excited: w_dot = -(B - W) / (m - Z_wdot) = -4.9 / 200
    # (the CG is straight below the CB, so there is no restoring moment; M is block-coupled only through
    # m S(r_g), which links heave to nothing else when r_g is on the z axis).
    assert xd[8] == pytest.approx(-4.9 / 200.0, rel=1e-9)
    others = np.delete(xd, 8)
    np.testing.assert_allclose(others, 0.0, atol=1e-12)


def test_pure_heave_force_balances_buoyancy():
    v = Vehicle.default()
    xd = v.derivative(np.zeros(12), [0, 0, 4.9, 0, 0, 0])
    np.testing.assert_allclose(xd, 0.0, atol=1e-12)


def test_kinematics_rows_are_j_eta_nu():
    v = _neutral()
    x = np.zeros(12)
    x[6] = 0.5  # u = 0.5 m/s, heading north
    xd = v.derivative(x, np.zeros(6))
    assert xd[0] == pytest.approx(0.5)
    x[5] = np.pi / 2  # heading east
    xd = v.derivative(x, np.zeros(6))
    assert xd[1] == pytest.approx(0.5)
    assert abs(xd[0]) < 1e-12


def test_surge_decelerates_by_damping():
    v = _neutral()
    x = np.zeros(12)
    x[6] = 0.5
    xd = v.derivative(x, np.zeros(6))
    # Pure surge: C_RB(nu) nu and C_A(nu) nu vanish, the damping force is X = -(10 + 40 * 0.5) * 0.5 N.
    # The CG 5 cm below the origin couples surge and pitch in M_RB (m z_g = 5 kg m, Fossen eq 3.44), so
    # the effective surge mass is the Schur complement m11 - (m z_g)^2 / (I_y + m z_g^2 - M_qdot)
    # and the vehicle pitches: q_dot = -(m z_g) u_dot / (I_y + m z_g^2 - M_qdot).
    x_force = -(10 + 40 * 0.5) * 0.5
    mzg, iyy = 100 * 0.05, 15 + 100 * 0.05**2 + 10
    m_eff = 110 - mzg**2 / iyy
    assert xd[6] == pytest.approx(x_force / m_eff, rel=1e-9)
    assert xd[10] == pytest.approx(-mzg * xd[6] / iyy, rel=1e-9)


def test_current_drags_a_vehicle_at_rest():
    v = _neutral()
    xd = v.derivative(np.zeros(12), np.zeros(6), [0.2, 0.0, 0.0])
    # Relative velocity -0.2 m/s in surge: damping pushes the vehicle forward.
    assert xd[6] > 0


def test_rk4_step_matches_the_analytic_heave_start():
    v = Vehicle.default()
    dt = 0.01
    x1 = v.rk4_step(np.zeros(12), np.zeros(6), None, dt)
    a, k = -4.9 / 200.0, 40.0 / 200.0
    # Heave with linear damping only (the quadratic term is 300 |w| / 200 ~ 4e-4 of it here):
    # w(t) = a / k (1 - exp(-k t)), z(t) = a / k (t - (1 - exp(-k t)) / k).
    w = a / k * (1 - np.exp(-k * dt))
    z = a / k * (dt - (1 - np.exp(-k * dt)) / k)
    assert x1[8] == pytest.approx(w, rel=1e-5)
    assert x1[2] == pytest.approx(z, rel=1e-5)


def test_rk4_at_equilibrium_stays():
    v = _neutral()
    np.testing.assert_allclose(v.rk4_step(np.zeros(12), np.zeros(6), dt=0.05), 0.0, atol=1e-14)


def test_lists_are_accepted():
    v = Vehicle.default()
    np.testing.assert_array_equal(
        v.derivative([0.0] * 12, [0.0] * 6), v.derivative(np.zeros(12), np.zeros(6))
    )


def test_strided_and_read_only_arrays_give_the_contiguous_result():
    # Arrays read in place (contiguous), element by element (a strided view) or read-only: the same values.
    v = Vehicle.default()
    rng = np.random.default_rng(7)
    x = rng.normal(scale=0.3, size=12)
    tau = rng.normal(scale=20.0, size=6)
    current = np.array([0.2, -0.1, 0.05])
    want = v.derivative(x, tau, current)
    wide = np.zeros((12, 2))
    wide[:, 1] = x
    frozen = tau.copy()
    frozen.flags.writeable = False
    backwards = current[::-1].copy()[::-1]
    assert not wide[:, 1].flags.c_contiguous and not backwards.flags.c_contiguous
    np.testing.assert_array_equal(v.derivative(wide[:, 1], frozen, backwards), want)
    np.testing.assert_array_equal(v.derivative(x.tolist(), tuple(tau), list(current)), want)


@pytest.mark.parametrize(
    ("x", "tau", "current", "field", "match"),
    [
        (np.zeros(11), np.zeros(6), None, "x", "shape"),
        (np.zeros((12, 1)), np.zeros(6), None, "x", "shape"),
        (np.zeros(12, dtype=np.float32), np.zeros(6), None, "x", "float64"),
        (np.zeros(12, dtype=np.int64), np.zeros(6), None, "x", "float64"),
        (np.zeros(12), np.zeros(5), None, "tau", "shape"),
        (np.zeros(12), [np.inf, 0, 0, 0, 0, 0], None, "tau", "finite"),
        (np.zeros(12), np.zeros(6), [0.0, 0.0], "current", "3"),
        ("abc", np.zeros(6), None, "x", "sequence"),
    ],
)
def test_bad_arrays_name_the_argument(x, tau, current, field, match):
    with pytest.raises(ParameterError, match=match) as info:
        Vehicle.default().derivative(x, tau, current)
    assert info.value.field == field
    assert str(info.value).startswith(field)


def test_bad_dt():
    for dt in (0.0, -1.0, float("nan")):
        with pytest.raises(ParameterError) as info:
            Vehicle.default().rk4_step(np.zeros(12), np.zeros(6), None, dt)
        assert info.value.field == "dt"


def test_bad_vehicle_toml_is_a_config_error():
    with pytest.raises(ConfigError):
        Vehicle.from_toml("mass = ")
    with pytest.raises(ConfigError, match="unknown field"):
        Vehicle.from_toml(Vehicle.default_toml() + "\nwings = 2\n")


def test_out_of_range_parameter_is_a_parameter_error():
    doc = Vehicle.default_toml().replace("mass = 100.0", "mass = -100.0")
    with pytest.raises(ParameterError) as info:
        Vehicle.from_toml(doc)
    assert info.value.field == "mass"
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, blucy.BlucyError)


def test_load_vehicle_names_file_and_line(tmp_path):
    from blucy.config import load_vehicle

    path = tmp_path / "v.toml"
    path.write_text(Vehicle.default_toml().replace("rho = 1025.0", "rho = 0.0"))
    with pytest.raises(ParameterError) as info:
        load_vehicle(path)
    assert info.value.file == str(path)
    assert info.value.line is not None
    assert path.read_text().splitlines()[info.value.line - 1].startswith("rho")


def test_exception_tree():
    assert issubclass(blucy.ParameterError, ValueError)
    assert issubclass(blucy.ConfigError, ValueError)
    assert issubclass(blucy.MissionError, ValueError)
    assert issubclass(blucy.SimulationError, RuntimeError)
    for cls in (blucy.ParameterError, blucy.ConfigError, blucy.MissionError, blucy.SimulationError):
        assert issubclass(cls, blucy.BlucyError)
