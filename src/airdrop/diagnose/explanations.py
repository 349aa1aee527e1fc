"""Whole explanations: a stepwise search with removals and swaps, scored by one number.

An *explanation* is a set of effects with their parameters fitted jointly. Its score is the
Laplace evidence of all its parameters together against the scenario as given,

    S = Delta(-2 ln L) + z^T z + ln det(I + S F S) + sum of the effects' prior penalties,

with the likelihood of its own residuals (:mod:`airdrop.diagnose.scoring`): lower is more
probable, and the posterior probability of an explanation among those visited is proportional to
``exp(-S / 2)`` (Kass & Raftery 1995; equal prior odds of explanations besides the effects' own).

The search (Efroymson's stepwise regression with swaps, as in best-subset heuristics: Miller,
Subset Selection in Regression, 2002, ch. 3):

1. while the residuals are not at the noise (:func:`at_noise`: every stage and altitude band of
   every channel), every candidate is screened on top of the explanation so far
   (:func:`airdrop.diagnose.search.screen`) and the most probable passing ones are added, each
   refitted jointly with the others; a beam of the ``beam_width`` most probable explanations is
   carried from round to round (an effect that needs a partner to be plausible is found on the
   line that holds the partner);
2. after each addition the explanation is revisited: each effect is taken out (kept only with very
   strong evidence given the others) and swapped for each of the most probable other candidates
   (kept where the score improves), until nothing changes. A look-alike that won an early round
   (an altimeter lag for an offset) is thus replaced once the rest of the explanation is in.

Explanations whose fits differ by less than ``equivalent_max_deviance`` are equivalent: the data
cannot separate them; the priors (in ``S``) choose and the others are reported with the
measurement that would separate them.
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .criteria import value
from .effects import IDENTIFIED_BY
from .priors import Priors
from .scoring import Likelihood, evidence
from .search import (
    Joint,
    at_bound,
    held_share,
    odds_against,
    options,
    prior_penalty,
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
    held_0: np.ndarray
    pool_threads: int
    lik0: Likelihood  # the likelihood against the baseline's residuals r0
    segments: list  # (flight, channel, where, entry mask) for the at-noise test and the misfit left
    visited: dict = dataclasses.field(default_factory=dict)  # frozenset of option indices -> Explanation
    screens: dict = dataclasses.field(default_factory=dict)  # option index -> its latest screen result
    first_screens: dict = dataclasses.field(default_factory=dict)  # option index -> its screen on the baseline
    tried: list = dataclasses.field(default_factory=list)
    dropped: set = dataclasses.field(default_factory=set)
    swaps: int = 3


@dataclasses.dataclass
class Explanation:
    """A set of effects (option indices, in the order they entered), their joint fit and its score."""

    members: list
    specs: list
    x: np.ndarray
    chi2: float
    r: np.ndarray
    held: np.ndarray  # held-out residuals (fitted entries zero)
    score: float
    deviance: float
    valid: bool = True
    why_invalid: str = ""

    @property
    def key(self) -> frozenset:
        return frozenset(self.members)


def pooled(chi2, n) -> float:
    return math.sqrt(chi2 / max(n, 1))


def _segments(setups, joint: Joint) -> list:
    """Entry masks of the full residual vector by flight, channel and stage, and by altitude band."""
    out, off = [], 0
    for s in setups:
        f = s.fitter
        rows, cols = np.nonzero(f.mask)
        m = rows.size
        for j, ch in enumerate(f.channels):
            sel_c = cols == j
            for st in dict.fromkeys(f.stages[rows[sel_c]]):
                sel = np.zeros(joint.labels_all.size, bool)
                sel[off:off + m] = sel_c & (f.stages[rows] == st)
                out.append((s.name, ch, f"stage {st}", sel))
            alt = f.altitude[rows]
            fin = sel_c & np.isfinite(alt)
            if fin.sum() >= 5 * value("at_noise_min_points"):
                edges = np.quantile(alt[fin], np.linspace(0, 1, 6))
                for a, b in zip(edges[:-1], edges[1:]):
                    sel = np.zeros(joint.labels_all.size, bool)
                    sel[off:off + m] = fin & (alt >= a) & (alt <= b)
                    out.append((s.name, ch, f"altitude {a:.0f}-{b:.0f} m", sel))
        off += m
    return out


def misfit_left(ctx: Context, r: np.ndarray) -> list[dict]:
    """Every segment (flight, channel, stage or altitude band) with its RMS in noise sigmas and its share of
    the misfit, worst first."""
    total = float(np.sum(r ** 2)) or 1.0
    out = []
    for flight, ch, where, sel in ctx.segments:
        n = int(sel.sum())
        if n < value("at_noise_min_points"):
            continue
        rs = r[sel]
        rms = float(math.sqrt(np.mean(rs ** 2)))
        out.append({"flight": flight, "channel": ch, "where": where, "n": n,
                    "rms_noise_sigmas": rms, "bias_noise_sigmas": float(np.mean(rs)),
                    "share_of_misfit": float(np.sum(rs ** 2)) / total, "above_noise": rms > noise_rms_limit(n)})
    return sorted(out, key=lambda d: -d["rms_noise_sigmas"])


def noise_rms_limit(n: int) -> float:
    """The RMS (noise sigmas) above which ``n`` residuals are not noise: ``at_noise_rms``, or the 99.9 %
    point of the RMS of ``n`` unit Gaussians where that is higher (a short segment scatters more)."""
    from scipy.stats import chi2

    return max(value("at_noise_rms"), math.sqrt(float(chi2.ppf(0.999, n)) / n))


def at_noise(ctx: Context, r: np.ndarray) -> bool:
    """True when no segment's residuals are above the noise (:func:`noise_rms_limit`)."""
    return not any(d["above_noise"] for d in misfit_left(ctx, r))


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
    lik0 = Likelihood(r0, joint.labels_all, joint.n_channels)
    held_0 = joint.holdout_residuals(raws0, [], np.zeros(0))
    ctx = Context(joint, raws0, sum(f.n for f in fitters), Priors(raws0[0], fitters[0].base, ranges),
                  options([s.catalogue for s in setups], [s.name for s in setups]), r0, chi2_0, held_0,
                  pool_threads, lik0, _segments(setups, joint))
    empty = Explanation([], [], np.zeros(0), chi2_0, r0, held_0, 0.0, lik0.d0)
    ctx.visited[empty.key] = empty
    return ctx, empty


