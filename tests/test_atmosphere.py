"""US Standard Atmosphere 1976 against the published tables, and the hot/cold-day law against an
independent hydrostatic integration."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from airdrop.core.atmosphere import R_EARTH, air, air_gradient, humidity_fill, table_state, us76_state


def geometric(h_geopotential_m):
    return R_EARTH * h_geopotential_m / (R_EARTH - h_geopotential_m)


# U.S. Standard Atmosphere 1976, Table 4 (layer bases, geopotential) and Table I (rho)
@pytest.mark.parametrize(
    "h_m, t_k, p_pa",
    [(0, 288.15, 101325.0), (11000, 216.65, 22632.06), (20000, 216.65, 5474.889), (32000, 228.65, 868.0187),
     (47000, 270.65, 110.9063), (51000, 270.65, 66.93887), (71000, 214.65, 3.956420)],
)
def test_layer_bases(h_m, t_k, p_pa):
    rho, p, t, _ = air(us76_state(0.0), geometric(h_m), 1.0)
    assert t == pytest.approx(t_k, abs=1e-6)
    assert p == pytest.approx(p_pa, rel=2e-6)


def test_density_at_11km_geopotential():
    rho, *_ = air(us76_state(0.0), geometric(11000.0), 1.0)
    assert rho == pytest.approx(0.36392, abs=5e-6)


@pytest.mark.parametrize("z_m, rho_ref", [(0.0, 1.2250), (1000.0, 1.1117), (5000.0, 0.73643), (10000.0, 0.41351),
                                          (30000.0, 1.8410e-2), (80000.0, 1.8458e-5)])
def test_density_geometric_table(z_m, rho_ref):
    # Table I of the standard (geometric altitude); 80 km differs by the molecular-weight term (<0.1 %)
    rho, *_ = air(us76_state(0.0), z_m, 1.0)
    assert rho == pytest.approx(rho_ref, rel=1e-3)


def test_speed_of_sound_sea_level():
    *_, a = air(us76_state(0.0), 0.0, 1.0)
    assert a == pytest.approx(340.294, abs=1e-3)


@pytest.mark.parametrize("offset_k", [-20.0, 15.0])
def test_temperature_offset_is_hydrostatic(offset_k):
    """dP/dH = -g0 M P / (R* (T_std(H) + dT)) from 101325 Pa, integrated numerically."""
    atm = us76_state(offset_k)
    std = us76_state(0.0)

    def dp(h, y):
        _, _, t_std, _ = air(std, geometric(h), 1.0)
        return [-9.80665 * 0.0289644 * y[0] / (8.31432 * (t_std + offset_k))]

    heights = np.array([1000.0, 5000.0, 11000.0, 15000.0, 25000.0])
    sol = solve_ivp(dp, (0.0, heights[-1]), [101325.0], t_eval=heights, rtol=1e-11, atol=1e-9, max_step=500.0)
    for h, p_ref in zip(heights, sol.y[0]):
        _, p, t, _ = air(atm, geometric(h), 1.0)
        _, _, t_std, _ = air(std, geometric(h), 1.0)
        assert t == pytest.approx(t_std + offset_k, abs=1e-9)
        assert p == pytest.approx(p_ref, rel=1e-7)


def test_table_atmosphere_interpolates_and_extends_hydrostatically():
    z = np.array([0.0, 1000.0, 2000.0])
    t = np.array([290.0, 283.5, 277.0])
    p = np.array([100000.0, 88700.0, 78500.0])
    atm = table_state(z, p, t)
    _, pm, tm, _ = air(atm, 500.0, 1.0)
    assert tm == pytest.approx(286.75)
    assert pm == pytest.approx(np.sqrt(100000.0 * 88700.0), rel=1e-12)  # log-linear midpoint
    _, pa, ta, _ = air(atm, 2500.0, 1.0)
    assert ta == pytest.approx(277.0)
    assert pa == pytest.approx(78500.0 * np.exp(-9.80665 * 500.0 / (287.0531 * 277.0)), rel=1e-5)


# ----------------------------------------------------------------------------- humidity (issue 11)
def cipm2007(p_pa, t_k, rh):
    """Density of moist air by the CIPM-2007 equation (Picard, Davis, Glaser & Fujii, Metrologia 45, 149,
    2008): saturation pressure, enhancement factor and compressibility Z of the paper, 400 ppm CO2.
    Returns (rho kg/m3, saturation vapour pressure Pa)."""
    t_c = t_k - 273.15
    psv = np.exp(1.2378847e-5 * t_k ** 2 - 1.9121316e-2 * t_k + 33.93711047 - 6.3431645e3 / t_k)
    f = 1.00062 + 3.14e-8 * p_pa + 5.6e-7 * t_c ** 2
    xv = rh * f * psv / p_pa
    z = (1.0 - p_pa / t_k * (1.58123e-6 - 2.9331e-8 * t_c + 1.1043e-10 * t_c ** 2 + (5.707e-6 - 2.051e-8 * t_c) * xv
                             + (1.9898e-4 - 2.376e-6 * t_c) * xv ** 2) + (p_pa / t_k) ** 2 * (1.83e-11 - 0.765e-8 * xv ** 2))
    ma, mv, r = 28.96546e-3, 18.01528e-3, 8.314472
    return p_pa * ma / (z * r * t_k) * (1.0 - xv * (1.0 - mv / ma)), psv


def test_saturation_vapour_pressure_against_cipm2007():
    from airdrop.core.atmosphere import saturation_vapour_pressure

    for t_c in (-10.0, 0.0, 10.0, 20.0, 30.0, 35.0):
        _, psv = cipm2007(101325.0, t_c + 273.15, 0.5)
        assert saturation_vapour_pressure(t_c + 273.15) == pytest.approx(psv, rel=2e-3)


@pytest.mark.parametrize("p_pa, t_c, rh", [(101325.0, 20.0, 0.5), (101325.0, 30.0, 0.9), (95000.0, 15.0, 0.8),
                                           (80000.0, 5.0, 0.5)])
def test_moist_air_density_against_cipm2007(p_pa, t_c, rh):
    """An ideal mixture of dry air and vapour (rho = (p - e)/(R_d T) + e/(R_v T)) against CIPM-2007: the
    density to 0.06 % (the compressibility Z ~ 0.9996 and the enhancement factor are what it leaves
    out) and, sharper, the humidity term (dry minus moist density) to 2 %."""
    from airdrop.core.atmosphere import vapour_pressure_pa

    t_k = t_c + 273.15
    e = vapour_pressure_pa(np.array([t_k]), relative_humidity_pct=np.array([100.0 * rh]))
    moist = air(table_state([0.0, 1.0], [p_pa, p_pa], [t_k, t_k], [e[0], e[0]]), 0.5, 1.0)[0]
    dry = air(table_state([0.0, 1.0], [p_pa, p_pa], [t_k, t_k]), 0.5, 1.0)[0]
    ref, _ = cipm2007(p_pa, t_k, rh)
    ref_dry, _ = cipm2007(p_pa, t_k, 0.0)
    assert moist == pytest.approx(ref, rel=6e-4)
    assert dry - moist == pytest.approx(ref_dry - ref, rel=0.02)


def test_humidity_in_scenarios_table_column_scale_and_us76(tmp_path):
    """A sounding's relative humidity or dew point reaches the density; ``humidity_scale`` 0 is dry air;
    US76 with a relative humidity is moist everywhere (the humidity slot of the state is set per flight)."""
    from truth import scenario

    from airdrop.core import layout as L
    from airdrop.core.atmosphere import humidity_fill
    from airdrop.scenario import validate_data
    from airdrop.scenario.compile import compile_scenario

    t_k, p_pa = 303.15, 101325.0
    ref, psv = cipm2007(p_pa, t_k, 0.8)
    ref_dry, _ = cipm2007(p_pa, t_k, 0.0)
    # the dew point at which the vapour pressure is 80 % of saturation (inverse of the CIPM psv, numerically)
    from scipy.optimize import brentq

    td = brentq(lambda x: cipm2007(p_pa, x, 1.0)[1] - 0.8 * psv, 280.0, t_k)
    for col, val in (("relative_humidity_pct", 80.0), ("dewpoint_k", td)):
        f = tmp_path / f"{col}.csv"
        f.write_text(f"altitude_m,pressure_pa,temperature_k,{col}\n0,{p_pa},{t_k},{val}\n100,{p_pa},{t_k},{val}\n")
        for scale, want in ((1.0, ref), (0.0, ref_dry)):
            data = scenario()
            data["environment"]["atmosphere"] = {"model": "table", "file": str(f), "humidity_scale": scale}
            comp = compile_scenario(validate_data(data))
            atm = comp.atm.copy()
            humidity_fill(atm, comp.p[L.G_HUMIDITY_RH], comp.p[L.G_HUMIDITY_SCALE])
            assert air(atm, 50.0, 1.0)[0] == pytest.approx(want, rel=8e-4), (col, scale)
    data = scenario()
    data["environment"]["atmosphere"] = {"model": "us76", "relative_humidity_pct": 80.0, "temperature_offset_k": 15.0}
    comp = compile_scenario(validate_data(data))
    assert comp.index["environment.atmosphere.relative_humidity_pct"] == L.G_HUMIDITY_RH
    atm = us76_state(15.0)
    humidity_fill(atm, comp.p[L.G_HUMIDITY_RH], comp.p[L.G_HUMIDITY_SCALE])
    assert air(atm, 0.0, 1.0)[0] == pytest.approx(ref, rel=8e-4)  # 30 C at sea level, 80 %
    assert air(us76_state(15.0), 0.0, 1.0)[0] == pytest.approx(ref_dry, rel=8e-4)  # the standard is dry


def test_density_gradient_isothermal_layer_and_finite_differences():
    """d rho/dz of ``air_gradient``: in US76's isothermal layer (11-20 km geopotential) rho falls as
    exp(-g0 M0 H / (R* T)), so d rho/dz = -rho g0 M0 / (R* T) (r0 / (r0 + z))^2 exactly; elsewhere
    (lapse layers, a hot humid day, a humid sounding with its hydrostatic extensions) it matches a
    central difference of the density itself."""
    g0, m0, r_star = 9.80665, 0.0289644, 8.31432
    z = geometric(15000.0)
    rho, _, t, _, d = air_gradient(us76_state(0.0), z, 1.3)
    assert t == pytest.approx(216.65, abs=1e-9)
    assert d == pytest.approx(-rho * g0 * m0 / (r_star * t) * (R_EARTH / (R_EARTH + z)) ** 2, rel=1e-12)
    humid = us76_state(15.0)
    humidity_fill(humid, 70.0, 1.0)
    zt = np.array([-100.0, 0.0, 150.0, 400.0, 900.0, 1500.0])
    sounding = table_state(zt, [101325.0, 100100.0, 98300.0, 95400.0, 89800.0, 83500.0],
                           [299.0, 298.0, 297.1, 295.5, 292.0, 288.4], [2400.0, 2300.0, 2150.0, 1900.0, 1500.0, 1200.0])
    humidity_fill(sounding, 0.0, 0.8)
    for atm, heights in ((us76_state(0.0), [500.0, 8000.0, 25000.0, 40000.0, 60000.0]),
                         (humid, [300.0, 5000.0, 9000.0]), (sounding, [-500.0, 75.0, 1000.0, 2500.0])):
        for zz in heights:
            h = 0.05
            numeric = (air(atm, zz + h, 1.0)[0] - air(atm, zz - h, 1.0)[0]) / (2 * h)
            assert air_gradient(atm, zz, 1.0)[4] == pytest.approx(numeric, rel=1e-5)
