"""Adaptive integration of one staged flight, with located events: the flight loop.

Method (``steppers``): Dormand-Prince 5(4) with its 4th-order dense output; step factor
SAFETY err^(-1/5) clipped to [MIN_FACTOR, MAX_FACTOR] (Hairer, Norsett & Wanner, Solving ODEs I,
sec. II.4).

Stiffness: a canopy far behind a light payload damps the pitch and yaw rates on a time scale
far shorter than the descent, which makes explicit steps stability-bound. Hairer's test for
DOPRI5 (h |lambda| > STIFF_H_LAMBDA in the error-weighted norm on STIFF_STEPS accepted steps not
interrupted by CALM_STEPS calm ones, Hairer & Wanner, Solving ODEs II, sec. IV.2) then switches to
the L-stable Rosenbrock-W method ROS34PW2 (order 3, a Jacobian by forward differences reused over
JAC_MAX_AGE steps, its own LU; the error norm of :mod:`airdrop.core.flightnorm`) until the next
discontinuity, where the explicit method resumes; it also resumes (for a cooldown of 100, 200, 400 ...
steps) when after ROSENBROCK_TRIAL_STEPS steps the Rosenbrock step is not ROSENBROCK_PAYOFF times the
explicit one. The step-size control and the switch, with their named constants, are in
:mod:`airdrop.core.stepcontrol`.

Events: known-time discontinuities (timers, end of inflation) are hit exactly by shortening the
step, whose last stages see the left limit; the derivative is evaluated afresh just past the
break. Events adding apparent mass at once apply the impulse balance (``dynamics.opening_impulse``).
State events (altitude, pitot pressure, landing on the ground under the payload: flat, or the
terrain table of a DEM, ``core.terrain``) are bracketed by a sign change between the step
ends or at N_PROBE - 1 interior points of the dense output (so a double crossing inside a step is
seen), located by one bisection on the dense output to ``event_tol`` (default 1e-6 s) and reached
by a fresh step of exactly that length. The maxima of qbar and of the canopy pull are located on the
dense output too. Output rows are right-continuous: a row at an event's time holds the state after
it. The loop is bounded by ``max_steps`` and ``max_time_s``, and stops on NaN or runaway rates with
a status code (``layout.STATUS_*``).
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit

from . import layout as L
from .aerodynamics import total_alpha_deg
from .atmosphere import ATM_US76, humidity_fill, us76_fill
from .dynamics import euler_to_quat, flight_rhs, opening_impulse, quat_to_euler
from .flightnorm import flight_error_norm
from .jit import inlined, no_alloc
from .locate import ROOT_LANDING, ROOT_NONE, find_root, peak_watch, peaks_in_step, sample, scratch, track_peaks
from .riser import n_state
from .riser_events import line_stretch_root, on_deploy, on_line_stretch, separation_frame, track_loads
from .rotation import body_to_ned, dcm, dcm_rows, quat_norm, unit_quat
from .sequence import (
    apply_actions,
    arm,
    due_event,
    event_function,
    next_break,
    on_fired,
    shift_centre_of_mass,
    start_fills,
)
from .stepcontrol import (
    STIFF_METHOD,
    age_jacobian,
    error_weights,
    next_step_size,
    restart_explicit,
    switch_state,
    update_stiffness,
)
from .steppers import (
    K_END,
    METHOD_DP5,
    N_K,
    RHS_PER_DP5,
    RHS_PER_ROS34,
    Linear,
    Step,
    dp_step,
    jacobian_fd,
    ros34_step,
)
from .terrain import clearance

TINY_STEP = 1e-12  # relative step (to 1 + t) below which the integration has underflowed, s


@njit(cache=True, error_model="numpy")
def initial_state(par):
    """State vector at release from the release block of ``par``."""
    y = np.zeros(L.N_STATE)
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


@no_alloc
def _record(row, t, y, aux, mass, stage):
    """One trajectory row (``layout.T_*``) from the state and the diagnostics at ``t``."""
    q = unit_quat(y)
    yaw, pitch, roll = quat_to_euler(q)
    vn, ve, vd = body_to_ned(dcm_rows(q), y[L.Y_U], y[L.Y_V], y[L.Y_W])
    row[L.T_TIME] = t
    row[L.T_NORTH] = y[L.Y_NORTH]
    row[L.T_EAST] = y[L.Y_EAST]
    row[L.T_ALT] = -y[L.Y_DOWN]
    row[L.T_V_NORTH] = vn
    row[L.T_V_EAST] = ve
    row[L.T_V_UP] = -vd
    row[L.T_AIRSPEED] = aux[L.A_AIRSPEED]
    row[L.T_MACH] = aux[L.A_MACH]
    row[L.T_QBAR] = aux[L.A_QBAR]
    row[L.T_ALPHA] = total_alpha_deg(aux[L.A_VA_X], aux[L.A_VA_Y], aux[L.A_VA_Z])
    row[L.T_PITCH] = math.degrees(pitch)
    row[L.T_YAW] = math.degrees(yaw)
    row[L.T_ROLL] = math.degrees(roll)
    row[L.T_MASS] = mass
    row[L.T_FORCE] = aux[L.A_FORCE]
    row[L.T_ACCEL_X] = aux[L.A_ACCEL_X]
    row[L.T_ACCEL] = aux[L.A_ACCEL]
    row[L.T_STAGE] = stage


@no_alloc
def _event_record(rec, t, y, aux, mass, impulse):
    rec[L.R_FIRED] = 1.0
    rec[L.R_TIME] = t
    rec[L.R_NORTH] = y[L.Y_NORTH]
    rec[L.R_EAST] = y[L.Y_EAST]
    rec[L.R_ALT] = -y[L.Y_DOWN]
    rec[L.R_QBAR] = aux[L.A_QBAR]
    rec[L.R_QBAR_PITOT] = aux[L.A_PITOT]
    rec[L.R_ALPHA] = total_alpha_deg(aux[L.A_VA_X], aux[L.A_VA_Y], aux[L.A_VA_Z])
    rec[L.R_AIRSPEED] = aux[L.A_AIRSPEED]
    rec[L.R_MASS] = mass
    rec[L.R_FORCE] = aux[L.A_FORCE]
    rec[L.R_IMPULSE] = impulse


@no_alloc
def _design_record(rec, qbar_ls, cds, t_fill):
    """Design-load inputs of an event record; its stage peak starts at the pull just after the event."""
    rec[L.R_QBAR_LS] = qbar_ls
    rec[L.R_CDS] = cds
    rec[L.R_FILL] = t_fill
    rec[L.R_PEAK_FORCE] = rec[L.R_FORCE]
    rec[L.R_T_PEAK_FORCE] = rec[L.R_TIME]


STAGE_PEAK_WINDOW_S = 1.0  # the stage peak is searched on the dense output until 2 t_fill + this after the event


@no_alloc
def _in_opening_window(evrec, stage, t):
    """True while the step from ``t`` starts inside the opening window of the current stage's event
    (twice its fill time plus STAGE_PEAK_WINDOW_S), where its pull peak is searched on the dense output."""
    e = int(stage) - 1
    return e >= 0 and not t > evrec[e, L.R_TIME] + 2.0 * evrec[e, L.R_FILL] + STAGE_PEAK_WINDOW_S


@no_alloc
def _offer_stage_end(evrec, stage, t, hh, aux1):
    """Offer the pull at the step's end ``t + hh`` to the current stage's peak (outside its opening window)."""
    e = int(stage) - 1
    if e >= 0 and aux1[L.A_FORCE] > evrec[e, L.R_PEAK_FORCE]:
        evrec[e, L.R_PEAK_FORCE] = aux1[L.A_FORCE]
        evrec[e, L.R_T_PEAK_FORCE] = t + hh


@no_alloc
def _stage_peak(evrec, stage, step, aux0, aux1, sc, model, stage_summary):
    """Peak canopy pull of the current stage (from the last event fired, ``stage - 1``, to the next).

    Every step end is offered; in the opening window after the event (twice its fill time plus
    STAGE_PEAK_WINDOW_S) the step's dense output is searched like the flight's peak
    (``locate.peaks_in_step`` on a scratch summary that watches only the pull). Returns rhs evaluations."""
    e = int(stage) - 1
    if e < 0:
        return 0
    rec = evrec[e]
    if not _in_opening_window(evrec, stage, step.t):
        _offer_stage_end(evrec, stage, step.t, step.h, aux1)
        return 0
    stage_summary[L.S_MAX_QBAR] = np.inf  # qbar is not watched
    stage_summary[L.S_PEAK_FORCE] = rec[L.R_PEAK_FORCE]
    stage_summary[L.S_T_PEAK_FORCE] = rec[L.R_T_PEAK_FORCE]
    n = peaks_in_step(step, aux0, aux1, sc, model, stage_summary)
    rec[L.R_PEAK_FORCE] = stage_summary[L.S_PEAK_FORCE]
    rec[L.R_T_PEAK_FORCE] = stage_summary[L.S_T_PEAK_FORCE]
    return n


# ----------------------------------------------------------------------------- the flight's phases

# What a phase hands back to the loop (named, so the loop reads what it gets)
Fired = namedtuple("Fired", "n_fired stage n_rhs")  # events fired, the stage after them, rhs evaluations
# One step from t: ``outcome`` STEP_ACCEPTED, STEP_JUMPED (a break nearer than the smallest step: t moves
# onto it) or a status code; the step ``hh``, whether it ends on the break ``t_break``, its method, error
# norm and stiffness indicator; ``h`` the step size to try next; rhs evaluations and rejected trials
Advance = namedtuple("Advance", "outcome hh hit_break t_break method err stiffness h n_rhs rejected")
STEP_ACCEPTED = -1
STEP_JUMPED = -2
# The state events inside an accepted step: ``root`` (ROOT_NONE | ROOT_LANDING | event index) and ``chute``
# the canopy whose lines stretch first (-1: none); ``hh`` the step, shortened to the earliest of them
Located = namedtuple("Located", "root chute hh n_rhs")
Outputs = namedtuple("Outputs", "i_out n_rec n_rhs")  # next output time, rows written, rhs evaluations


@njit(cache=True, error_model="numpy")
def _fire_due_events(t, y, k1, aux, model, ev_int, deploy, release, es, etol, evrec, cs_before):
    """Fire every event due at ``t`` (timers, delays, switches already closed), in order.

    Each event's actions change the model: apparent mass added at once gives the body an impulse
    (``dynamics.opening_impulse``), and the derivative ``k1`` and diagnostics ``aux`` are evaluated
    afresh after it, so the event record holds the state just after the event.
    Returns :data:`Fired` (the stage is -1 when nothing fired).
    """
    par, chutes, cs, rt = model.par, model.chutes, model.cs, model.rt
    n_chutes = chutes.shape[0]
    n_fired = 0
    stage = -1.0
    while True:
        e = due_event(t, es, etol)
        if e < 0:
            break
        cs_before[:, :] = cs
        qbar_ls = aux[L.A_QBAR]
        # elastic canopies on their lines are out of the payload; a separation's mass properties hold them
        sep_elastic = y.shape[0] > L.N_STATE and not math.isnan(par[L.event_base(e, n_chutes) + L.E_SEP_MASS])
        if sep_elastic:
            separation_frame(True, y, chutes, cs, cs_before, rt)
        apply_actions(e, t, par, chutes, cs, rt, deploy, release, n_chutes)
        cds, t_fill = start_fills(e, t, aux, par, chutes, cs, cs_before, n_chutes)
        shift_centre_of_mass(e, y, par, chutes, rt, n_chutes)
        if sep_elastic:
            separation_frame(False, y, chutes, cs, cs_before, rt)
        if y.shape[0] > L.N_STATE:
            on_deploy(e, t, y, chutes, cs, cs_before, rt)
        impulse = opening_impulse(t, y, model, cs_before)
        flight_rhs(t, y, k1, aux, model)
        _event_record(evrec[e], t, y, aux, rt[L.RT_MASS], impulse)
        _design_record(evrec[e], qbar_ls, cds, t_fill)
        on_fired(e, t, y, aux, par, ev_int, es, n_chutes)
        stage = e + 1.0
        n_fired += 1
    return Fired(n_fired, stage, n_fired)  # one rhs evaluation per event


@no_alloc
def _after_events(t, y, aux, rt, stage, summary, traj, n_rec, event_rows):
    """The flight just after events fired at ``t``: its peaks, its trajectory row (``event_rows``) and whether
    the payload is still sound (mass and inertia left). Returns (rows written, sound)."""
    track_peaks(summary, t, aux)
    if event_rows and n_rec < traj.shape[0]:
        _record(traj[n_rec], t, y, aux, rt[L.RT_MASS], stage)
        n_rec += 1
    return n_rec, _mass_sound(rt)


@njit(cache=True, error_model="numpy")
def _unfired_events(n_ev, evrec):
    """The event states at release (none scheduled, none fired) and the event records blanked."""
    es = np.zeros((n_ev, L.N_ES))
    es[:, L.ES_TSCHED] = np.nan
    evrec[:, :] = np.nan
    evrec[:, L.R_FIRED] = 0.0
    return es


@no_alloc
def _limit_status(steps, max_steps, t, t_max):
    """Status code when the flight reached its step or time limit, else -1."""
    if steps >= max_steps:
        return L.STATUS_STEP_CAP
    if t >= t_max:
        return L.STATUS_TIME_LIMIT
    return -1


@no_alloc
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
        hit_break = False
    return hh, hit_break


@no_alloc
def _dp_step(t, y, h, t_end, K, ynew, yt, aux, rtol, atol, model):
    """A Dormand-Prince step of the flight (``steppers.dp_step`` on ``dynamics.flight_rhs``), compiled without
    numba's runtime: the views of its stages cost no reference counts."""
    return dp_step(flight_rhs, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, model)