# ----------------------------------------------------------------------------- fitting an explanation
def _specs_of(ctx: Context, members: list, starts: dict) -> list:
    specs = []
    for i in members:
        for s in ctx.opts[i].specs:
            specs.append(dataclasses.replace(s, start=starts.get(spec_key(s), s.start)))
    return specs


def _parts_of(ctx: Context, members: list) -> list:
    return [p for i in members for p in ctx.opts[i].parts]


def whole_score(ctx: Context, members, specs, x, r, jac) -> tuple[float, float]:
    """(S, deviance) of an explanation against the scenario as given (module docstring)."""
    if not specs:
        return 0.0, ctx.lik0.d0
    centre, sigma, _ = ctx.priors.of([(s.name, s.lo, s.hi, s.prior_centre) for s in specs])
    ev = evidence(ctx.lik0, r, jac, x, centre, sigma)
    return ev["score"] + sum(prior_penalty(ctx.opts[i].effect) for i in members), ctx.lik0.d0 + ev["deviance_change"]


def fit_explanation(ctx: Context, members: list, starts: dict, max_nfev: int = 40, held: bool = False) -> Explanation:
    """The effects ``members`` fitted jointly from ``starts`` ({spec key: value}), scored (memoised by set).

    ``held``: where the joint fit leaves the plausible region (an effect compensating one not yet in the
    explanation: one altimeter's offset taking the other's), the explanation at ``starts`` themselves
    (each effect as fitted with the others held) is taken instead, when that is plausible.
    """
    key = frozenset(members)
    if key in ctx.visited:
        return ctx.visited[key]
    specs = _specs_of(ctx, members, starts)
    raws = write_values(ctx.raws0, _parts_of(ctx, members), [], [])
    x, _, jac, r = ctx.joint.fit(raws, specs, max_nfev=max_nfev)
    ex = _scored(ctx, members, specs, raws, x, jac, r)
    if not ex.valid and held:
        _, _, jac0, r0 = ctx.joint.fit(raws, specs, max_nfev=1)  # evaluated at the starts, no step
        at_starts = _scored(ctx, members, specs, raws, np.array([s.start for s in specs]), jac0, r0)
        if at_starts.valid:
            ex = at_starts
    ctx.visited[key] = ex
    return ex


