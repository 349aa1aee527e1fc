"""One trial step and its dense output, for any right-hand side: Dormand-Prince 5(4) and the Rosenbrock methods
ROS2 and ROS34PW2.

- DOPRI5: the embedded Runge-Kutta pair of Dormand & Prince (J. Comput. Appl. Math. 6, 1980), local
  extrapolation, FSAL; error per component atol + rtol max(|y0|, |y1|) in the RMS norm. Its
  continuous extension of order 4 (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.6; the
  coefficients of Shampine, Math. Comp. 46, 1986, as scipy's RK45 uses them) gives the solution
  anywhere inside the step from the seven stages.
- ROS2: the L-stable two-stage Rosenbrock method of Verwer, Spee, Blom & Hundsdorfer (SIAM J. Sci.
  Comput. 20, 1999; gamma = 1 + 1/sqrt 2, embedded first-order error estimate) with a
  finite-difference Jacobian; between its step ends the cubic Hermite interpolant of (y0, f0, y1, f1).
- ROS34PW2: the L-stable, stiffly accurate four-stage Rosenbrock-W method of order 3 (embedded order 2) of
  Rang & Angermann (BIT 45, 2005, table 4.2). As a W-method it keeps order 3 with any matrix in place of
  the Jacobian, so a Jacobian reused over many steps, and the time derivative df/dt left out (the
  autonomous form with an approximate Jacobian), cost no order. Implemented in the transformed variables
  u_i = sum_j Gamma_ij k_j of Hairer & Wanner (Solving ODEs II, sec. IV.7, eq. 7.25): one LU of
  I/(gamma h) - J per step (``linsolve``, no LAPACK) and four solves; dense output the cubic Hermite
  interpolant like ROS2's. Its error norm may weight components (``wtol``): a tolerance per state.

Each method is data, a tableau named as in scipy's ``integrate/_ivp/rk.py`` (:data:`DOPRI5`,
:data:`ROS2`, tested against scipy's and by their orders of convergence): DOPRI5's step and dense
output, and ROS2's step, are straight-line code on their entries.

The right-hand side is an argument, ``fun(t, y, dy, aux, args)``: it writes dy/dt at (t, y) into
``dy`` and its diagnostics into ``aux``, and reads whatever it needs from ``args`` (the flight's is
:func:`airdrop.core.dynamics.flight_rhs` on a :class:`~airdrop.core.layout.FlightModel`). The
functions that call ``fun`` are compiled into their caller (:func:`~airdrop.core.jit.inlined`),
so a cached kernel that names its right-hand side calls it directly.

Stages live in ``K`` (N_K, n): ``K[0]`` = f(t, y0) at the step start (for DOPRI5 the previous step's
last stage, FSAL), ``K[K_END]`` = f(t_end, y1) at its end, the rows between the method's own. The
stages at the end of a step are evaluated at ``t_end``: t + h, or the last float before a known break
when the step ends on one (so a step never samples the far side of a discontinuity).
"""

import math
from collections import namedtuple

import numpy as np

from .hermite import hermite_basis
from .jit import inlined, no_alloc
from .linsolve import lu_factor, lu_solve

# the methods' codes (``Step.method``, ``trial_step``)
METHOD_DP5 = 0
METHOD_ROS2 = 1
METHOD_ROS34 = 2

