"""The simulate API: result arrays, status, metrics, files, determinism, progress and interruption."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

import blucy
from blucy import Config, ConfigError, MissionError, ParameterError
from blucy.results import COLUMN_WIDTHS, SimulationResult


@pytest.fixture(scope="module")
def short() -> SimulationResult:
    """Case 2, the first 60 s (the dive and the start of the first leg)."""
    return blucy.simulate(case=2, duration=60.0)


def test_columns_are_the_contract(short):
    n = len(short)
    assert n > 100
    assert set(short.columns) == set(COLUMN_WIDTHS)
    for name, width in COLUMN_WIDTHS.items():
        arr = short[name]
        assert arr.dtype == np.float64
        assert arr.shape == ((n,) if width == 1 else (n, width)), name
        assert getattr(short, name) is arr


def test_time_base_and_status(short):
    t = short.t
    assert t[0] == 0.0
    assert np.all(np.diff(t) > 0)
    assert short.status.kind == "time_limit"
    assert not short.status.completed
    assert short.status.time == pytest.approx(60.0, abs=0.1)
    # 60 s of a path that takes ~880 s: the vehicle is still on the first legs, and diving.
    assert short.segment.max() <= 1
    assert 0.0 < short.eta[-1, 2] <= 5.5


def test_metrics_are_named_floats(short):
    m = short.metrics()
    for key in ("xte_rms_straight", "u_rms", "w_rms", "r_rms", "saturated_fraction", "roll_max_deg"):
        assert key in m
        assert isinstance(m[key], float)
    assert m["duration"] == pytest.approx(short.status.time)
    assert m["path_length"] == pytest.approx(440.0)
    # Consistency of the Rust metrics with the log they were computed from.
    assert m["peak_rpm"] == pytest.approx(np.abs(short.rpm).max())
    assert m["roll_max_deg"] == pytest.approx(np.degrees(np.abs(short.eta[:, 3]).max()))


def test_signal_names(short):
    np.testing.assert_array_equal(short.signal("w"), short.nu[:, 2])
    np.testing.assert_array_equal(short.signal("psi"), short.eta[:, 5])
    np.testing.assert_array_equal(short.signal("rpm_3"), short.rpm[:, 2])
    assert len(short.flat_names()) == sum(COLUMN_WIDTHS.values())


def test_npz_round_trip(short, tmp_path):
    path = tmp_path / "r.npz"
    short.to_npz(path)
    back = SimulationResult.from_npz(path)
    assert back.status == short.status
    assert back.metrics() == short.metrics()
    for name in COLUMN_WIDTHS:
        np.testing.assert_array_equal(back[name], short[name])
    assert Config.from_toml(back.config_toml) == Config.from_toml(short.config_toml)


def test_csv(short, tmp_path):
    path = tmp_path / "r.csv"
    short.to_csv(path)
    header, *rows = path.read_text().splitlines()
    # The log's columns with units, then latitude and longitude (the paper's survey has a geodetic origin).
    names = [h.split(" [")[0] for h in header.split(",")]
    assert names == [*short.flat_names(), "latitude", "longitude"]
    assert header.split(",")[:2] == ["t [s]", "x [m]"]
    assert "N_achieved [N·m]" in header.split(",")
    assert len(rows) == len(short)
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, 0], short.t, rtol=1e-9)
    np.testing.assert_allclose(table[:, 1:7], short.eta, rtol=1e-8, atol=1e-12)


def test_same_seed_same_log_bit_for_bit():
    a = blucy.simulate(case=2, duration=20.0, seed=7)
    b = blucy.simulate(case=2, duration=20.0, seed=7)
    for name in COLUMN_WIDTHS:
        np.testing.assert_array_equal(a[name], b[name])
    c = blucy.simulate(case=2, duration=20.0, seed=8)
    assert not np.array_equal(a.nu, c.nu)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"case": 1, "duration": 120.0},
        {"case": 2, "duration": 120.0, "seed": 5},
        {"case": 3, "duration": 120.0, "sensors": "typical"},
        {"case": 1, "duration": 120.0, "tether": True},
    ],
    ids=["case1", "case2", "case3-sensors", "tether"],
)
def test_one_thread_and_log_thread_give_the_same_bits(kwargs):
    """A run on one thread and one with its log's share on a second thread: every column, byte for byte."""
    seen: dict[bool, set[str]] = {False: set(), True: set()}

    def names(key: bool):
        # The threads of this process while the run goes (Linux), to see which way it went.
        def progress(fraction: float) -> bool:
            for comm in Path("/proc/self/task").glob("*/comm"):
                seen[key].add(comm.read_text().strip())
            return True

        return progress

    one = blucy.simulate(**kwargs, log_thread=False, progress=names(False))
    two = blucy.simulate(**kwargs, log_thread=True, progress=names(True))
    if Path("/proc/self/task").is_dir():
        assert "blucy-log" in seen[True] and "blucy-log" not in seen[False]
    assert len(one) == len(two) > 100
    assert one.status == two.status
    for name in one.columns:
        assert one[name].tobytes() == two[name].tobytes(), name
    a, b = one.metrics(), two.metrics()
    assert a.keys() == b.keys()
    assert all(np.float64(a[k]).tobytes() == np.float64(b[k]).tobytes() for k in a)
    assert json.dumps(one.legs(), sort_keys=True) == json.dumps(two.legs(), sort_keys=True)


