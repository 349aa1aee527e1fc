"""Tests of airdrop.importers on real (trimmed) files and on damaged input.

Expected values come from the raw fixture text (counted here with simple independent parsing),
from the facts stated in validation/data/README.md, from the flight computers' own columns
(e.g. the TeleMega's pad distance) or from closed forms - never from the importers' output.
The full-descent checks read the full records in validation/data.
"""

from __future__ import annotations

import json
import math
import shutil
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from airdrop.errors import InputError
from airdrop.importers import KINDS, run_import
from airdrop.importers import common as c

VEHICLES = Path(__file__).resolve().parents[1] / "validation" / "vehicles"

FIX = Path(__file__).resolve().parent / "fixtures" / "importers"
DATA = Path(__file__).resolve().parents[1] / "validation" / "data"

AVAPS = FIX / "avaps_D20240811_141701_trim.2"
CATS, CATS_GNSS = FIX / "cats_flight_data_faraday_trim.csv", FIX / "cats_gnss_faraday.csv"
ALTUS = FIX / "altus_prometheus_telemega_trim.csv"
EOSS324, EOSS325 = FIX / "eoss_324-22_trim.csv", FIX / "eoss_325-22_trim.csv"
WYOMING = FIX / "wyoming_may4_sounding.txt"
ERA5 = FIX / "era5_euroc_2023_trim.nc"
ERA5_PLACE = dict(latitude_deg=39.3899, longitude_deg=-8.2897)


def _load(out: Path):
    m = pd.read_parquet(out / "measured.parquet") if (out / "measured.parquet").exists() else None
    s = yaml.safe_load((out / "scenario.yaml").read_text()) if (out / "scenario.yaml").exists() else None
    return m, s


def _balanced(summary):
    json.dumps(summary, allow_nan=False)  # the summary is strict JSON for the CLI
    return summary["rows_kept"] + sum(summary["dropped"].values()) == summary["rows_read"]


def _check_scenario(scn, out: Path):
    """The contract keys, and every referenced file exists relative to the scenario's folder."""
    assert set(scn) - {"placeholders", "solver"} == {"name", "environment", "vehicle", "release", "parachutes",
                                                     "sequence"}
    assert set(scn.get("solver", {})) <= {"method"}
    assert set(scn["vehicle"]) == {"mass_kg", "inertia_kgm2", "reference_area_m2", "cd"}
    assert set(scn["release"]) == {"altitude_m", "speed_mps", "flight_path_deg", "heading_deg",
                                   "latitude_deg", "longitude_deg"}
    for key in ("atmosphere", "wind"):
        spec = scn["environment"][key]
        if spec["model"] == "table":
            assert not Path(spec["file"]).is_absolute() and (out / spec["file"]).is_file()
    for p in scn["parachutes"]:
        assert {"name", "cd", "area_m2", "offset_m", "inflation", "apparent_mass"} <= set(p)


def _avaps_records(path):
    """(code, tokens) of every AVAPS-D line, by plain splitting."""
    return [(ln.split()[1], ln.split()) for ln in path.read_text().splitlines() if ln.startswith("AVAPS-D")]


def _truncate(src: Path, dst: Path, frac: float = 0.6) -> Path:
    data = src.read_bytes()
    cut = int(len(data) * frac)
    while data[cut - 1:cut] in (b"\n", b"\r"):  # make sure the cut is inside a line
        cut += 1
    dst.write_bytes(data[:cut])
    return dst


# --- shared pieces ----------------------------------------------------------------------------
def test_tangent_plane_matches_closed_form_radii():
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    lat0 = 3.8
    s = math.sin(math.radians(lat0))
    n_radius = a / math.sqrt(1 - e2 * s * s)
    m_radius = a * (1 - e2) / (1 - e2 * s * s) ** 1.5
    north, east, _ = c.local_tangent_plane(lat0, -27.1 + 1e-3, 0.0, lat0, -27.1, 0.0)
    assert east == pytest.approx(n_radius * math.cos(math.radians(lat0)) * math.radians(1e-3), rel=1e-6)
    assert abs(north) < 1e-3
    north, east, _ = c.local_tangent_plane(lat0 + 1e-3, -27.1, 0.0, lat0, -27.1, 0.0)
    assert north == pytest.approx(m_radius * math.radians(1e-3), rel=1e-5)
    north, east, up = c.local_tangent_plane(lat0, -27.1, 13000.0, lat0, -27.1, 0.0)
    assert abs(north) < 1e-6 and abs(east) < 1e-6 and up == pytest.approx(13000.0, abs=1e-6)


def test_clean_time_counts():
    t = [0.0, 1.0, 1.0, 3.0, 2.0, 2.0005, np.nan]
    keep, dropped, reordered = c.clean_time(t)
    assert [t[i] for i in keep] == [0.0, 1.0, 2.0, 3.0]
    assert dropped == {"bad_time": 1, "duplicate_time": 1, "time_jitter": 1}
    assert reordered == 2  # 2.0 and 2.0005 come after 3.0 in the file


def test_local_slope_exact_on_lines_and_sparse_data():
    t = np.array([0.0, 0.1, 0.25, 0.3, 3.0, 7.0, 7.2])
    assert np.allclose(c.local_slope(t, 4.0 - 2.5 * t, 0.5), -2.5)