def _scored(ctx: Context, members, specs, raws, x, jac, r) -> Explanation:
    """An explanation at values ``x`` (residuals ``r``, Jacobian ``jac``): its score, held-out residuals and
    whether its values are plausible and inside their boxes."""
    score, dev = whole_score(ctx, members, specs, x, r, jac)
    held = ctx.joint.held_out(raws, specs, x, jac, r)
    ex = Explanation(list(members), specs, x, float(np.sum(r ** 2)), r, held, score, dev)
    centre, sigma, _ = ctx.priors.of([(s.name, s.lo, s.hi, s.prior_centre) for s in specs])
    z = np.abs((x - centre) / sigma)
    bound = [spec_key(s) for s, v in zip(specs, x) if at_bound(s, v)]
    if z.size and z.max() > value("plausible_max_prior_sigmas"):
        ex.valid, ex.why_invalid = False, "implausible"
    elif bound:
        ex.valid, ex.why_invalid = False, "at_bound"
    return ex


def _starts(ex: Explanation, extra: dict | None = None) -> dict:
    out = {spec_key(s): float(v) for s, v in zip(ex.specs, ex.x)}
    out.update(extra or {})
    return out


def _screen_starts(ctx: Context, i: int) -> dict:
    r = ctx.screens.get(i)
    return {} if r is None else {spec_key(s): float(v) for s, v in zip(r["opt"].specs, r["x"])}


# ----------------------------------------------------------------------------- a round of screening
def _log_entry(rnd, r, n) -> dict:
    ev = r["evidence"]
    return {"round": rnd, "effect": r["opt"].effect, "label": r["opt"].label, "minus2_ln_bayes": ev["score"],
            "deviance_change": ev["deviance_change"], "prior_penalty": ev["prior_penalty"], "occam": ev["occam"],
            "identified": ev["identified"], "rmse_after": pooled(r["chi2"], n),
            "holdout_gain": None if math.isnan(r["holdout_gain"]) else r["holdout_gain"],
            "holdout_z": None if math.isnan(r["holdout_z"]) else r["holdout_z"],
            "holdout_blind": r.get("holdout_blind", False),
            "halves_z": None if math.isnan(r["halves_z"]) else r["halves_z"],
            "max_prior_sigmas": r["max_prior_sigmas"], "explained_share": r["explained_share"],
            "passes": r["passes"], "refused": r["refused"], "at_bound": r["at_bound"],
            "identified_by": None if ev["identified"] else IDENTIFIED_BY.get(r["opt"].effect)}


def screen_round(ctx: Context, ex: Explanation, rnd: int) -> list[dict]:
    """Every candidate not in ``ex`` screened on top of it (side by side in threads), logged."""
    taken = {spec_key(s) for s in ex.specs}
    in_use = {(ctx.opts[i].effect, ctx.opts[i].scope) for i in ex.members}
    raws = write_values(ctx.raws0, _parts_of(ctx, ex.members), ex.specs, ex.x)
    lik = ctx.lik0 if not ex.members else Likelihood(ex.r, ctx.joint.labels_all, ctx.joint.n_channels)
    Q = None
    if ex.specs:  # the accepted effects' Jacobian at their values: their linear response
        fixed = [dataclasses.replace(s, start=v) for s, v in zip(ex.specs, ex.x)]
        _, _, jac_acc, _ = ctx.joint.fit(write_values(ctx.raws0, _parts_of(ctx, ex.members), [], []), fixed, max_nfev=1)
        Q = profile_basis(jac_acc)
    todo = [i for i, opt in enumerate(ctx.opts) if i not in ctx.dropped and (opt.effect, opt.scope) not in in_use
            and not taken & {spec_key(s) for s in opt.specs}]
    # the most expensive (most parameters) first so that the last to finish is a cheap one; a pool of
    # its own, not the fitters' (a screen waits on the fitters' pool for the rows of its batches)
    order = sorted(todo, key=lambda i: -len(ctx.opts[i].specs))
    with ThreadPoolExecutor(ctx.pool_threads) as pool:
        done = dict(zip(order, pool.map(lambda i: screen(ctx.joint, raws, ctx.opts[i], lik, ctx.priors, ex.chi2,
                                                         ex.held, Q, ex.r), order)))
    results = []
    for i in todo:  # in catalogue order: nothing depends on the threads' timing
        res = done[i]
        res["index"] = i
        if "no_gain" in res["refused"] and not ex.members:  # useless on the scenario as given: not tried again
            ctx.dropped.add(i)
        ctx.screens[i] = res
        if not ex.members:
            ctx.first_screens[i] = res
        results.append(res)
    ctx.tried += [_log_entry(rnd, r, ctx.n) for r in results]
    return results


