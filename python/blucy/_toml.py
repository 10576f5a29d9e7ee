"""Small TOML helpers shared by the mission and configuration readers: bounded reads, key lines."""

from __future__ import annotations

import re
from pathlib import Path

from blucy.errors import ConfigError

__all__ = ["MAX_FILE_BYTES", "find_line", "read_limited", "toml_error_location"]

#: Largest TOML file read (bytes).
MAX_FILE_BYTES = 1 << 20


def read_limited(path: Path, limit: int = MAX_FILE_BYTES) -> str:
    """Read a UTF-8 text file of at most ``limit`` bytes.

    Parameters
    ----------
    path : pathlib.Path
        The file.
    limit : int, optional
        Size limit in bytes.

    Returns
    -------
    str
        Its text.

    Raises
    ------
    ConfigError
        If the file cannot be read, is too large or is not UTF-8.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > limit:
            raise ConfigError(f"file too large ({size} bytes; limit {limit})", file=str(path))
        with path.open("rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read file: {exc.strerror or exc}", file=str(path)) from None
    if len(data) > limit:
        raise ConfigError(f"file too large (limit {limit} bytes)", file=str(path))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError("file is not UTF-8 text", file=str(path)) from None


_AT_LINE_RE = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")


def toml_error_location(exc: Exception) -> tuple[int | None, str]:
    """Line and bare message of a :class:`tomllib.TOMLDecodeError`.

    Python 3.14 gives ``exc.lineno`` and ``exc.msg``; 3.11-3.13 only append ``(at line L, column C)``
    to the message.

    Parameters
    ----------
    exc : Exception
        The decode error.

    Returns
    -------
    tuple of (int or None, str)
        1-based line (None if unknown) and the message without the location.
    """
    text = str(exc)
    line = getattr(exc, "lineno", None)
    msg = getattr(exc, "msg", None) or text
    m = _AT_LINE_RE.search(msg)
    if m:
        line = line or int(m.group(1))
        msg = msg[: m.start()]
    return line, msg


_KEY_RE = re.compile(r"^\s*([A-Za-z0-9_\-\.\"']+)\s*=")
_TABLE_RE = re.compile(r"^\s*\[\s*([A-Za-z0-9_\-\.]+)\s*\]")
_ARRAY_TABLE_RE = re.compile(r"^\s*\[\[\s*([A-Za-z0-9_\-\.]+)\s*\]\]")


def find_line(text: str, field: str, index: int | None = None) -> int | None:
    """Best-effort 1-based line of a field in a TOML document.

    Parameters
    ----------
    text : str
        The document.
    field : str
        Dotted name, e.g. ``"guidance.u_d"``, ``"waypoints"``, ``"thrusters.diameter"``.
    index : int, optional
        For an array value: the element (the ``index``-th inner array); for a key inside an array of
        tables (``[[thrusters]]``): which table.

    Returns
    -------
    int or None
        The line, or None if it cannot be found (e.g. the key is absent and a default was used).
    """
    parts = field.split(".")
    table, key = ".".join(parts[:-1]), parts[-1]
    current = ""
    array_count: dict[str, int] = {}
    current_index: int | None = None
    lines = text.splitlines()
    for lineno, line in enumerate(lines, start=1):
        m = _ARRAY_TABLE_RE.match(line)
        if m:
            current = m.group(1)
            current_index = array_count.get(current, 0)
            array_count[current] = current_index + 1
            continue
        m = _TABLE_RE.match(line)
        if m:
            current, current_index = m.group(1), None
            if current == field:
                return lineno
            continue
        m = _KEY_RE.match(line)
        if not m or m.group(1).strip("\"'") != key or current != table:
            continue
        if current_index is not None:
            if index is None or current_index == index:
                return lineno
            continue
        if index is None:
            return lineno
        return _find_element_line(lines, lineno - 1, line.index("=") + 1, index) or lineno
    return None


def _find_element_line(lines: list[str], start: int, col: int, index: int) -> int | None:
    """Line of the ``index``-th inner array of the array value that starts at ``lines[start][col:]``."""
    depth = 0
    count = -1
    for lineno in range(start, len(lines)):
        line = lines[lineno].split("#", 1)[0]
        segment = line[col:] if lineno == start else line
        for ch in segment:
            if ch == "[":
                depth += 1
                if depth == 2:
                    count += 1
                    if count == index:
                        return lineno + 1
            elif ch == "]":
                depth -= 1
                if depth == 0:
                    return None
    return None
