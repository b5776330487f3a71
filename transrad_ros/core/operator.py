"""The assembled finite-difference beam operator with its ghost nodes eliminated.

Nodes 1..M sit at x = 0, dx, ..., L. The fourth-derivative stencils (Appendix A) reach two
ghost nodes beyond each end. At each end the two boundary conditions

    [w'''; w''] = K(s) [w; w'] + r(s)        (Eqs. 70, 71)

with the dynamic stiffness K of the semi-infinite domain and a known forcing r, discretised
with w', w'', w''' on the same nine points, give the ghosts as g = G(s) w + A(s)^-1 r. The
operator of interval n is then banded (6 sub- and super-diagonals) and depends on s only
through the 4 x 4 ... 7 x 7 corner blocks.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.linalg import lapack

from .stencil import CENTRAL_D4, END_DERIVS, HYBRID_D4_NODE1, HYBRID_D4_NODE2

BAND = 6            # sub/super-diagonals after ghost elimination
NEAR = 7            # interior nodes reached by the end stencils
MAX_ACTIVE = 48     # nodes off the reference operator before it is factorised anew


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
    """Z(s) = D4(s) + diag(rho s^2 + c s + k) for every frequency of a grid, banded.

    Ghost columns of the extended D4 are folded into the banded matrix through
    :class:`End`; :class:`Factorised` solves with it.
    """

    def __init__(self, M: int, dx: float, s: np.ndarray, k_left: np.ndarray,
                 k_right: np.ndarray):
        self.M, self.dx, self.s = M, dx, s
        E = d4_extended(M, dx)
        self.left = End(k_left, dx, 'left')
        self.right = End(k_right, dx, 'right')
        # ghost columns: left ghost j couples rows 0..3; right ghosts rows M-4..M-1
        self.EgL = E[:4, :2]                          # (4, 2)
        self.EgR = E[M - 4:, -2:][:, ::-1]            # (4, 2), ghost order: far, near
        Eint = E[:, 2:-2]
        nf = len(s)
        ab = np.zeros((nf, 2 * BAND + 1, M), dtype=complex)
        for i in range(M):                            # static part of the band
            lo, hi = max(0, i - BAND), min(M, i + BAND + 1)
            for j in range(lo, hi):
                ab[:, BAND + i - j, j] = Eint[i, j]
        # left ghosts: rows 0..3 receive EgL @ G_L over columns 0..6
        cornerL = np.einsum('rg,fgn->frn', self.EgL, self.left.G)
        cornerR = np.einsum('rg,fgn->frn', self.EgR, self.right.G)
        for r in range(4):
            for n in range(NEAR):
                ab[:, BAND + r - n, n] += cornerL[:, r, n]
                i, j = M - 4 + r, M - 1 - n
                ab[:, BAND + i - j, j] += cornerR[:, r, n]
        self._ab_static = ab

    def band(self, c: np.ndarray, k: np.ndarray, rho: float) -> np.ndarray:
        """Banded Z(s) for nodal damping c and stiffness k."""
        ab = self._ab_static.copy()
        ab[:, BAND, :] += rho * self.s[:, None] ** 2 + self.s[:, None] * c + k
        return ab

    def boundary_rhs(self, rL: np.ndarray, rR: np.ndarray) -> np.ndarray:
        """Right-hand side from the known boundary forcing (nf, 2) at each end."""
        f = np.zeros((len(self.s), self.M), dtype=complex)
        f[:, :4] -= np.einsum('rg,fg->fr', self.EgL,
                              (self.left.Ainv @ rL[..., None])[..., 0])
        f[:, -4:] -= np.einsum('rg,fg->fr', self.EgR,
                               (self.right.Ainv @ rR[..., None])[..., 0])
        return f


class Factorised:
    """LU factors of the reference operator Z_ref(s) at every frequency, kept for the run.

    An interval's operator differs from Z_ref only on the diagonal of the nodes whose
    branch left the reference: Z = Z_ref + U D U^T with U the unit columns of those P nodes.
    Woodbury gives Z^-1 f = y - G (I + D G_PP)^-1 D y_P with y = Z_ref^-1 f and
    G = Z_ref^-1 U; the columns G are solved once per node and kept (n M complex numbers
    each), so an event costs one back-substitution per frequency instead of a factorisation.
    Past MAX_ACTIVE nodes the current operator is factorised and becomes the reference: at
    1.05 c_min on a 0.1 m grid the columns of a few hundred yielded nodes took 7 GB.
    """

    def __init__(self, band: Callable[[np.ndarray, np.ndarray], np.ndarray], s: np.ndarray,
                 c_ref: np.ndarray, k_ref: np.ndarray):
        self.s, self._band = s, band
        self._factorise(c_ref, k_ref)

    def _factorise(self, c: np.ndarray, k: np.ndarray) -> None:
        ab = self._band(c, k)
        n, _, M = ab.shape
        pad = np.zeros((BAND, M), dtype=complex)
        self.lu, self.piv = [], []
        for j in range(n):
            lu, piv, info = lapack.zgbtrf(np.vstack([pad, ab[j]]), BAND, BAND)
            if info != 0:
                raise np.linalg.LinAlgError(f'singular beam operator at frequency {j}')
            self.lu.append(lu)
            self.piv.append(piv)
        self.c_ref, self.k_ref = c.copy(), k.copy()
        self._active = np.zeros(0, dtype=int)      # nodes off the reference, in column order
        self._G = np.zeros((n, M, 0), dtype=complex)

    def _solve_ref(self, f: np.ndarray) -> np.ndarray:
        """Z_ref^-1 f for f of shape (n, M) or (n, M, r)."""
        out = np.empty(f.shape, dtype=complex)
        for j in range(len(self.s)):
            b = f[j] if f.ndim == 3 else f[j][:, None]
            x, _ = lapack.zgbtrs(self.lu[j], BAND, BAND, b, self.piv[j])
            out[j] = x if f.ndim == 3 else x[:, 0]
        return out

    def _extend(self, nodes: np.ndarray) -> None:
        """Solve and keep the columns G of nodes new to the active set."""
        n, M, _ = self._G.shape
        E = np.zeros((n, M, nodes.size), dtype=complex)
        E[:, nodes, np.arange(nodes.size)] = 1.0
        self._G = np.concatenate([self._G, self._solve_ref(E)], axis=2)
        self._active = np.concatenate([self._active, nodes])

    def solve(self, f: np.ndarray, c: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Z^-1 f for nodal damping c and stiffness k (differing from the reference)."""
        changed = np.flatnonzero((c != self.c_ref) | (k != self.k_ref))
        new = np.setdiff1d(changed, self._active)
        if self._active.size + new.size > MAX_ACTIVE:
            self._factorise(c, k)
        elif new.size:
            self._extend(new)
        y = self._solve_ref(f)
        nodes, G = self._active, self._G
        if nodes.size == 0:
            return y
        D = (k - self.k_ref)[nodes] + self.s[:, None] * (c - self.c_ref)[nodes]   # (n, P)
        P = nodes.size
        lhs = np.eye(P) + D[:, :, None] * G[:, nodes, :]
        corr = np.linalg.solve(lhs, (D * y[:, nodes])[..., None])[..., 0]
        return y - np.einsum('fmp,fp->fm', G, corr)
