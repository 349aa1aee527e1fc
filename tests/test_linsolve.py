"""The in-place LU of the Rosenbrock steps (``core/linsolve.py``) against systems with known solutions."""

import numpy as np

from airdrop.core.linsolve import lu_factor, lu_solve


def test_lu_solves_a_system_whose_solution_is_known():
    """A x = b with x chosen first; a matrix that needs row swaps (zero leading pivot), and the 13-state size."""
    rng = np.random.default_rng(26)
    for a in (np.array([[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]]), rng.normal(size=(13, 13)) + 5 * np.eye(13)):
        x = rng.normal(size=a.shape[0])
        b = a @ x
        lu = a.copy()
        piv = np.zeros(a.shape[0], dtype=np.int64)
        assert lu_factor(lu, piv)
        lu_solve(lu, piv, b)
        np.testing.assert_allclose(b, x, rtol=1e-12, atol=1e-12)


def test_lu_reports_a_singular_matrix():
    a = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert not lu_factor(a, np.zeros(2, dtype=np.int64))
