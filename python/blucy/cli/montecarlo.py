"""``blucy montecarlo``: N seeded variants of a scenario in parallel, each metric's distribution.

``blucy montecarlo --runs N`` runs N seeded variants of Case 2 in parallel in Rust with a progress bar,
prints the distribution of each key metric (median, 95th percentile, worst value and its seed) and writes
the per-run metrics (CSV), a summary (JSON), histograms and the worst run's path (PNG) into ``--out``.
"""

from __future__ import annotations

import math
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from blucy import _json
from blucy._io import atomic_write_text
from blucy.cli.common import EXIT_INTERRUPTED, DebugOpt, NoPlotsOpt, err, fmt, handle_errors
from blucy.cli.common import out as console
from blucy.cli.outdir import output_dir
from blucy.errors import BlucyError
from blucy.montecarlo import KEY_METRICS
from blucy.montecarlo import montecarlo as run_montecarlo
from blucy.schema import METRICS

__all__ = ["montecarlo"]


class McCase(StrEnum):
    """Scenario of a Monte Carlo study."""

    one = "1"
    two = "2"
    three = "3"


def montecarlo(
    runs: Annotated[int, typer.Option("--runs", "-n", min=1, help="Number of runs.")] = 100,
    case: Annotated[
        McCase | None,
        typer.Option("--case", help="Scenario 1, 2 or 3 (default 2; with --config: as configured)."),
    ] = None,
    threads: Annotated[int, typer.Option("--threads", min=0, help="Worker threads (0: all cores).")] = 0,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the first run (run i: seed + i).")] = 1,
    current: Annotated[
        float,
        typer.Option(
            "--current",
            min=0.0,
            help=(
                "Random horizontal current per run, up to MAX m/s"
                " (the Gauss-Markov mean if the scenario has one)."
            ),
        ),
    ] = 0.0,
    waves: Annotated[
        str | None,
        typer.Option(
            "--waves",
            metavar="HS_MAX,TP_MIN,TP_MAX",
            help=(
                "Random sea state per run: Hs uniform in [0, HS_MAX] m, Tp in [TP_MIN, TP_MAX] s,"
                " any direction."
            ),
        ),
    ] = None,
    fixed_phase: Annotated[
        bool, typer.Option("--fixed-phase", help="Keep the configured disturbance phase (no random phase).")
    ] = False,
    worst_by: Annotated[
        str, typer.Option("--worst-by", help="Metric whose worst run is re-simulated and plotted.")
    ] = "xte_rms_straight",
    mission: Annotated[
        Path | None, typer.Option("--mission", help="Mission TOML file (default: the paper's survey).")
    ] = None,
    vehicle: Annotated[Path | None, typer.Option("--vehicle", help="Vehicle TOML file.")] = None,
    config: Annotated[Path | None, typer.Option("--config", help="Run configuration TOML file.")] = None,
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path("blucy-montecarlo"),
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Write into a non-empty output directory, replacing files.")
    ] = False,
    no_plots: NoPlotsOpt = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON on stdout.")] = False,
    debug: DebugOpt = False,
) -> None:
    """Run N seeded Case 2 variants in parallel; print each metric's distribution, write CSV and plots.

    Each run draws its parameter uncertainty and disturbance phase (and, with --current, a current; with
    --waves, a sea state) from its seed. Writes montecarlo.csv (per-run metrics), summary.json,
    histograms.png and worst_path.png.
    """
    # The output directory is held (locked) for the whole study; every file written is listed in it.
    with handle_errors(debug):
        from blucy import _core

        if worst_by not in _core.metric_names():
            raise BlucyError(
                f"unknown metric {worst_by!r} (known: {', '.join(_core.metric_names())})", field="--worst-by"
            )
        random_waves = _parse_wave_range(waves) if waves is not None else None
    with handle_errors(debug), output_dir(out, overwrite):
        with Progress(
            TextColumn("Monte Carlo"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=err,
            disable=json_out,
        ) as bar:
            task = bar.add_task("runs", total=runs)

            def progress(done: int, total: int) -> bool:
                bar.update(task, completed=done, total=total)
                return True

            mc = run_montecarlo(
                mission,
                vehicle,
                config,
                runs=runs,
                seed=seed,
                threads=threads,
                random_phase=not fixed_phase,
                random_current=current,
                random_waves=random_waves,
                case=None if case is None else int(case.value),
                progress=progress,
            )
            bar.update(task, completed=len(mc))
        if worst_by not in mc.metric_names:
            raise BlucyError(
                f"unknown metric {worst_by!r} (known: {', '.join(mc.metric_names)})", field="--worst-by"
            )
        mc.to_csv(out / "montecarlo.csv")
        summary = mc.to_dict()
        summary["worst_by"] = worst_by
        written = [out / "montecarlo.csv", out / "summary.json"]
        worst, worst_seed = None, None
        if not no_plots and len(mc):
            from blucy import plots

            mc.plot_histograms(out / "histograms.png")
            written.append(out / "histograms.png")
            worst_seed = mc.worst_seed(worst_by)
            if worst_seed is not None:
                worst = mc.resimulate(worst_seed)
                plots.save(plots.path([worst], mc.mission), out / "worst_path.png")
                written.append(out / "worst_path.png")
                summary["worst_resimulated"] = {
                    "seed": worst_seed,
                    "status": worst.status.kind,
                    worst_by: worst.metrics().get(worst_by, math.nan),
                }
        atomic_write_text(out / "summary.json", _json.dumps(summary, indent=2) + "\n")
        if json_out:
            sys.stdout.write(_json.dumps(summary, indent=2) + "\n")
        else:
            counts = ", ".join(f"{k} {v}" for k, v in mc.status_counts().items())
            table = Table(title=f"Monte Carlo: {len(mc)} runs in {mc.elapsed:.1f} s ({counts})")
            for col in ("metric", "unit", "median", "p95", "worst", "worst seed"):
                table.add_column(col, justify="left" if col in ("metric", "unit") else "right")
            for name, s in mc.summary([k for k in KEY_METRICS if k in mc.metric_names]).items():
                seed_txt = "-" if s.worst_seed is None else str(s.worst_seed)
                unit = METRICS[name].unit if name in METRICS else ""
                table.add_row(name, unit, fmt(s.median), fmt(s.p95), fmt(s.worst), seed_txt)
            console.print(table)
            console.print(f"wrote {len(written)} files to [bold]{escape(str(out))}[/]")
        if mc.interrupted:
            err.print(f"[bold red]interrupted[/] after {len(mc)} of {mc.requested} runs (results written)")
            raise typer.Exit(EXIT_INTERRUPTED)


def _parse_wave_range(spec: str) -> tuple[float, float, float]:
    """``HS_MAX,TP_MIN,TP_MAX`` of ``--waves``."""
    usage = f"expected HS_MAX,TP_MIN,TP_MAX (m, s, s), got {spec!r}"
    try:
        values = tuple(float(p) for p in spec.split(","))
    except ValueError:
        raise BlucyError(usage, field="--waves") from None
    if (
        len(values) != 3
        or not all(math.isfinite(v) for v in values)
        or values[0] < 0
        or not 0 < values[1] <= values[2]
    ):
        raise BlucyError(usage, field="--waves")
    return values[0], values[1], values[2]
