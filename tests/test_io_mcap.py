"""The MCAP recorder writes what rosbag2 writes, and independent readers and checkers agree."""
import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

from nav_msgs.msg import Odometry
import numpy as np
import psutil
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

mcap_reader = pytest.importorskip('mcap.reader')
pytest.importorskip('mcap_ros2')
anyreader = pytest.importorskip('rosbags.highlevel')
yaml = pytest.importorskip('yaml')

from tools import cli  # noqa: E402
from transrad_ros.io.mcap_replay import displacement_series, read_run  # noqa: E402
from transrad_ros.io.mcap_sink import McapRecorder  # noqa: E402
from transrad_ros.io.rosbag2_layout import (  # noqa: E402
    DELIMITER, interface_file, message_definition, type_hash)

NODES = 7
FRAMES = 25
T0_NS = 1_700_000_000_000_000_000
DT_NS = 2_000_000
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(autouse=True)
def ros_log_dir(tmp_path, monkeypatch):
    """Keep ROS logs out of the home directory."""
    monkeypatch.setenv('ROS_LOG_DIR', str(tmp_path / 'ros_log'))


def displacement(k):
    """Frame k of a made-up displacement field [m]."""
    return 1e-3 * np.sin(np.arange(NODES) + 0.1 * k)


def displacement_msg(k):
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='x', size=NODES, stride=NODES)]
    msg.data = displacement(k).tolist()
    return msg


def odometry_msg(k):
    msg = Odometry()
    msg.header.frame_id = 'track'
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(T0_NS + k * DT_NS, 10**9)
    msg.pose.pose.position.x = 0.5 * k
    msg.twist.twist.linear.x = 30.0 + k
    return msg


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    """A run with displacement, odometry, a latched grid (written raw) and an idle topic."""
    path = tmp_path_factory.mktemp('mcap') / 'run.mcap'
    with McapRecorder(path) as bag:
        bag.add_topic('track/plastic', 'std_msgs/msg/Float64MultiArray')
        bag.add_topic('track/displacement', 'std_msgs/msg/Float64MultiArray')
        bag.add_topic('/train/odometry', 'nav_msgs/Odometry')
        bag.add_topic('track/grid', 'std_msgs/msg/Float64MultiArray', qos_profile=LATCHED)
        grid = Float64MultiArray(data=np.linspace(0.0, 6.0, NODES).tolist())
        bag.write('track/grid', serialize_message(grid), T0_NS, publish_time_ns=T0_NS - 5)
        for k in range(FRAMES):
            bag.write_message('train/odometry', odometry_msg(k), T0_NS + k * DT_NS)
            bag.write_message('track/displacement', displacement_msg(k), T0_NS + k * DT_NS)
    return path


def test_schema_is_rosbag2_layout():
    """Dependencies follow, depth-first and sorted, each after the 80 '=' delimiter."""
    def msg(name):
        return interface_file(name, '.msg').read_text()

    expected = (msg('std_msgs/msg/Float64MultiArray')
                + f'\n{DELIMITER}\nMSG: std_msgs/MultiArrayLayout\n'
                + msg('std_msgs/msg/MultiArrayLayout')
                + f'\n{DELIMITER}\nMSG: std_msgs/MultiArrayDimension\n'
                + msg('std_msgs/msg/MultiArrayDimension'))
    assert message_definition('std_msgs/msg/Float64MultiArray') == expected
    headers = [line for line in message_definition('nav_msgs/msg/Odometry').splitlines()
               if line.startswith('MSG: ')]
    assert headers == ['MSG: ' + name for name in (
        'geometry_msgs/PoseWithCovariance', 'geometry_msgs/Pose', 'geometry_msgs/Point',
        'geometry_msgs/Quaternion', 'geometry_msgs/TwistWithCovariance', 'geometry_msgs/Twist',
        'geometry_msgs/Vector3', 'std_msgs/Header', 'builtin_interfaces/Time')]


