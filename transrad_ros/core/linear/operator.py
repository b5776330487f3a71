"""The assembled finite-difference beam operator with its ghost nodes eliminated.

Nodes 1..M sit at x = 0, dx, ..., L. The fourth-derivative stencils (Appendix A) reach two
ghost nodes beyond each end. At each end the two boundary conditions

    [w'''; w''] = K(s) [w; w'] + r(s)        (Eqs. 70, 71)

with the dynamic stiffness K of the semi-infinite domain and a known forcing r, discretised
with w', w'', w''' on the same nine points, give the ghosts as g = G(s) w + A(s)^-1 r. The
operator of interval n is then banded (6 sub- and super-diagonals) and depends on s only
through its diagonal and the 4 x 7 corner blocks.

Banded matrices are stored by rows, node-major with the frequency last: R[i, d] =
Z[i, i + d - BAND] of shape (M, 2 BAND + 1, n), and right-hand sides as (M, n), so that each
row operation works on contiguous vectors over all frequencies.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .stencil import CENTRAL_D4, END_DERIVS, HYBRID_D4_NODE1, HYBRID_D4_NODE2, fornberg

BAND = 6            # sub/super-diagonals after ghost elimination
NEAR = 7            # interior nodes reached by the end stencils
MARGIN = 8          # free nodes kept on each side of the changed ones in the middle block
JUMP_ORDERS = range(4, 8)   # derivatives whose jumps the interface correction removes


def d4_extended(M: int, dx: float) -> np.ndarray:
    """(M, M + 4) fourth-derivative matrix on [g_-1, g_0, w_1..w_M, g_M+1, g_M+2]."""
    E = np.zeros((M, M + 4))
    for i in range(2, M - 2):
        E[i, i - 2:i + 7] = CENTRAL_D4                  # node i+1 is extended index i+2
    E[0, :9] = HYBRID_D4_NODE1                           # Eq. (80)
    E[1, :9] = HYBRID_D4_NODE2                           # Eq. (81)
    E[M - 1, -9:] = HYBRID_D4_NODE1[::-1]                # Eq. (83)
    E[M - 2, -9:] = HYBRID_D4_NODE2[::-1]                # Eq. (82)
    return E / dx ** 4


def interface_correction(M: int, dx: float, x_j: float) -> tuple[np.ndarray, ...]:
    """Correction of the central D4 (Eq. 79) for a jump of k and c at x_j (immersed interface).

    Across a jump of the foundation w is C^3, and each side solves w'''' = -Z w + f with
    Z = rho s^2 + c s + k and a load f that is continuous in x (Eq. 25), so the derivatives
    jump by [w^(m)] = -Delta(s) w^(m-4)(x_j), Delta = [k] + [c] s. A row whose nine points
    straddle x_j reads its own side's w'''' once the jump polynomial
    J(x) = sum_m [w^(m)] (x - x_j)^m / m! (m = 4..7) is taken off the points across; a node
    on x_j takes the mean of both sides' equations, with the mean Z. The w^(n)(x_j), n <= 3,
    come from the five nodes nearest x_j, exact to O(dx^(4 - n)) on a C^3 field: every
    corrected row is then consistent to O(dx^4).

    Without it the stencil reads a blend of both sides' w'''' near x_j: on the abrupt jump
    of Fig. 7 (cubic load, 4000 Hz) max e(x) fell at second order only (7.5e-3, 1.9e-3,
    5.3e-4 at dx 0.1, 0.05, 0.025 m); see docs/convergence.md.

    Parameters
    ----------
    M : int
        Nodes of the grid x_i = i dx.
    dx : float
        Node spacing [m].
    x_j : float
        Position of the jump [m], at least 7 nodes from either end.

    Returns
    -------
    rows, cols, weights : numpy.ndarray
        Row i of Z(s) gains ``weights * Delta(s)`` in column ``cols``; |i - col| <= BAND.
    """
    r0 = x_j / dx
    on_node = abs(r0 - round(r0)) < 1e-9
    first = int(round(r0)) if on_node else int(np.floor(r0))    # last node at or left of x_j
    start = first - 2 if on_node or r0 - first < 0.5 else first - 1
    near = np.arange(start, start + 5)
    if first < 7 or first > M - 9:
        raise ValueError(f'a jump at x = {x_j:g} m is too close to an end of the grid')
    derivs = np.array([fornberg(near - r0, n) for n in range(4)])      # (4, 5), unit spacing
    factorial = np.cumprod(np.arange(1.0, JUMP_ORDERS[-1] + 1))
    rows, cols, weights = [], [], []
    for i in range(first - 3, first + 4 + (not on_node)):
        r = np.arange(i - 4, i + 5) - r0                              # the row's points
        if i < r0 - 1e-9:
            a = np.where(r > 0, -CENTRAL_D4, 0.0)       # left row: take J off the right points
        elif i > r0 + 1e-9:
            a = np.where(r < 0, CENTRAL_D4, 0.0)        # right row: add J to the left points
        else:
            a = 0.5 * np.where(r > 0, -CENTRAL_D4, CENTRAL_D4)   # on x_j: the mean of both
        # J at the row's points per unit Delta: -sum_m r^m / m! w^(m-4)(x_j)
        poly = np.array([-r ** m / factorial[m - 1] for m in JUMP_ORDERS])   # (4, 9)
        w = a @ poly.T @ derivs
        rows += [i] * len(near)
        cols += list(near)
        weights += list(w)
    return np.array(rows), np.array(cols), np.array(weights)


def dynamic_stiffness(k: np.ndarray, side: str) -> np.ndarray:
    """K(s) of a semi-infinite beam: [w'''; w''] = K [w; w'] at its end (..., 2, 2)."""
    K = np.empty(k.shape + (2, 2), dtype=complex)
    sgn = 1.0 if side == 'left' else -1.0
    K[..., 0, 0] = sgn * (1 - 1j) * k ** 3
    K[..., 0, 1] = 1j * k ** 2
    K[..., 1, 0] = -1j * k ** 2
    K[..., 1, 1] = sgn * (1 + 1j) * k
    return K


class End:
    """Ghost-node elimination at one end for all frequencies of the grid.

    The nine stencil points are ordered from the outside in: the far ghost, the near ghost,
    then seven nodes counted from the end inward; the right end is the mirror image.
    """

    def __init__(self, k: np.ndarray, dx: float, side: str):
        self.side = side
        sgn = 1.0 if side == 'left' else -1.0
        phi = {m: sgn ** m * END_DERIVS[m] / dx ** m for m in (1, 2, 3)}
        K = dynamic_stiffness(k, side)
        # rows: shear (w''') and moment (w'') conditions; columns: g, then w (end inward)
        A = np.empty(k.shape + (2, 2), dtype=complex)
        B = np.empty(k.shape + (2, NEAR), dtype=complex)
        for row, m in ((0, 3), (1, 2)):
            A[..., row, :] = phi[m][:2] - K[..., row, 1, None] * phi[1][:2]
            B[..., row, :] = phi[m][2:] - K[..., row, 1, None] * phi[1][2:]
            B[..., row, 0] -= K[..., row, 0]
        self.K = K
        self.Ainv = np.linalg.inv(A)
        self.G = -self.Ainv @ B                      # ghosts = G w_near + Ainv r


class BeamOperator:
    """Z(s) = D4(s) + diag(rho s^2 + c s + k) for every frequency of a grid, by rows.

    Ghost columns of the extended D4 are folded into the corners through :class:`End`;
    :class:`Factorised` solves with it. ``interface`` = (x_j, [k], [c]) adds the correction
    of :func:`interface_correction` for a jump of the foundation at x_j (scaled by EI).
    """

    def __init__(self, M: int, dx: float, s: np.ndarray, k_left: np.ndarray,
                 k_right: np.ndarray, interface: tuple[float, float, float] | None = None):
        self.M, self.dx, self.s = M, dx, s
        self._interface = None
        if interface is not None:
            x_j, dk, dc = interface
            rows, cols, weights = interface_correction(M, dx, x_j)
            self._interface = (rows, cols - rows + BAND,
                               np.multiply.outer(weights, dk + dc * s))
        E = d4_extended(M, dx)
        self.left = End(k_left, dx, 'left')
        self.right = End(k_right, dx, 'right')
        # ghost columns: left ghost j couples rows 0..3; right ghosts rows M-4..M-1
        self.EgL = E[:4, :2]                          # (4, 2)
        self.EgR = E[M - 4:, -2:][:, ::-1]            # (4, 2), ghost order: far, near
        Eint = E[:, 2:-2]
        self._static = np.zeros((M, 2 * BAND + 1))
        for i in range(M):
            lo, hi = max(0, i - BAND), min(M, i + BAND + 1)
            self._static[i, lo - i + BAND:hi - i + BAND] = Eint[i, lo:hi]
        # rows 0..3 and M-4..M-1 receive the ghosts' coupling, by rows: (2, 4, 2 BAND + 1, n)
        cornerL = np.einsum('rg,fgn->rnf', self.EgL, self.left.G)
        cornerR = np.einsum('rg,fgn->rnf', self.EgR, self.right.G)
        self._corners = np.zeros((2, 4, 2 * BAND + 1, len(s)), dtype=complex)
        for r in range(4):
            for n in range(NEAR):
                self._corners[0, r, n - r + BAND] = cornerL[r, n]
                i, j = M - 4 + r, M - 1 - n
                self._corners[1, r, j - i + BAND] = cornerR[r, n]

    def coupled(self, rows: np.ndarray) -> np.ndarray:
        """Return the columns that rows ``rows`` of Z(s) reach at some frequency, ascending."""
        reach = self._static != 0
        reach[:, BAND] = True
        reach[:4] |= np.any(self._corners[0] != 0, axis=-1)
        reach[-4:] |= np.any(self._corners[1] != 0, axis=-1)
        if self._interface is not None:
            reach[self._interface[:2]] = True
        rows = np.asarray(rows)
        i, d = np.nonzero(reach[rows])
        return np.unique(rows[i] + d - BAND)

    def band(self, c: np.ndarray, k: np.ndarray, rho: float) -> np.ndarray:
        """Z(s) by rows (M, 2 BAND + 1, n) for nodal damping c and stiffness k."""
        R = np.empty(self._static.shape + (len(self.s),), dtype=complex)
        R[...] = self._static[:, :, None]
        R[:, BAND] += rho * self.s ** 2 + np.multiply.outer(c, self.s) + k[:, None]
        R[:4] += self._corners[0]
        R[-4:] += self._corners[1]
        if self._interface is not None:
            rows, diagonals, terms = self._interface
            np.add.at(R, (rows, diagonals), terms)
        return R

    def add_boundary_rhs(self, f: np.ndarray, rL: np.ndarray, rR: np.ndarray) -> None:
        """Add to f (M, n) the right-hand side of the known boundary forcing (n, 2) per end."""
        f[:4] -= self.EgL @ (self.left.Ainv @ rL[..., None])[..., 0].T
        f[-4:] -= self.EgR @ (self.right.Ainv @ rR[..., None])[..., 0].T


class _Sweep:
    """Gaussian elimination without pivoting of the first rows of a banded matrix by rows.

    ``R`` (m, 2 BAND + 1, n), a view that may run backwards, is reduced in place: pivot rows
    0..stop-1 are eliminated from the rows below them (up to the last row of ``R``), which
    keep the updated Schur complement. The factors stay in ``R``, which the sweep keeps: each
    multiplier in the entry it eliminates (below the diagonal, in a column < stop), the
    pivot rows of U scaled by their inverse pivots ``dinv``. The substitutions work on a
    right-hand side viewed the same way as ``R``.
    """

    def __init__(self, R: np.ndarray, stop: int):
        m = R.shape[0]
        self.stop, self.R = stop, R
        with np.errstate(divide='ignore', invalid='ignore'):    # a zero pivot: see below
            for j in range(stop):
                h = min(BAND, m - 1 - j)
                if h == 0:
                    break
                column, block = self._column(j, h), self._block(j, h)
                column /= R[j, BAND]                             # the multipliers, in place
                block -= column[:, None] * R[j, BAND + 1:]
        pivot = R[:stop, BAND]
        small = ~(np.abs(pivot) > 1e-12 * np.abs(R[:stop, BAND:]).max(axis=1))  # or not finite
        if np.any(small):
            j, f = np.argwhere(small)[0]
            raise np.linalg.LinAlgError(
                f'beam operator singular without pivoting at row {j}, frequency index {f}')
        self.dinv = 1.0 / pivot
        R[:stop, BAND + 1:] *= self.dinv[:, None]

    def _column(self, j: int, h: int) -> np.ndarray:
        """Rows j+1..j+h's entries in column j (h, n): each one row down, one diagonal left."""
        s0, s1, s2 = self.R.strides
        return as_strided(self.R[j + 1, BAND - 1], (h, self.R.shape[2]), (s0 - s1, s2))

    def _block(self, j: int, h: int) -> np.ndarray:
        """Rows j+1..j+h's entries in columns j+1..j+BAND (h, BAND, n)."""
        s0, s1, s2 = self.R.strides
        return as_strided(self.R[j + 1, BAND], (h, BAND, self.R.shape[2]), (s0 - s1, s1, s2))

    def forward(self, f: np.ndarray) -> None:
        """Apply L^-1 to f (m, ..., n) in place: eliminate the pivot rows from the rows below."""
        m = f.shape[0]
        extra = (slice(None),) + (None,) * (f.ndim - 2)         # right-hand sides between
        for j in range(self.stop):
            h = min(BAND, m - 1 - j)
            if h:
                f[j + 1:j + 1 + h] -= self._column(j, h)[extra] * f[j]

    def back(self, x: np.ndarray) -> None:
        """Solve the pivot rows of U in place, bottom up; the rows below them hold x already."""
        m = x.shape[0]
        extra = (slice(None),) + (None,) * (x.ndim - 2)
        R = self.R
        for j in range(self.stop - 1, -1, -1):
            h = min(BAND, m - 1 - j)
            x[j] *= self.dinv[j]
            if h:
                x[j] -= (R[j, BAND + 1:BAND + 1 + h][extra] * x[j + 1:j + 1 + h]).sum(axis=0)


class Factorised:
    """LU factors of Z(s) at every frequency, kept for the run and updated at events.

    The elimination runs without pivoting from both ends towards a middle block that holds
    every node whose branch left the reference (a twisted factorisation). A Gaussian step
    only adds to the rows below its pivot, so the outer sweeps do not depend on the middle
    nodes' diagonal: an event refactorises the middle block alone (tens of rows), and an
    interval costs one substitution, vectorised across frequencies. LAPACK's banded solver,
    one call per frequency at 45 us a call, took a third of a converged run.

    Without pivoting the elimination is safe here: for omega > 0 the diagonal's imaginary
    part omega (c + 2 rho sigma) is positive, and at omega = 0 the operator is positive
    definite. Measured against LAPACK with partial pivoting, the solutions agreed to 5e-12
    with a growth factor of 1.0; tests/test_operator.py holds them to 1e-10, with separated
    nodes and a moved middle block. When changed nodes fall outside
    the middle block it is moved, with margins, and the outer sweeps redone.
    """

    def __init__(self, band: Callable[[np.ndarray, np.ndarray], np.ndarray], s: np.ndarray,
                 c_ref: np.ndarray, k_ref: np.ndarray):
        self.s, self._band = s, band
        self.c_ref, self.k_ref = c_ref.copy(), k_ref.copy()
        self.M = M = k_ref.size
        self._split(max(0, M // 2 - BAND), min(M - 1, M // 2 + BAND))

    def _split(self, a: int, b: int) -> None:
        """Eliminate rows 0..a-1 top down and M-1..b+1 bottom up; keep rows a..b's rest."""
        R = self._band(self.c_ref, self.k_ref)
        M = self.M
        self.window = (a, b)
        self.top = _Sweep(R[:b + 1], a)
        self.bottom = _Sweep(R[::-1, ::-1][:M - a], M - 1 - b)
        # rows a..b: their Schur complement, less the multipliers the sweeps left in them
        middle = R[a:b + 1].copy()
        column = np.arange(a, b + 1)[:, None] - BAND + np.arange(2 * BAND + 1)
        middle[(column < a) | (column > b)] = 0.0
        self._middle_ref = middle
        self._middle_ck = None

    def _middle(self, c: np.ndarray, k: np.ndarray) -> _Sweep:
        """Factors of the middle block for the current foundation, redone when it changed."""
        a, b = self.window
        ck = np.stack([c[a:b + 1], k[a:b + 1]])
        if self._middle_ck is None or not np.array_equal(ck, self._middle_ck):
            R = self._middle_ref.copy()
            R[:, BAND] += (np.multiply.outer(ck[0] - self.c_ref[a:b + 1], self.s)
                           + (ck[1] - self.k_ref[a:b + 1])[:, None])
            self._middle_sweep = _Sweep(R, b - a + 1)
            self._middle_ck = ck
        return self._middle_sweep

    def solve(self, f: np.ndarray, c: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Z^-1 f for f (M, n) or (M, K, n) and nodal damping c and stiffness k, in place."""
        changed = np.flatnonzero((c != self.c_ref) | (k != self.k_ref))
        a, b = self.window
        if changed.size and (changed[0] < a or changed[-1] > b):
            lo, hi = changed[0], changed[-1]
            pad = max(MARGIN, hi - lo)
            a, b = max(0, lo - pad), min(self.M - 1, hi + pad)
            self._split(a, b)
        middle = self._middle(c, k)
        rev = f[::-1]
        self.top.forward(f)
        self.bottom.forward(rev)
        mid = f[a:b + 1]
        middle.forward(mid)
        middle.back(mid)
        self.top.back(f)
        self.bottom.back(rev)
        return f
