"""Inflation by constant filling distance (issue 12, item 3), against its closed form.

The law (Knacke 1992, ch. 5): t_f = n D0 / v_ls, D0 = sqrt(4 S0 / pi), v_ls the airspeed at line
stretch, so a canopy opening faster fills faster; the drag-area ratio K = peak (tau / tau_p)^n up to the
peak and a half-cosine down to 1 at full inflation.
"""

import math

import numpy as np
import pytest
from conftest import reference_drop

from airdrop.core import layout as L
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, flight_summary, run_batch, run_one

N_FILL = 8.0
PEAK, PEAK_AT, EXPONENT = 1.4, 0.6, 2.0


def filling_drop(speed_mps, overshoot=None):
    """100 kg, 25 m2 canopy without apparent mass, released straight down, deployed at 0.2 s."""
    data = reference_drop()
    data["release"]["speed_mps"] = speed_mps
    infl = {"model": "filling_distance", "fill_constant_n": N_FILL, "exponent": EXPONENT}
    if overshoot:
        infl["overshoot"] = overshoot
    data["parachutes"][0]["inflation"] = infl
    data["parachutes"][0]["apparent_mass"] = {"model": "none"}
    data["sequence"][0]["when"] = {"time_s": 0.2}
    data["solver"] = {"rtol": 1e-9, "atol": 1e-9}
    return compile_scenario(validate_data(data))


def k_closed_form(tau):
    """The drag-area ratio written independently of the kernel."""
    if tau < PEAK_AT:
        return PEAK * (tau / PEAK_AT) ** EXPONENT
    if tau < 1.0:
        return 1.0 + (PEAK - 1.0) * 0.5 * (1.0 + math.cos(math.pi * (tau - PEAK_AT) / (1.0 - PEAK_AT)))
    return 1.0


def test_fill_time_is_n_d0_over_the_speed_at_line_stretch():
    d0 = math.sqrt(4.0 * 25.0 / math.pi)
    fills = {}
    for v in (30.0, 60.0):
        comp = filling_drop(v)
        ev = flight_summary(comp, run_one(comp, trajectory=False))["events"][0]
        v_ls = v + 9.80665 * 0.2  # free fall of a drag-free payload for 0.2 s
        assert ev["airspeed_mps"] == pytest.approx(v_ls, rel=1e-3)
        fills[v] = ev["design_loads"]["fill_time_s"]
        assert fills[v] == pytest.approx(N_FILL * d0 / ev["airspeed_mps"], rel=1e-12)
    # twice the speed at line stretch: (almost exactly) half the fill time, the same filling distance
    ratio = fills[30.0] / fills[60.0]
    assert ratio == pytest.approx((60.0 + 9.80665 * 0.2) / (30.0 + 9.80665 * 0.2), rel=1e-3)
    assert 1.9 < ratio < 2.0


def test_drag_area_history_follows_the_overshoot_law():
    comp = filling_drop(40.0, {"peak_factor": PEAK, "peak_at": PEAK_AT})
    tf = run_one(comp, trajectory=False).events[0, L.R_FILL]
    taus = np.array([0.1, 0.3, 0.55, 0.6, 0.7, 0.85, 0.99, 1.2])
    t_out = 0.2 + taus * tf
    _, _, traj, _ = run_batch(comp, comp.p[None], t_out=t_out)
    rows = traj[0, : len(t_out)]
    # vertical, non-rotating descent: the canopy sees the centre of mass's dynamic pressure, and with no
    # apparent mass the pull is the drag qbar (C_D S0) K
    k_sim = rows[:, L.T_FORCE] / (rows[:, L.T_QBAR] * 0.8 * 25.0)
    k_true = np.array([k_closed_form(x) for x in taus])
    np.testing.assert_allclose(k_sim, k_true, rtol=1e-9)


def test_overshoot_peak_sets_the_opening_load_factor():
    """At constant speed the opening-load factor would be the peak of K; the payload slows while filling,
    so C_k lies below the overshoot factor and above the plain law's."""
    plain = filling_drop(60.0)
    over = filling_drop(60.0, {"peak_factor": PEAK, "peak_at": PEAK_AT})
    ck_plain = flight_summary(plain, run_one(plain, trajectory=False))["events"][0]["design_loads"]["opening_load_factor"]
    ck_over = flight_summary(over, run_one(over, trajectory=False))["events"][0]["design_loads"]["opening_load_factor"]
    assert ck_plain < 1.0
    assert ck_plain < ck_over < PEAK
