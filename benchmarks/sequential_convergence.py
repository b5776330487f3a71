"""The sequential and the superposition method side by side over (dx, f_max).

Run with ``.venv/bin/python benchmarks/sequential_convergence.py [--case CASE ...]`` (about
an hour on a shared 2-core machine; each point is kept in ``out/sequential_convergence.json``
and not run again, ``--again`` runs every point anew). It prints docs/convergence.md's table
*The sequential method over (dx, f_max)*: A_pl and its error against the converged value,
the events and the wall time, per case and method. The cases are benchmarks/convergence.py's
(Fig. 8, zeta 0.20, 1.05 c_min) and Fig. 8 with ``transition.l_t=2.0``. f_max 0 is the
method's own (``Params.band_limit``), and the sequential method's own load is the cubic
kernel (``Params.load_model``); 'superposition-cubic' is the superposition method with that
load, the reference on the sequential method's grid. The converged values are Newmark's
(core/reference/newmark.py: no frequency band) refined to dx 0.00625 m for the first three
(docs/convergence.md) and to dx 0.0125 m for l_t 2 m.
"""
import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from convergence import CASES, passage

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.model.params import ParameterError

CASES = dict(CASES, lt2=['transition.l_t=2.0'])
CONVERGED = {'fig8': -7.558e-5, 'zeta0.2': -1.2652e-5, 'supercritical': -3.057e-4,
             'lt2': -4.913e-5}
POINTS = {'sequential': [(0.1, 1000.0), (0.1, 2000.0), (0.1, 0.0), (0.04, 1000.0),
                         (0.04, 2000.0), (0.04, 0.0)],
          'superposition': [(0.1, 1000.0), (0.04, 1000.0)],
          'superposition-cubic': [(0.1, 1000.0), (0.04, 1000.0)]}
MORE = {'fig8': [(0.04, 4000.0)], 'supercritical': [(0.04, 3000.0)]}    # sequential
STORE = Path('out/sequential_convergence.json')


def settings(case, method, dx, f_max):
    """Return a point's --set list: 'superposition-cubic' is superposition with that load."""
    load = ['numerics.load=cubic'] if method.endswith('-cubic') else []
    return CASES[case] + load + [f"numerics.method={method.removesuffix('-cubic')}",
                                 f'domain.dx={dx}', f'numerics.f_max={f_max}']


def band_limit(case, method, dx, f_max):
    """Return the f_max [Hz] a point runs at (f_max 0: the method's own)."""
    sets = settings(case, method, dx, f_max)
    return load_params(shipped_config('soft_to_stiff.yaml'), sets).band_limit()


def point(case, method, dx, f_max):
    """Run one point in a process of its own; return its record (or the reason it failed)."""
    sets = settings(case, method, dx, f_max)
    band = band_limit(case, method, dx, f_max)
    t0 = time.perf_counter()
    try:
        with ProcessPoolExecutor(1) as pool:
            area, events, extent = pool.submit(passage, sets).result()
    except ParameterError as error:
        return {'refused': str(error)}
    except BrokenProcessPool:
        return {'refused': 'killed (out of memory)'}
    return {'A_pl': area, 'events': events, 'yielded': extent, 'f_max': band,
            'wall': time.perf_counter() - t0}


def table(results):
    """Print the Markdown table of every stored point.

    Each A_pl's error is given against the converged value and against the superposition
    method on the same grid at 1000 Hz with the same load (the same discrete model,
    converged in f_max there): the cubic kernel for the sequential method's own load.
    """
    print('| case | method | dx [m] | f_max [Hz] | A_pl [m^2] | error | on its grid | events '
          '| wall [s] |')
    print('| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for key, rec in sorted(results.items(), key=lambda kv: order(kv[0])):
        case, method, dx, f_max = key.split('|')
        band = f"{rec.get('f_max', float(f_max)):g}" + (' (own)' if float(f_max) == 0 else '')
        if 'refused' in rec:
            print(f'| {case} | {method} | {dx} | {band} | refused: {rec["refused"][:50]} '
                  '| | | | |')
            continue
        same = 'superposition-cubic' if method == 'sequential' else method
        grid = results.get(f'{case}|{same}|{dx}|1000', {}).get('A_pl')
        on_grid = '' if grid is None else f"{100 * (rec['A_pl'] / grid - 1):+.2f} %"
        print(f"| {case} | {method} | {dx} | {band} | {rec['A_pl']:.5e} "
              f"| {100 * (rec['A_pl'] / CONVERGED[case] - 1):+.2f} % | {on_grid} "
              f"| {rec['events']} | {rec['wall']:.0f} |")


def order(key):
    """Sort key of a point: case, method, dx falling, f_max rising (the own last)."""
    case, method, dx, f_max = key.split('|')
    return (list(CASES).index(case), method, -float(dx), float(f_max) or float('inf'))


def main():
    """Run the points not yet stored and print the table."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--case', choices=tuple(CASES), action='append')
    ap.add_argument('--again', action='store_true', help='run the stored points again')
    ap.add_argument('--store', type=Path, default=STORE, help=f'the points (default {STORE})')
    args = ap.parse_args()
    store = args.store
    results = {} if args.again or not store.exists() else json.loads(store.read_text())
    store.parent.mkdir(parents=True, exist_ok=True)
    for case in args.case or list(CASES):
        for method, points in POINTS.items():
            extra = MORE.get(case, []) if method == 'sequential' else []
            for dx, f_max in points + extra:
                key = f'{case}|{method}|{dx:g}|{f_max:g}'
                own = band_limit(case, method, dx, f_max)
                same = f'{case}|{method}|{dx:g}|{own:g}'
                if key not in results and same in results:      # the own f_max is a point
                    results[key] = results[same]
                if key not in results:
                    results[key] = point(case, method, dx, f_max)
                    store.write_text(json.dumps(results, indent=1))
                    print(key, results[key], flush=True)
    table(results)


if __name__ == '__main__':
    main()
