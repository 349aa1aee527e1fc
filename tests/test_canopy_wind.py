"""Moving air at the canopies (issue 10, item 3): gust rates on the added mass, the Froude-Krylov
option, and the wind evaluated where each canopy is.

Truth: closed-form one-axis solutions (m + A) du/dt = A dW/dt (+ rho V dW/dt), a hand calculation of
the drag on a canopy 40 m above the payload in a sheared profile, and the 6x6 Kirchhoff system with
the canopy's apparent mass moved to the centre of mass as H^T A H (numpy), not by the kernel's
transfer formulas.
"""

import math

import numpy as np
import pytest
from conftest import reference_drop
from kernel_probe import body_to_ned, evaluate, state

from airdrop.core import layout as L
from airdrop.core.wind import gust_and_rate, mean_wind, mean_wind_gradient
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, run_one

RHO_1000_M = 1.1117  # kg/m3, US Standard Atmosphere 1976, Table I, 1000 m geometric


def _skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _canopy_matrix_at_cm(a11, a33, a66, a26, l_cp):
    """6x6 apparent mass of an axisymmetric canopy at r = (-l, 0, 0), moved to C as H^T A H."""
    a = np.diag([a11, a33, a33, 0.0, a66, a66])
    a[1, 5] = a[5, 1] = a26
    a[2, 4] = a[4, 2] = -a26
    h = np.eye(6)
    h[:3, 3:] = -_skew(np.array([-l_cp, 0.0, 0.0]))  # v_c = V + Omega x r = V - r x Omega
    return h.T @ a @ h


# ----------------------------------------------------------------------------- gusts on the added mass
def _gust_ramp_body(froude_krylov=False, volume=None):
    """A 100 kg body at rest, its axis north, no gravity, a drag-free canopy with fixed apparent mass."""
    am = {"alpha11_kg": 60.0, "alpha33_kg": 30.0, "alpha66_kgm2": 50.0, "froude_krylov": froude_krylov}
    if volume is not None:
        am["enclosed_volume_m3"] = volume
    data = reference_drop(**{
        "environment.ground_altitude_m": -1.0e7,
        "environment.turbulence": {"sigma_mps": 1.0},
        "environment.gravity": {"model": "constant", "g0_mps2": 0.0},
        "release": {"altitude_m": 1000.0, "speed_mps": 0.0, "flight_path_deg": 0.0, "heading_deg": 0.0},
        "solver": {"rtol": 1e-10, "atol": 1e-10, "max_time_s": 10.0},
    })
    data["parachutes"][0]["apparent_mass"] = am
    comp = compile_scenario(validate_data(data))
    comp.p[L.chute_base(0) + L.C_CD] = 0.0  # no drag: the air acts through the added mass alone
    return comp


def _north_ramp(rate_mps2, t0=-1.0, t1=20.0, dt=0.1):
    t = np.arange(t0, t1 + 0.5 * dt, dt)
    return np.column_stack([t, rate_mps2 * t, np.zeros_like(t), np.zeros_like(t)])


@pytest.mark.parametrize("fk, volume", [(False, None), (True, 8.0), (True, None)])
def test_gust_ramp_accelerates_the_added_mass(fk, volume):
    """(m + A) du/dt = (A + rho V_enc) dW/dt along the axis: u(T) = (A + rho V) a T / (m + A)."""
    comp = _gust_ramp_body(fk, volume)
    a = 0.3  # m/s2, north gust ramp
    flight = run_one(comp, trajectory=False, gtab=_north_ramp(a))
    assert flight.status == L.STATUS_TIME_LIMIT
    y = flight.summary[L.S_STATE:L.S_STATE + L.N_STATE]
    m, added = 100.0, 60.0
    if not fk:
        v_enc = 0.0
    elif volume is not None:
        v_enc = volume
    else:  # hemisphere of the projected radius 0.65 D0 / 2 of the 25 m2 canopy
        v_enc = 2.0 / 3.0 * math.pi * (0.65 * math.sqrt(25.0 / math.pi)) ** 3
    expected = (added + RHO_1000_M * v_enc) * a * 10.0 / (m + added)
    assert y[L.Y_U] == pytest.approx(expected, rel=2e-4)  # rho to the table's 5 digits
    assert abs(y[L.Y_V]) < 1e-9 and abs(y[L.Y_W]) < 1e-9
    if fk:  # the term's size: rho V a T / (m + A), about 0.2 m/s here
        assert y[L.Y_U] - added * a * 10.0 / (m + added) == pytest.approx(RHO_1000_M * v_enc * a * 10.0 / (m + added),
                                                                           rel=2e-3)


