"""The scenario's data files read into the arrays the kernels take: the atmosphere table (with its
humidity column), the wind table and the payload's aerodynamic table; the US76 state otherwise.
Every column is checked and a bad file is named with what it must hold."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core import layout as L
from ..core.atmosphere import table_state, us76_state, vapour_pressure_pa
from ..errors import InputError
from ..output.io import read_table
from .schema import Scenario


def _resolve(base_dir: Path, name: str) -> Path:
    path = Path(name)
    return path if path.is_absolute() else base_dir / path


def _columns(df, needed: list[str], path: Path) -> None:
    missing = [c for c in needed if c not in df.columns]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}; expected {', '.join(needed)}")
    bad = [c for c in needed if not np.all(np.isfinite(df[c].to_numpy(dtype=float, na_value=np.nan)))]
    if bad:
        raise InputError(f"{path}: column(s) {', '.join(bad)} hold missing or non-numeric values")
    if len(df) < 2:
        raise InputError(f"{path}: needs at least 2 rows")


def atmosphere_state(s: Scenario, base: Path) -> np.ndarray:
    a = s.environment.atmosphere
    if a.model == "us76":
        return us76_state(a.temperature_offset_k)
    path = _resolve(base, a.file)
    df = read_table(path)
    _columns(df, ["altitude_m", "pressure_pa", "temperature_k"], path)
    df = df.sort_values("altitude_m").drop_duplicates("altitude_m")
    if (df["pressure_pa"] <= 0).any() or (df["temperature_k"] <= 0).any():
        raise InputError(f"{path}: pressure_pa and temperature_k must be positive")
    return table_state(df["altitude_m"], df["pressure_pa"], df["temperature_k"], table_vapour_pressure(df, path))


HUMIDITY_COLUMNS = ("vapour_pressure_pa", "relative_humidity_pct", "dewpoint_k")


def table_vapour_pressure(df, path) -> np.ndarray | None:
    """Water-vapour pressure (Pa) of an atmosphere table from its first humidity column (``HUMIDITY_COLUMNS``),
    None when it has none; rows without a value are filled by linear interpolation in altitude."""
    col = next((c for c in HUMIDITY_COLUMNS if c in df.columns), None)
    if col is None:
        return None
    import pandas as pd

    v = pd.to_numeric(df[col], errors="coerce").to_numpy(float)
    good = np.isfinite(v)
    if not good.any():
        return None
    if (v[good] < 0).any() or (col == "relative_humidity_pct" and (v[good] > 110).any()):
        raise InputError(f"{path}: {col} must be non-negative" + (" and at most 110 %" if col != "dewpoint_k" else ""))
    z = df["altitude_m"].to_numpy(float)
    v = np.interp(z, z[good], v[good])
    t = df["temperature_k"].to_numpy(float)
    if col == "vapour_pressure_pa":
        return v
    if col == "relative_humidity_pct":
        return vapour_pressure_pa(t, relative_humidity_pct=v)
    return vapour_pressure_pa(t, dewpoint_k=v)


def wind_table(s: Scenario, base: Path) -> np.ndarray:
    w = s.environment.wind
    if w.model != "table":
        return np.zeros((0, L.N_WT))
    path = _resolve(base, w.file)
    df = read_table(path)
    _columns(df, ["altitude_m", "east_mps", "north_mps"], path)
    df = df.sort_values("altitude_m").drop_duplicates("altitude_m")
    return wind_rows(df[["altitude_m", "east_mps", "north_mps"]].to_numpy(float))


def wind_rows(levels: np.ndarray) -> np.ndarray:
    """The kernel's wind table (``layout.WT_*``) from (altitude m increasing, east m/s, north m/s) rows:
    each row with the slopes of the linear piece above it (0 on the last)."""
    levels = np.asarray(levels, float)
    tab = np.zeros((levels.shape[0], L.N_WT))
    tab[:, [L.WT_ALT, L.WT_EAST, L.WT_NORTH]] = levels
    if levels.shape[0] > 1:
        dz = np.diff(levels[:, 0])
        tab[:-1, L.WT_D_EAST] = np.diff(levels[:, 1]) / dz
        tab[:-1, L.WT_D_NORTH] = np.diff(levels[:, 2]) / dz
    return tab


def aero_tables(s: Scenario, base: Path):
    a = s.vehicle.aero
    if a is None:
        return np.zeros(0), np.zeros(0), np.zeros((3, 0, 0))
    if a.file is not None:
        path = _resolve(base, a.file)
        df = read_table(path)
        _columns(df, ["mach", "alpha_deg", "ca", "cn", "cm"], path)
        mach = np.unique(df["mach"].to_numpy(float))
        alpha = np.unique(df["alpha_deg"].to_numpy(float))
        coef = np.full((3, mach.size, alpha.size), np.nan)
        im = np.searchsorted(mach, df["mach"].to_numpy(float))
        ia = np.searchsorted(alpha, df["alpha_deg"].to_numpy(float))
        for k, col in enumerate(("ca", "cn", "cm")):
            coef[k, im, ia] = df[col].to_numpy(float)
        if np.isnan(coef).any():
            raise InputError(f"{path}: the table must be a full grid of mach x alpha_deg")
        return mach, alpha, coef
    return (np.asarray(a.mach, float), np.asarray(a.alpha_deg, float),
            np.ascontiguousarray(np.array([a.ca, a.cn, a.cm], float)))
