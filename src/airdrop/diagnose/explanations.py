"""The rounds of ``diagnose``, and the comparison of whole explanations.

One round screens every candidate still in play (:func:`airdrop.diagnose.search.screen`) and
accepts the most plausible passing one (:func:`airdrop.diagnose.search.choose`), refitted jointly
with those accepted before it. Rounds go on while a candidate pays off.

A greedy search commits to its first choice. When the first effect is a flexible one (a drag
spline) it can absorb part of what two simpler effects explain together (a drag factor and an
offset per altimeter), and the offsets then no longer pay off on their own: under the AR(1)
likelihood a constant offset on a residual that is still dominated by a slow misfit counts for
few innovations. So the search is run from the best first choices of up to ``explanations``
different effects, each continued greedily, and the whole explanations are compared at the
end: the one with the best held-out RMSE, or among those within HOLDOUT_MIN_GAIN of it the most
probable (the Laplace evidence of all its parameters together against the baseline, priors and
Occam factor included).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .effects import IDENTIFIED_BY
from .priors import Priors
from .scoring import Likelihood, evidence
from .search import (
    HOLDOUT_MIN_GAIN,
    NOISE_FLOOR,
    Joint,
    choose,
    odds,
    options,
    profile_basis,
    screen,
    spec_key,
    write_values,
)


@dataclasses.dataclass
class Context:
    """What every explanation shares: the flights' residuals, priors, candidates and the baseline."""

    joint: Joint
    raws0: list
    n: int
    priors: Priors
    opts: list
    r0: np.ndarray
    chi2_0: float
    hold_0: float
    pool_threads: int
    lik0: Likelihood  # the AR(1) likelihood of the baseline's residuals r0 (round 1, whole explanations)


@dataclasses.dataclass
class Explanation:
    """The effects accepted so far on one line of the search, their parameters and their misfit."""

    accepted: list
    parts: list
    specs: list
    x: np.ndarray
    chi2: float
    hold: float
    r: np.ndarray
    tried: list
    dropped: set

    def fork(self) -> Explanation:
        return Explanation(copy.deepcopy(self.accepted), list(self.parts), list(self.specs), self.x.copy(),
                           self.chi2, self.hold, self.r, list(self.tried), set(self.dropped))


def pooled(chi2, n) -> float:
    return math.sqrt(chi2 / max(n, 1))


def context(setups, pool_threads: int) -> tuple[Context, Explanation]:
    """The shared context and the empty explanation (the scenario as given)."""
    fitters = [s.fitter for s in setups]
    joint = Joint(fitters)
    raws0 = [s.raw for s in setups]
    ranges = {}
    for f in fitters:
        for j, c in enumerate(f.channels):
            ranges[c] = max(ranges.get(c, 0.0), float(np.nanmax(f.data[:, j]) - np.nanmin(f.data[:, j])))
    r0 = joint.residuals([s.sim0 for s in setups])[0]
    chi2_0 = float(np.sum(r0 ** 2))
    ctx = Context(joint, raws0, sum(f.n for f in fitters), Priors(raws0[0], fitters[0].base, ranges),
                  options([s.catalogue for s in setups], [s.name for s in setups]), r0, chi2_0,
                  joint.holdout_rmse(raws0, [], np.zeros(0)), pool_threads,
                  Likelihood(r0, joint.labels_all, joint.n_channels))
    return ctx, Explanation([], [], [], np.zeros(0), chi2_0, ctx.hold_0, r0, [], set())


def _round_results(ctx: Context, ex: Explanation, lik, Q) -> list[dict]:
    """Screen every candidate still in play. A candidate that could not lower the misfit at all is
    dropped for the later rounds; that keeps the later rounds cheap."""
    taken = {spec_key(s) for s in ex.specs}
    in_use = {(a["effect"], a["scope_index"]) for a in ex.accepted}
    raws = write_values(ctx.raws0, ex.parts, ex.specs, ex.x)
    todo = [i for i, opt in enumerate(ctx.opts) if i not in ex.dropped and (opt.effect, opt.scope) not in in_use
            and not taken & {spec_key(s) for s in opt.specs}]  # not one whose parameters an accepted effect fits
    # the candidates are independent fits: screened side by side in threads (the flights release the GIL),
    # the most expensive (most parameters) first so that the last to finish is a cheap one. A pool of its
    # own, not the fitters' (diagnosis.diagnose_flights): a screen waits on the fitters' pool for the rows
    # of its batches, and waiting on a pool from inside it deadlocks once every worker is such a screen
    order = sorted(todo, key=lambda i: -len(ctx.opts[i].specs))
    with ThreadPoolExecutor(ctx.pool_threads) as pool:
        done = dict(zip(order, pool.map(lambda i: screen(ctx.joint, raws, ctx.opts[i], lik, ctx.priors, ex.chi2,
                                                         ex.hold, Q), order)))
    results = []
    for i in todo:  # in catalogue order: the choice among tied candidates does not depend on the threads
        if "misfit not lowered" in done[i]["refused"]:
            ex.dropped.add(i)
        results.append(done[i])
    return results


