"""The greedy search of ``diagnose`` over one or several flights.

Every round each candidate effect (an :class:`Option`) is fitted with the effects accepted so far
held at their values, scored (:mod:`airdrop.diagnose.scoring`: AR(1) likelihood, priors, Occam
factor; held-out RMSE) and checked for identifiability. The most plausible passing candidate is
refitted jointly with the accepted ones and accepted.

Several flights: an effect of the hardware (drag, drag law, mass, apparent mass, opening) has
one set of parameters shared by all flights (the same dotted path set in every flight's scenario);
the day (wind, vertical air motion, atmosphere, humidity) and the instruments (sensor faults, height reference) are per flight.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from ..identify.optimisers import START_INSET, refine
from ..scenario import set_path
from .effects import SENSOR_FAULTS, Candidate
from .priors import Priors, describe
from .scoring import Likelihood, evidence

BAYES_MIN = 10.0  # -2 ln B below -10: "very strong" evidence (Kass & Raftery 1995)
HOLDOUT_MIN_GAIN = 0.05
NOISE_FLOOR = 1.1
AMBIGUOUS = 0.02
# a fit ends at the first step that lowers -2 ln L by less than this: with the scale profiled, a
# relative change d of the residual sum of squares over m residuals moves -2 ln L by about m d, and
# the criteria compare -2 ln B against 10 (BAYES_MIN) and held-out RMSEs within 2 % (AMBIGUOUS; a
# step of 1 is a relative RMSE change of 1/(2m)); the flights' rounding noise is ~1e-7 of the cost,
# which scipy's own ftol test (it also asks for a trust-region ratio > 0.25) rarely sees past. The
# fits of real descents converge linearly (large residuals), about 3x per step in the end: 1 rather
# than 0.01 saves those last steps (both EOSS flights: 6,657 -> 4,574 flights, the same answer)
FIT_DEVIANCE_STEP = 1.0
PER_FLIGHT = ("wind", "vertical_air", "atmosphere", "humidity", "height_reference", "sensor_lag", "sensor_bias")


@dataclass
class Spec:
    """One fitted parameter: a scenario path (or sensor name), its box and start, and its flight (None: all)."""

    name: str
    lo: float
    hi: float
    start: float
    flight: int | None = None
    sensor: bool = False
    centre: float | None = None  # the scenario's value (the prior's centre); the start may differ

    @property
    def prior_centre(self) -> float:
        return self.start if self.centre is None else self.centre


@dataclass
class Option:
    """A candidate effect over the flights: ``parts`` are (flight index, Candidate) switched on together."""

    effect: str
    label: str
    parts: list[tuple[int, Candidate]]
    scope: int | None = None  # None: shared by all flights
    specs: list[Spec] = field(default_factory=list)


def options(catalogues: list[list[Candidate]], names: list[str]) -> list[Option]:
    """Candidates over the flights: hardware effects shared, the day and the instruments per flight."""
    out = []
    n = len(catalogues)
    for cand in catalogues[0]:
        if cand.effect in PER_FLIGHT or n == 1:
            continue
        # the same hardware effect in every flight (the same parameter paths)
        parts = []
        for k in range(n):
            match = [c for c in catalogues[k] if c.effect == cand.effect and c.label == cand.label]
            if match and [p[0] for p in match[0].params] == [p[0] for p in cand.params]:
                parts.append((k, match[0]))
        if len(parts) == n:
            specs = _specs(cand, None)
            out.append(Option(cand.effect, cand.label, parts, None, specs))
    for k, cat in enumerate(catalogues):
        for cand in cat:
            if n > 1 and cand.effect not in PER_FLIGHT:
                continue
            scope = k if n > 1 else None
            label = cand.label + (f" ({names[k]})" if n > 1 else "")
            specs = _specs(cand, scope)
            out.append(Option(cand.effect, label, [(k, cand)], scope, specs))
    return out


def _specs(cand: Candidate, scope: int | None) -> list[Spec]:
    return [Spec(p[0], p[1], p[2], cand.starts.get(p[0], p[3]), scope, False, p[3]) for p in cand.params] + \
        [Spec(e[0], e[1], e[2], e[3], scope, True, e[3]) for e in cand.extras]


def spec_key(s: Spec) -> str:
    return s.name if s.flight is None else f"{s.name}@{s.flight}"


def write_values(raws: list[dict], parts: list[tuple[int, Candidate]], specs: list[Spec], x) -> list[dict]:
    """Copies of the flights' scenario mappings with effects switched on and values written in."""
    out = [copy.deepcopy(r) for r in raws]
    for k, cand in parts:
        cand.apply(out[k])
    for s, v in zip(specs, np.atleast_1d(x)):
        for k in range(len(out)) if s.flight is None else [s.flight]:
            if s.sensor:
                _, ch, kind = s.name.split(".")
                out[k].setdefault("sensors", {}).setdefault(ch, {})[kind] = float(v)
            else:
                set_path(out[k], s.name, float(v))
    return out


