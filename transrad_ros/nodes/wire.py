"""Messages as bytes, and their stamps.

Odometry is read from its CDR, a point cloud patched in place, an array's CDR made from a
fixed prefix, stamps kept to the nanosecond, and lost messages counted from the publisher's
sequence numbers.
"""
from array import array
import struct

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message

#: The frame of the track's point cloud and of the train's odometry: x along the track [m]
#: from the domain's left end, z up; the fixed frame of config/track_response.rviz.
FRAME_ID = 'track'
#: The train's odometry, out of train_simulator and into track_response (relative).
ODOMETRY_TOPIC = 'train/odometry'


class SequenceGaps:
    """Count the messages lost between those received, from the publisher's sequence numbers.

    DDS numbers each publisher's messages 1, 2, ...; a gap between two received ones is a
    loss (in transport, or dropped from a full history). A number at or below the last one
    is taken as a new publisher (a restart), so two publishers at once are not told apart.
    """

    def __init__(self):
        self.lost = 0
        self._last = None

    def receive(self, sequence):
        """Account for a received message's sequence number; None (unknown) is skipped."""
        if sequence is None:
            return
        if self._last is not None and sequence > self._last + 1:
            self.lost += sequence - self._last - 1
        self._last = sequence


def stamp_of(seconds):
    """Return (sec, nanosec) of a builtin_interfaces/Time for seconds >= 0, to the ns."""
    return divmod(round(seconds * 1e9), 10**9)


def set_stamp(stamp, seconds):
    """Write seconds >= 0 into a builtin_interfaces/Time, to the nanosecond."""
    stamp.sec, stamp.nanosec = stamp_of(seconds)


class StampedCloud:
    """The CDR bytes of one sensor_msgs/PointCloud2 whose stamp and points change.

    ``serialize_message`` copies a cloud's uint8 data element by element: 0.31 ms for the
    25 kB of 1251 points, at every frame. This serializes the cloud once, finds where its
    stamp and its points lie (by marker values), and patches them in: deserialized, the
    message made field by field (tests/test_ros_nodes.py). ``points`` is the structured
    array whose bytes are the cloud's data; fill it, then call :meth:`serialized`.
    """

    _MARK = (0x5EC0_5EC0, 0x0A1B_2C3D)             # a stamp no frame has

    def __init__(self, cloud, points: np.ndarray):
        self.points = points
        marker = np.random.default_rng(0).integers(0, 256, points.nbytes, dtype=np.uint8)
        cloud.data = array('B', marker.tobytes())
        cloud.header.stamp.sec, cloud.header.stamp.nanosec = self._MARK
        self._cdr = bytearray(serialize_message(cloud))
        self._order = '<' if self._cdr[1] == 1 else '>'     # the encapsulation's CDR_LE / BE
        self._stamp = self._cdr.find(struct.pack(f'{self._order}iI', *self._MARK))
        self._data = self._cdr.find(marker.tobytes())
        if self._stamp < 0 or self._data < 0:
            raise RuntimeError('the point cloud\'s stamp or data not found in its CDR')

    def serialized(self, seconds: float) -> bytes:
        """Return the CDR of the cloud with the points as they are, stamped seconds >= 0."""
        data = self.points.tobytes()
        self._cdr[self._data:self._data + len(data)] = data
        struct.pack_into(f'{self._order}iI', self._cdr, self._stamp, *stamp_of(seconds))
        return bytes(self._cdr)


class ArrayCDR:
    """The CDR bytes of a std_msgs/Float64MultiArray of one layout, whatever its values.

    ``serialize_message`` converts the message's data element by element: 45 us for 1251
    values, at every frame. The data is the message's last field, so its CDR is a prefix
    that the layout and the number of values fix (the encapsulation, the layout, the data's
    length and alignment) followed by the values' bytes: this serializes ``msg`` (whose
    data has the number of values to come) once, keeps that prefix and appends the values.
    Deserialized, equal to the message (tests/test_ros_nodes.py).
    """

    def __init__(self, msg):
        size = len(msg.data)
        marker = np.random.default_rng(1).standard_normal(size)
        msg.data = array('d', marker.tobytes())
        cdr = serialize_message(msg)
        order = '<' if cdr[1] == 1 else '>'                 # CDR_LE or CDR_BE
        self._dtype = np.dtype(f'{order}f8')
        data = marker.astype(self._dtype).tobytes()
        if not cdr.endswith(data):
            raise RuntimeError('the array\'s data is not the end of its CDR')
        self._prefix = cdr[:len(cdr) - len(data)]
        self.size = size

    def serialized(self, values) -> bytes:
        """Return the CDR of the message with ``values`` (``size`` floats) as its data."""
        values = np.asarray(values, dtype=self._dtype)
        if values.shape != (self.size,):
            raise ValueError(f'{values.shape} values for an array of {self.size}')
        return self._prefix + values.tobytes()


def odometry_fields(raw: bytes):
    """Return (sec, nanosec, x, v) of a serialized nav_msgs/Odometry: stamp, position, speed.

    ``deserialize_message`` builds the whole message, both covariances included: 0.11 ms,
    a tenth of a core at 1 kHz. This reads the four fields from little-endian classic CDR
    (CDR_LE, what rmw_fastrtps and rmw_cyclonedds write): the stamp, the two frame ids, then
    ``pose.pose.position.x`` and, 42 float64 on, ``twist.twist.linear.x``, in 2.5 us. Any
    other encapsulation goes through ``deserialize_message``. Equal to the deserialized
    fields (tests/test_ros_nodes.py).
    """
    if raw[:4] != b'\0\1\0\0':
        msg = deserialize_message(raw, Odometry)
        return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.pose.pose.position.x,
                msg.twist.twist.linear.x)
    sec, nanosec, frame_id = struct.unpack_from('<iII', raw, 4)  # aligned from byte 4 on
    at = 16 + frame_id                               # child_frame_id's length, 4-aligned
    at += -(at - 4) % 4
    at += 4 + struct.unpack_from('<I', raw, at)[0]
    at += -(at - 4) % 8                              # pose: float64, 8-aligned
    return sec, nanosec, *struct.unpack_from('<d', raw, at), *struct.unpack_from(
        '<d', raw, at + 43 * 8)