# --- avaps -------------------------------------------------------------------------------------
def test_avaps_fixture(tmp_path):
    s = run_import("avaps", AVAPS, tmp_path)
    recs = _avaps_records(AVAPS)
    assert s["rows_read"] == len(recs) and _balanced(s)
    assert s["dropped"]["pre_launch"] == sum(code.startswith("P") for code, _ in recs)
    assert s["dropped"]["aircraft_record"] == 1
    no_fix = [tok for code, tok in recs if code == "S00"
              and (tok[11] == "999.000000" or tok[12] == "99.000000" or tok[19] == "99999.00")]
    assert s["dropped"]["sentinel"] == len(no_fix) > 0
    assert s["dropped"]["flagged_frame"] == sum(code in ("S01", "S11") for code, _ in recs) > 0
    assert s["dropped"]["wind_only_frame"] == sum(code == "S10" for code, _ in recs)
    # README: released at 13,866 m GPS altitude, 3.79764 N, 27.069978 W; last fix 998.5 s later at 11.6 m
    rel = s["release"]
    assert rel["altitude_m"] == pytest.approx(13866, abs=1)
    assert (rel["latitude_deg"], rel["longitude_deg"]) == pytest.approx((3.79764, -27.069978), abs=1e-6)
    assert s["descent_duration_s"] == pytest.approx(998.5, abs=0.05)
    m, scn = _load(tmp_path)
    assert m["altitude_m"].iloc[-1] == pytest.approx(11.6, abs=0.1)
    # release velocity = the first frame's GPS velocity (wind columns: 208.18 m/s, vertical -4.53)
    assert rel["speed_mps"] == pytest.approx(math.hypot(208.18, 4.53), abs=0.01)
    assert rel["heading_deg"] == pytest.approx(264.70 - 180, abs=0.01)
    assert rel["flight_path_deg"] == pytest.approx(math.degrees(math.atan2(-4.53, 208.18)), abs=1e-3)
    assert m["time_s"].is_monotonic_increasing and {"north_m", "east_m", "v_up_mps", "pressure_pa",
                                                    "temperature_k", "latitude_deg", "longitude_deg"} <= set(m)
    # a GPS altitude 160 m below one 3 s later while falling at 20 m/s is a bad fix: 14:17:06.50 (13593.69 m)
    assert not np.isclose(m["altitude_m"], 13593.69).any() and s["dropped"]["garbage_gps_altitude"] >= 1
    early = m[m["time_s"] < 30]
    dz, dt = np.diff(early["altitude_m"]), np.diff(early["time_s"])
    vmean = 0.5 * (early["v_up_mps"].to_numpy()[1:] + early["v_up_mps"].to_numpy()[:-1])
    assert np.all(np.abs(dz - vmean * dt) < 60.0)
    _check_scenario(scn, tmp_path)
    assert scn["vehicle"]["mass_kg"] == 0.32 and scn["environment"]["ground_altitude_m"] == 0
    assert (scn["parachutes"][0]["area_m2"], scn["parachutes"][0]["cd"]) == (0.09, 0.61)
    atm = pd.read_csv(tmp_path / "atmosphere.csv")
    wind = pd.read_csv(tmp_path / "wind.csv")
    for tab in (atm, wind):
        assert tab["altitude_m"].is_monotonic_increasing and tab["altitude_m"].is_unique
    # lowest PTU frame in the file: 1012.63 hPa, 27.28 C, 64.52 % RH at GPS 11.57 m
    assert atm.iloc[0].to_dict() == pytest.approx({"altitude_m": 11.57, "pressure_pa": 101263.0,
                                                  "temperature_k": 300.43, "relative_humidity_pct": 64.52}, abs=1e-6)
    assert np.corrcoef(atm["altitude_m"], np.log(atm["pressure_pa"]))[0, 1] < -0.995
    # the aircraft's 208 m/s at release must not be taken for wind
    assert np.hypot(wind["east_mps"], wind["north_mps"]).max() < 60.0


def test_avaps_full_descent(tmp_path):
    s = run_import("avaps", DATA / "dropsonde_halo_2024-08-11" / "D20240811_141701.2", tmp_path)
    m, _ = _load(tmp_path)
    # README: last fix 998.5 s after release, about 10.8 km west and 0.3 km north, 11.6 m above the sea
    assert s["descent_duration_s"] == pytest.approx(998.5, abs=0.05)
    assert m["east_m"].iloc[-1] == pytest.approx(-10800, abs=200)
    assert m["north_m"].iloc[-1] == pytest.approx(300, abs=100)
    # README: fall speed ~19 m/s at 12 km, ~10 m/s near the sea, v*sqrt(rho) near 10.7
    def near(z):
        return -m.loc[(m["altitude_m"] - z).abs() < 200, "v_up_mps"].median()
    assert near(12000) == pytest.approx(19, abs=2) and near(300) == pytest.approx(10, abs=1.5)
    ok = m[m["time_s"] > 30].dropna(subset=["pressure_pa", "temperature_k", "v_up_mps"])
    rho = ok["pressure_pa"] / (287.05 * ok["temperature_k"])
    assert np.median(-ok["v_up_mps"] * np.sqrt(rho)) == pytest.approx(10.7, abs=0.5)
    assert _balanced(s) and s["rows_kept"] > 1800


