"""Elastic riser: the canopy as its own point mass, tied to the payload by lines that are slack until line
stretch and then act as a spring-damper (docs/model.md, "Elastic riser").

The canopy (with its lines and pack) is a point mass m_c at x_c (NED) with velocity v_c; a point mass is
enough for the axial loads of deployment and opening because the lines' tension acts along the line
through the canopy's centre, and the canopy's own rotation about that point adds no axial load (its
attitude follows its relative wind). The canopy's air mass is its axial apparent mass alpha11 (the
canopy law of ``aerodynamics.apparent_mass``, growing with the opening) applied to its air-relative
velocity v_r = v_c - W:

    d/dt [m_c v_c + alpha11 v_r] = D + m_c g + F_line,
    (m_c + alpha11) dv_c/dt = D + m_c g + F_line - (d alpha11/dt) v_r + alpha11 dW/dt,

with D = -1/2 rho |v_r| (C_D S)(t) v_r (the pack's drag area before line stretch). The lines run from the
attachment point x_a = x_C + R (-l_a, 0, 0) on the payload to the canopy: d = x_c - x_a, elongation
e = |d| - L0, rate de/dt = d.(v_c - v_a)/|d|. Slack (e <= 0): no force. Taut: tension
T = max(k e + c min(e / e_r, 1) de/dt, 0), c = 2 zeta sqrt(k m_red), e_r = 1e-3 L0 with m_red = m_c m_p / (m_c + m_p) (the lines cannot
push), F_line = -T d/|d| on the canopy and +T d/|d| on the payload at x_a.

Energy (still air): with E = T_payload + 1/2 (m_c + alpha11) |v_c|^2 + 1/2 k max(e, 0)^2, the equations
give dE/dt = P_drag,c + P_grav,c + P_payload - Pdiss with Pdiss = (T - k e) de/dt (taut) +
1/2 (d alpha11/dt) |v_r|^2 (the inelastic entrainment of air); the state block integrates the canopy's
work (``RS_WORK``) and the dissipated energy (``RS_DISS``) so the balance can be checked to the
integration tolerance (tests/test_elastic_riser.py).
"""

import math

from numba import njit

from . import layout as L
from .aerodynamics import apparent_mass_terms, drag_area, viscosity
from .atmosphere import air_gradient
from .gravity import gravity
from .jit import no_alloc
from .rotation import state_dcm
from .wind import mean_wind_gradient, vertical_wind

DAMPER_RAMP = 1e-3  # elongation over which the line damper engages, in line lengths


@no_alloc
def n_state(chutes):
    """Length of the state vector: the 13 body states and one ``RS_*`` block per elastic canopy."""
    n = L.N_STATE
    for c in range(chutes.shape[0]):
        if chutes[c, L.C_RISER] == L.RISER_ELASTIC:
            n += L.N_RISER_STATE
    return n


@no_alloc
def damping(pc, payload_mass):
    """Line damping coefficient c = 2 zeta sqrt(k m_red), N s/m."""
    mc = pc[L.C_CANOPY_MASS]
    m_red = mc * payload_mass / (mc + payload_mass)
    return 2.0 * pc[L.C_RISER_ZETA] * math.sqrt(pc[L.C_RISER_K] * m_red)


@no_alloc
def attachment(y, rm, la):
    """Position and velocity (NED) of the attachment point (-la, 0, 0) on the payload: two tuples.
    ``rm`` is the body -> NED rotation, an array or a tuple of rows (``rotation.dcm_rows``)."""
    u, v, w = y[L.Y_U], y[L.Y_V], y[L.Y_W]
    vb1 = v - la * y[L.Y_R]
    vb2 = w + la * y[L.Y_Q]
    r0, r1, r2 = rm[0], rm[1], rm[2]
    xa = (y[L.Y_NORTH] - la * r0[0], y[L.Y_EAST] - la * r1[0], y[L.Y_DOWN] - la * r2[0])
    va = (r0[0] * u + r0[1] * vb1 + r0[2] * vb2, r1[0] * u + r1[1] * vb1 + r1[2] * vb2,
          r2[0] * u + r2[1] * vb1 + r2[2] * vb2)
    return xa, va


@no_alloc
def line_state(y, rm, pc, payload_mass):
    """Line geometry and tension of one elastic canopy.

    Returns (unit vector from the attachment to the canopy (tuple, NED), elongation e m, de/dt m/s,
    tension T N)."""
    b = int(pc[L.C_RISER_STATE])
    xa, va = attachment(y, rm, pc[L.C_RISER_ATTACH])
    d0 = y[b + L.RS_N] - xa[0]
    d1 = y[b + L.RS_N + 1] - xa[1]
    d2 = y[b + L.RS_N + 2] - xa[2]
    dist = math.sqrt(d0 ** 2 + d1 ** 2 + d2 ** 2)
    if dist > 0.0:
        d0 /= dist
        d1 /= dist
        d2 /= dist
    e = dist - pc[L.C_RISER_LENGTH]
    edot = (d0 * (y[b + L.RS_VN] - va[0]) + d1 * (y[b + L.RS_VN + 1] - va[1])
            + d2 * (y[b + L.RS_VN + 2] - va[2]))
    tension = 0.0
    if e > 0.0:
        # the damper engages over the first DAMPER_RAMP L0 of stretch, so the force is continuous where the
        # lines go taut (a Kelvin-Voigt line would jump by c de/dt there, which no step control can follow)
        ramp = min(e / (DAMPER_RAMP * pc[L.C_RISER_LENGTH]), 1.0)
        tension = max(pc[L.C_RISER_K] * e + ramp * damping(pc, payload_mass) * edot, 0.0)
    return (d0, d1, d2), e, edot, tension


