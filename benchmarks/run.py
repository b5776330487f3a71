"""Timings of the solver: case, wall time, events, intervals, real-time factor.

Run with ``make bench``. Real-time factor = simulated seconds per wall second.
"""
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
    ('soft-to-stiff, nonlinear, dx 0.1 m, 500 Hz', ['numerics.f_max=500.0'], NONLINEAR),
    ('soft-to-stiff, nonlinear, dx 0.2 m, 1000 Hz', ['domain.dx=0.2', 'numerics.f_max=1000.0'],
     NONLINEAR),
    ('soft-to-stiff, nonlinear, dx 0.1 m, 2000 Hz', [], NONLINEAR),
]


def main():
    print('| case | nodes | frequencies | events | intervals | set-up [s] | run [s] '
          '| simulated [s] | real-time factor | A_pl [m^2] |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for name, sets, events in CASES:
        nonlinear = events == NONLINEAR
        params = load_params(NONLINEAR if nonlinear else DEFAULT_CASE, sets)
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


if __name__ == '__main__':
    main()
