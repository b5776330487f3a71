"""MCAP recorder that writes what ``ros2 bag record`` (storage plugin mcap, Jazzy) writes.

The track node records its own inputs and outputs without rosbag2 (not installable from the
registries we use), so the file must carry everything rosbag2's readers, ``ros2 bag play``,
rosbags, Foxglove and Rerun expect: profile ``ros2``, ``ros2msg`` schemas in rosbag2's layout,
``cdr`` channels with ``offered_qos_profiles`` and ``topic_type_hash``, chunk, message and
metadata indexes, and a ``rosbag2`` metadata record.

``metadata.yaml`` is written next to the file when the recording opens, rewritten at every
flush with what the file's complete chunks hold, and at close, so that its folder is the bag
folder ``ros2 bag info`` and rosbags expect (give each recording a folder of its own). Unlike
rosbag2, chunks are small and flushed at least every ``flush_period`` seconds, so a
process killed with SIGKILL loses at most that much; what it leaves is a truncated file
whose complete chunks :func:`transrad_ros.io.mcap_replay.read_run` salvages.
"""
import atexit
import os
from pathlib import Path
import queue
import threading
import time

from mcap.writer import CompressionType, IndexType, LIBRARY_IDENTIFIER, Writer

from transrad_ros import __version__
from transrad_ros.io.rosbag2_layout import (dump_yaml, fully_qualified, message_definition,
                                            offered_qos, ros_type_name, split_type_name,
                                            type_hash)

#: [bytes] Uncompressed size at which a chunk is written (rosbag2 keeps libmcap's 768 KiB).
CHUNK_SIZE = 64 * 1024
#: [s] Longest time a message waits in an unwritten chunk.
FLUSH_PERIOD = 0.5


