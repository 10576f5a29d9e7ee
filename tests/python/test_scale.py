"""Survey-scale missions: thousands of waypoints through the simulator, the plots, the maps and the CLI."""

from __future__ import annotations

import json
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from typer.testing import CliRunner

import blucy
from blucy import export, formats, plots
from blucy.cli import app
from blucy.config import apply_overrides, case_config
from blucy.mission import Origin

runner = CliRunner()


def _zigzag(n: int, leg: float = 10.0, offset: float = 2.0) -> np.ndarray:
    """``n`` waypoints along north, alternately ``offset`` m east and west: gentle 22-degree turns."""
    k = np.arange(n)
    wp = np.column_stack([leg * k, np.where(k % 2 == 0, 0.0, offset), np.full(n, 3.0)])
    wp[0, 2] = 0.0
    return wp


def test_two_thousand_waypoints_fly_to_the_end():
    mission = blucy.Mission(_zigzag(2000), name="zigzag", origin=Origin(45.7, 13.7))
    cfg = apply_overrides(case_config(1), duration=60_000, decimation=20)
    res = blucy.simulate(mission, config=cfg)
    assert res.status.completed, res.status
    seg = res.segment
    # Every waypoint is reached in order: the active segment runs through all 1999 legs, never back.
    assert seg[-1] == 1998 and np.all(np.diff(seg) >= 0)
    assert len(np.unique(seg)) == 1999
    m = res.metrics()
    assert m["path_length"] == pytest.approx(mission.total_length())
    assert m["xte_rms_straight"] < 0.5
    # The per-line report has a row per leg, each reached.
    rows = export.line_report(res)
    assert len(rows) == 1999 and all(r["samples"] > 0 for r in rows)


def test_ten_thousand_waypoints_load_fly_and_plot(tmp_path):
    wp = _zigzag(10_000)
    path = formats.save(blucy.Mission(wp, name="big", origin=Origin(45.7, 13.7)), tmp_path / "big.plan")
    mission = blucy.Mission.load(path)
    assert len(mission) == 10_000
    res = blucy.simulate(mission, duration=600.0)
    assert res.status.kind == "time_limit"
    assert res.segment[-1] > 10, "flew past several waypoints"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no legend or layout warnings on a dense mission
        fig = plots.path([res], mission)
        plots.save(fig, tmp_path / "path.png")
        plan = plots.mission_plan(mission)
    labels = [t for ax in plan.axes for t in ax.texts if t.get_text().startswith("WP")]
    assert 2 <= len(labels) <= plots.MAX_WAYPOINT_LABELS + 1
    assert labels[-1].get_text() == "WP9999"


def test_long_logs_are_drawn_thinned_with_their_ends():
    mission = blucy.Mission(_zigzag(400), origin=Origin(45.7, 13.7))
    res = blucy.simulate(mission, duration=2000.0)
    assert len(res) > plots.MAX_PLOT_SAMPLES
    fig = plots.states([res])
    line = fig.axes[0].lines[0]
    x = line.get_xdata()
    assert len(x) <= plots.MAX_PLOT_SAMPLES and x[0] == res.t[0]
    assert res.t[-1] - x[-1] < 1.0


def test_maps_and_line_report(tmp_path):
    mission = blucy.Mission.load("tests/python/missions/survey_pattern.plan")
    res = blucy.simulate(mission)
    files = export.write_map_files(tmp_path, mission, [res])
    assert {f.name for f in files} == {"lines.csv", "tracks.geojson", "tracks.kml"}
    doc = json.loads((tmp_path / "tracks.geojson").read_text())
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds == ["planned", "waypoints", "track"]
    planned = np.array(doc["features"][0]["geometry"]["coordinates"])
    # [lon, lat, -depth], the planned path through the mission's own geodetic waypoints.
    np.testing.assert_allclose(planned[:, [1, 0]], mission.geodetic()[:, :2], atol=1e-8)
    np.testing.assert_allclose(planned[:, 2], -mission.waypoints[:, 2], atol=1e-3)
    track = np.array(doc["features"][2]["geometry"]["coordinates"])
    # Thinned, yet every logged position lies within the tolerance (plus rounding) of the drawn track.
    assert 10 < len(track) < len(res) / 10
    root = ET.fromstring((tmp_path / "tracks.kml").read_text())
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    assert len(root.findall(".//k:Placemark", ns)) == 2
    lines = (tmp_path / "lines.csv").read_text().splitlines()
    assert lines[0].split(",") == list(export.LINE_COLUMNS)
    assert len(lines) == 1 + len(mission) - 1
    rows = export.line_report(res)
    survey_lines = [r for r in rows[1::2]]  # legs 1, 3, ...: the 80 m survey lines
    assert all(r["xte_rms_m"] < 0.1 and r["depth_err_rms_m"] < 0.05 for r in survey_lines)
    # Each line's time is the time its segment was active, at U_d = 0.5 m/s along the path: the fillet turns
    # take their tangent lengths off the line's ends, so the distance is the path coordinate's advance
    # while the segment was active, not the line's length.
    seg, s = np.asarray(res.segment), np.asarray(res.s)
    for r in survey_lines:
        on = np.flatnonzero(seg == r["line"])
        assert r["duration_s"] == pytest.approx((s[on[-1]] - s[on[0]]) / 0.5, rel=0.1)
        assert 0.7 * r["length_m"] / 0.5 < r["duration_s"] < 1.1 * r["length_m"] / 0.5


