"""transrad-replay: what a user wants from a recorded run of the track node.

Reads the MCAP file the node wrote, or the bag folder holding it (no ROS needed: the schemas
are in the file), and writes
``<stem>_summary.json`` (peak displacements and where, the plastic area A_pl, the energy
input of each passage, the event timeline, the node's last status) and
``<stem>_snapshots.png`` (displacement snapshots of each passage); ``--rrd`` converts the run
to a Rerun recording. Exit status 2, after one line on stderr, for input that is empty,
not MCAP or not a track run; also for a truncated file (a node killed with SIGKILL), whose
complete chunks are summarised all the same.

The energy input of a passage is the node's: the integral of P = -F0 w_t(x_load, t) with
the solver's own w_t (core.analysis.energy), which the recorded displacement cannot give back: w_t
carries the solver's high-frequency correction, and differencing the frames in time missed
40 % of the energy in a test case. (Differencing w followed along the load would not be the
work of the load at all: it adds -F0 v w_x.)
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
import json
from pathlib import Path
import sys

import numpy as np

from transrad_ros.core.linear.under_load import under_load
from transrad_ros.io.mcap_replay import mcap_file, read_run, TruncatedRecording


@dataclass
class Run:
    """A decoded run: node coordinates x [m], frames at t [s] (K,) with w [m] (K, M)."""

    x: np.ndarray
    t: np.ndarray
    w: np.ndarray
    odometry: np.ndarray       # (N, 3): stamp [s], position [m], velocity [m/s]
    plastic: list              # (t [s], w_pl [m]) per plastic deformation message
    statuses: list             # (t [s], dict) per status message
    case: dict                 # flat core parameters, {} if not recorded
    truncated: str = ''        # why the file is incomplete; '' if it is complete

    def passages(self):
        """Each passage's newest record in the status: index, t_entry, t_end, velocity, energy."""
        latest = {}
        for _, status in self.statuses:
            if status.get('passage'):
                latest[status['passage']['index']] = status['passage']
        return [latest[k] for k in sorted(latest)]

    def events(self):
        """Return the event timeline, [{'t': s, 'text': ...}], in order."""
        return [event for _, status in self.statuses for event in status.get('events', [])]


def load(path, namespace=''):
    """Decode the node's topics from an MCAP file or bag folder into a :class:`Run`.

    Parameters
    ----------
    path : pathlib.Path
        The recording.
    namespace : str
        The node's namespace, e.g. ``/line1``; '' for the root namespace.

    Raises
    ------
    RecordingError
        Input that holds no track run (ValueError).
    OSError
        Input that cannot be read.
    """
    truncated = ''
    try:
        run = read_run(mcap_file(path))
    except TruncatedRecording as error:
        run, truncated = error.run, str(error)
    prefix = '/' + namespace.strip('/') if namespace.strip('/') else ''

    def topic(name):
        return run.get(prefix + name, [])

    if not topic('/track/grid') or not topic('/track/displacement'):
        found = sorted(t[:-len('/track/grid')] for t in run if t.endswith('/track/grid'))
        hint = f'; recorded under namespace {found}: pass --namespace' if found else ''
        raise ValueError(f'{path}: no {prefix}/track/grid or {prefix}/track/displacement: '
                         f'not a track run{hint}')
    frames = topic('/track/displacement')
    odometry = [(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.pose.pose.position.x,
                 m.twist.twist.linear.x) for _, m in topic('/train/odometry')]
    parameters = topic('/track/parameters')
    return Run(
        x=np.array(topic('/track/grid')[0][1].data),
        t=np.array([t_ns for t_ns, _ in frames]) * 1e-9,
        w=np.array([m.data for _, m in frames]),
        odometry=np.array(odometry).reshape(-1, 3),
        plastic=[(t_ns * 1e-9, np.array(m.data))
                 for t_ns, m in topic('/track/plastic_deformation')],
        statuses=[(t_ns * 1e-9, json.loads(m.data)) for t_ns, m in topic('/track/status')],
        case=json.loads(parameters[0][1].data)['case'] if parameters else {},
        truncated=truncated)


