"""train_simulator: the odometry of one or more train passages, so a run needs nothing else.

The train moves along the track from ``start_position`` (before the domain, x < 0) to
``end_position`` at the case's speed (``load.speed`` in m/s or as a fraction of the soft
side's c_min, from the same core parameters the track node reads), optionally accelerating
or braking. Stamps come from a simulated clock that starts at 0, so they are the solver's
time; they are published at ``time_scale`` simulated seconds per wall second, slow enough
for the track node to keep up. The node exits when every passage is published and
acknowledged.
"""
import json
import math
import sys
import threading
import time

from nav_msgs.msg import Odometry
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import String

from transrad_ros.core.model.describe import Setting
from transrad_ros.core.model.params import ParameterError
from transrad_ros.nodes.outputs import topic
from transrad_ros.nodes.parameters import command_line_parameters, read_parameters
from transrad_ros.nodes.qos import ODOMETRY_QOS
from transrad_ros.nodes.runner import run_node, usage, wants_help
from transrad_ros.nodes.wire import FRAME_ID, ODOMETRY_TOPIC, set_stamp

SETTINGS = {
    'start_position': Setting('m', 'where each passage starts, before the domain', '< 0',
                              -10.0),
    'end_position': Setting('m', 'where each passage ends (the leading axle); 0: domain.L + '
                            'the train\'s length + numerics.tail + 1 m', '> 0, or 0', 0.0),
    'rate': Setting('Hz', 'odometry messages per simulated second', 'finite, > 0', 1000.0),
    'passages': Setting('', 'number of passages', '>= 1', 1),
    'pause': Setting('s', 'simulated time between two passages', '>= 0', 0.1),
    'acceleration': Setting('m/s^2', 'constant over each passage; negative brakes', 'finite',
                            0.0),
    'time_scale': Setting('', 'simulated seconds per wall second', 'finite, > 0', 0.05),
    'wait_for_subscriber': Setting('s', 'wall time to wait for the track node to match the '
                                   'odometry; 0: no wait', '>= 0', 30.0),
}
_END_MARGIN = 1.0  # [m] past where the track node ends a passage (the last axle tail m past L)


def trajectory(v0, start, end, rate, passages, pause, acceleration):
    """Yield (t [s], x [m], v [m/s]) of each message, passage after passage.

    A passage ends at the first sample at or past `end`, or where a braking train stops.

    Parameters
    ----------
    v0 : float
        Speed at the start of each passage [m/s].
    start, end : float
        First and last position [m].
    rate : float
        Messages per simulated second.
    passages : int
        Number of passages.
    pause : float
        Simulated time between the last sample of a passage and the first of the next [s].
    acceleration : float
        [m/s^2], constant over each passage.

    Yields
    ------
    tuple of float
    """
    t0 = 0.0
    for _ in range(passages):
        k = 0
        while True:
            tau = k / rate
            v = v0 + acceleration * tau
            if v <= 0.0:
                break
            x = start + v0 * tau + 0.5 * acceleration * tau ** 2
            yield t0 + tau, x, v
            if x >= end:
                break
            k += 1
        t0 += tau + pause


def stop_position(v0, start, acceleration):
    """Where a braking train stops [m]; inf if it does not brake."""
    return start + v0 ** 2 / (-2.0 * acceleration) if acceleration < 0 else math.inf


