"""Wind: none, constant, table by altitude, power-law and log profiles, plus Dryden turbulence.

The mean wind is a horizontal vector field of altitude; turbulence adds a gust time series.
Directions follow the meteorological convention: ``from_deg`` is where the wind blows FROM,
clockwise from north, so the air moves toward ``from_deg + 180``.

Profiles (height above ground z = altitude - ground):
- power law: U(z) = U_ref (z / z_ref) ** alpha  (Hellmann; e.g. Counihan 1975, alpha ~ 1/7 open terrain)
- log law:   U(z) = U_ref ln(z / z0) / ln(z_ref / z0)  (neutral surface layer, Monin-Obukhov with L -> inf)
- profile:   east/north components at up to 12 altitude nodes held in the parameter vector, linear
             between nodes and constant beyond (so a profile can be dispersed or identified).
Below the ground (z <= 0) or below z0 the profile wind is zero. ``wind_shear`` adds a linear term
along the wind direction, (m/s) per km above ground, on any model.

Vertical air motion (:func:`vertical_wind`, any model): a mean vertical wind, up positive, constant
or at up to 12 altitude nodes (linear between, constant beyond). It enters the wind vector's down
component (``wind_ned``, and the per-canopy wind of ``dynamics.rhs``) as -w_up, so a canopy at
terminal speed sinks through the air at its still-air rate and over the ground w_up slower
(an updraft; e.g. Wallace & Hobbs, Atmospheric Science, 2nd ed. 2006, for mean vertical
velocities of cm/s to m/s in stratiform and convective air).

Dryden gusts (MIL-F-8785C, sec. 3.7.2.4 / MIL-HDBK-1797) are generated outside the kernel by
:func:`dryden_gusts` as a table of (time, north, east, down) gusts and interpolated in time by a
C1 cubic spline whose derivative is the gust rate (:func:`gust_and_rate`). The gusts are uniform
over the body (a time series); the mean profile is evaluated where it acts (at each canopy).
"""

import math

import numpy as np

from . import layout as L
from .hermite import hermite_basis, hermite_basis_slope
from .jit import no_alloc
from .lookup import interval

W_NONE = 0
W_CONSTANT = 1
W_TABLE = 2
W_POWER = 3
W_LOG = 4
W_PROFILE = 5


@no_alloc
def _interp_table(tab, z):
    """Linear interpolation of the wind table's rows (``layout.WT_*``: level, east, north and the slopes
    of the piece above), the end values holding beyond the table: (east, north) and their altitude
    slopes (those of the row interval ``z`` lies in; 0 beyond)."""
    n = tab.shape[0]
    if n == 0:
        return 0.0, 0.0, 0.0, 0.0
    if z <= tab[0, L.WT_ALT]:
        return tab[0, L.WT_EAST], tab[0, L.WT_NORTH], 0.0, 0.0
    if z >= tab[n - 1, L.WT_ALT]:
        return tab[n - 1, L.WT_EAST], tab[n - 1, L.WT_NORTH], 0.0, 0.0
    lo = interval(tab[:, L.WT_ALT], n, z, True)
    d = z - tab[lo, L.WT_ALT]
    se = tab[lo, L.WT_D_EAST]
    sn = tab[lo, L.WT_D_NORTH]
    return tab[lo, L.WT_EAST] + d * se, tab[lo, L.WT_NORTH] + d * sn, se, sn


