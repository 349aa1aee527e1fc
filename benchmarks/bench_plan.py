"""Benchmark of `plan` on the paper scenario, translation route (not a test).

Run: .venv/bin/python benchmarks/bench_plan.py [--jobs 2] [-n 1000] [--grid 100]

The README's plan: the paper scenario under a 6 m/s southerly forecast with its dispersions (the
wind ones re-centred on the forecast as its error), a target 2 km downwind, a 500 m circle,
1000 samples and a 100 x 100 window grid at --jobs 2. Because the scenario disperses the wind, the
plan flies two clouds (with and without the wind error): 2000 flights. Measured:

1. The CLI end to end in a fresh process (numba cache warm on disk).
2. In-process, workers already started (second call): total, flying and window times.
3. The same without the wind error (one cloud, 1000 flights): the issue's "1000 samples".
Target: <= 10 s wall.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FORECAST = ["--set", "environment.wind.speed_mps=6", "--set", "environment.wind.from_deg=180",
            "--set", "dispersions.environment.wind.speed_mps={truncated_normal: {sigma: 0.75, low: 0}}",
            "--set", "dispersions.environment.wind.from_deg={normal: {sigma: 7}}"]


def cli(args: list[str]) -> dict:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "airdrop", *args], capture_output=True, text=True)
    return {"wall_s": time.perf_counter() - t0, "rc": r.returncode, "stdout": r.stdout.strip(), "stderr": r.stderr[-800:]}


def in_process(n: int, jobs: int, grid: int, overrides: list[str], wind_error: bool = True) -> dict:
    import yaml

    from airdrop.plan.job import PlanOptions, run_plan

    sets = [overrides[i + 1] for i in range(0, len(overrides), 2)]
    with tempfile.TemporaryDirectory() as tmp:
        scen = ROOT / "scenarios" / "paper_airdrop.yaml"
        if not wind_error:  # the scenario without its wind dispersions: one cloud
            data = yaml.safe_load(scen.read_text())
            data["dispersions"] = {k: v for k, v in data["dispersions"].items() if not k.startswith("environment.wind.")}
            scen = Path(tmp) / "no_wind_error.yaml"
            scen.write_text(yaml.safe_dump(data))
            sets = sets[:2]
        runs = []
        for k in range(2):  # the first starts the loky workers
            res = run_plan(PlanOptions(out=Path(tmp) / f"o{k}", scenario=scen,
                                       overrides=sets, target_ne=(2000.0, 0.0), radius_m=500.0, n=n, seed=1,
                                       jobs=jobs, cells=grid))
            runs.append(res["_run"])
    return {"first": runs[0], "warm": runs[1], "p": res["probability"]["p"]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("-n", type=int, default=1000)
    ap.add_argument("--grid", type=int, default=100)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        args = ["plan", str(ROOT / "scenarios" / "paper_airdrop.yaml"), "--target-ne=2000,0", "--radius", "500",
                "-n", str(a.n), "--seed", "1", "--jobs", str(a.jobs), "--grid", str(a.grid), "--out", f"{tmp}/p", *FORECAST]
        r = cli(args)
        print(f"CLI end to end, fresh process, {a.n} samples x 2 clouds, {a.grid}x{a.grid} grid, --jobs {a.jobs}: "
              f"{r['wall_s']:.2f} s (rc {r['rc']})\n  {r['stdout'] or r['stderr']}")
    w = in_process(a.n, a.jobs, a.grid, FORECAST)
    ww = w["warm"]
    print(f"in-process, workers started, 2 clouds: {ww['wall_s']:.2f} s (flying {ww['flying_s']:.2f} + "
          f"{ww['flying_without_wind_error_s']:.2f} s, window {ww['window_s']:.2f} s, outputs {ww['outputs_s']:.2f} s; "
          f"first call {w['first']['wall_s']:.2f} s); P = {w['p']:.3f}")
    w1 = in_process(a.n, a.jobs, a.grid, FORECAST, wind_error=False)
    print(f"in-process, one cloud of {a.n} (no wind dispersions: no wind error): {w1['warm']['wall_s']:.2f} s "
          f"(flying {w1['warm']['flying_s']:.2f} s, window {w1['warm']['window_s']:.2f} s)")


if __name__ == "__main__":
    main()
