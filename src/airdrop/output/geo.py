"""Geodesy: WGS-84 geodetic <-> local tangent plane (north, east, up) around a reference point.

The conversions are pymap3d's (vectorised over numpy arrays; WGS-84 parameters of NIMA TR8350.2,
ECEF <-> ENU rotation as in Hofmann-Wellenhof et al., GNSS (2008), sec. 10.2).

The flight model works in a flat north/east/up frame whose origin is the ground below the release
point and whose vertical coordinate ``altitude_m`` is the height above mean sea level. Positions are
placed on the Earth (:class:`GeoReference`) by taking ``(north_m, east_m)`` on the tangent plane at
that ground point: over the few kilometres of an airdrop the tangent plane and the ellipsoid surface
differ horizontally by ``d^3 / (3 R^2)``, 8 mm at 10 km. Heights above the WGS-84 ellipsoid are
``altitude_m + N``, with ``N`` the geoid height at the release point (``release.geoid_height_m``,
e.g. from EGM2008; it varies by less than a metre over an airdrop). Without it, ``N = 0`` is taken
and the summary says so: ellipsoidal heights are then MSL heights, off by up to about 100 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def _out(x):
    """A float for a scalar result, else the array."""
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def geodetic_to_ecef(lat_deg, lon_deg, h_m):
    """WGS-84 geodetic coordinates to Earth-centred Earth-fixed (m).

    Parameters
    ----------
    lat_deg, lon_deg : array_like
        Geodetic latitude and longitude (deg).
    h_m : array_like
        Height above the ellipsoid (m).

    Returns
    -------
    x, y, z : ndarray
        ECEF coordinates (m).
    """
    x, y, z = pymap3d.geodetic2ecef(np.asarray(lat_deg, float), np.asarray(lon_deg, float), np.asarray(h_m, float))
    return np.asarray(x), np.asarray(y), np.asarray(z)


def local_tangent_plane(lat_deg, lon_deg, h_m, lat0_deg: float, lon0_deg: float, h0_m: float):
    """North, east and up (m) of points on the tangent plane at a reference point (WGS-84).

    Parameters
    ----------
    lat_deg, lon_deg, h_m : array_like
        Points: latitude, longitude (deg) and height (m).
    lat0_deg, lon0_deg, h0_m : float
        Reference point: latitude, longitude (deg), height (m), in the same height system.

    Returns
    -------
    north_m, east_m, up_m : ndarray
        Coordinates along the local north, east and up (normal to the ellipsoid) axes.
    """
    e, n, u = pymap3d.geodetic2enu(np.asarray(lat_deg, float), np.asarray(lon_deg, float), np.asarray(h_m, float),
                                   float(lat0_deg), float(lon0_deg), float(h0_m))
    return np.asarray(n), np.asarray(e), np.asarray(u)


def ltp_to_geodetic(north_m, east_m, lat0_deg, lon0_deg, h_m=0.0):
    """Latitude and longitude (deg) of points ``north_m``/``east_m`` (m) on the tangent plane at the
    reference point (height ``h_m``): the inverse of :func:`local_tangent_plane` at up = 0.

    Scalars in, floats out; arrays in, arrays out (vectorised, closed form).
    """
    n = np.asarray(north_m, float)
    lat, lon, _ = pymap3d.enu2geodetic(np.asarray(east_m, float), n, np.zeros_like(n), float(lat0_deg),
                                       float(lon0_deg), float(h_m))
    return _out(lat), _out(lon)


@dataclass(frozen=True)
class GeoReference:
    """Where the model frame sits on the Earth.

    Attributes
    ----------
    latitude_deg, longitude_deg : float
        WGS-84 position of the release point (the frame origin is the ground below it).
    ground_altitude_m : float
        Ground height above mean sea level at the origin (m).
    geoid_height_m : float or None
        Geoid height N above the WGS-84 ellipsoid (m); None: not given, taken as 0.
    """

    latitude_deg: float
    longitude_deg: float
    ground_altitude_m: float = 0.0
    geoid_height_m: float | None = None

    @property
    def n_m(self) -> float:
        """The geoid height used (m): the given one, else 0."""
        return 0.0 if self.geoid_height_m is None else float(self.geoid_height_m)

    def to_geodetic(self, north_m, east_m, altitude_m=None):
        """Latitude, longitude (deg) and height above the ellipsoid (m) of model-frame points.

        Parameters
        ----------
        north_m, east_m : array_like
            Horizontal position from the origin (m).
        altitude_m : array_like, optional
            Height above mean sea level (m); default the ground.

        Returns
        -------
        latitude_deg, longitude_deg, height_ellipsoid_m : ndarray or float
        """
        lat, lon = ltp_to_geodetic(north_m, east_m, self.latitude_deg, self.longitude_deg,
                                   self.ground_altitude_m + self.n_m)
        alt = self.ground_altitude_m if altitude_m is None else altitude_m
        h = np.asarray(alt, float) + self.n_m + np.zeros_like(np.asarray(north_m, float))
        return lat, lon, _out(h)

    def describe(self) -> dict:
        """JSON-able reference for summaries (used by ``airdrop export``)."""
        return {"datum": "WGS-84", "origin": "ground below the release point", "latitude_deg": self.latitude_deg,
                "longitude_deg": self.longitude_deg, "ground_altitude_m": self.ground_altitude_m,
                "geoid_height_m": self.geoid_height_m,
                "heights": "height_ellipsoid_m = altitude_m + geoid_height_m" + (
                    "" if self.geoid_height_m is not None else
                    " (release.geoid_height_m not given: taken as 0, so ellipsoidal heights are MSL heights, "
                    "off by the local geoid height, up to about 100 m)"),
                "horizontal": "north_m/east_m on the tangent plane at the origin (pymap3d.enu2geodetic)"}

    @classmethod
    def from_dict(cls, d: dict | None) -> GeoReference | None:
        """The reference of a summary's ``geodesy`` entry (None when absent)."""
        if not d or d.get("latitude_deg") is None or d.get("longitude_deg") is None:
            return None
        return cls(float(d["latitude_deg"]), float(d["longitude_deg"]), float(d.get("ground_altitude_m") or 0.0),
                   d.get("geoid_height_m"))


