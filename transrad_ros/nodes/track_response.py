"""track_response: the beam's displacement, computed as a train's odometry arrives.

The node is wiring around :mod:`transrad_ros.passage`: a thread of its own takes the
odometry (:mod:`~transrad_ros.nodes.taking`, out of the executor, which serves the timers
and services), checks and records each message (:class:`~transrad_ros.passage.Gate`) and
hands the newest accepted one of each train to a worker thread; the worker runs the passages
(:class:`~transrad_ros.passage.Follower`) and publishes what it computes, so a slow solver
never stalls message handling, and one that lags by more than a passage still computes every
passage. The odometry is the train's leading axle; the axles behind it are the case's
(``train.axle_offsets``, ``train.axle_loads``, published in ``track/parameters``), and a
passage ends when the last of them is ``numerics.tail`` past x = L.

A time jump (a stamp more than ``time_jump_forward`` s ahead of the newest accepted one, or
more than ``time_jump_backward`` s behind it, e.g. a simulator restarted at t = 0), once the
next message confirms it, resets the passage with a warning, keeping the foundation state;
a lone outlier is refused and counted. The ``~/reset`` service (std_srvs/Trigger) resets
the passage and the foundation, as a restart of the node would. What goes out, and how it
is stamped and recorded: :mod:`transrad_ros.nodes.outputs`; the status:
:mod:`transrad_ros.nodes.track_status`; the node's own parameters:
:mod:`transrad_ros.nodes.track_settings`.
"""
import gc
import json
import sys
import threading
import time

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from transrad_ros.core.model.params import to_flat
from transrad_ros.core.solvers.threads import one_blas_thread
from transrad_ros.nodes.parameters import command_line_parameters, read_parameters
from transrad_ros.nodes.outputs import open_recordings, Outputs
from transrad_ros.nodes.qos import odometry_qos
from transrad_ros.nodes.runner import run_node, Throttled, usage, wants_help
from transrad_ros.nodes.taking import Taker, TakenElsewhere
from transrad_ros.nodes.track_settings import check_settings, SETTINGS
from transrad_ros.nodes.track_status import Stats
from transrad_ros.nodes.wire import ODOMETRY_TOPIC, odometry_fields
from transrad_ros.passage import Follower, Gate, TrainRefused