@no_alloc
def _ros34_step(t, y, h, t_end, K, ynew, yt, aux, rtol, atol, model, lin, sw):
    """A ROS34PW2 step of the flight (``steppers.ros34_step`` on ``dynamics.flight_rhs``), compiled without
    numba's runtime, its error in :func:`~airdrop.core.flightnorm.flight_error_norm`. The Jacobian in
    ``lin.jac`` is reused (a W-method), evaluated afresh by forward differences at (t, y) when
    ``sw[SW_JAC_AGE]`` < 0; the rigid body's rhs does not read the horizontal position, so its two
    columns are zero (an elastic riser's does: every column). Returns (error norm, rhs evaluations)."""
    n_rhs = RHS_PER_ROS34
    if sw[L.SW_JAC_AGE] < 0.0:
        j0 = L.Y_DOWN if y.shape[0] == L.N_STATE else 0
        jacobian_fd(flight_rhs, t, y, K[0], lin.jac, yt, K[1], aux, model, j0)
        sw[L.SW_JAC_AGE] = 0.0
        n_rhs += y.shape[0] - j0
    err = ros34_step(flight_rhs, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, model, lin)
    if math.isnan(err):
        return err, n_rhs
    return flight_error_norm(y, ynew, K[5], rtol, atol, lin.wtol), n_rhs


