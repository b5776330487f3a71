"""Symmetric positive definite banded systems with constant off-diagonals, compiled.

The matrix of a time step of the 9-point stencil (Eq. 79): a diagonal that varies from node
to node (the foundation's branch, damping and the step's mass term) and four off-diagonals
that do not (the stencil over dx^4). :func:`factor` factors it twisted, from both ends
towards the middle: the rows above the middle ``BAND`` rows (the top) as L D L^T with L unit
lower banded, the rows below them (the bottom) the same way in reverse order, and the middle
rows through their Schur complement, which couples the two halves. A solve (:func:`solve`)
then runs two independent recurrences at once, one from each end to the middle and back,
each a single multiply-add from row to row: half the dependent chain of one substitution
over all rows. Both cost O(N) and take none of LAPACK's call overhead, which at a few
thousand nodes is most of the time of a step. The factor is exact: it is the LU
factorisation of the matrix with the middle rows ordered last.
"""
from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

BAND = 4                    # off-diagonals on each side
SMALLEST = 3 * BAND         # rows a matrix must have: top and bottom of BAND rows at least


class Factor(NamedTuple):
    """The twisted factor of an N-row matrix (module doc); m = (N - BAND) // 2.

    ``top`` (BAND + 2, m + BAND) holds the rows 0..m-1: ``top[0, i]`` = 1 / D_i,
    ``top[d, i]`` = L[i, i - d] (d = 1..BAND, zero where i < d), ``top[BAND + 1, i]`` = D_i,
    and BAND columns of zeros past row m - 1. ``bottom`` holds the rows N - 1 down to
    m + BAND the same way, its row i the matrix's row N - 1 - i. ``middle`` (BAND, BAND) is
    the inverse of the Schur complement of the rows m..m+BAND-1.
    """

    top: np.ndarray
    bottom: np.ndarray
    middle: np.ndarray


SETTLED = 1e-15             # relative change of a factor row below which it is the old one


@numba.njit(cache=True, nogil=True)
def _ldl(diagonal, off, F, first, last):  # pragma: no cover (compiled)
    """Factor rows first.. of one half (``diagonal`` its rows, in its order) into ``F``.

    ``diagonal`` has changed in rows first..last only. Rows before ``first`` do not depend
    on the change. Past ``last`` the change decays along the factor at the rate of the
    step's Green's function (some 30 rows to round-off at the stepping solver's steps); once
    BAND consecutive rows have each entry moved by less than ``SETTLED`` of itself, the
    later rows would move less still: the old ones are kept. Returns the rows recomputed.
    """
    n = diagonal.size
    quiet = 0
    F0, F1, F2, F3, F4, D = F[0], F[1], F[2], F[3], F[4], F[BAND + 1]
    off1, off2, off3, off4 = off[1], off[2], off[3], off[4]
    for i in range(first, n):
        if i >= BAND:                       # the loops below written out, in their order
            l4 = off4 * F0[i - 4]
            l3 = (off3 - l4 * F1[i - 3] * D[i - 4]) * F0[i - 3]
            l2 = (off2 - l3 * F1[i - 2] * D[i - 3] - l4 * F2[i - 2] * D[i - 4]) * F0[i - 2]
            l1 = (off1 - l2 * F1[i - 1] * D[i - 2] - l3 * F2[i - 1] * D[i - 3]
                  - l4 * F3[i - 1] * D[i - 4]) * F0[i - 1]
            total = (diagonal[i] - l1 * l1 * D[i - 1] - l2 * l2 * D[i - 2]
                     - l3 * l3 * D[i - 3] - l4 * l4 * D[i - 4])
            same = (abs(l4 - F4[i]) <= SETTLED * abs(l4) and abs(l3 - F3[i]) <= SETTLED * abs(l3)
                    and abs(l2 - F2[i]) <= SETTLED * abs(l2)
                    and abs(l1 - F1[i]) <= SETTLED * abs(l1)
                    and abs(total - D[i]) <= SETTLED * abs(total))
            F4[i], F3[i], F2[i], F1[i], D[i], F0[i] = l4, l3, l2, l1, total, 1.0 / total
            if i > last:
                quiet = quiet + 1 if same else 0
                if quiet == BAND:
                    return i + 1 - first
            continue
        same = True
        for d in range(min(BAND, i), 0, -1):
            j = i - d
            total = off[d]
            for e in range(d + 1, min(BAND, i) + 1):
                total -= F[e, i] * F[e - d, j] * D[i - e]
            new = total * F[0, j]
            same = same and abs(new - F[d, i]) <= SETTLED * abs(new)
            F[d, i] = new
        total = diagonal[i]
        for d in range(1, min(BAND, i) + 1):
            total -= F[d, i] * F[d, i] * D[i - d]
        same = same and abs(total - D[i]) <= SETTLED * abs(total)
        D[i] = total
        F[0, i] = 1.0 / total
        if i > last:
            quiet = quiet + 1 if same else 0
            if quiet == BAND:
                return i + 1 - first
    return n - first