def test_avaps_damaged_input(tmp_path):
    with pytest.raises(InputError, match=str(CATS.name)):
        run_import("avaps", CATS, tmp_path / "o1")  # a CATS file: wrong format
    empty = tmp_path / "empty.2"
    empty.write_text("")
    with pytest.raises(InputError, match="empty.2.*empty"):
        run_import("avaps", empty, tmp_path / "o2")
    cut = _truncate(AVAPS, tmp_path / "cut.2")
    with pytest.raises(InputError, match="cut.2.*truncated"):
        run_import("avaps", cut, tmp_path / "o3")
    lines = AVAPS.read_bytes().splitlines(keepends=True)
    no_end = tmp_path / "no_end.2"
    no_end.write_bytes(b"".join(lines[:300]))  # cut at a line boundary: the END line is missing
    with pytest.raises(InputError, match="no_end.2.*END"):
        run_import("avaps", no_end, tmp_path / "o4")
    assert not (tmp_path / "o3").exists() and not (tmp_path / "o4").exists()  # nothing written


# --- cats --------------------------------------------------------------------------------------
def test_cats_fixture(tmp_path):
    s = run_import("cats", CATS, tmp_path, gnss=CATS_GNSS, vehicle=VEHICLES / "genesis.yaml")
    raw = pd.read_csv(CATS)
    g = pd.read_csv(CATS_GNSS)
    assert s["rows_read"] == len(raw) and _balanced(s)
    i = raw["filtered_altitude_AGL"].idxmax()
    t_apo = raw["ts"][i]
    assert s["apogee_agl_m"] == pytest.approx(raw["filtered_altitude_AGL"][i], abs=0.01)
    assert s["release"]["altitude_m"] == pytest.approx(160.0 + raw["filtered_altitude_AGL"][i], abs=0.01)
    assert s["dropped"]["pre_launch"] == int((raw["ts"] < 0).sum())
    assert s["dropped"]["ascent"] == int(((raw["ts"] >= 0) & (raw["ts"] < t_apo)).sum())
    pad = g[g["ts"] <= 0].iloc[-1]
    stale = (g["ts"] > 0) & (g["latitude"] == pad["latitude"]) & (g["longitude"] == pad["longitude"])
    assert s["gnss_rows_stale"] == int(stale.sum()) > 0
    assert s["first_fix_after_liftoff_s"] == pytest.approx(g.loc[(g["ts"] > 0) & ~stale, "ts"].min())
    # README: lands about 0.4 km east of the pad; drogue ~26 m/s, main ~11 m/s
    assert s["landing"]["east_of_pad_m"] == pytest.approx(400, abs=60)
    assert abs(s["landing"]["north_of_pad_m"]) < 100
    assert s["median_descent_rate_mps"]["drogue"] == pytest.approx(26, abs=3)
    assert s["median_descent_rate_mps"]["main"] == pytest.approx(11, abs=1.5)
    m, scn = _load(tmp_path)
    assert (m.loc[m["height_agl_m"] > 900, "stage"] == "drogue").all()
    assert (m.loc[m["height_agl_m"] < 840, "stage"] == "main").all()
    assert m["time_s"].iloc[0] == 0 and m["time_s"].is_monotonic_increasing
    assert m.loc[m["time_s"] + t_apo < 78.0, "north_m"].isna().all()  # no GNSS fix before 78.9 s
    _check_scenario(scn, tmp_path)
    seq = scn["sequence"]
    assert seq[1]["when"]["altitude_m"] == pytest.approx(160 + 870) and seq[1]["release"] == ["drogue"]
    cds = {p["name"]: p["cd"] * p["area_m2"] for p in scn["parachutes"]}
    assert cds == pytest.approx({"drogue": 0.285, "main": 1.1}, abs=2e-4)
    assert scn["vehicle"]["mass_kg"] == 9.214


def test_cats_full_genesis(tmp_path):
    d = DATA / "rocketry_genesis_2023"
    s = run_import("cats", d / "flight_data_faraday.csv", tmp_path, gnss=d / "gnss_faraday.csv",
                   vehicle=VEHICLES / "genesis.yaml")
    # README / RocketPy: apogee 2916.7 m AGL (official 2916 m), main at 870 m, ~0.4 km east of the pad
    assert s["apogee_agl_m"] == pytest.approx(2916.7, abs=0.1)
    assert s["main_deploy"]["height_agl_m"] == pytest.approx(870, abs=10)
    assert s["landing"]["east_of_pad_m"] == pytest.approx(400, abs=60) and s["landed"]
    assert s["median_descent_rate_mps"]["drogue"] == pytest.approx(26, abs=2)
    assert s["median_descent_rate_mps"]["main"] == pytest.approx(11, abs=1)
    assert _balanced(s)


def test_cats_damaged_input(tmp_path):
    with pytest.raises(InputError, match="nope.csv.*not found"):
        run_import("cats", CATS, tmp_path / "o1", gnss=tmp_path / "nope.csv")
    with pytest.raises(InputError, match="--gnss"):
        run_import("cats", CATS, tmp_path / "o2")
    with pytest.raises(InputError, match=f"{AVAPS.name}.*expected a CATS flight-data CSV"):
        run_import("cats", AVAPS, tmp_path / "o3", gnss=CATS_GNSS)
    # the two files swapped: recognised by their columns, imported the right way round and said so
    s = run_import("cats", CATS_GNSS, tmp_path / "o4", gnss=CATS)
    assert any("swapped" in a for a in s["assumptions"]) and s["file"] == str(CATS)
    with pytest.raises(InputError, match=f"{CATS_GNSS.name}.*GNSS export.*--gnss"):
        run_import("cats", CATS_GNSS, tmp_path / "o4b")  # the GNSS file alone: which one to give
    cut = _truncate(CATS, tmp_path / "cut.csv")
    with pytest.raises(InputError, match="cut.csv.*truncated"):
        run_import("cats", cut, tmp_path / "o5", gnss=CATS_GNSS)
    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    with pytest.raises(InputError, match="empty.csv.*empty"):
        run_import("cats", CATS, tmp_path / "o6", gnss=empty)