# --- Dormand-Prince 5(4), as scipy's RK45 holds it ---------------------------------------------------------------
# C nodes, A stage coefficients, B weights of the 5th-order solution, E = (embedded 4th-order weights) - B on the
# seven stages (the last is the FSAL one at the step's end), P the dense output: y(t + th h) = y0 + h sum_j
# K_j sum_k P[j, k] th^(k + 1)
DP5_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
DP5_A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
DP5_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
DP5_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
DP5_P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])
# The step and its dense output are straight-line code on these entries of the tableau, which numba compiles
# as constants: a loop over the tableau's rows costs a step about a quarter more (benchmarks/bench_simulate.py)
C2, C3, C4, C5 = (float(c) for c in DP5_C[1:5])
A21 = float(DP5_A[1, 0])
A31, A32 = (float(a) for a in DP5_A[2, :2])
A41, A42, A43 = (float(a) for a in DP5_A[3, :3])
A51, A52, A53, A54 = (float(a) for a in DP5_A[4, :4])
A61, A62, A63, A64, A65 = (float(a) for a in DP5_A[5, :5])
B1, B3, B4, B5, B6 = (float(DP5_B[j]) for j in (0, 2, 3, 4, 5))
E1, E3, E4, E5, E6, E7 = (float(DP5_E[j]) for j in (0, 2, 3, 4, 5, 6))
D11, D12, D13, D14 = (float(d) for d in DP5_P[0])
D32, D33, D34 = (float(d) for d in DP5_P[2, 1:])
D42, D43, D44 = (float(d) for d in DP5_P[3, 1:])
D52, D53, D54 = (float(d) for d in DP5_P[4, 1:])
D62, D63, D64 = (float(d) for d in DP5_P[5, 1:])
D72, D73, D74 = (float(d) for d in DP5_P[6, 1:])

# --- ROS2 (Verwer et al. 1999), a Rosenbrock method in the form W s_j = f(t_j, y0 + h sum_k A[j, k] s_k)
# + sum_k G[j, k] s_k with W = I - gamma h J; y1 = y0 + h sum_j B_j s_j, error h sum_j E_j s_j with E = (the
# embedded first-order weights (1, 0)) - B. C the stage nodes. Order 2 for any W (a W-method), so the
# finite-difference Jacobian costs no order.
ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)
ROS2_C = np.array([0.0, 1.0])
ROS2_A = np.array([[0.0, 0.0], [1.0, 0.0]])
ROS2_G = np.array([[0.0, 0.0], [-2.0, 0.0]])
ROS2_B = np.array([1.5, 0.5])
ROS2_E = np.array([-0.5, -0.5])
JAC_REL_STEP = 1e-7  # finite-difference Jacobian: the step in y_j is JAC_REL_STEP max(|y_j|, JAC_MIN_SCALE)
JAC_MIN_SCALE = 1e-2

# ROS2's step is straight-line code on its entries (A21 = C2 = 1)
G21 = float(ROS2_G[1, 0])
RB1, RB2 = (float(b) for b in ROS2_B)
RE1, RE2 = (float(e) for e in ROS2_E)

# --- ROS34PW2 (Rang & Angermann, BIT 45, 2005, table 4.2), in Hairer & Wanner's form (Solving ODEs II, sec.
# IV.7, eq. 7.4): (I - gamma h J) k_i = h f(t + alpha_i h, y0 + sum_j A_ij k_j) + h J sum_j G_ij k_j, j < i;
# y1 = y0 + sum_i B_i k_i, the embedded solution with BHAT. Tested against the order conditions of W-methods
# up to order 3 (tests/test_steppers.py) and by its order of convergence.
ROS34_GAMMA = 4.3586652150845900e-01
ROS34_A = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [8.7173304301691801e-01, 0.0, 0.0, 0.0],
    [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
])
ROS34_G = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [-8.7173304301691801e-01, 0.0, 0.0, 0.0],
    [-9.0338057013044082e-01, 5.4180672388095326e-02, 0.0, 0.0],
    [2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01, 0.0],
])
ROS34_B = np.array([2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, 4.3586652150845900e-01])
ROS34_BHAT = np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5, 2.1793326075422950e-01])
ROS34_C = ROS34_A.sum(axis=1)  # stage nodes alpha_i


def _transformed(a, g, gamma, b, bhat):
    """Hairer & Wanner's transformed coefficients (eq. 7.25): stage inputs y0 + sum_j TA_ij u_j, the right-hand
    sides f + sum_j TC_ij u_j / h, y1 = y0 + sum_j M_j u_j, error sum_j ME_j u_j, with u = Gamma k and Gamma = G
    + gamma I."""
    gam_inv = np.linalg.inv(g + gamma * np.eye(g.shape[0]))
    return a @ gam_inv, np.diag(np.diag(gam_inv)) - gam_inv, b @ gam_inv, (b - bhat) @ gam_inv