def map_score(lik, priors, specs, x, r) -> float:
    """-2 ln(likelihood x prior) up to a constant: the AR(1) deviance plus the squared prior shifts."""
    centre, sigma, _ = priors.of([(s.name, s.lo, s.hi, s.prior_centre) for s in specs])
    z = (np.asarray(x, float) - centre) / sigma
    return lik.deviance(r) + float(z @ z)


def _log_entry(rnd, r, n) -> dict:
    ev = r["evidence"]
    return {"round": rnd, "effect": r["opt"].effect, "label": r["opt"].label, "minus2_ln_bayes": ev["score"],
            "deviance_change": ev["deviance_change"], "prior_penalty": ev["prior_penalty"], "occam": ev["occam"],
            "identified": ev["identified"], "rmse_after": pooled(r["chi2"], n),
            "holdout_rmse_after": None if math.isnan(r["holdout_after"]) else r["holdout_after"],
            "passes": r["passes"], "refused": r["refused"], "at_bound": r["at_bound"],
            "identified_by": None if ev["identified"] else IDENTIFIED_BY.get(r["opt"].effect)}


def screen_round(ctx: Context, ex: Explanation, rnd: int) -> tuple[list[dict], Likelihood]:
    """Every candidate of round ``rnd`` on top of ``ex``, logged in ``ex.tried``."""
    lik = ctx.lik0 if ex.r is ctx.r0 else Likelihood(ex.r, ctx.joint.labels_all, ctx.joint.n_channels)
    Q = None
    if ex.specs:  # the accepted effects' Jacobian at their values: their linear response (search.profile_basis)
        _, _, jac_acc, _ = ctx.joint.fit(write_values(ctx.raws0, ex.parts, [], []),
                                         [dataclasses.replace(s, start=v) for s, v in zip(ex.specs, ex.x)], max_nfev=1)
        Q = profile_basis(jac_acc)
    results = _round_results(ctx, ex, lik, Q)
    ex.tried += [_log_entry(rnd, r, ctx.n) for r in results]
    return results, lik


def accept(ctx: Context, ex: Explanation, pick, lik, n_flights: int, names: list[str]) -> None:
    """Add the chosen candidate to ``ex``, refitted jointly with the effects accepted before it."""
    best, rivals = pick
    opt = best["opt"]
    new_specs = [dataclasses.replace(s, start=v) for s, v in zip(ex.specs, ex.x)] + \
        [dataclasses.replace(s, start=v) for s, v in zip(opt.specs, best["x"])]
    x_new, chi2_new, r_new = np.concatenate([ex.x, best["x"]]), best["chi2"], best["res"]
    if ex.specs:  # the chosen effect refitted jointly with the accepted ones
        x_j, chi2_j, _, r_j = ctx.joint.fit(write_values(ctx.raws0, ex.parts + opt.parts, [], []), new_specs,
                                            max_nfev=30)
        # keep the joint refit only if it is the more probable: likelihood and prior shifts of all
        # the parameters (a refit that trades an effect against another far into its prior loses)
        if chi2_j <= chi2_new and map_score(lik, ctx.priors, new_specs, x_j, r_j) <= \
                map_score(lik, ctx.priors, new_specs, x_new, r_new):
            x_new, chi2_new, r_new = x_j, chi2_j, r_j
    ex.accepted.append({
        "effect": opt.effect, "label": opt.label,
        "scope": "all flights" if opt.scope is None and n_flights > 1 else (names[opt.scope] if opt.scope is not None
                                                                              else "flight"),
        "scope_index": opt.scope,
        "spec_index": [len(ex.specs), len(ex.specs) + len(opt.specs)],
        "minus2_ln_bayes": best["evidence"]["score"], "evidence": best["evidence"],
        "rmse_before": pooled(ex.chi2, ctx.n), "rmse_after": pooled(best["chi2"], ctx.n),
        "holdout_rmse_before": ex.hold, "holdout_rmse_after": best["holdout_after"],
        "explained_share": max(0.0, 1.0 - best["chi2"] / ex.chi2) if ex.chi2 > 0 else 0.0,
        "indistinguishable_from": sorted({r["opt"].effect for r in rivals if r["opt"].effect != opt.effect}),
        "posterior_odds": odds(best, rivals), "priors": best["priors"],
    })
    ex.parts = ex.parts + opt.parts
    ex.specs = list(ex.specs) + list(opt.specs)
    ex.x, ex.chi2, ex.hold, ex.r = x_new, chi2_new, best["holdout_after"], r_new


