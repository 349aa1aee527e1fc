"""Benchmark of `simulate`: the paper scenario, warm, on one core; and `airdrop --help` start-up.

Run: .venv/bin/python benchmarks/bench_simulate.py   (targets: <= 20 ms per flight, --help < 1 s)
"""

import os
import statistics
import subprocess
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from airdrop.core import layout as L  # noqa: E402
from airdrop.scenario import load_scenario  # noqa: E402
from airdrop.scenario.compile import compile_scenario, run_one  # noqa: E402


def timeit(fn, repeat=30):
    fn()  # warm (JIT cache load)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def main():
    scen, base, _ = load_scenario(None)
    comp = compile_scenario(scen, base)
    f = run_one(comp)
    sim_s = f.summary[L.S_LAND_TIME]
    med_t, min_t = timeit(lambda: run_one(comp, trajectory=True))
    med_n, min_n = timeit(lambda: run_one(comp, trajectory=False))
    help_times = []
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "airdrop", "--help"], capture_output=True, check=True)
        help_times.append(time.perf_counter() - t0)
    print(f"paper scenario: {sim_s:.1f} s simulated, {int(f.summary[L.S_STEPS])} steps, {int(f.summary[L.S_RHS])} rhs evaluations")
    print(f"  with trajectory (0.1 s output): median {med_t * 1e3:.2f} ms, best {min_t * 1e3:.2f} ms  (target <= 20 ms)")
    print(f"  landing only:                   median {med_n * 1e3:.2f} ms, best {min_n * 1e3:.2f} ms")
    print(f"  throughput: {sim_s / med_n:,.0f} simulated s per wall s (RocketPy parachute flight ~2,565)")
    print(f"airdrop --help: median {statistics.median(help_times):.3f} s (target < 1 s)")


if __name__ == "__main__":
    main()
