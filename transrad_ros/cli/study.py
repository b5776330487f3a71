"""transrad-study: the paper's parametric studies (Sects. 4.3-4.5) and the design query.

``transrad-study NAME`` runs the sweep of one figure on parallel Dask workers (a local
cluster, or the scheduler given by --scheduler; with --workers 1, in this process), caches
parameters and of the core's source (an interrupted sweep resumes), and writes
``OUT/NAME/results.csv`` and ``OUT/NAME/NAME.png``/``.svg``. Runs use dx 0.04 m and f_max
1000 Hz unless --set says otherwise: A_pl within 0.5 % of its converged value for Fig. 8,
zeta 0.20 and 1.05 c_min (-0.09, -0.28, +0.04 %; dx 0.1 m: 3.5 % off at zeta 0.20; dx 0.05 m:
1.5 % at 1.05 c_min; docs/convergence.md); --axis replaces the values of one axis of the
figure's grid (or of settlement's). ``fig14`` writes the spectra of the radiated energy of
the Fig. 8 case, one row per frequency. ``design`` answers: the shortest l_t whose |A_pl|
stays within --bound, for the p, speed and damping given by --set. ``settlement`` runs
--passages trains (100) one after another over each case of the paper's (l_t 0.1 and 2 m,
zeta 0.05 and 0.20, 0.95 c_min) under a single axle and a four-axle car, each meeting the
foundation the last one left: a row per passage in results.csv, |A_pl| against the passage
in settlement.png/.svg, and whether it shakes down (the last passage adding less than 1 %).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..config import load_params, parameter_help
from ..core.model.params import ParameterError, to_flat
from ..core.analysis import crosscheck
from ..core.analysis.study import (CODE_VERSION, SECTION, STUDY_DEFAULTS, Cache, case, grid,
                                   run_sweep, shortest_transition)
from . import refusing

LT, V, ZETA, P = 'transition.l_t', 'load.speed', 'foundation.zeta', 'transition.p'
LABELS = {LT: r'$l_t$ [m]', V: r'$v / c_{1,ph,min}$', ZETA: r'$\zeta$', P: '$p$'}
# Sect. 4.4: damping constant along the track; the flux's stencils need dx <= 0.1 m (at
# 0.2 m it is off by 40 %); the run lasts until the load is 40 m past x = L, by when the free
# field has passed both sections (Eq. 77 is over all time): ending 10 m past L, as the other
# studies do, leaves out 0.37 % of E^f_left and 2.8 % of E^f_right (docs/studies.md)
RADIATION = {'foundation.damping': 'constant', 'domain.dx': 0.1, 'numerics.tail': 40.0}
# Figs. 13 and 14 at 2000 Hz unless --set says otherwise, not STUDY_DEFAULTS' 1000 Hz: E^f was
# checked at dx 0.1 m, 2000 Hz (the exact value, Newmark); A_pl there is 0.36 % from its
# converged value at Fig. 8's case, 3.5 % at zeta 0.20 (docs/convergence.md)
RADIATION_DEFAULTS = {'numerics.f_max': 2000.0}
FIG14 = {LT: 0.1, V: 0.95, ZETA: 0.05, **RADIATION}          # the case of Fig. 8


@dataclass(frozen=True)
class Quantity:
    """A plotted result column; ``companion`` is drawn dashed (linear system, 2nd passage)."""

    column: str
    label: str
    companion: str | None = None
    legend: tuple[str, str] = ('nonlinear', 'linear')
    magnitude: bool = False


@dataclass(frozen=True)
class Study:
    """One figure's sweep: axes x (abscissa), line (curves) and panel, per grid size."""

    title: str
    x: str
    line: str
    panel: str
    small: dict
    paper: dict
    quantities: tuple[Quantity, ...]
    passages: int = 1


