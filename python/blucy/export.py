"""Tracks on a map and line-by-line reports: GeoJSON, KML, latitude/longitude and ``lines.csv``.

For a mission with a geodetic origin, the planned path and the flown tracks are written as GeoJSON
(RFC 7946: ``[longitude, latitude, altitude]`` with altitude ``-depth``, opens in QGIS) and KML (opens
in Google Earth; clamped to the sea surface, the depth kept as the altitude value and in the
descriptions). The local north/east of a track are turned into latitude/longitude with
:func:`pymap3d.ned2geodetic` about the origin (as :meth:`blucy.Mission.geodetic` does), after thinning
the track with the Douglas-Peucker algorithm (:func:`shapely.simplify`) to a tolerance of
:data:`TRACK_TOLERANCE` metres: a 30 km survey logged at 20 Hz keeps a few thousand points instead of a
million, and no dropped point is farther than the tolerance from the drawn line.

:func:`line_report` is the per-line report: for every leg of the mission (leg ``k`` from waypoint ``k``
to ``k + 1``; on a lawnmower from :mod:`blucy.survey` the even legs are the survey lines, the odd ones the
turns between them), the time spent on it, the cross-track error RMS and maximum and the depth error
RMS and maximum on its straight part: the core's per-leg errors (``SimulationResult.legs``, outside the
turn windows of ``[metrics] turn_window`` and after the settle time, as the metrics' "straight legs").
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from html import escape as _html_escape
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pymap3d
import shapely

from blucy._io import atomic_write_text
from blucy.errors import MissionError

if TYPE_CHECKING:
    from blucy.mission import Mission, Origin
    from blucy.results import SimulationResult

__all__ = [
    "LINE_COLUMNS",
    "TRACK_TOLERANCE",
    "geojson",
    "kml",
    "latlon",
    "line_report",
    "lines_csv",
    "write_map_files",
]

#: Douglas-Peucker tolerance of the tracks drawn on maps [m].
TRACK_TOLERANCE = 0.05

#: Columns of ``lines.csv``.
LINE_COLUMNS = (
    "run",
    "line",
    "from_wp",
    "to_wp",
    "length_m",
    "duration_s",
    "samples",
    "xte_rms_m",
    "xte_max_m",
    "depth_err_rms_m",
    "depth_err_max_m",
)


def _xml_escape(text: str) -> str:
    """``text`` with ``&``, ``<`` and ``>`` as XML entities (what ``xml.sax.saxutils.escape`` does).

    :func:`html.escape` without quotes replaces exactly these three; ``xml.sax.saxutils`` would import
    ``urllib.request`` (a large part of the start-up of a run that writes its KML track).
    """
    return _html_escape(text, quote=False)


def latlon(north: npt.ArrayLike, east: npt.ArrayLike, origin: Origin) -> tuple[np.ndarray, np.ndarray]:
    """Latitude and longitude [deg] of local ``north``, ``east`` [m] about ``origin`` (WGS-84).

    The inverse of :func:`blucy.mission.geodetic_to_ned` at the surface (pymap3d's tangent plane; at depth
    the difference is below a millimetre over a survey).
    """
    n = np.asarray(north, dtype=np.float64)
    e = np.asarray(east, dtype=np.float64)
    lat, lon, _h = pymap3d.ned2geodetic(
        n, e, np.zeros_like(n), origin.latitude, origin.longitude, 0.0, deg=True
    )
    return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)


def _need_origin(mission: Mission | None) -> Origin:
    if mission is None or mission.origin is None:
        raise MissionError("maps need the mission's geodetic origin", field="origin")
    return mission.origin


def _thin(ned: npt.NDArray[np.float64], tolerance: float) -> npt.NDArray[np.float64]:
    """Douglas-Peucker thinning of a track ``[north, east, down]``.

    The tolerance is horizontal; GEOS keeps the depth of the points it keeps.
    """
    if len(ned) <= 2 or tolerance <= 0:
        return ned
    line = shapely.LineString(ned)
    thin = shapely.simplify(line, tolerance, preserve_topology=False)
    return np.asarray(shapely.get_coordinates(thin, include_z=True), dtype=np.float64)


def _track(res: SimulationResult, tolerance: float) -> npt.NDArray[np.float64]:
    eta = np.asarray(res.eta)
    finite = np.all(np.isfinite(eta[:, :3]), axis=1)
    return _thin(eta[finite, :3], tolerance)


def _coords(ned: npt.NDArray[np.float64], origin: Origin) -> list[list[float]]:
    """GeoJSON positions ``[longitude, latitude, -depth]``."""
    lat, lon = latlon(ned[:, 0], ned[:, 1], origin)
    return [
        [round(float(lo), 9), round(float(la), 9), round(-float(d), 3) + 0.0]
        for la, lo, d in zip(lat, lon, ned[:, 2], strict=True)
    ]


def geojson(
    mission: Mission, results: Sequence[SimulationResult] = (), *, tolerance: float = TRACK_TOLERANCE
) -> dict[str, Any]:
    """The planned path, its waypoints and the flown tracks as a GeoJSON FeatureCollection.

    Parameters
    ----------
    mission : Mission
        The mission (with an origin).
    results : sequence of SimulationResult, optional
        Runs whose tracks to add.
    tolerance : float, optional
        Track thinning tolerance [m].

    Returns
    -------
    dict
        The GeoJSON document (``json.dumps`` it).
    """
    return _geojson(mission, _track_coords(mission, results, tolerance), tolerance)


def _track_coords(
    mission: Mission, results: Sequence[SimulationResult], tolerance: float
) -> list[tuple[SimulationResult, list[list[float]]]]:
    """Each run with a track of two points or more, with its thinned track's :func:`_coords`."""
    origin = _need_origin(mission)
    tracks = [(res, _track(res, tolerance)) for res in results]
    return [(res, _coords(track, origin)) for res, track in tracks if len(track) >= 2]


