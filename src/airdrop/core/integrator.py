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
from .aerodynamics import CS_TSEP, N_CS
from .atmosphere import ATM_US76, us76_fill
from .dynamics import (
    A_AIRSPEED,
    A_ALPHA,
    A_FORCE,
    A_MACH,
    A_PITOT,
    A_QBAR,
    N_AUX,
    dcm,
    euler_to_quat,
    quat_to_euler,
    rhs,
)
from .sequence import (
    EI_ARMED_BY,
    EI_DIRECTION,
    EI_KIND,
    ES_ARMED,
    ES_FIRED,
    ES_GPREV,
    ES_TSCHED,
    N_ES,
    apply_actions,
    arm,
    crossed,
    due_event,
    event_block,
    event_function,
    next_break,
    on_fired,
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

NY = 13


@njit(cache=True, error_model="numpy")
def _f(t, y, dy, aux, M):
    rhs(t, y, dy, aux, M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8], M[9], M[10])


@njit(cache=True, error_model="numpy")
def _dp_step(t, y, h, k1, ynew, k7, aux, err_w, rtol, atol, M, ks):
    """One Dormand-Prince step; returns the RMS error norm. ``k7`` = f(t+h, ynew) (FSAL)."""
    k2, k3, k4, k5, k6, yt = ks[0], ks[1], ks[2], ks[3], ks[4], ks[5]
    for i in range(NY):
        yt[i] = y[i] + h * A21 * k1[i]
    _f(t + C2 * h, yt, k2, aux, M)
    for i in range(NY):
        yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
    _f(t + C3 * h, yt, k3, aux, M)
    for i in range(NY):
        yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
    _f(t + C4 * h, yt, k4, aux, M)
    for i in range(NY):
        yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
    _f(t + C5 * h, yt, k5, aux, M)
    for i in range(NY):
        yt[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i])
    _f(t + h, yt, k6, aux, M)
    for i in range(NY):
        ynew[i] = y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i])
    _f(t + h, ynew, k7, aux, M)
    s = 0.0
    num = 0.0
    den = 0.0
    for i in range(NY):
        e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i])
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e / sc) ** 2
        num += ((k7[i] - k6[i]) / sc) ** 2  # scaled like the error, so no component dominates by its units
        den += ((ynew[i] - yt[i]) / sc) ** 2
    ks[5, 0] = h * math.sqrt(num / den) if den > 0.0 else 0.0  # stiffness indicator h |lambda|
    return math.sqrt(s / NY)


GAMMA_ROS2 = 1.0 + 1.0 / math.sqrt(2.0)


@njit(cache=True, error_model="numpy")
def _ros2_step(t, y, h, k1, ynew, k7, aux, rtol, atol, M, jac, ks):
    """One ROS2 step (W = I - gamma h J, J by forward differences); returns the RMS error norm."""
    ytmp = ks[0]
    ftmp = ks[1]
    for j in range(NY):
        d = 1e-7 * max(abs(y[j]), 1e-2)
        for i in range(NY):
            ytmp[i] = y[i]
        ytmp[j] += d
        _f(t, ytmp, ftmp, aux, M)
        for i in range(NY):
            jac[i, j] = (ftmp[i] - k1[i]) / d
    w = -GAMMA_ROS2 * h * jac
    for i in range(NY):
        w[i, i] += 1.0
    s1 = np.linalg.solve(w, k1)
    for i in range(NY):
        ytmp[i] = y[i] + h * s1[i]
    _f(t + h, ytmp, ftmp, aux, M)
    for i in range(NY):
        ftmp[i] -= 2.0 * s1[i]
    s2 = np.linalg.solve(w, ftmp)
    for i in range(NY):
        ynew[i] = y[i] + h * (1.5 * s1[i] + 0.5 * s2[i])
    _f(t + h, ynew, k7, aux, M)
    s = 0.0
    for i in range(NY):
        e = 0.5 * h * (s1[i] + s2[i])
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e / sc) ** 2
    return math.sqrt(s / NY)


