"""The drop zone: a circle around the target or GeoJSON polygons, on the plan's local tangent plane.

Coordinates are (north_m, east_m) on the tangent plane at the plan's origin (see
:mod:`airdrop.plan.frame`). A zone is a union of polygons, each an outer ring with optional holes
(RFC 7946 section 3.1.6: the first ring is the exterior, the others holes); a point is inside when
it lies inside an exterior ring and inside none of that polygon's holes. The point-in-polygon
test is matplotlib's ``Path.contains_points`` (crossing-number test in compiled code), vectorised
over arrays of points; a circle is tested exactly (distance to the centre).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError

CIRCLE_VERTICES = 128  # vertices of the polygon that stands for a circle in GeoJSON and figures


@dataclass(frozen=True)
class Zone:
    """A drop zone on the local tangent plane.

    Attributes
    ----------
    kind : str
        ``circle`` or ``polygon``.
    centre_ne : tuple of float
        Circle centre (north, east), m (``circle`` only).
    radius_m : float
        Circle radius, m (``circle`` only).
    polygons : list of list of numpy.ndarray
        ``polygon`` only: per polygon its rings, each an (k, 2) array of (north, east) vertices, m;
        ring 0 is the exterior, the rest holes.
    source : str
        Where the zone came from (for the settings in plan.json).
    """

    kind: str
    centre_ne: tuple[float, float] = (0.0, 0.0)
    radius_m: float = 0.0
    polygons: list = field(default_factory=list)
    source: str = ""

    def contains(self, north_m, east_m) -> np.ndarray:
        """Boolean array: which points (north, east in m, any equal shapes) lie inside the zone."""
        n = np.asarray(north_m, dtype=float)
        e = np.asarray(east_m, dtype=float)
        if self.kind == "circle":
            return (n - self.centre_ne[0]) ** 2 + (e - self.centre_ne[1]) ** 2 <= self.radius_m ** 2
        from matplotlib.path import Path as MplPath

        pts = np.column_stack([n.ravel(), e.ravel()])
        inside = np.zeros(pts.shape[0], dtype=bool)
        for rings in self.polygons:
            lo, hi = rings[0].min(axis=0), rings[0].max(axis=0)
            cand = np.flatnonzero((pts[:, 0] >= lo[0]) & (pts[:, 0] <= hi[0]) & (pts[:, 1] >= lo[1]) & (pts[:, 1] <= hi[1]))
            if cand.size == 0:
                continue
            sub = MplPath(rings[0]).contains_points(pts[cand])
            for hole in rings[1:]:
                sub &= ~MplPath(hole).contains_points(pts[cand])
            inside[cand] |= sub
        return inside.reshape(n.shape)

    def line_intervals(self, origins: np.ndarray, direction):
        """Where lines cross the zone: for each origin o (rows of an (m, 2) array of north, east in m)
        the parameter intervals [t0, t1] (m, ``direction`` a unit vector u) with o + t u inside.

        Returns
        -------
        (index, t0, t1) : numpy arrays, or None
            One entry per interval: the origin's row and the interval's ends, m. None when the
            polygons may overlap (their bounding boxes intersect): then the union is not the sum of
            the polygons and :meth:`contains` must be used.

        Notes
        -----
        Circle: the roots of |o + t u - c|^2 = R^2. Polygons: in the frame (a, b) = (along u, across
        u) an edge A-B crosses the line b = b_o when exactly one end lies above it (half-open rule, so
        a vertex on the line is counted once), at t = a_A + (b_o - b_A)(a_B - a_A)/(b_B - b_A) - a_o;
        the crossings of all rings, sorted along the line, pair up into the inside intervals
        (even-odd rule, so holes cut them).
        """
        o = np.asarray(origins, float).reshape(-1, 2)
        u = np.asarray(direction, float)
        if self.kind == "circle":
            rel = o - np.asarray(self.centre_ne)
            b = rel @ u
            disc = b * b - (np.einsum("ij,ij->i", rel, rel) - self.radius_m ** 2)
            hit = np.flatnonzero(disc >= 0.0)
            root = np.sqrt(disc[hit])
            return hit, -b[hit] - root, -b[hit] + root
        if not self._disjoint():
            return None
        v = np.array([-u[1], u[0]])  # across the line
        edges = np.vstack([np.hstack([r, np.roll(r, -1, axis=0)]) for rings in self.polygons for r in rings])
        aa, ba = edges[:, :2] @ u, edges[:, :2] @ v
        ab, bb = edges[:, 2:] @ u, edges[:, 2:] @ v
        keep = ba != bb
        aa, ba, ab, bb = aa[keep], ba[keep], ab[keep], bb[keep]
        slope = (ab - aa) / (bb - ba)
        ao, bo = o @ u, o @ v
        idx, ts = [], []
        step = max(1, 4_000_000 // max(aa.size, 1))
        for s0 in range(0, o.shape[0], step):
            b_here = bo[s0:s0 + step, None]
            rows, cols = np.nonzero((ba[None, :] > b_here) != (bb[None, :] > b_here))
            idx.append(rows + s0)
            ts.append(aa[cols] + (bo[rows + s0] - ba[cols]) * slope[cols] - ao[rows + s0])
        idx, ts = np.concatenate(idx), np.concatenate(ts)
        order = np.lexsort((ts, idx))
        idx, ts = idx[order], ts[order]  # each origin has an even number of crossings: pairs never straddle
        return idx[0::2], ts[0::2], ts[1::2]

    def _disjoint(self) -> bool:
        """Whether the polygons' bounding boxes are pairwise disjoint (so their intervals add up)."""
        boxes = [(r[0][:, 0].min(), r[0][:, 0].max(), r[0][:, 1].min(), r[0][:, 1].max()) for r in self.polygons]
        for i, p in enumerate(boxes):
            for q in boxes[i + 1:]:
                if p[0] <= q[1] and q[0] <= p[1] and p[2] <= q[3] and q[2] <= p[3]:
                    return False
        return True

    def bounds(self) -> tuple[float, float, float, float]:
        """Bounding box (north_min, north_max, east_min, east_max), m."""
        if self.kind == "circle":
            (cn, ce), r = self.centre_ne, self.radius_m
            return cn - r, cn + r, ce - r, ce + r
        allv = np.vstack([rings[0] for rings in self.polygons])
        return float(allv[:, 0].min()), float(allv[:, 0].max()), float(allv[:, 1].min()), float(allv[:, 1].max())

    def translated(self, dn_m: float, de_m: float) -> Zone:
        """The same zone moved by (dn_m, de_m), m."""
        if self.kind == "circle":
            return Zone("circle", (self.centre_ne[0] + dn_m, self.centre_ne[1] + de_m), self.radius_m, [], self.source)
        shift = np.array([dn_m, de_m])
        return Zone("polygon", polygons=[[r + shift for r in rings] for rings in self.polygons], source=self.source)

    def rings(self) -> list[list[np.ndarray]]:
        """Polygons as rings of (north, east) vertices, closed (first vertex repeated); a circle as a
        regular polygon of :data:`CIRCLE_VERTICES` vertices."""
        if self.kind == "circle":
            a = np.linspace(0.0, 2.0 * math.pi, CIRCLE_VERTICES + 1)
            ring = np.column_stack([self.centre_ne[0] + self.radius_m * np.cos(a),
                                    self.centre_ne[1] + self.radius_m * np.sin(a)])
            return [[ring]]
        return [[_closed(r) for r in rings] for rings in self.polygons]

    def area_m2(self) -> float:
        """Area, m^2 (exterior rings minus holes)."""
        if self.kind == "circle":
            return math.pi * self.radius_m ** 2
        return float(sum(abs(shoelace(r[0])) - sum(abs(shoelace(h)) for h in r[1:]) for r in self.polygons))

    def describe(self) -> dict:
        """JSON-able description for plan.json."""
        if self.kind == "circle":
            return {"kind": "circle", "centre_north_m": self.centre_ne[0], "centre_east_m": self.centre_ne[1],
                    "radius_m": self.radius_m, "area_m2": self.area_m2(), "source": self.source}
        return {"kind": "polygon", "polygons": len(self.polygons), "vertices": int(sum(len(r) for p in self.polygons for r in p)),
                "area_m2": self.area_m2(), "bounds_ne_m": list(self.bounds()), "source": self.source}


