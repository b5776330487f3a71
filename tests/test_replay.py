"""transrad-replay on a run recorded as the track node records it, from the batch solver."""
import json

import numpy as np
import pytest

pytest.importorskip('mcap_ros2')
from nav_msgs.msg import Odometry  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String  # noqa: E402

from test_io_rerun import verify  # noqa: E402
from transrad_ros.cli import replay  # noqa: E402
from transrad_ros.core.linear.under_load import under_load  # noqa: E402
from transrad_ros.core.model.params import Params, to_flat, with_overrides  # noqa: E402
from transrad_ros.core.solvers.sequential import Simulation  # noqa: E402
from transrad_ros.io.mcap_sink import McapRecorder  # noqa: E402
from transrad_ros.nodes.qos import LATCHED_QOS  # noqa: E402
from transrad_ros.nodes.wire import set_stamp  # noqa: E402

CASE = with_overrides(Params(), transition={'x_tc': 10.0}, domain={'L': 20.0, 'dx': 0.1},
                      numerics={'f_max': 250.0}, load={'speed': 0.5},
                      foundation={'plastic': False})
T_ENTRY = 0.05          # [s] stamp time at which the load is at x = 0
W_PL_DEPTH = -2e-3      # [m] of a made-up triangular plastic deformation, 4 m wide


def array(values, dim):
    msg = Float64MultiArray(data=np.asarray(values, float).tolist())
    msg.layout.dim = [dim]
    return msg


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A passage written topic by topic as the node writes it, and the solver's result."""
    tmp = tmp_path_factory.mktemp('replay')
    sim = Simulation(CASE)
    res = sim.run()
    x, v = res.x, sim.v
    dim = MultiArrayDimension(label='x', size=x.size, stride=x.size)
    w_pl = W_PL_DEPTH * np.clip(1.0 - np.abs(x - 10.0) / 2.0, 0.0, None)
    path = tmp / 'run.mcap'
    with McapRecorder(path) as bag:
        for topic, kind, qos in (('track/grid', 'std_msgs/msg/Float64MultiArray', LATCHED_QOS),
                                 ('track/parameters', 'std_msgs/msg/String', LATCHED_QOS),
                                 ('track/displacement', 'std_msgs/msg/Float64MultiArray', None),
                                 ('track/plastic_deformation', 'std_msgs/msg/Float64MultiArray',
                                  LATCHED_QOS),
                                 ('track/status', 'std_msgs/msg/String', None),
                                 ('train/odometry', 'nav_msgs/msg/Odometry', None)):
            bag.add_topic(topic, kind, qos)
        bag.write_message('track/grid', array(x, dim), 0)
        bag.write_message('track/parameters', String(data=json.dumps(
            {'case': to_flat(CASE), 'settings': {}})), 0)
        for t in np.arange(0.0, T_ENTRY, 0.01):   # the steady state before entry
            msg = Odometry()
            set_stamp(msg.header.stamp, t)
            msg.pose.pose.position.x, msg.twist.twist.linear.x = v * (t - T_ENTRY), v
            bag.write_message('train/odometry', msg, round(t * 1e9))
            w, _ = sim.track.initial_state(v * (t - T_ENTRY))
            bag.write_message('track/displacement', array(w, dim), round(t * 1e9))
        for t, w in zip(res.t, res.w):
            bag.write_message('track/displacement', array(w, dim), round((T_ENTRY + t) * 1e9))
        t_end = T_ENTRY + res.t[-1]
        bag.write_message('track/plastic_deformation', array(w_pl, dim), round(t_end * 1e9))
        events = [{'t': T_ENTRY, 'text': 'passage 1: load enters x = 0'},
                  {'t': t_end, 'text': 'passage 1 done'}]
        for k, (t, passage_end) in enumerate(((T_ENTRY, None), (t_end, t_end))):
            status = {'state': 'done' if passage_end else 'in_domain', 'events': [events[k]],
                      'passage': {'index': 1, 't_entry': T_ENTRY, 't_end': passage_end,
                                  'velocity': v, 'energy_input_J': 2.5 * k}}
            bag.write_message('track/status', String(data=json.dumps(status)), round(t * 1e9))
    return {'path': path, 'res': res, 'v': v, 'w_pl': w_pl, 'events': events, 'tmp': tmp}


