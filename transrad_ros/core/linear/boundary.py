"""Non-reflective boundaries: the two linear, homogeneous semi-infinite domains (Sect. 2.3.2).

Each domain is written in its own outward coordinate y >= 0 (y = -x on the left,
y = x - L on the right). Its displacement is a reference eigenfield (exact, with the moving
load wherever it is) plus a free field that satisfies the homogeneous equation. At a
restart at global time T the interface forces of interval n are

    [w'''; w''] = K(s) [w; w'] + r(s),
    r = (E - K w^e_b)(s) + (W_p - K w_p)(s),

where E and w^e_b are the reference eigenfield's [w'''; w''] and [w; w'] at the end,
transformed over local time (the eigenfield carries the moving load into the right domain,
which replaces Eqs. 50-51 and Appendix C), and w_p is the particular solution of the
free-field state at T (Eqs. 48, 52-55, corrected Green's function), built from projections
of that state onto the outgoing waves. The free-field state follows from the boundary
history through its Laplace transform over global time (Eqs. 56-67, corrected C, D).
"""
from __future__ import annotations

import numpy as np

from ..model.eigenfield import Eigenfield
from .laplace import FrequencyGrid
from .operator import dynamic_stiffness


def wavenumber(s: np.ndarray, rho: float, c: float, k: float) -> np.ndarray:
    """Return k = (-rho s^2 - c s - k)^(1/4) on the branch Re k > 0, Im k < 0 (Eq. 40)."""
    z = -rho * s ** 2 - c * s - k
    theta = np.angle(z)
    return np.abs(z) ** 0.25 * np.exp(1j * (theta / 4 - 0.5 * np.pi * (theta >= 0)))


