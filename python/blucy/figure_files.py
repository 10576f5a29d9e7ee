"""Figures written as PNG files: each drawn once, and several at a time in worker processes.

``Figure.savefig`` with a layout engine draws a figure twice (a first pass with drawing switched off
to place the axes, then the real one); :func:`save_png` draws it once, laying it out in the same pass,
and writes the very same PNG bytes (checked by the tests) in about 80 % of the time.

:func:`write_figures` renders independent figures in forked worker processes (Linux; elsewhere, or on
one CPU, one after another in this process). Each worker draws from a copy of this process's state
taken when the pool starts, so every file is byte for byte what the serial path writes. The workers
ignore Ctrl-C: the calling process decides (see ``blucy.cli.runner.CtrlC``), and an abort there
terminates them.

:class:`FigureProcess` forks the process that draws before the runs it draws exist: ``blucy simulate``
spends about 0.3 s importing matplotlib and the figure modules, which that process does on the other CPU
while the runs go and their logs are written, instead of after them in the command's own process. The
runs reach it through a memory file (their arrays unpickled in place), and it renders them with a
:class:`FigureWriter` of its own. ``blucy simulate`` forks it as the command starts, before numpy and the
command line are imported (:func:`fork_early`, :func:`take_early`): the figures to draw are then sent with
the runs, pickled (:func:`in_dir`).
"""

from __future__ import annotations

import contextlib
import functools
import gc
import glob
import os
import pickle
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from blucy._io import atomic_path

if TYPE_CHECKING:
    from concurrent.futures import Future, ProcessPoolExecutor

    from matplotlib.figure import Figure

__all__ = [
    "PNG_OPTIONS",
    "FigureProcess",
    "FigureWriter",
    "can_fork",
    "early_pid",
    "end_early",
    "fork_early",
    "import_figure_modules",
    "in_dir",
    "save",
    "save_png",
    "take_early",
    "workers_for",
    "write_figures",
]

#: Options of the PNG encoder (``PIL``) where ``savefig`` writes the file (a figure :func:`save_png` does
#: not draw in one pass): zlib level 1 writes the same pixels as the default level 6 in about 60 % of the
#: time, the files about 8 % larger.
PNG_OPTIONS: dict[str, int] = {"compress_level": 1}

#: The figures a pool renders: ``(make figure, target, dpi)`` by index; set in the parent before the
#: workers are forked, so the workers find the factories (closures, which do not pickle) in their copy.
_JOBS: list[tuple[Callable[[], Any], Path, int]] = []


def _one_pass(fig: Figure) -> bool:
    """Whether ``fig`` can be written by :func:`save_png`'s single pass (Agg canvas, default save rc)."""
    import matplotlib as mpl
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    rc = mpl.rcParams
    return (
        isinstance(fig.canvas, FigureCanvasAgg)
        and rc["savefig.bbox"] is None
        and rc["savefig.facecolor"] == "auto"
        and rc["savefig.edgecolor"] == "auto"
        and not rc["savefig.transparent"]
    )


def save_png(fig: Figure, target: Path, dpi: int = 120) -> None:
    """Write ``fig`` to ``target`` as PNG at ``dpi``, drawn once: the image ``fig.savefig`` would write.

    The figure is laid out (its layout engine runs at the start of the draw) and rendered in one pass,
    then the canvas is encoded by the extension (:func:`blucy._core.encode_png`): the pixels, resolution
    and ``Software`` text of ``savefig``'s file, compressed faster (about 7 ms for a 1440 x 960 figure
    against Pillow's 35 ms at :data:`PNG_OPTIONS`' level, the files about a fifth larger). A figure that
    ``savefig`` would treat differently (not on an Agg canvas, or with non-default ``savefig.*``
    settings) is written by ``savefig`` itself.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    target : pathlib.Path
        The file (written as given, not atomically: see :func:`blucy.plots.save`).
    dpi : int, optional
        Resolution.
    """
    if not _one_pass(fig):
        fig.savefig(target, dpi=dpi, format="png", pil_kwargs=dict(PNG_OPTIONS))
        return
    import matplotlib as mpl
    import numpy as np

    from blucy import _core

    dpi_before = fig.dpi
    fig.dpi = dpi
    try:
        fig.canvas.draw()
        pixels = np.asarray(fig.canvas.buffer_rgba())
        target.write_bytes(
            _core.encode_png(pixels, dpi, f"Matplotlib version{mpl.__version__}, https://matplotlib.org/")
        )
    finally:
        fig.dpi = dpi_before


