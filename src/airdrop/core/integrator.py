"""Adaptive Dormand-Prince 5(4) integration of one staged flight, with located events.

Method: the embedded Runge-Kutta pair of Dormand & Prince (J. Comput. Appl. Math. 6, 1980),
local extrapolation, FSAL, error per component atol + rtol max(|y0|, |y1|) in the RMS norm, step
factor 0.9 err^(-1/5) clipped to [0.2, 5] (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.4).
Between steps the solution is the cubic Hermite interpolant of (y0, f0, y1, f1).

Stiffness: a canopy far behind a light payload damps the pitch and yaw rates on a time scale
far shorter than the descent, which makes explicit steps stability-bound. Hairer's test for
DOPRI5 (h |lambda| ~ h ||k7 - k6|| / ||y7 - y6|| > 3.25 in the error-weighted norm on 15 accepted steps not interrupted by 6 calm ones, Hairer &
Wanner, Solving ODEs II, sec. IV.2) then switches to the L-stable two-stage Rosenbrock method
ROS2 (Verwer, Spee, Blom & Hundsdorfer, SIAM J. Sci. Comput. 20, 1999; gamma = 1 + 1/sqrt 2,
embedded first-order error estimate) with a finite-difference Jacobian, until the next
discontinuity, where the explicit method resumes; it also resumes (for 100, 200, 400 ... steps, then the
test runs again) when, 20 steps after the switch, the Rosenbrock step is not 2.3 times longer than the explicit ones, the break-even of
16 against 7 function evaluations a step.

Events: known-time discontinuities (timers, end of inflation) are hit exactly by shortening the
step; state events (altitude, pitot pressure, landing) are bracketed by a sign change over an
accepted step, located by bisection on the interpolant to ``event_tol`` (default 1e-6 s, far
inside the 1 ms requirement), and reached by a fresh step of exactly that length. The landing
instant is located the same way on altitude - ground. The loop is bounded by ``max_steps`` and
``max_time_s``, and stops on NaN or runaway rates with a status code (``layout.STATUS_*``).
"""

import math

import numpy as np
from numba import njit

from . import layout as L
from .atmosphere import ATM_US76, us76_fill
from .dynamics import dcm, euler_to_quat, quat_to_euler, rhs
from .sequence import (
    apply_actions,
    arm,
    crossed,
    due_event,
    event_function,
    next_break,
    on_fired,
    shift_centre_of_mass,
)

# Dormand-Prince coefficients
C2, C3, C4, C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
E1 = 71 / 57600
E3 = -71 / 16695
E4 = 71 / 1920
E5 = -17253 / 339200
E6 = 22 / 525
E7 = -1 / 40

NY = L.N_STATE


@njit(cache=True, error_model="numpy")
def _f(t, y, dy, aux, M):
    rhs(t, y, dy, aux, M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8], M[9], M[10])



# step-size control (Hairer, Norsett & Wanner I, sec. II.4; named as in scipy's integrate/_ivp/rk.py)
SAFETY = 0.9  # factor on the optimal step
MIN_FACTOR = 0.2  # least step ratio after a step
MAX_FACTOR = 5.0  # largest step ratio after a step
NAN_FACTOR = 0.25  # step ratio after a trial step that produced NaN
ERR_EXPONENT_DP5 = -0.2  # -1 / (q + 1), q = 4 the order of the embedded error estimate
ERR_EXPONENT_ROS2 = -0.5  # ROS2's first-order embedded estimate
TINY_ERROR = 1e-10  # below this error norm the step grows by MAX_FACTOR
TINY_STEP = 1e-12  # relative step (to 1 + t) below which the integration has underflowed, s
# stiffness switch (Hairer & Wanner II, sec. IV.2, the DOPRI5 test)
STIFF_H_LAMBDA = 3.25  # h |lambda| above which an explicit step looks stability-bound
STIFF_STEPS = 15  # stiff-looking steps in a row before the switch
CALM_STEPS = 6  # calm steps that reset the stiff count
ROS2_TRIAL_STEPS = 20  # Rosenbrock steps between pay-off checks
ROS2_PAYOFF = 2.3  # Rosenbrock step / explicit step at which the switch pays (16 vs 7 evaluations)
COOLDOWN_START = 50  # explicit steps after a switch back before the test may switch again (doubles)
RHS_PER_DP5 = 7
RHS_PER_ROS2 = 16
# outcomes of the root search over one step
ROOT_NONE = -2
ROOT_LANDING = -1