@no_alloc
def mean_wind_gradient(model, par, tab, z):
    """Mean wind at geometric altitude ``z`` (m) and its altitude gradient: (north, east) in m/s (air
    velocity over ground) and (d north/dz, d east/dz) in (m/s) per m, the derivatives of the same laws
    (the slope of the linear piece ``z`` lies on for tables and node profiles, at a corner that of one
    of its two pieces; 0 where the wind is held constant)."""
    agl = z - par[L.G_GROUND_ALT]
    wn = we = gn = ge = 0.0
    shear = par[L.G_WIND_SHEAR]
    dn = de = 0.0
    if model == W_CONSTANT or model == W_POWER or model == W_LOG or shear != 0.0:
        frm = math.radians(par[L.G_WIND_FROM])
        dn = -math.cos(frm)  # unit vector the air moves toward (the table and profile models carry their own)
        de = -math.sin(frm)
    if model == W_CONSTANT:
        wn = par[L.G_WIND_SPEED] * dn
        we = par[L.G_WIND_SPEED] * de
    elif model == W_TABLE:
        e, n, se, sn = _interp_table(tab, z)
        sc = par[L.G_WIND_SCALE]
        wn, we, gn, ge = sc * n, sc * e, sc * sn, sc * se
    elif model == W_POWER:
        if agl > 0.0:
            alpha = par[L.G_WIND_EXPONENT]
            u = par[L.G_WIND_SPEED] * (agl / par[L.G_WIND_REF_ALT]) ** alpha
            du = alpha * u / agl  # d/dz of U (z / z_ref)^alpha
            wn, we, gn, ge = u * dn, u * de, du * dn, du * de
    elif model == W_LOG:
        z0 = par[L.G_WIND_ROUGHNESS]
        if agl > z0:
            c = par[L.G_WIND_SPEED] / math.log(par[L.G_WIND_REF_ALT] / z0)
            u = c * math.log(agl / z0)
            du = c / agl  # d/dz of U ln(z / z0) / ln(z_ref / z0)
            wn, we, gn, ge = u * dn, u * de, du * dn, du * de
    elif model == W_PROFILE:
        k, w = node_piece(par, L.G_WIND_NODE_ALT, int(par[L.G_WIND_NODES]), z)
        we = par[L.G_WIND_NODE_EAST + k]
        wn = par[L.G_WIND_NODE_NORTH + k]
        if w > 0.0:  # as a table row (_interp_table): the value plus the distance times the slope
            dz = par[L.G_WIND_NODE_ALT + k + 1] - par[L.G_WIND_NODE_ALT + k]
            ge = (par[L.G_WIND_NODE_EAST + k + 1] - we) / dz
            gn = (par[L.G_WIND_NODE_NORTH + k + 1] - wn) / dz
            d = z - par[L.G_WIND_NODE_ALT + k]
            we += d * ge
            wn += d * gn
    if shear != 0.0 and agl > 0.0:
        wn += shear * agl / 1000.0 * dn
        we += shear * agl / 1000.0 * de
        gn += shear / 1000.0 * dn
        ge += shear / 1000.0 * de
    return wn, we, gn, ge


@no_alloc
def mean_wind(model, par, tab, z):
    """Mean wind at geometric altitude ``z`` (m): (north, east) in m/s, air velocity over ground."""
    wn, we, _, _ = mean_wind_gradient(model, par, tab, z)
    return wn, we


@no_alloc
def node_piece(par, a0, n, z):
    """Where altitude ``z`` lies among the ``n`` increasing node altitudes ``par[a0:a0 + n]``: the index
    ``k`` of the linear piece [k, k + 1] and the fraction ``w`` in (0, 1] along it; ``(0, 0.0)`` at or
    below the first node (or with one node), ``(n - 1, 0.0)`` at or above the last (the end values hold)."""
    if n == 1 or z <= par[a0]:
        return 0, 0.0
    if z >= par[a0 + n - 1]:
        return n - 1, 0.0
    k = 0
    while par[a0 + k + 1] < z:
        k += 1
    return k, (z - par[a0 + k]) / (par[a0 + k + 1] - par[a0 + k])


@no_alloc
def vertical_wind(par, z):
    """Mean vertical wind at geometric altitude ``z`` (m): up-positive speed (m/s) and its altitude
    gradient ((m/s) per m, exact: the slope of the linear piece ``z`` lies on, 0 beyond the nodes)."""
    n = int(par[L.G_VUP_NODES])
    if n <= 0:
        return 0.0, 0.0
    a0 = L.G_VUP_NODE_ALT
    v0 = L.G_VUP_NODE_MPS
    k, w = node_piece(par, a0, n, z)
    if w == 0.0:
        return par[v0 + k], 0.0
    slope = (par[v0 + k + 1] - par[v0 + k]) / (par[a0 + k + 1] - par[a0 + k])
    return par[v0 + k] + slope * (z - par[a0 + k]), slope


@no_alloc
def _node_slope(gtab, k, c, dt):
    """Slope of gust component ``c`` at table node ``k``: central difference inside, 0 at the end nodes."""
    n = gtab.shape[0]
    if k <= 0 or k >= n - 1:
        return 0.0
    return (gtab[k + 1, c] - gtab[k - 1, c]) / (2.0 * dt)


