"""A_pl of the car and the passenger train against dx: the stepping solver and Newmark.

``python benchmarks/trains_convergence.py [car|passenger ...]`` prints one Markdown table per
train (docs/trains.md): A_pl by ``numerics.method=stepping`` with the shipped impulse load
and with the hat load, and by the Newmark reference (core/reference/newmark.py: the hat
load, sponges, switches after each step) on the same grid at dt 5e-6 s, at f_max 1000 Hz
and, at the shipped dx and at 0.005 m, 2000 Hz; down to dx 0.003125 m (the car's A_pl settles
there). u_el from each train's own steady state (the presets).
"""
import sys
import time

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.reference import newmark
from transrad_ros.core.solvers.factory import make_solver

PRESETS = {'car': 'train_car.yaml', 'passenger': 'train_passenger.yaml'}
GRID = [(0.1, 1000.0), (0.05, 1000.0), (0.04, 1000.0), (0.04, 2000.0), (0.025, 1000.0),
        (0.02, 1000.0), (0.0125, 1000.0), (0.01, 1000.0), (0.008, 1000.0), (0.00625, 1000.0),
        (0.005, 1000.0), (0.005, 2000.0), (0.004, 1000.0), (0.003125, 1000.0)]
NEWMARK_DT = 5e-6
NEWMARK_AT = {'car': (0.1, 0.05, 0.04, 0.025, 0.02, 0.0125, 0.005),    # minutes a run
              'passenger': (0.1, 0.05, 0.04, 0.025)}


def plastic_area(params) -> tuple[float, float]:
    """A_pl [m^2] of the case by its solver, and the run's seconds."""
    t0 = time.perf_counter()
    sim = make_solver(params)
    sim.run()
    return float(sim.w_pl.sum() * sim.track.dx), time.perf_counter() - t0


def table(train: str) -> None:
    """Print the convergence table of one preset."""
    print(f'\n{train} (config/{PRESETS[train]})\n')
    print('| dx [m] | f_max [Hz] | stepping, impulse [m^2] | s | stepping, hat [m^2] '
          '| Newmark, hat [m^2] | s | stepping / Newmark - 1 |')
    print('| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for dx, f_max in GRID:
        sets = [f'domain.dx={dx}', f'numerics.f_max={f_max}']
        base = load_params(shipped_config(PRESETS[train]), sets)
        impulse, wall = plastic_area(base)
        hat_params = load_params(shipped_config(PRESETS[train]), sets + ['numerics.load=hat'])
        hat, _ = plastic_area(hat_params)
        cells = [f'{dx:g}', f'{f_max:g}', f'{impulse:.5e}', f'{wall:.0f}', f'{hat:.5e}']
        if dx in NEWMARK_AT[train] and f_max == 1000.0:
            t0 = time.perf_counter()
            ref = newmark.plastic_area(hat_params, NEWMARK_DT,
                                       x_end=base.domain.L + base.train.axle_offsets[-1] + 10.0)
            cells += [f'{ref:.5e}', f'{time.perf_counter() - t0:.0f}', f'{hat / ref - 1:+.2e}']
        else:
            cells += ['', '', '']
        print('| ' + ' | '.join(cells) + ' |', flush=True)


if __name__ == '__main__':
    for name in sys.argv[1:] or list(PRESETS):
        table(name)
