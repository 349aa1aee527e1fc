"""Separation mass properties (issue 10, item 5).

Truth: the original body is built in the test as two rigid parts (the remaining body, mass m1 and
inertia I1 about its own centre of mass at dr from the old one, and the shed part m2, I2 at
d2 = -m1 dr / m2), the release inertia by the parallel-axis theorem. After the kernel's separation
the remaining body's new centre of mass must move with V + Omega x dr (rigid-body kinematics,
computed in NED with scipy's rotations), and the momenta of the two parts must add up to the
original body's: the shed part carries its own momentum away.
"""

import numpy as np
import pytest
from conftest import reference_drop
from kernel_probe import body_to_ned, kernel_arrays, state

from airdrop.core import layout as L
from airdrop.core.sequence import apply_actions, shift_centre_of_mass
from airdrop.errors import InputError
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, run_one

M1, M2 = 4500.0, 1000.0
I1 = np.array([600.0, 11000.0, 11500.0])
I2 = np.array([80.0, 900.0, 950.0])
DX = -0.5  # the nose leaves: the remaining centre of mass moves aft
D2 = -M1 * DX / M2  # the shed part's centre of mass, from the old one
I0 = I1 + I2 + np.array([0.0, 1.0, 1.0]) * (M1 * DX ** 2 + M2 * D2 ** 2)


def _scenario(separation=True, jettison=0.0):
    data = reference_drop(**{"vehicle.mass_kg": M1 + M2, "vehicle.inertia_kgm2": I0.tolist()})
    data["parachutes"][0]["offset_m"] = 30.0
    data["sequence"].append({"name": "sep", "when": {"time_s": 5.0}, "jettison_kg": jettison})
    if separation:
        data["sequence"][1]["separation"] = {"mass_kg": M1, "inertia_kgm2": I1.tolist(), "cm_shift_m": DX}
    return compile_scenario(validate_data(data))


def _separate(comp, y):
    par, chutes, cs, rt, _ = kernel_arrays(comp)
    y = y.copy()
    apply_actions(1, 5.0, par, chutes, cs, rt, comp.deploy, comp.release, comp.n_chutes)
    shift_centre_of_mass(1, y, par, chutes, rt, comp.n_chutes)
    return y, chutes, rt


ATT = (25.0, -60.0, 15.0)
OMEGA = np.array([0.4, -0.3, 0.25])
V_NED = np.array([3.0, -2.0, 30.0])


def test_new_centre_of_mass_moves_with_v_plus_omega_x_dr():
    comp = _scenario()
    y0 = state(1500.0, V_NED, OMEGA, *ATT)
    y1, chutes, rt = _separate(comp, y0)
    r = body_to_ned(*ATT)
    dr_ned = r @ np.array([DX, 0.0, 0.0])
    omega_ned = r @ OMEGA
    assert np.allclose(r @ y1[L.Y_U:L.Y_W + 1], V_NED + np.cross(omega_ned, dr_ned), rtol=0, atol=1e-12)
    assert np.allclose(y1[L.Y_NORTH:L.Y_DOWN + 1], y0[L.Y_NORTH:L.Y_DOWN + 1] + dr_ned, rtol=0, atol=1e-12)
    assert np.array_equal(y1[L.Y_P:], y0[L.Y_P:])  # rotation and attitude unchanged
    assert rt[L.RT_MASS] == M1 and np.array_equal(rt[L.RT_IXX:L.RT_IZZ + 1], I1) and rt[L.RT_CM_X] == DX
    assert chutes[0, L.C_OFFSET] == pytest.approx(30.0 + DX)  # the canopy stays put on the body


def test_momenta_of_the_two_parts_add_up_to_the_original():
    comp = _scenario()
    y0 = state(1500.0, V_NED, OMEGA, *ATT)
    y1, _, rt = _separate(comp, y0)
    v0 = y0[L.Y_U:L.Y_W + 1]
    v1 = y1[L.Y_U:L.Y_W + 1]
    dr = np.array([DX, 0.0, 0.0])
    d2 = np.array([D2, 0.0, 0.0])
    v2 = v0 + np.cross(OMEGA, d2)  # the shed part keeps the velocity of its own centre of mass
    assert np.allclose(M1 * v1 + M2 * v2, (M1 + M2) * v0, rtol=1e-13, atol=1e-9)
    # angular momentum about the old centre of mass (body axes): I0 Omega before, the parts' sum after
    inertia1 = rt[L.RT_IXX:L.RT_IZZ + 1]
    h_after = inertia1 * OMEGA + M1 * np.cross(dr, v1) + I2 * OMEGA + M2 * np.cross(d2, v2)
    assert np.allclose(h_after, I0 * OMEGA, rtol=1e-12, atol=1e-8)
    # about its own new centre of mass the remaining body carries I1 Omega
    assert np.allclose(inertia1 * y1[L.Y_P:L.Y_R + 1], I1 * OMEGA, rtol=0, atol=1e-12)


def test_jettison_alone_keeps_todays_behaviour():
    comp = _scenario(separation=False, jettison=M2)
    y0 = state(1500.0, V_NED, OMEGA, *ATT)
    y1, chutes, rt = _separate(comp, y0)
    assert np.array_equal(y1, y0)
    assert rt[L.RT_MASS] == M1
    assert np.allclose(rt[L.RT_IXX:L.RT_IZZ + 1], I0 * M1 / (M1 + M2), rtol=1e-15)
    assert chutes[0, L.C_OFFSET] == 30.0 and rt[L.RT_CM_X] == 0.0


def _with_shift(dx):
    comp = _scenario()
    comp.p[comp.index["sequence.sep.separation.cm_shift_m"]] = dx
    return comp


def test_flight_with_a_separation_lands_and_its_state_jumps_by_dr():
    shifted = run_one(_with_shift(DX))
    plain = run_one(_with_shift(0.0))
    assert shifted.ok and plain.ok
    # identical flights up to the event; just after it the tracked point is dr further along the axis
    ev_s, ev_p = shifted.events[1], plain.events[1]
    assert ev_s[L.R_TIME] == ev_p[L.R_TIME] == 5.0
    assert ev_s[L.R_MASS] == M1
    traj = plain.traj
    row = traj[np.flatnonzero(np.isclose(traj[:, L.T_TIME], 5.0, atol=1e-9))[-1]]
    pitch = np.radians(row[L.T_PITCH])  # nose down under the canopy
    assert ev_s[L.R_ALT] - ev_p[L.R_ALT] == pytest.approx(DX * np.sin(pitch), rel=1e-6, abs=1e-9)
    assert ev_s[L.R_NORTH] - ev_p[L.R_NORTH] == pytest.approx(DX * np.cos(pitch), abs=1e-6)


def test_separation_and_jettison_are_exclusive_and_checked():
    data = reference_drop()
    data["sequence"].append({"name": "sep", "when": {"time_s": 5.0}, "jettison_kg": 10.0,
                             "separation": {"mass_kg": 90.0, "inertia_kgm2": [9, 18, 18]}})
    with pytest.raises(InputError, match="not both"):
        validate_data(data)
    data["sequence"][1].pop("jettison_kg")
    data["sequence"][1]["separation"]["mass_kg"] = 150.0
    with pytest.raises(InputError, match=r"separation.mass_kg: 150.0 kg is not less than vehicle.mass_kg"):
        compile_scenario(validate_data(data))
    data["sequence"][1]["separation"] = {"mass_kg": 90.0}
    with pytest.raises(InputError, match="inertia_kgm2"):
        validate_data(data)
