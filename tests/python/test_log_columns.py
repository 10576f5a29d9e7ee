"""The log columns a run does not store: made on first read, each the full array it stands for."""

from __future__ import annotations

import pickle
import threading

import numpy as np
import pytest

import blucy
from blucy.log_columns import LogColumns
from blucy.schema import COLUMN_WIDTHS

#: The columns Case 1 knows in advance: zeros without a tether, a disturbance, a current or waves, and the
#: navigation's on the true state.
CASE1_ZEROS = {"tau_dist", "d_true", "current", "wave_velocity", "tether_force", "tether_tau", "d_tether"}
CASE1_COPIES = {"eta_nav": "eta", "nu_nav": "nu"}


@pytest.fixture()
def case1() -> blucy.SimulationResult:
    return blucy.simulate(case=1, duration=40.0)


def test_case1_leaves_out_what_it_knows_and_reads_as_the_full_log(case1):
    cols = case1._columns
    assert isinstance(cols, LogColumns)
    assert set(cols._unstored) == CASE1_ZEROS | set(CASE1_COPIES)
    n = len(case1)
    # Names, order and widths without making anything.
    assert list(cols) == list(COLUMN_WIDTHS) and len(cols) == len(COLUMN_WIDTHS)
    assert all(cols.width(name) == w for name, w in COLUMN_WIDTHS.items())
    assert "tau_dist" in cols and "no_such_column" not in cols
    assert len(case1.flat_names()) == sum(COLUMN_WIDTHS.values())
    assert set(cols._unstored) == CASE1_ZEROS | set(CASE1_COPIES)
    for name in CASE1_ZEROS:
        arr = case1[name]
        w = COLUMN_WIDTHS[name]
        assert arr.shape == ((n,) if w == 1 else (n, w)) and arr.dtype == np.float64
        assert not np.signbit(arr).any() and not arr.any(), name
    for name, source in CASE1_COPIES.items():
        arr = case1[name]
        assert np.array_equal(arr, case1[source]) and not np.shares_memory(arr, case1[source]), name
    assert not cols._unstored
    for name in COLUMN_WIDTHS:
        arr = case1[name]
        assert arr.flags.c_contiguous and arr.flags.writeable, name


def test_a_column_made_once_keeps_what_is_written_to_it(case1):
    case1.tau_dist[:, 0] = 7.0
    case1.eta_nav[0, 0] = -1.0
    assert (case1.tau_dist[:, 0] == 7.0).all() and case1["tau_dist"] is case1.tau_dist
    assert case1.eta_nav[0, 0] == -1.0 and case1.eta[0, 0] != -1.0
    # A signal by its flat name reads the column it belongs to.
    assert (case1.X_dist == 7.0).all()


def test_a_run_on_the_navigation_filter_stores_its_estimate():
    res = blucy.simulate(case=3, duration=20.0)
    cols = res._columns
    assert "eta_nav" not in cols._unstored and not np.array_equal(res.eta_nav, res.eta)


def test_the_columns_pickle_and_are_written_in_full(case1, tmp_path):
    again = pickle.loads(pickle.dumps(case1))
    assert list(again.columns) == list(case1.columns)
    for name in COLUMN_WIDTHS:
        assert np.array_equal(again[name], case1[name]), name
    case1.to_npz(tmp_path / "run.npz")
    back = blucy.SimulationResult.from_npz(tmp_path / "run.npz")
    for name in COLUMN_WIDTHS:
        assert np.array_equal(back[name], case1[name]), name


def test_a_description_that_cannot_stand_for_a_column_is_refused():
    t = np.arange(3.0)
    eta = np.zeros((3, 6))
    for bad in [("zeros", 0), ("zeros", "6"), ("copy", "nu"), ("ones", 3), ("zeros",), "zeros"]:
        with pytest.raises(ValueError, match="log column 'x'"):
            LogColumns({"t": t, "eta": eta}, {"x": bad})
    with pytest.raises(ValueError, match="log column 'eta'"):
        LogColumns({"t": t, "eta": eta}, {"eta": ("zeros", 6)})
    cols = LogColumns({"t": t, "eta": eta}, {"eta_nav": ("copy", "eta"), "tau_dist": ("zeros", 6)})
    assert list(cols) == ["t", "eta", "tau_dist", "eta_nav"]
    assert cols["tau_dist"].shape == (3, 6) and cols.width("eta_nav") == 6


def test_threads_reading_the_same_columns_at_once_get_one_array_each():
    res = blucy.simulate(case=1, duration=5.0)
    names = list(COLUMN_WIDTHS)
    seen: list[dict[str, int]] = []
    errors: list[BaseException] = []
    start = threading.Barrier(8)

    def read() -> None:
        try:
            start.wait()
            seen.append({name: id(res[name]) for name in names for _ in range(3)})
            assert sum(res._columns.width(name) for name in names) == sum(COLUMN_WIDTHS.values())
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=read) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert len(seen) == 8 and all(s == seen[0] for s in seen)
    assert not res._columns._unstored
