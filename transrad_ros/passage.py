"""The passage state machine: odometry samples in, frames of the beam out; no ROS.

:class:`Gate` reads each odometry message against the newest accepted one: it refuses
implausible messages and recognises time jumps (a stamp far ahead, or a new run from
t = 0), after which the timeline starts again. :class:`Follower` runs the passages of one
train after another from the accepted samples. Before the load reaches x = 0 the output is
the steady state under it; from its entry the solver's stream of frames
(:meth:`~.contract.Solver.frames`, the one a batch run is made of) is
pulled slice by slice as the stamps pass each slice's end; when the last axle is
``numerics.tail`` past x = L the passage ends and the next train starts a new one. The
odometry is the leading axle's; the axles behind it are the case's (``train.axle_offsets``).
The next train meets the foundation the last one left (plastic deformation and branch state
carry over). The solver moves the load at piecewise-constant velocity: a speed change
beyond the velocity tolerance restarts it at that stamp (not followed once the load is past
x = L, where the right boundary's reference could no longer follow, nor while a train's
last axle is still left of x = 0, where the left one's could not).

The node (``transrad_ros.nodes.track_response``) wires these to topics, a worker thread and
the recorder.
"""
from dataclasses import dataclass
import math

import numpy as np

from transrad_ros.core.analysis import crosscheck
from transrad_ros.core.analysis.energy import train_power
from transrad_ros.core.model.params import ParameterError, with_overrides
from transrad_ros.core.solvers.factory import make_solver
from transrad_ros.core.solvers.contract import SLICE


@dataclass(frozen=True)
class Sample:
    """One odometry message: stamp t [s], load position x [m], velocity v [m/s].

    ``train`` counts the trains seen: a train that reappears before the domain (x < 0)
    after the previous one left it (x > L), or the first sample after a time jump, is a new
    train. ``x_first`` is where this train was first seen [m].
    """

    t: float
    x: float
    v: float
    train: int
    x_first: float


@dataclass(frozen=True)
class Verdict:
    """What :meth:`Gate.check` made of a message.

    ``refused`` says why the message is refused (None: accepted). ``jump`` describes the
    time jump that the accepted sample starts a new timeline after (None: no jump).
    """

    sample: Sample
    refused: str | None = None
    jump: str | None = None


#: The refusal of a message whose stamp jumped, until the next one confirms the jump.
UNCONFIRMED = 'time jump not (yet) confirmed by the next message'