class Joint:
    """Residuals of all flights together for a list of :class:`Spec` (the fitted parameters)."""

    def __init__(self, fitters):
        self.fitters = fitters
        self.labels_all = np.concatenate([np.nonzero(f.mask)[1] + k * len(f.channels) for k, f in enumerate(fitters)])
        self.n_channels = sum(len(f.channels) for f in fitters)

    def labels(self, rows: list | None = None) -> np.ndarray:
        parts = []
        for k, f in enumerate(self.fitters):
            m = f.mask if rows is None else f.mask & rows[k][:, None]
            parts.append(np.nonzero(m)[1] + k * len(f.channels))
        return np.concatenate(parts)

    def simulate(self, raws, specs: list[Spec], X) -> list[np.ndarray]:
        X = np.atleast_2d(X)
        sims = []
        for k, f in enumerate(self.fitters):
            cols = [i for i, s in enumerate(specs) if s.flight in (None, k)]
            pc = [i for i in cols if not specs[i].sensor]
            ec = [i for i in cols if specs[i].sensor]
            comp = f.compile(raws[k])
            sims.append(f.simulate(raws[k], comp, [specs[i].name for i in pc], [specs[i].name for i in ec],
                                   X[:, pc + ec] if (pc or ec) else np.zeros((X.shape[0], 0))))
        return sims

    def residuals(self, sims, rows: list | None = None) -> np.ndarray:
        return np.concatenate([f.residuals(s, None if rows is None else rows[k]) for k, (f, s) in
                               enumerate(zip(self.fitters, sims))], axis=1)

    def fit(self, raws, specs: list[Spec], rows=None, max_nfev=50):
        """Least squares over ``specs``; returns (x, chi2, jac, residuals)."""
        lo = np.array([s.lo for s in specs], float)
        hi = np.array([s.hi for s in specs], float)
        x0 = np.array([s.start for s in specs], float)

        def batch(X):
            return self.residuals(self.simulate(raws, specs, X), rows)

        # start just inside the box: the trust-region reflective method scales a variable by its
        # distance to an active bound, so a start exactly on one (a lag of 0) would never move
        inset = START_INSET * (hi - lo)
        m = self.labels(rows).size  # residuals in the fit
        res = refine(None, np.clip(x0, lo + inset, hi - inset), lo, hi, residual_batch=batch, max_nfev=max_nfev,
                     diff_step=1e-3, rel_cost_tol=FIT_DEVIANCE_STEP / max(m, 1), gauss_newton_start=True)
        return res.x, float(np.sum(res.residuals ** 2)), res.jac, res.residuals

    def train_rows(self):
        return [f.train_rows for f in self.fitters]

    def train_mask(self) -> np.ndarray:
        """True for the entries of the full residual vector that lie in a training block."""
        return np.concatenate([np.broadcast_to(f.train_rows[:, None], f.mask.shape)[f.mask] for f in self.fitters])

    def holdout_rmse(self, raws, specs, x, Q=None) -> float:
        """RMSE on the held-out blocks at ``x``; with ``Q`` the accepted effects re-adjusted linearly on the training blocks."""
        if Q is None:
            hold = [~f.train_rows for f in self.fitters]
            r = self.residuals(self.simulate(raws, specs, np.asarray(x)[None]), hold)[0]
            return math.sqrt(float(np.sum(r ** 2)) / max(r.size, 1))
        r = self.residuals(self.simulate(raws, specs, np.asarray(x)[None]))[0]
        train = self.train_mask()
        Qt = Q[train]
        coef, *_ = np.linalg.lstsq(Qt, r[train], rcond=None)
        h = (r - Q @ coef)[~train]
        return math.sqrt(float(np.sum(h ** 2)) / max(h.size, 1))


def train_fit(joint: Joint, specs: list[Spec], x, jac, res) -> np.ndarray:
    """The fit to the training blocks alone, as one Gauss-Newton step from the fit to all data.

    The step ``dx`` minimises ``|r_tr + J_tr dx|^2`` (Levenberg-damped, kept in the box) with the
    Jacobian of the full fit: the one-step approximation of a refit on the training rows (the
    optimum moves little when half the data are left out), which costs no flight. The held-out
    blocks are then flown once at ``x + dx``.
    """
    train = joint.train_mask()
    J, r = jac[train], res[train]
    A = J.T @ J
    lam = 1e-6 * np.trace(A) / max(A.shape[0], 1)
    try:
        dx = -np.linalg.solve(A + lam * np.eye(A.shape[0]), J.T @ r)
    except np.linalg.LinAlgError:
        dx = np.zeros_like(x)
    lo = np.array([s.lo for s in specs])
    hi = np.array([s.hi for s in specs])
    return np.clip(x + np.where(np.isfinite(dx), dx, 0.0), lo, hi)


