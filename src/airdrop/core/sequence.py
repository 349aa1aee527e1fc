"""The airdrop sequence as data: event triggers and their actions, evaluated inside the kernel.

An event has a trigger kind (``layout.K_*``): an absolute time, an altitude passed while
descending, a pitot dynamic pressure crossing, or a delay after another event; an optional
``armed_by`` event before which it cannot fire; and actions: deploy and release parachutes, set
reefing ratios, drop mass (a separation, which starts the unloading factor of the canopies then
open). Integer structure lives in ``ev_int`` (kind, ref, armed_by, direction), per-parachute action
flags in ``deploy`` / ``release``, and numbers (trigger value, delay, jettisoned mass, reef ratios)
in the parameter vector so that they can be dispersed and identified like any other parameter.
"""

import math

import numpy as np
from numba import njit

from . import layout as L
from .aerodynamics import (
    CS_DEPLOYED,
    CS_FROM,
    CS_T0,
    CS_TO,
    CS_TSEP,
    INFL_POWER,
    opening,
)

EI_KIND = 0
EI_REF = 1
EI_ARMED_BY = 2
EI_DIRECTION = 3

# runtime event state columns
ES_FIRED = 0
ES_ARMED = 1
ES_TSCHED = 2  # scheduled firing time for time/after events (NaN: not scheduled)
ES_GPREV = 3  # last value of the event function for state events
N_ES = 4


@njit(cache=True, error_model="numpy")
def event_block(p, n_chutes, e):
    """Start index of event ``e``'s block in the parameter vector."""
    return L.N_GLOBAL + n_chutes * L.N_CHUTE + e * (L.N_EVENT_FIXED + n_chutes)


@njit(cache=True, error_model="numpy")
def event_function(kind, value, y, aux):
    """Event function g whose sign change fires a state event (altitude or pitot pressure)."""
    if kind == L.K_ALTITUDE:
        return -y[2] - value
    return aux[4] - value  # dynamics.A_PITOT


@njit(cache=True, error_model="numpy")
def crossed(direction, kind, g0, g1):
    """True when the event function went from g0 to g1 in the allowed direction."""
    if kind == L.K_ALTITUDE:
        return g0 > 0.0 and g1 <= 0.0
    if direction > 0:
        return g0 < 0.0 and g1 >= 0.0
    if direction < 0:
        return g0 > 0.0 and g1 <= 0.0
    return (g0 < 0.0 and g1 >= 0.0) or (g0 > 0.0 and g1 <= 0.0)


@njit(cache=True, error_model="numpy")
def arm(e, t, y, aux, p, ev_int, es, n_chutes):
    """Arm event ``e`` at time ``t``: schedule a time event or start watching a state event."""
    es[e, ES_ARMED] = 1.0
    kind = ev_int[e, EI_KIND]
    b = event_block(p, n_chutes, e)
    if kind == L.K_TIME:
        es[e, ES_TSCHED] = max(p[b + L.E_VALUE], t)
    elif kind == L.K_ALTITUDE or kind == L.K_QBAR:
        es[e, ES_GPREV] = event_function(kind, p[b + L.E_VALUE], y, aux)
        g = es[e, ES_GPREV]
        direction = ev_int[e, EI_DIRECTION]
        if (kind == L.K_ALTITUDE and g <= 0.0) or (kind == L.K_QBAR and ((direction > 0 and g >= 0.0) or (direction < 0 and g <= 0.0))):
            es[e, ES_TSCHED] = t  # armed past its threshold: the pressure switch is already closed


@njit(cache=True, error_model="numpy")
def apply_actions(e, t, p, chutes, cs, rt, deploy, release, n_chutes):
    """Carry out event ``e``'s actions at time ``t`` (deploy, release, reef, jettison)."""
    b = event_block(p, n_chutes, e)
    for c in range(n_chutes):
        reef = p[b + L.N_EVENT_FIXED + c]
        if deploy[e, c] != 0:
            cs[c, CS_DEPLOYED] = 1.0
            cs[c, CS_T0] = t
            cs[c, CS_FROM] = 0.0
            cs[c, CS_TO] = 1.0 if math.isnan(reef) else reef
            cs[c, CS_TSEP] = np.nan
        elif not math.isnan(reef) and cs[c, CS_DEPLOYED] != 0.0:
            _, geo, _ = opening(chutes[c], cs[c], t)
            cs[c, CS_FROM] = geo
            cs[c, CS_TO] = reef
            cs[c, CS_T0] = t
        if release[e, c] != 0:
            cs[c, CS_DEPLOYED] = 0.0
    jett = p[b + L.E_JETTISON]
    if jett > 0.0:
        ratio = (rt[0] - jett) / rt[0]
        rt[0] -= jett
        rt[1] *= ratio
        rt[2] *= ratio
        rt[3] *= ratio
        for c in range(n_chutes):
            if cs[c, CS_DEPLOYED] != 0.0 and deploy[e, c] == 0:
                cs[c, CS_TSEP] = t


@njit(cache=True, error_model="numpy")
def on_fired(e, t, y, aux, p, ev_int, es, n_chutes):
    """Mark ``e`` fired; arm the events it arms and schedule those that follow it by a delay."""
    es[e, ES_FIRED] = 1.0
    es[e, ES_TSCHED] = np.nan
    for k in range(ev_int.shape[0]):
        if es[k, ES_FIRED] != 0.0:
            continue
        if ev_int[k, EI_ARMED_BY] == e and es[k, ES_ARMED] == 0.0:
            arm(k, t, y, aux, p, ev_int, es, n_chutes)
        if ev_int[k, EI_KIND] == L.K_AFTER and ev_int[k, EI_REF] == e and es[k, ES_ARMED] != 0.0:
            b = event_block(p, n_chutes, k)
            es[k, ES_TSCHED] = t + max(p[b + L.E_DELAY], 0.0)


@njit(cache=True, error_model="numpy")
def next_break(t, es, chutes, cs):
    """Earliest known discontinuity after ``t``: a scheduled event or the end of an inflation."""
    tb = np.inf
    for k in range(es.shape[0]):
        ts = es[k, ES_TSCHED]
        if es[k, ES_FIRED] == 0.0 and not math.isnan(ts) and ts < tb:
            tb = ts
    for c in range(chutes.shape[0]):
        if cs[c, CS_DEPLOYED] != 0.0 and chutes[c, L.C_INFL_MODEL] == INFL_POWER:
            te = cs[c, CS_T0] + chutes[c, L.C_FILL_TIME]
            if te > t and te < tb:
                tb = te
    return tb


@njit(cache=True, error_model="numpy")
def due_event(t, es, tol):
    """Index of a scheduled event due at ``t`` (within ``tol``), or -1."""
    for k in range(es.shape[0]):
        ts = es[k, ES_TSCHED]
        if es[k, ES_FIRED] == 0.0 and not math.isnan(ts) and ts <= t + tol:
            return k
    return -1