# --- altus metrum ------------------------------------------------------------------------------
def _altus_raw(path):
    rows = [ln.split(",") for ln in path.read_text().splitlines()[1:]]
    return pd.DataFrame({"time": [float(r[4]) for r in rows], "state": [r[6].strip() for r in rows],
                         "height": [float(r[10]) for r in rows], "gps_alt": [float(r[36]) for r in rows],
                         "pad_dist": [float(r[43]) for r in rows]})


def test_altus_fixture(tmp_path):
    s = run_import("altus-metrum", ALTUS, tmp_path, vehicle=VEHICLES / "prometheus.yaml")
    raw = _altus_raw(ALTUS)
    assert s["rows_read"] == len(raw) and _balanced(s)
    assert s["dropped"]["duplicate_time"] == len(raw) - raw["time"].nunique() > 0
    first_drogue = raw[raw["state"] == "drogue"].iloc[0]
    m, scn = _load(tmp_path)
    # the barometric height is kept as its own column; altitude_m is geometric (hot day: ~6 % higher,
    # and close to the GPS's height above the pad, an independent measurement)
    assert m["altitude_baro_m"].iloc[0] == pytest.approx(1401 + first_drogue["height"], abs=0.01)
    assert s["release"]["altitude_m"] - 1401 == pytest.approx(s["apogee_gps_height_above_pad_m"], rel=0.01)
    assert s["release"]["altitude_m"] - 1401 > 1.04 * first_drogue["height"]
    first_main = raw.loc[raw["state"] == "main", "time"].min()  # (its row repeats the spike below)
    assert (m["time_s"][m["stage"] == "main"].min() + first_drogue["time"]) == pytest.approx(first_main, abs=0.1)
    # the ejection-charge spike at 157.91 s (height 294.03 m between 464 and 448 m) is dropped
    assert not np.isclose(m["height_agl_m"], 294.03).any() and s["dropped"]["garbage_altitude_spike"] >= 1
    # the TeleMega's own pad distance at the end of the log (1174 m); README ~1.17 km
    assert s["landing"]["distance_from_pad_m"] == pytest.approx(raw["pad_dist"].iloc[-1], abs=15)
    # the second `altitude` column is GPS: the imported gps_altitude_m follows it, not the baro one
    j = raw.index[raw["time"] > first_drogue["time"] + 60][0]
    k = int(np.argmin(np.abs(m["time_s"] + first_drogue["time"] - raw["time"][j])))
    assert m["gps_altitude_m"][k] == pytest.approx(raw["gps_alt"][j], abs=40)
    _check_scenario(scn, tmp_path)
    # the altimeter fires at its barometric 457 m: the trigger is the geometric altitude of that height,
    # read here off the descent's own two altitude columns where the barometric one crosses 457 m
    d = m.sort_values("height_agl_m")
    assert scn["sequence"][1]["when"]["altitude_m"] == pytest.approx(
        np.interp(457.0, d["height_agl_m"], d["altitude_m"]), abs=1.0)
    cds = {p["name"]: p["cd"] * p["area_m2"] for p in scn["parachutes"]}
    assert cds == pytest.approx({"drogue": 0.467, "main": 5.78}, abs=2e-3)


def test_altus_full_prometheus(tmp_path):
    f = DATA / "rocketry_prometheus_2022" / "2022-06-24-serial-6583-flight-0003-TeleMega.csv"
    s = run_import("altus-metrum", f, tmp_path, vehicle=VEHICLES / "prometheus.yaml")
    # README: apogee 3.90 km AGL; drogue ~29 m/s high up, ~25 low down; main ~6.6 m/s; ~1.17 km away
    assert s["apogee_agl_m"] == pytest.approx(3900, abs=15)
    assert 24 < s["median_descent_rate_mps"]["drogue"] < 30
    assert s["median_descent_rate_mps"]["main"] == pytest.approx(6.6, abs=0.4)
    assert s["landing"]["distance_from_pad_m"] == pytest.approx(1170, abs=20) and s["landed"]
    assert _balanced(s)


def test_altus_damaged_and_reordered(tmp_path):
    lines = ALTUS.read_text().splitlines(keepends=True)
    swapped = tmp_path / "swapped.csv"
    k = next(i for i in range(200, len(lines)) if lines[i].split(",")[4] != lines[i + 1].split(",")[4])
    lines2 = lines[:k] + [lines[k + 1], lines[k]] + lines[k + 2:]
    swapped.write_text("".join(lines2))
    s = run_import("altus-metrum", swapped, tmp_path / "o1")
    assert s["reordered"] == 1
    with pytest.raises(InputError, match=f"{EOSS324.name}.*missing column"):
        run_import("altus-metrum", EOSS324, tmp_path / "o2")
    with pytest.raises(InputError, match="cut.csv.*truncated"):
        run_import("altus-metrum", _truncate(ALTUS, tmp_path / "cut.csv"), tmp_path / "o3")


