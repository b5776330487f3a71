"""The process that writes a :class:`~transrad_ros.io.mcap_sink.McapRecorder`'s file.

``python -m transrad_ros.io.mcap_writer FD PATH`` writes the MCAP file open on descriptor
``FD`` (its name ``PATH``) from the records it reads on standard input, and ``metadata.yaml``
beside it, until standard input ends; then it writes the summary and indexes and exits. A
recorder's messages so cost its process no more than a write to a pipe: the chunking,
indexing and CRCs, and the YAML, hold another interpreter's lock. The recorder starts it in a
session of its own, so that a terminal's Ctrl-C or a signal to the node's process group does
not cut it short: it finishes when its input ends, that is when the recorder closes or its
process dies, even by SIGKILL. SIGKILL of the writer itself loses at most the last
`FLUSH_PERIOD`.

A record on standard input is a `HEADER` (kind, topic number, log and publish times [ns],
payload size) and its payload: kind ``T`` registers the next topic number, its payload the
JSON of the topic's name, type, ``ros2msg`` definition, offered QoS and type hash; kind
``M`` is one message of a registered topic, its payload the CDR bytes. On standard output
the writer answers JSON lines: ``{"error": ..., "dropped": n}`` once, when writing fails
(later messages are counted and dropped, and the file ends at its last complete chunk), then
``{"dropped": n}`` while the count grows and when it ends.
"""
import json
import os
from pathlib import Path
import select
import struct
import sys
import time

from mcap.writer import CompressionType, IndexType, LIBRARY_IDENTIFIER, Writer

from transrad_ros import __version__
from transrad_ros.io.rosbag2_layout import dump_yaml

#: A record's header: kind, topic number, log time, publish time [ns], payload size.
HEADER = struct.Struct('<cIqqI')
#: [bytes] Uncompressed size at which a chunk is written (rosbag2 keeps libmcap's 768 KiB).
CHUNK_SIZE = 64 * 1024
#: [s] Longest time a message waits in an unwritten chunk.
FLUSH_PERIOD = 0.5


def describe(error):
    """Return a JSON-ready description of a write error, which `error_from` rebuilds."""
    if isinstance(error, OSError) and error.errno is not None:
        return {'errno': error.errno, 'strerror': error.strerror, 'filename': error.filename}
    return {'text': f'{type(error).__name__}: {error}'}


def error_from(description):
    """Return the exception that `describe` described."""
    if 'errno' in description:
        return OSError(description['errno'], description['strerror'], description['filename'])
    return RuntimeError(description['text'])


class BagWriter:
    """Write messages to an open stream as rosbag2's MCAP storage plugin lays them out.

    Chunks of `CHUNK_SIZE` are flushed at least every `FLUSH_PERIOD` (`tick`), and
    ``metadata.yaml`` is rewritten at every flush with what the complete chunks hold, so a
    writer killed with SIGKILL leaves a truncated file whose complete chunks
    :func:`transrad_ros.io.mcap_replay.read_run` salvages, in a folder rosbag2's tools read.

    Parameters
    ----------
    stream : binary file
        The .mcap file, open for writing.
    path : pathlib.Path
        Its name; ``metadata.yaml`` goes beside it when it is a regular file.
    """

    def __init__(self, stream, path):
        self.stream, self.path = stream, path
        self.topics = []            # by topic number: dicts as McapRecorder.add_topic makes
        self._writer = None
        self._schemas = {}
        self._start_ns = self._end_ns = None
        self._last_log_ns = 0
        self._flushed = time.monotonic()
        self.write_bag_metadata()

    def _mcap(self, messages=True):
        # Started at the first message or at close, so that a run without messages gets no
        # empty chunk-index, schema or channel groups, which MCAP checkers reject.
        if self._writer is None:
            self._writer = Writer(
                self.stream, chunk_size=CHUNK_SIZE, compression=CompressionType.NONE,
                index_types=(IndexType.CHUNK | IndexType.MESSAGE if messages else IndexType.NONE)
                | IndexType.METADATA, repeat_schemas=messages, repeat_channels=messages)
            self._writer.start(profile='ros2',
                               library=f'transrad_ros {__version__}; {LIBRARY_IDENTIFIER}')
        return self._writer

    def add_topic(self, entry):
        """Register the next topic number: ``entry`` has topic, type, definition, qos, hash."""
        self.topics.append(dict(entry, channel=None, count=0))

    def add_message(self, number, data, log_time_ns, publish_time_ns):
        """Write one message of topic ``number``; log times are raised to be non-decreasing."""
        writer = self._mcap()
        entry = self.topics[number]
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
            self._start_ns = log_time_ns
        self._end_ns = log_time_ns

    def tick(self):
        """Flush the open chunk and metadata.yaml if `FLUSH_PERIOD` has passed since the last."""
        if self._writer is not None and time.monotonic() - self._flushed >= FLUSH_PERIOD:
            self._writer.flush()
            self.write_bag_metadata()
            self._flushed = time.monotonic()

    def _bag_metadata(self):
        start = self._start_ns or 0
        duration = 0 if self._start_ns is None else self._end_ns - self._start_ns
        count = sum(entry['count'] for entry in self.topics)
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': entry['topic'], 'type': entry['type'],
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': [entry['qos']],
                                    'type_description_hash': entry['hash']},
                 'message_count': entry['count']}
                for entry in self.topics],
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

    def finish(self):
        """Write the metadata record, summary and indexes, sync and close the stream."""
        try:
            writer = self._mcap(messages=False)
            writer.add_metadata('rosbag2',
                                {'serialized_metadata': dump_yaml(self._bag_metadata())})
            writer.finish()
            self.stream.flush()
            os.fsync(self.stream.fileno())
        finally:
            self.stream.close()
        self.write_bag_metadata()

    def abandon(self):
        """Close the stream as it is, after a write error: it ends at its last whole chunk."""
        try:
            self.stream.close()
        except OSError:
            pass

    def write_bag_metadata(self):
        """Write metadata.yaml beside the file, whole or not at all (a rename)."""
        if not self.path.is_file():   # a device such as /dev/null
            return
        part = self.path.parent / '.metadata.yaml.part'
        part.write_text(dump_yaml({'rosbag2_bagfile_information': self._bag_metadata()}))
        os.replace(part, self.path.parent / 'metadata.yaml')


