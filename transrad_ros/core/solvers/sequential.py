"""The sequential solver: linear intervals joined at restarts (Sect. 2.2, Fig. 4).

A :class:`Simulation` holds the track, the foundation state and the state of the run.
``advance`` solves linear intervals up to a time. Within an interval the time-domain
solution is scanned for nonlinear events (a node's settlement crossing a threshold of its
branch, or the peak of a node on B); the first one is located between samples, the
interval ends there, the foundation switches branch and a new interval starts from the
state (w, w_dot) (Eqs. 17-27). Forced restarts ("artificial events", Sect. 4.1) work the
same way without switching. Each restart rebuilds the boundary forcing from the free-field
history at both ends.
"""
from __future__ import annotations

from collections import Counter
import copy
import time

import numpy as np

from scipy.optimize import brentq

from ..model import law
from ..linear.boundary import TraceTransform
from ..model.eigenfield import Eigenfield
from ..linear.interval import Coefficients, Interval, solve_interval
from ..model.params import Params
from .contract import Frames, Solver
from .events import (EDGE_NODES, Event, machine_memory, NumericalInstability,
                     yielded_at_boundary)
from ..linear.track import Track

CHUNK, MAX_CHUNK = 2, 4096  # samples scanned for events at once: after a restart, at most
EVENT_XTOL = 1e-9       # [s] tolerance of an event's location
END_JUMP_MAX = 0.02     # w_dot jump at an end node across a restart, of the largest |w_dot|
LOAD_NEAR = 1.0         # [m] and 2 bending wavelengths at f_max: the load's cut impulses' reach
H_ACCELERATION = 0.1    # the step of w_ddot0's central difference, in band-limit periods
RECENT_MEMORY_SHARE = 0.25  # of the machine's memory the intervals looked back at may hold
CHATTER = 8             # changes of branch of one node within one look-back that are chatter


