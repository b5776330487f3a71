"""A_pl of train cases nobody tuned for: the stepping solver and Newmark side by side.

Run with ``python benchmarks/trains_crosscheck.py`` (about 2 min on 2 cores). Each case is a
preset with one thing changed, at dx 0.1 m and 1000 Hz with the hat load, which the Newmark
check (core/reference/newmark.py, dt 1e-5 s) shares between two nodes as well. Prints a
Markdown table (docs/trains.md, *Checks*): A_pl by each, their difference, the stepping
solver's events and where each yielded; a refusal in one line where the stepping solver
refuses the case, and what Newmark finds there.
"""
import time

import numpy as np

from convergence import yielded
from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.reference import newmark
from transrad_ros.core.solvers.events import PlasticAtBoundary
from transrad_ros.core.solvers.stepping import Stepping

GRID = ['domain.dx=0.1', 'numerics.f_max=1000', 'numerics.load=hat']
CAR = 'train.axle_offsets=[0.0, 2.5, 17.5, 20.0]'
CASES = [('the car, Fig. 9 reversed (stiff to soft), L 90 m', 'stiff_to_soft.yaml',
          [CAR, 'domain.L=90']),
         ('the car, 0.8 c_min', 'train_car.yaml', ['load.speed=0.8']),
         ('the car, 0.6 c_min', 'train_car.yaml', ['load.speed=0.6']),
         ('the car, zeta 0.1', 'train_car.yaml', ['foundation.zeta=0.1']),
         ('the car, q 1.02', 'train_car.yaml', ['foundation.q=1.02']),
         ('the car, axles of 100, 100, 60, 60 kN', 'train_car.yaml',
          ['train.axle_loads=[100e3, 100e3, 60e3, 60e3]']),
         ('the car, l_t 3 m, p 3', 'train_car.yaml', ['transition.l_t=3.0', 'transition.p=3.0']),
         ('the car, the axle\'s u_el', 'train_car.yaml', ['foundation.q_reference=axle']),
         ('two axles 1.8 m apart, 120 kN', 'soft_to_stiff.yaml',
          ['train.axle_offsets=[0.0, 1.8]', 'load.F0=120e3'])]
DT = 1e-5                   # [s] of the Newmark check


def main():
    print('| case | stepping A_pl [m^2] | Newmark | stepping / Newmark - 1 | events '
          '| yielded, stepping [m] | Newmark [m] | wall stepping / Newmark [s] |')
    print('| --- | ---: | ---: | ---: | ---: | --- | --- | ---: |')
    for name, config, sets in CASES:
        params = load_params(shipped_config(config), GRID + sets)
        t0 = time.perf_counter()
        sim = Stepping(params)
        try:
            sim.run()
            refused = None
        except PlasticAtBoundary as error:
            refused = error
        wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        check = newmark.passage(params, DT, x_end=params.domain.L + params.train.axle_offsets[-1]
                                + 10.0)
        walls = f'{wall:.1f} / {time.perf_counter() - t0:.1f}'
        ref, where = check.A_pl, yielded(check.x, check.w_pl)
        if refused is not None:
            print(f'| {name} | refused: {refused} | {ref:.4e} | | | | {where} | {walls} |')
            continue
        area = np.trapezoid(sim.w_pl, sim.track.x)
        print(f'| {name} | {area:.4e} | {ref:.4e} | {area / ref - 1:+.2e} | {len(sim.events)} '
              f'| {yielded(sim.track.x, sim.w_pl)} | {where} | {walls} |', flush=True)


if __name__ == '__main__':
    main()