LABELS_A_PL = r'$|A_{pl}|$ [m$^2$]'
A_PL = Quantity('A_pl', LABELS_A_PL, magnitude=True)
STUDIES = {
    'fig10': Study('A_pl against transition length (Fig. 10)', LT, V, ZETA,
                   {LT: [0.0, 0.5, 1.0, 2.0, 4.0], V: [0.95, 1.05], ZETA: [0.05, 0.20]},
                   {LT: [0.0, 0.1, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0],
                    V: [0.9, 0.95, 1.0, 1.05, 1.1], ZETA: [0.05, 0.20]}, (A_PL,)),
    'fig11': Study('A_pl against load speed (Fig. 11)', V, LT, ZETA,
                   {V: [0.85, 0.95, 1.0, 1.05, 1.15], LT: [0.1, 4.0], ZETA: [0.05]},
                   {V: [0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.3],
                    LT: [0.1, 1.0, 2.0, 4.0], ZETA: [0.05, 0.20]}, (A_PL,)),
    'fig12': Study('A_pl against stiffness ratio (Fig. 12)', P, V, LT,
                   {P: [1.5, 2.0, 3.0, 5.0, 8.0], V: [0.95, 1.05], LT: [0.1]},
                   {P: [1.25, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0],
                    V: [0.95, 1.0, 1.05], LT: [0.1, 2.0]}, (A_PL,)),
    'fig15_16': Study('Energy and maximum power input (Figs. 15, 16)', LT, V, ZETA,
                      {LT: [0.1, 1.0, 2.0, 4.0], V: [0.9, 0.95], ZETA: [0.05, 0.20]},
                      {LT: [0.0, 0.1, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0],
                       V: [0.8, 0.9, 0.95], ZETA: [0.05, 0.20]},
                      (Quantity('dE_in', r'$\Delta E^{in}$ [J]'),
                       Quantity('P_max_norm', r'$P^{in}_{max} / P^{in}_{soft}$',
                                companion='P_lin_max_norm'))),
    'fig13': Study('Radiated free-field energy, constant damping (Fig. 13)', LT, V, ZETA,
                   {LT: [0.1, 1.0, 2.0, 4.0], V: [0.95], ZETA: [0.05],
                    **{k: [v] for k, v in RADIATION.items()}},
                   {LT: [0.0, 0.1, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0],
                    V: [0.8, 0.9, 0.95], ZETA: [0.05, 0.20],
                    **{k: [v] for k, v in RADIATION.items()}},
                   (Quantity('E_left', r'$E^f_{left}$ [J]', companion='E_left_lin'),
                    Quantity('E_right', r'$E^f_{right}$ [J]', companion='E_right_lin'))),
    'fig17': Study('First against second passage (Fig. 17)', LT, V, ZETA,
                   {LT: [0.1, 1.0, 2.0, 4.0], V: [0.95], ZETA: [0.05]},
                   {LT: [0.0, 0.1, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0],
                    V: [0.95], ZETA: [0.05]},
                   (Quantity('P_max_norm', r'$P^{in}_{max} / P^{in}_{soft}$',
                             companion='P_max_norm_2', legend=('1st', '2nd')),
                    Quantity('dE_in', r'$\Delta E^{in}$ [J]', companion='dE_in_2',
                             legend=('1st', '2nd'))), passages=2),
}
DESIGN_SCAN = [0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0]
TRAIN = 'train.axle_offsets'
# settlement: the paper's case (0.95 c_min) under a single axle and a four-axle car
SETTLEMENT = {LT: [0.1, 2.0], ZETA: [0.05, 0.20], V: [0.95],
              TRAIN: [[0.0], [0.0, 2.5, 17.5, 20.0]]}