class TrainSimulator(Node):
    """Publishes ``train/odometry`` for the configured passages."""

    def __init__(self, args=None):
        super().__init__('train_simulator', automatically_declare_parameters_from_overrides=True,
                         parameter_overrides=command_line_parameters(args, 'train_simulator'))
        self.params, s = read_parameters(self, SETTINGS)
        self.v0 = self.params.velocity()
        finish = self.params.exit_position()   # where the track node ends a passage
        self.end = s['end_position'] or finish + _END_MARGIN
        for name in ('rate', 'time_scale'):
            if not (math.isfinite(s[name]) and s[name] > 0):
                raise ParameterError(f'{name} must be a finite number > 0, got {s[name]!r}')
        if not s['start_position'] < 0.0:
            raise ParameterError(
                f'start_position must be before the domain (< 0), got {s["start_position"]!r}')
        if not self.end > 0.0:
            raise ParameterError(f'end_position must be > 0, got {s["end_position"]!r}')
        if s['passages'] < 1 or not s['pause'] >= 0.0 or not math.isfinite(s['acceleration']):
            raise ParameterError('passages must be >= 1, pause >= 0 and acceleration finite; '
                                 f'got {s["passages"]!r}, {s["pause"]!r}, {s["acceleration"]!r}')
        stop = stop_position(self.v0, s['start_position'], s['acceleration'])
        if s['passages'] > 1 and stop < self.end:
            raise ParameterError(
                f'acceleration: the train stops at x = {stop:.2f} m, before end_position '
                f'{self.end:.2f} m, and the next train would jump back; use passages: 1')
        if self.end < finish:
            self.get_logger().warning(
                f'end_position {self.end:g} m is short of domain.L + the train\'s length + '
                'numerics.tail: the track node will not finish the passage')
        self.settings = s
        self.published = 0
        self.finished = False
        self._samples = trajectory(self.v0, s['start_position'], self.end, s['rate'],
                                   s['passages'], s['pause'], s['acceleration'])
        self._next = next(self._samples)
        self._wall0 = None
        self._msg = Odometry()
        self._msg.header.frame_id = FRAME_ID
        self._msg.child_frame_id = 'train'
        self._msg.pose.pose.orientation.w = 1.0
        self.publisher = self.create_publisher(Odometry, ODOMETRY_TOPIC, ODOMETRY_QOS)
        self._heard = False         # a track node's status says it has matched the odometry
        self._status = self.create_subscription(String, topic('status'), self._on_status, 10)
        self.get_logger().info(
            f'{s["passages"]} passage(s) from {s["start_position"]:g} m to {self.end:g} m at '
            f'{self.v0:.3f} m/s ({self.v0 / self.params.soft_c_min():.3f} c_min), '
            f'{s["rate"]:g} Hz, {s["time_scale"]:g} x real time')

    def _on_status(self, msg):
        try:
            self._heard = self._heard or json.loads(msg.data).get('odometry_publishers', 0) > 0
        except (ValueError, AttributeError, TypeError):
            pass                        # not a track node's status

    def ready(self) -> bool:
        """Whether a subscriber has matched and, where a track node runs, it has matched us.

        The publisher sees a subscription match before the subscriber may have matched the
        publisher; a best-effort subscriber (the track node's default) drops what comes in
        between: the first tens of milliseconds of a passage. A track node's status says how
        many odometry publishers its subscription matches, so with one on the graph the
        simulator also waits for that.
        """
        return self.publisher.get_subscription_count() > 0 and (
            self._heard or self._status.get_publisher_count() == 0)

    def wait_for_subscriber(self, executor):
        """Spin until :meth:`ready` or ``wait_for_subscriber`` seconds pass."""
        deadline = time.monotonic() + self.settings['wait_for_subscriber']
        while not self.ready():
            if time.monotonic() >= deadline:
                if self.settings['wait_for_subscriber'] > 0:
                    self.get_logger().warning('no subscriber yet; publishing all the same')
                break
            executor.spin_once(timeout_sec=0.05)
        self.destroy_subscription(self._status)

    def run(self):
        """Publish every sample at its wall time until the last one, or until shutdown.

        A sleep until each sample is due, not a timer: a 1 ms timer's executor wakes took 0.4
        of a core (0.3-0.5 ms a wake here), which a track node on the same machine needs.
        """
        s = self.settings
        self._wall0 = time.monotonic()
        while not self.finished and self.context.ok():
            self._tick()
            if self._next is not None:
                due = self._wall0 + self._next[0] / s['time_scale']
                time.sleep(max(0.0, due - time.monotonic()))

    def _tick(self):
        now = self.settings['time_scale'] * (time.monotonic() - self._wall0)
        while self._next is not None and self._next[0] <= now:
            t, x, v = self._next
            set_stamp(self._msg.header.stamp, t)
            self._msg.pose.pose.position.x = x
            self._msg.twist.twist.linear.x = v
            self.publisher.publish(self._msg)
            self.published += 1
            self._next = next(self._samples, None)
        if self._next is None and not self.finished:
            self.finished = True
            acked = self.publisher.wait_for_all_acked(Duration(seconds=5.0))
            self.get_logger().info(f'published {self.published} odometry messages'
                                   + ('' if acked else ' (not all acknowledged)'))


def _spin(executor):
    """Serve the parameter services meanwhile, until the executor or ROS shuts down."""
    try:
        executor.spin()
    except ExternalShutdownException:
        pass
    except RuntimeError:        # the context shut down mid-wait (see run_node)
        if rclpy.ok():
            raise


def _publish(node, executor):
    node.wait_for_subscriber(executor)
    spinner = threading.Thread(target=_spin, args=(executor,), name='train_simulator:executor')
    spinner.start()
    try:
        node.run()
    finally:        # the spinner out of rclpy's C++ before the process ends (else: abort)
        executor.shutdown()
        spinner.join()


def main(args=None):
    """Publish the passages and exit; exit status 1 on invalid parameters."""
    if wants_help(args):
        print(usage('train_simulator', __doc__.split('\n', 1)[0], SETTINGS))
        return 0
    return run_node('train_simulator', TrainSimulator, _publish, args)


if __name__ == '__main__':
    sys.exit(main())