def _at_bound(specs: list[Spec], x) -> list[str]:
    return [spec_key(s) for s, v in zip(specs, x) if min(v - s.lo, s.hi - v) <= 1e-3 * (s.hi - s.lo)]


def profile_basis(jac_acc: np.ndarray | None) -> np.ndarray | None:
    """Orthonormal basis of the residual directions the accepted effects can still absorb (their Jacobian)."""
    if jac_acc is None or jac_acc.size == 0:
        return None
    u, sv, _ = np.linalg.svd(np.where(np.isfinite(jac_acc), jac_acc, 0.0), full_matrices=False)
    keep = sv > 1e-9 * max(sv.max(), 1e-300)
    return u[:, keep]


def _project(Q, a):
    return a if Q is None else a - Q @ (Q.T @ a)


def screen(joint: Joint, raws, opt: Option, lik: Likelihood, priors: Priors, chi2_cur: float, hold_cur: float,
           Q: np.ndarray | None = None):
    """Fit one candidate, score it and say whether it passes and why not.

    The accepted effects are held at their values in the fit, but they may re-adjust once the
    candidate is in: their response is profiled out linearly (``Q``, :func:`profile_basis`, the
    variable-projection view of a joint refit, Golub & Pereyra 1973), so a candidate is not judged
    by what the held effects cannot follow. The chosen candidate is then refitted jointly for real.
    """
    trial = write_values(raws, opt.parts, [], [])
    x, chi2, jac, res = joint.fit(trial, opt.specs, max_nfev=120)
    centre, sigma, src = priors.of([(s.name, s.lo, s.hi, s.prior_centre) for s in opt.specs])
    ev = evidence(lik, res, jac, x, centre, sigma)
    if Q is not None:
        # the projection minimises the pooled chi^2, not the AR(1) deviance: use it only where it helps
        res_p, jac_p = _project(Q, res), _project(Q, jac)
        ev_p = evidence(lik, res_p, jac_p, x, centre, sigma)
        if ev_p["score"] < ev["score"]:
            ev, res, jac = ev_p, res_p, jac_p
        else:
            Q = None
    chi2 = float(np.sum(res ** 2))
    bound = _at_bound(opt.specs, x)
    why = []
    if not ev["identified"]:
        why.append("not identifiable from these channels")
    if bound:
        why.append(f"at a search limit: {', '.join(bound)}")
    if ev["score"] >= -BAYES_MIN:
        why.append(f"evidence too weak (-2 ln B = {ev['score']:.3g})")
    if not chi2 < chi2_cur:
        why.append("misfit not lowered")
    h_after = math.nan
    if not why:  # the held-out test: only for a candidate that can still pass
        x_tr = train_fit(joint, opt.specs, x, jac, res)
        h_after = joint.holdout_rmse(trial, opt.specs, x_tr, Q)
        if not h_after < (1 - HOLDOUT_MIN_GAIN) * hold_cur:
            why.append("held-out error not lowered by 5 %")
    return {"opt": opt, "x": x, "chi2": chi2, "jac": jac, "res": res, "evidence": ev, "holdout_after": h_after,
            "at_bound": bound, "refused": why, "passes": not why,
            "priors": describe([spec_key(s) for s in opt.specs], centre, sigma, src, x)}


def choose(results: list[dict]) -> tuple[dict, list[dict]] | None:
    """The most plausible passing candidate and its tied rivals (held-out RMSE within 2 % of the best).

    Among tied candidates the posterior odds decide (lowest -2 ln B); a sensor fault is chosen only
    when no physical effect is among the tied ones.
    """
    passing = [r for r in results if r["passes"]]
    if not passing:
        return None
    h_best = min(r["holdout_after"] for r in passing)
    tied = [r for r in passing if r["holdout_after"] <= h_best * (1 + AMBIGUOUS)]
    physical = [r for r in tied if r["opt"].effect not in SENSOR_FAULTS]
    pool = physical or tied
    pool.sort(key=lambda r: r["evidence"]["score"])
    best = pool[0]
    rivals = [r for r in tied if r is not best]
    return best, rivals


def odds(best: dict, rivals: list[dict]) -> list[dict]:
    """Posterior odds of each tied rival against the chosen effect (equal prior odds of the effects)."""
    out = []
    for r in rivals:
        d = 0.5 * (r["evidence"]["score"] - best["evidence"]["score"])
        out.append({"effect": r["opt"].effect, "label": r["opt"].label,
                    "odds_against_chosen": float(math.exp(-min(d, 700.0))),
                    "holdout_rmse_after": r["holdout_after"], "minus2_ln_bayes": r["evidence"]["score"]})
    return out
