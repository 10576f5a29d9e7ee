"""System identification: trials, log readers and the fit recover a vehicle they did not start from."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import blucy
from blucy import identify as ident
from blucy.identify.logs import read_log

#: The parameters the standard manoeuvres excite well (surge, heave and yaw damping and added mass, B).
WELL_EXCITED = (
    "added_mass[0]",
    "added_mass[2]",
    "added_mass[5]",
    "linear_damping[0]",
    "linear_damping[2]",
    "linear_damping[5]",
    "quadratic_damping[0]",
    "quadratic_damping[2]",
    "quadratic_damping[5]",
    "buoyancy",
)


def _perturbed(seed: int, spread: float = 0.3) -> tuple[blucy.Vehicle, dict[str, float]]:
    """The default vehicle with every identified parameter changed by up to +/- spread (B - W kept > 0)."""
    rng = np.random.default_rng(seed)
    doc = tomllib.loads(blucy.Vehicle.default().to_toml())
    truth = {}
    for p in ident.PARAMETERS:
        f = 1.0 + rng.uniform(-spread, spread)
        if p.key == "buoyancy":
            weight = doc["mass"] * doc["gravity"]
            value = weight + (doc["buoyancy"] - weight) * f  # the net buoyancy changes by the factor
        else:
            value = ident.fit._get(doc, p) * f
        ident.fit._set(doc, p, value)
        truth[p.name] = value
    return blucy.Vehicle.from_toml(tomli_w.dumps(doc)), truth


@pytest.fixture(scope="module")
def truth_and_logs():  # type: ignore[no-untyped-def]
    vehicle, truth = _perturbed(3)
    logs = ident.fly_trials(vehicle)
    return vehicle, truth, logs


def test_each_manoeuvre_moves_what_it_is_for(truth_and_logs) -> None:  # type: ignore[no-untyped-def]
    _, _, logs = truth_and_logs
    by = {log.name: log for log in logs}
    assert set(by) == set(ident.MANOEUVRES)
    assert np.ptp(by["surge"].nu[:, 0]) > 0.3 and by["surge"].nu[:, 0].min() < 0.0  # steps and a reversal
    assert np.ptp(by["heave"].nu[:, 2]) > 0.1
    assert np.ptp(by["yaw"].nu[:, 5]) > 0.2
    assert np.ptp(by["sway"].nu[:, 1]) > 0.1
    assert np.ptp(by["pitch"].nu[:, 4]) > 0.02
    coast = by["coast"]
    assert (
        np.all(coast.rpm_cmd[coast.t > 31.0] == 0.0)
        and abs(coast.nu[-1, 0]) < 0.2 * np.abs(coast.nu[:, 0]).max()
    )
    for log in logs:
        assert np.all(log.eta[:, 2] > 0.5), f"{log.name} surfaced"


def test_well_excited_parameters_recovered_within_5_percent(truth_and_logs) -> None:  # type: ignore[no-untyped-def]
    _, truth, logs = truth_and_logs
    fit_logs = [log for log in logs if log.name != "coast"]
    res = ident.identify(fit_logs)
    weight = 100.0 * 9.81
    for name in WELL_EXCITED:
        e = res[name]
        assert e.identified, name
        if name == "buoyancy":  # the meaningful quantity is the net buoyancy B - W
            err = abs((e.value - weight) - (truth[name] - weight)) / abs(truth[name] - weight)
        else:
            err = abs(e.value - truth[name]) / abs(truth[name])
        assert err < 0.05, f"{name}: {e.value} vs {truth[name]} ({100 * err:.1f} %)"
        # The standard error is honest: the truth lies within a few of them, or the error is a bias below
        # 1 % (the derivative filter's, which no standard error can show).
        assert abs(e.value - truth[name]) <= max(5 * e.std_error, 1e-2 * abs(truth[name])), name
    for group in ("surge", "vertical"):
        e = res[f"thrust_scale[{group}]"]
        assert e.identified and abs(e.value - truth[e.name]) / truth[e.name] < 0.05, e
    assert res.rms_residual < 0.2 * res.cost_prior
    # The truth is logged at its own time: the delays the fit estimates stay at zero.
    assert max(res.extra["delays"]) < 1e-3, res.extra["delays"]
    # The held-out manoeuvre is predicted: velocity NRMSE of the identified model, against the prior's.
    held_out = next(log for log in logs if log.name == "coast")
    err_id = ident.prediction_error(res.vehicle, held_out)
    err_prior = ident.prediction_error(blucy.Vehicle.default(), held_out)
    for d in ("u", "w"):
        assert err_id[d] < 0.05, (d, err_id)
        assert err_id[d] < err_prior[d], (d, err_id, err_prior)


@pytest.mark.parametrize("seed", [2, 4])
def test_with_the_typical_sensors_the_logs_are_measured_and_the_fit_stays_close(seed: int) -> None:
    """Trials logged through the navigation filter (typical DVL, AHRS, pressure sensor, USBL).

    Measured over sensor seeds 1-8 (vehicle seed 3, window 0.25 s): every well-excited parameter within
    10 % (surge and heave damping, the heave added mass, ``B - W`` and the thrust scales within 6 %, the yaw
    damping within 5.2 %, the yaw added inertia -5.1 % to +9.5 %, seed 4 the worst); the surge added mass,
    7 % of the surge inertia, is never identified and keeps its prior. The fit finds the angular rates
    reported 24.9-25.0 ms late (the delta-angle gyro's mean over its 50 ms interval) and the linear
    velocities 21-22 ms late; with the logs' times taken as they are, the yaw added inertia came out
    8-24 % high and the yaw quadratic damping 8-12 % low.
    """
    vehicle, truth = _perturbed(3)
    logs = ident.fly_trials(vehicle, sensors="typical", seed=seed)
    for log in logs:
        assert log.meta["sensors"] == "typical" and log.nu_true is not None and log.eta_true is not None
        err = np.abs(log.nu - log.nu_true)
        assert 0.0 < err[:, 0].max() < 0.02, log.name  # measured, not true; DVL-sized errors
    res = ident.identify([log for log in logs if log.name != "coast"])
    weight = 100.0 * 9.81
    for name in WELL_EXCITED:
        if name == "added_mass[0]":
            continue  # not identified with noise (asserted below)
        e = res[name]
        assert e.identified, name
        if name == "buoyancy":
            err = abs((e.value - weight) - (truth[name] - weight)) / abs(truth[name] - weight)
        else:
            err = abs(e.value - truth[name]) / abs(truth[name])
        assert err < 0.10, f"{name}: {e.value} vs {truth[name]} ({100 * err:.1f} %)"
    for group in ("surge", "vertical"):
        e = res[f"thrust_scale[{group}]"]
        assert e.identified and abs(e.value - truth[e.name]) / truth[e.name] < 0.10, e
    # Half of the 50 ms gyro interval, found to a tenth of a millisecond.
    lin, ang = res.extra["delays"]
    assert abs(ang - 0.025) < 1e-3, res.extra["delays"]
    assert 0.0 <= lin < 0.05, res.extra["delays"]
    for e in res.estimates:
        if not e.identified:
            assert e.value == e.prior, e
    # The surge added mass is too small a share of the surge inertia for these logs: reported, not invented.
    assert not res["added_mass[0]"].identified


def test_a_known_delay_in_the_logs_is_found_and_removed(truth_and_logs) -> None:  # type: ignore[no-untyped-def]
    """Clean logs whose velocities were written 3 samples (angular) and 1 sample (linear) late."""
    import dataclasses

    _, truth, logs = truth_and_logs
    late = []
    for log in logs:
        if log.name == "coast":
            continue
        nu = log.nu.copy()
        for j in range(6):
            nu[:, j] = np.interp(log.t - (1 if j < 3 else 3) * log.dt, log.t, log.nu[:, j])
        late.append(dataclasses.replace(log, nu=nu))
    res = ident.identify(late)
    lin, ang = res.extra["delays"]
    assert abs(lin - 1 * late[0].dt) < 2e-3 and abs(ang - 3 * late[0].dt) < 2e-3, res.extra["delays"]
    for name in WELL_EXCITED:
        if name == "buoyancy":
            continue
        err = abs(res[name].value - truth[name]) / abs(truth[name])
        assert res[name].identified and err < 0.05, f"{name}: {100 * err:.1f} %"


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"delays": "auto"}, "estimate"),
        ({"delays": (0.0,)}, "pair"),
        ({"delays": (0.0, math.nan)}, "finite"),
        ({"max_delay": -1.0}, "between 0 and 50"),
    ],
)
def test_bad_delay_arguments_are_named(truth_and_logs, kwargs, words) -> None:  # type: ignore[no-untyped-def]
    _, _, logs = truth_and_logs
    with pytest.raises(blucy.ParameterError, match=words) as info:
        ident.identify(logs[:1], **kwargs)
    assert info.value.field in kwargs


def test_parameters_the_trials_do_not_excite_are_reported_not_invented(truth_and_logs) -> None:  # type: ignore[no-untyped-def]
    _, _, logs = truth_and_logs
    surge_only = [log for log in logs if log.name == "surge"]
    res = ident.identify(surge_only)
    prior = blucy.Vehicle.default()
    pdoc = tomllib.loads(prior.to_toml())
    for name in (
        "linear_damping[3]",
        "quadratic_damping[3]",
        "added_mass[1]",
        "linear_damping[1]",
        "thrust_scale[lateral]",
    ):
        e = res[name]
        assert not e.identified, e
        assert e.value == e.prior == ident.fit._get(pdoc, next(p for p in ident.PARAMETERS if p.name == name))
    assert res["linear_damping[0]"].identified
    text = res.to_toml()
    assert "not identified" in text and "+/-" in text
    again = blucy.Vehicle.from_toml(text)  # the output is a normal vehicle file
    assert again == res.vehicle


def test_logs_round_trip_through_csv_npz_and_a_column_map(tmp_path: Path, truth_and_logs) -> None:  # type: ignore[no-untyped-def]
    _, _, logs = truth_and_logs
    log = logs[0]
    log.to_csv(tmp_path / "a.csv")
    log.to_npz(tmp_path / "a.npz")
    for p in ("a.csv", "a.npz"):
        back = read_log(tmp_path / p)
        np.testing.assert_array_equal(back.nu, log.nu)
        np.testing.assert_array_equal(back.rpm, log.rpm)
    # A foreign CSV: other names, milliseconds, degrees, rps.
    cols = "Time,Depth,Yaw,Vx,Vz,GyroZ," + ",".join(f"M{i}" for i in range(1, 7))
    rows = [
        ",".join(
            repr(float(v))
            for v in (1000 * t, e[2], math.degrees(e[5]), n[0], n[2], math.degrees(n[5]), *(r / 60))
        )
        for t, e, n, r in zip(log.t, log.eta, log.nu, log.rpm, strict=True)
    ]
    (tmp_path / "sea.csv").write_text(cols + "\n" + "\n".join(rows) + "\n")
    (tmp_path / "map.toml").write_text(
        'time = "Time"\ntime_unit = "ms"\ndepth = "Depth"\nyaw = { column = "Yaw", unit = "deg" }\n'
        'u = "Vx"\nw = "Vz"\nr = { column = "GyroZ", unit = "deg/s" }\n'
        + "".join(f'rpm_{i} = {{ column = "M{i}", unit = "rps" }}\n' for i in range(1, 7))
    )
    sea = read_log(tmp_path / "sea.csv", tmp_path / "map.toml")
    np.testing.assert_allclose(sea.t, log.t, rtol=1e-12)
    np.testing.assert_allclose(sea.nu[:, 5], log.nu[:, 5], atol=1e-12)
    np.testing.assert_allclose(sea.rpm, log.rpm, rtol=1e-12)
    assert np.all(np.isnan(sea.rpm_cmd))


@pytest.mark.parametrize(
    ("body", "mapping", "words"),
    [
        ("a,b\n1,2\n", None, "column map"),
        ("t [s],u [m/s]\n", None, "no data rows"),
        ("Time,Vx,M1\n0,0.1,x\n", 'time = "Time"\nu = "Vx"\nrpm_1 = "M1"\n', "line 2 is not a number"),
        ("Time,Vx\n0,0.1\n", 'time = "Time"\nu = "Vx"\n', "no shaft speed"),
        ("Time,M1\n0,100\n", 'time = "Time"\nrpm_1 = "M1"\n', "no velocity"),
        ("Time,Vx,M1\n0,0.1,1\n", 'time = "Time"\nu = "Speed"\nrpm_1 = "M1"\n', "'Speed'"),
    ],
)
def test_bad_logs_give_a_clear_error(tmp_path: Path, body: str, mapping: str | None, words: str) -> None:
    (tmp_path / "log.csv").write_text(body)
    if mapping is not None:
        (tmp_path / "map.toml").write_text(mapping)
    with pytest.raises(blucy.ParameterError) as info:
        read_log(tmp_path / "log.csv", tmp_path / "map.toml" if mapping else None)
    assert words in str(info.value)
    assert "log.csv" in str(info.value)


@pytest.mark.parametrize(
    ("mapping", "field", "words"),
    [
        ('time = "T"\nspeed = "S"\n', "speed", "unknown quantity"),
        ('time = "T"\nu = { column = "S", unit = "furlong" }\n', "u", "unknown unit"),
        ('u = "S"\n', "time", "time column"),
        ("time = 3\n", "time", "column name"),
    ],
)
def test_bad_column_maps_name_the_key(tmp_path: Path, mapping: str, field: str, words: str) -> None:
    (tmp_path / "map.toml").write_text(mapping)
    (tmp_path / "log.csv").write_text("T,S\n0,1\n")
    with pytest.raises(blucy.ConfigError) as info:
        read_log(tmp_path / "log.csv", tmp_path / "map.toml")
    assert info.value.field == field and words in str(info.value)


def test_logs_without_excitation_too_short_or_with_nans_are_refused(truth_and_logs) -> None:  # type: ignore[no-untyped-def]
    _, _, logs = truth_and_logs
    log = logs[0]
    still = ident.TrialLog(
        "still", log.t, log.eta * 0 + [0, 0, 5, 0, 0, 0], log.nu * 0, log.rpm * 0, log.rpm_cmd * 0
    )
    with pytest.raises(blucy.ParameterError, match="no motion"):
        ident.identify([still])
    short = ident.TrialLog("short", log.t[:20], log.eta[:20], log.nu[:20], log.rpm[:20], log.rpm_cmd[:20])
    with pytest.raises(blucy.ParameterError, match="too short"):
        ident.identify([short])
    nu = log.nu.copy()
    nu[100, 2] = np.nan
    holed = ident.TrialLog("holed", log.t, log.eta, nu, log.rpm, log.rpm_cmd)
    with pytest.raises(blucy.ParameterError, match="sample 100"):
        ident.identify([holed])
    uneven = ident.TrialLog("uneven", log.t**1.01, log.eta, log.nu, log.rpm, log.rpm_cmd)
    with pytest.raises(blucy.ParameterError, match="even steps"):
        ident.identify([uneven])
    with pytest.raises(blucy.ParameterError):
        ident.identify([])


def test_trials_then_identify_from_the_command_line(tmp_path: Path) -> None:
    from conftest import blucy_cli

    blucy_cli("trials", "--manoeuvres", "surge,heave,coast", "--out", "logs", cwd=tmp_path, expect=0)
    logs = sorted(str(p.relative_to(tmp_path)) for p in (tmp_path / "logs").glob("trial_*.csv"))
    assert len(logs) == 3, logs
    bad = blucy_cli("identify", *logs, "--delays", "0.1", "--out", "v.toml", cwd=tmp_path, expect=2)
    assert "--delays" in bad.stderr and "Traceback" not in bad.stderr
    blucy_cli(
        "identify",
        *logs,
        "--holdout",
        "trial_coast",
        "--delays",
        "0,0",
        "--out",
        "v.toml",
        cwd=tmp_path,
        expect=0,
    )
    text = (tmp_path / "v.toml").read_text()
    assert "Velocities read 0 ms (linear) and 0 ms (angular) later" in text
    vehicle = blucy.load_vehicle(tmp_path / "v.toml")
    # Surge and heave damping of the default vehicle, identified from its own clean logs.
    doc, prior = tomllib.loads(vehicle.to_toml()), tomllib.loads(blucy.Vehicle.default().to_toml())
    for key, i in (("linear_damping", 0), ("quadratic_damping", 2)):
        assert abs(doc[key][i] - prior[key][i]) <= 0.02 * abs(prior[key][i]), (
            key,
            doc[key][i],
            prior[key][i],
        )