# --- eoss --------------------------------------------------------------------------------------
def test_eoss_324_fixture(tmp_path):
    s = run_import("eoss", EOSS324, tmp_path)
    raw = pd.read_csv(EOSS324, encoding="utf-8-sig", dtype=str)
    assert s["rows_read"] == len(raw) and _balanced(s)
    p = pd.to_numeric(raw["Baro Pressure"], errors="coerce")
    assert s["invalid_pressure_values"] == int((p < 0).sum()) == 1  # the -938.3 hPa row
    z_ft = pd.to_numeric(raw["GPS altitude"])
    assert s["burst_altitude_m"] == pytest.approx(z_ft.max() * 0.3048, abs=0.1)
    m, scn = _load(tmp_path)
    assert (m["pressure_pa"].dropna() > 0).all()
    # ends on the ground: the last rows of the log (on the ground for half an hour)
    assert m["altitude_m"].iloc[-1] == pytest.approx(z_ft.iloc[-1] * 0.3048, abs=10)
    # README: descent ~30 m/s at 27 km, ~5 m/s near the ground
    hi = -m.loc[m["altitude_m"].between(25000, 27500), "v_up_mps"].median()
    lo = -m.loc[m["altitude_m"] < m["altitude_m"].iloc[-1] + 1500, "v_up_mps"].median()
    assert 15 < hi < 45 and 2.5 < lo < 7
    _check_scenario(scn, tmp_path)
    assert scn["solver"] == {"method": "rosenbrock"}  # an hour's steady descent: the L-stable method throughout
    chute = scn["parachutes"][0]
    assert scn["vehicle"]["mass_kg"] / (chute["cd"] * chute["area_m2"]) == pytest.approx(
        s["m_over_cds_kg_per_m2"], rel=1e-3)
    text = (tmp_path / "scenario.yaml").read_text()
    assert "GUESS" in text and "m/(Cd*S)" in text and not (tmp_path / "atmosphere.csv").exists()
    # ascent wind vs the GPS ground speed logged on the ascent (an independent measurement)
    wind = pd.read_csv(tmp_path / "wind.csv")
    asc = raw.iloc[20:].copy()
    z = pd.to_numeric(asc["GPS altitude"]) * 0.3048
    band = asc[(z > 9000) & (z < 12000) & (np.arange(len(asc)) < int(np.argmax(z.to_numpy())))]
    gps_speed = pd.to_numeric(band["Speed (MPH)"]).median() * 0.44704
    w = wind[wind["altitude_m"].between(9000, 12000)]
    assert np.hypot(w["east_mps"], w["north_mps"]).median() == pytest.approx(gps_speed, rel=0.2)


def test_eoss_325_blank_rows_gaps_and_header_spelling(tmp_path):
    s = run_import("eoss", EOSS325, tmp_path / "a")
    text = EOSS325.read_text(encoding="utf-8-sig").splitlines()
    assert s["dropped"]["blank"] == sum(1 for ln in text[1:] if not ln.replace(",", "").strip()) == 2
    secs = [sum(int(x) * f for x, f in zip(ln.split(",")[0].split(":"), (3600, 60, 1)))
            for ln in text[1:] if ln.split(",")[0]]
    assert s["gaps_over_5s"] == int(np.sum(np.diff(secs) > 5)) > 0
    renamed = tmp_path / "renamed.csv"
    header = ("UTC Time,Fix,Satellites,Flags,Pressure (hPa),Baro Alt,GPS Altitude (ft),Speed (mph),"
              "Course,Horiz accuracy,Vertical accuracy,pDOP,Lat,Lon,Int Temp F,battery v")
    renamed.write_text("\n".join([header] + text[1:]) + "\n")
    s2 = run_import("eoss", renamed, tmp_path / "b")
    assert (s2["rows_kept"], s2["dropped"]) == (s["rows_kept"], s["dropped"])
    a, b = pd.read_parquet(tmp_path / "a" / "measured.parquet"), pd.read_parquet(tmp_path / "b" / "measured.parquet")
    pd.testing.assert_frame_equal(a, b)
    assert a["pressure_pa"].notna().all() and a["v_east_mps"].notna().all()
    with pytest.raises(InputError, match=f"{WYOMING.name}.*no column"):
        run_import("eoss", WYOMING, tmp_path / "c")


# --- wyoming / era5 ----------------------------------------------------------------------------
def test_wyoming(tmp_path):
    s = run_import("wyoming", WYOMING, tmp_path)
    data = [ln for ln in WYOMING.read_text().splitlines() if ln[:7].strip().replace(".", "").isdigit()]
    with_t = [ln for ln in data if ln[14:21].strip()]
    atm = pd.read_csv(tmp_path / "atmosphere.csv")
    wind = pd.read_csv(tmp_path / "wind.csv")
    assert len(atm) == len(with_t) == len(data) - 1 and s["dropped"]["missing_values"] == 1
    row = atm[atm["altitude_m"] == 1397].iloc[0]  # " 850.0   1397   17.0 ... 195 38"
    assert (row["pressure_pa"], row["temperature_k"]) == pytest.approx((85000.0, 290.15))
    # the dew point (12.5 C) is kept: its saturation pressure over that of 17.0 C is the file's RELH, 75 %
    from airdrop.core.atmosphere import saturation_vapour_pressure as es
    assert row["dewpoint_k"] == pytest.approx(285.65)
    assert 100.0 * es(row["dewpoint_k"]) / es(row["temperature_k"]) == pytest.approx(75.0, abs=0.5)
    w = wind[wind["altitude_m"] == 1397].iloc[0]
    spd = 38 * 1852 / 3600
    assert (w["east_mps"], w["north_mps"]) == pytest.approx(
        (-spd * math.sin(math.radians(195)), -spd * math.cos(math.radians(195))))
    assert atm["altitude_m"].is_monotonic_increasing and not (tmp_path / "measured.parquet").exists()
    assert _balanced(s)
    with pytest.raises(InputError, match="cut.txt.*truncated"):
        run_import("wyoming", _truncate(WYOMING, tmp_path / "cut.txt"), tmp_path / "o1")
    with pytest.raises(InputError, match=f"{AVAPS.name}.*PRES"):
        run_import("wyoming", AVAPS, tmp_path / "o2")


