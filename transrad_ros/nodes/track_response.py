"""track_response: the beam's displacement, computed as a train's odometry arrives.

The odometry callback checks and records each message and hands the newest accepted one of
each train to a worker thread; the worker runs the passages (:class:`Follower`) and
publishes what it computes, so a slow solver never stalls message handling, and one that
lags by more than a passage still computes every passage. Before the load reaches x = 0 the
output is the steady state under it; from its entry the streaming solver advances to each
stamp; when the load is ``numerics.tail`` past x = L the passage ends and the next train
starts a new one.

The next train meets the foundation the last one left (plastic deformation and branch
state carry over). The solver moves the load at piecewise-constant velocity: a speed change
beyond ``velocity_tolerance`` restarts it at that stamp (not followed once the load is past
x = L, where the right boundary's reference could no longer follow).

MCAP log times are simulation time (the stamps' clock), not the wall clock ``ros2 bag
record`` would use, so that a run replays on the same timeline as its Rerun recording and
each frame's time is in the file (Float64MultiArray has no header). A refused odometry
message is recorded at the newest accepted stamp.
"""
from array import array
from collections import Counter, deque
from dataclasses import dataclass
import json
import math
from pathlib import Path
import sys
import threading
import time

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from transrad_ros.core.energy import power_input, under_load
from transrad_ros.core.params import ParameterError, to_flat, with_overrides
from transrad_ros.core.solver import Simulation
from transrad_ros.io.mcap_sink import McapRecorder
from transrad_ros.nodes import (
    LATCHED_QOS, ODOMETRY_QOS, read_parameters, refuse_changes, run_node, stamp_seconds)

#: The node's own parameters and their defaults (the case's are the core's fields).
SETTINGS = {
    'mcap_path': '',              # MCAP file of all inputs and outputs; '' records none
    'rrd_path': '',               # Rerun recording; '' writes none
    'rerun_url': '',              # a Rerun viewer to stream to, e.g. rerun+http://...:9876/proxy
    'velocity_tolerance': 0.02,   # relative speed change that restarts the solver
    'position_tolerance': 0.5,    # [m] allowed |x - (x_prev + v dt)| between two messages
    'max_speed': 1000.0,          # [m/s] faster odometry is refused
    'max_lag': 0.1,               # [s] behind the stamps, only each slice's last frame goes out
    'decimation': 1,              # publish every n-th solver frame
    'rerun_decimation': 10,       # log every n-th published frame to Rerun (1-3 ms each)
    'status_period': 0.5,         # [s] wall time between status messages
}
#: Simulated time per solver call: the worker publishes and checks for shutdown between.
SLICE = 0.02
_WARN_PERIOD = 1.0  # [s] wall time between two warnings of one kind


def check_settings(settings):
    """Refuse settings outside their range, naming the parameter."""
    for name in ('velocity_tolerance', 'position_tolerance', 'max_speed', 'max_lag',
                 'status_period'):
        if not (math.isfinite(settings[name]) and settings[name] > 0):
            raise ParameterError(f'{name} must be a finite number > 0, got {settings[name]!r}')
    for name in ('decimation', 'rerun_decimation'):
        if settings[name] < 1:
            raise ParameterError(f'{name} must be an integer >= 1, got {settings[name]!r}')


@dataclass(frozen=True)
class Sample:
    """One odometry message: stamp t [s], load position x [m], velocity v [m/s].

    ``train`` counts the trains seen: a train that reappears before the domain (x < 0)
    after the previous one left it (x > L) is a new train, not a position jump.
    ``x_first`` is where this train was first seen [m].
    """

    t: float
    x: float
    v: float
    train: int
    x_first: float


def check_odometry(msg, previous, length, position_tolerance, max_speed):
    """Read an odometry message and say why it must be refused, if it must.

    Parameters
    ----------
    msg : nav_msgs.msg.Odometry
        The message.
    previous : Sample or None
        The last accepted sample.
    length : float
        Domain length L [m].
    position_tolerance : float
        Allowed departure [m] from the position predicted by the two velocities.
    max_speed : float
        Highest plausible speed [m/s].

    Returns
    -------
    sample : Sample
    reason : str or None
        Why the message is refused; None if it is accepted.
    """
    stamp = msg.header.stamp
    x, v = msg.pose.pose.position.x, msg.twist.twist.linear.x
    new_train = previous is None or x < 0.0 < length < previous.x
    train = 1 if previous is None else previous.train + new_train
    sample = Sample(stamp_seconds(stamp), x, v, train, x if new_train else previous.x_first)
    if not (math.isfinite(x) and math.isfinite(v)):
        return sample, 'non-finite position or velocity'
    if stamp.sec < 0 or stamp.nanosec >= 10**9:
        return sample, 'negative or malformed stamp'
    if previous is not None and sample.t <= previous.t:
        return sample, 'stamp not after the previous one'
    if not 0.0 < v <= max_speed:
        return sample, f'speed outside (0, {max_speed:g}] m/s'
    if not new_train:
        expected = previous.x + 0.5 * (previous.v + v) * (sample.t - previous.t)
        if abs(x - expected) > position_tolerance:
            return sample, 'position jump'
    return sample, None


