"""Weather that varies in space: a gridded ERA5 field, and the iterative search for the release point.

The flight model's wind and atmosphere are vertical profiles. With a gridded field the profile is
taken at the candidate release point (:func:`airdrop.importers.era5.profile`: bilinear in
latitude/longitude, linear in time) and held over the descent, the wind as a table wind and the
temperature and pressure as a table atmosphere; the drift of a drop (kilometres) is small beside the
spacing of an ERA5 grid (0.25 deg, ~28 km), and plan.json reports both.

The release point solves ``G(r) = r + c(r) - t = 0`` (``c`` the landing cloud's centre relative to
the release point flown with the profile at ``r``, ``t`` the target). Starting from a release over
the target, each step is a quasi-Newton (Broyden "good" update) step; with the initial Jacobian the
identity the first step is the fixed-point step ``r = t - c(r)``, which is exact when the field is
uniform (C. G. Broyden, Math. Comp. 19:577-593, 1965). The clouds share their random numbers, so
``c`` is a smooth function of ``r`` and the iteration is not chasing Monte Carlo noise.
"""

from __future__ import annotations

import copy
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError
from ..output.io import write_csv


@dataclass(frozen=True)
class WeatherGrid:
    """A gridded weather file and the time of the drop.

    Attributes
    ----------
    path : Path
        ERA5 pressure-level file (the layouts :mod:`airdrop.importers.era5` reads).
    time : str
        ISO 8601 UTC time of the drop.
    """

    path: Path
    time: str

    def profile_at(self, lat_deg: float, lon_deg: float):
        """Wind and atmosphere tables at one place: (wind DataFrame altitude_m/east_mps/north_mps,
        atmosphere DataFrame altitude_m/pressure_pa/temperature_k, info dict)."""
        from ..importers.era5 import profile

        try:
            prof, info = profile(self.path, float(lat_deg), float(lon_deg), self.time)
        except InputError as exc:  # the importer names its own flags; here the time is --weather-time
            msg = str(exc).replace("--time ", "--weather-time ")
            raise InputError(f"--weather-grid {self.path}: at the candidate release point ({lat_deg:.5f}, "
                             f"{lon_deg:.5f}): {msg}") from None
        good = prof.dropna().sort_values("altitude_m").drop_duplicates("altitude_m")
        if len(good) < 2:
            raise InputError(f"--weather-grid {self.path}: fewer than 2 levels with data at ({lat_deg:.5f}, {lon_deg:.5f})")
        wind = good[["altitude_m", "east_mps", "north_mps"]].reset_index(drop=True)
        atm = good[["altitude_m"]].assign(pressure_pa=good["level_hpa"] * 100.0,
                                          temperature_k=good["temperature_k"]).reset_index(drop=True)
        return wind, atm, info


def scenario_with_profile(raw: dict, wind, atm, folder: Path) -> dict:
    """The raw scenario mapping with the wind and atmosphere replaced by the tables (written into
    ``folder`` as wind.csv and atmosphere.csv). The atmosphere keeps its ``density_scale``; the
    scenario's own wind (and any shear on it) gives way to the grid's."""
    write_csv(folder / "wind.csv", wind)
    write_csv(folder / "atmosphere.csv", atm)
    data = copy.deepcopy(raw)
    env = data.setdefault("environment", {})
    env["wind"] = {"model": "table", "file": str((folder / "wind.csv").resolve())}
    old_atm = env.get("atmosphere") or {}
    env["atmosphere"] = {"model": "table", "file": str((folder / "atmosphere.csv").resolve()),
                         **({"density_scale": old_atm["density_scale"]} if "density_scale" in old_atm else {})}
    return data


class ProfileScenarios:
    """Compiled scenarios flying the grid's profile at given release points (temporary table files)."""

    def __init__(self, grid: WeatherGrid, raw: dict, base: Path):
        self.grid, self.raw, self.base = grid, raw, base
        self._tmp = tempfile.TemporaryDirectory(prefix="airdrop-plan-")
        self.count = 0

    def compiled_at(self, lat_deg: float, lon_deg: float):
        """(Scenario, Compiled, profile info, wind table) at one place."""
        from ..scenario import validate_data
        from ..scenario.compile import compile_scenario

        wind, atm, info = self.grid.profile_at(lat_deg, lon_deg)
        folder = Path(self._tmp.name) / f"at_{self.count:03d}"
        folder.mkdir()
        self.count += 1
        scen = validate_data(scenario_with_profile(self.raw, wind, atm, folder), "scenario with the --weather-grid profile")
        return scen, compile_scenario(scen, self.base), info, wind

    def close(self) -> None:
        self._tmp.cleanup()


def iterate(fly_at: Callable, target_ne, centre_kind: str, tol_m: float, max_iter: int) -> dict:
    """Solve ``r + c(r) = t`` for the release point by Broyden steps (see the module notes).

    Parameters
    ----------
    fly_at : callable
        ``fly_at(r_ne) -> Cloud``: the landing cloud (offsets from the release point) flown with the
        weather at release point ``r_ne`` (north, east in m).
    target_ne : (float, float)
        Target, m.
    centre_kind : {"mean", "median"}
        Which centre is put on the target.
    tol_m : float
        Stop when the centre lands within this distance of the target, m.
    max_iter : int
        Most re-flights after the first.

    Returns
    -------
    dict
        ``release_ne`` (2,), ``cloud`` (at the release point), ``converged``, ``miss_m`` and
        ``history`` (per flight: release point, centre and miss distance).
    """
    t = np.asarray(target_ne, float)
    r = t.copy()
    cloud = fly_at(r)
    g = r + np.array(cloud.centre(centre_kind)) - t
    J = np.eye(2)
    history = [_step(r, cloud, centre_kind, g)]
    k = 0
    while np.hypot(*g) > tol_m and k < max_iter:
        try:
            dr = -np.linalg.solve(J, g)
        except np.linalg.LinAlgError:
            dr = -g  # singular update: fall back to the fixed-point step
        r_new = r + dr
        cloud_new = fly_at(r_new)
        g_new = r_new + np.array(cloud_new.centre(centre_kind)) - t
        dg = g_new - g
        J = J + np.outer(dg - J @ dr, dr) / float(dr @ dr) if float(dr @ dr) > 0 else J
        r, g, cloud = r_new, g_new, cloud_new
        k += 1
        history.append(_step(r, cloud, centre_kind, g))
    miss = float(np.hypot(*g))
    return {"release_ne": r, "cloud": cloud, "converged": bool(miss <= tol_m), "miss_m": miss, "history": history}


def _step(r, cloud, kind, g) -> dict:
    c = cloud.centre(kind)
    return {"release_north_m": float(r[0]), "release_east_m": float(r[1]), "centre_offset_north_m": c[0],
            "centre_offset_east_m": c[1], "miss_m": float(np.hypot(*g))}