@no_alloc
def gust_and_rate(gtab, t, scale):
    """Turbulence gust (north, east, down) in m/s and its time derivative in m/s2 at time ``t``.

    The (time, n, e, d) table is interpolated by the cubic Hermite spline through its nodes with
    central-difference slopes (Catmull-Rom; slopes 0 at the first and last node, beyond which the end
    value holds), so the gust is continuous with a continuous rate, and the rate returned is the exact
    derivative of the gust returned. The rate is that of the band-limited series the table holds (the
    Dryden filter's own derivative is white noise): finer tables give rougher rates.

    Returns
    -------
    tuple of float
        (gust north, east, down in m/s, their rates in m/s2): a tuple, so the rhs allocates nothing.
    """
    n = gtab.shape[0]
    if n < 2 or scale == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dt = gtab[1, 0] - gtab[0, 0]
    x = (t - gtab[0, 0]) / dt
    if x <= 0.0 or x >= n - 1:
        k = 0 if x <= 0.0 else n - 1
        return scale * gtab[k, 1], scale * gtab[k, 2], scale * gtab[k, 3], 0.0, 0.0, 0.0
    i = int(x)
    if i > n - 2:
        i = n - 2
    s = x - i
    h00, h10, h01, h11 = hermite_basis(s)
    d00, d10, d01, d11 = hermite_basis_slope(s)
    d00 /= dt  # the value terms' slopes per second; the slope terms' are already per second
    d01 /= dt
    gn, rn = _hermite_component(gtab, i, 1, dt, h00, h10, h01, h11, d00, d10, d01, d11)
    ge, re = _hermite_component(gtab, i, 2, dt, h00, h10, h01, h11, d00, d10, d01, d11)
    gd, rd = _hermite_component(gtab, i, 3, dt, h00, h10, h01, h11, d00, d10, d01, d11)
    return scale * gn, scale * ge, scale * gd, scale * rn, scale * re, scale * rd


@no_alloc
def _hermite_component(gtab, i, c, dt, h00, h10, h01, h11, d00, d10, d01, d11):
    """Value (m/s) and rate (m/s2) of gust column ``c`` on table interval [i, i + 1] from the Hermite
    basis weights and their slopes per second (a pair of floats: no array per rhs evaluation)."""
    g0 = gtab[i, c]
    g1 = gtab[i + 1, c]
    m0 = _node_slope(gtab, i, c, dt)
    m1 = _node_slope(gtab, i + 1, c, dt)
    return (h00 * g0 + h10 * dt * m0 + h01 * g1 + h11 * dt * m1,
            d00 * g0 + d10 * m0 + d01 * g1 + d11 * m1)


@no_alloc
def gust(gtab, t, scale):
    """Turbulence gust (north, east, down), m/s, at time ``t`` from a (time, n, e, d) table
    (the spline of :func:`gust_and_rate`)."""
    g = gust_and_rate(gtab, t, scale)
    return g[0], g[1], g[2]


@no_alloc
def wind_ned(model, par, tab, gtab, z, t):
    """Total wind (north, east, down) in m/s at altitude ``z`` and time ``t``: mean wind, vertical air
    motion (:func:`vertical_wind`) and gusts."""
    wn, we = mean_wind(model, par, tab, z)
    gn, ge, gd = gust(gtab, t, par[L.G_TURB_SCALE])
    up, _ = vertical_wind(par, z)
    return wn + gn, we + ge, gd - up


def dryden_gusts(sigma_mps: float, length_m: float, airspeed_mps: float, duration_s: float, seed: int,
                 dt_s: float = 0.1) -> np.ndarray:
    """Dryden turbulence as a (time, north, east, down) table.

    Each component is white noise shaped by the first-order Dryden filter
    H(s) = sigma sqrt(2 L / (pi V)) / (1 + (L/V) s) (MIL-F-8785C, longitudinal form, used for all
    three axes here), discretised exactly (zero-order hold of an Ornstein-Uhlenbeck process), so the
    gust variance is sigma^2 and its correlation time L/V.

    Parameters
    ----------
    sigma_mps : float
        Gust standard deviation, m/s.
    length_m : float
        Turbulence length scale, m.
    airspeed_mps : float
        Speed at which the vehicle crosses the frozen turbulence field (its descent rate), m/s.
    duration_s : float
        Length of the series, s.
    seed : int
        Seed of the numpy Generator.
    dt_s : float
        Time step of the table, s.
    """
    from scipy.signal import lfilter

    n = int(math.ceil(duration_s / dt_s)) + 2
    rng = np.random.default_rng(seed)
    tau = length_m / max(airspeed_mps, 0.1)
    a = math.exp(-dt_s / tau)
    b = sigma_mps * math.sqrt(1.0 - a * a)
    out = np.empty((n, 4))
    out[:, 0] = np.arange(n) * dt_s
    g0 = rng.standard_normal(3) * sigma_mps
    noise = rng.standard_normal((n, 3))
    # g[k] = a g[k-1] + b noise[k-1], g[0] = g0: the AR(1) recursion as one linear filter
    drive = np.vstack([g0[None, :], b * noise[:-1]])
    out[:, 1:] = lfilter([1.0], [1.0, -a], drive, axis=0)
    return out
