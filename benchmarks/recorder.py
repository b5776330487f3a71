"""What recording the track node's stream costs the recording process, by writer.

Run on its own::

    python benchmarks/recorder.py [--seconds 4] [--rounds 2]

It feeds the node's stream at the passenger preset's grid (a 30 kB cloud and a 10 kB array
a frame, 1130 frames a second, paced in real time) to three recorders, alternated: none
(the loop alone), the file's writer in a thread of the recording process (`BagWriter` fed
from a queue, as the recorder was before its writer process) and `McapRecorder` (the writer
process). It prints, per recorder, the recording process's CPU a frame (user and system,
from ``os.times``; the writer process's own is not counted) and how long `close` waited; then
the same beside a Python thread that counts as fast as it can, a stand-in for the node's
own Python: the counter's rate relative to its rate alone, and the backlog the writer left
(close's wait). The GIL's switch interval is the node's.
"""
import argparse
import os
from pathlib import Path
import queue
import sys
import tempfile
import threading
import time

from transrad_ros.io.mcap_sink import McapRecorder
from transrad_ros.io.mcap_writer import BagWriter
from transrad_ros.io.rosbag2_layout import message_definition, offered_qos, type_hash
from transrad_ros.nodes.track_response import SWITCH_INTERVAL

FRAME_RATE = 1130.0     # [1/s] the node's frames (dt 0.177 ms, decimation 5)
MESSAGES = (('/track/deflection', 'sensor_msgs/msg/PointCloud2', 30_000),
            ('/track/displacement', 'std_msgs/msg/Float64MultiArray', 10_000))


class NoRecorder:
    """The loop alone."""

    def add_topic(self, name, type_name):
        pass

    def write(self, topic, data, publish_time_ns):
        pass

    def close(self):
        pass


class ThreadRecorder:
    """The file's writer in a thread of this process, fed from a queue."""

    def __init__(self, path):
        self._queue = queue.SimpleQueue()
        self._bag = BagWriter(open(path, 'wb'), Path(path))
        self._numbers = {}
        self._thread = threading.Thread(target=self._drain)
        self._thread.start()

    def add_topic(self, name, type_name):
        self._numbers[name] = len(self._numbers)
        self._bag.add_topic({'topic': name, 'type': type_name, 'qos': offered_qos(None),
                             'definition': message_definition(type_name),
                             'hash': type_hash(type_name)})

    def write(self, topic, data, publish_time_ns):
        self._queue.put((self._numbers[topic], bytes(data), time.time_ns(), publish_time_ns))

    def _drain(self):
        while (item := self._queue.get()) is not None:
            self._bag.add_message(*item)
            self._bag.tick()
        self._bag.finish()

    def close(self):
        self._queue.put(None)
        self._thread.join()


def feed(recorder, seconds):
    """Write the stream for ``seconds``; return (frames, CPU user, system [s], close's wait)."""
    for name, type_name, _ in MESSAGES:
        recorder.add_topic(name, type_name)
    payloads = [(name, bytes(size)) for name, _, size in MESSAGES]
    before, start, k = os.times(), time.monotonic(), 0
    while time.monotonic() - start < seconds:
        delay = start + k / FRAME_RATE - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        for name, data in payloads:
            recorder.write(name, data, publish_time_ns=k)
        k += 1
    stop = time.monotonic()
    recorder.close()
    after = os.times()
    return k, after.user - before.user, after.system - before.system, time.monotonic() - stop


def counted(work, seconds):
    """Run ``work(seconds)`` beside a counting thread; return (work's result, counts/s)."""
    done, counts = threading.Event(), [0]

    def count():
        while not done.is_set():
            for _ in range(1000):
                pass
            counts[0] += 1

    thread = threading.Thread(target=count)
    start = time.monotonic()
    thread.start()
    result = work(seconds)
    done.set()
    thread.join()
    return result, counts[0] / (time.monotonic() - start)


def main():
    """Print both tables."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=4.0)
    ap.add_argument('--rounds', type=int, default=2)
    args = ap.parse_args()
    sys.setswitchinterval(SWITCH_INTERVAL)   # as in the node
    folder = Path(tempfile.mkdtemp())
    makers = {'none': lambda: NoRecorder(),
              'writer thread': lambda: ThreadRecorder(folder / 'thread.mcap'),
              'writer process': lambda: McapRecorder(folder / 'process.mcap')}
    print('| round | recorder | frames | CPU a frame [us] (user + system) | close waited [s] |')
    print('| ---: | --- | ---: | ---: | ---: |')
    for r in range(args.rounds):
        for name, make in makers.items():
            k, user, system, wait = feed(make(), args.seconds)
            print(f'| {r + 1} | {name} | {k} | {1e6 * (user + system) / k:.0f} '
                  f'({1e6 * user / k:.0f} + {1e6 * system / k:.0f}) | {wait:.2f} |', flush=True)
    print('\nbeside a counting thread:\n')
    print('| round | recorder | counter\'s rate, of its rate alone | close waited [s] |')
    print('| ---: | --- | ---: | ---: |')
    for r in range(args.rounds):
        _, alone = counted(time.sleep, args.seconds)
        for name, make in list(makers.items())[1:]:
            (_, _, _, wait), rate = counted(lambda s: feed(make(), s), args.seconds)
            print(f'| {r + 1} | {name} | {rate / alone:.2f} | {wait:.2f} |', flush=True)


if __name__ == '__main__':
    main()
