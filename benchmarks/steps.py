"""A_pl of the single-axle cases by the stepping solver over its step, beside superposition.

Run with ``python benchmarks/steps.py [--dx 0.04]`` (about a minute on 2 cores). The cases
are benchmarks/convergence.py's: config/soft_to_stiff.yaml as it is (Fig. 8), with
``foundation.zeta=0.2`` and with ``load.speed=1.05``, at 1000 Hz and the given dx (the node's
grid by default). It prints A_pl and the wall time of each run (set-up included) by the
stepping solver at h = dt / numerics.substeps for 2 to 32 substeps and by superposition at
one step a sample, and each against the converged values of docs/convergence.md (Newmark
refined to dx 0.00625 m): the table behind the node's 4 steps a sample
(config/track_response.yaml).
"""
import argparse
import time

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.solvers.factory import make_solver
from transrad_ros.core.solvers.threads import one_blas_thread

CASES = {'Fig. 8': [], 'ζ 0.20': ['foundation.zeta=0.2'], '1.05 c_min': ['load.speed=1.05']}
CONVERGED = {'Fig. 8': -7.558e-5, 'ζ 0.20': -1.2652e-5, '1.05 c_min': -3.057e-4}
RUNS = [('stepping', s) for s in (2, 4, 8, 16, 32)] + [('superposition', 1)]


def a_pl(case: str, dx: float, method: str, substeps: int) -> tuple[float, float]:
    """(A_pl [m^2], wall time [s]) of one passage."""
    params = load_params(shipped_config('soft_to_stiff.yaml'), [
        f'domain.dx={dx}', 'numerics.f_max=1000', 'numerics.tail=10',
        f'numerics.method={method}', f'numerics.substeps={substeps}', *CASES[case]])
    start = time.perf_counter()
    solver = make_solver(params)
    solver.run()
    return float(solver.w_pl.sum() * dx), time.perf_counter() - start


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--dx', type=float, default=0.04)
    args = ap.parse_args()
    print(f'\nA_pl [m^2] at dx {args.dx:g} m, 1000 Hz (against the converged value; wall '
          'time):\n')
    print('| method, steps a sample | ' + ' | '.join(CASES) + ' |')
    print('| --- |' + ' ---: |' * len(CASES))
    with one_blas_thread():
        for method, substeps in RUNS:
            cells = []
            for case in CASES:
                value, wall = a_pl(case, args.dx, method, substeps)
                off = 100 * (value / CONVERGED[case] - 1)
                cells.append(f'{value:.6e} ({off:+.2f} %; {wall:.1f} s)')
            print(f'| {method}, {substeps} | ' + ' | '.join(cells) + ' |', flush=True)


if __name__ == '__main__':
    main()