def shoelace(ring: np.ndarray) -> float:
    """Signed area (m^2) of a ring of (north, east) vertices (shoelace formula)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _closed(ring: np.ndarray) -> np.ndarray:
    return ring if np.array_equal(ring[0], ring[-1]) else np.vstack([ring, ring[:1]])


def circle(centre_ne: tuple[float, float], radius_m: float) -> Zone:
    """A circular zone of ``radius_m`` (m, > 0) around ``centre_ne`` (north, east in m)."""
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise InputError(f"--radius {radius_m:g}: must be a positive number of metres")
    return Zone("circle", (float(centre_ne[0]), float(centre_ne[1])), float(radius_m), [], f"circle of {radius_m:g} m around the target")


# ----------------------------------------------------------------------------- GeoJSON
def _geometries(obj, where: str) -> list[dict]:
    """The Polygon / MultiPolygon geometries of a GeoJSON object (Feature, FeatureCollection, geometry)."""
    if not isinstance(obj, dict) or "type" not in obj:
        raise InputError(f"{where}: not a GeoJSON object (no 'type')")
    kind = obj["type"]
    if kind == "FeatureCollection":
        feats = obj.get("features")
        if not isinstance(feats, list):
            raise InputError(f"{where}: a FeatureCollection needs a 'features' list")
        return [g for i, f in enumerate(feats) for g in _geometries(f, f"{where} features[{i}]")]
    if kind == "Feature":
        if obj.get("geometry") is None:
            raise InputError(f"{where}: a Feature without geometry")
        return _geometries(obj["geometry"], where)
    if kind == "GeometryCollection":
        return [g for i, sub in enumerate(obj.get("geometries") or []) for g in _geometries(sub, f"{where} geometries[{i}]")]
    if kind in ("Polygon", "MultiPolygon"):
        return [obj]
    raise InputError(f"{where}: geometry type {kind}: a drop zone must be a Polygon or MultiPolygon")


def _ring(coords, where: str) -> np.ndarray:
    try:
        arr = np.array([[float(c[0]), float(c[1])] for c in coords])
    except (TypeError, ValueError, IndexError):
        raise InputError(f"{where}: a ring must be a list of [longitude, latitude] positions") from None
    if arr.shape[0] < 4 or not np.all(np.isfinite(arr)):
        raise InputError(f"{where}: a linear ring needs at least 4 finite positions (RFC 7946 3.1.6)")
    if np.any(np.abs(arr[:, 1]) > 90) or np.any(arr[:, 0] < -180) or np.any(arr[:, 0] > 360):
        raise InputError(f"{where}: positions must be [longitude, latitude] in degrees (RFC 7946 order)")
    return arr


def read_geojson(path: str | Path, to_ne) -> Zone:
    """Read a drop zone from a GeoJSON file.

    Parameters
    ----------
    path : path
        GeoJSON file holding Polygon / MultiPolygon geometries (in a Feature, FeatureCollection,
        GeometryCollection or bare); positions are [longitude, latitude] (RFC 7946).
    to_ne : callable
        ``to_ne(lat_deg, lon_deg) -> (north_m, east_m)`` arrays: the plan frame's projection.

    Returns
    -------
    Zone
        The union of the polygons, in (north, east) metres.
    """
    path = Path(path)
    where = f"--zone {path}"
    if not path.is_file():
        raise InputError(f"{where}: file not found")
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{where}: not valid JSON ({exc})") from None
    polygons = []
    for g in _geometries(obj, where):
        coords = g.get("coordinates")
        parts = [coords] if g["type"] == "Polygon" else coords
        if not isinstance(parts, list) or not parts:
            raise InputError(f"{where}: {g['type']} without coordinates")
        for poly in parts:
            if not isinstance(poly, list) or not poly:
                raise InputError(f"{where}: a polygon must be a list of rings")
            rings = []
            for ring in poly:
                lonlat = _ring(ring, where)
                n, e = to_ne(lonlat[:, 1], lonlat[:, 0])
                rings.append(np.column_stack([np.asarray(n, float), np.asarray(e, float)]))
            polygons.append(rings)
    if not polygons:
        raise InputError(f"{where}: no Polygon or MultiPolygon in the file")
    return Zone("polygon", polygons=polygons, source=str(path))
