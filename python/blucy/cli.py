"""The ``blucy`` command line (typer + rich).

``blucy simulate`` runs the paper's survey (Case 1 and Case 2 with NAISMC) and writes figures, logs,
metrics and the exact configuration into ``./blucy-out/``; ``blucy compare`` runs the controllers on one
scenario; ``blucy mission show|convert`` inspects and converts missions; ``blucy params`` and
``blucy config`` print the default vehicle and run configuration as TOML to edit.

Errors are one readable line on stderr (``--debug`` shows the traceback). Exit statuses:

====  ==============================================================================================
0     every run completed or reached its time limit
1     an operating-system error (a file could not be written, ...) or an internal error
2     bad input: a mission, vehicle or configuration file or an option is refused (nothing is run)
3     a run diverged (its state became non-finite or left ``[sim.envelope]``); its log, metrics and
      figures are written like any other run's, and a line on stderr names the case, step, time, reason
130   interrupted by Ctrl-C: the runs that finished, and the interrupted run's log up to the moment of
      the interrupt, are written first (a second Ctrl-C aborts at once)
====  ==============================================================================================

Every file is written atomically (a temporary file beside it, then a rename): an interrupted or failed
run never leaves a half-written file under its final name. An output directory that is not empty is
refused unless ``--overwrite`` is given.

A thruster failure is injected with ``--fail-thruster N@T`` (thruster ``N`` dead from time ``T`` s) or
``--fail-thruster N@T:stuck=RPM`` (stuck at ``RPM``), or with a ``[scenario.thruster_failure]`` table in
the configuration file (``thruster``, ``time``, ``mode = "dead" | "stuck"``, ``stuck_rpm``).
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from blucy import _core
from blucy._io import atomic_write_text
from blucy.config import (
    apply_overrides,
    case_config,
    load_config,
    parse_thruster_failure,
    with_case_scenario,
)
from blucy.errors import BlucyError, SimulationError
from blucy.mission import Mission, Origin
from blucy.results import SimulationResult
from blucy.simulation import as_mission, as_vehicle, run

__all__ = ["EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_ERROR", "EXIT_INTERRUPTED", "app", "main"]

#: Exit status of an operating-system error (e.g. a file that cannot be written).
EXIT_ERROR = 1
#: Exit status of refused input (nothing was run).
EXIT_BAD_INPUT = 2
#: Exit status when a run diverged (its files are written nevertheless).
EXIT_DIVERGED = 3
#: Exit status after Ctrl-C (what was finished is written first).
EXIT_INTERRUPTED = 130

app = typer.Typer(
    name="blucy",
    help="Simulate and control Blucy, an underactuated hybrid ROV/AUV (LOS guidance + NAISMC).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
mission_app = typer.Typer(help="Validate, show and convert mission files.", no_args_is_help=True)
app.add_typer(mission_app, name="mission")

_out = Console()
_err = Console(stderr=True)


class CaseChoice(StrEnum):
    """Which of the paper's scenarios to run."""

    one = "1"
    two = "2"
    both = "both"


class ControllerChoice(StrEnum):
    """Controller kinds."""

    naismc = "naismc"
    ismc = "ismc"
    fel = "fel"
    pid = "pid"


class GuidanceChoice(StrEnum):
    """Guidance modes."""

    target = "target"
    projection = "projection"


class FrameChoice(StrEnum):
    """Mission frames."""

    local = "local"
    geodetic = "geodetic"


# ---------------------------------------------------------------------- error handling
@contextmanager
def _handle_errors(debug: bool) -> Iterator[None]:
    """Blucy errors: one line on stderr, exit status 2 (1 for a SimulationError); Ctrl-C: 130."""
    try:
        yield
    except typer.Exit:
        raise
    except BlucyError as exc:
        if debug:
            raise
        _err.print(f"[bold red]error:[/] {_one_line(str(exc))}", markup=True, highlight=False, soft_wrap=True)
        # A SimulationError is blucy's own failure (e.g. an internal error), not the input's.
        raise typer.Exit(EXIT_ERROR if isinstance(exc, SimulationError) else EXIT_BAD_INPUT) from None
    except KeyboardInterrupt:
        if debug:
            raise
        _err.print("[bold red]interrupted[/]")
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except OSError as exc:
        if debug:
            raise
        _err.print(f"[bold red]error:[/] {_one_line(str(exc))}", highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_ERROR) from None


def _one_line(text: str) -> str:
    """``text`` on one line, escaped for rich markup (a message may contain ``[origin]``)."""
    return escape(" ".join(part.strip() for part in text.splitlines() if part.strip()))


