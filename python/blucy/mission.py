"""Missions: waypoint paths in local NED metres or geodetic coordinates, loaded from and saved to TOML.

A mission is a list of waypoints ``[north, east, down]`` in metres in a local NED frame whose origin lies
at the sea surface, so that ``down`` is the depth (positive down, never negative). It may also carry a
geodetic origin (latitude, longitude of that surface point), which lets it be written and read in geodetic
form (latitude, longitude, depth). The horizontal conversion uses :func:`pymap3d.geodetic2ned` and
:func:`pymap3d.ned2geodetic` on the WGS-84 ellipsoid with altitude ``h = -depth`` and the origin at
``h0 = 0``; the local ``down`` is the depth itself (the tangent plane's ``down`` differs from it by the
Earth's curvature, under a millimetre over a survey of a few hundred metres).

Mission file (TOML)::

    name = "paper_survey"
    description = "..."
    frame = "local"            # or "geodetic"
    # waypoints: [north, east, down] in metres (local) or [latitude, longitude, depth] (geodetic)
    waypoints = [
        [0.0, 0.0, 0.0],
        [30.0, 0.0, 5.0],
    ]

    [origin]                   # required for frame = "geodetic", optional for "local"
    latitude = 45.70
    longitude = 13.71

Errors are :class:`blucy.MissionError` (semantic) or :class:`blucy.ConfigError` (syntax, unknown key,
wrong type, file too large) and name the file, the field and, where it can be found, the line.
"""

from __future__ import annotations

import copy
import functools
import math
import os
import tomllib
import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import tomli_w

from blucy._io import atomic_write_text
from blucy._toml import find_line as _find_line
from blucy._toml import read_limited as _read_limited_text
from blucy._toml import toml_error_location
from blucy.errors import ConfigError, MissionError

__all__ = [
    "MAX_FILE_BYTES",
    "Leg",
    "Mission",
    "Origin",
    "bundled_mission",
    "geodetic_to_ned",
]

#: Largest mission file read (bytes); a 10,000-waypoint survey takes about 0.6 MB as TOML, 3 MB as a
#: QGroundControl plan.
MAX_FILE_BYTES = 16 << 20
#: A segment shorter than this horizontally is purely vertical (``path::MIN_HORIZONTAL_LENGTH``) [m].
MIN_HORIZONTAL_LENGTH = 1e-6

_TOP_KEYS = {"name", "description", "frame", "waypoints", "origin"}
_ORIGIN_KEYS = {"latitude", "longitude"}
_FRAMES = ("local", "geodetic")
_DATA = Path(__file__).parent / "data"


@dataclass(frozen=True)
class Origin:
    """Geodetic position of the local NED origin, at the sea surface (WGS-84).

    Parameters
    ----------
    latitude : float
        Latitude in degrees, in [-90, 90].
    longitude : float
        Longitude in degrees, in [-180, 180].
    """

    latitude: float
    longitude: float

    def __post_init__(self) -> None:
        _check_lat_lon(self.latitude, self.longitude, "origin")


@dataclass(frozen=True)
class Leg:
    """One straight segment of a mission, from waypoint ``index`` to ``index + 1``.

    Attributes
    ----------
    index : int
        Index of the first waypoint.
    start, end : numpy.ndarray
        The waypoints ``[north, east, down]`` [m].
    length_xy : float
        Horizontal length [m].
    dz : float
        Depth change [m] (positive: diving).
    course_deg : float
        Path tangent angle ``psi_p = atan2(dy, dx)`` (paper eq 9) in degrees.
    """

    index: int
    start: npt.NDArray[np.float64]
    end: npt.NDArray[np.float64]
    length_xy: float
    dz: float
    course_deg: float