def _peak(x, t, w):
    """Return the largest downward (most negative) and upward displacement, where, when."""
    peaks = {}
    for name, k in (('down', np.argmin(w)), ('up', np.argmax(w))):
        i, j = np.unravel_index(k, w.shape)
        peaks[name] = {'w_m': float(w[i, j]), 'x_m': float(x[j]), 't_s': float(t[i])}
    return peaks


def passage_summary(run, passage):
    """Peak displacements of one passage (frames from entry to end) and its energy input."""
    end = passage['t_end'] if passage['t_end'] is not None else run.t[-1]
    inside = (run.t >= passage['t_entry'] - 1e-9) & (run.t <= end + 1e-9)
    summary = {'index': passage['index'], 't_entry_s': passage['t_entry'],
               't_end_s': passage['t_end'], 'velocity_m_s': passage['velocity'],
               'frames': int(inside.sum())}
    if inside.sum() < 3:
        return summary
    t, w = run.t[inside], run.w[inside]
    summary['peak'] = _peak(run.x, t, w)
    x_load = passage['velocity'] * (t - passage['t_entry'])
    summary['w_under_load_min_m'] = float(np.nanmin(under_load(run.x, w, x_load)))
    if passage.get('energy_input_J') is not None:
        summary['energy_input_J'] = passage['energy_input_J']
    return summary


def summarize(run):
    """Return the summary written to ``<stem>_summary.json``."""
    summary = {'case': run.case, 'nodes': int(run.x.size), 'frames': int(run.t.size),
               'odometry_messages': int(len(run.odometry)),
               'peak': _peak(run.x, run.t, run.w),
               'passages': [passage_summary(run, p) for p in run.passages()],
               'events': run.events(),
               'node': run.statuses[-1][1] if run.statuses else None}
    summary['node'] = summary['node'] and {k: v for k, v in summary['node'].items()
                                           if k != 'events'}
    if run.plastic:
        t_pl, w_pl = run.plastic[-1]
        summary['plastic'] = {'t_s': t_pl, 'A_pl_m2': float(np.trapezoid(w_pl, run.x)),
                              'w_pl_min_m': float(w_pl.min())}
    return summary


