"""Dispersion parsing and sampling (airdrop.montecarlo.dispersion) against independent truth.

Truth is the requested distribution itself (scipy.stats moments and Kolmogorov-Smirnov tests), the
closed-form Gaussian-copula rank correlation 6/pi asin(rho/2), and the (seed, i) sampling contract.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from airdrop.errors import InputError
from airdrop.montecarlo.dispersion import gust_seeds, parse_dispersions
from airdrop.scenario import load_scenario
from airdrop.scenario.compile import compile_scenario

SMALL = Path(__file__).parent / "data" / "mc_small.yaml"
N = 20_000


@pytest.fixture(scope="module")
def base():
    scen, base_dir, _ = load_scenario(SMALL)
    return scen, compile_scenario(scen, base_dir)


def plan_for(base, disp, cors=None):
    scen, comp = base
    return parse_dispersions(scen.model_copy(update={"dispersions": disp, "correlations": cors}), comp)


def draw(base, spec, path="vehicle.mass_kg", n=N, seed=7):
    return plan_for(base, {path: spec}).sample(seed, 0, n)[:, 0]


def ks_ok(x, dist):
    return stats.kstest(x, dist.cdf).pvalue > 1e-3


# ----------------------------------------------------------------------------- marginals
def test_normal_defaults_to_nominal_mean(base):
    nominal = base[1].p[base[1].index["vehicle.mass_kg"]]
    x = draw(base, {"normal": {"sigma": 3.0}})
    se = 3.0 / math.sqrt(N)
    assert abs(x.mean() - nominal) < 5 * se
    assert x.std(ddof=1) == pytest.approx(3.0, rel=0.03)
    assert ks_ok(x, stats.norm(nominal, 3.0))


def test_normal_sigma_pct_is_relative_to_the_mean(base):
    x = draw(base, {"normal": {"mean": 250.0, "sigma_pct": 4}})
    assert abs(x.mean() - 250.0) < 5 * 10.0 / math.sqrt(N)
    assert x.std(ddof=1) == pytest.approx(0.04 * 250.0, rel=0.03)
    assert ks_ok(x, stats.norm(250.0, 10.0))


@pytest.mark.parametrize("mean,sigma,low,high", [(100.0, 5.0, 97.0, 108.0), (0.8, 0.1, 0.7, None), (2.0, 1.0, None, 1.5)])
def test_truncated_normal_bounds_and_moments(base, mean, sigma, low, high):
    spec = {"mean": mean, "sigma": sigma, **({"low": low} if low is not None else {}),
            **({"high": high} if high is not None else {})}
    x = draw(base, {"truncated_normal": spec})
    lo, hi = (low if low is not None else -np.inf), (high if high is not None else np.inf)
    assert x.min() >= lo and x.max() <= hi
    truth = stats.truncnorm((lo - mean) / sigma, (hi - mean) / sigma, loc=mean, scale=sigma)
    assert abs(x.mean() - truth.mean()) < 5 * truth.std() / math.sqrt(N)
    assert x.std(ddof=1) == pytest.approx(truth.std(), rel=0.03)
    assert ks_ok(x, truth)


@pytest.mark.parametrize("spec", [[10.0, 30.0], {"low": 10.0, "high": 30.0}])
def test_uniform_list_or_mapping(base, spec):
    x = draw(base, {"uniform": spec})
    assert x.min() >= 10.0 and x.max() <= 30.0
    assert x.mean() == pytest.approx(20.0, abs=5 * (20 / math.sqrt(12)) / math.sqrt(N))
    assert x.std(ddof=1) == pytest.approx(20.0 / math.sqrt(12.0), rel=0.03)
    assert ks_ok(x, stats.uniform(10.0, 20.0))


def test_lognormal_median_defaults_to_nominal(base):
    nominal = base[1].p[base[1].index["parachutes.main.cd"]]
    x = draw(base, {"lognormal": {"sigma_log": 0.2}}, path="parachutes.main.cd")
    lx = np.log(x)
    assert abs(lx.mean() - math.log(nominal)) < 5 * 0.2 / math.sqrt(N)
    assert lx.std(ddof=1) == pytest.approx(0.2, rel=0.03)
    assert ks_ok(x, stats.lognorm(0.2, scale=nominal))
    x2 = draw(base, {"lognormal": {"sigma_log": 0.5, "median": 3.0}})
    assert np.median(x2) == pytest.approx(3.0, rel=0.03)


def test_describe_reports_the_theoretical_moments(base):
    plan = plan_for(base, {"vehicle.mass_kg": {"lognormal": {"sigma_log": 0.3, "median": 2.0}},
                           "parachutes.main.cd": {"truncated_normal": {"sigma": 0.1, "low": 0.75}}})
    d = {f["path"]: f for f in plan.describe()["factors"]}
    truth = stats.lognorm(0.3, scale=2.0)
    assert d["vehicle.mass_kg"]["expected_mean"] == pytest.approx(truth.mean())
    assert d["vehicle.mass_kg"]["expected_std"] == pytest.approx(truth.std())
    assert d["parachutes.main.cd"]["high"] is None  # one-sided: infinite bound -> null in JSON


# ----------------------------------------------------------------------------- correlation
def test_correlation_of_normal_factors(base):
    plan = plan_for(base, {"vehicle.mass_kg": {"normal": {"sigma": 2}}, "release.speed_mps": {"normal": {"sigma": 1}},
                           "parachutes.main.cd": {"normal": {"sigma_pct": 5}}},
                    [{"between": ["vehicle.mass_kg", "release.speed_mps"], "rho": 0.6},
                     {"between": ["parachutes.main.cd", "vehicle.mass_kg"], "rho": -0.3}])
    x = plan.sample(3, 0, N)
    r = np.corrcoef(x.T)
    assert r[0, 1] == pytest.approx(0.6, abs=5 * (1 - 0.36) / math.sqrt(N))
    assert r[0, 2] == pytest.approx(-0.3, abs=5 * (1 - 0.09) / math.sqrt(N))
    assert abs(r[1, 2]) < 5 / math.sqrt(N)  # a pair not listed stays uncorrelated
    assert x[:, 0].std(ddof=1) == pytest.approx(2.0, rel=0.03)  # marginals unchanged by the copula


def test_copula_rank_correlation_with_non_normal_marginals(base):
    rho = 0.7
    plan = plan_for(base, {"environment.wind.from_deg": {"uniform": [0, 360]},
                           "parachutes.main.cd": {"lognormal": {"sigma_log": 0.5}}},
                    [{"between": ["environment.wind.from_deg", "parachutes.main.cd"], "rho": rho}])
    x = plan.sample(11, 0, N)
    truth = 6.0 / math.pi * math.asin(rho / 2.0)  # Spearman rho of a Gaussian copula
    assert stats.spearmanr(x[:, 0], x[:, 1]).statistic == pytest.approx(truth, abs=0.02)
    assert ks_ok(x[:, 0], stats.uniform(0, 360))


def test_not_positive_definite_is_an_input_error(base):
    disp = {p: {"normal": {"sigma": 1}} for p in ("vehicle.mass_kg", "release.speed_mps", "release.altitude_m")}
    cors = [{"between": ["vehicle.mass_kg", "release.speed_mps"], "rho": 0.9},
            {"between": ["vehicle.mass_kg", "release.altitude_m"], "rho": 0.9},
            {"between": ["release.speed_mps", "release.altitude_m"], "rho": -0.9}]
    with pytest.raises(InputError, match="not positive definite"):
        plan_for(base, disp, cors)


# ----------------------------------------------------------------------------- the (seed, i) contract
def test_sample_i_depends_on_seed_and_i_only(base):
    plan = plan_for(base, {"vehicle.mass_kg": {"normal": {"sigma": 2}}, "environment.wind.from_deg": {"uniform": [0, 360]}},
                    [{"between": ["vehicle.mass_kg", "environment.wind.from_deg"], "rho": 0.4}])
    whole = plan.sample(5, 0, 100)
    np.testing.assert_array_equal(whole[37:61], plan.sample(5, 37, 61))
    np.testing.assert_array_equal(whole[:1], plan.sample(5, 0, 1))
    assert not np.allclose(whole, plan.sample(6, 0, 100))
    np.testing.assert_array_equal(gust_seeds(5, 0, 40)[10:20], gust_seeds(5, 10, 20))
    assert len(set(gust_seeds(5, 0, 40))) == 40


def test_set_override_of_one_dispersion_keeps_the_others(base):
    scen, base_dir, _ = load_scenario(SMALL, ["dispersions.environment.wind.speed_mps={normal: {mean: 4, sigma: 0.5}}"])
    plan = parse_dispersions(scen, compile_scenario(scen, base_dir))
    original = plan_for(base, base[0].dispersions, base[0].correlations)
    assert plan.paths == original.paths  # same factors, same order
    j = plan.paths.index("environment.wind.speed_mps")
    assert plan.factors[j].dist.kind == "normal" and plan.factors[j].dist.params == {"mean": 4.0, "sigma": 0.5}
    a, b = plan.sample(1, 0, 50), original.sample(1, 0, 50)
    np.testing.assert_array_equal(np.delete(a, j, axis=1), np.delete(b, j, axis=1))
    nested = plan_for(base, {"vehicle": {"mass_kg": {"normal": {"sigma": 2}}, "inertia_kgm2": {"1": {"uniform": [1, 2]}}}})
    assert nested.paths == ["vehicle.mass_kg", "vehicle.inertia_kgm2.1"]


def test_fingerprint_follows_the_plan(base):
    a = plan_for(base, {"vehicle.mass_kg": {"normal": {"sigma": 2}}})
    assert a.fingerprint() == plan_for(base, {"vehicle.mass_kg": {"normal": {"sigma": 2.0}}}).fingerprint()
    assert a.fingerprint() != plan_for(base, {"vehicle.mass_kg": {"normal": {"sigma": 3}}}).fingerprint()


# ----------------------------------------------------------------------------- bad input
BAD = [
    ({"vehicle.mas_kg": {"normal": {"sigma": 1}}}, None, "did you mean 'vehicle.mass_kg'"),
    ({"vehicle": {"mas_kg": {"normal": {"sigma": 1}}}}, None, "did you mean 'vehicle.mass_kg'"),
    ({"vehicle": 5}, None, "not a numeric parameter"),
    ({"parachutes.nope.cd": {"normal": {"sigma": 1}}}, None, "not a numeric parameter"),
    ({"vehicle.mass_kg": {"norml": {"sigma": 1}}}, None, "did you mean 'normal'"),
    ({"vehicle.mass_kg": {"normal": {"sigma": 1}, "uniform": [0, 1]}}, None, "give one distribution"),
    ({"vehicle.mass_kg": {"normal": {}}}, None, "exactly one of sigma"),
    ({"vehicle.mass_kg": {"normal": {"sigma": 1, "sigma_pct": 2}}}, None, "exactly one of sigma"),
    ({"vehicle.mass_kg": {"normal": {"sigma": -1}}}, None, "must be positive"),
    ({"vehicle.mass_kg": {"normal": {"sigma": "two"}}}, None, "finite number"),
    ({"vehicle.mass_kg": {"normal": {"sd": 1}}}, None, "unknown key 'sd'"),
    ({"environment.wind.speed_mps": {"normal": {"sigma_pct": 10}}}, None, "mean, which is 0"),
    ({"vehicle.mass_kg": {"uniform": [5, 1]}}, None, "must be below high"),
    ({"vehicle.mass_kg": {"uniform": [1, 2, 3]}}, None, r"\[low, high\]"),
    ({"vehicle.mass_kg": {"truncated_normal": {"sigma": 1}}}, None, "low and/or high"),
    ({"vehicle.mass_kg": {"truncated_normal": {"sigma": 1, "low": 5, "high": 4}}}, None, "must be below high"),
    ({"vehicle.mass_kg": {"truncated_normal": {"sigma": 1, "low": 500}}}, None, "almost none"),
    ({"vehicle.mass_kg": {"lognormal": {"median": 100}}}, None, "sigma_log"),
    ({"environment.wind.speed_mps": {"lognormal": {"sigma_log": 0.1}}}, None, "median must be positive"),
    ({"vehicle.mass_kg": {"normal": {"sigma": 1}}}, [{"between": ["vehicle.mass_kg", "release.speed_mps"], "rho": 0.5}],
     "not a dispersed factor"),
    ({"vehicle.mass_kg": {"normal": {"sigma": 1}}, "release.speed_mps": {"normal": {"sigma": 1}}},
     [{"between": ["vehicle.mass_kg", "release.speed_mps"], "rho": 1.0}], "strictly between"),
    ({"vehicle.mass_kg": {"normal": {"sigma": 1}}}, [{"between": ["vehicle.mass_kg", "vehicle.mass_kg"], "rho": 0.1}],
     "itself"),
    ({"vehicle.mass_kg": {"normal": {"sigma": 1}}, "release.speed_mps": {"normal": {"sigma": 1}}},
     [{"between": ["vehicle.mass_kg", "release.speed_mps"], "rho": 0.1},
      {"between": ["release.speed_mps", "vehicle.mass_kg"], "rho": 0.2}], "already correlated"),
    ({"vehicle.mass_kg": {"normal": {"sigma": 1}}, "release.speed_mps": {"normal": {"sigma": 1}}},
     [{"between": ["vehicle.mass_kg", "release.speed_mps"], "r": 0.1}], "unknown key 'r'"),
]


@pytest.mark.parametrize("disp,cors,message", BAD)
def test_bad_dispersion_is_a_clear_input_error(base, disp, cors, message):
    with pytest.raises(InputError, match=message):
        plan_for(base, disp, cors)


def test_paper_scenario_lists_every_factor_of_the_paper():
    scen, base_dir, _ = load_scenario(None)
    plan = parse_dispersions(scen, compile_scenario(scen, base_dir))
    paths = set(plan.paths)
    needed = {"release.speed_mps", "release.altitude_m", "vehicle.mass_kg", "vehicle.inertia_kgm2.0",
              "vehicle.inertia_kgm2.1", "vehicle.inertia_kgm2.2", "sequence.test_eject.when.dynamic_pressure_pa",
              "sequence.main_deploy.reef.main", "environment.wind.speed_mps", "environment.wind.from_deg"}
    needed |= {f"parachutes.{c.name}.cd" for c in scen.parachutes} | {f"parachutes.{c.name}.offset_m" for c in scen.parachutes}
    needed |= {f"sequence.{e.name}.when.{'time_s' if e.when.time_s is not None else 'after.delay_s'}"
               for e in scen.sequence if e.when.time_s is not None or e.when.after is not None}
    assert needed <= paths, needed - paths
    assert scen.environment.wind.speed_mps == 0  # the nominal landing is the windless ideal point
    direction = {f.path: f.dist for f in plan.factors}["environment.wind.from_deg"]
    assert direction.kind == "uniform" and direction.params == {"low": 0.0, "high": 360.0}
