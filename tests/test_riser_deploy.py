"""A packed elastic canopy rides with the payload until its deploy event (core/riser_events.take_out).

Truth:
- the two-part split built here: the payload M with the pack, a point mass m_c at its attachment point
  l_a behind the centre of mass; after the event the rest (M - m_c, its own centre of mass, inertia by the
  parallel-axis theorem) and the pack (ejected backwards at v_ej from the attachment point's velocity)
  carry the linear and angular momentum the payload had;
- in a flight: a drag-free free fall (constant gravity, no payload drag, no pack drag) keeps the total
  momentum M (v0 + g t) whatever happens inside it, the deployment included;
- before the event the flight is the rigid-riser flight of the same vehicle (mass included).
"""

import numpy as np
import pytest
from conftest import reference_drop
from kernel_probe import body_to_ned, kernel_arrays, state
from scipy.spatial.transform import Rotation

from airdrop.core import layout as L
from airdrop.core.riser_events import on_deploy, separation_frame
from airdrop.errors import InputError
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, run_one

G0 = 9.80665
M, M_C, LA, L0, V_EJ = 100.0, 2.0, 1.5, 3.5, 5.0
INERTIA = np.array([10.0, 20.0, 21.0])
ATT = (25.0, -60.0, 15.0)
OMEGA = np.array([0.4, -0.3, 0.25])
V_NED = np.array([3.0, -2.0, 30.0])


def scenario(**changes):
    data = reference_drop(**{"vehicle.mass_kg": M, "vehicle.inertia_kgm2": INERTIA.tolist()})
    data["environment"]["gravity"] = {"model": "constant"}
    data["parachutes"][0]["riser"] = {"model": "elastic", "canopy_mass_kg": M_C, "length_m": L0, "attach_offset_m": LA,
                                      "stiffness_n_per_m": 4e4, "ejection_speed_mps": V_EJ, "pack_drag_area_m2": 0.0}
    data["sequence"][0]["when"] = {"time_s": 0.5}
    data["solver"] = {"rtol": 1e-10, "atol": 1e-10}
    for key, value in changes.items():
        data[key] = value
    return data


def _deploy(comp, y13):
    par, chutes, cs, rt, _ = kernel_arrays(comp)
    y = np.zeros(L.N_STATE + L.N_RISER_STATE)
    y[:L.N_STATE] = y13
    cs_before = cs.copy()
    cs_before[:, L.CS_DEPLOYED] = 0.0
    on_deploy(0, 0.5, y, chutes, cs, cs_before, rt)
    return y, chutes, cs, cs_before, rt