class Gate:
    """Check odometry messages against the newest accepted one.

    A stamp more than `jump_forward` seconds after the newest accepted one, or more than
    `jump_backward` before it, is a time jump (thresholds as in rclpy's ``JumpThreshold``),
    once the next message confirms it: a message that jumped is refused
    (:data:`UNCONFIRMED`) and held; the next one, if it follows the held one (later, within
    the thresholds, at a plausible position), is accepted as the second of a new timeline,
    a new train, with the jump. If it follows the newest accepted one instead, the held one
    was a lone outlier, and the passage goes on with nothing skipped. A stamp less far back,
    or equal, is refused.

    Parameters
    ----------
    length : float
        Domain length L [m].
    position_tolerance : float
        Allowed departure [m] from the position predicted by the two velocities.
    max_speed : float
        Highest plausible speed [m/s].
    jump_forward, jump_backward : float
        Time-jump thresholds [s], > 0.
    """

    def __init__(self, length, position_tolerance, max_speed, jump_forward, jump_backward):
        self.length = length
        self.position_tolerance = position_tolerance
        self.max_speed = max_speed
        self.jump_forward = jump_forward
        self.jump_backward = jump_backward
        self.last = None    # the newest accepted Sample of the current timeline
        self.trains = 0     # trains seen, over all timelines
        self._held = None   # (Sample, text) of a message that jumped, not yet confirmed

    def reset(self):
        """Forget the timeline: the next valid message is accepted as a new train."""
        self.last = None
        self._held = None

    def _jump(self, previous, t):
        """Return how stamp t jumps from the sample ``previous``, or None if it does not."""
        if previous is None:
            return None
        if t > previous.t + self.jump_forward:
            return f'stamp {t - previous.t:.6g} s ahead of the last one'
        if t < previous.t - self.jump_backward:
            return f'stamp {previous.t - t:.6g} s behind the last one'
        return None

    def check(self, sec, nanosec, x, v):
        """Read one message; remember it if it is accepted.

        Parameters
        ----------
        sec, nanosec : int
            The header stamp.
        x, v : float
            Load position [m] and velocity [m/s].

        Returns
        -------
        Verdict
        """
        t = sec + 1e-9 * nanosec
        previous = self.last
        jump = self._jump(previous, t)
        held, self._held = self._held, None
        if jump is not None:
            if held is None or t <= held[0].t or self._jump(held[0], t) is not None:
                outlier = Sample(t, x, v, previous.train, previous.x_first)
                invalid = self._reason(outlier, None, sec, nanosec, True)
                if invalid is None:
                    self._held = (outlier, jump)
                return Verdict(outlier, refused=invalid or UNCONFIRMED)
            start, jump = held                  # confirmed: the held one starts a new train
            previous = Sample(start.t, start.x, start.v, self.trains + 1, start.x)
            sample = Sample(t, x, v, previous.train, previous.x_first)
            new_train = False
        else:
            new_train = previous is None or x < 0.0 < self.length < previous.x
            sample = Sample(t, x, v, self.trains + new_train,
                            x if new_train else previous.x_first)
        reason = self._reason(sample, previous, sec, nanosec, new_train)
        if reason is not None:
            return Verdict(sample, refused=reason)
        self.trains = sample.train
        self.last = sample
        return Verdict(sample, jump=jump)

    def _reason(self, sample, previous, sec, nanosec, new_train):
        if not (math.isfinite(sample.x) and math.isfinite(sample.v)):
            return 'non-finite position or velocity'
        if sec < 0 or not 0 <= nanosec < 10**9:
            return 'negative or malformed stamp'
        if previous is not None and sample.t <= previous.t:
            return 'stamp not after the previous one'
        if not 0.0 < sample.v <= self.max_speed:
            return f'speed outside (0, {self.max_speed:g}] m/s'
        if not new_train:
            expected = previous.x + 0.5 * (previous.v + sample.v) * (sample.t - previous.t)
            if abs(sample.x - expected) > self.position_tolerance:
                return 'position jump'
        return None


class TrainRefused(ParameterError):
    """The solver cannot follow a train (e.g. too slow for the grid); its samples are skipped."""


@dataclass
class Batch:
    """Frames to publish: stamp times t [s] (K,), w and w_dot (K, M), load positions (K,).

    w_dot is what the power needs (the solver's ``rates='axles'``): by superposition it is
    NaN away from the axles and the candidate nodes. ``index`` is the solver's sample index
    of each frame; None for the steady state before the load's entry. ``power`` [W] is the
    load's power input (NaN outside the domain).
    """

    t: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    x_load: np.ndarray
    index: np.ndarray | None
    power: np.ndarray


