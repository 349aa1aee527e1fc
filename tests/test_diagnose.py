"""`diagnose` must find an effect hidden in synthetic data, and nothing in clean data.

The data come from tests/truth.py, an independent 3-DOF point-mass reference (its own atmosphere,
wind, added-mass law and sensor models), with noise; the model diagnosed is the 6-DOF scenario a
user would write for that drop (still air, standard day, no apparent mass, perfect sensors).
"""

import json

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import run_cli
from truth import scenario, truth_flight

from airdrop.diagnose.diagnosis import diagnose
from airdrop.scenario import scenario_dict, validate_data

NOISE = {"altitude_m": 2.0, "v_up_mps": 0.3, "north_m": 3.0, "east_m": 3.0, "force_n": 15.0}


def shear(z):
    """Wind shear: (north, east) m/s growing with height, 3 -> 15 m/s east over 3 km."""
    return (-2.0 + 4.0 * z / 3000.0, 3.0 + 12.0 * z / 3000.0)


CASES = {
    "control": ({}, {}, ["altitude_m", "v_up_mps"]),
    "wind_shear": ({"wind": shear}, {}, ["altitude_m", "v_up_mps", "north_m", "east_m"]),
    "hot_day": ({"dT": 25.0, "z0": 10000.0}, {"z0": 10000.0}, ["altitude_m", "v_up_mps"]),
    "apparent_mass": ({"added_mass_k": 1.5, "v0_down": 50.0, "mass": 30.0, "z0": 1500.0,
                       "times": np.concatenate([np.arange(0, 4, 0.01), np.arange(4, 200, 1.0)])},
                      {"v0_down": 50.0, "mass": 30.0, "z0": 1500.0}, ["altitude_m", "v_up_mps", "force_n"]),
    "lagging_altimeter": ({"lag": {"altitude_m": 3.0}, "z0": 6000.0, "v0_down": 30.0}, {"z0": 6000.0, "v0_down": 30.0},
                          ["altitude_m", "v_up_mps"]),
    "drag_area": ({"cds": 0.8 * 25 * 1.25}, {}, ["altitude_m", "v_up_mps", "force_n"]),
    "biased_altimeter": ({"bias": {"altitude_m": 40.0}}, {}, ["altitude_m", "v_up_mps"]),
}
EXPECTED = {"control": "none", "wind_shear": "wind", "hot_day": "atmosphere", "apparent_mass": "apparent_mass",
            "lagging_altimeter": "sensor_lag", "drag_area": "drag_coefficient", "biased_altimeter": "sensor_bias"}


def run_case(truth_kw, scen_kw, channels, seed=1):
    d = truth_flight(noise=NOISE, seed=seed, **truth_kw)
    df = pd.DataFrame(d)[["time_s"] + channels]
    raw = scenario_dict(validate_data(scenario(**scen_kw)))
    return diagnose(raw, None, df, channels, seed=0)


@pytest.mark.parametrize("case", list(CASES))
def test_hidden_effect_is_named(case):
    res = run_case(*CASES[case])
    assert res["cause"] == EXPECTED[case], [(e["effect"], e["minus2_ln_bayes"]) for e in res["effects"]]
    if case == "control":
        assert res["effects"] == []
        assert res["gain"]["rmse_ratio"] == pytest.approx(1.0)
        return
    assert res["gain"]["rmse_ratio"] < 0.5
    assert res["gain"]["holdout_rmse_ratio"] < 0.8
    first = res["effects"][0]
    assert first["minus2_ln_bayes"] < -10 and first["holdout_rmse_after"] < first["holdout_rmse_before"]
    # the residual misfit left is noise-level
    assert res["extended"]["rmse_pooled_noise_units"] < 1.3
    # the fitted values are the hidden ones
    p = {k: v["value"] for k, v in first["parameters"].items()}
    if case == "hot_day":
        assert p["environment.atmosphere.temperature_offset_k"] == pytest.approx(25.0, abs=1.0)
    if case == "lagging_altimeter":
        assert p["sensor.altitude_m.lag_s"] == pytest.approx(3.0, abs=0.2)
    if case == "biased_altimeter":
        assert p["sensor.altitude_m.bias"] == pytest.approx(40.0, abs=1.0)
    if case == "drag_area":
        assert p["parachutes.main.cd"] == pytest.approx(1.0, rel=0.02)
    if case == "apparent_mass":
        assert p["parachutes.main.apparent_mass.k11"] == pytest.approx(1.5, rel=0.05)
    if case == "wind_shear":
        east = [p[f"environment.wind.east_mps.{k}"] for k in range(4) if f"environment.wind.east_mps.{k}" in p]
        assert max(east) == pytest.approx(15.0, abs=1.5) and min(east) == pytest.approx(3.0, abs=1.5)


def test_two_effects_at_once_are_both_found():
    res = run_case({"wind": shear, "bias": {"altitude_m": 40.0}}, {}, ["altitude_m", "v_up_mps", "north_m", "east_m"])
    found = [e["effect"] for e in res["effects"]]
    assert set(found[:2]) == {"wind", "sensor_bias"}, found
    assert res["gain"]["rmse_ratio"] < 0.1


def test_mass_and_drag_area_are_not_told_apart_without_force():
    res = run_case({"cds": 0.8 * 25 * 1.25}, {}, ["altitude_m", "v_up_mps"])
    first = res["effects"][0]
    assert {first["effect"]} | set(first["indistinguishable_from"]) >= {"drag_coefficient", "mass"}


def test_cli_outputs_and_extended_scenario_explains_the_data(tmp_path):
    d = truth_flight(noise=NOISE, seed=3, bias={"altitude_m": 40.0})
    pd.DataFrame(d)[["time_s", "altitude_m", "v_up_mps"]].to_csv(tmp_path / "drop.csv", index=False)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scenario()))
    r = run_cli("diagnose", tmp_path / "s.yaml", "--data", tmp_path / "drop.csv", "--out", tmp_path / "d", "--plots")
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "d" / "diagnosis.json").read_text())
    assert res["cause"] == "sensor_bias"
    for key in ("effects", "baseline", "extended", "gain"):
        assert key in res
    e = res["effects"][0]
    for key in ("effect", "parameters", "minus2_ln_bayes", "rmse_before", "rmse_after", "holdout_rmse_before", "holdout_rmse_after"):
        assert key in e
    report = (tmp_path / "d" / "report.md").read_text()
    assert "sensor_bias" in report and "noise" in report
    assert (tmp_path / "d" / "residuals.png").stat().st_size > 1000
    ext = tmp_path / "d" / "scenario_extended.yaml"
    assert run_cli("simulate", ext, "--out", tmp_path / "sim").returncode == 0
    r2 = run_cli("diagnose", ext, "--data", tmp_path / "drop.csv", "--out", tmp_path / "d2")
    assert r2.returncode == 0, r2.stderr
    assert json.loads((tmp_path / "d2" / "diagnosis.json").read_text())["cause"] == "none"


def test_bad_inputs(tmp_path):
    (tmp_path / "drop.csv").write_text("time_s,altitude_m,bogus\n0,100,1\n1,90,2\n")
    r = run_cli("diagnose", "--data", tmp_path / "drop.csv", "--out", tmp_path / "o")
    assert r.returncode == 2 and "bogus" in r.stderr
    (tmp_path / "few.csv").write_text("time_s,altitude_m\n0,3000\n1,2990\n")
    r = run_cli("diagnose", "--data", tmp_path / "few.csv", "--out", tmp_path / "o")
    assert r.returncode == 2 and "at least 20" in r.stderr