def test_deploy_splits_the_payload_and_keeps_its_momenta():
    comp = compile_scenario(validate_data(scenario()))
    y0 = state(1500.0, V_NED, OMEGA, *ATT)
    y1, chutes, _, _, rt = _deploy(comp, y0)
    r = body_to_ned(*ATT)
    x_hat = r[:, 0]
    b = L.N_STATE
    m_rest = M - M_C
    dx = M_C * LA / m_rest  # the rest's centre of mass, ahead of the old one (x_rest m_rest + x_pack m_c = 0)
    # the rest about its own centre of mass: the old inertia about C less the pack's m_c l_a^2, moved to it
    i_rest = INERTIA - np.array([0.0, 1.0, 1.0]) * (M_C * LA ** 2 + m_rest * dx ** 2)
    assert rt[L.RT_MASS] == pytest.approx(m_rest, rel=1e-15)
    assert np.allclose(rt[L.RT_IXX:L.RT_IZZ + 1], i_rest, rtol=1e-13, atol=0.0)
    assert chutes[0, L.C_RISER_ATTACH] == pytest.approx(LA + dx, rel=1e-14)  # the attachment stays on the body
    # positions: the reference on the rest's centre of mass, the pack at the attachment point
    x0 = y0[L.Y_NORTH:L.Y_DOWN + 1]
    assert np.allclose(y1[L.Y_NORTH:L.Y_DOWN + 1], x0 + dx * x_hat, rtol=0.0, atol=1e-12)
    assert np.allclose(y1[b + L.RS_N:b + L.RS_D + 1], x0 - LA * x_hat, rtol=0.0, atol=1e-12)
    # the pack leaves at the attachment point's velocity less v_ej along the axis
    omega_ned = r @ OMEGA
    v_pack = y1[b + L.RS_VN:b + L.RS_VD + 1]
    assert np.allclose(v_pack, V_NED + np.cross(omega_ned, -LA * x_hat) - V_EJ * x_hat, rtol=0.0, atol=1e-12)
    v_rest = r @ y1[L.Y_U:L.Y_W + 1]
    # linear momentum, and angular momentum about the old centre of mass (NED)
    p_before = M * V_NED
    p_after = m_rest * v_rest + M_C * v_pack
    assert np.allclose(p_after, p_before, rtol=0.0, atol=1e-12 * np.linalg.norm(p_before))
    h_before = r @ (INERTIA * OMEGA)
    h_after = (r @ (rt[L.RT_IXX:L.RT_IZZ + 1] * y1[L.Y_P:L.Y_R + 1]) + m_rest * np.cross(dx * x_hat, v_rest)
               + M_C * np.cross(-LA * x_hat, v_pack))
    assert np.allclose(h_after, h_before, rtol=0.0, atol=1e-12 * np.linalg.norm(p_before) * LA)
    assert np.array_equal(y1[L.Y_P:L.Y_Q3 + 1], y0[L.Y_P:L.Y_Q3 + 1])  # rotation and attitude unchanged


def test_a_separation_that_keeps_the_body_keeps_the_flying_canopy_out():
    """A separation that gives the body with its canopies as it was (the rigid model's count) and no
    shift changes nothing: the canopy on its lines is put back for it and taken out again."""
    comp = compile_scenario(validate_data(scenario()))
    y1, chutes, cs, _, rt = _deploy(comp, state(1500.0, V_NED, OMEGA, *ATT))
    y2, ch2, rt2 = y1.copy(), chutes.copy(), rt.copy()
    separation_frame(True, y2, ch2, cs, cs, rt2)
    assert rt2[L.RT_MASS] == pytest.approx(M, rel=1e-15)
    assert np.allclose(rt2[L.RT_IXX:L.RT_IZZ + 1], INERTIA, rtol=1e-13, atol=0.0)
    separation_frame(False, y2, ch2, cs, cs, rt2)
    assert np.allclose(y2, y1, rtol=0.0, atol=1e-12) and np.allclose(rt2, rt, rtol=1e-13, atol=1e-15)
    assert ch2[0, L.C_RISER_ATTACH] == pytest.approx(chutes[0, L.C_RISER_ATTACH], rel=1e-14)


def test_free_fall_keeps_the_total_momentum_through_the_deployment():
    # a slanted release with body rates; the flight stops before line stretch (L0 / v_ej = 0.7 s after)
    rel = {"altitude_m": 3000.0, "speed_mps": 40.0, "flight_path_deg": -60.0, "heading_deg": 30.0,
           "rates_dps": [10.0, 15.0, -8.0]}
    data = scenario(release=rel)
    data["solver"]["max_time_s"] = 0.9
    comp = compile_scenario(validate_data(data))
    f = run_one(comp, trajectory=False)
    s = f.summary
    assert f.events[0, L.R_FIRED] == 1.0 and np.isnan(f.events[0, L.R_T_LS])  # deployed, lines still slack
    y = s[L.S_STATE:L.S_STATE + L.N_STATE]
    rs = s[L.S_RISER_STATE:L.S_RISER_STATE + L.N_RISER_STATE]
    q0, q1, q2, q3 = y[L.Y_Q0:L.Y_Q3 + 1]
    r = Rotation.from_quat([q1, q2, q3, q0]).as_matrix()
    t = s[L.S_LAST_TIME]
    gam, psi = np.radians(-60.0), np.radians(30.0)
    v0 = 40.0 * np.array([np.cos(gam) * np.cos(psi), np.cos(gam) * np.sin(psi), -np.sin(gam)])
    p_truth = M * (v0 + np.array([0.0, 0.0, G0 * t]))
    p = (M - M_C) * (r @ y[L.Y_U:L.Y_W + 1]) + M_C * rs[L.RS_VN:L.RS_VD + 1]
    assert np.linalg.norm(p - p_truth) < 1e-9 * np.linalg.norm(p_truth)
    assert f.events[0, L.R_MASS] == pytest.approx(M - M_C, rel=1e-15)  # the payload after the event


