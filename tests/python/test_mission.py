"""Missions: TOML round trips, geodetic conversion against known points, validation errors."""

from __future__ import annotations

import math

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import blucy
from blucy import ConfigError, Mission, MissionError, Origin

PAPER = np.array(
    [
        *([0, 0, 0], [30, 0, 5], [80, 0, 5], [80, 10, 5], [30, 10, 5], [30, 20, 5], [80, 20, 5]),
        *([80, 30, 5], [30, 30, 5], [30, 40, 5], [80, 40, 5], [80, 50, 5], [30, 50, 5], [30, 60, 5]),
        [80, 60, 5],
    ],
    dtype=float,
)


def test_paper_survey_is_design_section_5(repo):
    m = Mission.load(repo / "python" / "blucy" / "data" / "paper_survey.toml")
    assert len(m) == 15
    np.testing.assert_array_equal(m.waypoints, PAPER)
    # "About 440 m of path": 30 + 50 + 6 * (10 + 50) ... exactly 440 m horizontally.
    assert m.total_length() == pytest.approx(440.0)
    assert m.origin == Origin(45.70, 13.71)


def test_geodetic_file_matches_local_within_a_millimetre(repo):
    local = Mission.load(repo / "python" / "blucy" / "data" / "paper_survey.toml")
    geo = Mission.load(repo / "python" / "blucy" / "data" / "paper_survey_geodetic.toml")
    assert np.abs(geo.waypoints - local.waypoints).max() < 1e-3
    # Off Miramare, Trieste.
    assert geo.origin is not None
    assert abs(geo.origin.latitude - 45.70) < 0.01
    assert abs(geo.origin.longitude - 13.71) < 0.01


def test_bundled_missions_are_the_shipped_files(repo):
    for name in ("paper_survey", "paper_survey_geodetic"):
        assert blucy.bundled_mission(name) == Mission.load(
            repo / "python" / "blucy" / "data" / f"{name}.toml"
        )
    # A bare name finds the bundled file.
    assert Mission.load("paper_survey") == blucy.bundled_mission("paper_survey")


def test_origin_maps_to_zero():
    m = Mission.from_geodetic([[45.70, 13.71, 0.0], [45.701, 13.71, 2.0]], origin=(45.70, 13.71))
    np.testing.assert_allclose(m.waypoints[0], [0.0, 0.0, 0.0], atol=1e-9)


def test_one_arcsecond_of_latitude_is_about_31_m_north():
    m = Mission.from_geodetic([[45.70, 13.71, 0.0], [45.70 + 1 / 3600, 13.71, 0.0]])
    north, east, down = m.waypoints[1]
    # Meridian radius of curvature at 45.7 N: M = a (1 - e^2) / (1 - e^2 sin^2 phi)^1.5 = 6367.5 km.
    a, e2 = 6378137.0, 6.69437999014e-3
    phi = math.radians(45.70)
    m_radius = a * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5
    assert north == pytest.approx(m_radius * math.radians(1 / 3600), rel=1e-4)
    assert 30.8 < north < 31.0
    assert abs(east) < 1e-6
    assert down == 0.0


def test_one_arcsecond_of_longitude_shrinks_with_cos_latitude():
    m = Mission.from_geodetic([[45.70, 13.71, 0.0], [45.70, 13.71 + 1 / 3600, 0.0]])
    east = m.waypoints[1, 1]
    # Prime-vertical radius N = a / sqrt(1 - e^2 sin^2 phi); a parallel has radius N cos(phi).
    a, e2 = 6378137.0, 6.69437999014e-3
    phi = math.radians(45.70)
    n_radius = a / math.sqrt(1 - e2 * math.sin(phi) ** 2)
    assert east == pytest.approx(n_radius * math.cos(phi) * math.radians(1 / 3600), rel=1e-4)


def test_depth_is_down():
    m = Mission.from_geodetic([[45.70, 13.71, 0.0], [45.7003, 13.71, 7.5]])
    assert m.waypoints[1, 2] == 7.5
    np.testing.assert_allclose(m.geodetic()[:, 2], [0.0, 7.5])


@settings(max_examples=40, deadline=None)
@given(
    lat0=st.floats(-80, 80),
    lon0=st.floats(-179, 179),
    pts=st.lists(
        st.tuples(st.floats(-2000, 2000), st.floats(-2000, 2000), st.floats(0, 500)), min_size=2, max_size=6
    ),
)
def test_geodetic_round_trip_below_a_millimetre(lat0, lon0, pts):
    wp = np.array(pts)
    wp = wp[np.r_[True, np.hypot(*np.diff(wp[:, :2], axis=0).T) > 1e-3]]
    if len(wp) < 2:
        return
    m = Mission(wp, origin=Origin(lat0, lon0))
    back = Mission.from_toml(m.to_toml("geodetic"))
    assert np.abs(back.waypoints - m.waypoints).max() < 1e-3


def test_local_toml_round_trip_is_exact(tmp_path):
    m = Mission(PAPER * 1.2345, name="scaled", description="x", origin=Origin(10.0, 20.0))
    path = tmp_path / "m.toml"
    m.save(path)
    back = Mission.load(path)
    assert back == m
    np.testing.assert_array_equal(back.waypoints, m.waypoints)
    assert back.description == "x"