@numba.njit(cache=True, nogil=True)
def _corner(F, m):  # pragma: no cover (compiled)
    """Return the inverse of a half's matrix on its last BAND rows and columns (BAND, BAND).

    With A = L D L^T and L lower triangular, that block of A^-1 is L_c^-T D_c^-1 L_c^-1 for
    the last BAND rows' block L_c of L and D_c of D.
    """
    inv = np.eye(BAND)                      # L_c^-1, by forward substitution of I
    for a in range(BAND):
        for b in range(a):
            total = 0.0
            for c in range(b, a):
                total -= F[a - c, m - BAND + a] * inv[c, b]
            inv[a, b] = total
    out = np.zeros((BAND, BAND))
    for a in range(BAND):
        for b in range(BAND):
            total = 0.0
            for c in range(max(a, b), BAND):
                total += inv[c, a] * F[0, m - BAND + c] * inv[c, b]
            out[a, b] = total
    return out


@numba.njit(cache=True, nogil=True)
def _invert(S, out):  # pragma: no cover (compiled)
    """Write the inverse of the symmetric positive definite (BAND, BAND) ``S`` into ``out``.

    Gauss-Jordan elimination without pivoting (stable for such a matrix), ``S`` overwritten:
    at this size, without LAPACK's call and copies, a tenth of np.linalg.inv's time.
    """
    for a in range(BAND):
        for b in range(BAND):
            out[a, b] = 1.0 if a == b else 0.0
    for p in range(BAND):
        r = 1.0 / S[p, p]
        for b in range(BAND):
            S[p, b] *= r
            out[p, b] *= r
        for a in range(BAND):
            if a != p:
                f = S[a, p]
                for b in range(BAND):
                    S[a, b] -= f * S[p, b]
                    out[a, b] -= f * out[p, b]


@numba.njit(cache=True, nogil=True)
def _schur(diagonal, off, top, bottom, out):  # pragma: no cover (compiled)
    """Write the inverse of the middle rows' Schur complement into ``out`` (BAND, BAND).

    It is :class:`Factor`'s middle. Middle row m + a couples to top row m - BAND + b by
    off[BAND + a - b] (b >= a), and to bottom row m + BAND + b (reversed index nB - 1 - b) by
    off[BAND + b - a] (b <= a).
    """
    m, nB = top.shape[1] - BAND, bottom.shape[1] - BAND
    S = np.empty((BAND, BAND))
    for a in range(BAND):
        for b in range(BAND):
            S[a, b] = diagonal[m + a] if a == b else off[abs(a - b)]
    C_top, C_bottom = _corner(top, m), _corner(bottom, nB)
    for a in range(BAND):
        for b in range(BAND):
            total = 0.0
            for p in range(a, BAND):            # top rows m - BAND + p, coupled to m + a
                for q in range(b, BAND):
                    total += off[BAND + a - p] * C_top[p, q] * off[BAND + b - q]
            # bottom: middle row m + a couples to bottom rows m + BAND + p, p <= a, which
            # in the bottom's own order are nB - 1 - p: the corner's index BAND - 1 - p
            for p in range(a + 1):
                for q in range(b + 1):
                    total += (off[BAND + p - a] * C_bottom[BAND - 1 - p, BAND - 1 - q]
                              * off[BAND + q - b])
            S[a, b] -= total
    _invert(S, out)


