"""Ctrl-C while the ``blucy`` command starts up: exit 130 quietly, no traceback.

Importing numpy, matplotlib and the extension takes a noticeable moment; a Ctrl-C then would print the
interpreter's ``KeyboardInterrupt`` traceback from somewhere inside an import. When the package is imported
by the ``blucy`` command (``python -m blucy`` or the console script), a SIGINT during the import exits
with status 130 and one line on stderr instead. For a library user the default handler is restored once
the import is done, so their ``KeyboardInterrupt`` is untouched. For the command the quiet handler stays
while the command line is imported and its arguments are parsed (click would turn a ``KeyboardInterrupt``
there into "Aborted!" and exit status 1), and is replaced by the default one when the command itself
starts (:func:`command_started`), whose own handling then writes what finished.

The command also asks numpy's OpenBLAS for one thread (``OPENBLAS_NUM_THREADS=1`` unless the environment
sets it): no command multiplies matrices large enough to gain from more, and OpenBLAS otherwise starts a
thread per CPU as numpy is imported, each spinning for a while on a CPU the command's own threads need
(about 25 ms of the start-up on a 2-CPU machine). A library user's numpy is left as it is.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from typing import Any

__all__ = [
    "command_environment",
    "command_started",
    "import_done",
    "quiet_interrupts_while_importing",
    "restore_interrupts",
]

_previous: Any = None


def _is_command() -> bool:
    argv0 = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    # `python -m blucy` imports the package while sys.argv[0] is still "-m".
    return argv0 in ("blucy", "blucy.exe", "__main__.py", "-m")


def _exit_130(signum: int, frame: Any) -> None:
    figure_files = sys.modules.get("blucy.figure_files")
    pid = figure_files.early_pid() if figure_files is not None else None
    if pid is not None:  # the figure process forked as the command started: it draws nothing now
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGTERM)
    sys.stderr.write("interrupted\n")
    sys.stderr.flush()
    os._exit(130)


def _draws_figures(argv: list[str]) -> bool:
    """Whether ``argv`` asks ``blucy simulate`` for its figures (not ``--no-plots``, not ``--help``)."""
    return len(argv) > 1 and argv[1] == "simulate" and not {"--no-plots", "--help"} & set(argv[2:])


def command_environment() -> None:
    """For the ``blucy`` command, before numpy is imported: one OpenBLAS thread unless set (module docs).

    For ``blucy simulate`` with figures, the process that draws them is forked here, before numpy and
    the command line are imported (:func:`blucy.figure_files.fork_early`).
    """
    if _is_command() and "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        if _draws_figures(sys.argv):
            from blucy.figure_files import fork_early, import_figure_modules

            fork_early(import_figure_modules)


def quiet_interrupts_while_importing() -> None:
    """Install the quiet SIGINT handler when the ``blucy`` command is starting (module docs)."""
    global _previous
    if not _is_command():
        return
    try:
        _previous = signal.signal(signal.SIGINT, _exit_130)
    except ValueError:  # not the main thread
        _previous = None


def restore_interrupts() -> None:
    """Put back the SIGINT handler that was in place before :func:`quiet_interrupts_while_importing`."""
    global _previous
    if _previous is not None:
        signal.signal(signal.SIGINT, _previous)
        _previous = None


def import_done() -> None:
    """End of the package import: restore the handler, unless the ``blucy`` command is starting.

    The command keeps the quiet handler while its arguments are parsed, until :func:`command_started`.
    """
    if not _is_command():
        restore_interrupts()


def command_started() -> None:
    """A ``blucy`` command's own code starts: from now on Ctrl-C is its to handle."""
    restore_interrupts()
