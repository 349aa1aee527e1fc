"""Computed air release point (CARP) and the probability of landing in the zone.

Where the weather is horizontally uniform a landing moves with the release point: a sample that
lands at offset ``d_i`` from a release at the origin lands at ``r + d_i`` when released at ``r``.
So one Monte Carlo set serves every candidate release point:

    P(r) = (1/n) #{i : r + d_i in Z}

The release point puts the cloud's centre (mean point of impact, or the per-component median) on
the target ``t``: ``r* = t - centre(d)``. The probability's 95 % interval is the Wilson score
interval of a binomial proportion (E. B. Wilson, JASA 22:209-212, 1927; via statsmodels), which
keeps its coverage near 95 % also for proportions near 0 or 1, where a plan's probabilities lie.

On a grid the map is counted row by row from where each sample's line crosses the zone
(:func:`grid_map`), and the slip along a direction from where each sample's landing line enters
and leaves it (:func:`slip_distance`): both exact for the cloud, without testing every point.
"""

from __future__ import annotations

import math

import numpy as np

from .zone import Zone

BLOCK_PAIRS = 4_000_000  # (points x samples) pairs per block of the probability evaluation
SLIP_SCAN = 1001  # points of the coarse scan along each slip direction
SLIP_TOL_M = 0.05  # bisection tolerance of a slip distance, m


