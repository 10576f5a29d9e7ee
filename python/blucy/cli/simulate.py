"""``blucy simulate``: the paper's survey (Case 1 and Case 2 with NAISMC), its files, figures and table."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from blucy.cli.common import (
    CaseOpt,
    ConfigOpt,
    ControllerChoice,
    CurrentOpt,
    DebugOpt,
    DecimationOpt,
    DtOpt,
    DurationOpt,
    FailThrusterOpt,
    GuidanceLawOpt,
    GuidanceOpt,
    JsonOpt,
    MissionOpt,
    NoPlotsOpt,
    OutOpt,
    OverwriteOpt,
    SeedOpt,
    SensorsOpt,
    TetherOpt,
    VehicleOpt,
    WavesOpt,
    handle_errors,
)
from blucy.cli.runner import base_configs, overrides, run_and_write
from blucy.config import apply_overrides
from blucy.plot_sets import standard_figures
from blucy.simulation import as_mission, as_vehicle

__all__ = ["simulate", "standard_figures"]


def simulate(
    case: CaseOpt = None,
    mission: MissionOpt = None,
    vehicle: VehicleOpt = None,
    config: ConfigOpt = None,
    controller: Annotated[
        ControllerChoice | None, typer.Option("--controller", help="Controller (default: naismc).")
    ] = None,
    guidance: GuidanceLawOpt = None,
    guidance_mode: GuidanceOpt = None,
    dt: DtOpt = None,
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    sensors: SensorsOpt = None,
    out: OutOpt = Path("blucy-out"),
    no_plots: NoPlotsOpt = False,
    json_out: JsonOpt = False,
    overwrite: OverwriteOpt = False,
    fail_thruster: FailThrusterOpt = None,
    decimation: DecimationOpt = None,
    current: CurrentOpt = None,
    waves: WavesOpt = None,
    tether: TetherOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Run the paper's survey (Case 1 and Case 2 with NAISMC) and write figures, logs and metrics.

    Exit status 0 when every run completed or reached its time limit, 2 for bad input, 3 when a run
    diverged (its files are written), 130 after Ctrl-C (what was finished is written). The metrics and
    their units are explained in docs/metrics.md, the scenarios in docs/scenarios.md.
    """
    with handle_errors(debug):
        mis = as_mission(mission)
        veh = as_vehicle(vehicle)
        shared = overrides(
            guidance,
            guidance_mode,
            dt,
            duration,
            seed,
            fail_thruster,
            decimation,
            current=current,
            waves=waves,
            tether=tether,
        )
        controller_kind = controller.value if controller else None
        suite = sensors.value if sensors else None
        jobs = [
            (label, apply_overrides(cfg, controller=controller_kind, sensors=suite, **shared))
            for label, cfg in base_configs(config, case)
        ]

        run_and_write(
            jobs,
            mis,
            veh,
            out_dir=out,
            overwrite=overwrite,
            figures=None if no_plots else functools.partial(standard_figures, mis=mis),
            json_out=json_out,
            title=f"{escape(mis.name)}: metrics",
        )