@inlined
def _trial(method, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, model, lin, sw):
    """One trial step of the flight, DOPRI5 or (``method`` != METHOD_DP5) ROS34PW2, each a kernel of its own
    without numba's runtime: (error norm, stiffness indicator, rhs evaluations)."""
    if method != METHOD_DP5:
        err, n = _ros34_step(t, y, h, t_end, K, ynew, yt, aux, rtol, atol, model, lin, sw)
        return err, 0.0, n
    err, stiffness = _dp_step(t, y, h, t_end, K, ynew, yt, aux, rtol, atol, model)
    return err, stiffness, RHS_PER_DP5


@inlined
def _advance(t, h, y, K, ynew, yt, aux, aux_new, model, es, sw, opts, lin):
    """Step from (t, y): trial steps of the method in use (``sw``), each rejected one retried with a smaller
    step, until one is accepted into (``ynew``, ``K``, ``aux_new``). A step ending on a known break samples
    its left limit there; a break nearer than the smallest step is jumped to (the derivative ``K[0]`` and
    ``aux`` evaluated just past it). Returns :data:`Advance`."""
    rtol = opts[L.O_RTOL]
    atol = opts[L.O_ATOL]
    chutes, cs = model.chutes, model.cs
    n_rhs = 0
    rejected = 0
    while True:
        tb = next_break(t, es, chutes, cs)
        hh, hit_break = _clip_step(t, h, opts[L.O_H_MAX], tb, opts[L.O_MAX_TIME])
        if hh < TINY_STEP * (1.0 + t):
            if hit_break:
                flight_rhs(tb, y, K[0], aux, model)
                return Advance(STEP_JUMPED, hh, hit_break, tb, METHOD_DP5, 0.0, 0.0, h, n_rhs + 1, rejected)
            return Advance(L.STATUS_STEP_UNDERFLOW, hh, hit_break, tb, METHOD_DP5, 0.0, 0.0, h, n_rhs, rejected)
        t_end = np.nextafter(tb, -np.inf) if hit_break else t + hh
        method = STIFF_METHOD if sw[L.SW_STIFF] != 0.0 else METHOD_DP5
        err, stiffness, n = _trial(method, t, y, hh, t_end, K, ynew, yt, aux_new, rtol, atol, model, lin, sw)
        n_rhs += n
        if err <= 1.0:
            return Advance(STEP_ACCEPTED, hh, hit_break, tb, method, err, stiffness, h, n_rhs, rejected)
        rejected += 1
        age_jacobian(sw, method, False)
        h = next_step_size(hh, err, method, False, sw)
        if h < TINY_STEP * (1.0 + t):
            status = L.STATUS_STEP_UNDERFLOW if not math.isnan(err) else L.STATUS_NAN
            return Advance(status, hh, hit_break, tb, method, err, stiffness, h, n_rhs, rejected)