@njit(cache=True, error_model="numpy")
def _f(t, y, dy, aux, model):
    rhs(t, y, dy, aux, model[0], model[1], model[2], model[3], model[4], model[5], model[6], model[7], model[8],
        model[9], model[10])


@njit(cache=True, error_model="numpy")
def _dp_step(t, y, h, k1, ynew, k7, aux, rtol, atol, model, ks):
    """One Dormand-Prince step; ``k7`` = f(t+h, ynew) (FSAL).

    Returns the RMS error norm and Hairer's stiffness indicator h |lambda| ~ h ||k7 - k6|| / ||y7 - y6||
    (both in the error-weighted norm)."""
    k2, k3, k4, k5, k6, yt = ks[0], ks[1], ks[2], ks[3], ks[4], ks[5]
    for i in range(NY):
        yt[i] = y[i] + h * A21 * k1[i]
    _f(t + C2 * h, yt, k2, aux, model)
    for i in range(NY):
        yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
    _f(t + C3 * h, yt, k3, aux, model)
    for i in range(NY):
        yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
    _f(t + C4 * h, yt, k4, aux, model)
    for i in range(NY):
        yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
    _f(t + C5 * h, yt, k5, aux, model)
    for i in range(NY):
        yt[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i])
    _f(t + h, yt, k6, aux, model)
    for i in range(NY):
        ynew[i] = y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i])
    _f(t + h, ynew, k7, aux, model)
    s = 0.0
    num = 0.0
    den = 0.0
    for i in range(NY):
        e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i])
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e / sc) ** 2
        num += ((k7[i] - k6[i]) / sc) ** 2  # scaled like the error, so no component dominates by its units
        den += ((ynew[i] - yt[i]) / sc) ** 2
    stiffness = h * math.sqrt(num / den) if den > 0.0 else 0.0
    return math.sqrt(s / NY), stiffness


GAMMA_ROS2 = 1.0 + 1.0 / math.sqrt(2.0)


@njit(cache=True, error_model="numpy")
def _ros2_step(t, y, h, k1, ynew, k7, aux, rtol, atol, model, jac, ks):
    """One ROS2 step (W = I - gamma h J, J by forward differences); returns the RMS error norm."""
    ytmp = ks[0]
    ftmp = ks[1]
    for j in range(NY):
        d = 1e-7 * max(abs(y[j]), 1e-2)
        for i in range(NY):
            ytmp[i] = y[i]
        ytmp[j] += d
        _f(t, ytmp, ftmp, aux, model)
        for i in range(NY):
            jac[i, j] = (ftmp[i] - k1[i]) / d
    w = -GAMMA_ROS2 * h * jac
    for i in range(NY):
        w[i, i] += 1.0
    s1 = np.linalg.solve(w, k1)
    for i in range(NY):
        ytmp[i] = y[i] + h * s1[i]
    _f(t + h, ytmp, ftmp, aux, model)
    for i in range(NY):
        ftmp[i] -= 2.0 * s1[i]
    s2 = np.linalg.solve(w, ftmp)
    for i in range(NY):
        ynew[i] = y[i] + h * (1.5 * s1[i] + 0.5 * s2[i])
    _f(t + h, ynew, k7, aux, model)
    s = 0.0
    for i in range(NY):
        e = 0.5 * h * (s1[i] + s2[i])
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e / sc) ** 2
    return math.sqrt(s / NY)


@njit(cache=True, error_model="numpy")
def _step(stiff, t, y, h, k1, ynew, k7, aux, rtol, atol, model, ks, jac):
    """One trial step of the method in use: (error norm, stiffness indicator, rhs evaluations)."""
    if stiff:
        return _ros2_step(t, y, h, k1, ynew, k7, aux, rtol, atol, model, jac, ks), 0.0, RHS_PER_ROS2
    err, stiffness = _dp_step(t, y, h, k1, ynew, k7, aux, rtol, atol, model, ks)
    return err, stiffness, RHS_PER_DP5


