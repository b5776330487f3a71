"""track_response's outputs: its publishers, each message recorded as published.

``track/displacement`` (std_msgs/Float64MultiArray) has no header, so each frame goes out
right after its stamped twin on ``track/deflection`` (sensor_msgs/PointCloud2, frame
``track``: float32 x, y = 0, z = w [m] for viewers, float64 ``w`` exact), whose bytes are
patched in place (:class:`~transrad_ros.nodes.wire.StampedCloud`); the arrays' CDR is a
fixed prefix and the values (:class:`~transrad_ros.nodes.wire.ArrayCDR`). Each message's
CDR goes to the MCAP recorder too, its publish time the simulation time.
"""
from array import array
import time

import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from transrad_ros.core.linear.under_load import under_load
from transrad_ros.io.mcap_sink import McapRecorder
from transrad_ros.nodes.qos import LATCHED_QOS
from transrad_ros.nodes.track_settings import recording_path
from transrad_ros.nodes.wire import ArrayCDR, FRAME_ID, StampedCloud

#: A point of track/deflection: float32 x, y, z for viewers, float64 w [m] exact.
POINT = np.dtype({'names': ['x', 'y', 'z', 'w'], 'formats': ['<f4', '<f4', '<f4', '<f8'],
                  'offsets': [0, 4, 8, 16], 'itemsize': 24})
TOPICS = (('displacement', Float64MultiArray, 1000), ('deflection', PointCloud2, 1000),
          ('grid', Float64MultiArray, LATCHED_QOS),
          ('plastic_deformation', Float64MultiArray, LATCHED_QOS),
          ('parameters', String, LATCHED_QOS), ('status', String, 10))


def topic(key: str) -> str:
    """Return the (relative) name of the output ``key`` of `TOPICS`: ``track/<key>``."""
    return f'track/{key}'


def _ns(seconds):
    return max(0, round(seconds * 1e9))


def open_recordings(settings, namespace: str, name: str, grid_x, on_error):
    """Open the MCAP recorder and the Rerun sink the settings ask for; (None, None) if none.

    The paths' fields resolve as :func:`~transrad_ros.nodes.track_settings.recording_path`
    says; ``on_error`` gets the recorder's write error.
    """
    now = time.time()
    mcap, rrd = (recording_path(settings[key], namespace, name,
                                settings['overwrite_recording'], now)
                 for key in ('mcap_path', 'rrd_path'))
    recorder = rerun = None
    if mcap is not None:
        mcap.parent.mkdir(parents=True, exist_ok=True)
        recorder = McapRecorder(mcap, on_error=on_error)
    if rrd is not None or settings['rerun_url']:
        from transrad_ros.io.rerun_sink import RerunSink  # ~1 s to import: only when used
        if rrd is not None:
            rrd.parent.mkdir(parents=True, exist_ok=True)
        rerun = RerunSink(rrd, grid_x, url=settings['rerun_url'] or None)
    return recorder, rerun


class Outputs:
    """The node's publishers of ``track/*``, the recorder of what they send, and Rerun.

    ``rerun`` (a RerunSink or None) gets every ``rerun_decimation``-th published frame.
    """

    def __init__(self, node, grid_x: np.ndarray, recorder=None, rerun=None,
                 rerun_decimation: int = 1):
        self.recorder, self.rerun, self.rerun_decimation = recorder, rerun, rerun_decimation
        self.grid_x = grid_x
        self.published_pl = None            # the plastic deformation last published
        self._rerun_state_due = False       # w_pl changed since Rerun last got it
        self.pub = {}
        for key, kind, qos in TOPICS:
            self.pub[key] = node.create_publisher(kind, topic(key), qos)
            if recorder is not None:
                recorder.add_topic(self.pub[key].topic_name,
                                   f'{kind.__module__.split(".")[0]}/msg/{kind.__name__}',
                                   qos if qos is LATCHED_QOS else None)
        points = np.zeros(grid_x.size, POINT)
        cloud = PointCloud2(
            height=1, width=grid_x.size, point_step=POINT.itemsize,
            row_step=POINT.itemsize * grid_x.size, is_bigendian=False, is_dense=True,
            fields=[PointField(name=name, offset=POINT.fields[name][1], count=1,
                               datatype=PointField.FLOAT64 if name == 'w' else PointField.FLOAT32)
                    for name in POINT.names])
        cloud.header.frame_id = FRAME_ID
        self.cloud = StampedCloud(cloud, points)
        self.cloud.points['x'] = grid_x
        template = Float64MultiArray(data=array('d', bytes(8 * grid_x.size)))
        template.layout.dim = [MultiArrayDimension(label='x', size=grid_x.size,
                                                   stride=grid_x.size)]
        self._array = ArrayCDR(template)

    def array(self, values) -> bytes:
        """Return the CDR of a Float64MultiArray of ``values`` (one a node), the grid's layout."""
        return self._array.serialized(values)

    def deflection(self, w, t):
        """Return the CDR of the point cloud of the beam deflected by w [m], stamped t [s]."""
        points = self.cloud.points
        points['z'] = w
        points['w'] = w
        return self.cloud.serialized(max(t, 0.0))

    def send(self, key, msg, t):
        """Publish one message (or its CDR bytes) and record the same bytes, now, at t [s]."""
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        publisher = self.pub[key]
        publisher.publish(data)
        if self.recorder is not None:
            self.recorder.write(publisher.topic_name, data, publish_time_ns=_ns(t))

    def publish(self, batch, chosen, w_pl, branch, count, lag: float) -> None:
        """Publish the frames ``chosen`` of a batch, and w_pl first if it changed.

        ``count()`` counts a published frame and returns how many went out so far (the
        Rerun decimation counts them); ``lag`` [s] behind the stamps goes to Rerun.
        """
        if batch.index is not None and not np.array_equal(w_pl, self.published_pl):
            self.published_pl = w_pl.copy()
            self.send('plastic_deformation', self.array(w_pl), batch.t[-1])
            self._rerun_state_due = True
        for k in chosen:
            self.send('deflection', self.deflection(batch.w[k], batch.t[k]), batch.t[k])
            self.send('displacement', self.array(batch.w[k]), batch.t[k])
            if count() % self.rerun_decimation == 0 and self.rerun is not None:
                self._log_rerun(batch, k, branch)
        if self.rerun is not None and batch.index is not None:
            self.rerun.log_scalar('lag_ms', batch.t[-1], 1e3 * lag)

    def _log_rerun(self, batch, k, branch):
        t, x_load = batch.t[k], batch.x_load[k]
        w_pl, branch = (self.published_pl, branch) if self._rerun_state_due else (None, None)
        self._rerun_state_due = False
        self.rerun.log_frame(t, batch.w[k], x_load, w_pl=w_pl, branch=branch)
        if batch.index is not None:
            w_load = under_load(self.grid_x, batch.w[k][None], [x_load])[0]
            self.rerun.log_scalar('w_load_mm', t, 1e3 * w_load)
            self.rerun.log_scalar('power_kW', t, 1e-3 * batch.power[k])
