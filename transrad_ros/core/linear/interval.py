"""One linear interval of the sequential Laplace method (Eqs. 17-27).

From the state (w, w_dot) at its start T, the load position there and the foundation
coefficients of the interval, the Laplace-domain displacement of every node is solved at
every frequency (Eq. 24); the interval then evaluates its own time-domain solution anywhere
in local time t' = t - T through the inverse transform with the high-frequency correction
(Eqs. 30-33).

The w0_ddot of Eq. (29) is the previous interval's band-limited acceleration. Taken from
the equation of motion with the stencil instead, it carries grid-scale modes (stiffness-
dominated far above omega_max, where the 1/s^2 asymptote is wrong) and amplified them at
every restart until 100 events at 500 Hz diverged.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.load import KERNELS
from .track import Track


@dataclass
class Coefficients:
    """Affine foundation law of an interval per node: force k w - R_h, damping c (scaled)."""

    k: np.ndarray
    c: np.ndarray
    R_h: np.ndarray


@dataclass
class Interval:
    T: float
    x_load: float
    w0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    W: np.ndarray           # displacement spectrum (n, M), a view of node-major data
    V: np.ndarray           # velocity spectrum (n, M), likewise
    _fft: tuple | None = field(default=None, repr=False)    # (k0, w, w_dot) band, one FFT

    def state_at(self, track: Track, t: np.ndarray,
                 nodes=slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(w, w_dot) at global times t (K,) -> two (K, M) arrays, or (K, m) at m ``nodes``."""
        tl = np.atleast_1d(np.asarray(t, dtype=float)) - self.T
        g = track.grid
        return self._complete(track, tl, g.inverse_at(self.W[:, nodes], tl),
                              g.inverse_at(self.V[:, nodes], tl), nodes)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """Return the arrays the interval holds: spectra, initial state, cached samples."""
        return (self.W, self.V, self.w0, self.v0, self.a0, *(self._fft or ())[1:])

    def drop_samples(self) -> None:
        """Free the cached FFT samples (n_fft/2 x M x 2, 0.5 GB at dx 0.025 m, 8000 Hz)."""
        self._fft = None

    def _initial(self, tl, w, v, nodes=slice(None)):
        """At t' = 0 the inverse transform gives the mean of the jump; the state is known."""
        at0 = np.abs(tl) < 1e-12
        w[at0], v[at0] = self.w0[nodes], self.v0[nodes]
        return w, v

    def sample(self, track: Track, k0: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        """(w, w_dot) on the global grid t = (k0 + k) dt, k < count.

        Few samples are summed directly; more come from one FFT per interval, whose band
        part (every grid time up to the period's half) is kept for the following calls:
        each call completes only its own samples (the high-frequency correction and the
        known state at t' = 0), so an interval cut short by a restart costs one FFT.
        """
        g = track.grid
        if count * g.n >= g.n_fft * np.log2(g.n_fft):
            cached = self._fft
            if cached is None or not cached[0] <= k0 <= k0 + count <= cached[0] + len(cached[1]):
                length = max(count, g.n_fft // 2)
                delta = k0 * g.dt - self.T
                cached = (k0, g.inverse_uniform(self.W, delta, length),
                          g.inverse_uniform(self.V, delta, length))
                self._fft = cached
            i = k0 - cached[0]
            w_band, v_band = cached[1][i:i + count], cached[2][i:i + count]
        else:
            delta = k0 * g.dt - self.T
            w_band = g.inverse_uniform(self.W, delta, count)
            v_band = g.inverse_uniform(self.V, delta, count)
        tl = k0 * g.dt - self.T + g.dt * np.arange(count)
        return self._complete(track, tl, w_band, v_band)

    def _complete(self, track: Track, tl: np.ndarray, w_band: np.ndarray, v_band: np.ndarray,
                  nodes=slice(None)):
        """Add the correction beyond omega_max and the initial state to band samples at tl."""
        Ia, Ib, Ic = track.grid.correction(tl)
        w0, v0, a0 = self.w0[nodes], self.v0[nodes], self.a0[nodes]
        w = w_band + np.outer(Ia, w0) + np.outer(Ib, v0) + np.outer(Ic, a0)
        v = v_band + np.outer(Ia, v0) + np.outer(Ib, a0)
        return self._initial(tl, w, v, nodes)


def add_moving_load(F: np.ndarray, track: Track, x_load: float, v: float) -> None:
    """Add the Laplace-domain moving loads of the train's axles to F (M, n).

    ``x_load`` is the leading axle's position at the interval's start; every axle is a load
    term of its own (the load enters the right-hand side linearly), an axle still behind
    x = 0 reaching the nodes later (its part in the left domain is the boundary's).
    """
    for offset, load in zip(track.offsets, track.loads):
        _add_axle(F, track, x_load - offset, v, load)


def _add_axle(F: np.ndarray, track: Track, x_load: float, v: float, F0: float) -> None:
    """Add one axle's load F0 (scaled) at the nodes ahead of x_load to F (M, n).

    'impulse' (Eq. 25): node i receives -(F0/v) exp(-s t_i) at its arrival time t_i.
    'hat', 'cubic': the same impulse spread by a kernel (core/load.py), Eq. (25) times the
    kernel's transform at s dx/v, zero at the node-passing frequency v/dx; a restart then no
    longer cuts through a band-limited impulse (w_dot jumps 0.26 % at events with the hat
    instead of 1.3 %, dx 0.1 m, 2000 Hz; README). A node the kernel covers at the interval's
    start takes the exact transform of the part still to come. Nodes fully ahead, t_i =
    t_first + m dx/v, scale the track's table of exp(-s m dx/v). An axle still left of x = 0
    reaches every node later, node 0 included, as the leading one does from its lead-in
    (Track.lead): its part in the left domain is the boundary's reference field.
    """
    s = track.grid.s
    u = (track.x - x_load) / v                   # arrival at each node, local time
    kernel = KERNELS.get(track.params.load_model())
    if kernel is not None:
        tau = track.dx / v
        reach = kernel.support * tau
        for i in np.flatnonzero(np.abs(u) < reach):
            F[i] -= (F0 / v) * np.exp(-s * u[i]) * kernel.transform(s * tau, -u[i] / tau)
        spread = kernel.transform(s * tau, -kernel.support)
        ahead = np.flatnonzero(u >= reach)
    else:
        # a node under the load (to round-off) takes half its impulse: the other half is in
        # the band-limited state the interval starts from. Deciding this by the sign of a
        # round-off residue quadrupled the error of a restart (1.9e-5 against 4.5e-6 m).
        at = np.abs(u) < 1e-9 * track.dx / v
        F[at] -= 0.5 * F0 / v
        spread = 1.0
        ahead = np.flatnonzero((u > 0) & ~at)
    if ahead.size:
        i1 = ahead[0]
        scale = -(F0 / v) * spread * np.exp(-s * u[i1])
        F[i1:] += track.node_delays(v)[:track.M - i1] * scale


def solve_interval(track: Track, T: float, w0: np.ndarray, v0: np.ndarray, a0: np.ndarray,
                   x_load: float, v: float, coef: Coefficients, r_left: np.ndarray,
                   r_right: np.ndarray) -> Interval:
    """Solve Eq. (24) at every frequency and keep the spectra."""
    s = track.grid.s
    rho = track.rho
    F = np.multiply.outer(rho * w0, s)                       # node-major (M, n)
    F += (rho * v0 + coef.c * w0)[:, None]
    plastic = np.flatnonzero(coef.R_h)
    F[plastic] += np.multiply.outer(coef.R_h[plastic], 1.0 / s)
    add_moving_load(F, track, x_load, v)
    track.op.add_boundary_rhs(F, r_left, r_right)
    X = track.factors.solve(F, coef.c, coef.k)
    V = X * s
    V -= w0[:, None]
    return Interval(T=T, x_load=x_load, w0=w0, v0=v0, a0=a0, W=X.T, V=V.T)