def test_before_the_deploy_event_the_flight_is_the_rigid_riser_flight():
    """Same vehicle (mass, inertia), a payload with drag so that its mass counts: until the main's deploy
    event the elastic and rigid flights are one flight, the mass column M in both; after it the elastic
    payload flies without its canopy."""
    data = scenario()
    data["vehicle"]["cd"] = 0.5
    data["vehicle"]["reference_area_m2"] = 0.5
    data["sequence"][0]["when"] = {"time_s": 3.0}
    data["solver"] = {"rtol": 1e-10, "atol": 1e-10, "max_time_s": 3.5}
    rigid = validate_data({**data, "parachutes": [{**data["parachutes"][0], "riser": {"model": "rigid"}}]})
    fe = run_one(compile_scenario(validate_data(data)))
    fr = run_one(compile_scenario(rigid))
    te, tr = fe.traj, fr.traj
    pre_e, pre_r = te[te[:, L.T_TIME] < 3.0 - 1e-9], tr[tr[:, L.T_TIME] < 3.0 - 1e-9]
    assert pre_e.shape[0] == pre_r.shape[0] >= 30
    # one flight integrated twice (the elastic state's extra block changes the step sizes): the solver's
    # tolerance, 1e-10, over the steps; a 2 % mass difference would show at 1e-3
    assert np.allclose(pre_e, pre_r, rtol=1e-8, atol=1e-8)
    assert np.all(pre_e[:, L.T_MASS] == M)
    assert np.all(te[te[:, L.T_TIME] > 3.0 + 1e-9, L.T_MASS] == pytest.approx(M - M_C, rel=1e-15))
    # the payload has slowed under its drag (the mass counts): a drag-free fall would be faster
    assert -pre_e[-1, L.T_V_UP] < 10.0 + G0 * pre_e[-1, L.T_TIME] - 1.0


def test_a_vehicle_that_cannot_hold_its_packed_canopies_is_refused():
    light = scenario()
    light["vehicle"]["mass_kg"] = 1.5  # less than the 2 kg canopy it carries
    with pytest.raises(InputError, match="vehicle.mass_kg"):
        compile_scenario(validate_data(light))
    thin = scenario()
    thin["vehicle"]["inertia_kgm2"] = [10.0, 4.0, 20.0]  # the pack alone is 2 kg x (1.5 m)^2 = 4.5 kg m2 about C
    with pytest.raises(InputError, match="vehicle.inertia_kgm2"):
        compile_scenario(validate_data(thin))


def test_a_drawn_payload_lighter_than_its_packed_canopy_fails_the_flight():
    """The compile-time check sees nominal values only: a dispersed (or fitted) mass below the packed canopy's
    leaves no payload at the deploy event, and the flight must fail with that reason, not land."""
    comp = compile_scenario(validate_data(scenario()))
    p = comp.p.copy()
    p[L.G_MASS] = 0.5 * M_C
    f = run_one(comp, p, trajectory=False)
    assert f.status == L.STATUS_BAD_MASS and not f.ok and "mass" in f.reason
    p[L.G_MASS] = M  # the same vector with a sound mass lands
    assert run_one(comp, p, trajectory=False).ok
