"""The release window: the release points where the probability of landing in the zone is at least
``p_min``, as polygons contoured from a probability map on a grid.

The grid covers every point that can reach ``p_min``. Along north: P(r) >= p needs at least
``ceil(p n)`` offsets with ``r_n + d_n <= north_max`` of the zone and as many with
``r_n + d_n >= north_min``, so with the offsets sorted, ``d_(1) <= ... <= d_(n)``,

    north_min - d_(n - ceil(p n) + 1) <= r_n <= north_max - d_(ceil(p n)),

and the same along east; a margin of a few cells keeps the contour closed. The map is counted row
by row (:func:`airdrop.plan.carp.grid_map`: where each sample's shifted grid row crosses the zone),
exactly as the point-by-point test would count it. The polygon is the
filled contour of the map at ``p_min`` (contourpy, marching squares with linear interpolation), so
its edges are accurate to about one grid cell; the slip distances of :mod:`airdrop.plan.carp` are
exact for the landing cloud.
"""

from __future__ import annotations

import math

import numpy as np

from .carp import grid_map, heading_axes, probability_map
from .zone import Zone, shoelace

MARGIN_CELLS = 3


def _axis_bounds(lo_z: float, hi_z: float, d_sorted: np.ndarray, p: float) -> tuple[float, float]:
    n = d_sorted.size
    k = min(max(int(math.ceil(p * n - 1e-9)), 1), n)  # offsets needed on each side
    return lo_z - d_sorted[n - k], hi_z - d_sorted[k - 1]


def grid_box(zone: Zone, dn: np.ndarray, de: np.ndarray, p_min: float, release_ne) -> tuple[tuple, bool]:
    """Box (north_min, north_max, east_min, east_max), m, of the probability grid, and whether any
    release point can reach ``p_min`` at all (False: the grid frames the zone and release point only)."""
    zn0, zn1, ze0, ze1 = zone.bounds()
    n0, n1 = _axis_bounds(zn0, zn1, np.sort(dn), p_min)
    e0, e1 = _axis_bounds(ze0, ze1, np.sort(de), p_min)
    reachable = n0 <= n1 and e0 <= e1
    if not reachable:  # frame the zone moved by the cloud's centre instead
        cn, ce = float(np.mean(dn)), float(np.mean(de))
        n0, n1, e0, e1 = zn0 - cn, zn1 - cn, ze0 - ce, ze1 - ce
    rn, re = release_ne
    n0, n1, e0, e1 = min(n0, rn), max(n1, rn), min(e0, re), max(e1, re)
    span = max(n1 - n0, e1 - e0, 1.0)
    n0, n1 = (n0, n1) if n1 - n0 > 1e-3 * span else (n0 - 0.05 * span, n1 + 0.05 * span)
    e0, e1 = (e0, e1) if e1 - e0 > 1e-3 * span else (e0 - 0.05 * span, e1 + 0.05 * span)
    return (n0, n1, e0, e1), reachable


def probability_grid(zone: Zone, dn, de, p_min: float, release_ne, cells: int) -> dict:
    """Probability map on ``cells`` x ``cells`` points covering the window (see :func:`grid_box`).

    Returns
    -------
    dict
        ``north_m`` (cells,), ``east_m`` (cells,), ``p`` (cells, cells) indexed [north, east],
        ``reachable`` and the cell sizes.
    """
    (n0, n1, e0, e1), reachable = grid_box(zone, dn, de, p_min, release_ne)
    cn, ce = (n1 - n0) / max(cells - 1 - 2 * MARGIN_CELLS, 1), (e1 - e0) / max(cells - 1 - 2 * MARGIN_CELLS, 1)
    gn = np.linspace(n0 - MARGIN_CELLS * cn, n1 + MARGIN_CELLS * cn, cells)
    ge = np.linspace(e0 - MARGIN_CELLS * ce, e1 + MARGIN_CELLS * ce, cells)
    p = grid_map(zone, gn, ge, dn, de)
    if p is None:  # overlapping polygons: point by point
        GN, GE = np.meshgrid(gn, ge, indexing="ij")
        p = probability_map(zone, GN, GE, dn, de)
    return {"north_m": gn, "east_m": ge, "p": p, "reachable": reachable,
            "cell_north_m": float(gn[1] - gn[0]), "cell_east_m": float(ge[1] - ge[0])}


def window_polygons(grid: dict, p_min: float) -> list[list[np.ndarray]]:
    """Polygons {P >= p_min} of a probability grid: per polygon its rings of (north, east) vertices,
    m, ring 0 the exterior, the rest holes (empty list: no window)."""
    import contourpy

    p = grid["p"]
    if not np.any(p >= p_min):
        return []
    # x = east (columns), y = north (rows); a level just under p_min keeps P == p_min inside
    gen = contourpy.contour_generator(grid["east_m"], grid["north_m"], p, fill_type=contourpy.FillType.OuterOffset)
    points, offsets = gen.filled(p_min - 1e-9, math.inf)
    polys = []
    for pts, off in zip(points, offsets):
        rings = [pts[off[k]:off[k + 1]][:, ::-1].copy() for k in range(len(off) - 1)]
        rings = [r for r in rings if r.shape[0] >= 4]
        if rings:
            polys.append(rings)
    return polys


def polygons_area_m2(polys: list[list[np.ndarray]]) -> float:
    """Area of polygons with holes, m^2."""
    return float(sum(abs(shoelace(r[0])) - sum(abs(shoelace(h)) for h in r[1:]) for r in polys))


def span_along_across(polys: list[list[np.ndarray]], heading_deg: float) -> dict:
    """Extent of the window polygons along and across the heading (projections of the vertices), m."""
    if not polys:
        return {"along_m": None, "across_m": None}
    along, across = heading_axes(heading_deg)
    v = np.vstack([r[0] for r in polys])
    a, c = v @ along, v @ across
    return {"along_m": float(a.max() - a.min()), "across_m": float(c.max() - c.min())}
