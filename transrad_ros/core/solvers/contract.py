"""A passage's solution as one stream of frames, on the pattern of scipy's ``solve_ivp``.

Either ``numerics.method``'s solver is a :class:`Solver`. Its ``advance(t)`` solves up to
time t and returns the new frames: the counterpart of an ``OdeSolver``'s ``step``, which the
node calls slice by slice as odometry arrives (``transrad_ros.passage.Follower``).
:meth:`Solver.frames` is the generator of the passage's frames in slices of ``SLICE`` s of
simulated time, and :meth:`Solver.run` the batch solution made of those slices, with the
passage's events and its end state. The batch command, the studies and the node so get
the same frames from the same calls: a superposition solver makes its frames by windows on
the global time grid whatever the slices (:data:`~.superposition.WINDOW`), the sequential
one by its intervals.

As ``solve_ivp`` takes events, :meth:`Solver.run` takes *crossings*: functions
``f(t, w, w_dot)`` of a slice's frames, t (K,), w and w_dot (K, M), returning (K,) values,
with the optional attributes ``direction`` (> 0: upward crossings of zero only, < 0:
downward, 0: both; default 0) and ``terminal`` (stop the run at the first one; default
False). (An *event* here is the paper's: nodes that switch branch.) A crossing is a change
of sign from one frame to the next, a zero at a frame counting once, in the direction it
was approached from (scipy counts it in both steps beside it, and a touch of zero as a
crossing both ways; here a touch from below is one upward crossing, at the touch, and a
start at zero none). It is located between the two frames by linear interpolation of f, and
w there likewise. For example, the first time the settlement at node j exceeds 2 mm,
ending the run::

    def settled(t, w, w_dot):
        return w[:, j] + 2e-3
    settled.direction, settled.terminal = -1, True
"""
from __future__ import annotations

import abc

from dataclasses import dataclass, field
from typing import Callable, Iterator, Sequence

import numpy as np

from ..linear.track import Track
from ..model.law import Foundation
from ..model.params import ParameterError

SLICE = 0.02                # [s] of simulated time per call of advance in a batch run


@dataclass
class Frames:
    """New output samples: t [s] (K,), w and w_dot [m, m/s] (K, M), load position [m] (K,)."""

    t: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    x_load: np.ndarray


@dataclass
class Result:
    """A passage's solution, sampled on the uniform grid t = k dt (``solve_ivp``'s result).

    x [m] (M,); t [s] (K,); w, w_dot [m, m/s] (K, M); x_load [m] (K,); the restart times
    [s]; the events (:class:`~.events.Event`) and the foundation's plastic deformation w_pl
    [m] and branches at the end; per crossing function, the times [s] of its crossings
    ``t_crossings`` and w there ``w_crossings`` (n, M); ``status`` 0 when the passage ran to
    its end, 1 when a terminal crossing ended it (the frames then stop at the last one
    before it), and a ``message`` saying which.
    """

    x: np.ndarray
    t: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    x_load: np.ndarray
    restarts: list
    events: list = field(default_factory=list)
    w_pl: np.ndarray | None = None
    branch: np.ndarray | None = None
    t_crossings: list = field(default_factory=list)
    w_crossings: list = field(default_factory=list)
    status: int = 0
    message: str = 'the passage ran to its end'


