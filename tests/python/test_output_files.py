"""The fast writers of the output files write what the plain numpy/matplotlib calls write.

The CSV logs (Rust, ``%.10g``) against ``numpy.savetxt``; the ``.npz`` archives against ``numpy.savez``
and ``numpy.savez_compressed`` (as arrays: the archives' bytes carry time stamps); the one-pass PNG
against ``Figure.savefig``; figures rendered by worker processes, or by a figure process given the runs
after it was forked, against the same figures rendered here.
"""

from __future__ import annotations

import gc
import io
import math
import os
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import blucy
from blucy import _core
from blucy.errors import ParameterError
from blucy.figure_files import PNG_OPTIONS, FigureProcess, can_fork, save_png, write_figures
from blucy.results import SimulationResult


def _savetxt(table: np.ndarray, header: str) -> bytes:
    buf = io.StringIO()
    np.savetxt(buf, table, delimiter=",", header=header, comments="", fmt="%.10g")
    return buf.getvalue().encode()


def _write_csv(tmp: Path, header: str, columns: list[np.ndarray]) -> bytes:
    path = tmp / "t.csv"
    _core.write_csv(path, header, columns)
    return path.read_bytes()


# Values where %g is easy to get wrong: exponent boundaries, eleven-digit ties, subnormals, signed zero.
_AWKWARD = [
    0.0,
    -0.0,
    1e-4,
    9.99999999995e-5,
    1e-5,
    1e10,
    9_999_999_999.5,
    9_999_999_999.4,
    123_456_789.05,
    0.1 + 0.2,
    5e-324,
    2.2250738585072014e-308,
    1.7976931348623157e308,
    math.nan,
    math.inf,
    -math.inf,
    2.5,
    0.5,
    1234567890.5,
]


@given(
    st.lists(
        st.one_of(
            st.floats(allow_nan=True, allow_infinity=True),
            st.floats(min_value=-1e6, max_value=1e6).map(lambda x: round(x, 6)),
            st.integers(min_value=-(10**12), max_value=10**12).map(lambda k: k / 10.0),
            st.sampled_from(_AWKWARD),
        ),
        min_size=1,
        max_size=60,
    )
)
def test_csv_values_are_printed_as_savetxt_prints_them(tmp_path_factory, values):
    tmp = tmp_path_factory.mktemp("csv")
    table = np.array(values, dtype=np.float64).reshape(-1, 1)
    assert _write_csv(tmp, "x [m]", [table[:, 0]]) == _savetxt(table, "x [m]")


def test_csv_every_awkward_value_matches_python_percent_g(tmp_path):
    got = _write_csv(tmp_path, "v", [np.array(_AWKWARD)]).decode().splitlines()[1:]
    assert got == ["%.10g" % v for v in _AWKWARD]  # noqa: UP031 (savetxt formats with %)


def test_csv_columns_side_by_side_in_any_memory_layout(tmp_path):
    rng = np.random.default_rng(3)
    a = rng.standard_normal(50)
    b = np.asfortranarray(rng.standard_normal((50, 4)))
    c = rng.standard_normal((4, 50)).T  # a transposed view
    table = np.hstack([a.reshape(-1, 1), b, c])
    assert _write_csv(tmp_path, "h", [a, b, c]) == _savetxt(table, "h")
    assert _write_csv(tmp_path, "only", []) == b"only\n"


@pytest.mark.parametrize(
    ("columns", "fragment"),
    [
        ([np.zeros(3), np.zeros(4)], "columns[1]"),
        ([np.zeros(3, dtype=np.float32)], "float64"),
        ([np.zeros((2, 2, 2))], "shape"),
        (["text"], "columns[0]"),
    ],
)
def test_csv_refuses_bad_columns_naming_them(tmp_path, columns, fragment):
    with pytest.raises(ParameterError, match=fragment.replace("[", r"\[")):
        _core.write_csv(tmp_path / "t.csv", "h", columns)


@pytest.fixture(scope="module")
def short() -> SimulationResult:
    return blucy.simulate(case=2, duration=30.0)


