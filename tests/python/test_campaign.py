"""Campaigns: the campaign file, the plan, the engines (local and Dask) and resuming."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from conftest import blucy_cli

import blucy
from blucy import campaign as cp
from blucy.errors import ConfigError, ParameterError

MISSION = """\
name = "short"
waypoints = [[0.0, 0.0, 2.0], [15.0, 0.0, 2.0], [15.0, 8.0, 2.0]]
"""


def _write(tmp_path: Path, body: str, name: str = "c.toml") -> Path:
    (tmp_path / "short.toml").write_text(MISSION)
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


BASIC = """\
    name = "t"
    seed = 11
    runs_per_cell = 3
    sampling = "lhs"
    controllers = ["naismc", "pid"]
    [base]
    mission = "short.toml"
    case = 2
    [factors.uncertainty]
    key = "scenario.uncertainty"
    levels = [0.0, 0.05]
    [factors.current_speed]
    key = "current.speed"
    uniform = [0.0, 0.1]
    [factors.current_direction]
    key = "current.direction"
    uniform = [0.0, 360.0]
"""


@pytest.fixture()
def basic(tmp_path: Path) -> cp.Campaign:
    return cp.load_campaign(_write(tmp_path, BASIC))


# ---------------------------------------------------------------------- the file
@pytest.mark.parametrize(
    ("body", "field", "words"),
    [
        ("colour = 1\n", "colour", "unknown key"),
        ("runs_per_cell = 0\n", "runs_per_cell", ">= 1"),
        ("runs_per_cell = 1.5\n", "runs_per_cell", ">= 1"),
        ("seed = -1\n", "seed", "2**63"),
        ('sampling = "sobol"\n', "sampling", "random, lhs, grid"),
        ('controllers = ["naismc", "mpc"]\n', "controllers", "must be one of"),
        ('controllers = ["pid", "pid"]\n', "controllers", "repeat"),
        ("[base]\nmission = 3\n", "base.mission", "file name"),
        ("[base]\ncase = 3\n", "base.case", "1 or 2"),
        ("[base]\nweather = 1\n", "base.weather", "unknown key"),
        ('[factors.a]\nkey = "scenario.uncertainty"\n', "factors.a", "exactly one of"),
        (
            '[factors.a]\nkey = "scenario.uncertainty"\nlevels = [0.0]\nuniform = [0, 1]\n',
            "factors.a",
            "exactly one",
        ),
        (
            '[factors.a]\nkey = "scenario.uncertainty"\nuniform = [0.2, 0.1]\n',
            "factors.a.uniform",
            "low <= high",
        ),
        ('[factors.a]\nkey = "scenario.uncertainty"\nuniform = [0.1]\n', "factors.a.uniform", "expected 2"),
        ('[factors.a]\nkey = "scenario.uncertainty"\nnormal = [0.1, -1]\n', "factors.a.normal", "std >= 0"),
        ('[factors.a]\nkey = "scenario.uncertainty"\nlevels = []\n', "factors.a.levels", "non-empty"),
        ('[factors.a]\nkey = "scenario.uncertainty"\nlevels = [0.1, 0.1]\n', "factors.a.levels", "repeat"),
        (
            '[factors.a]\nkey = "scenario.uncertainty"\nlevels = [0.1]\nclip = [0, 1]\n',
            "factors.a.clip",
            "normal",
        ),
        ('[factors.a]\nkey = ""\nlevels = [0.1]\n', "factors.a.key", "dotted"),
        ('[factors.a]\nkey = "sim.seed"\nlevels = [1, 2]\n', "factors.a.key", "campaign itself"),
        ('[factors.a]\nkey = "scenario.uncertainty"\nlevels = [0.9]\n', "factors.a", "0.5"),
        ('[factors.a]\nkey = "scenario.colour"\nlevels = [1]\n', "factors.a", "colour"),
        ('[factors.a]\nkey = "guidance.u_d"\nuniform = [-1.0, 0.5]\n', "factors.a", "positive"),
        (
            'sampling = "grid"\n[factors.a]\nkey = "scenario.uncertainty"\nuniform = [0.0, 0.1]\n',
            "factors.a",
            "levels only",
        ),
        (
            '[factors.a]\nkey = "scenario.uncertainty"\nlevels = [0.1]\n'
            '[factors.b]\nkey = "scenario.uncertainty"\nlevels = [0.2]\n',
            "factors.b.key",
            "same key",
        ),
        ("runs_per_cell = 20000000\n", "runs_per_cell", "limit"),
        ("name = \n", None, "Invalid value"),
    ],
)
def test_bad_campaign_files_name_file_line_and_field(
    tmp_path: Path, body: str, field: str | None, words: str
) -> None:
    path = _write(tmp_path, body + '[base]\nmission = "short.toml"\n' if "[base]" not in body else body)
    with pytest.raises(blucy.BlucyError) as info:
        cp.load_campaign(path)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.file == str(path)
    if field is not None:
        assert err.field == field
        assert err.line is not None
    assert words in str(err)


def test_missing_mission_file_is_named(tmp_path: Path) -> None:
    path = _write(tmp_path, '[base]\nmission = "nowhere.toml"\n')
    with pytest.raises(blucy.MissionError, match="nowhere"):
        cp.load_campaign(path)


def test_template_parses_and_plans(tmp_path: Path) -> None:
    path = tmp_path / "t.toml"
    path.write_text(cp.campaign_template())
    c = cp.load_campaign(path)
    assert c.n_cells == 2 * 2
    assert c.n_runs == 4 * 20


# ---------------------------------------------------------------------- the plan
def test_plan_is_a_function_of_the_file(tmp_path: Path, basic: cp.Campaign) -> None:
    again = cp.load_campaign(_write(tmp_path, BASIC, "d.toml"))
    assert [s.__dict__ for s in basic.plan()] == [s.__dict__ for s in again.plan()]
    assert basic.fingerprint() == again.fingerprint()
    assert basic.n_runs == 2 * 2 * 3
    assert [s.run for s in basic.plan()] == list(range(basic.n_runs))
    other = cp.load_campaign(_write(tmp_path, BASIC.replace("seed = 11", "seed = 12"), "e.toml"))
    assert other.fingerprint() != basic.fingerprint()
    assert [s.seed for s in other.plan()] != [s.seed for s in basic.plan()]


def test_controllers_of_a_combination_share_seeds_and_samples(basic: cp.Campaign) -> None:
    plan = basic.plan()
    by = {(s.controller, s.values["uncertainty"], s.replicate): s for s in plan}
    for (ctrl, u, k), s in by.items():
        twin = by[("pid" if ctrl == "naismc" else "naismc", u, k)]
        assert twin.seed == s.seed and twin.values == s.values and twin.cell != s.cell
    # Different combinations of levels draw independently.
    assert by[("naismc", 0.0, 0)].seed != by[("naismc", 0.05, 0)].seed


@pytest.mark.parametrize("n", [1, 7, 40])
def test_lhs_puts_one_sample_in_each_stratum(tmp_path: Path, n: int) -> None:
    body = BASIC.replace("runs_per_cell = 3", f"runs_per_cell = {n}")
    c = cp.load_campaign(_write(tmp_path, body))
    cell0 = [s for s in c.plan() if s.cell == 0]
    for name, (lo, hi) in (("current_speed", (0.0, 0.1)), ("current_direction", (0.0, 360.0))):
        u = (np.array([s.values[name] for s in cell0]) - lo) / (hi - lo)
        assert sorted(np.floor(u * n).astype(int)) == list(range(n))


def test_random_sampling_stays_in_bounds_and_normal_clips(tmp_path: Path) -> None:
    body = """\
        runs_per_cell = 200
        sampling = "random"
        [base]
        mission = "short.toml"
        [factors.phase]
        key = "scenario.disturbance.phase"
        uniform = [1.0, 2.0]
        [factors.u]
        key = "scenario.uncertainty"
        normal = [0.05, 0.05]
        clip = [0.0, 0.08]
        [factors.ctrl_eps]
        key = "guidance.u_d"
        choice = [0.3, 0.5]
    """
    c = cp.load_campaign(_write(tmp_path, body))
    phase = np.array([s.values["phase"] for s in c.plan()])
    u = np.array([s.values["u"] for s in c.plan()])
    ud = [s.values["ctrl_eps"] for s in c.plan()]
    assert phase.min() >= 1.0 and phase.max() <= 2.0 and phase.std() > 0.2
    assert u.min() >= 0.0 and u.max() <= 0.08 and (u == 0.08).any() and (u == 0.0).any()
    assert set(ud) == {0.3, 0.5}


def test_derived_current_sets_scenario_current(basic: cp.Campaign) -> None:
    spec = basic.plan()[4]
    cfg = basic.run_config(spec)
    import tomllib

    doc = tomllib.loads(cfg.to_toml())
    speed, direction = spec.values["current_speed"], math.radians(spec.values["current_direction"])
    np.testing.assert_allclose(
        doc["scenario"]["current"]["constant"],
        [speed * math.cos(direction), speed * math.sin(direction), 0.0],
        atol=1e-15,
    )
    assert doc["scenario"]["uncertainty"] == spec.values["uncertainty"]
    assert doc["sim"]["seed"] == spec.seed
    assert doc["controller"]["kind"] == spec.controller


# ---------------------------------------------------------------------- running
def _rows(out: Path) -> dict[int, list[str]]:
    header, rows = cp.store.read_runs(out / "runs.csv")
    assert header[0] == "run"
    ids = [int(r[0]) for r in rows]
    assert len(ids) == len(set(ids)), "a run was stored twice"
    return {int(r[0]): r for r in rows}


def test_local_campaign_writes_every_run_once_and_replays_exactly(tmp_path: Path, basic: cp.Campaign) -> None:
    pd = pytest.importorskip("pandas")
    res = cp.run_campaign(basic, tmp_path / "out", threads=2, batch_size=5)
    assert not res.interrupted and len(res) == basic.n_runs
    rows = _rows(tmp_path / "out")
    assert sorted(rows) == list(range(basic.n_runs))
    df = pd.read_csv(tmp_path / "out" / "runs.csv")
    assert len(df) == basic.n_runs
    assert set(df["controller"]) == {"naismc", "pid"}
    for name in ("summary.csv", "summary.json", "factors.png", "histograms.png", "campaign.toml"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    # Any run flown again alone, with its full log, gives the campaign's metrics bit for bit.
    for run in (0, basic.n_runs - 1):
        again = res.resimulate(run).metrics()
        for name in ("xte_rms_straight", "u_rms", "energy"):
            got, want = again[name], float(df.loc[df["run"] == run, name].iloc[0])
            assert got == want or (math.isnan(got) and math.isnan(want))
    # The summary names the worst run of each cell, and it is that cell's maximum.
    s = res.summary(["u_rms"])
    label = basic.cell_label(0)
    cell = df[df["cell"] == 0]
    assert s[label]["u_rms"].worst == cell["u_rms"].max()


def test_existing_results_are_refused_without_resume_or_overwrite(tmp_path: Path, basic: cp.Campaign) -> None:
    cp.run_campaign(basic, tmp_path / "out", threads=1)
    with pytest.raises(ConfigError, match="--resume"):
        cp.run_campaign(basic, tmp_path / "out", threads=1)
    res = cp.run_campaign(basic, tmp_path / "out", threads=1, overwrite=True)
    assert len(res) == basic.n_runs


def test_interrupted_campaign_resumes_without_loss_or_duplicates(tmp_path: Path, basic: cp.Campaign) -> None:
    cp.run_campaign(basic, tmp_path / "full", threads=2, batch_size=4)
    stops = []

    def stop_early(done: int, total: int) -> bool:
        stops.append(done)
        return done < 4

    part = cp.run_campaign(basic, tmp_path / "out", threads=1, batch_size=4, progress=stop_early)
    assert part.interrupted and 0 < len(part) < basic.n_runs
    # A crash in the middle of writing a row leaves half a line: it is dropped on resume.
    with (tmp_path / "out" / "runs.csv").open("a") as fh:
        fh.write("99,3,naismc,0,123,0.")
    res = cp.run_campaign(basic, tmp_path / "out", threads=2, resume=True)
    assert not res.interrupted and len(res) == basic.n_runs
    got, want = _rows(tmp_path / "out"), _rows(tmp_path / "full")
    assert got == want


def test_resume_refuses_a_changed_campaign(tmp_path: Path, basic: cp.Campaign) -> None:
    cp.run_campaign(basic, tmp_path / "out", threads=1, progress=lambda d, t: d < 2, batch_size=2)
    changed = cp.load_campaign(_write(tmp_path, BASIC.replace("0.05]", "0.04]"), "x.toml"))
    with pytest.raises(ConfigError, match="different campaign"):
        cp.run_campaign(changed, tmp_path / "out", resume=True)


def test_engine_arguments_are_checked(tmp_path: Path, basic: cp.Campaign) -> None:
    with pytest.raises(ConfigError, match="local, dask"):
        cp.run_campaign(basic, tmp_path / "o", engine="spark")
    with pytest.raises(ConfigError, match="--engine dask"):
        cp.run_campaign(basic, tmp_path / "o", scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ParameterError, match="cores"):
        cp.run_campaign(basic, tmp_path / "o", threads=3000)
    with pytest.raises(ParameterError):
        cp.resimulate(basic, basic.n_runs)


# ---------------------------------------------------------------------- Dask
distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():  # type: ignore[no-untyped-def]
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        host="127.0.0.1",
        silence_logs=50,
    ) as c:
        yield c


def test_dask_engine_gives_the_local_engines_metrics_bit_for_bit(tmp_path: Path, basic, cluster) -> None:  # type: ignore[no-untyped-def]
    cp.run_campaign(basic, tmp_path / "local", threads=2)
    res = cp.run_campaign(
        basic, tmp_path / "dask", engine="dask", scheduler=cluster.scheduler_address, batch_size=3
    )
    assert not res.interrupted
    assert _rows(tmp_path / "dask") == _rows(tmp_path / "local")


def test_dask_local_cluster_started_and_stopped_by_blucy(tmp_path: Path, basic) -> None:  # type: ignore[no-untyped-def]
    res = cp.run_campaign(basic, tmp_path / "dask", engine="dask", workers=2, batch_size=4)
    assert len(res) == basic.n_runs
    assert _rows(tmp_path / "dask").keys() == set(range(basic.n_runs))


def test_a_killed_worker_loses_no_run(tmp_path: Path, cluster) -> None:  # type: ignore[no-untyped-def]
    body = BASIC.replace("runs_per_cell = 3", "runs_per_cell = 12")
    c = cp.load_campaign(_write(tmp_path, body))
    from dask.distributed import Client

    with Client(cluster.scheduler_address) as client:
        pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one(done: int, total: int) -> None:
        if not killed and done > 0:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(done)

    res = cp.run_campaign(
        c,
        tmp_path / "out",
        engine="dask",
        scheduler=cluster.scheduler_address,
        batch_size=2,
        progress=kill_one,
    )
    assert killed, "the worker was not killed during the campaign"
    assert not res.interrupted
    assert sorted(_rows(tmp_path / "out")) == list(range(c.n_runs))


# ---------------------------------------------------------------------- the command line
def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return blucy_cli("campaign", *args, cwd=cwd)


def test_cli_run_resume_resimulate_show_template(tmp_path: Path) -> None:
    tpl = _cli("template", cwd=tmp_path)
    assert tpl.returncode == 0
    (tmp_path / "short.toml").write_text(MISSION)
    (tmp_path / "s.toml").write_text(
        tpl.stdout.replace('"paper_survey"', '"short.toml"').replace(
            "runs_per_cell = 20", "runs_per_cell = 2"
        )
    )
    show = _cli("show", "s.toml", cwd=tmp_path)
    assert show.returncode == 0 and "4 cells x 2 runs = 8 runs" in show.stdout
    first = _cli("run", "s.toml", "--out", "o", "--json", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    doc = json.loads(first.stdout)
    assert doc["runs"] == doc["planned"] == 8 and not doc["interrupted"]
    again = _cli("run", "s.toml", "--out", "o", cwd=tmp_path)
    assert again.returncode == 2 and "--resume" in again.stderr
    resumed = _cli("run", "s.toml", "--out", "o", "--resume", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert len(_rows(tmp_path / "o")) == 8
    replay = _cli("resimulate", "s.toml", "5", "--out", "r", "--no-plots", "--json", cwd=tmp_path)
    assert replay.returncode == 0, replay.stderr
    header, rows = cp.store.read_runs(tmp_path / "o" / "runs.csv")
    row = next(r for r in rows if r[0] == "5")
    replayed = next(iter(json.loads(replay.stdout).values()))["metrics"]
    assert replayed["u_rms"] == float(row[header.index("u_rms")])
    bad = _cli("resimulate", "s.toml", "8", cwd=tmp_path)
    assert bad.returncode == 2 and "0..7" in bad.stderr


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("run", "missing.toml"), "cannot read"),
        (("run", "bad.toml"), "bad.toml:2"),
        (("run", "ok.toml", "--scheduler", "tcp://127.0.0.1:1"), "--engine dask"),
        (("run", "ok.toml", "--engine", "spark"), "spark"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path: Path, args: tuple[str, ...], words: str) -> None:
    (tmp_path / "short.toml").write_text(MISSION)
    (tmp_path / "bad.toml").write_text("[base]\nmission = 7\n")
    (tmp_path / "ok.toml").write_text('[base]\nmission = "short.toml"\n')
    proc = _cli(*args, cwd=tmp_path)
    assert proc.returncode == 2
    assert words in proc.stderr
    assert "Traceback" not in proc.stderr


def test_summary_table_reads_on_an_80_column_terminal(
    tmp_path: Path, basic: cp.Campaign, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rich.console import Console

    import blucy.cli.campaign as cli_campaign

    res = cp.run_campaign(basic, tmp_path / "out", threads=1)
    screen = Console(width=80, record=True, color_system=None)
    monkeypatch.setattr(cli_campaign, "console", screen)
    cli_campaign._print_summary(res)
    text = screen.export_text()
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "…" not in text
    for label in res.summary(("u_rms",)):
        for word in label.split(" "):
            assert word in text, (word, text)
    for metric in ("xte_rms_straight", "u_rms", "saturated_fraction"):
        assert metric in text


def _batch_peak_rss_mb(runs: int) -> float:
    """Peak resident memory [MB] of a fresh process that runs one batch of ``runs`` full Case 2 runs."""
    code = (
        "import resource, sys\n"
        "from blucy.campaign import campaign_template, engines, parse_campaign\n"
        "c = parse_campaign(campaign_template().replace('runs_per_cell = 20', 'runs_per_cell = 40')"
        '.replace(\'controllers = ["naismc", "ismc"]\', \'controllers = ["naismc"]\'))\n'
        f"task = engines.batches(c, c.plan()[:{runs}], {runs}, 1)[0]\n"
        "rows, _ = engines.run_task(task)\n"
        f"assert len(rows) == {runs}\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    return float(res.stdout.split()[-1])


def test_a_batchs_memory_does_not_grow_with_its_size() -> None:
    # Each full Case 2 run logs ~17,000 rows (several MB); a batch that kept its runs' logs until the end
    # would need ~24 of them at once (hundreds of MB more than a batch of one). It keeps only metrics, so
    # the peak is that of one run plus a margin for the allocator.
    one, many = _batch_peak_rss_mb(1), _batch_peak_rss_mb(24)
    assert many - one < 60.0, (one, many)
