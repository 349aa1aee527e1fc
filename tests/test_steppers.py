"""The steppers on a reference problem (as scipy's integrate/_ivp/tests/test_ivp.py tests its methods).

Dormand-Prince 5(4), ROS2 and ROS34PW2 are run with fixed steps on a non-autonomous ODE with a closed-form
solution, y0' = cos(t) y0, y1' = -2 t y1 (y = (exp(sin t), exp(-t^2))), and their measured orders
of convergence must be within 0.2 of the methods' orders: the solution (global error), the
embedded error estimate and the dense output (local errors, one step from the exact state). The
DOPRI5 tableau must be scipy's RK45 tableau; ROS34PW2's must satisfy the order conditions of W-methods
(Hairer & Wanner, Solving ODEs II, sec. IV.7) up to its order, and be L-stable.
"""

import math

import numpy as np
import pytest
from numba import njit
from scipy.integrate._ivp.rk import RK45

from airdrop.core import steppers as S

T_END = 2.0
STEPS = np.array([40, 80, 160, 320])  # in the asymptotic range, above round-off
ARGS = np.zeros(1)  # the reference problem reads nothing


@njit(cache=True)
def reference_rhs(t, y, dy, aux, args):
    dy[0] = math.cos(t) * y[0]
    dy[1] = -2.0 * t * y[1]


def exact(t):
    return np.array([math.exp(math.sin(t)), math.exp(-t * t)])


@njit(cache=True)
def _one_step(method, t, y, h, K, ynew, yt, aux, jac):
    """One trial step of ``method`` from (t, y) on the reference problem: (error norm, rhs evaluations)."""
    n = y.shape[0]
    lin = S.Linear(jac, np.zeros((n, n)), np.zeros(n, dtype=np.int64), np.ones(n))
    reference_rhs(t, y, K[0], aux, ARGS)
    err, _, n_rhs = S.trial_step(reference_rhs, method, t, y, h, t + h, K, ynew, yt, aux, 1e-3, 1e-3, ARGS, lin)
    return err, n_rhs


@njit(cache=True)
def _integrate(method, y0, t_end, n_steps):
    """Fixed-step integration over [0, t_end]: the state at t_end."""
    n = y0.shape[0]
    y = y0.copy()
    K = np.zeros((S.N_K, n))
    ynew = np.zeros(n)
    yt = np.zeros(n)
    aux = np.zeros(1)
    jac = np.zeros((n, n))
    h = t_end / n_steps
    for k in range(n_steps):
        _one_step(method, k * h, y, h, K, ynew, yt, aux, jac)
        y[:] = ynew
    return y


@njit(cache=True)
def _dense_at(method, t, y, h, th):
    """The dense output at th of one step from (t, y)."""
    n = y.shape[0]
    K = np.zeros((S.N_K, n))
    ynew = np.zeros(n)
    out = np.zeros(n)
    _one_step(method, t, y, h, K, ynew, np.zeros(n), np.zeros(1), np.zeros((n, n)))
    S.dense(S.Step(t, h, method, y, K, ynew), th, out)
    return out


def _order(h, err):
    """Least-squares slope of log(err) against log(h)."""
    return np.polyfit(np.log(h), np.log(err), 1)[0]


# the largest step of the dense-output test (asymptotic range)
DENSE_H0 = {S.METHOD_DP5: 0.2, S.METHOD_ROS2: 0.05, S.METHOD_ROS34: 0.1}
METHODS = [(S.METHOD_DP5, S.DOPRI5), (S.METHOD_ROS2, S.ROS2), (S.METHOD_ROS34, S.ROS34PW2)]
IDS = ["DOPRI5", "ROS2", "ROS34PW2"]
RHS_PER_STEP = {S.METHOD_DP5: S.RHS_PER_DP5, S.METHOD_ROS2: S.RHS_PER_ROS2_STAGES, S.METHOD_ROS34: S.RHS_PER_ROS34}


@pytest.mark.parametrize("method, tableau", METHODS, ids=IDS)
def test_global_error_converges_at_the_methods_order(method, tableau):
    y0 = exact(0.0)
    err = [np.max(np.abs(_integrate(method, y0, T_END, n) - exact(T_END))) for n in STEPS]
    assert abs(_order(T_END / STEPS, err) - tableau.order) < 0.2


