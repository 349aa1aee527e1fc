"""The instrument's noise, read off the record itself, not off any model's misfit.

A flight record is a smooth signal plus the instrument's noise. Differencing twice removes the
signal (its curvature is small at flight-data sampling rates) and keeps the noise: for white noise of
standard deviation ``sigma`` the second difference ``x_t - 2 x_(t-1) + x_(t-2)`` has variance
``6 sigma^2``. Its scale is measured robustly (the median absolute deviation), so that an opening or a
glitch in the record does not count as noise.

What the second differences cannot see is slow noise: AR(1) noise of lag-1 correlation ``phi`` has
second differences of variance ``sigma^2 (6 - 8 phi + 2 phi^2)``, whose correlations change by less
than 0.17 over all ``phi`` (-2/3 at 0, -1/2 near 1: Box, Jenkins & Reinsel, Time Series Analysis,
ch. 3), too little to estimate ``phi`` from a record. So ``sigma`` here is the fast (white) part of
the noise, what the instrument resolves from one sample to the next; a slow part, from the
instrument or from the model, is the discrepancy that the likelihood of each candidate counts by the
effective samples of its own residuals (:mod:`airdrop.diagnose.scoring`), and the diagnosis reports the
correlation left in its final residuals.

A misfit-based noise (the old AR(1) profiled on the baseline's residuals, near 1 where the model
is wrong) is never used to say what the data can resolve: it hides every slow effect.
"""

from __future__ import annotations

import math

import numpy as np

MAD_TO_SIGMA = 1.4826  # the MAD of a Gaussian is 0.6745 sigma

# The finest resolution a flight record can claim per channel (GPS and baro altitude to 0.5 m, speeds
# to 0.05 m/s, ...): filtered records (GPS solutions are smoothed) have second differences far below
# their real error, and the floor keeps the noise honest.
NOISE_FLOORS = {"altitude_m": 0.5, "north_m": 0.5, "east_m": 0.5, "v_up_mps": 0.05, "v_north_mps": 0.05,
                "v_east_mps": 0.05, "airspeed_mps": 0.05, "qbar_pa": 1.0, "force_n": 1.0, "alpha_deg": 0.1,
                "pitch_deg": 0.1, "yaw_deg": 0.1, "roll_deg": 0.1, "mach": 1e-4}


def _mad_scale(x: np.ndarray) -> float:
    return MAD_TO_SIGMA * float(np.median(np.abs(x - np.median(x))))


def instrument_noise(y: np.ndarray) -> float:
    """Standard deviation (units of ``y``) of the fast noise of a sampled channel, from its second
    differences (module docstring); NaN with fewer than 8 finite samples."""
    yy = np.asarray(y, float)
    yy = yy[np.isfinite(yy)]
    if yy.size < 8:
        return float("nan")
    d = yy[2:] - 2.0 * yy[1:-1] + yy[:-2]
    sigma = _mad_scale(d) / math.sqrt(6.0)
    floor = 1e-6 * max(float(np.max(np.abs(yy))), 1.0)
    return float(max(sigma, floor))


def channel_noise(channel: str, y: np.ndarray, given: float | None = None) -> float:
    """Noise sigma of one channel: ``given`` (``--sigma``) or the record's own, never below the
    channel's resolution floor (:data:`NOISE_FLOORS`)."""
    if given is not None:
        return float(given)
    sigma = instrument_noise(y)
    return max(sigma, NOISE_FLOORS.get(channel, 0.0)) if math.isfinite(sigma) else sigma
