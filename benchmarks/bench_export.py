"""Benchmark of the map outputs: geodetic conversion of many points (pymap3d, vectorised) and
`airdrop export` of a 100,000-sample Monte Carlo folder (synthetic landing points, real summary).

Run: .venv/bin/python benchmarks/bench_export.py   (targets: 1e6 points < 5 s; each export of 1e5 samples < 20 s;
measured on 2 busy shared cores: 4.0 s; geojson 8.0 s, kml 14.0 s, csv 3.7 s)
"""

import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from airdrop.montecarlo.statistics import cep_estimates, sigma_ellipses
from airdrop.output.export import export
from airdrop.output.geo import GeoReference


def fake_study(folder: Path, n: int, ref: GeoReference) -> None:
    rng = np.random.default_rng(0)
    north, east = rng.normal(300, 1000, n), rng.normal(0, 150, n)
    lat, lon, h = ref.to_geodetic(north, east)
    pd.DataFrame({"sample": np.arange(n), "status": "ok", "landing_north_m": north, "landing_east_m": east,
                  "landing_latitude_deg": lat, "landing_longitude_deg": lon, "landing_height_ellipsoid_m": h,
                  "miss_distance_m": np.hypot(north, east)}).to_parquet(folder / "samples.parquet")
    summary = {"scenario": "bench", "n": n, "nominal_landing": {"north_m": 0.0, "east_m": 0.0, "time_s": 300.0},
               "cep_m": cep_estimates(north, east)["empirical_m"], "ellipses": sigma_ellipses(north, east),
               "geodesy": ref.describe()}
    (folder / "summary.json").write_text(json.dumps(summary))


def main():
    ref = GeoReference(43.6, 1.44, 150.0, 49.0)
    pts = np.random.default_rng(1).normal(0, 3000, (2, 1_000_000))
    t0 = time.perf_counter()
    ref.to_geodetic(pts[0], pts[1], np.full(pts.shape[1], 1000.0))
    print(f"geodetic conversion: 1e6 points in {time.perf_counter() - t0:.2f} s")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "mc"
        folder.mkdir()
        fake_study(folder, 100_000, ref)
        for fmt in ("geojson", "kml", "csv"):
            t0 = time.perf_counter()
            export(fmt, folder, Path(tmp) / f"out.{fmt}")
            size = (Path(tmp) / f"out.{fmt}").stat().st_size / 1e6
            print(f"export {fmt}: 1e5 samples in {time.perf_counter() - t0:.2f} s, {size:.1f} MB")


if __name__ == "__main__":
    main()
