"""The stepping solver: the elastic track's response plus a correction field stepped in time.

For a piecewise-linear foundation write the displacement as w = w_A + w_c, with w_A the
all-elastic track's response to the train (one linear Laplace interval per speed, ends
included: the samples that the superposition solver also uses) and w_c the correction of
the nodes off branch A. On branch h a node's reaction is R = k_h u + R_h with damping c_h,
so that, subtracting w_A's equation from the whole one (Eqs. 22-23, scaled by EI),

    w_c'''' + rho w_c_tt + c_h w_c_t + k_h w_c = -(k_h - k_A) w_A + R_h - (c_h - c_A) w_A_t,

with the right-hand side non-zero only at the nodes off A. w_c starts at rest and is stepped
on the same 9-point stencil (Eq. 79) by the average-acceleration Newmark rule at
h = dt / ``numerics.substeps``, with w_A between its samples by cubic Hermite interpolation of
(w_A, w_A_t). Every node of [0, L] follows the law after each step (law.Foundation), a peak
on B located on the cubic Hermite interpolant of the step; no candidate set is chosen, none
can be missed. Outside [0, L] the grid goes on ``EXTENSION`` metres with the end nodes'
foundation, the outer ``SPONGE`` metres of it damped up to ``SPONGE_GAIN`` times the track's
so that w_c leaves without reflection. The cost of a step is a banded solve of the extended
grid (its Cholesky factor redone at each event), whatever the train: memory and time per
simulated second are linear in the domain's length and independent of the axles.
"""
from __future__ import annotations

import copy

import numpy as np

from ..linear import banded
from ..linear.stencil import CENTRAL_D4
from ..linear.track import Track
from ..model import law
from ..model.params import Params
from . import newmark_step
from .contract import Frames, Solver
from .events import EDGE_NODES, Event, yielded_at_boundary
from .kept import Kept, kept_for
from .zone_kernels import hermite_peak

EXTENSION, SPONGE = 30.0, 25.0      # [m] of grid past each end; the absorbing part of it
SPONGE_GAIN = 200.0                 # damping at the outer end over the track's
BETA, GAMMA = 0.25, 0.5             # average acceleration (newmark_step's): stable
SPLITS = 4                          # re-steps of one step to its events, at most
LOCATED = (law.A, law.B, law.C, law.D, law.S)   # branches whose ends are located in a step
SUBSTEPS = 8                        # steps per output step unless numerics.substeps says


def _crossing(branch, lower, upper, u0, u1, ud0, ud1) -> np.ndarray:
    """Return the fraction of a step at which each node left its branch, linear in the step.

    Thresholds of u (``lower``, ``upper``: law.Foundation.bounds) or, on B, the zero of u_dot.
    """
    with np.errstate(divide='ignore', invalid='ignore'):
        share = np.where(branch == law.B, ud0 / (ud0 - ud1),
                         np.where(u1 > upper, (upper - u0) / (u1 - u0),
                                  (u0 - lower) / (u0 - u1)))
    return np.clip(np.nan_to_num(share, nan=1.0), 0.0, 1.0)


