"""``blucy campaign``: robustness studies described in one file, on this machine or a Dask cluster.

``blucy campaign run FILE`` executes a campaign (factors, controllers, runs per cell; see
``docs/campaigns.md``), with a progress bar and an ETA, writing ``runs.csv`` as runs finish, then the
per-cell summary and figures; ``--resume`` continues an interrupted one. ``blucy campaign resimulate FILE
RUN`` flies one run again with its full log; ``blucy campaign show FILE`` prints the plan;
``blucy campaign template`` prints a commented campaign file.
"""

from __future__ import annotations

import json
import math
import re
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from blucy import _json
from blucy.cli.common import EXIT_INTERRUPTED, DebugOpt, NoPlotsOpt, err, fmt, handle_errors
from blucy.cli.common import out as console
from blucy.cli.outdir import output_dir

__all__ = ["campaign_app"]

campaign_app = typer.Typer(
    help="Robustness campaigns: factors x controllers x runs, on this machine or a Dask cluster.",
    no_args_is_help=True,
)


class EngineChoice(StrEnum):
    """Where the runs execute."""

    local = "local"
    dask = "dask"


def _default_out(name: str) -> Path:
    slug = re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-.") or "campaign"
    return Path("blucy-campaign") / slug


@campaign_app.command("run")
def run(
    file: Annotated[Path, typer.Argument(help="The campaign file (TOML).")],
    engine: Annotated[
        EngineChoice, typer.Option("--engine", help="local: this machine (rayon); dask: a Dask cluster.")
    ] = EngineChoice.local,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler", help="Dask scheduler address (tcp://HOST:8786); default: a LocalCluster."
        ),
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="Worker processes of the local Dask cluster.")
    ] = None,
    threads: Annotated[int, typer.Option("--threads", min=0, help="Cores of the local engine (0: all).")] = 0,
    batch_size: Annotated[int | None, typer.Option("--batch-size", min=1, help="Runs per task.")] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Output directory (default: blucy-campaign/NAME).")
    ] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the runs already in --out.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Discard results already in --out.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON on stdout.")] = False,
    debug: DebugOpt = False,
) -> None:
    """Run (or --resume) a campaign; write runs.csv as runs finish, then summary.csv/json and figures.

    Exit status 0 when every planned run is stored, 2 for a bad campaign file or option, 130 after Ctrl-C
    (finished runs are kept: run again with --resume).
    """
    with handle_errors(debug):
        from blucy.campaign import load_campaign, run_campaign

        c = load_campaign(file)
        out_dir = out or _default_out(c.name)
        # The directory is held (locked) while the campaign writes; its store refuses earlier results
        # without --resume or --overwrite, and --overwrite removes every file the previous campaign wrote.
        with (
            output_dir(out_dir, overwrite, keep=not overwrite),
            Progress(
                TextColumn(f"campaign {escape(c.name)}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=err,
                disable=json_out,
            ) as bar,
        ):
            task = bar.add_task("runs", total=c.n_runs)

            def progress(done: int, total: int) -> bool:
                bar.update(task, completed=done, total=total)
                return True

            try:
                res = run_campaign(
                    c,
                    out_dir,
                    engine=engine.value,
                    scheduler=scheduler,
                    workers=workers,
                    threads=threads,
                    resume=resume,
                    overwrite=overwrite,
                    batch_size=batch_size,
                    progress=progress,
                )
            except KeyboardInterrupt:
                err.print(
                    f"[bold red]interrupted[/]: finished runs are in {escape(str(out_dir))}; "
                    "continue with --resume"
                )
                raise typer.Exit(EXIT_INTERRUPTED) from None
        summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
        if json_out:
            sys.stdout.write(_json.dumps(summary, indent=2) + "\n")
        else:
            _print_summary(res)
            console.print(
                f"wrote {escape(str(out_dir))}/runs.csv ({len(res)} runs), summary.csv, summary.json, figures"
            )
        if res.interrupted:
            err.print(f"[bold red]interrupted[/] after {len(res)} of {c.n_runs} runs: continue with --resume")
            raise typer.Exit(EXIT_INTERRUPTED)


def _print_summary(res) -> None:  # type: ignore[no-untyped-def]
    """Print the summary as one row per cell and metric, so it reads on an 80-column terminal."""
    metrics = ("xte_rms_straight", "u_rms", "saturated_fraction")
    table = Table(title=f"{escape(res.campaign.name)}: {len(res)} runs in {res.elapsed:.1f} s")
    summary = res.summary(metrics)
    widest = max((len(w) for label in summary for w in label.split(" ")), default=4)
    table.add_column("cell", overflow="fold", min_width=min(widest, 24))
    table.add_column("metric", no_wrap=True)
    for stat in ("median", "p95", "worst"):
        table.add_column(stat, justify="right", no_wrap=True)
    for label, cell in summary.items():
        n = next(iter(cell.values())).count if cell else 0
        # The label's words (controller, each grid level, the run count) one per row beside the metrics.
        words = [*label.split(" "), f"{n} runs"]
        rows = max(len(metrics), len(words))
        for i in range(rows):
            m = metrics[i] if i < len(metrics) else ""
            s = cell.get(m)
            if not m:
                values = ("", "", "")
            elif s is None or not math.isfinite(s.median):
                values = ("-", "-", "-")
            else:
                values = (fmt(s.median), fmt(s.p95), fmt(s.worst))
            word = escape(words[i]) if i < len(words) else ""
            table.add_row(word, m, *values, end_section=i == rows - 1)
    console.print(table)


@campaign_app.command("resimulate")
def resimulate_cmd(
    file: Annotated[Path, typer.Argument(help="The campaign file (TOML).")],
    run_number: Annotated[int, typer.Argument(metavar="RUN", help="The run number (runs.csv's run column).")],
    out: Annotated[
        Path | None, typer.Option("--out", help="Output directory (default: blucy-campaign/NAME/run-RUN).")
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Write into a non-empty output directory.")
    ] = False,
    no_plots: NoPlotsOpt = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the metrics as JSON on stdout.")] = False,
    debug: DebugOpt = False,
) -> None:
    """Fly one run of a campaign again with its full log; write its files, figures and metrics."""
    with handle_errors(debug):
        from blucy import _core
        from blucy.campaign import load_campaign
        from blucy.cli.runner import run_and_write
        from blucy.cli.simulate import standard_figures
        from blucy.errors import ParameterError

        c = load_campaign(file)
        plan = c.plan()
        if not 0 <= run_number < len(plan):
            raise ParameterError(f"must be a run number in 0..{len(plan) - 1}, got {run_number}", field="RUN")
        spec = plan[run_number]
        label = f"run {spec.run}"
        veh = _core.Vehicle.from_toml(c.vehicle_toml)
        run_and_write(
            [(label, c.run_config(spec))],
            c.mission,
            veh,
            out_dir=out or _default_out(c.name) / f"run-{run_number}",
            overwrite=overwrite,
            figures=None if no_plots else (lambda results: standard_figures(results, c.mission)),
            json_out=json_out,
            title=escape(f"{c.name}: run {spec.run} ({c.cell_label(spec.cell)}, replicate {spec.replicate})"),
        )


@campaign_app.command("show")
def show(
    file: Annotated[Path, typer.Argument(help="The campaign file (TOML).")],
    debug: DebugOpt = False,
) -> None:
    """Validate a campaign file and print its factors, cells and number of runs (nothing is run)."""
    with handle_errors(debug):
        from blucy.campaign import load_campaign

        c = load_campaign(file)
        table = Table(title=f"{escape(c.name)}: {c.n_cells} cells x {c.runs_per_cell} runs = {c.n_runs} runs")
        for col in ("factor", "key", "varies as"):
            table.add_column(col)
        for f in c.factors:
            table.add_row(escape(f.name), escape(f.key), escape(f"{f.kind} {list(f.values)}"))
        console.print(table)
        console.print(
            f"controllers: {', '.join(c.controllers)}; sampling: {c.sampling}; seed {c.seed}; "
            f"mission {escape(c.mission.name)} ({len(c.mission.waypoints)} waypoints)"
        )


@campaign_app.command("template")
def template() -> None:
    """Print a commented campaign file to start from."""
    from blucy.campaign import campaign_template

    sys.stdout.write(campaign_template())


@campaign_app.command("bench")
def bench(
    runs: Annotated[int, typer.Option("--runs", "-n", min=1, help="Case 2 runs per engine.")] = 1000,
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="Dask worker processes (default: one per core).")
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the timings as JSON on stdout.")] = False,
    debug: DebugOpt = False,
) -> None:
    """Time the same Case 2 campaign (random disturbance phase) on the local and the Dask engine.

    Reports each engine's wall time, the Dask engine's time relative to the local one and its overhead per
    run, and checks that both engines stored the same metrics bit for bit.
    """
    with handle_errors(debug):
        from blucy.campaign.bench import compare_engines

        result = compare_engines(runs, workers=workers)
        if json_out:
            sys.stdout.write(_json.dumps(result, indent=2) + "\n")
            return
        table = Table(title=f"campaign engines: {runs} Case 2 runs of the paper's survey")
        for col in ("engine", "wall [s]", "per run [ms]", "vs local"):
            table.add_column(col, justify="left" if col == "engine" else "right")
        local = result["local_s"]
        for name, key in (
            ("local (rayon)", "local_s"),
            ("dask (cluster running)", "dask_s"),
            ("dask (incl. LocalCluster start)", "dask_with_start_s"),
        ):
            t = result[key]
            table.add_row(name, f"{t:.2f}", f"{1e3 * t / runs:.2f}", f"{t / local:.2f}x")
        console.print(table)
        console.print(
            f"Dask overhead per run: {1e3 * result['overhead_per_run_s']:.3f} ms; "
            f"per-run metrics identical: {result['identical']}"
        )
