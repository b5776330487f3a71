"""Finite-difference stencils of Appendix A.

Interior: the 9-point central fourth derivative (Eq. 79). Nodes 1, 2, M-1, M: the hybrid
central/one-sided 9-point stencils (Eqs. 80-83) that reach two ghost nodes beyond each end.
The boundary conditions need w', w'' and w''' at the end nodes on the same 9 points; those
weights are not printed in the paper and come from :func:`fornberg`.
"""
from __future__ import annotations

from fractions import Fraction as F

import numpy as np

# Eq. (79): offsets -4..4
CENTRAL_D4 = np.array([F(7, 240), F(-2, 5), F(169, 60), F(-122, 15), F(91, 8),
                       F(-122, 15), F(169, 60), F(-2, 5), F(7, 240)], dtype=float)
# Eq. (80): node 1, points -1..7, i.e. offsets -2..6
HYBRID_D4_NODE1 = np.array([F(127, 240), F(-11, 15), F(-77, 20), F(193, 15), F(-407, 24),
                            F(61, 5), F(-311, 60), F(19, 15), F(-11, 80)], dtype=float)
# Eq. (81): node 2, points -1..7, i.e. offsets -3..5
HYBRID_D4_NODE2 = np.array([F(-11, 80), F(53, 30), F(-341, 60), F(77, 10), F(-107, 24),
                            F(11, 30), F(13, 20), F(-7, 30), F(7, 240)], dtype=float)


def fornberg(offsets, order: int) -> np.ndarray:
    """Weights of the derivative of the given order on points at ``offsets`` (unit spacing).

    Fornberg's recursion (Math. Comp. 51, 1988), exact in rational arithmetic.
    """
    z = [F(o) for o in offsets]
    n = len(z)
    c = [[F(0)] * (order + 1) for _ in range(n)]
    c[0][0] = F(1)
    c1 = F(1)
    for i in range(1, n):
        c2 = F(1)
        for j in range(i):
            c3 = z[i] - z[j]
            c2 *= c3
            for k in range(min(i, order), -1, -1):
                if j == i - 1:
                    c[i][k] = (c1 * ((k * c[i - 1][k - 1] if k else 0) - z[i - 1] * c[i - 1][k])
                               / c2)
            for k in range(min(i, order), -1, -1):
                c[j][k] = (z[i] * c[j][k] - (k * c[j][k - 1] if k else 0)) / c3
        c1 = c2
    return np.array([float(c[i][order]) for i in range(n)])


# w', w'', w''' at node 1 on the points -1..7 (offsets -2..6), for the boundary conditions
END_OFFSETS = np.arange(-2, 7)
END_DERIVS = {m: fornberg(END_OFFSETS, m) for m in (1, 2, 3)}
