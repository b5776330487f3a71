"""A_pl of the soft-to-stiff cases as dx, f_max and the step are refined.

Run with ``make convergence`` (every case, by superposition and Newmark) or ``python
benchmarks/convergence.py [--case CASE ...] [--method METHOD ...] [--fine]``, METHOD one of
superposition, sequential and newmark (default: all three). The cases are
config/soft_to_stiff.yaml as it is (``fig8``, the default), with ``foundation.zeta=0.2``
(``zeta0.2``) and with ``load.speed=1.05`` (``supercritical``). Per case it prints Markdown
tables: each method and load model over dx and f_max, A_pl extrapolated in dx where three
halved grids at one f_max are monotone, the Newmark check (core/newmark.py, the load shared
between two nodes as the hat load) at dx 0.1 to 0.0125 m and two steps, and for ``fig8``
the superposition method's step h = dt / numerics.substeps. ``--fine`` adds the
superposition method at dx 0.025 m and 2000 Hz (10-14 GB and 1.5-3 min a run; more than
23 GB at 1.05 c_min). Resolutions the track refuses (the stencil or the load's passing
frequency, see core/track.py) are reported as such, and passages killed for memory.

Run time on a shared 2-core machine, per case: superposition about 6 min for fig8 and
zeta0.2 and 20 min for supercritical (``--fine``: 5 more for zeta0.2); Newmark about 2 min;
sequential about 10 min for fig8, 7 for zeta0.2 and over 30 for supercritical (not measured
whole: 27 s at dx 0.1 m and 2000 Hz, minutes at dx 0.05 m). ``make convergence`` takes
about 40 min.
"""
import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.reference import newmark
from transrad_ros.core.model.params import ParameterError
from transrad_ros.core.solvers.factory import make_solver

CASES = {'fig8': [], 'zeta0.2': ['foundation.zeta=0.2'], 'supercritical': ['load.speed=1.05']}
RUNS = [(0.1, 500.0), (0.1, 1000.0), (0.1, 2000.0), (0.1, 4000.0),
        (0.05, 1000.0), (0.05, 2000.0), (0.05, 4000.0), (0.04, 1000.0)]
FINE = [(0.025, 2000.0)]
NEWMARK = [(dx, dt) for dx in (0.1, 0.05, 0.04, 0.025, 0.0125) for dt in (1e-5, 5e-6)]


def yielded(x, w_pl):
    """Return the extent [m] of the plastically deformed nodes, as text."""
    x = x[w_pl < 0.0]
    return f'{x.min():.2f}-{x.max():.2f}' if x.size else '-'


def passage(sets):
    """Run a passage with ``sets``: A_pl [m^2], the events and the yielded extent."""
    sim = make_solver(load_params(shipped_config('soft_to_stiff.yaml'), sets))
    sim.run()
    return np.trapezoid(sim.w_pl, sim.track.x), len(sim.events), yielded(sim.track.x, sim.w_pl)


def row(label, sets):
    """Print the row of a passage with ``sets`` and return A_pl [m^2] (None: refused).

    Each passage runs in a process of its own, which returns its memory (about 10 GB at
    dx 0.025 m) before the next one starts; one the system kills for memory is reported.
    """
    t0 = time.perf_counter()
    try:
        with ProcessPoolExecutor(1) as pool:
            area, events, extent = pool.submit(passage, sets).result()
    except ParameterError as error:
        print(f'| {label} | refused: {str(error)[:60]}... | | | |')
        return None
    except BrokenProcessPool:
        print(f'| {label} | killed (out of memory) | | | |', flush=True)
        return None
    print(f'| {label} | {area:.5e} | {events} | {extent} | {time.perf_counter() - t0:.1f} |',
          flush=True)
    return area


def extrapolated(areas):
    """Richardson's limit of A_pl on dx, dx/2, dx/4 with the observed order, or None.

    None where the sequence is not monotone with shrinking differences (no order to use).
    Returns (limit, order).
    """
    d1, d2 = areas[1] - areas[0], areas[2] - areas[1]
    if d1 * d2 <= 0.0 or abs(d2) >= abs(d1):
        return None
    ratio = d1 / d2
    return areas[2] + d2 / (ratio - 1.0), np.log2(ratio)