@njit(cache=True, error_model="numpy")
def _step(stiff, t, y, h, k1, ynew, k7, aux, scratch, rtol, atol, M, ks, jac):
    if stiff:
        return _ros2_step(t, y, h, k1, ynew, k7, aux, rtol, atol, M, jac, ks)
    return _dp_step(t, y, h, k1, ynew, k7, aux, scratch, rtol, atol, M, ks)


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
def initial_state(p):
    """State vector at release from the release block of ``p``."""
    y = np.zeros(NY)
    y[2] = -p[L.G_REL_ALT]
    v = p[L.G_REL_SPEED]
    gam = math.radians(p[L.G_REL_FPA])
    psi = math.radians(p[L.G_REL_HEADING])
    vn = v * math.cos(gam) * math.cos(psi)
    ve = v * math.cos(gam) * math.sin(psi)
    vd = -v * math.sin(gam)
    if math.isnan(p[L.G_REL_PITCH]):
        q = euler_to_quat(psi, gam, 0.0)
    else:
        q = euler_to_quat(math.radians(p[L.G_REL_YAW]), math.radians(p[L.G_REL_PITCH]),
                          math.radians(p[L.G_REL_ROLL]))
    rm = dcm(q)
    for i in range(3):
        y[3 + i] = rm[0, i] * vn + rm[1, i] * ve + rm[2, i] * vd
    y[6] = math.radians(p[L.G_REL_P])
    y[7] = math.radians(p[L.G_REL_Q])
    y[8] = math.radians(p[L.G_REL_R])
    y[9:13] = q
    return y


@njit(cache=True, error_model="numpy")
def _record(row, t, y, aux, mass, stage):
    q = y[9:13] / math.sqrt(y[9] ** 2 + y[10] ** 2 + y[11] ** 2 + y[12] ** 2)
    rm = dcm(q)
    yaw, pitch, roll = quat_to_euler(q)
    row[0] = t
    row[1] = y[0]
    row[2] = y[1]
    row[3] = -y[2]
    row[4] = rm[0, 0] * y[3] + rm[0, 1] * y[4] + rm[0, 2] * y[5]
    row[5] = rm[1, 0] * y[3] + rm[1, 1] * y[4] + rm[1, 2] * y[5]
    row[6] = -(rm[2, 0] * y[3] + rm[2, 1] * y[4] + rm[2, 2] * y[5])
    row[7] = aux[A_AIRSPEED]
    row[8] = aux[A_MACH]
    row[9] = aux[A_QBAR]
    row[10] = aux[A_ALPHA]
    row[11] = math.degrees(pitch)
    row[12] = math.degrees(yaw)
    row[13] = math.degrees(roll)
    row[14] = mass
    row[15] = aux[A_FORCE]
    row[16] = stage


@njit(cache=True, error_model="numpy")
def _event_record(rec, t, y, aux, mass):
    rec[L.R_FIRED] = 1.0
    rec[L.R_TIME] = t
    rec[L.R_NORTH] = y[0]
    rec[L.R_EAST] = y[1]
    rec[L.R_ALT] = -y[2]
    rec[L.R_QBAR] = aux[A_QBAR]
    rec[L.R_QBAR_PITOT] = aux[A_PITOT]
    rec[L.R_ALPHA] = aux[A_ALPHA]
    rec[L.R_AIRSPEED] = aux[A_AIRSPEED]
    rec[L.R_MASS] = mass
    rec[L.R_FORCE] = aux[A_FORCE]