def parse(argv=None):
    ap = argparse.ArgumentParser(prog='transrad-study', description=__doc__,
                                 epilog=parameter_help(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('name', choices=[*STUDIES, 'fig14', 'design', 'settlement'],
                    help='figure to reproduce, design, or settlement')
    ap.add_argument('--case', help='YAML file of parameter groups (default: Table 1, Fig. 8)')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='override a parameter for every run, e.g. --set domain.dx=0.1')
    ap.add_argument('--grid', choices=('small', 'paper'), default='small',
                    help="'small' runs within minutes on 2 cores; 'paper' is the paper's range")
    ap.add_argument('--axis', action='append', default=[], metavar='NAME=V1,V2,...',
                    help='replace the values of one axis of the grid, e.g. '
                         '--axis transition.l_t=0.1,0.5,1.0')
    ap.add_argument('--scheduler', metavar='ADDRESS',
                    help='existing Dask scheduler (default: a local cluster)')
    ap.add_argument('--workers', type=int, default=2,
                    help='local cluster workers (processes; a 1.05 c_min run at dx 0.04 m '
                         'takes about 8 GB); 1: the runs in this process, no cluster')
    ap.add_argument('--cache', default='out/study/cache', help='folder of cached runs')
    ap.add_argument('-o', '--output', default='out/study', help='results go to OUTPUT/NAME/')
    ap.add_argument('--bound', type=float, help='design: largest acceptable |A_pl| [m^2]')
    ap.add_argument('--scan', type=float, nargs='+', default=DESIGN_SCAN, metavar='L_T',
                    help=f'design: transition lengths to scan [m] (default {DESIGN_SCAN})')
    ap.add_argument('--tol', type=float, default=0.1, help='design: final bracket [m]')
    ap.add_argument('--passages', type=int, default=100,
                    help='settlement: trains one after another over each case (default 100)')
    args = ap.parse_args(argv)
    if args.name == 'design' and args.bound is None:
        ap.error('design needs --bound')
    if args.axis and args.name not in [*STUDIES, 'settlement']:
        ap.error(f'--axis applies to the sweeps ({", ".join(STUDIES)}) and settlement, '
                 f'not {args.name}')
    return args


def dask_compute(client):
    """Return a ``compute`` for :func:`run_sweep` that maps runs onto the client's workers."""
    from dask.distributed import as_completed
    from tqdm import tqdm

    from ..core.analysis.study import run

    def compute(points, **options):
        if not points:
            return
        futures = client.map(run, points, pure=False, **options)
        index = {id(f): i for i, f in enumerate(futures)}
        for future in tqdm(as_completed(futures), total=len(futures), unit='run'):
            yield index[id(future)], future.result()
    return compute


def serial_compute(points, **options):
    """Compute the runs one after another in this process (:func:`serial`), with progress."""
    from tqdm import tqdm

    from ..core.analysis.study import serial
    yield from tqdm(serial(points, **options), total=len(points), unit='run')


@contextmanager
def open_compute(scheduler: str | None, workers: int):
    """Yield the ``compute`` of the runs: in this process for one local worker, else Dask's.

    One local worker is this process: no cluster to start, no worker to spawn and no
    results to send (a settlement study's 10 passages on 150 m: 65 s, against 76-98 s on a
    one-worker cluster).
    """
    if workers == 1 and not scheduler:
        yield serial_compute
        return
    with open_client(scheduler, workers) as client:
        yield dask_compute(client)


@contextmanager
def open_client(scheduler: str | None, workers: int):
    """Open a Dask client on the named scheduler, or on a local cluster of 1-thread processes.

    The local cluster is closed on leaving the context, after the client: its workers are
    retired before its scheduler stops. Left to the interpreter's exit, the cluster used to be
    torn down with workers still heart-beating to a scheduler already gone ("Failed to
    communicate with scheduler during heartbeat", dask/distributed#7105).
    """
    from dask.distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    os.environ.setdefault('OMP_NUM_THREADS', '1')       # one BLAS thread per worker process
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=':0') as cluster, Client(cluster) as client:
        yield client


def write_csv(path: Path, axes: list[str], points: list[dict], results: list[dict]) -> None:
    """One row per run: the swept parameters, then the results."""
    columns = list(dict.fromkeys(k for r in results for k in r))
    with open(path, 'w', newline='') as fh:
        out = csv.writer(fh)
        out.writerow(axes + columns)
        for p, r in zip(points, results):
            out.writerow([p[a] for a in axes] + [r.get(c, '') for c in columns])


