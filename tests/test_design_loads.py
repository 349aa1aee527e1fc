"""Design loads (issue 12, item 4): opening peaks and opening-load factors per event, and their Monte
Carlo distribution, against independent truth.

- Infinite-mass opening: with the speed held (a huge payload in zero gravity), the pull is
  q_ls (C_D S0) K(t), so the opening-load factor is the drag-area overshoot and the peak falls at its
  time, tau_p t_f after line stretch (Knacke 1992, ch. 5: C_x is the infinite-mass load factor).
- The distribution-free upper bound on the P99 covers it in at least 95 % of repeated samples.
- The Monte Carlo design-load block recomputed from the sample table and a re-flown sample.
"""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import reference_drop

from airdrop.core import layout as L
from airdrop.montecarlo import loads
from airdrop.montecarlo import runner as mc
from airdrop.montecarlo.dispersion import parse_dispersions
from airdrop.scenario import load_scenario, validate_data
from airdrop.scenario.compile import compile_scenario, flight_summary, opening_load_factor, run_one

SMALL = Path(__file__).parent / "data" / "mc_small.yaml"


def test_infinite_mass_opening_load_factor_is_the_overshoot():
    data = reference_drop()
    data["environment"]["gravity"] = {"model": "constant", "g0_mps2": 0.0}
    data["vehicle"]["mass_kg"] = 1.0e9
    data["vehicle"]["inertia_kgm2"] = [1e8, 1e8, 1e8]
    data["release"]["speed_mps"] = 50.0
    data["release"]["altitude_m"] = 1000.0
    data["release"]["flight_path_deg"] = 0.0  # level flight at one density
    data["parachutes"][0]["inflation"] = {"model": "filling_distance", "fill_constant_n": 10.0, "exponent": 3.0,
                                          "overshoot": {"peak_factor": 1.6, "peak_at": 0.7}}
    data["parachutes"][0]["apparent_mass"] = {"model": "none"}
    data["sequence"][0]["when"] = {"time_s": 0.5}
    data["solver"] = {"rtol": 1e-10, "atol": 1e-10, "max_time_s": 5.0}
    comp = compile_scenario(validate_data(data))
    ev = flight_summary(comp, run_one(comp, trajectory=False))["events"][0]
    dl = ev["design_loads"]
    t_f = 10.0 * math.sqrt(4.0 * 25.0 / math.pi) / 50.0
    assert dl["fill_time_s"] == pytest.approx(t_f, rel=1e-9)
    assert dl["drag_area_m2"] == pytest.approx(0.8 * 25.0)
    # the speed is held to ~1e-8 by the 1e9 kg payload, level at one density
    assert dl["opening_load_factor"] == pytest.approx(1.6, rel=1e-4)
    assert dl["opening_peak_time_s"] - ev["time_s"] == pytest.approx(0.7 * t_f, abs=1e-4 * t_f)
    assert dl["snatch_peak_n"] is None


def test_opening_load_factor_handles_no_pressure():
    assert opening_load_factor(100.0, 50.0, 2.0) == 1.0
    assert math.isnan(opening_load_factor(100.0, 0.0, 2.0))
    np.testing.assert_array_equal(opening_load_factor(np.array([4.0, 1.0]), np.array([2.0, 0.0]), 1.0), [2.0, np.nan])


def test_p99_upper_bound_covers_the_true_quantile():
    rng = np.random.default_rng(7)
    n, trials = 400, 2000
    q99 = -math.log(0.01)  # P99 of the unit exponential
    covered = [loads.quantile_upper_bound(rng.exponential(size=n)) >= q99 for _ in range(trials)]
    share = np.mean(covered)
    assert 0.95 - 3 * math.sqrt(0.95 * 0.05 / trials) <= share < 0.99
    assert loads.quantile_upper_bound(np.ones(100)) is None  # 100 samples cannot bound a P99 at 95 %


def test_montecarlo_design_loads_from_the_table(tmp_path):
    s = mc.run_montecarlo(SMALL, tmp_path, n=40, seed=3, jobs=1, quiet=True, plots=True)
    df = pd.read_parquet(tmp_path / "samples.parquet")
    ok = (df["status"] == "ok").to_numpy()
    d = s["design_loads"]["events"]["main_deploy"]
    peak = df["main_deploy_peak_force_n"].to_numpy()[ok]
    ck = peak / (df["main_deploy_qbar_ls_pa"].to_numpy()[ok] * df["main_deploy_drag_area_m2"].to_numpy()[ok])
    assert d["opening_peak_n"]["n"] == ok.sum()
    assert d["opening_peak_n"]["mean"] == pytest.approx(peak.mean())
    assert d["opening_peak_n"]["p95"] == pytest.approx(np.percentile(peak, 95))
    assert d["opening_peak_n"]["max"] == pytest.approx(peak.max())
    assert d["opening_load_factor"]["p99"] == pytest.approx(np.percentile(ck, 99))
    # the steady drag area is each sample's cd times the area
    np.testing.assert_allclose(df["main_deploy_drag_area_m2"].to_numpy()[ok], df["parachutes.main.cd"].to_numpy()[ok] * 50.0)
    # one sample re-flown alone: the same opening peak, no larger than the flight's peak pull
    scen, base, _ = load_scenario(SMALL)
    comp = compile_scenario(scen, base)
    plan = parse_dispersions(scen, comp)
    i = int(np.flatnonzero(ok)[5])
    p = comp.p.copy()
    p[plan.slots] = df.loc[i, plan.paths].to_numpy(float)
    f = run_one(comp, p, trajectory=False)
    assert df.loc[i, "main_deploy_peak_force_n"] == f.events[0, L.R_PEAK_FORCE]
    assert f.events[0, L.R_PEAK_FORCE] <= f.summary[L.S_PEAK_FORCE] * (1 + 1e-12)
    assert f.events[0, L.R_PEAK_FORCE] == pytest.approx(f.summary[L.S_PEAK_FORCE], rel=1e-9)  # one opening
    report = (tmp_path / "report.md").read_text()
    assert "## Design loads" in report and "| main_deploy |" in report
    assert (tmp_path / "design_loads.png").stat().st_size > 1000
    json.dumps(s, allow_nan=False)
