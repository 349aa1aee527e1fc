"""Simulated channels at the data times, continued past the simulated landing.

A fit compares the model with every measured point. When the model lands before the data end (a
slower fall measured than modelled: a cold day, a bigger canopy), the points after the simulated
landing have no simulated value. A constant penalty there makes the misfit a step function of the
parameters (the optimum then sits where the landing crosses the last data time) and scores the
baseline differently from the candidates. Instead the flight is continued *kinematically* from
its landing state: the altitude keeps falling below the ground at the landing descent rate, the
horizontal position drifts on with the last horizontal velocity, and every other channel (speeds,
dynamic pressure, force, attitude) holds its last value. That is the terminal motion the descent
had reached (a canopy at terminal speed falls at a slowly changing rate), it is continuous in the
parameters (the landing time and state are), and it keeps every residual finite.

Failed flights (diverged, step cap) stay NaN: the caller decides what a failure costs.
"""

from __future__ import annotations

import numpy as np

from ..core import layout as L
from ..scenario.compile import Compiled, run_batch

_OK_STATUS = (L.STATUS_LANDED, L.STATUS_TIME_LIMIT)
_TRAJ_INDEX = {c: i for i, c in enumerate(L.TRAJ_COLUMNS)}
_POSITION = {"altitude_m": "v_up_mps", "north_m": "v_north_mps", "east_m": "v_east_mps"}
CONTINUATION = ("after the simulated landing the flight is continued kinematically with its landing velocity: "
                "altitude below the ground at the landing descent rate, horizontal drift at the last horizontal "
                "velocity, other channels held at their last values")


def fly_sampled(comp: Compiled, P: np.ndarray, times: np.ndarray, channels, continued: bool = True) -> np.ndarray:
    """Fly the parameter rows ``P`` and sample ``channels`` at ``times``.

    Parameters
    ----------
    continued : bool
        Continue landed flights past the ground to the last time (see the module text); else NaN
        after the landing.

    Returns
    -------
    ndarray, (n, n_t, n_channels)
        NaN for flights that failed (diverged, step cap), and after landing unless ``continued``.
    """
    # the flight's peak qbar and pull are not needed here (a steady descent would search every step for them)
    return sampled(run_batch(comp, P, t_out=times, event_rows=False, peaks=False), times, channels, continued)


def sampled(flights: tuple, times: np.ndarray, channels, continued: bool = True) -> np.ndarray:
    """:func:`fly_sampled` of flights already flown: ``flights`` is what
    :func:`~airdrop.scenario.compile.run_batch` returned for ``t_out=times, event_rows=False``."""
    cols = [_TRAJ_INDEX[c] for c in channels]
    summ, _, trajs, rows = flights
    out = trajs[:, :times.size][:, :, cols].copy()
    for i in range(out.shape[0]):
        k = int(rows[i])
        out[i, k:] = np.nan
        status = summ[i, L.S_STATUS]
        if status not in _OK_STATUS:
            out[i] = np.nan
        elif continued and status == L.STATUS_LANDED and k < times.size:
            _fill(out[i], times, trajs[i], k, summ[i], channels)
    return out


def _fill(out: np.ndarray, times: np.ndarray, full: np.ndarray, k: int, summ: np.ndarray, channels) -> None:
    """Kinematic continuation of one landed flight from row ``k`` on (in place)."""
    t_land = float(summ[L.S_LAND_TIME])
    last = full[k - 1] if k > 0 else np.zeros(L.N_TRAJ)
    land = {"altitude_m": float(summ[L.S_LAST_ALT]), "north_m": float(summ[L.S_LAND_NORTH]),
            "east_m": float(summ[L.S_LAND_EAST])}
    vel = {"v_up_mps": float(summ[L.S_LAND_VUP]), "v_north_mps": float(last[_TRAJ_INDEX["v_north_mps"]]),
           "v_east_mps": float(last[_TRAJ_INDEX["v_east_mps"]])}
    dt = np.maximum(times[k:] - t_land, 0.0)
    for j, c in enumerate(channels):
        if c in _POSITION:
            out[k:, j] = land[c] + vel[_POSITION[c]] * dt
        elif c in vel:
            out[k:, j] = vel[c]
        else:
            out[k:, j] = last[_TRAJ_INDEX[c]] if k > 0 else np.nan
