"""Shared fixtures of the Python tests, and the hypothesis profiles.

Hypothesis profiles (selected by the environment variable ``BLUCY_HYPOTHESIS_PROFILE``, default ``"ci"``):

``ci``
    Fixed and bounded: a derandomized run (the same examples every time for a given hypothesis version and
    test), no deadline (the 2-core CI machine is shared, timings belong in benchmarks), no example database,
    and a reproduction blob printed with every failure. Keeps the whole Python suite within a minute or two.
``deep``
    A long randomized search for local or nightly runs: 10x the examples, the example database on, so that
    a failure found once is replayed first next time. Run it with
    ``BLUCY_HYPOTHESIS_PROFILE=deep python -m pytest -q tests/python``.

A test that pins ``@settings(max_examples=...)`` overrides the profile's count (``deep`` does not deepen
it); leave the count to the profile unless a property is slow.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[2]

#: Environment variable that selects the hypothesis profile.
PROFILE_ENV = "BLUCY_HYPOTHESIS_PROFILE"
#: Examples per property in the CI profile.
CI_EXAMPLES = 400

settings.register_profile(
    "ci",
    max_examples=CI_EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    print_blob=True,
)
settings.register_profile(
    "deep",
    max_examples=10 * CI_EXAMPLES,
    deadline=None,
    derandomize=False,
    print_blob=True,
)
# An unknown name raises hypothesis.errors.InvalidArgument here, at collection: a typo in CI fails loudly.
settings.load_profile(os.environ.get(PROFILE_ENV, "ci"))

# A suite started in the background by a shell without job control inherits SIGINT ignored, and so would
# every process the Ctrl-C tests start (blucy rightly keeps an ignored SIGINT ignored): those tests press
# Ctrl-C, so the processes they start get the default disposition, whoever started the suite.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def repo() -> Path:
    """The repository root (for the shipped mission files)."""
    return REPO


def blucy_cli(
    *args: str, cwd: Path, expect: int | None = None, timeout: float = 600, columns: int = 300
) -> subprocess.CompletedProcess[str]:
    """Run ``python -m blucy ARGS`` in ``cwd`` as a user would: a separate process, output captured.

    Parameters
    ----------
    *args : str
        The command line after ``blucy``.
    cwd : pathlib.Path
        Working directory.
    expect : int, optional
        The exit status the run must have (an ``AssertionError`` with its output otherwise); ``None``
        leaves the check to the caller.
    timeout : float, optional
        Seconds before the run is killed (a hang fails the test instead of the suite).
    columns : int, optional
        Terminal width the run sees (``COLUMNS``): wide by default, so that messages are not wrapped.

    Returns
    -------
    subprocess.CompletedProcess
        Exit status, stdout and stderr (text).
    """
    env = dict(os.environ, COLUMNS=str(columns))
    proc = subprocess.run(
        [sys.executable, "-m", "blucy", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )
    if expect is not None and proc.returncode != expect:
        raise AssertionError(f"blucy {' '.join(args)} -> {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


def long_run_files(tmp_path: Path) -> tuple[Path, Path]:
    """A mission and run configuration that cannot finish before any Ctrl-C of the tests comes.

    A 1000 km leg with a 2e6 s time limit (40 million plant steps: minutes on any machine; a 100 km mission
    once took 3 s), logged every 1000th step so that writing what was simulated stays quick.

    Parameters
    ----------
    tmp_path : pathlib.Path
        Where the two files are written.

    Returns
    -------
    tuple of pathlib.Path
        ``(mission, config)``: ``long.toml`` and ``run.toml``.
    """
    from blucy import Mission

    mission = tmp_path / "long.toml"
    Mission([[0, 0, 0], [1_000_000, 0, 2]], name="long").save(mission)
    config = tmp_path / "run.toml"
    config.write_text("[sim]\nduration = 2000000.0\ndecimation = 1000\n")
    return mission, config


def interrupt_cli(
    *args: str, cwd: Path, after: float, timeout: float, columns: int = 300
) -> subprocess.CompletedProcess[str]:
    """Start ``python -m blucy ARGS``, press Ctrl-C once after ``after`` seconds, wait for it to end.

    The command must still be running when Ctrl-C comes, and must end within ``timeout`` seconds of it
    (``AssertionError`` otherwise, the process killed).

    Parameters
    ----------
    *args : str
        The command line after ``blucy``.
    cwd : pathlib.Path
        Working directory.
    after : float
        Seconds before the SIGINT.
    timeout : float
        Seconds the command has to stop after it.
    columns : int, optional
        Terminal width the run sees (``COLUMNS``).

    Returns
    -------
    subprocess.CompletedProcess
        Exit status, stdout and stderr (text).
    """
    import signal
    import time

    env = dict(os.environ, COLUMNS=str(columns))
    proc = subprocess.Popen(
        [sys.executable, "-m", "blucy", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(after)
    assert proc.poll() is None, f"blucy {' '.join(args)} should still be going after {after} s"
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise AssertionError(f"Ctrl-C did not stop blucy {' '.join(args)} within {timeout} s") from None
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
