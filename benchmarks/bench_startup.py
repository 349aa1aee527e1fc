"""Start-up of a fresh ``airdrop`` process (issue 26 item 3: the first flight within 0.7 s).

Run: .venv/bin/python benchmarks/bench_startup.py [--repeat 5]

Each row is the best of ``--repeat`` fresh processes, wall and CPU (user + sys of the child): on a
shared machine the wall time is inflated by the other load, the CPU time much less so.

* ``import airdrop.cli``: what every command pays before it parses its arguments;
* first flight: ``airdrop.cli`` imported, the packaged scenario loaded and compiled, one flight flown
  (the kernels loaded from numba's cache), timed from the spawn to the flight's end;
* ``airdrop simulate`` and ``airdrop montecarlo -n 10 --jobs 2``: the whole commands, their results
  written (``-q``).

For where the time goes: ``python -X importtime -c 'import airdrop.cli'`` and the same on
``-m airdrop simulate --out DIR --overwrite -q``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FIRST_FLIGHT = """
import os, time
import airdrop.cli
from airdrop.scenario import load_scenario
from airdrop.scenario.compile import compile_scenario, run_one
s, b, _ = load_scenario(None)
run_one(compile_scenario(s, b))
t = os.times()
print(time.time(), t.user + t.system)
"""


def _child_cpu(before: os.times_result) -> float:
    after = os.times()
    return (after.children_user - before.children_user) + (after.children_system - before.children_system)


def command(args: list[str]) -> tuple[float, float]:
    """(wall s, CPU s) of ``python ARGS`` in a fresh process."""
    before = os.times()
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *args], check=True, capture_output=True)
    return time.perf_counter() - t0, _child_cpu(before)


def first_flight() -> tuple[float, float]:
    """(wall s from the spawn to the end of the first flight, the child's CPU s by then)."""
    t0 = time.time()
    r = subprocess.run([sys.executable, "-c", FIRST_FLIGHT], check=True, capture_output=True, text=True)
    t_end, cpu = map(float, r.stdout.split())
    return t_end - t0, cpu


def best(fn, repeat: int) -> str:
    runs = [fn() for _ in range(repeat)]
    return f"wall {min(w for w, _ in runs):.2f} s, CPU {min(c for _, c in runs):.2f} s"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5, help="fresh processes per row (best of)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_startup_"))
    rows = {
        "import airdrop.cli": lambda: command(["-c", "import airdrop.cli"]),
        "first flight (cli imported, scenario compiled, one flight)": first_flight,
        "airdrop simulate -q": lambda: command(["-m", "airdrop", "simulate", "--out", str(tmp / "sim"),
                                                "--overwrite", "-q"]),
        "airdrop montecarlo -n 10 --jobs 2 -q": lambda: command(["-m", "airdrop", "montecarlo", "-n", "10", "--jobs",
                                                                 "2", "--out", str(tmp / "mc"), "--overwrite",
                                                                 "-q"]),
    }
    command(["-c", "import airdrop.cli"])  # the file system cache warm
    for name, fn in rows.items():
        print(f"{name}: {best(fn, args.repeat)} (best of {args.repeat})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
