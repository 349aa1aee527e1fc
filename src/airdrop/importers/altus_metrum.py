"""Altus Metrum TeleMega / TeleMetrum CSV logs (AltosUI "export data" CSV).

Columns used: ``time`` (s from launch), ``state_name`` (boost/fast/coast/drogue/main/landed),
``pressure`` (Pa), ``altitude`` (m MSL from pressure through the standard atmosphere),
``height`` (m above the pad, barometric), ``speed`` (Kalman vertical speed, m/s), ``latitude``,
``longitude``, a *second* ``altitude`` column (GPS, m MSL), ``nsat``. ``temperature`` is the
board's, not the air's, and is not used.

``acceleration`` is the axial accelerometer less its reading on the pad (m/s2; 0 at rest):
``accel_axial_mps2`` = acceleration + g0 is the specific force along the body axis, as an
accelerometer reads it (+1 g standing on the pad). ``accel_x/y/z`` (m/s2), when the log holds
them (not all zero), give the magnitude ``accel_mps2``. The accelerometer and the barometer are
read in the same sensor record, so their samples share the record's ``time``: no alignment is
needed beyond the shift to apogee.

The log interleaves sensor and GPS records: a GPS row repeats the last sensor values at a later
time stamp. Such repeated records (identical sensor values) are dropped and counted.

The log holds no vehicle: mass and parachutes come from ``--vehicle FILE`` / ``--set`` or are
written as placeholders; the pad elevation is the GPS's on the pad unless the description gives it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.atmosphere import us76_state
from ..errors import InputError
from . import common as c
from .rocket import descent, frozen_gnss, gps_fixes
from .vehicle import VehicleSpec

EXPECTED = ("an Altus Metrum CSV (header '#version,serial,flight,...' with columns time, state_name, "
            "pressure, altitude, height, latitude, longitude and a second altitude for GPS)")
MIN_SATELLITES = 4
SENSOR_COLS = ("pressure", "height", "speed", "acceleration")
IMU_COLS = ("accel_x", "accel_y", "accel_z")
GYRO_COLS = {"gyro_roll": "gyro_roll_dps", "gyro_pitch": "gyro_pitch_dps", "gyro_yaw": "gyro_yaw_dps"}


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


def run(file: Path, out: Path, *, overwrite: bool = False, spec: VehicleSpec | None = None, day_atm=None,
        atmosphere: dict | None = None, atmosphere_table=None) -> dict:
    """Import an Altus Metrum flight: measured.parquet (apogee to touchdown) and scenario.yaml.

    ``altitude_m`` is geometric: the logged pressure through the day's atmosphere (``day_atm``,
    else US76 shifted by the temperature the GPS/pressure pair implies, else US76), anchored at
    the pad; ``altitude_baro_m`` = pad + barometric ``height``; ``gps_altitude_m`` beside them.
    Time zero is the first row in the ``drogue`` state (the computer's apogee detection).
    """
    spec = spec or VehicleSpec()
    file = Path(file)
    df, n = _read(file)
    dropped = {"garbage": int(n - len(df))}  # blank lines, rows with too many fields
    t = c.numeric(df["time"])
    sensors = {k: c.numeric(df[k]) if k in df else np.full(len(df), np.nan)
               for k in SENSOR_COLS + IMU_COLS + tuple(GYRO_COLS)}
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
    if pre.any():
        pad = (float(lat[np.flatnonzero(pre)[-1]]), float(lon[np.flatnonzero(pre)[-1]]))
        pad_source = "last GPS fix before launch"
    elif ok.any():
        pad = (float(lat[np.flatnonzero(ok)[0]]), float(lon[np.flatnonzero(ok)[0]]))
        pad_source = "first GPS fix (none before launch)"
    else:
        raise InputError(f"{file}: no GPS fix with >= {MIN_SATELLITES} satellites: expected {EXPECTED}")
    post = np.flatnonzero(ok & (t > 0))
    order = np.argsort(t[keep])
    frozen = np.zeros(t.size, bool)
    frozen[post] = frozen_gnss(t[post], lat[post], lon[post], t[keep][order], h[keep][order])
    use = ok & (t > 0) & ~frozen
    fixes = gps_fixes(t[use], lat[use], lon[use], galt[use])
    gps_alt_rows = np.interp(t, fixes["t"], fixes["alt"]) if len(fixes) else np.full(len(t), np.nan)
    placeholders = []
    pad_gps = np.flatnonzero((t <= 0) & ok & np.isfinite(galt))
    if spec.ground_altitude_m is not None:
        ground, ground_source = float(spec.ground_altitude_m), "vehicle description"
    elif pad_gps.size:
        ground, ground_source = round(float(np.median(galt[pad_gps])), 1), "median GPS altitude on the pad"
    else:
        ground, ground_source = 0.0, "PLACEHOLDER (no GPS altitude on the pad)"
        placeholders.append("environment.ground_altitude_m")
    check = _gps_check(t, h, galt, fixes, t_apogee, ground, sensors["pressure"])
    if day_atm is None and check.get("us76_temperature_offset_estimate_k") is not None:
        off = float(check["us76_temperature_offset_estimate_k"])
        day_atm, atmosphere = us76_state(off), {"model": "us76", "temperature_offset_k": off}
        atm_source = f"US76 {off:+.1f} K (the layer temperature the GPS height and the pressure imply)"
    else:
        atm_source = "given atmosphere table" if day_atm is not None else "US76 (no GPS check possible)"
    stage = np.where(state == "main", "main", "drogue")
    extra = {"pressure_pa": sensors["pressure"], "v_up_log_mps": sensors["speed"],
             "gps_altitude_m": np.where((t >= fixes["t"].min()) & (t <= fixes["t"].max()), gps_alt_rows, np.nan)
             if len(fixes) else gps_alt_rows}
    accel_info = "none (no acceleration column)"
    if np.isfinite(sensors["acceleration"]).any():
        extra["accel_axial_mps2"] = sensors["acceleration"] + c.G0_MPS2
        imu = np.column_stack([sensors[k] for k in IMU_COLS])
        if np.nanmax(np.abs(imu), initial=0.0) > 0.5:  # all-zero columns: the IMU was not logged
            extra["accel_mps2"] = np.sqrt(np.sum(imu ** 2, axis=1))
            extra.update({name: sensors[k] for k, name in GYRO_COLS.items() if np.isfinite(sensors[k]).any()})
            accel_info = ("accel_axial_mps2 = acceleration + g0; accel_mps2 = |accel_x, accel_y, accel_z|; "
                          "gyro_*_dps as logged")
        else:
            accel_info = ("accel_axial_mps2 = acceleration + g0; accel_x/y/z are all zero in this log (the IMU "
                          "was not recorded), so no accel_mps2 (magnitude) and no gyro channels")
    header = [f"Imported by `airdrop import altus-metrum` from {file.name}.",
              f"Time zero is apogee ({apogee_source}), where the drogue opens."]
    assumptions = [f"pad elevation {ground:g} m MSL ({ground_source})",
                   f"pad position: {pad_source}", f"day's atmosphere for geometric heights: {atm_source}"]
    summary = descent(file, "altus-metrum", t=t[keep], agl=h[keep], t_apogee=t_apogee,
                      ground_msl_m=ground, pad=pad, fixes=fixes, spec=spec, rows_read=n,
                      dropped=dropped, reordered=reordered, placeholders=placeholders, day_atm=day_atm,
                      atmosphere=atmosphere, atmosphere_table=atmosphere_table, pressure=sensors["pressure"][keep], stage=stage[keep],
                      extra={k: v[keep] for k, v in extra.items()}, slope_window_s=0.5,
                      header=header, assumptions=assumptions, out=out, overwrite=overwrite)
    summary.update(check)
    summary["pad"] = {"latitude_deg": pad[0], "longitude_deg": pad[1]}
    summary["gps_rows_frozen"] = int(frozen.sum())
    pad_rows = np.flatnonzero((t < 0) & np.isfinite(sensors["acceleration"]))
    summary["accelerometer"] = {
        "columns": accel_info, "time_alignment": "same sensor record as the barometer (shared time stamp)",
        "axial_on_pad_mps2": c.finite_round(np.median(sensors["acceleration"][pad_rows]) + c.G0_MPS2, 3)
        if pad_rows.size else None}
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
