"""ROS 2 nodes: the track's response to a train, and a train simulator that feeds it.

Both nodes read the case from the same parameters: the core's dataclass fields under their
dotted names (``beam.EI``, ``load.speed``, ...), so one ``/**`` section of a parameters file
gives the train and the track the same c_min, domain and speed.
"""
from array import array
import struct
import sys

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
import rclpy.logging
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
import yaml

from transrad_ros.core.model.describe import PARAMETERS
from transrad_ros.core.model.params import ParameterError, Params, from_flat, to_flat

#: Odometry out of the train simulator: reliable and deep, so that a 1 kHz burst arrives whole.
ODOMETRY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
#: State a late subscriber needs at once (grid, parameters, plastic deformation).
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Parameters that rclpy declares on every node.
_BUILTIN = ('use_sim_time', 'start_type_description_service')


def _coerce(name, value, default):
    """Return a node setting as the type of its default; a parameters file may write 1 for 1.0."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    else:
        ok = isinstance(value, str)
    if not ok:
        raise ParameterError(f'{name} must be of type {type(default).__name__}, got {value!r}')
    return type(default)(value)


def command_line_parameters(args, node_name):
    """Return the ``-p name:=value`` arguments of a command line that apply to a node.

    rcl applies a ``-p`` like a ``/**`` section, which a node-specific section of a
    parameters file then overrides, whatever the order on the command line. Passed to the
    node as ``parameter_overrides``, these win over every parameters file, as a user expects.

    Parameters
    ----------
    args : list of str or None
        The command line (default sys.argv); only ``--ros-args`` sections are read.
    node_name : str
        The node's name, for ``-p node_name:name:=value``.

    Returns
    -------
    list of rclpy.parameter.Parameter
        Values parsed as YAML, as rcl parses them; a later one of a name wins.
    """
    found = {}
    inside = False
    tokens = iter(sys.argv if args is None else args)
    for token in tokens:
        if token in ('--ros-args', '--'):
            inside = token == '--ros-args'
        elif inside and token in ('-p', '--param'):
            name, _, text = next(tokens, '').partition(':=')
            target, _, name = name.rpartition(':')
            if name and target in ('', node_name):
                found[name] = Parameter(name, value=yaml.safe_load(text))
    return list(found.values())


def read_parameters(node, settings):
    """Declare the case and the node's settings, and check both.

    The node must be created with ``automatically_declare_parameters_from_overrides=True``:
    every name of the parameters file is then declared, so that a misspelt one is refused
    here instead of being silently ignored. Every parameter is then described and read-only
    (:func:`describe`).

    Parameters
    ----------
    node : rclpy.node.Node
        The node, straight after construction.
    settings : dict
        The node's own parameters: name -> :class:`transrad_ros.core.model.describe.Setting` (the
        default's type is enforced).

    Returns
    -------
    params : Params
        The validated case.
    values : dict
        The node's settings, coerced to the defaults' types.

    Raises
    ------
    ParameterError
        Naming the first unknown or invalid parameter.
    """
    defaults = {**to_flat(Params()), **{name: s.default for name, s in settings.items()}}
    for name, default in defaults.items():
        if not node.has_parameter(name):
            node.declare_parameter(name, default)
    declared = node.list_parameters([], 0).names
    unknown = sorted(name for name in declared if name not in defaults
                     and name not in _BUILTIN and not name.startswith('qos_overrides.'))
    if unknown:
        raise ParameterError(f'unknown parameter {unknown[0]!r}; known: {sorted(defaults)}')
    core = {name: node.get_parameter(name).value for name in to_flat(Params())}
    values = {name: _coerce(name, node.get_parameter(name).value, setting.default)
              for name, setting in settings.items()}
    case = from_flat(core)
    describe(node, {**PARAMETERS, **settings})
    return case, values


def describe(node, specs):
    """Give each parameter its descriptor, read-only: the case and settings are read once.

    ``ros2 param describe`` then shows the description with its unit and the allowed values,
    and ``ros2 param set`` is refused.

    Parameters
    ----------
    node : rclpy.node.Node
        The node, its parameters declared.
    specs : dict
        Name -> :class:`transrad_ros.core.model.describe.Spec`.
    """
    for name, spec in specs.items():
        unit = f' [{spec.unit}]' if spec.unit else ''
        node.set_descriptor(name, ParameterDescriptor(
            type=node.get_parameter(name).type_.value, description=spec.description + unit,
            additional_constraints=spec.constraint, read_only=True))


def odometry_qos(reliability):
    """Return the odometry subscription's profile: deep history, the given reliability.

    Parameters
    ----------
    reliability : str
        ``best_effort`` (sensor data: matches every publisher) or ``reliable`` (matches
        reliable publishers only).

    Returns
    -------
    rclpy.qos.QoSProfile
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=ODOMETRY_QOS.depth,
                      reliability=ReliabilityPolicy[reliability.upper()],
                      durability=DurabilityPolicy.VOLATILE)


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


def run_node(name, make, body, args=None):
    """Create a node and run it until `body` returns or SIGINT/SIGTERM shuts ROS down.

    A signal may arrive at any point, construction included; the executor can then fail on
    the dead context instead of raising ExternalShutdownException (ros2/rclpy#398), which is
    a shutdown too.

    Parameters
    ----------
    name : str
        Logger name for a failed start.
    make : callable
        ``make(args)`` returns the node; may raise ParameterError (or OSError: a file it
        cannot create).
    body : callable
        ``body(node, executor)`` spins; it cleans up after itself in ``finally``.
    args : list of str, optional
        Command line, default sys.argv.

    Returns
    -------
    int
        Exit status: 1 if the node could not start (invalid arguments or parameters), else 0.
    """
    try:
        rclpy.init(args=args)
    except RuntimeError as error:   # rcl: a missing or malformed --params-file, bad arguments
        rclpy.logging.get_logger(name).fatal(f'cannot start: {error}')
        return 1
    node = executor = None
    try:
        try:
            node = make(args)
        except (ParameterError, OSError) as error:
            rclpy.logging.get_logger(name).fatal(f'cannot start: {error}')
            return 1
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        body(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
