"""Reference runs: whether a change of the code changed the results, and by more than round-off.

A speed change of the core should leave every run's results alone. This tool runs nineteen missions
(Cases 1, 2 and 3 with each controller, a current, waves, three thruster failures, the paper's guidance,
the tether) and compares their statuses, step counts, metrics and per-leg metrics with those of another
tree::

    python scripts/reference_runs.py save base.json        # on the tree before the change
    python scripts/reference_runs.py spread spread.json    # once, on the same tree
    python scripts/reference_runs.py compare base.json spread.json   # on the tree after it

``spread`` measures how sensitive each run is to round-off: the same runs with one input moved by one unit
in the last place (the guidance's speed and look-ahead, the vehicle's mass and buoyancy), and, per metric,
the largest change that gives. A change of the code that alters the last bits of one operation perturbs the
runs the same way, so its differences should be of that size: in Cases 1 and 2 about 1e-10 absolute, in
Case 3 (noisy sensors, a navigation filter and a random current, chaotic at that level) up to a few 1e-3.

``compare`` exits with status 1 when a run's status or step count changed (beyond what the spread saw), or
when a metric moved by more than 1e-9 relative and, given a spread file, by more than ten times its
round-off spread. It prints the worst relative difference and the worst ratio of difference to spread.
"""

from __future__ import annotations

import json
import math
import re
import sys
from typing import Any

import blucy
from blucy._core import Config, Vehicle
from blucy.config import apply_overrides, case_config, parse_current, parse_thruster_failure, parse_waves

#: Relative difference below which a metric counts as unchanged whatever its spread.
REL_TOL = 1e-9
#: How many times its round-off spread a metric may move.
SPREAD_FACTOR = 10.0
#: The inputs moved by one ulp to measure the spread: ``(table, key)``; ``vehicle`` is the vehicle file.
PERTURBED = (("guidance", "u_d"), ("guidance", "lookahead"), ("vehicle", "mass"), ("vehicle", "buoyancy"))


def runs() -> dict[str, Config]:
    """The reference runs by name.

    Returns
    -------
    dict of str to Config
        Nineteen configurations on the bundled survey.
    """
    out = {}
    for case in (1, 2, 3):
        for ctl in ("naismc", "ismc", "pid", "fel"):
            out[f"case{case}_{ctl}"] = apply_overrides(case_config(case), controller=ctl)
    fail = parse_thruster_failure
    out["case2_current"] = apply_overrides(case_config(2), current=parse_current("0.2@90"))
    out["case1_waves"] = apply_overrides(case_config(1), waves=parse_waves("0.5,5,30"))
    out["case1_dead"] = apply_overrides(case_config(1), thruster_failures=[fail("1@200")])
    out["case1_stuck"] = apply_overrides(case_config(1), thruster_failures=[fail("3@150:stuck=500")])
    out["case1_two"] = apply_overrides(case_config(1), thruster_failures=[fail("1@100"), fail("2@120")])
    out["case1_paper"] = apply_overrides(case_config(1), guidance_mode="target")
    out["case2_tether"] = apply_overrides(case_config(2), tether=True)
    return out


def _ulp_up(text: str, table: str | None, key: str) -> str:
    """``text`` (TOML) with ``key`` (in ``[table]``, or at the top) moved up by one ulp."""
    scope = rf"\[{re.escape(table)}\][^\[]*?\n" if table else r"^"
    match = re.search(rf"({scope}{re.escape(key)} = )([0-9.eE+-]+)", text, re.S | re.M)
    if match is None:
        raise KeyError(f"{table or 'vehicle'}.{key} not found")
    value = math.nextafter(float(match.group(2)), math.inf)
    return text[: match.start(2)] + repr(value) + text[match.end(2) :]


def measure(perturbed: tuple[str, str] | None = None) -> dict[str, Any]:
    """Run every reference run (with one input moved by one ulp if ``perturbed``).

    Parameters
    ----------
    perturbed : (str, str), optional
        ``(table, key)`` of :data:`PERTURBED`.

    Returns
    -------
    dict
        Per run: ``status``, ``steps`` and ``metrics`` (the run's and its legs', ``leg{k}_{name}``).
    """
    vehicle = None
    if perturbed is not None and perturbed[0] == "vehicle":
        vehicle = Vehicle.from_toml(_ulp_up(Vehicle.default_toml(), None, perturbed[1]))
    out = {}
    for name, config in runs().items():
        if perturbed is not None and perturbed[0] != "vehicle":
            config = Config.from_toml(_ulp_up(config.to_toml(), *perturbed))
        res = blucy.simulate(config=config, vehicle=vehicle)
        metrics = {k: float(v) for k, v in res.metrics().items() if isinstance(v, (int, float))}
        for k, leg in enumerate(res.legs()):
            metrics.update({f"leg{k}_{n}": float(v) for n, v in leg.items() if isinstance(v, (int, float))})
        out[name] = {"status": str(res.status), "steps": len(res), "metrics": metrics}
    return out


