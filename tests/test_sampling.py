"""Samplers (Sobol', LHS) against analytic moments, determinism per sample index, and the --until-cep-ci rule."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import reference_drop, run_cli, write_yaml
from scipy import stats

from airdrop.errors import InputError
from airdrop.montecarlo.dispersion import DispersionPlan, Distribution, Factor
from airdrop.montecarlo.sampling import Sampler
from airdrop.montecarlo.stopping import Rounds, check_target

DISTS = [Distribution("normal", {"mean": 10.0, "sigma": 2.0}),
         Distribution("uniform", {"low": 0.0, "high": 360.0}),
         Distribution("lognormal", {"median": 1.5, "sigma_log": 0.3}),
         Distribution("truncated_normal", {"mean": 2.5, "sigma": 2.0, "low": 0.0, "high": math.inf})]
# analytic mean and variance of each (the lognormal: exp(mu + s^2/2), (exp(s^2) - 1) exp(2 mu + s^2))
TRUTH = [(10.0, 4.0), (180.0, 360.0 ** 2 / 12), (1.5 * math.exp(0.045), (math.exp(0.09) - 1) * 1.5 ** 2 * math.exp(0.09)),
         (float(stats.truncnorm.mean(-1.25, np.inf, 2.5, 2.0)), float(stats.truncnorm.var(-1.25, np.inf, 2.5, 2.0)))]


def plan(rho: float = 0.0) -> DispersionPlan:
    k = len(DISTS)
    corr = np.eye(k)
    corr[0, 3] = corr[3, 0] = rho
    return DispersionPlan([Factor(f"f{j}", j, 0.0, d) for j, d in enumerate(DISTS)], corr, np.linalg.cholesky(corr))


@pytest.mark.parametrize("kind, n", [("sobol", 1024), ("lhs", 1000)])
def test_qmc_marginal_moments_match_analytic(kind, n):
    x = plan().sample(7, 0, n, Sampler(kind, n))
    for j, (mean, var) in enumerate(TRUTH):
        sd = math.sqrt(var)
        # plain random sampling would miss the mean by ~sd/sqrt(n) = 0.03 sd; QMC/LHS an order less
        assert abs(x[:, j].mean() - mean) < 0.005 * sd, (kind, j)
        assert x[:, j].var(ddof=1) == pytest.approx(var, rel=0.03), (kind, j)
    if kind == "lhs":  # one point in each of the n strata of every coordinate
        u = stats.norm.cdf(plan().sample(7, 0, n, Sampler(kind, n))[:, 0], 10.0, 2.0)
        assert np.array_equal(np.sort(np.floor(u * n)), np.arange(n))


def test_sobol_keeps_the_copula_correlation():
    x = plan(rho=0.6).sample(3, 0, 2048, Sampler("sobol", 2048))
    z0 = (x[:, 0] - 10.0) / 2.0
    z3 = stats.norm.ppf(stats.truncnorm.cdf(x[:, 3], -1.25, np.inf, 2.5, 2.0))
    assert np.corrcoef(z0, z3)[0, 1] == pytest.approx(0.6, abs=0.02)


def test_sobol_sample_depends_on_seed_and_index_only():
    p = plan(0.3)
    whole = p.sample(11, 0, 100, Sampler("sobol", 100))
    chunked = np.vstack([p.sample(11, a, b, Sampler("sobol", 5000)) for a, b in ((0, 7), (7, 64), (64, 100))])
    assert np.array_equal(whole, chunked)
    assert np.array_equal(whole[40:50], p.sample(11, 40, 50, Sampler("sobol", 1)))
    assert not np.array_equal(whole, p.sample(12, 0, 100, Sampler("sobol", 100)))
    # the first 2^m points are balanced: each of 8 equal bins of a coordinate holds n/8 of them
    u = stats.norm.cdf(p.sample(11, 0, 64, Sampler("sobol"))[:, 0], 10.0, 2.0)
    assert np.array_equal(np.bincount(np.floor(u * 8).astype(int), minlength=8), np.full(8, 8))


def test_lhs_depends_on_n_but_not_on_chunking():
    p = plan()
    whole = p.sample(4, 0, 50, Sampler("lhs", 50))
    chunked = np.vstack([p.sample(4, a, b, Sampler("lhs", 50)) for a, b in ((0, 13), (13, 50))])
    assert np.array_equal(whole, chunked)
    assert not np.array_equal(whole, p.sample(4, 0, 50, Sampler("lhs", 60)))  # documented: strata depend on n


def test_random_sampler_is_todays_sampling():
    p = plan(0.4)
    assert np.array_equal(p.sample(2, 5, 30), p.sample(2, 5, 30, Sampler("random", 30)))


def test_bad_sampler_and_target():
    with pytest.raises(InputError, match="allowed: random, sobol, lhs"):
        Sampler("halton")
    with pytest.raises(InputError, match="between 0 and 100"):
        check_target(0.0, "random")
    with pytest.raises(InputError, match="lhs"):
        check_target(5.0, "lhs")


# ----------------------------------------------------------------------------- stopping rule
def _run_rounds(pct, n_max, seed=0):
    rng = np.random.default_rng(99)
    pts = rng.normal(0.0, 100.0, size=(n_max, 2))  # landing points about the nominal point
    r = Rounds(n_max, pct, {"north_m": 0.0, "east_m": 0.0}, seed)
    flown = []
    for lo, hi in r:
        flown.append((lo, hi))
        r.observe(np.array(["ok"] * (hi - lo)), pts[lo:hi, 0], pts[lo:hi, 1])
    return r, flown, pts


def test_until_cep_ci_stops_when_the_interval_is_tight():
    r, flown, pts = _run_rounds(5.0, 20000)
    assert r.met and r.done < 20000
    assert flown[0] == (0, 128) and all(b == c for (_, b), (c, _) in zip(flown, flown[1:]))  # contiguous rounds
    # recompute the final interval independently: percentile bootstrap of the median miss distance
    d = np.hypot(pts[:r.done, 0], pts[:r.done, 1])
    boot = stats.bootstrap((d,), np.median, n_resamples=2000, method="percentile", rng=np.random.default_rng(1))
    hw = 0.5 * (boot.confidence_interval.high - boot.confidence_interval.low) / np.median(d)
    assert hw * 100 < 5.0 * 1.15  # within the bootstrap's own resampling noise of the target
    # not far beyond what was needed: the previous checkpoint was not yet tight
    prev = r.history[-2]
    assert prev["half_width_pct"] > 5.0
    # a 1/sqrt(n) law: the half-width of the rounds falls with n
    hws = [h["half_width_pct"] for h in r.history]
    assert hws[-1] < hws[0]


def test_until_cep_ci_caps_at_n_and_is_deterministic():
    r, flown, _ = _run_rounds(0.5, 600)
    assert not r.met and r.done == 600 and flown[-1][1] == 600
    assert r.describe()["reason"].startswith("n_max")
    r2, flown2, _ = _run_rounds(0.5, 600)
    assert flown == flown2 and r.history == r2.history


def test_until_cep_ci_end_to_end(tmp_path):
    wind = {"model": "constant", "speed_mps": 3.0, "from_deg": 0.0}
    scen = {**reference_drop(**{"release.altitude_m": 400, "environment.wind": wind}),
            "dispersions": {"environment.wind.speed_mps": {"uniform": [1.0, 6.0]},
                            "environment.wind.from_deg": {"uniform": [0, 360]}}}
    path = write_yaml(tmp_path / "s.yaml", scen)
    r = run_cli("montecarlo", path, "-n", 4000, "--until-cep-ci", 12, "--sampler", "sobol", "--out", tmp_path / "mc",
                "-q", "--chunk-size", 50)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "mc" / "summary.json").read_text())
    st = s["stopping"]
    assert st["met"] and s["n"] == st["n_flown"] < 4000 and st["half_width_pct"] <= 12
    lo, hi = s["cep_estimates"]["empirical_ci95_m"]
    assert 100 * 0.5 * (hi - lo) / s["cep_m"] == pytest.approx(st["half_width_pct"])


# ----------------------------------------------------------------------------- total effects (SALib)
def test_total_effects_of_an_analytic_model():
    pytest.importorskip("SALib")
    from airdrop.montecarlo.sensitivity import analyse, design

    paths = ["z1", "z2", "z3"]
    n_base = 1024
    z = design(n_base, paths, seed=4)
    assert z.shape == (n_base * 5, 3)
    # Y = z1 + z1 z2 + 0 z3 with independent standard normals: Var = 2; S1 = (1/2, 0, 0), ST = (1, 1/2, 0)
    y = z[:, 0] + z[:, 0] * z[:, 1]
    cols = {"status": np.array(["ok"] * len(y)), "miss_distance_m": y, "peak_force_n": 3.0 * z[:, 2] + z[:, 1]}
    res = analyse(paths, cols, n_base, seed=4)["miss_distance_m"]["factors"]
    assert [res[p]["ST"] for p in paths] == pytest.approx([1.0, 0.5, 0.0], abs=0.06)
    assert [res[p]["S1"] for p in paths] == pytest.approx([0.5, 0.0, 0.0], abs=0.1)
    lin = analyse(paths, cols, n_base, seed=4)["peak_force_n"]["factors"]  # additive: ST = S1 = a^2 / sum a^2
    assert [lin[p]["ST"] for p in paths] == pytest.approx([0.0, 0.1, 0.9], abs=0.03)


def test_total_effects_in_summary(tmp_path):
    pytest.importorskip("SALib")
    wind = {"model": "constant", "speed_mps": 3.0, "from_deg": 0.0}
    scen = {**reference_drop(**{"release.altitude_m": 300, "environment.wind": wind}),
            "dispersions": {"environment.wind.speed_mps": {"uniform": [1.0, 6.0]},
                            "parachutes.main.cd": {"normal": {"sigma_pct": 3}}}}
    path = write_yaml(tmp_path / "s.yaml", scen)
    r = run_cli("montecarlo", path, "-n", 32, "--total-effects", 8, "--out", tmp_path / "mc", "-q")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "mc" / "summary.json").read_text())
    te = s["sensitivity"]["total_effect"]
    assert te["flights"] == 8 * 4 and te["n_base"] == 8
    rows = {row["input"]: row for row in s["sensitivity"]["outputs"]["miss_distance_m"]["ranking"]}
    # the drift is (wind speed) x (descent time): the wind speed dominates the miss distance
    assert rows["environment.wind.speed_mps"]["total_effect_index"] > rows["parachutes.main.cd"]["total_effect_index"]
    assert "first_order_index" in rows["parachutes.main.cd"]
    r = run_cli("montecarlo", path, "-n", 8, "--total-effects", 10, "--out", tmp_path / "bad", "-q")
    assert r.returncode == 2 and "power of two" in r.stderr