@njit(cache=True, error_model="numpy")
def _hermite(y0, f0, y1, f1, h, th, out):
    th2 = th * th
    th3 = th2 * th
    h00 = 2 * th3 - 3 * th2 + 1
    h10 = th3 - 2 * th2 + th
    h01 = -2 * th3 + 3 * th2
    h11 = th3 - th2
    for i in range(NY):
        out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i]


@njit(cache=True, error_model="numpy")
def initial_state(par):
    """State vector at release from the release block of ``par``."""
    y = np.zeros(NY)
    y[L.Y_DOWN] = -par[L.G_REL_ALT]
    v = par[L.G_REL_SPEED]
    gam = math.radians(par[L.G_REL_FPA])
    psi = math.radians(par[L.G_REL_HEADING])
    vn = v * math.cos(gam) * math.cos(psi)
    ve = v * math.cos(gam) * math.sin(psi)
    vd = -v * math.sin(gam)
    if math.isnan(par[L.G_REL_PITCH]):
        q = euler_to_quat(psi, gam, 0.0)
    else:
        q = euler_to_quat(math.radians(par[L.G_REL_YAW]), math.radians(par[L.G_REL_PITCH]),
                          math.radians(par[L.G_REL_ROLL]))
    rm = dcm(q)
    for i in range(3):
        y[L.Y_U + i] = rm[0, i] * vn + rm[1, i] * ve + rm[2, i] * vd
    y[L.Y_P] = math.radians(par[L.G_REL_P])
    y[L.Y_Q] = math.radians(par[L.G_REL_Q])
    y[L.Y_R] = math.radians(par[L.G_REL_R])
    y[L.Y_Q0:L.Y_Q3 + 1] = q
    return y


@njit(cache=True, error_model="numpy")
def _record(row, t, y, aux, mass, stage):
    """One trajectory row (``layout.T_*``) from the state and the diagnostics at ``t``."""
    q = y[L.Y_Q0:L.Y_Q3 + 1] / math.sqrt(y[L.Y_Q0] ** 2 + y[L.Y_Q1] ** 2 + y[L.Y_Q2] ** 2 + y[L.Y_Q3] ** 2)
    rm = dcm(q)
    yaw, pitch, roll = quat_to_euler(q)
    u, v, w = y[L.Y_U], y[L.Y_V], y[L.Y_W]
    row[L.T_TIME] = t
    row[L.T_NORTH] = y[L.Y_NORTH]
    row[L.T_EAST] = y[L.Y_EAST]
    row[L.T_ALT] = -y[L.Y_DOWN]
    row[L.T_V_NORTH] = rm[0, 0] * u + rm[0, 1] * v + rm[0, 2] * w
    row[L.T_V_EAST] = rm[1, 0] * u + rm[1, 1] * v + rm[1, 2] * w
    row[L.T_V_UP] = -(rm[2, 0] * u + rm[2, 1] * v + rm[2, 2] * w)
    row[L.T_AIRSPEED] = aux[L.A_AIRSPEED]
    row[L.T_MACH] = aux[L.A_MACH]
    row[L.T_QBAR] = aux[L.A_QBAR]
    row[L.T_ALPHA] = aux[L.A_ALPHA]
    row[L.T_PITCH] = math.degrees(pitch)
    row[L.T_YAW] = math.degrees(yaw)
    row[L.T_ROLL] = math.degrees(roll)
    row[L.T_MASS] = mass
    row[L.T_FORCE] = aux[L.A_FORCE]
    row[L.T_STAGE] = stage