def spread() -> dict[str, Any]:
    """Each run's round-off sensitivity: the largest change of each metric over :data:`PERTURBED`.

    Returns
    -------
    dict
        Per run: ``steps`` (largest change of the step count), ``status`` (the other statuses seen) and
        ``metrics`` (largest absolute change).
    """
    base = measure()
    out: dict[str, Any] = {name: {"steps": 0, "status": [], "metrics": {}} for name in base}
    for perturbed in PERTURBED:
        for name, moved in measure(perturbed).items():
            b, o = base[name], out[name]
            o["steps"] = max(o["steps"], abs(moved["steps"] - b["steps"]))
            if moved["status"] != b["status"] and moved["status"] not in o["status"]:
                o["status"].append(moved["status"])
            for k, v in b["metrics"].items():
                w = moved["metrics"].get(k, math.nan)
                d = 0.0 if math.isnan(v) and math.isnan(w) else abs(w - v)
                o["metrics"][k] = max(o["metrics"].get(k, 0.0), d)
    return out


def compare(base: dict[str, Any], now: dict[str, Any], sens: dict[str, Any] | None) -> int:
    """Print the differences of ``now`` from ``base``; the number of problems.

    Parameters
    ----------
    base, now : dict
        Results of :func:`measure` on two trees.
    sens : dict, optional
        The :func:`spread` of the ``base`` tree.

    Returns
    -------
    int
        Runs whose status or step count changed plus metrics that moved too far.
    """
    bad, worst, worst_ratio, where = 0, 0.0, 0.0, ""
    for name, b in base.items():
        n = now[name]
        s = sens[name] if sens else {"steps": 0, "status": [], "metrics": {}}
        status_ok = n["status"] == b["status"] or n["status"] in s["status"]
        if not status_ok or abs(n["steps"] - b["steps"]) > s["steps"]:
            print(f"CHANGED {name}: {b['status']} ({b['steps']} steps) -> {n['status']} ({n['steps']} steps)")
            bad += 1
            continue
        for k, v in b["metrics"].items():
            w = n["metrics"].get(k, math.nan)
            if math.isnan(v) and math.isnan(w):
                continue
            d = abs(w - v)
            rel = d / max(abs(v), 1e-12)
            worst = max(worst, rel)
            if rel <= REL_TOL:
                continue
            if sens:
                allowed = s["metrics"].get(k, 0.0)
                ratio = d / allowed if allowed > 0 else math.inf
                if ratio > worst_ratio:
                    worst_ratio, where = ratio, f"{name}.{k}"
                if ratio <= SPREAD_FACTOR:
                    continue
            print(f"DIFF {name}.{k}: {v!r} -> {w!r} (relative {rel:.3g})")
            bad += 1
    extra = f", worst difference / spread {worst_ratio:.3g} ({where})" if sens else ""
    print(f"{len(base)} runs, worst relative difference {worst:.3g}{extra}, {bad} problems")
    return bad


def main(argv: list[str]) -> int:
    """Command line: ``save FILE``, ``spread FILE`` or ``compare BASE [SPREAD]``; the exit status."""
    if len(argv) < 2 or argv[0] not in ("save", "spread", "compare"):
        print(__doc__)
        return 2
    cmd, path = argv[0], argv[1]
    if cmd == "save":
        with open(path, "w") as f:
            json.dump(measure(), f, indent=1)
        return 0
    if cmd == "spread":
        sens = spread()
        with open(path, "w") as f:
            json.dump(sens, f, indent=1)
        for name, o in sens.items():
            print(f"{name:16s} steps +-{o['steps']}, largest metric change {max(o['metrics'].values()):.3g}")
        return 0
    with open(path) as f:
        base = json.load(f)
    sens = None
    if len(argv) > 2:
        with open(argv[2]) as f:
            sens = json.load(f)
    return 1 if compare(base, measure(), sens) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
