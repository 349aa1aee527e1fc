"""ERA5 reanalysis on pressure levels: netCDF3, netCDF4/HDF5 (as delivered since late 2024), GRIB.

Two netCDF layouts are read:

* netCDF3 from the old CDS ``grib_to_netcdf``: variables ``z`` (geopotential, m2/s2), ``t`` (K),
  ``u`` / ``v`` (m/s) on (``time``, ``level``, ``latitude``, ``longitude``), packed as int16 with
  ``scale_factor`` / ``add_offset`` / ``_FillValue``; ``time`` in hours since 1900-01-01.
* netCDF4/HDF5 from the new CDS (cfgrib-converted): the same variables on (``valid_time``,
  ``pressure_level``, ``latitude``, ``longitude``), float32 with NaN fill, ``valid_time`` in
  seconds since 1970-01-01, plus ``number`` (ensemble member) and ``expver`` (per time). Read with
  h5py (the ``era5`` extra: ``pip install airdrop[era5]``).

Humidity is optional: ``q`` (specific humidity, kg/kg) and ``r`` (relative humidity, %) are read
when the file has them, with the same unpacking, fill and dimension handling. :func:`run` writes
the water-vapour pressure into atmosphere.csv as ``vapour_pressure_pa`` (the scenario compiler's
moist-air density term), from q when present, e = q p / (eps + (1 - eps) q) (WMO-No. 8, Annex 4.B),
else from r with ERA5's own saturation: r is defined over water above 0 C, over ice below -23 C and
a quadratic blend between (IFS Documentation Part IV, eqs. 7.4-7.5, mixed-phase Tetens), so
e = r / 100 e_s,mixed(T) is the model's vapour pressure again - not the over-water e_s the
compiler would apply to a ``relative_humidity_pct`` column (which overstates e below 0 C, 48 % at
-40 C, and refuses the r > 110 % of ice-supersaturated layers). Without q and r the table is
dry; the summary's ``humidity`` says which.

GRIB is read through cfgrib when it is installed; otherwise the error says how to convert.
:func:`load_field` reads a file once; :func:`profile_at` gives the vertical profile at any
place and time of it (bilinear in latitude/longitude, linear in time between the two bracketing
hours, so an hour on the file is its own field).

Altitude is z / g0 with g0 = 9.80665 m/s2: the **geopotential height**, which differs from the
geometric altitude by about +0.3 % at 10 km (h = R z_g / (R - z_g)) - small against the table's
spacing, and the convention of the upper-air community.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pandas as pd

from .._netcdf import h5_attr as _attr
from .._netcdf import h5_dims, h5_unpacked, nc3_unpacked, open_nc3, open_nc4, pick_variable
from ..core.humidity import vapour_pressure_from_era5_rh, vapour_pressure_from_specific_humidity
from ..errors import InputError
from . import common as c

EXPECTED = ("an ERA5 pressure-level file (netCDF3 or netCDF4 with variables z, t, u, v (q, r optional) on "
            "time/valid_time, level/pressure_level, latitude, longitude; or GRIB with cfgrib installed)")
MAX_BRACKET_H = 1.0 + 1e-6  # ERA5 is hourly: refuse to interpolate across a hole in the file
EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
VARS = ("z", "t", "u", "v")
OPTIONAL = ("q", "r")  # specific humidity (kg/kg), relative humidity (%, over the IFS mixed phase)
HUMIDITY_NAMES = {"q": "specific_humidity_kgkg", "r": "era5_relative_humidity_pct"}  # profile columns
PROFILE_COLUMNS = ("altitude_m", "temperature_k", "east_mps", "north_mps")  # a level needs all of them
TIME_NAMES = ("valid_time", "time")
LEVEL_NAMES = ("pressure_level", "level", "isobaricInhPa")
GRIB_HELP = ("install cfgrib (pip install cfgrib) to read GRIB, or convert it to netCDF: "
             "`grib_to_netcdf -o era5.nc era5.grib` (ecCodes) or `cdo -f nc copy era5.grib era5.nc`")


@dataclass
class Era5Field:
    """One ERA5 file in memory: coordinates and the unpacked 4-D fields (time, level, lat, lon).

    ``time_s`` is in seconds since 1970-01-01 UTC; ``level_hpa`` in hPa; z in m2/s2, t in K,
    u / v in m/s, q in kg/kg and r in % (only when the file has them); NaN marks missing values.
    """

    path: Path
    layout: str
    time_s: np.ndarray
    level_hpa: np.ndarray
    latitude: np.ndarray
    longitude: np.ndarray
    data: dict = field(default_factory=dict)
    expver: list | None = None


def _parse_time(time: str) -> datetime:
    try:
        dt = datetime.fromisoformat(time.strip().replace("Z", "+00:00"))
    except (ValueError, AttributeError):
        raise InputError(f"--time {time!r}: not an ISO 8601 date-time (e.g. 2023-10-12T13:00:00Z)") from None
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=UTC)  # ERA5 times are UTC
    return dt.astimezone(UTC)


def _time_to_epoch_s(path: Path, values: np.ndarray, units: str) -> np.ndarray:
    """CF time values ('<unit> since <date>') to seconds since 1970-01-01 UTC."""
    m = re.match(r"\s*(seconds|second|s|minutes|minute|hours|hour|h|days|day)\s+since\s+(\S+)(?:[ T](\S+))?", units)
    if not m:
        raise InputError(f"{path}: time units {units!r}: expected '<seconds|hours|days> since <date>'")
    scale = {"s": 1, "second": 1, "seconds": 1, "minute": 60, "minutes": 60, "h": 3600, "hour": 3600,
             "hours": 3600, "day": 86400, "days": 86400}[m.group(1)]
    try:
        origin = datetime.fromisoformat(m.group(2) + ("T" + m.group(3).rstrip("Z") if m.group(3) else ""))
    except ValueError:
        raise InputError(f"{path}: time units {units!r}: unreadable reference date") from None
    origin = origin.replace(tzinfo=UTC) if origin.tzinfo is None else origin.astimezone(UTC)
    return np.asarray(values, float) * scale + (origin - EPOCH).total_seconds()


def _to_read(available) -> tuple[str, ...]:
    """The required variables and the optional ones the file has."""
    return VARS + tuple(o for o in OPTIONAL if o in available)


def _check_dims(path: Path, name: str, dims: tuple, tname: str, lname: str) -> tuple[int, ...]:
    """Axes order (time, level, lat, lon) of a variable; size-1 extra axes (number) are squeezed."""
    want = (tname, lname, "latitude", "longitude")
    core = tuple(d for d in dims if d in want)
    if sorted(core) != sorted(want):
        raise InputError(f"{path}: {name} has dimensions {dims}: expected ({', '.join(want)})")
    return tuple(dims.index(d) for d in want)


def _nc3_values(path: Path, var, name: str, tname: str, lname: str) -> np.ndarray:
    """One netCDF3 variable unpacked (scale_factor, add_offset; fill -> NaN) as (time, level, lat, lon)."""
    order = _check_dims(path, name, tuple(var.dimensions), tname, lname)
    return np.transpose(nc3_unpacked(var), order)


def _read_nc3(path: Path) -> Era5Field:
    f = open_nc3(path, EXPECTED)
    try:
        names = set(f.variables)
        tname = pick_variable(path, TIME_NAMES, names, "time", EXPECTED)
        lname = pick_variable(path, LEVEL_NAMES, names, "pressure-level", EXPECTED)
        missing = [k for k in VARS + ("latitude", "longitude") if k not in names]
        if missing:
            raise InputError(f"{path}: no variable(s) {', '.join(missing)}: expected {EXPECTED}")
        tv = f.variables[tname]
        units = tv.units.decode() if hasattr(tv, "units") else ""
        fld = Era5Field(path, "netCDF3", _time_to_epoch_s(path, np.array(tv[:], float), units),
                        np.array(f.variables[lname][:], float), np.array(f.variables["latitude"][:], float),
                        np.array(f.variables["longitude"][:], float))
        for k in _to_read(names):
            fld.data[k] = _nc3_values(path, f.variables[k], k, tname, lname)
    except ValueError as exc:  # data section shorter than the header says: truncated file
        raise InputError(f"{path}: truncated or corrupt data ({str(exc)[:120]}): expected {EXPECTED}") from None
    finally:
        f.close()
    return fld


def _nc4_values(path: Path, f, name: str, tname: str, lname: str) -> np.ndarray:
    """One netCDF4/HDF5 variable unpacked (scale_factor, add_offset; _FillValue, missing_value -> NaN) as
    (time, level, lat, lon); a size-1 extra axis (``number``) is dropped, a longer one refused."""
    var = f[name]
    dims = h5_dims(f, var)
    if not dims:  # no dimension scales: assume the CDS order
        dims = (tname, lname, "latitude", "longitude") if var.ndim == 4 else ()
    order = _check_dims(path, name, dims, tname, lname)
    val = h5_unpacked(var)
    extra = [i for i in range(val.ndim) if i not in order]
    if any(val.shape[i] != 1 for i in extra):
        raise InputError(f"{path}: {name} has more than one {', '.join(dims[i] for i in extra)} "
                         "(an ensemble?): give one member")
    return np.transpose(val, list(order) + extra).reshape([val.shape[i] for i in order])


def _read_nc4(path: Path) -> Era5Field:
    f = open_nc4(path, EXPECTED)
    try:
        names = set(f.keys())
        tname = pick_variable(path, TIME_NAMES, names, "time", EXPECTED)
        lname = pick_variable(path, LEVEL_NAMES, names, "pressure-level", EXPECTED)
        missing = [k for k in VARS + ("latitude", "longitude") if k not in names]
        if missing:
            raise InputError(f"{path}: no variable(s) {', '.join(missing)}: expected {EXPECTED}")
        tv = f[tname]
        fld = Era5Field(path, "netCDF4", _time_to_epoch_s(path, tv[()], str(_attr(tv, "units", ""))),
                        np.asarray(f[lname][()], float), np.asarray(f["latitude"][()], float),
                        np.asarray(f["longitude"][()], float))
        for k in _to_read(names):
            fld.data[k] = _nc4_values(path, f, k, tname, lname)
        if "expver" in names:
            ev = f["expver"][()]
            fld.expver = sorted({(x.decode() if isinstance(x, bytes) else str(x)) for x in np.atleast_1d(ev)})
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path}: truncated or corrupt netCDF4 ({exc.__class__.__name__}: {str(exc)[:120]}): "
                         f"expected {EXPECTED}") from None
    finally:
        f.close()
    return fld


def _read_grib(path: Path) -> Era5Field:
    try:
        import cfgrib  # noqa: F401
        import xarray as xr
    except ImportError:
        raise InputError(f"{path}: GRIB: {GRIB_HELP}") from None
    try:
        ds = xr.open_dataset(path, engine="cfgrib")
    except Exception as exc:  # noqa: BLE001  cfgrib raises many types
        raise InputError(f"{path}: unreadable GRIB ({exc.__class__.__name__}: {str(exc)[:120]})") from None
    tname = pick_variable(path, TIME_NAMES, set(ds.variables), "time", EXPECTED)
    lname = pick_variable(path, LEVEL_NAMES, set(ds.variables), "pressure-level", EXPECTED)
    ts = (np.atleast_1d(ds[tname].values).astype("datetime64[ns]").astype(np.int64) / 1e9).astype(float)
    fld = Era5Field(path, "GRIB", ts, np.atleast_1d(ds[lname].values).astype(float),
                    ds["latitude"].values.astype(float), ds["longitude"].values.astype(float))
    missing = [k for k in VARS if k not in ds]
    if missing:
        raise InputError(f"{path}: no variable(s) {', '.join(missing)}: expected {EXPECTED}")
    for k in _to_read(ds):
        fld.data[k] = _grib_values(ds[k], tname, lname)
    return fld


def _grib_values(da, tname: str, lname: str) -> np.ndarray:
    """One cfgrib variable (already unpacked, NaN for missing) as (time, level, lat, lon)."""
    for d in (tname, lname):
        if d not in da.dims:
            da = da.expand_dims(d)
    return da.transpose(tname, lname, "latitude", "longitude").values.astype(float)


def load_field(path: Path) -> Era5Field:
    """Read an ERA5 pressure-level file (netCDF3, netCDF4/HDF5 or GRIB) into an :class:`Era5Field`.

    Raises
    ------
    InputError
        Missing / empty / unknown file, missing variables or coordinates, bad dimensions.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found (expected {EXPECTED})")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: file is empty (expected {EXPECTED})")
    with open(path, "rb") as fh:
        magic = fh.read(4)
    if magic[:3] == b"CDF":
        return _read_nc3(path)
    if magic == b"\x89HDF":
        return _read_nc4(path)
    if magic == b"GRIB":
        return _read_grib(path)
    raise InputError(f"{path}: not netCDF nor GRIB: expected {EXPECTED}")


