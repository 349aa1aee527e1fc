"""Rigid parachute-payload body with apparent mass: Kirchhoff's equations in body axes.

Frames (NOTES.md): the inertial frame is north-east-down (NED) inside the kernels; outputs are
north/east/up. Body axes x forward along the system axis (payload nose), y right, z down, with
the origin at the system centre of mass C. Canopy i sits on the axis at r_i = (-l_i, 0, 0).

Derivation (Lamb, Hydrodynamics, 1932, arts. 124-126; Kirchhoff's equations). The kinetic energy
is T = 1/2 nu^T M_rb nu + 1/2 nu_r^T A nu_r, with nu = (V, Omega) the body velocity of C,
nu_r = (V - w_b, Omega) its velocity relative to the air, M_rb = diag(m, m, m, Ixx, Iyy, Izz) and
A the apparent-mass matrix of all canopies transferred to C. An axisymmetric canopy with
coefficients (alpha11, alpha33 = alpha22, alpha66 = alpha55, alpha26 = -alpha35) about its own
centre has, with v_i = V_r + Omega x r_i = (u, v - l r, w + l q),
  T_i = 1/2 [a11 u^2 + a33 (v - l r)^2 + a33 (w + l q)^2 + a66 (q^2 + r^2)]
        + a26 [(v - l r) r - (w + l q) q],
so about C: A_uu = a11, A_vv = A_ww = a33, A_vr = a26 - a33 l, A_wq = a33 l - a26,
A_qq = A_rr = a66 + a33 l^2 - 2 a26 l (this is the paper's "m x_g + alpha26" coupling written at C).
With P = dT/dV and L = dT/dOmega, Kirchhoff's equations
  dP/dt + Omega x P = F,   dL/dt + Omega x L + V x P = M
give, splitting the fluid part and allowing A to change (inflation, density) and the air to move:
  (M_rb + A) d(nu)/dt = [F - Omega x P, M - Omega x L - V_r x P_a] - dA/dt nu_r + A d(nu_w)/dt,
with P = m V + P_a, P_a = A nu_r (linear rows), L = I Omega + L_a, and d(nu_w)/dt the rate of the
wind seen in body axes, -Omega x w_b + R^T dW/dh dh/dt. With no force, no moment, still air and
constant A this conserves T, |P|, P.L and the inertial impulses exactly (tests/test_conservation.py).
The matrix keeps three decoupled blocks (u | p | v,r | w,q), solved in closed form.
"""

import math

import numpy as np
from numba import njit

from . import layout as L
from .aerodynamics import CS_DEPLOYED, apparent_mass, drag_area, payload_aero, viscosity
from .atmosphere import air
from .wind import mean_wind, wind_ned

R_EARTH_M = 6371008.8  # mean Earth radius (IUGG) for the inverse-square gravity law

# aux diagnostics written by rhs()
A_QBAR = 0
A_MACH = 1
A_AIRSPEED = 2
A_ALPHA = 3
A_PITOT = 4
A_FORCE = 5
N_AUX = 6


@njit(cache=True, error_model="numpy")
def dcm(q):
    """Direction-cosine matrix body -> NED from a unit quaternion (scalar first)."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    r = np.empty((3, 3))
    r[0, 0] = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    r[0, 1] = 2.0 * (q1 * q2 - q0 * q3)
    r[0, 2] = 2.0 * (q1 * q3 + q0 * q2)
    r[1, 0] = 2.0 * (q1 * q2 + q0 * q3)
    r[1, 1] = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    r[1, 2] = 2.0 * (q2 * q3 - q0 * q1)
    r[2, 0] = 2.0 * (q1 * q3 - q0 * q2)
    r[2, 1] = 2.0 * (q2 * q3 + q0 * q1)
    r[2, 2] = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    return r


@njit(cache=True, error_model="numpy")
def euler_to_quat(yaw, pitch, roll):
    """Quaternion (scalar first) of the 3-2-1 Euler angles yaw, pitch, roll (rad)."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


