"""Timings of the linear core: case, wall time, intervals, real-time factor.

Run with ``make bench``. Real-time factor = simulated seconds per wall second.
"""
import time

import numpy as np

from transrad_ros.cli.fig7 import DEFAULT_CASE
from transrad_ros.config import load_params
from transrad_ros.core.solver import Simulation

CASES = [
    ('homogeneous track, 20 m, 1000 Hz', ['transition.p=1.0', 'transition.x_tc=10.0',
                                          'domain.L=20.0'], 0),
    ('Fig. 7 case, 50 m, 500 Hz', ['numerics.f_max=500.0'], 0),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 0),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 10),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 100),
]


def main():
    print('| case | nodes | frequencies | intervals | set-up [s] | run [s] | simulated [s] '
          '| real-time factor |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for name, sets, events in CASES:
        params = load_params(DEFAULT_CASE, sets)
        t0 = time.perf_counter()
        sim = Simulation(params)
        t1 = time.perf_counter()
        times = np.linspace(0.0, sim.track.duration, events + 2)[1:-1]
        res = sim.run(restarts=times)
        t2 = time.perf_counter()
        wall = t2 - t0
        print(f'| {name} | {sim.track.M} | {sim.track.grid.n} | {events + 1} | {t1 - t0:.2f} '
              f'| {t2 - t1:.2f} | {res.t[-1]:.3f} | {res.t[-1] / wall:.3f} |')


if __name__ == '__main__':
    main()
