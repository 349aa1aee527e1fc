"""Tests of airdrop.montecarlo.statistics against independent truth.

Truth comes from closed forms (Rayleigh / Rice / folded-normal medians, chi-square(2)
ellipse contents, theoretical partial correlations and variance shares) or from brute-force
seeded Monte Carlo; no expected value is taken from the module's own output.
"""

import json
import math
import warnings

import numpy as np
import pytest
from scipy import stats

from airdrop.montecarlo import statistics as st

SQRT_2LN2 = math.sqrt(2.0 * math.log(2.0))  # 1.17741 (median of a unit Rayleigh)


def _cov(sig_major, sig_minor, bearing_deg):
    """Covariance in (north, east) with the major axis at bearing_deg clockwise from north."""
    t = math.radians(bearing_deg)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    return rot @ np.diag([sig_major**2, sig_minor**2]) @ rot.T


def _draw(rng, mu, cov, n):
    return rng.standard_normal((n, 2)) @ np.linalg.cholesky(cov).T + np.asarray(mu, float)


def _json_ok(obj):
    json.dumps(obj, allow_nan=False)  # raises on NaN/inf or numpy scalars


# ------------------------------------------------------------------ exact bivariate CEP
@pytest.mark.parametrize("sigma", [1.0, 153.0, 1084.0])
def test_exact_cep_circular_is_sqrt_2ln2_sigma(sigma):
    cep = st.bivariate_normal_cep([0.0, 0.0], np.eye(2) * sigma**2)
    assert cep == pytest.approx(SQRT_2LN2 * sigma, rel=1e-6)
    assert cep == pytest.approx(1.1774 * sigma, rel=1e-4)
    # R95 of a circular normal: sigma * sqrt(-2 ln 0.05) (Rayleigh quantile)
    r95 = st.bivariate_normal_cep([0.0, 0.0], np.eye(2) * sigma**2, p=0.95)
    assert r95 == pytest.approx(sigma * math.sqrt(-2.0 * math.log(0.05)), rel=1e-6)


@pytest.mark.parametrize("mu,sigma", [((3.0, 4.0), 2.0), ((300.0, -120.0), 153.0), ((1e4, 0.0), 3.0)])
def test_exact_cep_offset_circular_matches_rice_median(mu, sigma):
    # |X| for X ~ N(mu, sigma^2 I) is Rice(|mu|/sigma, scale=sigma)
    truth = stats.rice.ppf(0.5, math.hypot(*mu) / sigma, scale=sigma)
    assert st.bivariate_normal_cep(mu, np.eye(2) * sigma**2) == pytest.approx(truth, rel=1e-6)


def test_exact_cep_degenerate_line_matches_folded_normal():
    # all mass on the north axis: CEP = median |x|, x ~ N(m, s^2) (folded normal)
    s = 1084.0
    assert st.bivariate_normal_cep([0, 0], np.diag([s**2, 0.0])) == pytest.approx(
        stats.norm.ppf(0.75) * s, rel=1e-6)
    assert st.bivariate_normal_cep([300.0, 0], np.diag([s**2, 0.0])) == pytest.approx(
        stats.foldnorm.ppf(0.5, 300.0 / s, scale=s), rel=1e-6)
    # a tiny but non-zero minor axis goes through the quadrature branch and agrees
    assert st.bivariate_normal_cep([300.0, 0], np.diag([s**2, 1e-6])) == pytest.approx(
        stats.foldnorm.ppf(0.5, 300.0 / s, scale=s), rel=1e-6)


CASES = [  # paper-like dispersion: sigma 1084 m along-track, 153 m cross-track
    ((0.0, 0.0), _cov(1084.0, 153.0, 0.0)),
    ((300.0, 0.0), _cov(1084.0, 153.0, 0.0)),
    ((300.0, -120.0), _cov(1084.0, 153.0, 30.0)),
    ((0.0, 900.0), _cov(400.0, 100.0, 0.0)),  # offset along the minor axis
]


