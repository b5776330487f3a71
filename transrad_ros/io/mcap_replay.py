"""Read a recorded run back from MCAP, without ROS, for analysis and plots.

Decoding uses the schemas stored in the file (mcap_ros2), so a run can be inspected on a
machine with neither ROS nor the message packages installed. The file is read in one pass,
record by record, so that a file whose writer was killed (no summary, a chunk cut short) is
salvaged up to its last complete chunk.
"""
from collections import defaultdict
import struct

from mcap.exceptions import InvalidMagic, McapError
from mcap.reader import NonSeekingReader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import yaml

from transrad_ros.io.rosbag2_layout import fully_qualified


class RecordingError(ValueError):
    """The input is not an MCAP file of ROS 2 messages, or holds no message."""


class TruncatedRecording(RecordingError):
    """The file ends before its summary; ``run`` holds the messages of its complete chunks.

    Parameters
    ----------
    message : str
        What was found.
    run : dict
        As :func:`read_run` returns it.
    """

    def __init__(self, message, run):
        super().__init__(message)
        self.run = run


def mcap_file(path):
    """Return the .mcap file of a path: the file itself, or the one in a rosbag2 folder.

    Parameters
    ----------
    path : pathlib.Path
        An .mcap file, or a bag folder (``metadata.yaml`` and one .mcap).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    RecordingError
        A folder without exactly one .mcap file.
    """
    if not path.is_dir():
        return path
    metadata = path / 'metadata.yaml'
    if metadata.is_file():
        files = (yaml.safe_load(metadata.read_text()) or {}).get(
            'rosbag2_bagfile_information', {}).get('relative_file_paths', [])
        candidates = [path / name for name in files if name.endswith('.mcap')]
    else:
        candidates = sorted(path.glob('*.mcap'))
    if len(candidates) != 1:
        raise RecordingError(f'{path}: a bag folder with one .mcap file expected, found '
                             f'{[c.name for c in candidates]}')
    return candidates[0]


def missing(cut: Exception) -> str:
    """Say what a file cut short lacks, from the error its reader stopped on."""
    detail = str(cut) or type(cut).__name__
    return (f'the file ends inside a record ({detail}): no summary, index or footer '
            'after it')


def read_run(path):
    """Decode every message of an MCAP file, per topic, in log-time order.

    Parameters
    ----------
    path : str or os.PathLike
        An .mcap file with ``ros2msg`` schemas and ``cdr`` messages.

    Returns
    -------
    dict
        Fully qualified topic -> list of (publish time [ns], decoded message); fields are
        attributes, as on the ROS message. The track node writes its outputs' simulation
        time as their publish time.

    Raises
    ------
    TruncatedRecording
        The file ends early; the exception holds what its complete chunks hold.
    RecordingError
        Empty, not MCAP, not ROS 2 messages, or not a single message readable.
    OSError
        The file cannot be read.
    """
    run = defaultdict(list)
    order = defaultdict(list)
    decoders = {}
    factory = DecoderFactory()
    with open(path, 'rb') as stream:
        if not stream.read(1):
            raise RecordingError(f'{path}: empty file')
        stream.seek(0)
        messages = NonSeekingReader(stream, validate_crcs=True).iter_messages(
            log_time_order=False)
        while True:
            try:
                schema, channel, message = next(messages)
            except StopIteration:
                cut = None
                break
            except InvalidMagic:
                raise RecordingError(f'{path}: not an MCAP file') from None
            except (McapError, ValueError, struct.error) as error:  # a record cut short
                cut = error
                break
            if channel.id not in decoders:
                decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
            if decoders[channel.id] is None:
                raise RecordingError(f'{path}: {channel.topic} is not a ROS 2 message topic '
                                     f'(encoding {channel.message_encoding!r})')
            run[channel.topic].append((message.publish_time, decoders[channel.id](message.data)))
            order[channel.topic].append(message.log_time)
    for topic, log_times in order.items():   # a writer may interleave chunks
        ranks = np.argsort(log_times, kind='stable')
        run[topic] = [run[topic][k] for k in ranks]
    run = dict(run)
    count = sum(map(len, run.values()))
    if cut is not None:
        if not count:
            raise RecordingError(f'{path}: truncated before its first complete chunk')
        raise TruncatedRecording(f'{path}: truncated, {missing(cut)}; salvaged {count} '
                                 'messages of its complete chunks (transrad-recover rewrites '
                                 'the bag whole)', run)
    if not count:
        raise RecordingError(f'{path}: no messages')
    return run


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
        Publish times [s] (the simulation time for the track node), shape (time,).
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