def _utc(ts: float) -> str:
    return (EPOCH + timedelta(seconds=float(ts))).isoformat()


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


def profile_at(fld: Era5Field, latitude_deg: float, longitude_deg: float, time: str | datetime,
               time_method: str = "linear") -> tuple[pd.DataFrame, dict]:
    """The vertical profile of an ERA5 field at one place and time.

    Parameters
    ----------
    fld : Era5Field
        From :func:`load_field`.
    latitude_deg, longitude_deg : float
        The place (deg; longitudes -180..180 or 0..360, whichever the file uses).
    time : str or datetime
        ISO 8601 (UTC unless an offset is given) or an aware datetime.
    time_method : {"linear", "nearest"}
        Interpolate linearly between the two bracketing hours (default), or take the hour
        nearest to ``time``.

    Returns
    -------
    profile : DataFrame
        One row per pressure level: ``level_hpa``, ``altitude_m`` (geopotential height z/g0, m),
        ``temperature_k``, ``east_mps``, ``north_mps`` (NaN where the file has no value), and where
        the file has them ``specific_humidity_kgkg`` (q) and ``era5_relative_humidity_pct`` (r, %,
        over the IFS mixed phase, not over water).
    info : dict
        The bracketing times, the time weight and the four grid points used.

    Raises
    ------
    InputError
        Place outside the grid, time outside the file or in a hole of more than an hour.
    """
    when = _parse_time(time) if isinstance(time, str) else time.astimezone(UTC)
    ts = (when - EPOCH).total_seconds()
    lon = longitude_deg if fld.longitude.min() < 0 or longitude_deg >= 0 else longitude_deg % 360.0
    i0, i1, wy = _weights(fld.latitude, latitude_deg, "latitude", "--latitude")
    j0, j1, wx = _weights(fld.longitude, lon, "longitude", "--longitude")
    tt = fld.time_s
    if not tt.min() <= ts <= tt.max():
        raise InputError(f"--time {when.isoformat()}: outside the file's times {_utc(tt.min())} .. {_utc(tt.max())}")
    if time_method not in ("linear", "nearest"):
        raise InputError(f"time_method {time_method!r}: expected 'linear' or 'nearest'")
    k0, k1, wt = _weights(tt, ts, "time", "--time")
    if time_method == "nearest":
        wt = float(wt >= 0.5)
    if abs(tt[k1] - tt[k0]) > MAX_BRACKET_H * 3600.0:
        raise InputError(f"--time {when.isoformat()}: the file has no data within the hour around it "
                         f"(nearest hours {_utc(tt[k0])} and {_utc(tt[k1])})")

    def at(var: np.ndarray) -> np.ndarray:
        def plane(k):
            g = var[k]
            return ((1 - wy) * ((1 - wx) * g[:, i0, j0] + wx * g[:, i0, j1])
                    + wy * ((1 - wx) * g[:, i1, j0] + wx * g[:, i1, j1]))
        return (1 - wt) * plane(k0) + wt * plane(k1)

    d = fld.data
    prof = pd.DataFrame({"level_hpa": fld.level_hpa, "altitude_m": at(d["z"]) / c.G0_MPS2,
                         "temperature_k": at(d["t"]), "east_mps": at(d["u"]), "north_mps": at(d["v"]),
                         **{HUMIDITY_NAMES[k]: at(d[k]) for k in OPTIONAL if k in d}})
    info = {"time_utc": when.isoformat(), "bracket_utc": [_utc(tt[k]) for k in (k0, k1)],
            "time_weight": round(wt, 4), "grid_latitudes": [float(fld.latitude[i]) for i in (i0, i1)],
            "grid_longitudes": [float(fld.longitude[j]) for j in (j0, j1)], "layout": fld.layout}
    if fld.expver:
        info["expver"] = fld.expver
    return prof, info


