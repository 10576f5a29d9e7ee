"""blucy: simulation and neuro-adaptive integral sliding mode control of Blucy, an underactuated ROV/AUV.

The numerical core is Rust (``blucy._core``); this package holds missions, configuration helpers,
results, plots and the ``blucy`` command line.

Examples
--------
>>> import blucy
>>> mission = blucy.bundled_mission("paper_survey")
>>> result = blucy.simulate(mission, case=1)  # doctest: +SKIP
>>> result.metrics()["cross_track_rms_straight"]  # doctest: +SKIP
"""

from __future__ import annotations

from blucy._core import Vehicle
from blucy._core import __version__ as __version__
from blucy.errors import BlucyError, ConfigError, MissionError, ParameterError, SimulationError
from blucy.mission import Leg, Mission, Origin, bundled_mission

__all__ = [
    "BlucyError",
    "ConfigError",
    "Leg",
    "Mission",
    "MissionError",
    "Origin",
    "ParameterError",
    "SimulationError",
    "Vehicle",
    "bundled_mission",
]