def test_summary(recorded, capsys):
    out = recorded['tmp'] / 'out'
    rrd = recorded['tmp'] / 'run.rrd'
    assert replay.main([str(recorded['path']), '-o', str(out), '--rrd', str(rrd)]) == 0
    assert 'passage 1: energy input' in capsys.readouterr().out
    summary = json.loads((out / 'run_summary.json').read_text())
    res = recorded['res']
    (passage,) = summary['passages']
    assert passage['frames'] == res.t.size
    i, j = np.unravel_index(np.argmin(res.w), res.w.shape)
    down = passage['peak']['down']
    assert (down['w_m'], down['x_m']) == pytest.approx((res.w[i, j], res.x[j]), rel=1e-9)
    assert down['t_s'] == pytest.approx(T_ENTRY + res.t[i], abs=0.5e-9)   # ns stamps
    assert passage['energy_input_J'] == 2.5   # the node's, from its last status
    assert passage['w_under_load_min_m'] == pytest.approx(
        np.nanmin(under_load(res.x, res.w, res.x_load)), rel=1e-6)   # ns-rounded times
    assert summary['plastic']['A_pl_m2'] == pytest.approx(2.0 * W_PL_DEPTH, rel=1e-6)
    assert summary['events'] == recorded['events']
    assert summary['case'] == to_flat(CASE)
    assert (out / 'run_snapshots.png').stat().st_size > 10_000
    verify(rrd)


def test_a_file_without_track_topics_is_refused(tmp_path, capsys):
    path = tmp_path / 'other.mcap'
    with McapRecorder(path) as bag:
        bag.add_topic('chatter', 'std_msgs/msg/String')
        bag.write_message('chatter', String(data='hello'), 1)
    assert replay.main([str(path)]) == 2
    assert 'not a track run' in capsys.readouterr().err


def test_a_truncated_file_is_salvaged_to_its_complete_chunks(recorded, tmp_path, capsys):
    data = recorded['path'].read_bytes()
    path = tmp_path / 'cut.mcap'
    path.write_bytes(data[:len(data) // 2])          # what a SIGKILL leaves, at worst
    assert replay.main([str(path), '-o', str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'truncated' in err[0] and 'salvaged' in err[0]
    summary = json.loads((tmp_path / 'cut_summary.json').read_text())
    frames = summary['frames']
    assert 0 < frames < len(recorded['res'].t)
    full = replay.load(recorded['path'])
    np.testing.assert_array_equal(replay.load(path).w, full.w[:frames])


@pytest.mark.parametrize('content, expected', [
    (b'', 'empty file'), (b'not an mcap file at all\n', 'not an MCAP file'),
    (b'\x89MCAP0\r\n\x01\x00', 'truncated before its first complete chunk')])
def test_empty_and_foreign_files_get_one_line_and_status_2(tmp_path, capsys, content, expected):
    path = tmp_path / 'bad.mcap'
    path.write_bytes(content)
    assert replay.main([str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err


def test_a_namespaced_run_and_a_bag_folder(tmp_path, capsys):
    folder = tmp_path / 'bag'
    folder.mkdir()
    dim = MultiArrayDimension(label='x', size=3, stride=3)
    with McapRecorder(folder / 'ns.mcap') as bag:
        for topic in ('/line1/track/grid', '/line1/track/displacement'):
            bag.add_topic(topic, 'std_msgs/msg/Float64MultiArray')
        bag.write_message('/line1/track/grid', array([0.0, 0.1, 0.2], dim), 1)
        for k in range(3):
            bag.write_message('/line1/track/displacement', array([0.0, -1e-3 * k, 0.0], dim),
                              2 + k)
    assert replay.main([str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "namespace ['/line1']: pass --namespace" in err[0]
    assert replay.main([str(folder), '--namespace', 'line1']) == 0
    assert json.loads((folder / 'bag_summary.json').read_text())['frames'] == 3


def test_replay_lists_the_namespaces_a_recording_holds(tmp_path, capsys):
    """``--namespaces``: the track nodes a bag holds, one per line ('/' for the root)."""
    dim = MultiArrayDimension(label='x', size=3, stride=3)
    with McapRecorder(tmp_path / 'two.mcap') as bag:
        for ns in ('/line2', '/line1', ''):
            bag.add_topic(f'{ns}/track/grid', 'std_msgs/msg/Float64MultiArray', LATCHED_QOS)
            bag.write_message(f'{ns}/track/grid', array([0.0, 1.0, 2.0], dim), 0)
    assert replay.main([str(tmp_path), '--namespaces']) == 0
    assert capsys.readouterr().out.split() == ['/', '/line1', '/line2']