def test_result_csv_is_the_savetxt_table(short, tmp_path):
    short.to_csv(tmp_path / "r.csv")
    geo = short.geodetic_columns()
    arrays = [a.reshape(len(short), -1) for a in [*short.columns.values(), *geo.values()]]
    head = (tmp_path / "r.csv").read_text().splitlines()[0]
    assert (tmp_path / "r.csv").read_bytes() == _savetxt(np.hstack(arrays), head)


@pytest.mark.parametrize("compressed", [False, True])
def test_result_npz_holds_what_numpy_savez_holds(short, tmp_path, compressed):
    short.to_npz(tmp_path / "fast.npz", compressed=compressed)
    save = np.savez_compressed if compressed else np.savez
    save(tmp_path / "numpy.npz", **short.columns)
    with zipfile.ZipFile(tmp_path / "fast.npz") as zf:
        kinds = {info.compress_type for info in zf.infolist()}
    assert kinds == {zipfile.ZIP_DEFLATED if compressed else zipfile.ZIP_STORED}
    with np.load(tmp_path / "fast.npz") as fast, np.load(tmp_path / "numpy.npz") as ref:
        for name in ref.files:
            assert fast[name].dtype == ref[name].dtype
            np.testing.assert_array_equal(fast[name], ref[name])
    back = SimulationResult.from_npz(tmp_path / "fast.npz")
    assert back.status == short.status
    assert back.metrics() == pytest.approx(short.metrics(), nan_ok=True)


