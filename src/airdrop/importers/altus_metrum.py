"""Altus Metrum TeleMega / TeleMetrum CSV logs (AltosUI "export data" CSV).

Columns used: ``time`` (s from launch), ``state_name`` (boost/fast/coast/drogue/main/landed),
``pressure`` (Pa), ``altitude`` (m MSL from pressure through the standard atmosphere),
``height`` (m above the pad, barometric), ``speed`` (Kalman vertical speed, m/s), ``latitude``,
``longitude``, a *second* ``altitude`` column (GPS, m MSL), ``nsat``. ``temperature`` is the
board's, not the air's, and is not used.

The log interleaves sensor and GPS records: a GPS row repeats the last sensor values at a later
time stamp. Such repeated records (identical sensor values) are dropped and counted.

Defaults describe Prometheus (Spaceport America Cup, 2022-06-24), the flight this format was
built for; another rocket's values go in ``vehicle=`` / ``ground_msl_m=``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from . import common as c
from .rocket import Vehicle, descent, gps_fixes

EXPECTED = ("an Altus Metrum CSV (header '#version,serial,flight,...' with columns time, state_name, "
            "pressure, altitude, height, latitude, longitude and a second altitude for GPS)")
MIN_SATELLITES = 4
PROMETHEUS_GROUND_MSL_M = 1401.0  # the team's pad elevation (the GPS reads ~1394 m there)
PROMETHEUS_PAD = (32.93951, -106.91143)
# 24 in drogue (Cd 1.6) and 72 in main (Cd 2.2): areas pi*D^2/4 reproduce the team's Cd*S.
PROMETHEUS = Vehicle(
    mass_kg=16.9, drogue_cd=1.6, drogue_area_m2=0.467 / 1.6, main_cd=2.2, main_area_m2=5.78 / 2.2,
    main_deploy_agl_m=457.0,
    inertia_kgm2=[0.5 * 16.9 * 0.0775 ** 2, 16.9 * 3.0 ** 2 / 12, 16.9 * 3.0 ** 2 / 12],
    reference_area_m2=round(math.pi * 0.0775 ** 2, 5),
    notes=["Prometheus (team values): 16.9 kg in descent; drogue 24 in, Cd 1.6 (Cd*S 0.467 m2);",
           "main 72 in, Cd 2.2 (Cd*S 5.78 m2) at 457 m above the pad.",
           "inertia_kgm2 / reference_area_m2: a 3 m, 155 mm tube of that mass (plausible, not measured);",
           "body cd 0: the parachute Cd*S carry all the drag."])
SENSOR_COLS = ("pressure", "height", "speed", "acceleration")


def _read(path: Path) -> tuple[pd.DataFrame, int]:
    """Read the CSV, give the two ``altitude`` columns distinct names, locate the needed columns."""
    text = c.read_text(path, EXPECTED)
    lines = text.splitlines()
    header = [h.strip().lstrip("#") for h in lines[0].split(",")]
    last_ok = len(lines) < 2 or len(lines[-1].split(",")) == len(header)
    c.check_not_truncated(path, text, last_ok, EXPECTED)
    names, seen = [], {}
    for h in header:
        k = h.lower()
        seen[k] = seen.get(k, 0) + 1
        names.append(k if seen[k] == 1 else f"{k}_{seen[k]}")
    needed = ("time", "state_name", "pressure", "height", "latitude", "longitude", "altitude_2")
    missing = [k for k in needed if k not in names]
    if missing:
        shown = ", ".join("second altitude (GPS)" if k == "altitude_2" else k for k in missing)
        raise InputError(f"{path}: missing column(s) {shown}: expected {EXPECTED}")
    import io as _io

    try:
        df = pd.read_csv(_io.StringIO(text), header=None, skiprows=1, names=names, dtype=str,
                         keep_default_na=False, skipinitialspace=True, on_bad_lines="skip",
                         engine="python")
    except Exception as exc:  # noqa: BLE001  (any parser failure becomes an input error)
        raise InputError(f"{path}: cannot read as CSV ({exc.__class__.__name__}): expected {EXPECTED}") from None
    return df, len(lines) - 1


def run(file: Path, out: Path, *, overwrite: bool = False, vehicle: Vehicle = PROMETHEUS,
        ground_msl_m: float = PROMETHEUS_GROUND_MSL_M, pad: tuple | None = None) -> dict:
    """Import an Altus Metrum flight: measured.parquet (apogee to touchdown) and scenario.yaml.

    ``altitude_m`` = pad elevation + barometric ``height``; ``gps_altitude_m`` is kept beside it.
    Time zero is the first row in the ``drogue`` state (the computer's apogee detection).
    """
    file = Path(file)
    df, n = _read(file)
    dropped = {"garbage": int(n - len(df))}  # blank lines, rows with too many fields
    t = c.numeric(df["time"])
    sensors = {k: c.numeric(df[k]) if k in df else np.full(len(df), np.nan) for k in SENSOR_COLS}
    h = sensors["height"]
    state = df["state_name"].astype(str).str.strip().str.lower().to_numpy()
    bad = np.isfinite(t) & (~np.isfinite(h) | (np.abs(h) > 1.0e5))
    dropped["garbage"] += int(bad.sum())
    tq = np.where(bad, np.nan, t)
    # GPS fixes come from all rows (also those whose sensor values are repeats)
    lat, lon, galt = c.numeric(df["latitude"]), c.numeric(df["longitude"]), c.numeric(df["altitude_2"])
    nsat = c.numeric(df["nsat"]) if "nsat" in df else np.full(len(df), 99.0)
    ok = (np.nan_to_num(nsat) >= MIN_SATELLITES) & (np.abs(lat) <= 90) & (np.abs(lon) <= 180)
    keep, tdrop, reordered = c.clean_time(tq)
    tdrop["bad_time"] -= int(bad.sum())
    dropped.update(tdrop)
    # repeated records: every sensor value equal to the previous kept row's
    vals = np.column_stack([sensors[k][keep] for k in SENSOR_COLS])
    same = np.r_[False, np.all((vals[1:] == vals[:-1]) | (np.isnan(vals[1:]) & np.isnan(vals[:-1])), axis=1)]
    dropped["repeated_record"] = int(same.sum())
    keep = keep[~same]
    if keep.size < 10:
        raise InputError(f"{file}: fewer than 10 readable rows: expected {EXPECTED}")
    descending = np.isin(state[keep], ["drogue", "main"])
    if descending.any():
        t_apogee = float(t[keep][np.flatnonzero(descending)[0]])
        apogee_source = "first row in the drogue state"
    else:
        t_apogee = float(t[keep][int(np.nanargmax(h[keep]))])
        apogee_source = "highest barometric height (no drogue state in the log)"
    landed_state = state[keep] == "landed"
    dropped["landed_state"] = int(landed_state.sum())
    keep = keep[~landed_state]

    pre = ok & (t <= 0)
    if pad is None:
        pad = (float(lat[np.flatnonzero(pre)[-1]]), float(lon[np.flatnonzero(pre)[-1]])) if pre.any() \
            else PROMETHEUS_PAD
    fixes = gps_fixes(t[ok & (t > 0)], lat[ok & (t > 0)], lon[ok & (t > 0)], galt[ok & (t > 0)])
    stage = np.where(state == "main", "main", "drogue")
    gps_alt_rows = np.interp(t, fixes["t"], fixes["alt"]) if len(fixes) else np.full(len(t), np.nan)
    extra = {"pressure_pa": sensors["pressure"], "v_up_log_mps": sensors["speed"],
             "gps_altitude_m": np.where((t >= fixes["t"].min()) & (t <= fixes["t"].max()), gps_alt_rows, np.nan)
             if len(fixes) else gps_alt_rows}
    header = [f"Imported by `airdrop import altus-metrum` from {file.name}.",
              f"Time zero is apogee ({apogee_source}), where the drogue opens."]
    assumptions = [f"pad elevation {ground_msl_m:g} m MSL (team value); altitude_m = pad + barometric height"]
    summary = descent(file, "altus-metrum", t=t[keep], agl=h[keep], t_apogee=t_apogee,
                      ground_msl_m=ground_msl_m, pad=pad, fixes=fixes, vehicle=vehicle, rows_read=n,
                      dropped=dropped, reordered=reordered, stage=stage[keep],
                      extra={k: v[keep] for k, v in extra.items()}, slope_window_s=0.5,
                      header=header, assumptions=assumptions, out=out, overwrite=overwrite)
    summary.update(_gps_check(t, h, galt, fixes, t_apogee, ground_msl_m, sensors["pressure"]))
    summary["pad"] = {"latitude_deg": pad[0], "longitude_deg": pad[1]}
    if "pad_dist" in df:
        pd_m = c.numeric(df["pad_dist"])[keep]
        summary["log_pad_dist_at_end_m"] = c.finite_round(pd_m[np.isfinite(pd_m)][-1], 1) \
            if np.isfinite(pd_m).any() else None
    return summary


def _gps_check(t, h, galt, fixes, t_apogee, ground, p) -> dict:
    """Barometric versus GPS height at apogee, and the mean temperature of the layer pad-apogee.

    The barometric height comes from pressure through the standard atmosphere, so on a hot day it
    reads low; the hydrostatic thickness between the pad and apogee gives the layer's mean
    temperature, T = g dz / (R ln(p_pad / p_apogee)), with dz from GPS.
    """
    if len(fixes) < 2:
        return {}
    pad_rows = np.flatnonzero((t <= 0) & np.isfinite(galt) & np.isfinite(p))
    j = int(np.argmin(np.abs(t - t_apogee)))
    z_apo_gps = float(np.interp(t_apogee, fixes["t"], fixes["alt"]))
    res = {"apogee_gps_altitude_m": c.finite_round(z_apo_gps, 1)}
    if pad_rows.size:
        z_pad_gps, p_pad = float(np.median(galt[pad_rows])), float(np.median(p[pad_rows]))
        dz = z_apo_gps - z_pad_gps
        tm = c.G0_MPS2 * dz / (c.R_AIR_JPKGK * math.log(p_pad / p[j]))
        z_mid = ground + 0.5 * dz
        res.update({"apogee_gps_height_above_pad_m": c.finite_round(dz, 1),
                    "pad_gps_altitude_m": c.finite_round(z_pad_gps, 1),
                    "layer_mean_temperature_k": c.finite_round(tm, 1),
                    "us76_temperature_offset_estimate_k":
                        c.finite_round(tm - float(c.us76_temperature_k(z_mid)), 1)})
    return res