def _pyplot():
    """matplotlib.pyplot on the file-only Agg backend."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, title: str, stem: Path) -> None:
    """Title and lay out the figure, write ``stem.png`` and ``stem.svg``, close it."""
    fig.suptitle(title)
    fig.tight_layout()
    for ext in ('png', 'svg'):
        fig.savefig(stem.with_suffix(f'.{ext}'), dpi=130)
    _pyplot().close(fig)


def plot(study: Study, points: list[dict], results: list[dict], stem: Path) -> None:
    """Paper-style figure: a row per quantity, a panel per value of ``study.panel``."""
    import numpy as np

    panels = sorted({p[study.panel] for p in points})
    lines = sorted({p[study.line] for p in points})
    nq = len(study.quantities)
    width = max(4.5 * len(panels), 6.5)          # room for the title over a single panel
    fig, axes = _pyplot().subplots(nq, len(panels), figsize=(width, 3.4 * nq), squeeze=False)
    for row, q in enumerate(study.quantities):
        for col, pv in enumerate(panels):
            ax = axes[row, col]
            for n, lv in enumerate(lines):
                sel = [(p[study.x], r) for p, r in zip(points, results)
                       if p[study.panel] == pv and p[study.line] == lv]
                sel.sort(key=lambda s: s[0])
                x = np.array([s[0] for s in sel])
                for column, style, tag in ((q.column, '-', q.legend[0]),
                                           (q.companion, '--', q.legend[1])):
                    if column is None:
                        continue
                    y = np.array([s[1].get(column, np.nan) for s in sel], dtype=float)
                    ax.plot(x, np.abs(y) if q.magnitude else y, style, marker='o', ms=3,
                            color=f'C{n}', label=f'{LABELS[study.line]} = {lv:g}'
                            + (f' ({tag})' if q.companion else ''))
            ax.set_xlabel(LABELS[study.x])
            ax.set_ylabel(q.label)
            ax.set_title(f'{LABELS[study.panel]} = {pv:g}', fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    _save(fig, study.title, stem)


def plot_spectra(f, result: dict, f_max: float, stem: Path) -> None:
    """Fig. 14: E^s left and right, nonlinear solid, linear dashed.

    A panel spans 1.5 times the frequency below which 99 % of the integral of |E^s| lies, for
    each of its curves, but at most f_max [Hz].
    """
    import numpy as np

    fig, axes = _pyplot().subplots(1, 2, figsize=(9.0, 3.6))
    for ax, side in zip(axes, ('left', 'right')):
        f_top = 0.0
        for suffix, style, tag in (('', '-', 'nonlinear'), ('_lin', '--', 'linear')):
            E_s = np.asarray(result[f'Es_{side}{suffix}'])
            share = np.cumsum(np.abs(E_s)) / np.abs(E_s).sum()
            f_top = max(f_top, min(f_max, 1.5 * f[np.searchsorted(share, 0.99)]))
            ax.plot(f, E_s, style, color='C0', lw=1.0,
                    label=f"{tag}, $E^f$ = {result[f'E_{side}{suffix}']:.3g} J")
        ax.set_xlim(0.0, f_top)
        ax.set_xlabel('$f$ [Hz]')
        ax.set_ylabel(f'$E^s_{{{side}}}$ [J/Hz]')
        ax.set_title(f'{side}ward, {SECTION:g} m {side} of the transition centre',
                     fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    _save(fig, 'Spectral energy density of the free field (Fig. 14)', stem)


def sweep_axes(axes: dict, replaced: list[str], base: dict) -> dict:
    """Return a copy of ``axes`` with each ``NAME=V1,...`` of --axis applied.

    The values are a YAML flow sequence without its brackets (``0.1,0.5``; a list value in
    brackets: ``[0.0],[0.0,2.5]``). Every new value is validated on top of ``base``; a bad
    one raises ParameterError.
    """
    axes = dict(axes)
    for item in replaced:
        name, sep, values = item.partition('=')
        if not sep or name.strip() not in axes:
            raise ParameterError(f'--axis {item!r}: expected NAME=V1,V2,... with NAME one of '
                                 f'{", ".join(axes)}')
        try:
            axes[name.strip()] = yaml.safe_load(f'[{values}]')
        except yaml.YAMLError as bad:
            raise ParameterError(f'--axis {item!r}: not a list of values ({bad})') from None
        for value in axes[name.strip()]:
            case({**base, name.strip(): value})
    return axes


def sweep(study: Study, axes: dict, base: dict, cache: Cache, compute, out: Path) -> tuple:
    """Run a figure's sweep: results.csv and the figure; returns (summary, runs computed)."""
    points = grid(**axes)
    results, computed = run_sweep([{**base, **p} for p in points], cache, compute,
                                  passages=study.passages)
    write_csv(out / 'results.csv', list(axes), points, results)
    plot(study, points, results, out / out.name)
    for p, r in zip(points, results):
        warn_apart({**base, **p}, [r.get('A_pl_apart'), r.get('A_pl_apart_2')])
    return {'runs': len(points),
            'plastic_at_boundary': sum(r['status'] != 'ok' for r in results)}, computed


