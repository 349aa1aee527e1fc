"""Barometric heights of flight computers to geometric altitudes.

An altimeter's height is a *pressure altitude* difference in the standard atmosphere:
h = Z_std(p) - Z_std(p_pad) (checked on the TeleMega log: its ``height`` equals that with p_pad
constant to 0.05 %). The air of the day is not standard, and the hydrostatic equation
dp/dz = -p g / (R T) (US Standard Atmosphere 1976, NOAA-S/T 76-1562, eqs. 2-3) makes the
geometric thickness of a pressure layer proportional to its temperature: dz_day / dz_std =
T_day / T_std (the hypsometric equation). On a day 10-17 K above standard, barometric heights
read 3-6 % low. The conversion here goes through the pressure:

    p = P_std(Z_std(p_pad) + h)       (or the logged pressure itself)
    z = z_pad + Z_day(p) - Z_day(p_pad)

with Z_day tabulated from ``airdrop.core.atmosphere`` (the same model the simulation flies), so a
standard day returns z = z_pad + h to the table's 1 m resolution, interpolated in ln p.
"""

from __future__ import annotations

import numpy as np

from ..core.atmosphere import air_vec, us76_state


class PressureAltitude:
    """Pressure <-> geometric altitude of one model atmosphere (a core atmosphere state array)."""

    def __init__(self, atm: np.ndarray, z_min: float = -1000.0, z_max: float = 25000.0, step: float = 1.0):
        self.z = np.arange(z_min, z_max + step, step)
        self.lnp = np.log(air_vec(atm, self.z)[1])  # decreasing with z

    def altitude(self, p):
        """Geometric altitude (m) of pressure ``p`` (Pa)."""
        return np.interp(-np.log(np.asarray(p, float)), -self.lnp, self.z)

    def pressure(self, z):
        """Pressure (Pa) at geometric altitude ``z`` (m)."""
        return np.exp(np.interp(np.asarray(z, float), self.z, self.lnp))


def geometric_altitude(h_baro_m, ground_msl_m: float, day_atm: np.ndarray | None, *,
                       pressure_pa=None, p_pad_pa: float | None = None,
                       z_max: float = 25000.0) -> tuple[np.ndarray, float, dict]:
    """Geometric altitudes (m MSL) of barometric heights above the pad.

    Parameters
    ----------
    h_baro_m : array_like
        Barometric (standard-atmosphere pressure-altitude) heights above the pad (m).
    ground_msl_m : float
        Pad elevation (m MSL, geometric).
    day_atm : ndarray or None
        The day's atmosphere (core state array); None means the standard atmosphere.
    pressure_pa : array_like, optional
        The logged static pressure of each row (Pa); when given, it is used instead of the
        pressure recovered from h, and p_pad is the median of P_std(Z_std(p) - h).
    p_pad_pa : float, optional
        Pad pressure (Pa) when already known (e.g. from an earlier call on the logged pressure).
    z_max : float
        Top of the tabulation (m).

    Returns
    -------
    z : ndarray
        Geometric altitude (m MSL) of each row (NaN where h, or p, is missing).
    p_pad : float
        Pad pressure (Pa) used.
    info : dict
        ``p_pad_pa`` and ``p_pad_source``.
    """
    h = np.asarray(h_baro_m, float)
    std = PressureAltitude(us76_state(0.0), z_max=z_max)
    day = std if day_atm is None else PressureAltitude(day_atm, z_max=z_max)
    if p_pad_pa is not None and pressure_pa is None:
        p, p_pad, source = None, float(p_pad_pa), "given"
    elif pressure_pa is not None:
        p = np.asarray(pressure_pa, float)
        ok = np.isfinite(p) & np.isfinite(h) & (p > 0)
        p_pad = float(np.median(std.pressure(std.altitude(p[ok]) - h[ok]))) if ok.any() else float("nan")
        source = "logged pressure (median of P_std(Z_std(p) - h))"
    else:
        p = None
        p_pad = float(day.pressure(ground_msl_m))
        source = "the day's atmosphere at the pad elevation"
    if not np.isfinite(p_pad):
        p_pad, p, source = float(day.pressure(ground_msl_m)), None, "the day's atmosphere at the pad elevation"
    from_h = std.pressure(float(std.altitude(p_pad)) + h)
    p = from_h if p is None else np.where(np.isfinite(p) & (p > 0), p, from_h)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = ground_msl_m + day.altitude(p) - float(day.altitude(p_pad))
    z = np.where(np.isfinite(h) & np.isfinite(p), z, np.nan)
    return z, p_pad, {"p_pad_pa": round(p_pad, 1), "p_pad_source": source}
