"""blucy: simulation and neuro-adaptive integral sliding mode control of Blucy, an underactuated ROV/AUV.

The numerical core is Rust (``blucy._core``); this package holds missions, configuration helpers,
results, plots and the ``blucy`` command line.

Examples
--------
>>> import blucy
>>> mission = blucy.bundled_mission("paper_survey")
>>> result = blucy.simulate(mission, case=1)  # doctest: +SKIP
>>> result.metrics()["xte_rms_straight"]  # doctest: +SKIP
"""

from __future__ import annotations

from blucy import _startup

_startup.command_environment()
_startup.quiet_interrupts_while_importing()

from blucy._core import Config, Vehicle  # noqa: E402
from blucy._core import __version__ as __version__  # noqa: E402
from blucy.config import apply_overrides, case_config, load_config, load_vehicle  # noqa: E402
from blucy.errors import BlucyError, ConfigError, MissionError, ParameterError, SimulationError  # noqa: E402
from blucy.mission import Leg, Mission, Origin, bundled_mission  # noqa: E402
from blucy.montecarlo import MetricSummary, MonteCarloResult, montecarlo  # noqa: E402
from blucy.results import SimulationResult, Status  # noqa: E402
from blucy.simulation import simulate  # noqa: E402

_startup.import_done()

__all__ = [
    "BlucyError",
    "Config",
    "ConfigError",
    "Leg",
    "MetricSummary",
    "Mission",
    "MissionError",
    "MonteCarloResult",
    "Origin",
    "ParameterError",
    "SimulationError",
    "SimulationResult",
    "Status",
    "Vehicle",
    "apply_overrides",
    "bundled_mission",
    "case_config",
    "load_config",
    "load_vehicle",
    "montecarlo",
    "simulate",
]
