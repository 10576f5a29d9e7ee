"""Atomic file output: write to a temporary file in the target directory, then rename over the target.

A reader never sees a half-written file, and an interrupted run never leaves a truncated one. The files are
not forced to disk (no ``fsync``, as numpy and matplotlib do not either): the operating system writes them
back as it does any file, so only a crash of the machine itself moments after a run can lose them, and a
rerun writes them again byte for byte. A sync per file cost 4-40 ms each, a good part of a short command
(the campaign store, which must survive such a crash to resume, syncs its own appends).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text"]


@contextmanager
def atomic_path(target: Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success rename it onto ``target``.

    Parameters
    ----------
    target : pathlib.Path
        The final file.
    suffix : str, optional
        Suffix of the temporary file (some writers, e.g. ``numpy.savez``, look at it).

    Yields
    ------
    pathlib.Path
        Where to write. It is removed if the block raises.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix or ".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp creates the file 0600; give the result the permissions a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _write(target: Path, mode: str, writer: Callable[[IO[str]], None] | Callable[[IO[bytes]], None]) -> None:
    with atomic_path(target) as tmp, open(tmp, mode, encoding=None if "b" in mode else "utf-8") as fh:
        writer(fh)  # type: ignore[arg-type]


def atomic_write_text(target: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``target`` atomically.

    Parameters
    ----------
    target : pathlib.Path
        The file.
    text : str
        Its content.
    """
    _write(Path(target), "w", lambda fh: fh.write(text))


def atomic_write_bytes(target: Path, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically.

    Parameters
    ----------
    target : pathlib.Path
        The file.
    data : bytes
        Its content.
    """
    _write(Path(target), "wb", lambda fh: fh.write(data))
