"""Dense LU factorisation with partial pivoting and its solve, in place, for the Rosenbrock steps.

The flight's linear systems are small (13 states, a few more per elastic riser) and solved a few
times per step: Doolittle's elimination with row pivoting (Golub & Van Loan, Matrix Computations,
4th ed. 2013, algorithms 3.4.1 and 3.4.2) on arrays the caller owns, so a step allocates nothing and
needs neither numba's runtime nor LAPACK (``np.linalg`` would load scipy's LAPACK bindings with the
kernels).
"""

from .jit import no_alloc


@no_alloc
def lu_factor(a, piv):
    """Factor the square ``a`` in place into P a = L U (unit lower L below the diagonal, U on and above it).

    Parameters
    ----------
    a : numpy.ndarray
        (n, n) matrix, overwritten by its factors.
    piv : numpy.ndarray
        (n,) int array, overwritten: row ``piv[k]`` was swapped with row k at step k.

    Returns
    -------
    bool
        False when a pivot is exactly zero (the matrix is singular to working precision).
    """
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            lik = a[i, k] * inv
            a[i, k] = lik
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]
    return True


@no_alloc
def lu_solve(lu, piv, b):
    """Solve a x = b in place (``b`` becomes x) from the factors of :func:`lu_factor`."""
    n = lu.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= lu[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * b[j]
        b[i] = s / lu[i, i]