class Simulation(Solver):
    """A run of one case, advanced in time interval by interval."""

    restartable = True

    def __init__(self, params: Params, track: Track | None = None,
                 foundation: law.Foundation | None = None, first: Interval | None = None):
        """Set up a passage of the load; ``foundation`` is the state a previous passage left.

        Pass the previous passage's ``track`` too: it is the same case, and its factorised
        operators are reused. ``first`` is the first interval if it is solved already (for
        this case, track and foundation, from ``Track.t_start``): it is taken as it is, its
        arrays not written to (an elastic run's, :class:`~.elastic.ElasticRun`).
        """
        self.track = track or Track(params)
        tr = self.track
        self.v = tr.v
        self.x0 = 0.0                       # load at x = 0 at t = 0 (entry)
        self.T = tr.t_start                 # < 0: the load starts in the left domain
        self.w, self.w_dot = tr.initial_state(float(self.load_position(self.T)))
        self.w_ddot = np.zeros(tr.M)         # only shapes the spectrum's decay (Eq. 29)
        fnd = params.foundation
        self.foundation = (copy.deepcopy(foundation) if foundation is not None else
                           tr.virgin_foundation(fnd.switch_ratio))
        self.plastic = fnd.plastic
        self.coef = self._coefficients()
        self.coefficient_log = [(self.T, self.coef)]   # (from time, foundation law) pairs
        self.history = [TraceTransform(tr.grid.s, tr.grid.dt, 2) for _ in (0, 1)]
        # each semi-infinite domain's reference: the train's field, its leading axle's x at 0
        self.references = [(tr.train_field(end.reference), self.x0) for end in tr.ends]
        # next global grid index to solve; the lead-in (t < 0) feeds the boundary history only
        self.k_start = self.k_next = int(np.ceil(self.T / tr.grid.dt - 1e-9))
        self.restarts: list[float] = []
        self.events: list[Event] = []
        self._frames_t, self._frames_w, self._frames_v, self._frames_x = [], [], [], []
        self._last_t, self._last_w_dot = self.T, self.w_dot
        self._w_dot_max = np.abs(self.w_dot).max()      # the largest |w_dot| output so far
        self._recent: list[Interval] = []      # earlier intervals a restart may reach
        self._switches: list[tuple] = []        # (t, node) of the changes within a look-back
        if first is not None and first.T != self.T:
            raise ValueError(f'the first interval starts at {first.T} s, not at {self.T} s')
        started = time.perf_counter()
        self.interval = self._solve() if first is None else first
        # [s] what the first interval took to solve (None if given): each restart's part
        self.interval_s = None if first is not None else time.perf_counter() - started

    def _coefficients(self) -> Coefficients:
        k, c, R_h = self.foundation.coefficients()
        return Coefficients(k=k, c=c, R_h=R_h)

    def load_position(self, t):
        return self.x0 + self.v * np.asarray(t)

    # -- one interval ------------------------------------------------------------------
    def _solve(self) -> Interval:
        tr = self.track
        xT = float(self.load_position(self.T))
        r = []
        for i, end in enumerate(tr.ends):
            ref, x0 = self.references[i]
            ri = end.eigen_forcing(x0 + ref.v * self.T, ref)
            if self.T > self.track.t_start:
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
        ref, x0 = self.references[i]
        xi = end.x_end - (x0 + ref.v * np.asarray(t))
        f = w[..., node] - ref(xi, 0)
        fx = slope_w - ref(xi, 1)
        df = v[..., node] - ref.velocity(xi)
        dfx = slope_v + ref.v * ref(xi, 2)
        return f, fx, df, dfx

    def _history_forcing(self, i, end):
        fT, fxT, dfT, dfxT = self._end_values(i, self.w[None], self.w_dot[None],
                                              np.array([self.T]))
        return end.history_forcing(self.T, self.history[i], float(fT[0]), float(fxT[0]),
                                   float(dfT[0]), float(dfxT[0]))

    # -- stepping ------------------------------------------------------------------------
    def _emit(self, stop: float) -> None:
        """Advance through [T, stop): sample on the global grid, restarting at events."""
        g = self.track.grid
        k_stop = self._index(stop)
        chunk = CHUNK
        while True:
            # in growing chunks: an event ends the interval, the samples after it are wasted
            k_end = min(k_stop, self.k_next + chunk) if self.plastic else k_stop
            chunk = min(2 * chunk, MAX_CHUNK)
            count = k_end - self.k_next
            if count <= 0:
                return
            w, v = self.interval.sample(self.track, self.k_next, count)
            t = (self.k_next + np.arange(count)) * g.dt
            event = self._first_event(t, w, v) if self.plastic else None
            if event is None:
                self._commit(t, w, v, k_end)
                if k_end == k_stop:
                    return
                continue
            t_e, u_peak = event
            # past the located root by its tolerance, so that the switch sees the crossing even
            # where no snapping delays the restart (load outside [0, L]); measured: 5 to 7
            # restarts without any branch change per passage before, each a w_dot jump
            t_r = self.restart_time(t_e + 2 * EVENT_XTOL, after=True)
            chunk = CHUNK
            k_r = int(np.ceil(t_r / g.dt))
            if k_r > k_end:
                # every sample before the restart is this interval's, also past the chunk
                # where the snap (up to dx / (2 v)) outlasts it: the next interval's transform
                # stands for nothing before its start, and these samples enter the output, the
                # event scan and the boundary histories (tests/test_nonlinear.py)
                count = k_r - self.k_next
                w, v = self.interval.sample(self.track, self.k_next, count)
                t = (self.k_next + np.arange(count)) * g.dt
            keep = t < t_r
            self._commit(t[keep], w[keep], v[keep], self.k_next + int(keep.sum()))
            self._restart_here(t_r, u_peak)

    def _commit(self, t, w, v, k_end) -> None:
        out = t >= 0.0
        if out.any():
            self._frames_t.append(t[out])
            self._frames_w.append(w[out])
            self._frames_v.append(v[out])
            self._frames_x.append(self.load_position(t[out]))
        if t.size:
            for i in (0, 1):
                f, fx, _, _ = self._end_values(i, w, v, t)
                self.history[i].add(t, np.stack([f, fx], axis=-1))
        self.k_next = k_end
        if t.size:
            self._last_t, self._last_w_dot = t[-1], v[-1]
            self._w_dot_max = max(self._w_dot_max, np.abs(v).max())

    # -- nonlinear events ------------------------------------------------------------------
    def _first_event(self, t, w, v):
        """Earliest branch change within the samples, located between them, or None.

        Returns (t_event, u_peak) with u_peak the located peak settlement of nodes on B.
        """
        fnd = self.foundation
        u, u_dot = -w, -v
        lower, upper = fnd.bounds()
        # the sample before the chunk: the last one committed, or the (switched) state at T
        prev_ud = np.vstack([-self._last_w_dot[None], u_dot[:-1]])
        on_b = fnd.branch == law.B
        crossed = (u > upper) | (u < lower) | (on_b & (u_dot < 0) & (prev_ud >= 0))
        rows = np.flatnonzero(crossed.any(axis=1))
        if rows.size == 0:
            return None
        k = rows[0]
        t0 = t[k - 1] if k > 0 else self._last_t
        nodes = np.flatnonzero(crossed[k])
        times = []
        peaks = np.full(fnd.branch.size, np.nan)
        for n in nodes:
            if on_b[n] and u_dot[k, n] < 0 and prev_ud[k, n] >= 0:
                f = self._node_fn(n, 'v')                     # peak: u_dot = 0
            else:
                bound = upper[n] if u[k, n] > upper[n] else lower[n]
                f = self._node_fn(n, 'w', offset=bound)       # u = bound
            lo, hi = t0, t[k]
            try:
                te = brentq(f, lo, hi, xtol=EVENT_XTOL) if lo < hi else hi
            except ValueError:           # no sign change between the samples: take the sample
                te = hi
            times.append(te)
            if on_b[n]:
                peaks[n] = self._node_fn(n, 'w')(te)
        return min(times), peaks

    def _node_fn(self, n, kind, offset=0.0):
        """Settlement (kind 'w') minus offset, or settlement rate ('v'), of node n at time t.

        The function holds node n's spectrum (a copy) and never the interval: brentq wraps
        it in a closure that refers to itself, which only the cyclic collector frees, so
        that an interval held there would keep its spectra (M x n each, 22 MB at dx 0.1 m,
        3000 Hz) alive after the restart: 18 GB within minutes for a car.
        """
        iv, grid = self.interval, self.track.grid
        spectrum = iv.W[:, [n]] if kind == 'w' else iv.V[:, [n]]
        a0, a1, a2 = (iv.w0[n], iv.v0[n], iv.a0[n]) if kind == 'w' else (iv.v0[n], iv.a0[n], 0.0)
        start = iv.T

        def fn(t):
            tl = np.array([t - start])
            if abs(tl[0]) < 1e-12:       # the transform gives the mean of the jump there
                return -a0 - offset
            Ia, Ib, Ic = grid.correction(tl)
            value = grid.inverse_at(spectrum, tl)[0, 0] + Ia[0] * a0 + Ib[0] * a1 + Ic[0] * a2
            return -value - offset
        return fn

    def _restart_here(self, t: float, u_peak=None) -> None:
        """Restart at t: state from the current interval, switch branches, solve anew."""
        old = self.interval
        w, v = self.interval.state_at(self.track, np.array([t]))
        h = H_ACCELERATION / self.track.params.band_limit()
        # w_ddot0 (Eq. 29) as the velocity's central difference over t -+ h: ahead from the
        # current interval, behind from the interval that held the solution at t - h (each
        # interval's transform stands for nothing before its start). The branch change at t
        # leaves the acceleration continuous: the law's force is. Keeping a young interval's
        # own w_ddot0 instead moved A_pl by 2 % when events came closer than h; differencing
        # one interval across its start made clustered events feed each other's errors.
        earlier = [iv for iv in (self._recent + [self.interval]) if iv.T <= t - h]
        if earlier:
            _, v_back = earlier[-1].state_at(self.track, np.array([t - h]))
            _, v_ahead = self.interval.state_at(self.track, np.array([t + h]))
            self.w_ddot = (v_ahead[0] - v_back[0]) / (2 * h)
        self.interval.drop_samples()            # from here on it is only looked back at
        self._recent = [iv for iv in self._recent + [self.interval] if iv.T > t - h
                        or iv is (earlier[-1] if earlier else None)]
        self._check_clustering(t, h)
        self.w, self.w_dot = w[-1], v[-1]
        self.T = t
        self.restarts.append(t)
        if self.plastic:
            peaks = None if u_peak is None else np.where(np.isnan(u_peak), -self.w, u_peak)
            changes = self.foundation.switch_branches(-self.w, -self.w_dot, peaks)
            if changes:
                self.events.append(Event(t=t, nodes=sorted({c[0] for c in changes}),
                                         changes=changes))
                self._check_edges()
                self._check_chattering(t, h, changes)
            self.coef = self._coefficients()
            self.coefficient_log.append((t, self.coef))
        self._last_t, self._last_w_dot = self.T, self.w_dot
        self.interval = self._solve()
        self._check_continuity(old, t)

    def _check_clustering(self, t: float, h: float) -> None:
        """Refuse restarts that cluster until their intervals would fill the memory.

        A restart looks back h (its w_ddot0) into every interval started since; events that
        chatter (a node at a peak of B switching to C and back, 2 EVENT_XTOL apart: the car
        at dx 0.1 m, 2000 Hz restarted 123 times within h = 50 us at one node) each leave one,
        its spectra M x n_f twice (28 MB there). Left to run, such a burst filled 24 GB within
        one slice of 2 ms; this refuses it, in one line, once the intervals held pass
        RECENT_MEMORY_SHARE of the machine's memory.
        """
        held = sum(iv.W.nbytes + iv.V.nbytes for iv in self._recent)
        have = machine_memory()
        if held > RECENT_MEMORY_SHARE * have:
            last = self.events[-1].moves if self.events else 'none'
            raise NumericalInstability(
                f'restarts cluster: {len(self._recent)} within {h * 1e6:.0f} us before t = '
                f'{t:.6f} s (the last event: {last}) hold {held / 1e9:.1f} GB, over '
                f'{RECENT_MEMORY_SHARE:.0%} of this machine\'s {have / 1e9:.0f} GB: events '
                'that chatter, which the sequential method follows one restart at a time; '
                'use numerics.method=auto')

    def _check_chattering(self, t: float, h: float, changes: list) -> None:
        """Refuse a node that changes branch more than CHATTER times within one look-back h.

        The first sign of events that chatter: at the peak of a node on B the law switches
        it to C, the restart's state takes it back to B, and so on, restarts EVENT_XTOL
        apart (the car at dx 0.1 m, 2000 Hz: 123 restarts within h = 50 us at one node).
        Motion band-limited to f_max cannot turn a node that often within h = 0.1 / f_max.
        """
        self._switches = [(s, n) for s, n in self._switches if s > t - h]
        self._switches += [(t, c[0]) for c in changes]
        node, count = Counter(n for _, n in self._switches).most_common(1)[0]
        if count > CHATTER:
            raise NumericalInstability(
                f'restarts chatter: node {node} (x = {self.track.x[node]:.2f} m) changed '
                f'branch {count} times within {h * 1e6:.0f} us before t = {t:.6f} s (the last '
                f'event: {self.events[-1].moves}), which the sequential method follows one '
                'restart at a time; use numerics.method=auto')

    def _check_continuity(self, old: Interval, t: float) -> None:
        """Refuse a restart after which w_dot at an end node jumps by END_JUMP_MAX or more.

        Across a restart the new interval continues the old one; beyond the reach of the
        load's impulses that the restart cuts (LOAD_NEAR, or two bending wavelengths at f_max,
        whichever is longer) the velocity is continuous to a fraction of a percent. At the
        ends the boundary forcing is rebuilt from the free field's history; if that history
        does not stand for an outgoing field, the ends jump at every restart and the jumps
        feed the next restart's history: the free field grows with no source. Measured, of
        max |w_dot|: at most 0.22 % at the ends in sound runs (Fig. 8's case at dx 0.1 m,
        500 Hz; 0.12 % at 1.05 c_min, cubic load, dx 0.2 m, 2000 Hz); up to 97 % in the
        latter where samples before an interval's start entered the history.
        """
        M = self.track.M
        nodes = np.r_[0:4, M - 4:M]
        f_max = self.track.params.band_limit()
        wavelength = 2 * np.pi / (self.track.rho * (2 * np.pi * f_max) ** 2) ** 0.25
        near = max(LOAD_NEAR, 2 * wavelength)
        nodes = nodes[np.abs(self.track.x[nodes] - self.load_position(t)) > near]
        if nodes.size == 0:
            return
        probe = np.array([t + 1e-7])                     # the limit from above
        jump = np.abs(self.interval.state_at(self.track, probe, nodes)[1]
                      - old.state_at(self.track, probe, nodes)[1])[0]
        if jump.max() >= END_JUMP_MAX * self._w_dot_max:
            side = 'left' if nodes[jump.argmax()] < 4 else 'right'
            raise NumericalInstability(
                f'the restart at t = {t:.6f} s made w_dot jump by {jump.max():.3g} m/s at the '
                f'{side} end ({100 * jump.max() / self._w_dot_max:.1f} % of the largest '
                f'|w_dot|): the boundary forcing no longer continues the free field, which '
                'would grow with no source; the run is numerically unstable')

    def _check_edges(self) -> None:
        b = self.foundation.branch
        edge = np.r_[b[:EDGE_NODES], b[-EDGE_NODES:]]
        if np.any(edge != law.A):
            bad = np.flatnonzero(b != law.A)
            raise yielded_at_boundary(self.track.x[bad], self.track.L)

    def restart_time(self, t: float, after: bool = False) -> float:
        """Return the restart time nearest t at which the load is on a node or mid-cell.

        The point load acts on each node as an impulse when it passes (Eq. 25). A restart
        cuts the band-limited response to the impulses next to it; at these load positions
        the cut parts cancel in pairs, elsewhere the error near the load grows 2.5-fold
        (homogeneous track, 6 restarts: 7.1e-6 m against 1.9e-5 m). The shift is at most
        dx / (4 v), 32 us at 0.95 c_min and dx = 0.05 m; ``after`` takes the next such time
        instead (for events: the switch must not precede the crossing), at most dx / (2 v).
        """
        half = 0.5 * self.track.dx
        x = float(self.load_position(t))
        if not 0.0 <= x <= self.track.L:
            return t
        steps = np.ceil(x / half - 1e-9) if after else round(x / half)
        t_snap = (steps * half - self.x0) / self.v
        return t_snap if t_snap > self.T else t_snap + half / self.v

    def restart(self, t: float) -> None:
        """End the current interval near t (see :meth:`restart_time`) and start a new one."""
        t = self.restart_time(t)
        self._emit(t)
        if t > self.T:                       # an event may have restarted past t already
            self._restart_here(t)

    def set_velocity(self, t: float, v: float) -> bool:
        """Change the load's velocity at (about) time t: a restart point (Sect. 2.2).

        The left domain keeps its reference eigenfield (the one it was initialised with,
        still a solution there). The right domain's reference becomes the eigenfield of the
        new velocity on the load's new trajectory, which is a valid reference while the load
        has not reached x = L; its free-field history is corrected by the difference of the
        two references. Once the load is past L the change is not followed (returns False),
        nor while a train's last axle is still left of x = 0, where the left domain's
        reference carries it on the old trajectory. A speed too slow for the grid
        (:meth:`Track.check_speed`) is refused.
        """
        self.track.check_speed(v)
        t = self.restart_time(t)
        x_t = float(self.load_position(t))
        if x_t >= self.track.L or x_t < self.track.offsets[-1] or t >= self.track.duration:
            return False
        self._emit(t)
        if t <= self.T:                      # an event restarted past t already
            t = self.T
        x_t = float(self.load_position(t))
        self.x0, self.v = x_t - v * t, v
        end = self.track.ends[1]
        old = self.references[1]
        new = (self.track.train_field(Eigenfield(end.rho, end.c, end.k_d, self.track.F0, v)),
               self.x0)
        past = np.arange(self.k_start, self.k_next) * self.track.grid.dt
        if past.size:
            xi_old = end.x_end - (old[1] + old[0].v * past)
            xi_new = end.x_end - (new[1] + new[0].v * past)
            delta = np.stack([old[0](xi_old, 0) - new[0](xi_new, 0),
                              old[0](xi_old, 1) - new[0](xi_new, 1)], axis=-1)
            self.history[1].shift(past, delta)
        self.references[1] = new
        self._restart_here(t)
        return True

    @property
    def done(self) -> bool:
        """The passage is over: the load is numerics.tail metres past x = L."""
        return self.k_next * self.track.grid.dt > self.track.duration

    @property
    def t_next(self) -> float:
        """The time [s] of the next frame to solve (0 before any: t < 0 is the lead-in)."""
        return max(self.k_next, 0) * self.track.grid.dt

    def _index(self, stop: float) -> int:
        """Return the first global sample index at or past time ``stop``."""
        return int(np.ceil(stop / self.track.grid.dt - 1e-9))

    def _advance_stop(self, t: float) -> float:
        """Return where :meth:`advance` to t stops sampling (see there)."""
        return min(t, self.track.duration + 0.5 * self.track.grid.dt) + 1e-12

    def samples_until(self, t: float) -> int:
        """Return the global sample index up to which (exclusive) ``advance(t)`` samples."""
        return self._index(self._advance_stop(t))

    def advance(self, t: float, stride: int = 1, rates: str = 'all') -> Frames:
        """Solve up to time t (capped at the passage's end) and return the new samples.

        With ``stride``, only the samples of global grid index k with k % stride == 0.
        ``rates`` is :meth:`.Superposition.advance`'s; w_dot here is everywhere anyway. The
        cap is half a step past the duration: the last sample is the one nearest it.
        """
        self._emit(self._advance_stop(t))
        if not self._frames_t:
            M = self.track.M
            return Frames(np.zeros(0), np.zeros((0, M)), np.zeros((0, M)), np.zeros(0))
        t_new = np.concatenate(self._frames_t)
        keep = np.rint(t_new / self.track.grid.dt).astype(int) % stride == 0
        frames = Frames(t_new[keep], np.concatenate(self._frames_w)[keep],
                        np.concatenate(self._frames_v)[keep], np.concatenate(self._frames_x)[keep])
        self._frames_t, self._frames_w, self._frames_v, self._frames_x = [], [], [], []
        return frames