@numba.njit(cache=True, nogil=True)
def factor(diagonal: np.ndarray, off: np.ndarray) -> Factor:  # pragma: no cover (compiled)
    """Factor the matrix with ``diagonal`` (N,) and off-diagonals ``off`` (BAND + 1,).

    ``off[d]`` is the value on the d-th off-diagonal, d = 1..BAND (``off[0]`` unused).
    The matrix must be positive definite and have N >= ``SMALLEST`` rows.
    """
    n = diagonal.size
    if n < SMALLEST:
        raise ValueError('banded.factor: a matrix of fewer than 3 BAND rows')
    m = (n - BAND) // 2
    nB = n - m - BAND
    top, bottom = np.zeros((BAND + 2, m + BAND)), np.zeros((BAND + 2, nB + BAND))
    _ldl(diagonal[:m], off, top, 0, m - 1)          # every row: none is the old one
    _ldl(diagonal[::-1][:nB], off, bottom, 0, nB - 1)
    middle = np.empty((BAND, BAND))
    _schur(diagonal, off, top, bottom, middle)
    return Factor(top, bottom, middle)


@numba.njit(cache=True, nogil=True)
def refactor(diagonal: np.ndarray, off: np.ndarray, F: Factor, first: int,
             last: int) -> int:  # pragma: no cover (compiled)
    """Update the factor F of :func:`factor` in place; return the rows recomputed.

    ``diagonal`` has changed in rows first..last only. Each half recomputes its rows from
    the change towards the middle until they settle (``_ldl``); the middle's Schur
    complement is recomputed.
    """
    n = diagonal.size
    top, bottom = F.top, F.bottom
    m, nB = top.shape[1] - BAND, bottom.shape[1] - BAND
    rows = 0
    if first < m:
        rows += _ldl(diagonal[:m], off, top, first, min(last, m - 1))
    if last >= m + BAND:
        rows += _ldl(diagonal[::-1][:nB], off, bottom, n - 1 - last,
                     n - 1 - max(first, m + BAND))
    _schur(diagonal, off, top, bottom, F.middle)
    return rows


@numba.njit(cache=True, nogil=True)
def _middle(F, off, b, x):  # pragma: no cover (compiled)
    """Solve for the middle rows and take them out of both halves' right-hand sides.

    On entry ``x`` holds D^-1 L^-1 of the right-hand side ``b`` in each half; the middle
    rows' values are written into ``x`` and the halves' last BAND rows corrected, so that
    what remains is each half's back substitution.
    """
    top, bottom = F.top, F.bottom
    n = b.size
    m, nB = top.shape[1] - BAND, bottom.shape[1] - BAND
    p_top, p_bottom = np.zeros(BAND), np.zeros(BAND)    # A_half^-1 b_half at its last rows
    for a in range(BAND - 1, -1, -1):
        total_t, total_b = x[m - BAND + a], x[n - nB + BAND - 1 - a]
        for d in range(1, BAND - a):
            total_t -= top[d, m - BAND + a + d] * p_top[a + d]
            total_b -= bottom[d, nB - BAND + a + d] * p_bottom[a + d]
        p_top[a], p_bottom[a] = total_t, total_b
    r = np.empty(BAND)
    for a in range(BAND):
        total = b[m + a]
        for p in range(a, BAND):
            total -= off[BAND + a - p] * p_top[p]
        for p in range(a + 1):                   # bottom row m + BAND + p: p_bottom[BAND-1-p]
            total -= off[BAND + p - a] * p_bottom[BAND - 1 - p]
        r[a] = total
    for a in range(BAND):
        total = 0.0
        for c in range(BAND):
            total += F.middle[a, c] * r[c]
        x[m + a] = total
    # each half's right-hand side loses its coupling to the middle: q = A_half,middle x_M on
    # its last BAND rows, taken through L^-1 (those rows only) and D^-1
    t_top, t_bottom = np.zeros(BAND), np.zeros(BAND)
    for a in range(BAND):
        q_t, q_b = 0.0, 0.0
        for c in range(a + 1):                   # top row m - BAND + a to middle row m + c
            q_t += off[BAND - a + c] * x[m + c]
            q_b += off[BAND - a + c] * x[m + BAND - 1 - c]
        for d in range(1, a + 1):
            q_t -= top[d, m - BAND + a] * t_top[a - d]
            q_b -= bottom[d, nB - BAND + a] * t_bottom[a - d]
        t_top[a], t_bottom[a] = q_t, q_b
        x[m - BAND + a] -= q_t * top[0, m - BAND + a]
        x[n - nB + BAND - 1 - a] -= q_b * bottom[0, nB - BAND + a]


