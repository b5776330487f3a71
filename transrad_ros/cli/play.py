"""Play a recording back on ROS topics at its recorded pace: the users' ``ros2 bag play``.

No rosbag2 wheel exists, so ``transrad-replay --play BAG`` republishes each recorded message
on its topic, its CDR bytes as recorded, at the pace of the log times (``rate`` times
faster), for RViz and Foxglove. Latched topics (offered transient local) are published
transient local.
"""
from __future__ import annotations

import importlib
import time

from mcap.reader import NonSeekingReader
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
import yaml

from ..io.mcap_replay import mcap_file


def message_type(name: str):
    """Return the message class of ``pkg/msg/Type``."""
    package, _, kind = name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), kind)


def _qos(channel) -> QoSProfile:
    offers = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '') or '[]') or [{}]
    latched = offers[0].get('durability') in (1, 'transient_local')
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1 if latched else 1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def play(path, rate: float = 1.0, node=None, wait_s: float = 0.0) -> int:
    """Publish every message of the recording at ``path`` in log-time order; return how many.

    ``node``: the rclpy node to publish from (default: a node of its own); ``wait_s``: wall
    time given to subscribers to match before the first message.
    """
    if not rate > 0.0:
        raise ValueError(f'rate must be > 0, got {rate!r}')
    own = node is None
    if own:
        node = rclpy.create_node('transrad_play')
    publishers, count, start = {}, 0, None
    try:
        with open(mcap_file(path), 'rb') as stream:
            records = list(NonSeekingReader(stream).iter_messages(log_time_order=True))
        for schema, channel, _ in records:
            if channel.topic not in publishers:
                publishers[channel.topic] = node.create_publisher(
                    message_type(schema.name), channel.topic, _qos(channel))
        time.sleep(wait_s)
        for _, channel, message in records:
            if start is None:
                start = (time.monotonic(), message.log_time)
            due = start[0] + (message.log_time - start[1]) * 1e-9 / rate
            time.sleep(max(0.0, due - time.monotonic()))
            publishers[channel.topic].publish(message.data)
            count += 1
    finally:
        if own:
            node.destroy_node()
    return count
