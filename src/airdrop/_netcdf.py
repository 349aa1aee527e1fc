"""Opening and unpacking netCDF files, for every reader of them (ERA5, DEMs): netCDF3 through scipy,
netCDF4/HDF5 through h5py (the ``era5`` extra), with the same messages for a missing library or a damaged
file, one variable lookup and one CF unpacking."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InputError


def open_nc3(path: Path, expected: str):
    """A scipy ``netcdf_file`` (read, not memory-mapped); InputError for a truncated or corrupt header."""
    from scipy.io import netcdf_file

    try:
        return netcdf_file(path, "r", mmap=False)
    except Exception as exc:  # noqa: BLE001  truncated or corrupt header
        raise InputError(f"{path}: unreadable netCDF3 ({exc.__class__.__name__}: {str(exc)[:120]}): "
                         f"expected {expected}") from None


def open_nc4(path: Path, expected: str):
    """An ``h5py.File`` (read); InputError without h5py or for a damaged file."""
    try:
        import h5py
    except ImportError:
        raise InputError(f"{path}: netCDF4/HDF5 needs h5py (pip install airdrop[era5] or pip install h5py), "
                         "or convert it to netCDF3 with `nccopy -k classic IN OUT`") from None
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise InputError(f"{path}: unreadable netCDF4/HDF5 ({str(exc)[:120]}): expected {expected}") from None


def h5_attr(obj, name: str, default=None):
    """An HDF5 attribute as a plain value: bytes decoded, one-element arrays unwrapped."""
    v = obj.attrs.get(name, default)
    if isinstance(v, bytes | np.bytes_):
        return v.decode()
    if isinstance(v, np.ndarray) and v.size == 1:
        return v.item()
    return v


def pick_variable(path: Path, candidates, available, what: str, expected: str) -> str:
    """The file's name of the first of ``candidates`` it holds (case-insensitive); InputError naming what
    was looked for and what the file has."""
    low = {n.lower(): n for n in available}
    for n in candidates:
        if n.lower() in low:
            return low[n.lower()]
    raise InputError(f"{path}: no {what} variable (looked for {', '.join(candidates)}; the file has "
                     f"{', '.join(sorted(available)) or 'none'}): expected {expected}")


def unpack(raw: np.ndarray, scale, offset, fills) -> np.ndarray:
    """CF packed values as floats: ``raw * scale_factor + add_offset``, NaN where ``raw`` is one of
    ``fills`` (``_FillValue``, ``missing_value``; None or non-finite entries ignored)."""
    val = np.asarray(raw).astype(float) * float(np.ravel(scale)[0]) + float(np.ravel(offset)[0])
    for f in fills:
        if f is None:
            continue
        f = float(np.ravel(f)[0])
        if np.isfinite(f):
            val[raw == f] = np.nan
    return val


def nc3_unpacked(var) -> np.ndarray:
    """A scipy netCDF3 variable's values unpacked (see :func:`unpack`)."""
    return unpack(np.array(var[:]), getattr(var, "scale_factor", 1.0), getattr(var, "add_offset", 0.0),
                  [getattr(var, a, None) for a in ("_FillValue", "missing_value")])


def h5_unpacked(var) -> np.ndarray:
    """An HDF5 (netCDF4) dataset's values unpacked (see :func:`unpack`)."""
    return unpack(np.asarray(var[()]), h5_attr(var, "scale_factor", 1.0), h5_attr(var, "add_offset", 0.0),
                  [h5_attr(var, a) for a in ("_FillValue", "missing_value")])


def h5_dims(f, var) -> tuple[str, ...]:
    """The dimension names of a netCDF4 variable (its HDF5 dimension scales; () when it has none)."""
    return tuple(f[ref[0]].name.lstrip("/") for ref in var.attrs.get("DIMENSION_LIST", []))
