"""The Rerun sink writes recordings that Rerun verifies and that hold what was logged."""
from collections import Counter
import os
import signal
import socket
import subprocess
import time

import numpy as np
import pytest

rr_chunk = pytest.importorskip('rerun.chunk')

from tools import cli  # noqa: E402
from transrad_ros.io.rerun_sink import RerunSink  # noqa: E402

X = np.linspace(0.0, 60.0, 121)
FRAMES = 30


def pulse(k):
    """Frame k of a made-up displacement wave [m]."""
    return 1e-3 * np.exp(-((X - 10.0 - k) / 3.0) ** 2)


def log_run(sink):
    for k in range(FRAMES):
        t = 0.01 * k
        w = pulse(k)
        sink.log_frame(t, w, 10.0 + k, w_pl=0.1 * w, branch=np.arange(X.size) % 5)
        sink.log_scalar('w_load', t, w.max())
        sink.log_scalar('power', t, 2.0 * k)
    sink.log_events([0.0, 0.1, 0.2], [f'passage step {k}' for k in (0, 10, 20)])
    sink.log_events([], [])


def verify(path):
    result = subprocess.run([cli('rerun'), 'rrd', 'verify', str(path)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'verified without error' in result.stdout + result.stderr


def test_recording_verifies_and_holds_the_frames(tmp_path):
    path = tmp_path / 'run.rrd'
    with RerunSink(path, X) as sink:
        log_run(sink)
    verify(path)
    rows = Counter()
    strips, events = {}, []
    for chunk in rr_chunk.RrdReader(path).stream():
        if chunk.is_static:
            continue
        assert 'sim_time' in chunk.timeline_names
        rows[chunk.entity_path] += chunk.num_rows
        if chunk.entity_path == '/events':
            batch = chunk.to_record_batch()
            events += zip(batch.column('sim_time').to_pylist(),
                          batch.column('TextLog:text').to_pylist())
        if chunk.entity_path == '/beam/deflection':
            batch = chunk.to_record_batch()
            times = batch.column('sim_time').to_pylist()
            for t, strip in zip(times, batch.column('LineStrips2D:strips').to_pylist()):
                strips[t] = np.array(strip[0])
    assert rows == {'/beam/deflection': FRAMES, '/beam/load': FRAMES, '/beam/plastic': FRAMES,
                    '/beam/branch': FRAMES, '/series/w_load': FRAMES, '/series/power': FRAMES,
                    '/events': 3}
    assert [(t.total_seconds(), text[0]) for t, text in sorted(events)] == [
        (0.0, 'passage step 0'), (0.1, 'passage step 10'), (0.2, 'passage step 20')]
    last = strips[max(strips)]
    np.testing.assert_allclose(last[:, 0], X, rtol=1e-6)
    np.testing.assert_allclose(last[:, 1], -1e3 * pulse(FRAMES - 1), rtol=1e-6, atol=1e-9)


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def listening(port):
    with socket.socket() as probe:
        return probe.connect_ex(('127.0.0.1', port)) == 0


def test_streams_to_a_viewer_address_while_saving(tmp_path):
    port = free_port()
    server = subprocess.Popen([cli('rerun'), '--serve-grpc', '--bind', '127.0.0.1',
                               '--port', str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)     # the CLI wraps the server binary
    try:
        deadline = time.monotonic() + 30
        while not listening(port):
            assert time.monotonic() < deadline and server.poll() is None, 'no gRPC server'
            time.sleep(0.1)
        path = tmp_path / 'streamed.rrd'
        sink = RerunSink(path, X, url=f'rerun+http://127.0.0.1:{port}/proxy')
        log_run(sink)
        sink.close()  # raises if the server was not reached
        sink.close()
    finally:
        os.killpg(server.pid, signal.SIGTERM)                   # wrapper and binary alike
        server.wait(timeout=30)
    verify(path)


def test_a_frame_is_recorded_as_it_was_when_logged(tmp_path):
    """The caller may reuse its arrays at once: the sink's thread logs the values of the call.

    One array, overwritten after each call, logged as 30 frames: each recorded frame is its
    own. (Logging w itself, not the copy the call makes, records later values: checked once.)
    """
    path = tmp_path / 'reused.rrd'
    w = np.empty(X.size)
    with RerunSink(path, X) as sink:
        for k in range(FRAMES):
            w[:] = pulse(k)
            sink.log_frame(0.01 * k, w, 10.0 + k)
        w[:] = np.nan
    strips = {}
    for chunk in rr_chunk.RrdReader(path).stream():
        if chunk.entity_path == '/beam/deflection':
            batch = chunk.to_record_batch()
            for t, strip in zip(batch.column('sim_time').to_pylist(),
                                batch.column('LineStrips2D:strips').to_pylist()):
                strips[round(t.total_seconds() * 100)] = np.array(strip[0])[:, 1]
    assert sorted(strips) == list(range(FRAMES))
    for k, strip in strips.items():
        np.testing.assert_allclose(strip, -1e3 * pulse(k), rtol=1e-6, atol=1e-9)


def test_misuse_is_refused(tmp_path):
    with pytest.raises(ValueError, match='path, a url'):
        RerunSink(None, X)
    with RerunSink(tmp_path / 'bad.rrd', X) as sink, pytest.raises(ValueError, match='shape'):
        sink.log_frame(0.0, np.zeros(3), 1.0)
    with pytest.raises(ValueError, match='closed'):
        sink.log_scalar('w_load', 0.0, 1.0)
