"""Read a recorded run back from MCAP, without ROS, for analysis and plots.

Decoding uses the schemas stored in the file (mcap_ros2), so a run can be inspected on a
machine with neither ROS nor the message packages installed.
"""
from collections import defaultdict

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np

from transrad_ros.io.mcap_sink import fully_qualified


def read_run(path):
    """Decode every message of an MCAP file, per topic, in log-time order.

    Parameters
    ----------
    path : str or os.PathLike
        An .mcap file with ``ros2msg`` schemas and ``cdr`` messages.

    Returns
    -------
    dict
        Fully qualified topic -> list of (log time [ns], decoded message); fields are
        attributes, as on the ROS message.
    """
    run = defaultdict(list)
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            run[channel.topic].append((message.log_time, decoded))
    return dict(run)


def displacement_series(path, topic='track/displacement'):
    """Return the recorded beam displacement as arrays.

    Parameters
    ----------
    path : str or os.PathLike
        An .mcap file recorded by the track node.
    topic : str
        A std_msgs/Float64MultiArray topic; a relative name is taken in the root namespace.

    Returns
    -------
    t : numpy.ndarray
        Log times [s], shape (time,).
    w : numpy.ndarray
        Displacements [m], shape (time, node).
    """
    name = fully_qualified(topic)
    run = read_run(path)
    if name not in run:
        raise KeyError(f'{path}: no messages on {name!r}; topics: {sorted(run)}')
    t = np.array([t_ns for t_ns, _ in run[name]], dtype=np.int64) * 1e-9
    w = np.array([message.data for _, message in run[name]], dtype=float)
    return t, w
