"""The run/write/report tail shared by ``blucy simulate`` and ``blucy compare``.

Runs the jobs with progress bars, writes logs, metrics and figures, prints the table (or JSON) and turns
the endings into the exit status. A first Ctrl-C stops the run going on at its next check and still
writes what was computed; a second one aborts at once.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from blucy import _core, _json, _startup
from blucy._io import atomic_write_text
from blucy.cli.common import (
    EXIT_DIVERGED,
    EXIT_FAILSAFE,
    EXIT_INTERRUPTED,
    EXIT_TIME_LIMIT,
    CaseChoice,
    GuidanceChoice,
    GuidanceLawChoice,
    err,
    fmt,
    one_line,
    out,
)
from blucy.cli.outdir import LOCK, MANIFEST, output_dir
from blucy.config import (
    case_config,
    load_config,
    parse_current,
    parse_thruster_failure,
    parse_waves,
    with_case_scenario,
)
from blucy.mission import Mission
from blucy.results import SimulationResult
from blucy.schema import METRICS
from blucy.simulation import run

__all__ = ["CtrlC", "Figures", "base_configs", "overrides", "run_and_write"]

#: Figures to write: ``(file stem, make figure)``.
Figures = list[tuple[str, Callable[[], Any]]]


class CtrlC:
    """Deferred Ctrl-C while runs are going.

    The first Ctrl-C asks the running simulation to stop at its next check (every few thousand steps),
    so that what was computed is still written; a second one aborts at once (``KeyboardInterrupt``).
    Outside the main thread (no signal handlers there) Ctrl-C behaves as usual.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def __enter__(self) -> CtrlC:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.getsignal(signal.SIGINT)
            signal.signal(signal.SIGINT, self._handler)
            self._installed = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous if self._previous is not None else signal.SIG_DFL)
            self._installed = False

    def _handler(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True


def overrides(
    guidance: GuidanceLawChoice | None,
    guidance_mode: GuidanceChoice | None,
    dt: float | None,
    duration: float | None,
    seed: int | None,
    fail_thruster: Sequence[str] | None,
    decimation: int | None = None,
    current: str | None = None,
    waves: str | None = None,
    tether: bool = False,
) -> dict[str, Any]:
    """The options ``simulate`` and ``compare`` share, as keyword arguments of ``apply_overrides``.

    A bad ``--fail-thruster``, ``--current`` or ``--waves`` is refused here, before anything is run or
    written.
    """
    return {
        "guidance": guidance.value if guidance else None,
        "guidance_mode": guidance_mode.value if guidance_mode else None,
        "dt": dt,
        "duration": duration,
        "seed": seed,
        "decimation": decimation,
        "thruster_failures": [parse_thruster_failure(f) for f in fail_thruster] if fail_thruster else None,
        "current": parse_current(current) if current is not None else None,
        "waves": parse_waves(waves) if waves is not None else None,
        "tether": True if tether else None,
    }


def base_configs(config: Path | None, case: CaseChoice | None) -> list[tuple[str, Any]]:
    """``(label, configuration)`` of each run ``--config`` and ``--case`` ask for."""
    if config is None:
        cases = [1, 2] if case in (None, CaseChoice.both) else [int(case.value)]
        return [(f"Case {c}", case_config(c)) for c in cases]
    base = load_config(config)
    if case is None:
        return [(config.stem, base)]
    cases = [1, 2] if case == CaseChoice.both else [int(case.value)]
    return [(f"Case {c}", with_case_scenario(base, c)) for c in cases]


def _progress(quiet: bool, width: int) -> Progress:
    """A progress display on stderr: description (``width`` characters), bar, percent, elapsed time."""
    return Progress(
        TextColumn(f"{{task.description:<{width}}}"),
        BarColumn(),
        TaskProgressColumn(),
        TimeElapsedColumn(),
        console=err,
        disable=quiet,
        transient=False,
    )


def _run_all(
    jobs: Sequence[tuple[str, Any]],
    mission: Mission,
    vehicle: _core.Vehicle,
    quiet: bool,
    ctrl_c: CtrlC | None = None,
    on_result: Callable[[SimulationResult], Any] | None = None,
) -> list[SimulationResult]:
    """Run each ``(label, config)`` with a progress bar per run; ``on_result`` is given each run as it ends.

    After a Ctrl-C, the run going on stops (status ``interrupted``, its log so far kept) and the
    remaining ones are not started.
    """
    results = []
    with _progress(quiet, 10) as bar:
        for label, cfg in jobs:
            if ctrl_c is not None and ctrl_c.requested:
                break
            task = bar.add_task(label, total=1.0)

            def progress(frac: float, task: Any = task) -> bool:
                bar.update(task, completed=min(max(frac, 0.0), 1.0))
                return ctrl_c is None or not ctrl_c.requested

            results.append(run(mission, vehicle, cfg, progress=progress, label=label))
            bar.update(task, completed=1.0)
            if on_result is not None:
                on_result(results[-1])
    return results


def _metrics_tables(results: Sequence[SimulationResult], title: str, width: int) -> list[Table]:
    """The metrics of ``results`` as tables that fit ``width`` columns, nothing cut.

    One table when it fits; otherwise the runs are split over several tables of as many runs as fit, each
    repeating the metric and unit columns (the names are never shortened).
    """
    names: list[str] = []
    for res in results:
        names += [k for k in res.metrics() if k not in names]
    units = {name: METRICS[name].unit if name in METRICS else "" for name in names}
    columns = [
        (
            escape(res.label),
            [res.status.kind, *(fmt(res.metrics().get(name, math.nan)) for name in names)],
        )
        for res in results
    ]

    def cell_width(texts: Sequence[str]) -> int:
        # Rich's default padding is one space on each side, plus one border character per column.
        return max((len(t) for t in texts), default=0) + 3

    fixed = cell_width(["metric", "status", *names]) + cell_width(["unit", *units.values()]) + 1
    per_table: list[list[tuple[str, list[str]]]] = [[]]
    used = fixed
    for column in columns:
        need = cell_width([column[0], *column[1]])
        if per_table[-1] and used + need > width:
            per_table.append([])
            used = fixed
        per_table[-1].append(column)
        used += need
    tables = []
    for k, part in enumerate(per_table):
        part_title = title if len(per_table) == 1 else f"{title} ({k + 1}/{len(per_table)})"
        table = Table(title=part_title, show_lines=False)
        table.add_column("metric", style="bold", no_wrap=True)
        table.add_column("unit", no_wrap=True)
        for label, _ in part:
            table.add_column(label, justify="right", no_wrap=True)
        for i, name in enumerate(["status", *names]):
            table.add_row(name, "" if i == 0 else units[name], *[cells[i] for _, cells in part])
        tables.append(table)
    return tables


class _Rendered:
    """A renderable laid out by ``console`` when made, printed later as those lines (rich segments).

    Printed with ``console.print`` it writes what printing the renderable itself then would (the same
    console and options), without laying it out again.
    """

    def __init__(self, console: Any, renderable: Any) -> None:
        self._segments = list(console.render(renderable, console.options))

    def __rich_console__(self, console: Any, options: Any) -> Any:
        yield from self._segments


def _slug(label: str) -> str:
    """A file-name stem from a label: never empty (config `!!!.toml` gives `run`), so never hidden."""
    return "".join(c if c.isalnum() else "_" for c in label.lower()).strip("_") or "run"


class _Once:
    """The value of ``make()``, made by the first thread that asks for it; the others wait for it."""

    def __init__(self, make: Callable[[], Any]) -> None:
        self._make = make
        self._lock = threading.Lock()
        self._made = False
        self._value: Any = None

    def get(self) -> Any:
        """The value (an error of ``make`` is raised to each thread that asks)."""
        with self._lock:
            if not self._made:
                self._value = self._make()
                self._made = True
        return self._value


class _EarlyLogs:
    """The logs of runs written into ``out_dir`` in threads, each run's started as it is given (:meth:`add`).

    Each run's CSV log and, with ``npz``, its ``.npz`` archive: the CSV formatting runs in Rust without the
    GIL, and the archive's writes release it too, so they go on beside the next run. :meth:`job` gives the
    write of one file (for the progress display and its error); :meth:`join` waits for every file and ends
    the threads (figure workers are forked only after it), :meth:`abort` (after a failure or a second
    Ctrl-C) finishes the files being written and begins no other; the first failure is kept for
    :meth:`raise_error`.
    """

    def __init__(self, out_dir: Path, npz: bool, workers: int) -> None:
        self._out_dir = out_dir
        self._npz = npz
        self._pool = ThreadPoolExecutor(max_workers=max(1, workers))
        self._jobs: list[dict[str, Future[None]]] = []
        self._error: BaseException | None = None

    def add(self, res: SimulationResult) -> None:
        """Start writing the logs of ``res``, the next run (its index is the number of runs given before).

        Its latitude and longitude columns (:meth:`SimulationResult.geodetic_columns`) are computed once,
        by whichever of its files needs them first, for both.
        """
        slug = _slug(res.label)
        geo = _Once(res.geodetic_columns)

        def csv(target: Path) -> None:
            res._write_csv(target, geo.get())

        def npz(target: Path) -> None:
            res._write_npz(target, geo.get())

        writes = [(f"{slug}.csv", csv)]
        if self._npz:
            writes.append((f"{slug}.npz", npz))
        self._jobs.append({name: self._pool.submit(write, self._out_dir / name) for name, write in writes})

    def job(self, index: int, name: str) -> Future[None] | None:
        """The write of file ``name`` of run ``index`` (in the order given); ``None``: not written here."""
        return self._jobs[index].get(name) if index < len(self._jobs) else None

    def join(self) -> None:
        """Wait for every file and end the threads."""
        try:
            for jobs in self._jobs:
                for job in jobs.values():
                    self._keep(job)
        finally:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """Wait for the files begun, cancel the others, and end the threads."""
        try:
            self._pool.shutdown(wait=True, cancel_futures=True)
        finally:
            for jobs in self._jobs:
                for job in jobs.values():
                    if not job.cancelled():
                        self._keep(job)

    def _keep(self, job: Future[None]) -> None:
        exc = job.exception()
        if exc is not None and self._error is None:
            self._error = exc

    def raise_error(self) -> None:
        """Raise the first error of the files written here, if one failed."""
        if self._error is not None:
            raise self._error


def _write_outputs(
    out_dir: Path,
    results: Sequence[SimulationResult],
    mission: Mission,
    vehicle: _core.Vehicle,
    plots: Sequence[tuple[str, Callable[[], Any]]],
    quiet: bool = True,
    early: _EarlyLogs | None = None,
    writer: Any = None,
    meanwhile: Callable[[], Any] | None = None,
) -> list[Path]:
    """Write the logs, configurations, metrics, maps and figures of ``results`` into ``out_dir``.

    The figures are rendered by worker processes (:func:`blucy.figure_files.write_figures`), or by
    ``writer`` (a :class:`blucy.figure_files.FigureProcess` given the results), while this process
    writes the logs (the CSV formatting runs without the GIL); the logs that ``early`` writes (or wrote) are
    not written again. ``meanwhile()`` is called in this thread while the files are being written.
    """
    logs: list[Path] = []
    # The figure workers are forked first, before the progress display starts its refresh thread (their
    # module, with multiprocessing's, is imported only when there are figures to draw). A figure process
    # given (``writer``) was forked before the runs; it lists its figures itself.
    if writer is None and plots:
        from blucy.figure_files import FigureWriter

        writer = FigureWriter([(out_dir / f"{name}.png", make) for name, make in plots])
    try:
        figures = _write_with_progress(
            out_dir, results, mission, vehicle, writer, logs, quiet, len(plots), early, meanwhile
        )
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    return [*logs, *figures]


def _write_with_progress(
    out_dir: Path,
    results: Sequence[SimulationResult],
    mission: Mission,
    vehicle: _core.Vehicle,
    writer: Any,
    logs: list[Path],
    quiet: bool,
    n_figures: int,
    early: _EarlyLogs | None = None,
    meanwhile: Callable[[], Any] | None = None,
) -> list[Path]:
    """The logs (appended to ``logs``) and ``writer``'s figures, with one progress display; the figures.

    The logs ``early`` writes are its own (begun before; waited for here, their errors raised with the
    others'). ``meanwhile()`` is called once every file is begun, before they are waited for.
    """
    # One progress step per log, per figure and for the maps: long missions take seconds in each.
    with _progress(quiet, 24) as bar:
        task = bar.add_task("writing", total=3 * len(results) + 2 + n_figures)

        def step(what: str) -> None:
            bar.update(task, description=what)

        def small_files() -> list[Path]:
            # The configurations, vehicle, mission, metrics and maps: small, but many, so
            # written in a thread of their own while the logs are formatted (shapely imported there too).
            from blucy import export

            files = []
            for res in results:
                slug = _slug(res.label)
                atomic_write_text(out_dir / f"{slug}_config.toml", res.config_toml)
                files.append(out_dir / f"{slug}_config.toml")
            atomic_write_text(out_dir / "vehicle.toml", vehicle.to_toml())
            mission.save(out_dir / "mission.toml")
            atomic_write_text(out_dir / "metrics.json", _summary_json(results) + "\n")
            files += [out_dir / "vehicle.toml", out_dir / "mission.toml", out_dir / "metrics.json"]
            return files + export.write_map_files(out_dir, mission, results)

        def write_logs() -> None:
            # The CSV and .npz files side by side in threads (the CSV formatting runs without the GIL), the
            # small files in one more. The first error is raised once every file started is finished;
            # after a Ctrl-C too, the files being written are finished (each takes a fraction of a
            # second), the others not begun.
            step("writing the logs")
            pool = ThreadPoolExecutor(max_workers=min(4, 2 * len(results)) + 1)
            try:
                jobs = []
                small = pool.submit(small_files)
                small.add_done_callback(lambda _job: bar.advance(task, len(results) + 2))
                for i, res in enumerate(results):
                    slug = _slug(res.label)
                    for name, write in ((f"{slug}.csv", res.to_csv), (f"{slug}.npz", res.to_npz)):
                        job = early.job(i, name) if early is not None else None
                        if job is None:
                            job = pool.submit(write, out_dir / name)
                        jobs.append(job)
                        job.add_done_callback(lambda _job: bar.advance(task))
                if meanwhile is not None:
                    meanwhile()
                # Every file finished before the first error is raised (not the others cancelled).
                errors = [job.exception() for job in [*jobs, small]]
                for exc in errors:
                    if exc is not None:
                        raise exc
                if early is not None:
                    early.raise_error()
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
                if early is not None:
                    early.join()
            configs, rest = small.result()[: len(results)], small.result()[len(results) :]
            for res, config in zip(results, configs, strict=True):
                slug = _slug(res.label)
                logs.extend([out_dir / f"{slug}.csv", out_dir / f"{slug}.npz", config])
            logs.extend(rest)

        def count(targets: list[Path]) -> None:
            bar.update(task, total=3 * len(results) + 2 + len(targets))

        if writer is not None:
            figures = writer.wait(
                on_done=lambda _target: bar.advance(task), while_rendering=write_logs, on_targets=count
            )
        else:
            write_logs()
            figures = []
        step("written")
    return figures


def _summary_json(results: Sequence[SimulationResult]) -> str:
    return _json.dumps({_slug(r.label): r.summary() for r in results}, indent=2)


def _note_interrupt(ctrl_c: CtrlC, results: Sequence[SimulationResult]) -> None:
    if ctrl_c.requested and results:
        err.print(
            "[bold red]interrupted:[/] writing what was computed (Ctrl-C again to abort)", highlight=False
        )


def _report_endings(
    results: Sequence[SimulationResult], jobs: Sequence[tuple[str, Any]], out_dir: Path, interrupted: bool
) -> int:
    """One line on stderr per run that diverged or was interrupted; the exit status of the command."""
    for res in results:
        st = res.status
        if st.kind == "diverged":
            err.print(
                f"[bold red]diverged:[/] {escape(res.label)} at step {st.step} (t = {st.time:.2f} s): "
                f"{one_line(st.reason)}; its log up to there, metrics and figures are in "
                f"{escape(str(out_dir))}",
                highlight=False,
                soft_wrap=True,
            )
        elif st.kind in ("time_limit", "failsafe"):
            err.print(
                f"[bold yellow]{st.kind.replace('_', ' ')}:[/] {escape(res.label)} at t = {st.time:.1f} s: "
                f"{one_line(st.reason)}",
                highlight=False,
                soft_wrap=True,
            )
        elif st.kind == "interrupted":
            err.print(
                f"[bold red]interrupted:[/] {escape(res.label)} at step {st.step} (t = {st.time:.2f} s); "
                f"its partial log is in {escape(str(out_dir))}",
                highlight=False,
                soft_wrap=True,
            )
    if interrupted:
        skipped = [label for label, _ in jobs[len(results) :]]
        if skipped:
            err.print(f"[bold red]interrupted:[/] not run: {escape(', '.join(skipped))}", highlight=False)
        elif not any(r.status.kind == "interrupted" for r in results):
            # Ctrl-C came after the last run had finished (while its files were written): nothing was lost.
            err.print(
                "[bold red]interrupted:[/] after every run had finished; all of it was written",
                highlight=False,
            )
        return EXIT_INTERRUPTED
    if any(r.status.kind == "diverged" for r in results):
        return EXIT_DIVERGED
    if any(r.status.kind == "failsafe" for r in results):
        return EXIT_FAILSAFE
    if any(r.status.kind == "time_limit" for r in results):
        return EXIT_TIME_LIMIT
    return 0


def _import_beside_the_runs(name: str) -> None:
    """Import the module ``name`` in a thread of its own while the runs go (they release the GIL).

    ``blucy.export`` (the maps: shapely and pymap3d, ~70 ms of CPU) was imported by the thread that writes
    the small files, beside the logs' writers. A failure is left to the import where the module is used,
    which reports it. Only where nothing is forked from this process afterwards: a fork while another
    thread holds an import lock would leave the child waiting for it for ever.
    """
    import importlib

    def quietly() -> None:
        try:
            importlib.import_module(name)
        except Exception:  # reported by the import that uses the module
            return

    threading.Thread(target=quietly, name=f"import {name}", daemon=True).start()


def _early_figure_process() -> Any:
    """The figure process forked as the command started (``None`` if there is none)."""
    figure_files = sys.modules.get("blucy.figure_files")
    return figure_files.take_early() if figure_files is not None else None


def _figure_process(out_dir: Path, figures: Callable[[list[SimulationResult]], Figures]) -> Any:
    """A :class:`blucy.figure_files.FigureProcess` for ``figures``, forked now.

    ``None`` where figures are not drawn by forked processes here (:func:`blucy.figure_files.can_fork`).
    """
    from blucy.figure_files import FigureProcess, can_fork, import_figure_modules, in_dir

    if not can_fork():
        return None
    return FigureProcess(in_dir(out_dir, figures), prepare=import_figure_modules)


def _send_runs(
    painter: Any, early: bool, out_dir: Path, figures: Any, results: list[SimulationResult]
) -> bool:
    """Hand ``results`` to the figure process ``painter`` (and the figures to draw, if forked early)."""
    if not early:
        return painter.send(results)
    from blucy.figure_files import in_dir

    return painter.send(results, in_dir(out_dir, figures))


def run_and_write(
    jobs: Sequence[tuple[str, Any]],
    mis: Mission,
    veh: _core.Vehicle,
    *,
    out_dir: Path,
    overwrite: bool,
    figures: Callable[[list[SimulationResult]], Figures] | None,
    json_out: bool,
    title: str,
) -> None:
    """Run ``jobs`` and write their files, figures and table (or JSON); exit with the command's status.

    The output directory is checked before anything runs. After a Ctrl-C what finished is still written
    (see :class:`CtrlC`); ``figures(results)`` lists the figures to write (``None``: no figures). Where
    figures are drawn by forked processes, the process that draws them is forked before the runs, so that
    it imports matplotlib while they go (:class:`blucy.figure_files.FigureProcess`); ``figures`` is
    called there. A figure process forked as the command started (:func:`blucy.figure_files.fork_early`)
    is taken instead; ``figures`` is then pickled to it with the runs (a module-level function or a
    :func:`functools.partial` of one; anything else is drawn here).
    """
    if not json_out:
        from blucy.cli.mission import print_notes

        print_notes(mis)
    with output_dir(out_dir, overwrite) as held, CtrlC() as ctrl_c:
        painter, early_painter = None, False
        if figures is not None:
            painter = _early_figure_process()
            early_painter = painter is not None
            if painter is None:
                painter = _figure_process(out_dir, figures)
        # The files there before the runs (the logs may be written while they go).
        before = {p.name for p in out_dir.iterdir()}
        early: _EarlyLogs | None = None
        if figures is None or painter is not None:
            # Nothing is forked from this process after the runs (the figure process, if any, forks its
            # own workers), so the maps' module can be imported beside them, and each run's logs are
            # written as soon as it ends, beside the next run.
            _import_beside_the_runs("blucy.export")
            early = _EarlyLogs(out_dir, npz=True, workers=min(4, 2 * len(jobs)))
        try:
            results = _run_all(
                jobs, mis, veh, quiet=json_out, ctrl_c=ctrl_c, on_result=early.add if early else None
            )
        except BaseException:
            if painter is not None:
                painter.abort()
            if early is not None:
                early.abort()
            raise
        _note_interrupt(ctrl_c, results)
        if not results and painter is not None:
            painter.cancel()  # nothing to draw
        if results:

            def new_files() -> list[Path]:
                own = (LOCK, MANIFEST)
                return [p for p in out_dir.iterdir() if p.name not in before and p.name not in own]

            tables: list[_Rendered] = []

            def render_tables() -> None:
                # Laid out while the files are written (~20 ms of rich's work for the survey's two runs),
                # printed once they are.
                if not json_out:
                    tables.extend(
                        _Rendered(out, table) for table in _metrics_tables(results, title, out.width)
                    )

            try:
                figs: Figures = []
                # The figure process, importing matplotlib since before the runs, draws them (unless
                # they cannot be handed over: then this process does, as without a figure process).
                if painter is not None and not _send_runs(painter, early_painter, out_dir, figures, results):
                    painter.abort()
                    painter = None
                if painter is None and figures is not None:
                    # The CSV logs are formatted (in Rust, without the GIL) on the other CPU while this
                    # thread imports matplotlib and builds the figures' factories, instead of beside the
                    # figure workers later; finished (the threads gone) before the workers are forked.
                    if early is None:
                        early = _EarlyLogs(out_dir, npz=False, workers=len(results))
                        for res in results:
                            early.add(res)
                    try:
                        figs = figures(results)
                    finally:
                        early.join()
                written = _write_outputs(
                    out_dir,
                    results,
                    mis,
                    veh,
                    figs,
                    quiet=json_out,
                    early=early,
                    writer=painter,
                    meanwhile=render_tables,
                )
            except BaseException:
                if painter is not None:
                    painter.abort()  # (done already if the figures were being written)
                if early is not None:
                    early.abort()  # (done already if the logs were being written)
                # What this run wrote, even if a later write failed.
                held.record(new_files())
                raise
            # The new files and the replaced ones (`written`), in one update of the manifest.
            held.record(new_files() + written)
            if json_out:
                sys.stdout.write(_summary_json(results) + "\n")
            else:
                if not tables:
                    render_tables()
                for table in tables:
                    out.print(table)
                out.print(f"wrote {len(written)} files to [bold]{escape(str(out_dir))}[/]")
        code = _report_endings(results, jobs, out_dir, ctrl_c.requested)
    # Every file is written, closed and in place, the manifest with them: nothing is left for the
    # interpreter's teardown to finish.
    _startup.files_complete()
    if code:
        raise typer.Exit(code)