def test_gust_rate_is_the_derivative_of_the_interpolated_gust():
    rng = np.random.default_rng(3)
    n = 60
    tab = np.column_stack([np.arange(n) * 0.1, rng.normal(size=(n, 3))])
    scale = 1.7
    for t in np.concatenate([rng.uniform(0.0, 5.9, 200), np.arange(1, n - 1) * 0.1 + 1e-9]):
        h = 1e-6
        g = np.array(gust_and_rate(tab, t, scale))
        gp = np.array(gust_and_rate(tab, t + h, scale))
        gm = np.array(gust_and_rate(tab, t - h, scale))
        assert np.allclose(g[3:], (gp[:3] - gm[:3]) / (2 * h), rtol=1e-4, atol=1e-3)
    # the spline passes through the table and its rate is continuous across a node
    k = 17
    tk = tab[k, 0]
    assert np.allclose(np.array(gust_and_rate(tab, tk, scale))[:3], scale * tab[k, 1:], atol=1e-12)
    left = np.array(gust_and_rate(tab, tk - 1e-9, scale))[3:]
    right = np.array(gust_and_rate(tab, tk + 1e-9, scale))[3:]
    assert np.allclose(left, right, atol=1e-5)
    assert np.allclose(right, scale * (tab[k + 1, 1:] - tab[k - 1, 1:]) / 0.2, atol=1e-5)


# ----------------------------------------------------------------------------- the wind where the canopy is
# east wind 0.02 1/s up to 1020 m, then 0.05 1/s: the payload at 1000 m and its canopy ~40 m above sit
# in different layers
ALTS = [0.0, 1020.0, 2000.0]
EAST = [0.0, 20.4, 20.4 + 0.05 * 980.0]


def _sheared(apparent_mass, cd_zero=False, inertia=(10.0, 20.0, 20.0)):
    data = reference_drop(**{
        "environment.wind": {"model": "profile", "altitudes_m": ALTS, "east_mps": EAST, "north_mps": [0.0] * 3},
        "environment.gravity": {"model": "constant", "g0_mps2": 0.0},
        "vehicle.inertia_kgm2": list(inertia),
    })
    data["parachutes"][0].update({"offset_m": 40.0, "apparent_mass": apparent_mass})
    comp = compile_scenario(validate_data(data))
    if cd_zero:
        comp.p[L.chute_base(0) + L.C_CD] = 0.0
    return comp


def _canopy_point(r_bn, v_ned, omega, l_cp, alt_c):
    """Altitude, NED velocity and wind (NED) and east-wind gradient at the canopy point."""
    r_b = np.array([-l_cp, 0.0, 0.0])
    alt = alt_c - (r_bn @ r_b)[2]
    vel = np.asarray(v_ned) + r_bn @ np.cross(omega, r_b)
    east = np.interp(alt, ALTS, EAST)
    grad = 0.02 if alt < 1020.0 else 0.05
    return alt, vel, np.array([0.0, east, 0.0]), grad


