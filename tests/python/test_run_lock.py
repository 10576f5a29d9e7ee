"""One run per output directory for ``blucy montecarlo`` and ``blucy campaign run``: the lock that
refuses a second command aimed at a directory being written, and ``--overwrite`` that leaves exactly one
result (the previous command's files removed, the user's own files left alone)."""

from __future__ import annotations

import contextlib
import csv
import fcntl
import os
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import blucy_cli

from blucy.cli import EXIT_BAD_INPUT
from blucy.cli.outdir import LOCK, MANIFEST

MISSION = 'name = "short"\nwaypoints = [[0.0, 0.0, 2.0], [15.0, 0.0, 2.0], [15.0, 8.0, 2.0]]\n'

WITH_FACTORS = """\
name = "t"
seed = 3
runs_per_cell = 2
controllers = ["naismc"]
[base]
mission = "short.toml"
case = 2
[factors.uncertainty]
key = "scenario.uncertainty"
levels = [0.0, 0.05]
"""

WITHOUT_FACTORS = """\
name = "t"
seed = 5
runs_per_cell = 3
controllers = ["naismc"]
[base]
mission = "short.toml"
case = 2
"""


_cli = blucy_cli


@contextlib.contextmanager
def _held(out: Path) -> Iterator[None]:
    """Hold ``out`` as a running blucy command does (its lock file, exclusively)."""
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        yield
    finally:
        os.close(fd)


