"""A command imports what it uses: ``blucy simulate --no-plots`` loads neither matplotlib nor the figure
workers' multiprocessing, nor another command's module; with figures matplotlib is loaded where they are
drawn."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

_PROBE = """
import json, sys
from blucy.cli import main
sys.argv = ["blucy", *sys.argv[1:]]
try:
    main()
except SystemExit as stop:
    code = stop.code
else:
    code = 0
print(json.dumps({"code": code, "modules": sorted(sys.modules)}), file=sys.__stderr__)
"""

_OTHER_COMMANDS = ("blucy.cli.compare", "blucy.cli.bench", "blucy.cli.montecarlo", "blucy.cli.campaign")


def _modules(tmp_path: Path, *args: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, *args, "--out", str(tmp_path / "out"), "--duration", "5"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    report = json.loads(out.stderr.strip().splitlines()[-1])
    assert report["code"] in (0, 4), out.stderr  # 4: the short run reached its time limit
    return set(report["modules"])


def test_simulate_without_figures_imports_no_plotting(tmp_path):
    mods = _modules(tmp_path, "simulate", "--no-plots")
    assert "blucy.cli.simulate" in mods and "blucy.export" in mods  # it ran and wrote its maps
    for name in ("matplotlib", "multiprocessing", "blucy.figure_files", "blucy.plots", *_OTHER_COMMANDS):
        assert name not in mods, name


def test_simulate_with_figures_imports_matplotlib_where_it_draws(tmp_path):
    from blucy.figure_files import can_fork

    mods = _modules(tmp_path, "simulate")
    assert "blucy.figure_files" in mods
    assert (tmp_path / "out" / "states.png").stat().st_size > 0
    if can_fork():
        # The figures are drawn by a process forked before the runs, which imports matplotlib while
        # they go; the command itself does not.
        assert not {"matplotlib", "blucy.plots", "blucy.plot_layout"} & mods
    else:
        assert {"matplotlib", "blucy.plots", "blucy.plot_layout"} <= mods
    assert not mods & set(_OTHER_COMMANDS)


def _openblas_threads(argv0: str, env_value: str | None) -> str:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if env_value is not None:
        env["OPENBLAS_NUM_THREADS"] = env_value
    probe = (
        f"import os, sys; sys.argv = [{argv0!r}]; import blucy; print(os.environ.get('OPENBLAS_NUM_THREADS'))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_the_command_asks_openblas_for_one_thread_unless_told_otherwise():
    assert _openblas_threads("blucy", None) == "1"
    assert _openblas_threads("blucy", "3") == "3"  # the user's setting wins
    assert _openblas_threads("my_script.py", None) == "None"  # a library import leaves numpy alone


def test_only_simulate_with_figures_forks_its_figure_process_as_it_starts():
    from blucy._startup import _draws_figures

    assert _draws_figures(["blucy", "simulate"])
    assert _draws_figures(["-m", "simulate", "--case", "1", "--out", "x"])
    for argv in (
        ["blucy"],
        ["blucy", "simulate", "--no-plots"],
        ["blucy", "simulate", "--help"],
        ["blucy", "compare"],
        ["blucy", "--help", "simulate"],
    ):
        assert not _draws_figures(argv), argv


def _processes_naming(marker: str) -> list[int]:
    """Processes whose command line holds ``marker`` (Linux)."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and marker.encode() in (entry / "cmdline").read_bytes():
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def test_simulate_draws_in_its_early_figure_process_what_a_late_one_draws(tmp_path):
    from blucy.figure_files import can_fork

    early = tmp_path / "early"
    out = subprocess.run(
        [sys.executable, "-m", "blucy", "simulate", "--out", str(early), "--duration", "5"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode in (0, 4), out.stderr
    _modules(tmp_path, "simulate")  # the probe: not the command itself, so its figure process is forked late
    pngs = sorted(p.name for p in early.glob("*.png"))
    assert "states.png" in pngs and "path.png" in pngs
    for name in pngs:
        assert (early / name).read_bytes() == (tmp_path / "out" / name).read_bytes(), name
    if can_fork():
        assert not _processes_naming(str(early))


def test_simulate_refusing_its_input_leaves_no_figure_process(tmp_path):
    marker = str(tmp_path / "refused")
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "blucy",
            "simulate",
            "--out",
            marker,
            "--mission",
            str(tmp_path / "none.toml"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 2, out.stderr
    assert not _processes_naming(marker)
