"""ERA5 reanalysis on pressure levels (netCDF3, as written by the CDS ``grib_to_netcdf``).

Variables ``z`` (geopotential, m2/s2), ``t`` (K), ``u`` / ``v`` (m/s) on (time, level, latitude,
longitude), packed as int16 with ``scale_factor`` / ``add_offset`` / ``_FillValue``; ``level`` in
hPa, ``time`` in hours since 1900-01-01. The profile at one place and time is interpolated
bilinearly in latitude/longitude and linearly in time between the two bracketing hours.

Altitude is z / g0 with g0 = 9.80665 m/s2: the **geopotential height**, which differs from the
geometric altitude by about +0.3 % at 10 km (h = R z_g / (R - z_g)) - small against the table's
spacing, and the convention of the upper-air community.
"""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from . import common as c

EXPECTED = "an ERA5 pressure-level netCDF3 file (variables z, t, u, v on time, level, latitude, longitude)"
MAX_BRACKET_H = 1.0 + 1e-6  # ERA5 is hourly: refuse to interpolate across a hole in the file
EPOCH = datetime(1900, 1, 1, tzinfo=UTC)


def _time_hours(time: str) -> tuple[float, datetime]:
    try:
        dt = datetime.fromisoformat(time.strip().replace("Z", "+00:00"))
    except (ValueError, AttributeError):
        raise InputError(f"--time {time!r}: not an ISO 8601 date-time (e.g. 2023-10-12T13:00:00Z)") from None
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=UTC)  # ERA5 times are UTC
    dt = dt.astimezone(UTC)
    return (dt - EPOCH).total_seconds() / 3600.0, dt


def _read(path: Path) -> dict:
    """Open the file and return the unpacked coordinate and data arrays."""
    from scipy.io import netcdf_file

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found (expected {EXPECTED})")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: file is empty (expected {EXPECTED})")
    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic[:3] != b"CDF":
        what = "netCDF4/HDF5" if magic == b"\x89HDF" else "not netCDF"
        raise InputError(f"{path}: {what}: expected {EXPECTED} (convert netCDF4 with `nccopy -k classic`)")
    try:
        f = netcdf_file(path, "r", mmap=False)
    except Exception as exc:  # noqa: BLE001  truncated or corrupt header
        raise InputError(f"{path}: unreadable netCDF3 ({exc.__class__.__name__}: {str(exc)[:120]}): "
                         f"expected {EXPECTED}") from None
    try:
        missing = [k for k in ("z", "t", "u", "v", "level", "latitude", "longitude", "time") if k not in f.variables]
        if missing:
            raise InputError(f"{path}: no variable(s) {', '.join(missing)}: expected {EXPECTED}")
        out = {k: np.array(f.variables[k][:], dtype=float) for k in ("level", "latitude", "longitude", "time")}
        units = f.variables["time"].units.decode() if hasattr(f.variables["time"], "units") else ""
        if not units.startswith("hours since 1900-01-01"):
            raise InputError(f"{path}: time units {units!r}: expected 'hours since 1900-01-01'")
        for k in ("z", "t", "u", "v"):
            var = f.variables[k]
            if var.dimensions != ("time", "level", "latitude", "longitude"):
                raise InputError(f"{path}: {k} has dimensions {var.dimensions}: "
                                 "expected (time, level, latitude, longitude)")
            raw = np.array(var[:])
            scale, offset = float(getattr(var, "scale_factor", 1.0)), float(getattr(var, "add_offset", 0.0))
            val = raw.astype(float) * scale + offset
            for att in ("_FillValue", "missing_value"):
                if hasattr(var, att):
                    val[raw == getattr(var, att)] = np.nan
            out[k] = val
    except ValueError as exc:  # data section shorter than the header says: truncated file
        raise InputError(f"{path}: truncated or corrupt data ({str(exc)[:120]}): expected {EXPECTED}") from None
    finally:
        f.close()
    return out


def _weights(axis: np.ndarray, x: float, name: str, flag: str) -> tuple[int, int, float]:
    """Bracketing indices and the weight of the second, on an ascending or descending axis."""
    lo, hi = float(np.min(axis)), float(np.max(axis))
    if not lo - 1e-9 <= x <= hi + 1e-9:
        raise InputError(f"{flag} {x:g}: outside the file's {name} range {lo:g} .. {hi:g}")
    order = np.argsort(axis)
    a = axis[order]
    j = int(np.clip(np.searchsorted(a, x, side="right") - 1, 0, a.size - 2)) if a.size > 1 else 0
    if a.size == 1:
        return int(order[0]), int(order[0]), 0.0
    w = (x - a[j]) / (a[j + 1] - a[j])
    return int(order[j]), int(order[j + 1]), float(np.clip(w, 0.0, 1.0))