def plot(run, path, snapshots=6):
    """Displacement snapshots [mm] along the track, one panel per passage."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    spans = [(p['t_entry'], p['t_end'] if p['t_end'] is not None else run.t[-1])
             for p in run.passages()] or [(run.t[0], run.t[-1])]
    fig, axes = plt.subplots(len(spans), 1, figsize=(10, 3 * len(spans)), squeeze=False)
    for n, (ax, (start, end)) in enumerate(zip(axes[:, 0], spans)):
        inside = np.flatnonzero((run.t >= start) & (run.t <= end))
        for k in inside[np.linspace(0, inside.size - 1, min(snapshots, inside.size)).astype(int)]:
            ax.plot(run.x, 1e3 * run.w[k], label=f't = {run.t[k] - start:.3f} s')
        if run.plastic:
            ax.plot(run.x, 1e3 * run.plastic[-1][1], 'k--', label='w_pl (last)')
        ax.set_title(f'passage {n + 1}' if run.passages() else 'displacement')
        ax.set_ylabel('w [mm]')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize='small', ncol=4)
    axes[-1, 0].set_xlabel('x [m]')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def to_rerun(run, path):
    """Convert the run to a Rerun recording: frames, plastic deformation, events, series."""
    from transrad_ros.io.rerun_sink import RerunSink

    odometry = run.odometry[np.isfinite(run.odometry).all(axis=1)]
    odometry = odometry[np.argsort(odometry[:, 0], kind='stable')]
    x_load = np.interp(run.t, odometry[:, 0], odometry[:, 1]) if len(odometry) else (
        np.full(run.t.size, np.nan))
    for p in run.passages():   # inside a passage, where the solver had the load
        end = p['t_end'] if p['t_end'] is not None else run.t[-1]
        inside = (run.t >= p['t_entry'] - 1e-9) & (run.t <= end + 1e-9)
        x_load[inside] = p['velocity'] * (run.t[inside] - p['t_entry'])
    plastic_t = np.array([t for t, _ in run.plastic])
    with RerunSink(path, run.x) as sink:
        last_pl = -1
        for k, t in enumerate(run.t):
            j = int(np.searchsorted(plastic_t, t, side='right')) - 1
            w_pl = run.plastic[j][1] if j > last_pl else None
            last_pl = max(last_pl, j)
            sink.log_frame(t, run.w[k], x_load[k] if np.isfinite(x_load[k]) else 0.0,
                           w_pl=w_pl)
        events = run.events()
        sink.log_events([e['t'] for e in events], [e['text'] for e in events])


def parse(argv=None):
    ap = argparse.ArgumentParser(prog='transrad-replay', description=__doc__.split('\n')[0])
    ap.add_argument('run', type=Path,
                    help='MCAP file written by the track_response node, or its bag folder')
    ap.add_argument('--namespace', default='', help='the node\'s namespace (default: none)')
    ap.add_argument('--play', action='store_true',
                    help='republish the recording on its topics at its recorded pace, and exit')
    ap.add_argument('--rate', type=float, default=1.0,
                    help='with --play: times faster than recorded (default 1)')
    ap.add_argument('--namespaces', action='store_true',
                    help='list the namespaces of the track nodes the recording holds, and exit')
    ap.add_argument('-o', '--output', type=Path, help='output folder (default: the run\'s)')
    ap.add_argument('--rrd', type=Path, help='also convert the run to this Rerun recording')
    return ap.parse_args(argv)


def namespaces(path) -> list[str]:
    """Return the track nodes' namespaces that a recording holds ('/' for the root)."""
    try:
        run = read_run(mcap_file(path))
    except TruncatedRecording as error:
        run = error.run
    return sorted(t[:-len('/track/grid')] or '/' for t in run if t.endswith('/track/grid'))


def _play(path, rate: float) -> int:
    """Play the recording back (cli/play.py) until its end or SIGINT."""
    import rclpy
    from .play import play

    rclpy.init()
    try:
        count = play(path, rate, wait_s=1.0)
    except KeyboardInterrupt:
        return 0
    finally:
        rclpy.try_shutdown()
    print(f'{count} messages played from {path}')
    return 0


def main(argv=None) -> int:
    args = parse(argv)
    try:
        if args.namespaces:
            print('\n'.join(namespaces(args.run)))
            return 0
        if args.play:
            return _play(args.run, args.rate)
        run = load(args.run, args.namespace)
    except (OSError, ValueError) as error:
        print(f'transrad-replay: {error}', file=sys.stderr)
        return 2
    if run.truncated:
        print(f'transrad-replay: {run.truncated}', file=sys.stderr)
    out = args.output or (args.run if args.run.is_dir() else args.run.parent)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(run)
    summary_path = out / f'{args.run.stem}_summary.json'
    summary_path.write_text(json.dumps(summary, indent=2))
    plot(run, out / f'{args.run.stem}_snapshots.png')
    if args.rrd:
        to_rerun(run, args.rrd)
    down = summary['peak']['down']
    print(f'{summary["frames"]} frames, {len(summary["passages"])} passage(s), peak '
          f'{1e3 * down["w_m"]:.3f} mm at x = {down["x_m"]:.2f} m, t = {down["t_s"]:.4f} s')
    for p in summary['passages']:
        if 'energy_input_J' in p:
            print(f'passage {p["index"]}: energy input {p["energy_input_J"]:.4g} J')
    if 'plastic' in summary:
        print(f'A_pl = {summary["plastic"]["A_pl_m2"]:.4g} m^2')
    print(f'{len(summary["events"])} events -> {summary_path}')
    return 2 if run.truncated else 0


if __name__ == '__main__':
    sys.exit(main())
