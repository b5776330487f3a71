"""The nonlinear zone: the candidate nodes' reaction corrections, stepped in time.

Every node's foundation force is its branch-A force plus a correction

    g_j = (k_A,j - k_j) w_j + (c_A,j - c_j) w_dot_j + R_h,j        (branch coefficients, law.py)

which is zero while node j is on branch A with no plastic deformation. The displacement is
then w = w_A + sum_j G_j * g_j exactly (w_A: the all-elastic track under the load; G_j: the
elastic Green's functions, green.py). On the candidate nodes Y this is a Volterra system in
g, stepped on the grid t_n = n h with g piecewise linear between steps:

    w_Y(t_n) = w_A,Y(t_n) + sum_{m <= n} K_{n-m} g_m,

implicit in g_n through the lag-0 weight: on fixed branches g is affine in (w, w_dot), so a
step is one small linear solve, repeated while the branches it leads to change. Switches
happen inside the step as the law defines them (law.Foundation.switch_branches on the
state at t_n); the reaction is continuous in u at
every threshold, so a switch needs no location in time, except for a peak on B, whose
settlement u_m is located on the cubic Hermite interpolant of (u, u_dot) over the step.

The history splits at a block boundary: hats older than one block of B steps enter through
their Laplace transforms (the far part, one spectral sum per block), the newer ones through
the weights (the near part, at most 2 B lags).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from . import law
from .green import Green, hat_transforms
from .solver import EDGE_NODES, Event, PlasticAtBoundary
from .track import Track

BLOCK = 128                 # steps per block of the far history (32: 1.4x the run time)
ITERATIONS = 8              # solves of a step while its branches settle, at most
TOLERANCE = 1e-12           # on a settled peak's R_h, relative to k_A u_el


def hermite_peak(u0, u1, ud0, ud1, h):
    """Largest value of the cubic Hermite interpolant of (u, u_dot) on a step of length h."""
    a = 6 * u0 + 3 * h * ud0 - 6 * u1 + 3 * h * ud1
    b = -6 * u0 - 4 * h * ud0 + 6 * u1 - 2 * h * ud1
    c = h * ud0
    disc = np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))
    with np.errstate(divide='ignore', invalid='ignore'):
        roots = np.stack([(-b - disc) / (2 * a), (-b + disc) / (2 * a),
                          np.where(b != 0, -c / b, 0.0)])
    th = np.where(np.isfinite(roots), np.clip(roots, 0.0, 1.0), 0.0)
    h00, h10 = 2 * th ** 3 - 3 * th ** 2 + 1, th ** 3 - 2 * th ** 2 + th
    h01, h11 = -2 * th ** 3 + 3 * th ** 2, th ** 3 - th ** 2
    values = h00 * u0 + h10 * h * ud0 + h01 * u1 + h11 * h * ud1
    return np.maximum(values.max(axis=0), np.maximum(u0, u1))


@dataclass
class ElasticPart:
    """An elastic interval (interval.Interval) at the zone's nodes: spectra (n, Y), state."""

    T: float
    W: np.ndarray
    V: np.ndarray
    w0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray


