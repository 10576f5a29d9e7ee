"""Figures written as PNG files: each drawn once, and several at a time in worker processes.

``Figure.savefig`` with a layout engine draws a figure twice (a first pass with drawing switched off
to place the axes, then the real one); :func:`save_png` draws it once, laying it out in the same pass,
and writes the very same PNG bytes (checked by the tests) in about 80 % of the time.

:func:`write_figures` renders independent figures in forked worker processes (Linux; elsewhere, or on
one CPU, one after another in this process). Each worker draws from a copy of this process's state
taken when the pool starts, so every file is byte for byte what the serial path writes. The workers
ignore Ctrl-C: the calling process decides (see ``blucy.cli.runner.CtrlC``), and an abort there
terminates them.
"""

from __future__ import annotations

import gc
import glob
import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

from blucy._io import atomic_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["PNG_OPTIONS", "FigureWriter", "save", "save_png", "workers_for", "write_figures"]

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


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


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
    if not sys.platform.startswith("linux") or jobs < 2:
        return 0
    cpus = len(os.sched_getaffinity(0))
    return min(cpus, jobs) if cpus > 1 else 0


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
    ) -> list[Path]:
        """Wait for every figure (rendering them here if there are no workers).

        Parameters
        ----------
        on_done : callable, optional
            Called with each target as it is written (in the order they finish).
        while_rendering : callable, optional
            Work for this process to do while the workers render (e.g. writing the logs); any exception
            it raises is raised after the figures are finished.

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

    def abort(self) -> None:
        """Stop the workers now and remove the temporary files of the figures they were writing.

        A terminated worker cannot remove its own temporary file; finished figures stay. Calling it again,
        or without workers, does nothing.
        """
        if self._pool is None:
            return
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
