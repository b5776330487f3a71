"""The track node fed by the train simulator in real time: lag, latency, frames skipped.

Run with ``make bench`` (its last table) or on its own::

    python benchmarks/node.py [--time-scale 1.0] [--passages 2] [--rate HZ] \
        [--train config/train_car.yaml] [--set NAME=VALUE ...] [--record [mcap] [rerun]]

It starts ``track_response`` and ``train_simulator`` as two processes over DDS on the
shipped config (config/track_response.yaml, as scripts/demo.sh does), listens to
track/status and prints, per passage, the node's own figures: its real-time factor (solved
simulated seconds per wall second over the passage) and capacity (per busy second), the
largest lag behind the odometry stamps seen in a status message while the train is in the
domain, the latency from an odometry message to its last frame going out, and the frames
published and skipped (both counted from the node's start). ``--train`` adds a preset's
case and train at the node's own resolution (its dx 0.04 m and its numerics: 4 steps a
sample): the presets' are finer. ``--set NAME=VALUE`` passes ``-p NAME:=VALUE`` to both
nodes after the preset, e.g. ``--set numerics.substeps=2``.
"""
import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from transrad_ros.config import load_params, load_tree
from transrad_ros.core.model.params import to_flat

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def measure(time_scale: float, passages: int, train: str | None,
            rate: float | None = None, record: tuple = ('mcap', 'rerun'),
            overrides: tuple = ()) -> list[dict]:
    """Run both nodes until the track node has finished every passage; its last statuses.

    ``rate`` [Hz] replaces the simulator's odometry rate (config/train_simulator.yaml);
    ``record`` names the recordings the node makes; ``overrides`` ('NAME=VALUE', ...) go to
    both nodes last.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randrange(100, 200)),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=os.environ.get('ROS_LOG_DIR', tempfile.mkdtemp()))
    os.environ.update(env)
    out = Path(tempfile.mkdtemp())
    case = ['--params-file', str(ROOT / 'config' / 'track_response.yaml')]
    if train:           # a batch preset (no ros__parameters): its names as -p overrides,
        # all but its resolution: the node streams at its config's dx and numerics (a
        # preset may be finer, in dx or in its steps)
        named = {f'{g}.{n}' for g, values in load_tree(ROOT / train).items() for n in values
                 if g != 'numerics' and f'{g}.{n}' != 'domain.dx'}
        case += [arg for name, value in to_flat(load_params(ROOT / train)).items()
                 if name in named for arg in ('-p', f'{name}:={json.dumps(value)}')]
    case += [arg for item in overrides for arg in ('-p', ':='.join(item.split('=', 1)))]
    paths = {name: str(out / file) if name in record else "''"          # '': not recorded
             for name, file in (('mcap', 'run.mcap'), ('rerun', 'run.rrd'))}
    node = subprocess.Popen([BIN / 'track_response', '--ros-args', *case, '-p',
                             f'mcap_path:={paths["mcap"]}', '-p', f'rrd_path:={paths["rerun"]}'],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    listener = rclpy.create_node('bench_listener')
    statuses, lags = [], []
    listener.create_subscription(String, 'track/status',
                                 lambda m: statuses.append(json.loads(m.data)), 100)
    executor = SingleThreadedExecutor()
    executor.add_node(listener)
    simulator = subprocess.Popen(
        [BIN / 'train_simulator', '--ros-args', *case,
         '--params-file', str(ROOT / 'config' / 'train_simulator.yaml'),
         '-p', f'time_scale:={time_scale}', '-p', f'passages:={passages}',
         *(['-p', f'rate:={rate}'] if rate else [])],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    done, reports = 0, []
    deadline = time.monotonic() + 600
    try:
        while done < passages and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            while statuses:
                status = statuses.pop(0)
                if status['lag_s'] is not None and status['state'] == 'in_domain':
                    lags.append(status['lag_s'])
                if status['passages_done'] + status['passages_failed'] > done:
                    done = status['passages_done'] + status['passages_failed']
                    reports.append(dict(status, max_lag_s=max(lags, default=0.0)))
                    lags = []
    finally:
        simulator.wait(timeout=60)
        node.send_signal(signal.SIGTERM)
        node.wait(timeout=60)
        listener.destroy_node()
        rclpy.shutdown()
    return reports


def main(argv=None):
    """Measure as the command line ``argv`` (default: sys.argv's) says; print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--time-scale', type=float, default=1.0)
    ap.add_argument('--passages', type=int, default=2)
    ap.add_argument('--train', help='a train preset to add, at the node\'s dx, e.g. '
                    'config/train_car.yaml')
    ap.add_argument('--rate', type=float, help='odometry rate [Hz] (default: the simulator\'s)')
    ap.add_argument('--record', nargs='*', choices=('mcap', 'rerun'), default=['mcap', 'rerun'],
                    help='the recordings the node makes (default: both; none: --record)')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='a parameter for both nodes, after the preset (repeatable)')
    args = ap.parse_args(argv)
    if any('=' not in item for item in args.set):
        ap.error('--set takes NAME=VALUE')
    reports = measure(args.time_scale, args.passages, args.train, args.rate, args.record,
                      args.set)
    print(f'\ntrack node at time_scale {args.time_scale:g}'
          f'{", " + args.train if args.train else ""}'
          f'{"".join(", " + item for item in args.set)}'
          f'{f", odometry at {args.rate:g} Hz" if args.rate else ""}'
          f', recording {" and ".join(args.record) or "nothing"}:\n')
    print('| passage | real-time factor | capacity | max lag [s] | latency p95 / max [ms] '
          '| frames published | frames skipped |')
    print('| ---: | ---: | ---: | ---: | ---: | ---: | ---: |')

    def number(x, scale=1.0, digits=2):
        return '-' if x is None else f'{scale * x:.{digits}f}'

    for r in reports:
        latency = r['latency_s'] or {'p95': None, 'max': None}
        print(f"| {r['passages_done'] + r['passages_failed']} | {number(r['real_time_factor'])} "
              f"| {number(r['capacity'])} | {r['max_lag_s']:.3f} "
              f"| {number(latency['p95'], 1e3, 1)} / {number(latency['max'], 1e3, 1)} "
              f"| {r['frames_published']} | {r['frames_skipped']} |", flush=True)


if __name__ == '__main__':
    main()
