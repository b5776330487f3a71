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
happen inside the step as the law defines them (law's switching on the state at t_n); the
reaction is continuous in u at every threshold, so a switch needs no location in time,
except for a peak on B, whose settlement u_m is located on the cubic Hermite interpolant of
(u, u_dot) over the step.

The history splits at the start of the current block of B steps: the hats before it enter
through their Laplace transforms (the far part, one spectral sum per block, the same
band-limited inverse as the weights, so the split is exact), the block's own through the
weights (the near part, fewer than B lags; the terms of the block's earlier sub-blocks are
pushed ahead once per sub-block, :func:`_push`). The steps on fixed branches run compiled
(:func:`_steps`), a step whose end leaves its branch settles in :func:`_settle`.
"""
from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from ..model import law
from . import zone_kernels as kernels
from .threads import blas, one_blas_thread
from .green import Green, hat_transforms
from .events import EDGE_NODES, Event, yielded_at_boundary
from ..linear.track import Track

BLOCK = 128                 # steps per block of the far history
SUB = 16                    # steps per sub-block of the near sums (:func:`_push`)
#: Events the compiled steps log before they hand back to Python (at most a block's steps):
#: a return at every event cost a GIL hand-over each, 20 in a yielding window.
EVENTS = 32
TOLERANCE = 1e-12           # on a settled peak's R_h, relative to k_A u_el


@dataclass
class ElasticPart:
    """An elastic interval (interval.Interval) at the zone's nodes: spectra (n, Y), state.

    ``steps``: (w, w_dot) of the interval at the zone's nodes on the step grid from t = 0,
    (K, Y) each, where they are at hand (None: from the spectra).
    """

    T: float
    W: np.ndarray
    V: np.ndarray
    w0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    steps: tuple | None = None


@dataclass
class Checkpoint:
    """What stepping changes in a zone, as it was after step ``n`` (:meth:`Zone.checkpoint`).

    ``state`` is the zone's foundation state (branch, u_m, R_m); ``events`` the number of
    events recorded until then.
    """

    n: int
    block: int
    n0: int
    folded: int
    base: tuple
    near: tuple
    ghat_far: np.ndarray
    S: np.ndarray
    active: np.ndarray
    system: tuple
    state: tuple
    events: int


def _block_transforms(g, h: float) -> tuple[np.ndarray, ...]:
    """Return the hat's transform, its right half's less it, a block's E (B, 2n), D (B, n).

    E takes spectra to a block's steps (real form: Re(E F) = [Re E, -Im E] [Re F; Im F]),
    D shifts a hat to its step in the block.
    """
    hat, _, right = hat_transforms(g.s, h)
    q = np.arange(BLOCK)
    E = np.exp(np.outer(q * h, g.s)) * (g.weights * g.domega / np.pi)
    return hat, right - hat, np.hstack([E.real, -E.imag]), np.exp(-np.outer(q * h, g.s))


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
        self.exterior = green.exterior(self.nodes)
        self._GT = green.among(self.nodes)                            # [k, j, i], shared
        kern = green.kernels(self.nodes, self._GT, h, BLOCK - 1, steps + BLOCK)
        # by column, as the kernels: _kern_w[l, j, i] = K_l[i, j]
        self._kern_w, self._kern_v = kern.w, kern.v
        eye = np.eye(Y)
        self._k0w = kern.w[0] + kern.tail_w[0] * eye
        self._k0v = kern.v[0] + kern.tail_v[0] * eye
        self._tails = (kern.tail_w, kern.tail_v)
        self._weights = kernels.Weights(kern.w, kern.v, kern.tail_w, kern.tail_v, self._k0w,
                                        self._k0v)
        # the first step's hat is its right half: its weights less the whole hat's
        self._first = (kern.w_first, kern.v_first)
        self._tail_first = (kern.tail_w_first, kern.tail_v_first)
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
        self._hat, self._right, self._E, self._D = green.derived(
            ('block', h, BLOCK), lambda: _block_transforms(g, h))
        self.ghat_far = np.zeros((g.n, Y), dtype=complex)     # hats m < folded
        self.S = np.zeros((g.n, Y), dtype=complex)             # their response at Y
        self.folded = 0
        self._near = (np.zeros((BLOCK, Y)), np.zeros((BLOCK, Y)))  # the earlier sub-blocks'
        self.block, self.n0 = -1, 0
        self.n = 0                                             # last step solved
        self.events: list[Event] = []
        self.states: list = []                     # (t, branch, u_m, R_m) after each event
        self.active = np.zeros(Y, dtype=bool)                  # g has been non-zero
        self.edge = (self.nodes < EDGE_NODES) | (self.nodes >= track.M - EDGE_NODES)
        blas()                     # its libraries found now, not in the first step

    def start(self, w0: np.ndarray, v0: np.ndarray) -> None:
        """Take the state at t = 0 (at Y) and its correction under the current branches."""
        sub = self.sub
        k, c, R_h = sub.coefficients()
        # the compiled steps work on the zone's foundation arrays in place
        self._state = kernels.ZoneFoundation(
            sub.branch, sub.u_m, sub.R_m, *(sub.k[b] for b in 'ABCD'), sub.c, float(sub.c_S),
            float(sub.u_el), float(sub.switch_ratio), self.kA, self.cA)
        self._system = kernels.system(self.kA - k, self.cA - c, R_h, self._k0w, self._k0v)
        Y = self.nodes.size          # a block's events, logged by the compiled steps
        self._log = kernels.EventLog(
            np.zeros((16 * Y, 3), dtype=np.int64),                  # 4 changes a node, 4 times
            np.zeros((EVENTS, 3), dtype=np.int64), np.zeros((EVENTS, Y), dtype=np.int8),
            np.zeros((EVENTS, Y)), np.zeros((EVENTS, Y)))
        self.w[0], self.v[0] = w0, v0
        self.base_w, self.base_v = self.w[:1], self.v[:1]
        self._steps(1, 0)           # compiled now (or loaded from numba's cache), not later
        self.g[0] = (self.kA - k) * w0 + (self.cA - c) * v0 + R_h
        self.active |= self.g[0] != 0

    # -- history ---------------------------------------------------------------------------
    def _hats(self, m_a: int, m_b: int) -> np.ndarray:
        """Laplace transforms of sum_m g_m phi_m over m_a <= m < m_b at every frequency."""
        out = np.zeros((self.track.grid.n, self.nodes.size), dtype=complex)
        kernels.hat_sums(out, self._hat, self._D, self.track.grid.s, self.h, self.g, m_a, m_b)
        if m_a == 0 < m_b:
            out += self._right[:, None] * self.g[0]
        return out

    def _fold(self, upto: int) -> None:
        """Move the hats m < upto into the far part."""
        if upto <= self.folded:
            return
        ghat = self._hats(self.folded, upto)
        self.folded = upto
        cols = np.flatnonzero(self.active)           # (the hats are zero elsewhere)
        if cols.size:
            self.ghat_far += ghat
            kernels.respond(self.S, self._GT, ghat, cols)

    def hats(self) -> np.ndarray:
        """Return the transforms of every solved step's hat (the newest one whole), (n, Y).

        BLAS on one thread, as in :meth:`advance` (the lookahead calls it after that).
        """
        with one_blas_thread():
            return self.ghat_far + self._hats(self.folded, self.n + 1)

    def _far(self, n0: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Return w_A plus the far part at Y on the steps n0..n0+count-1.

        The band part is a product of the block's exponentials with the spectra; the
        Green's functions' tails (on the diagonal) are a product with their Toeplitz matrix.
        """
        s = self.track.grid.s
        iv = self.elastic()
        t0 = n0 * self.h
        n = n0 + np.arange(count)
        E = self._E[:count]
        if iv.steps is not None:            # w_A from its samples
            w, v = np.zeros((2, count, self.nodes.size))
            inside = n < len(iv.steps[0])           # (the block past the last step)
            w[inside], v[inside] = iv.steps[0][n[inside]], iv.steps[1][n[inside]]
        else:                               # from its spectra, since its start iv.T
            lift = np.exp(s * (t0 - iv.T))[:, None]
            Fw, Fv = iv.W * lift, iv.V * lift
            tl = t0 + self.h * np.arange(count) - iv.T
            Ia, Ib, Ic = self.track.grid.correction(tl)
            w = (E @ np.concatenate([Fw.real, Fw.imag]) + Ia[:, None] * iv.w0
                 + Ib[:, None] * iv.v0 + Ic[:, None] * iv.a0)
            v = E @ np.concatenate([Fv.real, Fv.imag]) + Ia[:, None] * iv.v0 + Ib[:, None] * iv.a0
            at0 = np.abs(tl) < 1e-12        # the transform gives the mean of the jump there
            w[at0], v[at0] = iv.w0, iv.v0
        if self.folded and self.active.any():     # the folded hats: band, tails tail[n - m]
            cols = np.flatnonzero(self.active)
            kernels.band(w, v, E, self.S, s, t0)
            for out, tail in zip((w, v), self._tails):
                kernels.tail_sums(out, tail, self.g, self.folded, n0, cols)
        g0 = self.g[0]
        if np.any(g0):
            for out, tail in zip((w, v), self._tail_first):
                out += tail[n, None] * g0
            if self.n0 == 0:                     # the near sums take m = 0 whole
                for out, first in zip((w, v), self._first):
                    out[n > 0] += g0 @ first[n[n > 0]]
        return np.ascontiguousarray(w), np.ascontiguousarray(v)

    def _start_block(self, b: int) -> None:
        self.block, self.n0 = b, b * BLOCK
        for near in self._near:
            near[...] = 0.0
        self._fold(self.n0)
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
        """Solve the steps up to n_stop (inclusive), BLAS on one thread."""
        with one_blas_thread():
            self._advance(min(n_stop, self.w.shape[0] - 1))

    def _advance(self, n_stop: int) -> None:
        while self.n < n_stop:
            n = self.n + 1
            b = n // BLOCK
            if b != self.block:
                self._start_block(b)
            last = min(n_stop, (b + 1) * BLOCK - 1)
            done, found = self._steps(n, last)
            self.active |= np.any(self.g[n:done + 1] != 0, axis=0)
            self.n = done
            for e in range(found):
                self._record(e)

    def _steps(self, n: int, last: int) -> tuple[int, int]:
        done, found, *self._system = kernels.steps(
            n, last, self.n0, SUB, self.h, self.scale, self.g, self.w, self.v, self.base_w,
            self.base_v, *self._near, self._weights, self._state, *self._system, self._log)
        return done, found

    def _record(self, e: int) -> None:
        """Keep the steps' e-th logged event: its branch changes and the state after it."""
        log = self._log
        n, row, count = (int(x) for x in log.events[e])
        moves = [(int(self.nodes[i]), int(a), int(b)) for i, a, b in log.changes[row:row + count]]
        self.events.append(Event(t=n * self.h, nodes=sorted({m[0] for m in moves}),
                                 changes=moves))
        branch, u_m, R_m = (part[e].copy() for part in (log.branches, log.u_ms, log.R_ms))
        self.states.append((n * self.h, branch, u_m, R_m))
        if np.any(self.edge & (branch != law.A)):
            raise yielded_at_boundary(self.track.x[self.nodes[branch != law.A]], self.track.L)

    def checkpoint(self) -> Checkpoint:
        """Return the state that stepping on changes, to go back to with :meth:`restore`."""
        sub = self.sub
        return Checkpoint(self.n, self.block, self.n0, self.folded, (self.base_w, self.base_v),
                          tuple(near.copy() for near in self._near), self.ghat_far.copy(),
                          self.S.copy(), self.active.copy(),
                          tuple(self._system), (sub.branch.copy(), sub.u_m.copy(),
                                                sub.R_m.copy()), len(self.events))

    def restore(self, checkpoint: Checkpoint) -> None:
        """Go back to a checkpoint: the later steps are solved again when advanced to."""
        cp = checkpoint
        self.n, self.block, self.n0, self.folded = cp.n, cp.block, cp.n0, cp.folded
        self.base_w, self.base_v = cp.base
        for now, then in zip(self._near, cp.near):
            now[...] = then
        self.ghat_far[...], self.S[...], self.active[...] = cp.ghat_far, cp.S, cp.active
        self._system = list(cp.system)
        sub = self.sub
        for now, then in zip((sub.branch, sub.u_m, sub.R_m), cp.state):
            now[...] = then                 # in place: the compiled steps hold these arrays
        del self.events[cp.events:]
        del self.states[cp.events:]

    def write_back(self, foundation: law.Foundation, checkpoint: Checkpoint) -> None:
        """Copy the zone's foundation state at a checkpoint into the track-wide one."""
        branch, u_m, R_m = checkpoint.state
        foundation.branch[self.nodes] = branch
        foundation.u_m[self.nodes] = u_m
        foundation.R_m[self.nodes] = R_m
