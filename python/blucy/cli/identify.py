"""``blucy trials`` and ``blucy identify``: from identification manoeuvres to a vehicle file.

``blucy trials`` flies the standard open-loop manoeuvres on a vehicle and writes their logs;
``blucy identify LOG...`` fits the plant's added mass, damping, ``B - W``, ``W BG`` and thrust scales to
logs (blucy's own, or any CSV with ``--columns MAP``) and writes a vehicle file whose comments give each
estimate's standard error, with figures of the fit and of a held-out manoeuvre.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.markup import escape
from rich.table import Table

from blucy.cli.common import DebugOpt, err, fmt, handle_errors, prepare_out
from blucy.cli.common import out as console

__all__ = ["identify_cmd", "trials_cmd"]


def trials_cmd(
    vehicle: Annotated[
        Path | None, typer.Option("--vehicle", help="Vehicle TOML file (default: Blucy-class).")
    ] = None,
    manoeuvres: Annotated[
        str, typer.Option("--manoeuvres", help="Comma-separated: surge, heave, yaw, sway, pitch, coast.")
    ] = "surge,heave,yaw,sway,pitch,coast",
    amplitude: Annotated[
        float, typer.Option("--amplitude", help="Scale of the rpm commands, in (0, 1].")
    ] = 1.0,
    dt: Annotated[float, typer.Option("--dt", help="Plant step and log interval (s).")] = 0.05,
    sensors: Annotated[
        str,
        typer.Option(
            "--sensors",
            help="What the logs record: ideal (the true motion) or typical (the navigation filter's "
            "estimate from DVL, AHRS, pressure sensor and USBL; docs/navigation.md).",
        ),
    ] = "ideal",
    seed: Annotated[
        int, typer.Option("--seed", help="Seed of the sensor noise (with --sensors typical).")
    ] = 0,
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path("blucy-trials"),
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Write into a non-empty output directory.")
    ] = False,
    debug: DebugOpt = False,
) -> None:
    """Fly identification manoeuvres open loop and write their logs (trial_NAME.csv and .npz)."""
    with handle_errors(debug):
        from blucy.identify import fly_trials
        from blucy.simulation import as_vehicle

        veh = as_vehicle(vehicle)
        names = [n.strip() for n in manoeuvres.split(",") if n.strip()]
        prepare_out(out, overwrite)
        logs = fly_trials(veh, names, dt=dt, amplitude=amplitude, sensors=sensors, seed=seed)
        table = Table(title=f"{len(logs)} trials")
        for col in ("manoeuvre", "duration [s]", "excites", "file"):
            table.add_column(col)
        for log in logs:
            log.to_csv(out / f"trial_{log.name}.csv")
            log.to_npz(out / f"trial_{log.name}.npz")
            table.add_row(log.name, f"{log.t[-1]:.0f}", log.meta.get("excites", ""), f"trial_{log.name}.csv")
        (out / "vehicle.toml").write_text(veh.to_toml(), encoding="utf-8")
        console.print(table)
        console.print(f"wrote {2 * len(logs) + 1} files to [bold]{escape(str(out))}[/]")


def identify_cmd(
    logs: Annotated[list[Path], typer.Argument(help="Trial logs (.csv or .npz).")],
    out: Annotated[Path, typer.Option("--out", help="The identified vehicle file to write.")] = Path(
        "vehicle.toml"
    ),
    prior: Annotated[
        Path | None, typer.Option("--prior", help="Prior vehicle (default: Blucy-class).")
    ] = None,
    columns: Annotated[
        Path | None, typer.Option("--columns", help="Column map (TOML) for logs from elsewhere.")
    ] = None,
    holdout: Annotated[
        str | None,
        typer.Option("--holdout", help="Log (file stem) kept out of the fit and predicted instead."),
    ] = None,
    report: Annotated[
        Path | None, typer.Option("--report", help="Directory for the figures of the fit.")
    ] = None,
    window: Annotated[
        float, typer.Option("--window", help="Smoothing window of the accelerations (s).")
    ] = 0.25,
    delays: Annotated[
        str,
        typer.Option(
            "--delays",
            metavar="estimate|LINEAR,ANGULAR",
            help=(
                "How late the logs report the linear and the angular velocities against the shaft speeds:"
                " estimate (fitted with the parameters) or two values in seconds, e.g. 0,0 for the logs'"
                " times as they are."
            ),
        ),
    ] = "estimate",
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace an existing --out file.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the estimates as JSON on stdout.")] = False,
    debug: DebugOpt = False,
) -> None:
    """Identify a vehicle's model from trial logs; write it as a commented vehicle file."""
    with handle_errors(debug):
        from blucy._io import atomic_write_text
        from blucy.errors import ParameterError
        from blucy.identify import identify, prediction_error
        from blucy.identify.logs import read_log
        from blucy.identify.report import plot_estimates, plot_prediction
        from blucy.simulation import as_vehicle

        if out.exists() and not overwrite:
            raise ParameterError("exists: --overwrite to replace it", field=str(out))
        read = [read_log(p, columns) for p in logs]
        held = [lg for lg in read if lg.name == holdout]
        if holdout is not None and not held:
            raise ParameterError(
                f"no log named {holdout!r} (logs: {', '.join(lg.name for lg in read)})", field="--holdout"
            )
        fit_logs = [lg for lg in read if lg.name != holdout]
        res = identify(fit_logs, as_vehicle(prior), window=window, delays=_delays(delays))
        atomic_write_text(out, res.to_toml())
        pred = {lg.name: prediction_error(res.vehicle, lg) for lg in held}
        if report is not None:
            import matplotlib.pyplot as plt

            report.mkdir(parents=True, exist_ok=True)
            plt.close(plot_estimates(res, report / "estimates.png"))
            for lg in held or fit_logs:
                if np.isfinite(lg.rpm_cmd).all():
                    plt.close(plot_prediction(res, lg, report / f"prediction_{lg.name}.png"))
        if json_out:
            doc = {
                "estimates": res.table(),
                "rms_residual": res.rms_residual,
                "rms_residual_prior": res.cost_prior,
                "held_out_nrmse": pred,
            }
            sys.stdout.write(json.dumps(doc, indent=2, default=lambda v: None) + "\n")
            return
        table = Table(title=f"identified from {len(fit_logs)} logs ({res.extra['samples']} samples)")
        for col in ("parameter", "prior", "estimate", "std error", ""):
            table.add_column(col, justify="left" if col in ("parameter", "") else "right")
        for e in res.estimates:
            table.add_row(
                e.name,
                fmt(e.prior),
                fmt(e.value),
                fmt(e.std_error) if e.identified else "-",
                "" if e.identified else "not identified (prior kept)",
            )
        console.print(table)
        console.print(f"weighted residual RMS {fmt(res.rms_residual)} (prior {fmt(res.cost_prior)})")
        for name, errs in pred.items():
            shown = ", ".join(f"{k} {100 * v:.1f} %" for k, v in errs.items() if math.isfinite(v))
            console.print(f"held-out {escape(name)}: velocity NRMSE {shown}")
        console.print(f"wrote [bold]{escape(str(out))}[/]")
        if not any(e.identified for e in res.estimates):
            err.print("[bold yellow]warning[/]: the logs determined no parameter; the prior is kept")


def _delays(text: str) -> str | tuple[float, float]:
    """``--delays``: ``estimate`` or ``LINEAR,ANGULAR`` in seconds."""
    from blucy.errors import ParameterError

    if text.strip() == "estimate":
        return "estimate"
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        lin, ang = (float(p) for p in parts)
    except ValueError:
        raise ParameterError(
            f"must be estimate or LINEAR,ANGULAR in seconds, not {text!r}", field="--delays"
        ) from None
    return (lin, ang)  # identify() checks the values (finite) and names the field
