"""The pitot probe (issue 10, item 4): position on the body, Omega x r, and the recovery laws.

Truth: the probe's air-relative velocity V_r + Omega x r_p and its angle of attack computed with
numpy, each law written out from its definition, and hand values (cos^2 60 deg = 1/4; the flat law
with alpha0 = 20 deg reads half the dynamic pressure at 55 deg).
"""

import math

import numpy as np
import pytest
from conftest import reference_drop
from kernel_probe import evaluate, state

from airdrop.core import layout as L
from airdrop.errors import InputError
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario

TABLE = {"alpha_deg": [0.0, 20.0, 30.0, 50.0, 90.0], "ratio": [1.0, 1.0, 0.9, 0.5, 0.0]}


def _body(pitot=None):
    data = reference_drop(**{"environment.gravity": {"model": "constant", "g0_mps2": 0.0}})
    if pitot is not None:
        data["vehicle"]["pitot"] = pitot
    return compile_scenario(validate_data(data))


def _reading(comp, v_body, omega):
    """Kernel pitot reading and the density it used (from qbar at C), at a nose-down state in still air."""
    from scipy.spatial.transform import Rotation

    r = Rotation.from_euler("ZYX", [0.0, -90.0, 0.0], degrees=True).as_matrix()
    y = state(2000.0, r @ np.asarray(v_body, float), omega, 0.0, -90.0)
    _, aux = evaluate(comp, y)
    rho = 2.0 * aux[L.A_QBAR] / float(np.dot(v_body, v_body))
    return aux[L.A_PITOT], rho


def _law(name, alpha_deg, alpha0=20.0):
    if name == "table":
        return float(np.interp(alpha_deg, TABLE["alpha_deg"], TABLE["ratio"]))
    if alpha_deg >= 90.0:
        return 0.0
    if name == "cos2":
        return math.cos(math.radians(alpha_deg)) ** 2
    if alpha_deg <= alpha0:
        return 1.0
    return math.cos(math.radians(90.0 * (alpha_deg - alpha0) / (90.0 - alpha0))) ** 2


def test_default_probe_is_the_axial_dynamic_pressure_at_the_centre_of_mass():
    comp = _body()
    for v in ([30.0, 4.0, -3.0], [-5.0, 2.0, 1.0], [10.0, 0.0, 17.320508075688775]):
        reading, rho = _reading(comp, v, [0.3, -0.2, 0.1])  # rates do not matter at r_p = 0
        assert reading == pytest.approx(0.5 * rho * max(v[0], 0.0) ** 2, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("law, expected_ratio", [("cos2", 0.25), ("flat_then_cos2", math.cos(math.radians(90 * 40 / 70)) ** 2),
                                                 ("table", 0.5 + 0.5 * 0.0)])
def test_hand_values_at_60_deg(law, expected_ratio):
    pitot = {"recovery": law} | (TABLE if law == "table" else {})
    comp = _body(pitot)
    v = [10.0, 0.0, 10.0 * math.sqrt(3.0)]  # alpha 60 deg
    reading, rho = _reading(comp, v, [0.0, 0.0, 0.0])
    q = 0.5 * rho * 400.0
    if law == "table":
        expected_ratio = 0.5 + (0.0 - 0.5) * (60.0 - 50.0) / 40.0  # between (50, 0.5) and (90, 0)
    assert reading == pytest.approx(q * expected_ratio, rel=1e-12)


def test_flat_law_reads_half_at_55_deg():
    comp = _body({"recovery": "flat_then_cos2", "alpha0_deg": 20.0})
    a = math.radians(55.0)
    v = [20.0 * math.cos(a), 0.0, 20.0 * math.sin(a)]
    reading, rho = _reading(comp, v, [0.0, 0.0, 0.0])
    assert reading == pytest.approx(0.5 * 0.5 * rho * 400.0, rel=1e-12)  # cos^2 45 deg
    v = [20.0 * math.cos(math.radians(15.0)), 20.0 * math.sin(math.radians(15.0)), 0.0]
    reading, rho = _reading(comp, v, [0.0, 0.0, 0.0])
    assert reading == pytest.approx(0.5 * rho * 400.0, rel=1e-12)  # full pressure inside alpha0


@pytest.mark.parametrize("law", ["cos2", "flat_then_cos2", "table"])
def test_probe_off_the_centre_of_mass_sees_omega_x_r(law):
    r_p = np.array([3.0, 0.4, -0.25])
    pitot = {"recovery": law, "position_m": r_p.tolist(), "alpha0_deg": 20.0} | (TABLE if law == "table" else {})
    comp = _body(pitot)
    rng = np.random.default_rng(11)
    for _ in range(20):
        v = np.array([rng.uniform(5, 40), rng.uniform(-15, 15), rng.uniform(-15, 15)])
        omega = rng.uniform(-2.0, 2.0, 3)
        reading, rho = _reading(comp, v, omega)
        vp = v + np.cross(omega, r_p)
        alpha = math.degrees(math.acos(vp[0] / np.linalg.norm(vp)))
        assert reading == pytest.approx(0.5 * rho * vp @ vp * _law(law, alpha), rel=1e-9, abs=1e-9)


def test_nose_probe_with_pitch_rate_hand_value():
    """3 m ahead of C, 30 m/s axial, pitch rate 2 rad/s: v_p = (30, 0, -6), alpha 11.3 deg."""
    comp = _body({"recovery": "flat_then_cos2", "alpha0_deg": 20.0, "position_m": [3.0, 0.0, 0.0]})
    reading, rho = _reading(comp, [30.0, 0.0, 0.0], [0.0, 2.0, 0.0])
    assert reading == pytest.approx(0.5 * rho * (900.0 + 36.0), rel=1e-12)
    comp = _body({"position_m": [3.0, 0.0, 0.0]})
    reading, rho = _reading(comp, [30.0, 0.0, 0.0], [0.0, 2.0, 0.0])
    assert reading == pytest.approx(0.5 * rho * 900.0, rel=1e-12)


@pytest.mark.parametrize("pitot, message", [
    ({"recovery": "table", "alpha_deg": [0, 30]}, "needs alpha_deg and ratio"),
    ({"recovery": "table", "alpha_deg": [0, 30, 20], "ratio": [1, 0.9, 0.5]}, "strictly increasing"),
    ({"recovery": "cos2", "ratio": [1.0]}, "belong to recovery: table"),
    ({"recovery": "flat_then_cos2", "alpha0_deg": 95}, "alpha0_deg"),
])
def test_bad_probe_is_named(pitot, message):
    data = reference_drop()
    data["vehicle"]["pitot"] = pitot
    with pytest.raises(InputError, match=message):
        validate_data(data)
