"""Fitting and screening one candidate effect over one or several flights.

A candidate (an :class:`Option`) is fitted with the effects already in the explanation held at
their values (their linear response profiled out, :func:`profile_basis`), scored
(:mod:`airdrop.diagnose.scoring`: the likelihood of its own residuals, priors, Occam factor)
and checked against the criteria (:mod:`airdrop.diagnose.criteria`): identified by the instrument,
inside its search box, plausible (within a few prior sigmas), very strong evidence, a held-out gain
of at least two of its own standard errors (:mod:`airdrop.diagnose.holdout`), and for a sensor fault
the same value on both halves of the record. Refusals are codes.

Several flights: an effect of the hardware (drag, drag law, mass, apparent mass, opening) has
one set of parameters shared by all flights (the same dotted path set in every flight's scenario);
the day (wind, vertical air motion, atmosphere, humidity) and the instruments (sensor faults, height
reference) are per flight.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from ..identify.optimisers import START_INSET, refine
from ..scenario import set_path
from .criteria import value
from .effects import SENSOR_FAULTS, Candidate
from .holdout import gain_z
from .priors import Priors, describe
from .scoring import Likelihood, ar1, evidence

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

    @property
    def variable(self) -> str | None:
        """The flow variable of a drag_law option (its candidates')."""
        return self.parts[0][1].variable if self.parts else None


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
                     diff_step=1e-3, rel_cost_tol=value("fit_deviance_step") / max(m, 1), gauss_newton_start=True)
        return res.x, float(np.sum(res.residuals ** 2)), res.jac, res.residuals

    def train_rows(self):
        return [f.train_rows for f in self.fitters]

    def train_mask(self) -> np.ndarray:
        """True for the entries of the full residual vector that lie in a training block."""
        return np.concatenate([np.broadcast_to(f.train_rows[:, None], f.mask.shape)[f.mask] for f in self.fitters])

    def entry_blocks(self) -> tuple[np.ndarray, int]:
        """Held-out block number of every entry of the full residual vector (numbered across the flights)
        and the number of blocks."""
        parts, off = [], 0
        for f in self.fitters:
            parts.append(f.block[np.nonzero(f.mask)[0]] + off)
            off += int(f.block.max()) + 1
        return np.concatenate(parts), off

    def holdout_residuals(self, raws, specs, x, Q=None, full: bool = False):
        """The full residual vector at ``x`` with the fitted blocks' entries zero; with ``Q`` the accepted
        effects re-adjusted linearly on the fitted blocks. ``full``: also the whole residual vector."""
        r = self.residuals(self.simulate(raws, specs, np.asarray(x)[None]))[0]
        train = self.train_mask()
        if Q is not None:
            coef, *_ = np.linalg.lstsq(Q[train], r[train], rcond=None)
            r = r - Q @ coef
        held = np.where(train, 0.0, r)
        return (held, r) if full else held

    def held_out(self, raws, specs, x, jac, res, Q=None) -> np.ndarray:
        """Held-out residuals of a fit (``x``, Jacobian ``jac``, residuals ``res``) refitted to the training
        blocks (:func:`train_fit`). The one Gauss-Newton step is checked: where it raises the training
        blocks' misfit (a response too curved for one linear step: a fill time on the opening's
        transient) it is halved, up to ``train_step_halvings`` times, and otherwise not taken (the fit to
        all data stands in for the training fit)."""
        train = self.train_mask()
        sse_x = float(np.sum(res[train] ** 2))
        x = np.asarray(x, float)
        dx = train_fit(self, specs, x, jac, res) - x
        for _ in range(int(value("train_step_halvings")) + 1):
            if not np.any(dx):
                break
            held, r = self.holdout_residuals(raws, specs, x + dx, Q, full=True)
            if float(np.sum(r[train] ** 2)) <= sse_x:
                return held
            dx = 0.5 * dx
        return np.where(train, 0.0, res)

    def gain_z(self, before: np.ndarray, after: np.ndarray) -> tuple[float, float]:
        """:func:`airdrop.diagnose.holdout.gain_z` of two :meth:`holdout_residuals` vectors."""
        ids, nb = self.entry_blocks()
        return gain_z(before, after, ids, nb, self.labels_all)

    def halves(self) -> list[np.ndarray]:
        """Masks of the full residual vector: the first and the second half of every flight's record."""
        first = np.concatenate([np.broadcast_to((np.arange(f.times.size) < f.times.size // 2)[:, None],
                                                f.mask.shape)[f.mask] for f in self.fitters])
        return [first, ~first]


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


def at_bound(s: Spec, v: float) -> bool:
    """True when ``v`` is at an edge of ``s``'s search box (criteria ``bound_fraction``)."""
    return min(v - s.lo, s.hi - v) <= value("bound_fraction") * (s.hi - s.lo)


def _at_bound(specs: list[Spec], x) -> list[str]:
    return [spec_key(s) for s, v in zip(specs, x) if at_bound(s, v)]


def profile_basis(jac_acc: np.ndarray | None) -> np.ndarray | None:
    """Orthonormal basis of the residual directions the accepted effects can still absorb (their Jacobian)."""
    if jac_acc is None or jac_acc.size == 0:
        return None
    u, sv, _ = np.linalg.svd(np.where(np.isfinite(jac_acc), jac_acc, 0.0), full_matrices=False)
    keep = sv > 1e-9 * max(sv.max(), 1e-300)
    return u[:, keep]


def _project(Q, a):
    return a if Q is None else a - Q @ (Q.T @ a)


def _half_fits(joint: Joint, x, jac, res) -> list[tuple[np.ndarray, np.ndarray]]:
    """(values, standard errors) fitted on each half of the record, one weighted Gauss-Newton step from the
    fit to all of it. Each channel's rows are weighted by its own residual variance widened for its own
    lag-1 correlation, ``s_c^2 (1 + rho_c) / (1 - rho_c)`` (Bayley & Hammersley 1946): slow noise on one
    channel holds few independent samples, and the channels of one row are not a time series."""
    out = []
    for m in joint.halves():
        J, r, lab = jac[m], res[m], joint.labels_all[m]
        w = np.zeros(r.size)
        for c in np.unique(lab):
            sel = lab == c
            rho = float(ar1(r[sel], np.zeros(int(sel.sum()), dtype=int), 1)[0])
            s2 = max(float(np.mean(r[sel] ** 2)), 1e-300) * (1.0 + rho) / (1.0 - rho)
            w[sel] = 1.0 / s2
        A = J.T @ (J * w[:, None])
        try:
            cov = np.linalg.inv(A + 1e-9 * np.trace(A) / max(A.shape[0], 1) * np.eye(A.shape[0]))
        except np.linalg.LinAlgError:
            return []
        out.append((x - cov @ (J.T @ (w * r)), np.sqrt(np.maximum(np.diag(cov), 0.0))))
    return out


def consistent(joint: Joint, x, jac, res) -> float:
    """Largest disagreement (in combined standard errors) between the halves' fits of a sensor fault."""
    h = _half_fits(joint, x, jac, res)
    if len(h) != 2:
        return math.inf
    (a, sa), (b, sb) = h
    return float(np.max(np.abs(a - b) / np.sqrt(sa ** 2 + sb ** 2 + 1e-300)))


def held_share(joint: Joint, change: np.ndarray) -> float:
    """Share of a candidate's squared change of the residuals that falls on held-out entries: where it is
    small the change lives in rows the blocks could not split (one sample of an opening at a slow rate)
    and the held-out test cannot judge it (the evidence alone does)."""
    total = float(np.sum(change ** 2))
    return float(np.sum(change[~joint.train_mask()] ** 2)) / total if total > 0 else 1.0


def prior_penalty(effect: str) -> float:
    """-2 ln of an effect's prior odds against a physical effect (criteria ``sensor_prior_penalty``)."""
    return value("sensor_prior_penalty") if effect in SENSOR_FAULTS + ("height_reference",) else 0.0


def screen(joint: Joint, raws, opt: Option, lik: Likelihood, priors: Priors, chi2_cur: float,
           held_cur: np.ndarray, Q: np.ndarray | None = None, r_cur: np.ndarray | None = None):
    """Fit one candidate, score it and say whether it passes and, if not, why (refusal codes).

    The effects already accepted are held at their values in the fit, but they may re-adjust once the
    candidate is in: their response is profiled out linearly (``Q``, :func:`profile_basis`, the
    variable-projection view of a joint refit, Golub & Pereyra 1973). ``held_cur``: the held-out
    residuals of the explanation so far (:meth:`Joint.holdout_residuals`).
    """
    trial = write_values(raws, opt.parts, [], [])
    x, chi2, jac, res = joint.fit(trial, opt.specs, max_nfev=120)
    centre, sigma, src = priors.of([(s.name, s.lo, s.hi, s.prior_centre) for s in opt.specs])
    ev = evidence(lik, res, jac, x, centre, sigma)
    if Q is not None:
        # the projection minimises the pooled chi^2, not the deviance: use it only where it helps
        res_p, jac_p = _project(Q, res), _project(Q, jac)
        ev_p = evidence(lik, res_p, jac_p, x, centre, sigma)
        if ev_p["score"] < ev["score"]:
            ev, res, jac = ev_p, res_p, jac_p
        else:
            Q = None
    ev["score"] += prior_penalty(opt.effect)
    chi2 = float(np.sum(res ** 2))
    bound = _at_bound(opt.specs, x)
    z = np.abs((np.asarray(x, float) - centre) / sigma)
    why: list[str] = []
    if not ev["identified"]:
        why.append("not_identified")
    if bound:
        why.append("at_bound")
    if z.size and z.max() > value("plausible_max_prior_sigmas"):
        why.append("implausible")
    if not ev["score"] < value("minus2_ln_bayes_enter"):
        why.append("weak_evidence")
    if not chi2 < chi2_cur:
        why.append("no_gain")
    gain, hz, incons = math.nan, math.nan, math.nan
    if not (set(why) - {"implausible"}):  # the held-out test: only for a candidate that can still pass
        gain, hz = joint.gain_z(held_cur, joint.held_out(trial, opt.specs, x, jac, res, Q))
        blind = r_cur is not None and held_share(joint, r_cur - res) < value("holdout_min_share")
        if not (hz >= value("holdout_z_min") or blind):
            why.append("holdout")
        if opt.effect in SENSOR_FAULTS + ("height_reference",):
            incons = consistent(joint, x, jac, res)
            if not incons <= value("consistency_max_z"):
                why.append("inconsistent")
    return {"opt": opt, "x": x, "chi2": chi2, "jac": jac, "res": res, "evidence": ev, "holdout_gain": gain,
            "holdout_blind": bool(r_cur is not None and not why and hz < value("holdout_z_min")),
            "holdout_z": hz, "halves_z": incons, "at_bound": bound, "refused": why, "passes": not why,
            "max_prior_sigmas": float(z.max()) if z.size else 0.0,
            "explained_share": max(0.0, 1.0 - chi2 / chi2_cur) if chi2_cur > 0 else 0.0,
            "priors": describe([spec_key(s) for s in opt.specs], centre, sigma, src, x)}


def choose(results: list[dict]) -> dict | None:
    """The most probable passing candidate (lowest -2 ln B, prior odds of the effect included)."""
    passing = [r for r in results if r["passes"]]
    return min(passing, key=lambda r: r["evidence"]["score"]) if passing else None


def odds_against(score: float, best: float) -> float:
    """Posterior odds of an explanation (or effect) of -2 ln B ``score`` against one of ``best``."""
    return float(math.exp(-min(0.5 * (score - best), 700.0)))
