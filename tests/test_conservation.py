"""Kirchhoff's equations with apparent mass against invariants built independently of the code.

Nothing here uses the kernel's transfer formulas: the apparent mass at the centre of mass is
H^T A_c H, built below from the canopy's own 6x6 matrix A_c (alpha11, alpha33, alpha66, alpha26
about the canopy centre; Lamb, Hydrodynamics, 1932, arts. 124-126) and the rigid-body map
H: nu_r -> nu_c = (V_r + Omega x r_c, Omega), r_c = (-l, 0, 0). The release state is built from the
scenario's angles with the test's own rotation matrices. The kernel is only flown.

Checks and the mutations of `src/airdrop/core` that each one was seen to catch (each mutation
applied alone, the test file run, the mutation reverted):

- ``test_energy_and_impulses_are_constant`` (a tumbling free body, T, |P|, P.L and the inertial
  impulses over 100 s, after the instant deploy's impulse at t = 0 computed here):
  canopy offset sign flipped in ``dynamics.transfer_to_cm`` (caught at offset 5 m),
  alpha26 sign flipped there (caught with alpha26 = 35 kg m), and a missing or wrong opening
  impulse (the invariants of the impulse-balanced initial state are not those of the flight).
- ``test_code_invariants_match_the_independent_ones``: the same two transfer mutations, directly.
- ``test_axial_momentum_is_constant_while_the_apparent_mass_ramps`` ((m + A(t)) u = m u0 with no
  force while a power-law inflation grows A11 as s^1.5): dA/dt sign flipped in ``dynamics.rhs``,
  and the dA/dt term dropped.
- ``test_instant_deploy_conserves_the_axial_momentum``: the impulse balance (M + A+) v+ = M v-.
- ``test_constant_wind_leaves_the_relative_motion_unchanged`` (a tumbling canopy-payload body in a
  constant wind against the same body in still air, same air-relative release): the wind-rate
  term -Omega x w_b of d(w_b)/dt dropped from ``dynamics.rhs``.
"""

import math

import numpy as np
import pytest
from conftest import reference_drop

from airdrop.core import layout as L
from airdrop.core.dynamics import energy_and_impulses
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, run_one, trajectory_table

RELEASE = {"speed_mps": 12.0, "flight_path_deg": 20.0, "heading_deg": 35.0,
           "attitude": {"pitch_deg": 50.0, "yaw_deg": 10.0, "roll_deg": -30.0}, "rates_dps": [40.0, -25.0, 60.0]}
AM = {"alpha11_kg": 40.0, "alpha33_kg": 25.0, "alpha66_kgm2": 60.0}
MASS, INERTIA, OFFSET = 100.0, (8.0, 30.0, 30.0), 5.0


# ------------------------------------------------------------------- independent mechanics
def skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def apparent_mass_at_cm(a11, a33, a66, a26, offset):
    """H^T A_c H: the canopy's matrix about its centre moved to the centre of mass."""
    a_c = np.diag([a11, a33, a33, 0.0, a66, a66])
    a_c[1, 5] = a_c[5, 1] = a26  # T_c = ... + a26 (v_c r - w_c q)
    a_c[2, 4] = a_c[4, 2] = -a26
    h = np.eye(6)
    h[0:3, 3:6] = -skew(np.array([-offset, 0.0, 0.0]))  # v_c = V + Omega x r_c = V - r_c x Omega
    return h.T @ a_c @ h


def rot_321(yaw, pitch, roll):
    """Body -> NED rotation of 3-2-1 Euler angles (rad)."""
    cy, sy, cp, sp, cr, sr = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    ry = np.array([[cp, 0, sp], [0, 1.0, 0], [-sp, 0, cp]])
    rx = np.array([[1.0, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def rot_quat(q):
    q0, q1, q2, q3 = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)]])


def release_state():
    """(position NED, rotation body -> NED, nu = (V body, Omega)) at release, from RELEASE."""
    v, gam, psi = RELEASE["speed_mps"], math.radians(RELEASE["flight_path_deg"]), math.radians(RELEASE["heading_deg"])
    v_ned = v * np.array([math.cos(gam) * math.cos(psi), math.cos(gam) * math.sin(psi), -math.sin(gam)])
    att = RELEASE["attitude"]
    r = rot_321(*(math.radians(att[k]) for k in ("yaw_deg", "pitch_deg", "roll_deg")))
    nu = np.concatenate([r.T @ v_ned, np.radians(RELEASE["rates_dps"])])
    return np.array([0.0, 0.0, -3000.0]), r, nu


