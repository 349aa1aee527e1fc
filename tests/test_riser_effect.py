"""The diagnosis catalogue's issue-12 candidates: `riser_elasticity` and the filling-distance `inflation`
switch their model on in a scenario that then compiles and flies, and their fitted parameters are
parameters of that scenario."""

import copy

import numpy as np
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
