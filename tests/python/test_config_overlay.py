"""Overrides set as an overlay of the configuration's document give the document round trip's result."""

from __future__ import annotations

import numpy as np
import pytest

import blucy
from blucy import Config
from blucy.config import _with_document, _with_overlay, parse_thruster_failure, parse_waves
from blucy.errors import BlucyError

OVERRIDES = [
    {"dt": 0.025},
    {"duration": 120},
    {"duration": 99.5, "seed": 7},
    {"seed": np.int64(11)},
    {"decimation": 10},
    {"controller": "pid"},
    {"controller": "ismc", "guidance_mode": "target"},
    {"guidance_mode": "projection"},
    {"sensors": "typical"},
    {"tether": True},
    {"tether": 0},
    {"thruster_failures": [parse_thruster_failure("2@30:stuck=900")]},
    {"thruster_failures": [parse_thruster_failure("1@10"), parse_thruster_failure("5@40:dead")]},
    {"waves": parse_waves("0.5,5,30")},
    {"waves": parse_waves("1.0,7"), "sensors": "typical", "dt": 0.05, "duration": 300.0},
]


@pytest.mark.parametrize(
    "base", [Config.case1(), Config.case2(), Config.case3()], ids=["case1", "case2", "case3"]
)
@pytest.mark.parametrize("given", OVERRIDES, ids=lambda g: ",".join(g))
def test_the_overlay_gives_the_documents_configuration(base, given):
    quick = _with_overlay(base, dict(given))
    assert quick is not None, "the overlay applies to these overrides"
    slow = _with_document(base, dict(given))
    assert quick == slow
    assert quick.to_toml() == slow.to_toml()
    assert blucy.apply_overrides(base, **given).to_toml() == slow.to_toml()


@pytest.mark.parametrize(
    "given",
    [
        {"dt": -1.0},
        {"duration": "long"},
        {"decimation": 0},
        {"seed": np.float32(1.5)},
        {"thruster_failures": [{"thruster": 9}]},
    ],
    ids=["dt", "duration", "decimation", "seed", "failure"],
)
def test_a_bad_override_is_reported_as_the_document_reports_it(given):
    """The overlay declines what does not validate; the document's way raises, naming the override."""
    base = Config.case1()
    assert _with_overlay(base, dict(given)) is None
    with pytest.raises(BlucyError) as slow:
        _with_document(base, dict(given))
    with pytest.raises(BlucyError) as public:
        blucy.apply_overrides(base, **given)
    assert str(public.value) == str(slow.value)


def test_the_current_goes_through_the_document():
    # Its speed range is widened from the configuration's own values: not an overlay.
    assert _with_overlay(Config.case1(), {"current": (0.4, 30.0)}) is None
    cfg = blucy.apply_overrides(Config.case1(), current=(0.4, 30.0))
    assert cfg == _with_document(Config.case1(), {"current": (0.4, 30.0)})


def test_the_overlay_merges_tables_and_replaces_arrays():
    base = blucy.apply_overrides(Config.case1(), thruster_failures=[parse_thruster_failure("1@10")])
    cfg = base.with_toml_overlay("[scenario]\nthruster_failures = []\n[scenario.waves]\nhs = 0.5\ntp = 5.0\n")
    # The array replaced (the failure gone), the merged table keeping its other keys (the waves' direction
    # is the configuration's): the document's result.
    assert "[[scenario.thruster_failures]]" in base.to_toml()
    assert "[[scenario.thruster_failures]]" not in cfg.to_toml()
    assert cfg == _with_document(base, {"thruster_failures": [], "waves": {"hs": 0.5, "tp": 5.0}})
    assert cfg != _with_document(base, {"waves": {"hs": 0.5, "tp": 5.0}})
