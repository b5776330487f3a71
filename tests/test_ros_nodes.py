"""The nodes as separate processes over real DDS: what they publish, record and refuse.

Each test uses its own ROS_DOMAIN_ID and waits on match counts and on the track node's
status, never on fixed sleeps. The case is small (20 m, dx 0.1 m, f_max 250 Hz, linear
foundation) so that a run takes seconds.
"""
from collections import defaultdict
import importlib.util
import json
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
anyreader = pytest.importorskip('rosbags.highlevel')

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import Float64MultiArray, String  # noqa: E402

from test_io_mcap import doctor  # noqa: E402
from test_io_rerun import verify  # noqa: E402
from tools import CONFIG  # noqa: E402
from transrad_ros.cli import replay  # noqa: E402
from transrad_ros.config import load_params  # noqa: E402
from transrad_ros.core.analysis.energy import power_input  # noqa: E402
from transrad_ros.core.linear.under_load import under_load  # noqa: E402
from transrad_ros.core.model.params import from_flat, with_overrides  # noqa: E402
from transrad_ros.core.solvers.sequential import Simulation  # noqa: E402
from transrad_ros.nodes.qos import LATCHED_QOS, ODOMETRY_QOS  # noqa: E402
from transrad_ros.nodes.wire import set_stamp  # noqa: E402
from transrad_ros.passage import Follower, Sample, UNCONFIRMED  # noqa: E402
from transrad_ros.nodes.train_simulator import trajectory  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow     # processes over DDS: make test runs them, -m 'not slow' not

CASE = {'transition': {'x_tc': 10.0}, 'load': {'speed': 0.5, 'speed_unit': 'c_min'},
        'domain': {'L': 20.0, 'dx': 0.1}, 'numerics': {'f_max': 250.0},
        'foundation': {'plastic': False}}
TRAIN = {'start_position': -5.0, 'passages': 2, 'pause': 0.05, 'time_scale': 0.25,
         'rate': 1000.0}
TOPICS = {'/train/odometry', '/track/displacement', '/track/deflection', '/track/grid',
          '/track/parameters', '/track/plastic_deformation', '/track/status'}
RELIABLE_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


def wait_until(condition, timeout, what):
    """Poll a condition until it holds; fail after timeout seconds."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f'timed out after {timeout} s waiting for {what}'
        time.sleep(0.02)


def call_until_answered(call, timeout, what, retry=5.0):
    """Return the done future of a service call, sent again every ``retry`` seconds.

    A request sent just after wait_for_services can be lost while DDS still matches the
    response's reader (once in a CI run: the describe call never answered in 30 s).
    """
    deadline = time.monotonic() + timeout
    while True:
        future = call()
        try:
            wait_until(future.done, min(retry, max(deadline - time.monotonic(), 0.0)), what)
            return future
        except AssertionError:
            assert time.monotonic() < deadline, f'timed out after {timeout} s waiting for {what}'


def params_file(path, track=None, train=None, case=CASE):
    """Write a ROS parameters file: the case for every node, then each node's settings."""
    import yaml
    tree = {'/**': {'ros__parameters': case}}
    if track:
        tree['/**/track_response'] = {'ros__parameters': track}
    if train:
        tree['/**/train_simulator'] = {'ros__parameters': train}
    path.write_text(yaml.safe_dump(tree, sort_keys=False))
    return path