_TA, _TC, _TM, _TE = _transformed(ROS34_A, ROS34_G, ROS34_GAMMA, ROS34_B, ROS34_BHAT)
# the step is straight-line code on these entries (numba compiles them as constants)
RA21 = float(_TA[1, 0])
RA31, RA32 = float(_TA[2, 0]), float(_TA[2, 1])
RA41, RA42, RA43 = (float(v) for v in _TA[3, :3])
RC21 = float(_TC[1, 0])
RC31, RC32 = float(_TC[2, 0]), float(_TC[2, 1])
RC41, RC42, RC43 = (float(v) for v in _TC[3, :3])
RM1, RM2, RM3, RM4 = (float(v) for v in _TM)
RME1, RME2, RME3, RME4 = (float(v) for v in _TE)
RAL2, RAL3 = float(ROS34_C[1]), float(ROS34_C[2])  # alpha_4 = 1: the last stage is at the step's end
INV_GAMMA34 = 1.0 / ROS34_GAMMA
RHS_PER_ROS34 = 4  # stages 2-4 and the end derivative; a new Jacobian adds one per state

RungeKutta = namedtuple("RungeKutta", "order error_estimator_order dense_output_order n_stages C A B E P")
Rosenbrock = namedtuple("Rosenbrock", "order error_estimator_order dense_output_order n_stages gamma C A G B E")
RosenbrockW = namedtuple("RosenbrockW", "order error_estimator_order dense_output_order n_stages gamma C A G B BHAT")
DOPRI5 = RungeKutta(5, 4, 4, 6, DP5_C, DP5_A, DP5_B, DP5_E, DP5_P)
ROS2 = Rosenbrock(2, 1, 2, 2, ROS2_GAMMA, ROS2_C, ROS2_A, ROS2_G, ROS2_B, ROS2_E)  # dense: cubic Hermite
ROS34PW2 = RosenbrockW(3, 2, 3, 4, ROS34_GAMMA, ROS34_C, ROS34_A, ROS34_G, ROS34_B, ROS34_BHAT)  # dense: cubic Hermite

N_K = DP5_E.size  # rows of the stage array K
K_END = N_K - 1  # the row of f(t_end, y1)
RHS_PER_DP5 = DP5_B.size  # k2..k7: k1 is the last step's k7 (FSAL)
RHS_PER_ROS2_STAGES = ROS2_B.size  # the stages after the first and the end derivative; the Jacobian adds one per state

# An accepted (or trial) step: what its dense output needs. ``method`` METHOD_DP5 | METHOD_ROS2 | METHOD_ROS34;
# y0, y1 the states at t and t + h; K the stages (N_K, n).
Step = namedtuple("Step", "t h method y0 K y1")
# The linear algebra of the Rosenbrock steps, arrays the caller owns: ``jac`` (n, n) the Jacobian (or its
# approximation) in use, ``lu`` (n, n) the factors of the step's matrix, ``piv`` (n,) int their pivots,
# ``wtol`` (n,) the error weight of each state (its tolerance is wtol_i (atol + rtol |y_i|); ROS34PW2 only)
Linear = namedtuple("Linear", "jac lu piv wtol")


@inlined
def dp_step(fun, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, args):
    """One Dormand-Prince step from (t, y) with ``K[0]`` = f(t, y); ``K[K_END]`` = f(t_end, ynew) (FSAL),
    the stages between in ``K[1:K_END]``, ``yt`` the last stage's state.

    Returns the RMS error norm and Hairer's stiffness indicator h |lambda| ~ h ||k7 - k6|| / ||y7 - y6||
    (both in the error-weighted norm)."""
    n = y.shape[0]
    k1, k2, k3, k4, k5, k6, k7 = K[0], K[1], K[2], K[3], K[4], K[5], K[K_END]
    for i in range(n):
        yt[i] = y[i] + h * A21 * k1[i]
    fun(t + C2 * h, yt, k2, aux, args)
    for i in range(n):
        yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
    fun(t + C3 * h, yt, k3, aux, args)
    for i in range(n):
        yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
    fun(t + C4 * h, yt, k4, aux, args)
    for i in range(n):
        yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
    fun(t + C5 * h, yt, k5, aux, args)
    for i in range(n):
        yt[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i])
    fun(t_end, yt, k6, aux, args)
    for i in range(n):
        ynew[i] = y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i])
    fun(t_end, ynew, k7, aux, args)
    s = 0.0
    num = 0.0
    den = 0.0
    for i in range(n):
        e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i])
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e / sc) ** 2
        num += ((k7[i] - k6[i]) / sc) ** 2  # scaled like the error, so no component dominates by its units
        den += ((ynew[i] - yt[i]) / sc) ** 2
    stiffness = h * math.sqrt(num / den) if den > 0.0 else 0.0
    return math.sqrt(s / n), stiffness