class McapRecorder:
    """Write ROS 2 messages to an MCAP file laid out as rosbag2 lays it out.

    Only a writer thread touches the file: callers enqueue messages, which a signal, a
    `KeyboardInterrupt` or ``sys.exit`` cannot cut in two, so `close` (from any thread, or a
    signal handler) always leaves a valid file. The writer thread writes a chunk when it
    reaches `chunk_size` bytes or `flush_period` seconds; all messages are on disk after
    `close`. A write error (disk full, unwritable file) stops the recording: `on_error` is
    called once, later messages are counted in `dropped` and not written, and the file is
    finished as far as the error allows.

    Parameters
    ----------
    path : str or os.PathLike
        The .mcap file to create (overwritten if it exists).
    on_error : callable, optional
        ``on_error(error)``, called once from the writer thread when writing fails.
    chunk_size : int
        [bytes] Uncompressed chunk size.
    flush_period : float
        [s] Longest time a queued message stays off the disk, > 0.

    Examples
    --------
    >>> with McapRecorder('run.mcap') as bag:  # doctest: +SKIP
    ...     bag.add_topic('track/displacement', 'std_msgs/msg/Float64MultiArray')
    ...     bag.write_message('track/displacement', message, time_ns)
    """

    def __init__(self, path, on_error=None, chunk_size=CHUNK_SIZE, flush_period=FLUSH_PERIOD):
        self.path = Path(path)
        self._on_error = on_error
        self._chunk_size = chunk_size
        self._flush_period = flush_period
        self._stream = open(self.path, 'wb')
        self._writer = None
        self._schemas = {}
        self._topics = {}
        self._start_ns = None
        self._end_ns = None
        self._last_log_ns = 0
        self.dropped = 0   # messages not written after a write error (writer thread only)
        self._queue = queue.SimpleQueue()  # put() is reentrant: safe in a signal handler
        self._error = None
        self._error_raised = False
        self._closed = False
        self._write_bag_metadata()
        self._thread = threading.Thread(target=self._drain, name=f'mcap:{self.path.name}',
                                        daemon=True)
        self._thread.start()
        atexit.register(self.close)  # a run that ends without close() still gets a valid file

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    @property
    def closed(self):
        """bool: whether `close` was called; later writes are refused."""
        return self._closed

    @property
    def error(self):
        """Exception or None: the write error that stopped the recording."""
        return self._error

    def _check(self):
        if self._closed:
            raise ValueError(f'{self.path}: recorder is closed')

    def _topic(self, topic):
        name = fully_qualified(topic)
        try:
            return self._topics[name]
        except KeyError:
            raise KeyError(f'topic {name!r} was not added; add_topic() it first') from None

    def add_topic(self, name, type_name, qos_profile=None, offer=None):
        """Register a topic; its schema and channel are written with its first message.

        Parameters
        ----------
        name : str
            The topic; a relative name is taken in the root namespace, as rosbag2 records
            fully qualified names (pass ``publisher.topic_name`` from a namespaced node).
        type_name : str
            ``pkg/msg/Type``, e.g. ``std_msgs/msg/Float64MultiArray``.
        qos_profile : rclpy.qos.QoSProfile, optional
            The publisher's profile, stored as its offer (see `offered_qos`).
        offer : dict, optional
            The offer as a recording stored it (one of ``offered_qos_profiles``), instead.
        """
        self._check()
        full_type = '/'.join(split_type_name(type_name))
        topic = fully_qualified(name)
        if topic in self._topics:
            raise ValueError(f'topic {topic!r} was already added')
        self._topics[topic] = {'topic': topic, 'type': full_type, 'channel': None,
                               'definition': message_definition(full_type),
                               'qos': offer if offer is not None else offered_qos(qos_profile),
                               'hash': type_hash(full_type),
                               'count': 0}

    def write(self, topic, cdr_bytes, log_time_ns=None, publish_time_ns=None):
        """Queue one CDR-serialised message for writing; never raises for a write error.

        Parameters
        ----------
        topic : str
            An added topic.
        cdr_bytes : bytes
            The message as ``serialize_message`` or a raw subscription gives it.
        log_time_ns : int, optional
            Receive time [ns]; readers order and index by it. Default: now, on the system
            clock, as ``ros2 bag record`` logs. Log times are written non-decreasing: one
            before the previous message's is raised to it.
        publish_time_ns : int, optional
            Send time [ns]; defaults to the log time.
        """
        self._check()
        entry = self._topic(topic)
        log_time_ns = time.time_ns() if log_time_ns is None else int(log_time_ns)
        publish_time_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        self._queue.put((entry, bytes(cdr_bytes), log_time_ns, publish_time_ns))

    def write_message(self, topic, ros_msg, time_ns):
        """Serialise a ROS message with rclpy and queue it.

        Parameters
        ----------
        topic : str
            An added topic of the message's type.
        ros_msg : object
            A rosidl-generated message instance.
        time_ns : int
            Log and publish time [ns].
        """
        from rclpy.serialization import serialize_message

        expected = self._topic(topic)['type']
        if ros_type_name(ros_msg) != expected:
            raise TypeError(f'{topic!r} carries {expected}, got {ros_type_name(ros_msg)}')
        self.write(topic, serialize_message(ros_msg), time_ns)

    def close(self):
        """Write the queued messages, metadata record, summary and indexes; idempotent.

        Raises
        ------
        RuntimeError
            Once, if writing failed (the error is its cause; `error` keeps it).
        """
        if not self._closed:
            self._closed = True
            self._queue.put(None)
            atexit.unregister(self.close)
        self._thread.join()
        if self._error is not None and not self._error_raised:
            self._error_raised = True
            raise RuntimeError(f'{self.path}: recording failed') from self._error

    def _drain(self):
        # The writer thread: the only code that touches the mcap writer and the file. After
        # an error it counts and drops what is queued, then finishes the file as far as it can.
        flushed = time.monotonic()
        while True:
            try:
                item = self._queue.get(timeout=self._flush_period)
            except queue.Empty:
                item = ()
            if item is None:
                break
            if self._error is not None:
                self.dropped += bool(item)
                continue
            try:
                if item:
                    self._record(*item)
                if self._writer is not None and time.monotonic() - flushed >= self._flush_period:
                    self._writer.flush()
                    self._write_bag_metadata()
                    flushed = time.monotonic()
            except Exception as error:
                self.dropped += bool(item)
                self._fail(error)
        try:
            self._finish()
        except Exception as error:
            if self._error is None:
                self._fail(error)

    def _fail(self, error):
        self._error = error
        if self._on_error is not None:
            self._on_error(error)

    def _mcap(self, messages=True):
        # Started at the first message or at close, so that a run without messages gets no
        # empty chunk-index, schema or channel groups, which MCAP checkers reject.
        if self._writer is None:
            self._writer = Writer(
                self._stream, chunk_size=self._chunk_size, compression=CompressionType.NONE,
                index_types=(IndexType.CHUNK | IndexType.MESSAGE if messages else IndexType.NONE)
                | IndexType.METADATA, repeat_schemas=messages, repeat_channels=messages)
            self._writer.start(profile='ros2',
                               library=f'transrad_ros {__version__}; {LIBRARY_IDENTIFIER}')
        return self._writer

    def _record(self, entry, data, log_time_ns, publish_time_ns):
        writer = self._mcap()
        if entry['channel'] is None:
            # Schema and channel go into the chunk of the topic's first message, as libmcap
            # (so rosbag2) writes them: a topic without messages leaves no dangling channel.
            if entry['type'] not in self._schemas:
                self._schemas[entry['type']] = writer.register_schema(
                    entry['type'], 'ros2msg', entry['definition'].encode('utf-8'))
            metadata = {'offered_qos_profiles': dump_yaml([entry['qos']]),
                        'topic_type_hash': entry['hash']}
            entry['channel'] = writer.register_channel(
                entry['topic'], 'cdr', self._schemas[entry['type']], metadata)
        entry['count'] += 1
        log_time_ns = max(log_time_ns, self._last_log_ns)
        self._last_log_ns = log_time_ns
        writer.add_message(entry['channel'], log_time_ns, data, publish_time_ns,
                           sequence=entry['count'])
        if self._start_ns is None:
            self._start_ns = self._end_ns = log_time_ns
        self._start_ns = min(self._start_ns, log_time_ns)
        self._end_ns = max(self._end_ns, log_time_ns)

    def _bag_metadata(self):
        start = self._start_ns or 0
        duration = 0 if self._start_ns is None else self._end_ns - self._start_ns
        count = sum(entry['count'] for entry in self._topics.values())
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': topic, 'type': entry['type'],
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': [entry['qos']],
                                    'type_description_hash': entry['hash']},
                 'message_count': entry['count']}
                for topic, entry in self._topics.items()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.path.name],
            'files': [{'path': self.path.name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': count}],
            'custom_data': None,
            'ros_distro': os.environ.get('ROS_DISTRO', 'jazzy'),
        }

    def _finish(self):
        if self._error is not None:   # the file ends at its last complete chunk, if any
            try:
                self._stream.close()
            except OSError:
                pass
            return
        try:
            writer = self._mcap(messages=False)
            writer.add_metadata('rosbag2',
                                {'serialized_metadata': dump_yaml(self._bag_metadata())})
            writer.finish()
            self._stream.flush()
            os.fsync(self._stream.fileno())
        finally:
            self._stream.close()
        self._write_bag_metadata()

    def _write_bag_metadata(self):
        """Write metadata.yaml beside the file, whole or not at all (a rename)."""
        if not self.path.is_file():   # a device such as /dev/null
            return
        part = self.path.parent / '.metadata.yaml.part'
        part.write_text(dump_yaml({'rosbag2_bagfile_information': self._bag_metadata()}))
        os.replace(part, self.path.parent / 'metadata.yaml')
