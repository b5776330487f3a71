"""The elastic response w_A: the track with every node on branch A under the moving load.

The superposition and stepping solvers write the nonlinear track's displacement as
w = w_A + (correction); w_A is linear, one Laplace interval of the whole domain (semi-infinite
ends included) per speed, the sequential method's on a foundation that never leaves branch A.
Its first interval is the same for every passage of a case over a track: an
:class:`ElasticRun` holds it with its samples, read-only, and each passage's
:class:`ElasticResponse` starts from it, restarting only at a change of speed.

What passages over one track share (these runs, the Green's functions, the candidate set) is a
:class:`~.kept.Kept` that their caller passes on; nothing is kept on the Track.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..linear.interval import Interval
from ..linear.track import Track
from ..model.params import Params, with_overrides
from .contract import Frames
from .sequential import Simulation


def all_elastic(params: Params) -> Params:
    """Return the case with a foundation that does not yield (branch A everywhere)."""
    return with_overrides(params, foundation={'plastic': False})


@dataclass(frozen=True, eq=False)
class ElasticRun:
    """The part of a case's elastic response that every passage over its track shares.

    Shared, not to be written to: the interval's arrays and ``start`` are read-only (a
    write raises).

    Attributes
    ----------
    params : Params
        The case, its foundation all-elastic (:func:`all_elastic`).
    track : Track
        The track it is solved on.
    interval : Interval
        The first interval, from ``Track.t_start`` (the lead-in) on.
    samples : Frames
        w_A on the global grid t = k dt from t = 0 up to the passage's end and the steps
        past it, one step per sample: the interval sampled.
    envelope : numpy.ndarray
        Each node's largest settlement (-w) from t = 0 on, (M,).
    start : tuple of numpy.ndarray
        (w, w_dot) at t = 0, (1, M) each.
    """

    params: Params
    track: Track
    interval: Interval
    samples: Frames
    envelope: np.ndarray
    start: tuple

    @classmethod
    def solve(cls, params: Params, track: Track) -> ElasticRun:
        """Solve the case's first elastic interval on ``track`` and sample it (one FFT)."""
        elastic = all_elastic(params)
        sim = Simulation(elastic, track=track)
        k0 = sim.k_start                    # the samples the run will take, t < 0 included
        # the samples up to the duration, and the steps past it at one step per sample
        count = int(np.ceil(track.duration / track.grid.dt)) + 3 - k0
        w, v = sim.interval.sample(track, k0, count)
        t = track.grid.dt * np.arange(count + k0)
        samples = Frames(t, w[-k0:], v[-k0:], sim.load_position(t))
        start = sim.interval.state_at(track, np.array([0.0]))
        for array in (*sim.interval.arrays(), *start):
            array.flags.writeable = False
        return cls(elastic, track, sim.interval, samples, -samples.w.min(axis=0), start)


def _from_linear(name: str, doc: str) -> property:
    """Return a read-only property: the attribute ``name`` of the response's linear run."""
    return property(lambda self: getattr(self._linear, name), doc=doc)


class ElasticResponse:
    """w_A of one passage: samples, the state at a time, a restart at a change of speed.

    Starts from an :class:`ElasticRun`, whose first interval it shares (not copied, not
    written to); a change of speed (:meth:`set_velocity`) solves intervals of its own. Up
    to the first change of speed the run's ``samples`` are w_A's; from then on
    :meth:`advance` gives them, from the last sample it gave (or from the start) on.

    Parameters
    ----------
    run : ElasticRun
        The case's shared first interval and samples.
    """

    def __init__(self, run: ElasticRun):
        self.track = run.track
        self.samples, self.envelope, self.start = run.samples, run.envelope, run.start
        # its own Interval object over the run's arrays: a restart drops its cached samples
        self._linear = Simulation(run.params, track=run.track,
                                  first=dataclasses.replace(run.interval))

    interval = _from_linear('interval', 'The interval that holds w_A now (the run\'s first '
                            'one until a change of speed).')
    T = _from_linear('T', 'The start [s] of the interval that holds w_A now.')
    v = _from_linear('v', 'The load\'s current velocity [m/s].')
    restarts = _from_linear('restarts', 'The times [s] w_A was restarted at (speed changes).')
    done = _from_linear('done', ':meth:`advance` has given the last sample of the passage.')
    t_next = _from_linear('t_next', 'The time [s] of the next sample :meth:`advance` gives.')

    def load_position(self, t):
        """Return the leading axle's position [m] at time(s) t [s]."""
        return self._linear.load_position(t)

    def state_at(self, t: np.ndarray, nodes=slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(w_A, w_A_t) at times t [s] (K,) within the current interval: (K, M) or (K, m)."""
        return self.interval.state_at(self.track, t, nodes)

    def restart_time(self, t: float) -> float:
        """Return the time near t at which a change of speed restarts w_A."""
        return self._linear.restart_time(t)

    def samples_until(self, t: float) -> int:
        """Return the global sample index up to which (exclusive) ``advance(t)`` samples."""
        return self._linear.samples_until(t)

    def advance(self, t: float, stride: int = 1) -> Frames:
        """Sample w_A up to time t and return the samples not given before (every stride-th)."""
        return self._linear.advance(t, stride)

    def set_velocity(self, t: float, v: float) -> bool:
        """Restart w_A at (about) t with velocity v, from its own state; False: not followed.

        As :meth:`.Simulation.set_velocity`: the samples up to the restart are taken first.
        """
        return self._linear.set_velocity(t, v)