def profile(path: Path, latitude_deg: float, longitude_deg: float, time: str) -> tuple[pd.DataFrame, dict]:
    """The interpolated profile: level (hPa), altitude_m, temperature_k, east_mps, north_mps."""
    d = _read(path)
    th, when = _time_hours(time)
    lon = longitude_deg if d["longitude"].min() < 0 or longitude_deg >= 0 else longitude_deg % 360.0
    i0, i1, wy = _weights(d["latitude"], latitude_deg, "latitude", "--latitude")
    j0, j1, wx = _weights(d["longitude"], lon, "longitude", "--longitude")
    tt = d["time"]
    if not tt.min() <= th <= tt.max():
        raise InputError(f"--time {when.isoformat()}: outside the file's times "
                         f"{(EPOCH + pd.Timedelta(hours=tt.min())).isoformat()} .. "
                         f"{(EPOCH + pd.Timedelta(hours=tt.max())).isoformat()}")
    k0, k1, wt = _weights(tt, th, "time", "--time")
    if abs(tt[k1] - tt[k0]) > MAX_BRACKET_H:
        raise InputError(f"--time {when.isoformat()}: the file has no data within the hour around it "
                         f"(nearest hours {(EPOCH + pd.Timedelta(hours=tt[k0])).isoformat()} and "
                         f"{(EPOCH + pd.Timedelta(hours=tt[k1])).isoformat()})")

    def at(var: np.ndarray) -> np.ndarray:
        def plane(k):
            g = var[k]
            return ((1 - wy) * ((1 - wx) * g[:, i0, j0] + wx * g[:, i0, j1])
                    + wy * ((1 - wx) * g[:, i1, j0] + wx * g[:, i1, j1]))
        return (1 - wt) * plane(k0) + wt * plane(k1)

    prof = pd.DataFrame({"level_hpa": d["level"], "altitude_m": at(d["z"]) / c.G0_MPS2,
                         "temperature_k": at(d["t"]), "east_mps": at(d["u"]), "north_mps": at(d["v"])})
    info = {"time_utc": when.isoformat(), "bracket_utc": [(EPOCH + pd.Timedelta(hours=tt[k])).isoformat()
                                                          for k in (k0, k1)],
            "time_weight": round(wt, 4), "grid_latitudes": [float(d["latitude"][i]) for i in (i0, i1)],
            "grid_longitudes": [float(d["longitude"][j]) for j in (j0, j1)]}
    return prof, info


def run(file: Path, out: Path, *, latitude_deg: float | None, longitude_deg: float | None,
        time: str | None, overwrite: bool = False) -> dict:
    """Import one ERA5 profile: atmosphere.csv and wind.csv (no measured.parquet, no scenario)."""
    file = Path(file)
    missing = [flag for flag, v in (("--latitude", latitude_deg), ("--longitude", longitude_deg),
                                    ("--time", time)) if v is None]
    if missing:
        raise InputError(f"era5 import needs {', '.join(missing)} (the place and UTC time of the profile)")
    prof, info = profile(file, float(latitude_deg), float(longitude_deg), str(time))
    good = prof.dropna()
    atmosphere = c.profile_table(good["altitude_m"], {"pressure_pa": good["level_hpa"] * 100.0,
                                                      "temperature_k": good["temperature_k"]})
    wind = c.profile_table(good["altitude_m"], {"east_mps": good["east_mps"], "north_mps": good["north_mps"]})
    if len(atmosphere) < 2:
        raise InputError(f"{file}: fewer than 2 levels with data at that place and time")
    files = c.write_outputs(out, overwrite, atmosphere=atmosphere, wind=wind)
    return {
        "kind": "era5", "file": str(file), "latitude_deg": float(latitude_deg),
        "longitude_deg": float(longitude_deg), **info,
        "rows_read": int(len(prof)), "rows_kept": int(len(good)),
        "dropped": {"missing_values": int(len(prof) - len(good))},
        "atmosphere_levels": len(atmosphere), "wind_levels": len(wind),
        "altitude_range_m": [c.finite_round(atmosphere["altitude_m"].min(), 1),
                             c.finite_round(atmosphere["altitude_m"].max(), 1)],
        "altitude": "geopotential height z / 9.80665 (m)", "files": files,
    }
