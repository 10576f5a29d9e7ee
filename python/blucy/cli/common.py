"""What the ``blucy`` commands share: exit statuses, consoles, choices, options and error handling."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from blucy.errors import BlucyError, SimulationError

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_DIVERGED",
    "EXIT_ERROR",
    "EXIT_FAILSAFE",
    "EXIT_INTERRUPTED",
    "EXIT_TIME_LIMIT",
    "CaseChoice",
    "ControllerChoice",
    "FrameChoice",
    "GuidanceChoice",
    "GuidanceLawChoice",
    "OneCase",
    "err",
    "fmt",
    "handle_errors",
    "one_line",
    "out",
    "prepare_out",
]

#: Exit status of an operating-system error (e.g. a file that cannot be written).
EXIT_ERROR = 1
#: Exit status of refused input (nothing was run).
EXIT_BAD_INPUT = 2
#: Exit status when a run diverged (its files are written nevertheless).
EXIT_DIVERGED = 3
#: Exit status when a run reached its time limit before the path was complete (files written).
EXIT_TIME_LIMIT = 4
#: Exit status when thruster failures engaged the fail-safe and the mission was abandoned (files written).
EXIT_FAILSAFE = 5
#: Exit status after Ctrl-C (what was finished is written first).
EXIT_INTERRUPTED = 130

#: Tables and "wrote ..." lines.
out = Console()
#: Progress bars, errors and notes.
err = Console(stderr=True)


class CaseChoice(StrEnum):
    """Which of the paper's scenarios to run."""

    one = "1"
    two = "2"
    three = "3"
    both = "both"


class OneCase(StrEnum):
    """One scenario (where ``both`` makes no sense): the paper's two, or 3, at sea."""

    one = "1"
    two = "2"
    three = "3"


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


class GuidanceLawChoice(StrEnum):
    """Named guidances (drift law and turns)."""

    default = "default"
    paper = "paper"
    los = "los"
    ilos = "ilos"
    alos = "alos"
    current = "current"


class SensorsChoice(StrEnum):
    """What the controller flies on."""

    ideal = "ideal"
    typical = "typical"


class FrameChoice(StrEnum):
    """Mission frames."""

    local = "local"
    geodetic = "geodetic"


# ---------------------------------------------------------------------- error handling
@contextmanager
def handle_errors(debug: bool) -> Iterator[None]:
    """Blucy errors: one line on stderr, exit status 2 (1 for a SimulationError); Ctrl-C: 130."""
    try:
        yield
    except typer.Exit:
        raise
    except BlucyError as exc:
        if debug:
            raise
        err.print(f"[bold red]error:[/] {one_line(str(exc))}", markup=True, highlight=False, soft_wrap=True)
        # A SimulationError is blucy's own failure (e.g. an internal error), not the input's.
        raise typer.Exit(EXIT_ERROR if isinstance(exc, SimulationError) else EXIT_BAD_INPUT) from None
    except KeyboardInterrupt:
        if debug:
            raise
        err.print("[bold red]interrupted[/]")
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except OSError as exc:
        if debug:
            raise
        err.print(f"[bold red]error:[/] {one_line(str(exc))}", highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_ERROR) from None


def one_line(text: str) -> str:
    """``text`` on one line, escaped for rich markup (a message may contain ``[origin]``)."""
    return escape(" ".join(part.strip() for part in text.splitlines() if part.strip()))


def prepare_out(out_dir: Path, overwrite: bool) -> None:
    """Create the output directory; refuse a file, or a non-empty directory without ``--overwrite``."""
    if out_dir.exists() and not out_dir.is_dir():
        raise BlucyError(f"output path {out_dir} exists and is not a directory", field="--out")
    if out_dir.exists() and any(out_dir.iterdir()) and not overwrite:
        raise BlucyError(
            f"output directory {out_dir} is not empty; pass --overwrite to replace its files, or --out DIR",
            field="--out",
        )
    out_dir.mkdir(parents=True, exist_ok=True)


def fmt(value: float) -> str:
    """A metric value for a table: 4 significant digits, scientific notation when very large or small."""
    if not math.isfinite(value):
        return str(value)
    if value == 0.0:
        return "0"
    mag = abs(value)
    if mag >= 1e4 or mag < 1e-3:
        return f"{value:.3e}"
    return f"{value:.4g}"