class Follower:
    """The passages of one train after another, driven by accepted samples.

    States: ``idle`` (no train in sight), ``approaching`` (steady state under the load),
    ``in_domain`` (streaming solver), ``done`` (the load has left, or the passage was
    abandoned), ``refused`` (the solver cannot follow this train). Each passage starts from
    the foundation state the last completed one left. A solver for the next passage is built
    ahead, at start-up (~1 s for the paper's grid), when a passage ends (then reusing its
    operators) and at a reset, so that a train at the same speed finds it ready; the
    superposition solver's zone is stepped from then on (``look_ahead``). Once that zone
    has been stepped to the passage's end, the state it ends in is known (``foreseen``):
    the next passage's solver is then built on it, while this one streams, and is kept at
    the end if the passage did end in that state.

    Parameters
    ----------
    params : Params
        The case; its load velocity is replaced by the train's.
    velocity_tolerance : float
        Relative speed difference up to which a prepared solver is used for a train.
    stride : int
        Keep the frames of global grid index k with k % stride == 0 only (the node's
        decimation); the superposition solver does not assemble the others.
    slice_s : float
        Simulated time [s] per item of the solver's stream of frames.
    """

    def __init__(self, params, velocity_tolerance, stride=1, slice_s=SLICE):
        self.params = params
        self.velocity_tolerance = velocity_tolerance
        self.stride = stride
        self.slice_s = slice_s
        self.state = 'idle'
        self.train = 0
        self.passages = 0          # passages entered
        self.completed = 0         # passages done
        self.failed = 0            # passages abandoned after a solver error
        self.resets = 0            # resets (time jumps and requests)
        self.refused_trains = 0    # trains the solver could not follow
        self.t_end = None          # stamp time at which the last passage ended
        self.velocity = None       # [m/s] of the approaching or running passage
        self.t_entry = None        # stamp time at which the load is at x = 0
        self.entry_velocity = None  # [m/s] of the last passage entered
        self.energy = 0.0          # [J] put in by the load in the last passage entered
        self._last_power = (np.nan, np.nan)   # (t, P) that the next batch integrates from
        self.reached = None        # stamp time up to which output exists
        self.sim = None
        self._frames = None        # the running passage's stream of frames (sim.frames)
        self._foundation = None    # state the last completed passage left; None: undeformed
        self.w_pl = np.zeros(params.nodes())
        self.branch = np.zeros(params.nodes(), dtype=np.int8)
        self._spare = self._simulation(params.velocity())
        self._foreseen = None      # the next passage's, on the running one's foreseen end state
        self._events = []
        self._summaries = []                # (t, text): a slice's branch changes in one line
        self._details = []                  # branch changes, one (t, Event) per solver event
        self._tally = (0, 0, set())         # the passage's events, branch changes, nodes
        self._warnings = []                 # (t, text) of results estimated off (crosscheck)
        self._seen = 0

    def _simulation(self, v, track=None, foundation=None, kept=None):
        """Build a solver for speed v [m/s] from ``foundation`` (default: the last passage's).

        The method is the case's ``numerics.method`` (:func:`~.factory.make_solver`).
        Its passage starts at once where it can without a train (``look_ahead``: the
        superposition solver's zone, on a thread of its own), so that a train at that
        speed finds it solved. ``track`` is reused, its speed with it, and ``kept`` what the
        passages over it share (a solver's ``kept``).
        """
        params = track.params if track is not None else with_overrides(
            self.params, load={'speed': float(v), 'speed_unit': 'm/s'})
        sim = make_solver(params, track=track,
                          foundation=self._foundation if foundation is None else foundation,
                          kept=kept)
        sim.look_ahead()
        return sim

    def off_speed(self, v, velocity=None):
        """Whether v departs from the passage's velocity beyond the tolerance."""
        velocity = self.velocity if velocity is None else velocity
        return velocity is not None and abs(v - velocity) > self.velocity_tolerance * velocity

    def drain_events(self):
        """Return the (t, text) events since the last call, t the simulation time [s].

        The passage's own: approach, entry, speed changes, its end (with its branch changes
        counted), resets, refusals. A slice's branch changes: :meth:`drain_summaries`.
        """
        events, self._events = self._events, []
        return events

    def drain_summaries(self):
        """Return the (t, text) slice summaries since the last call, one per slice.

        Each counts the slice's solver events, branch changes and nodes, timed from its
        first to its last event in the simulation time [s].
        """
        summaries, self._summaries = self._summaries, []
        return summaries

    def drain_details(self):
        """Return the (t, event) branch changes since the last call, one per solver event.

        t is the simulation time [s]; the event's ``moves`` gives them as text.
        """
        details, self._details = self._details, []
        return details

    def _summarise(self, events):
        """One summary line for a slice's branch changes, and a detail per solver event.

        Times are the simulation's (the solver's time since the entry, plus ``t_entry``).
        The passage's tally counts them too.
        """
        if not events:
            return
        t0, t1 = self.t_entry + events[0].t, self.t_entry + events[-1].t
        changes = sum(len(e.changes) for e in events)
        nodes = {n for e in events for n in e.nodes}
        self._summaries.append((t0, f'{len(events)} events, {changes} branch changes at '
                                    f'{len(nodes)} nodes, t = {t0:.6f}..{t1:.6f} s'))
        self._details.extend((self.t_entry + e.t, e) for e in events)
        count, moved, touched = self._tally
        self._tally = (count + len(events), moved + changes, touched | nodes)

    def follow(self, sample):
        """Bring the output up to a sample's stamp by slices, yielding batches as computed.

        The solver's stream gives a slice once the stamp has passed its end (``reached``,
        the last such end, the passage's end at most), so that ``reached`` is at most
        ``slice_s`` behind the stamp. The superposition solver's frames come by windows of
        ``WINDOW`` on the global grid (a whole number of samples, 20 ms to a sample): those
        of a window that ends after ``reached`` come with the next slice.

        Parameters
        ----------
        sample : Sample
            An accepted sample, newer than any before on its timeline.

        Yields
        ------
        Batch

        Raises
        ------
        TrainRefused
            Once per train, when no solver can be built for its speed; the train's later
            samples yield nothing.
        """
        if sample.train != self.train:
            if self.state == 'in_domain':   # the last train's samples stopped short
                yield from self._advance(math.inf)
            self.train, self.state = sample.train, 'idle'
        if self.state == 'refused':
            return
        if self.state == 'idle':
            if sample.x_first > self.params.domain.L:
                return                      # first seen after it had left the domain
            self._prepare(sample)   # (a lagging worker may see it first past x = L)
        elif self.state == 'approaching' and self.off_speed(sample.v):
            self._prepare(sample)
        if sample.x < 0.0:
            w, w_dot = self.sim.track.initial_state(sample.x)
            self.reached = sample.t
            yield Batch(np.array([sample.t]), w[None], w_dot[None], np.array([sample.x]), None,
                        np.array([np.nan]))
            return
        if self.state == 'approaching':
            self._enter(sample)
        if self.state == 'in_domain':
            yield from self._advance(sample.t)
            if self.state == 'in_domain' and self.off_speed(sample.v):
                self._change_speed(sample)

    def reset(self, t, reason, undeform=False):
        """Abandon the passage in progress and wait for the next train.

        Parameters
        ----------
        t : float
            Stamp time [s] of the event.
        reason : str
            Why, for the event timeline.
        undeform : bool
            Also forget the foundation state: the next train meets the undeformed track.
        """
        if self.state in ('approaching', 'in_domain'):
            reason += f', train {self.train} abandoned'
        self.resets += 1
        self.state = 'idle'
        self.sim = self.velocity = self.reached = self._foreseen = self._frames = None
        if undeform:
            self._foundation = None
        if self._foundation is None:
            self.w_pl = np.zeros(self.params.nodes())
            self.branch = np.zeros(self.params.nodes(), dtype=np.int8)
        else:
            self.w_pl, self.branch = self._foundation.w_pl, self._foundation.branch
        if undeform or self._spare is None:
            self._spare = self._simulation(self.params.velocity())
        self._events.append((t, f'reset: {reason}'))

    def _change_speed(self, sample):
        """Restart the solver at the sample's stamp with its velocity (piecewise constant)."""
        followed = self.sim.set_velocity(sample.t - self.t_entry, sample.v)
        if followed:
            self.velocity = sample.v
        self._events.append((sample.t, f'train {sample.train} speed {sample.v:.3f} m/s: '
                                       + ('solver restarted' if followed else
                                          'not followed, the load is past x = L or '
                                          'the last axle not yet past x = 0')))

    def _prepare(self, sample):
        spare, self._spare = self._spare, None
        if spare is None or self.off_speed(sample.v, spare.v):
            try:
                spare = self._simulation(sample.v)
            except ParameterError as error:
                self.state = 'refused'
                self.refused_trains += 1
                self.sim = self.velocity = None
                text = f'train {sample.train} refused: {error}'
                self._events.append((sample.t, text))
                raise TrainRefused(text) from error
        self.sim = spare
        self.velocity = spare.v
        what = 'approaching' if self.state == 'idle' else 'changed speed before entry'
        self._events.append((sample.t, f'train {sample.train} {what}: solver for '
                                       f'{spare.v:.3f} m/s'))
        self.state = 'approaching'

    def abort(self, t, error):
        """End the passage after a solver error at stamp time t; the next train starts afresh."""
        if self.state in ('approaching', 'in_domain'):
            self._events.append((t, f'train {self.train} abandoned: {error}'))
            self.failed += 1
            self.state = 'done'
            self.sim = self.velocity = self._spare = self._foreseen = None  # built afresh
            self._frames = None

    def _enter(self, sample):
        self.t_entry = sample.t - sample.x / self.velocity
        self.t_end = None
        self.entry_velocity = self.velocity
        self.energy = 0.0
        self._last_power = (np.nan, np.nan)
        self.reached = self.t_entry
        self._frames = self.sim.frames(self.slice_s, self.stride, rates='axles')
        self.passages += 1
        self.state = 'in_domain'
        self._seen = 0
        self._tally = (0, 0, set())
        self._events.append((self.t_entry, f'passage {self.passages}: load enters x = 0 '
                                           f'at {self.velocity:.3f} m/s'))

    def _batch(self, sim, frames):
        """Frames as a Batch, adding their power input to the passage's energy."""
        t = self.t_entry + frames.t
        power = train_power(self.params, sim.track.x, frames.w_dot, frames.x_load)[0]
        t_all, p_all = np.append(self._last_power[0], t), np.append(self._last_power[1], power)
        ok = np.isfinite(p_all)
        self.energy += float(np.trapezoid(p_all[ok], t_all[ok]))
        if ok[-1]:
            self._last_power = (t[-1], power[-1])
        index = np.rint(frames.t / sim.track.grid.dt).astype(np.int64)
        return Batch(t, frames.w, frames.w_dot, frames.x_load, index, power)

    def _advance(self, t_stamp):
        """Pull the slices of the passage's stream of frames that end by stamp time t."""
        sim = self.sim
        last = self.t_entry + sim.track.duration    # the last slice ends with the passage
        while self.state == 'in_domain' and min(self.reached + self.slice_s, last) <= t_stamp:
            frames = next(self._frames)
            self.reached = min(self.reached + self.slice_s, last)
            self.w_pl, self.branch = sim.w_pl, sim.branch
            self._summarise(sim.events[self._seen:])
            self._seen = len(sim.events)
            if frames.t.size:
                yield self._batch(sim, frames)
            if sim.done:
                self.state = 'done'
                self.completed += 1
                self.t_end = self.reached
                count, moved, touched = self._tally
                self._events.append((self.reached, f'passage {self.passages} done: {count} '
                                                   f'events, {moved} branch changes at '
                                                   f'{len(touched)} nodes'))
                if crosscheck.applies(sim.track.params) and self.velocity == self.entry_velocity:
                    self._check_sequential(sim)
                self._foundation = sim.foundation
                self._spare = self._next_solver(sim)
                self.sim = self.velocity = self._frames = None
            elif self._foreseen is None and (end := sim.foreseen()) is not None:
                self._foreseen = self._simulation(sim.v, track=sim.track, foundation=end,
                                                  kept=sim.kept)

    def _check_sequential(self, sim):
        """Estimate a finished sequential passage's error by the stepping solver's A_pl.

        The stepping solver runs the passage again on its track from the foundation it
        started from (crosscheck.reference; seconds, where the sequential run took minutes),
        for a passage at one speed; beyond crosscheck.LIMIT the difference is a warning
        (:meth:`drain_warnings`).
        """
        ref = crosscheck.reference(sim.track.params, sim.track, foundation=self._foundation)
        error = crosscheck.relative_error(crosscheck.plastic_area(sim),
                                          crosscheck.plastic_area(ref))
        if abs(error) > crosscheck.LIMIT:
            self._warnings.append((self.reached, f'passage {self.passages}: '
                                                 f'{crosscheck.warning(sim.track.params, error)}'))

    def drain_warnings(self):
        """Return the (t, text) warnings since the last call, t the simulation time [s]."""
        warnings, self._warnings = self._warnings, []
        return warnings

    def _next_solver(self, sim):
        """Return the next passage's solver: the foreseen one if the passage ended so."""
        foreseen, self._foreseen = self._foreseen, None
        if foreseen is not None and all(
                np.array_equal(getattr(foreseen.foundation, name), getattr(sim.foundation, name))
                for name in ('branch', 'u_m', 'R_m')):
            return foreseen
        return self._simulation(sim.v, track=sim.track, kept=sim.kept)
