"""A_pl of cases nobody tuned for: superposition, sequential and Newmark side by side.

Run with ``python benchmarks/crosscheck.py`` (about 6 min on 2 cores). Each case is
config/soft_to_stiff.yaml (Fig. 8) with one parameter changed, at dx 0.1 m and 2000 Hz with
the hat load, which the Newmark check shares between two nodes as well (core/newmark.py, dt
1e-5 s; its own step error is 0.09 % of A_pl in Fig. 8, docs/superposition.md). Prints a
Markdown table: A_pl by each method, the two Laplace methods' departures from Newmark, the
events and where the foundation yielded.
"""
import time

import numpy as np

from convergence import yielded
from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.reference import newmark
from transrad_ros.core.model.params import ParameterError
from transrad_ros.core.solvers.sequential import Simulation
from transrad_ros.core.solvers.superposition import Superposition
from transrad_ros.core.linear.track import Track

GRID = ['domain.dx=0.1', 'numerics.f_max=2000.0', 'numerics.load=hat']
CASES = [('Fig. 8', []), ('0.9 c_min', ['load.speed=0.9']), ('1.0 c_min', ['load.speed=1.0']),
         ('1.1 c_min', ['load.speed=1.1']), ('p 2', ['transition.p=2.0']),
         ('p 10', ['transition.p=10.0']), ('l_t 2 m', ['transition.l_t=2.0']),
         ('zeta 0.10', ['foundation.zeta=0.1']), ('q 1.05', ['foundation.q=1.05']),
         ('q 1.3', ['foundation.q=1.3']), ('F0 100 kN', ['load.F0=100e3']),
         ('k_B = k_A (no hardening)', ['foundation.k_B=83.33e6'])]
DT = 1e-5                   # [s] of the Newmark check


def main():
    print('| case | superposition A_pl [m^2] | sequential | Newmark | superposition - Newmark '
          '| sequential - Newmark | events (sup, seq) | yielded, superposition [m] '
          '| Newmark [m] | wall sup / seq / Newmark [s] |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | --- | ---: |')
    for name, sets in CASES:
        try:
            params = load_params(shipped_config('soft_to_stiff.yaml'), GRID + sets)
        except ParameterError as error:
            print(f'| {name} | refused: {error} |')
            continue
        track = Track(params)
        areas, events, walls = [], [], []
        for method in (Superposition, Simulation):
            t0 = time.perf_counter()
            res = method(params, track=track).run()
            walls.append(time.perf_counter() - t0)
            areas.append(np.trapezoid(res.w_pl, res.x))
            events.append(len(res.events))
            if method is Superposition:
                where = yielded(res.x, res.w_pl)
        t0 = time.perf_counter()
        check = newmark.passage(params, DT)
        walls.append(time.perf_counter() - t0)
        ref = check.A_pl
        rel = [f'{(a / ref - 1) * 100:+.2f} %' if ref else '-' for a in areas]
        print(f'| {name} | {areas[0]:.4e} | {areas[1]:.4e} | {ref:.4e} | {rel[0]} | {rel[1]} '
              f'| {events[0]}, {events[1]} | {where} | {yielded(check.x, check.w_pl)} '
              f'| {walls[0]:.1f} / {walls[1]:.1f} / {walls[2]:.1f} |', flush=True)


if __name__ == '__main__':
    main()
