"""MCAP recorder that writes what ``ros2 bag record`` (storage plugin mcap, Jazzy) writes.

The track node records its own inputs and outputs without rosbag2 (not installable from the
registries we use), so the file must carry everything rosbag2's readers, ``ros2 bag play``,
rosbags, Foxglove and Rerun expect: profile ``ros2``, ``ros2msg`` schemas in rosbag2's layout,
``cdr`` channels with ``offered_qos_profiles`` and ``topic_type_hash``, chunk, message and
metadata indexes, and a ``rosbag2`` metadata record.

A writer process (:mod:`transrad_ros.io.mcap_writer`) writes the file, fed through a pipe, so
that recording costs the recording process a queued reference a message and a writev a
batch, whose copies leave the GIL. It writes ``metadata.yaml`` next to the file when the
recording opens, rewrites it at every flush with what the file's complete chunks hold, and
at close, so that its folder is the bag folder ``ros2 bag info`` and rosbags expect (give
each recording a folder of its own). Unlike rosbag2, chunks are small and flushed at least
every :data:`~transrad_ros.io.mcap_writer.FLUSH_PERIOD`; the writer finishes the file when
its recorder closes or its process dies, SIGKILL included. Killed itself, it leaves a
truncated file whose complete chunks :func:`transrad_ros.io.mcap_replay.read_run` salvages.
"""
import atexit
import fcntl
import json
import os
from pathlib import Path
import queue
import subprocess
import sys
import threading
import time

import transrad_ros
from transrad_ros.io.mcap_writer import error_from, HEADER
from transrad_ros.io.rosbag2_layout import (fully_qualified, message_definition, offered_qos,
                                            ros_type_name, split_type_name, type_hash)

#: [bytes] The pipe's buffer: at the track node's 45 MB/s, about 20 ms of its messages.
PIPE_BUFFER = 1 << 20
#: [s] The feeder's pause before it sends what came while it waited.
FEED_PERIOD = 0.005
#: The most buffers a writev takes.
IOV_MAX = os.sysconf('SC_IOV_MAX')


def _write_all(fd, buffers):
    """Write ``buffers`` to ``fd`` in order, whole, in as few writev calls as it takes."""
    views, first = [memoryview(buffer) for buffer in buffers if len(buffer)], 0
    while first < len(views):
        written = os.writev(fd, views[first:first + IOV_MAX])
        while first < len(views) and written >= len(views[first]):
            written -= len(views[first])
            first += 1
        if written:
            views[first] = views[first][written:]