@pytest.mark.parametrize("compressed", [False, True])
def test_npz_members_are_numpy_savez_members_byte_for_byte(tmp_path, compressed):
    # Large C-contiguous arrays are written from their own memory, the others by numpy's write_array: the
    # members (names, order, .npy headers and data, CRCs) are those numpy.savez writes, whatever the layout.
    from blucy.results import _NPY_DIRECT_BYTES, _savez

    rng = np.random.default_rng(11)
    big = rng.standard_normal((_NPY_DIRECT_BYTES // 8 + 5, 6))
    arrays = {
        "big": big,
        "big_1d": big[:, 0].copy(),
        "fortran": np.asfortranarray(big),
        "strided": big[::2],
        "small": big[:3],
        "ints": np.arange(_NPY_DIRECT_BYTES, dtype=np.int32).reshape(-1, 4),
        "empty": np.zeros((0, 6)),
        "text": np.array("a config, long enough " * 10000),
        "label": np.array("Case 1"),
    }
    save = np.savez_compressed if compressed else np.savez
    save(tmp_path / "numpy.npz", **arrays)
    _savez(tmp_path / "fast.npz", arrays, compressed)
    with zipfile.ZipFile(tmp_path / "fast.npz") as fast, zipfile.ZipFile(tmp_path / "numpy.npz") as ref:
        assert [i.filename for i in fast.infolist()] == [i.filename for i in ref.infolist()]
        for mine, theirs in zip(fast.infolist(), ref.infolist(), strict=True):
            assert (mine.CRC, mine.file_size) == (theirs.CRC, theirs.file_size), mine.filename
            assert fast.read(mine) == ref.read(theirs), mine.filename


def test_one_pass_png_is_the_savefig_png(short, tmp_path):
    # The same image as savefig's file: pixels, size, mode, resolution and text (the compression differs).
    from PIL import Image

    from blucy import plots

    for make in (plots.estimate, plots.rpm, plots.path):
        fig = make([short])
        fig.savefig(tmp_path / "savefig.png", dpi=120, pil_kwargs=dict(PNG_OPTIONS))
        fig = make([short])
        save_png(fig, tmp_path / "one.png", 120)
        with Image.open(tmp_path / "one.png") as one, Image.open(tmp_path / "savefig.png") as ref:
            assert (one.format, one.mode, one.size) == (ref.format, ref.mode, ref.size), make.__name__
            assert one.info == ref.info, make.__name__
            np.testing.assert_array_equal(np.asarray(one), np.asarray(ref), err_msg=make.__name__)


@pytest.mark.parametrize("shape", [(1, 1, 4), (7, 3, 4), (40, 129, 4)])
def test_encode_png_decodes_to_its_pixels(tmp_path, shape):
    from PIL import Image

    rng = np.random.default_rng(sum(shape))
    pixels = rng.integers(0, 256, size=shape, dtype=np.uint8)
    pixels[: shape[0] // 2] = 200  # flat rows beside noisy ones
    for array in (pixels, np.asfortranarray(pixels), pixels[:, ::-1]):
        (tmp_path / "p.png").write_bytes(_core.encode_png(array, 96.0, "blucy"))
        with Image.open(tmp_path / "p.png") as im:
            assert im.mode == "RGBA" and im.size == (shape[1], shape[0])
            assert im.info["Software"] == "blucy"
            # 96 dpi as whole pixels per metre, as Pillow writes and reads it back.
            assert im.info["dpi"] == pytest.approx((round(96 / 0.0254) * 0.0254,) * 2)
            np.testing.assert_array_equal(np.asarray(im), array)


@pytest.mark.parametrize(
    ("rgba", "dpi", "field"),
    [
        (np.zeros((4, 4, 3), np.uint8), 100.0, "rgba"),
        (np.zeros((4, 4), np.uint8), 100.0, "rgba"),
        (np.zeros((0, 4, 4), np.uint8), 100.0, "rgba"),
        (np.zeros((4, 4, 4), np.float64), 100.0, "rgba"),
        ([[[0, 0, 0, 0]]], 100.0, "rgba"),
        (np.zeros((4, 4, 4), np.uint8), 0.0, "dpi"),
        (np.zeros((4, 4, 4), np.uint8), float("nan"), "dpi"),
        (np.zeros((4, 4, 4), np.uint8), float("inf"), "dpi"),
    ],
)
def test_encode_png_names_the_bad_argument(rgba, dpi, field):
    with pytest.raises(ParameterError) as err:
        _core.encode_png(rgba, dpi, "blucy")
    assert err.value.field == field


def test_figures_from_workers_are_those_drawn_here(short, tmp_path):
    from blucy import plots

    makers = [plots.errors, plots.states, plots.weights]
    here = write_figures(
        [(tmp_path / f"a{i}.png", lambda m=m: m([short])) for i, m in enumerate(makers)], workers=0
    )
    done: list[Path] = []
    frozen = gc.get_freeze_count()
    there = write_figures(
        [(tmp_path / f"b{i}.png", lambda m=m: m([short])) for i, m in enumerate(makers)],
        workers=2,
        on_done=done.append,
    )
    assert sorted(done) == sorted(there)
    # The objects frozen for the workers' fork are unfrozen again in this process.
    assert gc.get_freeze_count() == frozen
    for a, b in zip(here, there, strict=True):
        assert a.read_bytes() == b.read_bytes()


def test_a_failing_figure_is_raised_after_the_others_are_written(short, tmp_path):
    from blucy import plots

    def broken() -> None:
        raise RuntimeError("no figure today")

    logs: list[str] = []
    jobs = [(tmp_path / "ok.png", lambda: plots.weights([short])), (tmp_path / "bad.png", broken)]
    for workers in (0, 2):
        with pytest.raises(RuntimeError, match="no figure today"):
            write_figures(jobs, workers=workers, while_rendering=lambda: logs.append("logs"))
        assert (tmp_path / "ok.png").stat().st_size > 0
        assert not (tmp_path / "bad.png").exists()
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert logs == ["logs", "logs"]


class _SlowFigure:
    """A figure whose file takes a minute to write (half of it is there at once)."""

    def savefig(self, path: Path, **_kw: object) -> None:
        Path(path).write_bytes(b"half a figure")
        time.sleep(60)


def _slow_figure() -> _SlowFigure:
    return _SlowFigure()


def test_an_abort_while_figures_render_stops_the_workers_and_leaves_no_half_file(tmp_path):
    import multiprocessing

    def interrupted() -> None:
        time.sleep(1.0)  # the workers are writing by now
        raise KeyboardInterrupt

    jobs = [(tmp_path / f"slow{i}.svg", _slow_figure) for i in range(3)]
    before = set(multiprocessing.active_children())  # another test's processes, if any
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        write_figures(jobs, workers=2, while_rendering=interrupted)
    assert time.perf_counter() - t0 < 30  # not the minute each figure would take
    assert set(multiprocessing.active_children()) <= before
    assert list(tmp_path.iterdir()) == []


def _figures_of(tmp_path: Path, stem: str) -> object:
    """``make_figures`` for a FigureProcess: three figures of the runs it is sent, into ``tmp_path``."""

    def make(runs: list[SimulationResult]) -> list[tuple[Path, object]]:
        from blucy import plots

        makers = [plots.errors, plots.states, plots.weights]
        return [(tmp_path / f"{stem}{i}.png", lambda m=m: m(runs)) for i, m in enumerate(makers)]

    return make


def _import_plots() -> None:
    import blucy.plots  # noqa: F401


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


needs_fork = pytest.mark.skipif(not can_fork(), reason="figure processes are forked on Linux with 2+ CPUs")


@needs_fork
def test_a_figure_process_draws_what_is_drawn_here_from_the_runs_it_is_sent(short, tmp_path):
    from blucy import plots

    makers = [plots.errors, plots.states, plots.weights]
    here = write_figures(
        [(tmp_path / f"a{i}.png", lambda m=m: m([short])) for i, m in enumerate(makers)], workers=0
    )
    frozen = gc.get_freeze_count()
    painter = FigureProcess(_figures_of(tmp_path, "b"), prepare=_import_plots)
    # Forked before the runs exist: it gets them (arrays, status, mission, ...) by `send`.
    assert gc.get_freeze_count() == frozen
    painter.send([short])
    done: list[Path] = []
    listed: list[list[Path]] = []
    there = painter.wait(on_done=done.append, on_targets=listed.append)
    assert listed == [there] and sorted(done) == sorted(there)
    for a, b in zip(here, there, strict=True):
        assert a.read_bytes() == b.read_bytes()


@needs_fork
def test_a_figure_process_raises_the_figures_and_its_own_errors(short, tmp_path):
    def broken_list(_runs: object) -> list[tuple[Path, object]]:
        raise RuntimeError("no list today")

    def broken_prepare() -> None:
        raise ImportError("no matplotlib today")

    for make, prepare, match in (
        (broken_list, None, "no list today"),
        (_figures_of(tmp_path, "c"), broken_prepare, "no matplotlib today"),
    ):
        painter = FigureProcess(make, prepare=prepare)
        painter.send([short])
        logs: list[str] = []
        with pytest.raises((RuntimeError, ImportError), match=match):
            painter.wait(while_rendering=lambda logs=logs: logs.append("logs"))
        assert logs == ["logs"]
    assert not list(tmp_path.iterdir())

    def one_broken(runs: list[SimulationResult]) -> list[tuple[Path, object]]:
        from blucy import plots

        def broken() -> None:
            raise RuntimeError("no figure today")

        return [(tmp_path / "ok.png", lambda: plots.weights(runs)), (tmp_path / "bad.png", broken)]

    painter = FigureProcess(one_broken)
    painter.send([short])
    with pytest.raises(RuntimeError, match="no figure today"):
        painter.wait()
    assert (tmp_path / "ok.png").stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.png"]


@needs_fork
def test_a_figure_process_cancelled_or_aborted_leaves_no_process_and_no_half_file(tmp_path):
    painter = FigureProcess(_figures_of(tmp_path, "d"), prepare=_import_plots)
    pid = painter._pid
    painter.cancel()
    assert pid is not None and _gone(pid)

    # Data that does not pickle is not sent: the caller aborts the process and draws the figures itself.
    painter = FigureProcess(_figures_of(tmp_path, "e"))
    pid = painter._pid
    assert not painter.send([lambda: None])
    painter.abort()
    assert pid is not None and _gone(pid)

    def slow(_runs: object) -> list[tuple[Path, object]]:
        return [(tmp_path / f"slow{i}.svg", _slow_figure) for i in range(3)]

    def interrupted() -> None:
        time.sleep(1.5)  # the workers are writing by now
        raise KeyboardInterrupt

    painter = FigureProcess(slow)
    pid = painter._pid
    painter.send([1, 2, 3])
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        painter.wait(while_rendering=interrupted)
    assert time.perf_counter() - t0 < 30  # not the minute each figure would take
    assert pid is not None and _gone(pid)
    assert painter._worker_pids and all(_gone(w) for w in painter._worker_pids)
    assert list(tmp_path.iterdir()) == []


def _standard_stems(runs: list[SimulationResult]) -> list[tuple[str, object]]:
    """``(stem, make)`` of two figures: a module-level function, so that it pickles by reference."""
    from blucy import plots

    return [("errors", lambda: plots.errors(runs)), ("weights", lambda: plots.weights(runs))]


@needs_fork
def test_an_early_figure_process_is_sent_its_figures_with_the_runs(short, tmp_path):
    import functools

    from blucy import figure_files
    from blucy.plot_sets import standard_figures

    here = write_figures(
        [(tmp_path / f"{stem}.png", make) for stem, make in _standard_stems([short])], workers=0
    )
    figure_files.fork_early(figure_files.import_figure_modules)
    painter = figure_files.take_early()
    assert painter is not None and figure_files.take_early() is None  # taken once
    early = tmp_path / "early"
    early.mkdir()
    # A figure list that does not pickle (a closure) is refused: nothing sent, the caller draws.
    assert not painter.send([short], lambda runs: [])
    painter.abort()

    figure_files.fork_early(figure_files.import_figure_modules)
    painter = figure_files.take_early()
    assert painter.send([short], figure_files.in_dir(early, _standard_stems))
    there = painter.wait()
    assert [p.name for p in there] == ["errors.png", "weights.png"]
    for a, b in zip(here, there, strict=True):
        assert a.read_bytes() == b.read_bytes()

    # simulate's own list pickles too (its mission as an argument).
    figure_files.fork_early(figure_files.import_figure_modules)
    painter = figure_files.take_early()
    assert painter.send(
        [short], figure_files.in_dir(tmp_path / "std", functools.partial(standard_figures, mis=short.mission))
    )
    painter.abort()


@needs_fork
def test_an_early_figure_process_nobody_takes_is_ended(tmp_path):
    from blucy import figure_files

    figure_files.fork_early(figure_files.import_figure_modules)
    pid = figure_files.early_pid()
    assert pid is not None
    figure_files.end_early()
    assert figure_files.early_pid() is None and _gone(pid)
    figure_files.end_early()  # nothing left to end


def test_importing_the_figure_modules_leaves_the_garbage_collector_as_it_was():
    from blucy.figure_files import import_figure_modules

    assert gc.isenabled()
    import_figure_modules()
    assert gc.isenabled()
    gc.disable()
    try:
        import_figure_modules()
        assert not gc.isenabled()
    finally:
        gc.enable()


_DRAW_IN_A_FRESH_PROCESS = """
import sys
from pathlib import Path

skip = sys.argv[2] == "skip"
if skip:
    from blucy.figure_files import import_figure_modules

    import_figure_modules()
import matplotlib.artist
import matplotlib.lines

import blucy
from blucy import plots
from blucy.figure_files import save_png

# The property tables are left out only while the figure modules are imported, and only then.
assert matplotlib.artist.kwdoc.__name__ == "kwdoc"
table = "agg_filter"  # a property every artist's table lists
assert (table in matplotlib.lines.Line2D.set.__doc__) is not skip


class Later(matplotlib.artist.Artist):
    pass


assert table in Later.set.__doc__
run = blucy.simulate(case=2, duration=20.0)
for name in ("errors", "states"):
    save_png(getattr(plots, name)([run]), Path(sys.argv[1]) / f"{name}.png")
"""


def test_the_figure_process_imports_draw_the_same_pngs(tmp_path):
    """The figure modules imported without the artists' property tables draw the same bytes."""
    import subprocess
    import sys

    out = {}
    for way in ("skip", "full"):
        out[way] = tmp_path / way
        out[way].mkdir()
        done = subprocess.run(
            [sys.executable, "-c", _DRAW_IN_A_FRESH_PROCESS, str(out[way]), way],
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 0, done.stderr
    for name in ("errors.png", "states.png"):
        assert (out["skip"] / name).read_bytes() == (out["full"] / name).read_bytes()
