"""How the moving point load reaches the nodes: a kernel phi shared out over nearby nodes.

Node i carries the force density (F0/dx) phi((x_load - x_i)/dx). As the load moves at v this
is (F0/dx) phi((t - t_i)/tau) in time, tau = dx/v, with t_i the node's arrival time: every
node gets the impulse F0/v of Eq. (25), spread over the kernel's support. A kernel with
sum_i phi(r - i) = 1 has a spectrum that vanishes at the node-passing frequency v/dx
(Strang-Fix), so the lattice ripple of the impulses does not arise.

- 'hat': linear interpolation between the two nodes around the load;
- 'cubic': Keys' cubic convolution kernel over four nodes (a = -1/2), whose second moment
  vanishes, so that the spreading does not lower the peak settlement to second order.

phi is piecewise polynomial; written as a sum of truncated powers a (r - r_k)_+^p, its
transforms over any t >= 0 are exact (Eq. 25 for the impulse is the limit of a narrow phi).
"""
from __future__ import annotations

from math import factorial

import numpy as np
from numpy.polynomial import Polynomial

SERIES_TERMS = 24           # Taylor terms of the transforms for |s tau| <= 1


class Kernel:
    """A piecewise-polynomial load kernel phi(r), r in cells, with unit integral."""

    def __init__(self, knots, pieces):
        """``pieces[j]``: polynomial coefficients (ascending) of phi on [knots[j], knots[j+1]]."""
        self.knots = np.asarray(knots, dtype=float)
        self.pieces = [Polynomial(p) for p in pieces]
        self.support = float(self.knots[-1])           # phi = 0 for |r| >= support
        # truncated powers: the jump of the polynomial at each knot, about that knot
        self.terms = []                                 # (knot, p, a)
        zero = Polynomial([0.0])
        padded = [zero] + self.pieces + [zero]
        for k, r_k in enumerate(self.knots):
            jump = (padded[k + 1] - padded[k])(Polynomial([r_k, 1.0]))
            self.terms += [(r_k, p, a) for p, a in enumerate(jump.coef) if abs(a) > 1e-14]
        # antiderivatives of r^m phi on each piece, as coefficients (piece, m, power)
        width = max(len(P.coef) for P in self.pieces) + SERIES_TERMS + 1
        self._antiderivative = np.zeros((len(self.pieces), SERIES_TERMS + 1, width))
        for j, P in enumerate(self.pieces):
            for m in range(SERIES_TERMS + 1):
                c = (P * Polynomial([0.0] * m + [1.0])).integ().coef
                self._antiderivative[j, m, :c.size] = c

    def moments(self, r0: float) -> np.ndarray:
        """int_r0^inf r^m phi(r) dr for m = 0..SERIES_TERMS."""
        lo = np.clip(np.maximum(self.knots[:-1], r0), None, self.knots[1:])
        powers = np.arange(self._antiderivative.shape[2])
        ends = np.stack([self.knots[1:], lo])[..., None] ** powers        # (2, piece, power)
        return np.einsum('jmk,jk->m', self._antiderivative, ends[0] - ends[1])

    def transform(self, z: np.ndarray, r0: float) -> np.ndarray:
        """int_r0^inf phi(r) exp(-z r) dr for complex z (..., ); r0 <= -support: the whole.

        A Taylor series for |z| <= 1, where the truncated powers cancel to 1/|z|^4; the exact
        sum of upper incomplete gamma functions elsewhere.
        """
        z = np.asarray(z, dtype=complex)
        out = np.empty_like(z)
        small = np.abs(z) <= 1.0
        M = self.moments(r0)
        zs = z[small]
        out[small] = sum(M[m] * (-zs) ** m / factorial(m) for m in range(SERIES_TERMS + 1))
        zl = z[~small]
        total = np.zeros_like(zl)
        for r_k, p, a in self.terms:
            d = max(r0 - r_k, 0.0)                      # integrate y = r - r_k from d
            tail = sum(factorial(p) / factorial(p - q) * d ** (p - q) / zl ** (q + 1)
                       for q in range(p + 1))
            total += a * np.exp(-zl * (r_k + d)) * tail
        out[~small] = total
        return out


HAT = Kernel([-1.0, 0.0, 1.0], [[1.0, 1.0], [1.0, -1.0]])
CUBIC = Kernel([-2.0, -1.0, 0.0, 1.0, 2.0],                 # Keys (1981), a = -1/2
               [[2.0, 4.0, 2.5, 0.5], [1.0, 0.0, -2.5, -1.5],
                [1.0, 0.0, -2.5, 1.5], [2.0, -4.0, 2.5, -0.5]])
KERNELS = {'hat': HAT, 'cubic': CUBIC}