@njit(cache=True, error_model="numpy")
def _event_record(rec, t, y, aux, mass):
    rec[L.R_FIRED] = 1.0
    rec[L.R_TIME] = t
    rec[L.R_NORTH] = y[L.Y_NORTH]
    rec[L.R_EAST] = y[L.Y_EAST]
    rec[L.R_ALT] = -y[L.Y_DOWN]
    rec[L.R_QBAR] = aux[L.A_QBAR]
    rec[L.R_QBAR_PITOT] = aux[L.A_PITOT]
    rec[L.R_ALPHA] = aux[L.A_ALPHA]
    rec[L.R_AIRSPEED] = aux[L.A_AIRSPEED]
    rec[L.R_MASS] = mass
    rec[L.R_FORCE] = aux[L.A_FORCE]


# ----------------------------------------------------------------------------- the flight's handlers

@njit(cache=True, error_model="numpy")
def _fire_due_events(t, y, k1, aux, model, ev_int, deploy, release, es, etol, evrec):
    """Fire every event due at ``t`` (timers, delays, switches already closed), in order.

    Each event's actions change the model, so the derivative ``k1`` is evaluated afresh after it.
    Returns (number of events fired, stage index after them or -1, rhs evaluations).
    """
    par, chutes, cs, rt = model[0], model[1], model[2], model[3]
    n_chutes = chutes.shape[0]
    n_fired = 0
    stage = -1.0
    while True:
        e = due_event(t, es, etol)
        if e < 0:
            break
        apply_actions(e, t, par, chutes, cs, rt, deploy, release, n_chutes)
        shift_centre_of_mass(e, y, par, chutes, rt, n_chutes)
        _f(t, y, k1, aux, model)
        _event_record(evrec[e], t, y, aux, rt[L.RT_MASS])
        on_fired(e, t, y, aux, par, ev_int, es, n_chutes)
        stage = e + 1.0
        n_fired += 1
    return n_fired, stage, n_fired


@njit(cache=True, error_model="numpy")
def _clip_step(t, h, h_max, t_break, t_max):
    """Step to try from ``t``: ``h`` capped by ``h_max``, shortened to land exactly on the next known
    break ``t_break`` and not to pass ``t_max``. Returns (step, whether it ends on the break)."""
    hh = min(h, h_max)
    hit_break = False
    if t + hh >= t_break - TINY_STEP:
        hh = t_break - t
        hit_break = True
    if t + hh > t_max:
        hh = t_max - t
    return hh, hit_break


@njit(cache=True, error_model="numpy")
def _bisect(t, hh, y, k1, ynew, k7, kind, direction, value, g0, with_rhs, etol, yi, dy_scratch, aux_scratch, model):
    """Locate, to ``etol`` in time, where the event function (``sequence.event_function``) crosses
    inside the accepted step [t, t + hh], on the step's interpolant. The one root finder of the
    integrator: landing, altitude and pitot events all use it.

    ``with_rhs`` evaluates the diagnostics at each trial point (needed by the pitot function).
    Returns (fraction of the step at the bracket's far end, rhs evaluations)."""
    th_lo = 0.0
    th_hi = 1.0
    n_rhs = 0
    while (th_hi - th_lo) * hh > etol:
        mid = 0.5 * (th_lo + th_hi)
        _hermite(y, k1, ynew, k7, hh, mid, yi)
        if with_rhs:
            _f(t + mid * hh, yi, dy_scratch, aux_scratch, model)
            n_rhs += 1
        if crossed(direction, kind, g0, event_function(kind, value, yi, aux_scratch)):
            th_hi = mid
        else:
            th_lo = mid
    return th_hi, n_rhs


