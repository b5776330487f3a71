"""The piecewise-linear elasto-plastic foundation law, per node and vectorised (Sect. 3).

Work with the settlement u = -w >= 0 and the reaction R >= 0; the equation's foundation
term is k w - R_h with (k, R_h) the affine coefficients of the node's branch, R = k u + R_h
(Eqs. 22-23). Branches (the paper's missing Fig. 6, reconstructed: docs/model.md):

    A  virgin, elastic            R = k_A u                       u > u_el       -> B
    B  virgin, plastic loading    R = k_A u_el + k_B (u - u_el)   peak (u_dot=0) -> C
    C  unloading/reloading, stiff R = R_m - k_C (u_m - u)         u > u_m -> B; R < R_CD -> D
    D  unloading/reloading, soft  R = k_D (u - u_pl)              R > R_CD -> C; u < u_pl -> S
    S  separation                 R = 0, damping c_S              u > u_pl       -> D

The peak (u_m, R_m) is the largest loading so far, so reloading past it continues on B and
a second cycle or a second passage deforms further. Nodes that never left A never separate.

The per-node rules are compiled (numba): the solvers call them at every crossing.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

A, B, C, D, S = range(5)
NAMES = 'ABCDS'


_F, _I = numba.float64[:], numba.int8[:]
_PATH = numba.types.UniTuple(numba.float64, 3)(*[numba.float64] * 7)


@numba.njit(_PATH, cache=True, nogil=True)
def _path(u_m, R_m, k_A, k_C, k_D, u_el, ratio):  # pragma: no cover (compiled)
    """(R_CD, u_CD, u_pl) of a node's unloading path from its peak (u_m, R_m)."""
    R_CD = min(ratio * k_A * u_el, R_m)
    u_CD = u_m - (R_m - R_CD) / k_C
    u_pl = u_CD - R_CD / k_D if R_m > 0.0 else 0.0
    return R_CD, u_CD, u_pl


@numba.njit(numba.types.UniTuple(numba.float64, 2)(numba.int8, *[numba.float64] * 7),
            cache=True, nogil=True)
def _bounds(b, u_m, R_m, k_A, k_C, k_D, u_el, ratio):  # pragma: no cover (compiled)
    """(lower, upper) settlement whose crossing ends branch b of a node."""
    _, u_CD, u_pl = _path(u_m, R_m, k_A, k_C, k_D, u_el, ratio)
    if b == A:
        return -np.inf, u_el
    if b == C:
        return u_CD, u_m
    if b == D:
        return u_pl, u_CD
    if b == S:
        return -np.inf, u_pl
    return -np.inf, np.inf


@numba.njit(numba.types.UniTuple(numba.float64, 4)(numba.int8, *[numba.float64] * 8),
            cache=True, nogil=True)
def _branch(b, u_m, R_m, k_A, k_B, k_C, k_D, u_el, ratio):  # pragma: no cover (compiled)
    """(k, R_h, lower, upper) of a node on branch b: R = k u + R_h and its bounds."""
    lower, upper = _bounds(b, u_m, R_m, k_A, k_C, k_D, u_el, ratio)
    if b == A:
        return k_A, 0.0, lower, upper
    if b == B:
        return k_B, (k_A - k_B) * u_el, lower, upper
    if b == C:
        return k_C, R_m - k_C * u_m, lower, upper
    if b == D:
        return k_D, -k_D * _path(u_m, R_m, k_A, k_C, k_D, u_el, ratio)[2], lower, upper
    return 0.0, 0.0, lower, upper


@numba.njit(numba.types.UniTuple(_F, 5)(_I, _F, _F, _F, _F, _F, _F, numba.float64, numba.float64),
            cache=True, nogil=True)
def _state(branch, u_m, R_m, k_A, k_B, k_C, k_D, u_el, ratio):  # pragma: no cover (compiled)
    """Per node: u_pl, the branch's bounds (lower, upper) and coefficients (k, R_h)."""
    M = branch.size
    u_pl, lower, upper = np.empty(M), np.empty(M), np.empty(M)
    k, R_h = np.empty(M), np.empty(M)
    for i in range(M):
        u_pl[i] = _path(u_m[i], R_m[i], k_A[i], k_C[i], k_D[i], u_el, ratio)[2]
        k[i], R_h[i], lower[i], upper[i] = _branch(branch[i], u_m[i], R_m[i], k_A[i], k_B[i],
                                                   k_C[i], k_D[i], u_el, ratio)
    return u_pl, lower, upper, k, R_h


