"""The superposition solver: the nonlinear track as the elastic one plus nodal corrections.

For a piecewise-linear foundation the displacement is exactly

    w = w_A + sum_j G_j * g_j,

with w_A the all-elastic track's response to the load (one linear Laplace interval per
speed, semi-infinite ends included: an :class:`~.elastic.ElasticResponse`), G_j the elastic
track's Green's functions (green.py, independent of the speed) and g_j the reaction
corrections of the nodes that leave branch A (zone.py). Only the candidate nodes Y are
stepped in time; the full field is assembled for the frames that are asked for.

Y holds the nodes whose elastic settlement comes within half the gap between the steady
state and u_el (settlement >= (u_steady + u_el) / 2, u_steady the train's peak steady-state
settlement on the soft side: u_el / q for a single axle of F0) with ``MARGIN`` metres on
either side, and the nodes that are already deformed or whose foundation differs from the
track's branch A (a foundation passed in); over a deformed foundation (a later passage) also
the set that the last passage given the same :class:`~.kept.Kept` grew to (``Kept.nodes``),
as a node that came near yielding over that foundation will again. The next passage over a
zone that yielded within Y so has the same Y, and finds its factors and weights ready
(green.py), and grows it mid-passage at most once. (A bogie's steady
state is 1.06 u_el / q at 0.95 c_min: the single axle's level put all 362 nodes of the soft
side in Y, 20 times slower.)
A node outside Y whose settlement reaches three quarters of the way to u_el in the frames
(``Superposition.limit``; above the level that chose Y, so that what stays near that level,
as a later passage's neighbours of the deformed zone do, does not grow Y) is added and the
zone solved again from t = 0 up to the frames being made (the frames given out before
stand); after a change of speed the passage is refused instead
(:meth:`Superposition._solved`). The zone steps ahead of the frames on a second thread,
window by window (threads.Lookahead).

What passages over one track share (G, the elastic runs, Y) is the :class:`~.kept.Kept` their
caller passes on (``kept``); a passage given none depends on no earlier one.

It is a :class:`~.contract.Solver`, as the sequential :class:`~.sequential.Simulation`:
``advance``, ``frames``, ``run``, ``set_velocity``, ``done``, ``foundation``, ``events``,
``coefficient_log``. A batch run is the stream of its frames (:meth:`~.contract.Solver.run`).
"""
from __future__ import annotations

import copy
import weakref

import numpy as np

from ..model import law
from ..linear.under_load import under_load_nodes
from .green import FIELD_DTYPE
from ..linear.interval import Coefficients
from ..model.params import Params
from .contract import Frames, Solver
from .events import machine_memory, ZoneExceeded, ZoneTooLarge
from .kept import Kept, kept_for
from ..linear.track import Track
from .threads import Lookahead, one_blas_thread
from .zone import BLOCK, ElasticPart, Zone

MARGIN = 1.0                # [m] of candidate nodes beyond those the elastic run selects
REGROWTH = 10               # re-solves with a grown Y for one call of advance, at most
WINDOW = 0.02               # [s] of frames assembled at once, with the hats up to its end
MEMORY_SHARE = 0.5          # of the machine's memory that a zone's Green's functions may take
LOOK_AHEAD = True           # while streaming, step the zone ahead on a second thread
AHEAD = 8                   # windows the zone may be stepped ahead of the frames, at most
SUBSTEPS = 2                # steps per output step unless numerics.substeps says


