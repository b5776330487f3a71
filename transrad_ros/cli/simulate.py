"""transrad-simulate: run one case from a YAML file and write result.npz and summary.json."""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from ..config import load_params
from ..core.params import ParameterError
from ..core.solver import Simulation


def parse(argv=None):
    ap = argparse.ArgumentParser(prog='transrad-simulate', description=__doc__)
    ap.add_argument('case', nargs='?', help='YAML file of parameter groups (or ROS params)')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='override a parameter, e.g. --set load.speed=1.0')
    ap.add_argument('--artificial-events', type=int, default=0, metavar='N',
                    help='force N restarts evenly spread over the run (validation)')
    ap.add_argument('-o', '--output', default='out/simulate', help='output folder')
    return ap.parse_args(argv)


def run_case(params, artificial_events: int = 0):
    """Run a case; returns (Result, seconds)."""
    t0 = time.perf_counter()
    sim = Simulation(params)
    times = np.linspace(0.0, sim.track.duration, artificial_events + 2)[1:-1]
    res = sim.run(restarts=times)
    return res, time.perf_counter() - t0


def main(argv=None) -> int:
    args = parse(argv)
    try:
        params = load_params(args.case, args.set)
    except (ParameterError, OSError) as exc:
        print(f'transrad-simulate: {exc}', file=sys.stderr)
        return 2
    res, wall = run_case(params, args.artificial_events)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / 'result.npz', x=res.x, t=res.t, w=res.w, x_load=res.x_load)
    summary = {'params': dataclasses.asdict(params), 'intervals': len(res.restarts) + 1,
               'restarts': res.restarts, 'wall_time_s': wall,
               'simulated_time_s': float(res.t[-1]), 'nodes': int(len(res.x)),
               'time_samples': int(len(res.t))}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(f'{len(res.restarts) + 1} intervals, {wall:.2f} s wall, '
          f'{res.t[-1] / wall:.3f} x real time -> {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