class Mission:
    """A validated waypoint path in local NED metres, with an optional geodetic origin.

    Parameters
    ----------
    waypoints : array_like, shape (n, 3)
        ``[north, east, down]`` in metres; ``down`` is the depth (>= 0).
    name : str, optional
        Short name (used in file names and titles).
    description : str, optional
        Free text.
    origin : Origin, optional
        Geodetic position of the local origin; needed to express the mission geodetically.
    source : str, optional
        The file the mission came from (used in error messages).

    Raises
    ------
    MissionError
        If the path is unusable: fewer than 2 waypoints (there is no upper limit), a non-finite value, a
        waypoint above the surface, a repeated waypoint or a purely vertical segment.
    """

    def __init__(
        self,
        waypoints: npt.ArrayLike,
        *,
        name: str = "mission",
        description: str = "",
        origin: Origin | None = None,
        source: str | None = None,
        notes: Sequence[str] = (),
    ) -> None:
        _check_text("name", name, source, multiline=False)
        _check_text("description", description, source, multiline=True)
        self.name = name
        self.description = description
        self.origin = origin
        self.source = source
        #: What reading the file left out or changed (items not flown, survey patterns expanded, ...).
        self.notes: tuple[str, ...] = tuple(notes)
        wp = _as_waypoint_array(waypoints, source)
        _validate_local(wp, source)
        wp.setflags(write=False)
        self._waypoints = wp

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_geodetic(
        cls,
        points: npt.ArrayLike,
        origin: Origin | tuple[float, float] | None = None,
        *,
        name: str = "mission",
        description: str = "",
        source: str | None = None,
    ) -> Mission:
        """Build a mission from geodetic waypoints ``[latitude, longitude, depth]``.

        Parameters
        ----------
        points : array_like, shape (n, 3)
            Latitude and longitude in degrees (WGS-84), depth in metres (positive down).
        origin : Origin or (float, float), optional
            The local origin at the surface; by default the first waypoint's latitude and longitude.
        name, description, source : str, optional
            As for :class:`Mission`.

        Returns
        -------
        Mission
            The mission in local NED metres about ``origin``.
        """
        geo = _as_waypoint_array(points, source)
        for i, (lat, lon, depth) in enumerate(geo):
            _check_lat_lon(lat, lon, "waypoints", i, source)
            if not math.isfinite(depth):
                raise MissionError("depth is not finite", file=source, field="waypoints", index=i)
            if depth < 0.0:
                raise MissionError(
                    "waypoint above the surface (depth < 0)", file=source, field="waypoints", index=i
                )
        if origin is None:
            origin = Origin(float(geo[0, 0]), float(geo[0, 1]))
        elif not isinstance(origin, Origin):
            origin = Origin(float(origin[0]), float(origin[1]))
        local = geodetic_to_ned(geo, origin)
        return cls(local, name=name, description=description, origin=origin, source=source)

    @classmethod
    def from_toml(cls, text: str, *, source: str | None = None) -> Mission:
        """Parse and validate a mission document.

        Parameters
        ----------
        text : str
            The TOML text.
        source : str, optional
            File name for error messages.

        Returns
        -------
        Mission
            The validated mission.

        Raises
        ------
        ConfigError
            On a TOML syntax error, an unknown key or a value of the wrong type.
        MissionError
            On an unusable path (see :class:`Mission`).
        """
        if not text.strip():
            raise MissionError(
                "the file is empty: a mission needs waypoints = [[north, east, down], ...]", file=source
            )
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            line, msg = toml_error_location(exc, text)
            raise ConfigError(f"TOML syntax error: {msg}", file=source, line=line) from None
        except RecursionError:
            raise ConfigError("TOML nesting too deep", file=source) from None
        try:
            return cls._from_doc(doc, text, source)
        except (MissionError, ConfigError) as exc:
            if exc.line is None and exc.field is not None:
                raise exc.with_location(source, _find_line(text, exc.field, exc.index)) from None
            raise

    @classmethod
    def _from_doc(cls, doc: dict[str, Any], text: str, source: str | None) -> Mission:
        unknown = sorted(set(doc) - _TOP_KEYS)
        if unknown:
            raise ConfigError(
                f"unknown key (allowed: {', '.join(sorted(_TOP_KEYS))})", file=source, field=unknown[0]
            )
        name = _typed(doc, "name", str, "mission", source)
        description = _typed(doc, "description", str, "", source)
        frame = _typed(doc, "frame", str, "local", source)
        if frame not in _FRAMES:
            raise MissionError(f"must be 'local' or 'geodetic', got {frame!r}", file=source, field="frame")
        if "waypoints" not in doc:
            raise MissionError("missing (an array of [x, y, z] triples)", file=source, field="waypoints")
        raw = doc["waypoints"]
        if not isinstance(raw, list):
            raise ConfigError("must be an array of [x, y, z] triples", file=source, field="waypoints")
        rows = []
        for i, row in enumerate(raw):
            if not isinstance(row, list) or len(row) != 3 or not all(_is_number(v) for v in row):
                raise ConfigError(
                    "each waypoint must be an array of three numbers", file=source, field="waypoints", index=i
                )
            rows.append([_to_float(v, source, "waypoints", i) for v in row])
        origin = None
        if "origin" in doc:
            tab = doc["origin"]
            if not isinstance(tab, dict):
                raise ConfigError("must be a table with latitude and longitude", file=source, field="origin")
            unknown = sorted(set(tab) - _ORIGIN_KEYS)
            if unknown:
                raise ConfigError(
                    "unknown key (allowed: latitude, longitude)", file=source, field=f"origin.{unknown[0]}"
                )
            for key in ("latitude", "longitude"):
                if key not in tab:
                    raise MissionError("missing", file=source, field=f"origin.{key}")
                if not _is_number(tab[key]):
                    raise ConfigError("must be a number", file=source, field=f"origin.{key}")
            lat = _to_float(tab["latitude"], source, "origin.latitude")
            lon = _to_float(tab["longitude"], source, "origin.longitude")
            _check_lat_lon(lat, lon, "origin.latitude", None, source, lon_field="origin.longitude")
            origin = Origin(lat, lon)
        wp = np.array(rows, dtype=np.float64).reshape(-1, 3)
        if frame == "geodetic":
            if origin is None:
                raise MissionError(
                    "frame = 'geodetic' needs an [origin] table (latitude, longitude)",
                    file=source,
                    field="origin",
                    line=_find_line(text, "frame"),
                )
            return cls.from_geodetic(wp, origin, name=name, description=description, source=source)
        return cls(wp, name=name, description=description, origin=origin, source=source)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Mission:
        """Read a mission file.

        Parameters
        ----------
        path : str or os.PathLike
            The mission file, by extension: ``.toml`` (blucy's own), ``.plan`` (QGroundControl) or
            ``.waypoints``, ``.wpl``, ``.txt`` (MAVLink ``QGC WPL 110``; see :mod:`blucy.formats`). A bare
            name such as ``"paper_survey"`` also finds the missions bundled with blucy (see
            :func:`bundled_mission`).

        Returns
        -------
        Mission
            The validated mission.

        Raises
        ------
        ConfigError
            If the file cannot be read, is larger than :data:`MAX_FILE_BYTES`, or is not valid TOML.
        MissionError
            On an unusable path.
        """
        p = Path(path)
        if not p.exists() and p.parent == Path() and (_DATA / f"{p.stem}.toml").exists():
            p = _DATA / f"{p.stem}.toml"
        if p.suffix.lower() not in ("", ".toml"):
            from blucy import formats

            return formats.read(p)
        text = _read_limited(p)
        return cls.from_toml(text, source=str(path))

    # ------------------------------------------------------------------ access
    @property
    def waypoints(self) -> npt.NDArray[np.float64]:
        """Waypoints ``[north, east, down]`` [m], shape (n, 3), read-only."""
        return self._waypoints

    def __len__(self) -> int:
        return int(self._waypoints.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Mission):
            return NotImplemented
        return (
            self.name == other.name
            and self.origin == other.origin
            and np.array_equal(self._waypoints, other._waypoints)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"Mission(name={self.name!r}, waypoints={len(self)}, length={self.total_length():.1f} m"
            + (f", origin=({self.origin.latitude}, {self.origin.longitude})" if self.origin else "")
            + ")"
        )

    def legs(self) -> list[Leg]:
        """The straight segments of the path.

        Returns
        -------
        list of Leg
            ``len(self) - 1`` legs.
        """
        out = []
        for k in range(len(self) - 1):
            a, b = self._waypoints[k], self._waypoints[k + 1]
            dx, dy = float(b[0] - a[0]), float(b[1] - a[1])
            out.append(
                Leg(
                    index=k,
                    start=a,
                    end=b,
                    length_xy=math.hypot(dx, dy),
                    dz=float(b[2] - a[2]),
                    course_deg=math.degrees(math.atan2(dy, dx)),
                )
            )
        return out

    def total_length(self) -> float:
        """Horizontal length of the path [m] (the guidance's arclength, docs/scenarios.md)."""
        return float(sum(leg.length_xy for leg in self.legs()))

    def geodetic(self, origin: Origin | None = None) -> npt.NDArray[np.float64]:
        """The waypoints as ``[latitude, longitude, depth]``.

        Parameters
        ----------
        origin : Origin, optional
            The local origin; by default the mission's own.

        Returns
        -------
        numpy.ndarray, shape (n, 3)
            Degrees, degrees, metres.

        Raises
        ------
        MissionError
            If neither ``origin`` nor the mission's origin is set.
        """
        origin = origin or self.origin
        if origin is None:
            raise MissionError("a geodetic origin is needed", file=self.source, field="origin")
        wp = self._waypoints
        depth = wp[:, 2]
        # Depth is the local "down" (see from_geodetic), so the inverse must find the point at height
        # h = -depth whose tangent-plane north and east are (n, e): solve for the tangent-plane down d by a
        # fixed-point iteration on the height error (the curvature term is ~r^2 / 2R, so it converges at
        # once; three steps reach 1e-10 m at 5 km from the origin).
        import pymap3d  # on first use: it imports dateutil's parser and more (~20 ms at start-up)

        d = depth.astype(np.float64)
        for _ in range(3):
            lat, lon, h = pymap3d.ned2geodetic(
                wp[:, 0], wp[:, 1], d, origin.latitude, origin.longitude, 0.0, deg=True
            )
            d = d + (np.asarray(h) + depth)
        lat, lon, _h = pymap3d.ned2geodetic(
            wp[:, 0], wp[:, 1], d, origin.latitude, origin.longitude, 0.0, deg=True
        )
        return np.column_stack([lat, lon, depth]).astype(np.float64)

    # ------------------------------------------------------------------ output
    def to_toml(self, frame: str = "local") -> str:
        """Serialise as a mission document.

        Parameters
        ----------
        frame : {"local", "geodetic"}
            Write local metres, or latitude/longitude/depth (needs an origin).

        Returns
        -------
        str
            TOML text that :meth:`from_toml` reads back to an equal mission (geodetic: within 1 mm).
        """
        if frame not in _FRAMES:
            raise MissionError(f"frame must be 'local' or 'geodetic', got {frame!r}", field="frame")
        if frame == "geodetic":
            pts = self.geodetic()
            # 1e-9 degree is 0.1 mm of latitude: the round trip stays well below 1 mm.
            rows = [[round(float(a), 10), round(float(b), 10), round(float(c), 6)] for a, b, c in pts]
            comment = "# waypoints: [latitude (deg), longitude (deg), depth (m, positive down)], WGS-84"
        else:
            rows = [[float(v) for v in row] for row in self._waypoints]
            comment = "# waypoints: [north, east, down] in metres, local NED about the origin (down = depth)"
        head: dict[str, Any] = {"name": self.name}
        if self.description:
            head["description"] = self.description
        head["frame"] = frame
        body = tomli_w.dumps(head)
        body += comment + "\nwaypoints = [\n" + "".join(f"    {_fmt_row(r)},\n" for r in rows) + "]\n"
        if self.origin is not None:
            body += "\n" + tomli_w.dumps(
                {"origin": {"latitude": self.origin.latitude, "longitude": self.origin.longitude}}
            )
        return body

    def save(self, path: str | os.PathLike[str], frame: str = "local") -> None:
        """Write the mission to ``path`` atomically (temporary file + rename).

        Parameters
        ----------
        path : str or os.PathLike
            Target file.
        frame : {"local", "geodetic"}
            As for :meth:`to_toml`.
        """
        atomic_write_text(Path(path), self.to_toml(frame))