# ----------------------------------------------------------------------------- revisiting
def _alternatives(ctx: Context, ex: Explanation, k: int) -> list[int]:
    """The ``k`` most probable candidates not in ``ex`` by their first screen (on the scenario as given) and
    the ``k`` by their latest one, each having passed every test of that screen but, at most, the weight
    of its evidence (a relative test: given other effects it may be met)."""
    out: list[int] = []
    for screens in (ctx.first_screens, ctx.screens):
        pool = [(r["evidence"]["score"], i) for i, r in screens.items()
                if i not in ex.members and set(r["refused"]) <= {"weak_evidence"} and r["evidence"]["score"] < 0.0]
        out += [i for _, i in sorted(pool)[:k] if i not in out]
    return out


def _compatible(ctx: Context, members: list) -> bool:
    """No two effects of one kind and scope, nor two fitting the same parameter."""
    kinds = [(ctx.opts[i].effect, ctx.opts[i].scope) for i in members]
    keys = [spec_key(s) for i in members for s in ctx.opts[i].specs]
    return len(set(kinds)) == len(kinds) and len(set(keys)) == len(keys)


def _removal(ctx: Context, ex: Explanation) -> Explanation | None:
    """``ex`` without its least needed effect, when that effect lacks very strong evidence given the others."""
    worst, worst_gain = None, math.inf
    for a in ex.members:
        rest = [i for i in ex.members if i != a]
        cut = fit_explanation(ctx, rest, _starts(ex))
        need = cut.score - ex.score  # how much worse the explanation is without ``a``
        if cut.valid and need <= -value("minus2_ln_bayes_max") and need < worst_gain:
            worst, worst_gain = cut, need
    return worst


def _simpler(ctx: Context, a: int) -> list[int]:
    """Candidates nested in option ``a``: of the same kind and scope with fewer parameters (a constant wind
    for a profile), or fitting a strict subset of its parameters (a drag area for a Reynolds law, which
    fits the drag coefficient with its slope)."""
    oa = ctx.opts[a]
    names = {spec_key(s) for s in oa.specs}
    out = []
    for i, o in enumerate(ctx.opts):
        if i == a or o.scope != oa.scope:
            continue
        keys = {spec_key(s) for s in o.specs}
        if (o.effect == oa.effect and len(o.specs) < len(oa.specs)) or (keys and keys < names):
            out.append(i)
    return out


def _swap(ctx: Context, ex: Explanation, avoid: set) -> Explanation | None:
    """The best explanation with one effect of ``ex`` swapped for one of the most probable alternatives or
    for a simpler form of itself, when it scores better than ``ex``."""
    best = None
    for a in ex.members:
        for c in _alternatives(ctx, ex, ctx.swaps) + [i for i in _simpler(ctx, a) if i not in ex.members]:
            members = [i if i != a else c for i in ex.members]
            if not _compatible(ctx, members) or frozenset(members) in avoid:
                continue
            sw = fit_explanation(ctx, members, _starts(ex, _screen_starts(ctx, c)))
            if not (sw.valid and sw.score < (ex.score if best is None else best.score)):
                continue
            # the effect swapped in must pay off on held-out data given the others, as on entry
            rest = fit_explanation(ctx, [i for i in members if i != c], _starts(sw))
            if ctx.joint.gain_z(rest.held, sw.held)[1] >= value("holdout_z_min") or \
                    held_share(ctx.joint, rest.r - sw.r) < value("holdout_min_share"):
                best = sw
    return best


def revisit(ctx: Context, ex: Explanation, progress, tag: str, avoid: set | None = None) -> Explanation:
    """Take out effects the others make unnecessary and swap effects for better alternatives, until
    nothing changes (each set is fitted once: :func:`fit_explanation` memoises); never into a set of
    ``avoid`` (another line of the beam)."""
    for _ in range(4 * int(value("max_effects"))):
        new = _removal(ctx, ex) if len(ex.members) > 1 else None
        new = new or _swap(ctx, ex, avoid or set())
        if new is None:
            return ex
        if progress:
            progress(f"{tag}revisited: {' + '.join(ctx.opts[i].effect for i in ex.members)} -> "
                     f"{' + '.join(ctx.opts[i].effect for i in new.members) or 'none'} (score {ex.score:.4g} -> "
                     f"{new.score:.4g})")
        ex = new
    return ex