@numba.njit(cache=True, nogil=True)
def solve_into(F: Factor, off: np.ndarray, b: np.ndarray,
               x: np.ndarray) -> None:  # pragma: no cover (compiled)
    """Write the solution of A x = b into ``x`` (may be ``b``), A factored as ``F``.

    The top's and the bottom's substitutions run in one loop (module doc); each row sums its
    terms farthest first, so that the one on the row just solved comes last: the chain from
    row to row is one multiply-add.
    """
    top, bottom = F.top, F.bottom
    n = b.size
    m, nB = top.shape[1] - BAND, bottom.shape[1] - BAND
    T0, T1, T2, T3, T4 = top[0], top[1], top[2], top[3], top[4]
    B0, B1, B2, B3, B4 = bottom[0], bottom[1], bottom[2], bottom[3], bottom[4]
    t1 = t2 = t3 = t4 = s1 = s2 = s3 = s4 = 0.0
    for i in range(m):                            # L^-1, then D^-1; nB is m or m + 1
        y = b[i] - T4[i] * t4 - T3[i] * t3 - T2[i] * t2 - T1[i] * t1
        k = n - 1 - i
        z = b[k] - B4[i] * s4 - B3[i] * s3 - B2[i] * s2 - B1[i] * s1
        x[i] = y * T0[i]
        x[k] = z * B0[i]
        t4, t3, t2, t1 = t3, t2, t1, y
        s4, s3, s2, s1 = s3, s2, s1, z
    if nB > m:
        z = b[n - 1 - m] - B4[m] * s4 - B3[m] * s3 - B2[m] * s2 - B1[m] * s1
        x[n - 1 - m] = z * B0[m]
    _middle(F, off, b, x)
    t1 = t2 = t3 = t4 = s1 = s2 = s3 = s4 = 0.0
    if nB > m:
        s1 = x[n - 1 - m]                         # its back substitution has no terms
    for i in range(m - 1, -1, -1):                # L^-T: top rows up, bottom rows down
        y = x[i] - T4[i + 4] * t4 - T3[i + 3] * t3 - T2[i + 2] * t2 - T1[i + 1] * t1
        k = n - 1 - i
        z = x[k] - B4[i + 4] * s4 - B3[i + 3] * s3 - B2[i + 2] * s2 - B1[i + 1] * s1
        x[i] = y
        x[k] = z
        t4, t3, t2, t1 = t3, t2, t1, y
        s4, s3, s2, s1 = s3, s2, s1, z