@pytest.mark.parametrize("method, tableau", METHODS, ids=IDS)
def test_error_estimate_converges_at_the_embedded_order(method, tableau):
    """The embedded estimate is a local error of the lower-order solution: O(h^(q + 1))."""
    t0 = 0.3
    h = 0.2 / 2.0 ** np.arange(4)
    est = []
    for hh in h:
        n = 2
        K = np.zeros((S.N_K, n))
        err, n_rhs = _one_step(method, t0, exact(t0), hh, K, np.zeros(n), np.zeros(n), np.zeros(1), np.zeros((n, n)))
        est.append(err)
    assert n_rhs == RHS_PER_STEP[method] + (0 if method == S.METHOD_DP5 else n)  # a Rosenbrock step's Jacobian: n
    assert abs(_order(h, est) - (tableau.error_estimator_order + 1)) < 0.2


@pytest.mark.parametrize("method, tableau", METHODS, ids=IDS)
def test_dense_output_converges_and_meets_the_step_ends(method, tableau):
    """One step from the exact state: the dense output's error inside the step is O(h^(p + 1)), p its order
    (DOPRI5's continuous extension 4; the cubic Hermite on ROS2's second-order step 2, on ROS34PW2's
    third-order step 3), and it equals the
    step's ends at th = 0 and 1."""
    t0 = 0.3
    h = DENSE_H0[method] / 2.0 ** np.arange(4)
    err = [np.max(np.abs(_dense_at(method, t0, exact(t0), hh, 0.4) - exact(t0 + 0.4 * hh))) for hh in h]
    assert abs(_order(h, err) - (tableau.dense_output_order + 1)) < 0.2
    y0 = exact(t0)
    assert np.array_equal(_dense_at(method, t0, y0, 0.1, 0.0), y0)
    end = _dense_at(method, t0, y0, 0.1, 1.0)
    step_end = _integrate_from(method, t0, y0, 0.1)
    assert np.allclose(end, step_end, rtol=1e-14, atol=0.0)


def _integrate_from(method, t0, y0, h):
    n = y0.shape[0]
    K = np.zeros((S.N_K, n))
    ynew = np.zeros(n)
    _one_step(method, t0, y0, h, K, ynew, np.zeros(n), np.zeros(1), np.zeros((n, n)))
    return ynew


def test_dopri5_tableau_is_scipys():
    assert np.array_equal(S.DOPRI5.C, RK45.C)
    assert np.array_equal(S.DOPRI5.A, RK45.A)
    assert np.array_equal(S.DOPRI5.B, RK45.B)
    assert np.allclose(S.DOPRI5.E, RK45.E, rtol=1e-15, atol=0.0)
    assert np.allclose(S.DOPRI5.P, RK45.P, rtol=1e-15, atol=0.0)
    assert (S.DOPRI5.order, S.DOPRI5.error_estimator_order, S.DOPRI5.n_stages) == (
        RK45.order, RK45.error_estimator_order, RK45.n_stages)


def test_ros2_is_second_order_for_any_w():
    """ROS2 is a W-method (Verwer et al., SIAM J. Sci. Comput. 20, 1999): second order whatever matrix W
    = I - gamma h J it solves with, which is why a finite-difference Jacobian costs no order. One step on
    y' = lambda y from 1, with J = 0, lambda and 3 lambda, against exp(lambda h)."""
    assert S.ROS2_GAMMA == pytest.approx(1.0 + 1.0 / math.sqrt(2.0))
    lam = -0.7

    def local_error(h, j):
        w = 1.0 - S.ROS2_GAMMA * h * j
        s1 = lam / w
        s2 = (lam * (1.0 + h * S.ROS2_A[1, 0] * s1) + S.ROS2_G[1, 0] * s1) / w
        return abs(1.0 + h * (S.ROS2_B[0] * s1 + S.ROS2_B[1] * s2) - math.exp(lam * h))

    for j in (0.0, lam, 3.0 * lam):  # the local error O(h^3) of a second-order method
        assert abs(math.log2(local_error(0.02, j) / local_error(0.01, j)) - 3.0) < 0.2


