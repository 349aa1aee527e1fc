"""The diagnosis-accuracy benchmark's seeded subset, in CI (benchmarks/bench_diagnosis_accuracy.py).

Twenty cases drawn by tests/diagnosis_cases.py from the independent reference, with seeds kept apart from
development (1000-1019; the benchmark's own are 0-99; three of these, 1009, 1016 and 1019, were looked at
once their failures were known). The targets of issue 23 are 90 % whole explanations, <= 2 % false
effects on controls and >= 90 % coverage of the 95 % intervals; they are NOT met on these seeds
(measured at the second pass: 14 of 20 whole, 0 of 3 controls with an effect, 9 of 14 values covered;
the first pass: 12 of 20, 0 of 3, 10 of 13). This test is the regression floor of what the method does
now, below its measured figures by about their binomial scatter (10 of 20 whole, no control with an
effect, 50 % coverage): it fails when the method gets worse; the targets are in docs/benchmarks.md and
the open issue. Coverage is the weak figure: a 33 m north offset the first pass missed is now found
1 m off with a 0.22 m interval (the simulator and the reference differ by about 1 m in still air), and
values of effects whose form differs from the reference's (an opening's fill and overshoot) are biased
beyond their noise-only intervals.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from bench_diagnosis_accuracy import report, run_case  # noqa: E402

SEEDS = range(1000, 1020)


@pytest.mark.slow
def test_diagnosis_accuracy_on_unseen_cases():
    from joblib import Parallel, delayed

    rows = Parallel(n_jobs=2)(delayed(run_case)(s) for s in SEEDS)
    text = report(rows)
    whole = sum(r["whole"] for r in rows)
    controls = [r for r in rows if r["control"]]
    values = sum(r["values"] for r in rows)
    covered = sum(r["covered"] for r in rows)
    assert all(r["error"] is None for r in rows), text
    assert whole >= 10, text
    assert not any(r["named"] for r in controls), text
    assert values == 0 or covered >= 0.5 * values, text
