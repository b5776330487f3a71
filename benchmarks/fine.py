"""A_pl of a single-axle case by the stepping solver, down to grids superposition cannot reach.

Run with ``python benchmarks/fine.py [--set NAME=VALUE ...] [--dx DX ...]`` (about a minute;
dx 0.003125 m takes 14 GB). The case is config/soft_to_stiff.yaml at 1000 Hz with the
``--set`` overrides, by default Fig. 12's p 8 at 1.05 c_min (docs/convergence.md, *Not every
case meets 0.5 %*). Per dx it prints A_pl with the hat load (the model Newmark steps) and
with the impulses (the default), and the wall time of each run.
"""
import argparse
import time

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.solvers.stepping import Stepping
from transrad_ros.core.solvers.threads import one_blas_thread

CASE = ['transition.p=8', 'load.speed=1.05']
GRIDS = [0.1, 0.05, 0.04, 0.025, 0.0125, 0.00625, 0.003125]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--set', action='append', dest='sets', help='NAME=VALUE (default: '
                    + ' '.join(CASE) + ')')
    ap.add_argument('--dx', type=float, action='append', help='grids [m] (default: '
                    + ', '.join(f'{dx:g}' for dx in GRIDS) + ')')
    args = ap.parse_args()
    sets = args.sets or CASE
    print(f'\nA_pl [m^2] by stepping at 1000 Hz, {" ".join(sets)}:\n')
    print('| dx [m] | hat load | impulses |')
    print('| ---: | ---: | ---: |')
    with one_blas_thread():
        for dx in args.dx or GRIDS:
            cells = []
            for load in ('hat', 'impulse'):
                params = load_params(shipped_config('soft_to_stiff.yaml'), [
                    *sets, f'domain.dx={dx}', 'numerics.f_max=1000',
                    f'numerics.load={load}', 'numerics.method=stepping'])
                start = time.perf_counter()
                solver = Stepping(params)
                solver.run()
                cells.append(f'{solver.w_pl.sum() * dx:.5e} ({time.perf_counter() - start:.0f} s)')
            print(f'| {dx:g} | ' + ' | '.join(cells) + ' |', flush=True)


if __name__ == '__main__':
    main()