# ----------------------------------------------------------------------------- the search and its tables
def _say(progress, tag: str, rnd: int, results, pick) -> None:
    if progress:
        progress(f"{tag}round {rnd}: {len(results)} candidates fitted; "
                 + (f"adding {pick['opt'].effect} ({pick['opt'].label}), -2 ln B {pick['evidence']['score']:.4g}, "
                    f"held-out gain {100 * pick['holdout_gain']:.3g} % ({pick['holdout_z']:.3g} standard errors)"
                    if pick else "none passes; done"))


def _distinct_picks(results: list[dict], width: int) -> list[dict]:
    """The ``width`` most probable passing candidates of different effects (a beam of look-alikes, two
    forms of one effect, would be one line twice)."""
    out: list[dict] = []
    for r in sorted((r for r in results if r["passes"]), key=lambda r: r["evidence"]["score"]):
        if all(r["opt"].effect != o["opt"].effect for o in out):
            out.append(r)
    return out[:width]


def search(setups, max_effects: int, progress, pool_threads: int, swaps: int | None = None) -> tuple[Context, Explanation]:
    """Stepwise rounds with removals and swaps over a beam of explanations (module docstring); the context
    and the most probable explanation met. ``swaps``: alternatives each effect is swapped against
    (default criteria ``swap_alternatives``)."""
    ctx, empty = context(setups, pool_threads)
    ctx.swaps = int(value("swap_alternatives")) if swaps is None else int(swaps)
    width = int(value("beam_width"))
    beam, kept = [empty], [empty]
    for rnd in range(1, max_effects + 1):
        grown: list[Explanation] = []
        for k, ex in enumerate(beam):
            tag = f"line {k + 1}: " if len(beam) > 1 else ""
            if at_noise(ctx, ex.r):
                if progress:
                    progress(f"{tag}round {rnd}: the misfit left is at the noise level in every stage and band")
                continue
            results = screen_round(ctx, ex, rnd)
            picks = _distinct_picks(results, width)
            _say(progress, tag, rnd, results, picks[0] if picks else None)
            for pick in picks:
                new = fit_explanation(ctx, ex.members + [pick["index"]], _starts(ex, _screen_starts(ctx, pick["index"])),
                                      held=True)
                if not (new.valid and new.score < ex.score):
                    if progress:
                        progress(f"{tag}round {rnd}: refitted jointly, {pick['opt'].effect} does not hold "
                                 f"({new.why_invalid or f'score {new.score:.4g} not below {ex.score:.4g}'})")
                    continue
                new = revisit(ctx, new, progress, tag, {g.key for g in grown} | {b.key for b in beam if b is not ex})
                if new.key != ex.key and all(new.key != g.key for g in grown):
                    grown.append(new)
        if not grown:
            break
        beam = sorted(grown, key=lambda e: e.score)[:width]
        kept += beam
    best = _final(ctx, min(kept, key=lambda e: e.score))
    if progress:
        progress(f"chosen: {' + '.join(ctx.opts[i].effect for i in best.members) or 'none'} (score {best.score:.4g})")
    return ctx, best


def strong(ctx: Context, ex: Explanation) -> bool:
    """Every effect of ``ex`` holds given the others: without it the explanation is worse by very strong
    evidence (criteria ``minus2_ln_bayes_max``)."""
    for a in ex.members:
        without = fit_explanation(ctx, [i for i in ex.members if i != a], _starts(ex))
        if without.score - ex.score < -value("minus2_ln_bayes_max"):
            return False
    return True


def admissible(ctx: Context, ex: Explanation, reference: Explanation) -> bool:
    """``ex`` may be the answer: it is :func:`strong` and not worse on the held-out data than ``reference``
    (the search's own end) by more than ``holdout_z_min`` standard errors."""
    return strong(ctx, ex) and ctx.joint.gain_z(reference.held, ex.held)[1] >= -value("holdout_z_min")


def _final(ctx: Context, line_best: Explanation) -> Explanation:
    """The most probable admissible explanation met anywhere in the search (the lines' ends, and the sets
    their removals and swaps fitted): one score decides, not the path that led there. Candidates enter
    the search on positive evidence; only an explanation whose every effect holds with very strong
    evidence is an answer (the scenario as given is one, with none)."""
    ranked = sorted((e for e in ctx.visited.values() if e.valid and e.score <= line_best.score),
                    key=lambda e: e.score)
    for e in ranked[:int(value("final_candidates"))]:
        if admissible(ctx, e, line_best):
            return e
    # no admissible one among those: the most probable strong one (the empty explanation is strong)
    return next(e for e in sorted((e for e in ctx.visited.values() if e.valid), key=lambda e: e.score)
                if strong(ctx, e))