def invariants(pos, r, nu, a_cm):
    """T, body P and L (about C), inertial linear impulse and angular impulse about the origin."""
    m6 = np.diag([MASS] * 3 + list(INERTIA)) + a_cm
    g = m6 @ nu
    p_i = r @ g[:3]
    return 0.5 * nu @ g, g[:3], g[3:], p_i, r @ g[3:] + np.cross(pos, p_i)


# ------------------------------------------------------------------------------- flights
def free_body(alpha26, offset=OFFSET):
    """Tumbling body, canopy with apparent mass only (no drag), no gravity, deployed at once at t = 0."""
    data = reference_drop()
    data["parachutes"][0]["apparent_mass"] = {**AM, "alpha26_kgm": alpha26}
    data["parachutes"][0]["offset_m"] = offset
    data["environment"]["ground_altitude_m"] = -1.0e7
    data["release"].update(RELEASE)
    data["vehicle"]["inertia_kgm2"] = list(INERTIA)
    data["solver"] = {"rtol": 1e-12, "atol": 1e-12, "max_time_s": 100.0, "max_step_s": 0.5}
    comp = compile_scenario(validate_data(data))
    comp.p[L.chute_base(0) + L.C_CD] = 0.0  # canopy without drag: apparent mass only
    comp.p[L.G_GRAVITY] = 0.0
    comp.p[L.G_CD] = 0.0
    return comp


@pytest.mark.parametrize("alpha26", [0.0, 35.0])
def test_energy_and_impulses_are_constant(alpha26):
    comp = free_body(alpha26)
    flight = run_one(comp, trajectory=False)
    assert flight.status == L.STATUS_TIME_LIMIT
    assert flight.summary[L.S_LAST_TIME] == pytest.approx(100.0)
    a_cm = apparent_mass_at_cm(AM["alpha11_kg"], AM["alpha33_kg"], AM["alpha66_kgm2"], alpha26, OFFSET)
    pos0, r0, nu_minus = release_state()
    # the instant deploy at t = 0: the fluid set moving takes its momentum from the body, M nu- = (M + A) nu+
    m_rb = np.diag([MASS] * 3 + list(INERTIA))
    nu0 = np.linalg.solve(m_rb + a_cm, m_rb @ nu_minus)
    assert flight.events[0, L.R_IMPULSE] == pytest.approx(MASS * np.linalg.norm(nu0[:3] - nu_minus[:3]), rel=1e-9)
    y1 = flight.summary[L.S_STATE:L.S_STATE + L.N_STATE]
    pos1, r1, nu1 = y1[0:3], rot_quat(y1[9:13]), y1[3:9]
    t0, pb0, lb0, pi0, li0 = invariants(pos0, r0, nu0, a_cm)
    t1, pb1, lb1, pi1, li1 = invariants(pos1, r1, nu1, a_cm)
    # the body really tumbles: the attitude and body-axis impulses changed a lot
    assert np.linalg.norm(pb1 - pb0) > 0.1 * np.linalg.norm(pb0)
    assert abs(t1 - t0) / t0 < 1e-8
    assert abs(np.linalg.norm(pb1) - np.linalg.norm(pb0)) / np.linalg.norm(pb0) < 1e-8
    assert abs(np.dot(pb1, lb1) - np.dot(pb0, lb0)) / (np.linalg.norm(pb0) * np.linalg.norm(lb0)) < 1e-8
    assert np.linalg.norm(pi1 - pi0) / np.linalg.norm(pi0) < 1e-8
    assert np.linalg.norm(li1 - li0) / np.linalg.norm(li0) < 1e-8


