"""A_pl of the soft-to-stiff case (Fig. 8) as dx and f_max are refined, for each load model.

Run with ``.venv/bin/python benchmarks/convergence.py``; prints a Markdown table. Resolutions
the track refuses (the stencil or the load's passing frequency, see core/track.py) are
reported as such.
"""
import time

import numpy as np

from transrad_ros.config import load_params
from transrad_ros.core.params import ParameterError
from transrad_ros.core.solver import Simulation

RUNS = [(0.1, 500.0), (0.1, 1000.0), (0.1, 2000.0), (0.1, 4000.0),
        (0.05, 1000.0), (0.05, 2000.0), (0.05, 4000.0)]


def main():
    print('| load | dx [m] | f_max [Hz] | A_pl [m^2] | events | wall [s] |')
    print('| --- | ---: | ---: | ---: | ---: | ---: |')
    for load in ('impulse', 'hat', 'cubic'):
        for dx, f_max in RUNS:
            sets = [f'domain.dx={dx}', f'numerics.f_max={f_max}', f'numerics.load={load}']
            t0 = time.perf_counter()
            try:
                sim = Simulation(load_params('config/soft_to_stiff.yaml', sets))
            except ParameterError as error:
                print(f'| {load} | {dx} | {f_max:g} | refused: {str(error)[:60]}... | | |')
                continue
            sim.run()
            area = np.trapezoid(sim.w_pl, sim.track.x)
            print(f'| {load} | {dx} | {f_max:g} | {area:.4e} | {len(sim.events)} '
                  f'| {time.perf_counter() - t0:.1f} |', flush=True)


if __name__ == '__main__':
    main()
