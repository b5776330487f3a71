"""The piecewise-linear elasto-plastic foundation law, per node and vectorised (Sect. 3).

Work with the settlement u = -w >= 0 and the reaction R >= 0; the equation's foundation
term is k w - R_h with (k, R_h) the affine coefficients of the node's branch, R = k u + R_h
(Eqs. 22-23). Branches (reconstruction of the missing Fig. 6, ../shared/notes/physics.md):

    A  virgin, elastic            R = k_A u                       u > u_el       -> B
    B  virgin, plastic loading    R = k_A u_el + k_B (u - u_el)   peak (u_dot=0) -> C
    C  unloading/reloading, stiff R = R_m - k_C (u_m - u)         u > u_m -> B; R < R_CD -> D
    D  unloading/reloading, soft  R = k_D (u - u_pl)              R > R_CD -> C; u < u_pl -> S
    S  separation                 R = 0, damping c_S              u > u_pl       -> D

The peak (u_m, R_m) is the largest loading so far, so reloading past it continues on B and
a second cycle or a second passage deforms further. Nodes that never left A never separate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

A, B, C, D, S = range(5)
NAMES = 'ABCDS'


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
    @property
    def R_CD(self) -> np.ndarray:
        """Reaction at which unloading switches from C to D (<= R_m, as loading left A there)."""
        return np.minimum(self.switch_ratio * self.k['A'] * self.u_el, self.R_m)

    @property
    def u_CD(self) -> np.ndarray:
        """Settlement of the C/D switch on the current unloading path."""
        return self.u_m - (self.R_m - self.R_CD) / self.k['C']

    @property
    def u_pl(self) -> np.ndarray:
        """Plastic settlement: where D reaches zero reaction (0 for virgin nodes)."""
        yielded = self.R_m > 0
        return np.where(yielded, self.u_CD - self.R_CD / self.k['D'], 0.0)

    @property
    def w_pl(self) -> np.ndarray:
        """Plastic deformation w_pl = -u_pl [m] (<= 0)."""
        return -self.u_pl

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(k, c, R_h) of every node's branch: R = k u + R_h."""
        b = self.branch
        kA, kB, kC, kD = (self.k[h] for h in 'ABCD')
        k = np.choose(b, [kA, kB, kC, kD, np.zeros_like(kA)])
        R_h = np.choose(b, [np.zeros_like(kA), (kA - kB) * self.u_el,
                            self.R_m - kC * self.u_m, -kD * self.u_pl, np.zeros_like(kA)])
        c = np.where(b == S, self.c_S, self.c)
        return k, c, R_h

    def reaction(self, u: np.ndarray) -> np.ndarray:
        k, _, R_h = self.coefficients()
        return k * u + R_h

    # -- thresholds of the current branches ------------------------------------------------
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) settlement whose crossing ends the node's branch; +-inf if none.

        B ends at a peak of u (u_dot = 0), which is not a threshold of u.
        """
        b = self.branch
        inf = np.full(b.size, np.inf)
        lower = np.choose(b, [-inf, -inf, self.u_CD, self.u_pl, -inf])
        upper = np.choose(b, [np.full(b.size, self.u_el), inf, self.u_m, self.u_CD,
                              self.u_pl])
        return lower, upper

    # -- switching -----------------------------------------------------------------------
    def switch_branches(self, u: np.ndarray, u_dot: np.ndarray,
                        u_peak: np.ndarray | None = None) -> list[tuple[int, int, int]]:
        """Move every node to the branch its state (u, u_dot) belongs to.

        ``u_peak`` gives the located peak of nodes leaving B (else their current u).
        Returns (node, from, to) for each change.
        """
        changes = []
        for _ in range(4):                   # a node can cross two thresholds at once
            lower, upper = self.bounds()
            b = self.branch
            up = u > upper
            down = u < lower
            peak = (b == B) & (u_dot < 0)
            new = b.copy()
            new[(b == A) & up] = B
            new[(b == C) & up] = B
            new[(b == C) & down] = D
            new[(b == D) & up] = C
            new[(b == D) & down] = S
            new[(b == S) & up] = D
            new[peak] = C
            moved = np.flatnonzero(new != b)
            if moved.size == 0:
                break
            if np.any(peak):
                i = np.flatnonzero(peak)
                um = u[i] if u_peak is None else np.maximum(u_peak[i], u[i])
                self.R_m[i] = self.k['A'][i] * self.u_el + self.k['B'][i] * (um - self.u_el)
                self.u_m[i] = um
            changes += [(int(i), int(b[i]), int(new[i])) for i in moved]
            self.branch = new
        return changes
