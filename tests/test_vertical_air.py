"""Vertical air motion (issue 11): a mean vertical wind, constant or a profile by altitude.

Truth: the terminal speed of a canopy in air of constant density, v_t = sqrt(2 m g / (rho C_D S)),
is the same relative to the air whatever the air does, so over the ground a steady updraft w takes
exactly w off the descent rate; and an independent point-mass integration (scipy) of a descent
through a vertical-wind profile.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from truth import scenario

from airdrop.core import layout as L
from airdrop.core.wind import vertical_wind
from airdrop.scenario import validate_data
from airdrop.scenario.compile import compile_scenario, run_one

RHO = 1.0  # kg/m3: p / (R T) of the table below
T_K = 250.0
P_PA = RHO * 287.0531 * T_K
MASS, CD, AREA, G = 100.0, 0.8, 25.0, 9.80665


def _drop(tmp_path, wind: dict, z0=3000.0, v0=12.0):
    """The truth scenario in air of one density at every altitude (a two-row table of equal p and T)."""
    atm = tmp_path / "atm.csv"
    atm.write_text(f"altitude_m,pressure_pa,temperature_k\n-100,{P_PA},{T_K}\n20000,{P_PA},{T_K}\n")
    data = scenario(z0=z0, v0_down=v0, cd=CD, area=AREA, mass=MASS)
    data["environment"]["atmosphere"] = {"model": "table", "file": str(atm)}
    data["environment"]["wind"] = wind
    data["solver"] = {"rtol": 1e-9, "atol": 1e-9}
    return compile_scenario(validate_data(data))


def _terminal():
    return math.sqrt(2.0 * MASS * G / (RHO * CD * AREA))


@pytest.mark.parametrize("w", [2.0, -1.5])
def test_constant_updraft_takes_exactly_w_off_the_descent_rate(tmp_path, w):
    fl = run_one(_drop(tmp_path, {"model": "none", "vertical_mps": w}))
    tr = fl.traj
    late = tr[:, L.T_TIME] > tr[-1, L.T_TIME] - 30.0
    vt = _terminal()
    # relative to the air: the still-air terminal speed; over the ground: w slower (an updraft)
    assert np.allclose(tr[late, L.T_AIRSPEED], vt, rtol=1e-6)
    assert np.allclose(tr[late, L.T_V_UP], -(vt - w), rtol=1e-6)
    # the same drop in still air lands later by exactly the drop height over the two speeds (to the
    # release transient, which lasts seconds)
    still = run_one(_drop(tmp_path, {"model": "none"}))
    assert still.traj[-1, L.T_V_UP] == pytest.approx(-vt, rel=1e-6)


def test_profile_by_altitude_matches_an_independent_integration(tmp_path):
    alts, ups = [500.0, 1500.0, 2500.0], [-1.0, 2.5, 0.5]
    comp = _drop(tmp_path, {"model": "constant", "speed_mps": 0.0, "from_deg": 0.0,
                            "up_altitudes_m": alts, "up_mps": ups})
    fl = run_one(comp)
    tr = fl.traj
    k = 0.5 * RHO * CD * AREA / MASS
    offset = 5.0  # the canopy hangs 5 m above the centre of mass and feels the air there

    def w_at(z):
        return float(np.interp(z, alts, ups))

    def f(t, s):
        z, vz = s
        vr = vz - w_at(z + offset)
        return [vz, -G - k * abs(vr) * vr]

    ground = lambda t, s: s[0]  # noqa: E731
    ground.terminal = True
    sol = solve_ivp(f, (0.0, 2000.0), [3000.0, -12.0], rtol=1e-11, atol=1e-9, dense_output=True, events=ground,
                    max_step=0.5)
    t = tr[:, L.T_TIME]
    t = t[t < sol.t[-1]]
    ref = sol.sol(t)
    # the rigid 6-DOF body with an instant opening: the canopy's pull on a pitch-free vertical descent
    assert np.allclose(tr[: t.size, L.T_ALT], ref[0], atol=0.05)
    assert np.allclose(tr[: t.size, L.T_V_UP], ref[1], atol=2e-3)
    assert fl.summary[L.S_LAND_TIME] == pytest.approx(sol.t[-1], abs=0.01)


def test_vertical_wind_nodes_and_validation():
    p = np.zeros(L.N_GLOBAL)
    p[L.G_VUP_NODES] = 3
    p[L.G_VUP_NODE_ALT:L.G_VUP_NODE_ALT + 3] = [0.0, 1000.0, 3000.0]
    p[L.G_VUP_NODE_MPS:L.G_VUP_NODE_MPS + 3] = [1.0, 3.0, -1.0]
    assert vertical_wind(p, -50.0) == (1.0, 0.0)
    assert vertical_wind(p, 500.0) == pytest.approx((2.0, 0.002))
    assert vertical_wind(p, 2000.0) == pytest.approx((1.0, -0.002))
    assert vertical_wind(p, 5000.0) == (-1.0, 0.0)
    data = scenario()
    for bad, msg in (({"vertical_mps": 1.0, "up_mps": [1.0], "up_altitudes_m": [0.0]}, "not both"),
                     ({"up_mps": [1.0, 2.0]}, "up_altitudes_m"),
                     ({"up_mps": [1.0, 2.0], "up_altitudes_m": [10.0, 5.0]}, "increasing")):
        data["environment"]["wind"] = {"model": "none", **bad}
        with pytest.raises(Exception, match=msg):
            validate_data(data)
    # on the profile model the vertical nodes default to its altitudes, and are scenario paths
    data["environment"]["wind"] = {"model": "profile", "altitudes_m": [0.0, 2000.0], "east_mps": [1.0, 2.0],
                                   "north_mps": [0.0, 0.0], "up_mps": [0.5, -0.5]}
    comp = compile_scenario(validate_data(data))
    assert comp.p[L.G_VUP_NODES] == 2 and comp.p[L.G_VUP_NODE_ALT + 1] == 2000.0
    assert comp.index["environment.wind.up_mps.1"] == L.G_VUP_NODE_MPS + 1


def test_diagnose_wind_candidate_keeps_the_vertical_air_motion():
    """Replacing the horizontal wind (the `wind` candidate) keeps a vertical motion found before it."""
    from airdrop.diagnose.effects import _vertical_setter, _wind_setter
    from airdrop.scenario import scenario_dict

    data = scenario_dict(validate_data(scenario()))
    _vertical_setter([0.0, 1000.0, 3000.0], [0.1, 0.9, -0.2])(data)
    _wind_setter({"model": "profile", "altitudes_m": [0.0, 3000.0], "east_mps": [1.0, 2.0], "north_mps": [0.0, 0.0]})(data)
    comp = compile_scenario(validate_data(data))
    assert comp.p[L.G_VUP_NODES] == 3
    assert vertical_wind(comp.p, 1000.0)[0] == pytest.approx(0.9)
    # a profile's own nodes carried over to a wind with other nodes
    data["environment"]["wind"] = {"model": "profile", "altitudes_m": [0.0, 3000.0], "east_mps": [1.0, 2.0],
                                   "north_mps": [0.0, 0.0], "up_mps": [0.4, -0.4]}
    _wind_setter({"model": "constant", "speed_mps": 3.0, "from_deg": 90.0})(data)
    comp = compile_scenario(validate_data(data))
    assert vertical_wind(comp.p, 1500.0)[0] == pytest.approx(0.0)
    assert "environment.wind.vertical_mps" not in comp.index and comp.p[L.G_VUP_NODE_MPS] == 0.4


def test_a_profile_node_moved_by_path_moves_its_vertical_air_node_as_the_yaml_does():
    """``up_mps`` at a profile's own ``altitudes_m``: ``environment.wind.altitudes_m.K`` written by
    path (``--set``, a dispersion, an identify ``--param``, a diagnose candidate) moves vertical node K
    too, so the flight is the one of the YAML edited (bitwise: the same arrays reach the kernel)."""
    import copy

    import pandas as pd

    from airdrop.identify.problem import make_problem, simulate_channels
    from airdrop.scenario.compile import run_batch
    from airdrop.scenario.loaded import load

    data = scenario(z0=2500.0)
    data["environment"]["wind"] = {"model": "profile", "altitudes_m": [0.0, 1000.0, 2500.0], "east_mps": [1.0, 3.0, 6.0],
                                   "north_mps": [0.0, 1.0, 0.0], "up_mps": [0.0, 3.0, 0.0]}
    path, moved = "environment.wind.altitudes_m.1", 1800.0
    edited = copy.deepcopy(data)
    edited["environment"]["wind"]["altitudes_m"][1] = moved
    truth = run_one(compile_scenario(validate_data(edited)))
    comp = compile_scenario(validate_data(data))
    assert truth.summary[L.S_LAND_TIME] != run_one(comp).summary[L.S_LAND_TIME]  # the node matters
    # --set (the mapping edited, validated again)
    via_set = run_one(compile_scenario(load(data, set={path: moved}).scenario))
    assert np.array_equal(via_set.traj, truth.traj)
    # by slot, as dispersions and identify write rows of the parameter vector
    p = comp.p.copy()
    p[comp.index[path]] = moved
    assert np.array_equal(run_one(comp, p).traj, truth.traj)
    assert comp.p[L.G_VUP_NODE_ALT + 1] == 1000.0  # the nominal vector is left alone
    t_out = np.linspace(0.0, 100.0, 51)
    ecomp = compile_scenario(validate_data(edited))
    _, _, ref, n = run_batch(ecomp, ecomp.p, t_out=t_out)
    _, _, both, nb = run_batch(comp, np.stack([comp.p, p]), t_out=t_out)
    assert nb[1] == n[0] == t_out.size and np.array_equal(both[1, :n[0]], ref[0, :n[0]])
    # identify: a --param on the node
    obs = pd.DataFrame({"time_s": t_out, "v_up_mps": ref[0, :n[0], L.T_V_UP]})
    fit = simulate_channels(make_problem(comp, obs, [(path, 1200.0, 2200.0)], ["v_up_mps"], n_jobs=1), [[moved]])
    fit_edited = simulate_channels(make_problem(ecomp, obs, [(path, 1200.0, 2200.0)], ["v_up_mps"], n_jobs=1), [[moved]])
    assert np.array_equal(fit, fit_edited)
    # identify stops at the last time: its last step ends there, where the batch samples a longer step's dense
    # output, so the last row agrees to the solver's tolerance (1e-6; 1.4e-8 m/s measured with ROS34PW2)
    assert np.allclose(fit[0, :, 0], obs["v_up_mps"], rtol=0.0, atol=1e-6)
    # `airdrop params` lists the node once, under the profile's path
    assert path in comp.index and not any(k.startswith("environment.wind.up_altitudes_m") for k in comp.index)
