"""The error norm of the flight's Rosenbrock steps: what the answers need, not every state alike.

The state holds the velocity in body axes, so a payload swinging under its canopy (the pendulum of a
long descent, rates ~0.005-0.03 rad/s in sheared wind) swings its body-axis velocity components by
V theta while its velocity over the ground, which the landing point integrates, stays smooth. A norm
on the body components asks for that swing to atol (m/s); this one measures the velocity error where
the answers use it, in north/east/down: the difference between the NED velocities of the step's
solution and of its embedded solution (each rotated by its own attitude). The body rates and the
attitude quaternion enter weighted by ``wtol`` (their tolerance wtol_i (atol + rtol |y_i|)), and the
position and any further states (elastic risers) at the user's tolerances. RMS over the states, as
the explicit method's norm (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.4, eq. 4.11).
"""

import math

from . import layout as L
from .jit import no_alloc
from .rotation import body_to_ned


@no_alloc
def _unit_rows(q0, q1, q2, q3):
    """Rows of the body -> NED direction-cosine matrix of the quaternion (q0..q3) normalised."""
    s = 1.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return ((s * (q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3), s * 2.0 * (q1 * q2 - q0 * q3), s * 2.0 * (q1 * q3 + q0 * q2)),
            (s * 2.0 * (q1 * q2 + q0 * q3), s * (q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3), s * 2.0 * (q2 * q3 - q0 * q1)),
            (s * 2.0 * (q1 * q3 - q0 * q2), s * 2.0 * (q2 * q3 + q0 * q1), s * (q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3)))


@no_alloc
def _ned_velocity(y, e, sign):
    """NED velocity (m/s) of the state y + sign e (``e`` an error vector, sign 0 or -1)."""
    rm = _unit_rows(y[L.Y_Q0] + sign * e[L.Y_Q0], y[L.Y_Q1] + sign * e[L.Y_Q1], y[L.Y_Q2] + sign * e[L.Y_Q2],
                    y[L.Y_Q3] + sign * e[L.Y_Q3])
    return body_to_ned(rm, y[L.Y_U] + sign * e[L.Y_U], y[L.Y_V] + sign * e[L.Y_V], y[L.Y_W] + sign * e[L.Y_W])


@no_alloc
def flight_error_norm(y0, y1, e, rtol, atol, wtol):
    """RMS error norm of a flight step from ``y0`` to ``y1`` with the embedded error estimate ``e``
    (y1 minus the embedded solution), the velocity error measured in north/east/down (module docstring).

    Parameters
    ----------
    y0, y1 : numpy.ndarray
        States at the step's start and end (``layout.Y_*``, then any riser states).
    e : numpy.ndarray
        The step's error estimate, per state.
    rtol, atol : float
        Relative and absolute tolerances (atol in the state's units: m, m/s, rad/s, -).
    wtol : numpy.ndarray
        Weight of each state's tolerance (used for the rates, the quaternion and the riser states).

    Returns
    -------
    float
        The norm; the step is accepted when it is <= 1.
    """
    n = y0.shape[0]
    s = 0.0
    for i in range(n):
        if i < L.Y_U or i > L.Y_W:
            sc = wtol[i] * (atol + rtol * max(abs(y0[i]), abs(y1[i])))
            s += (e[i] / sc) ** 2
    v1 = _ned_velocity(y1, e, 0.0)
    v1_hat = _ned_velocity(y1, e, -1.0)
    v0 = _ned_velocity(y0, e, 0.0)
    for k in range(3):
        sc = wtol[L.Y_U + k] * (atol + rtol * max(abs(v0[k]), abs(v1[k])))
        s += ((v1[k] - v1_hat[k]) / sc) ** 2
    return math.sqrt(s / n)