@pytest.mark.parametrize("alpha26, offset", [(0.0, 5.0), (35.0, 5.0), (35.0, 12.0)])
def test_code_invariants_match_the_independent_ones(alpha26, offset):
    comp = free_body(alpha26, offset)
    chutes = comp.p[L.chute_base(0):L.chute_base(1)].reshape(1, L.N_CHUTE)
    cs = np.zeros((1, L.N_CS))
    cs[0, L.CS_DEPLOYED] = 1.0
    cs[0, L.CS_FROM] = cs[0, L.CS_TO] = 1.0
    rt = np.array([MASS, *INERTIA])
    y = np.zeros(L.N_STATE)
    y[3:9] = [3.0, -2.0, 5.0, 0.4, -0.7, 0.9]
    y[9] = 1.0
    te, pb, lb = energy_and_impulses(y, chutes, cs, rt, 0.0, 1.0)
    t_ref, pb_ref, lb_ref, _, _ = invariants(np.zeros(3), np.eye(3), y[3:9],
                                             apparent_mass_at_cm(40.0, 25.0, 60.0, alpha26, offset))
    assert te == pytest.approx(t_ref, rel=1e-12)
    np.testing.assert_allclose(pb, pb_ref, rtol=1e-12)
    np.testing.assert_allclose(lb, lb_ref, rtol=1e-12)


def axial_drop(inflation, deploy_s=0.5):
    """Straight flight along the body axis, no force at all, the canopy's apparent mass grows."""
    data = reference_drop()
    data["parachutes"][0]["apparent_mass"] = {**AM, "alpha26_kgm": 0.0}
    data["parachutes"][0]["inflation"] = inflation
    data["sequence"][0]["when"] = {"time_s": deploy_s}
    data["environment"]["ground_altitude_m"] = -1.0e7
    data["release"].update({"speed_mps": 30.0, "flight_path_deg": -90.0})
    data["solver"] = {"rtol": 1e-11, "atol": 1e-11, "max_time_s": 4.0}
    data["output"] = {"dt_s": 0.05}
    comp = compile_scenario(validate_data(data))
    comp.p[L.chute_base(0) + L.C_CD] = 0.0
    comp.p[L.G_GRAVITY] = 0.0
    f = run_one(comp)
    return trajectory_table(comp, f), f


def test_axial_momentum_is_constant_while_the_apparent_mass_ramps():
    """d/dt ((m + A11) u) = 0: with a power-law fill, s = tau^2 and A11 = a11 s^1.5."""
    fill, n = 2.0, 2.0
    df, _ = axial_drop({"model": "power", "fill_time_s": fill, "gain": 1.3, "exponent": n})
    t = df["time_s"].to_numpy()
    tau = np.clip((t - 0.5) / fill, 0.0, 1.0)
    a11 = AM["alpha11_kg"] * (tau ** n) ** 1.5
    u_ref = MASS * 30.0 / (MASS + a11)
    np.testing.assert_allclose(df["airspeed_mps"], u_ref, rtol=1e-8)
    assert df["airspeed_mps"].iloc[-1] < 0.75 * 30.0  # the apparent mass really acted


def test_instant_deploy_conserves_the_axial_momentum():
    df, f = axial_drop({"model": "instant"})
    u_plus = MASS * 30.0 / (MASS + AM["alpha11_kg"])
    after = df[df["time_s"] >= 0.5]
    np.testing.assert_allclose(after["airspeed_mps"], u_plus, rtol=1e-10)
    np.testing.assert_allclose(df.loc[df["time_s"] < 0.5, "airspeed_mps"], 30.0, rtol=1e-12)
    assert f.events[0, L.R_IMPULSE] == pytest.approx(MASS * (30.0 - u_plus), rel=1e-10)
    assert f.events[0, L.R_AIRSPEED] == pytest.approx(u_plus, rel=1e-10)