@inlined
def _locate(step, aux_new, g_land_prev, ground, ev_int, es, etol, sc, model, opts, yt, lin, sw, terrain):
    """The earliest state event (landing, altitude, pitot) or line stretch inside the accepted ``step``; when
    there is one the step is taken again to end exactly there (into ``step.y1``, ``step.K``, ``aux_new``).
    Returns :data:`Located`."""
    t, y, K, ynew = step.t, step.y0, step.K, step.y1
    t_root, root, n_rhs = find_root(step, aux_new, g_land_prev, ground, ev_int, es, etol, sc, model, terrain)
    ls_chute = -1
    if y.shape[0] > L.N_STATE:
        t_ls, ls_chute = line_stretch_root(step, model.chutes, model.cs, etol, sc.y)
        if ls_chute >= 0 and (root == ROOT_NONE or t_ls < t_root):
            root = ROOT_NONE
            t_root = t_ls
        else:
            ls_chute = -1
    if root == ROOT_NONE and ls_chute < 0:
        return Located(root, ls_chute, step.h, n_rhs)
    hr = t_root - t
    if hr > TINY_STEP:
        _, _, n = _trial(step.method, t, y, hr, t + hr, K, ynew, yt, aux_new, opts[L.O_RTOL], opts[L.O_ATOL],
                         model, lin, sw)
    else:
        ynew[:] = y
        flight_rhs(t, ynew, K[K_END], aux_new, model)
        n = 1
    return Located(root, ls_chute, hr, n_rhs + n)