def _geojson(
    mission: Mission, tracks: Sequence[tuple[SimulationResult, list[list[float]]]], tolerance: float
) -> dict[str, Any]:
    """:func:`geojson` of the tracks made by :func:`_track_coords`."""
    origin = _need_origin(mission)
    wp = mission.waypoints
    features: list[dict[str, Any]] = [
        {
            "type": "Feature",
            "properties": {"name": f"{mission.name}: planned path", "kind": "planned", "waypoints": len(wp)},
            "geometry": {"type": "LineString", "coordinates": _coords(wp, origin)},
        },
        {
            "type": "Feature",
            "properties": {"name": f"{mission.name}: waypoints", "kind": "waypoints"},
            "geometry": {"type": "MultiPoint", "coordinates": _coords(wp, origin)},
        },
    ]
    for res, coords in tracks:
        features.append(
            {
                "type": "Feature",
                "properties": {
                    "name": f"{res.label}: flown track",
                    "kind": "track",
                    "status": res.status.kind,
                    "duration_s": res.status.time,
                    "simplified_tolerance_m": tolerance,
                },
                "geometry": {"type": "LineString", "coordinates": coords},
            }
        )
    return {"type": "FeatureCollection", "name": mission.name, "features": features}


def kml(
    mission: Mission, results: Sequence[SimulationResult] = (), *, tolerance: float = TRACK_TOLERANCE
) -> str:
    """The planned path and the flown tracks as a KML document (Google Earth).

    Parameters
    ----------
    mission : Mission
        The mission (with an origin).
    results : sequence of SimulationResult, optional
        Runs whose tracks to add.
    tolerance : float, optional
        Track thinning tolerance [m].

    Returns
    -------
    str
        The KML text; names are XML-escaped.
    """
    return _kml(mission, _track_coords(mission, results, tolerance), tolerance)


