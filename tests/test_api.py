"""The Python API: callable command modules in any import order, and the same numbers as the CLI."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from conftest import reference_drop, run_cli, write_yaml

import airdrop
from airdrop.errors import InputError

WIND = {"model": "constant", "speed_mps": 3.0, "from_deg": 0.0}
DISP = {"parachutes.main.cd": {"normal": {"sigma_pct": 5}}, "environment.wind.speed_mps": {"uniform": [0.0, 6.0]},
        "environment.wind.from_deg": {"uniform": [0, 360]}}


def _py(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("order", [
    # attribute first, then the submodules
    "import airdrop; f = airdrop.montecarlo; import airdrop.montecarlo.runner, airdrop.identify.problem, "
    "airdrop.diagnose.diagnosis, airdrop.simulate",
    # submodules first, then the attribute
    "import airdrop.montecarlo.runner, airdrop.identify.problem, airdrop.diagnose.diagnosis; "
    "from airdrop.montecarlo import runner; import airdrop",
    # from-imports of the commands themselves
    "from airdrop import montecarlo, identify, diagnose, simulate; import airdrop.montecarlo.dispersion; import airdrop",
])
def test_command_modules_stay_callable_in_any_import_order(order):
    code = order + """
import sys, inspect
for name in ("simulate", "montecarlo", "identify", "diagnose"):
    obj = getattr(airdrop, name)
    assert obj is sys.modules["airdrop." + name], name
    assert callable(obj), name
    assert "out" in inspect.signature(obj).parameters, name
