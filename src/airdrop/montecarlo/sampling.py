"""Samplers of the Monte Carlo study: plain random, scrambled Sobol' and Latin hypercube.

Each sampler gives the independent standard normal scores ``z`` of samples ``start .. stop - 1``;
the dispersion plan correlates them (Gaussian copula, ``y = C z``) and maps them through each
factor's inverse CDF (:meth:`~airdrop.montecarlo.dispersion.DispersionPlan.sample`):

``random``
    ``numpy.random.default_rng([seed, i]).standard_normal(k)`` per sample (the default, unchanged).
``sobol``
    Scrambled Sobol' points (``scipy.stats.qmc.Sobol``, Owen scrambling with digital shift, Joe &
    Kuo 2008 direction numbers) seeded from ``(seed, 2)``; sample ``i`` is point ``i`` of that
    sequence (``fast_forward(i)``), so it depends on ``(seed, i)`` only, never on ``n`` or the
    chunking; ``z = Phi^-1(u)``. The sequence is balanced (and the integration error smallest) at
    ``n`` a power of two.
``lhs``
    A Latin hypercube of ``n`` points (``scipy.stats.qmc.LatinHypercube``, seeded from ``(seed, 3)``):
    its strata depend on ``n``, so sample ``i`` depends on ``(seed, n, i)``: a run with another
    ``-n`` draws other samples, and a run stopped early (``--until-cep-ci``) would keep an
    unstratified part of it, which is why the two are not combined.

References: Owen (1998), Scrambling Sobol' and Niederreiter-Xing points, J. Complexity 14;
McKay, Beckman & Conover (1979), Technometrics 21; scipy.stats.qmc documentation.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import special

from ..errors import InputError

SAMPLERS = ("random", "sobol", "lhs")
SOBOL_STREAM, LHS_STREAM = 2, 3
_U_EPS = 2.0 ** -53  # keeps Phi^-1(u) finite: scrambled points are never exactly 0, but clip anyway


def _engine(cls, d: int, seed: int, stream: int, **kw):
    from scipy.stats import qmc

    rng = np.random.default_rng([int(seed), stream])
    try:
        return getattr(qmc, cls)(d, rng=rng, **kw)
    except TypeError:  # scipy < 1.15 names the generator `seed`
        return getattr(qmc, cls)(d, seed=rng, **kw)


@functools.lru_cache(maxsize=2)
def _lhs(d: int, seed: int, n: int) -> np.ndarray:
    return _engine("LatinHypercube", d, seed, LHS_STREAM).random(n)


@dataclass(frozen=True)
class Sampler:
    """A sampler of standard normal scores.

    Attributes
    ----------
    kind : {"random", "sobol", "lhs"}
    n : int
        Samples of the run (only ``lhs`` uses it).
    """

    kind: str = "random"
    n: int = 0

    def __post_init__(self):
        if self.kind not in SAMPLERS:
            raise InputError(f"--sampler {self.kind}: allowed: {', '.join(SAMPLERS)}")

    def uniforms(self, seed: int, start: int, stop: int, d: int) -> np.ndarray:
        """Points in the unit cube of samples ``start .. stop - 1``, shape (stop - start, d) (QMC kinds)."""
        if self.kind == "sobol":
            eng = _engine("Sobol", d, seed, SOBOL_STREAM, scramble=True)
            if start:
                eng.fast_forward(start)
            with warnings.catch_warnings():  # balance needs 2^m points in total, not per chunk
                warnings.filterwarnings("ignore", message=".*balance properties.*")
                return eng.random(stop - start)
        if self.kind == "lhs":
            if stop > self.n:
                raise InputError(f"lhs: sample {stop - 1} is beyond the n = {self.n} of the hypercube")
            return _lhs(d, int(seed), int(self.n))[start:stop]
        raise ValueError("random sampling has no unit-cube points")

    def normal_scores(self, seed: int, start: int, stop: int, d: int) -> np.ndarray:
        """Independent standard normal scores of samples ``start .. stop - 1``, shape (stop - start, d)."""
        if self.kind == "random":
            z = np.empty((stop - start, d))
            for row, i in enumerate(range(start, stop)):
                z[row] = np.random.default_rng([seed, i]).standard_normal(d)
            return z
        if d == 0:
            return np.empty((stop - start, 0))
        return special.ndtri(np.clip(self.uniforms(seed, start, stop, d), _U_EPS, 1.0 - _U_EPS))

    def describe(self) -> dict:
        """JSON-able description for summary.json."""
        text = {"random": "independent pseudo-random normals, numpy default_rng([seed, i]) per sample",
                "sobol": "scrambled Sobol' sequence (scipy.stats.qmc.Sobol, seeded from (seed, 2)), point i for sample i; "
                         "balanced at n a power of two",
                "lhs": f"Latin hypercube of n = {self.n} points (scipy.stats.qmc.LatinHypercube, seeded from (seed, 3)); "
                       "its strata depend on n"}[self.kind]
        return {"kind": self.kind, "method": text, "copula": "Gaussian copula: y = C Phi^-1(u), x = F^-1(Phi(y))"}
