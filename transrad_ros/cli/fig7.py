"""transrad-fig7: the validation of Sect. 4.1 (Fig. 7) as a PNG and a table.

Abrupt soft-to-stiff jump at x = 25 m, v = 0.95 c_min, zeta = 0.05, linear foundation.
For each maximum frequency the sequential Laplace solution is run with no events and with N
artificial events and compared (Eq. 75) with the semi-analytical Fourier benchmark, both cut
at the same maximum frequency (the method's own error, as in the paper) and resolved far
beyond it (what a user gets: the method's error plus that of the cut).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..config import load_params, parameter_help, shipped_config
from ..core.reference.benchmark import benchmark_for
from ..core.analysis.error import relative_error
from ..core.model.params import with_overrides
from . import refusing
from .simulate import run_case


def study(params, f_maxes, events, f_resolved):
    """Rows of (f_max, events, e_cut, e_resolved, wall) and the e(x) curves."""
    rows, curves = [], {}
    for f_max in f_maxes:
        case = with_overrides(params, numerics={'f_max': float(f_max)})
        for n in (0, events):
            res, wall, _ = run_case(case, n)
            cut = benchmark_for(case, res.x, res.t, f_max=f_max)
            resolved = benchmark_for(case, res.x, res.t, f_max=f_resolved)
            e_cut, e_res = relative_error(res.w, cut), relative_error(res.w, resolved)
            curves[f_max, n] = (res.x, e_cut, e_res)
            rows.append({'f_max_hz': f_max, 'events': n, 'max_e_cut': float(e_cut.max()),
                         'max_e_resolved': float(e_res.max()), 'wall_s': wall})
    return rows, curves


def plot(curves, f_maxes, events, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, n, title in ((axes[0], events, f'{events} artificial events'),
                         (axes[1], 0, 'no events')):
        for f_max in f_maxes:
            x, e_cut, _ = curves[f_max, n]
            ax.semilogy(x, e_cut, label=f'{f_max:g} Hz')
        ax.set_title(title)
        ax.set_xlabel('x [m]')
        ax.grid(True, which='both', alpha=0.3)
    axes[0].set_ylabel('e(x) against the benchmark cut at f_max (Eq. 75)')
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def table(rows) -> str:
    lines = ['| f_max [Hz] | events | max e(x), cut benchmark | max e(x), resolved | wall [s] |',
             '| ---: | ---: | ---: | ---: | ---: |']
    lines += [f"| {r['f_max_hz']:g} | {r['events']} | {r['max_e_cut']:.2e} | "
              f"{r['max_e_resolved']:.2e} | {r['wall_s']:.1f} |" for r in rows]
    return '\n'.join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='transrad-fig7', description=__doc__,
                                 epilog=parameter_help(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--case', help='case YAML (default: the shipped config/fig7.yaml)')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE')
    ap.add_argument('--f-max', type=float, nargs='+', default=[250.0, 500.0, 1000.0])
    ap.add_argument('--events', type=int, default=100)
    ap.add_argument('--f-resolved', type=float, default=8000.0)
    ap.add_argument('-o', '--output', default='out/fig7')
    args = ap.parse_args(argv)
    return refusing('transrad-fig7', lambda: run(args))


def run(args) -> int:
    """Run the study of parsed arguments and write fig7.png, fig7.json and fig7.md."""
    params = load_params(args.case or shipped_config('fig7.yaml'), args.set)
    rows, curves = study(params, args.f_max, args.events, args.f_resolved)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    plot(curves, args.f_max, args.events, out / 'fig7.png')
    (out / 'fig7.json').write_text(json.dumps(rows, indent=2))
    (out / 'fig7.md').write_text(table(rows) + '\n')
    print(table(rows))
    return 0


if __name__ == '__main__':
    sys.exit(main())