from airdrop.montecarlo import runner, dispersion
assert callable(runner.run_montecarlo)
print("ok")
"""
    r = _py(code)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_import_and_help_stay_light():
    # the command packages are callable without importing their numerical code (simulate.py is one module, so
    # touching airdrop.simulate imports the flight code: it is left out here)
    r = _py("import sys, airdrop, airdrop.cli; airdrop.load; airdrop.montecarlo; airdrop.identify; airdrop.diagnose;"
            "print(sorted(m for m in ('numba', 'pandas', 'scipy', 'matplotlib', 'pymap3d') if m in sys.modules))")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"
    r = run_cli("--help")
    assert r.returncode == 0 and "export" in r.stdout


def test_load_from_dict_and_set():
    s = airdrop.load(reference_drop(), set={"parachutes.main.cd": 0.7, "release.altitude_m": 1500})
    assert s.scenario.parachutes[0].cd == 0.7 and s.scenario.release.altitude_m == 1500
    s2 = airdrop.load(s, set={"vehicle.mass_kg": 120})
    assert s2.scenario.vehicle.mass_kg == 120 and s2.scenario.parachutes[0].cd == 0.7
    with pytest.raises(InputError, match="parachutes"):
        airdrop.load(reference_drop(), set={"parachutes.mian.cd": 0.7})
    with pytest.raises(InputError, match="needs out="):
        airdrop.simulate(s, plots=True)


def test_simulate_api_equals_cli_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write_yaml(tmp_path / "s.yaml", reference_drop(**{"release.altitude_m": 800, "release.latitude_deg": 52.0,
                                                            "release.longitude_deg": 4.5}))
    r = run_cli("simulate", path, "--out", tmp_path / "cli", "--set", "parachutes.main.cd=0.65")
    assert r.returncode == 0, r.stderr
    before = sorted(p.name for p in tmp_path.iterdir())
    res = airdrop.simulate(airdrop.load(path, set={"parachutes.main.cd": 0.65}))
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written without out=
    assert res.out is None and isinstance(res.trajectory, pd.DataFrame)
    cli = pd.read_parquet(tmp_path / "cli" / "trajectory.parquet")
    pd.testing.assert_frame_equal(res.trajectory.reset_index(drop=True), cli, check_exact=True)
    summ = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert res.summary["landing"]["time_s"] == summ["landing"]["time_s"]
    assert res["peak_force_n"] == summ["peak_force_n"]
    # with out= the API writes the same files
    res2 = airdrop.simulate(path, set={"parachutes.main.cd": 0.65}, out=tmp_path / "api")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "api" / "trajectory.parquet"), cli, check_exact=True)
    assert res2.out == tmp_path / "api"


def test_montecarlo_api_equals_cli(tmp_path):
    path = write_yaml(tmp_path / "s.yaml", {**reference_drop(**{"release.altitude_m": 500, "environment.wind": WIND}),
                                            "dispersions": DISP})
    r = run_cli("montecarlo", path, "-n", 12, "--seed", 5, "--sampler", "sobol", "--out", tmp_path / "cli", "-q")
    assert r.returncode == 0, r.stderr
    res = airdrop.montecarlo(airdrop.load(path), n=12, seed=5, sampler="sobol", chunk_size=5)
    cli = pd.read_parquet(tmp_path / "cli" / "samples.parquet")
    pd.testing.assert_frame_equal(res.samples, cli, check_exact=True)
    summ = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert res.summary["cep_m"] == summ["cep_m"]
    assert res.summary["ellipses"] == summ["ellipses"]
    assert res.summary["sampler"]["kind"] == "sobol"
    assert not list(tmp_path.glob("airdrop-mc-*"))


def test_identify_api_equals_cli(tmp_path):
    truth = airdrop.simulate(reference_drop(**{"release.altitude_m": 600, "parachutes.main.cd": 0.72}))
    tr = truth.trajectory
    data = tmp_path / "drop.csv"
    tr[["time_s", "v_up_mps"]].iloc[::5].to_csv(data, index=False)
    scen = write_yaml(tmp_path / "s.yaml", reference_drop(**{"release.altitude_m": 600}))
    args = dict(param=["parachutes.main.cd=0.5:1.0"], channel=["v_up_mps"], seed=2,
                ga={"population": 8, "generations": 3})
    r = run_cli("identify", scen, "--data", data, "--param", args["param"][0], "--channel", "v_up_mps", "--seed", 2,
                "--population", 8, "--generations", 3, "--out", tmp_path / "cli", "-j", 1)
    assert r.returncode == 0, r.stderr
    res = airdrop.identify(scen, data=data, jobs=1, **args)
    cli = json.loads((tmp_path / "cli" / "identified.json").read_text())
    assert res.summary["parameters"]["parachutes.main.cd"]["value"] == cli["parameters"]["parachutes.main.cd"]["value"]
    assert res.summary["parameters"]["parachutes.main.cd"]["value"] == pytest.approx(0.72, rel=1e-3)
    fit = pd.read_parquet(tmp_path / "cli" / "fit.parquet")
    assert np.array_equal(res.fit["v_up_mps_simulated"].to_numpy(), fit["v_up_mps_simulated"].to_numpy(), equal_nan=True)


def test_diagnose_api_writes_what_it_returns(tmp_path):
    # one diagnosis (they are slow): the API with out= runs the CLI's job function, which writes the files
    import yaml
    from truth import scenario, truth_flight

    d = truth_flight(noise={"altitude_m": 2.0, "v_up_mps": 0.3}, seed=3, bias={"altitude_m": 40.0})
    pd.DataFrame(d)[["time_s", "altitude_m", "v_up_mps"]].to_csv(tmp_path / "drop.csv", index=False)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scenario()))
    res = airdrop.diagnose(tmp_path / "s.yaml", data=tmp_path / "drop.csv", out=tmp_path / "api")
    written = json.loads((tmp_path / "api" / "diagnosis.json").read_text())
    assert res.summary["cause"] == written["cause"] == "sensor_bias"
    assert res.summary["effects"][0]["parameters"] == written["effects"][0]["parameters"]
    assert res.summary["gain"] == written["gain"]
    assert res.report == (tmp_path / "api" / "report.md").read_text()
    # the residual table: measured minus extended model is what the accepted bias leaves, about the noise
    resid = res.residuals["altitude_m_measured"] - res.residuals["altitude_m_extended"]
    assert abs(resid.mean()) < 1.0 and resid.std() == pytest.approx(2.0, rel=0.25)
    assert isinstance(res.extended_scenario, dict)


def test_plots_leave_the_notebook_backend_alone(tmp_path):
    # a notebook's backend (here pdf) must survive airdrop's figures: no matplotlib.use, no pyplot
    code = f"""
import sys, numpy as np, pandas as pd, matplotlib
matplotlib.use("pdf")
from airdrop.output.plots import diagnosis_plots
t = np.linspace(0, 10, 20)
out = diagnosis_plots({{"times": t, "data": np.c_[t], "baseline": np.c_[t + 1], "extended": np.c_[t]}}, ["altitude_m"],
                      {str(tmp_path)!r})
assert out[0].stat().st_size > 1000
print(matplotlib.get_backend().lower(), "matplotlib.pyplot" in sys.modules)
"""
    r = _py(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["pdf", "False"]


def test_load_set_takes_python_and_numpy_values():
    s = airdrop.load(reference_drop(), set={"environment.wind": {"model": "constant", "speed_mps": 4, "from_deg": 90},
                                            "parachutes.main.cd": np.float32(0.625), "name": "yes",
                                            "vehicle.inertia_kgm2": np.array([11.0, 21.0, 21.0])})
    assert s.scenario.environment.wind.speed_mps == 4.0 and s.scenario.parachutes[0].cd == 0.625
    assert s.name == "yes" and s.scenario.vehicle.inertia_kgm2 == [11.0, 21.0, 21.0]  # a string stays a string
