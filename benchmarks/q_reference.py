"""The presets under both elastic limits: ``python benchmarks/q_reference.py``.

For each train preset (config/train_*.yaml, at its shipped resolution), with
``foundation.q_reference`` train and axle: u_el, the train's peak steady-state settlement on
the soft side over it, and the first passage's A_pl and yielded extent, or the refusal.
Prints the Markdown table of docs/trains.md.
"""

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.solvers.events import PlasticAtBoundary
from transrad_ros.core.solvers.factory import make_solver

PRESETS = ['train_single_axle.yaml', 'train_bogie.yaml', 'train_car.yaml',
           'train_passenger.yaml']


def main():
    """Print the table."""
    print('| preset | q_reference | u_el [mm] | u_steady / u_el | A_pl [m^2] | yielded [m] |')
    print('| --- | --- | ---: | ---: | ---: | --- |')
    for name in PRESETS:
        for reference in ('train', 'axle'):
            params = load_params(shipped_config(name), [f'foundation.q_reference={reference}'])
            sim = make_solver(params)
            tr = sim.track
            cells = [name, reference, f'{tr.u_el * 1e3:.4f}', f'{tr.u_steady / tr.u_el:.3f}']
            try:
                sim.run()
                x = tr.x[sim.w_pl < 0]
                cells += [f'{sim.w_pl.sum() * tr.dx:.4e}',
                          f'{x.min():.2f}-{x.max():.2f}' if x.size else 'none']
            except PlasticAtBoundary as refused:
                cells += ['refused', str(refused).split(',')[0]]
            print('| ' + ' | '.join(cells) + ' |', flush=True)


if __name__ == '__main__':
    main()