def test_progress_false_interrupts():
    calls = []

    def progress(frac: float) -> bool:
        calls.append(frac)
        return False

    res = blucy.simulate(case=1, duration=300.0, progress=progress)
    assert res.status.kind == "interrupted"
    assert calls
    assert 0.0 <= calls[0] <= 1.0
    assert res.status.time < 300.0


def test_progress_exception_propagates():
    def progress(frac: float) -> bool:
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        blucy.simulate(case=1, duration=300.0, progress=progress)


def test_progress_fractions_increase():
    seen: list[float] = []
    blucy.simulate(case=1, duration=400.0, progress=lambda f: seen.append(f) or True)
    assert len(seen) >= 2
    assert all(b > a for a, b in itertools.pairwise(seen))
    assert all(0.0 < f <= 1.0 for f in seen)


def test_bad_mission_raises_mission_error():
    with pytest.raises(MissionError):
        blucy.simulate([[0, 0, 0], [0, 0, 5]])


def test_mission_as_array_and_bad_waypoints_in_core():
    res = blucy.simulate(np.array([[0.0, 0.0, 0.0], [40.0, 0.0, 2.0]]), duration=5.0)
    assert len(res) > 10
    with pytest.raises(MissionError) as info:
        blucy._core.simulate(
            np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]), blucy.Vehicle.default(), Config.case1()
        )
    assert info.value.field == "waypoints"
    with pytest.raises(ParameterError):
        blucy._core.simulate(np.zeros((3, 2)), blucy.Vehicle.default(), Config.case1())


# ---------------------------------------------------------------------- configuration
def test_config_round_trip():
    for cfg in (Config.case1(), Config.case2()):
        assert Config.from_toml(cfg.to_toml()) == cfg
    assert Config.case1() != Config.case2()
    assert Config.from_toml("") == Config.case1()
    assert Config.from_toml(Config.default_toml(2)) == Config.case2()


def test_overrides():
    cfg = blucy.apply_overrides(Config.case1(), controller="pid", guidance_mode="projection", dt=0.025)
    import tomllib

    doc = tomllib.loads(cfg.to_toml())
    assert doc["controller"]["kind"] == "pid"
    assert doc["guidance"]["mode"] == "projection"
    assert doc["sim"]["dt"] == 0.025
    assert blucy.apply_overrides(cfg) is cfg
    with pytest.raises(ConfigError):
        blucy.apply_overrides(cfg, controller="lqr")
    with pytest.raises(ConfigError):
        blucy.apply_overrides(cfg, colour="red")
    with pytest.raises(ParameterError):
        blucy.apply_overrides(cfg, dt=-1.0)


def test_config_file_errors_name_file_and_line(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[sim]\ndt = 0.05\n\n[guidance]\nu_d = -0.5\n")
    with pytest.raises(ParameterError) as info:
        blucy.load_config(path)
    assert info.value.file == str(path)
    assert info.value.field is not None
    assert info.value.field.endswith("u_d")
    assert info.value.line == 5
    path.write_text("[sim]\nwarp = 9\n")
    with pytest.raises(ConfigError) as info:
        blucy.load_config(path)
    assert str(path) in str(info.value)
    assert "warp" in str(info.value)


def test_summary_is_json(short):
    doc = json.loads(json.dumps(short.summary()))
    assert doc["status"]["kind"] == "time_limit"
