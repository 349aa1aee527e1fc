"""The diagnosis catalogue's issue-12 candidates: `riser_elasticity` and the filling-distance `inflation`
switch their model on in a scenario that then compiles and flies, and their fitted parameters are
parameters of that scenario."""

import copy

import numpy as np
import pytest
from conftest import reference_drop

from airdrop.diagnose.effects import EFFECTS, catalogue
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, flight_summary, run_one


def test_riser_and_filling_distance_candidates_fly():
    raw = reference_drop()
    raw["parachutes"][0]["inflation"] = {"model": "power", "fill_time_s": 1.0, "exponent": 2.0}
    raw["sequence"][0]["when"] = {"time_s": 0.5}
    raw["release"]["altitude_m"] = 500.0
    comp = compile_scenario(validate_data(raw))
    cands = catalogue(raw, comp, ["accel_axial_mps2"], np.array([0.0, 500.0]), {"accel_axial_mps2": 20.0},
                      ["main"], ["main"])
    assert "riser_elasticity" in EFFECTS
    by_label = {c.label: c for c in cands}
    riser = next(c for c in cands if c.effect == "riser_elasticity")
    filling = by_label["filling-distance inflation with overshoot"]
    for cand in (riser, filling):
        data = copy.deepcopy(raw)
        cand.apply(data)
        c2 = compile_scenario(validate_data(data))
        assert {p for p, *_ in cand.params} <= set(c2.index)
        f = run_one(c2, trajectory=False)
        assert f.ok
    dl = flight_summary(c2, f)["events"][0]["design_loads"]  # the filling-distance flight
    assert dl["fill_time_s"] > 0.0
    data = copy.deepcopy(raw)
    riser.apply(data)
    c3 = compile_scenario(validate_data(data))
    dl = flight_summary(c3, run_one(c3, trajectory=False))["events"][0]["design_loads"]
    assert dl["snatch_peak_n"] > 0.0 and dl["line_stretch_time_s"] is not None


def test_line_stretch_read_off_an_accelerometer_spike():
    """A 10 Hz accelerometer with noise of sigma 2 m/s2 and one 150 m/s2 reading 1.0 s after the deploy event:
    the snatch is that sample, line stretch half a sample before it; the candidate then fits the deployment
    (a drag-free pack at L0 / delay) instead of the damping, with the stiffness that stops the canopy and its
    air mass from the airspeed at the measured pull, k = (m a)^2 / (m_red v^2)."""
    from airdrop.diagnose.effects import line_stretch_delays

    rng = np.random.default_rng(3)
    t = np.round(np.arange(0.0, 5.0, 0.1), 10)
    a = 9.8 + rng.normal(0.0, 2.0, t.size)
    a[t == 1.5] = 150.0
    seen = line_stretch_delays(t, a[:, None], ["accel_axial_mps2"], np.array([2.0]), {"main": 0.5})
    assert seen["main"]["delay_s"] == pytest.approx(0.95)
    assert seen["main"]["peak_mps2"] == pytest.approx(150.0 - np.median(a), abs=1e-9)
    # no spike, or not an accelerometer: nothing is read
    assert line_stretch_delays(t, np.full((t.size, 1), 9.8), ["accel_axial_mps2"], np.array([2.0]), {"main": 0.5}) == {}
    assert line_stretch_delays(t, a[:, None], ["v_up_mps"], np.array([2.0]), {"main": 0.5}) == {}

    raw = reference_drop()
    comp = compile_scenario(validate_data(raw))
    rec = {**seen["main"], "airspeed_mps": 40.0, "air_mass_kg": 10.0}
    cands = catalogue(raw, comp, ["accel_axial_mps2"], np.array([0.0, 3000.0]), {"accel_axial_mps2": 150.0},
                      ["main"], ["main"], line_stretch={"main": rec})
    riser = next(c for c in cands if c.effect == "riser_elasticity")
    (path, lo, hi, start), = riser.params
    length = 5.0  # the reference drop's offset_m
    assert path == "parachutes.main.riser.ejection_speed_mps" and start == pytest.approx(length / 0.95)
    assert lo == pytest.approx(start / 4.0) and hi == pytest.approx(4.0 * start)
    data = copy.deepcopy(raw)
    riser.apply(data)
    r = data["parachutes"][0]["riser"]
    mc = 0.05 * 25.0 + 10.0  # canopy (0.05 kg/m2 of 25 m2) plus its air mass
    m = 100.0  # the vehicle's mass (the 1.25 kg canopy is taken out by the core at the event)
    m_red = mc * m / (mc + m)
    k = (m * rec["peak_mps2"]) ** 2 / (m_red * 40.0 ** 2)
    assert r["pack_drag_area_m2"] == 0.0 and r["stiffness_n_per_m"] == pytest.approx(k, rel=1e-12)
    assert data["vehicle"]["mass_kg"] == 100.0  # the vehicle's mass holds the packed canopy: unchanged
    assert compile_scenario(validate_data(data)).p.size > 0