def bundled_mission(name: str = "paper_survey") -> Mission:
    """Load a mission shipped with blucy.

    Parameters
    ----------
    name : str
        ``"paper_survey"`` (local metres) or ``"paper_survey_geodetic"`` (off Miramare, Trieste).

    Returns
    -------
    Mission
        The mission.
    """
    # Read and validated once per process; each caller gets its own copy (the waypoints are read-only).
    return copy.copy(_bundled(name))


@functools.cache
def _bundled(name: str) -> Mission:
    """The bundled mission ``name``, read once (the package's data do not change while it runs)."""
    path = _DATA / f"{name}.toml"
    if not path.exists():
        avail = ", ".join(sorted(p.stem for p in _DATA.glob("*.toml")))
        raise MissionError(f"no bundled mission {name!r} (available: {avail})")
    return Mission.from_toml(_read_limited(path), source=str(path))


def geodetic_to_ned(points: npt.NDArray[np.float64], origin: Origin) -> npt.NDArray[np.float64]:
    """Geodetic ``[latitude, longitude, depth]`` rows to local ``[north, east, down]`` about ``origin``.

    Parameters
    ----------
    points : numpy.ndarray, shape (n, 3)
        Degrees, degrees, metres (positive down); not validated.
    origin : Origin
        The local origin at the surface.

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        North and east from :func:`pymap3d.geodetic2ned`; down = the depth.
    """
    import pymap3d  # on first use, as in Mission.geodetic

    geo = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n, e, _d = pymap3d.geodetic2ned(
        geo[:, 0], geo[:, 1], -geo[:, 2], origin.latitude, origin.longitude, 0.0, deg=True
    )
    # The local "down" is kept equal to the depth (what the vehicle's depth sensor measures) rather
    # than the tangent-plane down `_d`, which differs from it by the Earth's curvature (about 0.5 mm
    # at 80 m from the origin). North and east are pymap3d's.
    return np.column_stack([n, e, geo[:, 2]]).astype(np.float64)