class Ros:
    """One test's ROS graph: a domain of its own, node processes, a probe node in-process."""

    def __init__(self, tmp_path, monkeypatch):
        self.tmp = tmp_path
        self.domain = random.SystemRandom().randint(1, 200)
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                        ROS_LOG_DIR=str(tmp_path / 'ros_log'),
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
        for name in ('ROS_LOG_DIR', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
            monkeypatch.setenv(name, self.env[name])
        self.processes = []
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.node = rclpy.create_node('probe', context=self.context)
        self.received = defaultdict(list)
        self._lock = threading.Lock()
        self.subscriptions = {}
        for topic, kind, qos in (('track/displacement', Float64MultiArray, RELIABLE_ALL),
                                 ('track/deflection', PointCloud2, RELIABLE_ALL),
                                 ('track/status', String, RELIABLE_ALL),
                                 ('track/grid', Float64MultiArray, LATCHED_QOS)):
            self.subscriptions[topic] = self.node.create_subscription(
                kind, topic, lambda msg, topic=topic: self._store(topic, msg), qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=self.executor.spin, daemon=True)
        self._spinner.start()

    def _store(self, topic, msg):
        with self._lock:
            self.received[topic].append(msg)

    def messages(self, topic):
        with self._lock:
            return list(self.received[topic])

    def statuses(self):
        return [json.loads(msg.data) for msg in self.messages('track/status')]

    def status(self):
        """The track node's newest status, or an empty dict."""
        statuses = self.statuses()
        return statuses[-1] if statuses else {}

    def start(self, module, *args, cwd=None):
        """Start a node process with its output in files (no pipe can fill up)."""
        return self.spawn(module.rsplit('.', 1)[-1], [sys.executable, '-m', module, *args],
                          cwd=cwd)

    def spawn(self, name, argv, cwd=None, env=None):
        """Start a process on this graph (``env`` added to its environment), logged to a file."""
        name = f'{name}-{len(self.processes)}'
        out = open(self.tmp / f'{name}.log', 'w')
        process = subprocess.Popen(argv, env={**self.env, **(env or {})}, stdout=out,
                                   stderr=subprocess.STDOUT, cwd=cwd or self.tmp)
        process.log = self.tmp / f'{name}.log'
        out.close()
        self.processes.append(process)
        return process

    def start_track_node(self, track=None, *args, case=CASE):
        """Start track_response on ``case.yaml`` of the case and its ``track`` settings.

        ``args`` follow the parameters file on the command line (``-p``, ``-r``).
        """
        config = params_file(self.tmp / 'case.yaml', track, case=case)
        return self.start('transrad_ros.nodes.track_response', '--ros-args', '--params-file',
                          str(config), *args)

    def odometry_publisher(self, qos=ODOMETRY_QOS):
        """Return a publisher of train/odometry, once the track node runs and has matched it.

        Matched both ways: the publisher sees the node's subscription, and the node's status
        counts the publisher (``odometry_publishers``). DDS discovers each side on its own;
        with the publisher's side alone the first messages could reach a subscription that
        had not yet matched it (a test timed out waiting for all 50 of them, once in CI).
        """
        publisher = self.node.create_publisher(Odometry, 'train/odometry', qos)
        self.wait_for_track_node()
        wait_until(lambda: publisher.get_subscription_count() > 0, 30, 'the odometry match')
        wait_until(lambda: self.status().get('odometry_publishers', 0) > 0, 30,
                   'the node to match the odometry publisher')
        return publisher

    def wait_for_track_node(self):
        """Wait until the probe is matched with the track node and has its first status."""
        wait_until(lambda: all(self.subscriptions[t].get_publisher_count() > 0
                               for t in ('track/displacement', 'track/status')),
                   120, 'the track node')
        wait_until(lambda: self.status(), 30, 'the track node spinning')

    def close(self):
        for process in self.processes:
            if process.poll() is None:
                process.kill()
                process.wait()
        self.executor.shutdown()
        self._spinner.join(timeout=10)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def ros(tmp_path, monkeypatch):
    graph = Ros(tmp_path, monkeypatch)
    yield graph
    graph.close()


def stop(process, sig=signal.SIGTERM):
    """Signal a node and return its exit status and output."""
    process.send_signal(sig)
    code = process.wait(timeout=30)
    return code, process.log.read_text()


@pytest.fixture(scope='module')
def passages(tmp_path_factory):
    """Two passages from the simulator to the track node; the node is then sent SIGTERM."""
    tmp = tmp_path_factory.mktemp('passages')
    with pytest.MonkeyPatch.context() as monkeypatch:
        ros = Ros(tmp, monkeypatch)
        try:
            track = {'mcap_path': str(tmp / 'run.mcap'), 'rrd_path': str(tmp / 'run.rrd'),
                     'status_period': 0.2, 'max_lag': 10.0, 'odometry_reliability': 'reliable'}
            config = params_file(tmp / 'case.yaml', track, TRAIN)
            node = ros.start('transrad_ros.nodes.track_response', '--ros-args',
                             '--params-file', str(config))
            ros.wait_for_track_node()
            simulator = ros.start('transrad_ros.nodes.train_simulator', '--ros-args',
                                  '--params-file', str(config))
            assert simulator.wait(timeout=60) == 0, simulator.log.read_text()
            wait_until(lambda: ros.status().get('passages_done') == 2, 60, 'two passages')
            code, log = stop(node)
            assert code == 0, log
            yield {'tmp': tmp, 'ros': ros, 'log': log, 'mcap': tmp / 'run.mcap',
                   'rrd': tmp / 'run.rrd'}
        finally:
            ros.close()


def read_mcap(path):
    """Every message of a file through the independent rosbags reader."""
    messages = defaultdict(list)
    with anyreader.AnyReader([Path(path)]) as reader:
        total = reader.message_count
        for connection, t_ns, raw in reader.messages():
            messages[connection.topic].append(
                (t_ns, reader.deserialize(raw, connection.msgtype)))
    return total, messages


def stamp_of(msg):
    """Return a message's header stamp [s]."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def deflection_w(msg):
    """Return the float64 w [m] of a track/deflection point cloud."""
    assert [f.name for f in msg.fields] == ['x', 'y', 'z', 'w'] and msg.point_step == 24
    points = np.frombuffer(bytes(msg.data), dtype=np.dtype(
        {'names': ['w'], 'formats': ['<f8'], 'offsets': [16], 'itemsize': 24}))
    return points['w']


def sent_odometry():
    """The samples the simulator publishes for TRAIN on CASE, in order."""
    case = from_flat({f'{g}.{k}': v for g, sub in CASE.items() for k, v in sub.items()})
    end = case.exit_position() + 1.0
    return case, list(trajectory(case.velocity(), TRAIN['start_position'], end, TRAIN['rate'],
                                 TRAIN['passages'], TRAIN['pause'], 0.0))


def test_the_throttled_log_takes_every_level_in_turn():
    """A warning, then an error, then an info through one Throttled: each goes out.

    rclpy fixes a calling line's severity at its first call; from one line for all levels,
    the error after a warning raised ValueError and ended the node's solver thread (a
    passage refused at the boundary after a lag warning)."""
    from transrad_ros.nodes.runner import Throttled
    log = Throttled(rclpy.logging.get_logger('test_throttled_levels'), 0.0)
    refused = []
    for level in ('warning', 'error', 'info', 'warning'):
        try:
            log(level, level, f'a {level}')
        except ValueError as error:
            refused.append(f'{level}: {error}')
    assert refused == []


def test_the_stamped_cloud_is_the_serialized_message():
    """The track node's point cloud, patched into one CDR template, reads as the message.

    For random points and stamps (t = 0 included): deserialized, equal to the message made
    field by field (its bytes differ from serialize_message's in the alignment padding
    only, which that leaves unset). With the points written one node off, or the stamp not
    written, it differs (checked once).
    """
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointField
    from transrad_ros.nodes.wire import StampedCloud
    from transrad_ros.nodes.outputs import POINT
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 50.0, 1251)

    def cloud():
        msg = PointCloud2(height=1, width=x.size, point_step=POINT.itemsize,
                          row_step=POINT.itemsize * x.size, is_bigendian=False, is_dense=True,
                          fields=[PointField(name=name, offset=POINT.fields[name][1], count=1,
                                             datatype=PointField.FLOAT64 if name == 'w'
                                             else PointField.FLOAT32) for name in POINT.names])
        msg.header.frame_id = 'track'
        return msg
    stamped = StampedCloud(cloud(), np.zeros(x.size, POINT))
    stamped.points['x'] = x
    for t in (0.0, 0.1234567891, 3.0000000005, 12345.678):
        w = rng.standard_normal(x.size) * 1e-3
        stamped.points['z'] = stamped.points['w'] = w
        reference = cloud()
        points = np.zeros(x.size, POINT)
        points['x'], points['z'], points['w'] = x, w, w
        reference.data = points.tobytes()
        set_stamp(reference.header.stamp, t)
        assert deserialize_message(stamped.serialized(t), PointCloud2) == reference


def test_the_array_cdr_is_the_serialized_message():
    """The track node's Float64MultiArray, a fixed prefix and the values, reads as the message.

    For random values on the node's grid and on grids of 1 and 2 values (the data's
    alignment): deserialized, equal to the message made with its layout. With the values
    appended big-endian, it differs (checked once).
    """
    from array import array
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    from transrad_ros.nodes.wire import ArrayCDR
    rng = np.random.default_rng(4)

    def message(values):
        msg = Float64MultiArray(data=array('d', np.asarray(values, float).tobytes()))
        msg.layout.dim = [MultiArrayDimension(label='x', size=len(values), stride=len(values))]
        return msg
    for size in (1251, 1, 2):
        cdr = ArrayCDR(message(np.zeros(size)))
        for _ in range(3):
            values = rng.standard_normal(size)
            assert deserialize_message(cdr.serialized(values),
                                       Float64MultiArray) == message(values)
    with pytest.raises(ValueError, match='values for an array of 2'):
        cdr.serialized(np.zeros(3))


def test_a_taken_subscription_reaches_its_callback_on_the_takers_thread_alone(ros):
    """Messages on a TakenElsewhere subscription come to its callback on the Taker's thread,
    all of them and in order, while an executor spins its node; none come through the
    executor. A callback that raises is reported once, and the taker stops.

    With the subscription in the node's default group the executor calls it too, on its
    own thread (checked once: the thread names differ).
    """
    from transrad_ros.nodes.taking import Taker, TakenElsewhere
    node = rclpy.create_node('taken', context=ros.context)
    got, threads, errors = [], set(), []

    def on_message(msg, info):
        got.append(msg.data)
        threads.add(threading.current_thread().name)
        if msg.data == 'raise':
            raise ValueError('a bad message')

    sub = node.create_subscription(String, 'taken', on_message, RELIABLE_ALL,
                                   callback_group=TakenElsewhere())
    ros.executor.add_node(node)
    taker = Taker(sub, ros.context, errors.append)
    taker.start()
    publisher = ros.node.create_publisher(String, 'taken', RELIABLE_ALL)
    wait_until(lambda: publisher.get_subscription_count() > 0 and sub.get_publisher_count() > 0,
               30, 'the match')
    for k in range(300):
        publisher.publish(String(data=str(k)))
    wait_until(lambda: len(got) >= 300, 30, 'every message')
    assert got == [str(k) for k in range(300)]
    assert threads == {'take:/taken'}
    for data in ('raise', 'after'):
        publisher.publish(String(data=data))
    wait_until(lambda: errors, 30, 'the error')
    taker.stop()
    assert [str(e) for e in errors] == ['a bad message'] and got[-1] == 'raise'


def test_the_odometry_fields_are_the_deserialized_ones(monkeypatch):
    """The track node's reading of stamp, x and v from the CDR equals deserialize_message's.

    For every alignment the two frame ids can leave (lengths 0-8 each), with random values
    in every field, the covariances included. Another encapsulation is handed to
    deserialize_message. Reading x one float64 early, or v at 42 float64 on, fails (checked
    once).
    """
    import transrad_ros.nodes.wire as nodes
    from rclpy.serialization import serialize_message
    rng = np.random.default_rng(5)
    for frame, child in np.ndindex(9, 9):
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = 'f' * frame, 'c' * child
        msg.header.stamp.sec = int(rng.integers(-2**31, 2**31))
        msg.header.stamp.nanosec = int(rng.integers(0, 2**32))
        pose, twist = msg.pose.pose, msg.twist.twist
        for part in (pose.position, pose.orientation, twist.linear, twist.angular):
            for name in part.get_fields_and_field_types():
                setattr(part, name, rng.standard_normal())
        msg.pose.covariance = rng.standard_normal(36)
        msg.twist.covariance = rng.standard_normal(36)
        assert nodes.odometry_fields(serialize_message(msg)) == (
            msg.header.stamp.sec, msg.header.stamp.nanosec, pose.position.x, twist.linear.x)
    handed = []
    monkeypatch.setattr(nodes, 'deserialize_message', lambda raw, kind: handed.append(raw) or msg)
    other = b'\0\7\0\0' + serialize_message(msg)[4:]        # CDR2_LE: not read here
    assert nodes.odometry_fields(other) == (msg.header.stamp.sec, msg.header.stamp.nanosec,
                                            pose.position.x, twist.linear.x)
    assert handed == [other]


def test_displacement_equals_the_batch_solver(passages):
    case, sent = sent_odometry()
    v = sent[0][2]
    sim = Simulation(with_overrides(case, load={'speed': v, 'speed_unit': 'm/s'}))
    batch = sim.run()
    _, recorded = read_mcap(passages['mcap'])
    clouds = recorded['/track/deflection']
    frames = [(stamp_of(cloud), np.array(msg.data))   # each frame's time is its twin's stamp
              for (_, cloud), (_, msg) in zip(clouds, recorded['/track/displacement'],
                                              strict=True)]
    for (_, cloud), (_, w) in zip(clouds, frames):
        np.testing.assert_array_equal(deflection_w(cloud), w)
    assert all(msg.layout.dim[0].label == 'x' and msg.layout.dim[0].size == sim.track.M
               for _, msg in recorded['/track/displacement'])
    # the probe got what was recorded, in order
    live = passages['ros'].messages('track/displacement')
    assert len(live) == len(frames)
    np.testing.assert_array_equal(np.array([m.data for m in live]), [w for _, w in frames])
    live_clouds = passages['ros'].messages('track/deflection')
    assert [stamp_of(m) for m in live_clouds] == [t for t, _ in frames]  # a live clock
    starts = [k for k in range(len(sent)) if k == 0 or sent[k][1] < sent[k - 1][1]]
    steady = 0   # the worker takes the newest sample: a slow machine may merge approach frames
    for passage, first in enumerate(starts):
        t_in, x_in, _ = next(s for s in sent[first:] if s[1] >= 0.0)
        t_entry = t_in - x_in / v
        positions = {round(t * 1e9): x for t, x, _ in sent[first:]}
        start, end = t_entry - 1e-9, t_entry + sim.track.duration + 1e-9   # ns-rounded stamps
        before = [(t, w) for t, w in frames if sent[first][0] <= t < start]
        inside = [(t, w) for t, w in frames if start <= t <= end]
        steady += len(before)
        for t, w in before:
            expected, _ = sim.track.initial_state(positions[round(t * 1e9)])
            np.testing.assert_allclose(w, expected, rtol=0, atol=1e-12)
        index = [round((t - t_entry) / sim.track.grid.dt) for t, _ in inside]
        expected = batch.w[batch.t <= sim.track.duration + 1e-9]
        assert index == list(range(len(expected))), f'passage {passage + 1}: frames missing'
        np.testing.assert_allclose(np.array([w for _, w in inside]), expected, rtol=0,
                                   atol=1e-9 * np.abs(expected).max())
    assert steady > 0, 'no steady state before entry'
    merged = passages['ros'].statuses()[-1]['approach_frames_merged']   # and counted
    assert steady + merged == sum(x < 0.0 for _, x, _ in sent)
    power = power_input(case.load.F0, under_load(batch.x, batch.w_dot, batch.x_load))
    ok = np.isfinite(power)
    ended = [s for s in passages['ros'].statuses()
             if s['passage'] and s['passage']['t_end'] is not None]
    energy = [s['passage']['energy_input_J'] for s in ended]
    assert energy[-1] == pytest.approx(np.trapezoid(power[ok], batch.t[ok]), rel=5e-3)
    # every passage is clocked: track/status's real-time factor and capacity
    speeds = {s['passages_done']: (s['real_time_factor'], s['capacity']) for s in ended}
    assert len(speeds) == TRAIN['passages'] and all(r > 0 and c > 0 for r, c in speeds.values())


def test_mcap_accounts_for_every_message(passages):
    total, recorded = read_mcap(passages['mcap'])
    counts = {topic: len(messages) for topic, messages in recorded.items()}
    assert set(counts) == TOPICS and sum(counts.values()) == total
    _, sent = sent_odometry()
    odometry = [(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.pose.pose.position.x,
                 m.twist.twist.linear.x) for _, m in recorded['/train/odometry']]
    np.testing.assert_allclose(odometry, sent, rtol=0, atol=1e-9)
    final = json.loads(recorded['/track/status'][-1][1].data)
    assert final['odometry_received'] == len(sent) and final['odometry_refused'] == {}
    assert counts['/track/displacement'] == final['frames_published']
    assert counts['/track/deflection'] == final['frames_published']
    log_times = [t_ns for messages in recorded.values() for t_ns, _ in messages]
    assert min(log_times) > 1_600_000_000 * 10**9     # the system clock, as ros2 bag record
    assert (final['passages'], final['passages_done'], final['frames_skipped']) == (2, 2, 0)
    assert (counts['/track/grid'], counts['/track/parameters']) == (1, 1)
    grid = recorded['/track/grid'][0][1].data
    np.testing.assert_allclose(grid, np.arange(201) * 0.1, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(passages['ros'].messages('track/grid')[0].data, grid)
    strict = doctor(passages['mcap'], '--strict-message-order')   # log times never go back
    assert (strict['messages'], strict['errors'], strict['warnings']) == (total, 0, 0)


def test_rerun_recording_verifies(passages):
    verify(passages['rrd'])


def test_replay_of_a_node_run(passages, capsys):
    assert replay.main([str(passages['mcap']), '-o', str(passages['tmp'] / 'replay')]) == 0
    summary = json.loads((passages['tmp'] / 'replay' / 'run_summary.json').read_text())
    assert [p['index'] for p in summary['passages']] == [1, 2]
    texts = [event['text'] for event in summary['events']]
    assert sum('done' in text for text in texts) == 2
    assert summary['node']['odometry_refused'] == {}
    assert (passages['tmp'] / 'replay' / 'run_snapshots.png').stat().st_size > 0


def test_a_lagging_worker_still_runs_every_passage():
    """The newest sample of train 2 is already past the domain when train 1 is half done."""
    case, _ = sent_odometry()
    v = case.velocity()
    follower = Follower(case, 0.02)
    batch = Simulation(with_overrides(case, load={'speed': v, 'speed_unit': 'm/s'})).run()
    frames = [b for s in (Sample(0.0, -5.0, v, 1, -5.0), Sample(0.05, -5.0 + 0.05 * v, v, 1, -5.0),
                          Sample(1.0, 40.0, v, 2, -5.0))
              for b in follower.follow(s)]
    assert (follower.passages, follower.completed, follower.state) == (2, 2, 'done')
    second = np.concatenate([b.w for b in frames if b.index is not None and b.t[0] > 0.5])
    np.testing.assert_allclose(second, batch.w[:len(second)], rtol=0, atol=1e-15)
    assert len(second) >= len(batch.t) - 1


def test_the_next_train_meets_the_deformed_foundation():
    case, _ = sent_odometry()
    case = with_overrides(case, foundation={'plastic': True}, load={'speed': 0.95})
    v = case.velocity()
    follower = Follower(case, 0.02)
    for sample in (Sample(0.0, -1.0, v, 1, -1.0), Sample(1.0, 1.0 + v, v, 1, -1.0)):
        for _ in follower.follow(sample):
            pass
    left = follower.w_pl.copy()
    assert follower.completed == 1 and left.min() < -1e-5
    for sample in (Sample(2.0, -1.0, v, 2, -1.0), Sample(2.0 + 1.5 / v, 0.5, v, 2, -1.0)):
        for _ in follower.follow(sample):
            pass
    assert follower.passages == 2
    np.testing.assert_array_equal(follower.w_pl, left)   # no yielding yet at x = 0.5 m


def odometry(t, x, v, sec=None, nanosec=None):
    msg = Odometry()
    set_stamp(msg.header.stamp, max(t, 0.0))
    if sec is not None:
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.pose.pose.position.x = x
    msg.twist.twist.linear.x = v
    return msg


def publish_ramp(publisher, count, x0, v, t0=0.0, dt=1e-3):
    """Publish ``count`` messages of a train at v [m/s] from x0 [m] at t0 [s], dt apart."""
    for k in range(count):
        publisher.publish(odometry(t0 + dt * k, x0 + v * dt * k, v))


def test_bad_input_is_refused_and_the_node_keeps_running(ros, tmp_path):
    node = ros.start_track_node({'mcap_path': str(tmp_path / 'bad.mcap'), 'status_period': 0.1,
                                 'odometry_reliability': 'reliable'})
    publisher = ros.odometry_publisher()
    v = 200.0
    good = odometry(0.010, -5.0, v)
    bad = {
        'non-finite position or velocity': [odometry(0.011, float('nan'), v),
                                            odometry(0.011, -4.8, float('inf'))],
        'negative or malformed stamp': [odometry(0.0, -4.8, v, sec=-1, nanosec=0),
                                        odometry(0.0, -4.8, v, sec=0, nanosec=2 * 10**9)],
        'stamp not after the previous one': [odometry(0.005, -6.0, v),
                                             odometry(0.010, -5.0, v)],
        'position jump': [odometry(0.011, 3.0, v)],
        'speed outside (0, 1000] m/s': [odometry(0.011, -4.8, 5000.0),
                                        odometry(0.011, -4.8, -200.0)],
    }
    publisher.publish(good)
    for messages in bad.values():
        for msg in messages:
            publisher.publish(msg)
    burst = [odometry(0.011 + 1e-3 * k, -5.0 + v * (0.001 + 1e-3 * k), v) for k in range(1000)]
    for msg in burst:   # 1000 messages of 1 ms stamps, as fast as Python publishes them
        publisher.publish(msg)
    sent = 1 + sum(map(len, bad.values())) + len(burst)
    wait_until(lambda: ros.status().get('odometry_received') == sent
               and ros.status().get('passages_done') == 1, 60, 'the burst and a passage')
    status = ros.status()
    assert status['odometry_refused'] == {reason: len(m) for reason, m in bad.items()}
    assert node.poll() is None and status['state'] == 'done'
    # before the entry (x = 0 at 35 ms) each accepted sample is a frame: published, or merged
    # into a newer sample that came before the worker took it, and counted
    approach = [msg for msg in [good, *burst] if msg.pose.pose.position.x < 0.0]
    wait_until(lambda: len(ros.messages('track/deflection')) == status['frames_published'], 30,
               'every frame of the passage')
    entry = 0.010 + 5.0 / v
    published = sum(stamp_of(m) < entry - 5e-4 for m in ros.messages('track/deflection'))
    assert published + status['approach_frames_merged'] == len(approach), status
    frames_after_burst = status['frames_published']
    # still running: the next train is followed
    publisher.publish(odometry(2.0, -1.0, v))
    wait_until(lambda: ros.status().get('frames_published', 0) > frames_after_burst, 30,
               'a frame after the burst')
    code, log = stop(node, signal.SIGINT)
    assert code == 0, log
    lines = [line for line in log.splitlines() if 'refused odometry (' in line]
    assert 'refused odometry (non-finite position or velocity, 1 so far' in lines[0]
    assert len(lines) < sum(map(len, bad.values()))   # throttled; the counts are in the status
    total, recorded = read_mcap(tmp_path / 'bad.mcap')
    assert len(recorded['/train/odometry']) == sent + 1
    assert doctor(tmp_path / 'bad.mcap')['messages'] == total


def test_a_node_behind_the_stamps_publishes_the_newest_frames_and_says_what_helps(ros):
    """Odometry far ahead of the solver: each slice's newest frame only, counted and logged.

    A burst of a whole passage's stamps arrives in a fraction of its time, so that the
    worker solves many slices for one sample; with max_lag 1 ms each slice but the last is
    behind it.
    """
    node = ros.start_track_node({'max_lag': 1e-3, 'status_period': 0.1,
                                 'odometry_reliability': 'reliable'})
    publisher = ros.odometry_publisher()
    v = 200.0
    burst = [odometry(1e-3 * k, -1.0 + v * 1e-3 * k, v) for k in range(200)]
    for msg in burst:
        publisher.publish(msg)
    wait_until(lambda: ros.status().get('passages_done') == 1, 60, 'the passage')
    status = ros.status()
    wait_until(lambda: len(ros.messages('track/deflection')) == status['frames_published'], 30,
               'every published frame')
    assert status['frames_skipped'] > status['frames_published'] > 0, status
    code, log = stop(node)
    assert code == 0, log
    lines = [line for line in log.splitlines() if 'behind the odometry stamps' in line]
    assert 0 < len(lines) < status['frames_skipped'], log       # throttled
    assert 'numerics.substeps' in lines[0]


@pytest.mark.parametrize('module, settings, name', [
    ('track_response', {'domain': {'L': 20.0, 'dx': -0.1}}, 'domain.dx'),
    ('track_response', {'beam': {'EJ': 1.0}}, 'beam.EJ'),
    ('track_response', {'decimation': 0}, 'decimation'),
    ('track_response', {'max_speed': 'fast'}, 'max_speed'),
    ('train_simulator', {'time_scale': 0.0}, 'time_scale'),
])
def test_invalid_parameters_file_stops_the_node(tmp_path, module, settings, name):
    params_file(tmp_path / 'bad.yaml', case=settings)
    result = subprocess.run(
        [sys.executable, '-m', f'transrad_ros.nodes.{module}', '--ros-args', '--params-file',
         str(tmp_path / 'bad.yaml')], capture_output=True, text=True, timeout=60,
        env=dict(os.environ, ROS_LOG_DIR=str(tmp_path / 'log')))
    assert result.returncode != 0
    assert 'cannot start' in result.stderr and name in result.stderr, result.stderr


def test_shipped_configs_start(ros, tmp_path):
    """config/*.yaml are valid for both nodes; an idle node leaves valid files on SIGTERM."""
    config = [str(REPO / 'config' / 'track_response.yaml'),
              str(REPO / 'config' / 'train_simulator.yaml')]
    node = ros.start('transrad_ros.nodes.track_response', '--ros-args', '--params-file',
                     config[0])
    fast = params_file(tmp_path / 'fast.yaml', case={}, train={
        'passages': 1, 'time_scale': 1000.0, 'wait_for_subscriber': 0.0})  # a later file wins
    simulator = ros.start('transrad_ros.nodes.train_simulator', '--ros-args',
                          '--params-file', config[0], '--params-file', config[1],
                          '--params-file', str(fast), '-r', 'train/odometry:=unused')
    ros.wait_for_track_node()
    assert simulator.wait(timeout=60) == 0, simulator.log.read_text()
    assert 'published' in simulator.log.read_text()
    code, log = stop(node)
    assert code == 0, log
    (bag,) = (tmp_path / 'out').glob('track_response_*')      # out/{namespace}/{name}_{time}
    assert doctor(bag / 'track_response.mcap')['messages'] >= 2
    verify(bag / 'track_response.rrd')


def test_two_namespaced_nodes_leave_two_bags_and_none_is_overwritten(ros, tmp_path):
    """One recording path for two nodes under /line1 and /line2: a bag each, each with its
    own namespace's topics alone; a node started again on an existing bag is refused in one
    line, unless overwrite_recording. (Both wrote one file before, and corrupted it.)"""
    import yaml

    template = str(tmp_path / 'bags' / '{namespace}' / '{name}.mcap')
    settings = {'status_period': 0.1, 'mcap_path': template}
    bags = {ns: tmp_path / 'bags' / ns / 'track_response.mcap' for ns in ('line1', 'line2')}
    nodes = [ros.start_track_node(settings, '-r', f'__ns:=/{ns}') for ns in bags]
    wait_until(lambda: all(path.exists() for path in bags.values()), 60, 'both recordings')
    time.sleep(1.0)     # the latched grid and parameters are written
    for node in nodes:
        code, log = stop(node)
        assert code == 0, log
    for ns, path in bags.items():
        assert doctor(path)['messages'] >= 2
        info = yaml.safe_load((path.parent / 'metadata.yaml').read_text())
        topics = [t['topic_metadata']['name']
                  for t in info['rosbag2_bagfile_information']['topics_with_message_count']]
        assert topics and all(name.startswith(f'/{ns}/') for name in topics), topics
    again = ros.start_track_node(settings, '-r', '__ns:=/line1')
    assert again.wait(timeout=60) == 1
    log = again.log.read_text()
    assert 'cannot start' in log and 'exists: set overwrite_recording:=true' in log, log
    assert doctor(bags['line1'])['messages'] >= 2                  # untouched


def test_a_speed_change_restarts_the_solver_like_the_batch_one():
    case, _ = sent_odometry()
    v1 = case.velocity()
    v2 = 0.8 * v1
    follower = Follower(case, 0.02)
    t_change = 6.0 / v1                          # the load, at -1 m at t = 0, reaches 5 m
    samples = [Sample(0.0, -1.0, v1, 1, -1.0), Sample(3.0 / v1, 2.0, v1, 1, -1.0),
               Sample(t_change, 5.0, v2, 1, -1.0),
               Sample(t_change + 0.02, 5.0 + 0.02 * v2, v2, 1, -1.0)]
    frames = [b for s in samples for b in follower.follow(s) if b.index is not None]
    assert follower.velocity == pytest.approx(v2)
    events = [text for _, text in follower.drain_events()]
    assert any('solver restarted' in text for text in events), events
    batch = Simulation(with_overrides(case, load={'speed': v1, 'speed_unit': 'm/s'}))
    before = batch.advance(t_change - follower.t_entry)
    assert batch.set_velocity(t_change - follower.t_entry, v2)
    res = batch.advance(t_change + 0.02 - follower.t_entry)
    streamed = np.concatenate([b.w for b in frames])
    reference = np.concatenate([before.w, res.w])
    n = min(len(streamed), len(reference))
    np.testing.assert_allclose(streamed[:n], reference[:n], rtol=0, atol=1e-12)
    assert res.x_load[-1] > 5.0


def test_time_jumps_reset_the_passage_and_so_does_the_service(ros, tmp_path):
    """A far-future first stamp, then a run from t = 0: a jump, taken once the second message
    confirms it (the first is refused as unconfirmed); ~/reset answers."""
    from std_srvs.srv import Trigger

    node = ros.start_track_node({'status_period': 0.1})
    client = ros.node.create_client(Trigger, 'track_response/reset')
    publisher = ros.odometry_publisher()
    v = 200.0
    publisher.publish(odometry(1e6, -5.0, v))
    publish_ramp(publisher, 50, -5.0, v)
    wait_until(lambda: ros.status().get('odometry_received') == 51
               and ros.status().get('resets') == 1, 30, 'the 51 messages')
    status = ros.status()
    assert status['odometry_refused'] == {UNCONFIRMED: 1} and status['time_jumps'] == 1
    assert client.wait_for_service(timeout_sec=30)
    response = client.call_async(Trigger.Request())
    wait_until(response.done, 30, 'the reset service')
    assert response.result().success
    wait_until(lambda: ros.status().get('resets') == 2, 30, 'the requested reset')
    publisher.publish(odometry(0.2, -5.0, v))     # any stamp starts the timeline afresh
    wait_until(lambda: ros.status().get('odometry_received') == 52, 30, 'one more message')
    assert ros.status()['odometry_refused'] == {UNCONFIRMED: 1}
    code, log = stop(node)
    assert code == 0, log
    assert 'time jump' in log and 'reset requested' in log


@pytest.mark.skipif(not os.path.exists('/dev/full'), reason='needs /dev/full')
def test_a_full_disk_stops_the_recording_not_the_node(ros, tmp_path):
    node = ros.start_track_node({'mcap_path': '/dev/full', 'status_period': 0.1})
    publisher = ros.odometry_publisher()
    v = 200.0
    for k in range(200):
        publisher.publish(odometry(1e-3 * k, -1.0 + v * 1e-3 * k, v))
        if k == 0:   # the first frames fill the chunk that cannot be written
            wait_until(lambda: (ros.status().get('recording') or {}).get('error'), 30,
                       'the write error')
    wait_until(lambda: ros.status().get('odometry_received') == 200
               and ros.status().get('passages_done') == 1, 60, 'the passage going on')
    status = ros.status()
    assert 'No space left' in status['recording']['error']
    assert status['recording']['messages_dropped'] > 0 and node.poll() is None
    frames = status['frames_published']
    assert frames > 100   # the steady state, then the passage
    wait_until(lambda: len(ros.messages('track/displacement')) == frames, 30, 'every frame')
    code, log = stop(node)
    assert code == 0, log
    assert [line for line in log.splitlines() if '[ERROR]' in line] == [
        next(line for line in log.splitlines() if 'recording to /dev/full stopped' in line)]


def test_a_train_too_slow_for_the_grid_is_refused_once_not_per_message(ros, tmp_path):
    """20 m/s passes the nodes at 200 Hz, below f_max = 250 Hz / 0.6: the solver refuses it."""
    node = ros.start_track_node({'status_period': 0.1})
    publisher = ros.odometry_publisher()
    v = 20.0
    publish_ramp(publisher, 50, -1.0, v, t0=1.0)
    wait_until(lambda: ros.status().get('odometry_received') == 50
               and ros.status().get('trains_refused') == 1, 30, 'the slow train')
    publisher.publish(odometry(0.0, -1.0, 200.0))   # a new run from t = 0 is followed,
    publisher.publish(odometry(1e-3, -0.8, 200.0))  # once its second message confirms it
    wait_until(lambda: ros.status().get('state') == 'approaching', 30, 'the next train')
    code, log = stop(node)
    assert code == 0, log
    assert '[ERROR]' not in log
    assert sum('train 1 refused: load.speed = 20.0 m/s' in line for line in log.splitlines()) <= 2


def test_best_effort_publishers_are_heard_and_losses_counted(ros, tmp_path):
    """A sensor-data publisher matches the default subscription; every message is accounted."""
    from rclpy.qos import qos_profile_sensor_data

    node = ros.start_track_node({'status_period': 0.1})
    publisher = ros.odometry_publisher(qos_profile_sensor_data)
    v = 200.0

    def accounted():
        status = ros.status()
        return status.get('odometry_received', 0) + status.get('odometry_lost', 0)

    sent = 3000
    publish_ramp(publisher, sent, -5.0, v, dt=1e-4)   # as fast as Python publishes: some lost
    for k in range(3000, 3020):   # a gap shows once a later message arrives
        deadline = time.monotonic() + 2.0
        while accounted() != sent and time.monotonic() < deadline:
            time.sleep(0.02)
        if accounted() == sent:
            break
        publisher.publish(odometry(1e-4 * k, -5.0 + v * 1e-4 * k, v))
        sent += 1
    assert accounted() == sent, ros.status()
    code, log = stop(node)
    assert code == 0, log


def test_shipped_config_in_a_namespace_and_p_overrides_win(ros, tmp_path):
    """The node's section matches under /line1, and -p beats it."""
    received = []
    ros.node.create_subscription(String, '/line1/track/parameters', received.append,
                                 LATCHED_QOS)
    mcap = tmp_path / 'mine.mcap'
    node = ros.start('transrad_ros.nodes.track_response', '--ros-args', '--params-file',
                     str(REPO / 'config' / 'track_response.yaml'), '-p', f'mcap_path:={mcap}',
                     '-p', 'max_lag:=1', '-r', '__ns:=/line1')
    wait_until(lambda: received, 120, 'the parameters of /line1/track_response')
    settings = json.loads(received[0].data)['settings']
    assert settings['mcap_path'] == str(mcap) and settings['max_lag'] == 1.0    # -p won
    assert settings['rrd_path'] == 'out/{namespace}/{name}_{time}/{name}.rrd'  # the section
    code, log = stop(node)
    assert code == 0, log
    assert doctor(mcap)['messages'] >= 2


def test_parameters_are_described_and_read_only(ros, tmp_path):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from transrad_ros.core.model.describe import PARAMETERS
    from transrad_ros.nodes.track_settings import SETTINGS

    node = ros.start_track_node({'max_lag': 1})
    client = AsyncParameterClient(ros.node, 'track_response')
    assert client.wait_for_services(timeout_sec=30)
    names = [*PARAMETERS, *SETTINGS]
    future = call_until_answered(lambda: client.describe_parameters(names), 30,
                                 'the descriptors')
    described = {d.name: d for d in future.result().descriptors}
    assert set(described) == set(names)
    assert all(d.read_only and d.description and d.additional_constraints
               for d in described.values())
    assert described['beam.EI'].description == 'bending stiffness of the rail [N m^2]'
    assert described['max_lag'].additional_constraints == 'finite, > 0'
    # the intervals as ranges too (closed: an open end is the next float inside it)
    (lag,) = described['status_period'].floating_point_range
    assert (lag.from_value, lag.to_value) == (5e-324, sys.float_info.max)
    (zeta,) = described['foundation.zeta'].floating_point_range
    assert zeta.from_value == 5e-324 and zeta.to_value == math.nextafter(1.0, 0.0)
    (substeps,) = described['numerics.substeps'].integer_range
    assert (substeps.from_value, substeps.to_value, substeps.step) == (0, 64, 1)
    assert described['decimation'].integer_range[0].from_value == 1
    assert not described['numerics.method'].floating_point_range
    assert not described['transition.x_tc'].floating_point_range   # a relation: text only
    future = call_until_answered(
        lambda: client.set_parameters([Parameter('max_lag', value=2.0)]), 30, 'the refusal')
    assert not future.result().results[0].successful
    code, log = stop(node)
    assert code == 0, log


@pytest.mark.parametrize('config', ['missing.yaml', 'fig7.yaml'])
def test_a_missing_or_case_params_file_gets_one_line_not_a_traceback(tmp_path, config):
    path = tmp_path / config if config == 'missing.yaml' else REPO / 'config' / config
    result = subprocess.run(
        [sys.executable, '-m', 'transrad_ros.nodes.track_response', '--ros-args',
         '--params-file', str(path)], capture_output=True, text=True, timeout=60,
        cwd=tmp_path, env=dict(os.environ, ROS_LOG_DIR=str(tmp_path / 'log')))
    assert result.returncode == 1
    assert 'cannot start' in result.stderr and 'Traceback' not in result.stderr, result.stderr


#: `ros2 launch transrad_ros track_response.launch.py` without the ros2 command (ros2launch):
#: the launch file through the ament index, run by launch's LaunchService until SIGINT, which
#: it passes on to the nodes (noninteractive: no terminal sent it to them too).
LAUNCHER = """
import sys
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource

share = Path(get_package_share_directory('transrad_ros'))
service = LaunchService(noninteractive=True)
service.include_launch_description(IncludeLaunchDescription(
    PythonLaunchDescriptionSource(str(share / 'launch' / 'track_response.launch.py'))))
sys.exit(service.run())
"""


@pytest.mark.skipif(importlib.util.find_spec('launch_ros') is None,
                    reason='launch_ros has no wheel on PyPI: runs where ROS is installed')
def test_the_launch_file_starts_both_nodes_with_the_shipped_configs(ros):
    """``ros2 launch``'s way: both nodes found in the ament index, the shipped configs read.

    The venv's prefix is on AMENT_PREFIX_PATH, where make's install step registers the
    package (scripts/register_ament.py); the train's first passage is done on the graph,
    then SIGINT ends the launch, and each node exits cleanly on it.
    """
    prefix = os.pathsep.join(filter(None, [os.environ.get('AMENT_PREFIX_PATH'), sys.prefix]))
    launch = ros.spawn('launch', [sys.executable, '-c', LAUNCHER],
                       env={'AMENT_PREFIX_PATH': prefix})
    wait_until(lambda: ros.status().get('passages_done', 0) >= 1 or launch.poll() is not None,
               300, 'a passage of the launched simulator through the launched track node')
    assert launch.poll() is None, launch.log.read_text()
    status = ros.status()
    assert status['frames_published'] > 0 and status['odometry_refused'] == {}
    code, log = stop(launch, signal.SIGINT)
    assert code == 0, log
    assert '[track_response-1]' in log and '[train_simulator-2]' in log, log
    assert log.count('process has finished cleanly') == 2 and 'escalating' not in log, log


def test_a_node_killed_with_sigkill_leaves_a_finished_recording(ros, tmp_path, capsys):
    """SIGKILL of the node: its writer process sees its input end and finishes the file."""
    import psutil

    from transrad_ros.io.mcap_replay import read_run, TruncatedRecording

    mcap = tmp_path / 'killed' / 'run.mcap'
    node = ros.start_track_node({'mcap_path': str(mcap), 'status_period': 0.1})
    publisher = ros.odometry_publisher()
    v = 200.0
    publish_ramp(publisher, 200, -1.0, v)
    wait_until(lambda: ros.status().get('passages_done') == 1, 60, 'a passage')
    status = ros.status()
    frames, received = status['frames_published'], status['odometry_received']
    assert received + status['odometry_lost'] == 200          # every message accounted for

    def on_disk():
        try:
            run = read_run(mcap)
        except TruncatedRecording as error:
            run = error.run
        except ValueError:   # nothing complete yet
            return 0, 0
        return len(run.get('/track/displacement', [])), len(run.get('/train/odometry', []))

    wait_until(lambda: on_disk() == (frames, received), 30, 'the frames and odometry on disk')
    (writer,) = [child for child in psutil.Process(node.pid).children()
                 if 'transrad_ros.io.mcap_writer' in child.cmdline()]
    node.kill()
    node.wait(timeout=30)
    writer.wait(timeout=30)
    assert replay.main([str(mcap.parent), '-o', str(tmp_path / 'replay')]) == 0
    assert 'truncated' not in capsys.readouterr().err
    summary = json.loads((tmp_path / 'replay' / 'killed_summary.json').read_text())
    assert summary['frames'] == frames and summary['odometry_messages'] == received
    doctor(mcap)


def test_the_train_comes_from_the_parameters_and_is_published(ros, tmp_path):
    """train.axle_offsets and axle_loads are DOUBLE_ARRAYs; track/parameters carries them."""
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter_client import AsyncParameterClient

    received = []
    ros.node.create_subscription(String, '/track/parameters', received.append, LATCHED_QOS)
    train = {'axle_offsets': [0.0, 2.5], 'axle_loads': [80000.0, 60000.0]}
    node = ros.start_track_node(case={**CASE, 'train': train})
    wait_until(lambda: received, 60, 'the parameters')
    case = json.loads(received[0].data)['case']
    assert (case['train.axle_offsets'], case['train.axle_loads']) == ([0.0, 2.5], [8e4, 6e4])
    client = AsyncParameterClient(ros.node, 'track_response')
    assert client.wait_for_services(timeout_sec=30)
    future = call_until_answered(lambda: client.get_parameters(['train.axle_offsets']), 30,
                                 'the parameter')
    value = future.result().values[0]
    assert value.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert list(value.double_array_value) == [0.0, 2.5]
    code, log = stop(node)
    assert code == 0, log


def test_the_simulator_starts_once_the_track_node_has_matched_it(ros, tmp_path):
    """The simulator sees a subscription match before the subscriber may have matched it,
    and a best-effort subscriber (the track node's default) drops what comes in between:
    27-98 ms of a passage's first odometry in 2 of 4 benchmark runs. With a track node's
    status on the graph it waits until that says the odometry is matched; then the first
    sample, t = 0, arrives first."""
    from rclpy.qos import qos_profile_sensor_data

    got = []
    odometry = ros.node.create_subscription(Odometry, 'train/odometry', got.append,
                                            qos_profile_sensor_data)
    status = ros.node.create_publisher(String, 'track/status', 10)

    def say(publishers):
        status.publish(String(data=json.dumps({'odometry_publishers': publishers})))

    config = params_file(tmp_path / 'train.yaml', train={**TRAIN, 'time_scale': 1.0})
    simulator = ros.start('transrad_ros.nodes.train_simulator', '--ros-args', '--params-file',
                          str(config))
    wait_until(lambda: odometry.get_publisher_count() > 0, 120, 'the simulator')
    silent = time.monotonic() + 1.0
    while time.monotonic() < silent:        # not matched yet, in the track node's words
        say(0)
        time.sleep(0.05)
    assert not got
    deadline = time.monotonic() + 30
    while not got and time.monotonic() < deadline:
        say(1)
        time.sleep(0.05)
    assert got and (got[0].header.stamp.sec, got[0].header.stamp.nanosec) == (0, 0)
    assert simulator.wait(timeout=60) == 0


def test_the_simulated_train_runs_until_its_last_axle_has_left():
    """The simulator's passage lasts as long as the node's: the car's last axle is 20 m back.

    It stopped at domain.L + numerics.tail, where the car's node passage was 20 m short of
    its end, and the node waited for odometry that never came.
    """
    car = load_params(CONFIG / 'train_car.yaml')
    single = with_overrides(car, train={'axle_offsets': [0.0]})
    assert car.exit_position() == pytest.approx(car.velocity() * car.duration())
    assert car.exit_position() - single.exit_position() == pytest.approx(20.0)
    assert single.exit_position() == car.domain.L + car.numerics.tail


@pytest.mark.parametrize('module', ['track_response', 'train_simulator'])
def test_help_prints_usage_and_parameters_and_exits(module):
    """``--help`` prints the usage and the parameter table and exits 0; it started the node."""
    done = subprocess.run([sys.executable, '-m', f'transrad_ros.nodes.{module}', '--help'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f'usage: ros2 run transrad_ros {module}')
    assert 'load.speed = 0.95' in done.stdout and 'beam.EI' in done.stdout


def test_use_sim_time_keeps_the_status_going(ros, tmp_path):
    """With use_sim_time and no /clock the node's clock stands still; track/status, a wall-time
    report, goes on (its timer was on the node's clock and stopped)."""
    node = ros.start_track_node({'status_period': 0.1}, '-p', 'use_sim_time:=true')
    ros.wait_for_track_node()
    seen = len(ros.statuses())
    wait_until(lambda: len(ros.statuses()) >= seen + 5, 30, 'five more statuses')
    code, log = stop(node)
    assert code == 0, log


def test_play_republishes_every_frame_in_order_with_its_stamps(passages, ros):
    """``transrad-replay --play``: a subscriber receives every recorded frame, in order, the
    deflection with its recorded stamp, the displacement with its recorded data."""
    from transrad_ros.cli.play import play
    from transrad_ros.io.mcap_replay import read_run

    recorded = read_run(passages['mcap'])

    def stamp(msg):
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec

    clouds = [stamp(m) for _, m in recorded['/track/deflection']]
    arrays = [list(m.data) for _, m in recorded['/track/displacement']]
    log_span = 1e-9 * (max(t for t, _ in recorded['/track/deflection']) -
                       min(t for t, _ in recorded['/track/deflection']))
    count = play(passages['mcap'], rate=max(1.0, log_span / 3.0), node=ros.node, wait_s=1.0)
    assert count == sum(map(len, recorded.values()))
    wait_until(lambda: len(ros.messages('track/displacement')) == len(arrays), 60,
               'every frame')
    assert [stamp(m) for m in ros.messages('track/deflection')] == clouds
    assert [list(m.data) for m in ros.messages('track/displacement')] == arrays
