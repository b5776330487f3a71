"""One average-acceleration Newmark step of the correction field w_c, compiled.

The stepping solver's inner loop (stepping.py): w_A at the step's end by cubic Hermite
interpolation of two elastic samples, the forcing of w_c's equation at the nodes of [0, L],
the step's right-hand side, its banded solve (linear/banded.py) and the update of
(w_c, w_c_t, w_c_tt), compiled together. BETA = 1/4, GAMMA = 1/2.
"""
from __future__ import annotations

import numba
import numpy as np

from ..linear.banded import solve


@numba.njit(cache=True, nogil=True)
def hermite(w0, v0, w1, v1, dt, th, w_A, v_A):  # pragma: no cover (compiled)
    """Write (w_A, w_A_t) at the fraction th of a sample step dt into ``w_A``, ``v_A``.

    The cubic Hermite interpolant of (w, w_t) at the step's two ends, and its derivative.
    """
    h00, h10 = 2 * th ** 3 - 3 * th ** 2 + 1, th ** 3 - 2 * th ** 2 + th
    h01, h11 = -2 * th ** 3 + 3 * th ** 2, th ** 3 - th ** 2
    d00, d10 = 6 * th ** 2 - 6 * th, 3 * th ** 2 - 4 * th + 1
    d11 = 3 * th ** 2 - 2 * th
    for j in range(w0.size):
        w_A[j] = h00 * w0[j] + h10 * dt * v0[j] + h01 * w1[j] + h11 * dt * v1[j]
        v_A[j] = d00 * (w0[j] - w1[j]) / dt + d10 * v0[j] + d11 * v1[j]


@numba.njit(cache=True, nogil=True)
def step(w, v, a, L, k, c, k_A, c_A, R_h, w_A, v_A, start, rho, h):  # pragma: no cover
    """Advance (w, v, a) of w_c by one step h in place; factor ``L`` is for this h.

    k, c (N,) are the branches' stiffness and damping on the extended grid, k_A, c_A
    branch A's; R_h, w_A, v_A (M,) are given on the track's nodes, which start at
    ``start`` of the extended grid. The forcing there is
    -(k - k_A) w_A + R_h - (c - c_A) v_A (the module doc of stepping.py).
    """
    n = w.size
    x = np.empty(n)
    b1, b2 = 4.0 / h ** 2, 4.0 / h          # 1 / (BETA h^2), 1 / (BETA h)
    g1 = 2.0 / h                            # GAMMA / (BETA h); GAMMA / BETA - 1 = 1
    for i in range(n):
        x[i] = rho * (b1 * w[i] + b2 * v[i] + a[i]) + c[i] * (g1 * w[i] + v[i])
    for j in range(R_h.size):
        i = start + j
        x[i] += -(k[i] - k_A[i]) * w_A[j] + R_h[j] - (c[i] - c_A[i]) * v_A[j]
    x = solve(L, x)                         # L L^T x = rhs
    for i in range(n):
        a_new = b1 * (x[i] - w[i]) - b2 * v[i] - a[i]
        v[i] += 0.5 * h * (a[i] + a_new)
        a[i] = a_new
        w[i] = x[i]
