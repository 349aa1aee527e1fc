"""The elastic riser (issue 12, item 2) against conservation and the rigid limit.

- Energy bookkeeping: payload and canopy kinetic energy (with the canopy's air mass) + line spring
  energy + dissipated energy (line damping, entrainment of air) = work of the canopy's drag and
  gravity + the payload's loss of potential energy, to 1e-6 of the energy exchanged, through slack
  lines, line stretch, snatch and an inflation (still air, constant gravity, drag-free payload, so the
  payload's work is m g dh, computed here).
- As the line stiffness grows the elastic model's landing and opening load approach the rigid model
  of the same system (the same vehicle mass, the canopy at the line's end).
- Deployment: the packed canopy is part of the payload until its deploy event; there it leaves as a
  point mass at the attachment point, and the two parts' linear and angular momentum add up to the
  payload's before (two-body truth built here), also inside a flight (a drag-free free fall keeps
  M (v0 + g t) whatever its parts do); before the event the flight is the rigid model's.
- Two peaks: the snatch at line stretch and the opening peak during inflation.
"""

import math

import numpy as np
from conftest import reference_drop

from airdrop.core import layout as L
from airdrop.core.atmosphere import table_state
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, flight_summary, run_one

G0 = 9.80665
R_US76 = 6356766.0
R_AIR = 287.0531
M_P, M_C, L0 = 100.0, 2.0, 5.0
T_DEPLOY, V0, V_EJECT = 0.5, 40.0, 5.0


def rho_us76(z):
    """US76 density below 11 km in closed form (geopotential H, lapse -6.5 K/km)."""
    h = R_US76 * z / (R_US76 + z)
    t = 288.15 - 0.0065 * h
    return 101325.0 * (t / 288.15) ** (G0 / (R_AIR * 0.0065)) / (R_AIR * t)


def elastic_drop(riser=None, inflation=None, canopy_mass_kg=M_C, **solver):
    """The payload M_P with its canopy packed (vehicle.mass_kg holds it, as for the rigid riser)."""
    data = reference_drop(**{"vehicle.mass_kg": M_P + canopy_mass_kg})
    data["environment"]["gravity"] = {"model": "constant"}
    data["release"]["speed_mps"] = V0
    data["parachutes"][0]["offset_m"] = L0
    data["parachutes"][0]["inflation"] = inflation or {"model": "power", "fill_time_s": 1.0, "exponent": 2.0}
    data["parachutes"][0]["riser"] = {"model": "elastic", "canopy_mass_kg": canopy_mass_kg, "ea_n": 2e5, "damping_ratio": 0.2,
                                      "ejection_speed_mps": V_EJECT, "pack_drag_area_m2": 0.2, **(riser or {})}
    data["sequence"][0]["when"] = {"time_s": T_DEPLOY}
    data["solver"] = {"rtol": 1e-10, "atol": 1e-10, **solver}
    return data


def test_energy_bookkeeping_closes():
    comp = compile_scenario(validate_data(elastic_drop(max_time_s=6.0)))
    f = run_one(comp, trajectory=False)
    s = f.summary
    rs = s[L.S_RISER_STATE:L.S_RISER_STATE + L.N_RISER_STATE]
    y = s[L.S_STATE:L.S_STATE + L.N_STATE]
    assert np.isfinite(f.events[0, L.R_T_LS]) and f.events[0, L.R_T_LS] + 1.0 < s[L.S_LAST_TIME]  # filled
    # just after deployment: drag-free free fall of both, the pack ejected upward at V_EJECT and the
    # payload's recoil M_C V_EJECT / M_P downward (momentum)
    v_d = V0 + G0 * T_DEPLOY
    h_d = 3000.0 - (V0 * T_DEPLOY + 0.5 * G0 * T_DEPLOY ** 2)
    e0 = 0.5 * M_P * (v_d + M_C * V_EJECT / M_P) ** 2 + 0.5 * M_C * (v_d - V_EJECT) ** 2
    # at the end: the payload's and the canopy's kinetic energy (alpha11 = k11 rho 2/3 pi R_p^3, full canopy)
    vp = np.linalg.norm(y[L.Y_U:L.Y_W + 1])
    vc = np.linalg.norm(rs[L.RS_VN:L.RS_VD + 1])
    a11 = 1.0 * rho_us76(-rs[L.RS_D]) * 2.0 / 3.0 * math.pi * (0.65 * math.sqrt(25.0 / math.pi)) ** 3
    e_kin = 0.5 * M_P * vp ** 2 + 0.5 * (M_C + a11) * vc ** 2
    e_line = max(np.linalg.norm(rs[L.RS_N:L.RS_D + 1] - y[L.Y_NORTH:L.Y_DOWN + 1]) - L0, 0.0)
    e_spring = 0.5 * (2e5 / L0) * e_line ** 2
    work_payload = M_P * G0 * (h_d - (-y[L.Y_DOWN]))
    lhs = e_kin + e_spring + rs[L.RS_DISS]
    rhs = e0 + rs[L.RS_WORK] + work_payload
    exchanged = abs(rs[L.RS_WORK]) + work_payload + e0
    assert rs[L.RS_DISS] > 0.0 and rs[L.RS_WORK] < 0.0
    assert abs(lhs - rhs) < 1e-6 * exchanged