class _CtrlC:
    """Deferred Ctrl-C while runs are going.

    The first Ctrl-C asks the running simulation to stop at its next check (every few thousand steps),
    so that what was computed is still written; a second one aborts at once (``KeyboardInterrupt``).
    Outside the main thread (no signal handlers there) Ctrl-C behaves as usual.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def __enter__(self) -> _CtrlC:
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


def _prepare_out(out: Path, overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise BlucyError(f"output path {out} exists and is not a directory", field="--out")
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise BlucyError(
            f"output directory {out} is not empty; pass --overwrite to replace its files, or --out DIR",
            field="--out",
        )
    out.mkdir(parents=True, exist_ok=True)


# ---------------------------------------------------------------------- running
def _run_all(
    jobs: Sequence[tuple[str, Any]],
    mission: Mission,
    vehicle: _core.Vehicle,
    quiet: bool,
    ctrl_c: _CtrlC | None = None,
) -> list[SimulationResult]:
    """Run each ``(label, config)`` with a progress bar per run.

    After a Ctrl-C, the run going on stops (status ``interrupted``, its log so far kept) and the
    remaining ones are not started.
    """
    results = []
    with Progress(
        TextColumn("{task.description:<10}"),
        BarColumn(),
        TaskProgressColumn(),
        TimeElapsedColumn(),
        console=_err,
        disable=quiet,
        transient=False,
    ) as bar:
        for label, cfg in jobs:
            if ctrl_c is not None and ctrl_c.requested:
                break
            task = bar.add_task(label, total=1.0)

            def progress(frac: float, task: Any = task) -> bool:
                bar.update(task, completed=min(max(frac, 0.0), 1.0))
                return ctrl_c is None or not ctrl_c.requested

            results.append(run(mission, vehicle, cfg, progress=progress, label=label))
            bar.update(task, completed=1.0)
    return results


def _fmt(value: float) -> str:
    if not math.isfinite(value):
        return str(value)
    if value == 0.0:
        return "0"
    mag = abs(value)
    if mag >= 1e4 or mag < 1e-3:
        return f"{value:.3e}"
    return f"{value:.4g}"


def _metrics_table(results: Sequence[SimulationResult], title: str) -> Table:
    table = Table(title=title, show_lines=False)
    table.add_column("metric", style="bold")
    for res in results:
        table.add_column(res.label, justify="right")
    table.add_row("status", *[res.status.kind for res in results])
    names: list[str] = []
    for res in results:
        names += [k for k in res.metrics() if k not in names]
    for name in names:
        table.add_row(name, *[_fmt(res.metrics().get(name, math.nan)) for res in results])
    return table


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in label.lower()).strip("_")


def _write_outputs(
    out: Path,
    results: Sequence[SimulationResult],
    mission: Mission,
    vehicle: _core.Vehicle,
    plots: Sequence[tuple[str, Callable[[], Any]]],
) -> list[Path]:
    from blucy import plots as _plots

    written: list[Path] = []
    for res in results:
        slug = _slug(res.label)
        res.to_csv(out / f"{slug}.csv")
        res.to_npz(out / f"{slug}.npz")
        atomic_write_text(out / f"{slug}_config.toml", res.config_toml)
        written += [out / f"{slug}.csv", out / f"{slug}.npz", out / f"{slug}_config.toml"]
    atomic_write_text(out / "vehicle.toml", vehicle.to_toml())
    mission.save(out / "mission.toml")
    summary = {_slug(r.label): r.summary() for r in results}
    atomic_write_text(out / "metrics.json", json.dumps(summary, indent=2, allow_nan=True) + "\n")
    written += [out / "vehicle.toml", out / "mission.toml", out / "metrics.json"]
    for name, make in plots:
        fig = make()
        written.append(_plots.save(fig, out / f"{name}.png"))
    return written


def _summary_json(results: Sequence[SimulationResult]) -> str:
    return json.dumps({_slug(r.label): r.summary() for r in results}, indent=2, allow_nan=True)


def _note_interrupt(ctrl_c: _CtrlC, results: Sequence[SimulationResult]) -> None:
    if ctrl_c.requested and results:
        _err.print(
            "[bold red]interrupted:[/] writing what was computed (Ctrl-C again to abort)", highlight=False
        )


def _report_endings(
    results: Sequence[SimulationResult], jobs: Sequence[tuple[str, Any]], out: Path, interrupted: bool
) -> int:
    """One line on stderr per run that diverged or was interrupted; the exit status of the command."""
    for res in results:
        st = res.status
        if st.kind == "diverged":
            _err.print(
                f"[bold red]diverged:[/] {escape(res.label)} at step {st.step} (t = {st.time:.2f} s): "
                f"{_one_line(st.reason)}; its log up to there, metrics and figures are in {escape(str(out))}",
                highlight=False,
                soft_wrap=True,
            )
        elif st.kind == "interrupted":
            _err.print(
                f"[bold red]interrupted:[/] {escape(res.label)} at step {st.step} (t = {st.time:.2f} s); "
                f"its partial log is in {escape(str(out))}",
                highlight=False,
                soft_wrap=True,
            )
    if interrupted:
        skipped = [label for label, _ in jobs[len(results) :]]
        if skipped:
            _err.print(f"[bold red]interrupted:[/] not run: {escape(', '.join(skipped))}", highlight=False)
        return EXIT_INTERRUPTED
    if any(r.status.kind == "diverged" for r in results):
        return EXIT_DIVERGED
    return 0


# ---------------------------------------------------------------------- commands
CaseOpt = Annotated[
    CaseChoice | None,
    typer.Option("--case", help="Paper scenario: 1, 2 or both (default both; with --config: as configured)."),
]
MissionOpt = Annotated[
    Path | None, typer.Option("--mission", help="Mission TOML file (default: the paper's survey).")
]
VehicleOpt = Annotated[
    Path | None, typer.Option("--vehicle", help="Vehicle TOML file (default: Blucy-class, `blucy params`).")
]
ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="Run configuration TOML file (`blucy config`).")
]
DtOpt = Annotated[float | None, typer.Option("--dt", help="Plant integration step (s).")]
DurationOpt = Annotated[float | None, typer.Option("--duration", help="Time limit of a run (s).")]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="Seed of the Case 2 parameter uncertainty.")]
GuidanceOpt = Annotated[
    GuidanceChoice | None, typer.Option("--guidance-mode", help="LOS desired point: target or projection.")
]
OutOpt = Annotated[Path, typer.Option("--out", help="Output directory.")]
NoPlotsOpt = Annotated[bool, typer.Option("--no-plots", help="Do not write figures.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print the metrics as JSON on stdout (no table).")]
OverwriteOpt = Annotated[
    bool, typer.Option("--overwrite", help="Write into a non-empty output directory, replacing files.")
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show tracebacks.")]
FailThrusterOpt = Annotated[
    str | None,
    typer.Option(
        "--fail-thruster",
        metavar="N@T[:stuck=RPM]",
        help=(
            "Fail thruster N (0-based, vehicle file order: 0-1 surge, 2-3 vertical, 4-5 lateral) at time T s:"
            " dead, or stuck at RPM with ':stuck=RPM'. Overrides [scenario.thruster_failure]."
        ),
    ),
]


def _overrides(
    guidance_mode: GuidanceChoice | None,
    dt: float | None,
    duration: float | None,
    seed: int | None,
    fail_thruster: str | None,
) -> dict[str, Any]:
    """The options ``simulate`` and ``compare`` share, as keyword arguments of ``apply_overrides``.

    A bad ``--fail-thruster`` is refused here, before anything is run or written.
    """
    return {
        "guidance_mode": guidance_mode.value if guidance_mode else None,
        "dt": dt,
        "duration": duration,
        "seed": seed,
        "thruster_failure": parse_thruster_failure(fail_thruster) if fail_thruster is not None else None,
    }


#: Figures to write: ``(file stem, make figure)``.
_Figures = list[tuple[str, Callable[[], Any]]]


def _run_and_write(
    jobs: Sequence[tuple[str, Any]],
    mis: Mission,
    veh: _core.Vehicle,
    *,
    out: Path,
    overwrite: bool,
    figures: Callable[[list[SimulationResult]], _Figures] | None,
    json_out: bool,
    title: str,
) -> None:
    """Run ``jobs`` and write their files, figures and table (or JSON); exit with the command's status.

    The output directory is checked before anything runs. After a Ctrl-C what finished is still written
    (see :func:`_run_all`); ``figures(results)`` lists the figures to write (``None``: no figures).
    """
    _prepare_out(out, overwrite)
    with _CtrlC() as ctrl_c:
        results = _run_all(jobs, mis, veh, quiet=json_out, ctrl_c=ctrl_c)
        _note_interrupt(ctrl_c, results)
        if results:
            figs = [] if figures is None else figures(results)
            written = _write_outputs(out, results, mis, veh, figs)
            if json_out:
                sys.stdout.write(_summary_json(results) + "\n")
            else:
                _out.print(_metrics_table(results, title))
                _out.print(f"wrote {len(written)} files to [bold]{out}[/]")
        code = _report_endings(results, jobs, out, ctrl_c.requested)
    if code:
        raise typer.Exit(code)


def _base_configs(config: Path | None, case: CaseChoice | None) -> list[tuple[str, Any]]:
    if config is None:
        cases = [1, 2] if case in (None, CaseChoice.both) else [int(case.value)]
        return [(f"Case {c}", case_config(c)) for c in cases]
    base = load_config(config)
    if case is None:
        return [(config.stem, base)]
    cases = [1, 2] if case == CaseChoice.both else [int(case.value)]
    return [(f"Case {c}", with_case_scenario(base, c)) for c in cases]


@app.command()
def simulate(
    case: CaseOpt = None,
    mission: MissionOpt = None,
    vehicle: VehicleOpt = None,
    config: ConfigOpt = None,
    controller: Annotated[
        ControllerChoice | None, typer.Option("--controller", help="Controller (default: naismc).")
    ] = None,
    guidance_mode: GuidanceOpt = None,
    dt: DtOpt = None,
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = Path("blucy-out"),
    no_plots: NoPlotsOpt = False,
    json_out: JsonOpt = False,
    overwrite: OverwriteOpt = False,
    fail_thruster: FailThrusterOpt = None,
    debug: DebugOpt = False,
) -> None:
    """Run the paper's survey (Case 1 and Case 2 with NAISMC) and write figures, logs and metrics.

    Exit status 0 when every run completed or reached its time limit, 2 for bad input, 3 when a run
    diverged (its files are written), 130 after Ctrl-C (what was finished is written).
    """
    with _handle_errors(debug):
        mis = as_mission(mission)
        veh = as_vehicle(vehicle)
        overrides = _overrides(guidance_mode, dt, duration, seed, fail_thruster)
        controller_kind = controller.value if controller else None
        jobs = [
            (label, apply_overrides(cfg, controller=controller_kind, **overrides))
            for label, cfg in _base_configs(config, case)
        ]

        def figures(results: list[SimulationResult]) -> _Figures:
            from blucy import plots

            return [
                ("path", lambda: plots.path(results, mis)),
                ("states", lambda: plots.states(results)),
                ("rpm", lambda: plots.rpm(results)),
                ("tracking", lambda: plots.tracking(results)),
                ("weights", lambda: plots.weights(results)),
                ("estimate", lambda: plots.estimate(results)),
            ]

        _run_and_write(
            jobs,
            mis,
            veh,
            out=out,
            overwrite=overwrite,
            figures=None if no_plots else figures,
            json_out=json_out,
            title=f"{mis.name}: metrics",
        )


@app.command()
def compare(
    case: Annotated[CaseChoice, typer.Option("--case", help="Paper scenario: 1 or 2.")] = CaseChoice.one,
    controllers: Annotated[
        str, typer.Option("--controllers", help="Comma-separated controllers to compare.")
    ] = "naismc,ismc,fel,pid",
    mission: MissionOpt = None,
    vehicle: VehicleOpt = None,
    config: ConfigOpt = None,
    guidance_mode: GuidanceOpt = None,
    dt: DtOpt = None,
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = Path("blucy-compare"),
    no_plots: NoPlotsOpt = False,
    json_out: JsonOpt = False,
    overwrite: OverwriteOpt = False,
    fail_thruster: FailThrusterOpt = None,
    debug: DebugOpt = False,
) -> None:
    """Run several controllers on one scenario; print one table and plot one comparison.

    Exit statuses as for ``simulate`` (3 when a controller's run diverged, 130 after Ctrl-C).
    """
    with _handle_errors(debug):
        if case == CaseChoice.both:
            raise BlucyError("compare runs one scenario: --case 1 or --case 2", field="--case")
        kinds = [k.strip() for k in controllers.split(",") if k.strip()]
        if not kinds:
            raise BlucyError("no controller given", field="--controllers")
        mis = as_mission(mission)
        veh = as_vehicle(vehicle)
        overrides = _overrides(guidance_mode, dt, duration, seed, fail_thruster)
        base = load_config(config) if config else case_config(int(case.value))
        if config:
            base = with_case_scenario(base, int(case.value))
        jobs = [(kind, apply_overrides(base, controller=kind, **overrides)) for kind in kinds]

        def figures(results: list[SimulationResult]) -> _Figures:
            from blucy import plots

            return [("comparison", lambda: plots.comparison(results, mis))]

        _run_and_write(
            jobs,
            mis,
            veh,
            out=out,
            overwrite=overwrite,
            figures=None if no_plots else figures,
            json_out=json_out,
            title=f"{mis.name}, Case {case.value}: controllers",
        )


@mission_app.command("show")
def mission_show(
    file: Annotated[Path, typer.Argument(help="Mission TOML file (or a bundled name, e.g. paper_survey).")],
    plot: Annotated[
        Path | None, typer.Option("--plot", help="Write a plan view and depth profile to this PNG.")
    ] = None,
    json_out: JsonOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Validate a mission, print its legs and (with --plot) plot it."""
    with _handle_errors(debug):
        mis = Mission.load(file)
        legs = mis.legs()
        if json_out:
            doc = {
                "name": mis.name,
                "waypoints": mis.waypoints.tolist(),
                "length_xy": mis.total_length(),
                "legs": [
                    {
                        "index": leg.index,
                        "length_xy": leg.length_xy,
                        "dz": leg.dz,
                        "course_deg": leg.course_deg,
                    }
                    for leg in legs
                ],
            }
            sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        else:
            table = Table(title=f"{mis.name}: {len(mis)} waypoints, {mis.total_length():.1f} m")
            for col in ("leg", "from [N, E, D] m", "to [N, E, D] m", "length [m]", "dz [m]", "course [deg]"):
                table.add_column(col, justify="right")
            for leg in legs:
                table.add_row(
                    f"WP{leg.index}->WP{leg.index + 1}",
                    ", ".join(f"{v:.1f}" for v in leg.start),
                    ", ".join(f"{v:.1f}" for v in leg.end),
                    f"{leg.length_xy:.2f}",
                    f"{leg.dz:+.2f}",
                    f"{leg.course_deg:.1f}",
                )
            _out.print(table)
            if mis.origin is not None:
                _out.print(f"origin: {mis.origin.latitude:.7f} N, {mis.origin.longitude:.7f} E")
        if plot is not None:
            from blucy import plots

            plots.save(plots.mission_plan(mis), plot)
            if not json_out:
                _out.print(f"wrote {plot}")


@mission_app.command("convert")
def mission_convert(
    file: Annotated[Path, typer.Argument(help="Mission TOML file.")],
    to: Annotated[FrameChoice, typer.Option("--to", help="Target frame.")] = FrameChoice.geodetic,
    origin: Annotated[
        str | None,
        typer.Option("--origin", help="LAT,LON of the local origin (if the file has none), degrees."),
    ] = None,
    output: Annotated[
        Path | None, typer.Option("--output", "-o", help="Write here instead of stdout.")
    ] = None,
    debug: DebugOpt = False,
) -> None:
    """Convert a mission between local NED metres and geodetic latitude/longitude/depth."""
    with _handle_errors(debug):
        mis = Mission.load(file)
        if origin is not None:
            try:
                lat, lon = (float(v) for v in origin.split(","))
            except ValueError:
                raise BlucyError("--origin must be LAT,LON in degrees", field="--origin") from None
            mis = Mission(mis.waypoints, name=mis.name, description=mis.description, origin=Origin(lat, lon))
        text = mis.to_toml(to.value)
        if output is None:
            sys.stdout.write(text)
        else:
            atomic_write_text(output, text)


@app.command()
def params() -> None:
    """Print the default vehicle parameters as commented TOML (copy, edit, pass with --vehicle)."""
    sys.stdout.write(_core.Vehicle.default_toml())


@app.command("config")
def config_cmd(
    case: Annotated[CaseChoice, typer.Option("--case", help="1 or 2.")] = CaseChoice.one,
    debug: DebugOpt = False,
) -> None:
    """Print the default run configuration as TOML (copy, edit, pass with --config)."""
    with _handle_errors(debug):
        if case == CaseChoice.both:
            raise BlucyError("--case must be 1 or 2 here", field="--case")
        sys.stdout.write(_core.Config.default_toml(int(case.value)))


from blucy.cli_extra import register as _register_extra  # noqa: E402  (montecarlo, bench)

_register_extra(app)


@app.callback()
def _main() -> None:
    """Simulate and control Blucy, an underactuated hybrid ROV/AUV."""


def main() -> None:
    """Entry point for ``python -m blucy``."""
    app()