@dataclass
class Batch:
    """Frames to publish: stamp times t [s] (K,), w and w_dot (K, M), load positions (K,).

    ``index`` is the solver's sample index of each frame; None for the steady state before
    the load's entry. ``power`` [W] is the load's power input (NaN outside the domain).
    """

    t: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    x_load: np.ndarray
    index: np.ndarray | None
    power: np.ndarray


class Follower:
    """The passages of one train after another, driven by odometry samples; no ROS.

    States: ``idle`` (no train in sight), ``approaching`` (steady state under the load),
    ``in_domain`` (streaming solver), ``done`` (the load has left). Each passage starts from
    the foundation state the last completed one left. A solver for the next passage is built
    ahead, at start-up (~1 s for the paper's grid) and when a passage ends (then reusing its
    operators), so that a train at the same speed finds it ready.

    Parameters
    ----------
    params : Params
        The case; its load velocity is replaced by the train's.
    velocity_tolerance : float
        Relative speed difference up to which a prepared solver is used for a train.
    """

    def __init__(self, params, velocity_tolerance):
        self.params = params
        self.velocity_tolerance = velocity_tolerance
        self.state = 'idle'
        self.train = 0
        self.passages = 0          # passages entered
        self.completed = 0         # passages done
        self.failed = 0            # passages abandoned after a solver error
        self.t_end = None          # stamp time at which the last passage ended
        self.velocity = None       # [m/s] of the approaching or running passage
        self.t_entry = None        # stamp time at which the load is at x = 0
        self.entry_velocity = None  # [m/s] of the last passage entered
        self.energy = 0.0          # [J] put in by the load in the last passage entered
        self._last_power = (np.nan, np.nan)   # (t, P) that the next batch integrates from
        self.reached = None        # stamp time up to which output exists
        self.w_pl = np.zeros(params.nodes())
        self.branch = np.zeros(params.nodes(), dtype=np.int8)
        self.sim = None
        self._foundation = None    # state the last completed passage left; None: undeformed
        self._spare = self._simulation(params.velocity())
        self._events = []
        self._seen = 0

    def _simulation(self, v):
        return Simulation(with_overrides(self.params,
                                         load={'speed': float(v), 'speed_unit': 'm/s'}),
                          foundation=self._foundation)

    def off_speed(self, v, velocity=None):
        """Whether v departs from the passage's velocity beyond the tolerance."""
        velocity = self.velocity if velocity is None else velocity
        return velocity is not None and abs(v - velocity) > self.velocity_tolerance * velocity

    def drain_events(self):
        """Return the (t, text) events since the last call."""
        events, self._events = self._events, []
        return events

    def follow(self, sample, slice_s):
        """Bring the output up to a sample's stamp, yielding batches as they are computed.

        Parameters
        ----------
        sample : Sample
            An accepted sample, newer than any before.
        slice_s : float
            Simulated time per solver call.

        Yields
        ------
        Batch
        """
        if sample.train != self.train:
            if self.state == 'in_domain':   # the last train's samples stopped short
                yield from self._advance(self.t_entry + self.sim.track.duration, slice_s)
            self.train, self.state = sample.train, 'idle'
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
            yield from self._advance(sample.t, slice_s)
            if self.state == 'in_domain' and self.off_speed(sample.v):
                self._change_speed(sample)

    def _change_speed(self, sample):
        """Restart the solver at the sample's stamp with its velocity (piecewise constant)."""
        followed = self.sim.set_velocity(sample.t - self.t_entry, sample.v)
        if followed:
            self.velocity = sample.v
        self._events.append((sample.t, f'train {sample.train} speed {sample.v:.3f} m/s: '
                                       + ('solver restarted' if followed else
                                          'not followed, the load is past x = L')))

    def _prepare(self, sample):
        spare, self._spare = self._spare, None
        if spare is None or self.off_speed(sample.v, spare.v):
            spare = self._simulation(sample.v)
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
            self.sim = self.velocity = self._spare = None   # the next train builds afresh

    def _enter(self, sample):
        self.t_entry = sample.t - sample.x / self.velocity
        self.t_end = None
        self.entry_velocity = self.velocity
        self.energy = 0.0
        self._last_power = (np.nan, np.nan)
        self.reached = self.t_entry
        self.passages += 1
        self.state = 'in_domain'
        self._seen = 0
        self._events.append((self.t_entry, f'passage {self.passages}: load enters x = 0 '
                                           f'at {self.velocity:.3f} m/s'))

    def _batch(self, sim, frames):
        """Frames as a Batch, adding their power input to the passage's energy."""
        t = self.t_entry + frames.t
        power = power_input(self.params.load.F0,
                            under_load(sim.track.x, frames.w_dot, frames.x_load))
        t_all, p_all = np.append(self._last_power[0], t), np.append(self._last_power[1], power)
        ok = np.isfinite(p_all)
        self.energy += float(np.trapezoid(p_all[ok], t_all[ok]))
        if ok[-1]:
            self._last_power = (t[-1], power[-1])
        index = np.rint(frames.t / sim.track.grid.dt).astype(np.int64)
        return Batch(t, frames.w, frames.w_dot, frames.x_load, index, power)

    def _advance(self, t_stamp, slice_s):
        sim = self.sim
        while self.reached < t_stamp and self.state == 'in_domain':
            target = min(t_stamp, self.reached + slice_s)
            frames = sim.advance(target - self.t_entry)
            self.reached = target
            self.w_pl, self.branch = sim.w_pl, sim.branch
            for event in sim.events[self._seen:]:
                self._events.append((self.reached, str(event)))
            self._seen = len(sim.events)
            if frames.t.size:
                yield self._batch(sim, frames)
            if sim.done:
                self.state = 'done'
                self.completed += 1
                self.t_end = self.reached
                self._events.append((self.reached, f'passage {self.passages} done'))
                self._foundation = sim.foundation
                self._spare = Simulation(sim.track.params, track=sim.track,
                                         foundation=self._foundation)
                self.sim = self.velocity = None