@numba.njit(numba.int64(_I, _F, _F, _F, _F, _F, _F, numba.float64, numba.float64, _F, _F, _F,
                        numba.int64[:, :]), cache=True, nogil=True)
def _switch(branch, u_m, R_m, k_A, k_B, k_C, k_D, u_el, ratio, u, u_dot, u_peak,
            changes):  # pragma: no cover (compiled)
    """Move every node to the branch its (u, u_dot) belongs to, in up to 4 passes.

    A pass moves each node across the thresholds of its branch as it stood at the pass's
    start (a node can cross two at once); a peak on B (u_dot < 0) goes to C with the peak
    at max(u_peak, u). Writes (node, from, to) rows to ``changes``, pass by pass and node
    by node within a pass, and returns their number.
    """
    count = 0
    for _ in range(4):
        moved = False
        for i in range(branch.size):
            b = branch[i]
            lower, upper = _bounds(b, u_m[i], R_m[i], k_A[i], k_C[i], k_D[i], u_el, ratio)
            new = b
            if b == B:
                if u_dot[i] < 0.0:
                    new = C
                    um = max(u_peak[i], u[i])
                    R_m[i] = k_A[i] * u_el + k_B[i] * (um - u_el)
                    u_m[i] = um
            elif u[i] > upper:
                new = B if b == A or b == C else (C if b == D else D)
            elif u[i] < lower:
                new = D if b == C else S       # only C and D have a lower bound
            if new != b:
                changes[count, 0], changes[count, 1], changes[count, 2] = i, b, new
                count += 1
                branch[i] = new
                moved = True
        if not moved:
            break
    return count


@dataclass
class Foundation:
    """Foundation state of every node, with its branch stiffnesses (scaled by EI)."""

    k: dict                     # 'A'..'D' -> (M,) stiffness
    c: np.ndarray               # (M,) damping in contact
    c_S: float                  # damping in separation
    u_el: float                 # elastic limit (settlement), one number for the track
    switch_ratio: float = 1.0     # R_CD = switch_ratio k_A u_el

    def __post_init__(self):
        M = self.c.size
        self.branch = np.zeros(M, dtype=np.int8)
        self.u_m = np.zeros(M)
        self.R_m = np.zeros(M)

    # -- derived per-node quantities -----------------------------------------------------
    def _state(self):
        return _state(self.branch, self.u_m, self.R_m, *(self.k[b] for b in 'ABCD'),
                      self.u_el, self.switch_ratio)

    @property
    def u_pl(self) -> np.ndarray:
        """Plastic settlement: where D reaches zero reaction (0 for virgin nodes).

        The unloading path from the peak (u_m, R_m) runs on C down to the reaction
        R_CD = min(switch_ratio k_A u_el, R_m), then on D down to zero at u_pl.
        """
        return self._state()[0]

    @property
    def w_pl(self) -> np.ndarray:
        """Plastic deformation w_pl = -u_pl [m] (<= 0)."""
        return -self.u_pl

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(k, c, R_h) of every node's branch: R = k u + R_h."""
        _, _, _, k, R_h = self._state()
        return k, np.where(self.branch == S, self.c_S, self.c), R_h

    def reaction(self, u: np.ndarray) -> np.ndarray:
        k, _, R_h = self.coefficients()
        return k * u + R_h

    # -- thresholds of the current branches ------------------------------------------------
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) settlement whose crossing ends the node's branch; +-inf if none.

        B ends at a peak of u (u_dot = 0), which is not a threshold of u.
        """
        return self._state()[1:3]

    # -- switching -----------------------------------------------------------------------
    def switch_branches(self, u: np.ndarray, u_dot: np.ndarray,
                        u_peak: np.ndarray | None = None) -> list[tuple[int, int, int]]:
        """Move every node to the branch its state (u, u_dot) belongs to.

        ``u_peak`` gives the located peak of nodes leaving B (else their current u).
        Returns (node, from, to) for each change.
        """
        u = np.ascontiguousarray(u, dtype=float)
        peak = u if u_peak is None else np.ascontiguousarray(u_peak, dtype=float)
        changes = np.empty((4 * u.size, 3), dtype=np.int64)
        count = _switch(self.branch, self.u_m, self.R_m, *(self.k[b] for b in 'ABCD'),
                        self.u_el, self.switch_ratio, u,
                        np.ascontiguousarray(u_dot, dtype=float), peak, changes)
        return [tuple(int(x) for x in row) for row in changes[:count]]
