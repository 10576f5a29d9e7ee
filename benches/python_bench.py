"""Python-side measurements of blucy (the script form of ``blucy bench``).

Times ``blucy.simulate`` of Case 1 end to end, its scaling with mission length (1e4 to 1e6 plant steps)
and log decimation (time, log nbytes, peak RSS, fitted growth exponents), the ratio to plain-Python
loops, and optionally the Monte Carlo speed-up on all cores over one thread.

Usage::

    python benches/python_bench.py             # full table (about a minute)
    python benches/python_bench.py --quick     # up to 1e5 steps
    python benches/python_bench.py --montecarlo 200 --json
"""

from __future__ import annotations

import argparse
import json
import sys

from blucy.bench import format_report, run_bench


def main(argv: list[str] | None = None) -> int:
    """Run the measurements and print a table (or JSON).

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="scaling up to 1e5 steps only")
    parser.add_argument("--montecarlo", type=int, default=0, metavar="N", help="also time N Case 2 runs")
    parser.add_argument("--python-steps", type=int, default=None, help="steps of the plain-Python loops")
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    report = run_bench(quick=args.quick, montecarlo_runs=args.montecarlo, python_steps=args.python_steps)
    if args.json:
        sys.stdout.write(json.dumps(report, indent=2, allow_nan=True) + "\n")
        return 0
    rows = format_report(report)
    width = max(len(r[0]) for r in rows)
    vwidth = max(len(r[1]) for r in rows)
    for name, value, note in rows:
        sys.stdout.write(f"{name:<{width}}  {value:>{vwidth}}  {note}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
