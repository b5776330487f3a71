"""A_pl of the soft-to-stiff case (Fig. 8) as dx, f_max and the step are refined.

Run with ``make convergence`` (``--method superposition`` or ``sequential`` for one method
only); prints Markdown tables: each load model and method over dx and f_max, then the
superposition method's step h = dt / numerics.substeps. Resolutions the track refuses (the
stencil or the load's passing frequency, see core/track.py) are reported as such.
"""
import argparse
import time

import numpy as np

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.params import ParameterError
from transrad_ros.core.method import simulation

RUNS = [(0.1, 500.0), (0.1, 1000.0), (0.1, 2000.0), (0.1, 4000.0),
        (0.05, 1000.0), (0.05, 2000.0), (0.05, 4000.0)]


def row(label, sets):
    t0 = time.perf_counter()
    try:
        sim = simulation(load_params(shipped_config('soft_to_stiff.yaml'), sets))
    except ParameterError as error:
        print(f'| {label} | refused: {str(error)[:60]}... | | |')
        return
    sim.run()
    area = np.trapezoid(sim.w_pl, sim.track.x)
    print(f'| {label} | {area:.5e} | {len(sim.events)} | {time.perf_counter() - t0:.1f} |',
          flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--method', choices=('sequential', 'superposition'), action='append')
    methods = ap.parse_args().method or ['superposition', 'sequential']
    print('| method, load, dx [m], f_max [Hz] | A_pl [m^2] | events | wall [s] |')
    print('| --- | ---: | ---: | ---: |')
    for method in methods:
        for load in ('impulse', 'hat', 'cubic'):
            for dx, f_max in RUNS:
                row(f'{method}, {load}, {dx}, {f_max:g}',
                    [f'domain.dx={dx}', f'numerics.f_max={f_max}', f'numerics.load={load}',
                     f'numerics.method={method}'])
    if 'superposition' in methods:
        print('\n| superposition, hat load, dx 0.1 m, 2000 Hz: substeps | A_pl [m^2] | events '
              '| wall [s] |')
        print('| --- | ---: | ---: | ---: |')
        for substeps in (1, 2, 4, 8):
            row(f'{substeps}', ['numerics.load=hat', f'numerics.substeps={substeps}',
                                'numerics.method=superposition'])


if __name__ == '__main__':
    main()