def _era5_raw(name):
    from scipy.io import netcdf_file

    with netcdf_file(ERA5, "r", mmap=False) as f:
        v = f.variables[name]
        vals = v[:].astype(float) * v.scale_factor + v.add_offset
        return vals, f.variables["latitude"][:].copy(), f.variables["longitude"][:].copy()


def test_era5_grid_point_and_midpoint(tmp_path):
    z, lat, lon = _era5_raw("z")
    t, _, _ = _era5_raw("t")
    i, j = int(np.flatnonzero(lat == 39.5)[0]), int(np.flatnonzero(lon == -8.25)[0])
    s = run_import("era5", ERA5, tmp_path / "a", latitude_deg=39.5, longitude_deg=-8.25,
                   time="2023-10-12T13:00:00Z")
    atm = pd.read_csv(tmp_path / "a" / "atmosphere.csv")
    # time index 1 is 13:00; levels are 1..1000 hPa, the table runs from 1000 hPa up
    assert np.allclose(atm["altitude_m"], np.sort(z[1, :, i, j] / 9.80665), atol=1e-3)
    assert np.allclose(atm["temperature_k"], t[1, ::-1, i, j], atol=1e-6)
    assert list(atm.columns) == ["altitude_m", "pressure_pa", "temperature_k"]  # no q or r in this file: dry
    assert s["humidity"] == "none: the file has no q or r (dry air)"
    s = run_import("era5", ERA5, tmp_path / "b", latitude_deg=39.375, longitude_deg=-8.375,
                   time="2023-10-12T13:30:00+00:00")
    atm = pd.read_csv(tmp_path / "b" / "atmosphere.csv")
    expect = z[1:3].mean(axis=(0, 2, 3)) / 9.80665  # halfway in time and in both grid directions
    assert np.allclose(atm["altitude_m"], np.sort(expect), atol=1e-3)
    wind = pd.read_csv(tmp_path / "b" / "wind.csv")
    u, _, _ = _era5_raw("u")
    assert np.allclose(wind["east_mps"], u[1:3].mean(axis=(0, 2, 3))[::-1], atol=1e-6)
    assert s["time_weight"] == 0.5 and "geopotential" in s["altitude"] and _balanced(s)


def test_era5_refusals(tmp_path):
    with pytest.raises(InputError, match="--time"):
        run_import("era5", ERA5, tmp_path / "o", **ERA5_PLACE)
    with pytest.raises(InputError, match="within the hour"):  # 20 UTC: the file jumps from 14 to 08
        run_import("era5", ERA5, tmp_path / "o", time="2023-10-12T20:00:00Z", **ERA5_PLACE)
    with pytest.raises(InputError, match="--latitude 41"):
        run_import("era5", ERA5, tmp_path / "o", latitude_deg=41.0, longitude_deg=-8.3, time="2023-10-12T13:00Z")
    with pytest.raises(InputError, match="outside the file's times"):
        run_import("era5", ERA5, tmp_path / "o", time="2023-10-20T13:00:00Z", **ERA5_PLACE)
    with pytest.raises(InputError, match=f"{WYOMING.name}.*not netCDF"):
        run_import("era5", WYOMING, tmp_path / "o", time="2023-10-12T13:00Z", **ERA5_PLACE)
    with pytest.raises(InputError, match="cut.nc"):
        run_import("era5", _truncate(ERA5, tmp_path / "cut.nc"), tmp_path / "o",
                   time="2023-10-12T13:00Z", **ERA5_PLACE)
    assert not (tmp_path / "o").exists()


# --- era5 humidity (q, r) on small synthetic files ------------------------------------------------
_LEVELS_HPA = np.array([300.0, 500.0, 700.0, 850.0, 1000.0])  # the old CDS order: ascending
_T_K = np.array([228.0, 253.0, 268.0, 288.0, 298.0])  # ice, blend, blend, water, water
_Z_M = np.array([9160.0, 5570.0, 3010.0, 1460.0, 110.0])
_Q = np.array([1e-4, 1e-3, 3e-3, 8e-3, 1.2e-2])
_R = np.array([130.0, 105.0, 95.0, 85.0, 70.0])  # 130 %: an ice-supersaturated layer, valid in ERA5
_LAT, _LON = np.array([40.0, 39.75]), np.array([-8.5, -8.25])
_HOURS = (datetime(2023, 10, 12, 12, tzinfo=UTC) - datetime(1900, 1, 1, tzinfo=UTC)).total_seconds() / 3600.0
_AT = dict(latitude_deg=39.75, longitude_deg=-8.25, time="2023-10-12T13:00:00Z")  # a grid point, an hour on file


def _era5_fields(humidity=("q",)):
    """(time, level, lat, lon) fields that differ between grid points and hours; the point of _AT is
    [1, :, 1, 1]."""
    bump = (np.arange(2)[:, None, None, None] + 0.5 * np.arange(2)[None, None, :, None]
            + 0.25 * np.arange(2)[None, None, None, :])
    lev = (None, slice(None), None, None)
    out = {"z": (_Z_M[lev] + 10.0 * bump) * 9.80665, "t": _T_K[lev] + bump,
           "u": 5.0 + bump + 0 * _T_K[lev], "v": -3.0 + bump + 0 * _T_K[lev]}
    if "q" in humidity:
        out["q"] = _Q[lev] * (1.0 + 0.1 * bump)
    if "r" in humidity:
        out["r"] = _R[lev] - bump
    return {k: np.broadcast_to(v, (2, 5, 2, 2)).copy() for k, v in out.items()}