@njit(cache=True, error_model="numpy")
def _find_root(t, hh, y, k1, ynew, k7, aux, g_land_prev, ground, ev_int, es, etol, yi, dy_scratch, aux_scratch,
               model):
    """Earliest state event inside the accepted step: the landing or an armed altitude/pitot event.

    Returns (root time, ROOT_NONE | ROOT_LANDING | event index, rhs evaluations)."""
    par = model[0]
    n_chutes = model[1].shape[0]
    t_root = np.inf
    root = ROOT_NONE
    n_rhs = 0
    g_land = -ynew[L.Y_DOWN] - ground
    if g_land <= 0.0 and g_land_prev > 0.0:
        th, n = _bisect(t, hh, y, k1, ynew, k7, L.K_ALTITUDE, -1, ground, g_land_prev, False, etol, yi,
                        dy_scratch, aux_scratch, model)
        t_root = t + th * hh
        root = ROOT_LANDING
    for e in range(ev_int.shape[0]):
        kind = ev_int[e, L.EI_KIND]
        if es[e, L.ES_FIRED] != 0.0 or es[e, L.ES_ARMED] == 0.0 or not (kind == L.K_ALTITUDE or kind == L.K_QBAR):
            continue
        value = par[L.event_base(e, n_chutes) + L.E_VALUE]
        g0 = es[e, L.ES_GPREV]
        direction = ev_int[e, L.EI_DIRECTION]
        if crossed(direction, kind, g0, event_function(kind, value, ynew, aux)):
            th, n = _bisect(t, hh, y, k1, ynew, k7, kind, direction, value, g0, True, etol, yi, dy_scratch,
                            aux_scratch, model)
            n_rhs += n
            tr = t + th * hh
            if tr < t_root:
                t_root = tr
                root = e
    return t_root, root, n_rhs


@njit(cache=True, error_model="numpy")
def _update_event_functions(y, aux, ev_int, es, model):
    """Remember each armed state event's function value at the new step start."""
    par = model[0]
    n_chutes = model[1].shape[0]
    for e in range(ev_int.shape[0]):
        kind = ev_int[e, L.EI_KIND]
        if es[e, L.ES_ARMED] != 0.0 and (kind == L.K_ALTITUDE or kind == L.K_QBAR):
            es[e, L.ES_GPREV] = event_function(kind, par[L.event_base(e, n_chutes) + L.E_VALUE], y, aux)


@njit(cache=True, error_model="numpy")
def _sample_outputs(t, hh, y, k1, ynew, k7, t_out, i_out, traj, n_rec, stage, yi, dy_scratch, aux_scratch, model):
    """Write the trajectory rows for output times inside (t, t + hh] from the step's interpolant.
    Returns (next output index, rows written so far, rhs evaluations)."""
    mass = model[3][L.RT_MASS]
    n_rhs = 0
    while i_out < t_out.size and t_out[i_out] <= t + hh and n_rec < traj.shape[0]:
        th = (t_out[i_out] - t) / hh if hh > 0 else 1.0
        _hermite(y, k1, ynew, k7, hh, th, yi)
        _f(t_out[i_out], yi, dy_scratch, aux_scratch, model)
        n_rhs += 1
        _record(traj[n_rec], t_out[i_out], yi, aux_scratch, mass, stage)
        n_rec += 1
        i_out += 1
    return i_out, n_rec, n_rhs


@njit(cache=True, error_model="numpy")
def _accept(y, k1, ynew, k7):
    """Take the step: the new state (quaternion renormalised) and its derivative (FSAL)."""
    qn = math.sqrt(ynew[L.Y_Q0] ** 2 + ynew[L.Y_Q1] ** 2 + ynew[L.Y_Q2] ** 2 + ynew[L.Y_Q3] ** 2)
    for i in range(NY):
        y[i] = ynew[i]
        k1[i] = k7[i]
    for i in range(L.Y_Q0, L.Y_Q3 + 1):
        y[i] /= qn


@njit(cache=True, error_model="numpy")
def _track_peaks(summary, t, aux):
    """Running maxima of the dynamic pressure and the canopy pull, with their times."""
    if aux[L.A_QBAR] > summary[L.S_MAX_QBAR]:
        summary[L.S_MAX_QBAR] = aux[L.A_QBAR]
        summary[L.S_T_MAX_QBAR] = t
    if aux[L.A_FORCE] > summary[L.S_PEAK_FORCE]:
        summary[L.S_PEAK_FORCE] = aux[L.A_FORCE]
        summary[L.S_T_PEAK_FORCE] = t