def _scope(ctx: Context, i: int, names: list) -> str:
    sc = ctx.opts[i].scope
    return "all flights" if sc is None and len(names) > 1 else (names[sc] if sc is not None else "flight")


def equivalents(ctx: Context, ex: Explanation, a: int) -> list[dict]:
    """Alternatives to effect ``a`` of ``ex`` that fit as well (within ``equivalent_max_deviance``): the
    data cannot separate them; ``odds_against_chosen`` from the scores, priors included."""
    out = []
    for key, other in ctx.visited.items():
        if not other.valid or len(key) != len(ex.key) or key == ex.key or not (ex.key - {a}) <= key:
            continue
        (c,) = tuple(key - (ex.key - {a}))
        if abs(other.deviance - ex.deviance) <= value("equivalent_max_deviance"):
            out.append({"effect": ctx.opts[c].effect, "label": ctx.opts[c].label, "flow_variable": ctx.opts[c].variable,
                        "odds_against_chosen": odds_against(other.score, ex.score),
                        "deviance_difference": other.deviance - ex.deviance,
                        "separated_by": IDENTIFIED_BY.get(ctx.opts[c].effect)})
    return sorted(out, key=lambda d: -d["odds_against_chosen"])


def accepted_table(ctx: Context, ex: Explanation, names: list) -> list[dict]:
    """One entry per effect of the final explanation: what it adds given the others, its alternatives."""
    out, k0 = [], 0
    for a in ex.members:
        opt = ctx.opts[a]
        without = fit_explanation(ctx, [i for i in ex.members if i != a], _starts(ex))
        gain, hz = ctx.joint.gain_z(without.held, ex.held)
        eq = equivalents(ctx, ex, a)
        scr = ctx.screens.get(a, {})
        out.append({
            "effect": opt.effect, "label": opt.label, "flow_variable": opt.variable, "scope": _scope(ctx, a, names),
            "scope_index": opt.scope,
            "spec_index": [k0, k0 + len(opt.specs)],
            "minus2_ln_bayes": ex.score - without.score,
            "evidence": scr.get("evidence"),
            "rmse_before": pooled(without.chi2, ctx.n), "rmse_after": pooled(ex.chi2, ctx.n),
            "holdout_gain": gain, "holdout_z": hz,
            "explained_share": max(0.0, 1.0 - ex.chi2 / without.chi2) if without.chi2 > 0 else 0.0,
            "equivalent": eq, "indistinguishable_from": sorted({e["effect"] for e in eq if e["effect"] != opt.effect}),
        })
        k0 += len(opt.specs)
    return out


def _held_ratio(ctx: Context, ex: Explanation) -> float:
    """RMS of the held-out residuals relative to the baseline's."""
    s0 = float(np.sum(ctx.held_0 ** 2))
    return float(math.sqrt(float(np.sum(ex.held ** 2)) / s0)) if s0 > 0 else 1.0


def posterior_table(ctx: Context, ex: Explanation) -> list[dict]:
    """The explanations visited, most probable first, with their posterior probabilities (module docstring)."""
    valid = [e for e in ctx.visited.values() if e.valid]
    best = min(e.score for e in valid)
    w = np.array([odds_against(e.score, best) for e in valid])
    p = w / w.sum()
    rows = []
    for e, pe in sorted(zip(valid, p), key=lambda t: -t[1]):
        if pe < value("report_min_posterior") and e is not ex:
            continue
        rows.append({"effects": [f"{ctx.opts[i].effect} ({ctx.opts[i].label})" for i in e.members],
                     "score": e.score, "posterior_probability": float(pe), "rmse": pooled(e.chi2, ctx.n),
                     "holdout_misfit_ratio": _held_ratio(ctx, e),
                     "chosen": e is ex})
    return rows


def implausible_table(ctx: Context) -> list[dict]:
    """Candidates refused only for implausible values that would have explained misfit: what they absorb."""
    out = []
    for r in ctx.screens.values():
        if "implausible" in r["refused"] and not ({"not_identified", "no_gain"} & set(r["refused"])):
            out.append({"effect": r["opt"].effect, "label": r["opt"].label, "max_prior_sigmas": r["max_prior_sigmas"],
                        "explained_share": r["explained_share"],
                        "values": {spec_key(s): float(v) for s, v in zip(r["opt"].specs, r["x"])}})
    return sorted(out, key=lambda d: -d["explained_share"])