# ---------------------------------------------------------------------- helpers
def _read_limited(path: Path) -> str:
    return _read_limited_text(path, MAX_FILE_BYTES)


def _fmt_row(row: Sequence[float]) -> str:
    return "[" + ", ".join(repr(float(v)) for v in row) + "]"


def _typed(doc: dict[str, Any], key: str, typ: type, default: Any, source: str | None) -> Any:
    if key not in doc:
        return default
    value = doc[key]
    if not isinstance(value, typ):
        raise ConfigError(f"must be a {typ.__name__}, got {type(value).__name__}", file=source, field=key)
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _to_float(value: float, source: str | None, field: str, index: int | None = None) -> float:
    """A TOML number as a float; refuses an integer too large for a float (tomllib's are unbounded)."""
    try:
        return float(value)
    except OverflowError:
        raise MissionError("number too large", file=source, field=field, index=index) from None


def _as_waypoint_array(waypoints: npt.ArrayLike, source: str | None) -> npt.NDArray[np.float64]:
    bad = MissionError("must be an (n, 3) array of numbers", file=source, field="waypoints")
    try:
        raw = np.asarray(waypoints)
    except (TypeError, ValueError, OverflowError):
        raise bad from None
    if raw.dtype.kind not in "iuf" and raw.dtype != object:
        raise MissionError(
            f"must be an (n, 3) array of numbers, got dtype {raw.dtype}", file=source, field="waypoints"
        )
    try:
        wp = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise bad from None
    if wp.ndim != 2 or wp.shape[1] != 3:
        raise MissionError(f"must have shape (n, 3), got {wp.shape}", file=source, field="waypoints")
    return wp