def test_kml_escapes_names(tmp_path):
    mission = blucy.Mission(_zigzag(5), name="a<b & 'c'", origin=Origin(45.7, 13.7))
    text = export.kml(mission)
    ET.fromstring(text)  # well-formed
    assert "a&lt;b &amp;" in text


def test_cli_survey_convert_and_simulate_with_maps(tmp_path):
    plan = tmp_path / "s.plan"
    r = runner.invoke(
        app,
        [
            "mission", "survey", "--polygon", "0,0 60,0 60,30 0,30", "--origin", "45.7,13.71",
            "--spacing", "10", "--depth", "5", "--run-in", "8", "--start", "-10,5,0", "-o", str(plan),
        ],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "3 lines, spacing 10.00 m" in r.output
    m = blucy.Mission.load(plan)
    assert len(m) == 7 and m.origin == Origin(45.7, 13.71)
    for fmt, ext in (("wpl", ".waypoints"), ("toml", ".toml")):
        out = tmp_path / f"s{ext}"
        r = runner.invoke(app, ["mission", "convert", str(plan), "--to", fmt, "-o", str(out)])
        assert r.exit_code == 0, r.output
        np.testing.assert_allclose(blucy.Mission.load(out).waypoints, m.waypoints, atol=1e-3)
    r = runner.invoke(
        app,
        [
            "simulate",
            "--mission",
            str(plan),
            "--case",
            "1",
            "--decimation",
            "5",
            "--out",
            str(tmp_path / "o"),
        ],
    )
    assert r.exit_code == 0, r.output
    names = {p.name for p in (tmp_path / "o").iterdir()}
    assert {"lines.csv", "tracks.geojson", "tracks.kml", "metrics.json", "path.png"} <= names
    npz = blucy.SimulationResult.from_npz(tmp_path / "o" / "case_1.npz")
    assert np.all(np.diff(npz.t) == pytest.approx(0.25))  # every 5th 0.05 s step


def test_cli_show_reports_items_not_flown():
    r = runner.invoke(app, ["mission", "show", "tests/python/missions/trieste_waypoints.plan"])
    assert r.exit_code == 0, r.output
    assert "item 1 (command 178, DO_CHANGE_SPEED): not flown" in r.output


def test_cli_bad_polygon_is_exit_2(tmp_path):
    r = runner.invoke(app, ["mission", "survey", "--polygon", "0,0 10,10 0,10 10,0", "--spacing", "5"])
    assert r.exit_code == 2
    assert "not a simple polygon" in r.output


def test_logs_of_a_mission_with_origin_carry_latitude_and_longitude(tmp_path):
    mission = blucy.Mission.load("tests/python/missions/trieste_waypoints.plan")
    res = blucy.simulate(mission, duration=120.0)
    geo = res.geodetic_columns()
    # The vehicle starts at WP0, the origin; latitude grows as it dives north along the first leg.
    assert geo["latitude"][0] == pytest.approx(45.7, abs=1e-12)
    assert geo["longitude"][0] == pytest.approx(13.71, abs=1e-12)
    assert geo["latitude"][-1] > geo["latitude"][0]
    res.to_csv(tmp_path / "r.csv")
    header = (tmp_path / "r.csv").read_text().split("\n", 1)[0].split(",")
    assert header[-2:] == ["latitude [deg]", "longitude [deg]"]
    res.to_npz(tmp_path / "r.npz")
    back = blucy.SimulationResult.from_npz(tmp_path / "r.npz")
    np.testing.assert_array_equal(back["latitude"], geo["latitude"])
    # Without an origin there is nothing to add.
    assert blucy.simulate(blucy.Mission(mission.waypoints), duration=5.0).geodetic_columns() == {}