def _w_order_conditions(a, g, gamma, b):
    """Residuals of the order conditions of a Rosenbrock-W method up to order 3 (Hairer & Wanner, Solving ODEs
    II, sec. IV.7, the trees of W-methods: J an arbitrary matrix, so its terms must vanish on their own).
    ``a`` (alpha_ij) and ``g`` (gamma_ij) strictly lower triangular, ``gamma`` the diagonal, ``b`` the weights."""
    gf = g + gamma * np.eye(len(b))  # gamma_ij with the diagonal
    al = a.sum(axis=1)  # alpha_i
    gs = gf.sum(axis=1)  # sum_j gamma_ij, j <= i
    return {
        "1: sum b = 1": b.sum() - 1.0,
        "2: f'f": b @ al - 0.5,
        "2: Jf": b @ gs,
        "3: f''(f,f)": b @ al ** 2 - 1.0 / 3.0,
        "3: f'f'f": b @ a @ al - 1.0 / 6.0,
        "3: f'Jf": b @ a @ gs,
        "3: Jf'f": b @ gf @ al,
        "3: JJf": b @ gf @ gs,
    }


def test_ros34pw2_tableau_meets_the_w_order_conditions_and_is_l_stable():
    """Rang & Angermann (BIT 45, 2005): ROS34PW2 is a W-method of order 3 whose embedded solution has order 2,
    L-stable (R(z) -> 0 as z -> -inf) and stiffly accurate (its weights are the last row of alpha + gamma)."""
    m = S.ROS34PW2
    res = _w_order_conditions(m.A, m.G, m.gamma, m.B)
    assert all(abs(v) < 1e-14 for v in res.values()), res
    res_hat = _w_order_conditions(m.A, m.G, m.gamma, m.BHAT)
    assert all(abs(v) < 1e-14 for k, v in res_hat.items() if k[0] in "12"), res_hat
    assert max(abs(v) for k, v in res_hat.items() if k[0] == "3") > 1e-3  # the embedded one is order 2 only
    beta = m.A + m.G + m.gamma * np.eye(4)
    r_inf = 1.0 - m.B @ np.linalg.solve(beta, np.ones(4))  # R(z) = 1 + z b (I - z beta)^-1 1 as z -> inf
    assert abs(r_inf) < 1e-14
    np.testing.assert_allclose(m.B, m.A[3] + m.G[3] + m.gamma * np.eye(4)[3], rtol=0, atol=1e-15)
    assert m.C[3] == 1.0


def test_ros34pw2_keeps_its_order_with_a_stale_jacobian():
    """The W-method property the flight relies on when it reuses a Jacobian: with a matrix far from df/dy
    (here J = 0 and twice the true one) the global error still converges at order 3."""
    y0 = exact(0.0)
    for scale in (0.0, 2.0):
        err = [np.max(np.abs(_integrate_w(y0, T_END, n, scale) - exact(T_END))) for n in STEPS]
        assert abs(_order(T_END / STEPS, err) - 3.0) < 0.2


@njit(cache=True)
def _integrate_w(y0, t_end, n_steps, scale):
    """Fixed-step ROS34PW2 with ``scale`` times the exact Jacobian of the reference problem at the start."""
    n = y0.shape[0]
    y = y0.copy()
    K = np.zeros((S.N_K, n))
    jac = np.zeros((n, n))
    jac[0, 0] = scale * math.cos(0.0)
    jac[1, 1] = -scale
    lin = S.Linear(jac, np.zeros((n, n)), np.zeros(n, dtype=np.int64), np.ones(n))
    ynew = np.zeros(n)
    yt = np.zeros(n)
    aux = np.zeros(1)
    h = t_end / n_steps
    for k in range(n_steps):
        reference_rhs(k * h, y, K[0], aux, ARGS)
        S.ros34_step(reference_rhs, k * h, y, h, k * h + h, K, ynew, yt, aux, 1e-3, 1e-3, ARGS, lin)
        y[:] = ynew
    return y