class Solver(abc.ABC):
    """A passage's solver: the foundation state it holds, its stream of frames and its run.

    The contract, as scipy's ``OdeSolver``: a subclass sets the attributes below in its
    constructor and implements the abstract members; :meth:`frames` and :meth:`run` are
    built on them alone, and so is the node's passage machine
    (``transrad_ros.passage.Follower``).

    Attributes
    ----------
    track : Track
        The discretised case (grid, operator, the train's eigenfield, ``duration``).
    foundation : Foundation
        The foundation state (:class:`~.law.Foundation`), updated as the passage runs; the
        next passage may start from it.
    v : float
        The load's velocity [m/s] now.
    events : list of Event
        The nonlinear events so far (:class:`~.events.Event`), in time order.
    restarts : list of float
        The times [s] the linear part was restarted at (speed changes, forced restarts).
    kept : Kept or None
        What the passages over ``track`` share (:class:`~.kept.Kept`): the next passage's
        solver over the track takes it (``make_solver``'s ``kept``); None where the solver
        keeps nothing.
    """

    track: Track
    foundation: Foundation
    v: float
    events: list
    restarts: list
    kept = None
    restartable = False     # forced restarts (artificial events): the sequential solver's

    @abc.abstractmethod
    def advance(self, t: float, stride: int = 1, rates: str = 'all') -> Frames:
        """Solve up to time ``t`` [s] and return the frames from :attr:`t_next` to ``t``.

        ``stride``: every stride-th frame of the grid t = k dt; ``rates``: where ``w_dot``
        is wanted (``'all'``, or a subset a solver documents; NaN elsewhere).
        """

    @abc.abstractmethod
    def set_velocity(self, t: float, v: float) -> bool:
        """Change the load's velocity to ``v`` [m/s] at about time ``t`` [s].

        Return False, changing nothing, when the solver cannot follow it (the load past
        the domain, say).
        """

    @property
    @abc.abstractmethod
    def done(self) -> bool:
        """True once the load has left and the free field has decayed: the passage ended."""

    @property
    @abc.abstractmethod
    def t_next(self) -> float:
        """The time [s] of the next frame to give out."""

    def restart(self, t: float) -> None:
        """Force a restart at time ``t`` [s] (an artificial event, Sect. 4.1).

        Only where :attr:`restartable` is True; the others refuse it.
        """
        raise ParameterError('forced restarts (artificial events) need '
                             'numerics.method = sequential')

    def look_ahead(self) -> None:
        """Start solving ahead of the frames, where the solver can (a hint; no output)."""

    def foreseen(self) -> Foundation | None:
        """Return the foundation state the passage will end in once known ahead, else None."""
        return None

    @property
    def w_pl(self) -> np.ndarray:
        """Plastic deformation [m] (<= 0)."""
        return self.foundation.w_pl

    @property
    def branch(self) -> np.ndarray:
        """Foundation branch of each node, 0..4 = A, B, C, D, S."""
        return self.foundation.branch

    def frames(self, slice_s: float = SLICE, stride: int = 1, rates: str = 'all',
               speeds: Sequence[tuple[float, float]] = (), restarts: Sequence[float] = (),
               unfollowed: list | None = None) -> Iterator[Frames]:
        """Yield the frames of the passage from where it stands to its end, slice by slice.

        Each item is ``advance``'s to the next multiple of ``slice_s`` [s] of simulated time
        (``stride`` and ``rates`` as there; a slice may yield no frame). ``speeds``: (t [s],
        v [m/s]) changes of the load's velocity (``set_velocity``), each applied once a slice
        reaches it; those the solver cannot follow (the load past x = L, say) are appended
        to ``unfollowed``. ``restarts``: times [s] of forced restarts (artificial events,
        Sect. 4.1), the sequential solver's only. A change before the frames given out
        (:attr:`t_next`) is refused.
        """
        if not slice_s > 0.0:
            raise ParameterError(f'slice_s must be > 0 s, got {slice_s}')
        if len(restarts) and not self.restartable:
            raise ParameterError('forced restarts (artificial events) need '
                                 'numerics.method = sequential')
        start = self.t_next
        changes = sorted([(t, v) for t, v in speeds]
                         + [(t, None) for t in restarts if 0.0 < t < self.track.duration],
                         key=lambda change: change[0])
        if changes and changes[0][0] < start:
            raise ParameterError(f'a change at t = {changes[0][0]:g} s is before the frames '
                                 f'given out, up to t = {start:g} s')
        t = np.floor(start / slice_s + 1e-9) * slice_s
        while not self.done:
            t += slice_s
            while changes and changes[0][0] <= t:
                at, v = changes.pop(0)
                if v is None:
                    self.restart(at)
                elif not self.set_velocity(at, v) and unfollowed is not None:
                    unfollowed.append((at, v))
            yield self.advance(t, stride, rates)
        if unfollowed is not None:
            unfollowed.extend(change for change in changes if change[1] is not None)

    def run(self, speeds: Sequence[tuple[float, float]] = (), restarts: Sequence[float] = (),
            crossings: Sequence[Callable] = ()) -> Result:
        """Solve the passage to its end (:meth:`frames`) and return it: the frames it made.

        A solver just built starts at the load's entry; one already advanced goes on from
        there. ``crossings`` as the module says; ``speeds`` and ``restarts`` as
        :meth:`frames`'s. A terminal crossing cuts the frames, events and restarts at its
        time; the foundation state is that at the end of the slice it came in.
        """
        found = [_Found() for _ in crossings]
        M = self.track.M
        parts = [Frames(np.zeros(0), np.zeros((0, M)), np.zeros((0, M)), np.zeros(0))]
        unfollowed = []
        status, message, end = 0, Result.message, np.inf
        for frames in self.frames(speeds=speeds, restarts=restarts, unfollowed=unfollowed):
            parts.append(frames)
            ends = [hit.scan(f, frames) for hit, f in zip(found, crossings)]
            ends = [t for t in ends if t is not None]
            if ends:
                end = min(ends)
                for hit in found:
                    hit.drop_after(end)
                keep = frames.t <= end
                parts[-1] = Frames(frames.t[keep], frames.w[keep], frames.w_dot[keep],
                                   frames.x_load[keep])
                status, message = 1, f'a terminal crossing ended the run at t = {end:.6f} s'
                break
        if unfollowed:
            message += '; not followed: ' + ', '.join(f'{v:g} m/s at t = {t:g} s'
                                                      for t, v in unfollowed)
        return Result(x=self.track.x, t=np.concatenate([p.t for p in parts]),
                      w=np.concatenate([p.w for p in parts]),
                      w_dot=np.concatenate([p.w_dot for p in parts]),
                      x_load=np.concatenate([p.x_load for p in parts]),
                      restarts=[t for t in self.restarts if t <= end],
                      events=[e for e in self.events if e.t <= end],
                      w_pl=self.w_pl.copy(), branch=self.branch.copy(),
                      t_crossings=[np.array(hit.t) for hit in found],
                      w_crossings=[np.array(hit.w).reshape(-1, M) for hit in found],
                      status=status, message=message)