@njit(cache=True, error_model="numpy")
def fly(p, n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtab, am_axis, aa_axis, acoef,
        opts, t_out, traj, evrec, summary):
    """Fly one staged airdrop from release to landing.

    Parameters
    ----------
    p : numpy.ndarray
        Flat parameter vector (``layout``).
    n_chutes : int
        Number of parachutes.
    ev_int, deploy, release : numpy.ndarray
        Event structure (see ``sequence``).
    atm, wmodel, wtab, gtab, am_axis, aa_axis, acoef :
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
    n_ev = ev_int.shape[0]
    chutes = p[L.N_GLOBAL:L.N_GLOBAL + n_chutes * L.N_CHUTE].copy().reshape((n_chutes, L.N_CHUTE))
    cs = np.zeros((n_chutes, N_CS))
    for c in range(n_chutes):
        cs[c, CS_TSEP] = np.nan
    rt = np.array([p[L.G_MASS], p[L.G_IXX], p[L.G_IYY], p[L.G_IZZ]])
    atm = atm.copy()
    if atm[0] == ATM_US76:
        us76_fill(atm, p[L.G_TEMP_OFFSET])
    M = (p, chutes, cs, rt, atm, wmodel, wtab, gtab, am_axis, aa_axis, acoef)
    es = np.zeros((n_ev, N_ES))
    es[:, 2] = np.nan
    evrec[:, :] = np.nan
    evrec[:, L.R_FIRED] = 0.0
    summary[:] = np.nan
    ground = p[L.G_GROUND_ALT]

    y = initial_state(p)
    t = 0.0
    aux = np.zeros(N_AUX)
    k1 = np.zeros(NY)
    k7 = np.zeros(NY)
    ynew = np.zeros(NY)
    yi = np.zeros(NY)
    scratch = np.zeros(NY)
    ks = np.zeros((6, NY))
    row_aux = np.zeros(N_AUX)
    _f(t, y, k1, aux, M)
    for e in range(n_ev):
        if ev_int[e, EI_ARMED_BY] < 0:
            arm(e, t, y, aux, p, ev_int, es, n_chutes)
    stage = 0.0
    n_rec = 0
    i_out = 0
    n_rhs = 1
    steps = 0
    rejected = 0
    max_q = aux[A_QBAR]
    t_max_q = 0.0
    peak_f = aux[A_FORCE]
    t_peak_f = 0.0
    status = -1
    h = opts[L.O_H_INIT]
    method = int(opts[L.O_METHOD])
    stiff = method == 2
    n_stiff = 0
    n_calm = 0
    stiff_steps = 0
    cooldown = 0
    backoff = 50
    h_explicit = 0.0
    seg_stiff_n = 0
    seg_stiff_h = 0.0
    stiffness = 0.0
    jac = np.zeros((NY, NY))
    g_land_prev = -y[2] - ground

    while True:
        # fire every event due now (timers, delays, baro switches already closed)
        fired_any = False
        while True:
            e = due_event(t, es, etol)
            if e < 0:
                break
            apply_actions(e, t, p, chutes, cs, rt, deploy, release, n_chutes)
            _f(t, y, k1, aux, M)
            n_rhs += 1
            _event_record(evrec[e], t, y, aux, rt[0])
            on_fired(e, t, y, aux, p, ev_int, es, n_chutes)
            stage = e + 1.0
            fired_any = True
        if fired_any and event_rows and n_rec < traj.shape[0]:
            _record(traj[n_rec], t, y, aux, rt[0], stage)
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
        hit_break = False
        hh = min(h, h_max)
        if t + hh >= tb - 1e-12:
            hh = tb - t
            hit_break = True
        if t + hh > t_max:
            hh = t_max - t
        if hh < 1e-12 * (1.0 + t):
            if hit_break:
                t = tb
                continue
            status = L.STATUS_STEP_UNDERFLOW
            break
        err = _step(stiff, t, y, hh, k1, ynew, k7, aux, scratch, rtol, atol, M, ks, jac)
        n_rhs += 16 if stiff else 7
        stiffness = 0.0 if stiff else ks[5, 0]
        if not (err <= 1.0):
            rejected += 1
            if math.isnan(err):
                h = 0.25 * hh
            else:
                h = hh * max(0.2, 0.9 * err ** (-0.5 if stiff else -0.2))
            if h < 1e-12 * (1.0 + t):
                status = L.STATUS_STEP_UNDERFLOW if not math.isnan(err) else L.STATUS_NAN
                break
            continue
        # accepted: look for state events (earliest root wins)
        t_root = np.inf
        root_ev = -2  # -1 = landing
        g_land = -ynew[2] - ground
        if g_land <= 0.0 and g_land_prev > 0.0:
            lo = 0.0
            hi = 1.0
            while (hi - lo) * hh > etol:
                mid = 0.5 * (lo + hi)
                _hermite(y, k1, ynew, k7, hh, mid, yi)
                if -yi[2] - ground > 0.0:
                    lo = mid
                else:
                    hi = mid
            t_root = t + hi * hh
            root_ev = -1
        for e in range(n_ev):
            kind = ev_int[e, EI_KIND]
            if es[e, ES_FIRED] != 0.0 or es[e, ES_ARMED] == 0.0 or not (kind == L.K_ALTITUDE or kind == L.K_QBAR):
                continue
            b = event_block(p, n_chutes, e)
            val = p[b + L.E_VALUE]
            g1 = event_function(kind, val, ynew, aux)
            g0 = es[e, ES_GPREV]
            if crossed(ev_int[e, EI_DIRECTION], kind, g0, g1):
                lo = 0.0
                hi = 1.0
                while (hi - lo) * hh > etol:
                    mid = 0.5 * (lo + hi)
                    _hermite(y, k1, ynew, k7, hh, mid, yi)
                    _f(t + mid * hh, yi, scratch, row_aux, M)
                    n_rhs += 1
                    if crossed(ev_int[e, EI_DIRECTION], kind, g0, event_function(kind, val, yi, row_aux)):
                        hi = mid
                    else:
                        lo = mid
                tr = t + hi * hh
                if tr < t_root:
                    t_root = tr
                    root_ev = e
        if root_ev != -2:
            # step exactly to the root
            hr = t_root - t
            if hr > 1e-12:
                _step(stiff, t, y, hr, k1, ynew, k7, aux, scratch, rtol, atol, M, ks, jac)
                n_rhs += 16 if stiff else 7
            else:
                ynew[:] = y
                k7[:] = k1
                _f(t, ynew, k7, aux, M)
            hh = hr
            hit_break = False
        # record output times inside (t, t + hh]
        while i_out < t_out.size and t_out[i_out] <= t + hh and n_rec < traj.shape[0]:
            th = (t_out[i_out] - t) / hh if hh > 0 else 1.0
            _hermite(y, k1, ynew, k7, hh, th, yi)
            _f(t_out[i_out], yi, scratch, row_aux, M)
            n_rhs += 1
            _record(traj[n_rec], t_out[i_out], yi, row_aux, rt[0], stage)
            n_rec += 1
            i_out += 1
        t_prev = t
        t = t + hh if not hit_break else tb
        qn = math.sqrt(ynew[9] ** 2 + ynew[10] ** 2 + ynew[11] ** 2 + ynew[12] ** 2)
        for i in range(NY):
            y[i] = ynew[i]
            k1[i] = k7[i]
        for i in range(9, 13):
            y[i] /= qn
        steps += 1
        if aux[A_QBAR] > max_q:
            max_q = aux[A_QBAR]
            t_max_q = t
        if aux[A_FORCE] > peak_f:
            peak_f = aux[A_FORCE]
            t_peak_f = t
        # health checks
        bad = False
        for i in range(NY):
            if not math.isfinite(y[i]):
                bad = True
        if bad:
            status = L.STATUS_NAN
            break
        rate = math.sqrt(y[6] ** 2 + y[7] ** 2 + y[8] ** 2)
        spd = math.sqrt(y[3] ** 2 + y[4] ** 2 + y[5] ** 2)
        if rate > opts[L.O_MAX_RATE] or spd > opts[L.O_MAX_SPEED]:
            status = L.STATUS_RUNAWAY
            break
        if err < 1e-10:
            h = 5.0 * hh
        else:
            h = hh * min(5.0, max(0.2, 0.9 * err ** (-0.5 if stiff else -0.2)))
        if stiff:
            stiff_steps += 1
            seg_stiff_n += 1
            seg_stiff_h += hh
            # keep the Rosenbrock method only while it pays: 16 evaluations a step against 7
            if method == 0 and seg_stiff_n >= 20:
                if h < 2.3 * h_explicit:
                    stiff = False
                    backoff *= 2
                    cooldown = backoff  # explicit steps before the stiffness test may switch again
                    h = h_explicit
                seg_stiff_n = 0
                seg_stiff_h = 0.0
        elif method == 0 and cooldown > 0:
            cooldown -= 1
        elif method == 0:
            # Hairer's DOPRI5 counters: 15 stiff-looking steps, not interrupted by 6 calm ones
            if stiffness > 3.25:
                n_calm = 0
                n_stiff += 1
                if n_stiff >= 15:
                    stiff = True
                    n_stiff = 0
                    h_explicit = hh
                    seg_stiff_n = 0
                    seg_stiff_h = 0.0
            else:
                n_calm += 1
                if n_calm >= 6:
                    n_stiff = 0
        if hit_break:
            # a known discontinuity (end of inflation, a timer): the derivative on the far side
            _f(t, y, k1, aux, M)
            n_rhs += 1
        if (hit_break or root_ev >= 0) and method == 0:
            stiff = False  # transients follow a discontinuity: the explicit method again
            cooldown = 0
            n_stiff = 0
        g_land_prev = -y[2] - ground
        if root_ev == -1:
            status = L.STATUS_LANDED
            summary[L.S_LAND_TIME] = t
            summary[L.S_LAND_NORTH] = y[0]
            summary[L.S_LAND_EAST] = y[1]
            vv = np.empty(3)
            rm = dcm(y[9:13])
            for i in range(3):
                vv[i] = rm[i, 0] * y[3] + rm[i, 1] * y[4] + rm[i, 2] * y[5]
            summary[L.S_LAND_SPEED] = math.sqrt(vv[0] ** 2 + vv[1] ** 2 + vv[2] ** 2)
            summary[L.S_LAND_VUP] = -vv[2]
            if event_rows and n_rec < traj.shape[0]:
                _record(traj[n_rec], t, y, aux, rt[0], stage)
                n_rec += 1
            continue
        if root_ev >= 0:
            es[root_ev, ES_TSCHED] = t  # fire at the top of the loop
        # update the previous event-function values
        for e in range(n_ev):
            kind = ev_int[e, EI_KIND]
            if es[e, ES_ARMED] != 0.0 and (kind == L.K_ALTITUDE or kind == L.K_QBAR):
                b = event_block(p, n_chutes, e)
                es[e, ES_GPREV] = event_function(kind, p[b + L.E_VALUE], y, aux)
        if t_prev == t:
            status = L.STATUS_STEP_UNDERFLOW
            break

    summary[L.S_STATUS] = status
    summary[L.S_MAX_QBAR] = max_q
    summary[L.S_T_MAX_QBAR] = t_max_q
    summary[L.S_PEAK_FORCE] = peak_f
    summary[L.S_T_PEAK_FORCE] = t_peak_f
    summary[L.S_STEPS] = steps
    summary[L.S_REJECTED] = rejected
    summary[L.S_RHS] = n_rhs
    summary[L.S_LAST_TIME] = t
    summary[L.S_LAST_ALT] = -y[2]
    summary[L.S_STATE:L.S_STATE + NY] = y
    summary[L.S_STIFF_STEPS] = stiff_steps
    return n_rec


@njit(cache=True, error_model="numpy", nogil=True)
def fly_batch(P, n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtabs, am_axis, aa_axis, acoef,
              opts, t_out, n_traj_rows, evrecs, summaries, trajs):
    """Fly every row of ``P`` (n_samples, n_params) in one compiled call.

    ``gtabs`` is (n_samples, n_rows, 4) gust tables (n_rows may be 0). ``trajs`` is
    (n_samples, rows, N_TRAJ) or (n_samples, 0, N_TRAJ) when no trajectory is wanted; the number
    of rows written per sample goes to ``n_traj_rows``.
    """
    for s in range(P.shape[0]):
        n_traj_rows[s] = fly(P[s], n_chutes, ev_int, deploy, release, atm, wmodel, wtab, gtabs[s], am_axis,
                             aa_axis, acoef, opts, t_out, trajs[s], evrecs[s], summaries[s])
