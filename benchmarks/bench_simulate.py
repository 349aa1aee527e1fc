"""Benchmark of `simulate`: the paper scenario, warm, on one core; `airdrop --help` start-up; and
the first run of a new install.

Run: .venv/bin/python benchmarks/bench_simulate.py [--no-cold]
(targets: <= 20 ms per flight, --help < 1 s, the first command after install as fast as later ones)

The cold rows give each run an empty numba cache of its own (NUMBA_CACHE_DIR), which is what a
fresh clone has: first the command alone (it compiles the kernels, what a new install without the
warm-up pays), then `python -m airdrop.warmup` (what `make install` runs once) followed by the
command, in fresh processes. They take a minute or two.
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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


def fresh_run(args: list[str], cache_dir: Path) -> float:
    """Wall time (s) of ``python -m ARGS`` in a fresh process with the numba cache in ``cache_dir``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", *args], capture_output=True, check=True, env=env)
    return time.perf_counter() - t0


def cold_runs() -> list[str]:
    """First `simulate` and first 1000-sample `montecarlo` of a new install, without and with the warm-up."""
    tmp = Path(tempfile.mkdtemp(prefix="bench_cold_"))
    commands = {"simulate": ["airdrop", "simulate", "--out", str(tmp / "sim"), "--overwrite"],
                "montecarlo -n 1000 --jobs 2": ["airdrop", "montecarlo", "-n", "1000", "--jobs", "2", "-q",
                                                "--overwrite", "--out", str(tmp / "mc")]}
    lines = []
    try:
        for name, cmd in commands.items():
            cold = fresh_run(cmd, tmp / f"cache_cold_{len(lines)}")
            cache = tmp / f"cache_warm_{len(lines)}"
            warm_up = fresh_run(["airdrop.warmup"], cache)
            first = fresh_run(cmd, cache)
            lines.append(f"first {name}: {cold:.1f} s with an empty cache; after the install-time warm-up "
                         f"({warm_up:.1f} s, once) {first:.2f} s")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--no-cold", action="store_true", help="skip the first-run rows (they compile the kernels)")
    args = ap.parse_args()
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
    if not args.no_cold:
        for line in cold_runs():
            print(line)
    print(f"load average {os.getloadavg()[0]:.2f} (2-core machine shared with other jobs: figures are pessimistic)")
    elastic_main()
    balloon_main()


def elastic_main():
    """The paper flight with an elastic main riser (issue 12: target <= 40 ms warm on one core)."""
    from pathlib import Path

    import yaml

    import airdrop
    from airdrop.scenario import validate_data

    data = yaml.safe_load((Path(airdrop.__file__).parent / "data" / "paper_airdrop.yaml").read_text())
    data.pop("dispersions", None)
    data.pop("correlations", None)
    main = next(c for c in data["parachutes"] if c["name"] == "main")
    # plausible: a 200 kg canopy with its lines, rated 1.3 MN at 25 % strain, attached at the tail
    main["riser"] = {"model": "elastic", "canopy_mass_kg": 200.0, "rated_load_n": 1.3e6, "strain_at_rated": 0.25,
                     "damping_ratio": 0.1, "attach_offset_m": 3.0, "ejection_speed_mps": 10.0, "pack_drag_area_m2": 5.0}
    comp = compile_scenario(validate_data(data))
    f = run_one(comp)
    med, best = timeit(lambda: run_one(comp, trajectory=True))
    print(f"paper scenario, elastic main: {int(f.summary[L.S_STEPS])} steps, {int(f.summary[L.S_RHS])} rhs evaluations; "
          f"median {med * 1e3:.2f} ms, best {best * 1e3:.2f} ms (target <= 40 ms)")


def balloon_main():
    """The EOSS balloon descents as imported (issue 26: target <= 10 ms and <= 25,000 rhs evaluations each):
    the method the importer writes (``rosenbrock``: ROS34PW2 throughout) and method ``auto`` for comparison."""
    from airdrop.importers import run_import

    folder = Path(__file__).resolve().parents[1] / "validation" / "data" / "balloon_eoss"
    tmp = Path(tempfile.mkdtemp(prefix="bench_balloon_"))
    try:
        for name in ("EOSS-324-22", "EOSS-325-22"):
            run_import("eoss", folder / f"{name}.csv", tmp / name)
            scen, base, _ = load_scenario(tmp / name / "scenario.yaml", None)
            comp = compile_scenario(scen, base)
            for label, method in ((f"as imported ({scen.solver.method})", None), ("method auto", 0.0)):
                if method is not None:
                    comp.opts = comp.opts.copy()
                    comp.opts[L.O_METHOD] = method
                s = run_one(comp, trajectory=False).summary
                med, best = timeit(lambda: run_one(comp, trajectory=False), repeat=5)
                print(f"{name} {label}: {s[L.S_LAND_TIME]:.0f} s simulated, {int(s[L.S_STEPS])} steps "
                      f"({int(s[L.S_REJECTED])} rejected), {int(s[L.S_RHS])} rhs evaluations; landing only median "
                      f"{med * 1e3:.1f} ms, best {best * 1e3:.1f} ms (target <= 10 ms, <= 25,000 rhs evaluations)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