def print_extrapolations(results):
    """Print the dx extrapolation of every sequence {label: {dx: A_pl}} on halved grids."""
    lines = []
    for label, by_dx in results.items():
        for dx in sorted(by_dx, reverse=True):
            dxs = [dx, dx / 2, dx / 4]
            if not all(d in by_dx for d in dxs):
                continue
            limit = extrapolated([by_dx[dx] for dx in dxs])
            text = ('not monotone' if limit is None
                    else f'{limit[0]:.5e} (order {limit[1]:.1f})')
            lines.append(f'| {label} | {", ".join(f"{dx:g}" for dx in dxs)} '
                         f'| {text} |')
    if lines:
        print('\n| extrapolation in dx: method, load, f_max [Hz] | dx [m] | A_pl limit [m^2] |')
        print('| --- | --- | ---: |')
        print('\n'.join(lines))


def newmark_rows(case):
    """Print the Newmark check's A_pl over dx and dt; return {dx: A_pl at the smallest dt}."""
    print('\n| Newmark (hat-shared load): dx [m], dt [s] | A_pl [m^2] | switches | yielded [m] '
          '| wall [s] |')
    print('| --- | ---: | ---: | --- | ---: |')
    finest = {}
    for dx, dt in NEWMARK:
        t0 = time.perf_counter()
        run = newmark.passage(load_params(shipped_config('soft_to_stiff.yaml'),
                                          CASES[case] + [f'domain.dx={dx}']), dt)
        print(f'| {dx}, {dt:g} | {run.A_pl:.5e} | {run.switches} | {yielded(run.x, run.w_pl)} '
              f'| {time.perf_counter() - t0:.1f} |', flush=True)
        finest[dx] = run.A_pl
    return finest


def main():
    """Print the tables of every case asked for."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--case', choices=tuple(CASES), action='append')
    ap.add_argument('--method', choices=('superposition', 'sequential', 'newmark'),
                    action='append')
    ap.add_argument('--fine', action='store_true', help='add dx 0.025 m (superposition)')
    args = ap.parse_args()
    methods = args.method or ['superposition', 'sequential', 'newmark']
    for case in args.case or ['fig8']:
        print(f'\n### {case}: config/soft_to_stiff.yaml {" ".join(CASES[case])}')
        laplace = [m for m in methods if m != 'newmark']
        if laplace:
            print('\n| method, load, dx [m], f_max [Hz] | A_pl [m^2] | events | yielded [m] '
                  '| wall [s] |')
            print('| --- | ---: | ---: | --- | ---: |')
        results = {}
        for method in laplace:
            runs = RUNS + (FINE if args.fine and method == 'superposition' else [])
            for load in ('impulse', 'hat', 'cubic'):
                for dx, f_max in runs:
                    area = row(f'{method}, {load}, {dx}, {f_max:g}',
                               CASES[case] + [f'domain.dx={dx}', f'numerics.f_max={f_max}',
                                              f'numerics.load={load}',
                                              f'numerics.method={method}'])
                    if area is not None:
                        results.setdefault(f'{method}, {load}, {f_max:g}', {})[dx] = area
        print_extrapolations(results)
        if 'newmark' in methods:
            finest = newmark_rows(case)
            print_extrapolations({f'Newmark, dt {NEWMARK[-1][1]:g} s': finest})
        if case == 'fig8' and 'superposition' in methods:
            print('\n| superposition, hat load, dx 0.1 m, 2000 Hz: substeps | A_pl [m^2] '
                  '| events | yielded [m] | wall [s] |')
            print('| --- | ---: | ---: | --- | ---: |')
            for substeps in (1, 2, 4, 8):
                row(f'{substeps}', ['numerics.load=hat', f'numerics.substeps={substeps}',
                                    'numerics.method=superposition'])


if __name__ == '__main__':
    main()
