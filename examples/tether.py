"""The controllers on the survey with the fibre-optic tether, in still water and in a cross current.

NAISMC, its ablations (without the RBF network, without the disturbance observer), ISMC, FEL and PID
fly the paper's survey (Case 1: the nominal plant, so the tether is the only thing the design model does
not know) on the default cable from the surface above the first waypoint, in still water and in a
current of 0.2 m/s towards 90 degrees (east), and each again without the tether (the values in
brackets). Prints one Markdown table per sea (the tables of docs/tether.md) and writes the tether
figure and the path with the cable's shape for NAISMC.

python examples/tether.py [--duration 300] [--out example-out]
"""

from __future__ import annotations

import numpy as np
from _common import options

import blucy
from blucy import plots, plots_tether
from blucy.config import apply_overrides, config_from_toml

#: (label, controller kind, extra [controller] TOML)
CONTROLLERS = (
    ("NAISMC", "naismc", ""),
    ("NAISMC without network", "naismc", "[controller.naismc]\nuse_network = false\n"),
    ("NAISMC without observer", "naismc", "[controller.naismc]\nuse_observer = false\n"),
    ("ISMC", "ismc", ""),
    ("FEL", "fel", ""),
    ("PID", "pid", ""),
)
#: The seas: still water, and a steady current of 0.2 m/s flowing east.
SEAS = (("still water", None), ("current 0.2 m/s towards 90°", (0.2, 90.0)))
#: The estimate is compared with the tether after the dive and the first learning.
SETTLE = 60.0


def estimate_vs_tether(res: blucy.SimulationResult, free: blucy.SimulationResult) -> list[str]:
    """The estimate against the tether's wrench in u, w, r after the first 60 s.

    Per channel: the correlation and RMS difference of the estimate and the tether's wrench (the estimate
    also carries the design model's own error and, in a current, the current's effect), then the
    correlation of the tether's wrench with the tether's share of the estimate (the estimate minus that
    of the same run without the tether).
    """
    n = min(len(res.t), len(free.t))
    keep = res.t[:n] >= SETTLE
    cells = []
    for j in range(3):
        d, e = res.d_tether[:n][keep, j], res.estimate[:n][keep, j]
        share = e - free.estimate[:n][keep, j]
        if np.std(e) == 0.0 or np.std(d) == 0.0:
            cells.append("-")
            continue
        corr = float(np.corrcoef(d, e)[0, 1])
        rms = float(np.sqrt(np.mean((e - d) ** 2)))
        corr_share = float(np.corrcoef(d, share)[0, 1])
        cells.append(f"{corr:.2f} / {rms:.2g} / {corr_share:.2f}")
    return cells


def row(label: str, res: blucy.SimulationResult, free: blucy.SimulationResult) -> str:
    """One table row: the tethered run's metrics, those of the same run without the tether in brackets."""
    m, f = res.metrics(), free.metrics()

    def both(name: str, fmt: str, scale: float = 1.0) -> str:
        return f"{scale * m[name]:{fmt}} ({scale * f[name]:{fmt}})"

    force = np.linalg.norm(res.tether_force, axis=1)
    cells = [
        label,
        f"{res.status.kind} ({res.status.time:.0f} s)",
        both("xte_rms_straight", ".3f"),
        both("xte_max_turn", ".3f"),
        both("depth_rms", ".3f"),
        both("u_rms", ".2g"),
        both("w_rms", ".2g"),
        both("r_rms", ".2g"),
        both("saturated_fraction", ".2f", 100.0),
        f"{force.mean():.2f} / {force.max():.1f}",
        *estimate_vs_tether(res, free),
    ]
    return "| " + " | ".join(cells) + " |"


HEADER = (
    "| controller | status | cross-track RMS straight [m] | cross-track max in turns [m] | depth RMS [m] "
    "| u RMS [m/s] | w RMS [m/s] | r RMS [rad/s] | saturated [%] | tether pull mean / max [N] "
    "| u: corr / RMS [m/s²] / share corr | w: corr / RMS [m/s²] / share corr "
    "| r: corr / RMS [rad/s²] / share corr |"
)

args = options(__doc__)
for sea, current in SEAS:
    print(f"\n{sea}\n\n{HEADER}\n" + "|---" * HEADER.count(" | ") + "|---|")
    for label, kind, extra in CONTROLLERS:
        base = config_from_toml(extra) if extra else blucy.config.case_config(1)
        cfg = apply_overrides(base, controller=kind, current=current, duration=args.duration)
        res = blucy.simulate(config=apply_overrides(cfg, tether=True), label=label)
        free = blucy.simulate(config=cfg, label=label)
        print(row(label, res, free), flush=True)
        if kind == "naismc" and not extra:
            name = "still" if current is None else "current"
            plots.save(plots_tether.tether([res]), args.out / f"tether_{name}.png")
            plots.save(plots.path([res], res.mission), args.out / f"tether_path_{name}.png")
