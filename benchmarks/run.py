"""Timings of the solver: case, wall time, events, intervals, real-time factor.

Run with ``make bench``. Real-time factor = simulated seconds per wall second. The last
table profiles the converged nonlinear case and splits its run time into the parts of the
cost model (docs: ../shared/notes/performance.md).
"""
import cProfile
import pstats
import time

import numpy as np

from transrad_ros.cli.fig7 import DEFAULT_CASE
from transrad_ros.config import load_params
from transrad_ros.core.solver import Simulation

NONLINEAR = 'config/soft_to_stiff.yaml'
CASES = [
    ('homogeneous track, 20 m, 1000 Hz', ['transition.p=1.0', 'transition.x_tc=10.0',
                                          'domain.L=20.0'], 0),
    ('Fig. 7 case, 50 m, 500 Hz', ['numerics.f_max=500.0'], 0),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 0),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 10),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 100),
    ('stiff-to-soft, nonlinear, dx 0.1 m, 2000 Hz', 'config/stiff_to_soft.yaml', NONLINEAR),
    ('soft-to-stiff, nonlinear, dx 0.1 m, 500 Hz', ['numerics.f_max=500.0'], NONLINEAR),
    ('soft-to-stiff, nonlinear, dx 0.2 m, 1000 Hz', ['domain.dx=0.2', 'numerics.f_max=1000.0'],
     NONLINEAR),
    ('soft-to-stiff, nonlinear, hat load, dx 0.1 m, 2000 Hz', ['numerics.load=hat'], NONLINEAR),
    ('soft-to-stiff, nonlinear, cubic load, dx 0.1 m, 2000 Hz', ['numerics.load=cubic'],
     NONLINEAR),
    ('soft-to-stiff, nonlinear, dx 0.1 m, 2000 Hz', [], NONLINEAR),
]
# parts of a run: (name, (file, function) pairs whose cumulative time it is, pairs subtracted)
SOLVE = ('operator.py', 'solve')
PARTS = [
    ('frequency solves (LU sweeps, middle-block refactorisation)', [SOLVE], []),
    ('right-hand sides (initial state, moving load, boundary forcing)',
     [('interval.py', 'solve_interval')], [SOLVE]),
    ('boundary history terms', [('boundary.py', 'history_forcing'), ('boundary.py', 'add')],
     []),
    ('inverse transforms (output samples, restart states)',
     [('interval.py', 'sample'), ('interval.py', 'state_at')], []),
    ('event location (root finding on single nodes)', [('_zeros_py.py', 'brentq')], []),
]


def case_params(sets, nonlinear):
    if isinstance(sets, str):
        return load_params(sets, [])
    return load_params(NONLINEAR if nonlinear else DEFAULT_CASE, sets)


def main():
    print('| case | nodes | frequencies | events | intervals | set-up [s] | run [s] '
          '| simulated [s] | real-time factor | A_pl [m^2] |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for name, sets, events in CASES:
        nonlinear = events == NONLINEAR
        params = case_params(sets, nonlinear)
        t0 = time.perf_counter()
        sim = Simulation(params)
        t1 = time.perf_counter()
        times = [] if nonlinear else np.linspace(0.0, sim.track.duration, events + 2)[1:-1]
        res = sim.run(restarts=times)
        t2 = time.perf_counter()
        wall = t2 - t0
        n_events = len(sim.events) if nonlinear else events
        print(f'| {name} | {sim.track.M} | {sim.track.grid.n} | {n_events} '
              f'| {len(res.restarts) + 1} | {t1 - t0:.2f} | {t2 - t1:.2f} | {res.t[-1]:.3f} '
              f'| {res.t[-1] / wall:.3f} | {np.trapezoid(sim.w_pl, sim.track.x):.3e} |',
              flush=True)
    profile(CASES[-1][0], case_params(CASES[-1][1], True))


def profile(name, params):
    """Where the time of one run goes, from cProfile's cumulative times."""
    profiler = cProfile.Profile()
    t0 = time.perf_counter()
    profiler.enable()
    Simulation(params).run()
    profiler.disable()
    total = time.perf_counter() - t0
    cumulative = {}
    for (path, _, function), row in pstats.Stats(profiler).stats.items():
        key = (path.rsplit('/', 1)[-1], function)
        cumulative[key] = cumulative.get(key, 0.0) + row[3]
    print(f'\n{name}, under cProfile ({total:.2f} s, set-up included):\n')
    print('| part | time [s] |')
    print('| --- | ---: |')
    counted = 0.0
    for part, plus, minus in PARTS:
        seconds = (sum(cumulative.get(f, 0.0) for f in plus)
                   - sum(cumulative.get(f, 0.0) for f in minus))
        counted += seconds
        print(f'| {part} | {seconds:.2f} |')
    print(f'| the rest (set-up, event scan, switching, bookkeeping) | {total - counted:.2f} |')


if __name__ == '__main__':
    main()