_WARN_PERIOD = 1.0  # [s] between two warnings or errors of one kind (runner.Throttled)
SWITCH_INTERVAL = 2e-4  # [s] between GIL hand-overs of the threads (Python: 5e-3; see main)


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
        self.grid_x = np.arange(self.params.nodes()) * self.params.domain.dx
        self._follower = Follower(self.params, s['velocity_tolerance'], s['decimation'])
        self._gate = Gate(self.params.domain.L, s['position_tolerance'], s['max_speed'],
                          s['time_jump_forward'], s['time_jump_backward'])
        self._wake = threading.Condition()   # newest accepted sample for the worker
        self._input = threading.Lock()       # the gate and the newest sample (input, ~/reset)
        self._pending = {}                   # train -> its newest (sample, receive time)
        self._reset = None                   # (t, reason, undeform) for the worker to apply
        self._stopping = False
        self._last = None                    # newest accepted Sample (input thread)
        self._unlogged = []                  # (t, text) events not yet sent to Rerun
        self.stats = Stats()                 # the status counters, shared by the threads
        self._throttled = Throttled(self.get_logger(), _WARN_PERIOD)

        self._recorder, self._rerun = open_recordings(
            s, self.get_namespace(), self.get_name(), self.grid_x, self._on_recording_error)
        self.out = Outputs(self, self.grid_x, self._recorder, self._rerun,
                           s['rerun_decimation'])
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.out.send('grid', self.out.array(self.grid_x), 0.0)
        self.out.send('parameters', String(data=json.dumps(
            {'case': to_flat(self.params), 'settings': s})), 0.0)
        self._worker = threading.Thread(target=self._work, name='track_response:solver',
                                        daemon=True)
        # what exists now (modules, the solver's set-up) goes to the permanent generation,
        # which a full collection skips: a full collection of it stalls the frames
        gc.freeze()
        self._worker.start()
        # on a steady clock: status is wall time, and with use_sim_time and no /clock the
        # node's own clock stands still (the odometry stamps are the simulation time)
        self.create_timer(s['status_period'], self._publish_status,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        topic = self.resolve_topic_name(ODOMETRY_TOPIC)
        self.get_logger().info(   # the first line logged: rclpy's inspect.getmodule, 0.1 s
            f'{self.grid_x.size} nodes over {self.params.domain.L:g} m, f_max '
            f'{self.params.band_limit():g} Hz; waiting for {topic}')
        if self._recorder is not None:
            self._recorder.add_topic(topic, 'nav_msgs/msg/Odometry')
        # last, once all is ready: a publisher that waits for this match (the simulator)
        # starts at once, and what it sends while the node is still busy here queues up
        self._sub = self.create_subscription(
            Odometry, topic, self._take_odometry, odometry_qos(s['odometry_reliability']),
            callback_group=TakenElsewhere(), raw=True)
        self._taker = Taker(self._sub, self.context, self._on_input_error)
        self._taker.start()

    def _on_recording_error(self, error):
        """Report, once, the write error that stopped the recording (writer thread)."""
        self.get_logger().error(f'recording to {self._recorder.path} stopped: {error}; '
                                'publishing goes on, the losses are counted in track/status')

    # -- input (the taker's thread: taking.Taker) -----------------------------------------
    def _on_input_error(self, error):
        self.get_logger().error(f'odometry no longer taken: {error!r}')

    def _take_odometry(self, raw, info):
        """Check, count and record one message, and hand an accepted one to the worker."""
        with self._input:
            self._accept(raw, info, time.monotonic())

    def _accept(self, raw, info, received):
        verdict = self._gate.check(*odometry_fields(raw))
        sample, reason = verdict.sample, verdict.refused
        count = self.stats.odometry(info.get('publication_sequence_number'), reason)
        if self._recorder is not None:   # times as rosbag2 records them
            self._recorder.write(self._sub.topic_name, raw, info['received_timestamp'],
                                 info['source_timestamp'])
        if reason is not None:
            self._throttled('warning', f'refused odometry: {reason}', (
                f'refused odometry ({reason}, {count} so far; all counts in track/status): '
                f't = {sample.t!r} s, x = {sample.x!r} m, v = {sample.v!r} m/s'))
            return
        if verdict.jump is not None:
            self.stats.jumps += 1
            self._throttled('warning', 'time jump', (
                f'time jump at t = {sample.t!r} s ({verdict.jump}): the passage is reset, the '
                'foundation state kept'))
            self._request_reset(sample.t, f'time jump, {verdict.jump}', undeform=False)
        self._last = sample
        with self._wake:
            replaced = self._pending.get(sample.train, (None,))[0]
            self._pending[sample.train] = (sample, received)
            self._wake.notify()
        self.stats.replaced(replaced)

    def _request_reset(self, t, reason, undeform):
        """Have the worker reset the follower before it takes the next sample."""
        with self._wake:
            self._pending.clear()
            self._reset = (t, reason, undeform)
            self._wake.notify()

    def _on_reset(self, request, response):
        """~/reset: forget the timeline, the passage and the foundation state."""
        with self._input:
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
                self.stats.stop_clock()
                self._report()
            else:
                self._follow(sample, received)

    def _follow(self, sample, received):
        follower = self._follower
        self.stats.mark = time.monotonic()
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
            with self.stats.lock:
                self.stats.latency.append(published - received)
        self._report()

    def _report(self):
        """Book the worker's time since the last call to the passage; send new events.

        The passage's events go out at INFO and in a status message at once; a slice's
        summary of its branch changes, and each of them, at DEBUG (rclpy's logger reads its
        caller's source at every call: 1-2 ms, once per report at most), into the next
        status and, with the next passage event, to Rerun.
        """
        follower = self._follower
        now = time.monotonic()
        events, summaries = follower.drain_events(), follower.drain_summaries()
        self.stats.book(follower, sorted(events + summaries), now)
        details = follower.drain_details()
        logger = self.get_logger()
        if events:          # one line per report
            logger.info('\n'.join(f't = {t:.6f} s: {text}' for t, text in events))
        for t, text in follower.drain_warnings():
            logger.warning(f't = {t:.6f} s: {text}')
        if (summaries or details) and logger.is_enabled_for(LoggingSeverity.DEBUG):
            logger.debug('\n'.join([f't = {t:.6f} s: {text}' for t, text in summaries]
                                   + [f't = {t:.6f} s: {e.moves}' for t, e in details]))
        if self._rerun is not None:
            self._unlogged.extend(summaries + events)
            if events:
                self._log_to_rerun()
        if events:
            self._publish_status()

    def _log_to_rerun(self):
        """Send the events not yet in Rerun's text log, in one call."""
        unlogged, self._unlogged = sorted(self._unlogged), []
        self._rerun.log_events([t for t, _ in unlogged], [text for _, text in unlogged])

    def _publish_batch(self, batch):
        s = self.settings
        keep = np.ones(batch.t.size, bool) if batch.index is None else (
            batch.index % s['decimation'] == 0)
        chosen = np.flatnonzero(keep)
        lag = self._last.t - batch.t[-1]
        if chosen.size > 1 and lag > s['max_lag']:
            self._throttled('warning', 'lag', f'{lag:.4f} s behind the odometry stamps: '
                            'publishing only the newest frame of each slice (fewer steps a '
                            'sample keep up: numerics.substeps, docs/trains.md)')
            chosen = chosen[-1:]
        self.stats.frames(skipped=batch.t.size - chosen.size)
        self.out.publish(batch, chosen, self._follower.w_pl, self._follower.branch,
                         lambda: self.stats.frames(published=1), lag)
        return chosen.size > 0

    # -- status (either thread) -----------------------------------------------------------
    def status(self):
        """Return the node's state as a JSON-ready dict, taking the events not yet sent."""
        return self.stats.report(self._follower, self._last, self._recorder,
                                 self._sub.get_publisher_count())

    def _publish_status(self):
        report = self.status()
        self.out.send('status', String(data=json.dumps(report)), report['stamp'] or 0.0)

    # -- shutdown --------------------------------------------------------------------------
    def close(self):
        """Stop taking input and the worker, then finish the recordings; idempotent."""
        self._taker.stop()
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
                self._log_to_rerun()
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

    The input, the solver's thread, Rerun's sink and the MCAP recorder's feeder share the GIL
    (the MCAP file's writer is a process of its own); a switch interval of 0.2 ms (Python's
    default: 5 ms) bounds how long the input waits for it while the solver runs. BLAS runs
    on one thread for the node's life, set-up included: its threads would spin for the cores
    the solver, the input and the recorders need.
    """
    if wants_help(args):
        print(usage('track_response', __doc__.split('\n', 1)[0], SETTINGS))
        return 0
    sys.setswitchinterval(SWITCH_INTERVAL)
    with one_blas_thread():
        return run_node('track_response', TrackResponse, _spin, args)


if __name__ == '__main__':
    sys.exit(main())
