"""Geodesy: WGS-84 geodetic <-> local tangent plane (north, east) around a reference point.

Source: NIMA TR8350.2 (WGS-84 parameters); ECEF <-> ENU rotation as in Hofmann-Wellenhof et al.,
GNSS (2008), sec. 10.2. Heights are ellipsoidal; for the small areas of an airdrop the difference
to MSL heights does not change north/east by more than millimetres.
"""

from __future__ import annotations

import numpy as np

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def geodetic_to_ecef(lat_deg, lon_deg, h_m):
    """WGS-84 geodetic coordinates to Earth-centred Earth-fixed (m).

    Parameters
    ----------
    lat_deg, lon_deg : array_like
        Geodetic latitude and longitude (deg).
    h_m : array_like
        Height above the ellipsoid (m); MSL altitude is used in its place here.

    Returns
    -------
    x, y, z : ndarray
        ECEF coordinates (m).
    """
    lat = np.radians(np.asarray(lat_deg, float))
    lon = np.radians(np.asarray(lon_deg, float))
    h = np.asarray(h_m, float)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)  # prime-vertical radius
    x = (n + h) * np.cos(lat) * np.cos(lon)
    y = (n + h) * np.cos(lat) * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + h) * np.sin(lat)
    return x, y, z


def local_tangent_plane(lat_deg, lon_deg, h_m, lat0_deg: float, lon0_deg: float, h0_m: float):
    """North, east and up (m) of points on the tangent plane at a reference point (WGS-84).

    Parameters
    ----------
    lat_deg, lon_deg, h_m : array_like
        Points: latitude, longitude (deg) and altitude (m).
    lat0_deg, lon0_deg, h0_m : float
        Reference point (the release point): latitude, longitude (deg), altitude (m).

    Returns
    -------
    north_m, east_m, up_m : ndarray
        Coordinates along the local north, east and up (normal to the ellipsoid) axes.
    """
    x, y, z = geodetic_to_ecef(lat_deg, lon_deg, h_m)
    x0, y0, z0 = geodetic_to_ecef(lat0_deg, lon0_deg, h0_m)
    dx, dy, dz = x - x0, y - y0, z - z0
    la, lo = np.radians(lat0_deg), np.radians(lon0_deg)
    east = -np.sin(lo) * dx + np.cos(lo) * dy
    north = -np.sin(la) * np.cos(lo) * dx - np.sin(la) * np.sin(lo) * dy + np.cos(la) * dz
    up = np.cos(la) * np.cos(lo) * dx + np.cos(la) * np.sin(lo) * dy + np.sin(la) * dz
    return north, east, up


def ltp_to_geodetic(north_m, east_m, lat0_deg, lon0_deg, h_m=0.0):
    """Latitude and longitude (deg) of a point north/east (m) of the reference, by Newton iteration."""
    lat, lon = float(lat0_deg), float(lon0_deg)
    for _ in range(6):
        n, e, _ = local_tangent_plane(lat, lon, h_m, lat0_deg, lon0_deg, h_m)
        rn = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * np.sin(np.radians(lat)) ** 2) ** 1.5
        re = WGS84_A / np.sqrt(1 - WGS84_E2 * np.sin(np.radians(lat)) ** 2) * np.cos(np.radians(lat))
        lat += np.degrees((north_m - n) / rn)
        lon += np.degrees((east_m - e) / re)
    return float(lat), float(lon)
