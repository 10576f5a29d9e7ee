"""One run per output directory: a lock, and ``--overwrite`` that replaces the previous run's files.

Two commands writing into one directory at once would mix their files; an overwrite that only adds would
leave the previous run's files beside the new ones.

Every command that writes a directory records the files it wrote in ``blucy-files.txt`` there. With
``--overwrite`` the files listed by the previous run are removed before the new run writes, so the
directory then holds exactly one run (files that blucy did not write are left alone). While a command
writes, it holds an exclusive lock on ``blucy-run.lock`` (``fcntl.flock``, released by the operating system
even if the process dies); a second command aimed at the same directory is refused at once.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from blucy._io import atomic_write_text
from blucy.errors import BlucyError

__all__ = ["LOCK", "MANIFEST", "OutputDir", "output_dir"]

#: The list of files the last run wrote, one name a line.
MANIFEST = "blucy-files.txt"
#: The lock file held while a run writes.
LOCK = "blucy-run.lock"
_OWN = {MANIFEST, LOCK}


class OutputDir:
    """An output directory held for one run: call :meth:`record` with every file written."""

    def __init__(self, path: Path, previous: list[str] | None = None) -> None:
        self.path = path
        self._written: list[str] = list(previous or [])
        self._before = {p.name for p in path.iterdir()}
        # How many names the manifest on disk lists (None: not written by this run yet).
        self._on_disk: int | None = None

    def record(self, files: list[Path]) -> None:
        """Add ``files`` (inside the directory) to the manifest, written at once (atomically).

        The manifest is written when it gains a name, or the first time; a call that adds nothing to
        the manifest already written leaves it as it is (the same bytes).
        """
        for f in files:
            name = f.name if f.parent.resolve() == self.path.resolve() else str(f)
            if name not in self._written:
                self._written.append(name)
        if self._on_disk == len(self._written):
            return
        atomic_write_text(self.path / MANIFEST, "".join(n + "\n" for n in self._written))
        self._on_disk = len(self._written)

    def record_new(self) -> None:
        """Add every file that appeared in the directory since it was held (not the lock or manifest)."""
        self.record(
            sorted(p for p in self.path.iterdir() if p.name not in self._before and p.name not in _OWN)
        )


def _previous_files(path: Path) -> list[Path]:
    manifest = path / MANIFEST
    if not manifest.is_file():
        return []
    names = [line.strip() for line in manifest.read_text(encoding="utf-8", errors="replace").splitlines()]
    # Only plain names of files directly in the directory: a manifest never makes blucy delete elsewhere.
    return [path / n for n in names if n and "/" not in n and "\\" not in n and n not in {".", ".."}]


def _user_files(path: Path) -> list[Path]:
    return [p for p in path.iterdir() if p.name not in _OWN]


@contextlib.contextmanager
def output_dir(path: Path, overwrite: bool, *, keep: bool = False) -> Iterator[OutputDir]:
    """Hold ``path`` for one run (module docs).

    Parameters
    ----------
    path : pathlib.Path
        The output directory (created if missing).
    overwrite : bool
        Replace the previous run's files (``--overwrite``); without it a non-empty directory is refused.
    keep : bool, optional
        Accept a non-empty directory and keep the previous run's files, adding to its list (a campaign
        that resumes, or whose own store refuses earlier results); ``overwrite`` still removes them.

    Yields
    ------
    OutputDir
        Record the files written with :meth:`OutputDir.record`.

    Raises
    ------
    BlucyError
        ``path`` is a file, is not empty without ``overwrite``, or another run is writing into it (all
        naming ``--out``).
    """
    if path.exists() and not path.is_dir():
        raise BlucyError(f"output path {path} exists and is not a directory", field="--out")
    if path.exists() and _user_files(path) and not overwrite and not keep:
        raise BlucyError(
            f"output directory {path} is not empty; pass --overwrite to replace its files, or --out DIR",
            field="--out",
        )
    path.mkdir(parents=True, exist_ok=True)
    fd = os.open(path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            import fcntl

            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # not POSIX: no lock, the rest still holds
            pass
        except OSError:
            raise BlucyError(
                f"another blucy run is writing into {path}; wait for it to finish or choose another --out",
                field="--out",
            ) from None
        previous: list[str] = []
        if overwrite:
            for old in _previous_files(path):
                with contextlib.suppress(FileNotFoundError, IsADirectoryError, PermissionError):
                    old.unlink()
            with contextlib.suppress(FileNotFoundError):
                (path / MANIFEST).unlink()
        elif keep:
            previous = [p.name for p in _previous_files(path)]
        held = OutputDir(path, previous)
        try:
            yield held
        finally:
            # Whatever the command wrote, even if it was interrupted or a later write failed.
            with contextlib.suppress(OSError):
                held.record_new()
    finally:
        with contextlib.suppress(OSError):
            (path / LOCK).unlink()
        os.close(fd)
