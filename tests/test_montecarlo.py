"""The montecarlo job: reproducibility across jobs, backends, chunking and N; resume after kill -9;
failed samples; the output contract; bad input before anything runs.

Expected values are recomputed here from the sample table, the dispersion plan or an independent
nominal flight, never copied from an earlier run.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import run_cli
from pandas.testing import assert_frame_equal

from airdrop.core import layout as L
from airdrop.errors import InputError
from airdrop.montecarlo import job as job_module
from airdrop.montecarlo import runner as mc
from airdrop.montecarlo.dispersion import parse_dispersions
from airdrop.montecarlo.folder import PLOT_FILES
from airdrop.scenario import load_scenario
from airdrop.scenario.compile import compile_scenario, run_one

SMALL = Path(__file__).parent / "data" / "mc_small.yaml"
CLI = [sys.executable, "-m", "airdrop.cli"]


def run(out, **kw):
    kw.setdefault("quiet", True)
    return mc.run_montecarlo(kw.pop("scenario", SMALL), out, **kw)


def table(out):
    return pd.read_parquet(Path(out) / "samples.parquet")


def cli(*args, timeout=120):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    """N = 200, one job, chunks of 7: the reference table and summary."""
    out = tmp_path_factory.mktemp("ref")
    summary = run(out, n=200, seed=42, jobs=1, chunk_size=7, plots=True)
    return out, summary, table(out)


# ----------------------------------------------------------------------------- reproducibility
def _run_only(summary: dict) -> dict:
    """The summary without what says how this invocation ran (backend, workers, plots)."""
    return {k: v for k, v in summary.items() if k not in ("execution", "plots")}


def test_jobs_and_chunking_do_not_change_the_table(ref, tmp_path):
    run(tmp_path, n=200, seed=42, jobs=2, chunk_size=23)  # two threads (the default backend)
    assert_frame_equal(table(tmp_path), ref[2], check_exact=True)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert _run_only(s) == _run_only(json.loads((ref[0] / "summary.json").read_text()))
    assert s["execution"] == {"backend": "threads", "workers": 2, "chunks": 9, "chunks_flown": 9, "chunks_reused": 0}
    assert json.loads((tmp_path / "manifest.json").read_text())["execution"] == s["execution"]
    assert ref[1]["execution"]["workers"] == 1


def test_loky_processes_give_the_same_table(ref, tmp_path):
    s = run(tmp_path, n=40, seed=42, jobs=2, backend="loky", chunk_size=9)
    assert_frame_equal(table(tmp_path), ref[2].iloc[:40], check_exact=True)
    assert s["execution"]["backend"] == "loky" and s["execution"]["workers"] == 2


def test_dask_local_cluster_gives_the_same_table(ref, tmp_path):
    distributed = pytest.importorskip("distributed")
    # in-process workers keep the test quick (no numba load per worker); the path through joblib's
    # dask backend and a distributed.Client(address) is the one a real cluster takes
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        run(tmp_path, n=60, seed=42, backend="dask", scheduler=cluster.scheduler_address, chunk_size=10)
    assert_frame_equal(table(tmp_path), ref[2].iloc[:60], check_exact=True)


def test_dask_worker_processes_give_the_same_table(ref, tmp_path):
    pytest.importorskip("distributed")
    # no scheduler: the runner starts a local cluster of --jobs worker processes, as on a real
    # cluster each worker unpickles the job and loads the compiled kernel itself
    s = run(tmp_path, n=12, seed=42, jobs=2, backend="dask", chunk_size=6)
    assert_frame_equal(table(tmp_path), ref[2].iloc[:12], check_exact=True)
    assert s["execution"] == {"backend": "dask", "workers": 2, "chunks": 2, "chunks_flown": 2, "chunks_reused": 0}


def test_first_samples_do_not_depend_on_n(ref, tmp_path):
    run(tmp_path, n=50, seed=42, jobs=1)
    assert_frame_equal(table(tmp_path), ref[2].iloc[:50], check_exact=True)
    run(tmp_path / "other", n=50, seed=43, jobs=1)
    assert not np.allclose(table(tmp_path / "other")["vehicle.mass_kg"], ref[2]["vehicle.mass_kg"].iloc[:50])


def test_turbulence_seed_comes_from_seed_and_sample(tmp_path):
    turb = ["environment.turbulence={sigma_mps: 1.5, length_scale_m: 200}"]
    run(tmp_path / "a", n=8, seed=3, jobs=1, chunk_size=3, overrides=turb)
    run(tmp_path / "b", n=8, seed=3, jobs=2, chunk_size=5, overrides=turb)
    a, b = table(tmp_path / "a"), table(tmp_path / "b")
    assert_frame_equal(a, b, check_exact=True)
    assert a["turbulence_seed"].nunique() == 8
    run(tmp_path / "calm", n=8, seed=3, jobs=1)
    calm = table(tmp_path / "calm")
    assert_frame_equal(a[calm.columns[:9]], calm[calm.columns[:9]], check_exact=True)  # same dispersed inputs...
    assert not np.allclose(a["landing_east_m"], calm["landing_east_m"])  # ...but gusty flights


# ----------------------------------------------------------------------------- contract
def test_table_and_summary_contract(ref):
    out, s, df = ref
    scen, base, _ = load_scenario(SMALL)
    comp = compile_scenario(scen, base)
    plan = parse_dispersions(scen, comp)
    events = comp.event_names
    fields = ["time_s", "altitude_m", "qbar_pa", "pitot_qbar_pa", "alpha_deg", "airspeed_mps", "force_n"]
    needed = ["sample", "status", "error", *plan.paths, "landing_time_s", "landing_north_m", "landing_east_m",
              "miss_distance_m", *[f"{e}_{f}" for e in events for f in fields], "max_qbar_pa", "peak_force_n"]
    assert set(needed) <= set(df.columns)
    assert df["sample"].tolist() == list(range(200))
    ok = df["status"] == "ok"
    assert ok.mean() > 0.95 and df.loc[~ok, "error"].notna().all()
    # the dispersed inputs are the plan's samples for (seed, i)
    np.testing.assert_array_equal(df[plan.paths].to_numpy(), plan.sample(42, 0, 200))
    # miss distance from an independent nominal (undisturbed) flight
    nom = run_one(comp, trajectory=False)
    n0, e0 = nom.summary[L.S_LAND_NORTH], nom.summary[L.S_LAND_EAST]
    assert s["nominal_landing"]["north_m"] == pytest.approx(n0) and s["nominal_landing"]["east_m"] == pytest.approx(e0)
    miss = np.hypot(df["landing_north_m"] - n0, df["landing_east_m"] - e0)
    np.testing.assert_allclose(df["miss_distance_m"], miss, rtol=1e-12)
    # one sample re-flown alone gives the same landing and event state
    i = int(np.flatnonzero(ok)[17])
    p = comp.p.copy()
    p[plan.slots] = df.loc[i, plan.paths].to_numpy(float)
    f = run_one(comp, p, trajectory=False)
    assert df.loc[i, "landing_north_m"] == f.summary[L.S_LAND_NORTH]
    assert df.loc[i, f"{events[0]}_alpha_deg"] == f.events[0, L.R_ALPHA]
    assert df.loc[i, "peak_force_n"] == f.summary[L.S_PEAK_FORCE]
    # summary statistics recomputed from the table (landed samples)
    miss = miss[ok]
    dn, de = df.loc[ok, "landing_north_m"] - n0, df.loc[ok, "landing_east_m"] - e0
    assert s["n"] == 200 and s["n_failed"] == (~ok).sum() and s["seed"] == 42
    assert s["cep_m"] == pytest.approx(np.median(miss)) == s["cep_estimates"]["empirical_m"]
    lo, hi = s["cep_estimates"]["empirical_ci95_m"]
    assert lo < s["cep_m"] < hi
    for key in ("rayleigh_m", "rand234_m", "bivariate_normal_exact_m"):
        assert s["cep_estimates"][key] > 0
    assert s["miss_distance"]["mean_m"] == pytest.approx(miss.mean())
    assert s["miss_distance"]["std_m"] == pytest.approx(miss.std(ddof=1))
    assert s["miss_distance"]["max_m"] == pytest.approx(miss.max())
    for axis, x in (("north", dn), ("east", de)):
        a = s[axis]
        assert a["mean_m"] == pytest.approx(x.mean()) and a["std_m"] == pytest.approx(x.std(ddof=1))
        assert a["cep_m"] == pytest.approx(np.median(np.abs(x)))
        assert {"skewness", "kurtosis"} <= set(a) and {"shapiro_p", "dagostino_p", "anderson_stat"} <= set(a["normality"])
    assert [e["k"] for e in s["ellipses"] if e["kind"] == "sigma"] == [1, 2, 3]
    aoa = s["aoa_at_ejection"]
    assert aoa["event"] == "main_deploy"  # the scenario's only pitot-triggered event
    alpha = df["main_deploy_alpha_deg"].dropna()  # the samples in which the event fired
    assert aoa["n"] == len(alpha) and aoa["share_below_threshold"] == pytest.approx(np.mean(alpha < 20))
    ranked = s["sensitivity"]["outputs"]["miss_distance_m"]["ranking"]
    assert {r["input"] for r in ranked} == set(plan.paths)
    assert ranked[0]["input"] == "environment.wind.speed_mps"  # ~2 m/s drift over a ~150 s descent dominates
    assert s["sensitivity"]["outputs"]["peak_force_n"]["ranking"]
    report = (out / "report.md").read_text()
    assert "779.05" in report and f"{s['cep_m']:.2f}" in report and "inputs" in report
    for name in PLOT_FILES:
        assert (out / name).stat().st_size > 1000
    json.dumps(s, allow_nan=False)
    assert json.loads((out / "manifest.json").read_text())["status"] == "complete"


def test_ejection_event_is_configurable(ref, tmp_path):
    with pytest.raises(InputError, match="no such event"):
        run(tmp_path, n=5, ejection="nope")
    s = run(tmp_path, n=20, seed=42, ejection="main_deploy")
    assert s["aoa_at_ejection"]["event"] == "main_deploy"


# ----------------------------------------------------------------------------- failures
def test_failed_samples_are_recorded_and_the_run_goes_on(tmp_path):
    # higher drops need more solver steps: a step cap of 400 stops part of them (128 steps at 300 m,
    # 680 at 3000 m for this scenario)
    s = run(tmp_path, n=40, seed=1, chunk_size=9,
            overrides=["solver.max_steps=400", "dispersions={release.altitude_m: {uniform: [300, 3000]}}",
                       "correlations=[]"])
    df = table(tmp_path)
    bad = df["status"] == "failed"
    assert 0 < bad.sum() < len(df) and s["n_failed"] == bad.sum()
    assert df.loc[bad, "error"].str.startswith("step cap").all()
    assert df.loc[bad, "landing_north_m"].isna().all() and df.loc[~bad, "landing_north_m"].notna().all()
    assert df.loc[~bad, "error"].isna().all()
    assert df.loc[bad, "release.altitude_m"].min() > df.loc[~bad, "release.altitude_m"].min()
    assert s["miss_distance"]["n"] == (~bad).sum()


@pytest.mark.parametrize("jobs", [1, 2])  # in this thread, and on two worker threads
def test_a_kernel_exception_fails_only_its_sample(tmp_path, monkeypatch, jobs):
    real = job_module.run_batch
    heavy = 100.0  # nominal mass: samples above it "crash" the kernel

    def fragile(comp, P, gtabs=None):
        if (P[:, L.G_MASS] > heavy).any():
            raise ZeroDivisionError("division by zero")
        return real(comp, P, gtabs)

    monkeypatch.setattr(job_module, "run_batch", fragile)
    run(tmp_path, n=12, seed=2, jobs=jobs, chunk_size=5)
    df = table(tmp_path)
    crashed = df["vehicle.mass_kg"] > heavy
    assert crashed.any() and (~crashed).any()
    assert (df.loc[crashed, "status"] == "failed").all() and (df.loc[~crashed, "status"] == "ok").all()
    assert df.loc[crashed, "error"].str.contains("ZeroDivisionError").all()


# ----------------------------------------------------------------------------- resume
def test_resume_after_kill_9(tmp_path):
    out = tmp_path / "killed"
    slow = ["--set", "solver.max_step_s=0.02"]  # ~0.07 s per flight: the run lasts a few seconds
    n, k = 24, 2
    args = ["montecarlo", SMALL, "-n", n, "--seed", 9, "--jobs", 1, "--chunk-size", k, "--out", out, *slow]
    proc = subprocess.Popen([*CLI, *map(str, args)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    chunks = out / "chunks"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and len(list(chunks.glob("chunk_*.parquet"))) < 2 and proc.poll() is None:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in chunks.glob("chunk_*.parquet")}
    assert 2 <= len(done) < n // k, "the run must be killed part-way"
    assert not (out / "samples.parquet").exists()
    with pytest.raises(InputError, match="seed"):
        run(out, n=n, seed=10, overrides=slow[1:], resume=True)
    r = cli("montecarlo", SMALL, "-n", n, "--seed", 9, "--out", out, "--resume", *slow, "--set", "vehicle.mass_kg=101")
    assert r.returncode == 2 and "scenario_hash" in r.stderr
    s = run(out, n=n, seed=9, overrides=slow[1:], resume=True, keep_chunks=True)
    assert s["_run"]["chunks_reused"] == len(done)
    for p, stamp in done.items():  # the finished chunks were kept, not flown again
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamp
    run(tmp_path / "whole", n=n, seed=9, jobs=2, overrides=slow[1:])  # unbroken, other chunking
    assert_frame_equal(table(out), table(tmp_path / "whole"), check_exact=True)


# ----------------------------------------------------------------------------- command line
def test_cli_runs_quietly_without_a_terminal_and_guards_its_output(tmp_path):
    r = cli("montecarlo", SMALL, "-n", 6, "--jobs", 1, "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == "" and "6 samples (0 failed)" in r.stdout
    r = cli("montecarlo", SMALL, "-n", 6, "--out", tmp_path)
    assert r.returncode == 2 and "--overwrite" in r.stderr


@pytest.mark.parametrize("dispersions,message", [
    ({"vehicle.mass_kgs": {"normal": {"sigma": 1}}}, "did you mean 'vehicle.mass_kg'"),
    ({"vehicle.mass_kg": {"gamma": {"k": 1}}}, "unknown distribution 'gamma'"),
])
def test_bad_dispersion_exits_2_before_running(tmp_path, dispersions, message):
    data = yaml.safe_load(SMALL.read_text())
    data["dispersions"] = dispersions
    data.pop("correlations")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    r = run_cli("montecarlo", bad, "-n", 5, "--out", out)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert not out.exists()
    r = run_cli("validate", bad)
    assert r.returncode == 2 and message in r.stderr


def test_bad_options_are_input_errors(tmp_path, monkeypatch):
    for kw, message in (({"n": 0}, "at least one"), ({"seed": -1}, "non-negative"), ({"jobs": 0}, "--jobs"),
                        ({"backend": "spark"}, "threads, loky, dask"), ({"scheduler": "tcp://x:1"}, "needs --backend dask"),
                        ({"chunk_size": 0}, "chunk-size"), ({"resume": True}, "nothing to resume")):
        with pytest.raises(InputError, match=message):
            run(tmp_path / "x", **{"n": 5, **kw})
    monkeypatch.setitem(sys.modules, "distributed", None)  # Dask not installed
    with pytest.raises(InputError, match=r"airdrop\[dask\]"):
        run(tmp_path / "x", n=5, backend="dask")
    assert not (tmp_path / "x").exists()