@no_alloc
def _update_event_functions(y, aux, ev_int, es, par, n_chutes):
    """Remember each armed state event's function value at the new step start."""
    for e in range(ev_int.shape[0]):
        kind = ev_int[e, L.EI_KIND]
        if es[e, L.ES_ARMED] != 0.0 and (kind == L.K_ALTITUDE or kind == L.K_QBAR):
            es[e, L.ES_GPREV] = event_function(kind, par[L.event_base(e, n_chutes) + L.E_VALUE], y, aux)


@no_alloc
def _sample_outputs(step, closed_end, t_out, i_out, traj, n_rec, stage, sc, model):
    """Write the trajectory rows for output times in [t, t + h) from the step's dense output.

    Right-continuous: an output time on the step's end (an event, a break) is written by the next
    step, after the event; ``closed_end`` (the last step: landing, time limit) includes the end.
    Returns (next output index, rows written so far, rhs evaluations)."""
    mass = model.rt[L.RT_MASS]
    t, hh = step.t, step.h
    n_rhs = 0
    t_end = t + hh
    while i_out < t_out.size and n_rec < traj.shape[0] and (t_out[i_out] < t_end or
                                                             (closed_end and t_out[i_out] <= t_end)):
        th = (t_out[i_out] - t) / hh if hh > 0 else 1.0
        sample(step, th, t_out[i_out], sc, model)
        n_rhs += 1
        _record(traj[n_rec], t_out[i_out], sc.y, sc.aux, mass, stage)
        n_rec += 1
        i_out += 1
    return i_out, n_rec, n_rhs


@no_alloc
def _outputs(step, closed_end, aux0, aux1, stage, t_out, i_out, traj, n_rec, peaks, summary, evrec, sc, model,
             stage_summary):
    """What the accepted ``step`` contributes to the outputs: the trajectory rows at the output times inside
    it, the flight's peaks (``peaks``) and the current stage's peak pull, from its dense output (``aux0``,
    ``aux1``: the diagnostics at its ends). Returns :data:`Outputs`."""
    n_rhs = 0
    if i_out < t_out.size:
        i_out, n_rec, n_rhs = _sample_outputs(step, closed_end, t_out, i_out, traj, n_rec, stage, sc, model)
    # extremes: the searches are called only where they look (most steps offer just their end)
    if peaks:
        track_peaks(summary, step.t + step.h, aux1)
        watch_q, watch_f = peak_watch(summary, aux0, aux1)
        if watch_q or watch_f:
            n_rhs += peaks_in_step(step, aux0, aux1, sc, model, summary)
    if _in_opening_window(evrec, stage, step.t):
        n_rhs += _stage_peak(evrec, stage, step, aux0, aux1, sc, model, stage_summary)
    else:
        _offer_stage_end(evrec, stage, step.t, step.h, aux1)
    return Outputs(i_out, n_rec, n_rhs)


