"""Aerodynamics: payload forces, canopy opening and drag area, and canopy apparent mass.

Laws and their sources:
- Canopy drag D = qbar * (C_D S)_eff along the local relative wind at the canopy's centre of
  pressure (Knacke, Parachute Recovery Systems Design Manual, 1992, ch. 5).
- Inflation factor K_I = gain * ((t - t_LS) / t_fill) ** exponent until full inflation, then 1
  (Cao & Wei 2020, eq. 6; the gain above 1 is the opening overshoot). A reefing change from ratio
  r0 to r1 re-runs the same law between the two: (C_D S) = C_D S0 [r0 + (r1 - r0) K_I].
- Filling distance (Knacke 1992, ch. 5): fill time t_f = n D0 / v_ls set at line stretch from the
  speed there, drag-area ratio K = peak (tau / tau_p)^n then a half-cosine down to 1 at full inflation
  (``overshoot_shape``).
- Unloading factor after a separation K_off = 1 - (1 - p4) exp(-(t - t_sep) / p5) (Cao & Wei eq. 8).
- Canopy apparent mass from geometry: an inflated canopy of projected radius R_p = ratio * D0 / 2
  treated as a hemispherical cup of volume V_h = 2/3 pi R_p^3; alpha11 = k11 rho V_h,
  alpha33 = k33 rho V_h, alpha66 = k66 rho V_h R_p^2 about the canopy centre (Ibrahim 1965,
  "Apparent added mass and moment of inertia of cup-shaped bodies", and Lingard 1995 for the
  coefficient ranges; defaults k11 = 1.0, k33 = 0.5, k66 = 0.1, ratio 0.65 are engineering
  estimates that the user can override). During inflation the canopy's size grows with the
  geometric opening s (0..1): V_h scales as s^1.5 and R_p^2 as s.
- Payload: either a constant drag coefficient along the relative wind at the centre of mass, or a
  CFD-style table of axial CA, normal CN and pitching-moment CM coefficients (about the centre of
  mass, on reference area and length) against Mach and total angle of attack, plus a damping
  derivative Cmq (Etkin & Reid, Dynamics of Flight, 1996, ch. 3).
"""

import math

import numpy as np
from numba import njit

from . import layout as L
from .dragspline import spline_factor
from .jit import no_alloc
from .lookup import interval


@no_alloc
def fill_time(pc, cs):
    """Fill time of the current transition, s: the power law's ``fill_time_s``, or for the
    filling-distance law the time set when the transition started (``CS_FILL``); 0 for instant."""
    if pc[L.C_INFL_MODEL] == L.INFL_POWER:
        return pc[L.C_FILL_TIME]
    if pc[L.C_INFL_MODEL] == L.INFL_FILLING:
        return cs[L.CS_FILL]
    return 0.0


@no_alloc
def filling_distance_time(pc, speed):
    """Fill time of the constant-filling-distance law, t_f = n D0 / v_ls, s.

    The canopy fills over a constant distance of n nominal diameters D0 = sqrt(4 S0 / pi) travelled
    at the speed at line stretch v_ls (Knacke, Parachute Recovery Systems Design Manual, 1992,
    ch. 5, canopy filling time; n the canopy fill constant of the canopy type). A canopy opening
    faster fills in less time. ``speed`` is floored at 1 cm/s so that a canopy deployed at rest
    still fills in a finite time.
    """
    d0 = math.sqrt(4.0 * pc[L.C_AREA] / math.pi)
    return pc[L.C_FILL_N] * d0 / max(speed, 0.01)


@no_alloc
def fill_end(pc, cs):
    """End of the current inflation (full inflation), s: the one expression of this break."""
    return cs[L.CS_T0] + fill_time(pc, cs)


@no_alloc
def overshoot_shape(tau, n, peak, tau_peak):
    """Drag-area ratio K and geometric opening s (0..1) of the filling-distance law at fill fraction tau.

    K = peak (tau / tau_p)^n up to the peak at tau_p, then a half-cosine from ``peak`` to 1 at
    tau = 1 (zero slope at both ends): the drag area exceeding its steady value while the canopy
    overshoots its steady shape (Knacke 1992, ch. 5, the opening-force overshoot; peak = 1 and
    tau_p = 1 give the plain law K = tau^n). The canopy's size s = min(tau / tau_p, 1)^n reaches its
    full size at the peak. Returns (K, s, ds/dtau).
    """
    tp = min(max(tau_peak, 1e-6), 1.0)
    if tau < tp:
        x = tau / tp
        s = x ** n
        return peak * s, s, (n * s / x if x > 0.0 else n * x ** (n - 1.0)) / tp  # n x^(n-1) / tau_p
    if tp >= 1.0:
        return peak, 1.0, 0.0
    phase = (tau - tp) / (1.0 - tp)
    return peak + (1.0 - peak) * 0.5 * (1.0 - math.cos(math.pi * phase)), 1.0, 0.0