def save(fig: Figure, target: Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``target`` atomically, as PNG by :func:`save_png` or by its suffix's format.

    Legends left at ``loc="best"`` are placed first, once (:func:`blucy.plot_legend.place_legends`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    target : pathlib.Path
        The file.
    dpi : int, optional
        Resolution.

    Returns
    -------
    pathlib.Path
        ``target``.
    """
    from blucy.plot_legend import place_legends

    place_legends(fig)
    with atomic_path(target, suffix=target.suffix or ".png") as tmp:
        if target.suffix in ("", ".png"):
            save_png(fig, tmp, dpi)
        else:
            fig.savefig(tmp, dpi=dpi, format=target.suffix.lstrip("."))
    return target


def _render(make: Callable[[], Any], target: Path, dpi: int) -> Path:
    """Make one figure and :func:`save` it."""
    return save(make(), target, dpi)


def _call(work: Callable[[], None] | None) -> Exception | None:
    """Run ``work`` (if any); return its exception instead of raising it (raised after the figures)."""
    if work is None:
        return None
    try:
        work()
    except Exception as exc:
        return exc
    return None


def _render_job(index: int) -> Path:
    """Render job ``index`` of :data:`_JOBS` (in a worker)."""
    make, target, dpi = _JOBS[index]
    return _render(make, target, dpi)


#: File descriptors a worker closes as it starts: a :class:`FigureProcess`'s pipes, which its workers
#: inherit and must not hold open (the calling process reads its pipe to the end).
_CLOSE_IN_WORKERS: list[int] = []


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle, SIGTERM ends it, inherited pipes closed."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    for fd in _CLOSE_IN_WORKERS:
        with contextlib.suppress(OSError):
            os.close(fd)


def workers_for(jobs: int) -> int:
    """How many worker processes :func:`write_figures` uses for ``jobs`` figures on this machine.

    Parameters
    ----------
    jobs : int
        Number of figures.

    Returns
    -------
    int
        The CPUs this process may run on, at most ``jobs``; 0 (render in this process) where forking is
        not the safe default (not Linux) or with one CPU or one figure.
    """
    if not can_fork() or jobs < 2:
        return 0
    return min(len(os.sched_getaffinity(0)), jobs)


def can_fork() -> bool:
    """Whether figures are drawn by forked processes here: on Linux, with more than one CPU to run on."""
    return sys.platform.startswith("linux") and len(os.sched_getaffinity(0)) > 1


class FigureWriter:
    """Independent figures handed to worker processes at once, collected by :meth:`wait`.

    The workers are forked when the writer is made: make it before starting any thread (a progress
    display's refresh thread, a thread pool), as a fork copies the locks other threads hold. With no
    workers (see :func:`workers_for`) the figures are rendered here, by :meth:`wait`.

    Parameters
    ----------
    figures : sequence of (pathlib.Path, callable)
        Target files and the functions that make their figures (independent of each other).
    dpi : int, optional
        Resolution.
    workers : int, optional
        Worker processes; default :func:`workers_for`; 0 renders in this process, one after another.
    """

    def __init__(
        self,
        figures: Sequence[tuple[Path, Callable[[], Any]]],
        *,
        dpi: int = 120,
        workers: int | None = None,
    ) -> None:
        global _JOBS
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self._figures = list(figures)
        self._dpi = dpi
        n = workers_for(len(self._figures)) if workers is None else min(workers, len(self._figures))
        self._pool: ProcessPoolExecutor | None = None
        self._futures: list[Future[Path]] = []
        self._before = set(multiprocessing.active_children())
        if n <= 1:
            return
        _JOBS = [(make, target, dpi) for target, make in self._figures]
        try:
            self._pool = ProcessPoolExecutor(
                n, mp_context=multiprocessing.get_context("fork"), initializer=_ignore_sigint
            )
            # The first submission forks every worker; each finds the jobs in its copy of _JOBS. The
            # objects the workers inherit are frozen out of the garbage collector first (gc.freeze), so
            # that a worker's collections neither walk this process's whole heap nor, writing to every
            # object's header as they do, copy it page by page; this process unfreezes them at once.
            gc.freeze()
            try:
                self._futures = [self._pool.submit(_render_job, i) for i in range(len(self._figures))]
            finally:
                gc.unfreeze()
        except BaseException:
            self.abort()
            raise
        finally:
            _JOBS = []

    def wait(
        self,
        on_done: Callable[[Path], None] | None = None,
        while_rendering: Callable[[], None] | None = None,
        on_targets: Callable[[list[Path]], None] | None = None,
    ) -> list[Path]:
        """Wait for every figure (rendering them here if there are no workers).

        Parameters
        ----------
        on_done : callable, optional
            Called with each target as it is written (in the order they finish).
        while_rendering : callable, optional
            Work for this process to do while the workers render (e.g. writing the logs); any exception
            it raises is raised after the figures are finished.
        on_targets : callable, optional
            Called first, with the targets (as :meth:`FigureProcess.wait` calls it once it knows them).

        Returns
        -------
        list of pathlib.Path
            The files written, in the order of the figures.

        Raises
        ------
        Exception
            The first figure's error (after every other figure was finished), or that of
            ``while_rendering``. A ``KeyboardInterrupt`` (or any other ``BaseException``) stops the
            workers at once (:meth:`abort`).
        """
        done = on_done or (lambda _target: None)
        targets = [target for target, _ in self._figures]
        if on_targets is not None:
            on_targets(targets)
        if self._pool is None:
            first_error = _call(while_rendering)
            for target, make in self._figures:
                done(_render(make, target, self._dpi))
            if first_error is not None:
                raise first_error
            return targets
        try:
            for fut in self._futures:
                fut.add_done_callback(lambda f: None if f.cancelled() or f.exception() else done(f.result()))
            first_error = _call(while_rendering)
            for fut in self._futures:
                exc = fut.exception()
                if exc is not None and first_error is None:
                    first_error = exc
            self._pool.shutdown(wait=True)
        except BaseException:
            self.abort()
            raise
        if first_error is not None:
            raise first_error
        return targets

    def worker_pids(self) -> list[int]:
        """The process ids of the workers (none without them)."""
        if self._pool is None:
            return []
        import multiprocessing

        return [proc.pid for proc in set(multiprocessing.active_children()) - self._before if proc.pid]

    def abort(self) -> None:
        """Stop the workers now and remove the temporary files of the figures they were writing.

        A terminated worker cannot remove its own temporary file; finished figures stay. Calling it again,
        or without workers, does nothing.
        """
        if self._pool is None:
            return
        import multiprocessing

        pool, self._pool = self._pool, None
        workers = set(multiprocessing.active_children()) - self._before
        for proc in workers:
            proc.terminate()
        # The pool's manager thread notices the terminated workers and reaps them; waiting for it (rather
        # than racing it: a worker it has just reaped still looks alive here for a moment) leaves no child
        # of ours behind.
        pool.shutdown(wait=True, cancel_futures=True)
        for proc in workers:
            proc.join(timeout=5)
        for target, _ in self._figures:
            for tmp in target.parent.glob(glob.escape(f".{target.name}.") + "*"):
                tmp.unlink(missing_ok=True)


def write_figures(
    figures: Sequence[tuple[Path, Callable[[], Any]]],
    *,
    dpi: int = 120,
    workers: int | None = None,
    on_done: Callable[[Path], None] | None = None,
    while_rendering: Callable[[], None] | None = None,
) -> list[Path]:
    """Make and write each ``(target, make figure)`` of ``figures``, in parallel where it pays.

    :class:`FigureWriter` made and waited for at once (see there).

    Parameters
    ----------
    figures : sequence of (pathlib.Path, callable)
        Target files and the functions that make their figures (independent of each other).
    dpi : int, optional
        Resolution.
    workers : int, optional
        Worker processes; default :func:`workers_for`; 0 renders here, one figure after another.
    on_done : callable, optional
        Called with each target as it is written (in the order they finish).
    while_rendering : callable, optional
        Work for this process to do while the workers render; its exception is raised after them.

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of ``figures``.
    """
    return FigureWriter(figures, dpi=dpi, workers=workers).wait(
        on_done=on_done, while_rendering=while_rendering
    )


class _Aborted(BaseException):
    """Raised in a :class:`FigureProcess`'s process by the SIGTERM its caller sends to abort it."""


def _raise_aborted(signum: int, frame: Any) -> None:
    raise _Aborted


def _send(fd: int, message: object) -> None:
    """Write ``message`` (pickled, length first) to the pipe ``fd``."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(len(data).to_bytes(8, "little") + data)
    while view:
        view = view[os.write(fd, view) :]


def _read_exactly(fd: int, n: int) -> bytes | None:
    """``n`` bytes from ``fd``; ``None`` at the end of the pipe (or a non-blocking pipe found empty)."""
    chunks, left = [], n
    while left:
        try:
            chunk = os.read(fd, left)
        except BlockingIOError:
            return None
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _recv(fd: int) -> Any:
    """The next message :func:`_send` wrote to ``fd``; ``None`` at the end of the pipe."""
    size = _read_exactly(fd, 8)
    if size is None:
        return None
    data = _read_exactly(fd, int.from_bytes(size, "little"))
    return None if data is None else pickle.loads(data)


def _picklable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling, else a ``RuntimeError`` naming it."""
    try:
        pickle.loads(pickle.dumps(exc, protocol=pickle.HIGHEST_PROTOCOL))
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


#: Alignment of each array written into a :class:`FigureProcess`'s shared file (a cache line).
_ALIGN = 64


class FigureProcess:
    """Figures drawn by a process forked before the data they show exist, so that its imports overlap.

    The process is forked when this object is made (before any thread is started: see
    :class:`FigureWriter`); it runs ``prepare`` (e.g. imports matplotlib and the figure modules) while
    the caller computes, then waits for :meth:`send`'s data, makes ``make_figures(data)`` (a list of
    ``(target, make figure)``) and renders them with a :class:`FigureWriter` of its own, whose workers
    it forks then. The data cross over in a memory file: its arrays are pickled out of band (protocol
    5) and written there once, and the process maps the file and unpickles them in place (no copy), so
    the figures are drawn from the very same values. :meth:`wait` and :meth:`abort` behave as
    :class:`FigureWriter`'s; figure errors come back pickled.

    Parameters
    ----------
    make_figures : callable or None
        ``make_figures(data)`` gives the ``(target, make figure)`` pairs to write (in that process);
        ``None``: :meth:`send` gives it (pickled with the data), for a process forked before it is known.
    prepare : callable, optional
        Run in the process as soon as it starts (its error is raised by :meth:`wait`).
    dpi : int, optional
        Resolution.
    """

    def __init__(
        self,
        make_figures: Callable[[Any], Sequence[tuple[Path, Callable[[], Any]]]] | None,
        *,
        prepare: Callable[[], None] | None = None,
        dpi: int = 120,
    ) -> None:
        self._targets: list[Path] = []
        self._worker_pids: list[int] = []
        self._needs_figures = make_figures is None
        self._memfd = os.memfd_create("blucy-figures", os.MFD_CLOEXEC)
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        # The inherited objects are frozen out of the garbage collector for the fork, as for the workers'
        # (see FigureWriter); the process keeps them frozen, this one unfreezes them at once.
        gc.freeze()
        try:
            self._pid: int | None = os.fork()
        except BaseException:
            gc.unfreeze()
            for fd in (self._memfd, to_child_r, self._to_child, self._from_child, from_child_w):
                os.close(fd)
            raise
        if self._pid == 0:  # pragma: no cover - the forked process (its work is checked by its output)
            os.close(self._to_child)
            os.close(self._from_child)
            self._child(to_child_r, from_child_w, make_figures, prepare, dpi)
        gc.unfreeze()
        os.close(to_child_r)
        os.close(from_child_w)
        self._sent = False

    # ------------------------------------------------------------------ the forked process
    def _child(
        self,
        inbox: int,
        outbox: int,
        make_figures: Callable[[Any], Sequence[tuple[Path, Callable[[], Any]]]] | None,
        prepare: Callable[[], None] | None,
        dpi: int,
    ) -> None:  # pragma: no cover - runs in the forked process
        """The forked process: prepare, receive, render, report; it never returns (``os._exit``)."""
        code = 1
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, _raise_aborted)
            _CLOSE_IN_WORKERS[:] = [inbox, outbox, self._memfd]
            try:
                if prepare is not None:
                    prepare()
                message = _recv(inbox)
                if message is None:  # cancelled: nothing to draw
                    code = 0
                    return
                data = self._load(message)
                if make_figures is None:
                    make_figures, data = data
                figures = list(make_figures(data))
                _send(outbox, ("targets", [target for target, _ in figures]))
                writer = FigureWriter(figures, dpi=dpi)
                _send(outbox, ("pids", writer.worker_pids()))
                writer.wait(on_done=lambda target: _send(outbox, ("done", target)))
                _send(outbox, ("end", None))
                code = 0
            except _Aborted:
                pass
            except BaseException as exc:
                _send(outbox, ("end", _picklable(exc)))
                code = 0
        except BaseException:
            pass
        finally:
            os._exit(code)

    def _load(self, message: tuple[int, list[tuple[int, int]], int]) -> Any:
        """The data :meth:`send` wrote into the memory file, its arrays mapped in place (copy on write)."""
        import mmap

        header, layout, size = message
        view = memoryview(mmap.mmap(self._memfd, size, flags=mmap.MAP_PRIVATE))
        return pickle.loads(view[:header], buffers=[view[at : at + n] for at, n in layout])

    # ------------------------------------------------------------------ the calling process
    def send(
        self,
        data: object,
        make_figures: Callable[[Any], Sequence[tuple[Path, Callable[[], Any]]]] | None = None,
    ) -> bool:
        """Hand ``data`` (its numpy arrays are not copied into the pickle) to the process.

        A process made without ``make_figures`` is given it here, pickled with the data (by reference: a
        module-level function, or a :func:`functools.partial` of one, such as :func:`in_dir`'s).

        Returns ``False`` (and sends nothing) if ``data`` (or ``make_figures``) cannot be pickled: the
        caller then ends the process (:meth:`abort`) and draws the figures itself.
        """
        try:
            buffers: list[pickle.PickleBuffer] = []
            if self._needs_figures:
                if make_figures is None:
                    return False
                data = (make_figures, data)
            try:
                header = pickle.dumps(data, protocol=5, buffer_callback=buffers.append)
            except (pickle.PicklingError, TypeError, AttributeError):
                return False
            pieces = [memoryview(header)] + [b.raw() for b in buffers]
            layout, at = [], 0
            for piece in pieces:
                layout.append((at, piece.nbytes))
                done = 0
                while done < piece.nbytes:
                    done += os.pwrite(self._memfd, piece[done:], at + done)
                at += -(-piece.nbytes // _ALIGN) * _ALIGN
            os.ftruncate(self._memfd, at)
            # The process may have ended already (its error, if any, is raised by wait).
            with contextlib.suppress(BrokenPipeError):
                _send(self._to_child, (len(header), layout[1:], at))
        finally:
            self._close_inputs()
        return True

    def _close_inputs(self) -> None:
        """Close this process's ends of the memory file and of the pipe to the process (once)."""
        if not self._sent:
            self._sent = True
            os.close(self._memfd)
            os.close(self._to_child)

    def cancel(self) -> None:
        """Nothing to draw: end the process (it has started no worker yet)."""
        if self._pid is None:
            return
        self._close_inputs()
        self._reap()

    def _reap(self) -> int:
        """Wait for the process to end; its exit status."""
        if self._pid is None:
            return 0
        status = os.waitpid(self._pid, 0)[1]
        self._pid = None
        os.close(self._from_child)
        return os.waitstatus_to_exitcode(status)

    def wait(
        self,
        on_done: Callable[[Path], None] | None = None,
        while_rendering: Callable[[], None] | None = None,
        on_targets: Callable[[list[Path]], None] | None = None,
    ) -> list[Path]:
        """Wait for every figure (after :meth:`send`), as :meth:`FigureWriter.wait` does.

        ``on_targets`` is called with the targets once the process has made its list (``on_done``'s
        calls for figures finished while ``while_rendering`` ran come when it returns).
        """
        done = on_done or (lambda _target: None)
        try:
            first_error = _call(while_rendering)
            error: BaseException | None = None
            while True:
                message = _recv(self._from_child)
                if message is None:
                    status = self._reap()
                    error = RuntimeError(f"the figure process ended unexpectedly (exit status {status})")
                    break
                kind, value = message
                if kind == "targets":
                    self._targets = list(value)
                    if on_targets is not None:
                        on_targets(self._targets)
                elif kind == "pids":
                    self._worker_pids = list(value)
                elif kind == "done":
                    done(value)
                else:
                    error = value
                    self._reap()
                    break
        except BaseException:
            self.abort()
            raise
        if first_error is not None:
            raise first_error
        if error is not None:
            raise error
        return self._targets

    def abort(self) -> None:
        """Stop the process and its workers now; remove the temporary files of the figures being written.

        The process is asked to stop (SIGTERM: it stops its workers, as :meth:`FigureWriter.abort` does)
        and killed with them if it has not within a few seconds. Finished figures stay; calling it again
        does nothing.
        """
        pid = self._pid
        if pid is None:
            return
        self._close_inputs()
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
        deadline = time.monotonic() + 10.0
        while os.waitpid(pid, os.WNOHANG) == (0, 0):
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                self._drain()
                for worker in self._worker_pids:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(worker, signal.SIGKILL)
                break
            time.sleep(0.005)
        self._pid = None
        self._drain()
        os.close(self._from_child)
        for target in self._targets:
            for tmp in target.parent.glob(glob.escape(f".{target.name}.") + "*"):
                tmp.unlink(missing_ok=True)

    def _drain(self) -> None:
        """Read what the process wrote and this process has not read (its targets, its workers)."""
        os.set_blocking(self._from_child, False)
        while (message := _recv(self._from_child)) is not None:
            kind, value = message
            if kind == "targets":
                self._targets = list(value)
            elif kind == "pids":
                self._worker_pids = list(value)


def _in_dir(
    out_dir: Path, figures: Callable[[Any], Sequence[tuple[str, Callable[[], Any]]]], data: Any
) -> list[tuple[Path, Callable[[], Any]]]:
    return [(out_dir / f"{name}.png", make) for name, make in figures(data)]


def in_dir(
    out_dir: Path, figures: Callable[[Any], Sequence[tuple[str, Callable[[], Any]]]]
) -> Callable[[Any], list[tuple[Path, Callable[[], Any]]]]:
    """``make_figures`` for a :class:`FigureProcess`: ``figures(data)``'s ``(stem, make)`` as PNGs there.

    Each stem is a PNG file in ``out_dir``. It pickles when ``figures`` does (a module-level function
    or a :func:`functools.partial` of one).
    """
    return functools.partial(_in_dir, out_dir, figures)


def import_figure_modules() -> None:
    """Import matplotlib, the figure modules and those the runs unpickle into (in a figure process).

    The garbage collector is off meanwhile: imports allocate many objects and free few, and its
    collections (a few percent of matplotlib's import) find nothing to free. The artist classes
    matplotlib defines meanwhile get ``set`` methods without their docstring's table of properties
    (:func:`_artist_property_tables_skipped`): a process that only draws never reads them.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        with _artist_property_tables_skipped():
            import blucy.plot_legend
            import blucy.plot_sets
            import blucy.plots
            import blucy.plots_tether
            import blucy.results  # noqa: F401
    finally:
        if enabled:
            gc.enable()


def _no_property_table(artist: object) -> str:
    """What ``matplotlib.artist.kwdoc`` gives while :func:`_artist_property_tables_skipped` holds."""
    return ""


@contextlib.contextmanager
def _artist_property_tables_skipped() -> Iterator[None]:
    """Within: matplotlib's ``kwdoc`` (the table of an artist's properties) gives an empty text.

    matplotlib writes that table into the docstring of every artist class's ``set`` method as the
    class is defined, and into a few docstrings more (``Line2D``'s, ``Patch``'s keyword arguments):
    introspection of each class's setters and their docstrings, about a sixth of the figure modules'
    import (``cProfile``: 0.49 of 1.68 s), on the figure process's critical path. Nothing is drawn
    differently: the tables are documentation only. ``kwdoc`` is restored on the way out, so a class
    defined later gets its table again; without ``matplotlib.artist.kwdoc`` nothing is changed.
    """
    try:
        import matplotlib.artist as artist
    except ImportError:
        yield
        return
    kwdoc = getattr(artist, "kwdoc", None)
    if not callable(kwdoc):
        yield
        return
    artist.kwdoc = _no_property_table
    try:
        yield
    finally:
        artist.kwdoc = kwdoc


#: The figure process forked as the command started (:func:`fork_early`), until it is taken.
_EARLY: FigureProcess | None = None


def fork_early(prepare: Callable[[], None]) -> None:
    """Fork a :class:`FigureProcess` now (where figures are drawn by forked processes), to be taken later.

    ``blucy simulate`` calls it as it starts, before numpy is imported: the process imports matplotlib
    and the figure modules (``prepare``) on the other CPU from the first moment instead of after the
    command line's own imports and arguments; :func:`take_early` hands it to the command, and
    :func:`end_early` ends it if the command never takes it (an error, ``--help``).
    """
    global _EARLY
    if _EARLY is None and can_fork():
        _EARLY = FigureProcess(None, prepare=functools.partial(_prepare_early, prepare))


def _prepare_early(prepare: Callable[[], None]) -> None:
    """``prepare`` in a process forked while a package was being imported (``blucy``'s ``__init__``).

    That import never finishes there (the process ends in :class:`FigureProcess`), so the package stays
    marked as initializing, and any other thread's import through it (the figure pool's feeder thread
    pickling a job names ``blucy.figure_files``) would wait forever for the lock this thread holds. The
    process uses only the package's submodules: it marks the packages initialized first.
    """
    for module in list(sys.modules.values()):
        spec = getattr(module, "__spec__", None)
        if spec is not None and getattr(spec, "_initializing", False):
            spec._initializing = False
    prepare()


def take_early() -> FigureProcess | None:
    """The process :func:`fork_early` forked (once; ``None`` without one): the caller sends and waits."""
    global _EARLY
    early, _EARLY = _EARLY, None
    return early


def end_early() -> None:
    """End the process :func:`fork_early` forked if nobody took it (nothing is drawn)."""
    early = take_early()
    if early is not None:
        early.abort()


def early_pid() -> int | None:
    """The process id of the early process not taken yet (for a signal handler that must exit at once)."""
    return None if _EARLY is None else _EARLY._pid