def _write_era5_nc3(path, fields, q_fill=(1, 0, 1, 1)):
    """An old-CDS netCDF3: int16 packing with scale_factor / add_offset / _FillValue (q missing at
    ``q_fill``: the top level at _AT); returns the values the packed integers stand for (NaN where filled)."""
    from scipy.io import netcdf_file

    truth = {}
    with netcdf_file(path, "w") as f:
        for name, n in (("time", 2), ("level", 5), ("latitude", 2), ("longitude", 2)):
            f.createDimension(name, n)
        tv = f.createVariable("time", "i4", ("time",))
        tv[:], tv.units = np.array([_HOURS, _HOURS + 1.0]).astype(np.int32), "hours since 1900-01-01 00:00:00.0"
        for name, vals in (("level", _LEVELS_HPA), ("latitude", _LAT), ("longitude", _LON)):
            v = f.createVariable(name, "f4", (name,))
            v[:] = vals
        for k, arr in fields.items():
            lo, hi = float(arr.min()), float(arr.max())
            scale, offset = (hi - lo) / 64000.0, (hi + lo) / 2.0
            packed = np.round((arr - offset) / scale).astype(np.int16)
            if k == "q" and q_fill:
                packed[q_fill] = -32767
            v = f.createVariable(k, "h", ("time", "level", "latitude", "longitude"))
            v[:], v.scale_factor, v.add_offset, v._FillValue = packed, scale, offset, np.int16(-32767)
            truth[k] = np.where(packed == -32767, np.nan, packed * scale + offset)
    return truth


def _write_era5_nc4(path, fields):
    """A new-CDS netCDF4 (h5py): float32, NaN fill, valid_time in seconds, pressure_level descending."""
    import h5py

    secs = np.round((np.array([_HOURS, _HOURS + 1.0]) - 613608.0) * 3600.0).astype(np.int64)
    dims = ("valid_time", "pressure_level", "latitude", "longitude")
    with h5py.File(path, "w") as g:
        g["valid_time"] = secs
        g["valid_time"].attrs["units"] = np.bytes_(b"seconds since 1970-01-01")
        g["pressure_level"], g["latitude"], g["longitude"] = _LEVELS_HPA[::-1], _LAT, _LON
        for name in dims:
            g[name].make_scale(name)
        for k, arr in fields.items():
            data = arr[:, ::-1].astype(np.float32)
            if k == "q":
                data[1, -1, 1, 1] = np.nan  # the same top-level hole as the netCDF3 fill
            g[k] = data
            g[k].attrs["_FillValue"] = np.float32(np.nan)
            for i, name in enumerate(dims):
                g[k].dims[i].attach_scale(g[name])


def _e_from_q(q, p_pa):
    """Vapour pressure from specific humidity through the mixing ratio w = q / (1 - q) and
    w = eps e / (p - e) (WMO-No. 8, Annex 4.B), eps = 0.622."""
    w = q / (1.0 - q)
    return w * p_pa / (0.622 + w)


def _es_mixed_murphy_koop(t_k):
    """ERA5's mixed-phase saturation (water above 0 C, ice below -23 C, weight ((T - 250.16) / 23)^2 on water)
    with Murphy & Koop's (2005, Q. J. R. Meteorol. Soc. 131, 1539, eqs. 7 and 10) e_s instead of Tetens."""
    t = np.asarray(t_k, float)
    ice = np.exp(9.550426 - 5723.265 / t + 3.53068 * np.log(t) - 0.00728332 * t)
    water = np.exp(54.842763 - 6763.22 / t - 4.210 * np.log(t) + 0.000367 * t
                   + np.tanh(0.0415 * (t - 218.8)) * (53.878 - 1331.22 / t - 9.44523 * np.log(t) + 0.014025 * t))
    a = np.clip((t - 250.16) / 23.0, 0.0, 1.0) ** 2
    return a * water + (1.0 - a) * ice


def test_era5_specific_humidity_becomes_vapour_pressure_in_both_layouts(tmp_path):
    fields = _era5_fields(("q",))
    truth = _write_era5_nc3(tmp_path / "q3.nc", fields)
    _write_era5_nc4(tmp_path / "q4.nc", fields)
    # the expected column, from the packed values at the grid point, ascending altitude (1000 hPa first)
    p = _LEVELS_HPA[::-1] * 100.0
    want = _e_from_q(truth["q"][1, ::-1, 1, 1], p)
    assert np.isnan(want[-1]) and 2100.0 < want[0] < 2400.0  # q = 0.0141: e ~ q p / eps
    for name in ("q3.nc", "q4.nc"):
        s = run_import("era5", tmp_path / name, tmp_path / name[:2], **_AT)
        atm = pd.read_csv(tmp_path / name[:2] / "atmosphere.csv")
        assert list(atm.columns) == ["altitude_m", "pressure_pa", "temperature_k", "vapour_pressure_pa"]
        assert np.allclose(atm["pressure_pa"], p)
        assert np.allclose(atm["vapour_pressure_pa"], want, rtol=2e-4, atol=2e-3, equal_nan=True), name
        assert s["humidity"].startswith("vapour_pressure_pa from q") and s["humidity_levels"] == 4
        assert _balanced(s) and s["atmosphere_levels"] == 5  # the level without q keeps its p and T
    # a slightly negative q (reanalysis noise) is dry air there, counted
    fields["q"][:, 0] = -2e-6
    _write_era5_nc3(tmp_path / "neg.nc", fields, q_fill=None)
    s = run_import("era5", tmp_path / "neg.nc", tmp_path / "neg", **_AT)
    atm = pd.read_csv(tmp_path / "neg" / "atmosphere.csv")
    assert atm["vapour_pressure_pa"].iloc[-1] == 0.0 and atm["vapour_pressure_pa"].iloc[0] > 2000.0
    assert s["humidity_negative_set_to_zero"] == 1 and s["humidity_levels"] == 5