def probability_map(zone: Zone, rn, re, dn: np.ndarray, de: np.ndarray) -> np.ndarray:
    """P(r) for release points ``(rn, re)`` (m, any equal shapes): the share of the landing offsets
    ``(dn, de)`` (m, the samples that landed) that put the landing inside ``zone``.

    Returns
    -------
    numpy.ndarray
        Probabilities, the shape of ``rn``.
    """
    rn, re = np.broadcast_arrays(np.asarray(rn, float), np.asarray(re, float))
    flat_n, flat_e = rn.ravel(), re.ravel()
    m, n = flat_n.size, dn.size
    counts = np.zeros(m)
    if n == 0:
        return np.full(rn.shape, np.nan)
    step = max(1, BLOCK_PAIRS // n)
    for a in range(0, m, step):
        b = min(a + step, m)
        inside = zone.contains(flat_n[a:b, None] + dn[None, :], flat_e[a:b, None] + de[None, :])
        counts[a:b] = inside.sum(axis=1)
    return (counts / n).reshape(rn.shape)


def binomial_interval(k: int, n: int, level: float = 0.95) -> tuple[float | None, float | None]:
    """Wilson score interval of ``k`` successes in ``n`` trials (None, None for n = 0)."""
    if n == 0:
        return None, None
    from statsmodels.stats.proportion import proportion_confint

    lo, hi = proportion_confint(int(k), int(n), alpha=1.0 - level, method="wilson")
    return float(lo), float(hi)


def probability(zone: Zone, r_ne: tuple[float, float], dn: np.ndarray, de: np.ndarray) -> dict:
    """Probability of landing in ``zone`` when released at ``r_ne``, with its Wilson 95 % interval."""
    n = int(dn.size)
    k = int(zone.contains(r_ne[0] + dn, r_ne[1] + de).sum()) if n else 0
    lo, hi = binomial_interval(k, n)
    return {"p": k / n if n else None, "ci95": [lo, hi], "inside": k, "n": n,
            "interval": "Wilson score, 95 %"}


def heading_axes(heading_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (north, east) along the heading and to its right (across), for a heading in
    degrees clockwise from north."""
    h = math.radians(heading_deg)
    return np.array([math.cos(h), math.sin(h)]), np.array([-math.sin(h), math.cos(h)])


def grid_map(zone: Zone, gn: np.ndarray, ge: np.ndarray, dn: np.ndarray, de: np.ndarray) -> np.ndarray | None:
    """P on the grid ``gn`` x ``ge`` (m, ``ge`` increasing) by rows: for row ``n`` and sample ``i`` the
    release points whose landing falls inside are the east intervals where the line north = n + dn_i
    crosses the zone, shifted by -de_i; the grid points in each interval are counted with a difference
    array. Exact like :func:`probability_map` (closed intervals), O(rows x samples x edges) instead of
    O(rows x columns x samples x edges). None when the zone cannot give intervals (overlapping polygons).

    Returns
    -------
    numpy.ndarray or None
        Probabilities, shape (len(gn), len(ge)), indexed [north, east].
    """
    n = dn.size
    origins = np.column_stack([(gn[:, None] + dn[None, :]).ravel(), np.tile(de, gn.size)])
    iv = zone.line_intervals(origins, np.array([0.0, 1.0]))
    if iv is None:
        return None
    idx, t0, t1 = iv
    rows = idx // n
    diff = np.zeros((gn.size, ge.size + 1))
    np.add.at(diff, (rows, np.searchsorted(ge, t0, side="left")), 1.0)
    np.add.at(diff, (rows, np.searchsorted(ge, t1, side="right")), -1.0)
    return np.cumsum(diff[:, :-1], axis=1) / n


def _slip_exact(iv, n: int, p_min: float, s_max: float) -> float | None:
    """Slip from a sweep over the exact intervals (index, t0, t1) of the shift s along the direction
    (a sample's intervals are disjoint, so the intervals covering s count the samples inside)."""
    _, t0, t1 = iv
    count = int(np.sum((t0 <= 0.0) & (t1 >= 0.0)))
    if count / n < p_min:
        return None
    # events beyond 0: entries count at their point, exits just after theirs (closed intervals)
    pos = np.concatenate([t0[t0 > 0.0], t1[t1 >= 0.0]])
    step = np.concatenate([np.ones(int(np.sum(t0 > 0.0))), -np.ones(int(np.sum(t1 >= 0.0)))])
    order = np.lexsort((-step, pos))  # by position, entries before exits
    level = count + np.cumsum(step[order])
    drop = np.flatnonzero((level / n < p_min) & (step[order] < 0))
    return float(min(pos[order][drop[0]], s_max)) if drop.size else float(s_max)


def slip_distance(zone: Zone, r_ne, direction: np.ndarray, dn, de, p_min: float, s_max: float) -> float | None:
    """How far (m) the release may move from ``r_ne`` along the unit vector ``direction`` with
    P >= ``p_min`` all the way. Exact when the zone gives line intervals (a sweep over where each
    sample's landing line enters and leaves the zone); otherwise a scan of :data:`SLIP_SCAN` points
    out to ``s_max`` and bisection on the first step below the threshold. None when P is already
    below the threshold at ``r_ne``; ``s_max`` when it never drops within ``s_max``."""
    r = np.asarray(r_ne, float)
    iv = zone.line_intervals(np.column_stack([r[0] + dn, r[1] + de]), direction)
    if iv is not None:
        return _slip_exact(iv, dn.size, p_min, s_max)
    if probability_map(zone, r[0], r[1], dn, de) < p_min:
        return None
    s = np.linspace(0.0, s_max, SLIP_SCAN)
    p = probability_map(zone, r[0] + s * direction[0], r[1] + s * direction[1], dn, de)
    below = np.flatnonzero(p < p_min)
    if below.size == 0:
        return float(s_max)
    lo, hi = s[below[0] - 1], s[below[0]]
    while hi - lo > SLIP_TOL_M:
        mid = 0.5 * (lo + hi)
        if probability_map(zone, r[0] + mid * direction[0], r[1] + mid * direction[1], dn, de) >= p_min:
            lo = mid
        else:
            hi = mid
    return float(lo)


def slip_extents(zone: Zone, r_ne, heading_deg: float, dn, de, p_min: float, s_max: float) -> dict:
    """Slip of the release point along and across the heading before P drops below ``p_min``, m.

    ``forward``/``back`` are along the heading, ``right``/``left`` across it (right of the track);
    ``along_m`` and ``across_m`` are the totals (None when the release point itself is below the
    threshold)."""
    along, across = heading_axes(heading_deg)
    out = {k: slip_distance(zone, r_ne, v, dn, de, p_min, s_max)
           for k, v in (("forward_m", along), ("back_m", -along), ("right_m", across), ("left_m", -across))}
    ok = out["forward_m"] is not None
    out["along_m"] = out["forward_m"] + out["back_m"] if ok else None
    out["across_m"] = out["right_m"] + out["left_m"] if ok else None
    out["limited_by_scan"] = bool(ok and any(out[k] >= s_max for k in ("forward_m", "back_m", "right_m", "left_m")))
    out["scan_m"] = float(s_max)
    return out
