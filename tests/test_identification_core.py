"""Identification core (GA, refinement, weights, uncertainty) against independent analytic truth."""

import zlib

import numpy as np
import pytest
from scipy import optimize, signal

from airdrop.errors import InputError
from airdrop.identify.optimisers import (
    channel_weights,
    fit_local,
    genetic_algorithm,
    identify,
    parameter_uncertainty,
    refine,
)

# ---------------------------------------------------------------- analytic "drop test" model
# Inflation: F = F0 * p2 * (t / tf)^p3 on [0, tf]; unloading: K_off = 1 - (1 - p4) exp(-t / p5).
TRUTH = np.array([1.191, 4.393, 0.747, 1.093])
NAMES = ["stages.main.p2", "stages.main.p3", "stages.main.p4", "stages.main.p5"]
TF, F0, N = 2.0, 5000.0, 200
T1, T2 = np.linspace(0.0, TF, N), np.linspace(0.0, 6.0, N)
CHANNELS = {"force": slice(0, N), "unload": slice(N, 2 * N)}
SIGMA = (50.0, 0.004)  # force [N], unloading factor [-]
WRONG_LO, WRONG_HI = [0.3, 1.0, 0.2, 0.2], [3.0, 8.0, 0.99, 5.0]  # truth far from the centre


def model(X):
    X = np.atleast_2d(X)
    force = F0 * X[:, :1] * (T1 / TF) ** X[:, 1:2]
    unload = 1.0 - (1.0 - X[:, 2:3]) * np.exp(-T2 / X[:, 3:4])
    return np.hstack([force, unload])


def model_jac(x):
    p2, p3, p4, p5 = x
    s = T1 / TF
    with np.errstate(divide="ignore", invalid="ignore"):
        dp3 = np.where(s > 0, F0 * p2 * s**p3 * np.log(np.where(s > 0, s, 1.0)), 0.0)
    e = np.exp(-T2 / p5)
    j = np.zeros((2 * N, 4))
    j[:N, 0], j[:N, 1] = F0 * s**p3, dp3
    j[N:, 2], j[N:, 3] = e, -(1.0 - p4) * e * T2 / p5**2
    return j


def noise(rng, rho=0.0):
    """Stationary AR(1) noise per channel (white for rho = 0) with the channel sigmas."""
    out = []
    for s in SIGMA:
        w = rng.standard_normal(N)
        w[1:] *= np.sqrt(1.0 - rho**2)
        out.append(s * signal.lfilter([1.0], [1.0, -rho], w))
    return np.concatenate(out)


# --------------------------------------------------------------------------- genetic algorithm
def sphere(centre):
    return lambda X: np.sum((X - centre) ** 2, axis=1)


def test_ga_finds_shifted_sphere_and_rosenbrock_optima():
    c = np.array([1.234, -2.5, 3.3])
    for seed in (0, 1):
        r = genetic_algorithm(sphere(c), [-5] * 3, [5] * 3, seed=seed)
        assert np.max(np.abs(r.x - c)) < 0.01 and r.cost < 1e-4
        assert np.all(np.diff(r.history) <= 0)  # elitism: best cost never gets worse
    rosen = genetic_algorithm(lambda X: 100 * (X[:, 1] - X[:, 0] ** 2) ** 2 + (1 - X[:, 0]) ** 2,
                              [-2, -2], [2, 2], seed=0)
    assert rosen.cost < 0.05 and np.allclose(rosen.x, 1.0, atol=0.25)


def test_ga_deterministic_for_a_seed():
    c = np.array([0.3, -0.7])
    a, b = (genetic_algorithm(sphere(c), [-1, -1], [1, 1], seed=7) for _ in range(2))
    assert np.array_equal(a.x, b.x) and np.array_equal(a.history, b.history) and a.evaluations == b.evaluations
    other = genetic_algorithm(sphere(c), [-1, -1], [1, 1], seed=8)
    assert not np.array_equal(a.history, other.history)


