"""track_response: the beam's displacement, computed as a train's odometry arrives.

The node is wiring around :mod:`transrad_ros.passage`: the odometry callback checks and
records each message (:class:`~transrad_ros.passage.Gate`) and hands the newest accepted one
of each train to a worker thread; the worker runs the passages
(:class:`~transrad_ros.passage.Follower`) and publishes what it computes, so a slow solver
never stalls message handling, and one that lags by more than a passage still computes every
passage. The odometry is the train's leading axle; the axles behind it are the case's
(``train.axle_offsets``, ``train.axle_loads``, published in ``track/parameters``), and a
passage ends when the last of them is ``numerics.tail`` past x = L.

A time jump (a stamp more than ``time_jump_forward`` s ahead of the newest accepted one, or
more than ``time_jump_backward`` s behind it, e.g. a simulator restarted at t = 0) resets
the passage with a warning, keeping the foundation state; the ``~/reset`` service
(std_srvs/Trigger) resets it and the foundation, as a restart of the node would.

Time on the wire: ``track/displacement`` (std_msgs/Float64MultiArray, w [m] at the nodes of
``track/grid``) has no header, so each frame is published right after its stamped twin on
``track/deflection`` (sensor_msgs/PointCloud2, frame ``track``, header.stamp the simulation
time): float32 x, y = 0, z = w [m] for RViz and Foxglove to draw, and float64 ``w``, equal to
the Float64MultiArray's data. In the MCAP file the log time is the system clock at
recording, non-decreasing, as ``ros2 bag record`` logs it; the publish time of the node's
own outputs is their simulation time (that of odometry is its source timestamp).
"""
from array import array
from collections import Counter, deque
import gc
import json
import math
from pathlib import Path
import sys
import threading
import time

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import Trigger

from transrad_ros.core.linear.under_load import under_load
from transrad_ros.core.model.describe import Setting
from transrad_ros.core.model.params import ParameterError, to_flat
from transrad_ros.core.solvers.threads import one_blas_thread
from transrad_ros.io.mcap_sink import McapRecorder
from transrad_ros.nodes.parameters import command_line_parameters, read_parameters
from transrad_ros.nodes.qos import LATCHED_QOS, odometry_qos
from transrad_ros.nodes.runner import run_node, usage, wants_help
from transrad_ros.nodes.wire import odometry_fields, SequenceGaps, StampedCloud
from transrad_ros.passage import Follower, Gate, TrainRefused

#: The node's own parameters (the case's are the core's fields, core.model.describe.PARAMETERS).
SETTINGS = {
    'mcap_path': Setting('', 'MCAP file of all inputs and outputs', "'' records none", ''),
    'rrd_path': Setting('', 'Rerun recording', "'' writes none", ''),
    'rerun_url': Setting('', 'Rerun viewer to stream to, e.g. rerun+http://...:9876/proxy',
                         "'' streams to none", ''),
    'velocity_tolerance': Setting('', 'relative speed change that restarts the solver',
                                  'finite, > 0', 0.02),
    'position_tolerance': Setting('m', 'allowed |x - (x_prev + v dt)| between two messages',
                                  'finite, > 0', 0.5),
    'max_speed': Setting('m/s', 'faster odometry is refused', 'finite, > 0', 1000.0),
    'max_lag': Setting('s', 'behind the stamps, only each slice\'s last frame goes out',
                       'finite, > 0', 0.1),
    'decimation': Setting('', 'publish every n-th solver frame', '>= 1', 1),
    'rerun_decimation': Setting('', 'log every n-th published frame to Rerun (1-3 ms each)',
                                '>= 1', 10),
    'status_period': Setting('s', 'wall time between track/status messages', 'finite, > 0',
                             0.5),
    'time_jump_forward': Setting('s', 'a stamp this far ahead of the last one resets the '
                                 'passage', 'finite, > 0', 10.0),
    'time_jump_backward': Setting('s', 'a stamp this far behind the last one resets the '
                                  'passage', 'finite, > 0', 0.1),
    'odometry_reliability': Setting('', 'QoS reliability of the odometry subscription',
                                    "'best_effort' (any publisher) or 'reliable'",
                                    'best_effort'),
}
#: A point of track/deflection: float32 x, y, z for viewers, float64 w [m] exact.
POINT = np.dtype({'names': ['x', 'y', 'z', 'w'], 'formats': ['<f4', '<f4', '<f4', '<f8'],
                  'offsets': [0, 4, 8, 16], 'itemsize': 24})