def _records(fd, timeout):
    """Yield (kind, number, log, publish, payload) read from ``fd`` until it ends.

    None comes instead when nothing arrived for ``timeout`` seconds.
    """
    pending, start = bytearray(), 0
    while True:
        if not select.select([fd], [], [], timeout)[0]:
            yield None
            continue
        data = os.read(fd, 1 << 20)
        if not data:
            return
        pending += data
        while len(pending) - start >= HEADER.size:
            kind, number, log_ns, publish_ns, size = HEADER.unpack_from(pending, start)
            end = start + HEADER.size + size
            if end > len(pending):
                break
            yield kind, number, log_ns, publish_ns, bytes(pending[start + HEADER.size:end])
            start = end
        del pending[:start]
        start = 0


def _answer(**fields):
    try:
        sys.stdout.write(json.dumps(fields) + '\n')
        sys.stdout.flush()
    except OSError:     # the recorder's process is gone: nobody to tell
        pass


def main(argv=None):
    """Write the file open on descriptor ``argv[0]``, named ``argv[1]``, from standard input.

    After a write error the count of dropped messages is answered at least every
    `FLUSH_PERIOD` while it grows, and at the end.
    """
    fd, path = argv if argv is not None else sys.argv[1:]
    bag, error, dropped, told = None, None, 0, (0, time.monotonic())
    try:
        bag = BagWriter(os.fdopen(int(fd), 'wb'), Path(path))
    except Exception as failure:   # noqa: B902 - any of them stops the recording
        error = failure
        _answer(error=describe(error), dropped=dropped)
    for record in _records(sys.stdin.fileno(), FLUSH_PERIOD):
        if record is not None and record[0] == b'T':
            if bag is not None:
                bag.add_topic(json.loads(record[4]))
        elif error is not None:
            dropped += record is not None
            if dropped > told[0] and time.monotonic() - told[1] >= FLUSH_PERIOD:
                _answer(dropped=dropped)
                told = dropped, time.monotonic()
        else:
            try:
                if record is not None:
                    bag.add_message(record[1], record[4], record[2], record[3])
                bag.tick()
            except Exception as failure:   # noqa: B902 - any of them stops the recording
                dropped += record is not None
                error = failure
                _answer(error=describe(error), dropped=dropped)
                told = dropped, time.monotonic()
    if bag is not None and error is None:
        try:
            bag.finish()
        except Exception as failure:   # noqa: B902 - any of them stops the recording
            error = failure
            _answer(error=describe(error))
    elif bag is not None:
        bag.abandon()
    _answer(dropped=dropped)
    return 0


if __name__ == '__main__':
    sys.exit(main())
