"""The log columns of a run by name, the columns the run did not store made when they are first read.

A run does not store the log columns it knows in advance (``blucy_core::log::Log``): those that are zero in
every row (the tether's without a tether, the disturbance's without one, the current's in still water, the
waves' in calm water) and the navigation filter's ``eta_nav`` and ``nu_nav`` when it flies on the true state
(copies of ``eta`` and ``nu``). :class:`LogColumns` holds the columns the run stored and makes the others the
first time they are read, so that a result nobody reads them from never pays for them; every column reads as
the full array it stands for, in the log's order.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from blucy.schema import COLUMN_WIDTHS

__all__ = ["LogColumns"]

#: Position of each log column in the log's order (``blucy_core::log::Log::COLUMNS``).
_POSITION: dict[str, int] = {name: k for k, name in enumerate(COLUMN_WIDTHS)}


class LogColumns(Mapping[str, npt.NDArray[np.float64]]):
    """The log columns of a run by name: the arrays stored, and those not stored made on first read.

    Parameters
    ----------
    arrays : mapping of str to numpy.ndarray
        The columns stored (``t`` of shape (n,), ``eta`` of shape (n, 6), ...).
    unstored : mapping of str to tuple, optional
        The columns not stored, by name: ``("zeros", width)`` for a column of zeros, ``("copy", source)``
        for a copy of the stored column ``source``.

    Raises
    ------
    ValueError
        For an entry of ``unstored`` that is neither of those, names a column also stored, or copies a
        column that is not stored.
    """

    __slots__ = ("_arrays", "_lock", "_order", "_rows", "_unstored")

    def __init__(
        self,
        arrays: Mapping[str, npt.NDArray[np.float64]],
        unstored: Mapping[str, tuple[str, Any]] | None = None,
    ) -> None:
        self._arrays = dict(arrays)
        pending = dict(unstored or {})
        for name, spec in pending.items():
            kind = spec[0] if isinstance(spec, tuple) and len(spec) == 2 else None
            ok = (kind == "zeros" and isinstance(spec[1], int) and spec[1] >= 1) or (
                kind == "copy" and spec[1] in self._arrays
            )
            if not ok or name in self._arrays:
                raise ValueError(f"log column {name!r}: cannot stand for {spec!r}")
        self._unstored = pending
        # Threads may read the same column at once (the CSV writers beside the figures): one makes it.
        self._lock = threading.Lock()
        names = [*self._arrays, *pending]
        if pending:
            names.sort(key=lambda name: _POSITION.get(name, len(_POSITION)))
        self._order = names
        t = self._arrays.get("t")
        self._rows = len(t) if t is not None else next((len(a) for a in self._arrays.values()), 0)

    def __getitem__(self, name: str) -> npt.NDArray[np.float64]:
        arr = self._arrays.get(name)
        if arr is not None:
            return arr
        with self._lock:
            arr = self._arrays.get(name)
            if arr is None:
                kind, arg = self._unstored[name]
                if kind == "zeros":
                    arr = np.zeros(self._rows) if arg == 1 else np.zeros((self._rows, arg))
                else:
                    arr = self._arrays[arg].copy()
                # Made once: later reads give this array (a column written to keeps what was written). It is
                # among the arrays before it leaves the descriptions, so a name is always in one of them.
                self._arrays[name] = arr
                del self._unstored[name]
        return arr

    def __contains__(self, name: object) -> bool:
        return name in self._arrays or name in self._unstored

    def __iter__(self) -> Iterator[str]:
        return iter(self._order)

    def __len__(self) -> int:
        return len(self._order)

    def width(self, name: str) -> int:
        """The number of values per row of column ``name`` (1 for a column of shape (n,)), without making it.

        Parameters
        ----------
        name : str
            A column.

        Returns
        -------
        int
            Its width.
        """
        with self._lock:
            arr = self._arrays.get(name)
            spec = self._unstored[name] if arr is None else None
        if spec is not None:
            kind, arg = spec
            return int(arg) if kind == "zeros" else self.width(arg)
        return 1 if arr.ndim == 1 else int(arr.shape[1])

    def __reduce__(self) -> tuple[Any, ...]:
        return (LogColumns, (self._arrays, self._unstored))