@no_alloc
def _accept(y, K, ynew):
    """Take the step: the new state (quaternion renormalised) and its derivative (FSAL: ``K[0]`` =
    ``K[K_END]``)."""
    qn = quat_norm(ynew)
    for i in range(y.shape[0]):
        y[i] = ynew[i]
        K[0, i] = K[K_END, i]
    for i in range(L.Y_Q0, L.Y_Q3 + 1):
        y[i] /= qn


@no_alloc
def _mass_sound(rt):
    """True while the payload has mass and inertia left (``rt``); only events change them."""
    return rt[L.RT_MASS] > 0.0 and rt[L.RT_IXX] > 0.0 and rt[L.RT_IYY] > 0.0 and rt[L.RT_IZZ] > 0.0


@no_alloc
def _health(y, opts):
    """Status code for a diverged or runaway state, or -1 when the state is sound."""
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return L.STATUS_NAN
    rate = math.sqrt(y[L.Y_P] ** 2 + y[L.Y_Q] ** 2 + y[L.Y_R] ** 2)
    spd = math.sqrt(y[L.Y_U] ** 2 + y[L.Y_V] ** 2 + y[L.Y_W] ** 2)
    if rate > opts[L.O_MAX_RATE] or spd > opts[L.O_MAX_SPEED]:
        return L.STATUS_RUNAWAY
    return -1


@no_alloc
def _next_h(hh, err, stiffness, method, method_option, sw):
    """The step to try after an accepted step ``hh`` of ``method`` (its error norm and stiffness indicator);
    with method auto, Hairer's stiffness test may switch the method (``stepcontrol.update_stiffness``)."""
    h = next_step_size(hh, err, method, True, sw)
    age_jacobian(sw, method, True)
    if method_option == 0:
        h = update_stiffness(sw, hh, h, stiffness)
    return h


@inlined
def _past_step_end(t, y, K, aux, model, evrec, ls_chute, hit_break, restart, method_option, sw):
    """The flight just past the accepted step's end ``t``: a line stretch there starts its canopy's
    inflation; an elastic riser's loads are tracked; past a discontinuity (a known break, a line stretch)
    the derivative ``K[0]`` and ``aux`` are evaluated afresh, and after one or a state event (``restart``)
    method auto resumes the explicit method. Returns rhs evaluations."""
    n_rhs = 0
    if ls_chute >= 0:
        on_line_stretch(ls_chute, t, y, model, evrec)
        hit_break = True
    if y.shape[0] > L.N_STATE:
        track_loads(t, y, model.chutes, model.cs, model.rt, evrec)
    if hit_break:
        flight_rhs(t, y, K[0], aux, model)
        n_rhs = 1
    if (hit_break or restart) and method_option == 0:
        restart_explicit(sw)
    return n_rhs


@no_alloc
def _finish_landing(summary, t, y):
    """Landing time, place and velocity (ground-relative, north/east/up) into the summary."""
    summary[L.S_LAND_TIME] = t
    summary[L.S_LAND_NORTH] = y[L.Y_NORTH]
    summary[L.S_LAND_EAST] = y[L.Y_EAST]
    vv = body_to_ned(dcm_rows(y[L.Y_Q0:L.Y_Q3 + 1]), y[L.Y_U], y[L.Y_V], y[L.Y_W])
    summary[L.S_LAND_SPEED] = math.sqrt(vv[0] ** 2 + vv[1] ** 2 + vv[2] ** 2)
    summary[L.S_LAND_VUP] = -vv[2]


@njit(cache=True, error_model="numpy")
def _flight_model(par, n_chutes, atm, wmodel, wtab, gtab, mach_axis, alpha_axis, aero_coef):
    """The flight's :class:`~airdrop.core.layout.FlightModel` at release: its own copies of the parachute
    blocks, canopy states, mass properties and atmosphere (the day's temperature offset and humidity
    from ``par``)."""
    c0 = L.chute_base(0)
    chutes = par[c0:c0 + n_chutes * L.N_CHUTE].copy().reshape((n_chutes, L.N_CHUTE))
    cs = np.zeros((n_chutes, L.N_CS))
    cs[:, L.CS_TSEP] = np.nan
    rt = np.array([par[L.G_MASS], par[L.G_IXX], par[L.G_IYY], par[L.G_IZZ], 0.0])
    atm = atm.copy()
    if atm[L.ATM_MODEL] == ATM_US76:
        us76_fill(atm, par[L.G_TEMP_OFFSET])
    humidity_fill(atm, par[L.G_HUMIDITY_RH], par[L.G_HUMIDITY_SCALE])
    return L.FlightModel(par, chutes, cs, rt, atm, wmodel, wtab, gtab, mach_axis, alpha_axis, aero_coef)


