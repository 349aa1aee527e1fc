"""Benchmark of `diagnose`: a 1000-sample series (target <= 2 minutes on 2 cores).

The series is the wind-shear case of tests/test_diagnose.py (independent point-mass truth, noise),
sampled every 0.31 s: 1000 samples of 4 channels.
Run: .venv/bin/python benchmarks/bench_diagnose.py
"""

import sys
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from truth import scenario, truth_flight  # noqa: E402

from airdrop.diagnose.diagnosis import diagnose  # noqa: E402
from airdrop.scenario import scenario_dict, validate_data  # noqa: E402

NOISE = {"altitude_m": 2.0, "v_up_mps": 0.3, "north_m": 3.0, "east_m": 3.0}


def main():
    chans = ["altitude_m", "v_up_mps", "north_m", "east_m"]
    d = truth_flight(noise=NOISE, seed=5, wind=lambda z: (-2.0 + 4.0 * z / 3000.0, 3.0 + 12.0 * z / 3000.0), sample_dt=0.31)
    df = pd.DataFrame(d)[["time_s"] + chans].iloc[:1000]
    raw = scenario_dict(validate_data(scenario()))
    diagnose(raw, None, df.iloc[:50], ["altitude_m"], max_effects=1)  # warm the compiled kernels and workers
    t0 = time.perf_counter()
    res = diagnose(raw, None, df, chans)
    wall = time.perf_counter() - t0
    print(f"diagnose, {len(df)} samples x {len(chans)} channels: {wall:.1f} s wall (target <= 120 s), "
          f"{res['simulations']} simulations, cause {res['cause']}, effects {[e['effect'] for e in res['effects']]}, "
          f"RMSE ratio {res['gain']['rmse_ratio']:.3g}")


if __name__ == "__main__":
    main()