def test_vertical_descent_hand_calculation():
    """Nose down, descending at 8 m/s and drifting east at 20 m/s with the air at the payload: the
    canopy 40 m up sits in 21.4 m/s air, so it is dragged east by 1/2 rho |c| CdS * 1.4 m/s (126 N)."""
    comp = _sheared({"model": "none"})
    y = state(1000.0, [0.0, 20.0, 8.0], [0.0, 0.0, 0.0], 0.0, -90.0)
    dy, aux = evaluate(comp, y)
    rho = RHO_1000_M  # the model takes the density at the centre of mass
    c = np.array([0.0, 20.0 - (20.4 + 0.05 * 20.0), 8.0])  # NED velocity of the canopy relative to its air
    f = -0.5 * rho * np.linalg.norm(c) * 0.8 * 25.0 * c  # N, NED
    assert f[1] == pytest.approx(0.5 * 1.1117 * math.hypot(1.4, 8.0) * 20.0 * 1.4, rel=1e-12)  # 126.4 N east
    r = body_to_ned(0.0, -90.0, 0.0)
    acc = r @ dy[L.Y_U:L.Y_W + 1]
    assert np.allclose(100.0 * acc, f, rtol=2e-4, atol=1e-6)
    # its moment about C: the canopy is at 40 m behind along -x
    mom = np.cross([-40.0, 0.0, 0.0], r.T @ f)
    assert np.allclose(dy[L.Y_P:L.Y_R + 1] * np.array([10.0, 20.0, 20.0]), mom, rtol=2e-4, atol=1e-6)
    assert aux[L.A_FORCE] == pytest.approx(np.linalg.norm(f), rel=2e-4)


def test_canopy_drag_uses_the_wind_at_the_canopy():
    comp = _sheared({"model": "none"})
    att = (10.0, -75.0, 5.0)
    omega = np.array([0.05, 0.1, -0.08])
    v_ned = np.array([1.0, 19.0, 8.0])
    y = state(1000.0, v_ned, omega, *att)
    dy, _ = evaluate(comp, y)
    r = body_to_ned(*att)
    _, vel_c, w_c, _ = _canopy_point(r, v_ned, omega, 40.0, 1000.0)
    rho = RHO_1000_M
    c_b = r.T @ (vel_c - w_c)
    f = -0.5 * rho * np.linalg.norm(c_b) * 20.0 * c_b
    m, inertia = 100.0, np.array([10.0, 20.0, 20.0])
    v_b = r.T @ v_ned
    dv = (f - np.cross(omega, m * v_b)) / m
    mom = np.cross([-40.0, 0.0, 0.0], f) - np.cross(omega, inertia * omega)
    dw = mom / inertia
    assert np.allclose(dy[L.Y_U:L.Y_W + 1], dv, rtol=3e-4, atol=1e-9)
    assert np.allclose(dy[L.Y_P:L.Y_R + 1], dw, rtol=3e-4, atol=1e-9)


def test_added_mass_feels_the_wind_rate_at_the_canopy():
    """Full 6x6 Kirchhoff balance for a rotating body whose canopy climbs through the 0.05 1/s layer."""
    a11, a33, a66, a26, l_cp = 40.0, 25.0, 60.0, 15.0, 40.0
    inertia = np.array([12.0, 30.0, 28.0])
    comp = _sheared({"alpha11_kg": a11, "alpha33_kg": a33, "alpha66_kgm2": a66, "alpha26_kgm": a26}, cd_zero=True,
                    inertia=tuple(inertia))
    att = (10.0, -80.0, 5.0)
    omega = np.array([0.05, 0.1, -0.08])
    v_ned = np.array([1.0, 19.0, 8.0])
    y = state(1000.0, v_ned, omega, *att)
    dy, _ = evaluate(comp, y)
    r = body_to_ned(*att)
    alt_c, vel_c, w_c, grad = _canopy_point(r, v_ned, omega, l_cp, 1000.0)
    assert alt_c > 1021.0 and grad == 0.05
    dw_ned = np.array([0.0, grad * (-vel_c[2]), 0.0])  # dW/dt following the canopy: gradient x its climb rate
    w_b = r.T @ w_c
    dw_b = -np.cross(omega, w_b) + r.T @ dw_ned
    v_b = r.T @ v_ned
    nu_r = np.concatenate([v_b - w_b, omega])
    a_c = _canopy_matrix_at_cm(a11, a33, a66, a26, l_cp)
    fluid = a_c @ nu_r
    m = 100.0
    p_tot = m * v_b + fluid[:3]
    l_tot = inertia * omega + fluid[3:]
    wind_term = a_c @ np.concatenate([dw_b, np.zeros(3)])
    rhs = np.concatenate([-np.cross(omega, p_tot), -np.cross(omega, l_tot) - np.cross(v_b - w_b, fluid[:3])]) + wind_term
    dnu = np.linalg.solve(np.diag([m, m, m, *inertia]) + a_c, rhs)
    assert np.allclose(dy[L.Y_U:L.Y_R + 1], dnu, rtol=1e-9, atol=1e-12)
    # the same body with the wind rate of the payload's layer (0.02 1/s) would differ visibly
    dnu_wrong = np.linalg.solve(np.diag([m, m, m, *inertia]) + a_c,
                                rhs - wind_term + a_c @ np.concatenate([-np.cross(omega, w_b) + r.T @ (dw_ned * 0.4),
                                                                        np.zeros(3)]))
    assert np.max(np.abs(dnu_wrong - dnu)) > 1e-3