@njit(cache=True, error_model="numpy")
def _health(y, opts):
    """Status code for a diverged or runaway state, or -1 when the state is sound."""
    for i in range(NY):
        if not math.isfinite(y[i]):
            return L.STATUS_NAN
    rate = math.sqrt(y[L.Y_P] ** 2 + y[L.Y_Q] ** 2 + y[L.Y_R] ** 2)
    spd = math.sqrt(y[L.Y_U] ** 2 + y[L.Y_V] ** 2 + y[L.Y_W] ** 2)
    if rate > opts[L.O_MAX_RATE] or spd > opts[L.O_MAX_SPEED]:
        return L.STATUS_RUNAWAY
    return -1


@njit(cache=True, error_model="numpy")
def _next_step_size(hh, err, stiff, accepted):
    """Step-size control: SAFETY * err^(-1/(q+1)) clipped to [MIN_FACTOR, MAX_FACTOR] (no growth after a
    rejection; NAN_FACTOR after a NaN trial)."""
    expo = ERR_EXPONENT_ROS2 if stiff else ERR_EXPONENT_DP5
    if not accepted:
        if math.isnan(err):
            return NAN_FACTOR * hh
        return hh * max(MIN_FACTOR, SAFETY * err ** expo)
    if err < TINY_ERROR:
        return MAX_FACTOR * hh
    return hh * min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * err ** expo))


@njit(cache=True, error_model="numpy")
def _update_stiffness(sw, hh, h, stiffness):
    """Method auto: Hairer's DOPRI5 stiffness counters switch to ROS2 after STIFF_STEPS stiff-looking
    steps not interrupted by CALM_STEPS calm ones; every ROS2_TRIAL_STEPS Rosenbrock steps the switch is
    kept only while it pays (step >= ROS2_PAYOFF times the explicit one), else the explicit method resumes
    for a cooldown that doubles each time. Updates ``sw`` (``layout.SW_*``); returns the next step size."""
    if sw[L.SW_STIFF] != 0.0:
        sw[L.SW_SEG_N] += 1.0
        if sw[L.SW_SEG_N] >= ROS2_TRIAL_STEPS:
            if h < ROS2_PAYOFF * sw[L.SW_H_EXPLICIT]:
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
            sw[L.SW_N_STIFF] = 0.0
            sw[L.SW_H_EXPLICIT] = hh
            sw[L.SW_SEG_N] = 0.0
    else:
        sw[L.SW_N_CALM] += 1.0
        if sw[L.SW_N_CALM] >= CALM_STEPS:
            sw[L.SW_N_STIFF] = 0.0
    return h


@njit(cache=True, error_model="numpy")
def _finish_landing(summary, t, y):
    """Landing time, place and velocity (ground-relative, north/east/up) into the summary."""
    summary[L.S_LAND_TIME] = t
    summary[L.S_LAND_NORTH] = y[L.Y_NORTH]
    summary[L.S_LAND_EAST] = y[L.Y_EAST]
    vv = np.empty(3)
    rm = dcm(y[L.Y_Q0:L.Y_Q3 + 1])
    for i in range(3):
        vv[i] = rm[i, 0] * y[L.Y_U] + rm[i, 1] * y[L.Y_V] + rm[i, 2] * y[L.Y_W]
    summary[L.S_LAND_SPEED] = math.sqrt(vv[0] ** 2 + vv[1] ** 2 + vv[2] ** 2)
    summary[L.S_LAND_VUP] = -vv[2]


# ----------------------------------------------------------------------------- the flight

