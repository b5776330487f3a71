"""Symmetric positive definite banded systems with constant off-diagonals, compiled.

The matrix of a time step of the 9-point stencil (Eq. 79): a diagonal that varies from node
to node (the foundation's branch, damping and the step's mass term) and four off-diagonals
that do not (the stencil over dx^4). :func:`cholesky` factors it as L L^T, L lower banded
and stored by diagonals (``L[d, i]`` = L[i, i - d], d >= 1); :func:`solve` solves with the factor.
Both cost O(N) and take none of LAPACK's call overhead, which at a few thousand nodes is
most of the time of a step.
"""
from __future__ import annotations

import numba
import numpy as np

BAND = 4                    # off-diagonals on each side


@numba.njit(cache=True, nogil=True)
def cholesky(diagonal: np.ndarray, off: np.ndarray) -> np.ndarray:  # pragma: no cover
    """Factor the matrix with ``diagonal`` (N,) and off-diagonals ``off`` (BAND + 1,).

    ``off[d]`` is the value on the d-th off-diagonal, d = 1..BAND (``off[0]`` unused).
    Returns L (BAND + 1, N), its diagonal stored as 1 / L[i, i] (a multiplication in the
    solve's dependent chain instead of a division). The matrix must be positive definite.
    """
    L = np.zeros((BAND + 1, diagonal.size))
    refactor(diagonal, off, L, 0, diagonal.size - 1)    # every row: none is the old one
    return L


@numba.njit(cache=True, nogil=True)
def solve(L: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover (compiled)
    """Solve L L^T x = b with the factor from :func:`cholesky`.

    Each row sums its terms farthest first, so that the one on the row just solved comes
    last: the chain from row to row is one multiply-add and one multiplication.
    """
    n = b.size
    x = b.copy()
    for i in range(min(BAND, n)):
        total = x[i]
        for d in range(i, 0, -1):
            total -= L[d, i] * x[i - d]
        x[i] = total * L[0, i]
    L0, L1, L2, L3, L4 = L[0], L[1], L[2], L[3], L[4]
    for i in range(BAND, n):
        total = x[i] - L4[i] * x[i - 4] - L3[i] * x[i - 3] - L2[i] * x[i - 2]
        x[i] = (total - L1[i] * x[i - 1]) * L0[i]
    for i in range(n - 1, max(n - 1 - BAND, -1), -1):
        total = x[i]
        for d in range(n - 1 - i, 0, -1):
            total -= L[d, i + d] * x[i + d]
        x[i] = total * L0[i]
    for i in range(n - 1 - BAND, -1, -1):
        total = x[i] - L4[i + 4] * x[i + 4] - L3[i + 3] * x[i + 3] - L2[i + 2] * x[i + 2]
        x[i] = (total - L1[i + 1] * x[i + 1]) * L0[i]
    return x


SETTLED = 1e-15             # relative change of a factor row below which it is the old one


@numba.njit(cache=True, nogil=True)
def refactor(diagonal: np.ndarray, off: np.ndarray, L: np.ndarray, first: int,
             last: int) -> int:  # pragma: no cover (compiled)
    """Update the factor L of :func:`cholesky` in place; return the last row recomputed.

    ``diagonal`` has changed in rows first..last only.
    Rows before ``first`` do not depend on the change. Past ``last`` the change decays along
    the factor at the rate of the step's Green's function (some 30 rows to round-off at the
    stepping solver's steps); once BAND consecutive rows have each entry moved by less than
    ``SETTLED`` of itself, the later rows would move less still: the old ones are kept.
    """
    n = diagonal.size
    quiet = 0
    for i in range(first, n):
        same = True
        for d in range(min(BAND, i), 0, -1):
            j = i - d
            total = off[d]
            for e in range(d + 1, min(BAND, i) + 1):
                total -= L[e, i] * L[e - d, j]
            new = total * L[0, j]
            same = same and abs(new - L[d, i]) <= SETTLED * abs(new)
            L[d, i] = new
        total = diagonal[i]
        for d in range(1, min(BAND, i) + 1):
            total -= L[d, i] * L[d, i]
        new = 1.0 / np.sqrt(total)
        same = same and abs(new - L[0, i]) <= SETTLED * abs(new)
        L[0, i] = new
        if i > last:
            quiet = quiet + 1 if same else 0
            if quiet == BAND:
                return i
    return n - 1