@inlined
def jacobian_fd(fun, t, y, f0, jac, yt, ft, aux, args, j0=0):
    """Forward-difference Jacobian df/dy at (t, y) into ``jac``, with ``f0`` = f(t, y); n - j0 evaluations.
    Columns below ``j0`` (states the rhs does not read) are set to zero."""
    n = y.shape[0]
    for j in range(j0):
        for i in range(n):
            jac[i, j] = 0.0
    for j in range(j0, n):
        d = JAC_REL_STEP * max(abs(y[j]), JAC_MIN_SCALE)
        for i in range(n):
            yt[i] = y[i]
        yt[j] += d
        fun(t, yt, ft, aux, args)
        for i in range(n):
            jac[i, j] = (ft[i] - f0[i]) / d


@inlined
def ros2_step(fun, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, args, jac):
    """One ROS2 step from (t, y) with ``K[0]`` = f(t, y) (W = I - gamma h J, J by forward differences);
    ``K[K_END]`` = f(t_end, ynew). Returns the RMS error norm."""
    n = y.shape[0]
    ft = K[1]
    jacobian_fd(fun, t, y, K[0], jac, yt, ft, aux, args)
    w = -ROS2_GAMMA * h * jac
    for i in range(n):
        w[i, i] += 1.0
    s1 = np.linalg.solve(w, K[0])
    for i in range(n):
        yt[i] = y[i] + h * s1[i]  # A21 = 1
    fun(t_end, yt, ft, aux, args)  # C2 = 1
    for i in range(n):
        ft[i] += G21 * s1[i]
    s2 = np.linalg.solve(w, ft)
    for i in range(n):
        ynew[i] = y[i] + h * (RB1 * s1[i] + RB2 * s2[i])
    fun(t_end, ynew, K[K_END], aux, args)
    s = 0.0
    for i in range(n):
        e = h * (RE1 * s1[i] + RE2 * s2[i])
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e / sc) ** 2
    return math.sqrt(s / n)


@no_alloc
def _ros34_solve(lu, piv, rhs, out, u1, u2, u3, c1, c2, c3, inv_h):
    """``out`` = W^-1 (rhs + (c1 u1 + c2 u2 + c3 u3) / h), W factored in (``lu``, ``piv``)."""
    for i in range(out.shape[0]):
        out[i] = rhs[i] + inv_h * (c1 * u1[i] + c2 * u2[i] + c3 * u3[i])
    lu_solve(lu, piv, out)