class McapRecorder:
    """Record ROS 2 messages to an MCAP file laid out as rosbag2 lays it out.

    Callers enqueue messages, which a signal, a `KeyboardInterrupt` or ``sys.exit`` cannot cut
    in two; a feeder thread sends them to the writer process, so `close` (from any thread, or
    a signal handler) always leaves a valid file, with every message on disk. A write error
    (disk full, unwritable file) or the writer's end stops the recording: `on_error` is
    called once, later messages are counted in `dropped` and not written, and the file is
    finished as far as the error allows.

    Parameters
    ----------
    path : str or os.PathLike
        The .mcap file to create (overwritten if it exists); refused with OSError here if it
        cannot be opened.
    on_error : callable, optional
        ``on_error(error)``, called once, from a thread of the recorder's, when writing fails.

    Examples
    --------
    >>> with McapRecorder('run.mcap') as bag:  # doctest: +SKIP
    ...     bag.add_topic('track/displacement', 'std_msgs/msg/Float64MultiArray')
    ...     bag.write_message('track/displacement', message, time_ns)
    """

    def __init__(self, path, on_error=None):
        self.path = Path(path)
        self._on_error = on_error
        self._topics = {}
        self._queue = queue.SimpleQueue()  # put() is reentrant: safe in a signal handler
        self._failing = threading.Lock()
        self._error = None
        self._error_raised = False
        self._closed = False
        self._unsent = 0          # messages in batches the writer never got whole (feeder)
        self._unwritten = 0       # messages it dropped after a write error (its last answer)
        package_root = str(Path(transrad_ros.__file__).resolve().parent.parent)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [package_root] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
        with open(self.path, 'wb') as stream:
            self._writer = subprocess.Popen(
                [sys.executable, '-m', 'transrad_ros.io.mcap_writer', str(stream.fileno()),
                 str(self.path)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                bufsize=0, pass_fds=(stream.fileno(),), start_new_session=True,
                env=env)
        try:
            fcntl.fcntl(self._writer.stdin.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BUFFER)
        except OSError:   # over /proc/sys/fs/pipe-max-size: the default 64 KiB then
            pass
        self._threads = [threading.Thread(target=target, name=f'mcap:{self.path.name}:{role}',
                                          daemon=True)
                         for target, role in ((self._feed, 'feed'), (self._listen, 'listen'))]
        for thread in self._threads:
            thread.start()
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

    @property
    def dropped(self):
        """int: messages not written after the recording stopped (complete after `close`)."""
        return self._unsent + self._unwritten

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
        entry = {'topic': topic, 'type': full_type, 'definition': message_definition(full_type),
                 'qos': offer if offer is not None else offered_qos(qos_profile),
                 'hash': type_hash(full_type)}
        self._topics[topic] = {'number': len(self._topics), 'type': full_type}
        payload = json.dumps(entry).encode('utf-8')
        self._queue.put((HEADER.pack(b'T', 0, 0, 0, len(payload)), payload))

    def write(self, topic, cdr_bytes, log_time_ns=None, publish_time_ns=None):
        """Queue one CDR-serialised message for writing; never raises for a write error.

        Parameters
        ----------
        topic : str
            An added topic.
        cdr_bytes : bytes or bytes-like
            The message as ``serialize_message`` or a raw subscription gives it; queued as
            it is (a mutable buffer is copied first).
        log_time_ns : int, optional
            Receive time [ns]; readers order and index by it. Default: now, on the system
            clock, as ``ros2 bag record`` logs. Log times are written non-decreasing: one
            before the previous message's is raised to it.
        publish_time_ns : int, optional
            Send time [ns]; defaults to the log time.
        """
        self._check()
        number = self._topic(topic)['number']
        if not isinstance(cdr_bytes, bytes):
            cdr_bytes = bytes(cdr_bytes)
        log_time_ns = time.time_ns() if log_time_ns is None else int(log_time_ns)
        publish_time_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        self._queue.put((HEADER.pack(b'M', number, log_time_ns, publish_time_ns,
                                     len(cdr_bytes)), cdr_bytes))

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
        """Send the queued messages and wait until the writer has finished the file; idempotent.

        Raises
        ------
        RuntimeError
            Once, if writing failed (the error is its cause; `error` keeps it).
        """
        if not self._closed:
            self._closed = True
            self._queue.put(None)
            atexit.unregister(self.close)
        for thread in self._threads:
            thread.join()
        self._writer.wait()
        if self._error is not None and not self._error_raised:
            self._error_raised = True
            raise RuntimeError(f'{self.path}: recording failed') from self._error

    def _feed(self):
        # The feeder thread: the only code that writes to the pipe. Woken by a record, it
        # pauses FEED_PERIOD (a wake-up for each costs more than its bytes), then writes what
        # came in writev calls, which copy the messages' bytes off the GIL. Once the writer
        # is gone, it counts what it could not send.
        fd, broken, done = self._writer.stdin.fileno(), False, False
        while not done:
            try:
                batch = [self._queue.get_nowait()]
            except queue.Empty:
                batch = [self._queue.get()]
                time.sleep(FEED_PERIOD)
            while len(batch) < IOV_MAX // 2 and batch[-1] is not None:
                try:
                    batch.append(self._queue.get_nowait())
                except queue.Empty:
                    break
            if batch[-1] is None:
                batch.pop()
                done = True
            try:
                if not broken:
                    _write_all(fd, [part for record in batch for part in record])
            except OSError as error:   # the writer is gone
                broken = True
                self._fail(RuntimeError(f'the MCAP writer ended ({error})'))
            if broken:
                self._unsent += sum(header[:1] == b'M' for header, _ in batch)
        self._writer.stdin.close()

    def _listen(self):
        # The listener thread: the writer's answers, until it ends.
        for line in self._writer.stdout:
            try:
                answer = json.loads(line)
            except ValueError:      # not the writer's (a library's print): not an answer
                continue
            if 'error' in answer:
                self._fail(error_from(answer['error']))
            if 'dropped' in answer:
                self._unwritten = answer['dropped']
        self._writer.stdout.close()
        if self._writer.wait() != 0:
            self._fail(RuntimeError(f'the MCAP writer exited with {self._writer.returncode}'))

    def _fail(self, error):
        with self._failing:
            if self._error is not None:
                return
            self._error = error
        if self._on_error is not None:
            self._on_error(error)