def warn_apart(point: dict, apart: list) -> None:
    """Warn in one line where a run's A_pl is over crosscheck.LIMIT from the stepping solver's.

    ``apart`` holds the relative differences of its passages (``A_pl_apart``: the sequential
    method's, None for the other methods); the warning names the largest and its passage.
    """
    seen = [(abs(e), n) for n, e in enumerate(apart, 1) if e is not None and math.isfinite(e)]
    if not seen or max(seen)[0] <= crosscheck.LIMIT:
        return
    _, n = max(seen)
    where = ', '.join([f'{len(point[TRAIN])} axle(s)'] * (TRAIN in point)
                      + [f'{k} {point[k]}' for k in (LT, V, ZETA) if k in point])
    print(f'transrad-study: warning: {where}, passage {n}: '
          f'{crosscheck.warning(case(point), apart[n - 1])}', file=sys.stderr)


def spectra(base: dict, cache: Cache, compute, out: Path) -> tuple:
    """Fig. 14 for the case FIG14: results.csv (a row per frequency) and the figure.

    Returns (summary, runs computed); the summary holds the energies E^f [J] and
    ``identity_rel_err``, the largest relative difference between an energy and the integral
    of its spectrum (Eq. 77).
    """
    import numpy as np

    point = {**base, **FIG14}
    (result,), computed = run_sweep([point], cache, compute, spectra=True)
    if result['status'] != 'ok':
        return {'status': result['status']}, computed
    names = [f'{side}{suffix}' for side in ('left', 'right') for suffix in ('', '_lin')]
    f = result['Es_df'] * np.arange(len(result['Es_left']))
    write_csv(out / 'results.csv', ['f_Hz'], [{'f_Hz': v} for v in f],
              [dict(zip([f'Es_{n}' for n in names], row))
               for row in zip(*(result[f'Es_{n}'] for n in names))])
    plot_spectra(f, result, point['numerics.f_max'], out / 'fig14')
    energies = {f'E_{n}': result[f'E_{n}'] for n in names}
    error = max(abs(result[f'Es_int_{n}'] / result[f'E_{n}'] - 1) for n in names)
    print(', '.join(f'{k} = {v:.4g} J' for k, v in energies.items())
          + f'; Eq. (77) identity: relative difference {error:.1e}')
    return {'status': 'ok', **energies, 'identity_rel_err': error}, computed


def design(args, base: dict, cache: Cache, compute, out: Path) -> tuple:
    """Find the shortest l_t within --bound; results.csv of all l_t tried; (summary, computed)."""
    computed = 0

    def evaluate(l_ts):
        nonlocal computed
        results, n = run_sweep([{**base, LT: l_t} for l_t in l_ts], cache, compute)
        computed += n
        return [r['A_pl'] for r in results]
    answer = shortest_transition(args.bound, evaluate, sorted(args.scan), args.tol)
    rows = sorted(answer['evaluated'])
    write_csv(out / 'results.csv', [LT], [{LT: l_t} for l_t, _ in rows],
              [{'A_pl': a} for _, a in rows])
    print(f"shortest l_t with |A_pl| <= {args.bound:g} m^2: {answer['l_t']} m "
          f"(bracket {answer['bracket']})")
    return {'bound_m2': args.bound, 'l_t_m': answer['l_t'],
            'bracket_m': answer['bracket']}, computed


