"""Step-size control and the stiffness switch of the flight loop (:func:`airdrop.core.integrator.fly`).

The step ratio after a step is SAFETY err^(-1/(q+1)) clipped to [MIN_FACTOR, MAX_FACTOR], q the
order of the embedded error estimate (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.4; the
constants named as in scipy's ``integrate/_ivp/rk.py``); after an accepted explicit step the PI ratio
SAFETY err^-(1/5 - 0.75 beta) err_prev^beta (PI_BETA), and no growth right after a rejection. Method ``auto`` starts explicit (DOPRI5)
and switches to the Rosenbrock-W method ROS34PW2 (STIFF_METHOD) on Hairer's stiffness test (Solving ODEs
II, sec. IV.2), keeping it only while it pays; the switch state is the ``sw`` row (``layout.SW_*``), which
also holds the age of the Jacobian ROS34PW2 reuses. ROS2's exponent stays for ``steppers.ROS2``, which the
flight no longer uses.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import layout as L
from .jit import no_alloc
from .steppers import METHOD_DP5, METHOD_ROS2, METHOD_ROS34

# step-size control (Hairer, Norsett & Wanner I, sec. II.4; the names are scipy's, integrate/_ivp/rk.py)
SAFETY = 0.9  # factor on the optimal step
MIN_FACTOR = 0.2  # least step ratio after a step
# Largest step ratio after a step: 5, the top of the range 1.5 to 5 that Hairer, Norsett & Wanner give for it
# (sec. II.4, with eq. 4.13), where scipy and dopri5.f take 10: the cautious end, because a flight restarts
# after every event and break into a transient (an opening), where a step grown too far is rejected.
MAX_FACTOR = 5.0
NAN_FACTOR = 0.25  # step ratio after a trial step that produced NaN
ERR_EXPONENT_DP5 = -0.2  # -1 / (q + 1), q = 4 the order of the embedded error estimate
ERR_EXPONENT_ROS2 = -0.5  # ROS2's first-order embedded estimate
ERR_EXPONENT_ROS34 = -1.0 / 3.0  # ROS34PW2's second-order embedded estimate
TINY_ERROR = 1e-10  # below this error norm the step grows by MAX_FACTOR
# PI control of the explicit steps (Gustafsson, ACM TOMS 17, 1991; Hairer & Wanner II, sec. IV.2, and
# Hairer's dopri5.f, whose beta this is): the ratio SAFETY err^-(1/5 - 0.75 beta) err_old^beta damps
# the accept/reject cycle of a step at its stability limit (a stiff descent under a canopy)
PI_BETA = 0.04
ERR_OLD_MIN = 1e-4  # floor of the previous error in the PI ratio (dopri5.f)
# stiffness switch (Hairer & Wanner II, sec. IV.2, the DOPRI5 test)
STIFF_H_LAMBDA = 3.25  # h |lambda| above which an explicit step looks stability-bound
STIFF_STEPS = 15  # stiff-looking steps in a row before the switch
CALM_STEPS = 6  # calm steps that reset the stiff count
ROSENBROCK_TRIAL_STEPS = 20  # Rosenbrock steps between pay-off checks
ROSENBROCK_PAYOFF = 2.3  # Rosenbrock step / explicit step below which the switch is undone (a ROS34PW2 step costs 4
# evaluations, an LU and four solves, and a new Jacobian 11 every JAC_MAX_AGE steps or after a rejection; an
# explicit one 6)
# The Rosenbrock method of method auto and of method rosenbrock, and its error norm (docs/solver.md has the
# measurements behind the numbers, on EOSS-324-22 against the DOP853 reference)
STIFF_METHOD = METHOD_ROS34
JAC_REJECT_AGE = 2  # a rejected ROS34PW2 step with a Jacobian this old (accepted steps) evaluates a new one
JAC_MAX_AGE = 5  # accepted ROS34PW2 steps a Jacobian is reused for (20: as many steps, 10 % more rejected)
# Tolerance factors: the landing depends on the velocity over the ground and hardly on the swing of the
# payload; 10 and 1000 keep the landing of EOSS-324-22 within 0.015 s and 6 cm of the reference (the
# bounds: 0.05 s, 1 m), at half the steps of weights 1 (1 and 1000: 18,085 steps, 0.002 s)
VELOCITY_TOL_SCALE = 10.0
ATTITUDE_TOL_SCALE = 1000.0
COOLDOWN_START = 50  # explicit steps after a switch back before the test may switch again (doubles)


@no_alloc
def next_step_size(hh, err, method, accepted, sw):
    """Step-size control after a step of ``method``: SAFETY * err^(-1/(q+1)) clipped to [MIN_FACTOR,
    MAX_FACTOR] (no growth after a rejection; NAN_FACTOR after a NaN trial); an accepted explicit step uses
    the PI ratio (PI_BETA) with the last accepted error kept in ``sw[SW_ERR_OLD]``, and does not grow right
    after a rejection."""
    stiff = method != METHOD_DP5
    if method == METHOD_DP5:
        expo = ERR_EXPONENT_DP5
    elif method == METHOD_ROS2:
        expo = ERR_EXPONENT_ROS2
    else:
        expo = ERR_EXPONENT_ROS34
    if not accepted:
        sw[L.SW_REJECTED] = 1.0
        if math.isnan(err):
            return NAN_FACTOR * hh
        return hh * max(MIN_FACTOR, SAFETY * err ** expo)
    after_reject = sw[L.SW_REJECTED] != 0.0
    sw[L.SW_REJECTED] = 0.0
    if stiff:
        fac = MAX_FACTOR if err < TINY_ERROR else SAFETY * err ** expo
    else:
        e = max(err, TINY_ERROR)
        fac = SAFETY * e ** (expo + 0.75 * PI_BETA) * sw[L.SW_ERR_OLD] ** PI_BETA
        sw[L.SW_ERR_OLD] = max(err, ERR_OLD_MIN)
    fac = min(MAX_FACTOR, max(MIN_FACTOR, fac))
    if after_reject:
        fac = min(fac, 1.0)
    return hh * fac


@no_alloc
def update_stiffness(sw, hh, h, stiffness):
    """Method auto: Hairer's DOPRI5 stiffness counters switch to STIFF_METHOD after STIFF_STEPS stiff-looking
    steps not interrupted by CALM_STEPS calm ones; every ROSENBROCK_TRIAL_STEPS Rosenbrock steps the switch is
    kept only while it pays (step >= ROSENBROCK_PAYOFF times the explicit one), else the explicit method resumes
    for a cooldown that doubles each time. Updates ``sw`` (``layout.SW_*``); returns the next step size."""
    if sw[L.SW_STIFF] != 0.0:
        sw[L.SW_SEG_N] += 1.0
        if sw[L.SW_SEG_N] >= ROSENBROCK_TRIAL_STEPS:
            if h < ROSENBROCK_PAYOFF * sw[L.SW_H_EXPLICIT]:
                sw[L.SW_STIFF] = 0.0
                sw[L.SW_BACKOFF] *= 2.0
                sw[L.SW_COOLDOWN] = sw[L.SW_BACKOFF]
                h = sw[L.SW_H_EXPLICIT]
            sw[L.SW_SEG_N] = 0.0
    elif sw[L.SW_COOLDOWN] > 0.0:
        sw[L.SW_COOLDOWN] -= 1.0
    elif stiffness > STIFF_H_LAMBDA:
        sw[L.SW_N_CALM] = 0.0
        sw[L.SW_N_STIFF] += 1.0
        if sw[L.SW_N_STIFF] >= STIFF_STEPS:
            sw[L.SW_STIFF] = 1.0
            sw[L.SW_JAC_AGE] = -1.0
            sw[L.SW_N_STIFF] = 0.0
            sw[L.SW_H_EXPLICIT] = hh
            sw[L.SW_SEG_N] = 0.0
    else:
        sw[L.SW_N_CALM] += 1.0
        if sw[L.SW_N_CALM] >= CALM_STEPS:
            sw[L.SW_N_STIFF] = 0.0
    return h


@no_alloc
def age_jacobian(sw, method, accepted):
    """The reused Jacobian of ROS34PW2 after a step of ``method``: one step older after an accepted step, due
    for a new evaluation after JAC_MAX_AGE of them or after a rejected step that did not have a fresh one
    (``sw[SW_JAC_AGE]`` < 0: evaluate before the next Rosenbrock step)."""
    if method != METHOD_ROS34:
        return
    if accepted:
        sw[L.SW_JAC_AGE] += 1.0
        if sw[L.SW_JAC_AGE] >= JAC_MAX_AGE:
            sw[L.SW_JAC_AGE] = -1.0
    elif sw[L.SW_JAC_AGE] >= JAC_REJECT_AGE:
        sw[L.SW_JAC_AGE] = -1.0


@njit(cache=True, error_model="numpy")
def error_weights(n):
    """Error weight of each state in the Rosenbrock steps' norm (``steppers.Linear.wtol``,
    ``flightnorm.flight_error_norm``): 1 on the position and any riser states, VELOCITY_TOL_SCALE on the
    velocity (measured in north/east/down), ATTITUDE_TOL_SCALE on the body rates and the quaternion."""
    w = np.ones(n)
    for i in range(L.Y_U, L.Y_W + 1):
        w[i] = VELOCITY_TOL_SCALE
    for i in range(L.Y_P, L.Y_Q3 + 1):
        w[i] = ATTITUDE_TOL_SCALE
    return w


@njit(cache=True, error_model="numpy")
def switch_state(method_option):
    """The switch state ``sw`` (``layout.SW_*``) at release for the solver option ``layout.O_METHOD``
    (0 auto, 1 explicit, 2 Rosenbrock): the Rosenbrock method from the start only when asked for."""
    sw = np.zeros(L.N_SW)
    sw[L.SW_STIFF] = 1.0 if method_option == 2 else 0.0
    sw[L.SW_BACKOFF] = COOLDOWN_START
    sw[L.SW_ERR_OLD] = ERR_OLD_MIN
    sw[L.SW_JAC_AGE] = -1.0
    return sw


@no_alloc
def restart_explicit(sw):
    """Method auto after a discontinuity: transients follow, so the explicit method again, its stiffness
    count from zero and no cooldown."""
    sw[L.SW_STIFF] = 0.0
    sw[L.SW_COOLDOWN] = 0.0
    sw[L.SW_N_STIFF] = 0.0
    sw[L.SW_JAC_AGE] = -1.0
