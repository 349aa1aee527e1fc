"""The stopping rule ``--until-cep-ci PCT``: fly samples in rounds until the CEP is known to PCT %.

After each round the empirical CEP of the samples so far (median miss distance about the nominal
landing point) and its percentile-bootstrap 95 % interval are computed exactly as in summary.json
(:func:`airdrop.montecarlo.statistics.cep_estimates`, same seed); the run stops when the interval's
half-width ``(hi - lo) / 2`` is at most ``PCT / 100 * CEP``, or when ``-n`` samples are flown.

Round sizes: the first round is :data:`FIRST_ROUND` samples; each next checkpoint is the size the
``1/sqrt(n)`` law predicts for the target (``n (w / w_target)^2``, plus 10 %), at least 25 % and at
most 4 times more than flown so far, rounded up to a multiple of 32 and capped at ``-n``. The
checkpoints depend only on the samples, which depend only on ``(seed, i)``: the stopping point is
the same for any number of jobs, backend or chunk size.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError

FIRST_ROUND = 128
GROWTH_MIN, GROWTH_MAX, SAFETY = 1.25, 4.0, 1.1


def check_target(pct: float | None, sampler_kind: str) -> None:
    """Validate ``--until-cep-ci`` (and its combination with the sampler)."""
    if pct is None:
        return
    if not (isinstance(pct, (int, float)) and math.isfinite(pct) and 0.0 < pct < 100.0):
        raise InputError(f"--until-cep-ci {pct}: give a percentage of the CEP between 0 and 100 (e.g. 5)")
    if sampler_kind == "lhs":
        raise InputError("--until-cep-ci with --sampler lhs: a Latin hypercube is stratified for all -n samples, "
                         "so stopping early keeps an unstratified part of it; use --sampler sobol or random")


def _round_up(x: float, step: int = 32) -> int:
    return int(math.ceil(x / step) * step)


class Rounds:
    """The sample ranges to fly: ``[(0, n)]`` without a target, else rounds until the CEP interval is tight.

    Iterate to get ``(lo, hi)`` ranges; after flying one, pass its landing points to :meth:`observe`.
    """

    def __init__(self, n: int, pct: float | None, nominal: dict, seed: int):
        self.n, self.pct, self.nominal, self.seed = int(n), pct, nominal, int(seed)
        self.done = 0
        self.north: list[np.ndarray] = []
        self.east: list[np.ndarray] = []
        self.history: list[dict] = []
        self.met = False

    def __iter__(self):
        if self.pct is None:
            yield 0, self.n
            self.done = self.n
            return
        nxt = min(self.n, FIRST_ROUND)
        while True:
            lo = self.done
            yield lo, nxt
            self.done = nxt
            last = self._check()
            if self.met or self.done >= self.n:
                return
            nxt = self._next_size(last)

    def observe(self, status: np.ndarray, north_m: np.ndarray, east_m: np.ndarray) -> None:
        """Landing points of the range just flown (failed samples are left out, as in the summary)."""
        ok = np.asarray(status) == "ok"
        self.north.append(np.asarray(north_m, float)[ok] - self.nominal["north_m"])
        self.east.append(np.asarray(east_m, float)[ok] - self.nominal["east_m"])

    def _check(self) -> dict:
        from .statistics import cep_estimates

        dn, de = np.concatenate(self.north), np.concatenate(self.east)
        ce = cep_estimates(dn, de, rng_seed=self.seed)
        cep, ci = ce["empirical_m"], ce["empirical_ci95_m"]
        rec = {"n": self.done, "n_ok": int(dn.size), "cep_m": cep, "ci95_m": ci, "half_width_pct": None}
        if cep and ci and cep > 0:
            rec["half_width_pct"] = 100.0 * 0.5 * (ci[1] - ci[0]) / cep
            self.met = rec["half_width_pct"] <= self.pct
        self.history.append(rec)
        return rec

    def _next_size(self, last: dict) -> int:
        w = last["half_width_pct"]
        grow = GROWTH_MAX if w is None else SAFETY * (w / self.pct) ** 2
        grow = min(GROWTH_MAX, max(GROWTH_MIN, grow))
        return min(self.n, _round_up(self.done * grow))

    def describe(self) -> dict | None:
        """JSON-able account for summary.json (None without a target)."""
        if self.pct is None:
            return None
        last = self.history[-1] if self.history else {}
        return {"rule": "until the bootstrap 95 % interval of the empirical CEP has a half-width of at most "
                        f"{self.pct:g} % of the CEP, or n_max samples",
                "target_half_width_pct": self.pct, "n_max": self.n, "n_flown": self.done, "met": self.met,
                "half_width_pct": last.get("half_width_pct"),
                "reason": ("target met" if self.met else f"n_max = {self.n} reached before the target"),
                "checkpoints": self.history}


def landings(paths):
    """Status and landing north/east (m) of the samples in chunk files ``paths``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = pa.concat_tables([pq.read_table(p, columns=["status", "landing_north_m", "landing_east_m"]) for p in paths])
    return (t.column("status").to_numpy(zero_copy_only=False), t.column("landing_north_m").to_numpy(),
            t.column("landing_east_m").to_numpy())