def _check_lat_lon(
    lat: float,
    lon: float,
    field: str,
    index: int | None = None,
    source: str | None = None,
    *,
    lon_field: str | None = None,
) -> None:
    if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
        raise MissionError(f"latitude {lat} outside [-90, 90]", file=source, field=field, index=index)
    if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
        raise MissionError(
            f"longitude {lon} outside [-180, 180]", file=source, field=lon_field or field, index=index
        )


#: Bidirectional-text controls: they reorder what a terminal or a viewer shows around them.
_BIDI_CONTROLS = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")


def _check_text(field: str, text: object, source: str | None, *, multiline: bool) -> None:
    """Refuse a name or description that is not text or holds control characters.

    A terminal obeys them (an ANSI escape sequence recolours or rewrites the screen) and a one-line message
    breaks on a newline; a description may have newlines and tabs.
    """
    if not isinstance(text, str):
        raise MissionError(f"must be text, got {type(text).__name__}", file=source, field=field)
    allowed = "\n\t" if multiline else ""
    for ch in text:
        if (unicodedata.category(ch) == "Cc" and ch not in allowed) or ch in _BIDI_CONTROLS:
            raise MissionError(
                f"contains the control character U+{ord(ch):04X}; use printable text",
                file=source,
                field=field,
            )