def _kml(
    mission: Mission, tracks: Sequence[tuple[SimulationResult, list[list[float]]]], tolerance: float
) -> str:
    """:func:`kml` of the tracks made by :func:`_track_coords`."""
    origin = _need_origin(mission)

    def text(positions: list[list[float]]) -> str:
        return "\n".join(f"{lon:.9f},{lat:.9f},{alt:.3f}" for lon, lat, alt in positions)

    def placemark(name: str, desc: str, style: str, pos: list[list[float]]) -> str:
        return (
            f"  <Placemark>\n    <name>{_xml_escape(name)}</name>\n"
            f"    <description>{_xml_escape(desc)}</description>\n"
            f"    <styleUrl>#{style}</styleUrl>\n    <LineString>\n      <tessellate>1</tessellate>\n"
            "      <altitudeMode>clampToGround</altitudeMode>\n"
            f"      <coordinates>\n{text(pos)}\n      </coordinates>\n    </LineString>\n  </Placemark>\n"
        )

    depth = mission.waypoints[:, 2]
    body = placemark(
        f"{mission.name}: planned path",
        f"{len(mission)} waypoints, {mission.total_length():.0f} m, "
        f"depth {depth.min():g} to {depth.max():g} m (altitude values are -depth)",
        "planned",
        _coords(mission.waypoints, origin),
    )
    for res, coords in tracks:
        body += placemark(
            f"{res.label}: flown track",
            f"status {res.status.kind}, {res.status.time:.0f} s; thinned to {tolerance} m",
            "track",
            coords,
        )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<kml xmlns="http://www.opengis.net/kml/2.2">\n<Document>\n'
        f"  <name>{_xml_escape(mission.name)}</name>\n"
        '  <Style id="planned"><LineStyle><color>ff000000</color><width>1</width></LineStyle></Style>\n'
        '  <Style id="track"><LineStyle><color>ff0000ff</color><width>2</width></LineStyle></Style>\n'
        f"{body}</Document>\n</kml>\n"
    )


def line_report(res: SimulationResult, mission: Mission | None = None) -> list[dict[str, Any]]:
    """Per-leg tracking report of one run (see the module documentation).

    Parameters
    ----------
    res : SimulationResult
        The run.
    mission : Mission, optional
        Its mission (default: ``res.mission``).

    Returns
    -------
    list of dict
        One row per leg, keys :data:`LINE_COLUMNS`; legs never reached have 0 samples and NaN errors.
    """
    mission = mission or res.mission
    if mission is None:
        raise MissionError("the run has no mission", field="mission")
    legs = mission.legs()
    # The errors on each leg's straight part are the core's (docs/metrics.md): one definition for the
    # metrics, metrics.json and this report.
    errors = {row["leg"]: row for row in res.legs()}
    seg = np.asarray(res.segment).astype(np.intp)
    t = np.asarray(res.t)
    # Rows are in time order and the active segment only moves forward: one pass by sorted boundaries.
    order = np.argsort(seg, kind="stable")
    bounds = np.searchsorted(seg[order], np.arange(len(legs) + 1))
    rows = []
    for k, leg in enumerate(legs):
        idx = order[bounds[k] : bounds[k + 1]]
        e = errors.get(k, {})
        rows.append(
            {
                "run": res.label,
                "line": k,
                "from_wp": k,
                "to_wp": k + 1,
                "length_m": leg.length_xy,
                "duration_s": float(t[idx[-1]] - t[idx[0]]) if len(idx) else 0.0,
                "samples": len(idx),
                "xte_rms_m": e.get("xte_rms", math.nan),
                "xte_max_m": e.get("xte_max", math.nan),
                "depth_err_rms_m": e.get("depth_rms", math.nan),
                "depth_err_max_m": e.get("depth_max", math.nan),
            }
        )
    return rows


def lines_csv(results: Sequence[SimulationResult], mission: Mission | None = None) -> str:
    """``lines.csv``: :func:`line_report` of every run, one header line of :data:`LINE_COLUMNS`."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=LINE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for res in results:
        for row in line_report(res, mission):
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def write_map_files(
    out_dir: str | os.PathLike[str], mission: Mission, results: Sequence[SimulationResult]
) -> list[Path]:
    """Write ``lines.csv`` and, for a mission with an origin, ``tracks.geojson`` and ``tracks.kml``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out = Path(out_dir)
    written = [out / "lines.csv"]
    atomic_write_text(written[0], lines_csv(results, mission))
    if mission.origin is not None:
        # Each track thinned and converted once, for both files.
        tracks = _track_coords(mission, results, TRACK_TOLERANCE)
        atomic_write_text(
            out / "tracks.geojson", json.dumps(_geojson(mission, tracks, TRACK_TOLERANCE)) + "\n"
        )
        atomic_write_text(out / "tracks.kml", _kml(mission, tracks, TRACK_TOLERANCE))
        written += [out / "tracks.geojson", out / "tracks.kml"]
    return written