class Superposition(Solver):
    """A passage of the load solved by superposition on the elastic track (module doc)."""

    def __init__(self, params: Params, track: Track | None = None,
                 foundation: law.Foundation | None = None, kept: Kept | None = None):
        """Set up a passage; ``foundation`` is the state a previous passage left.

        ``kept`` is what the passages over ``track`` share (its track taken if ``track`` is
        None); None: a Kept of this passage's own.
        """
        self.kept = kept_for(params, track, kept)
        self.track = tr = self.kept.track
        self.params = params
        self.elastic = self.kept.elastic(params)
        self._envelope, self._samples, self._start = (self.elastic.envelope,
                                                      self.elastic.samples, self.elastic.start)
        self._next = 0              # the next sample advance() gives from self._samples
        fnd = params.foundation
        self.foundation = (copy.deepcopy(foundation) if foundation is not None else
                           tr.virgin_foundation(fnd.switch_ratio))
        self._initial = copy.deepcopy(self.foundation)
        self.plastic = fnd.plastic
        self.substeps = params.numerics.substeps or SUBSTEPS
        self.h = tr.grid.dt / self.substeps
        self._window = max(1, int(round(WINDOW / tr.grid.dt)))      # frames per window
        # the steps up to the last frame's sample (the first past the duration) and 2 more:
        # ceil(duration / h) fell short of it by up to a sample at substeps > 2
        self.steps = (int(np.ceil(tr.duration / tr.grid.dt)) + 2) * self.substeps
        self.level = (tr.u_steady + tr.u_el) / 2.0      # chosen into Y from the elastic run
        self.limit = (tr.u_steady + 3.0 * tr.u_el) / 4.0  # grows Y, reached off it
        self.green = self.kept.green()
        self._elastic_cache = None
        self._ahead = None          # the zone stepped ahead of the frames (Lookahead)
        self._given = None          # the zone's Checkpoint at the end of the frames given out
        self.zone = self._zone(self._candidates())
        self._speed_changed = False

    # -- set-up -----------------------------------------------------------------------------
    @property
    def v(self) -> float:
        """The load's current velocity [m/s]."""
        return self.elastic.v

    def _candidates(self, extra=()) -> np.ndarray:
        tr = self.track
        near = self._envelope >= self.level
        near[list(extra)] = True
        reach = int(np.ceil(MARGIN / tr.dx))
        chosen = np.zeros(tr.M, dtype=bool)
        for j in np.flatnonzero(near):
            chosen[max(0, j - reach):j + reach + 1] = True
        fnd = self.foundation
        deformed = (fnd.branch != law.A) | (fnd.R_m > 0)
        chosen |= deformed
        chosen |= (fnd.k['A'] != tr.k['A']) | (fnd.c != tr.c)
        if deformed.any():      # a later passage: Y as the last one with this Kept grew it
            chosen[self.kept.nodes] = True
        return np.flatnonzero(chosen) if self.plastic else np.zeros(0, dtype=int)

    def _elastic_part(self) -> ElasticPart:
        """Return the elastic interval that holds w_A now, at the zone's nodes.

        With one step per sample and before a change of speed, with the run's own samples
        there (:attr:`.ElasticResponse.samples`).
        """
        iv, nodes = self.elastic.interval, self._nodes
        if self._elastic_cache is None or self._elastic_cache[0] is not iv:
            steps, run = None, self._samples
            if run is not None and self.substeps == 1 and run.t.size > self.steps:
                steps = (run.w[:, nodes], run.w_dot[:, nodes])
            part = ElasticPart(T=iv.T, W=iv.W[:, nodes], V=iv.V[:, nodes], w0=iv.w0[nodes],
                               v0=iv.v0[nodes], a0=iv.a0[nodes], steps=steps)
            self._elastic_cache = (iv, part)
        return self._elastic_cache[1]

    @property
    def zone_nodes(self) -> np.ndarray:
        """The candidate nodes Y being stepped."""
        return self._nodes

    def _zone(self, nodes: np.ndarray) -> Zone:
        tr = self.track
        # G among Y, the columns while it and the exterior factors are made, the weights
        # (6 arrays of BLOCK lags): 11.6 GB for the car's Y 399 at 2000 Hz, 11.3 measured
        need = 16.0 * tr.grid.n * len(nodes) * (len(nodes) + tr.M) + 48.0 * BLOCK * len(nodes) ** 2
        have = machine_memory()
        if need > MEMORY_SHARE * have:
            x = tr.x[nodes]
            raise ZoneTooLarge(
                f'the candidate set holds {len(nodes)} nodes ({x.min():.1f}..{x.max():.1f} m): '
                f'its Green\'s functions at {tr.grid.n} frequencies need {need / 1e9:.1f} GB, '
                f'over {MEMORY_SHARE:.0%} of this machine\'s {have / 1e9:.0f} GB; use '
                'numerics.method=stepping (its memory does not grow with the zone)')
        self._nodes = np.asarray(nodes)
        self.kept.nodes = self._nodes
        # the corrections' field off Y at each frequency, Re over Im, rewritten by each
        # window (green.FIELD_DTYPE); zero at Y, whose frames take the zone's own values.
        # One buffer, its pages touched now: one per window cost their first touch, 3 ms
        self._spectra = np.empty((2 * tr.grid.n, tr.M), dtype=FIELD_DTYPE)
        self._spectra.fill(0.0)
        self._elastic_cache = None
        part = weakref.WeakMethod(self._elastic_part)   # the zone must not hold the passage:
        zone = Zone(self.track, self.green, self._nodes, self.foundation, self.h, self.steps,
                    lambda: part()())                   # a dropped one is freed at once
        # the zone steps from t = 0; the elastic run may start earlier (Track.t_start): the
        # corrections of a deformed foundation act from t = 0, when the load is lead metres
        # inside the left domain and the deformed nodes are at rest to its eigenfield's decay
        # (the first interval's state: a zone is only made before any change of speed)
        w0, v0 = self._start
        zone.start(w0[0, self._nodes], v0[0, self._nodes])
        self._given = zone.checkpoint()     # nothing given out yet: the start, to go back to
        return zone

    # -- state --------------------------------------------------------------------------------
    @property
    def events(self):
        """The events up to the frames given out (the zone may have stepped further)."""
        return self.zone.events[:self._given.events]

    @property
    def restarts(self) -> list[float]:
        return self.elastic.restarts

    @property
    def done(self) -> bool:
        """The passage is over: the load is numerics.tail metres past x = L."""
        if self._samples is None:
            return self.elastic.done
        return self._next * self.track.grid.dt > self.track.duration

    @property
    def t_next(self) -> float:
        """The time [s] of the next frame to give out."""
        if self._samples is None:
            return self.elastic.t_next
        return self._next * self.track.grid.dt

    @property
    def coefficient_log(self) -> list[tuple[float, Coefficients]]:
        """(from time, foundation law) pairs: the start and every event."""
        fnd = copy.deepcopy(self._initial)
        nodes = self.zone.nodes
        log = [(0.0, Coefficients(*fnd.coefficients()))]
        for t, branch, u_m, R_m in self.zone.states[:len(self.events)]:
            fnd.branch[nodes], fnd.u_m[nodes], fnd.R_m[nodes] = branch, u_m, R_m
            log.append((t, Coefficients(*fnd.coefficients())))
        return log

    def load_position(self, t):
        return self.elastic.load_position(t)

    # -- advancing ----------------------------------------------------------------------------
    def set_velocity(self, t: float, v: float) -> bool:
        """Change the load's velocity at (about) time t: w_A restarts from its own state.

        The corrections' history stays valid, as G does not depend on the speed. Returns
        False where the change is not followed (as :meth:`Simulation.set_velocity`).
        """
        self.track.check_speed(v)
        if self._samples is not None:   # the run from its samples on: up to those given
            self.elastic.advance((self._next - 1) * self.track.grid.dt)
            self._samples = None
        t_r = self.elastic.restart_time(t)
        n_r = int(np.floor(t_r / self.h + 1e-9))
        self._join(raise_error=False)       # stepped at the old speed: again up to t_r
        self._back_to(n_r)
        self.zone.advance(n_r)
        followed = self.elastic.set_velocity(t, v)
        if followed:
            self._speed_changed = True
            self._elastic_cache = None
            self.zone.refresh_elastic(self.elastic.T)
        return followed

    def _join(self, raise_error: bool = True) -> None:
        """Wait for the zone's lookahead, if any (:class:`~.threads.Lookahead`)."""
        ahead, self._ahead = self._ahead, None
        if ahead is not None:
            ahead.join(raise_error)

    def _corrected(self, frames: Frames, rates: str) -> Frames | np.ndarray:
        """Add the corrections' field to elastic frames; at Y take the zone's own values.

        Frames are assembled by windows of ``WINDOW`` on the global grid, each with
        the hats up to its own end (the field at nodes outside Y sees the next hats of its
        window through the band limit's precursor only). ``rates`` as :meth:`advance`. With
        ``LOOK_AHEAD`` the zone steps ahead on a second thread, window by window up to
        ``AHEAD`` windows ahead of the frames, during the call and after it returns
        (:class:`~.threads.Lookahead`); what it steps there is not seen (events, foundation)
        until that window's frames are made.
        Returns the nodes outside Y that came near yielding instead, if any.
        """
        if frames.t.size == 0:
            return frames
        with one_blas_thread():
            return self._assemble(frames, rates)

    def _stepped(self, end: int):
        """Return the zone's checkpoint and hats (None before any correction) at step end."""
        zone = self.zone
        if LOOK_AHEAD:
            self._look_ahead(end)
            return self._ahead.take(end)
        self._join()
        self._back_to(end)
        zone.advance(end)
        checkpoint = zone.checkpoint()
        return checkpoint, zone.hats() if checkpoint.active.any() else None

    def _back_to(self, end: int) -> None:
        """Go back to the end of the frames given out if the zone was stepped past step end.

        (By a lookahead since stopped, or at the old speed past a restart.)
        """
        if self.zone.n > end:
            self.zone.restore(self._given)

    def _look_ahead(self, end: int) -> None:
        """Have the zone stepped ahead window by window from step end on."""
        if self._ahead is None:
            zone = self.zone
            self._back_to(end)
            step = self._window * self.substeps
            self._ahead = Lookahead(zone, range(end, zone.w.shape[0] - 1 + step, step), AHEAD)

    def _assemble(self, frames: Frames, rates: str) -> Frames | np.ndarray:
        zone, tr, g = self.zone, self.track, self.track.grid
        k = np.rint(frames.t / g.dt).astype(int)
        window = self._window
        for j in np.unique(k // window):
            rows = np.flatnonzero(k // window == j)
            self._given, ghat = self._stepped((j + 1) * window * self.substeps)
            zone.write_back(self.foundation, self._given)
            keep = None                                 # w_dot at every node
            if rates == 'axles':
                keep = under_load_nodes(tr.x, frames.x_load[rows, None] - tr.offsets)
                at = np.ix_(rows, keep)
                elastic = frames.w_dot[at]
                frames.w_dot[rows] = np.nan
                frames.w_dot[at] = elastic
            if ghat is None:
                continue
            S = self._spectra
            for part in zone.exterior:
                part.field(S, ghat)
            # at the frames alone, by one single-precision product each for w and w_dot: at
            # 20 ms of frames 2-5 times faster than an FFT of the whole period
            w, rate = g.inverse_at(S, k[rows] * g.dt, rate=True if keep is None else keep)
            frames.w[rows] += w
            if keep is None:
                frames.w_dot[rows] += rate
            else:
                frames.w_dot[at] += rate
        nodes = zone.nodes
        steps = k * self.substeps
        frames.w[:, nodes] = zone.w[steps]             # steps up to the checkpoint's
        frames.w_dot[:, nodes] = zone.v[steps]
        if self.plastic:
            outside = np.ones(tr.M, dtype=bool)
            outside[nodes] = False
            near = outside & (-frames.w.min(axis=0) >= self.limit)
            if near.any():
                return np.flatnonzero(near)
        return frames

    def advance(self, t: float, stride: int = 1, rates: str = 'all') -> Frames:
        """Solve up to time t and return the new samples, by whole windows (``WINDOW``).

        Samples come out once their window is complete (at most ``WINDOW`` late), all of
        them once t reaches the passage's end; with ``stride`` only those of the global
        grid index k with k % stride == 0, the others are not assembled. ``rates``
        ``'axles'``: w_dot only at the nodes that give the axles' power
        (:func:`~.under_load.under_load_nodes`) and at Y, NaN elsewhere; ``'all'``: everywhere.
        Meanwhile, and after it returns, the zone steps ahead on a second thread
        (``LOOK_AHEAD``, :meth:`_corrected`), which changes nothing in what comes out.
        """
        g = self.track.grid
        if t < self.track.duration:     # samples in the windows complete by t
            complete = int(np.floor(t / g.dt + 1e-9) + 1) // self._window * self._window
            t = (complete - 1) * g.dt
        if self._samples is None:
            with one_blas_thread():
                frames = self.elastic.advance(t, stride)
        else:                           # Simulation.advance's samples, from the elastic run's
            k = np.arange(self._next, max(self._next, self.elastic.samples_until(t)))
            self._next += k.size
            k = k[k % stride == 0]
            run = self._samples
            frames = Frames(run.t[k], run.w[k], run.w_dot[k], run.x_load[k])
            if not k.size:                      # none yet: the zone goes ahead meanwhile
                self.look_ahead()
        return self._solved(frames, rates)

    def look_ahead(self) -> None:
        """Have the zone stepped ahead of the frames from now on, as :meth:`advance` does.

        For a node to call while the load approaches, before the first frames: a later
        passage's corrections act from t = 0. Changes nothing in what comes out (until a
        change of speed, which the run's own samples stop at: then it does nothing).
        """
        if LOOK_AHEAD and self._samples is not None:
            self._look_ahead((self._next // self._window + 1) * self._window * self.substeps)

    def foreseen(self) -> law.Foundation | None:
        """Return the foundation state the passage ends in, once its zone is stepped there.

        The lookahead (:meth:`look_ahead`, :meth:`advance`) steps it; None until then. It
        holds while the speed stays and the candidate set does not grow, which only the
        frames show: a next passage started from it is to be checked against
        :attr:`foundation` at the end.
        """
        stepped = None if self._ahead is None else self._ahead.last()
        if stepped is None:
            return None
        end = copy.deepcopy(self.foundation)
        self.zone.write_back(end, stepped[0])
        return end

    def _solved(self, elastic: Frames, rates: str) -> Frames:
        """Return the elastic frames corrected (:meth:`_corrected`), growing Y as needed.

        A node outside Y that came near yielding joins Y, and the zone is solved again from
        t = 0 up to these frames: the frames given out before stand, as that node's
        correction was zero until then. After a change of speed the past cannot be solved
        again (the zone's w_A was the old speed's): the passage is refused instead.
        """
        for _ in range(REGROWTH + 1):       # (w and w_dot are corrected in place)
            frames = self._corrected(Frames(elastic.t, elastic.w.copy(), elastic.w_dot.copy(),
                                            elastic.x_load), rates)
            if isinstance(frames, Frames):
                return frames
            self._join(raise_error=False)           # what it stepped is solved again
            if self._speed_changed:
                x = self.track.x[frames]
                raise ZoneExceeded(
                    f'the settlement at x = {x.min():.2f}..{x.max():.2f} m came within '
                    f'{(1 - self.limit / self.track.u_el) * 100:.0f} % of u_el outside the '
                    'candidate nodes the elastic run selected, after a change of speed')
            self.foundation = copy.deepcopy(self._initial)
            grown = np.union1d(self._nodes, self._candidates(extra=frames))
            self.zone = self._given = None  # its Green's functions go before the grown set's
            self.zone = self._zone(grown)
        raise ZoneExceeded('the candidate set kept growing: the foundation yields '
                           'beyond what the elastic run predicts')
