"""Reference flights: the project's own right-hand side integrated by scipy's DOP853 at rtol 1e-10.

Independent of the flight loop (``core.integrator.fly``) in everything but the physics: the
integration, its step control, the location of state events (scipy's own root finder on the
event functions) and the search for the peak loads (the solver's 7th-order dense output, sampled
and refined by bounded Brent) are scipy's. What fires at an event (deploys, reefing, the opening
impulse, the arming of the next events) is the kernel's own event handler
(``integrator._fire_due_events``): it is part of the model, like the rhs. Rigid risers only
(an elastic canopy's line stretch is a state event of the flight loop alone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from kernel_probe import flight_model
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from airdrop.core import layout as L
from airdrop.core.dynamics import flight_rhs as eval_rhs
from airdrop.core.integrator import _fire_due_events, initial_state
from airdrop.core.sequence import arm, due_event, event_function, next_break

RTOL = 1e-10
ATOL = 1e-10
DENSE_SAMPLES = 8  # points per solver step at which the dense output is searched for the peak loads


@dataclass
class Reference:
    """Landing, peak loads and the events of a reference flight."""

    land_time_s: float
    land_north_m: float
    land_east_m: float
    max_qbar_pa: float
    peak_force_n: float
    event_times_s: list
    steps: int
    rhs_evals: int


class _Model:
    """The kernel's model tuple for ``comp`` and the rhs as scipy wants it."""

    def __init__(self, comp, p=None):
        par = comp.p.copy() if p is None else np.ascontiguousarray(p, dtype=float)
        self.model = flight_model(comp, par, canopies_open=False)  # the state at release: nothing deployed
        self.par, self.chutes, self.cs, self.rt = self.model.par, self.model.chutes, self.model.cs, self.model.rt
        assert not np.any(self.chutes[:, L.C_RISER] == L.RISER_ELASTIC), "reference: rigid risers only"
        self.dy = np.zeros(L.N_STATE)
        self.aux = np.zeros(L.N_AUX)
        self.n_rhs = 0

    def f(self, t, y):
        self.n_rhs += 1
        dy = np.zeros(L.N_STATE)
        eval_rhs(t, np.ascontiguousarray(y), dy, self.aux, self.model)
        return dy

    def aux_at(self, t, y):
        eval_rhs(t, np.ascontiguousarray(y), self.dy, self.aux, self.model)
        return self.aux.copy()


def _state_event(m, e, kind, value, direction):
    def g(t, y):
        return event_function(kind, value, np.ascontiguousarray(y), m.aux_at(t, y))

    g.terminal = True
    g.direction = direction
    return g


def _peaks_of(m, sol, t0, t1, best):
    """Update ``best`` (qbar, force) with the maxima of one segment's dense output."""
    ts = sol.t
    frac = np.linspace(0.0, 1.0, DENSE_SAMPLES, endpoint=False)
    grid = np.append((ts[:-1, None] + np.diff(ts)[:, None] * frac).ravel(), ts[-1])
    vals = np.array([m.aux_at(t, sol.sol(t))[[L.A_QBAR, L.A_FORCE]] for t in grid])
    for j, slot in enumerate((L.A_QBAR, L.A_FORCE)):
        k = int(np.argmax(vals[:, j]))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        v = vals[k, j]
        if hi > lo:
            r = minimize_scalar(lambda t: -m.aux_at(t, sol.sol(t))[slot], bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-9})
            v = max(v, -r.fun)
        best[j] = max(best[j], v)


def reference_flight(comp, p=None, max_time_s=None) -> Reference:
    """Fly ``comp`` (or parameter vector ``p``) from release to landing with DOP853 at RTOL."""
    m = _Model(comp, p)
    par, chutes, cs = m.par, m.chutes, m.cs
    ne = comp.ev_int.shape[0]
    es = np.zeros((ne, L.N_ES))
    es[:, L.ES_TSCHED] = np.nan
    evrec = np.full((ne, L.N_EVREC), np.nan)
    evrec[:, L.R_FIRED] = 0.0
    cs_before = cs.copy()
    etol = comp.opts[L.O_EVENT_TOL]
    t_max = comp.opts[L.O_MAX_TIME] if max_time_s is None else max_time_s
    ground = par[L.G_GROUND_ALT]
    t = 0.0
    y = initial_state(par)[:L.N_STATE].copy()
    k1 = np.zeros(L.N_STATE)
    aux = np.zeros(L.N_AUX)
    eval_rhs(t, y, k1, aux, m.model)
    for e in range(ne):
        if comp.ev_int[e, L.EI_ARMED_BY] < 0:
            arm(e, t, y, aux, par, comp.ev_int, es, comp.n_chutes)
    best = np.array([aux[L.A_QBAR], aux[L.A_FORCE]])
    steps = 0

    def landing(t, y):
        return -y[L.Y_DOWN] - ground

    landing.terminal = True
    landing.direction = -1
    while True:
        if due_event(t, es, etol) >= 0:
            _fire_due_events(t, y, k1, aux, m.model, comp.ev_int, comp.deploy, comp.release, es, etol, evrec, cs_before)
            best = np.maximum(best, [aux[L.A_QBAR], aux[L.A_FORCE]])
        tb = min(next_break(t, es, chutes, cs), t_max)
        watched = []
        for e in range(ne):
            kind = comp.ev_int[e, L.EI_KIND]
            if es[e, L.ES_ARMED] != 0.0 and es[e, L.ES_FIRED] == 0.0 and kind in (L.K_ALTITUDE, L.K_QBAR):
                d = -1 if kind == L.K_ALTITUDE else int(np.sign(comp.ev_int[e, L.EI_DIRECTION]))
                watched.append((e, _state_event(m, e, kind, par[L.event_base(e, comp.n_chutes) + L.E_VALUE], d)))
        sol = solve_ivp(m.f, (t, tb), y, method="DOP853", rtol=RTOL, atol=ATOL, dense_output=True,
                        events=[landing] + [g for _, g in watched])
        steps += sol.t.size - 1
        t_end = sol.t[-1]
        _peaks_of(m, sol, t, t_end, best)
        y = np.ascontiguousarray(sol.y[:, -1])
        t = float(t_end)
        eval_rhs(t, y, k1, aux, m.model)
        if sol.status == 1:
            hits = [(ev[0], i) for i, ev in enumerate(sol.t_events) if ev.size]
            _, i = min(hits)
            if i == 0:
                return Reference(t, y[L.Y_NORTH], y[L.Y_EAST], best[0], best[1],
                                 [float(x) for x in evrec[:, L.R_TIME]], steps, m.n_rhs)
            es[watched[i - 1][0], L.ES_TSCHED] = t
        elif not sol.success:
            raise RuntimeError(sol.message)
        if t >= t_max and math.isfinite(t_max):
            raise RuntimeError(f"reference flight did not land by {t_max} s")