class SemiInfinite:
    """One semi-infinite domain: dynamic stiffness and the restart forcing r(s)."""

    def __init__(self, side: str, x_end: float, rho: float, c: float, k: float,
                 grid: FrequencyGrid, reference: Eigenfield, continuation_rate: float):
        self.side, self.x_end, self.rho, self.c, self.k_d = side, x_end, rho, c, k
        self.grid = grid
        self.reference = reference
        self.sgn = -1.0 if side == 'left' else 1.0      # dx = sgn dy
        self.k = wavenumber(grid.s, rho, c, k)
        self.K = dynamic_stiffness(self.k, side)
        # full frequency line for the history integrals (Omega from -max to max)
        n = grid.n
        omega = grid.domega * np.arange(-(n - 1), n)
        self.S = grid.sigma + 1j * omega
        self.kS = wavenumber(self.S, rho, c, k)
        w = np.ones(2 * n - 1)
        w[[0, -1]] = 0.5
        self.wS = w * grid.domega / (2 * np.pi)
        self.lam = continuation_rate
        # 1/(j - i) for |j - i| < 2n - 1, zero on the diagonal, transformed for convolutions
        N = 2 * n - 1
        d = np.arange(-(N - 1), N, dtype=float)
        hilbert = np.divide(1.0, d, out=np.zeros_like(d), where=d != 0)
        self._fft_size = 1 << int(np.ceil(np.log2(3 * N)))
        self._hilbert = np.fft.fft(hilbert, self._fft_size)

    # -- forcing from the reference eigenfield ---------------------------------------------
    def eigen_forcing(self, x_load: float, reference: Eigenfield) -> np.ndarray:
        """E - K w^e_b over local time, the reference's load at x_load at t' = 0 (n, 2)."""
        xi0 = self.x_end - x_load
        s = self.grid.s
        L = [reference.laplace_at(xi0, s, m) for m in range(4)]
        E = np.stack([L[3], L[2]], axis=-1)
        wb = np.stack([L[0], L[1]], axis=-1)
        return E - (self.K @ wb[..., None])[..., 0]

    # -- forcing from the free-field state at the restart -----------------------------------
    def history_forcing(self, T: float, history: 'TraceTransform', f_T: float, fx_T: float,
                        df_T: float, dfx_T: float) -> np.ndarray:
        """W_p - K w_p from the free-field boundary history f(t), f'(t) since the run's start.

        (f_T, fx_T) are the values at T and (df_T, dfx_T) their rates, used for the smooth
        continuation past T that keeps the transform free of the truncation's high
        frequencies.
        """
        s_pos = self.grid.s
        F, Fx = history.upto(T, np.array([f_T, fx_T]))
        lam = self.lam
        tail = np.exp(-s_pos * T)
        F = F + tail * (f_T / (s_pos + lam) + (df_T + lam * f_T) / (s_pos + lam) ** 2)
        Fy = self.sgn * (Fx + tail * (fx_T / (s_pos + lam)
                                      + (dfx_T + lam * fx_T) / (s_pos + lam) ** 2))
        # the free field's transform on the full line: real history -> conjugate symmetry
        F = np.concatenate([np.conj(F[:0:-1]), F])
        Fy = np.concatenate([np.conj(Fy[:0:-1]), Fy])
        kS = self.kS
        C = (1 + 1j) * (kS * F + Fy) / (2 * kS)
        D = F - C
        eST = np.exp(self.S * T) * self.wS
        P1, P2 = self._projections(eST * C, eST * D)
        kn = self.k
        sg = 1.0 if self.side == 'left' else -1.0
        wp = [-(sg ** m) / (4 * kn ** 3) * (1j * (-1j * kn) ** m * P1 + (-kn) ** m * P2)
              for m in range(4)]
        Wp = np.stack([wp[3], wp[2]], axis=-1)
        wpb = np.stack([wp[0], wp[1]], axis=-1)
        return Wp - (self.K @ wpb[..., None])[..., 0]

    def _projections(self, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """P1, P2: the free field at T projected onto the outgoing waves at each s_m.

        With the full-line weights X_j = w_j e^(S_j T) C_j and Y_j likewise for D_j,

            P(m) = sum_j (rho (s_m + S_j) + c) (X_j / (a_m + i kS_j) + Y_j / (a_m + kS_j))

        with a_m = i k_m (P1) or k_m (P2). Every a and b here has the fourth power
        -rho s^2 - c s - k of its own frequency (Eq. 40), so a^4 - b^4 = -(s_m - S_j)
        (rho (s_m + S_j) + c) and each term is -(a - b)(a^2 + b^2) / (s_m - S_j): a Cauchy
        matrix becomes a polynomial in a times a Hilbert kernel 1/(i domega (j_m - j)),
        Toeplitz on the uniform line, which one FFT convolution applies (the term j = j_m,
        where s_m = S_j, is added directly). Measured against the dense sums: 1.5e-12
        relative, 1.9 ms against 17 ms, and no (2n - 1) x n matrices (190 MB an end).
        """
        n, N = len(self.k), len(self.kS)
        kS, k = self.kS, self.k
        sources = np.stack([(1j * kS) ** q * X + kS ** q * Y for q in range(4)])
        conv = np.fft.ifft(np.fft.fft(sources, self._fft_size, axis=1) * self._hilbert, axis=1)
        on = np.arange(n) + n - 1                    # j_m: the full-line index of s_m
        H = conv[:, on + N - 1] / (1j * self.grid.domega)
        diagonal = 2 * self.rho * self.grid.s + self.c
        P = []
        for a, bC, bD in ((1j * k, 2j * k, (1 + 1j) * k), (k, (1 + 1j) * k, 2 * k)):
            P.append(-(a ** 3 * H[0] - a ** 2 * H[1] + a * H[2] - H[3])
                     + diagonal * (X[on] / bC + Y[on] / bD))
        return P[0], P[1]


class TraceTransform:
    """Laplace transform over global time of a boundary trace, accumulated as it is sampled.

    The samples lie on the uniform output grid; they are transformed when first needed (a
    restart: :meth:`upto`, :meth:`shift`), so a run without restarts never pays for it, and
    :meth:`upto` closes the trapezoidal rule at any restart time T.
    """

    def __init__(self, s: np.ndarray, dt: float, width: int):
        self.s, self.dt = s, dt
        self.sum = np.zeros((width, len(s)), dtype=complex)
        self.first = self.last = None
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []

    def add(self, t: np.ndarray, values: np.ndarray) -> None:
        """Add samples (K, width) at grid times t (K,) that follow those already added."""
        if t.size == 0:
            return
        self._pending.append((t, values))
        if self.first is None:
            self.first = (t[0], values[0])
        self.last = (t[-1], values[-1])

    def _transform(self) -> None:
        if self._pending:
            t = np.concatenate([p[0] for p in self._pending])
            values = np.concatenate([p[1] for p in self._pending])
            self._pending = []
            self.sum += (np.exp(-np.outer(self.s, t)) @ values).T

    def shift(self, t: np.ndarray, delta: np.ndarray) -> None:
        """Add delta (K, width) to the samples already added at the grid times t (K,)."""
        self._transform()
        self.sum += (np.exp(-np.outer(self.s, t)) @ delta).T
        self.first = (self.first[0], self.first[1] + delta[0])
        self.last = (self.last[0], self.last[1] + delta[-1])

    def upto(self, T: float, value_T: np.ndarray) -> np.ndarray:
        """Integrate trace(t) exp(-s t) from the first sample to T (width, n), to value_T at T.

        The first sample may precede t = 0 (the lead-in, Track.t_start).
        """
        s = self.s
        eT = np.exp(-s * T)
        if self.first is None:
            return np.zeros_like(self.sum)
        self._transform()
        (t0, v0), (tK, vK) = self.first, self.last
        e0, eK = np.exp(-s * t0), np.exp(-s * tK)
        grid = self.dt * (self.sum - 0.5 * np.outer(v0, e0) - 0.5 * np.outer(vK, eK))
        return grid + 0.5 * (T - tK) * (np.outer(vK, eK) + np.outer(value_T, eT))