@no_alloc
def opening(pc, cs, t):
    """Opening of one canopy at time ``t``.

    Parameters
    ----------
    pc : numpy.ndarray
        The parachute's parameter block (layout ``C_*``).
    cs : numpy.ndarray
        Its runtime state (``CS_*``).
    t : float
        Time since release, s.

    Returns
    -------
    aero : float
        Drag-area ratio including the inflation overshoot, -.
    geo : float
        Geometric opening ratio (size of the canopy), -.
    dgeo_dt : float
        Rate of change of ``geo``, 1/s.
    """
    if cs[L.CS_DEPLOYED] == 0.0:
        return 0.0, 0.0, 0.0
    f0 = cs[L.CS_FROM]
    f1 = cs[L.CS_TO]
    if t < cs[L.CS_T0]:
        return f0, f0, 0.0  # an elastic canopy before line stretch (CS_T0 = inf)
    model = pc[L.C_INFL_MODEL]
    tf = fill_time(pc, cs)
    if model != L.INFL_INSTANT and tf > 0.0:
        # inflating on [t0, fill_end): the same expression decides the side here and in
        # sequence.next_break, so a step ending on the break sees the left limit (t < fill_end)
        # and the derivative just past it the full canopy
        if t < fill_end(pc, cs):
            tau = min((t - cs[L.CS_T0]) / tf, 1.0)
            if tau <= 0.0:
                return f0, f0, 0.0
            n = pc[L.C_EXPONENT]
            if model == L.INFL_FILLING:
                k, s, ds = overshoot_shape(tau, n, pc[L.C_OVER_PEAK], pc[L.C_OVER_AT])
                return f0 + (f1 - f0) * k, f0 + (f1 - f0) * s, (f1 - f0) * ds / tf
            shape = tau ** n
            dshape = n * shape / tau / tf  # n tau^(n-1) / t_fill, tau > 0 here
            aero = f0 + (f1 - f0) * pc[L.C_GAIN] * shape
            return aero, f0 + (f1 - f0) * shape, (f1 - f0) * dshape
    return f1, f1, 0.0


@no_alloc
def unloading(pc, cs, t):
    """Unloading factor K_off (Cao & Wei eq. 8); 1 when no separation has acted on this canopy."""
    tsep = cs[L.CS_TSEP]
    if math.isnan(tsep) or t < tsep:
        return 1.0
    p5 = pc[L.C_UNLOAD_TIME]
    if p5 <= 0.0:
        return 1.0
    return 1.0 - (1.0 - pc[L.C_UNLOAD_RATIO]) * math.exp(-(t - tsep) / p5)


RE_REF = 1.0e5  # reference Reynolds number of the Reynolds drag law


@no_alloc
def viscosity(temperature_k):
    """Dynamic viscosity of air, Pa s: Sutherland's law as US76 states it (eq. 51)."""
    return 1.458e-6 * temperature_k * math.sqrt(temperature_k) / (temperature_k + 110.4)  # T^1.5 without pow


@no_alloc
def drag_area(pc, cs, t, qbar, mach, reynolds, alt):
    """Effective drag area (C_D S)_eff of one canopy, m2, with the optional drag-law extension.

    The drag law multiplies cd by (1 + k_q qbar / 1 kPa), (1 + k_M M^2) and
    (1 + k_Re ln(Re / 1e5)), Re on the nominal diameter; with a Reynolds term, cd is the value at
    Re = 1e5. A drag spline multiplies it further by a free function of one flow variable
    (:func:`airdrop.core.dragspline.spline_factor`). ``qbar`` in Pa, ``alt`` the canopy's altitude in m.
    """
    aero, _, _ = opening(pc, cs, t)
    return drag_area_open(pc, cs, t, aero, qbar, mach, reynolds, alt)


