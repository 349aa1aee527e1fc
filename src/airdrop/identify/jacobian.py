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

from typing import Callable

import numpy as np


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

    def residuals(self, x) -> np.ndarray:
        """The residual vector at ``x`` (one simulation)."""
        self.count[0] += 1
        return np.asarray(self.batch(x[None, :]), dtype=float)[0]

    def jac(self, x) -> np.ndarray:
        """The Jacobian at the iterate ``x`` by forward differences (step reversed at an upper bound)."""
        x = np.asarray(x, float)
        h = np.minimum(self.diff_step * np.maximum(np.abs(x), 1e-3 * (self.hi - self.lo)), 0.5 * (self.hi - self.lo))
        h = np.where(x + h > self.hi, -h, h)
        batch = np.asarray(self.batch(np.vstack([x, x + np.diag(h)])), dtype=float)
        self.count[0] += x.size + 1
        f, J = batch[0], (batch[1:] - batch[0]).T / h
        cost = 0.5 * float(f @ f)
        if self.rel_cost_tol is not None and self.last_cost - cost < self.rel_cost_tol * cost:
            raise Converged(x.copy(), f, J)
        self.last_cost = cost
        return J