def test_era5_relative_humidity_over_the_mixed_phase(tmp_path):
    truth = _write_era5_nc3(tmp_path / "r.nc", _era5_fields(("r",)))
    s = run_import("era5", tmp_path / "r.nc", tmp_path / "o", **_AT)
    atm = pd.read_csv(tmp_path / "o" / "atmosphere.csv")
    r, t = truth["r"][1, ::-1, 1, 1], truth["t"][1, ::-1, 1, 1]
    assert r.max() > 110.0 and "relative_humidity_pct" not in atm.columns
    want = r / 100.0 * _es_mixed_murphy_koop(t)
    assert np.allclose(atm["vapour_pressure_pa"], want, rtol=5e-3, atol=2e-3)  # Tetens vs Murphy-Koop: < 0.3 %
    # at -45 C the over-water saturation would have given 50 % more vapour
    from airdrop.core.atmosphere import saturation_vapour_pressure

    assert r[-1] / 100.0 * saturation_vapour_pressure(t[-1]) > 1.4 * atm["vapour_pressure_pa"].iloc[-1]
    assert s["humidity"].startswith("vapour_pressure_pa from r") and s["humidity_levels"] == 5
    # with both, q wins
    _write_era5_nc3(tmp_path / "qr.nc", _era5_fields(("q", "r")))
    assert run_import("era5", tmp_path / "qr.nc", tmp_path / "qr", **_AT)["humidity"].startswith(
        "vapour_pressure_pa from q")


def test_era5_without_humidity_stays_dry_and_moist_tables_compile(tmp_path):
    from truth import scenario

    from airdrop.core import layout as L
    from airdrop.core.atmosphere import air, humidity_fill
    from airdrop.scenario import validate_data
    from airdrop.scenario.compile import compile_scenario

    _write_era5_nc3(tmp_path / "dry.nc", _era5_fields(()))
    s = run_import("era5", tmp_path / "dry.nc", tmp_path / "dry", **_AT)
    assert list(pd.read_csv(tmp_path / "dry" / "atmosphere.csv").columns) == ["altitude_m", "pressure_pa",
                                                                              "temperature_k"]
    assert s["humidity"].startswith("none") and "humidity_levels" not in s
    _write_era5_nc3(tmp_path / "r.nc", _era5_fields(("r",)))
    run_import("era5", tmp_path / "r.nc", tmp_path / "r", **_AT)
    rho = {}
    for name in ("dry", "r"):
        data = scenario()
        data["environment"]["atmosphere"] = {"model": "table", "file": str(tmp_path / name / "atmosphere.csv")}
        comp = compile_scenario(validate_data(data))  # r up to 130 % does not fail the compiler
        atm = comp.atm.copy()
        humidity_fill(atm, comp.p[L.G_HUMIDITY_RH], comp.p[L.G_HUMIDITY_SCALE])
        row = pd.read_csv(tmp_path / name / "atmosphere.csv").iloc[0]  # the 1000 hPa level
        rho[name] = air(atm, float(row["altitude_m"]), 1.0)[0]
    p, t, e = row["pressure_pa"], row["temperature_k"], row["vapour_pressure_pa"]
    r_d, r_v = 287.05, 461.5  # J/(kg K), dry air and water vapour (Wallace & Hobbs 2006, sec. 3.1)
    assert rho["dry"] == pytest.approx(p / (r_d * t), rel=2e-4)
    assert rho["r"] == pytest.approx((p - e) / (r_d * t) + e / (r_v * t), rel=2e-4)
    assert rho["r"] < rho["dry"] * (1 - 0.005)  # ~2 kPa of vapour at 25 C: about 0.8 % lighter


# --- the library entry point -----------------------------------------------------------------------
def test_run_import_options_and_overwrite(tmp_path):
    assert KINDS == ("avaps", "altus-metrum", "cats", "eoss", "wyoming", "era5", "dropsonde-nc")
    with pytest.raises(InputError, match="unknown"):
        run_import("csv", AVAPS, tmp_path)
    with pytest.raises(InputError, match="--gnss"):
        run_import("avaps", AVAPS, tmp_path, gnss=CATS_GNSS)
    out = tmp_path / "o"
    run_import("wyoming", WYOMING, out)
    with pytest.raises(InputError, match="--overwrite"):
        run_import("wyoming", WYOMING, out)
    s = run_import("eoss", EOSS325, out, overwrite=True)
    # an overwrite leaves no product of the earlier import behind
    assert sorted(p.name for p in out.iterdir()) == ["measured.parquet", "scenario.yaml", "wind.csv"]
    assert sorted(Path(f).name for f in s["files"]) == sorted(p.name for p in out.iterdir())
    shutil.rmtree(out)
