"""Edge of Space Sciences (EOSS) balloon tracker CSV logs.

Columns (header spelling varies between files, matched case- and punctuation-insensitively):
``Time`` (HH:MM:SS), ``Fix``, ``Sats``, ``Baro Pressure`` (hPa), ``Baro altitude`` (ft),
``GPS altitude`` (ft MSL), ``Speed (MPH)`` (ground speed), ``Heading`` (deg), ``Latitude``,
``Longitude``, temperatures (F, inside the payload: not the air's), battery. 1 Hz with gaps.

The flight is launch, ascent (~5 m/s), burst, descent under the parachute, landing. Only the
descent goes to ``measured.parquet`` (time zero: burst = highest GPS altitude). A balloon moves
horizontally with the air, so the ascent track gives the wind profile (``wind.csv``): an honest
estimate of the wind *during the ascent*, which ended some tens of minutes before the descent
and tens of kilometres away. No air temperature is measured, so there is no ``atmosphere.csv``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import InputError
from . import common as c

EXPECTED = ("an EOSS tracker CSV (columns Time, GPS altitude, Latitude, Longitude, Speed, Heading, "
            "Baro Pressure)")
ALIASES = {  # normalised header -> role; first match wins
    "time": ("time", "utc", "utctime", "timeutc"),
    "gps_alt": ("gpsaltitude", "gpsalt", "gpsaltitudeft", "gpsaltft", "altitudegps"),
    "lat": ("latitude", "lat"),
    "lon": ("longitude", "lon", "long", "lng"),
    "speed": ("speedmph", "speed", "groundspeed", "groundspeedmph", "speedmi"),
    "heading": ("heading", "course", "headingdeg", "coursedeg"),
    "pressure": ("baropressure", "pressure", "barometricpressure", "baropressurehpa", "baropressuremb",
                 "pressurehpa", "pressuremb"),
    "fix": ("fix", "gpsfix"),
    "sats": ("sats", "satellites", "numsats"),
}
REQUIRED = ("time", "gps_alt", "lat", "lon")
WIND_BIN_M = 50.0  # altitude bins of the ascent wind profile
# payload guess: EOSS payload strings weigh a few kg; only m/(Cd*S) is identifiable from the data
GUESS_MASS_KG = 3.0
GUESS_CD = 0.8
GUESS_OFFSET_M = 1.0  # canopy's centre of pressure behind the payload's centre of mass, m
# payload box guess: a cube of side GUESS_BOX_M holding GUESS_MASS_KG (a foam box of ~190 kg/m3);
# the inertia of a homogeneous cube about any axis through its centre is m d^2 / 6. The descent
# hardly depends on it (the attitude settles under the canopy): 19,231 steps at 0.03 kg m2,
# 15,306 at 1.0 for EOSS-324-22 (the fall through the sheared wind sets the step, not the inertia)
GUESS_BOX_M = 0.25


def _columns(path: Path, df: pd.DataFrame) -> dict[str, str]:
    norm = {c.normalise_name(k): k for k in df.columns}
    roles = {}
    for role, names in ALIASES.items():
        hit = next((norm[n] for n in names if n in norm), None)
        if hit is None and role in ("gps_alt", "speed", "pressure"):
            prefixes = {"gps_alt": ("gpsalt",), "speed": ("speed",), "pressure": ("baropres", "pres")}[role]
            hit = next((v for k, v in norm.items() if k.startswith(prefixes)), None)
        if hit is not None:
            roles[role] = hit
    missing = [r for r in REQUIRED if r not in roles]
    if missing:
        raise InputError(f"{path}: no column for {', '.join(missing)}: expected {EXPECTED} "
                         f"(found: {', '.join(map(str, df.columns[:10]))})")
    return roles


def _clock_seconds(col: pd.Series) -> np.ndarray:
    """HH:MM:SS -> seconds, unrolling midnight crossings; unreadable -> NaN."""
    parts = col.astype(str).str.strip().str.extract(r"^(\d{1,2}):(\d{2}):(\d{2}(?:\.\d*)?)$")
    s = (parts[0].astype(float) * 3600 + parts[1].astype(float) * 60 + parts[2].astype(float)).to_numpy()
    day, last, out = 0.0, np.nan, np.full(s.size, np.nan)
    for i, v in enumerate(s):
        if np.isfinite(v):
            if np.isfinite(last) and v + day < last - 43200:
                day += 86400.0
            out[i] = v + day
            last = out[i]
    return out


def run(file: Path, out: Path, *, overwrite: bool = False) -> dict:
    """Import an EOSS flight: measured.parquet (burst to landing), wind.csv (ascent), scenario.yaml."""
    file = Path(file)
    text = c.read_text(file, EXPECTED)
    lines = text.splitlines()
    ncols = len(lines[0].split(","))
    c.check_not_truncated(file, text, len(lines) < 2 or len(lines[-1].split(",")) >= ncols, EXPECTED)
    df = c.read_csv_text(file, text, EXPECTED, skip_blank_lines=False)
    roles = _columns(file, df)
    n = len(df)
    blank = df.apply(lambda r: all(not str(v).strip() for v in r), axis=1).to_numpy()
    alt_unit = c.FT_M if "(m)" not in roles["gps_alt"].lower() else 1.0
    t = _clock_seconds(df[roles["time"]])
    z = c.numeric(df[roles["gps_alt"]]) * alt_unit
    lat, lon = c.numeric(df[roles["lat"]]), c.numeric(df[roles["lon"]])
    spd = c.numeric(df[roles["speed"]]) * c.MPH_MPS if "speed" in roles else np.full(n, np.nan)
    hdg = c.numeric(df[roles["heading"]]) if "heading" in roles else np.full(n, np.nan)
    p_hpa = c.numeric(df[roles["pressure"]]) if "pressure" in roles else np.full(n, np.nan)
    bad_p = np.isfinite(p_hpa) & ((p_hpa < 1.0) | (p_hpa > 1100.0))
    p_pa = np.where((p_hpa >= 1.0) & (p_hpa <= 1100.0), p_hpa * 100.0, np.nan)
    readable = np.isfinite(t) & np.isfinite(z) & np.isfinite(lat) & np.isfinite(lon) \
        & (np.abs(lat) <= 90) & (np.abs(lon) <= 180) & (z > -500) & (z < 60000)
    fix_col = c.numeric(df[roles["fix"]]) if "fix" in roles else np.full(n, 3.0)
    sats = c.numeric(df[roles["sats"]]) if "sats" in roles else np.full(n, 99.0)
    no_fix = readable & ((np.nan_to_num(fix_col) < 3) | (np.nan_to_num(sats) < 4) | ((lat == 0) & (lon == 0)))
    dropped = {"blank": int(blank.sum()), "garbage": int((~readable & ~blank).sum()),
               "no_gps_fix": int(no_fix.sum())}
    keep, tdrop, reordered = c.clean_time(np.where(readable & ~no_fix, t, np.nan))
    tdrop["bad_time"] -= int((~(readable & ~no_fix)).sum())
    dropped.update(tdrop)
    if keep.size < 20:
        raise InputError(f"{file}: fewer than 20 readable rows with a GPS fix: expected {EXPECTED}")
    t, z, lat, lon, spd, hdg, p_pa = (a[keep] for a in (t, z, lat, lon, spd, hdg, p_pa))
    gaps = np.diff(t)
    i_burst = int(np.argmax(z))
    ground0 = float(np.median(z[: min(10, i_burst + 1)]))
    low = np.flatnonzero(z[: i_burst + 1] <= ground0 + 15.0)
    i_launch = int(low[-1]) if low.size else 0
    dropped["pre_launch"] = i_launch
    dropped["ascent"] = i_burst - i_launch
    td = c.touchdown_index(t[i_burst:], z[i_burst:], 0, rest_window_s=10.0, tol_m=5.0)
    end = i_burst + td if td is not None else t.size - 1
    dropped["post_landing"] = int(t.size - 1 - end)
    d = slice(i_burst, end + 1)
    lat0, lon0, z0 = float(lat[i_burst]), float(lon[i_burst]), float(z[i_burst])
    north, east, _ = c.local_tangent_plane(lat[d], lon[d], z[d], lat0, lon0, z0)
    v_up = c.local_slope(t[d], z[d], 2.0)
    v_n, v_e = spd[d] * np.cos(np.radians(hdg[d])), spd[d] * np.sin(np.radians(hdg[d]))
    measured = pd.DataFrame({"time_s": t[d] - t[i_burst], "altitude_m": z[d], "north_m": north, "east_m": east,
                             "v_up_mps": v_up, "v_north_mps": v_n, "v_east_mps": v_e,
                             "latitude_deg": lat[d], "longitude_deg": lon[d], "pressure_pa": p_pa[d]})
    # wind from the ascent track: horizontal velocity of the balloon = wind
    a = slice(i_launch, i_burst + 1)
    an, ae, _ = c.local_tangent_plane(lat[a], lon[a], z[a], float(lat[i_launch]), float(lon[i_launch]), ground0)
    wind = _binned_profile(z[a], {"east_mps": c.local_slope(t[a], ae, 10.0, 5),
                                   "north_mps": c.local_slope(t[a], an, 10.0, 5)}, WIND_BIN_M)
    ground = float(np.median(z[max(end, t.size - 10):])) if td is not None else float(z[end])
    ratio = _m_over_cds(measured, ground)
    # the payload already falls at burst: the release vertical speed is the record's (one-sided
    # least-squares slope over the first 2 s of the descent), not 0
    v_up0 = float(v_up[0]) if np.isfinite(v_up[0]) else 0.0
    release = c.release_state(z0, v_n[0], v_e[0], v_up0, lat0, lon0)
    scen = _scenario(f"eoss-{file.stem}", ground, release, wind, ratio)
    scen["placeholders"] = ["parachutes.main.area_m2", "parachutes.main.cd", "parachutes.main.offset_m",
                            "vehicle.inertia_kgm2", "vehicle.mass_kg", "vehicle.reference_area_m2"]
    header = [f"Imported by `airdrop import eoss` from {file.name}.",
              "Time zero is burst (highest GPS altitude); release state from GPS there."]
    notes = {"environment": ["ground_altitude_m: GPS altitude at the landing site (m MSL)."
                             if td is not None else "ground_altitude_m: last GPS altitude (no landing in the log).",
                             "No air temperature is measured (the log's temperatures are inside the payload):",
                             "standard atmosphere. wind.csv: balloon drift on the ascent (wind at that time)."],
             "vehicle": ["PAYLOAD UNKNOWN: mass and canopy are not recorded. Only m/(Cd*S) is identifiable",
                         f"from the descent: {ratio:.3g} kg/m2 (median of rho v^2/(2 g) below 3 km above",
                         "the ground; rho from the measured pressure and the standard-atmosphere temperature).",
                         f"mass_kg {GUESS_MASS_KG:g} is a GUESS; parachute area is set to keep m/(Cd*S) right.",
                         f"inertia_kgm2: m d^2/6 of a {GUESS_BOX_M:g} m cube of {GUESS_MASS_KG:g} kg (a foam payload box): a GUESS."],
             "release": ["Vertical speed at burst from the record (slope of the first 2 s of descent);",
                         "horizontal velocity from the GPS ground speed."],
             "placeholders": ["PLACEHOLDERS: guesses, not in the log (airdrop validate lists them)."],
             "parachutes": [f"cd {GUESS_CD:g} is a GUESS; area_m2 = mass / (m/(Cd*S) * cd).",
                            f"offset_m {GUESS_OFFSET_M:g} (canopy behind the payload's centre of mass) is a GUESS."]}
    files = c.write_outputs(out, overwrite, measured=measured, wind=wind if len(wind) >= 2 else None,
                            scenario=c.scenario_text(scen, header, notes))
    assert len(measured) + sum(dropped.values()) == n
    return {
        "kind": "eoss", "file": str(file), "time_origin": "burst (highest GPS altitude)",
        "rows_read": n, "rows_kept": len(measured), "dropped": dropped, "reordered": reordered,
        "invalid_pressure_values": int(bad_p.sum()),
        "gaps_over_5s": int(np.sum(gaps > 5.0)),
        "longest_gap_s": c.finite_round(gaps.max() if gaps.size else 0.0, 1),
        "launch_clock_s": c.finite_round(t[i_launch], 1), "burst_clock_s": c.finite_round(t[i_burst], 1),
        "ascent_duration_s": c.finite_round(t[i_burst] - t[i_launch], 1),
        "burst_altitude_m": c.finite_round(z0, 1), "landed": td is not None,
        "ground_altitude_m": c.finite_round(ground, 1),
        "descent_duration_s": c.finite_round(t[end] - t[i_burst], 1),
        "landing": {"north_m": c.finite_round(north[-1], 1), "east_m": c.finite_round(east[-1], 1)},
        "m_over_cds_kg_per_m2": c.finite_round(ratio, 3), "wind_levels": len(wind),
        "release": release, "release_v_up_mps": c.finite_round(v_up0, 2),
        "placeholders": scen["placeholders"], "assumptions": [
            "no atmosphere.csv: no air temperature in the log",
            "wind.csv is the ascent drift, not the wind during the descent",
            f"payload mass {GUESS_MASS_KG:g} kg and parachute cd {GUESS_CD:g} are guesses; "
            "m/(Cd*S) is from the data"],
        "files": files,
    }


def _binned_profile(altitude_m, columns: dict[str, Any], bin_m: float, min_count: int = 1) -> pd.DataFrame:
    """Average samples in altitude bins of ``bin_m`` metres (altitude: mean of the bin's samples)."""
    df = pd.DataFrame({"altitude_m": np.asarray(altitude_m, float),
                       **{k: np.asarray(v, float) for k, v in columns.items()}}).dropna()
    if df.empty:
        return df
    key = np.floor(df["altitude_m"] / bin_m)
    g = df.groupby(key)
    out = g.mean()[g.size() >= min_count]
    return c.profile_table(out["altitude_m"], {k: out[k] for k in columns})


def _m_over_cds(measured: pd.DataFrame, ground: float) -> float:
    """Ballistic ratio m/(Cd*S) (kg/m2) from the steady descent in the lowest 3 km."""
    m = measured[(measured["altitude_m"] < ground + 3000.0) & (measured["altitude_m"] > ground + 100.0)]
    rho = m["pressure_pa"] / (c.R_AIR_JPKGK * c.us76_temperature_k(m["altitude_m"]))
    k = (rho * m["v_up_mps"] ** 2 / (2.0 * c.G0_MPS2)).to_numpy()
    k = k[np.isfinite(k)]
    return float(np.median(k)) if k.size else float("nan")


def _scenario(name: str, ground: float, release: dict, wind: pd.DataFrame, ratio: float) -> dict:
    ratio = ratio if np.isfinite(ratio) and ratio > 0 else 1.0
    return {
        "name": name,
        "environment": {"ground_altitude_m": round(ground, 1),
                        "atmosphere": {"model": "us76", "temperature_offset_k": 0.0},
                        "wind": {"model": "table", "file": "wind.csv"} if len(wind) >= 2 else {"model": "none"}},
        "vehicle": {"mass_kg": GUESS_MASS_KG, "inertia_kgm2": [round(GUESS_MASS_KG * GUESS_BOX_M ** 2 / 6.0, 5)] * 3,
                    "reference_area_m2": 0.06, "cd": 0.0},
        "release": release,
        "parachutes": [c.parachute("main", GUESS_CD, GUESS_MASS_KG / (ratio * GUESS_CD), GUESS_OFFSET_M)],
        "sequence": [{"name": "open", "when": {"time_s": 0}, "deploy": ["main"]}],
        # an hour under a canopy in sheared wind: the L-stable method throughout takes 7,453 steps where the
        # explicit one takes 20,261, at the same accuracy (docs/solver.md)
        "solver": {"method": "rosenbrock"},
    }