@inlined
def ros34_step(fun, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, args, lin):
    """One ROS34PW2 step from (t, y) with ``K[0]`` = f(t, y), the matrix ``lin.jac`` in place of the Jacobian
    (a W-method: any matrix keeps order 3); ``K[K_END]`` = f(t_end, ynew), the transformed stages u_1..u_4 in
    ``K[1:5]``, and in ``K[5]`` the error estimate (y1 minus the embedded solution).

    Returns the RMS error norm (:func:`weighted_rms`), or NaN when the step's matrix I / (gamma h) - J is
    singular."""
    n = y.shape[0]
    jac, lu, piv, wtol = lin.jac, lin.lu, lin.piv, lin.wtol
    u1, u2, u3, u4, ft = K[1], K[2], K[3], K[4], K[5]
    d = INV_GAMMA34 / h
    for i in range(n):
        for j in range(n):
            lu[i, j] = -jac[i, j]
        lu[i, i] += d
    if not lu_factor(lu, piv):
        return np.nan
    inv_h = 1.0 / h
    _ros34_solve(lu, piv, K[0], u1, u1, u1, u1, 0.0, 0.0, 0.0, inv_h)
    for i in range(n):
        yt[i] = y[i] + RA21 * u1[i]
    fun(t + RAL2 * h, yt, ft, aux, args)
    _ros34_solve(lu, piv, ft, u2, u1, u1, u1, RC21, 0.0, 0.0, inv_h)
    for i in range(n):
        yt[i] = y[i] + RA31 * u1[i] + RA32 * u2[i]
    fun(t + RAL3 * h, yt, ft, aux, args)
    _ros34_solve(lu, piv, ft, u3, u1, u2, u2, RC31, RC32, 0.0, inv_h)
    for i in range(n):
        yt[i] = y[i] + RA41 * u1[i] + RA42 * u2[i] + RA43 * u3[i]
    fun(t_end, yt, ft, aux, args)
    _ros34_solve(lu, piv, ft, u4, u1, u2, u3, RC41, RC42, RC43, inv_h)
    for i in range(n):
        ynew[i] = y[i] + RM1 * u1[i] + RM2 * u2[i] + RM3 * u3[i] + RM4 * u4[i]
    fun(t_end, ynew, K[K_END], aux, args)
    err = K[5]  # the last stage's f is spent: the error estimate y1 - y1_hat goes there
    for i in range(n):
        err[i] = RME1 * u1[i] + RME2 * u2[i] + RME3 * u3[i] + RME4 * u4[i]
    return weighted_rms(y, ynew, err, rtol, atol, wtol)


@no_alloc
def weighted_rms(y0, y1, e, rtol, atol, wtol):
    """RMS norm of the error estimate ``e``, each state scaled by wtol_i (atol + rtol max(|y0_i|, |y1_i|))."""
    s = 0.0
    for i in range(y0.shape[0]):
        sc = wtol[i] * (atol + rtol * max(abs(y0[i]), abs(y1[i])))
        s += (e[i] / sc) ** 2
    return math.sqrt(s / y0.shape[0])


@inlined
def trial_step(fun, method, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, args, lin):
    """One trial step of ``method`` (METHOD_DP5 | METHOD_ROS2 | METHOD_ROS34; the Rosenbrock methods with a
    finite-difference Jacobian at (t, y) into ``lin.jac``): (error norm, stiffness indicator, rhs evaluations)."""
    n = y.shape[0]
    if method == METHOD_ROS2:
        return ros2_step(fun, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, args, lin.jac), 0.0, n + RHS_PER_ROS2_STAGES
    if method == METHOD_ROS34:
        jacobian_fd(fun, t, y, K[0], lin.jac, yt, K[1], aux, args)
        return ros34_step(fun, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, args, lin), 0.0, n + RHS_PER_ROS34
    err, stiffness = dp_step(fun, t, y, h, t_end, K, ynew, yt, aux, rtol, atol, args)
    return err, stiffness, RHS_PER_DP5


@no_alloc
def dense(step, th, out):
    """The step's solution at t + th h into ``out``: DOPRI5's 4th-order continuous extension, or for a
    Rosenbrock step the cubic Hermite interpolant of (y0, f0, y1, f1)."""
    y0, K, y1, h = step.y0, step.K, step.y1, step.h
    if step.method != METHOD_DP5:
        h00, h10, h01, h11 = hermite_basis(th)
        for i in range(y0.shape[0]):
            out[i] = h00 * y0[i] + h10 * h * K[0, i] + h01 * y1[i] + h11 * h * K[K_END, i]
        return
    th2 = th * th
    th3 = th2 * th
    th4 = th3 * th
    b1 = D11 * th + D12 * th2 + D13 * th3 + D14 * th4
    b3 = D32 * th2 + D33 * th3 + D34 * th4
    b4 = D42 * th2 + D43 * th3 + D44 * th4
    b5 = D52 * th2 + D53 * th3 + D54 * th4
    b6 = D62 * th2 + D63 * th3 + D64 * th4
    b7 = D72 * th2 + D73 * th3 + D74 * th4
    k1, k3, k4, k5, k6, k7 = K[0], K[2], K[3], K[4], K[5], K[K_END]
    for i in range(y0.shape[0]):
        out[i] = y0[i] + h * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i] + b7 * k7[i])
