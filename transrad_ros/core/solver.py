"""The sequential solver: linear intervals joined at restarts (Sect. 2.2, Fig. 4).

A :class:`Simulation` holds the track and the state of the run. ``advance`` solves linear
intervals up to a time; each restart (an artificial event here; nonlinear events and
velocity changes later) takes the state (w, w_dot) as the next interval's initial condition
and rebuilds the boundary forcing from the free-field history at both ends.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .interval import Coefficients, Interval, solve_interval
from .params import Params
from .track import Track


@dataclass
class EndHistory:
    """Free-field traces w^f, dw^f/dx at one end on the global output grid."""

    t: list = field(default_factory=list)
    f: list = field(default_factory=list)
    fx: list = field(default_factory=list)

    def arrays(self):
        return (np.concatenate(self.t), np.concatenate(self.f), np.concatenate(self.fx))


@dataclass
class Frames:
    """New output samples: t [s] (K,), w and w_dot [m, m/s] (K, M), load position [m] (K,)."""

    t: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    x_load: np.ndarray


@dataclass
class Result:
    """Output of a run on the uniform grid t = k dt: x [m], t [s], w [m] (time x node)."""

    x: np.ndarray
    t: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    x_load: np.ndarray
    restarts: list


class Simulation:
    """A run of one case, advanced in time interval by interval."""

    def __init__(self, params: Params, track: Track | None = None):
        self.track = track or Track(params)
        tr = self.track
        self.v = tr.v
        self.x0 = 0.0                       # load at x = 0 at t = 0 (entry)
        self.T = 0.0
        self.w, self.w_dot = tr.initial_state(self.x0)
        self.w_ddot = np.zeros(tr.M)         # only shapes the spectrum's decay (Eq. 29)
        self.coef = Coefficients(k=tr.k['A'].copy(), c=tr.c.copy(), R_h=np.zeros(tr.M))
        self.history = [EndHistory(), EndHistory()]
        self.k_next = 0                     # next global grid index to output
        self.restarts: list[float] = []
        self.events: list = []               # nonlinear events (none on a linear track)
        self.w_pl = np.zeros(tr.M)           # plastic deformation [m] (<= 0)
        self.branch = np.zeros(tr.M, dtype=np.int8)   # foundation branch per node, 0 = A
        self._frames_t, self._frames_w, self._frames_v = [], [], []
        self._returned = 0                  # chunks already handed out by advance()
        self.interval = self._solve()

    def load_position(self, t):
        return self.x0 + self.v * np.asarray(t)

    # -- one interval ------------------------------------------------------------------
    def _solve(self) -> Interval:
        tr = self.track
        xT = float(self.load_position(self.T))
        r = []
        for i, end in enumerate(tr.ends):
            ri = end.eigen_forcing(xT)
            if self.T > 0:
                ri = ri + self._history_forcing(i, end)
            r.append(ri)
        return solve_interval(tr, self.T, self.w, self.w_dot, self.w_ddot, xT, self.v,
                              self.coef, *r)

    def _end_values(self, i, w, v, t):
        """Free field and its rate at end i from nodal (w, w_dot) at times t."""
        tr = self.track
        end = tr.ends[i]
        node = 0 if i == 0 else -1
        slope_w = tr.end_slopes(w)[i]
        slope_v = tr.end_slopes(v)[i]
        xi = end.x_end - self.load_position(t)
        ref = end.reference
        f = w[..., node] - ref(xi, 0)
        fx = slope_w - ref(xi, 1)
        df = v[..., node] - ref.velocity(xi)
        dfx = slope_v + self.v * ref(xi, 2)
        return f, fx, df, dfx

    def _history_forcing(self, i, end):
        t, f, fx = self.history[i].arrays()
        keep = t < self.T
        fT, fxT, dfT, dfxT = self._end_values(i, self.w[None], self.w_dot[None],
                                              np.array([self.T]))
        return end.history_forcing(self.T, t[keep], f[keep], fx[keep], float(fT[0]),
                                   float(fxT[0]), float(dfT[0]), float(dfxT[0]))

    # -- stepping ------------------------------------------------------------------------
    def _emit(self, stop: float) -> None:
        """Sample the current interval on the global grid in [T, stop) and record it."""
        g = self.track.grid
        k_end = int(np.ceil(stop / g.dt - 1e-9))
        count = k_end - self.k_next
        if count <= 0:
            return
        w, v = self.interval.sample(self.track, self.k_next, count)
        t = (self.k_next + np.arange(count)) * g.dt
        self._frames_t.append(t)
        self._frames_w.append(w)
        self._frames_v.append(v)
        for i in (0, 1):
            f, fx, _, _ = self._end_values(i, w, v, t)
            h = self.history[i]
            h.t.append(t)
            h.f.append(f)
            h.fx.append(fx)
        self.k_next = k_end

    def restart_time(self, t: float) -> float:
        """The restart time nearest t at which the load is on a node or midway between two.

        The point load acts on each node as an impulse when it passes (Eq. 25). A restart
        cuts the band-limited response to the impulses next to it; at these load positions
        the cut parts cancel in pairs, elsewhere the error near the load grows 2.5-fold
        (homogeneous track, 6 restarts: 7.1e-6 m against 1.9e-5 m). The shift is at most
        dx / (4 v), 32 us at 0.95 c_min and dx = 0.05 m.
        """
        half = 0.5 * self.track.dx
        x = float(self.load_position(t))
        if not 0.0 <= x <= self.track.L:
            return t
        t_snap = (round(x / half) * half - self.x0) / self.v
        return t_snap if t_snap > self.T else t_snap + half / self.v

    def restart(self, t: float) -> None:
        """End the current interval near t (see :meth:`restart_time`) and start a new one."""
        t = self.restart_time(t)
        self._emit(t)
        h = 0.25 / self.track.params.numerics.f_max
        w, v = self.interval.state_at(self.track, np.array([t - h, t]))
        self.w, self.w_dot = w[1], v[1]
        self.w_ddot = (v[1] - v[0]) / h
        self.T = t
        self.restarts.append(t)
        self.interval = self._solve()

    @property
    def done(self) -> bool:
        """The passage is over: the load is numerics.tail metres past x = L."""
        return self.k_next * self.track.grid.dt > self.track.duration

    def advance(self, t: float) -> Frames:
        """Solve up to time t (capped at the passage's end) and return the new samples."""
        self._emit(min(t, self.track.duration) + 1e-12)
        chunks = slice(self._returned, len(self._frames_t))
        self._returned = len(self._frames_t)
        if chunks.start == chunks.stop:
            M = self.track.M
            return Frames(np.zeros(0), np.zeros((0, M)), np.zeros((0, M)), np.zeros(0))
        t_new = np.concatenate(self._frames_t[chunks])
        return Frames(t_new, np.concatenate(self._frames_w[chunks]),
                      np.concatenate(self._frames_v[chunks]), self.load_position(t_new))

    def run(self, t_end: float | None = None, restarts=()) -> Result:
        """Advance to t_end (default: the case's duration) with restarts at given times."""
        t_end = self.track.duration if t_end is None else t_end
        for tr_ in sorted(restarts):
            if self.T < tr_ < t_end:
                self.restart(tr_)
        self._emit(t_end + 0.5 * self.track.grid.dt)
        t = np.concatenate(self._frames_t)
        return Result(x=self.track.x, t=t, w=np.concatenate(self._frames_w),
                      w_dot=np.concatenate(self._frames_v), x_load=self.load_position(t),
                      restarts=list(self.restarts))
