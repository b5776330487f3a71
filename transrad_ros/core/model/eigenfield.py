"""Eigenfield: the steady state of a constant load moving over a homogeneous track (Eq. 34).

w^e(xi) with xi = x - x_load(t) is a sum of two exponentials behind the load and two ahead,
with the wavenumbers of Eq. (88). The amplitudes are those of Appendix B with the sign of
the two behind the load corrected (docs/model.md): as printed, the field jumps
at the load.
"""
from __future__ import annotations

import numpy as np


class Eigenfield:
    """Steady state of a load F0 at velocity v on a beam with scaled rho, c, k (all / EI).

    The field is w(xi) = sum_j a_j exp(-i k_j xi), taken over the roots behind (Im k > 0)
    for xi < 0 and ahead (Im k < 0) for xi >= 0.
    """

    def __init__(self, rho: float, c: float, k: float, F0: float, v: float):
        self.rho, self.c, self.k, self.F0, self.v = rho, c, k, F0, v
        roots = np.roots([1.0, 0.0, -rho * v * v, 1j * c * v, k])     # Eq. (88)
        if np.any(np.abs(roots.imag) < 1e-12 * np.abs(roots).max()):
            raise ValueError('eigenfield undefined: a wavenumber is real (no damping at a '
                             'critical speed)')
        self.behind = roots[roots.imag > 0]
        self.ahead = roots[roots.imag < 0]
        if len(self.behind) != 2 or len(self.ahead) != 2:
            raise ValueError(f'eigenfield roots do not split 2 + 2: {roots}')

        def amp(kj, sign):                                             # Eqs. (84)-(87)
            others = roots[roots != kj]
            return sign * 1j * F0 / np.prod(kj - others)
        self.a_behind = np.array([amp(kj, -1.0) for kj in self.behind])
        self.a_ahead = np.array([amp(kj, +1.0) for kj in self.ahead])

    def __call__(self, xi, deriv: int = 0) -> np.ndarray:
        """d^n w^e / dx^n at xi = x - x_load (real)."""
        xi = np.asarray(xi, dtype=float)
        out = np.zeros(xi.shape)
        behind = xi < 0
        for roots, amps, mask in ((self.behind, self.a_behind, behind),
                                  (self.ahead, self.a_ahead, ~behind)):
            z = xi[mask][..., None]
            out[mask] = np.real(np.sum(amps * (-1j * roots) ** deriv
                                       * np.exp(-1j * roots * z), axis=-1))
        return out

    def velocity(self, xi) -> np.ndarray:
        """dw^e/dt = -v dw^e/dx."""
        return -self.v * self(xi, 1)

    def wavelength(self) -> float:
        """Return the shortest wavelength of the field [m]: 2 pi over its largest Re k."""
        return 2 * np.pi / np.abs(np.concatenate([self.behind, self.ahead]).real).max()

    def peak(self) -> tuple[float, float]:
        """(xi, w) of the largest downward displacement."""
        lam = self.wavelength()
        return _lowest(self, -2 * lam, 2 * lam, lam)

    def laplace_at(self, xi0: float, s: np.ndarray, deriv: int = 0) -> np.ndarray:
        """Laplace transform over local time t' of d^n w^e/dx^n at a fixed point.

        xi0 is the point's position relative to the load at t' = 0; xi(t') = xi0 - v t'.
        While xi > 0 the point is ahead of the load, afterwards behind it.
        """
        s = np.asarray(s, dtype=complex)[..., None]
        t_c = max(xi0, 0.0) / self.v                    # time the load passes the point
        total = np.zeros(s.shape[:-1], dtype=complex)
        for roots, amps, t1, t2 in ((self.ahead, self.a_ahead, 0.0, t_c),
                                    (self.behind, self.a_behind, t_c, np.inf)):
            if t2 <= t1:
                continue
            lam = 1j * roots * self.v - s               # exponent rate in t'
            coef = amps * (-1j * roots) ** deriv * np.exp(-1j * roots * xi0)
            upper = 0.0 if np.isinf(t2) else np.exp(lam * t2)
            total += np.sum(coef * (upper - np.exp(lam * t1)) / lam, axis=-1)
        return total