@no_alloc
def _start_summary(summary, aux):
    """The summary at release: no landing yet, the running peaks at the release values, the counters at 0."""
    summary[:] = np.nan
    summary[L.S_MAX_QBAR] = aux[L.A_QBAR]
    summary[L.S_T_MAX_QBAR] = 0.0
    summary[L.S_PEAK_FORCE] = aux[L.A_FORCE]
    summary[L.S_T_PEAK_FORCE] = 0.0


@no_alloc
def _end_summary(summary, status, t, y, peaks):
    """The summary's status, last state and (for an elastic riser) its riser states at the end of the flight;
    without ``peaks`` the peaks are unset."""
    summary[L.S_STATUS] = status
    summary[L.S_LAST_TIME] = t
    summary[L.S_LAST_ALT] = -y[L.Y_DOWN]
    for i in range(L.N_STATE):
        summary[L.S_STATE + i] = y[i]
    if not peaks:
        summary[L.S_MAX_QBAR] = np.nan
        summary[L.S_T_MAX_QBAR] = np.nan
        summary[L.S_PEAK_FORCE] = np.nan
        summary[L.S_T_PEAK_FORCE] = np.nan
    n_rep = min((y.shape[0] - L.N_STATE) // L.N_RISER_STATE, L.N_RISER_REPORT)
    for i in range(n_rep * L.N_RISER_STATE):
        summary[L.S_RISER_STATE + i] = y[L.N_STATE + i]


# ----------------------------------------------------------------------------- the flight

@njit(cache=True, error_model="numpy")
def fly(par, n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtab, mach_axis, alpha_axis, aero_coef,
        opts, t_out, traj, evrec, summary, terrain):
    """Fly one staged airdrop from release to landing.

    Each pass of the loop fires the events due now, takes one accepted step, shortens it to the
    earliest state event inside it, writes what it contributes to the outputs, and moves on to its
    end, where the flight may land.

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
        Output (n_events, N_EVREC) state just after each event.
    summary : numpy.ndarray
        Output (N_SUMMARY) landing, extremes, solver counters and status.
    terrain : numpy.ndarray
        Terrain table (``layout.TT_*``, ``terrain.ground_height``); empty: flat ground at G_GROUND_ALT.

    Returns
    -------
    int
        Number of trajectory rows written.
    """
    max_steps = int(opts[L.O_MAX_STEPS])
    t_max = opts[L.O_MAX_TIME]
    etol = opts[L.O_EVENT_TOL]
    event_rows = opts[L.O_EVENT_ROWS] != 0.0
    peaks = opts[L.O_PEAKS] != 0.0
    method_option = int(opts[L.O_METHOD])
    model = _flight_model(par, n_chutes, atm, wmodel, wtab, gtab, mach_axis, alpha_axis, aero_coef)
    n_ev = ev_int.shape[0]
    es = _unfired_events(n_ev, evrec)
    ground = par[L.G_GROUND_ALT]

    ny = n_state(model.chutes)  # 13 body states and a block per elastic canopy (core/riser.py)
    y = np.zeros(ny)
    y[:L.N_STATE] = initial_state(par)
    t = 0.0
    aux = np.zeros(L.N_AUX)  # diagnostics at (t, y)
    aux_new = np.zeros(L.N_AUX)  # diagnostics at the end of the trial step
    K = np.zeros((N_K, ny))  # the step's stages (steppers): K[0] = f(t, y)
    ynew = np.zeros(ny)
    yt = np.zeros(ny)  # a stage's state
    sc = scratch(ny)  # the searches on the dense output
    lin = Linear(np.zeros((ny, ny)), np.zeros((ny, ny)), np.zeros(ny, dtype=np.int64), error_weights(ny))
    cs_before = model.cs.copy()
    stage_summary = np.zeros(L.N_SUMMARY)
    flight_rhs(t, y, K[0], aux, model)
    for e in range(n_ev):
        if ev_int[e, L.EI_ARMED_BY] < 0:
            arm(e, t, y, aux, par, ev_int, es, n_chutes)
    _start_summary(summary, aux)
    stage = 0.0
    n_rec = 0
    i_out = 0
    n_rhs = 1
    steps = 0
    rejected = 0
    stiff_steps = 0
    status = -1
    h = opts[L.O_H_INIT]
    sw = switch_state(method_option)
    g_land_prev = clearance(terrain, y, ground)

    while True:
        # events due now (the check first: the handler's many array arguments cost a call, most steps fire none)
        if due_event(t, es, etol) >= 0:
            fired = _fire_due_events(t, y, K[0], aux, model, ev_int, deploy, release, es, etol, evrec, cs_before)
            n_rhs += fired.n_rhs
            stage = fired.stage
            n_rec, sound = _after_events(t, y, aux, model.rt, stage, summary, traj, n_rec, event_rows)
            if not sound:
                status = L.STATUS_BAD_MASS
        if status < 0:
            status = _limit_status(steps, max_steps, t, t_max)
        if status >= 0:
            break
        # step
        adv = _advance(t, h, y, K, ynew, yt, aux, aux_new, model, es, sw, opts, lin)
        n_rhs += adv.n_rhs
        rejected += adv.rejected
        h = adv.h
        if adv.outcome == STEP_JUMPED:
            t = adv.t_break
            continue
        if adv.outcome >= 0:
            status = adv.outcome
            break
        # state events inside the step: it ends at the earliest
        loc = _locate(Step(t, adv.hh, adv.method, y, K, ynew), aux_new, g_land_prev, ground, ev_int, es, etol, sc,
                      model, opts, yt, lin, sw, terrain)
        n_rhs += loc.n_rhs
        shortened = loc.root != ROOT_NONE or loc.chute >= 0
        hit_break = adv.hit_break and not shortened
        t_next = t + loc.hh if not hit_break else adv.t_break
        # outputs
        out = _outputs(Step(t, loc.hh, adv.method, y, K, ynew), loc.root == ROOT_LANDING or t_next >= t_max, aux,
                       aux_new, stage, t_out, i_out, traj, n_rec, peaks, summary, evrec, sc, model, stage_summary)
        i_out, n_rec = out.i_out, out.n_rec
        n_rhs += out.n_rhs
        # on to the step's end
        t_prev = t
        t = t_next
        _accept(y, K, ynew)
        aux[:] = aux_new
        steps += 1
        status = _health(y, opts)
        if status >= 0:
            break
        h = _next_h(loc.hh, adv.err, adv.stiffness, adv.method, method_option, sw)
        if adv.method != METHOD_DP5:
            stiff_steps += 1
        n_rhs += _past_step_end(t, y, K, aux, model, evrec, loc.chute, hit_break, loc.root >= 0, method_option, sw)
        g_land_prev = clearance(terrain, y, ground)
        # landing
        if loc.root == ROOT_LANDING:
            status = L.STATUS_LANDED
            _finish_landing(summary, t, y)
            if event_rows and n_rec < traj.shape[0]:
                _record(traj[n_rec], t, y, aux, model.rt[L.RT_MASS], stage)
                n_rec += 1
            continue  # events due at the landing still fire
        if loc.root >= 0:
            es[loc.root, L.ES_TSCHED] = t  # fires at the top of the loop
        _update_event_functions(y, aux, ev_int, es, par, n_chutes)
        if t_prev == t:
            status = L.STATUS_STEP_UNDERFLOW
            break

    _end_summary(summary, status, t, y, peaks)
    summary[L.S_STEPS] = steps
    summary[L.S_REJECTED] = rejected
    summary[L.S_RHS] = n_rhs
    summary[L.S_STIFF_STEPS] = stiff_steps
    return n_rec


@njit(cache=True, error_model="numpy", nogil=True)
def fly_batch(pars, n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtabs, mach_axis, alpha_axis, aero_coef,
              opts, t_out, n_traj_rows, evrecs, summaries, trajs, terrain):
    """Fly every row of ``pars`` (n_samples, n_params) in one compiled call.

    ``gtabs`` is (n_samples, n_rows, 4) gust tables (n_rows may be 0). ``trajs`` is
    (n_samples, rows, N_TRAJ) or (n_samples, 0, N_TRAJ) when no trajectory is wanted; the number
    of rows written per sample goes to ``n_traj_rows``; ``terrain`` is the terrain table every
    sample lands on (empty: flat).
    """
    for s in range(pars.shape[0]):
        n_traj_rows[s] = fly(pars[s], n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtabs[s], mach_axis,
                             alpha_axis, aero_coef, opts, t_out, trajs[s], evrecs[s], summaries[s], terrain)