class Zone:
    """The candidate nodes Y, their foundation state and the history of their corrections.

    ``elastic()`` returns the elastic interval that holds w_A now, restricted to Y
    (:class:`ElasticPart`).
    """

    def __init__(self, track: Track, green: Green, nodes: np.ndarray,
                 foundation: law.Foundation, h: float, steps: int, elastic):
        self.track, self.h, self.elastic = track, h, elastic
        self.nodes = np.asarray(nodes)
        Y = self.nodes.size
        self.columns = green.columns(self.nodes)                 # Y x (M, n)
        self.GY = np.ascontiguousarray(green.among(self.nodes))  # (n, Y, Y)
        self.lags = 2 * BLOCK - 1
        kern = green.kernels(self.nodes, self.GY, h, self.lags, steps)
        # near sums as one product: rev[q] = K[lags - q].T, so that g[m_lo:n] meets lags n-m
        self._rev_w = np.ascontiguousarray(kern.w[::-1].transpose(0, 2, 1))
        self._rev_v = np.ascontiguousarray(kern.v[::-1].transpose(0, 2, 1))
        eye = np.eye(Y)
        self._k0w = kern.w[0] + kern.tail_w[0] * eye
        self._k0v = kern.v[0] + kern.tail_v[0] * eye
        self._first = (kern.w_first - kern.w, kern.v_first - kern.v)
        # the tails over every lag: one scalar kernel on the diagonal, reversed likewise
        self._tail_rev = np.stack([kern.tail_w[::-1], kern.tail_v[::-1]], axis=1)  # (N+1, 2)
        self._tail_first = (kern.tail_w_first - kern.tail_w, kern.tail_v_first - kern.tail_v)
        self._since = None                                     # first step with g != 0
        self.sub = law.Foundation(k={b: foundation.k[b][self.nodes] for b in 'ABCD'},
                                  c=foundation.c[self.nodes], c_S=foundation.c_S,
                                  u_el=foundation.u_el, switch_ratio=foundation.switch_ratio)
        self.sub.branch = foundation.branch[self.nodes].copy()
        self.sub.u_m = foundation.u_m[self.nodes].copy()
        self.sub.R_m = foundation.R_m[self.nodes].copy()
        # the reference is the track's elastic operator, which G belongs to
        self.kA, self.cA = track.k['A'][self.nodes], track.c[self.nodes]
        self.scale = TOLERANCE * float(np.max(self.kA, initial=0.0)) * foundation.u_el
        self.w = np.zeros((steps + 1, Y))
        self.v = np.zeros((steps + 1, Y))
        self.g = np.zeros((steps + 1, Y))
        g = track.grid
        self._hat, _, right = hat_transforms(g.s, h)
        self._right = right - self._hat
        q = np.arange(BLOCK)
        self._E = np.exp(np.outer(q * h, g.s)) * (g.weights * g.domega / np.pi)  # (B, n)
        self._D = np.exp(-np.outer(g.s, q * h))                                 # (n, B)
        self.ghat_far = np.zeros((g.n, Y), dtype=complex)     # hats m < folded
        self.S = np.zeros((g.n, Y), dtype=complex)             # their response at Y
        self.folded = 0
        self.block = -1
        self.n = 0                                             # last step solved
        self.events: list[Event] = []
        self.states: list = []                     # (t, branch, u_m, R_m) after each event
        self.active = np.zeros(Y, dtype=bool)                  # g has been non-zero
        self.edge = (self.nodes < EDGE_NODES) | (self.nodes >= track.M - EDGE_NODES)

    def start(self, w0: np.ndarray, v0: np.ndarray) -> None:
        """Take the state at t = 0 (at Y) and its correction under the current branches."""
        k, c, R_h = self._coefficients = self.sub.coefficients()
        self._bounds = self.sub.bounds()
        self._system = (None, None)
        self._near = (None, None, None)
        self.w[0], self.v[0] = w0, v0
        self.g[0] = (self.kA - k) * w0 + (self.cA - c) * v0 + R_h
        self.active |= self.g[0] != 0
        self._since = 0 if self.active.any() else None

    # -- history ---------------------------------------------------------------------------
    def _hats(self, m_a: int, m_b: int) -> np.ndarray:
        """Laplace transforms of sum_m g_m phi_m over m_a <= m < m_b at every frequency."""
        g = self.track.grid
        out = np.zeros((g.n, self.nodes.size), dtype=complex)
        for a in range(m_a, m_b, BLOCK):
            b = min(m_b, a + BLOCK)
            block = self.g[a:b]
            cols = np.flatnonzero(np.any(block != 0, axis=0))
            if cols.size == 0:
                continue
            shift = np.exp(-g.s * a * self.h)[:, None]
            out[:, cols] += self._hat[:, None] * shift * (self._D[:, :b - a] @ block[:, cols])
        if m_a == 0 < m_b:
            out += self._right[:, None] * self.g[0]
        return out

    def _fold(self, upto: int) -> None:
        """Move the hats m < upto into the far part."""
        if upto <= self.folded:
            return
        ghat = self._hats(self.folded, upto)
        self.folded = upto
        cols = np.flatnonzero(np.any(ghat != 0, axis=0))
        if cols.size:
            self.ghat_far[:, cols] += ghat[:, cols]
            self.S += np.einsum('kij,kj->ki', self.GY[:, :, cols], ghat[:, cols])

    def hats(self) -> np.ndarray:
        """Return the transforms of every solved step's hat (the newest one whole), (n, Y)."""
        return self.ghat_far + self._hats(self.folded, self.n + 1)

    def _far(self, n0: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Return the far part plus w_A at Y on the steps n0..n0+count-1 (a product each)."""
        s = self.track.grid.s
        iv = self.elastic()
        t0 = n0 * self.h
        lift = np.exp(s * (t0 - iv.T))[:, None]
        F = self.S * np.exp(s * t0)[:, None]
        Fw = F + iv.W * lift
        Fv = F * s[:, None] + iv.V * lift
        E = self._E[:count]
        tl = t0 + self.h * np.arange(count) - iv.T
        Ia, Ib = self.track.grid.correction(tl)
        w = E.real @ Fw.real - E.imag @ Fw.imag + Ia[:, None] * iv.w0 + Ib[:, None] * iv.v0
        v = E.real @ Fv.real - E.imag @ Fv.imag + Ia[:, None] * iv.v0 + Ib[:, None] * iv.a0
        at0 = np.abs(tl) < 1e-12            # the transform gives the mean of the jump there
        w[at0], v[at0] = iv.w0, iv.v0
        return w, v

    def _start_block(self, b: int) -> None:
        self.block, self.n0 = b, b * BLOCK
        self._fold(max(0, self.n0 - BLOCK))
        self.base_w, self.base_v = self._far(self.n0, BLOCK)

    def refresh_elastic(self, after: float) -> None:
        """Recompute this block's w_A for steps later than ``after`` [s] (a speed change)."""
        if self.block < 0:
            return
        later = (self.n0 + np.arange(BLOCK)) * self.h > after
        if later.any():
            q0 = int(np.argmax(later))
            self.base_w[q0:], self.base_v[q0:] = self._far(self.n0 + q0, BLOCK - q0)

    # -- stepping --------------------------------------------------------------------------
    def advance(self, n_stop: int) -> None:
        """Solve the steps up to n_stop (inclusive).

        Its products are small: BLAS runs on one thread here (threads cost 10-75 times more
        on this scale on a busy 2-core machine, measured).
        """
        with threadpool_limits(limits=1, user_api='blas'):
            self._advance(min(n_stop, self.w.shape[0] - 1))

    def _advance(self, n_stop: int) -> None:
        while self.n < n_stop:
            n = self.n + 1
            b = n // BLOCK
            if b != self.block:
                self._start_block(b)
            if not self.active.any() and np.all(self.sub.branch == law.A):
                n = self._quiet(n, min(n_stop, (b + 1) * BLOCK - 1))
                if n is None:
                    continue
            self._step(n)

    def _quiet(self, n: int, last: int):
        """Take steps n..last while nothing is active: w = w_A until a node would cross u_el.

        Returns the first step that needs solving, or None when all of them were quiet.
        """
        rows = slice(n - self.n0, last - self.n0 + 1)
        crossed = np.flatnonzero(np.any(-self.base_w[rows] > self.sub.u_el, axis=1))
        end = last if crossed.size == 0 else n + int(crossed[0]) - 1
        if end >= n:
            self.w[n:end + 1] = self.base_w[n - self.n0:end - self.n0 + 1]
            self.v[n:end + 1] = self.base_v[n - self.n0:end - self.n0 + 1]
            self.n = end
        return None if crossed.size == 0 else end + 1

    def _step(self, n: int) -> None:
        q = n - self.n0
        m_lo = max(0, self.n0 - BLOCK)
        lag = n - m_lo
        a_w, a_v = self.base_w[q].copy(), self.base_v[q].copy()
        if self._since is not None:         # only the columns whose g has been non-zero
            act, rev_w, rev_v = self._active_kernels()
            Y = self.nodes.size
            hist = self.g[m_lo:n, act].ravel()
            a_w += hist @ rev_w[self.lags - lag:self.lags].reshape(-1, Y)
            a_v += hist @ rev_v[self.lags - lag:self.lags].reshape(-1, Y)
            m0 = self._since
            top = self._tail_rev.shape[0] - 1
            tail = self._tail_rev[top - (n - m0):top].T @ self.g[m0:n, act]   # (2, act)
            a_w[act] += tail[0]
            a_v[act] += tail[1]
        if np.any(self.g[0]):
            if m_lo == 0:
                a_w += self._first[0][n] @ self.g[0]
                a_v += self._first[1][n] @ self.g[0]
            a_w += self._tail_first[0][n] * self.g[0]
            a_v += self._tail_first[1][n] * self.g[0]
        sub = self.sub
        saved = None
        u0, ud0 = -self.w[n - 1], -self.v[n - 1]
        on_b = sub.branch == law.B
        lower, upper = self._bounds
        k, c, R_h = self._coefficients
        changes = []
        for _ in range(ITERATIONS):
            # g is affine in (w, w_dot) on fixed branches: solve the step's system exactly
            g_n = self._inverse(k, c) @ ((self.kA - k) * a_w + (self.cA - c) * a_v + R_h)
            w = a_w + self._k0w @ g_n
            v = a_v + self._k0v @ g_n
            peaking = on_b & (ud0 >= 0) & (v > 0)
            if peaking.any() or np.any(-w > upper) or np.any(-w < lower):
                if saved is None:
                    saved = sub.branch.copy(), sub.u_m.copy(), sub.R_m.copy()
                sub.branch, sub.u_m, sub.R_m = (x.copy() for x in saved)
                peaks = None
                if peaking.any():
                    peaks = -w.copy()
                    peaks[peaking] = hermite_peak(u0[peaking], -w[peaking], ud0[peaking],
                                                  -v[peaking], self.h)
                changes = sub.switch_branches(-w, -v, peaks)
            elif changes:                       # an earlier try switched: back to the start
                sub.branch, sub.u_m, sub.R_m = saved
                changes = []
            new = sub.coefficients() if changes else self._coefficients
            settled = (np.array_equal(k, new[0]) and np.array_equal(c, new[1])
                       and np.max(np.abs(new[2] - R_h)) <= self.scale)
            k, c, R_h = new
            if settled:
                break
        if changes:
            self._coefficients = (k, c, R_h)
            self._bounds = sub.bounds()
        # the step's g belongs to the branches it ends on
        g_n = self._inverse(k, c) @ ((self.kA - k) * a_w + (self.cA - c) * a_v + R_h)
        self.w[n] = a_w + self._k0w @ g_n
        self.v[n] = a_v + self._k0v @ g_n
        self.g[n] = g_n
        self.active |= g_n != 0
        if self._since is None and np.any(g_n):
            self._since = n
        self.n = n
        if changes:
            moves = [(int(self.nodes[i]), a, b) for i, a, b in changes]
            self.events.append(Event(t=n * self.h, nodes=sorted({m[0] for m in moves}),
                                     changes=moves))
            self.states.append((n * self.h, sub.branch.copy(), sub.u_m.copy(),
                                sub.R_m.copy()))
            if np.any(self.edge & (sub.branch != law.A)):
                bad = self.track.x[self.nodes[sub.branch != law.A]]
                raise PlasticAtBoundary(
                    f'the foundation yielded at x = {bad.min():.2f}..{bad.max():.2f} m, '
                    f'within {EDGE_NODES} nodes of a boundary of [0, {self.track.L:g}] m, '
                    'where the non-reflective boundaries assume a linear foundation: '
                    'lengthen domain.L or move transition.x_tc')

    def _active_kernels(self):
        """(active columns, their near weights reversed), rebuilt when a column joins."""
        act = np.flatnonzero(self.active)
        if self._near[0] is None or not np.array_equal(self._near[0], act):
            self._near = (act, np.ascontiguousarray(self._rev_w[:, act]),
                          np.ascontiguousarray(self._rev_v[:, act]))
        return self._near

    def _inverse(self, k: np.ndarray, c: np.ndarray) -> np.ndarray:
        """(I - diag(k_A - k) K_0 - diag(c_A - c) K_0')^-1 of a step, kept while k, c hold."""
        key = (k.tobytes(), c.tobytes())
        if self._system[0] != key:
            dk, dc = self.kA - k, self.cA - c
            system = np.eye(k.size) - dk[:, None] * self._k0w - dc[:, None] * self._k0v
            self._system = (key, np.linalg.inv(system))
        return self._system[1]

    def write_back(self, foundation: law.Foundation) -> None:
        """Copy the zone's foundation state into the track-wide one."""
        foundation.branch[self.nodes] = self.sub.branch
        foundation.u_m[self.nodes] = self.sub.u_m
        foundation.R_m[self.nodes] = self.sub.R_m
