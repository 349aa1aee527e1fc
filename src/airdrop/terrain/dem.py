"""Reading a digital elevation model: a regular latitude/longitude grid of ground heights.

Formats (chosen by the file's first bytes, not its name):
- GeoTIFF (and any other raster GDAL reads, e.g. SRTM ``.hgt``, PROJ's ``.gtx`` geoid grids) through
  rasterio, the optional extra ``terrain`` (``pip install airdrop[terrain]``). The raster must be in
  geographic latitude/longitude (EPSG:4326 or another geographic CRS on WGS-84) and north-up; node
  positions are pixel centres (rasterio's affine transform; GDAL already shifts ``AREA_OR_POINT=Point``
  rasters such as SRTM by half a pixel).
- netCDF3 (scipy) and netCDF4/HDF5 (h5py, the ``era5`` extra), opened as the ERA5 importer opens
  them (``airdrop._netcdf``): a
  CF grid with 1-D ``lat``/``latitude`` and ``lon``/``longitude`` coordinates and one 2-D height
  variable on them (NASADEM's ``NASADEM_HGT``, GDAL's ``Band1``, ``elevation``, ``height``, ``z``, ...),
  unpacked by ``scale_factor``/``add_offset``; ``_FillValue``/``missing_value`` mark no data.

A grid is returned with latitude increasing along rows and longitude along columns (flipped where the
file stores north first). Cells without data are refused: the landing must never be on an invented
ground (fill voids first, e.g. ``gdal_fillnodata``, or cut the DEM to a void-free region).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._netcdf import h5_dims, h5_unpacked, nc3_unpacked, open_nc3, open_nc4, pick_variable
from ..errors import InputError

LAT_NAMES = ("lat", "latitude", "y")
LON_NAMES = ("lon", "longitude", "x")
HEIGHT_NAMES = ("NASADEM_HGT", "elevation", "height", "Band1", "z", "topo", "altitude", "hgt", "dem")
SPACING_RTOL = 1e-6  # relative tolerance on a regular grid's spacing
EXPECTED = ("a DEM on a regular latitude/longitude grid: a GeoTIFF (needs airdrop[terrain]) or a netCDF with "
            "1-D lat/lon coordinates and one 2-D height variable")


@dataclass(frozen=True)
class Dem:
    """A regular latitude/longitude grid of heights.

    Attributes
    ----------
    path : Path
        The file read.
    lat_deg, lon_deg : numpy.ndarray
        Node latitudes and longitudes (deg), strictly increasing and evenly spaced.
    height_m : numpy.ndarray
        (n_lat, n_lon) heights in the file's vertical datum (m).
    fmt : str
        ``GeoTIFF`` (or the GDAL driver's name), ``netCDF3`` or ``netCDF4``.
    variable : str
        The height variable (netCDF) or band (``band 1``).
    """

    path: Path
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    height_m: np.ndarray
    fmt: str
    variable: str

    @property
    def spacing_deg(self) -> tuple[float, float]:
        """(latitude step, longitude step), deg."""
        return float(self.lat_deg[1] - self.lat_deg[0]), float(self.lon_deg[1] - self.lon_deg[0])

    def covers(self, lat_deg: float, lon_deg: float) -> bool:
        """True when the point lies inside the grid (between its outer nodes)."""
        lon = float(lon_deg) - self.lon_deg[0]
        lon -= 360.0 * np.floor((lon + 180.0) / 360.0)
        return bool(self.lat_deg[0] <= lat_deg <= self.lat_deg[-1] and 0.0 <= lon <= self.lon_deg[-1] - self.lon_deg[0])

    def extent(self) -> str:
        """The grid's extent for messages."""
        return (f"latitude {self.lat_deg[0]:.5f}..{self.lat_deg[-1]:.5f} deg, longitude {self.lon_deg[0]:.5f}.."
                f"{self.lon_deg[-1]:.5f} deg")

    def describe(self) -> dict:
        """JSON-able facts for summaries."""
        dlat, dlon = self.spacing_deg
        return {"file": str(self.path), "format": self.fmt, "variable": self.variable,
                "grid": [int(self.lat_deg.size), int(self.lon_deg.size)],
                "latitude_deg": [float(self.lat_deg[0]), float(self.lat_deg[-1])],
                "longitude_deg": [float(self.lon_deg[0]), float(self.lon_deg[-1])],
                "spacing_arcsec": [dlat * 3600.0, dlon * 3600.0],
                "height_range_m": [float(np.min(self.height_m)), float(np.max(self.height_m))]}


def _regular(path: Path, axis: np.ndarray, name: str) -> np.ndarray:
    axis = np.asarray(axis, float).ravel()
    if axis.size < 2:
        raise InputError(f"{path}: {name} has {axis.size} node(s): a DEM needs at least 2 x 2")
    d = np.diff(axis)
    if not np.all(np.isfinite(axis)) or np.any(d == 0) or not (np.all(d > 0) or np.all(d < 0)):
        raise InputError(f"{path}: {name} must be strictly monotonic")
    if np.max(np.abs(d - d.mean())) > SPACING_RTOL * abs(d.mean()) + 1e-12:
        raise InputError(f"{path}: {name} is not evenly spaced (steps {d.min():.8g}..{d.max():.8g} deg): "
                         "resample it to a regular grid")
    return axis


def _finish(path: Path, lat, lon, h, fmt: str, variable: str) -> Dem:
    """Orient the grid (latitude and longitude increasing), check it, and refuse no-data cells."""
    lat = _regular(path, lat, "latitude")
    lon = _regular(path, lon, "longitude")
    h = np.asarray(h, float)
    if h.shape != (lat.size, lon.size):
        raise InputError(f"{path}: {variable} is {h.shape}, not (latitude {lat.size}, longitude {lon.size})")
    if lat[1] < lat[0]:
        lat, h = lat[::-1], h[::-1, :]
    if lon[1] < lon[0]:
        lon, h = lon[::-1], h[:, ::-1]
    if not (-90.0 <= lat[0] and lat[-1] <= 90.0):
        raise InputError(f"{path}: latitudes {lat[0]:g}..{lat[-1]:g} deg are not geographic: the DEM must be in "
                         "latitude/longitude (reproject it, e.g. gdalwarp -t_srs EPSG:4326)")
    bad = int(np.count_nonzero(~np.isfinite(h)))
    if bad:
        raise InputError(f"{path}: {bad} of {h.size} cells of {variable} hold no data: fill the voids "
                         "(e.g. gdal_fillnodata) or cut the DEM to a region without them")
    return Dem(path, np.ascontiguousarray(lat), np.ascontiguousarray(lon), np.ascontiguousarray(h), fmt, variable)


def _height_name(path: Path, dims_of: dict, lat: str, lon: str) -> str:
    """The 2-D variable on (lat, lon): a known name first, else the only one."""
    on_grid = [n for n, d in dims_of.items() if set(d) == {lat, lon} and len(d) == 2]
    for n in HEIGHT_NAMES:
        for v in on_grid:
            if v.lower() == n.lower():
                return v
    if len(on_grid) == 1:
        return on_grid[0]
    raise InputError(f"{path}: {'no' if not on_grid else 'several'} 2-D variables on ({lat}, {lon})"
                     f"{': ' + ', '.join(on_grid) if on_grid else ''}: expected one height variable "
                     f"(e.g. {', '.join(HEIGHT_NAMES[:4])})")


def _read_nc3(path: Path) -> Dem:
    f = open_nc3(path, EXPECTED)
    try:
        names = set(f.variables)
        lat = pick_variable(path, LAT_NAMES, names, "latitude", EXPECTED)
        lon = pick_variable(path, LON_NAMES, names, "longitude", EXPECTED)
        hv = _height_name(path, {n: tuple(f.variables[n].dimensions) for n in names}, lat, lon)
        var = f.variables[hv]
        h = nc3_unpacked(var)
        if tuple(var.dimensions) == (lon, lat):
            h = h.T
        la, lo = np.array(f.variables[lat][:], float), np.array(f.variables[lon][:], float)
    except ValueError as exc:  # data shorter than the header says
        raise InputError(f"{path}: truncated or corrupt netCDF3 ({str(exc)[:120]})") from None
    finally:
        f.close()
    return _finish(path, la, lo, h, "netCDF3", hv)


def _read_nc4(path: Path) -> Dem:
    import h5py

    f = open_nc4(path, EXPECTED)
    try:
        names = {k for k in f.keys() if isinstance(f[k], h5py.Dataset)}
        lat = pick_variable(path, LAT_NAMES, names, "latitude", EXPECTED)
        lon = pick_variable(path, LON_NAMES, names, "longitude", EXPECTED)
        dims_of = {n: h5_dims(f, f[n]) for n in names}
        hv = _height_name(path, dims_of, lat, lon)
        h = h5_unpacked(f[hv])
        if dims_of[hv] == (lon, lat):
            h = h.T
        la, lo = np.asarray(f[lat][()], float), np.asarray(f[lon][()], float)
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path}: truncated or corrupt netCDF4 ({exc.__class__.__name__}: {str(exc)[:120]})") from None
    finally:
        f.close()
    return _finish(path, la, lo, h, "netCDF4", hv)


