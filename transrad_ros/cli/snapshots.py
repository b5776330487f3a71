"""transrad-snapshots: displacement snapshots like the paper's Figs. 8 and 9.

Runs a case with the elasto-plastic foundation and again with a linear one, and draws the
displacement of both at several load positions, the plastic deformation and the elastic
limit -u_el.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..config import load_params, parameter_help
from ..core.model.params import with_overrides
from . import refusing
from .simulate import outputs, run_case


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='transrad-snapshots', description=__doc__,
                                 epilog=parameter_help(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('case', help='YAML case, e.g. config/soft_to_stiff.yaml')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE')
    ap.add_argument('--positions', type=float, nargs='+',
                    help='load positions [m] of the panels (default: around x_tc)')
    ap.add_argument('-o', '--output', default='out/snapshots')
    args = ap.parse_args(argv)
    return refusing('transrad-snapshots', lambda: draw(args))


def draw(args) -> int:
    """Run the case of parsed arguments twice and draw snapshots.png."""
    params = load_params(args.case, args.set)
    res, wall, sim = run_case(params)
    lin, wall_lin, _ = run_case(with_overrides(params, foundation={'plastic': False}))
    x_tc = params.transition.x_tc
    positions = args.positions or list(x_tc + np.array([-6, -3, -1, 0, 1, 3, 6, 10]))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(positions) // 2, 2, figsize=(11, 2.2 * len(positions) // 2),
                             sharex=True)
    for ax, xp in zip(axes.ravel(), positions):
        k = int(np.argmin(np.abs(res.x_load - xp)))
        ax.plot(res.x, 1e3 * res.w[k], 'k-', lw=1.2, label='nonlinear')
        ax.plot(lin.x, 1e3 * lin.w[k], 'k--', lw=0.8, label='linear')
        ax.plot(res.x, 1e3 * res.w_pl, 'r-.', lw=1.0, label='plastic deformation (end)')
        ax.axhline(-1e3 * sim.track.u_el, color='0.75', lw=2, label='elastic limit')
        ax.annotate('', xy=(res.x_load[k], 0.2), xytext=(res.x_load[k], 1.2),
                    arrowprops=dict(arrowstyle='->'))
        ax.set_title(f't = {1e3 * res.t[k]:.1f} ms, load at {res.x_load[k]:.1f} m', fontsize=9)
        ax.set_ylabel('w [mm]')
        ax.axvline(x_tc, color='0.85', lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel('x [m]')
    axes[0, 0].legend(fontsize=7, loc='lower left')
    fig.tight_layout()
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / 'snapshots.png', dpi=110)
    _, numbers = outputs(params, res)
    numbers.update(wall_time_s=wall, wall_time_linear_s=wall_lin)
    (out / 'summary.json').write_text(json.dumps(numbers, indent=2))
    print(json.dumps(numbers, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