def _ns(seconds):
    return max(0, round(seconds * 1e9))


class TrackResponse(Node):
    """The node: odometry in; displacement, grid, plastic deformation and status out."""

    def __init__(self):
        super().__init__('track_response', automatically_declare_parameters_from_overrides=True)
        self.params, self.settings = read_parameters(self, SETTINGS)
        check_settings(self.settings)
        refuse_changes(self)
        s = self.settings
        self.grid_x = np.arange(self.params.nodes()) * self.params.domain.dx
        self._follower = Follower(self.params, s['velocity_tolerance'])
        self._lock = threading.Lock()        # status counters, shared by both threads
        self._wake = threading.Condition()   # newest accepted sample for the worker
        self._pending = {}                   # train -> its newest (sample, receive time)
        self._stopping = False
        self._last = None                    # newest accepted Sample (callback thread)
        self._warned = {}
        self._counts = Counter()
        self._refused = Counter()
        self._timeline = []                  # events not yet in a status message
        self._latency = deque(maxlen=1000)
        self._passage_clock = None           # [wall at entry, busy seconds] of the passage
        self._mark = None                    # when the worker's time was last booked
        self._rates = (None, None)
        self._published_pl = None
        self._rerun_state_due = False      # w_pl changed since Rerun last got it

        self._recorder = None
        if s['mcap_path']:
            Path(s['mcap_path']).parent.mkdir(parents=True, exist_ok=True)
            self._recorder = McapRecorder(s['mcap_path'])
        self._rerun = None
        if s['rrd_path'] or s['rerun_url']:
            from transrad_ros.io.rerun_sink import RerunSink  # ~1 s to import: only when used
            if s['rrd_path']:
                Path(s['rrd_path']).parent.mkdir(parents=True, exist_ok=True)
            self._rerun = RerunSink(s['rrd_path'] or None, self.grid_x,
                                    url=s['rerun_url'] or None)
        self._pub = {}
        for key, kind, qos in (('displacement', Float64MultiArray, 1000),
                               ('grid', Float64MultiArray, LATCHED_QOS),
                               ('plastic_deformation', Float64MultiArray, LATCHED_QOS),
                               ('parameters', String, LATCHED_QOS),
                               ('status', String, 10)):
            self._pub[key] = self.create_publisher(kind, f'track/{key}', qos)
            if self._recorder is not None:
                self._recorder.add_topic(self._pub[key].topic_name,
                                         f'{kind.__module__.split(".")[0]}/msg/{kind.__name__}',
                                         qos if qos is LATCHED_QOS else None)
        self._sub = self.create_subscription(Odometry, 'train/odometry', self._on_odometry,
                                             ODOMETRY_QOS, raw=True)
        if self._recorder is not None:
            self._recorder.add_topic(self._sub.topic_name, 'nav_msgs/msg/Odometry', ODOMETRY_QOS)
        self._layout_dim = MultiArrayDimension(label='x', size=self.grid_x.size,
                                               stride=self.grid_x.size)
        self._send('grid', self._array(self.grid_x), 0.0)
        self._send('parameters', String(data=json.dumps(
            {'case': to_flat(self.params), 'settings': s})), 0.0)
        self._worker = threading.Thread(target=self._work, name='track_response:solver',
                                        daemon=True)
        self._worker.start()
        self.create_timer(s['status_period'], self._publish_status)
        self.get_logger().info(
            f'{self.grid_x.size} nodes over {self.params.domain.L:g} m, f_max '
            f'{self.params.numerics.f_max:g} Hz; waiting for {self._sub.topic_name}')

    # -- output ------------------------------------------------------------------------
    def _array(self, values):
        msg = Float64MultiArray(data=array('d', np.ascontiguousarray(values, float).tobytes()))
        msg.layout.dim = [self._layout_dim]
        return msg

    def _send(self, key, msg, t):
        """Publish one message and record the same CDR bytes at simulation time t [s]."""
        data = serialize_message(msg)
        publisher = self._pub[key]
        publisher.publish(data)
        if self._recorder is not None:
            self._recorder.write(publisher.topic_name, data, _ns(t))

    def _warn(self, kind, text):
        now = time.monotonic()
        if now - self._warned.get(kind, -math.inf) >= _WARN_PERIOD:
            self._warned[kind] = now
            self.get_logger().warning(text)

    # -- input (executor thread) ----------------------------------------------------------
    def _on_odometry(self, raw):
        received = time.monotonic()
        msg = deserialize_message(raw, Odometry)
        s = self.settings
        sample, reason = check_odometry(msg, self._last, self.params.domain.L,
                                        s['position_tolerance'], s['max_speed'])
        with self._lock:
            self._counts['odometry'] += 1
            if reason is not None:
                self._refused[reason] += 1
                count = self._refused[reason]
        if self._recorder is not None:
            log_t = sample.t if reason is None else (self._last.t if self._last else 0.0)
            self._recorder.write(self._sub.topic_name, raw, _ns(log_t))
        if reason is not None:
            self._warn(reason, f'refused odometry ({reason}, {count} so far): t = {sample.t!r} '
                               f's, x = {sample.x!r} m, v = {sample.v!r} m/s')
            return
        self._last = sample
        with self._wake:
            self._pending[sample.train] = (sample, received)
            self._wake.notify()

    # -- solver (worker thread) -----------------------------------------------------------
    def _work(self):
        while True:
            with self._wake:
                self._wake.wait_for(lambda: self._stopping or self._pending)
                if self._stopping:
                    return
                sample, received = self._pending.pop(min(self._pending))   # oldest train
            self._follow(sample, received)

    def _follow(self, sample, received):
        follower = self._follower
        entered = follower.passages
        self._mark = time.monotonic()
        published = None    # when the last frame for this sample went out
        try:
            for batch in follower.follow(sample, SLICE):
                if follower.passages != entered:
                    entered = follower.passages
                    self._passage_clock = [self._mark, 0.0]
                if self._publish_batch(batch):
                    published = time.monotonic()
                self._report()
                if self._stopping:
                    return
        except Exception as error:  # noqa: B902 - the solver's or a publisher's, reported
            if self._stopping or not self.context.ok():
                return                      # shutting down: publishers are gone
            self.get_logger().error(f'passage {follower.passages} abandoned: {error!r}')
            follower.abort(sample.t, error)
        if published is not None:
            with self._lock:
                self._latency.append(published - received)
        self._report()

    def _report(self):
        """Book the worker's time since the last call to the passage; send new events."""
        follower = self._follower
        now = time.monotonic()
        events = follower.drain_events()
        with self._lock:
            if self._passage_clock is not None and follower.t_entry is not None:
                self._passage_clock[1] += now - self._mark
                wall0, busy = self._passage_clock
                solved = follower.reached - follower.t_entry
                self._rates = (solved / max(now - wall0, 1e-9), solved / max(busy, 1e-9))
                if follower.state == 'done':
                    self._passage_clock = None
            self._timeline.extend({'t': t, 'text': text} for t, text in events)
        self._mark = now
        for t, text in events:
            self.get_logger().info(f't = {t:.6f} s: {text}')
            if self._rerun is not None:
                self._rerun.log_event(t, text)
        if events:
            self._publish_status()

    def _publish_batch(self, batch):
        s = self.settings
        keep = np.ones(batch.t.size, bool) if batch.index is None else (
            batch.index % s['decimation'] == 0)
        chosen = np.flatnonzero(keep)
        lag = self._last.t - batch.t[-1]
        if chosen.size > 1 and lag > s['max_lag']:
            self._warn('lag', f'{lag:.4f} s behind the odometry stamps: publishing only the '
                              'newest frame of each slice')
            chosen = chosen[-1:]
        with self._lock:
            self._counts['frames_skipped'] += batch.t.size - chosen.size
        plastic = self._follower.w_pl
        if batch.index is not None and not np.array_equal(plastic, self._published_pl):
            self._published_pl = plastic.copy()
            self._send('plastic_deformation', self._array(plastic), batch.t[-1])
            self._rerun_state_due = True
        for k in chosen:
            self._send('displacement', self._array(batch.w[k]), batch.t[k])
            with self._lock:
                self._counts['frames_published'] += 1
                count = self._counts['frames_published']
            if self._rerun is not None and count % s['rerun_decimation'] == 0:
                self._log_rerun(batch, k)
        if self._rerun is not None and batch.index is not None:
            self._rerun.log_scalar('lag_ms', batch.t[-1], 1e3 * lag)
        return chosen.size > 0

    def _log_rerun(self, batch, k):
        t, x_load = batch.t[k], batch.x_load[k]
        state = (self._published_pl, self._follower.branch) if self._rerun_state_due else (
            None, None)
        self._rerun_state_due = False
        self._rerun.log_frame(t, batch.w[k], x_load, w_pl=state[0], branch=state[1])
        if batch.index is not None:
            w_load = under_load(self.grid_x, batch.w[k][None], [x_load])[0]
            self._rerun.log_scalar('w_load_mm', t, 1e3 * w_load)
            self._rerun.log_scalar('power_kW', t, 1e-3 * batch.power[k])

    # -- status (either thread) -----------------------------------------------------------
    def status(self):
        """Return the node's state as a JSON-ready dict, taking the events not yet sent."""
        follower = self._follower
        with self._lock:
            latency = np.array(self._latency)
            timeline, self._timeline = self._timeline, []
            stamp = self._last.t if self._last is not None else None
            reached = follower.reached
            report = {
                'state': follower.state, 'passages': follower.passages,
                'passages_done': follower.completed, 'passages_failed': follower.failed,
                'passage': None if follower.t_entry is None else {
                    'index': follower.passages, 't_entry': follower.t_entry,
                    't_end': follower.t_end, 'velocity': follower.entry_velocity,
                    'energy_input_J': follower.energy},
                'stamp': stamp, 'reached': reached,
                'lag_s': None if stamp is None or reached is None else stamp - reached,
                'real_time_factor': self._rates[0], 'capacity': self._rates[1],
                'latency_s': None if latency.size == 0 else {
                    'last': float(latency[-1]), 'median': float(np.median(latency)),
                    'p95': float(np.percentile(latency, 95)), 'max': float(latency.max())},
                'odometry_received': self._counts['odometry'],
                'odometry_refused': dict(self._refused),
                'frames_published': self._counts['frames_published'],
                'frames_skipped': self._counts['frames_skipped'],
                'cpu_s': time.process_time(),
                'events': timeline,
            }
        return report

    def _publish_status(self):
        report = self.status()
        self._send('status', String(data=json.dumps(report)), report['stamp'] or 0.0)

    # -- shutdown --------------------------------------------------------------------------
    def close(self):
        """Stop the worker, then finish the MCAP file and the Rerun recording; idempotent."""
        with self._wake:
            self._stopping = True
            self._wake.notify()
        self._worker.join()
        if self._recorder is not None:
            self._recorder.close()
        if self._rerun is not None:
            try:
                self._rerun.close()
            except RuntimeError as error:
                self.get_logger().warning(f'Rerun viewer: {error}')


def _spin(node, executor):
    try:
        executor.spin()
    finally:
        node.close()


def main(args=None):
    """Run the node until SIGINT or SIGTERM; exit status 1 on invalid parameters."""
    return run_node('track_response', TrackResponse, _spin, args)


if __name__ == '__main__':
    sys.exit(main())
