"""The Jacobian of a simulator's residuals for :func:`airdrop.identify.optimisers.refine`, and the
stop of a fit once its steps gain less than the simulator's noise.

A column of a forward-difference Jacobian costs one simulation, and all ``k + 1`` rows of one
Jacobian are flown in one batch. With ``rel_cost_tol`` the fit ends at the first accepted step
that lowered the cost by less than that share of it: a simulator's residuals carry the solver's
rounding noise (about 1e-7 of the cost at rtol 1e-6), and scipy's own ``ftol`` asks for a
trust-region ratio > 0.25 as well, which that noise rarely gives; the region then shrinks step by
step, one Jacobian per step, until ``xtol`` holds.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.optimize import lsq_linear

# Levenberg damping of the starting step, relative to the mean diagonal of J^T J (as diagnose.search.train_fit)
START_DAMPING = 1e-6
# the step is taken only where the linear model held: actual over predicted decrease of the cost at
# least this (the acceptance ratio of a trust-region step, Nocedal & Wright, Numerical Optimization, alg. 4.1)
START_RATIO = 0.25


class Converged(Exception):
    """Raised inside the Jacobian callback when the last step gained less than the tolerance;
    carries the iterate, its residuals and its Jacobian."""

    def __init__(self, x, f, J):
        super().__init__("converged")
        self.x, self.f, self.J = x, f, J


class BatchJacobian:
    """Forward-difference Jacobians of ``residual_batch`` (one batch of ``k + 1`` rows) and the
    convergence test; ``residuals`` and ``jac`` are the callbacks for scipy's ``least_squares``."""

    def __init__(self, residual_batch: Callable, lo, hi, diff_step: float, count: list,
                 rel_cost_tol: float | None = None):
        self.batch, self.lo, self.hi, self.diff_step, self.count = residual_batch, lo, hi, diff_step, count
        self.rel_cost_tol = rel_cost_tol
        self.last_cost = np.inf  # the cost at the last iterate (trust-region iterates only go down)
        self.known: dict[bytes, tuple] = {}  # x -> (residuals, Jacobian or None) flown by the start

    def residuals(self, x) -> np.ndarray:
        """The residual vector at ``x`` (one simulation, unless the start flew it)."""
        x = np.asarray(x, float)
        if x.tobytes() in self.known:
            return self.known[x.tobytes()][0]
        self.count[0] += 1
        return np.asarray(self.batch(x[None, :]), dtype=float)[0]

    def _flown_jac(self, x):
        """(residuals, Jacobian) at ``x`` by forward differences in one batch (step reversed at an upper bound)."""
        h = np.minimum(self.diff_step * np.maximum(np.abs(x), 1e-3 * (self.hi - self.lo)), 0.5 * (self.hi - self.lo))
        h = np.where(x + h > self.hi, -h, h)
        batch = np.asarray(self.batch(np.vstack([x, x + np.diag(h)])), dtype=float)
        self.count[0] += x.size + 1
        return batch[0], (batch[1:] - batch[0]).T / h

    def gauss_newton_start(self, x0, inset) -> np.ndarray:
        """The start for scipy: ``x0`` moved by one bounded, lightly damped Gauss-Newton step
        (``scipy.optimize.lsq_linear``; kept ``inset`` inside the box) if it lowers the cost by at least
        START_RATIO of the decrease its linear model predicts, else ``x0``.
        Costs the Jacobian at ``x0`` (which scipy then reuses if the step is refused) and one flight."""
        x0 = np.asarray(x0, float)
        f0, J0 = self._flown_jac(x0)
        self.known = {x0.tobytes(): (f0, J0)}
        if not (np.all(np.isfinite(J0)) and np.all(np.isfinite(f0))):
            return x0
        lam = START_DAMPING * float(np.sum(J0 * J0)) / x0.size
        A = np.vstack([J0, math.sqrt(lam) * np.eye(x0.size)])
        b = np.concatenate([-f0, np.zeros(x0.size)])
        lo, hi = self.lo + inset, self.hi - inset
        d = lsq_linear(A, b, bounds=(np.minimum(lo - x0, 0.0), np.maximum(hi - x0, 0.0))).x
        x1 = np.clip(x0 + d, np.minimum(lo, x0), np.maximum(hi, x0))
        if np.array_equal(x1, x0):
            return x0
        f1 = self.residuals(x1)
        lin = f0 + J0 @ (x1 - x0)
        predicted = float(f0 @ f0) - float(lin @ lin)
        if not float(f0 @ f0) - float(f1 @ f1) >= START_RATIO * predicted > 0.0:
            return x0
        self.known[x1.tobytes()] = (f1, None)
        return x1

    def jac(self, x) -> np.ndarray:
        """The Jacobian at the iterate ``x`` (forward differences; the start's, if it is ``x``)."""
        x = np.asarray(x, float)
        f, J = self.known.get(x.tobytes(), (None, None))
        if J is None:
            f, J = self._flown_jac(x)
        cost = 0.5 * float(f @ f)
        if self.rel_cost_tol is not None and self.last_cost - cost < self.rel_cost_tol * cost:
            raise Converged(x.copy(), f, J)
        self.last_cost = cost
        return J
