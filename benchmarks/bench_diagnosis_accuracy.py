"""Diagnosis accuracy on seeded random cases it has never seen (issue 23).

Every case is drawn by tests/diagnosis_cases.py from the independent point-mass reference
(tests/truth.py): 0, 1 or 2 hidden effects from the whole catalogue (sensor faults, drag area and
drag laws, openings, apparent mass, wind, atmosphere, mass, vertical air), magnitudes over their
plausible ranges, random channel subsets and sampling rates, white and AR(1) noise, one or two
flights, simple drops and the paper's staged sequence. ``diagnose`` is run on each as a user would
(the scenario they would write, the data, nothing else) and scored:

- whole explanation: the accepted effects are the hidden ones, each possibly replaced by a member of
  its equivalence group on these channels (``diagnosis_cases.EQUIVALENT``);
- false effects on controls: any effect accepted where none is hidden;
- coverage: each hidden value (reported under its parameter path) inside the reported 95 % interval;
- the confusion matrix of hidden effect -> named effect (``-`` : not named / nothing hidden);
- time per case.

Run: .venv/bin/python benchmarks/bench_diagnosis_accuracy.py [--cases 100] [--first 0] [--jobs 2]
         [--out results/diagnosis_accuracy.jsonl]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def run_case(seed: int) -> dict:
    """Draw case ``seed``, diagnose it, return its scored record (JSON-ready)."""
    from diagnosis_cases import draw_case

    from airdrop.diagnose.diagnosis import diagnose_flights
    from airdrop.scenario import scenario_dict, validate_data

    try:
        case = draw_case(seed)
    except Exception as exc:  # noqa: BLE001 - a case the generator cannot draw is skipped, and said
        return {"seed": seed, "error": f"generator: {type(exc).__name__}: {exc}", "skipped": True}
    flights = [(scenario_dict(validate_data(s)), None, df, name) for s, df, name in case.flights]
    t0 = time.perf_counter()
    try:
        res = diagnose_flights(flights, list(case.channels))
        err = None
    except Exception as exc:  # noqa: BLE001 - a crash is a wrong answer, recorded, not a stopped benchmark
        res, err = None, f"{type(exc).__name__}: {exc}"
    wall = time.perf_counter() - t0
    return score(case, res, err, wall)


def _named(res: dict | None) -> list[dict]:
    if res is None:
        return []
    return [{"effect": a["effect"], "scope": a.get("scope"), "parameters": a.get("parameters", {})}
            for a in res.get("effects", [])]


def score(case, res, err, wall) -> dict:
    """Whole-explanation verdict, the confusion pairs and the coverage of one case."""
    from diagnosis_cases import equivalent

    hidden = [h.effect for h in case.hidden]
    named = _named(res)
    left = list(case.hidden)
    pairs, extra = [], []
    for a in named:  # a named effect counts for a hidden one if it is that one or in its equivalence group
        hit = next((h for h in left if h.effect == a["effect"]), None)
        if hit is None:
            hit = next((h for h in left if equivalent(h.effect, a["effect"], case.channels, h)), None)
        if hit is None:
            extra.append(a["effect"])
            pairs.append(("-", a["effect"]))
        else:
            left.remove(hit)
            pairs.append((hit.effect, a["effect"]))
    pairs += [(h.effect, "-") for h in left]
    whole = err is None and not left and not extra
    covered, values = 0, 0
    for h in case.hidden:
        for path, truth in h.truth.items():
            key = path if h.flight is None or len(case.flights) == 1 else f"{path}@{h.flight}"
            p = next((a["parameters"][key] for a in named if key in a["parameters"]), None)
            if p is None:
                continue  # not named: counted against the whole explanation, not the coverage
            values += 1
            lo, hi = p.get("ci95", [math.nan, math.nan])
            covered += int(lo <= truth <= hi)
    return {"seed": case.seed, "family": case.family, "flights": len(case.flights), "channels": case.channels,
            "hidden": hidden, "hidden_detail": [h.detail for h in case.hidden],
            "named": [a["effect"] for a in named], "pairs": pairs, "whole": whole, "control": not hidden,
            "false_effects": extra, "values": values, "covered": covered, "wall_s": wall, "error": err}


def report(rows: list[dict]) -> str:
    skipped = [r["seed"] for r in rows if r.get("skipped")]
    rows = [r for r in rows if not r.get("skipped")]
    n = len(rows)
    whole = sum(r["whole"] for r in rows)
    ctrl = [r for r in rows if r["control"]]
    false_ctrl = sum(bool(r["named"]) for r in ctrl)
    vals = sum(r["values"] for r in rows)
    cov = sum(r["covered"] for r in rows)
    conf = Counter(tuple(p) for r in rows for p in r["pairs"])
    truths = sorted({p[0] for p in conf}, key=lambda s: (s == "-", s))
    guesses = sorted({p[1] for p in conf}, key=lambda s: (s == "-", s))
    w = max(len(s) for s in truths + guesses + ["hidden \\ named"]) + 1
    lines = [f"{n} cases ({len(ctrl)} controls): whole explanations {whole}/{n} = {whole / max(n, 1):.1%}; "
             f"false effects on controls {false_ctrl}/{len(ctrl)} = {false_ctrl / max(len(ctrl), 1):.1%}; "
             f"truth inside the 95 % interval {cov}/{vals} = {cov / max(vals, 1):.1%}; "
             f"slowest case {max(r['wall_s'] for r in rows):.1f} s, median "
             f"{sorted(r['wall_s'] for r in rows)[n // 2]:.1f} s; errors {sum(r['error'] is not None for r in rows)}",
             "", "confusion (rows: hidden effect, columns: named effect; '-' none):",
             "hidden \\ named".ljust(w) + "".join(g[:9].rjust(10) for g in guesses)]
    for t in truths:
        lines.append(t.ljust(w) + "".join(str(conf.get((t, g), "")).rjust(10) for g in guesses))
    by_family = Counter((r["family"], r["whole"]) for r in rows)
    lines.append("")
    lines.append("by family: " + ", ".join(f"{f} {by_family[(f, True)]}/{by_family[(f, True)] + by_family[(f, False)]}"
                                            for f in sorted({r['family'] for r in rows})))
    wrong = [r for r in rows if not r["whole"]]
    if wrong:
        lines.append("wrong: " + "; ".join(f"{r['seed']}: {r['hidden_detail'] or 'none'} -> {r['named'] or 'none'}"
                                           + (f" ({r['error']})" if r["error"] else "") for r in wrong))
    if skipped:
        lines.append(f"not drawn (generator error): seeds {skipped}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=100)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "diagnosis_accuracy.jsonl")
    args = ap.parse_args(argv)
    from joblib import Parallel, delayed

    seeds = list(range(args.first, args.first + args.cases))
    rows = []
    args.out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with open(args.out, "w") as fh:
        for row in Parallel(n_jobs=args.jobs, return_as="generator")(delayed(run_case)(s) for s in seeds):
            rows.append(row)
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            if row.get("skipped"):
                print(f"case {row['seed']}: not drawn ({row['error']})", file=sys.stderr, flush=True)
                continue
            print(f"[{time.perf_counter() - t0:6.0f} s] case {row['seed']}: {row['hidden_detail'] or 'none'} -> "
                  f"{row['named'] or 'none'} {'ok' if row['whole'] else 'WRONG'} ({row['wall_s']:.1f} s)",
                  file=sys.stderr, flush=True)
    print(report(sorted(rows, key=lambda r: r["seed"])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
