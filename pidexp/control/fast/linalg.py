"""Dense linear algebra for the compiled controller (numba), on small matrices (n = 18).

For these sizes a compiled loop beats a numpy call, whose overhead (~1-2 us) exceeds
its arithmetic. Every inverse is a Cholesky factorisation (or a 3 x 3 adjugate);
a failed factorisation returns ok = False, and the controller then hands the tick
to the reference implementation. Compiled once per machine and source
(`pidexp.compiled`: numba's cache in a folder per version of the compiled modules).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pidexp.compiled import compile_options

OPTS = dict(compile_options(), fastmath={"reassoc", "contract"})


@njit(**OPTS)
def cholesky(A):
    """Lower Cholesky factor L of a symmetric positive-definite A (lower triangle read)."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return L, False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return L, True


@njit(**OPTS)
def cho_solve(L, B):
    """A⁻¹ B for A = L Lᵀ; B is (n, m): L Y = B, then Lᵀ X = Y."""
    X = B.copy()
    _substitute(L, X, False)
    _substitute(L, X, True)
    return X


@njit(**OPTS)
def lower_solve(L, B):
    """L⁻¹ B for a lower-triangular L; B is (n, m)."""
    X = B.copy()
    _substitute(L, X, False)
    return X


@njit(**OPTS)
def _substitute(L, X, transposed):
    """X <- L⁻¹ X (forward substitution) or, `transposed`, X <- L⁻ᵀ X (backward: Lᵀ's
    row i is L's column i), in place. Row operations, so the inner loops run along rows
    (indexed in place: a row view per step costs more than its arithmetic)."""
    n, m = X.shape
    for step in range(n):
        i = n - 1 - step if transposed else step
        for done in range(step):  # the rows already solved
            k = n - 1 - done if transposed else done
            f = L[k, i] if transposed else L[i, k]
            for c in range(m):
                X[i, c] -= f * X[k, c]
        f = 1.0 / L[i, i]
        for c in range(m):
            X[i, c] *= f


@njit(**OPTS)
def gram(V):
    """Vᵀ V, summed row by row of V (exactly symmetric: C[i, j] and C[j, i] add the same
    products in the same order)."""
    return t_mm(V, V)


@njit(**OPTS)
def cho_inverse(L):
    """A⁻¹ for A = L Lᵀ."""
    return cho_solve(L, np.eye(L.shape[0]))


@njit(**OPTS)
def mv(A, x):
    """A @ x as a plain loop: for these sizes a BLAS call costs more than its arithmetic."""
    n, m = A.shape
    y = np.empty(n)
    for i in range(n):
        acc = 0.0
        for k in range(m):
            acc += A[i, k] * x[k]
        y[i] = acc
    return y


@njit(**OPTS)
def mtv(A, x):
    """Aᵀ @ x, row by row of A (the inner loop runs along A's rows)."""
    n, m = A.shape
    y = np.zeros(m)
    for k in range(n):
        a = x[k]
        for j in range(m):
            y[j] += A[k, j] * a
    return y


@njit(**OPTS)
def mm(A, B, out=None):
    """A @ B in i-k-j order (the inner loop runs along rows of B and of the result);
    zero entries of A are skipped. Into `out` (m, n) when given, else a new array."""
    m, p = A.shape
    n = B.shape[1]
    if out is None:
        C = np.zeros((m, n))
    else:
        C = out
        C[:] = 0.0
    for i in range(m):
        for k in range(p):
            a = A[i, k]
            if a != 0.0:  # the Jacobians' columns off a foot's chain
                for j in range(n):
                    C[i, j] += a * B[k, j]
    return C


@njit(**OPTS)
def mm_t(A, B):
    """A @ Bᵀ: dot products of the rows of A and B."""
    m, p = A.shape
    n = B.shape[0]
    C = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            acc = 0.0
            for k in range(p):
                acc += A[i, k] * B[j, k]
            C[i, j] = acc
    return C


@njit(**OPTS)
def t_mm(A, B):
    """Aᵀ @ B, summed row by row of A and B (the inner loop runs along rows of B and of
    the result; no transposed copy of A); zero entries of A are skipped. The same sums in
    the same order as `mm` of Aᵀ."""
    p, m = A.shape
    n = B.shape[1]
    C = np.zeros((m, n))
    for k in range(p):
        for i in range(m):
            a = A[k, i]
            if a != 0.0:
                for j in range(n):
                    C[i, j] += a * B[k, j]
    return C


@njit(**OPTS)
def tr(A):
    """Aᵀ, contiguous."""
    return np.ascontiguousarray(A.T)


@njit(**OPTS)
def inverse3(B):
    """B⁻¹ of a 3 x 3 block by its adjugate, and whether B is well conditioned
    (Frobenius condition number below 1e6; else the caller takes the M⁻¹ route)."""
    adj = np.empty((3, 3))
    adj[0, 0] = B[1, 1] * B[2, 2] - B[1, 2] * B[2, 1]
    adj[0, 1] = B[0, 2] * B[2, 1] - B[0, 1] * B[2, 2]
    adj[0, 2] = B[0, 1] * B[1, 2] - B[0, 2] * B[1, 1]
    adj[1, 0] = B[1, 2] * B[2, 0] - B[1, 0] * B[2, 2]
    adj[1, 1] = B[0, 0] * B[2, 2] - B[0, 2] * B[2, 0]
    adj[1, 2] = B[0, 2] * B[1, 0] - B[0, 0] * B[1, 2]
    adj[2, 0] = B[1, 0] * B[2, 1] - B[1, 1] * B[2, 0]
    adj[2, 1] = B[0, 1] * B[2, 0] - B[0, 0] * B[2, 1]
    adj[2, 2] = B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]
    det = B[0, 0] * adj[0, 0] + B[0, 1] * adj[1, 0] + B[0, 2] * adj[2, 0]
    nb2 = na2 = 0.0  # squared Frobenius norms of B and adj (summed in place: no temporaries)
    for r in range(3):
        for c in range(3):
            nb2 += B[r, c] * B[r, c]
            na2 += adj[r, c] * adj[r, c]
    if not np.sqrt(nb2) * np.sqrt(na2) < 1e6 * abs(det):
        return adj, False
    for r in range(3):
        for c in range(3):
            adj[r, c] /= det
    return adj, True