def test_constant_wind_leaves_the_relative_motion_unchanged():
    """Galilean invariance of a rotating body with apparent mass and drag: in a uniform wind W the
    air-relative motion is that of still air, and the position moves by W t."""
    w_from, w_speed = 300.0, 12.0
    w_ned = -w_speed * np.array([math.cos(math.radians(w_from)), math.sin(math.radians(w_from)), 0.0])

    def flight(wind):
        data = reference_drop()
        data["parachutes"][0]["apparent_mass"] = {**AM, "alpha26_kgm": 20.0}
        data["release"].update({**RELEASE, "altitude_m": 1500.0})
        data["vehicle"]["inertia_kgm2"] = list(INERTIA)
        v, gam, psi = RELEASE["speed_mps"], math.radians(RELEASE["flight_path_deg"]), math.radians(RELEASE["heading_deg"])
        v_air = v * np.array([math.cos(gam) * math.cos(psi), math.cos(gam) * math.sin(psi), -math.sin(gam)])
        if wind:
            data["environment"]["wind"] = {"model": "constant", "speed_mps": w_speed, "from_deg": w_from}
            vg = v_air + w_ned
            data["release"].update({"speed_mps": float(np.linalg.norm(vg)),
                                    "flight_path_deg": math.degrees(math.asin(-vg[2] / np.linalg.norm(vg))),
                                    "heading_deg": math.degrees(math.atan2(vg[1], vg[0]))})
        data["solver"] = {"rtol": 1e-11, "atol": 1e-11, "max_time_s": 20.0}
        data["output"] = {"dt_s": 0.25}
        comp = compile_scenario(validate_data(data))
        f = run_one(comp)
        return trajectory_table(comp, f), f.summary[L.S_STATE:L.S_STATE + L.N_STATE]

    (still, y_still), (windy, y_windy) = flight(False), flight(True)
    assert len(still) == len(windy)
    assert (still["time_s"].to_numpy() == windy["time_s"].to_numpy()).all()
    assert still["pitch_deg"].max() - still["pitch_deg"].min() > 40.0  # the body really turns
    for col in ("altitude_m", "airspeed_mps", "alpha_deg", "pitch_deg", "force_n"):
        np.testing.assert_allclose(windy[col], still[col], rtol=1e-6, atol=1e-5, err_msg=col)
    t = still["time_s"].to_numpy()
    np.testing.assert_allclose(windy["north_m"] - still["north_m"], w_ned[0] * t, atol=1e-4)
    np.testing.assert_allclose(windy["east_m"] - still["east_m"], w_ned[1] * t, atol=1e-4)
    # final attitude and rates equal; the body velocities differ by the wind seen in body axes
    np.testing.assert_allclose(y_windy[9:13], y_still[9:13], atol=1e-8)
    np.testing.assert_allclose(y_windy[6:9], y_still[6:9], atol=1e-8)
    np.testing.assert_allclose(y_windy[3:6] - y_still[3:6], rot_quat(y_still[9:13]).T @ w_ned, atol=1e-6)


def test_instant_disreef_balances_and_a_release_keeps_the_velocity():
    """Reefed to 0.3 at 0.5 s, disreefed at 1 s, released at 1.5 s, no force: each opening obeys
    (m + A+) u+ = (m + A-) u- with the fixed law A11 = a11 s^1.5; the release sheds the canopy and its
    fluid momentum with the velocity continuous."""
    data = reference_drop()
    data["parachutes"][0]["apparent_mass"] = {**AM, "alpha26_kgm": 0.0}
    data["sequence"] = [{"name": "open", "when": {"time_s": 0.5}, "deploy": ["main"], "reef": {"main": 0.3}},
                        {"name": "disreef", "when": {"time_s": 1.0}, "reef": {"main": 1.0}},
                        {"name": "cut", "when": {"time_s": 1.5}, "release": ["main"]}]
    data["environment"]["ground_altitude_m"] = -1.0e7
    data["release"].update({"speed_mps": 30.0, "flight_path_deg": -90.0})
    data["solver"] = {"rtol": 1e-11, "atol": 1e-11, "max_time_s": 2.0}
    comp = compile_scenario(validate_data(data))
    comp.p[L.chute_base(0) + L.C_CD] = 0.0
    comp.p[L.G_GRAVITY] = 0.0
    f = run_one(comp, trajectory=False)
    a_reefed, a_full = AM["alpha11_kg"] * 0.3 ** 1.5, AM["alpha11_kg"]
    u1 = MASS * 30.0 / (MASS + a_reefed)
    u2 = (MASS + a_reefed) * u1 / (MASS + a_full)
    ev = {n: f.events[i] for i, n in enumerate(comp.event_names)}
    assert ev["open"][L.R_AIRSPEED] == pytest.approx(u1, rel=1e-10)
    assert ev["disreef"][L.R_AIRSPEED] == pytest.approx(u2, rel=1e-10)
    assert ev["disreef"][L.R_IMPULSE] == pytest.approx(MASS * (u1 - u2), rel=1e-9)
    assert ev["cut"][L.R_AIRSPEED] == pytest.approx(u2, rel=1e-10)
    assert ev["cut"][L.R_IMPULSE] == 0.0
    y_end = f.summary[L.S_STATE:L.S_STATE + L.N_STATE]
    assert y_end[3] == pytest.approx(u2, rel=1e-10)
