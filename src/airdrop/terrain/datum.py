"""Vertical datums: DEM heights to the project's reference, heights above mean sea level.

The project's heights (``altitude_m``, ``environment.ground_altitude_m``) are orthometric: above the
geoid, whose height above the WGS-84 ellipsoid at the release point is ``release.geoid_height_m`` (N);
GNSS ellipsoidal heights are ``altitude_m + N`` (``airdrop.output.geo``). DEMs come in either kind:

- ``egm96``: above the EGM96 geoid (SRTM, NASADEM); ``egm2008``: above EGM2008 (Copernicus GLO-30).
  Taken as the project's mean-sea-level heights as they are. The two geoids differ by well under a
  metre over most land (up to a few metres in high mountains, Pavlis et al., J. Geophys. Res. 117,
  B04406, 2012): below a DEM's own vertical error (SRTM ~ 6-9 m, Rodriguez et al. 2006), so they are
  not converted into each other.
- ``ellipsoid``: above the WGS-84 ellipsoid (e.g. a DEM from GNSS survey or lidar). Converted by
  H = h - N with N the geoid undulation at each node: from ``geoid_grid`` (a raster of N in metres
  read like a DEM, e.g. PROJ's EGM96 grid ``egm96_15.gtx`` from Debian's ``proj-data`` package,
  interpolated bilinearly), else the constant ``geoid_undulation_m``, else ``release.geoid_height_m``.
  Without any of them the conversion is refused: up to ~100 m of ground would otherwise be invented.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from .dem import Dem, read_dem

GEOID_DATUMS = ("egm96", "egm2008")
DATUMS = GEOID_DATUMS + ("ellipsoid",)


def undulation_from_grid(grid: Dem, lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """Geoid undulation N (m) of the raster ``grid`` bilinearly at the points (deg); InputError outside it."""
    lon = np.asarray(lon_deg, float)
    lon = grid.lon_deg[0] + (lon - grid.lon_deg[0]) % 360.0
    lat = np.asarray(lat_deg, float)
    inside = ((lat >= grid.lat_deg[0]) & (lat <= grid.lat_deg[-1]) & (lon <= grid.lon_deg[-1]))
    if not np.all(inside):
        raise InputError(f"{grid.path}: the geoid grid ({grid.extent()}) does not cover the DEM")
    from scipy.interpolate import RegularGridInterpolator  # here: at import it cost every command ~0.15 s CPU

    f = RegularGridInterpolator((grid.lat_deg, grid.lon_deg), grid.height_m, method="linear")
    return f(np.column_stack([lat.ravel(), lon.ravel()])).reshape(lat.shape)


def to_msl(dem: Dem, datum: str, geoid_grid: Path | None, undulation_m: float | None,
           release_geoid_m: float | None) -> tuple[np.ndarray, dict]:
    """The DEM's heights above mean sea level (m) and how they were obtained (for the summary).

    Parameters
    ----------
    dem : Dem
        The grid as read.
    datum : str
        The DEM's vertical datum, one of ``DATUMS``.
    geoid_grid : Path or None
        Raster of the geoid undulation N (m), for an ellipsoidal DEM.
    undulation_m : float or None
        Constant N (m), for an ellipsoidal DEM without a grid.
    release_geoid_m : float or None
        ``release.geoid_height_m``, the last resort for an ellipsoidal DEM.
    """
    if datum in GEOID_DATUMS:
        return dem.height_m, {"datum": datum, "conversion": f"none: {datum.upper()} geoid heights are taken as the "
                              "project's mean-sea-level heights (EGM96 and EGM2008 differ by < 1 m over most land)"}
    if datum != "ellipsoid":
        raise InputError(f"environment.ground.datum: '{datum}' (allowed: {', '.join(DATUMS)})")
    if geoid_grid is not None:
        grid = read_dem(geoid_grid)
        lat, lon = np.meshgrid(dem.lat_deg, dem.lon_deg, indexing="ij")
        n = undulation_from_grid(grid, lat, lon)
        how = (f"H = h - N, N bilinear on the geoid grid {geoid_grid} ({float(n.min()):.2f}..{float(n.max()):.2f} m "
               "over the DEM)")
        return dem.height_m - n, {"datum": datum, "conversion": how, "geoid_grid": str(geoid_grid)}
    n, src = (undulation_m, "environment.ground.geoid_undulation_m") if undulation_m is not None else \
        (release_geoid_m, "release.geoid_height_m")
    if n is None:
        raise InputError("environment.ground.datum: ellipsoid heights need the geoid undulation N to become heights "
                         "above mean sea level: give environment.ground.geoid_grid (a raster of N, e.g. PROJ's "
                         "egm96_15.gtx), environment.ground.geoid_undulation_m or release.geoid_height_m")
    return dem.height_m - float(n), {"datum": datum, "conversion": f"H = h - N, N = {float(n):g} m ({src}) over the DEM"}