def _lowest(field, lo: float, hi: float, lam: float) -> tuple[float, float]:
    """(xi, w) of the minimum of field(xi) on [lo, hi]: a scan at lam / 1000, then Brent."""
    from scipy.optimize import minimize_scalar
    xi = np.linspace(lo, hi, int(np.ceil(1000 * (hi - lo) / lam)) + 1)
    i = int(np.argmin(field(xi)))
    res = minimize_scalar(lambda z: float(field(np.array([z]))[0]),
                          bracket=(xi[i - 1], xi[i], xi[i + 1]))
    return float(res.x), float(res.fun)


def c_min(rho: float, k: float) -> float:
    """Minimum phase velocity (4 k / rho^2)^(1/4) of a beam on a Winkler foundation."""
    return (4.0 * k / rho ** 2) ** 0.25


class TrainField:
    """Steady state of a train on a homogeneous track: the axles' eigenfields, summed.

    The track is linear, so axle j, ``offsets[j]`` metres behind the leading axle with
    ``ratios[j]`` times the load of ``eigen``, adds ``ratios[j] * eigen(xi + offsets[j])``;
    xi = x - x_lead is measured from the leading axle. It has the interface of
    :class:`Eigenfield` that the solver and the boundaries use: ``v``, calls, ``velocity``
    and ``laplace_at``.
    """

    def __init__(self, eigen: Eigenfield, offsets: np.ndarray, ratios: np.ndarray):
        self.eigen, self.offsets, self.ratios = eigen, offsets, ratios
        self.v = eigen.v

    def __call__(self, xi, deriv: int = 0) -> np.ndarray:
        """d^n w / dx^n at xi = x - x_lead (real)."""
        xi = np.asarray(xi, dtype=float)
        return sum(r * self.eigen(xi + d, deriv) for d, r in zip(self.offsets, self.ratios))

    def velocity(self, xi) -> np.ndarray:
        """dw/dt = -v dw/dx."""
        return -self.v * self(xi, 1)

    def peak(self) -> tuple[float, float]:
        """(xi, w) of the largest downward displacement, xi from the leading axle."""
        lam = self.eigen.wavelength()
        return _lowest(self, -self.offsets[-1] - 2 * lam, 2 * lam, lam)

    def laplace_at(self, xi0: float, s: np.ndarray, deriv: int = 0) -> np.ndarray:
        """Laplace transform over local time at a point xi0 from the leading axle at t' = 0."""
        return sum(r * self.eigen.laplace_at(xi0 + d, s, deriv)
                   for d, r in zip(self.offsets, self.ratios))


class Approach:
    """A train's field at fixed points x while it approaches them: every axle behind them.

    Every xi = x - x_lead + d of an axle d behind the leading one is then >= 0, where the
    field is the ahead part of Eq. (34) alone, and exp(-i k (x - x_lead + d)) =
    exp(-i k x) exp(i k (x_lead - d)) splits each term into a factor of the point's, taken
    once, and one of the train's position: a call costs two (M, 2) complex products instead
    of the axles' exponentials at every point. It equals ``field`` to round-off.
    """

    def __init__(self, field: TrainField, x: np.ndarray):
        e = field.eigen
        self.first, self.v, self.k = float(np.min(x)), field.v, e.ahead
        self.offsets, self.ratios = field.offsets, field.ratios
        self._w = e.a_ahead * np.exp(-1j * np.multiply.outer(x, e.ahead))     # (M, 2)
        self._slope = self._w * (-1j * e.ahead)

    def __call__(self, x_lead: float) -> tuple[np.ndarray, np.ndarray]:
        """(w, w_dot) at the points with the leading axle at x_lead, at most their first."""
        if x_lead > self.first:
            raise ValueError(f'the leading axle at {x_lead} m has reached the points '
                             f'(the first at {self.first} m)')
        train = self.ratios @ np.exp(1j * np.multiply.outer(x_lead - self.offsets, self.k))
        return (self._w @ train).real, -self.v * (self._slope @ train).real
