"""Ctrl-C while the ``blucy`` command starts up: exit 130 quietly, no traceback.

Importing numpy, matplotlib and the extension takes a noticeable moment; a Ctrl-C then would print the
interpreter's ``KeyboardInterrupt`` traceback from somewhere inside an import. When the package is imported
by the ``blucy`` command (``python -m blucy`` or the console script), a SIGINT during the import exits
with status 130 and one line on stderr instead. For a library user the default handler is restored once
the import is done, so their ``KeyboardInterrupt`` is untouched. For the command the quiet handler stays
while the command line is imported and its arguments are parsed (click would turn a ``KeyboardInterrupt``
there into "Aborted!" and exit status 1), and is replaced by the default one when the command itself
starts (:func:`command_started`), whose own handling then writes what finished.

When a command has written everything it writes (:func:`files_complete`), the process ends as soon as the
command returns (:func:`leave_if_done`): its exit status, its output flushed and the interpreter's exit
functions run, but without the interpreter's own teardown (every module and object freed one by one, the
logs' arrays among them: a few hundredths of a second of a ``blucy simulate --no-plots``).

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
    "files_complete",
    "import_done",
    "leave_if_done",
    "quiet_interrupts_while_importing",
    "restore_interrupts",
]

_previous: Any = None

#: Set by :func:`files_complete`: the command's files are all written and closed.
_complete = False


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


def files_complete() -> None:
    """The command has written, closed and renamed into place every file it writes (:func:`leave_if_done`)."""
    global _complete
    _complete = True


def _is_the_process() -> bool:
    """Whether this process is the ``blucy`` command itself: its console script or ``python -m blucy``.

    Not a program that calls :func:`blucy.cli.main` itself (a test, ``python -c``): it goes on afterwards.
    """
    top = sys.modules.get("__main__")
    spec = getattr(top, "__spec__", None)
    if spec is not None and spec.name == "blucy.__main__":
        return True
    path = getattr(top, "__file__", None)
    name = os.path.splitext(os.path.basename(path))[0] if isinstance(path, str) else ""
    return name in ("blucy", "blucy-script")


def leave_if_done(code: object) -> None:
    """End the process at once with exit status ``code`` if the command is done (module docs).

    Only when this process is the ``blucy`` command itself, the command said its files are complete
    (:func:`files_complete`), no thread but this one and daemon threads is left (none being joined at exit),
    and ``code`` is an exit status (``None`` or an integer, as ``sys.exit`` takes it). Standard output and
    error are flushed and the exit functions (:mod:`atexit`: logging's, multiprocessing's, finalizers) run
    first, as at a normal exit; if flushing fails the normal exit reports it. Otherwise this returns and
    the interpreter ends as usual.
    """
    if not (_complete and (code is None or isinstance(code, int)) and _is_the_process()):
        return
    import threading

    main = threading.main_thread()
    if threading.current_thread() is not main:
        return
    if any(t is not main and not t.daemon for t in threading.enumerate()):
        return
    if not _flushed():
        return
    import atexit

    atexit._run_exitfuncs()
    if not _flushed():
        return
    os._exit(0 if code is None else code)


def _flushed() -> bool:
    """Flush standard output and error; whether that worked (if not, the normal exit reports it)."""
    try:
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
    except (OSError, ValueError):
        return False
    return True