def test_pymap3d_agrees_with_our_conversion():
    m = Mission(PAPER, origin=Origin(45.70, 13.71))
    lat, lon, _h = pymap3d.ned2geodetic(80.0, 60.0, 5.0, 45.70, 13.71, 0.0)
    np.testing.assert_allclose(m.geodetic()[-1], [lat, lon, 5.0], rtol=0, atol=1e-12)


# ---------------------------------------------------------------------- validation
def _err(text: str, exc=MissionError):
    with pytest.raises(exc) as info:
        Mission.from_toml(text, source="bad.toml")
    return info.value


WP_HEADER = 'name = "t"\nframe = "local"\nwaypoints = [\n'


def test_too_few_waypoints():
    e = _err(WP_HEADER + "  [0.0, 0.0, 0.0],\n]\n")
    assert "at least two" in str(e)
    assert e.file == "bad.toml"
    assert e.field == "waypoints"


def test_repeated_waypoint_names_index_and_line():
    e = _err(WP_HEADER + "  [0.0, 0.0, 0.0],\n  [10.0, 0.0, 1.0],\n  [10.0, 0.0, 1.0],\n]\n")
    assert e.index == 1
    assert e.line == 5
    assert "repeated" in str(e)
    assert str(e).startswith("bad.toml:5: waypoints[1]")


def test_purely_vertical_segment():
    e = _err(WP_HEADER + "  [0.0, 0.0, 0.0],\n  [0.0, 0.0, 5.0],\n  [10.0, 0.0, 5.0],\n]\n")
    assert e.index == 0
    assert "vertical" in str(e)


def test_waypoint_above_surface():
    e = _err(WP_HEADER + "  [0.0, 0.0, 0.0],\n  [10.0, 0.0, -1.0],\n]\n")
    assert e.index == 1
    assert e.line == 5
    assert "surface" in str(e)


def test_non_finite_waypoint():
    e = _err(WP_HEADER + "  [0.0, 0.0, 0.0],\n  [nan, 0.0, 1.0],\n]\n")
    assert e.index == 1


def test_geodetic_needs_origin():
    e = _err('frame = "geodetic"\nwaypoints = [[45.7, 13.7, 0.0], [45.71, 13.7, 1.0]]\n')
    assert e.field == "origin"


def test_latitude_out_of_range():
    text = (
        'frame = "geodetic"\nwaypoints = [[45.7, 13.7, 0.0], [95.0, 13.7, 1.0]]\n'
        "[origin]\nlatitude = 45.7\nlongitude = 13.7\n"
    )
    e = _err(text)
    assert e.index == 1
    assert "latitude" in str(e)


def test_origin_latitude_out_of_range():
    with pytest.raises(MissionError):
        Origin(91.0, 0.0)
    with pytest.raises(MissionError):
        Origin(0.0, 181.0)


def test_unknown_key_is_a_config_error_with_line():
    e = _err(WP_HEADER + "  [0.0, 0.0, 0.0],\n  [10.0, 0.0, 1.0],\n]\nspeed = 3\n", ConfigError)
    assert e.field == "speed"
    assert e.line == 7


def test_unknown_origin_key():
    e = _err(
        WP_HEADER
        + "  [0.0, 0.0, 0.0],\n  [10.0, 0.0, 1.0],\n]\n[origin]\nlatitude = 1\nlongitude = 2\nalt = 3\n",
        ConfigError,
    )
    assert e.field == "origin.alt"
    assert e.line == 10


def test_wrong_types():
    assert _err("name = 3\nwaypoints = [[0, 0, 0], [1, 0, 0]]\n", ConfigError).field == "name"
    e = _err('waypoints = [[0, 0, 0], [1, "a", 0]]\n', ConfigError)
    assert e.index == 1
    assert _err("waypoints = [[0, 0, 0], [1, 0]]\n", ConfigError).index == 1
    assert _err('waypoints = "none"\n', ConfigError).field == "waypoints"
    assert _err('frame = "ecef"\nwaypoints = [[0, 0, 0], [1, 0, 0]]\n').field == "frame"


def test_syntax_error_carries_line():
    e = _err("name = 't'\nwaypoints = [[0, 0, 0],\n  [1, 0 0]]\n", ConfigError)
    assert e.line == 3
    assert "bad.toml:3" in str(e)


def test_missing_waypoints():
    assert _err('name = "x"\n').field == "waypoints"


def test_file_size_limit(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (blucy.mission.MAX_FILE_BYTES + 10) + "\n")
    with pytest.raises(ConfigError, match="too large"):
        Mission.load(big)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        Mission.load(tmp_path / "nope.toml")


def test_errors_are_value_errors():
    with pytest.raises(ValueError):
        Mission([[0, 0, 0]])
    assert issubclass(MissionError, blucy.BlucyError)


def test_legs():
    legs = Mission(PAPER).legs()
    assert len(legs) == 14
    assert legs[0].dz == 5.0
    assert legs[0].length_xy == 30.0
    assert legs[2].course_deg == pytest.approx(90.0)
    assert legs[3].course_deg == pytest.approx(180.0)


def test_bundled_missions_are_read_once_and_handed_out_as_copies():
    a = blucy.bundled_mission("paper_survey")
    a.name = "renamed by a caller"
    b = blucy.bundled_mission("paper_survey")
    assert b.name != a.name
    assert b is not a
    # The waypoints are shared, and nobody can change them.
    assert not b.waypoints.flags.writeable
    with pytest.raises(ValueError):
        a.waypoints[0, 0] = 1.0