# ---------------------------------------------------------------------- options
CaseOpt = Annotated[
    CaseChoice | None,
    typer.Option(
        "--case",
        help=(
            "Scenario: 1, 2 (the paper's), 3 (at sea) or both = 1 and 2"
            " (default both; with --config: as configured)."
        ),
    ),
]
MissionOpt = Annotated[
    Path | None,
    typer.Option(
        "--mission",
        help="Mission file: .toml, .plan (QGroundControl), .waypoints/.wpl/.txt (QGC WPL 110); "
        "default: the paper's survey.",
    ),
]
VehicleOpt = Annotated[
    Path | None, typer.Option("--vehicle", help="Vehicle TOML file (default: Blucy-class, `blucy params`).")
]
ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="Run configuration TOML file (`blucy config`).")
]
DtOpt = Annotated[float | None, typer.Option("--dt", help="Plant integration step (s).")]
DurationOpt = Annotated[
    float | None,
    typer.Option(
        "--duration", help="Time limit of a run (s); default: 1.5 x the mission's nominal time + 120 s."
    ),
]
DecimationOpt = Annotated[
    int | None,
    typer.Option(
        "--decimation", help="Log every N-th plant step (\\[sim] decimation; long missions: 10-20)."
    ),
]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="Seed of the Case 2 parameter uncertainty.")]
GuidanceOpt = Annotated[
    GuidanceChoice | None,
    typer.Option(
        "--guidance-mode",
        help="LOS desired point: projection, or target (the paper's moving point; switches at waypoints).",
    ),
]
GuidanceLawOpt = Annotated[
    GuidanceLawChoice | None,
    typer.Option(
        "--guidance",
        help=(
            "Named guidance: default (fillet turns, measured-sideslip crab angle), paper (plain LOS,"
            " switching at the waypoints), or los, ilos, alos, current (that drift law on fillet turns)."
        ),
    ),
]
SensorsOpt = Annotated[
    SensorsChoice | None,
    typer.Option(
        "--sensors",
        help=(
            "What the controller flies on: ideal (the true state) or typical (the navigation filter's"
            " estimate from a DVL, an AHRS, a pressure sensor, USBL and GNSS; docs/navigation.md)."
            " Default: as configured (\\[scenario.sensors] suite, ideal)."
        ),
    ),
]
OutOpt = Annotated[Path, typer.Option("--out", help="Output directory.")]
NoPlotsOpt = Annotated[bool, typer.Option("--no-plots", help="Do not write figures.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print the metrics as JSON on stdout (no table).")]
OverwriteOpt = Annotated[
    bool, typer.Option("--overwrite", help="Write into a non-empty output directory, replacing files.")
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show tracebacks.")]
FailThrusterOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--fail-thruster",
        metavar="N@T[:stuck=RPM]",
        help=(
            "Fail thruster N (1-based, vehicle file order: 1-2 surge, 3-4 vertical, 5-6 lateral) at time T s:"
            " dead, or stuck at RPM with ':stuck=RPM'. Repeat for several failures. Replaces"
            " the configuration's \\[\\[scenario.thruster_failures]] tables."
        ),
    ),
]
CurrentOpt = Annotated[
    str | None,
    typer.Option(
        "--current",
        metavar="SPEED@DIRECTION",
        help=(
            "Current of SPEED m/s flowing towards DIRECTION degrees (clockwise from north): the mean of the"
            " Gauss-Markov current of \\[scenario.current] (steady unless the configuration gives it a"
            " sigma)."
        ),
    ),
]
TetherOpt = Annotated[
    bool,
    typer.Option(
        "--tether",
        help=(
            "Fly on the fibre-optic tether: the documented default cable (150 m, 3.5 mm) from the surface"
            " above the first waypoint, or the cable of \\[scenario.tether] (docs/tether.md)."
        ),
    ),
]
WavesOpt = Annotated[
    str | None,
    typer.Option(
        "--waves",
        metavar="HS,TP[,DIRECTION]",
        help=(
            "JONSWAP sea of significant height HS m and peak period TP s travelling towards DIRECTION degrees"
            " (default 0); overrides those keys of \\[scenario.waves]."
        ),
    ),
]