def _say(progress, tag: str, rnd: int, results, pick, hold_before) -> None:
    if progress:
        progress(f"{tag}round {rnd}: {len(results)} candidates fitted; "
                 + (f"accepted {pick[0]['opt'].effect} ({pick[0]['opt'].label}), -2 ln B "
                    f"{pick[0]['evidence']['score']:.4g}, held-out {hold_before:.3g} -> {pick[0]['holdout_after']:.3g}"
                    if pick else "none passes; done"))


def extend(ctx: Context, ex: Explanation, first_round: int, max_effects: int, progress, tag: str, n_flights, names):
    """Greedy rounds from ``first_round`` on: add effects while one pays off."""
    for rnd in range(first_round, max_effects + 1):
        if ex.hold <= NOISE_FLOOR:
            if progress:
                progress(f"{tag}round {rnd}: the misfit left is at the noise level; done")
            return
        results, lik = screen_round(ctx, ex, rnd)
        pick = choose(results)
        _say(progress, tag, rnd, results, pick, ex.hold)
        if pick is None:
            return
        accept(ctx, ex, pick, lik, n_flights, names)


def first_choices(results: list[dict], k: int) -> list:
    """The greedy's pick of round 1 and, for up to ``k - 1`` other effects, each one's own best
    (:func:`choose` among the passing candidates of the effects not taken yet)."""
    picks, rest = [], list(results)
    while len(picks) < k:
        pick = choose(rest)
        if pick is None:
            break
        picks.append(pick)
        rest = [r for r in rest if r["opt"].effect != pick[0]["opt"].effect]
    return picks


def whole_score(ctx: Context, ex: Explanation) -> float:
    """-2 ln B of the whole explanation against the scenario as given: AR(1) deviance change, prior
    shifts of all its parameters and their Occam factor (:func:`airdrop.diagnose.scoring.evidence`)."""
    if not ex.specs:
        return 0.0
    fixed = [dataclasses.replace(s, start=v) for s, v in zip(ex.specs, ex.x)]
    _, _, jac, res = ctx.joint.fit(write_values(ctx.raws0, ex.parts, [], []), fixed, max_nfev=1)
    centre, sigma, _ = ctx.priors.of([(s.name, s.lo, s.hi, s.prior_centre) for s in ex.specs])
    return evidence(ctx.lik0, res, jac, ex.x, centre, sigma)["score"]


def compare(ctx: Context, lines: list[Explanation]) -> tuple[int, list[dict]]:
    """The chosen explanation (index) and a summary of every one compared."""
    holds = [ex.hold for ex in lines]
    scores = [whole_score(ctx, ex) for ex in lines]
    h_best = min(holds)
    eligible = [i for i, h in enumerate(holds) if h <= h_best * (1 + HOLDOUT_MIN_GAIN)]
    chosen = min(eligible, key=lambda i: (scores[i], holds[i]))
    table = []
    for i, ex in enumerate(lines):
        d = 0.5 * (scores[i] - scores[chosen])
        table.append({"effects": [f"{a['effect']} ({a['label']})" for a in ex.accepted],
                      "holdout_rmse": ex.hold, "rmse": pooled(ex.chi2, ctx.n), "minus2_ln_bayes": scores[i],
                      "odds_against_chosen": float(math.exp(-min(d, 700.0))), "chosen": i == chosen})
    return chosen, table


def search(setups, max_effects: int, progress, explanations: int, pool_threads: int):
    """Round 1, then each of the first choices continued greedily; the best whole explanation.

    Returns (context, chosen Explanation, summary table of the explanations compared)."""
    ctx, empty = context(setups, pool_threads)
    names = [s.name for s in setups]
    if empty.hold <= NOISE_FLOOR or max_effects < 1:
        if progress:
            progress("round 1: the misfit left is at the noise level; done")
        return ctx, empty, []
    results, lik = screen_round(ctx, empty, 1)
    picks = first_choices(results, max(1, explanations))
    _say(progress, "", 1, results, picks[0] if picks else None, empty.hold)
    if not picks:
        return ctx, empty, []
    lines = []
    for k, pick in enumerate(picks):
        tag = "" if len(picks) == 1 else f"explanation {k + 1} ({pick[0]['opt'].effect}): "
        ex = empty.fork()
        accept(ctx, ex, pick, lik, len(setups), names)
        extend(ctx, ex, 2, max_effects, progress, tag, len(setups), names)
        lines.append(ex)
    if len(lines) == 1:
        return ctx, lines[0], []
    chosen, table = compare(ctx, lines)
    if progress:
        progress(f"explanations compared: {'; '.join(' + '.join(t['effects']) or 'none' for t in table)}; chosen "
                 f"{chosen + 1} (held-out {lines[chosen].hold:.3g})")
    return ctx, lines[chosen], table