def test_instant_opening_impulse_uses_the_wind_at_the_canopy():
    """The fluid an instant opening sets moving is the air at the canopy: in a shear (0 m/s at the payload,
    20 m/s at the canopy 5 m above it) the impulse balance gives the payload the sideways velocity of a
    uniform 20 m/s wind, not the none of the calm air at its centre of mass (the same velocity over the
    ground before the event in all three: the release state). Read on the trajectory row at the event, which
    is right-continuous (after the impulse)."""
    def after(wind):
        data = reference_drop()
        data["environment"]["wind"] = wind
        data["solver"] = {"max_time_s": 0.2}
        comp = compile_scenario(validate_data(data))
        f = run_one(comp)
        assert f.traj[1, L.T_TIME] == 0.0
        return f.traj[1, L.TRAJ_COLUMNS.index("v_east_mps")]

    shear = after({"model": "profile", "altitudes_m": [3000.0, 3005.0], "east_mps": [0.0, 20.0],
                           "north_mps": [0.0, 0.0]})
    at_canopy = after({"model": "constant", "speed_mps": 20.0, "from_deg": 270.0})  # blowing toward east
    at_cm = after({"model": "none"})
    assert at_cm == 0.0
    assert at_canopy > 0.05  # the canopy's lateral air mass drags the payload along (k33 = 0.5)
    assert shear == pytest.approx(at_canopy, rel=1e-9)


@pytest.mark.parametrize("wind", [
    {"model": "constant", "speed_mps": 7.0, "from_deg": 250.0, "shear_mps_per_km": 3.0},
    {"model": "power_law", "speed_mps": 6.0, "from_deg": 300.0, "reference_height_m": 10.0, "exponent": 0.2},
    {"model": "log", "speed_mps": 6.0, "from_deg": 30.0, "reference_height_m": 10.0, "roughness_m": 0.1},
    {"model": "profile", "altitudes_m": [0.0, 700.0, 2100.0], "east_mps": [1.0, 8.0, -3.0],
     "north_mps": [-2.0, 4.0, 5.0]},
    {"model": "table", "file": "wind.csv", "scale": 1.5},
])
def test_mean_wind_gradient_is_the_slope_of_the_wind(wind, tmp_path):
    """The canopy's wind rate uses d(wind)/dz from the law itself: it must be the slope of the mean wind
    (a central difference of the values), inside pieces and over the smooth laws."""
    (tmp_path / "wind.csv").write_text("altitude_m,east_mps,north_mps\n0,2,-1\n400,5,0\n1300,9,3\n3000,14,6\n")
    data = reference_drop()
    data["environment"]["ground_altitude_m"] = 50.0
    data["environment"]["wind"] = wind
    comp = compile_scenario(validate_data(data), tmp_path)
    for z in (80.0, 230.0, 555.0, 1010.0, 1900.0, 2600.0, 3500.0):
        _, _, gn, ge = mean_wind_gradient(comp.wmodel, comp.p, comp.wtab, z)
        h = 1e-3
        (n1, e1), (n0, e0) = (mean_wind(comp.wmodel, comp.p, comp.wtab, z + s * h) for s in (1, -1))
        assert gn == pytest.approx((n1 - n0) / (2 * h), rel=1e-6, abs=1e-9)
        assert ge == pytest.approx((e1 - e0) / (2 * h), rel=1e-6, abs=1e-9)
        assert math.hypot(gn, ge) > 0.0 or wind["model"] in ("table", "profile") and z > 2100.0