class Stepping(Solver):
    """A passage of the train solved as w_A plus a time-stepped correction (module doc)."""

    def __init__(self, params: Params, track: Track | None = None,
                 foundation: law.Foundation | None = None, kept: Kept | None = None):
        """Set up a passage; ``foundation`` is the state a previous passage left.

        ``kept`` is what the passages over ``track`` share, here the elastic runs (its track
        taken if ``track`` is None); None: a Kept of this passage's own.
        """
        self.kept = kept_for(params, track, kept)
        self.track = tr = self.kept.track
        self.params = params
        self.elastic = self.kept.elastic(params)
        self._samples = self.elastic.samples
        fnd = params.foundation
        self.foundation = (copy.deepcopy(foundation) if foundation is not None else
                           tr.virgin_foundation(fnd.switch_ratio))
        self.plastic = fnd.plastic
        self.substeps = params.numerics.substeps or SUBSTEPS
        self.h = tr.grid.dt / self.substeps
        self.events: list[Event] = []
        self._next = 0                  # the next frame's index on the grid t = k dt
        self._feed = {}                 # elastic samples by index, from the run or advanced
        n = int(round(EXTENSION / tr.dx))
        self._inside = slice(n, n + tr.M)
        x = np.arange(-n, tr.M + n) * tr.dx
        outer = np.clip(np.maximum(x[0] + SPONGE - x, x - x[-1] + SPONGE) / SPONGE, 0.0, None)

        def extended(a):
            return np.r_[np.full(n, a[0]), a, np.full(n, a[-1])]
        self._k_A = extended(tr.k['A'])
        self._h = None                  # the step length the factor is for (None: stale)
        self._c_A = extended(tr.c) * (1.0 + SPONGE_GAIN * outer ** 2)
        self._d4 = CENTRAL_D4[4:] / tr.dx ** 4         # D4's diagonal and off-diagonals
        self._w, self._v, self._a = (np.zeros(x.size) for _ in range(3))   # w_c
        self._active = False            # w_c and its forcing are zero until a node leaves A
        self._coefficients()

    # -- the law's coefficients on the extended grid ------------------------------------------
    def _coefficients(self) -> None:
        """Take the branches' (k, c, R_h); the step's matrix is factored when next needed."""
        k, c, R_h = self.foundation.coefficients()
        inside = self._inside
        self._k, self._c = self._k_A.copy(), self._c_A.copy()
        self._k[inside], self._c[inside] = k, c
        self._R_h = R_h
        off = (k != self._k_A[inside]) | (c != self._c_A[inside]) | (R_h != 0.0)
        self._off = np.flatnonzero(off)
        self._active = self._active or off.any()
        self._h = None

    def _factor(self, h: float) -> None:
        """Factor the matrix of a step of length h with the branches' coefficients."""
        sc = self.track.sc
        diagonal = self._d4[0] + self._k + GAMMA / (BETA * h) * self._c + sc.rho / (BETA * h ** 2)
        self._cholesky, self._h = banded.cholesky(diagonal, self._d4), h

    def _forcing(self, w_A: np.ndarray, v_A: np.ndarray) -> np.ndarray:
        """Return the right-hand side of w_c's equation on the extended grid (module doc)."""
        f = np.zeros(self._w.size)
        j, inside = self._off, self._inside.start + self._off
        f[inside] = (-(self._k[inside] - self._k_A[inside]) * w_A[j] + self._R_h[j]
                     - (self._c[inside] - self._c_A[inside]) * v_A[j])
        return f

    def _stiffness(self, w: np.ndarray) -> np.ndarray:
        """Return D4 w on the extended grid (the 9-point stencil, zero past its ends)."""
        out = self._d4[0] * w
        for d in range(1, banded.BAND + 1):
            out[d:] += self._d4[d] * w[:-d]
            out[:-d] += self._d4[d] * w[d:]
        return out

    def _acceleration(self, f: np.ndarray) -> np.ndarray:
        """w_c_tt from the equation of motion at the current state and forcing."""
        w, v = self._w, self._v
        return (f - self._stiffness(w) - self._k * w - self._c * v) / self.track.sc.rho

    # -- the elastic part -----------------------------------------------------------------------
    def _elastic(self, k: int) -> tuple[np.ndarray, np.ndarray, float]:
        """(w_A, w_A_t, load position) at frame k: the run's samples, or advanced to."""
        run, g = self._samples, self.track.grid
        if run is not None:
            if k >= run.t.size:
                raise IndexError(k)
            return run.w[k], run.w_dot[k], run.x_load[k]
        if k not in self._feed:
            frames = self.elastic.advance(k * g.dt)
            for t, w, v, x in zip(frames.t, frames.w, frames.w_dot, frames.x_load):
                self._feed[int(round(t / g.dt))] = (w, v, x)
            for old in [i for i in self._feed if i < k - 1]:
                del self._feed[old]
        return self._feed[k]

    # -- stepping ---------------------------------------------------------------------------
    def _hermite(self, k: int, th: float) -> tuple[np.ndarray, np.ndarray]:
        """(w_A, w_A_t) at t = (k + th) dt: the cubic Hermite interpolant of the samples."""
        w0, v0, _ = self._elastic(k)
        w1, v1, _ = self._elastic(k + 1)
        w_A, v_A = np.empty(w0.size), np.empty(w0.size)
        newmark_step.hermite(w0, v0, w1, v1, self.track.grid.dt, th, w_A, v_A)
        return w_A, v_A

    def _newmark(self, h: float, w_A: np.ndarray, v_A: np.ndarray) -> None:
        """One Newmark step of w_c of length h, forced by w_A's state at its end."""
        if self._h != h:
            self._factor(h)
        newmark_step.step(self._w, self._v, self._a, self._cholesky, self._k, self._c,
                          self._k_A, self._c_A, self._R_h, w_A, v_A, self._inside.start,
                          self.track.sc.rho, h)

    def _settlement(self, w_A, v_A) -> tuple[np.ndarray, np.ndarray]:
        inside = self._inside
        return -(w_A + self._w[inside]), -(v_A + self._v[inside])

    def _step_frame(self, k: int) -> None:
        """Step w_c from frame k to k + 1 in ``substeps`` steps (:meth:`_step`)."""
        s = self.substeps
        for i in range(s):
            self._step(k, i / s, (i + 1) / s)

    def _step(self, k: int, th0: float, th1: float) -> None:
        """Step w_c over (k + th0) dt .. (k + th1) dt, the law's events located inside.

        A step whose end finds nodes off their branch is taken again up to the earliest
        crossing (linear in the step's settlement, or its rate for a peak on B), where those
        nodes switch, and then on to its end (up to ``SPLITS`` times; later crossings
        switch at the end of the step).
        """
        dt = self.track.grid.dt
        fnd = self.foundation
        for split in range(SPLITS + 1):
            w_A0, v_A0 = self._hermite(k, th0)
            u0, ud0 = self._settlement(w_A0, v_A0)
            start = (self._w.copy(), self._v.copy(), self._a.copy())
            w_A, v_A = self._hermite(k, th1)
            if self._active:
                self._newmark((th1 - th0) * dt, w_A, v_A)
            if not self.plastic:
                return
            u1, ud1 = self._settlement(w_A, v_A)
            before = (fnd.branch.copy(), fnd.u_m.copy(), fnd.R_m.copy())
            lower, upper = fnd.bounds()
            peak = u1.copy()
            turning = (fnd.branch == law.B) & (ud1 <= 0.0)
            if turning.any():
                peak[turning] = hermite_peak(u0[turning], u1[turning], ud0[turning],
                                             ud1[turning], (th1 - th0) * dt)
            changes = fnd.switch_branches(u1, ud1, peak)
            if not changes:
                return
            nodes = np.array(sorted({n for n, _, _ in changes}))
            share = _crossing(before[0][nodes], lower[nodes], upper[nodes], u0[nodes],
                              u1[nodes], ud0[nodes], ud1[nodes])
            share[~np.isin(before[0][nodes], LOCATED)] = 1.0
            first = share.min()
            if split == SPLITS or first > 1.0 - 1e-6:
                self._event(k, th1, nodes, changes, w_A, v_A)
                return
            after = (fnd.branch.copy(), fnd.u_m.copy(), fnd.R_m.copy())
            fnd.branch[:], fnd.u_m[:], fnd.R_m[:] = before
            self._w, self._v, self._a = start
            th = th0 + max(first, 1e-6) * (th1 - th0)
            w_A, v_A = self._hermite(k, th)
            if self._active:
                self._newmark((th - th0) * dt, w_A, v_A)
            now = nodes[share <= first + 1e-9]
            fnd.branch[now], fnd.u_m[now], fnd.R_m[now] = (x[now] for x in after)
            self._event(k, th, now, [c for c in changes if c[0] in set(now.tolist())],
                        w_A, v_A)
            th0 = th

    def _event(self, k, th, nodes, changes, w_A, v_A) -> None:
        """Record the switch of ``nodes``, refactor and take the new forces."""
        fnd, M = self.foundation, self.track.M
        self.events.append(Event((k + th) * self.track.grid.dt, [int(n) for n in nodes],
                                 changes))
        edge = [n for n in nodes if n < EDGE_NODES or n >= M - EDGE_NODES]
        if edge and np.any(fnd.branch[edge] != law.A):
            raise yielded_at_boundary(self.track.x[np.flatnonzero(fnd.branch != law.A)],
                                      self.track.L)
        self._coefficients()
        self._a = self._acceleration(self._forcing(w_A, v_A))

    # -- the contract -------------------------------------------------------------------------
    @property
    def v(self) -> float:
        """The load's current velocity [m/s]."""
        return self.elastic.v

    @property
    def restarts(self) -> list[float]:
        return self.elastic.restarts

    @property
    def done(self) -> bool:
        """The passage is over: the load is numerics.tail metres past x = L."""
        return self._next * self.track.grid.dt > self.track.duration

    @property
    def t_next(self) -> float:
        """The time [s] of the next frame to give out."""
        return self._next * self.track.grid.dt

    def load_position(self, t):
        """Return the leading axle's position [m] at time(s) t [s]."""
        return self.elastic.load_position(t)

    def set_velocity(self, t: float, v: float) -> bool:
        """Change the load's velocity at (about) time t: w_A restarts, w_c steps on.

        w_c's equation does not hold the speed, so only the elastic part restarts; its
        samples come from the elastic run advanced from then on. Returns False where the
        change is not followed (as :meth:`~.sequential.Simulation.set_velocity`).
        """
        self.track.check_speed(v)
        g = self.track.grid
        if self._samples is not None:           # the elastic run from its samples on
            self.elastic.advance((self._next - 1) * g.dt)
            self._feed = {self._next - 1: tuple(a[self._next - 1] for a in (
                self._samples.w, self._samples.w_dot, self._samples.x_load))}
            self._samples = None
        return self.elastic.set_velocity(t, v)

    def advance(self, t: float, stride: int = 1, rates: str = 'all') -> Frames:
        """Solve up to time t [s] and return the frames k dt <= t not given out yet.

        With ``stride`` only the frames of index k % stride == 0; ``rates`` is accepted for
        the contract, w_dot comes at every node.
        """
        g, tr = self.track.grid, self.track
        last = self.elastic.samples_until(t) - 1     # the frames the other solvers give
        t_out, w_out, v_out, x_out = [], [], [], []
        for k in range(self._next, last + 1):
            if k > 0:
                self._step_frame(k - 1)
            if k % stride == 0:
                w_A, v_A, x = self._elastic(k)
                t_out.append(k * g.dt)
                w_out.append(w_A + self._w[self._inside])
                v_out.append(v_A + self._v[self._inside])
                x_out.append(x)
        self._next = max(self._next, last + 1)
        M = tr.M
        return Frames(np.array(t_out), np.array(w_out).reshape(-1, M),
                      np.array(v_out).reshape(-1, M), np.array(x_out))
