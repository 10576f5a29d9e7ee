"""Hostile input, class by class: what a careless or malicious user can hand to blucy (mission files,
configuration files, command-line options, numbers at their limits, paths, encodings, signals). Each is
refused with a clear message naming what is wrong (exit status 2 on the command line), never a traceback
or a panic, and never a run that silently does something else."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import blucy_cli

import blucy
from blucy.cli import EXIT_BAD_INPUT
from blucy.errors import MissionError


def _python(script: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLUMNS="200")
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(script)],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


# ---------------------------------------------------------------------- signals
def test_ctrl_c_while_the_arguments_are_parsed_is_exit_130_with_one_line(tmp_path):
    # 60 000 options take the parser a few seconds; the signal arrives half a second into it, after the
    # package was imported (a library import restores the default handler, the command keeps it quiet).
    proc = _python(
        """
        import sys
        sys.argv = ["blucy", "simulate", *["--fail-thruster", "1@1"] * 60000, "--help"]
        import os, signal, threading
        import blucy.cli
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
        blucy.cli.main()
        """,
        tmp_path,
    )
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr == "interrupted\n"


def test_a_library_import_leaves_ctrl_c_to_the_user(tmp_path):
    proc = _python(
        """
        import signal
        import blucy
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            print("caught")
        """,
        tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "caught\n"


def test_a_command_takes_over_ctrl_c_when_it_starts(tmp_path):
    # Once the command's own code runs, Ctrl-C is its to handle (it writes what finished).
    proc = _python(
        """
        import sys
        sys.argv = ["blucy"]
        import signal
        import blucy.cli
        from blucy import _startup
        assert signal.getsignal(signal.SIGINT) is _startup._exit_130
        blucy.cli.app(["mission", "show", "paper_survey"], standalone_mode=False)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        print("ok")
        """,
        tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.endswith("ok\n")


# ---------------------------------------------------------------------- helpers for the command line
_cli = blucy_cli


def _refused(proc: subprocess.CompletedProcess[str], *fragments: str) -> None:
    """Exit 2, one clear message naming what is wrong, no traceback or panic."""
    assert proc.returncode == EXIT_BAD_INPUT, (proc.returncode, proc.stderr)
    text = " ".join(proc.stderr.split())
    for fragment in fragments:
        assert fragment in text, (fragment, proc.stderr)
    assert "Traceback" not in proc.stderr and "panicked" not in proc.stderr


MISSION = "waypoints = [[0, 0, 5], [30, 0, 5], [30, 10, 5]]\n"


# ---------------------------------------------------------------------- files that are not files
@pytest.mark.parametrize("option", ["--mission", "--config", "--vehicle"])
def test_a_pipe_is_refused_at_once_instead_of_blocking(tmp_path, option):
    fifo = tmp_path / "input.toml"
    os.mkfifo(fifo)
    proc = _cli("simulate", "--case", "1", option, str(fifo), "--no-plots", cwd=tmp_path, timeout=60)
    _refused(proc, "input.toml", "not a regular file")


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null", "/dev/urandom"])
def test_a_device_is_refused(tmp_path, device):
    _refused(_cli("mission", "show", device, cwd=tmp_path, timeout=60), device, "not a regular file")


# ---------------------------------------------------------------------- encodings
@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (b"\xff\xfe" + MISSION.encode("utf-16-le"), "not UTF-8"),
        (b"\xfe\xff" + MISSION.encode("utf-16-be"), "not UTF-8"),
        ('name = "Tri\xe8ste"\n'.encode("latin-1") + MISSION.encode(), "not UTF-8"),
        (b"\x00" + MISSION.encode(), "TOML syntax error"),
    ],
)
def test_mission_files_that_are_not_utf8_text_are_refused(tmp_path, data, fragment):
    (tmp_path / "m.toml").write_bytes(data)
    _refused(_cli("mission", "show", "m.toml", cwd=tmp_path), "m.toml", fragment)


@pytest.mark.parametrize(
    "data",
    [
        MISSION.replace("\n", "\r\n").encode(),
        b"\xef\xbb\xbf" + MISSION.replace("\n", "\r\n").encode(),
        ('name = "Trièste ⚓ 測量"\n' + MISSION).encode(),
    ],
)
def test_windows_line_ends_a_bom_and_non_ascii_names_are_accepted(tmp_path, data):
    (tmp_path / "m.toml").write_bytes(data)
    proc = _cli("mission", "show", "m.toml", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "3 waypoints" in proc.stdout


# ---------------------------------------------------------------------- user text the terminal would obey
@pytest.mark.parametrize(
    ("name", "code"),
    [
        ("\\u001b[31mred\\u001b[0m", "U+001B"),  # an ANSI colour
        ("\\u001b[2J", "U+001B"),  # clear the screen
        ("bell\\u0007", "U+0007"),
        ("two\\nlines", "U+000A"),
        ("nul\\u0000", "U+0000"),
        ("\\u009b31m", "U+009B"),  # the 8-bit control sequence introducer
        ("abc\\u202edcba", "U+202E"),  # right-to-left override
    ],
)
def test_control_characters_in_a_mission_name_are_refused(tmp_path, name, code):
    (tmp_path / "m.toml").write_text(f'name = "{name}"\n' + MISSION)
    proc = _cli("mission", "show", "m.toml", cwd=tmp_path)
    _refused(proc, "m.toml", "name", code)
    assert "\x1b" not in proc.stdout + proc.stderr


def test_a_description_may_have_lines_but_no_escape_sequences(tmp_path):
    (tmp_path / "ok.toml").write_text('description = """two\nlines\tand a tab"""\n' + MISSION)
    assert _cli("mission", "show", "ok.toml", cwd=tmp_path).returncode == 0
    (tmp_path / "bad.toml").write_text('description = "\\u001b]0;title\\u0007"\n' + MISSION)
    _refused(_cli("mission", "show", "bad.toml", cwd=tmp_path), "description", "U+001B")
    with pytest.raises(MissionError, match="name"):
        blucy.Mission([[0, 0, 5], [10, 0, 5]], name="\x1b[2J")
    with pytest.raises(MissionError, match="must be text"):
        blucy.Mission([[0, 0, 5], [10, 0, 5]], name=3)  # type: ignore[arg-type]


@pytest.mark.parametrize("out", ["o[red]x[/]", "o[/]", "o$x$", "o with spaces", "o-ünï"])
def test_output_directories_with_markup_are_printed_as_they_are(tmp_path, out):
    proc = _cli("simulate", "--case", "1", "--duration", "3", "--no-plots", "--out", out, cwd=tmp_path)
    assert proc.returncode == 4, proc.stderr
    assert f"to {out}" in " ".join(proc.stdout.split())
    assert (tmp_path / out / "case_1.csv").exists()


# ---------------------------------------------------------------------- settings wrong only together
@pytest.mark.parametrize(
    ("mission", "config", "fragments"),
    [
        (
            "waypoints = [[0, 0, 5], [50, 0, 5], [50, 20, 5000]]\n",
            "",
            ("waypoints[2]", "sim.envelope.max_depth"),
        ),
        (MISSION, "[sim.envelope]\nmax_depth = 4\n", ("waypoints[0]", "sim.envelope.max_depth")),
        (MISSION, "[sim]\ncontrol_period = 1e300\n", ("sim.control_period", "time limit")),
        (MISSION, "[sim]\nduration = 10\ncontrol_period = 20\ndt = 0.05\n", ("sim.control_period",)),
        (
            MISSION,
            '[[scenario.thruster_failures]]\nthruster = 1\ntime = 5\nmode = "stuck"\nstuck_rpm = 1e9\n',
            ("stuck_rpm", "max_rpm"),
        ),
        (
            MISSION,
            '[[scenario.thruster_failures]]\nthruster = 2\ntime = 5\nmode = "stuck"\nstuck_rpm = -1801\n',
            ("stuck_rpm", "max_rpm"),
        ),
    ],
)
def test_settings_that_contradict_each_other_are_refused_before_the_run(tmp_path, mission, config, fragments):
    (tmp_path / "m.toml").write_text(mission)
    (tmp_path / "c.toml").write_text(config)
    proc = _cli("simulate", "--mission", "m.toml", "--config", "c.toml", "--no-plots", cwd=tmp_path)
    _refused(proc, *fragments)
    assert not (tmp_path / "blucy-out" / "case_1.csv").exists()


def test_a_stuck_thruster_within_its_limit_runs(tmp_path):
    proc = _cli(
        "simulate", "--case", "1", "--duration", "5", "--fail-thruster", "1@2:stuck=1800", cwd=tmp_path
    )
    assert proc.returncode == 4, proc.stderr
    _refused(
        _cli(
            "simulate",
            "--case",
            "1",
            "--duration",
            "5",
            "--fail-thruster",
            "1@2:stuck=1e9",
            "--out",
            "o2",
            cwd=tmp_path,
        ),
        "stuck_rpm",
        "max_rpm",
    )


@pytest.mark.parametrize(
    ("mission", "config"),
    [
        ("waypoints = [[0, 0, 5], [1e15, 0, 5]]\n", ""),  # a mission of a billion kilometres
        (MISSION, "[guidance]\nu_d = 1e-300\n"),  # a speed of nothing
    ],
)
def test_a_derived_time_limit_too_long_to_log_names_the_mission_and_the_speed(tmp_path, mission, config):
    (tmp_path / "m.toml").write_text(mission)
    (tmp_path / "c.toml").write_text(config)
    proc = _cli("simulate", "--case", "1", "--mission", "m.toml", "--config", "c.toml", cwd=tmp_path)
    _refused(proc, "derived from the mission", "guidance.u_d", "sim.decimation")


# ---------------------------------------------------------------------- numbers at their limits
@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("--duration", "nan"), "sim.duration"),
        (("--duration", "inf"), "sim.duration"),
        (("--duration", "1e400"), "sim.duration"),
        (("--duration", "0"), "sim.duration"),
        (("--duration", "-1"), "sim.duration"),
        (("--duration", "1e30"), "sim.duration"),
        (("--dt", "0"), "sim.dt"),
        (("--dt", "nan"), "sim.dt"),
        (("--dt", "-0.05"), "sim.dt"),
        (("--dt", "5e-324"), "sim."),
        (("--seed", "-1"), "sim.seed"),
        (("--seed", "18446744073709551616"), "sim.seed"),
        (("--decimation", "0"), "sim.decimation"),
        (("--decimation", "1180591620717411303424"), "decimation"),
        (("--fail-thruster", "0@10"), "--fail-thruster"),
        (("--fail-thruster", "7@10"), "--fail-thruster"),
        (("--fail-thruster", "1@-5"), "--fail-thruster"),
        (("--fail-thruster", "1@nan"), "--fail-thruster"),
        (("--fail-thruster", "1@inf"), "--fail-thruster"),
        (("--fail-thruster", "1@1e400"), "--fail-thruster"),
        (("--fail-thruster", "1@5:stuck=nan"), "--fail-thruster"),
        (("--fail-thruster", "1@5:stuck="), "--fail-thruster"),
        (("--fail-thruster", "1@5:broken"), "--fail-thruster"),
        (("--fail-thruster", "@5"), "--fail-thruster"),
        (("--fail-thruster", "99999999999999999999@5"), "--fail-thruster"),
    ],
)
def test_numbers_at_their_limits_on_the_command_line(tmp_path, args, fragment):
    _refused(_cli("simulate", "--case", "1", *args, "--no-plots", cwd=tmp_path), fragment)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[sim]\ndt = true\n", "sim.dt"),
        ('[sim]\nduration = "10"\n', "sim.duration"),
        ("[sim]\ndecimation = 1.5\n", "sim.decimation"),
        ("[sim]\nseed = 9223372036854775807\nseed = 1\n", "seed"),
        ("[Sim]\ndt = 0.05\n", "Sim"),
        ("[sim]\n[sim]\n", "sim"),
        ("[[scenario.thruster_failures]]\nthruster = 1.5\ntime = 1\n", "thruster"),
        ('[[scenario.thruster_failures]]\nthruster = 1\ntime = "1"\n', "time"),
        ('[[scenario.thruster_failures]]\nthruster = 1\ntime = 1\nmode = "exploded"\n', "mode"),
        ("[guidance]\nlookahead = 1e-320\n", "guidance.lookahead"),
        ("[guidance]\nlookahead = 5e-324\n", "guidance.lookahead"),
        ("[guidance]\nlookahead = 3\nlookahead_min = 1e-200\n", "guidance.lookahead_min"),
        ("[guidance]\nu_d = 0.5\nu_max = 0.4\n", "guidance.u_d"),
        ("[metrics]\nturn_window = inf\n", "metrics.turn_window"),
    ],
)
def test_configuration_values_of_the_wrong_type_or_out_of_range(tmp_path, text, fragment):
    (tmp_path / "c.toml").write_text(text)
    _refused(
        _cli("simulate", "--case", "1", "--config", "c.toml", "--no-plots", cwd=tmp_path), "c.toml", fragment
    )
