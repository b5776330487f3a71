"""Frequency grid, numerical inverse Laplace transform and high-frequency correction.

The inverse transform (Sect. 2.2) is the trapezoidal rule along s = sigma + i omega,
omega in [0, omega_max]:  w(t) = exp(sigma t)/pi * int Re(w_hat exp(i omega t)) d omega.
On a uniform time grid it is an FFT. The rule sees the time signal periodised with period
P = 2 pi / d omega; sigma damps the wrap-around by exp(-sigma P).

Spectra dominated by initial conditions decay as 1/omega (Eqs. 28, 29), so the part of
the asymptotic terms w0/s + w0_dot/s^2 beyond the last frequency is added analytically
(Eqs. 30-33): I_a(t) = Im E1(-s_A t)/pi and I_b(t) = Im(exp(s_A t)/s_A + t E1(-s_A t))/pi
with the lower limit s_A = sigma + i omega_max. The displacement's third term w0_ddot/s^3
is added the same way (I_c): without it every restart of the sequential method hands the
next interval a displacement short by the acceleration's part beyond omega_max, an error
that accumulates with the number of restarts (docs/convergence.md).

The paper starts the analytic part at an omega_A below omega_max and inverts the rest of
the spectrum numerically; integrating the asymptotic terms on [omega_A, omega_max] exactly
while the spectrum there is integrated by the trapezoidal rule leaves an end error of order
d omega^2 t exp(sigma t) at omega_A (1.2e-4 m late in a homogeneous-track run, 6 % of the
peak). Using the same rule for both on [omega_A, omega_max] cancels the subtraction there,
which is what this module does.
"""
from __future__ import annotations

import numpy as np
from scipy.special import exp1


class FrequencyGrid:
    """omega_j = j d omega, j = 0..N, with trapezoidal weights and the correction mask."""

    def __init__(self, f_max: float, df: float, sigma: float):
        self.domega = 2 * np.pi * df
        self.n = int(np.ceil(f_max / df)) + 1
        self.omega = self.domega * np.arange(self.n)
        self.sigma = sigma
        self.s = sigma + 1j * self.omega
        self.weights = np.ones(self.n)
        self.weights[[0, -1]] = 0.5
        self.s_A = self.s[-1]
        self.n_fft = 1 << int(np.ceil(np.log2(4 * self.n)))
        self.dt = 2 * np.pi / (self.n_fft * self.domega)
        self.period = 2 * np.pi / self.domega

    # -- inversion -----------------------------------------------------------------------
    def inverse_uniform(self, F: np.ndarray, delta: float, count: int) -> np.ndarray:
        """Time samples at t = delta + k dt, k < count, of spectra F (n, ...) -> (count, ...)."""
        if count <= 0:
            return np.zeros((0,) + F.shape[1:])
        if count * self.n < self.n_fft * np.log2(self.n_fft):
            return self.inverse_at(F, delta + self.dt * np.arange(count))   # cheaper direct
        shape = (self.n,) + (1,) * (F.ndim - 1)
        # C order whatever F's layout, so that the samples come out time-major and contiguous
        G = np.multiply(F, (self.weights * np.exp(1j * self.omega * delta)).reshape(shape),
                        order='C')
        # Re sum_j G_j exp(2 pi i j k / N) by a real inverse FFT: doubling the mean term
        # makes it the Hermitian extension's (the Nyquist bin is zero-padding, n < N / 2)
        G[0] *= 2.0
        # along the contiguous axis: twice as fast as along axis 0 for (n, M) spectra
        G = np.moveaxis(G, 0, -1).copy()
        out = np.fft.irfft(G, n=self.n_fft)[..., :count]
        t = delta + self.dt * np.arange(count)
        out *= 0.5 * self.n_fft * self.domega / np.pi * np.exp(self.sigma * t)
        # time-major and contiguous: strided samples made every later use 5-10 times slower
        return np.ascontiguousarray(np.moveaxis(out, -1, 0))

    def inverse_at(self, F: np.ndarray, t: np.ndarray, rate=False):
        """Invert spectra F (n, ...) at arbitrary times t -> (len(t), ...).

        F is complex, or its real and imaginary parts stacked along the first axis ((2n,
        ...) real, as :meth:`~.green.Exterior.field` makes them: no copy), whose precision
        the product keeps (single for the exterior field). With ``rate`` also s F, the time
        derivative, from the same spectra: returns the pair; ``rate`` an index of F's last
        axis gives the derivative there only, (len(t), len(rate)).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        kern = np.exp(np.outer(t, self.s)) * self.weights * (self.domega / np.pi)
        F = np.asarray(F)
        shape = (t.size,) + F.shape[1:]
        stacked = (F if np.isrealobj(F) else np.concatenate([F.real, F.imag])).reshape(
            2 * self.n, -1)

        def product(K, columns=slice(None)):    # Re(K F) as one real product
            K = np.hstack([K.real, -K.imag]).astype(stacked.dtype, copy=False)
            return K @ stacked[:, columns]
        w = product(kern).reshape(shape)
        if rate is False:
            return w
        kern = kern * self.s
        if rate is True:
            return w, product(kern).reshape(shape)
        return w, product(kern, rate)

    def correction(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(I_a, I_b, I_c)(t): exact inverses of 1/s, 1/s^2 and 1/s^3 beyond omega_max.

        I_a and I_b are Eqs. (32, 33). I_c carries the third asymptotic term, w0_ddot/s^3 of
        the displacement (Eq. 29 differentiated once more); generally the part of 1/s^n
        beyond omega_max is Im(s_A^(1-n) E_n(-s_A t))/pi, with E_2(z) = exp(-z) - z E_1(z)
        and E_3(z) = (exp(-z) - z E_2(z))/2. At t = 0, E_n(0) = 1/(n - 1).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        sA = self.s_A
        Ia, Ib, Ic = np.empty((3,) + t.shape)
        zero = t <= 0
        z = -sA * t[~zero]
        e1 = exp1(z)
        ez = np.exp(-z)
        e2 = ez - z * e1
        Ia[~zero] = np.imag(e1) / np.pi
        Ib[~zero] = np.imag(e2 / sA) / np.pi
        Ic[~zero] = np.imag(0.5 * (ez - z * e2) / sA ** 2) / np.pi
        Ia[zero] = (0.5 * np.pi - np.arctan(self.omega[-1] / self.sigma)) / np.pi
        Ib[zero] = np.imag(1.0 / sA) / np.pi
        Ic[zero] = np.imag(0.5 / sA ** 2) / np.pi
        return Ia, Ib, Ic
