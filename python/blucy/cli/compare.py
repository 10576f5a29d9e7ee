"""``blucy compare``: several controllers on one scenario, one table and one comparison figure."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from blucy.cli.common import (
    ConfigOpt,
    CurrentOpt,
    DebugOpt,
    DtOpt,
    DurationOpt,
    FailThrusterOpt,
    GuidanceLawOpt,
    GuidanceOpt,
    JsonOpt,
    MissionOpt,
    NoPlotsOpt,
    OneCase,
    OutOpt,
    OverwriteOpt,
    SeedOpt,
    TetherOpt,
    VehicleOpt,
    WavesOpt,
    handle_errors,
)
from blucy.cli.runner import Figures, overrides, run_and_write
from blucy.config import SENSOR_SUITES, apply_overrides, case_config, load_config, with_case_scenario
from blucy.errors import BlucyError
from blucy.results import SimulationResult
from blucy.simulation import as_mission, as_vehicle

__all__ = ["compare"]


def compare(
    case: Annotated[OneCase, typer.Option("--case", help="Scenario: 1, 2 or 3 (at sea).")] = OneCase.one,
    controllers: Annotated[
        str, typer.Option("--controllers", help="Comma-separated controllers to compare.")
    ] = "naismc,ismc,fel,pid",
    sensors: Annotated[
        str,
        typer.Option(
            "--sensors",
            help=(
                "Comma-separated navigation for every controller: ideal (the true state), typical (the"
                " navigation filter on the typical sensors, docs/navigation.md), or both: ideal,typical."
            ),
        ),
    ] = "",
    mission: MissionOpt = None,
    vehicle: VehicleOpt = None,
    config: ConfigOpt = None,
    guidance: GuidanceLawOpt = None,
    guidance_mode: GuidanceOpt = None,
    dt: DtOpt = None,
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = Path("blucy-compare"),
    no_plots: NoPlotsOpt = False,
    json_out: JsonOpt = False,
    overwrite: OverwriteOpt = False,
    fail_thruster: FailThrusterOpt = None,
    current: CurrentOpt = None,
    waves: WavesOpt = None,
    tether: TetherOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Run several controllers on one scenario; print one table and plot one comparison.

    Exit statuses as for 'blucy simulate' (3 when a controller's run diverged, 130 after Ctrl-C).
    """
    with handle_errors(debug):
        kinds = [k.strip() for k in controllers.split(",") if k.strip()]
        if not kinds:
            raise BlucyError("no controller given", field="--controllers")
        mis = as_mission(mission)
        veh = as_vehicle(vehicle)
        shared = overrides(
            guidance,
            guidance_mode,
            dt,
            duration,
            seed,
            fail_thruster,
            current=current,
            waves=waves,
            tether=tether,
        )
        base = load_config(config) if config else case_config(int(case.value))
        if config:
            base = with_case_scenario(base, int(case.value))
        suites = [s.strip() for s in sensors.split(",") if s.strip()] or [None]
        for suite in suites:
            if suite not in (None, *SENSOR_SUITES):
                raise BlucyError(f"{suite!r} is not one of {', '.join(SENSOR_SUITES)}", field="--sensors")
        jobs = [
            (
                kind if len(suites) == 1 else f"{kind} ({suite})",
                apply_overrides(base, controller=kind, sensors=suite, **shared),
            )
            for kind in kinds
            for suite in suites
        ]

        def figures(results: list[SimulationResult]) -> Figures:
            from blucy import plots

            return [("comparison", lambda: plots.comparison(results, mis))]

        run_and_write(
            jobs,
            mis,
            veh,
            out_dir=out,
            overwrite=overwrite,
            figures=None if no_plots else figures,
            json_out=json_out,
            title=f"{escape(mis.name)}, Case {case.value}: controllers",
        )
