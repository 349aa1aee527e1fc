"""The plan's horizontal frame: north/east metres on the local tangent plane at an origin.

The origin is the scenario's release position (``release.latitude_deg`` / ``longitude_deg``) when
the scenario gives one, else the target when it is given as latitude/longitude, else there is no
geodetic reference and the plan is in north/east metres only (``--target-ne``). The flight model
is flat-Earth around its release point; over the few kilometres of a drop the tangent plane and
the ellipsoid differ by millimetres (see :mod:`airdrop.output.geo`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..output.geo import WGS84_A, WGS84_E2, local_tangent_plane, ltp_to_geodetic


@dataclass(frozen=True)
class Frame:
    """Tangent-plane frame of a plan.

    Attributes
    ----------
    lat0_deg, lon0_deg : float or None
        Geodetic origin (None: north/east only).
    h0_m : float
        Height of the plane (the ground altitude), m.
    origin : str
        What the origin is (for plan.json).
    """

    lat0_deg: float | None
    lon0_deg: float | None
    h0_m: float
    origin: str

    @property
    def geodetic(self) -> bool:
        return self.lat0_deg is not None and self.lon0_deg is not None

    def to_ne(self, lat_deg, lon_deg):
        """(north_m, east_m) arrays of geodetic points (deg)."""
        n, e, _ = local_tangent_plane(lat_deg, lon_deg, self.h0_m, self.lat0_deg, self.lon0_deg, self.h0_m)
        return np.asarray(n, float), np.asarray(e, float)

    def to_latlon(self, north_m: float, east_m: float) -> tuple[float | None, float | None]:
        """(lat_deg, lon_deg) of one point, or (None, None) without a geodetic origin."""
        if not self.geodetic:
            return None, None
        return ltp_to_geodetic(float(north_m), float(east_m), self.lat0_deg, self.lon0_deg, self.h0_m)

    def to_latlon_many(self, north_m, east_m) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised :meth:`to_latlon`: Newton iteration on the tangent-plane projection, as in
        :func:`airdrop.output.geo.ltp_to_geodetic` (WGS-84 meridian and prime-vertical radii)."""
        n_t, e_t = np.asarray(north_m, float), np.asarray(east_m, float)
        lat = np.full(n_t.shape, self.lat0_deg)
        lon = np.full(n_t.shape, self.lon0_deg)
        for _ in range(6):
            n, e = self.to_ne(lat, lon)
            s2 = np.sin(np.radians(lat)) ** 2
            rn = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s2) ** 1.5
            re = WGS84_A / np.sqrt(1 - WGS84_E2 * s2) * np.cos(np.radians(lat))
            lat = lat + np.degrees((n_t - n) / rn)
            lon = lon + np.degrees((e_t - e) / re)
        return lat, lon

    def lonlat(self, ne: np.ndarray) -> list[list[float]]:
        """(north, east) points as GeoJSON [lon, lat] positions (RFC 7946 order), deg to 1e-8 (~1 mm)."""
        ne = np.asarray(ne, float).reshape(-1, 2)
        lat, lon = self.to_latlon_many(ne[:, 0], ne[:, 1])
        return [[round(float(a), 8), round(float(b), 8)] for a, b in zip(lon, lat)]


def make_frame(scen, target_latlon: tuple[float, float] | None) -> Frame:
    """The frame of a plan: the scenario's release position, else the target, else none."""
    rel, h0 = scen.release, float(scen.environment.ground_altitude_m)
    if rel.latitude_deg is not None and rel.longitude_deg is not None:
        return Frame(float(rel.latitude_deg), float(rel.longitude_deg), h0,
                     "the scenario's release position (release.latitude_deg, release.longitude_deg)")
    if target_latlon is not None:
        return Frame(float(target_latlon[0]), float(target_latlon[1]), h0, "the target (--target)")
    return Frame(None, None, h0, "none: north/east metres only (--target-ne and no release.latitude_deg/longitude_deg)")
