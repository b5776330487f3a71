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
(w_A, w_A_t). Every node of [0, L] follows the law after each step (law.Foundation): a step
whose end leaves a branch is solved again on the branches the law switches it to from the
step's start, until they reproduce themselves (at most ``TRIES`` solves, as the superposition
solver settles its steps), a peak on B located on the cubic Hermite interpolant of the step.
Each step's end state then belongs to its branches, and A_pl converges at second order in h;
no candidate set is chosen, none can be missed. Outside [0, L] the grid goes on
``EXTENSION`` metres with the end nodes' foundation, the outer ``SPONGE`` metres of it damped
up to ``SPONGE_GAIN`` times the track's, rising as the fourth power of the depth into it, so
that w_c leaves without reflection. A step costs one banded solve of the extended grid; a
change of branch refactors only the rows it reaches (banded.refactor) and solves the step
again for the change on the rows near it, whatever the train: memory and time per simulated
second are linear in the domain's length and independent of the axles. The steps of the
frames an advance covers run compiled, in one call (stepping_kernels.frames).
"""
from __future__ import annotations

import copy

import numpy as np

from ..linear import banded
from ..linear.stencil import CENTRAL_D4
from ..linear.track import Track
from ..model import law
from ..model.params import Params
from . import stepping_kernels as kernels
from .contract import Frames, Solver
from .events import EDGE_NODES, Event, yielded_at_boundary
from .kept import Kept, kept_for
from .zone import TOLERANCE
from .zone_kernels import ITERATIONS, ZoneFoundation, coefficients

EXTENSION, SPONGE = 10.0, 9.0       # [m] of grid past each end; the absorbing part of it
SPONGE_GAIN = 100.0                 # damping at the outer end over the track's
SUBSTEPS = 16                       # steps per output step unless numerics.substeps says
TRIES = ITERATIONS                  # solves of a step while its branches settle, at most
BATCH = 64                          # frames of events (one a step) the kernel's log holds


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
        self.foundation = fd = (copy.deepcopy(foundation) if foundation is not None else
                                tr.virgin_foundation(fnd.switch_ratio))
        self.plastic = fnd.plastic
        self.substeps = params.numerics.substeps or SUBSTEPS
        self.h = h = tr.grid.dt / self.substeps
        self.events: list[Event] = []
        self._next = 0                  # the next frame's index on the grid t = k dt
        self._feed = {}                 # elastic samples by index, from the run or advanced
        n = int(round(EXTENSION / tr.dx))
        self._inside = slice(n, n + tr.M)
        x = np.arange(-n, tr.M + n) * tr.dx
        outer = np.clip(np.maximum(x[0] + SPONGE - x, x - x[-1] + SPONGE) / SPONGE, 0.0, None)

        def extended(a):
            return np.r_[np.full(n, a[0]), a, np.full(n, a[-1])]
        k_A = extended(tr.k['A'])
        c_A = extended(tr.c) * (1.0 + SPONGE_GAIN * outer ** 4)
        # the compiled frame works on the foundation's arrays in place
        self._zone = ZoneFoundation(fd.branch, fd.u_m, fd.R_m, *(fd.k[b] for b in 'ABCD'),
                                    fd.c, float(fd.c_S), float(fd.u_el),
                                    float(fd.switch_ratio), tr.k['A'], tr.c)
        self._branches = kernels.Branches(*coefficients(self._zone), fd.branch.copy(),
                                          fd.u_m.copy(), fd.R_m.copy())
        dk, dc = (np.r_[np.zeros(n), d, np.zeros(n)] for d in self._branches[:2])
        d4 = CENTRAL_D4[4:] / tr.dx ** 4         # D4's diagonal and off-diagonals
        rho = tr.sc.rho
        diagonal = kernels.step_diagonal(d4[0], k_A, c_A, dk, dc, rho, h)
        self._matrix = kernels.StepMatrix(diagonal, banded.factor(diagonal, d4), d4, k_A,
                                          c_A, n, kernels.reach(diagonal, d4))
        self._state = kernels.Correction(*(np.zeros(x.size) for _ in range(3)))
        self._active = bool(np.any(self._branches.dk) or np.any(self._branches.dc)
                            or np.any(self._branches.R_h))    # w_c is zero until then
        self._scale = TOLERANCE * float(np.max(tr.k['A'])) * fd.u_el
        self._work = kernels.workspace(tr.M, x.size, fd.branch.dtype)
        self._changes = np.zeros((8 * tr.M * self.substeps, 3), dtype=np.int64)
        self._log = np.zeros((BATCH * self.substeps, 4), dtype=np.int64)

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
    def _step_frames(self, k: int, w: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Step w_c from frame k over the elastic samples w, v (F + 1, M) from frame k on.

        Returns w_c and its rate at the track's nodes after each frame (2, F, M), and logs
        the events (stepping_kernels.frames). At k = 0 w_c is at rest, its acceleration
        that of its forcing (a foundation left off branch A by an earlier passage).
        """
        inside, (dk, dc, R_h) = self._inside, self._branches[:3]
        if k == 0:
            self._state.a[inside] = (dk * w[0] + dc * v[0] + R_h) / self.track.sc.rho
        count = w.shape[0] - 1
        out = np.empty((2, count, self.track.M))
        done = 0
        while done < count:
            stepped, found, at_end = self._kernel(w[done:], v[done:], out[:, done:])
            self._log_events(k + done, found)
            done += stepped
            if at_end:
                branch = self.foundation.branch
                raise yielded_at_boundary(self.track.x[np.flatnonzero(branch != law.A)],
                                          self.track.L)
        return out

    def _kernel(self, w: np.ndarray, v: np.ndarray, out: np.ndarray) -> tuple[int, int, bool]:
        """Step w_c over the frames of w, v (F + 1, M) into ``out`` (2, F, M), in one call.

        The kernel may stop short (stepping_kernels.frames); returns (frames stepped, events
        logged, whether the foundation has left branch A near an end).
        """
        self._active, stepped, found, at_end = kernels.frames(
            w, v, self.track.grid.dt, self.substeps, self.track.sc.rho, self._scale,
            self._active, self.plastic, TRIES, self._state, self._matrix, self._branches,
            self._zone, self._work, self._changes, self._log, EDGE_NODES, out[0], out[1])
        return stepped, found, at_end

    def look_ahead(self) -> None:
        """Load the compiled kernel now, not in the first frames' time.

        From numba's cache, or compiled: a call over no frames, which changes nothing.
        """
        w = np.zeros((1, self.track.M))
        self._kernel(w, w, np.empty((2, 0, self.track.M)))

    def _log_events(self, k: int, found: int) -> None:
        """Append the kernel's ``found`` events from frame k on to :attr:`events`."""
        if not found:
            return
        log = self._log[:found]
        changes = list(map(tuple, self._changes[:log[-1, 2] + log[-1, 3]].tolist()))
        t = (k + log[:, 0] + (log[:, 1] + 1) / self.substeps) * self.track.grid.dt
        for t_e, row, count in zip(t.tolist(), log[:, 2].tolist(), log[:, 3].tolist()):
            rows = changes[row:row + count]
            nodes = [rows[0][0]] if count == 1 else sorted({r[0] for r in rows})
            self.events.append(Event(t_e, nodes, rows))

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
        g, M = self.track.grid, self.track.M
        last = self.elastic.samples_until(t) - 1     # the frames the other solvers give
        first = self._next
        k0 = max(first - 1, 0)                       # w_c stands at frame k0
        index = np.arange(k0, last + 1)
        if index.size == 0:
            return Frames(np.zeros(0), np.zeros((0, M)), np.zeros((0, M)), np.zeros(0))
        run = self._samples
        if run is not None and last < run.t.size:          # the run's samples, as they are
            w_A, v_A, x = (a[k0:last + 1] for a in (run.w, run.w_dot, run.x_load))
        else:
            samples = [self._elastic(k) for k in index]
            w_A, v_A, x = (np.array([s[i] for s in samples]) for i in range(3))
        w_c = np.empty((2, index.size, M))
        w_c[0, :1], w_c[1, :1] = self._state.w[self._inside], self._state.v[self._inside]
        if index.size > 1:
            w_c[:, 1:] = self._step_frames(k0, w_A, v_A)
        self._next = max(first, last + 1)
        keep = (index >= first) & (index % stride == 0)
        return Frames(index[keep] * g.dt, w_A[keep] + w_c[0, keep], v_A[keep] + w_c[1, keep],
                      x[keep])