def _read_raster(path: Path) -> Dem:
    try:
        import rasterio
    except ImportError:
        raise InputError(f"{path}: a GeoTIFF DEM needs rasterio: pip install 'airdrop[terrain]' (or give the DEM "
                         "as netCDF, e.g. gdal_translate -of netCDF IN OUT)") from None
    try:
        with rasterio.open(path) as src:
            crs = src.crs
            if crs is None or not crs.is_geographic:
                raise InputError(f"{path}: the DEM's coordinate system is {crs.to_string() if crs else 'not given'}: "
                                 "it must be geographic latitude/longitude (reproject it, e.g. gdalwarp -t_srs EPSG:4326)")
            t = src.transform
            if t.b != 0.0 or t.d != 0.0:
                raise InputError(f"{path}: the raster is rotated or sheared: reproject it north-up (gdalwarp)")
            band = src.read(1, masked=True)
            h = np.ma.filled(band.astype(float), np.nan)
            lon = t.c + t.a * (np.arange(src.width) + 0.5)
            lat = t.f + t.e * (np.arange(src.height) + 0.5)
            fmt = "GeoTIFF" if src.driver == "GTiff" else src.driver
    except rasterio.errors.RasterioError as exc:
        raise InputError(f"{path}: unreadable raster ({str(exc)[:160]})") from None
    return _finish(path, lat, lon, h, fmt, "band 1")


def read_dem(path: str | Path) -> Dem:
    """Read a DEM file (format by its first bytes: netCDF3, netCDF4/HDF5, else a GDAL raster).

    Raises
    ------
    InputError
        Missing or unreadable file, not a regular geographic grid, cells without data.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: DEM file not found")
    head = path.open("rb").read(8)
    if head[:3] == b"CDF":
        return _read_nc3(path)
    if head[:8] == b"\x89HDF\r\n\x1a\n":
        return _read_nc4(path)
    return _read_raster(path)