_WARN_PERIOD = 1.0  # [s] between two warnings or errors of one kind (TrackResponse._throttled)
ODOMETRY_BATCH = 100  # messages one executor wake takes at most
SWITCH_INTERVAL = 2e-4  # [s] between GIL hand-overs of the threads (Python: 5e-3; see main)


def check_settings(settings):
    """Refuse settings outside their range, naming the parameter."""
    for name in ('velocity_tolerance', 'position_tolerance', 'max_speed', 'max_lag',
                 'status_period', 'time_jump_forward', 'time_jump_backward'):
        if not (math.isfinite(settings[name]) and settings[name] > 0):
            raise ParameterError(f'{name} must be a finite number > 0, got {settings[name]!r}')
    if settings['odometry_reliability'] not in ('best_effort', 'reliable'):
        raise ParameterError("odometry_reliability must be 'best_effort' or 'reliable', got "
                             f"{settings['odometry_reliability']!r}")
    for name in ('decimation', 'rerun_decimation'):
        if settings[name] < 1:
            raise ParameterError(f'{name} must be an integer >= 1, got {settings[name]!r}')


def _ns(seconds):
    return max(0, round(seconds * 1e9))


class TrackResponse(Node):
    """The node: odometry in; displacement, deflection, grid, plastic deformation, status out.

    Also serves ``~/reset`` (std_srvs/Trigger).
    """

    def __init__(self, args=None):
        super().__init__('track_response', automatically_declare_parameters_from_overrides=True,
                         parameter_overrides=command_line_parameters(args, 'track_response'))
        self.params, self.settings = read_parameters(self, SETTINGS)
        check_settings(self.settings)
        s = self.settings
        # BLAS on one thread for the node's life: its threads spin for cores the solver,
        # the executor and the recorder need (the shipped config's set-up: 82 s with two
        # threads against 29 s with one, beside another busy process on 2 cores)
        self._blas = one_blas_thread().__enter__()
        self.grid_x = np.arange(self.params.nodes()) * self.params.domain.dx
        self._follower = Follower(self.params, s['velocity_tolerance'], s['decimation'])
        self._gate = Gate(self.params.domain.L, s['position_tolerance'], s['max_speed'],
                          s['time_jump_forward'], s['time_jump_backward'])
        self._lock = threading.Lock()        # status counters, shared by both threads
        self._wake = threading.Condition()   # newest accepted sample for the worker
        self._pending = {}                   # train -> its newest (sample, receive time)
        self._reset = None                   # (t, reason, undeform) for the worker to apply
        self._stopping = False
        self._last = None                    # newest accepted Sample (callback thread)
        self._jumps = 0                      # time jumps seen
        self._gaps = SequenceGaps()          # odometry lost before it reached the node
        self._counts = Counter()
        self._refused = Counter()
        self._timeline = []                  # events not yet in a status message
        self._latency = deque(maxlen=1000)
        self._passage_clock = None           # [wall at entry, busy seconds] of the passage
        self._clocked = 0                    # passages whose clock was started
        self._mark = None                    # when the worker's time was last booked
        self._rates = (None, None)
        self._published_pl = None
        self._rerun_state_due = False      # w_pl changed since Rerun last got it
        self._logged = {}                    # kind of warning -> when it was last logged

        self._recorder = None
        if s['mcap_path']:
            Path(s['mcap_path']).parent.mkdir(parents=True, exist_ok=True)
            self._recorder = McapRecorder(s['mcap_path'], on_error=self._on_recording_error)
        self._rerun = None
        if s['rrd_path'] or s['rerun_url']:
            from transrad_ros.io.rerun_sink import RerunSink  # ~1 s to import: only when used
            if s['rrd_path']:
                Path(s['rrd_path']).parent.mkdir(parents=True, exist_ok=True)
            self._rerun = RerunSink(s['rrd_path'] or None, self.grid_x,
                                    url=s['rerun_url'] or None)
        self._pub = {}
        for key, kind, qos in (('displacement', Float64MultiArray, 1000),
                               ('deflection', PointCloud2, 1000),
                               ('grid', Float64MultiArray, LATCHED_QOS),
                               ('plastic_deformation', Float64MultiArray, LATCHED_QOS),
                               ('parameters', String, LATCHED_QOS),
                               ('status', String, 10)):
            self._pub[key] = self.create_publisher(kind, f'track/{key}', qos)
            if self._recorder is not None:
                self._recorder.add_topic(self._pub[key].topic_name,
                                         f'{kind.__module__.split(".")[0]}/msg/{kind.__name__}',
                                         qos if qos is LATCHED_QOS else None)
        points = np.zeros(self.grid_x.size, POINT)
        cloud = PointCloud2(
            height=1, width=self.grid_x.size, point_step=POINT.itemsize,
            row_step=POINT.itemsize * self.grid_x.size, is_bigendian=False, is_dense=True,
            fields=[PointField(name=name, offset=POINT.fields[name][1], count=1,
                               datatype=PointField.FLOAT64 if name == 'w' else PointField.FLOAT32)
                    for name in POINT.names])
        cloud.header.frame_id = 'track'
        self._cloud = StampedCloud(cloud, points)
        self._cloud.points['x'] = self.grid_x
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._layout_dim = MultiArrayDimension(label='x', size=self.grid_x.size,
                                               stride=self.grid_x.size)
        self._send('grid', self._array(self.grid_x), 0.0)
        self._send('parameters', String(data=json.dumps(
            {'case': to_flat(self.params), 'settings': s})), 0.0)
        self._worker = threading.Thread(target=self._work, name='track_response:solver',
                                        daemon=True)
        # what exists now (modules, the solver's set-up) goes to the permanent generation,
        # which a full collection skips: 1.6 ms instead of 77-121 ms, a stall of the frames
        # mid-passage (measured at dx 0.04 m)
        gc.freeze()
        self._worker.start()
        self.create_timer(s['status_period'], self._publish_status)
        topic = self.resolve_topic_name('train/odometry')
        self.get_logger().info(   # the first line logged: rclpy's inspect.getmodule, 0.1 s
            f'{self.grid_x.size} nodes over {self.params.domain.L:g} m, f_max '
            f'{self.params.numerics.f_max:g} Hz; waiting for {topic}')
        if self._recorder is not None:
            self._recorder.add_topic(topic, 'nav_msgs/msg/Odometry')
        # last, once all is ready: a publisher that waits for this match (the simulator)
        # starts at once, and what it sends while the node is still busy here queues up
        self._sub = self.create_subscription(
            Odometry, topic, self._on_odometry, odometry_qos(s['odometry_reliability']),
            raw=True)

    def _throttled(self, level, kind, text):
        """Log text at most once per `_WARN_PERIOD` for each kind (either thread).

        The first of each kind always goes out (a refusal's kind is its reason).

        rclpy's ``throttle_duration_sec`` finds its caller's source line before it decides:
        0.44 ms a call, even when it then says nothing: at every slice while the node lags.
        """
        now = time.monotonic()
        if now - self._logged.get(kind, -math.inf) >= _WARN_PERIOD:
            self._logged[kind] = now
            getattr(self.get_logger(), level)(text)

    # -- output ------------------------------------------------------------------------
    def _array(self, values):
        msg = Float64MultiArray(data=array('d', np.ascontiguousarray(values, float).tobytes()))
        msg.layout.dim = [self._layout_dim]
        return msg

    def _deflection(self, w, t):
        """Return the CDR of the point cloud of the beam deflected by w [m], stamped t [s]."""
        points = self._cloud.points
        points['z'] = w
        points['w'] = w
        return self._cloud.serialized(max(t, 0.0))

    def _send(self, key, msg, t):
        """Publish one message (or its CDR bytes) and record the same bytes, now, at t [s]."""
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        publisher = self._pub[key]
        publisher.publish(data)
        if self._recorder is not None:
            self._recorder.write(publisher.topic_name, data, publish_time_ns=_ns(t))

    def _on_recording_error(self, error):
        """Report, once, the write error that stopped the recording (writer thread)."""
        self.get_logger().error(f'recording to {self.settings["mcap_path"]} stopped: {error}; '
                                'publishing goes on, the losses are counted in track/status')

    # -- input (executor thread) ----------------------------------------------------------
    def _on_odometry(self, raw, info):
        """Take this message, then those that arrived meanwhile, in order: one executor wake.

        A wake of rclpy's executor costs 0.3-0.5 ms on this machine, half a core at 1 kHz;
        taking one more message from the subscription a small part of it. While the solver
        holds the GIL messages queue, and one wake takes them all (at most `ODOMETRY_BATCH`,
        so that timers and services still run).
        """
        self._take_odometry(raw, info)
        with self._sub.handle:
            for _ in range(ODOMETRY_BATCH - 1):
                taken = self._sub.handle.take_message(Odometry, True)
                if taken is None:
                    break
                self._take_odometry(*taken)

    def _take_odometry(self, raw, info):
        received = time.monotonic()
        verdict = self._gate.check(*odometry_fields(raw))
        sample, reason = verdict.sample, verdict.refused
        with self._lock:
            self._counts['odometry'] += 1
            self._gaps.receive(info.get('publication_sequence_number'))
            if reason is not None:
                self._refused[reason] += 1
                count = self._refused[reason]
        if self._recorder is not None:   # times as rosbag2 records them
            self._recorder.write(self._sub.topic_name, raw, info['received_timestamp'],
                                 info['source_timestamp'])
        if reason is not None:
            self._throttled('warning', f'refused odometry: {reason}', (
                f'refused odometry ({reason}, {count} so far; all counts in track/status): '
                f't = {sample.t!r} s, x = {sample.x!r} m, v = {sample.v!r} m/s'))
            return
        if verdict.jump is not None:
            self._jumps += 1
            self._throttled('warning', 'time jump', (
                f'time jump at t = {sample.t!r} s ({verdict.jump}): the passage is reset, the '
                'foundation state kept'))
            self._request_reset(sample.t, f'time jump, {verdict.jump}', undeform=False)
        self._last = sample
        with self._wake:
            self._pending[sample.train] = (sample, received)
            self._wake.notify()

    def _request_reset(self, t, reason, undeform):
        """Have the worker reset the follower before it takes the next sample."""
        with self._wake:
            self._pending.clear()
            self._reset = (t, reason, undeform)
            self._wake.notify()

    def _on_reset(self, request, response):
        """~/reset: forget the timeline, the passage and the foundation state."""
        self._gate.reset()
        t = self._last.t if self._last is not None else 0.0
        self._request_reset(t, 'requested on ~/reset', undeform=True)
        self.get_logger().warning('reset requested: the next train meets the undeformed track')
        response.success = True
        response.message = 'reset: the next train starts a new passage on the undeformed track'
        return response

    # -- solver (worker thread) -----------------------------------------------------------
    def _work(self):
        while True:
            with self._wake:
                self._wake.wait_for(lambda: self._stopping or self._pending or self._reset)
                if self._stopping:
                    return
                reset, self._reset = self._reset, None
                if reset is None:
                    sample, received = self._pending.pop(min(self._pending))   # oldest train
            if reset is not None:
                self._follower.reset(*reset)
                self._passage_clock = None
                self._report()
            else:
                self._follow(sample, received)

    def _follow(self, sample, received):
        follower = self._follower
        self._mark = time.monotonic()
        published = None    # when the last frame for this sample went out
        try:
            for batch in follower.follow(sample):   # by slices: it publishes between
                if self._publish_batch(batch):
                    published = time.monotonic()
                self._report()
                if self._stopping or self._reset is not None:
                    return
        except TrainRefused as error:
            self._throttled('warning', 'train refused', f'{error}')
        except Exception as error:  # noqa: B902 - the solver's or a publisher's, reported
            if self._stopping or not self.context.ok():
                return                      # shutting down: publishers are gone
            self._throttled('error', 'passage abandoned',
                            f'passage {follower.passages} abandoned: {error!r}')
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
            if follower.passages != self._clocked:     # entered since the last report
                self._clocked = follower.passages
                self._passage_clock = [self._mark, 0.0]
            if self._passage_clock is not None and follower.t_entry is not None:
                self._passage_clock[1] += now - self._mark
                wall0, busy = self._passage_clock
                solved = follower.reached - follower.t_entry
                self._rates = (solved / max(now - wall0, 1e-9), solved / max(busy, 1e-9))
                if follower.state == 'done':
                    self._passage_clock = None
            self._timeline.extend({'t': t, 'text': text} for t, text in events)
        self._mark = now
        details = follower.drain_details()
        logger = self.get_logger()
        if events:          # one line per report: rclpy's logger reads its caller's source
            logger.info('\n'.join(f't = {t:.6f} s: {text}' for t, text in events))
        if details and logger.is_enabled_for(LoggingSeverity.DEBUG):
            logger.debug('\n'.join(f't = {t:.6f} s: {text}' for t, text in details))
        if self._rerun is not None:
            self._rerun.log_events([t for t, _ in events], [text for _, text in events])
        if events:
            self._publish_status()

    def _publish_batch(self, batch):
        s = self.settings
        keep = np.ones(batch.t.size, bool) if batch.index is None else (
            batch.index % s['decimation'] == 0)
        chosen = np.flatnonzero(keep)
        lag = self._last.t - batch.t[-1]
        if chosen.size > 1 and lag > s['max_lag']:
            self._throttled('warning', 'lag', f'{lag:.4f} s behind the odometry stamps: '
                            'publishing only the newest frame of each slice')
            chosen = chosen[-1:]
        with self._lock:
            self._counts['frames_skipped'] += batch.t.size - chosen.size
        plastic = self._follower.w_pl
        if batch.index is not None and not np.array_equal(plastic, self._published_pl):
            self._published_pl = plastic.copy()
            self._send('plastic_deformation', self._array(plastic), batch.t[-1])
            self._rerun_state_due = True
        for k in chosen:
            self._send('deflection', self._deflection(batch.w[k], batch.t[k]), batch.t[k])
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
                'resets': follower.resets, 'time_jumps': self._jumps,
                'trains_refused': follower.refused_trains,
                'odometry_received': self._counts['odometry'],
                'odometry_lost': self._gaps.lost,
                'odometry_refused': dict(self._refused),
                'frames_published': self._counts['frames_published'],
                'frames_skipped': self._counts['frames_skipped'],
                'recording': None if self._recorder is None else {
                    'path': str(self._recorder.path),
                    'error': None if self._recorder.error is None else str(self._recorder.error),
                    'messages_dropped': self._recorder.dropped},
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
            try:
                self._recorder.close()
            except RuntimeError:
                pass                    # reported when it happened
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
    """Run the node until SIGINT or SIGTERM; exit status 1 on invalid parameters.

    The executor and the solver's thread share the GIL; a switch interval of 0.2 ms (Python's
    default: 5 ms) bounds how long the executor waits for it while the solver runs. Measured
    at time_scale 1.0 it did not change the node's real-time factor (README).
    """
    if wants_help(args):
        print(usage('track_response', __doc__.split('\n', 1)[0], SETTINGS))
        return 0
    sys.setswitchinterval(SWITCH_INTERVAL)
    return run_node('track_response', TrackResponse, _spin, args)


if __name__ == '__main__':
    sys.exit(main())