def test_ga_respects_bounds_and_accounts_evaluations():
    lo, hi = np.array([-1.0, 2.0, 10.0]), np.array([1.0, 3.0, 20.0])
    seen, calls = [], []

    def cost(X):  # optimum at the lower corner, so the GA pushes against the bounds
        seen.append(X.copy())
        calls.append(len(X))
        return np.sum(X, axis=1)

    pop, gens, elite = 40, 30, 3
    r = genetic_algorithm(cost, lo, hi, population=pop, generations=gens, elite=elite, seed=3)
    X = np.vstack(seen)
    assert np.all(X >= lo) and np.all(X <= hi)
    assert np.all(r.x >= lo) and np.allclose(r.x, lo, atol=0.05 * (hi - lo))
    assert len(calls) <= gens and r.history.size == gens  # at most one batch call per generation
    assert r.evaluations == sum(calls) == len(np.unique(X, axis=0))  # nothing evaluated twice
    assert r.evaluations + r.cache_hits == pop * gens
    assert r.cache_hits >= elite * (gens - 1)  # elites are never re-evaluated
    assert r.evaluations <= pop * gens - elite * (gens - 1)


def test_ga_treats_non_finite_cost_as_worst_and_stops_on_callback():
    def cost(X):
        c = np.sum((X - 0.5) ** 2, axis=1)
        c[X[:, 0] < 0] = np.nan  # half of the box fails to simulate
        return c

    r = genetic_algorithm(cost, [-1, -1], [1, 1], seed=0)
    assert np.isfinite(r.cost) and np.allclose(r.x, 0.5, atol=0.02)
    stopped = genetic_algorithm(cost, [-1, -1], [1, 1], seed=0, callback=lambda g, x, c: g == 4)
    assert stopped.history.size == 5


# ---------------------------------------------------------------------- refine and weights
def test_refine_batch_jacobian_matches_analytic():
    rng = np.random.default_rng(0)
    data = model(TRUTH)[0] + noise(rng)
    w = np.r_[np.full(N, SIGMA[0]), np.full(N, SIGMA[1])]
    rows = []

    def batch(X):
        rows.append(len(X))
        return (model(X) - data) / w

    fit = refine(None, TRUTH * 1.1, WRONG_LO, WRONG_HI, residual_batch=batch)
    assert fit.success and np.allclose(fit.x, TRUTH, rtol=0.03)
    assert set(rows) <= {1, 5} and 5 in rows and fit.nfev == sum(rows)  # Jacobian = one batch of k + 1
    assert np.allclose(fit.jac, model_jac(fit.x) / w[:, None], rtol=1e-3, atol=1e-3 * np.abs(fit.jac).max())
    scalar = refine(lambda x: batch(x[None])[0], TRUTH * 1.1, WRONG_LO, WRONG_HI)
    assert np.allclose(scalar.x, fit.x, rtol=1e-5)


def test_refine_stops_when_the_cost_no_longer_falls_above_the_simulator_noise():
    """A simulator's residuals carry rounding noise (here 3e-5 of a residual, drawn from the
    parameter values as a solver's error is). ``rel_cost_tol`` stops at the first step that gains
    less than that share of the cost, where scipy's own tests walk the trust region down in the
    noise. Over six noise draws the optimum is checked against scipy with the exact Jacobian on the
    noise-free model."""
    rng = np.random.default_rng(3)
    data = model(TRUTH)[0] + noise(rng)
    w = np.r_[np.full(N, SIGMA[0]), np.full(N, SIGMA[1])]

    def clean(x):
        return (model(x)[0] - data) / w

    exact = optimize.least_squares(clean, TRUTH * 1.1, jac=lambda x: model_jac(x) / w[:, None],
                                   bounds=(WRONG_LO, WRONG_HI), xtol=1e-12, ftol=1e-12)
    tol = 0.01 / (2 * N)
    nfev = np.zeros(2)
    for draw in range(6):
        def noisy(X, draw=draw):
            return np.array([clean(x) * (1.0 + 3e-5 * np.random.default_rng([draw, zlib.crc32(x.tobytes())])
                                         .standard_normal(2 * N)) for x in np.atleast_2d(X)])

        fits = [refine(None, TRUTH * 1.1, WRONG_LO, WRONG_HI, residual_batch=noisy, diff_step=1e-3,
                       rel_cost_tol=t) for t in (None, tol)]
        nfev += [f.nfev for f in fits]
        for f in fits:
            assert f.success and 0.5 * np.sum(clean(f.x) ** 2) <= exact.cost * (1.0 + tol)
            assert np.allclose(f.x, exact.x, rtol=2e-3)
            # the Jacobian returned is the one at the answer (against the analytic derivative)
            assert np.allclose(f.jac, model_jac(f.x) / w[:, None], rtol=1e-2, atol=2e-3 * np.abs(f.jac).max())
            assert np.allclose(f.residuals, noisy(f.x[None])[0])
    assert nfev[1] < 0.85 * nfev[0]


