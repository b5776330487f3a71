"""track_response's counters and clocks, shared by its threads, and its status report.

The input thread counts odometry (received, refused by reason, lost by sequence number,
time jumps) and the approach frames merged under a burst (approach samples replaced before
the worker took them); the worker counts frames (published, skipped), latencies, and books
its time to the passage, from which the real-time factor (simulated seconds solved per wall
second since the load's entry) and the capacity (per busy second) follow.
:meth:`Stats.report` is ``track/status``'s JSON.
"""
from collections import Counter, deque
import threading
import time

import numpy as np

from transrad_ros.nodes.wire import SequenceGaps


class Stats:
    """What ``track/status`` reports, under one lock for all threads."""

    def __init__(self):
        self.lock = threading.Lock()
        self.jumps = 0                      # time jumps seen
        self.gaps = SequenceGaps()          # odometry lost before it reached the node
        self.counts = Counter()
        self.refused = Counter()
        self.timeline = []                  # events not yet in a status message
        self.latency = deque(maxlen=1000)
        self._passage_clock = None          # [wall at entry, busy seconds] of the passage
        self._clocked = 0                   # passages whose clock was started
        self.mark = None                    # when the worker's time was last booked
        self.rates = (None, None)

    def odometry(self, sequence, reason):
        """Count a message (its DDS sequence number) and its refusal; return that count."""
        with self.lock:
            self.counts['odometry'] += 1
            self.gaps.receive(sequence)
            if reason is None:
                return None
            self.refused[reason] += 1
            return self.refused[reason]

    def frames(self, published: int = 0, skipped: int = 0) -> int:
        """Count frames published and skipped; return the published ones so far."""
        with self.lock:
            self.counts['frames_published'] += published
            self.counts['frames_skipped'] += skipped
            return self.counts['frames_published']

    def replaced(self, pending) -> None:
        """Count a sample the worker had not taken when a newer one replaced it.

        Before the load's entry (x < 0) each sample the worker takes is one steady-state
        frame, so a replaced approach sample is a frame merged into the next one and never
        published (``approach_frames_merged``); past the entry the solver's frames up to the
        newer stamp are all computed, and nothing is lost. ``pending`` is the replaced
        Sample, or None (there was none).
        """
        if pending is not None and pending.x < 0.0:
            with self.lock:
                self.counts['approach_frames_merged'] += 1

    def book(self, follower, events, now: float) -> None:
        """Book the worker's time since the last call to the passage; keep the events."""
        with self.lock:
            if follower.passages != self._clocked:     # entered since the last report
                self._clocked = follower.passages
                self._passage_clock = [self.mark, 0.0]
            if self._passage_clock is not None and follower.t_entry is not None:
                self._passage_clock[1] += now - self.mark
                wall0, busy = self._passage_clock
                solved = follower.reached - follower.t_entry
                self.rates = (solved / max(now - wall0, 1e-9), solved / max(busy, 1e-9))
                if follower.state == 'done':
                    self._passage_clock = None
            self.timeline.extend({'t': t, 'text': text} for t, text in events)
        self.mark = now

    def stop_clock(self) -> None:
        """Stop booking time to the passage (it was reset)."""
        with self.lock:
            self._passage_clock = None

    def report(self, follower, last, recorder, publishers) -> dict:
        """Return the node's state as a JSON-ready dict, taking the events not yet sent.

        ``last`` is the newest accepted odometry sample (or None), ``recorder`` the MCAP
        recorder (or None), ``publishers`` the odometry publishers the subscription matches.
        """
        with self.lock:
            latency = np.array(self.latency)
            timeline, self.timeline = self.timeline, []
            stamp = last.t if last is not None else None
            reached = follower.reached
            return {
                'state': follower.state, 'passages': follower.passages,
                'passages_done': follower.completed, 'passages_failed': follower.failed,
                'passage': None if follower.t_entry is None else {
                    'index': follower.passages, 't_entry': follower.t_entry,
                    't_end': follower.t_end, 'velocity': follower.entry_velocity,
                    'energy_input_J': follower.energy},
                'stamp': stamp, 'reached': reached,
                'lag_s': None if stamp is None or reached is None else stamp - reached,
                'real_time_factor': self.rates[0], 'capacity': self.rates[1],
                'latency_s': None if latency.size == 0 else {
                    'last': float(latency[-1]), 'median': float(np.median(latency)),
                    'p95': float(np.percentile(latency, 95)), 'max': float(latency.max())},
                'resets': follower.resets, 'time_jumps': self.jumps,
                'trains_refused': follower.refused_trains,
                'odometry_publishers': publishers,
                'odometry_received': self.counts['odometry'],
                'odometry_lost': self.gaps.lost,
                'odometry_refused': dict(self.refused),
                'frames_published': self.counts['frames_published'],
                'frames_skipped': self.counts['frames_skipped'],
                'approach_frames_merged': self.counts['approach_frames_merged'],
                'recording': None if recorder is None else {
                    'path': str(recorder.path),
                    'error': None if recorder.error is None else str(recorder.error),
                    'messages_dropped': recorder.dropped},
                'cpu_s': time.process_time(),
                'events': timeline,
            }