def test_share_dirs_found_without_ament_prefix_path(monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert interface_file('nav_msgs/msg/Odometry', '.msg').is_file()
    monkeypatch.setenv('AMENT_PREFIX_PATH', '/nonexistent')
    assert type_hash('nav_msgs/msg/Odometry').startswith('RIHS01_')


def test_rosbags_reads_every_message(recording):
    with anyreader.AnyReader([recording]) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert set(connections) == {'/track/displacement', '/train/odometry', '/track/grid'}
        assert connections['/train/odometry'].msgtype == 'nav_msgs/msg/Odometry'
        assert reader.message_count == 2 * FRAMES + 1
        seen = {topic: [] for topic in connections}
        for connection, t_ns, raw in reader.messages():
            seen[connection.topic].append((t_ns, reader.deserialize(raw, connection.msgtype)))
        qos = connections['/track/grid'].ext.offered_qos_profiles[0]
        assert qos.durability.name == 'TRANSIENT_LOCAL'
    assert {topic: len(messages) for topic, messages in seen.items()} == {
        '/track/displacement': FRAMES, '/train/odometry': FRAMES, '/track/grid': 1}
    for k, (t_ns, msg) in enumerate(seen['/track/displacement']):
        assert t_ns == T0_NS + k * DT_NS
        assert msg.layout.dim[0].label == 'x' and msg.layout.dim[0].size == NODES
        np.testing.assert_array_equal(msg.data, displacement(k))
    for k, (t_ns, msg) in enumerate(seen['/train/odometry']):
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == t_ns
        assert msg.header.frame_id == 'track'
        assert (msg.pose.pose.position.x, msg.twist.twist.linear.x) == (0.5 * k, 30.0 + k)
    np.testing.assert_array_equal(seen['/track/grid'][0][1].data, np.linspace(0, 6, NODES))


def test_records_as_rosbag2_writes_them(recording):
    with open(recording, 'rb') as stream:
        reader = mcap_reader.make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {'std_msgs/msg/Float64MultiArray', 'nav_msgs/msg/Odometry'}
        assert {s.encoding for s in schemas.values()} == {'ros2msg'}
        odometry = schemas['nav_msgs/msg/Odometry'].data.decode()
        assert odometry == message_definition('nav_msgs/msg/Odometry')
        channels = {c.topic: c for c in summary.channels.values()}
        for topic, channel in channels.items():
            assert channel.message_encoding == 'cdr'
            schema = summary.schemas[channel.schema_id].name
            digest = json.loads(interface_file(schema, '.json').read_text())['type_hashes'][0]
            assert channel.metadata['topic_type_hash'] == digest['hash_string']
            (offer,) = yaml.safe_load(channel.metadata['offered_qos_profiles'])
            assert offer['reliability'] == 'reliable'
            assert offer['durability'] == (
                'transient_local' if topic == '/track/grid' else 'volatile')
            assert offer['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
        assert summary.chunk_indexes and summary.statistics.message_count == 2 * FRAMES + 1
        (metadata,) = list(reader.iter_metadata())
    assert metadata.name == 'rosbag2'
    bag = yaml.safe_load(metadata.metadata['serialized_metadata'])
    assert (bag['version'], bag['storage_identifier']) == (9, 'mcap')
    assert bag['message_count'] == 2 * FRAMES + 1
    assert bag['starting_time']['nanoseconds_since_epoch'] == T0_NS
    assert bag['duration']['nanoseconds'] == (FRAMES - 1) * DT_NS
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in bag['topics_with_message_count']}
    assert counts == {'/track/displacement': FRAMES, '/train/odometry': FRAMES, '/track/grid': 1,
                      '/track/plastic': 0}


def doctor(path, *options):
    """Run pymcap-cli doctor with options; return its JSON summary line."""
    result = subprocess.run([cli('pymcap-cli'), 'doctor', '--format', 'jsonl', *options,
                             str(path)], capture_output=True, text=True, timeout=120)
    lines = [json.loads(line) for line in result.stdout.splitlines() if line.startswith('{')]
    findings = [line for line in lines if line['type'] == 'finding']
    summary = next(line for line in lines if line['type'] == 'summary')
    assert result.returncode == 0, result.stdout + result.stderr
    assert [f for f in findings if f['severity'] != 'info'] == [], findings
    return summary


def test_doctor_is_clean(recording):
    summary = doctor(recording)
    assert (summary['errors'], summary['warnings'], summary['complete']) == (0, 0, True)
    assert summary['messages'] == 2 * FRAMES + 1


def test_rerun_mcap_check(recording):
    result = subprocess.run([cli('rerun'), 'mcap', 'check', str(recording)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    rows = [row for row in map(str.split, result.stdout.splitlines())
            if len(row) > 3 and row[1].isdigit()]
    assert sorted(row[-2] for row in rows) == [
        '/track/displacement', '/track/grid', '/train/odometry']
    assert {row[0] for row in rows} == {'ok'}


def test_replay(recording):
    run = read_run(recording)
    assert {topic: len(messages) for topic, messages in run.items()} == {
        '/track/displacement': FRAMES, '/train/odometry': FRAMES, '/track/grid': 1}
    assert run['/train/odometry'][3][1].twist.twist.linear.x == 33.0
    t, w = displacement_series(recording)
    np.testing.assert_allclose(t, (T0_NS + DT_NS * np.arange(FRAMES)) * 1e-9)
    np.testing.assert_array_equal(w, [displacement(k) for k in range(FRAMES)])
    with pytest.raises(KeyError, match='track/plastic'):
        displacement_series(recording, 'track/plastic')


def test_misuse_is_refused(tmp_path):
    bag = McapRecorder(tmp_path / 'misuse.mcap')
    bag.add_topic('a', 'std_msgs/msg/Float64MultiArray')
    with pytest.raises(KeyError, match='/b'):
        bag.write('b', b'', 0)
    with pytest.raises(TypeError, match='Float64MultiArray'):
        bag.write_message('a', Odometry(), 0)
    with pytest.raises(ValueError, match='already'):
        bag.add_topic('/a', 'std_msgs/msg/Float64MultiArray')
    bag.close()
    bag.close()
    assert bag.closed
    with pytest.raises(ValueError, match='closed'):
        bag.write_message('a', Float64MultiArray(), 0)
    assert doctor(tmp_path / 'misuse.mcap')['messages'] == 0


RECORD_UNTIL_SIGNAL = textwrap.dedent("""
    import signal
    import sys

    from std_msgs.msg import Float64MultiArray

    from transrad_ros.io.mcap_sink import McapRecorder


    def close_and_return(signum, frame):
        bag.close()


    def close_and_exit(signum, frame):
        bag.close()
        sys.exit(0)


    bag = McapRecorder(sys.argv[1])
    bag.add_topic('track/displacement', 'std_msgs/msg/Float64MultiArray')
    if sys.argv[2] == 'keyboard_interrupt':
        # a job started with & inherits SIGINT ignored, and Python then leaves it so
        signal.signal(signal.SIGINT, signal.default_int_handler)
    else:
        signal.signal(signal.SIGTERM, globals()[sys.argv[2]])
    msg = Float64MultiArray()
    k = 0
    try:
        while not bag.closed:
            msg.data = [float(k)] * 1000
            bag.write_message('track/displacement', msg, k)
            k += 1
            if k == 2000:
                print('recording', flush=True)
    except ValueError:  # the handler closed the bag between two writes
        if not bag.closed:
            raise
    except KeyboardInterrupt:  # SIGINT anywhere, as in a node's spin loop
        pass
    finally:
        bag.close()
""")


@pytest.mark.parametrize('handler', ['close_and_return', 'close_and_exit', 'keyboard_interrupt'])
def test_signal_leaves_a_valid_file(tmp_path, handler):
    """SIGTERM to a handler that calls close, or SIGINT then close, during writes."""
    path = tmp_path / 'killed.mcap'
    script = tmp_path / 'record.py'
    script.write_text(RECORD_UNTIL_SIGNAL)
    process = subprocess.Popen([sys.executable, str(script), str(path), handler],
                               stdout=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        assert process.stdout.readline().strip() == 'recording'
        process.send_signal(signal.SIGINT if handler == 'keyboard_interrupt' else signal.SIGTERM)
        assert process.wait(timeout=60) == 0
    finally:
        process.kill()
        process.stdout.close()
    count = doctor(path)['messages']
    assert count >= 2000
    with anyreader.AnyReader([path]) as reader:
        values = [reader.deserialize(raw, c.msgtype).data[0] for c, _, raw in reader.messages()]
    assert values == list(range(count))


def test_forgotten_close_still_leaves_a_valid_file(tmp_path):
    path = tmp_path / 'forgotten.mcap'
    script = textwrap.dedent("""
        import sys

        from std_msgs.msg import Float64MultiArray

        from transrad_ros.io.mcap_sink import McapRecorder

        bag = McapRecorder(sys.argv[1])
        bag.add_topic('track/displacement', 'std_msgs/msg/Float64MultiArray')
        for k in range(10):
            bag.write_message('track/displacement', Float64MultiArray(data=[float(k)]), k)
    """)
    subprocess.run([sys.executable, '-c', script, str(path)], check=True, timeout=60)
    assert doctor(path)['messages'] == 10


@pytest.mark.skipif(not os.path.exists('/dev/full'), reason='needs /dev/full')
def test_write_failure_stops_the_recording_without_raising_in_write():
    errors = []
    bag = McapRecorder('/dev/full', on_error=errors.append)
    bag.add_topic('a', 'std_msgs/msg/Float64MultiArray')
    for k in range(100):
        bag.write('a', bytes(100_000), k)     # a write error never reaches the caller here
    with pytest.raises(RuntimeError, match='recording failed') as failure:
        bag.close()
    assert failure.value.__cause__.errno == errno.ENOSPC
    assert [error.errno for error in errors] == [errno.ENOSPC]    # reported once
    assert bag.dropped == 100 and bag.error is errors[0]
    bag.close()


IDLE_AFTER_2000 = textwrap.dedent("""
    import sys

    from std_msgs.msg import Float64MultiArray

    from transrad_ros.io.mcap_sink import McapRecorder

    bag = McapRecorder(sys.argv[1])
    bag.add_topic('track/displacement', 'std_msgs/msg/Float64MultiArray')
    for k in range(2000):
        bag.write_message('track/displacement', Float64MultiArray(data=[float(k)] * 1000), k)
    print('recording', flush=True)
    sys.stdin.read()   # alive and idle until killed
""")


def _recording_idle(tmp_path, path):
    """Start IDLE_AFTER_2000 in a process group of its own; return it once it has written."""
    process = subprocess.Popen([sys.executable, '-c', IDLE_AFTER_2000, str(path)],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                               env=os.environ.copy(), cwd=tmp_path, start_new_session=True)
    assert process.stdout.readline().strip() == 'recording'
    return process


def _salvaged(path):
    """The displacement messages in the complete chunks of ``path``, whole or truncated."""
    from transrad_ros.io.mcap_replay import TruncatedRecording

    try:
        return read_run(path)['/track/displacement']
    except TruncatedRecording as error:
        return error.run.get('/track/displacement', [])
    except ValueError:
        return []


def _wait_on_disk(path, count):
    deadline = time.monotonic() + 30
    while len(_salvaged(path)) < count:
        assert time.monotonic() < deadline, f'{len(_salvaged(path))} of {count} messages on disk'
        time.sleep(0.05)


def _killed(process):
    os.killpg(process.pid, signal.SIGKILL)     # the recording process's whole group
    process.wait()
    process.stdin.close()
    process.stdout.close()


def test_sigkill_of_the_recording_process_group_leaves_a_whole_file(tmp_path):
    """The writer process, in a session of its own, finishes the file when its input ends."""
    path = tmp_path / 'killed.mcap'
    process = _recording_idle(tmp_path, path)
    try:
        _wait_on_disk(path, 2000)      # in the writer: the node has sent them
        (writer,) = psutil.Process(process.pid).children()
    finally:
        _killed(process)
    writer.wait(timeout=30)
    assert [msg.data[0] for _, msg in read_run(path)['/track/displacement']] == list(range(2000))
    assert doctor(path)['complete']


def test_sigkill_of_the_writer_loses_at_most_the_flush_period(tmp_path):
    """An idle recorder has every message on disk within FLUSH_PERIOD; SIGKILL of the writer
    then loses none, its metadata.yaml says so, and after transrad-recover rosbags and
    pymcap-cli read it."""
    from transrad_ros.cli import recover
    from transrad_ros.io.mcap_replay import TruncatedRecording

    path = tmp_path / 'killed.mcap'
    process = _recording_idle(tmp_path, path)
    try:
        _wait_on_disk(path, 2000)
        for writer in psutil.Process(process.pid).children():
            writer.kill()
            writer.wait(timeout=30)
    finally:
        _killed(process)
    with pytest.raises(TruncatedRecording):
        read_run(path)
    assert [msg.data[0] for _, msg in _salvaged(path)] == list(range(2000))
    # metadata.yaml was written at the start and refreshed at the flushes: the killed bag's
    # folder says what its complete chunks hold (there was none before close)
    info = yaml.safe_load((tmp_path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 2000 and info['relative_file_paths'] == ['killed.mcap']
    # standard tools refuse it as killed; transrad-recover rewrites it whole
    with pytest.raises(Exception):
        with anyreader.AnyReader([tmp_path]) as reader:
            list(reader.messages())
    assert recover.main([str(tmp_path)]) == 0
    doctor(path)
    with anyreader.AnyReader([tmp_path]) as reader:
        data = [reader.deserialize(raw, c.msgtype).data[0] for c, _, raw in reader.messages()]
    assert data == list(range(2000))
    assert (tmp_path / 'killed.mcap.truncated').stat().st_size > 0     # as killed, kept
    assert recover.main([str(tmp_path)]) == 0                          # whole: left as it is


def test_a_partial_writev_is_carried_on_where_it_stopped(monkeypatch):
    """The feeder's writes survive writev writing less than asked (a signal, a full pipe)."""
    from transrad_ros.io import mcap_sink

    calls = []

    def partial(fd, views):        # at most 1000 bytes a call, cut anywhere
        calls.append(len(views))
        assert len(calls) <= 10, 'no progress'
        return os.write(fd, b''.join(bytes(view) for view in views)[:1000])

    monkeypatch.setattr(os, 'writev', partial)
    buffers = [bytes([k]) * size for k, size in enumerate((0, 7, 1500, 3, 999, 2001))]
    read, write = os.pipe()
    try:
        mcap_sink._write_all(write, buffers)
        os.close(write)
        with os.fdopen(read, 'rb') as pipe:
            assert pipe.read() == b''.join(buffers)
    finally:
        for fd in (read, write):
            try:
                os.close(fd)
            except OSError:
                pass


def test_recover_refuses_what_it_cannot_recover_in_one_line(tmp_path, capsys):
    """Not MCAP, no complete chunk, or no bag: exit 2 and one line naming the file."""
    from transrad_ros.cli import recover

    (tmp_path / 'a').mkdir()
    (tmp_path / 'a' / 'x.mcap').write_bytes(b'not an mcap file at all')
    (tmp_path / 'b').mkdir()
    for folder in ('a', 'b'):
        assert recover.main([str(tmp_path / folder)]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith('transrad-recover: ') and str(tmp_path / folder) in line


def test_the_folder_is_a_rosbag2_bag(recording):
    """metadata.yaml next to the file: rosbags opens the folder, as ros2 bag info would."""
    with anyreader.AnyReader([recording.parent]) as reader:
        assert reader.message_count == 2 * FRAMES + 1
        assert {c.topic for c in reader.connections} == {   # idle topics listed, as rosbag2
            '/track/displacement', '/train/odometry', '/track/grid', '/track/plastic'}