def profile(path: Path, latitude_deg: float, longitude_deg: float, time: str) -> tuple[pd.DataFrame, dict]:
    """:func:`profile_at` of one file (read once for this call)."""
    return profile_at(load_field(path), latitude_deg, longitude_deg, time)


def humidity(prof: pd.DataFrame) -> tuple[np.ndarray | None, str]:
    """Water-vapour pressure (Pa) of each level of a profile, and where it came from.

    q is preferred (e = q p / (eps + (1 - eps) q), exact; :mod:`airdrop.core.humidity`); with only r,
    e = r / 100 e_s(T) with ERA5's own mixed-phase saturation (water above 0 C, ice below -23 C, a
    quadratic blend between: IFS Part IV eqs. 7.4-7.5), so r above 100 % over ice is kept as it is.
    NaN stays NaN; small negative values (numerical noise of the reanalysis) are returned as they are
    (:func:`run` sets them to 0 and counts them). ``(None, reason)`` without q or r: dry air, nothing
    invented.
    """
    p_pa = prof["level_hpa"].to_numpy(float) * 100.0
    if "specific_humidity_kgkg" in prof:
        e = vapour_pressure_from_specific_humidity(prof["specific_humidity_kgkg"].to_numpy(float), p_pa)
        source = "q (specific humidity): e = q p / (eps + (1 - eps) q)"
    elif "era5_relative_humidity_pct" in prof:
        e = vapour_pressure_from_era5_rh(prof["era5_relative_humidity_pct"].to_numpy(float),
                                         prof["temperature_k"].to_numpy(float))
        source = "r (relative humidity over the ERA5 mixed phase): e = r/100 e_s,mixed(T)"
    else:
        return None, "none: the file has no q or r (dry air)"
    return e, source


