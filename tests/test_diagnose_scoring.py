"""The diagnosis' likelihood and half-record consistency against independent statistics.

- the effective number of independent samples of AR(1) noise is n (1 - phi) / (1 + phi) (Bayley &
  Hammersley 1946): measured on simulated AR(1) series;
- a smaller misfit is never less likely, however rough: a smooth large misfit cut to a rough smaller
  one lowers -2 ln L;
- two halves of a record fitted apart agree within their standard errors as often as Gaussian
  statistics say when nothing is wrong, with slow noise on one channel and white noise on another
  interleaved row by row.
"""

from __future__ import annotations

import numpy as np
import pytest

from airdrop.diagnose.scoring import Likelihood
from airdrop.diagnose.search import consistent


def _ar1(rng, n, phi, sigma=1.0):
    e = rng.normal(0.0, sigma * np.sqrt(1.0 - phi ** 2), n)
    x = np.empty(n)
    x[0] = rng.normal(0.0, sigma)
    for t in range(1, n):
        x[t] = phi * x[t - 1] + e[t]
    return x


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.8])
def test_effective_samples_of_ar1_noise(phi):
    rng = np.random.default_rng(7)
    n = 40_000
    r = _ar1(rng, n, phi)
    lik = Likelihood(r, np.zeros(n, dtype=int), 1)
    m = float(lik.effective(r)[0])
    assert m / n == pytest.approx((1 - phi) / (1 + phi), rel=0.05, abs=0.003)


def test_a_smaller_rough_misfit_is_more_likely_than_a_larger_smooth_one():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 60.0, 1200)
    noise = rng.normal(0.0, 1.0, t.size)
    bump = 40.0 * np.exp(-0.5 * ((t - 20.0) / 1.5) ** 2)  # an opening's transient missed, 40 noise sigmas
    before = bump + noise
    # a fit that takes two thirds of the bump and leaves a ragged remainder where it was
    ragged = 0.25 * bump * np.sign(np.sin(7.0 * t))
    after = bump / 3.0 + ragged + noise
    assert np.sum(after ** 2) < np.sum(before ** 2)
    lik = Likelihood(before, np.zeros(t.size, dtype=int), 1)
    assert lik.deviance_change(after) < 0.0


class _Record:
    """Two channels interleaved row by row (as a flight's residual vector is), halves by time."""

    def __init__(self, n_rows):
        self.labels_all = np.tile([0, 1], n_rows)
        first = np.repeat(np.arange(n_rows) < n_rows // 2, 2)
        self._halves = [first, ~first]

    def halves(self):
        return self._halves


def test_halves_agree_as_often_as_their_errors_say():
    """An offset on channel 0 fitted apart on each half: |z| > 3 in about 0.3 % of clean records."""
    rng = np.random.default_rng(11)
    n_rows, trials, big = 400, 300, 0
    rec = _Record(n_rows)
    jac = np.zeros((2 * n_rows, 1))
    jac[0::2, 0] = 1.0  # the offset moves channel 0 only
    for _ in range(trials):
        res = np.empty(2 * n_rows)
        res[0::2] = _ar1(rng, n_rows, 0.9, 2.0)  # slow noise on the offset's own channel
        res[1::2] = rng.normal(0.0, 0.5, n_rows)
        res[0::2] -= res[0::2].mean()  # residuals at the fit to all data: their mean taken out
        z = consistent(rec, np.zeros(1), jac, res)
        big += z > 3.0
    assert big / trials < 0.03