@njit(cache=True, error_model="numpy")
def fly(par, n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtab, mach_axis, alpha_axis, aero_coef,
        opts, t_out, traj, evrec, summary):
    """Fly one staged airdrop from release to landing.

    Parameters
    ----------
    par : numpy.ndarray
        Flat parameter vector (``layout``).
    n_chutes : int
        Number of parachutes.
    ev_int, deploy, release : numpy.ndarray
        Event structure (``layout.EI_*``, see ``sequence``).
    atm, wmodel, wtab, gtab, mach_axis, alpha_axis, aero_coef :
        Atmosphere state, wind model and table, gust table, payload aero table.
    opts : numpy.ndarray
        Solver options (``layout.O_*``).
    t_out : numpy.ndarray
        Sorted times at which to record the trajectory (may be empty).
    traj : numpy.ndarray
        Output (len(t_out) + n_events + 2, N_TRAJ) trajectory rows.
    evrec : numpy.ndarray
        Output (n_events, N_EVREC) state at each event.
    summary : numpy.ndarray
        Output (N_SUMMARY) landing, extremes, solver counters and status.

    Returns
    -------
    int
        Number of trajectory rows written.
    """
    rtol = opts[L.O_RTOL]
    atol = opts[L.O_ATOL]
    max_steps = int(opts[L.O_MAX_STEPS])
    t_max = opts[L.O_MAX_TIME]
    h_max = opts[L.O_H_MAX]
    etol = opts[L.O_EVENT_TOL]
    event_rows = opts[L.O_EVENT_ROWS] != 0.0
    method = int(opts[L.O_METHOD])
    n_ev = ev_int.shape[0]
    c0 = L.chute_base(0)
    chutes = par[c0:c0 + n_chutes * L.N_CHUTE].copy().reshape((n_chutes, L.N_CHUTE))
    cs = np.zeros((n_chutes, L.N_CS))
    cs[:, L.CS_TSEP] = np.nan
    rt = np.array([par[L.G_MASS], par[L.G_IXX], par[L.G_IYY], par[L.G_IZZ], 0.0])
    atm = atm.copy()
    if atm[0] == ATM_US76:
        us76_fill(atm, par[L.G_TEMP_OFFSET])
    model = (par, chutes, cs, rt, atm, wmodel, wtab, gtab, mach_axis, alpha_axis, aero_coef)
    es = np.zeros((n_ev, L.N_ES))
    es[:, L.ES_TSCHED] = np.nan
    evrec[:, :] = np.nan
    evrec[:, L.R_FIRED] = 0.0
    summary[:] = np.nan
    ground = par[L.G_GROUND_ALT]

    y = initial_state(par)
    t = 0.0
    aux = np.zeros(L.N_AUX)
    k1 = np.zeros(NY)
    k7 = np.zeros(NY)
    ynew = np.zeros(NY)
    yi = np.zeros(NY)  # interpolated state
    dy_scratch = np.zeros(NY)
    aux_scratch = np.zeros(L.N_AUX)
    ks = np.zeros((6, NY))
    jac = np.zeros((NY, NY))
    _f(t, y, k1, aux, model)
    for e in range(n_ev):
        if ev_int[e, L.EI_ARMED_BY] < 0:
            arm(e, t, y, aux, par, ev_int, es, n_chutes)
    stage = 0.0
    n_rec = 0
    i_out = 0
    n_rhs = 1
    steps = 0
    rejected = 0
    stiff_steps = 0
    summary[L.S_MAX_QBAR] = aux[L.A_QBAR]
    summary[L.S_T_MAX_QBAR] = 0.0
    summary[L.S_PEAK_FORCE] = aux[L.A_FORCE]
    summary[L.S_T_PEAK_FORCE] = 0.0
    status = -1
    h = opts[L.O_H_INIT]
    sw = np.zeros(L.N_SW)
    sw[L.SW_STIFF] = 1.0 if method == 2 else 0.0
    sw[L.SW_BACKOFF] = COOLDOWN_START
    g_land_prev = -y[L.Y_DOWN] - ground

    while True:
        n_fired, new_stage, n = _fire_due_events(t, y, k1, aux, model, ev_int, deploy, release, es, etol, evrec)
        n_rhs += n
        if n_fired > 0:
            stage = new_stage
            if event_rows and n_rec < traj.shape[0]:
                _record(traj[n_rec], t, y, aux, rt[L.RT_MASS], stage)
                n_rec += 1
        if status >= 0:
            break
        if steps >= max_steps:
            status = L.STATUS_STEP_CAP
            break
        if t >= t_max:
            status = L.STATUS_TIME_LIMIT
            break
        tb = next_break(t, es, chutes, cs)
        hh, hit_break = _clip_step(t, h, h_max, tb, t_max)
        if hh < TINY_STEP * (1.0 + t):
            if hit_break:
                t = tb
                continue
            status = L.STATUS_STEP_UNDERFLOW
            break
        stiff = sw[L.SW_STIFF] != 0.0
        err, stiffness, n = _step(stiff, t, y, hh, k1, ynew, k7, aux, rtol, atol, model, ks, jac)
        n_rhs += n
        if not (err <= 1.0):
            rejected += 1
            h = _next_step_size(hh, err, stiff, False)
            if h < TINY_STEP * (1.0 + t):
                status = L.STATUS_STEP_UNDERFLOW if not math.isnan(err) else L.STATUS_NAN
                break
            continue
        # accepted: a state event inside the step shortens it to the earliest root
        t_root, root, n = _find_root(t, hh, y, k1, ynew, k7, aux, g_land_prev, ground, ev_int, es, etol, yi,
                                     dy_scratch, aux_scratch, model)
        n_rhs += n
        if root != ROOT_NONE:
            hr = t_root - t
            if hr > TINY_STEP:
                _, _, n = _step(stiff, t, y, hr, k1, ynew, k7, aux, rtol, atol, model, ks, jac)
                n_rhs += n
            else:
                ynew[:] = y
                k7[:] = k1
                _f(t, ynew, k7, aux, model)
            hh = hr
            hit_break = False
        i_out, n_rec, n = _sample_outputs(t, hh, y, k1, ynew, k7, t_out, i_out, traj, n_rec, stage, yi, dy_scratch,
                                          aux_scratch, model)
        n_rhs += n
        t_prev = t
        t = t + hh if not hit_break else tb
        _accept(y, k1, ynew, k7)
        steps += 1
        _track_peaks(summary, t, aux)
        status = _health(y, opts)
        if status >= 0:
            break
        h = _next_step_size(hh, err, stiff, True)
        if stiff:
            stiff_steps += 1
        if method == 0:
            h = _update_stiffness(sw, hh, h, stiffness)
        if hit_break:
            # a known discontinuity (end of inflation, a timer): the derivative on the far side
            _f(t, y, k1, aux, model)
            n_rhs += 1
        if (hit_break or root >= 0) and method == 0:
            # transients follow a discontinuity: the explicit method again
            sw[L.SW_STIFF] = 0.0
            sw[L.SW_COOLDOWN] = 0.0
            sw[L.SW_N_STIFF] = 0.0
        g_land_prev = -y[L.Y_DOWN] - ground
        if root == ROOT_LANDING:
            status = L.STATUS_LANDED
            _finish_landing(summary, t, y)
            if event_rows and n_rec < traj.shape[0]:
                _record(traj[n_rec], t, y, aux, rt[L.RT_MASS], stage)
                n_rec += 1
            continue
        if root >= 0:
            es[root, L.ES_TSCHED] = t  # fires at the top of the loop
        _update_event_functions(y, aux, ev_int, es, model)
        if t_prev == t:
            status = L.STATUS_STEP_UNDERFLOW
            break

    summary[L.S_STATUS] = status
    summary[L.S_STEPS] = steps
    summary[L.S_REJECTED] = rejected
    summary[L.S_RHS] = n_rhs
    summary[L.S_LAST_TIME] = t
    summary[L.S_LAST_ALT] = -y[L.Y_DOWN]
    summary[L.S_STATE:L.S_STATE + NY] = y
    summary[L.S_STIFF_STEPS] = stiff_steps
    return n_rec


@njit(cache=True, error_model="numpy")
def fly_batch(pars, n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtabs, mach_axis, alpha_axis, aero_coef,
              opts, t_out, n_traj_rows, evrecs, summaries, trajs):
    """Fly every row of ``pars`` (n_samples, n_params) in one compiled call.

    ``gtabs`` is (n_samples, n_rows, 4) gust tables (n_rows may be 0). ``trajs`` is
    (n_samples, rows, N_TRAJ) or (n_samples, 0, N_TRAJ) when no trajectory is wanted; the number
    of rows written per sample goes to ``n_traj_rows``.
    """
    for s in range(pars.shape[0]):
        n_traj_rows[s] = fly(pars[s], n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtabs[s], mach_axis,
                             alpha_axis, aero_coef, opts, t_out, trajs[s], evrecs[s], summaries[s])