@njit(cache=True, error_model="numpy")
def quat_to_euler(q):
    """3-2-1 Euler angles (yaw, pitch, roll) in rad of a unit quaternion."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    s = 2.0 * (q0 * q2 - q3 * q1)
    s = min(1.0, max(-1.0, s))
    pitch = math.asin(s)
    yaw = math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    roll = math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    return yaw, pitch, roll


@njit(cache=True, error_model="numpy")
def gravity(p, alt_m):
    """Gravitational acceleration, m/s2: g0, or g0 (R/(R+h))^2 with the mean Earth radius."""
    g0 = p[L.G_GRAVITY]
    if p[L.G_GRAVITY_MODEL] == 1.0:
        k = R_EARTH_M / (R_EARTH_M + alt_m)
        return g0 * k * k
    return g0


@njit(cache=True, error_model="numpy")
def rhs(t, y, dy, aux, p, chutes, cs, rt, atm, wmodel, wtab, gtab, am_axis, aa_axis, acoef):
    """State derivative of the parachute-payload body.

    Parameters
    ----------
    t : float
        Time since release, s.
    y : numpy.ndarray
        State (13): position of C in NED (m), body velocity of C (m/s), body rates (rad/s),
        attitude quaternion body -> NED (scalar first).
    dy : numpy.ndarray
        Output, d(y)/dt (13).
    aux : numpy.ndarray
        Output diagnostics (``A_*``): qbar Pa, Mach, airspeed m/s, total angle of attack deg,
        pitot dynamic pressure Pa (nose pitot: 1/2 rho u_axial^2), canopy pull on the payload N.
    p : numpy.ndarray
        Parameter vector (global block used here).
    chutes : numpy.ndarray
        (n_chutes, N_CHUTE) parachute parameter blocks.
    cs : numpy.ndarray
        (n_chutes, N_CS) runtime canopy states.
    rt : numpy.ndarray
        Runtime mass properties [mass kg, Ixx, Iyy, Izz kg m2].
    atm, wmodel, wtab, gtab : atmosphere state, wind model code, wind table, gust table.
    am_axis, aa_axis, acoef : payload aero table (Mach axis, alpha axis deg, coefficients).
    """
    m = rt[0]
    ixx = rt[1]
    iyy = rt[2]
    izz = rt[3]
    qn = math.sqrt(y[9] ** 2 + y[10] ** 2 + y[11] ** 2 + y[12] ** 2)
    q = y[9:13] / qn
    rm = dcm(q)
    u, v, w = y[3], y[4], y[5]
    P, Q, R = y[6], y[7], y[8]
    alt = -y[2]
    dscale = p[L.G_DENSITY_SCALE]
    rho, _, t_air, a_snd = air(atm, alt, dscale)
    mu = viscosity(t_air)
    rho_up, _, _, _ = air(atm, alt + 1.0, dscale)
    drho_dh = rho_up - rho
    # kinematics
    vn = rm[0, 0] * u + rm[0, 1] * v + rm[0, 2] * w
    ve = rm[1, 0] * u + rm[1, 1] * v + rm[1, 2] * w
    vd = rm[2, 0] * u + rm[2, 1] * v + rm[2, 2] * w
    dy[0] = vn
    dy[1] = ve
    dy[2] = vd
    dy[9] = 0.5 * (-q[1] * P - q[2] * Q - q[3] * R)
    dy[10] = 0.5 * (q[0] * P + q[2] * R - q[3] * Q)
    dy[11] = 0.5 * (q[0] * Q - q[1] * R + q[3] * P)
    dy[12] = 0.5 * (q[0] * R + q[1] * Q - q[2] * P)
    hdot = -vd
    # wind in body axes and its rate
    wn, we, wd = wind_ned(wmodel, p, wtab, gtab, alt, t)
    wb0 = rm[0, 0] * wn + rm[1, 0] * we + rm[2, 0] * wd
    wb1 = rm[0, 1] * wn + rm[1, 1] * we + rm[2, 1] * wd
    wb2 = rm[0, 2] * wn + rm[1, 2] * we + rm[2, 2] * wd
    mn0, me0 = mean_wind(wmodel, p, wtab, alt)
    mn1, me1 = mean_wind(wmodel, p, wtab, alt + 1.0)
    dwn = (mn1 - mn0) * hdot
    dwe = (me1 - me0) * hdot
    # d(w_b)/dt = -Omega x w_b + R^T dW/dt
    dwb0 = -(Q * wb2 - R * wb1) + rm[0, 0] * dwn + rm[1, 0] * dwe
    dwb1 = -(R * wb0 - P * wb2) + rm[0, 1] * dwn + rm[1, 1] * dwe
    dwb2 = -(P * wb1 - Q * wb0) + rm[0, 2] * dwn + rm[1, 2] * dwe
    va = np.empty(3)
    va[0] = u - wb0
    va[1] = v - wb1
    va[2] = w - wb2
    speed = math.sqrt(va[0] ** 2 + va[1] ** 2 + va[2] ** 2)
    qbar = 0.5 * rho * speed * speed
    mach = speed / a_snd
    aux[A_QBAR] = qbar
    aux[A_MACH] = mach
    aux[A_AIRSPEED] = speed
    aux[A_ALPHA] = math.degrees(math.atan2(math.sqrt(va[1] ** 2 + va[2] ** 2), va[0]))
    ua = max(va[0], 0.0)
    aux[A_PITOT] = 0.5 * rho * ua * ua
    # external forces: gravity and payload aerodynamics
    g = gravity(p, alt)
    fx = m * g * rm[2, 0]
    fy = m * g * rm[2, 1]
    fz = m * g * rm[2, 2]
    rates = y[6:9]
    fa, ma = payload_aero(p, am_axis, aa_axis, acoef, va, rates, qbar, mach)
    fx += fa[0]
    fy += fa[1]
    fz += fa[2]
    mx = ma[0]
    my = ma[1]
    mz = ma[2]
    # canopies: drag at the canopy centre and apparent mass
    nc = chutes.shape[0]
    a_uu = 0.0
    a_vv = 0.0
    a_vr = 0.0
    a_wq = 0.0
    a_rr = 0.0
    d_uu = 0.0
    d_vv = 0.0
    d_vr = 0.0
    d_wq = 0.0
    d_rr = 0.0
    cf = np.zeros((nc, 3))  # canopy aerodynamic force, body axes
    cam = np.zeros((nc, 8))  # a11, a33, a26, da11, da33, da26, l, deployed
    for i in range(nc):
        if cs[i, CS_DEPLOYED] == 0.0:
            continue
        pc = chutes[i]
        lo = pc[L.C_OFFSET]
        c0 = va[0]
        c1 = va[1] - lo * R
        c2 = va[2] + lo * Q
        ci = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        d0 = 2.0 * math.sqrt(pc[L.C_AREA] / math.pi)
        cds = drag_area(pc, cs[i], t, 0.5 * rho * ci * ci, ci / a_snd, rho * ci * d0 / mu)
        k = -0.5 * rho * ci * cds
        cf[i, 0] = k * c0
        cf[i, 1] = k * c1
        cf[i, 2] = k * c2
        fx += cf[i, 0]
        fy += cf[i, 1]
        fz += cf[i, 2]
        my += lo * cf[i, 2]
        mz -= lo * cf[i, 1]
        am, dam = apparent_mass(pc, cs[i], t, rho, drho_dh * hdot)
        a11, a33, a66, a26 = am[0], am[1], am[2], am[3]
        a_uu += a11
        a_vv += a33
        a_vr += a26 - a33 * lo
        a_wq += a33 * lo - a26
        a_rr += a66 + a33 * lo * lo - 2.0 * a26 * lo
        d_uu += dam[0]
        d_vv += dam[1]
        d_vr += dam[3] - dam[1] * lo
        d_wq += dam[1] * lo - dam[3]
        d_rr += dam[2] + dam[1] * lo * lo - 2.0 * dam[3] * lo
        cam[i, 0] = a11
        cam[i, 1] = a33
        cam[i, 2] = a26
        cam[i, 3] = dam[0]
        cam[i, 4] = dam[1]
        cam[i, 5] = dam[3]
        cam[i, 6] = lo
        cam[i, 7] = 1.0
    # momenta: rigid (m V, I Omega) and fluid (A nu_r)
    pa0 = a_uu * va[0]
    pa1 = a_vv * va[1] + a_vr * R
    pa2 = a_vv * va[2] + a_wq * Q
    la1 = a_wq * va[2] + a_rr * Q
    la2 = a_vr * va[1] + a_rr * R
    pt0 = m * u + pa0
    pt1 = m * v + pa1
    pt2 = m * w + pa2
    lt0 = ixx * P
    lt1 = iyy * Q + la1
    lt2 = izz * R + la2
    # right-hand sides
    r0 = fx - (Q * pt2 - R * pt1) - d_uu * va[0] + a_uu * dwb0
    r1 = fy - (R * pt0 - P * pt2) - (d_vv * va[1] + d_vr * R) + a_vv * dwb1
    r2 = fz - (P * pt1 - Q * pt0) - (d_vv * va[2] + d_wq * Q) + a_vv * dwb2
    r3 = mx - (Q * lt2 - R * lt1) - (va[1] * pa2 - va[2] * pa1)
    r4 = my - (R * lt0 - P * lt2) - (va[2] * pa0 - va[0] * pa2) - (d_wq * va[2] + d_rr * Q) + a_wq * dwb2
    r5 = mz - (P * lt1 - Q * lt0) - (va[0] * pa1 - va[1] * pa0) - (d_vr * va[1] + d_rr * R) + a_vr * dwb1
    du = r0 / (m + a_uu)
    dp = r3 / ixx
    # (v, r) block
    b11 = m + a_vv
    b22 = izz + a_rr
    det = b11 * b22 - a_vr * a_vr
    dv = (b22 * r1 - a_vr * r5) / det
    dr = (b11 * r5 - a_vr * r1) / det
    # (w, q) block
    c22 = iyy + a_rr
    det2 = b11 * c22 - a_wq * a_wq
    dw = (c22 * r2 - a_wq * r4) / det2
    dq = (b11 * r4 - a_wq * r2) / det2
    dy[3] = du
    dy[4] = dv
    dy[5] = dw
    dy[6] = dp
    dy[7] = dq
    dy[8] = dr
    # canopy pull on the payload: aerodynamic force minus the rate of the canopy's fluid momentum,
    # -(dP_i/dt + Omega x P_i) with P_i = (a11 c0, a33 c1 + a26 r, a33 c2 - a26 q)
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for i in range(nc):
        if cam[i, 7] == 0.0:
            continue
        a11, a33, a26 = cam[i, 0], cam[i, 1], cam[i, 2]
        lo = cam[i, 6]
        c0 = va[0]
        c1 = va[1] - lo * R
        c2 = va[2] + lo * Q
        e0 = du - dwb0
        e1 = dv - dwb1 - lo * dr
        e2 = dw - dwb2 + lo * dq
        p0 = a11 * c0
        p1 = a33 * c1 + a26 * R
        p2 = a33 * c2 - a26 * Q
        pd0 = cam[i, 3] * c0 + a11 * e0
        pd1 = cam[i, 4] * c1 + cam[i, 5] * R + a33 * e1 + a26 * dr
        pd2 = cam[i, 4] * c2 - cam[i, 5] * Q + a33 * e2 - a26 * dq
        sx += cf[i, 0] - (pd0 + Q * p2 - R * p1)
        sy += cf[i, 1] - (pd1 + R * p0 - P * p2)
        sz += cf[i, 2] - (pd2 + P * p1 - Q * p0)
    aux[A_FORCE] = math.sqrt(sx * sx + sy * sy + sz * sz)


@njit(cache=True, error_model="numpy")
def energy_and_impulses(y, chutes, cs, rt, t, rho):
    """Kinetic energy T (J), linear impulse P (3, body) and angular impulse L (3, body, about C)
    for still air; used to check conservation."""
    m, ixx, iyy, izz = rt[0], rt[1], rt[2], rt[3]
    u, v, w, P, Q, R = y[3], y[4], y[5], y[6], y[7], y[8]
    a_uu = 0.0
    a_vv = 0.0
    a_vr = 0.0
    a_wq = 0.0
    a_rr = 0.0
    for i in range(chutes.shape[0]):
        am, _ = apparent_mass(chutes[i], cs[i], t, rho, 0.0)
        lo = chutes[i, L.C_OFFSET]
        a_uu += am[0]
        a_vv += am[1]
        a_vr += am[3] - am[1] * lo
        a_wq += am[1] * lo - am[3]
        a_rr += am[2] + am[1] * lo * lo - 2.0 * am[3] * lo
    pimp = np.array([(m + a_uu) * u, (m + a_vv) * v + a_vr * R, (m + a_vv) * w + a_wq * Q])
    limp = np.array([ixx * P, (iyy + a_rr) * Q + a_wq * w, (izz + a_rr) * R + a_vr * v])
    te = 0.5 * (u * pimp[0] + v * pimp[1] + w * pimp[2] + P * limp[0] + Q * limp[1] + R * limp[2])
    return te, pimp, limp