@no_alloc
def drag_area_open(pc, cs, t, aero, qbar, mach, reynolds, alt):
    """:func:`drag_area` for a canopy whose drag-area ratio ``aero`` (:func:`opening`) is known, m2."""
    if aero == 0.0:
        return 0.0
    # the drag-law factors are linear laws: kept at or above 0.1 so that no fit can make drag negative
    fq = max(1.0 + pc[L.C_CD_QSLOPE] * qbar / 1000.0, 0.1)
    fm = max(1.0 + pc[L.C_CD_MACH2] * mach * mach, 0.1)
    fr = 1.0
    if pc[L.C_CD_RE] != 0.0 and reynolds > 0.0:
        fr = max(1.0 + pc[L.C_CD_RE] * math.log(reynolds / RE_REF), 0.1)
    cd = pc[L.C_CD] * fq * fm * fr * spline_factor(pc, alt, qbar, mach, reynolds)
    return cd * pc[L.C_AREA] * aero * unloading(pc, cs, t)


@no_alloc
def apparent_mass_terms(pc, cs, t, rho, drho_dt):
    """:func:`apparent_mass` as two tuples of floats (no arrays: the rhs calls it per canopy and evaluation).

    Returns
    -------
    a : tuple of float
        (alpha11 kg, alpha33 kg, alpha66 kg m2, alpha26 kg m), in the order of ``layout.ALPHA*``.
    da : tuple of float
        Their time derivatives (per s).
    """
    if pc[L.C_AM_MODEL] == L.AM_NONE or cs[L.CS_DEPLOYED] == 0.0:
        return (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)
    _, s, ds = opening(pc, cs, t)
    return apparent_mass_open(pc, s, ds, rho, drho_dt)


@no_alloc
def apparent_mass_open(pc, s, ds, rho, drho_dt):
    """:func:`apparent_mass_terms` of a deployed canopy whose geometric opening ``s`` and its rate ``ds``
    (1/s, :func:`opening`) are known."""
    model = pc[L.C_AM_MODEL]
    if model == L.AM_NONE or s <= 0.0:
        return (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)
    s15 = s * math.sqrt(s)
    if model == L.AM_CANOPY:
        rp = pc[L.C_PROJ_RATIO] * math.sqrt(pc[L.C_AREA] / math.pi)
        vol = 2.0 / 3.0 * math.pi * rp ** 3
        base = rho * vol * s15
        a11 = pc[L.C_K11] * base
        a33 = pc[L.C_K33] * base
        a66 = pc[L.C_K66] * base * rp * rp * s
        g = drho_dt / rho if rho > 0.0 else 0.0  # a rejected trial step far above the atmosphere
        return (a11, a33, a66, 0.0), (a11 * (g + 1.5 * ds / s), a33 * (g + 1.5 * ds / s), a66 * (g + 2.5 * ds / s), 0.0)
    a11 = pc[L.C_A11] * s15
    a33 = pc[L.C_A33] * s15
    a66 = pc[L.C_A66] * s15 * s
    a26 = pc[L.C_A26] * s * s
    return (a11, a33, a66, a26), (a11 * 1.5 * ds / s, a33 * 1.5 * ds / s, a66 * 2.5 * ds / s, a26 * 2.0 * ds / s)


@njit(cache=True, error_model="numpy")
def apparent_mass(pc, cs, t, rho, drho_dt):
    """Apparent-mass coefficients of one canopy about its own centre and their time derivatives.

    Returns
    -------
    a : numpy.ndarray
        (alpha11 kg, alpha33 kg, alpha66 kg m2, alpha26 kg m).
    da : numpy.ndarray
        Their time derivatives (per s).
    """
    terms, rates = apparent_mass_terms(pc, cs, t, rho, drho_dt)
    a = np.zeros(L.N_ALPHA)
    da = np.zeros(L.N_ALPHA)
    for k in range(L.N_ALPHA):
        a[k] = terms[k]
        da[k] = rates[k]
    return a, da


@no_alloc
def enclosed_volume_open(pc, s):
    """Air volume enclosed by one canopy of geometric opening ``s`` (:func:`opening`), m3, for the
    Froude-Krylov force: ``enclosed_volume_m3`` (NaN: the hemispherical cup of the projected radius,
    2/3 pi R_p^3, the canopy apparent-mass model's V_h), growing as s^1.5 like the apparent mass."""
    if s <= 0.0:
        return 0.0
    vol = pc[L.C_VOLUME]
    if math.isnan(vol):
        rp = pc[L.C_PROJ_RATIO] * math.sqrt(pc[L.C_AREA] / math.pi)
        vol = 2.0 / 3.0 * math.pi * rp ** 3
    return vol * s * math.sqrt(s)