@no_alloc
def elastic_loads(t, y, dy, par, chutes, cs, rt, atm, wmodel, wtab, gst, rm):
    """Line forces on the payload and the canopies' derivatives (``RS_*`` slots of ``dy``).

    Parameters
    ----------
    gst : tuple of float
        Gust and gust rate (``wind.gust_and_rate``), uniform in space.
    rm : tuple of tuple of float
        Body -> NED rotation of the payload, by rows (``rotation.dcm_rows``).

    Returns
    -------
    f_body : tuple of float
        (3) sum of the line forces on the payload, body axes, N (applied at each attachment point).
    m_body : tuple of float
        (3) their moment about the payload's centre of mass, body axes, N m (the x moment is 0).
    """
    fx = fy = fz = my = mz = 0.0
    m_p = rt[L.RT_MASS]
    dscale = par[L.G_DENSITY_SCALE]
    for c in range(chutes.shape[0]):
        pc = chutes[c]
        if pc[L.C_RISER] != L.RISER_ELASTIC:
            continue
        b = int(pc[L.C_RISER_STATE])
        for k in range(L.N_RISER_STATE):
            dy[b + k] = 0.0
        if cs[c, L.CS_DEPLOYED] == 0.0:
            continue  # packed or released: the block is frozen
        d, e, edot, tension = line_state(y, rm, pc, m_p)
        # force on the payload at the attachment point, toward the canopy (body axes: R^T d)
        fb0 = tension * (rm[0][0] * d[0] + rm[1][0] * d[1] + rm[2][0] * d[2])
        fb1 = tension * (rm[0][1] * d[0] + rm[1][1] * d[1] + rm[2][1] * d[2])
        fb2 = tension * (rm[0][2] * d[0] + rm[1][2] * d[1] + rm[2][2] * d[2])
        fx += fb0
        fy += fb1
        fz += fb2
        la = pc[L.C_RISER_ATTACH]
        my += la * fb2
        mz -= la * fb1
        _canopy_derivatives(t, y, dy, par, pc, cs[c], atm, wmodel, wtab, gst, dscale, d, e, edot, tension)
    return (fx, fy, fz), (0.0, my, mz)


@no_alloc
def _canopy_derivatives(t, y, dy, par, pc, csc, atm, wmodel, wtab, gst, dscale, d, e, edot, tension):
    """One elastic canopy's equations in its own air: d(position)/dt, d(velocity)/dt, and the work and
    dissipation integrands (``RS_*`` slots of ``dy``), with the line pulling at ``tension`` along ``-d``."""
    b = int(pc[L.C_RISER_STATE])
    alt_c = -y[b + L.RS_D]
    rho, _, t_air, a_snd, drho_dz = air_gradient(atm, alt_c, dscale)
    hdot = -y[b + L.RS_VD]
    mn, me, gn, ge = mean_wind_gradient(wmodel, par, wtab, alt_c)
    up, gup = vertical_wind(par, alt_c)
    wind = (mn + gst[0], me + gst[1], gst[2] - up)
    dwind = (gn * hdot + gst[3], ge * hdot + gst[4], gst[5] - gup * hdot)
    vr = (y[b + L.RS_VN] - wind[0], y[b + L.RS_VN + 1] - wind[1], y[b + L.RS_VN + 2] - wind[2])
    speed = math.sqrt(vr[0] ** 2 + vr[1] ** 2 + vr[2] ** 2)
    if math.isnan(csc[L.CS_LS]):
        cds = pc[L.C_PACK_CDS]
    else:
        d0 = 2.0 * math.sqrt(pc[L.C_AREA] / math.pi)
        cds = drag_area(pc, csc, t, 0.5 * rho * speed * speed, speed / a_snd, rho * speed * d0 / viscosity(t_air), alt_c)
    am, dam = apparent_mass_terms(pc, csc, t, rho, drho_dz * hdot)
    ma = am[L.ALPHA11]
    dma = dam[L.ALPHA11]
    g = gravity(par, alt_c)
    mc = pc[L.C_CANOPY_MASS]
    kd = -0.5 * rho * speed * cds
    p_work = 0.0
    for i in range(3):
        drag_i = kd * vr[i]
        grav_i = mc * g if i == 2 else 0.0
        f_i = drag_i + grav_i - tension * d[i] - dma * vr[i] + ma * dwind[i]
        dy[b + L.RS_N + i] = y[b + L.RS_VN + i]
        dy[b + L.RS_VN + i] = f_i / (mc + ma)
        p_work += (drag_i + grav_i) * y[b + L.RS_VN + i]
    dy[b + L.RS_WORK] = p_work
    p_diss = 0.5 * dma * speed * speed
    if e > 0.0:
        p_diss += (tension - pc[L.C_RISER_K] * e) * edot
    dy[b + L.RS_DISS] = p_diss


@njit(cache=True, error_model="numpy")
def line_tension(y, chutes, cs, rt, c):
    """Line tension of elastic canopy ``c`` at state ``y``, N (0 when not deployed)."""
    if chutes[c, L.C_RISER] != L.RISER_ELASTIC or cs[c, L.CS_DEPLOYED] == 0.0:
        return 0.0
    _, _, _, tension = line_state(y, state_dcm(y), chutes[c], rt[L.RT_MASS])
    return tension