def reference_of(scenario) -> GeoReference | None:
    """The :class:`GeoReference` of a validated scenario, or None when the release position is not given."""
    rel = scenario.release
    if rel.latitude_deg is None or rel.longitude_deg is None:
        return None
    lon = float(rel.longitude_deg)
    return GeoReference(float(rel.latitude_deg), lon - 360.0 if lon > 180.0 else lon,
                        float(scenario.environment.ground_altitude_m), getattr(rel, "geoid_height_m", None))


def add_geodetic_columns(df, ref: GeoReference | None, prefix: str = "", altitude: str | None = "altitude_m"):
    """Add ``{prefix}latitude_deg``, ``{prefix}longitude_deg`` and ``{prefix}height_ellipsoid_m`` to a
    table with ``{prefix}north_m``/``{prefix}east_m`` columns (in place; nothing without a reference)."""
    if ref is None:
        return df
    alt = df[altitude].to_numpy(float) if altitude else None
    lat, lon, h = ref.to_geodetic(df[f"{prefix}north_m"].to_numpy(float), df[f"{prefix}east_m"].to_numpy(float), alt)
    df[f"{prefix}latitude_deg"], df[f"{prefix}longitude_deg"], df[f"{prefix}height_ellipsoid_m"] = lat, lon, h
    return df


def ellipse_ring(centre_north_m: float, centre_east_m: float, semi_major_m: float, semi_minor_m: float,
                 orientation_deg: float, n: int = 72) -> tuple[np.ndarray, np.ndarray]:
    """Closed ring (north, east) of an ellipse, counter-clockwise seen from above (RFC 7946 exterior rings).

    ``orientation_deg`` is the major axis, clockwise from north. A circle is ``semi_major = semi_minor``.
    """
    t = np.linspace(0.0, 2.0 * math.pi, n + 1)
    t[-1] = 0.0  # exactly closed
    a, b = float(semi_major_m), float(semi_minor_m)
    th = math.radians(orientation_deg)
    # major axis unit vector (north, east) = (cos th, sin th); minor axis 90 deg counter-clockwise of it
    u_n, u_e = math.cos(th), math.sin(th)
    v_n, v_e = u_e, -u_n
    # counter-clockwise in (east, north): angle measured from the major axis towards the minor axis (-90 deg cw)
    x, y = a * np.cos(t), b * np.sin(t)
    north = centre_north_m + x * u_n + y * v_n
    east = centre_east_m + x * u_e + y * v_e
    if _signed_area(east, north) < 0:
        north, east = north[::-1], east[::-1]
    return north, east


def _signed_area(x, y) -> float:
    """Shoelace signed area of a closed ring in (x, y): positive counter-clockwise."""
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))
