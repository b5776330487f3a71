"""Convergence of the linear solution in dx at fixed f_max: the tables of docs/convergence.md.

Run with ``.venv/bin/python benchmarks/linear_convergence.py`` (about 20 min on a shared
2-core machine); prints Markdown. e(x) is Eq. (75) at each node; a table entry is its
largest value.

- Homogeneous track (config/fig7.yaml with p = 1, L = 20 m): against the exact eigenfield,
  at nodes 2.5 m or more from the ends.
- Abrupt jump (Fig. 7): against the semi-analytical benchmark cut at the same f_max (the
  method's own error) and resolved to 8000 Hz (what a user gets), and the cut alone (the
  benchmark cut at f_max against the resolved one).

Resolutions the track refuses (core/track.py) are marked as such.
"""
import numpy as np

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.reference.benchmark import benchmark_for
from transrad_ros.core.model.eigenfield import Eigenfield
from transrad_ros.core.analysis.error import relative_error
from transrad_ros.core.model.params import ParameterError, scaled
from transrad_ros.core.solvers.sequential import Simulation

CASE = shipped_config('fig7.yaml')
DX = (0.2, 0.1, 0.05, 0.025)
F_MAX = (1000.0, 2000.0, 4000.0)
F_RESOLVED = 8000.0
HOMOGENEOUS = ['transition.p=1.0', 'domain.L=20.0', 'transition.x_tc=10.0']


def run(sets):
    """(params, result) of a case, or (None, reason) when the track refuses it."""
    try:
        params = load_params(CASE, sets)
        return params, Simulation(params).run()
    except ParameterError as error:
        return None, str(error)


def orders(dx, errors) -> str:
    """Observed orders between consecutive grids, where both ran."""
    out = []
    for (h0, e0), (h1, e1) in zip(zip(dx, errors), zip(dx[1:], errors[1:])):
        if e0 is not None and e1 is not None:
            out.append(f'{np.log(e0 / e1) / np.log(h0 / h1):.1f}')
    return ', '.join(out) or '-'


def table(title, columns, rows):
    """Print a Markdown table."""
    print(f'\n**{title}**\n')
    print('| ' + ' | '.join(columns) + ' |')
    print('| ' + ' | '.join('---:' for _ in columns) + ' |')
    for row in rows:
        print('| ' + ' | '.join(row) + ' |', flush=True)


def cell(e):
    """Format a table entry: the error, or that the track refused the resolution."""
    return 'refused' if e is None else f'{e:.2e}'


def homogeneous(load):
    """Print the homogeneous track's table for one load model."""
    rows = []
    for f_max in F_MAX:
        errors = []
        for dx in DX:
            params, res = run(HOMOGENEOUS + [f'domain.dx={dx}', f'numerics.f_max={f_max}',
                                             f'numerics.load={load}'])
            errors.append(None if params is None else eigen_error(params, res))
        rows.append([f'{f_max:g}'] + [cell(e) for e in errors] + [orders(DX, errors)])
    table(f'Homogeneous track, {load} load: max e(x) against the exact eigenfield',
          ['f_max [Hz]'] + [f'dx {dx} m' for dx in DX] + ['orders'], rows)


def eigen_error(params, res) -> float:
    """Largest e(x) against the exact eigenfield at nodes 2.5 m or more from the ends."""
    sc = scaled(params)
    c = 2 * params.foundation.zeta * np.sqrt(sc.rho * sc.k_soft['A'])
    eigen = Eigenfield(sc.rho, c, sc.k_soft['A'], sc.F0, sc.v)
    e = relative_error(res.w, eigen(res.x[None, :] - res.x_load[:, None]))
    inner = (res.x >= 2.5 - 1e-9) & (res.x <= res.x[-1] - 2.5 + 1e-9)
    return float(e[inner].max())


def jump(load):
    """Print the jump's table for one load model."""
    rows = []
    for f_max in F_MAX:
        cut_e, resolved_e, floor = [], [], None
        for dx in DX:
            params, res = run([f'domain.dx={dx}', f'numerics.f_max={f_max}',
                               f'numerics.load={load}'])
            if params is None:
                cut_e.append(None)
                resolved_e.append(None)
                continue
            cut = benchmark_for(params, res.x, res.t, f_max=f_max)
            resolved = benchmark_for(params, res.x, res.t, f_max=F_RESOLVED)
            cut_e.append(float(relative_error(res.w, cut).max()))
            resolved_e.append(float(relative_error(res.w, resolved).max()))
            floor = float(relative_error(cut, resolved).max())
        rows.append([f'{f_max:g}', 'cut'] + [cell(e) for e in cut_e] + [orders(DX, cut_e), ''])
        rows.append(['', 'resolved'] + [cell(e) for e in resolved_e]
                    + [orders(DX, resolved_e), cell(floor)])
    table(f'Abrupt jump (Fig. 7), {load} load: max e(x) against the benchmark',
          ['f_max [Hz]', 'benchmark'] + [f'dx {dx} m' for dx in DX]
          + ['orders', 'the cut alone'], rows)


def main():
    homogeneous('cubic')
    homogeneous('impulse')
    jump('cubic')
    jump('impulse')


if __name__ == '__main__':
    main()