def test_snatch_and_opening_are_two_peaks():
    comp = compile_scenario(validate_data(elastic_drop()))
    f = run_one(comp, trajectory=False)
    dl = flight_summary(comp, f)["events"][0]["design_loads"]
    t_ls = dl["line_stretch_time_s"]
    # the pack separates at V_EJECT less the pull of its 0.2 m2 drag: line stretch a little before L0 / V_EJECT
    assert T_DEPLOY < t_ls < T_DEPLOY + L0 / V_EJECT
    assert t_ls <= dl["snatch_time_s"] < dl["opening_peak_time_s"] < t_ls + 1.0
    assert dl["snatch_peak_n"] > 0.0 and dl["opening_peak_n"] > 0.0
    # a faster ejection stretches the lines sooner and snatches harder
    fast = compile_scenario(validate_data(elastic_drop({"ejection_speed_mps": 3 * V_EJECT})))
    dl_fast = flight_summary(fast, run_one(fast, trajectory=False))["events"][0]["design_loads"]
    assert dl_fast["line_stretch_time_s"] < t_ls and dl_fast["snatch_peak_n"] > dl["snatch_peak_n"]


M_C_LIGHT = 0.05  # a light canopy: the rigid model's pull and the line tension differ by the canopy's inertia


def constant_air(comp):
    """The same density everywhere (a table of constant pressure and temperature): the rigid model reads the
    canopy's density at the centre of mass, the elastic one at the canopy, 5 m higher; without this the two
    differ by 5.5e-4 in drag, a 16 ms floor on the landing."""
    comp.atm = table_state([0.0, 10000.0], [90000.0, 90000.0], [280.0, 280.0])
    return comp


def rigid_twin():
    """The same system with a rigid riser: the canopy mass in the payload, the canopy L0 behind it."""
    data = elastic_drop(canopy_mass_kg=M_C_LIGHT)  # vehicle.mass_kg M_P + M_C_LIGHT in both
    data["release"]["altitude_m"] = 600.0
    del data["parachutes"][0]["riser"]
    return data


def test_elastic_converges_to_rigid_as_stiffness_grows():
    fr = run_one(constant_air(compile_scenario(validate_data(rigid_twin()))), trajectory=False)
    land, load = [], []
    for k in (1e3, 1e4, 1e5):
        # the pack starts at line stretch (a 1 mm line from an attachment point 5 m - 1 mm behind the
        # payload's centre of mass, where the rigid canopy sits) so both models open at the same instant
        data = elastic_drop({"ea_n": None, "stiffness_n_per_m": k, "length_m": 1e-3, "attach_offset_m": L0 - 1e-3,
                             "ejection_speed_mps": 1.0, "pack_drag_area_m2": 0.0, "damping_ratio": 0.5},
                            canopy_mass_kg=M_C_LIGHT)
        data["release"]["altitude_m"] = 600.0
        data["solver"] = {"rtol": 1e-9, "atol": 1e-9}
        fe = run_one(constant_air(compile_scenario(validate_data(data))), trajectory=False)
        assert fe.ok
        land.append(abs(fe.summary[L.S_LAND_TIME] - fr.summary[L.S_LAND_TIME]) / fr.summary[L.S_LAND_TIME])
        load.append(abs(fe.summary[L.S_PEAK_FORCE] - fr.summary[L.S_PEAK_FORCE]) / fr.summary[L.S_PEAK_FORCE])
    assert land[0] > land[1] > land[2] and land[2] < 1e-4
    assert load[0] > load[1] > load[2] and load[2] < 5e-3


def test_a_canopy_that_never_stretches_its_lines_is_reported():
    # no ejection and no pack drag on a drag-free payload: pack and payload fall together, the lines stay
    # slack, the canopy never opens; the summary says so instead of landing silently at free-fall speed
    comp = compile_scenario(validate_data(elastic_drop({"ejection_speed_mps": 0.0, "pack_drag_area_m2": 0.0},
                                                       rtol=1e-6, atol=1e-6)))
    summ = flight_summary(comp, run_one(comp, trajectory=False))
    ev = summ["events"][0]
    assert ev["fired"] and ev["design_loads"]["line_stretch_time_s"] is None
    assert len(ev["warnings"]) == 1 and "never reached line stretch" in ev["warnings"][0]
    assert summ["warnings"] == ev["warnings"]
    # the landing speed is the free fall's from 3000 m (no canopy), far above any descent under one
    assert summ["landing"]["speed_mps"] > 100.0
    # and a canopy that does stretch its lines carries no warning
    ok = compile_scenario(validate_data(elastic_drop(rtol=1e-6, atol=1e-6)))
    assert "warnings" not in flight_summary(ok, run_one(ok, trajectory=False))
