"""Kirchhoff's equations with apparent mass conserve energy and impulses when nothing acts.

With no external force and no moment, in still air, with constant apparent mass, the exact
solution keeps T = 1/2 nu^T M nu, the inertial linear impulse and the inertial angular impulse
about a fixed point (Lamb, Hydrodynamics, art. 124). This checks the derivation of the component
equations (the paper's eq. 3 is garbled) independently of any reference output.
"""

import numpy as np
import pytest
from conftest import reference_drop

from airdrop.core import layout as L
from airdrop.core.dynamics import dcm, energy_and_impulses
from airdrop.core.integrator import initial_state
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, run_one


def _free_body(alpha26):
    data = reference_drop()
    data["parachutes"][0]["apparent_mass"] = {"alpha11_kg": 40.0, "alpha33_kg": 25.0, "alpha66_kgm2": 60.0,
                                              "alpha26_kgm": alpha26}
    data["environment"]["ground_altitude_m"] = -1.0e7
    data["release"].update({"speed_mps": 12.0, "flight_path_deg": 20.0, "heading_deg": 35.0,
                            "attitude": {"pitch_deg": 50.0, "yaw_deg": 10.0, "roll_deg": -30.0},
                            "rates_dps": [40.0, -25.0, 60.0]})
    data["vehicle"]["inertia_kgm2"] = [8.0, 30.0, 30.0]
    data["solver"] = {"rtol": 1e-12, "atol": 1e-12, "max_time_s": 100.0, "max_step_s": 0.5}
    comp = compile_scenario(validate_data(data))
    b = L.N_GLOBAL
    comp.p[b + L.C_CD] = 0.0  # canopy without drag: apparent mass only
    comp.p[L.G_GRAVITY] = 0.0
    comp.p[L.G_CD] = 0.0
    return comp


def _invariants(comp, y):
    chutes = comp.p[L.N_GLOBAL:L.N_GLOBAL + L.N_CHUTE].reshape(1, L.N_CHUTE)
    cs = np.zeros((1, L.N_CS))
    cs[0, L.CS_DEPLOYED] = 1.0
    cs[0, L.CS_FROM] = cs[0, L.CS_TO] = 1.0
    rt = np.array([comp.p[L.G_MASS], comp.p[L.G_IXX], comp.p[L.G_IYY], comp.p[L.G_IZZ]])
    t, pb, lb = energy_and_impulses(y, chutes, cs, rt, 0.0, 1.0)
    r = dcm(y[9:13] / np.linalg.norm(y[9:13]))
    p_inertial = r @ pb
    l_inertial = r @ lb + np.cross(y[0:3], p_inertial)
    return t, pb, lb, p_inertial, l_inertial


@pytest.mark.parametrize("alpha26", [0.0, 35.0])
def test_energy_and_impulses_are_constant_over_100_s(alpha26):
    comp = _free_body(alpha26)
    flight = run_one(comp, trajectory=False)
    assert flight.status == L.STATUS_TIME_LIMIT
    assert flight.summary[L.S_LAST_TIME] == pytest.approx(100.0)
    y0 = initial_state(comp.p)
    y1 = flight.summary[L.S_STATE:L.S_STATE + 13]
    t0, pb0, lb0, pi0, li0 = _invariants(comp, y0)
    t1, pb1, lb1, pi1, li1 = _invariants(comp, y1)
    # the body really tumbles: the attitude and body-axis impulses changed a lot
    assert np.linalg.norm(pb1 - pb0) > 0.1 * np.linalg.norm(pb0)
    assert abs(t1 - t0) / t0 < 1e-8
    assert abs(np.linalg.norm(pb1) - np.linalg.norm(pb0)) / np.linalg.norm(pb0) < 1e-8
    assert abs(np.dot(pb1, lb1) - np.dot(pb0, lb0)) / (np.linalg.norm(pb0) * np.linalg.norm(lb0)) < 1e-8
    assert np.linalg.norm(pi1 - pi0) / np.linalg.norm(pi0) < 1e-8
    assert np.linalg.norm(li1 - li0) / np.linalg.norm(li0) < 1e-8