class _Found:
    """The crossings of one function found so far, and its last frame's value."""

    def __init__(self):
        self.t, self.w = [], []
        self._last = None               # (t, value, w) of the frame before the next slice

    def scan(self, fn: Callable, frames: Frames) -> float | None:
        """Record the function's crossings in these frames; return a terminal one's time."""
        if frames.t.size == 0:
            return None
        value = np.asarray(fn(frames.t, frames.w, frames.w_dot), dtype=float)
        t, w = frames.t, frames.w
        if self._last is not None:
            t = np.r_[self._last[0], t]
            value = np.r_[self._last[1], value]
            w = np.vstack([self._last[2], w])
        self._last = (t[-1], value[-1], w[-1])
        up = (value[:-1] < 0) & (value[1:] >= 0)
        down = (value[:-1] > 0) & (value[1:] <= 0)
        direction = getattr(fn, 'direction', 0)
        hits = np.flatnonzero(up if direction > 0 else down if direction < 0 else up | down)
        if getattr(fn, 'terminal', False):
            hits = hits[:1]
        for i in hits:
            share = value[i] / (value[i] - value[i + 1])
            self.t.append(t[i] + share * (t[i + 1] - t[i]))
            self.w.append(w[i] + share * (w[i + 1] - w[i]))
        return self.t[-1] if hits.size and getattr(fn, 'terminal', False) else None

    def drop_after(self, end: float) -> None:
        """Forget the crossings after time ``end``, where the run stopped."""
        keep = [i for i, t in enumerate(self.t) if t <= end]
        self.t, self.w = [self.t[i] for i in keep], [self.w[i] for i in keep]