def test_gauss_newton_start_for_a_parameter_starting_at_zero():
    """An offset that starts at 0 gives scipy's trust region a start a hair wide (its radius is
    |x0| in the Jacobian-scaled variables), so the fit crawls out one doubling per Jacobian. The
    Gauss-Newton start reaches the same optimum as scipy with the analytic Jacobian started at the
    truth, with fewer simulations."""
    t = np.linspace(0.0, 10.0, 200)
    truth = np.array([50.0, 0.7])  # offset (starts at 0), decay rate
    data = truth[0] + 20.0 * np.exp(-truth[1] * t) + 0.1 * np.random.default_rng(5).standard_normal(t.size)

    def res(x):
        return x[0] + 20.0 * np.exp(-x[1] * t) - data

    lo, hi = np.array([-100.0, 0.1]), np.array([100.0, 5.0])
    exact = optimize.least_squares(res, truth, bounds=(lo, hi), xtol=1e-14, ftol=1e-14, gtol=1e-14,
                                   jac=lambda x: np.column_stack([np.ones_like(t), -20.0 * t * np.exp(-x[1] * t)]))
    fits = [refine(None, [0.0, 1.0], lo, hi, residual_batch=lambda X: np.array([res(x) for x in X]),
                   diff_step=1e-6, gauss_newton_start=g) for g in (False, True)]
    for f in fits:
        assert f.cost == pytest.approx(exact.cost, rel=1e-9) and np.allclose(f.x, exact.x, rtol=1e-6)
    assert fits[1].nfev < 0.8 * fits[0].nfev


def test_gauss_newton_start_refused_where_the_linear_model_fails():
    """From x = 0.01 the linearised step of x^2 - 1 = 0 overshoots to the edge of the box, where the
    cost is higher: the start is refused, and the fit is the plain one, flight for flight (the Jacobian
    flown for the step is the one scipy asks for first)."""
    def batch(X):
        return np.array([[x[0] ** 2 - 1.0, 0.5 * (x[0] ** 2 - 1.0)] for x in X])

    plain, started = (refine(None, [0.01], [-10.0], [10.0], residual_batch=batch, diff_step=1e-6,
                             gauss_newton_start=g) for g in (False, True))
    assert abs(abs(plain.x[0]) - 1.0) < 1e-6
    assert np.array_equal(started.x, plain.x) and started.nfev == plain.nfev


def test_channel_weights_estimators():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 10, 4000)
    r = 0.3 * rng.standard_normal(t.size)
    est = channel_weights({"a": r, "b": r + 5 * np.sin(t)}, None, method="diff")  # "b": slow misfit
    assert est["a"] == pytest.approx(0.3, rel=0.05) and est["b"] == pytest.approx(0.3, rel=0.05)
    assert channel_weights({"a": r}, None)["a"] == pytest.approx(0.3, rel=0.05)
    assert channel_weights({"a": r, "c": r}, {"c": 2.0})["c"] == 2.0
    assert channel_weights({"z": np.zeros(10)}, None)["z"] == 1.0  # perfect fit: no weight blow-up


# ------------------------------------------------------------------------------------ recovery
def test_pipeline_recovers_paper_laws_from_wrong_bounds():
    rng = np.random.default_rng(2020)
    data = model(TRUTH)[0] + noise(rng)
    out = identify(lambda X: model(X) - data, WRONG_LO, WRONG_HI, names=NAMES, channels=CHANNELS, seed=0)
    got = np.array([out["parameters"][n]["value"] for n in NAMES])
    assert np.all(np.abs(got / TRUTH - 1) < 0.03), got
    assert out["ga"]["evaluations"] + out["ga"]["cache_hits"] == 100 * 100
    assert out["refine"]["success"] and out["unidentifiable"] == [] and out["at_bound"] == []
    assert out["sigma"]["force"] == pytest.approx(SIGMA[0], rel=0.2)
    assert out["sigma"]["unload"] == pytest.approx(SIGMA[1], rel=0.2)
    for n, v in zip(NAMES, TRUTH):
        p = out["parameters"][n]
        assert abs(p["value"] - v) < 4 * p["std"] and p["ci95"][0] < p["value"] < p["ci95"][1]
    assert out["method"] == "ar1-sandwich" and out["condition_number"] < 1e3