@no_alloc
def _locate(xs, x):
    """Interval index and weight of ``x`` on the increasing axis ``xs`` (clamped at the ends)."""
    n = xs.size
    if n == 1:
        return 0, 0.0
    x = min(max(x, xs[0]), xs[n - 1])
    i = interval(xs, n, x, False)
    return i, (x - xs[i]) / (xs[i + 1] - xs[i])


@no_alloc
def _bilinear_at(xs, ys, grid, i, wx, j, wy):
    """Bilinear interpolation on ``grid`` in the cell located by :func:`_locate` on each axis."""
    i1 = min(i + 1, xs.size - 1)
    j1 = min(j + 1, ys.size - 1)
    return ((1 - wx) * (1 - wy) * grid[i, j] + wx * (1 - wy) * grid[i1, j]
            + (1 - wx) * wy * grid[i, j1] + wx * wy * grid[i1, j1])


@no_alloc
def total_alpha_deg(vx, vy, vz):
    """Total angle of attack, deg, of the air-relative velocity (vx, vy, vz) in body axes:
    atan2(sqrt(vy^2 + vz^2), vx)."""
    return math.degrees(math.atan2(math.sqrt(vy * vy + vz * vz), vx))


@no_alloc
def payload_aero(par, mach_axis, alpha_axis, coef, va, rates, qbar, mach):
    """Aerodynamic force and moment on the payload in body axes (N, N m), about the centre of mass.

    Parameters
    ----------
    par : numpy.ndarray
        Parameter vector (uses reference area, length, cd, Cmq).
    mach_axis, alpha_axis : numpy.ndarray
        Table axes (Mach, total angle of attack in deg); empty for the constant-cd model.
    coef : numpy.ndarray
        (3, n_mach, n_alpha) table of CA, CN, CM.
    va : numpy.ndarray
        Air-relative velocity of the centre of mass in body axes, m/s.
    rates : numpy.ndarray
        Body rates (roll, pitch, yaw rate), rad/s.
    qbar, mach : float
        Dynamic pressure (Pa) and Mach number at the centre of mass (the table is read at the total
        angle of attack, :func:`total_alpha_deg`).

    Returns
    -------
    (tuple of float, tuple of float)
        Force (x, y, z) N and moment (x, y, z) N m: tuples, so the rhs allocates nothing.
    """
    speed = math.sqrt(va[0] ** 2 + va[1] ** 2 + va[2] ** 2)
    if speed < 1e-9:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    s = par[L.G_REF_AREA]
    lref = par[L.G_REF_LENGTH]
    f0 = f1 = f2 = m1 = m2 = 0.0
    if mach_axis.size == 0:
        k = -qbar * s * par[L.G_CD] / speed
        f0 = k * va[0]
        f1 = k * va[1]
        f2 = k * va[2]
    else:
        cross = math.sqrt(va[1] ** 2 + va[2] ** 2)
        i, wx = _locate(mach_axis, mach)  # one cell for the three coefficients
        j, wy = _locate(alpha_axis, total_alpha_deg(va[0], va[1], va[2]))
        ca = _bilinear_at(mach_axis, alpha_axis, coef[0], i, wx, j, wy)
        cn = _bilinear_at(mach_axis, alpha_axis, coef[1], i, wx, j, wy)
        cm = _bilinear_at(mach_axis, alpha_axis, coef[2], i, wx, j, wy)
        f0 = -qbar * s * ca
        if cross > 1e-12:
            cy = va[1] / cross
            cz = va[2] / cross
            f1 = -qbar * s * cn * cy
            f2 = -qbar * s * cn * cz
            # pitching moment in the plane of the cross-flow: Cm > 0 pitches the nose away from
            # the wind (M_y = q S L Cm for cross-flow along +z); e_x x c_hat = (0, -cz, cy)
            m1 = qbar * s * lref * cm * cz
            m2 = -qbar * s * lref * cm * cy
    damp = qbar * s * lref * lref / (2.0 * speed) * par[L.G_CMQ]
    return (f0, f1, f2), (0.0, m1 + damp * rates[1], m2 + damp * rates[2])
