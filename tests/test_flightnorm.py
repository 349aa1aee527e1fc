"""The Rosenbrock steps' error norm (``core/flightnorm.py``): velocity error over the ground, not in body axes."""

import math

import numpy as np

from airdrop.core import layout as L
from airdrop.core.flightnorm import flight_error_norm

RTOL = ATOL = 1e-6


def _state(yaw_rad, u, w):
    """A state with attitude quaternion (yaw about down only) and body velocity (u, 0, w)."""
    y = np.zeros(L.N_STATE)
    y[L.Y_Q0], y[L.Y_Q3] = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    y[L.Y_U], y[L.Y_W] = u, w
    return y


def test_a_swing_that_leaves_the_ground_velocity_alone_counts_only_through_the_attitude():
    """The embedded solution yawed by 0.01 rad with its body velocity turned back by as much has the same NED
    velocity: the velocity adds nothing, only the quaternion error, at its weight."""
    y1 = _state(0.0, 10.0, 5.0)
    d = 0.01
    hat = _state(d, 10.0 * math.cos(d), 5.0)
    hat[L.Y_V] = -10.0 * math.sin(d)  # (u, v) in the yawed axes: the same velocity north/east
    e = y1 - hat
    w = np.ones(L.N_STATE)
    w[L.Y_P:L.Y_Q3 + 1] = 1000.0
    got = flight_error_norm(y1, y1, e, RTOL, ATOL, w)
    q = [(e[i] / (1000.0 * (ATOL + RTOL * abs(y1[i])))) ** 2 for i in range(L.Y_Q0, L.Y_Q3 + 1)]
    assert math.isclose(got, math.sqrt(sum(q) / L.N_STATE), rel_tol=1e-6)
    body = [(e[i] / (ATOL + RTOL * abs(y1[i]))) ** 2 for i in range(L.Y_U, L.Y_W + 1)]
    assert got < 0.01 * math.sqrt(sum(body) / L.N_STATE)  # what a body-axis norm would have asked


def test_a_velocity_error_over_the_ground_counts_at_the_velocity_weight():
    """Level attitude, 1e-4 m/s error in the down velocity, weight 10: the RMS of one term."""
    y1 = _state(0.0, 10.0, 5.0)
    e = np.zeros(L.N_STATE)
    e[L.Y_W] = 1e-4
    w = np.ones(L.N_STATE)
    w[L.Y_U:L.Y_W + 1] = 10.0
    sc = 10.0 * (ATOL + RTOL * 5.0)
    assert math.isclose(flight_error_norm(y1, y1, e, RTOL, ATOL, w), 1e-4 / sc / math.sqrt(L.N_STATE), rel_tol=1e-9)