def settlement(axes: dict, passages: int, base: dict, cache: Cache, compute,
               out: Path) -> tuple:
    """Run N passages over each case of ``axes`` (SETTLEMENT); returns (summary, computed).

    Writes results.csv (a row per case and passage) and settlement.png/.svg (|A_pl| after
    each passage, log axis); the summary holds each case's shakedown verdict.
    """
    import numpy as np

    points = grid(**axes)
    curves, computed = run_sweep([{**base, **p} for p in points], cache, compute,
                                 study='settlement', passages=passages)
    axes = list(axes)
    rows = [(p, r) for p, c in zip(points, curves) for r in c['rows']]
    write_csv(out / 'results.csv', axes, [p for p, _ in rows], [r for _, r in rows])
    fig, ax = _pyplot().subplots(figsize=(7.0, 4.2))
    for p, c in zip(points, curves):
        n = [r['passage'] for r in c['rows']]
        ax.plot(n, np.abs([r['A_pl'] for r in c['rows']]), marker='o', ms=2,
                label=f"{len(p[TRAIN])} axle(s), $l_t$ = {p[LT]:g} m, $\\zeta$ = {p[ZETA]:g}")
    ax.set_xscale('log')
    ax.set_xlabel('passages')
    ax.set_ylabel(LABELS_A_PL)
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=7)
    _save(fig, f'Settlement over {passages} passages', out / 'settlement')
    verdicts = []
    for p, c in zip(points, curves):
        verdicts.append({**{a: p[a] for a in axes}, 'status': c['status'],
                         'shakedown': c['shakedown'], 'growth_last': c['growth_last'],
                         'rate_last_m2': c['rate_last']})
        print(f"{len(p[TRAIN])} axle(s), l_t {p[LT]:g} m, zeta {p[ZETA]:g}: {verdict(c)}")
        warn_apart({**base, **p}, [r.get('A_pl_apart') for r in c['rows']])
    return {'passages': passages, 'cases': verdicts}, computed


def verdict(curve: dict) -> str:
    """Say in words what a settlement curve (core.analysis.study.run_settlement's) shows."""
    said = ('shaken down' if curve['shakedown'] else 'still growing'
            if curve['shakedown'] is False else 'undecided')
    if math.isfinite(curve['growth_last']):               # two passages or more
        said += (f" (last passage {curve['growth_last']:.2%} of A_pl, "
                 f"{curve['rate_last']:.3g} m^2)")
    if curve['status'] != 'ok':
        said = (f"yielded at the domain's end in passage {len(curve['rows']) + 1} "
                f"({curve['status']}); before it {said}")
    return said


def main(argv=None) -> int:
    args = parse(argv)
    return refusing('transrad-study', lambda: run(args))


def run(args) -> int:
    """Run the study of parsed arguments and write its summary."""
    radiation = RADIATION_DEFAULTS if args.name in ('fig13', 'fig14') else {}
    defaults = [f'{k}={v}' for k, v in {**STUDY_DEFAULTS, **radiation}.items()]
    base = to_flat(load_params(args.case, defaults + args.set))
    if args.name in STUDIES:
        axes = sweep_axes(getattr(STUDIES[args.name], args.grid), args.axis, base)
    elif args.name == 'settlement':
        axes = sweep_axes(SETTLEMENT, args.axis, base)
    out = Path(args.output) / args.name
    out.mkdir(parents=True, exist_ok=True)
    cache = Cache(args.cache)
    t0 = time.perf_counter()
    with open_compute(args.scheduler, args.workers) as compute:
        if args.name == 'design':
            summary, computed = design(args, base, cache, compute, out)
        elif args.name == 'fig14':
            summary, computed = spectra(base, cache, compute, out)
        elif args.name == 'settlement':
            summary, computed = settlement(axes, args.passages, base, cache, compute, out)
        else:
            summary, computed = sweep(STUDIES[args.name], axes, base, cache, compute, out)
    wall = time.perf_counter() - t0
    summary.update({'computed': computed, 'wall_time_s': wall, 'grid': args.grid,
                    'code_version': CODE_VERSION, 'base': base})
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(f'{computed} runs computed, {wall:.1f} s wall -> {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