@pytest.mark.parametrize("mu,cov", CASES)
def test_exact_cep_elliptical_matches_brute_force_monte_carlo(mu, cov):
    x = _draw(np.random.default_rng(20240601), mu, cov, 2_000_000)
    d = np.hypot(x[:, 0], x[:, 1])
    mc_cep = np.median(d)
    cep = st.bivariate_normal_cep(mu, cov)
    assert cep == pytest.approx(mc_cep, rel=5e-3)
    # the probability function itself, at another radius, within 4 binomial SE
    r = 1.7 * cep
    frac = np.mean(d <= r)
    p = st.bivariate_normal_prob_in_circle(r, mu, cov)
    assert abs(p - frac) < 4 * math.sqrt(frac * (1 - frac) / d.size)


def test_exact_cep_rejects_invalid_covariance():
    with pytest.raises(ValueError):
        st.bivariate_normal_cep([0, 0], [[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(ValueError):
        st.bivariate_normal_cep([0, 0], np.eye(2), p=1.0)


# ---------------------------------------------------------------------- cep_estimates
def test_cep_estimates_circular_sample_all_near_1p1774_sigma():
    sigma = 100.0
    x = _draw(np.random.default_rng(1), (0, 0), np.eye(2) * sigma**2, 20_000)
    r = st.cep_estimates(x[:, 0], x[:, 1], n_boot=500)
    truth = SQRT_2LN2 * sigma
    # sampling error: sigma-based ~0.4 %, median ~0.5 % (1 SE); Grubbs-Patnaik bias 0.7 %
    tol = {"empirical_m": 0.02, "rayleigh_m": 0.01, "rand234_m": 0.01, "grubbs_m": 0.015,
           "grubbs_centered_m": 0.015, "bivariate_normal_exact_m": 0.01,
           "bivariate_normal_exact_centered_m": 0.01}
    for key, rel in tol.items():
        assert r[key] == pytest.approx(truth, rel=rel), key
    lo, hi = r["empirical_ci95_m"]
    assert lo < truth < hi
    _json_ok(r)


def test_rand234_within_documented_accuracy_for_moderate_ellipticity():
    # RAND-234 is quoted as accurate to ~1 % for sigma_min/sigma_max >= 0.3;
    # truth is the exact CEP of the generating distribution (validated above by MC)
    for ratio, bearing in ((1.0, 0.0), (0.6, 45.0), (0.3, 120.0)):
        cov = _cov(500.0, 500.0 * ratio, bearing)
        x = _draw(np.random.default_rng(7), (0, 0), cov, 100_000)
        r = st.cep_estimates(x[:, 0], x[:, 1], n_boot=50)
        truth = st.bivariate_normal_cep([0, 0], cov)
        assert r["rand234_m"] == pytest.approx(truth, rel=0.015), ratio
        assert r["empirical_m"] == pytest.approx(truth, rel=0.015), ratio


def test_cep_estimates_paper_like_offset_dispersion():
    mu, cov = (300.0, 0.0), _cov(1084.0, 153.0, 0.0)
    x = _draw(np.random.default_rng(11), mu, cov, 50_000)
    r = st.cep_estimates(x[:, 0], x[:, 1], n_boot=200)
    truth = np.median(np.hypot(*_draw(np.random.default_rng(12), mu, cov, 2_000_000).T))
    truth_centered = np.median(np.hypot(*_draw(np.random.default_rng(13), (0, 0), cov,
                                               2_000_000).T))
    assert r["empirical_m"] == pytest.approx(truth, rel=0.015)
    assert r["bivariate_normal_exact_m"] == pytest.approx(truth, rel=0.01)
    assert r["bivariate_normal_exact_centered_m"] == pytest.approx(truth_centered, rel=0.01)
    assert r["grubbs_m"] == pytest.approx(truth, rel=0.03)  # Grubbs-Patnaik: a few %
    # sigma_min/sigma_max = 0.14 is outside RAND-234's range: it underestimates
    assert r["rand234_m"] < 0.97 * truth_centered
    # the circular Rayleigh estimate is far off for such an elongated dispersion
    assert r["rayleigh_m"] > 1.1 * truth_centered
    assert r["mean_north_m"] == pytest.approx(300.0, abs=4 * 1084 / math.sqrt(50_000))
    assert r["std_east_m"] == pytest.approx(153.0, rel=0.02)


def test_bootstrap_ci_covers_true_median_at_nominal_rate_and_is_tight():
    sigma, n, reps = 1.0, 400, 60
    truth = SQRT_2LN2 * sigma  # median miss distance of a circular normal about its centre
    rng = np.random.default_rng(5)
    hits, widths = 0, []
    for _ in range(reps):
        x = _draw(rng, (0, 0), np.eye(2), n)
        lo, hi = st.cep_estimates(x[:, 0], x[:, 1], n_boot=500, rng_seed=3)["empirical_ci95_m"]
        hits += lo <= truth <= hi
        widths.append(hi - lo)
    assert hits / reps >= 0.85
    # asymptotic width of a 95 % CI of a median: 2*1.96*sqrt(1/(4n))/f(median),
    # Rayleigh pdf at its median f = m exp(-m^2/2) = SQRT_2LN2/2
    expected = 2 * 1.96 * math.sqrt(0.25 / n) / (SQRT_2LN2 * 0.5)
    assert 0.7 * expected < np.mean(widths) < 1.4 * expected


def test_bootstrap_is_deterministic_for_a_seed():
    x = _draw(np.random.default_rng(9), (0, 0), np.eye(2), 300)
    a = st.cep_estimates(x[:, 0], x[:, 1], n_boot=300, rng_seed=4)["empirical_ci95_m"]
    b = st.cep_estimates(x[:, 0], x[:, 1], n_boot=300, rng_seed=4)["empirical_ci95_m"]
    assert a == b


def test_axis_cep_is_folded_normal_median():
    x = np.random.default_rng(2).normal(300.0, 1084.0, 200_000)
    truth = stats.foldnorm.ppf(0.5, 300.0 / 1084.0, scale=1084.0)
    assert st.axis_cep(x) == pytest.approx(truth, rel=0.01)
    assert st.axis_cep([-3.0, 1.0, 2.0]) == 2.0  # median of |x| = {3, 1, 2}


# ------------------------------------------------------------------------ axis_stats
def test_normality_normal_sample_mostly_passes_and_exponential_always_fails():
    passes = 0
    for seed in range(20):
        rng = np.random.default_rng(100 + seed)
        normal = st.axis_stats(rng.normal(5.0, 2.0, 1000))["normality"]
        passes += normal["normal"]
        expo = st.axis_stats(rng.exponential(2.0, 1000))["normality"]
        assert expo["normal"] is False
        for k in ("shapiro_p", "dagostino_p", "ks_lilliefors_p", "jarque_bera_p"):
            assert expo[k] < 0.01, k
        assert expo["anderson_stat"] > expo["anderson_critical_5pct"]
    # five tests at 5 % each on normal data: the joint verdict holds most of the time
    assert passes >= 12


def test_axis_stats_moments_against_known_distributions():
    rng = np.random.default_rng(3)
    n = 100_000
    g = st.axis_stats(rng.normal(300.0, 1084.0, n))
    assert g["mean_m"] == pytest.approx(300.0, abs=4 * 1084 / math.sqrt(n))
    assert g["std_m"] == pytest.approx(1084.0, rel=0.01)
    assert abs(g["skewness"]) < 0.05 and abs(g["kurtosis"]) < 0.1
    assert g["cep_m"] == pytest.approx(stats.foldnorm.ppf(0.5, 300 / 1084, scale=1084), rel=0.01)
    e = st.axis_stats(rng.exponential(1.0, n))
    assert e["skewness"] == pytest.approx(2.0, abs=0.15)  # exponential: skew 2
    assert e["kurtosis"] == pytest.approx(6.0, abs=1.0)  # excess kurtosis 6
    # 5 % Anderson-Darling critical value, normal with estimated parameters: 0.752 asymptotically
    assert g["normality"]["anderson_critical_5pct"] == pytest.approx(0.752, abs=1e-3)


def test_shapiro_large_sample_subsampled_without_warning():
    x = np.random.default_rng(4).normal(size=12_000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = st.axis_stats(x)
    assert r["normality"]["shapiro_n"] == 5000
    assert 0.0 <= r["normality"]["shapiro_p"] <= 1.0


def test_axis_stats_tiny_constant_and_nan_inputs():
    for x in ([], [1.0], [1.0, 2.0, 4.0], np.arange(7.0)):
        r = st.axis_stats(x)
        assert r["normality"]["shapiro_p"] is None and r["normality"]["reason"]
        _json_ok(r)
    assert st.axis_stats([])["mean_m"] is None
    assert st.axis_stats([1.0, 2.0, 4.0])["std_m"] == pytest.approx(math.sqrt(7.0 / 3.0))
    c = st.axis_stats(np.full(50, 3.0))
    assert c["normality"]["normal"] is None and "variance" in c["reason"]
    r = st.axis_stats(np.r_[np.random.default_rng(0).normal(size=50), np.nan, np.inf])
    assert r["n"] == 50 and r["n_dropped_nonfinite"] == 2
    assert r["normality"]["shapiro_p"] is not None


# ---------------------------------------------------------------------- ellipses
def test_sigma_ellipse_geometry_and_probability_content():
    a, b, bearing = 400.0, 100.0, 30.0
    mu = (50.0, -20.0)
    x = _draw(np.random.default_rng(6), mu, _cov(a, b, bearing), 200_000)
    ells = st.sigma_ellipses(x[:, 0], x[:, 1])
    _json_ok(ells)
    sig = [e for e in ells if e["kind"] == "sigma"]
    prob = [e for e in ells if e["kind"] == "probability"]
    assert [e["k"] for e in sig] == [1.0, 2.0, 3.0]
    for e, p in zip(sig, (0.3935, 0.8647, 0.9889)):  # 1 - exp(-k^2/2)
        assert e["probability"] == pytest.approx(p, abs=1e-4)
    assert [e["probability"] for e in prob] == pytest.approx([0.5, 0.95])
    assert prob[0]["k"] == pytest.approx(math.sqrt(2 * math.log(2)), rel=1e-9)
    assert prob[1]["k"] == pytest.approx(math.sqrt(-2 * math.log(0.05)), rel=1e-9)
    e1 = sig[0]
    assert e1["orientation_deg"] == pytest.approx(bearing, abs=1.0)
    assert e1["semi_major_m"] == pytest.approx(a, rel=0.01)
    assert e1["semi_minor_m"] == pytest.approx(b, rel=0.01)
    assert (e1["centre_north_m"], e1["centre_east_m"]) == pytest.approx(mu, abs=5.0)
    for e in sig + prob:  # fraction of the sample inside the returned ellipse
        t = math.radians(e["orientation_deg"])
        dn, de = x[:, 0] - e["centre_north_m"], x[:, 1] - e["centre_east_m"]
        u = dn * math.cos(t) + de * math.sin(t)
        v = -dn * math.sin(t) + de * math.cos(t)
        inside = np.mean((u / e["semi_major_m"]) ** 2 + (v / e["semi_minor_m"]) ** 2 <= 1)
        assert inside == pytest.approx(e["probability"], abs=0.005)


def test_sigma_ellipses_tiny_input():
    for n_, e_ in (([], []), ([1.0, 2.0], [0.0, 1.0])):
        ells = st.sigma_ellipses(n_, e_)
        assert len(ells) == 5 and all(e["semi_major_m"] is None and e["reason"] for e in ells)
        _json_ok(ells)


# ------------------------------------------------------------- miss distance and AoA
def test_miss_distance_stats_hand_computed():
    d = np.r_[np.arange(1.0, 101.0), np.nan]
    r = st.miss_distance_stats(d)
    assert r["n"] == 100 and r["n_dropped_nonfinite"] == 1
    assert r["mean_m"] == 50.5 and r["median_m"] == 50.5 and r["max_m"] == 100.0
    assert r["p95_m"] == pytest.approx(95.05)  # linear interpolation at rank 0.95*99
    assert r["std_m"] == pytest.approx(math.sqrt(100 * 101 / 12))  # var of 1..N is N(N+1)/12
    _json_ok(r)
    assert st.miss_distance_stats([])["mean_m"] is None
    assert st.miss_distance_stats([])["reason"]
    one = st.miss_distance_stats([3.0])
    assert one["median_m"] == 3.0 and one["std_m"] is None and one["reason"]


def test_aoa_distribution_hand_computed():
    a = np.r_[np.full(10, 2.5), np.full(5, 12.5), 82.0, np.full(3, 85.0), 90.0, 120.0, np.nan]
    r = st.aoa_distribution(a, threshold_deg=20.0)
    _json_ok(r)
    assert r["n"] == 21 and r["n_dropped_nonfinite"] == 1
    assert r["share_below_threshold"] == pytest.approx(15 / 21)
    assert r["share_above_80deg"] == pytest.approx(6 / 21)
    assert r["quantiles_deg"]["p50"] == 12.5  # 11th of 21 sorted values
    h = r["histogram"]
    assert h["bin_edges_deg"][0] == 0.0 and h["bin_edges_deg"][-1] == 90.0 and len(h["counts"]) == 18
    expected = [0] * 18
    expected[0], expected[2], expected[16], expected[17] = 10, 5, 1, 4  # 90: closed last bin
    assert h["counts"] == expected and h["n_outside"] == 1
    empty = st.aoa_distribution([])
    assert empty["share_below_threshold"] is None and empty["reason"]
    _json_ok(empty)


# ---------------------------------------------------------------------- sensitivity
def _linear_case(n=3000, seed=8):
    rng = np.random.default_rng(seed)
    x1, x2, x3 = rng.normal(size=(3, n))
    e = rng.normal(size=n)
    return x1, x2, x3, 5 * x1 + 0.5 * x2 + e


def test_sensitivity_linear_ranks_x1_first_with_theoretical_values():
    x1, x2, x3, y = _linear_case()
    y_nan = y.copy()
    y_nan[:100] = np.nan
    inputs = {"x2": x2, "x3": x3, "x1": x1, "const": np.full(y.size, 7.0)}
    r = st.sensitivity(inputs, {"miss_distance_m": y, "with_nan": y_nan})
    _json_ok(r)
    out = r["outputs"]["miss_distance_m"]
    rows = {row["input"]: row for row in out["ranking"]}
    assert out["ranking"][0]["input"] == "x1"
    assert [row["input"] for row in out["ranking"]][:2] == ["x1", "x2"]
    assert rows["x1"]["rank_spearman"] == rows["x1"]["rank_prcc"] == 1
    assert out["skipped"] == [{"input": "const", "reason": "constant input"}]
    # Var(y) = 25 + 0.25 + 1: first-order shares 25/26.25 and 0.25/26.25
    assert rows["x1"]["first_order_index"] == pytest.approx(25 / 26.25, abs=0.03)
    assert rows["x2"]["first_order_index"] == pytest.approx(0.25 / 26.25, abs=0.02)
    # x1 masks x2 marginally (Spearman ~0.1) but the partial correlation removes it
    # (Pearson partial correlation of the raw variables: 0.5/sqrt(0.25+1) = 0.447)
    assert rows["x2"]["prcc"] > 0.3 and abs(rows["x2"]["spearman_rho"]) < 0.15
    # PRCC by its definition (Marino et al. 2008): the correlation of the residuals of the ranks of
    # x_i and of y after least-squares regression on the other inputs' ranks
    names = ["x2", "x3", "x1"]
    ranks = np.column_stack([stats.rankdata(v) for v in (x2, x3, x1, y)])
    for i, name in enumerate(names):
        others = np.column_stack([np.ones(y.size), *[ranks[:, j] for j in range(3) if j != i]])
        rx, ry = (ranks[:, c] - others @ np.linalg.lstsq(others, ranks[:, c], rcond=None)[0] for c in (i, 3))
        assert rows[name]["prcc"] == pytest.approx(np.corrcoef(rx, ry)[0, 1], abs=1e-9)
    # ranks make PRCC and Spearman invariant to a monotone transform of the output
    r_exp = st.sensitivity(inputs, {"y": np.exp(y / 5)})["outputs"]["y"]["ranking"]
    for row in r_exp:
        for key in ("prcc", "spearman_rho"):
            assert row[key] == pytest.approx(rows[row["input"]][key], abs=1e-12)
    assert rows["x2"]["prcc_p"] < 1e-6 and rows["x1"]["spearman_p"] < 1e-6
    assert abs(rows["x3"]["prcc"]) < 0.06 and rows["x3"]["first_order_index"] < 0.02
    nan_out = r["outputs"]["with_nan"]
    assert nan_out["n_used"] == y.size - 100 and nan_out["n_dropped"] == 100
    assert nan_out["ranking"][0]["input"] == "x1"


def test_prcc_of_collinear_inputs_is_undefined_and_the_rest_still_ranked():
    rng = np.random.default_rng(11)
    x1, x3 = rng.normal(size=(2, 2000))
    x2 = 2.0 * x1 + 1.0  # same ranks as x1: no part of x1 is free of x2
    y = x1 + 0.3 * x3 + 0.1 * rng.normal(size=x1.size)
    rows = {r["input"]: r for r in st.sensitivity({"x1": x1, "x2": x2, "x3": x3}, {"y": y})["outputs"]["y"]["ranking"]}
    assert rows["x1"]["prcc"] is None and rows["x2"]["prcc"] is None
    # x3 by the definition: residual ranks of x3 and y after regression on the ranks of x1 (= of x2)
    r1, r3, ry = (stats.rankdata(v) for v in (x1, x3, y))
    a = np.column_stack([np.ones(y.size), r1])
    e3, ey = (v - a @ np.linalg.lstsq(a, v, rcond=None)[0] for v in (r3, ry))
    assert rows["x3"]["prcc"] == pytest.approx(np.corrcoef(e3, ey)[0, 1], abs=1e-9)
    assert rows["x3"]["prcc"] > 0.5 and rows["x3"]["prcc_p"] < 1e-12


def test_sensitivity_nonlinear_square_caught_by_variance_index_not_spearman():
    rng = np.random.default_rng(10)
    x1, x2 = rng.uniform(-1.0, 1.0, size=(2, 3000))
    r = st.sensitivity({"x1": x1, "x2": x2}, {"y": x1**2})
    rows = {row["input"]: row for row in r["outputs"]["y"]["ranking"]}
    assert abs(rows["x1"]["spearman_rho"]) < 0.1  # symmetric: no monotone trend
    assert abs(rows["x1"]["prcc"]) < 0.1
    assert rows["x1"]["first_order_index"] > 0.9  # y is a function of x1 alone
    assert rows["x1"]["first_order_p"] < 1e-10
    assert rows["x2"]["first_order_index"] < 0.05
    assert r["outputs"]["y"]["ranking"][0]["input"] == "x1"
    assert r["methods"]["sorted_by"] == "first_order"


def test_sensitivity_discrete_input_uses_one_bin_per_level():
    rng = np.random.default_rng(12)
    level = rng.integers(0, 4, 2000).astype(float)  # e.g. a categorical canopy variant
    noise = rng.normal(size=2000)
    y = np.where(level == 2, 10.0, 0.0) + 0.1 * noise  # non-monotone in the level
    rows = {r["input"]: r for r in st.sensitivity({"level": level, "noise": noise},
                                                  {"y": y})["outputs"]["y"]["ranking"]}
    assert rows["level"]["first_order_bins"] == 4
    # Var(E[y|level]) / Var(y) = (100 * 3/16) / (100 * 3/16 + 0.01)
    assert rows["level"]["first_order_index"] == pytest.approx(18.75 / 18.76, abs=0.01)


def test_sensitivity_tiny_and_degenerate_inputs():
    r = st.sensitivity({"a": [1.0, 2.0, 3.0]}, {"y": [1.0, np.nan, 2.0]})
    assert r["outputs"]["y"]["ranking"] == [] and r["outputs"]["y"]["reason"]
    r = st.sensitivity({"a": np.ones(50)}, {"y": np.arange(50.0)})
    assert r["outputs"]["y"]["reason"] and r["outputs"]["y"]["skipped"][0]["input"] == "a"
    r = st.sensitivity({}, {"y": np.arange(50.0)})
    assert r["outputs"]["y"]["ranking"] == []
    _json_ok(r)
    with pytest.raises(ValueError):
        st.sensitivity({"a": np.arange(5.0)}, {"y": np.arange(6.0)})


# ----------------------------------------------------------------- tiny CEP inputs
def test_cep_estimates_empty_and_tiny():
    r = st.cep_estimates([], [])
    assert r["empirical_m"] is None and r["bivariate_normal_exact_m"] is None and r["reason"]
    _json_ok(r)
    r = st.cep_estimates([3.0, np.nan], [4.0, 1.0])
    assert r["n"] == 1 and r["empirical_m"] == 5.0 and r["empirical_ci95_m"] is None
    assert r["reason"]
    _json_ok(r)
    r = st.cep_estimates([1.0, 1.0, 1.0, 1.0], [2.0, 2.0, 2.0, 2.0])  # all on one point
    assert r["bivariate_normal_exact_m"] == pytest.approx(math.sqrt(5.0))
    assert r["empirical_ci95_m"] == pytest.approx([math.sqrt(5.0)] * 2)
    _json_ok(r)
    assert st.axis_cep([]) is None
