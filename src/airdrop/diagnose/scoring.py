"""Scoring a candidate effect: evidence under correlated residuals and priors, and identifiability.

Where model error dominates (every real flight) the residuals are neither white nor at the noise
level, and a white-noise chi^2 with the instrument's noise believes every small gain. The
likelihood used here (:class:`Likelihood`) profiles every channel's scale and counts its misfit
by the effective number of independent samples of the candidate's own residuals, so a slow misfit
counts for the few independent samples it holds, not for every sample.

The evidence of a candidate against the current model is its Laplace approximation with a
Gaussian prior N(theta_0, S) on the candidate's parameters (MacKay 2003, ch. 28; Kass & Raftery
1995, sec. 4.1), evaluated at the least-squares optimum:

    -2 ln B = Delta(-2 ln L) + z^T z + ln det(I + S F S),

``z = S^-1 (theta - theta_0)`` (how far the fit moved the inputs, in prior sigmas) and ``F`` the
Fisher information of the parameters from the Jacobian, divided by each channel's residual
variance and scaled by its share of effective samples. The last term is the Occam factor (how much
the data narrow the prior). Posterior odds of two candidates are ``exp(-(s_a - s_b) / 2)``.

A candidate is *identified* by the data when along every direction of its parameter space the
instrument narrows the prior clearly: every eigenvalue of ``S F_0 S`` >= 3, with ``F_0 = J^T J`` the
Fisher information under the record's own noise (:mod:`airdrop.diagnose.noise`; the residuals are in
its units), not under the misfit's correlation. The data then pin every combination of the
parameters to at most ``1/sqrt(3)`` of its prior sigma and the Jacobian has full rank on these
channels; otherwise its values are the prior's, not the data's, and it is refused. (A misfit-based
correlation near 1 would whiten away exactly the information of slow effects: offsets, lags,
drag-area factors.)
"""

from __future__ import annotations

import math

import numpy as np

from .criteria import value


def channel_labels(mask: np.ndarray) -> np.ndarray:
    """Channel index of every entry of a residual vector taken as ``r[mask]`` (row-major, time-ordered)."""
    return np.nonzero(mask)[1]


def ar1(r: np.ndarray, labels: np.ndarray, n_channels: int) -> np.ndarray:
    """Lag-1 autocorrelation of each channel's residuals (time-ordered), clipped to [0, 0.99]."""
    out = np.zeros(n_channels)
    for c in range(n_channels):
        x = r[labels == c]
        if x.size > 3 and np.dot(x, x) > 0:
            out[c] = float(np.clip(np.dot(x[1:], x[:-1]) / np.dot(x, x), 0.0, 0.99))
    return out


def per_channel_rss(r: np.ndarray, labels: np.ndarray, n_channels: int) -> np.ndarray:
    return np.array([float(np.sum(r[labels == c] ** 2)) for c in range(n_channels)])