@numba.njit(cache=True, nogil=True)
def solve(F: Factor, off: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover
    """Solve A x = b with the factor from :func:`factor`; ``b`` is left as it is."""
    x = np.empty(b.size)
    solve_into(F, off, b, x)
    return x


@numba.njit(cache=True, nogil=True)
def solve_near(half: np.ndarray, x: np.ndarray, base: int) -> None:  # pragma: no cover
    """Solve in place, in ``x``, on rows base.. of one half of a factor (:class:`Factor`).

    ``half`` is the factor's ``top`` or ``bottom``, ``x`` (n,) the right-hand side on
    that half's rows base..base + n - 1 in its own order (the bottom's reversed): zero
    near both ends, and the rows far from the middle ones. The half's substitutions run
    over those rows alone, from zero at each end: the solution of the whole matrix there
    where it decays towards both ends, as the step's Green's function does, and has
    decayed at them (what the caller checks). No factorisation: the half's is the whole
    matrix's.
    """
    n = x.size
    T0, T1, T2, T3, T4 = half[0], half[1], half[2], half[3], half[4]
    t1 = t2 = t3 = t4 = 0.0
    for q in range(n):
        i = base + q
        y = x[q] - T4[i] * t4 - T3[i] * t3 - T2[i] * t2 - T1[i] * t1
        x[q] = y * T0[i]
        t4, t3, t2, t1 = t3, t2, t1, y
    t1 = t2 = t3 = t4 = 0.0
    for q in range(n - 1, -1, -1):
        i = base + q
        y = x[q] - T4[i + 4] * t4 - T3[i + 3] * t3 - T2[i + 2] * t2 - T1[i + 1] * t1
        x[q] = y
        t4, t3, t2, t1 = t3, t2, t1, y


@numba.njit(cache=True, nogil=True)
def solve_across(F: Factor, off: np.ndarray, x: np.ndarray, first: int,
                 last: int) -> None:  # pragma: no cover (compiled)
    """Solve in place, in ``x`` (N,), for a right-hand side on rows first..last alone.

    The rows reach across the middle ones: first <= m - BAND and last >= m + 2 BAND - 1
    (m as :class:`Factor`). Each half's forward substitution runs from its end of the rows
    to the middle, where the right-hand side is zero beyond them, so L^-1 of it is zero
    there; the middle rows are solved, and the back substitutions run from the middle out
    to first and last. The rows first..last so come out as the whole matrix's solve, with
    no factorisation and no truncation; the rows outside are not written (the solution
    there is that of the Green's function, which the caller has seen decay).
    """
    top, bottom = F.top, F.bottom
    n = x.size
    m, nB = top.shape[1] - BAND, bottom.shape[1] - BAND
    T0, T1, T2, T3, T4 = top[0], top[1], top[2], top[3], top[4]
    B0, B1, B2, B3, B4 = bottom[0], bottom[1], bottom[2], bottom[3], bottom[4]
    t1 = t2 = t3 = t4 = 0.0
    for i in range(first, m):                   # L^-1, then D^-1, as solve_into
        y = x[i] - T4[i] * t4 - T3[i] * t3 - T2[i] * t2 - T1[i] * t1
        x[i] = y * T0[i]
        t4, t3, t2, t1 = t3, t2, t1, y
    s1 = s2 = s3 = s4 = 0.0
    for i in range(n - 1 - last, nB):           # the bottom's rows in its order
        k = n - 1 - i
        z = x[k] - B4[i] * s4 - B3[i] * s3 - B2[i] * s2 - B1[i] * s1
        x[k] = z * B0[i]
        s4, s3, s2, s1 = s3, s2, s1, z
    _middle(F, off, x, x)
    t1 = t2 = t3 = t4 = 0.0
    for i in range(m - 1, first - 1, -1):       # L^-T
        y = x[i] - T4[i + 4] * t4 - T3[i + 3] * t3 - T2[i + 2] * t2 - T1[i + 1] * t1
        x[i] = y
        t4, t3, t2, t1 = t3, t2, t1, y
    s1 = s2 = s3 = s4 = 0.0
    for i in range(nB - 1, n - 2 - last, -1):
        k = n - 1 - i
        z = x[k] - B4[i + 4] * s4 - B3[i + 3] * s3 - B2[i + 2] * s2 - B1[i + 1] * s1
        x[k] = z
        s4, s3, s2, s1 = s3, s2, s1, z
