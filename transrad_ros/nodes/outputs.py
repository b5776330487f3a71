"""track_response's outputs: its publishers, each message recorded as published.

``track/displacement`` (std_msgs/Float64MultiArray) has no header, so each frame goes out
right after its stamped twin on ``track/deflection`` (sensor_msgs/PointCloud2, frame
``track``: float32 x, y = 0, z = w [m] for viewers, float64 ``w`` exact), whose bytes are
patched in place (:class:`~transrad_ros.nodes.wire.StampedCloud`). Each message's CDR goes
to the MCAP recorder too, its publish time the simulation time.
"""
from array import array

import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from transrad_ros.nodes.qos import LATCHED_QOS
from transrad_ros.nodes.wire import StampedCloud

#: A point of track/deflection: float32 x, y, z for viewers, float64 w [m] exact.
POINT = np.dtype({'names': ['x', 'y', 'z', 'w'], 'formats': ['<f4', '<f4', '<f4', '<f8'],
                  'offsets': [0, 4, 8, 16], 'itemsize': 24})
TOPICS = (('displacement', Float64MultiArray, 1000), ('deflection', PointCloud2, 1000),
          ('grid', Float64MultiArray, LATCHED_QOS),
          ('plastic_deformation', Float64MultiArray, LATCHED_QOS),
          ('parameters', String, LATCHED_QOS), ('status', String, 10))


def _ns(seconds):
    return max(0, round(seconds * 1e9))


class Outputs:
    """The node's publishers of ``track/*`` and the recorder that records what they send."""

    def __init__(self, node, grid_x: np.ndarray, recorder=None):
        self.recorder = recorder
        self.pub = {}
        for key, kind, qos in TOPICS:
            self.pub[key] = node.create_publisher(kind, f'track/{key}', qos)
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
        cloud.header.frame_id = 'track'
        self.cloud = StampedCloud(cloud, points)
        self.cloud.points['x'] = grid_x
        self.layout_dim = MultiArrayDimension(label='x', size=grid_x.size, stride=grid_x.size)

    def array(self, values):
        """Return a Float64MultiArray of ``values`` with the grid's layout."""
        msg = Float64MultiArray(data=array('d', np.ascontiguousarray(values, float).tobytes()))
        msg.layout.dim = [self.layout_dim]
        return msg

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
