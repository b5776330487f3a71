"""Timing of the four-axle car over many passages (issue 11): passages per second.

``trains()`` runs the car of ``config/train_car.yaml`` over ``PASSAGES`` passages, each
over the foundation the last one left (as ``study.run_settlement`` does), by the
superposition solver, and prints a Markdown table: the set-up (the track, its Green's
function columns and the first candidate set's factors, the first passage's constructor)
apart from the passages' own time (constructor and run), per passage and extrapolated to
the issue's 100 passages. Called at the end of ``benchmarks/run.py`` (``make bench``).
"""
import time

import numpy as np

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.solvers.factory import make_solver
from transrad_ros.core.linear.track import Track

PASSAGES = 3
# the Fig. 8 car at l_t 2 m and 500 Hz: at the study's 2000 Hz a passage takes 1-2 min and
# the zone outgrows the memory by the second (docs/trains.md); at zeta 0.20 the car yields
# at x = 0 (PlasticAtBoundary)
CASES = [('four-axle car, Fig. 8, l_t 2 m, dx 0.1 m, 500 Hz',
          ['transition.l_t=2.0', 'numerics.f_max=500.0'])]


def trains():
    """Time the car over PASSAGES passages; print set-up, per passage, passages per second."""
    print('\n| case | passages | set-up [s] | per passage [s] | passages per second '
          '| 100 passages [min] | Y (first, last) | A_pl after 1, last [m^2] |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | --- | --- |')
    for name, sets in CASES:
        params = load_params(shipped_config('train_car.yaml'), sets)
        t0 = time.perf_counter()
        track = Track(params)
        sim = make_solver(params, track=track)
        setup = time.perf_counter() - t0
        walls, areas, zones = [], [], []
        for n in range(PASSAGES):
            t0 = time.perf_counter()
            if n:
                sim = make_solver(params, track=track, foundation=sim.foundation)
            sim.run()
            walls.append(time.perf_counter() - t0)
            areas.append(np.trapezoid(sim.w_pl, track.x))
            zones.append(sim.zone.nodes.size)
        per = sum(walls) / PASSAGES
        print(f'| {name} | {PASSAGES} | {setup:.1f} | {per:.2f} | {1.0 / per:.3f} '
              f'| {100 * per / 60:.1f} | {zones[0]}, {zones[-1]} '
              f'| {areas[0]:.4e}, {areas[-1]:.4e} |', flush=True)


if __name__ == '__main__':
    trains()