def _validate_local(wp: npt.NDArray[np.float64], source: str | None) -> None:
    """The checks of ``blucy_core::guidance::Path::new``, plus depth >= 0, with file-aware messages."""
    n = wp.shape[0]
    if n < 2:
        raise MissionError(f"a path needs at least two waypoints, got {n}", file=source, field="waypoints")
    # Vectorised (a survey has thousands of waypoints); the first offending waypoint is reported.
    for i in np.flatnonzero(~np.all(np.isfinite(wp), axis=1) | (wp[:, 2] < 0.0))[:1]:
        i = int(i)
        if not np.all(np.isfinite(wp[i])):
            raise MissionError("coordinates must be finite numbers", file=source, field="waypoints", index=i)
        raise MissionError(
            f"waypoint above the surface (down = {wp[i, 2]} < 0)", file=source, field="waypoints", index=i
        )
    # Coordinates near the float limit overflow in the difference itself: inf, refused just below.
    with np.errstate(over="ignore", invalid="ignore"):
        d = np.diff(wp, axis=0)
        length = np.hypot(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
    for i in np.flatnonzero(~np.isfinite(length))[:1]:
        raise MissionError(
            "the segment to the next waypoint is infinitely long (its coordinates are too far apart)",
            file=source,
            field="waypoints",
            index=int(i),
        )
    for i in np.flatnonzero(np.any(d, axis=1) & (length < MIN_HORIZONTAL_LENGTH))[:1]:
        raise MissionError(
            f"the segment to the next waypoint is {float(length[i]):.3g} m long, shorter than the"
            f" {MIN_HORIZONTAL_LENGTH:g} m a path can follow",
            file=source,
            field="waypoints",
            index=int(i),
        )
    for i in np.flatnonzero(~np.any(d, axis=1) | (np.hypot(d[:, 0], d[:, 1]) < MIN_HORIZONTAL_LENGTH))[:1]:
        i = int(i)
        if not np.any(d[i]):
            raise MissionError(
                "repeated waypoint: zero-length segment to the next one",
                file=source,
                field="waypoints",
                index=i,
            )
        if math.hypot(float(d[i, 0]), float(d[i, 1])) < MIN_HORIZONTAL_LENGTH:
            raise MissionError(
                "purely vertical segment to the next waypoint: its path tangent is undefined",
                file=source,
                field="waypoints",
                index=i,
            )