class Likelihood:
    """The likelihood of residuals with each channel's scale profiled out and its correlation counted
    by the number of independent samples the residuals hold.

    Per channel ``c`` with ``n_c`` residuals of sum of squares ``S_c``, a change of the model from the
    current residuals to ``r`` changes ``-2 ln L`` by

        Delta_c = m_c ln(S_c(r) / S_c(current)),   m_c = n_c (1 - rho_c) / (1 + rho_c),

    ``rho_c`` the lag-1 correlation of the candidate's own residuals ``r`` and ``m_c`` the effective
    number of independent samples of an AR(1) series (the variance inflation of a mean under AR(1)
    errors, Box, Jenkins & Reinsel, Time Series Analysis, sec. 7.1; Bayley & Hammersley 1946). Both
    residual vectors are judged under the candidate's noise model, so the change is monotone in the
    misfit: a smaller misfit is never less likely. (The exact AR(1) likelihood with ``rho``
    profiled for each candidate prefers a large smooth misfit to a smaller rough one, because a smooth
    misfit is "predictable": an opening fitted to a third of its misfit scored worse than none.) A
    slow misfit that a candidate leaves in place keeps ``rho`` near 1 and counts for few samples.
    """

    def __init__(self, r_current: np.ndarray, labels: np.ndarray, n_channels: int):
        self.labels = labels
        self.n_channels = n_channels
        self.nc = np.array([int(np.sum(labels == c)) for c in range(n_channels)])
        self.s0 = np.maximum(per_channel_rss(r_current, labels, n_channels), 1e-300)
        self.d0 = self.deviance(r_current)

    def effective(self, r: np.ndarray) -> np.ndarray:
        """Effective number of independent samples of each channel of ``r``."""
        rho = ar1(r, self.labels, self.n_channels)
        return self.nc * (1.0 - rho) / (1.0 + rho)

    def deviance(self, r: np.ndarray) -> float:
        """``-2 ln L`` of ``r`` up to a constant: white residuals of profiled scale, effective samples."""
        s = np.maximum(per_channel_rss(r, self.labels, self.n_channels), 1e-300)
        used = self.nc > 0
        m = self.effective(r)
        return float(np.sum(m[used] * np.log(s[used] / self.nc[used])))

    def deviance_change(self, r: np.ndarray) -> float:
        """Delta(-2 ln L) of residuals ``r`` against the current model, both judged with ``r``'s effective
        sample counts (class docstring)."""
        s = np.maximum(per_channel_rss(r, self.labels, self.n_channels), 1e-300)
        used = self.nc > 0
        m = self.effective(r)
        return float(np.sum(m[used] * np.log(s[used] / self.s0[used])))

    def fisher(self, jac: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Fisher information of the parameters: J^T J / sigma_c^2 per channel, scaled by m_c / n_c (the
        information of correlated residuals)."""
        s = np.maximum(per_channel_rss(r, self.labels, self.n_channels), 1e-300)
        m = self.effective(r)
        k = jac.shape[1]
        F = np.zeros((k, k))
        for c in range(self.n_channels):
            sel = self.labels == c
            if sel.any():
                F += (m[c] / self.nc[c]) * (jac[sel].T @ jac[sel]) / (s[c] / self.nc[c])
        return F



def _prior_scaled_eigenvalues(F: np.ndarray, sigma) -> np.ndarray:
    """Eigenvalues of ``S F S`` (S the prior sigmas): how many times the data narrow the prior, by direction."""
    if F.size == 0:
        return np.zeros(0)
    SFS = F * np.outer(sigma, sigma)
    return np.linalg.eigvalsh(0.5 * (SFS + SFS.T))


def evidence(lik: Likelihood, r: np.ndarray, jac: np.ndarray, x, centre, sigma) -> dict:
    """-2 ln B of a fitted candidate against the current model, its parts, and its identifiability."""
    d_dev = lik.deviance_change(r)
    z = (np.asarray(x, float) - centre) / sigma
    F = lik.fisher(jac, r)
    eig = _prior_scaled_eigenvalues(F, sigma)
    occam = float(np.sum(np.log1p(np.maximum(eig, 0.0))))
    jw = np.where(np.isfinite(jac), jac, 0.0)
    eig0 = _prior_scaled_eigenvalues(jw.T @ jw, sigma)  # the instrument's Fisher information
    ok = bool(np.all(np.isfinite(eig)) and (eig0.size == 0 or eig0.min() >= value("identified_min_information_ratio")))
    with np.errstate(divide="ignore", invalid="ignore"):
        try:
            cov = np.linalg.inv(F) if ok else np.linalg.pinv(F)
        except np.linalg.LinAlgError:
            cov = np.full_like(F, np.nan)
        data_std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    score = d_dev + float(z @ z) + occam
    return {"score": float(score) if math.isfinite(score) else math.inf, "deviance_change": d_dev,
            "prior_penalty": float(z @ z), "occam": occam, "identified": ok,
            "min_information_ratio": float(eig0.min()) if eig0.size else math.inf,
            "data_std": [float(v) for v in data_std], "residual_ar1": [float(v) for v in ar1(r, lik.labels, lik.n_channels)]}