def run(file: Path, out: Path, *, latitude_deg: float | None, longitude_deg: float | None,
        time: str | None, overwrite: bool = False) -> dict:
    """Import one ERA5 profile: atmosphere.csv and wind.csv (no measured.parquet, no scenario).

    atmosphere.csv carries ``vapour_pressure_pa`` (the column the scenario compiler turns into the
    moist-air density) when the file has q or r (:func:`humidity`); the summary's ``humidity`` says
    from which.
    """
    file = Path(file)
    missing = [flag for flag, v in (("--latitude", latitude_deg), ("--longitude", longitude_deg),
                                    ("--time", time)) if v is None]
    if missing:
        raise InputError(f"era5 import needs {', '.join(missing)} (the place and UTC time of the profile)")
    prof, info = profile(file, float(latitude_deg), float(longitude_deg), str(time))
    good = prof.dropna(subset=list(PROFILE_COLUMNS))
    atmosphere = c.profile_table(good["altitude_m"], {"pressure_pa": good["level_hpa"] * 100.0,
                                                      "temperature_k": good["temperature_k"]})
    wind = c.profile_table(good["altitude_m"], {"east_mps": good["east_mps"], "north_mps": good["north_mps"]})
    if len(atmosphere) < 2:
        raise InputError(f"{file}: fewer than 2 levels with data at that place and time")
    e_pa, source = humidity(good)
    hum = {"humidity": source}
    if e_pa is not None:
        neg = int((e_pa < 0.0).sum())
        atmosphere = c.add_humidity(atmosphere, good["altitude_m"], np.where(e_pa < 0.0, 0.0, e_pa),
                                    "vapour_pressure_pa")
        n = int(atmosphere["vapour_pressure_pa"].notna().sum()) if "vapour_pressure_pa" in atmosphere else 0
        hum = {"humidity": f"vapour_pressure_pa from {source}" if n else
               f"none: fewer than 2 levels with a value of {source[0]} (dry air)", "humidity_levels": n}
        if n and neg:
            hum["humidity_negative_set_to_zero"] = neg
    files = c.write_outputs(out, overwrite, atmosphere=atmosphere, wind=wind)
    return {
        "kind": "era5", "file": str(file), "latitude_deg": float(latitude_deg),
        "longitude_deg": float(longitude_deg), **info,
        "rows_read": int(len(prof)), "rows_kept": int(len(good)),
        "dropped": {"missing_values": int(len(prof) - len(good))},
        "atmosphere_levels": len(atmosphere), "wind_levels": len(wind), **hum,
        "altitude_range_m": [c.finite_round(atmosphere["altitude_m"].min(), 1),
                             c.finite_round(atmosphere["altitude_m"].max(), 1)],
        "altitude": "geopotential height z / 9.80665 (m)", "files": files,
    }