def _coverage(rho, reps=200, seed=0):
    rng = np.random.default_rng(seed)
    hits = {True: np.zeros(4), False: np.zeros(4)}
    rhos = []
    for _ in range(reps):
        data = model(TRUTH)[0] + noise(rng, rho)
        x0 = TRUTH * (1 + 0.05 * rng.uniform(-1, 1, 4))
        fit, _, labels = fit_local(lambda X: model(X) - data, x0, WRONG_LO, WRONG_HI, channels=CHANNELS, reweight=1)
        for widened in (True, False):
            u = parameter_uncertainty(fit.jac, fit.residuals, x=fit.x, names=NAMES, channel_index=labels,
                                      correlated=widened)
            ci = np.array([u["parameters"][n]["ci95"] for n in NAMES])
            hits[widened] += (ci[:, 0] <= TRUTH) & (TRUTH <= ci[:, 1])
            if widened:
                rhos.append(list(u["rho"].values()))
    return hits[True] / reps, hits[False] / reps, np.mean(rhos, axis=0)


def test_interval_coverage_white_noise():
    widened, iid, _ = _coverage(0.0)
    for cov in (widened, iid):
        assert 0.90 <= cov.mean() <= 0.99 and np.all(cov >= 0.87), cov


def test_interval_coverage_ar1_noise_needs_widening():
    widened, iid, rho = _coverage(0.8)
    assert 0.90 <= widened.mean() <= 0.99 and np.all(widened >= 0.87), widened
    assert iid.mean() < 0.8 and iid.mean() < widened.mean() - 0.2, iid  # unwidened intervals are far too short
    assert np.all(np.abs(rho - 0.8) < 0.03), rho


# ------------------------------------------------------------------------------ identifiability
def test_product_pair_flagged_unidentifiable():
    t = np.linspace(0, 1, 50)
    data = 2.0 * 3.0 * t + 0.5 + 0.01 * np.random.default_rng(0).standard_normal(t.size)
    out = identify(lambda X: X[:, :1] * X[:, 1:2] * t + X[:, 2:3] - data, [0.5, 0.5, -1], [5, 5, 1],
                   names=["a", "b", "c"], ga_options={"population": 30, "generations": 20}, seed=0)
    assert ["a", "b"] in out["unidentifiable"] and all("c" not in g for g in out["unidentifiable"])
    assert abs(out["correlation"]["matrix"][0][1]) > 0.99 and out["condition_number"] > 1e10
    assert np.isinf(out["parameters"]["a"]["std"]) and np.isfinite(out["parameters"]["c"]["std"])
    a, b = out["parameters"]["a"]["value"], out["parameters"]["b"]["value"]
    assert a * b == pytest.approx(6.0, rel=0.01)  # the product is still well determined


def test_dead_parameter_flagged():
    t = np.linspace(0, 1, 30)
    j = np.c_[t, np.zeros_like(t)]
    u = parameter_uncertainty(j, 0.1 * np.sin(7 * t), x=[1.0, 2.0], names=["k", "unused"])
    assert u["unidentifiable"] == [["unused"]] and np.isfinite(u["parameters"]["k"]["std"])


# ---------------------------------------------------------------------------------- bad input
def test_bad_input_raises_input_error():
    f = lambda X: model(X) - model(TRUTH)  # noqa: E731
    with pytest.raises(InputError, match="stages.main.p3"):
        identify(f, [0.3, 5.0, 0.2, 0.2], [3.0, 5.0, 0.99, 5.0], names=NAMES, channels=CHANNELS)
    with pytest.raises(InputError, match="3 residual points cannot determine 4 parameters"):
        identify(lambda X: np.zeros((len(X), 3)), WRONG_LO, WRONG_HI, names=NAMES)
    with pytest.raises(InputError, match="4 residual points cannot determine 4"):
        parameter_uncertainty(np.eye(4), np.zeros(4), x=np.zeros(4), names=NAMES)
    with pytest.raises(InputError, match="parameter 1"):
        genetic_algorithm(lambda X: X[:, 0], [0, 1], [1, 0])
    with pytest.raises(InputError, match="names"):
        identify(f, WRONG_LO, WRONG_HI, names=NAMES[:3])
    with pytest.raises(InputError, match="population"):
        genetic_algorithm(lambda X: X[:, 0], [0], [1], population=2, elite=2)
    with pytest.raises(InputError, match="'force'"):
        channel_weights({"force": np.ones(5)}, {"force": -1.0})
    with pytest.raises(InputError, match="no channel"):
        identify(f, WRONG_LO, WRONG_HI, names=NAMES, channels={"force": slice(0, N)})