def _manifest(out: Path) -> set[str]:
    return {n for n in (out / MANIFEST).read_text().splitlines() if n}


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _mc(tmp_path: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    (tmp_path / "short.toml").write_text(MISSION)
    return _cli(
        "montecarlo", "--mission", "short.toml", "--threads", "1", "--out", str(out), *extra, cwd=tmp_path
    )


# ---------------------------------------------------------------------- montecarlo
def test_montecarlo_into_a_held_directory_is_refused_and_writes_nothing(tmp_path):
    out = tmp_path / "mc"
    with _held(out):
        proc = _mc(tmp_path, out, "--runs", "2", "--no-plots", "--overwrite")
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "another blucy run is writing" in proc.stderr and "--out" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert {p.name for p in out.iterdir()} <= {LOCK}


def test_montecarlo_second_run_is_refused_and_overwrite_leaves_exactly_one(tmp_path):
    out = tmp_path / "mc"
    first = _mc(tmp_path, out, "--runs", "3", "--seed", "10")
    assert first.returncode == 0, first.stderr
    names = {p.name for p in out.iterdir()}
    assert {"montecarlo.csv", "summary.json", "histograms.png", "worst_path.png"} <= names
    # Every file the study wrote is listed; the lock is gone once it finished.
    assert _manifest(out) == names - {MANIFEST}
    assert LOCK not in names
    # A second study into the same directory without --overwrite is refused and changes nothing.
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    again = _mc(tmp_path, out, "--runs", "2", "--no-plots")
    assert again.returncode == EXIT_BAD_INPUT, again.stderr
    assert "--overwrite" in again.stderr
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    # --overwrite: the new study alone (no figures of the old one), the user's own file kept.
    (out / "notes.txt").write_text("mine")
    second = _mc(tmp_path, out, "--runs", "2", "--seed", "40", "--no-plots", "--overwrite")
    assert second.returncode == 0, second.stderr
    names = {p.name for p in out.iterdir()}
    assert names == {"montecarlo.csv", "summary.json", "notes.txt", MANIFEST}, names
    assert [r["seed"] for r in _csv_rows(out / "montecarlo.csv")] == ["40", "41"]
    assert _manifest(out) == {"montecarlo.csv", "summary.json"}


def test_montecarlo_unknown_worst_by_is_refused_before_anything_runs(tmp_path):
    out = tmp_path / "mc"
    proc = _mc(tmp_path, out, "--runs", "2", "--worst-by", "nonsense")
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "--worst-by" in proc.stderr and "nonsense" in proc.stderr
    assert not out.exists()


# ---------------------------------------------------------------------- campaign
def _campaign(tmp_path: Path, body: str, name: str) -> str:
    (tmp_path / "short.toml").write_text(MISSION)
    (tmp_path / name).write_text(body)
    return name


def test_campaign_into_a_held_directory_is_refused(tmp_path):
    out = tmp_path / "c"
    spec = _campaign(tmp_path, WITHOUT_FACTORS, "c.toml")
    with _held(out):
        proc = _cli("campaign", "run", spec, "--out", str(out), "--threads", "1", cwd=tmp_path)
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "another blucy run is writing" in proc.stderr
    assert not (out / "runs.csv").exists()


def test_campaign_overwrite_leaves_exactly_one_campaign(tmp_path):
    out = tmp_path / "c"
    a = _campaign(tmp_path, WITH_FACTORS, "a.toml")
    b = _campaign(tmp_path, WITHOUT_FACTORS, "b.toml")
    first = _cli("campaign", "run", a, "--out", str(out), "--threads", "1", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert (out / "factors.png").exists() and len(_csv_rows(out / "runs.csv")) == 4
    assert {"runs.csv", "summary.csv", "summary.json", "factors.png", "histograms.png"} <= _manifest(out)
    # Without --resume or --overwrite another campaign into the same directory is refused.
    again = _cli("campaign", "run", b, "--out", str(out), "--threads", "1", cwd=tmp_path)
    assert again.returncode == EXIT_BAD_INPUT, again.stderr
    assert len(_csv_rows(out / "runs.csv")) == 4
    (out / "notes.txt").write_text("mine")
    second = _cli("campaign", "run", b, "--out", str(out), "--threads", "1", "--overwrite", cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    names = {p.name for p in out.iterdir()}
    # The first campaign's factor figure is gone: the directory holds the second campaign only.
    assert "factors.png" not in names, names
    assert "notes.txt" in names and LOCK not in names
    rows = _csv_rows(out / "runs.csv")
    assert len(rows) == 3 and "uncertainty" not in rows[0]
    assert _manifest(out) == names - {MANIFEST, "notes.txt"}


@pytest.mark.parametrize("second", ["--resume", "--overwrite"])
def test_campaign_resume_keeps_the_list_of_its_files(tmp_path, second):
    out = tmp_path / "c"
    a = _campaign(tmp_path, WITH_FACTORS, "a.toml")
    assert _cli("campaign", "run", a, "--out", str(out), "--threads", "1", cwd=tmp_path).returncode == 0
    listed = _manifest(out)
    proc = _cli("campaign", "run", a, "--out", str(out), "--threads", "1", second, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert _manifest(out) == listed
    assert len(_csv_rows(out / "runs.csv")) == 4


def test_the_manifest_is_written_when_it_gains_a_name_and_only_then(tmp_path):
    from blucy.cli.outdir import output_dir

    out = tmp_path / "out"
    with output_dir(out, overwrite=False) as held:
        (out / "a.csv").write_text("1\n")
        held.record([out / "a.csv"])
        first = (out / MANIFEST).stat().st_ino
        assert (out / MANIFEST).read_text() == "a.csv\n"
        held.record([out / "a.csv"])  # nothing new: the same file, not written again
        assert (out / MANIFEST).stat().st_ino == first
        (out / "b.csv").write_text("2\n")
        held.record([out / "b.csv"])  # a new name: written again (renamed into place)
        assert (out / MANIFEST).read_text() == "a.csv\nb.csv\n"
        second = (out / MANIFEST).stat().st_ino
        assert second != first
        (out / "c.csv").write_text("3\n")
    # The directory's files the command did not record are added as it is left; with none, no write.
    assert (out / MANIFEST).read_text() == "a.csv\nb.csv\nc.csv\n"
    with output_dir(out, overwrite=True) as held:
        (out / "d.csv").write_text("4\n")
    assert (out / MANIFEST).read_text() == "d.csv\n"
    assert not (out / "a.csv").exists()
    with output_dir(tmp_path / "empty", overwrite=False):
        pass
    assert (tmp_path / "empty" / MANIFEST).read_text() == ""  # a run that wrote nothing lists nothing
