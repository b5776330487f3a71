"""transrad-simulate: run one case from a YAML file and write result.npz and summary.json."""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from ..config import load_params, parameter_help
from ..core.model import law
from ..core.analysis import crosscheck
from ..core.analysis.energy import train_power
from ..core.linear.under_load import under_load
from ..core.solvers import factory as method
from . import refusing


def parse(argv=None):
    ap = argparse.ArgumentParser(prog='transrad-simulate', description=__doc__,
                                 epilog=parameter_help(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('case', nargs='?', help='YAML file of parameter groups (or ROS params)')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='override a parameter, e.g. --set load.speed=1.0')
    ap.add_argument('--artificial-events', type=int, default=0, metavar='N',
                    help='force N restarts evenly spread over the run (validation)')
    ap.add_argument('-o', '--output', default='out/simulate', help='output folder')
    return ap.parse_args(argv)


def run_case(params, artificial_events: int = 0, before=None):
    """Run a case; returns (Result, seconds of set-up and run, the solver).

    ``before(solver)`` is called once the solver is set up and before it runs (its time is
    not counted).
    """
    t0 = time.perf_counter()
    sim = method.make_solver(params, restarts=artificial_events > 0)
    set_up = time.perf_counter() - t0
    if before is not None:
        before(sim)
    t0 = time.perf_counter()
    times = np.linspace(0.0, sim.track.duration, artificial_events + 2)[1:-1]
    res = sim.run(restarts=times)
    return res, set_up + time.perf_counter() - t0, sim


def outputs(params, res) -> tuple[dict, dict]:
    """Arrays for result.npz and numbers for summary.json of a finished run."""
    w_under = under_load(res.x, res.w, res.x_load)
    v_under = under_load(res.x, res.w_dot, res.x_load)
    power, power_axles = train_power(params, res.x, res.w_dot, res.x_load)
    energy_axles = np.trapezoid(np.nan_to_num(power_axles), res.t, axis=0)
    ev = [(e.t, n, a, b) for e in res.events for n, a, b in e.changes]
    ev = np.array(ev, dtype=float).reshape(-1, 4)
    arrays = dict(x=res.x, t=res.t, w=res.w, x_load=res.x_load, w_pl=res.w_pl,
                  branch=res.branch, w_under_load=w_under, w_dot_under_load=v_under,
                  power_input=power, power_input_axles=power_axles, event_t=ev[:, 0],
                  event_node=ev[:, 1].astype(int),
                  event_from=ev[:, 2].astype(int), event_to=ev[:, 3].astype(int))
    numbers = {'A_pl_m2': float(np.trapezoid(res.w_pl, res.x)),
               'w_pl_min_m': float(res.w_pl.min()), 'events': len(res.events),
               'branch_changes': int(len(ev)),
               'branches_at_end': {law.NAMES[b]: int(np.sum(res.branch == b))
                                   for b in range(5)},
               'max_power_input_W': float(np.nanmax(power)),
               'energy_input_J': float(energy_axles.sum()),
               'energy_input_axles_J': energy_axles.tolist(),
               'min_w_under_load_m': float(np.nanmin(w_under))}
    return arrays, numbers


def main(argv=None) -> int:
    args = parse(argv)
    return refusing('transrad-simulate', lambda: simulate(args))


def simulate(args) -> int:
    """Run the case of parsed arguments and write its outputs."""
    params = load_params(args.case, args.set)
    checked = crosscheck.applies(params)
    refs = []

    def foresee(sim):
        """Run the stepping solver first: tell the sequential run its cost before it starts."""
        refs.append(crosscheck.reference(params, sim.track))
        if crosscheck.foreseen_seconds(refs[0], sim.interval_s) > crosscheck.FORESIGHT_S:
            print('transrad-simulate: note: '
                  + crosscheck.foresight(params, refs[0], sim.interval_s),
                  file=sys.stderr, flush=True)
    res, wall, sim = run_case(params, args.artificial_events, foresee if checked else None)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    arrays, numbers = outputs(params, res)
    np.savez_compressed(out / 'result.npz', **arrays)
    summary = {'params': dataclasses.asdict(params), **numbers,
               'intervals': len(res.restarts) + 1,
               'restarts': res.restarts, 'wall_time_s': wall,
               'simulated_time_s': float(res.t[-1]), 'nodes': int(len(res.x)),
               'time_samples': int(len(res.t))}
    if checked:
        reference = crosscheck.plastic_area(refs[0])
        error = crosscheck.relative_error(numbers['A_pl_m2'], reference)
        summary.update(A_pl_stepping_m2=reference, sequential_error_estimate=error,
                       sequential_foreseen_s=crosscheck.foreseen_seconds(refs[0],
                                                                         sim.interval_s))
        if abs(error) > crosscheck.LIMIT:
            print(f'transrad-simulate: warning: {crosscheck.warning(params, error)}',
                  file=sys.stderr)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(f"{len(res.restarts) + 1} intervals, {numbers['events']} events, "
          f"A_pl = {numbers['A_pl_m2']:.3e} m^2, {wall:.2f} s wall, "
          f'{res.t[-1] / wall:.3f} x real time -> {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
