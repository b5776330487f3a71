"""Parametric studies: a tiny sweep on a local Dask cluster resumes from its cache; the cache
key follows every parameter and the core's source; Fig. 14's spectra integrate to the
radiated energies; --axis; the design query's search, on a fake A_pl(l_t)."""
import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from transrad_ros.core.analysis import study
from transrad_ros.core.model.params import ParameterError, to_flat
from transrad_ros.core.analysis.study import (Cache, cache_key, case, code_version, run_sweep,
                                              shortest_transition)

FAST = {'domain.L': 50.0, 'domain.dx': 0.2, 'numerics.f_max': 500.0,
        'foundation.plastic': True}


@pytest.mark.slow
def test_tiny_sweep_on_dask_resumes_from_cache(tmp_path):
    pytest.importorskip('dask.distributed')
    from transrad_ros.cli.study import dask_compute, open_client
    points = [{**FAST, 'load.speed': 0.8}, {**FAST, 'load.speed': 0.95}]
    cache = Cache(tmp_path / 'cache')
    with open_client(None, 2) as client:
        first, computed = run_sweep(points, cache, dask_compute(client))
        assert computed == 2
        assert len(list((tmp_path / 'cache').glob('*.json'))) == 2
        again, computed = run_sweep(points, cache, dask_compute(client))
    assert computed == 0
    assert again == first
    assert first[0]['A_pl'] == 0.0 and first[0]['events'] == 0      # 0.8 c_min: elastic
    assert first[1]['A_pl'] < 0 and first[1]['events'] > 0          # 0.95 c_min: yields
    assert all(r['status'] == 'ok' for r in first)
    assert 1.0 < first[1]['P_max_norm'] < 3.0


def test_cache_key_follows_parameters():
    key = cache_key(case(FAST))
    assert cache_key(case(dict(FAST))) == key
    assert cache_key(case({**FAST, 'transition.l_t': 0.2})) != key
    assert cache_key(case({**FAST, 'beam.rho': 270.0})) != key
    assert cache_key(case(FAST), passages=2) != key
    assert cache_key(case(FAST), spectra=True) != key


def test_cache_key_follows_the_code_version(monkeypatch, tmp_path):
    # a copy of the core: its files may be edited while the suite runs, after the import
    # (all of it: an edit of a solver in its subpackage changes the version too)
    copy = shutil.copytree(Path(study.__file__).parents[1], tmp_path / 'core',
                           ignore=shutil.ignore_patterns('__pycache__'))
    before = code_version(copy)
    assert code_version(copy) == before and len(study.CODE_VERSION) == 64
    with open(copy / 'solvers' / 'sequential.py', 'a') as fh:
        fh.write('# an edit\n')
    after = code_version(copy)
    assert after != before
    monkeypatch.setattr(study, 'CODE_VERSION', before)
    key = cache_key(case(FAST))
    monkeypatch.setattr(study, 'CODE_VERSION', after)
    assert cache_key(case(FAST)) != key


def test_cache_ignores_a_file_cut_short(tmp_path):
    cache = Cache(tmp_path)
    key = cache_key(case(FAST))
    (tmp_path / f'{key}.json').write_text('{"params": {')
    assert cache.get(key) is None
    cache.put(key, case(FAST), {'A_pl': -1e-5})
    assert cache.get(key) == {'A_pl': -1e-5}


def fake_evaluate(calls):
    """A monotone fake A_pl(l_t) = -1e-4 (3 - l_t) for l_t < 3, zero beyond."""
    def evaluate(l_ts):
        calls.extend(l_ts)
        return [-1e-4 * max(0.0, 3.0 - l_t) for l_t in l_ts]
    return evaluate


def test_design_query_finds_the_first_length_within_the_bound():
    calls = []
    answer = shortest_transition(1e-4, fake_evaluate(calls), [0.0, 1.0, 2.0, 4.0], tol=0.01)
    assert answer['l_t'] == pytest.approx(2.0, abs=0.01)        # |A_pl(2)| = 1e-4 = bound
    assert answer['l_t'] >= 2.0
    lo, hi = answer['bracket']
    assert hi - lo <= 0.01
    assert calls[:4] == [0.0, 1.0, 2.0, 4.0] and len(calls) <= 4 + 7
    answer = shortest_transition(1.5e-4, fake_evaluate([]), [0.0, 1.0, 2.0, 4.0], tol=0.01)
    assert answer['l_t'] == pytest.approx(1.5, abs=0.01)


def test_design_query_edges_and_quasi_monotone_bumps():
    assert shortest_transition(1.0, fake_evaluate([]), [0.0, 1.0])['l_t'] == 0.0
    assert shortest_transition(1e-6, fake_evaluate([]), [0.0, 1.0])['l_t'] is None

    def bumpy(l_ts):       # within the bound at 1 m, above it again at 2 m
        return [{0.0: -5e-4, 1.0: 0.0, 2.0: -5e-4}.get(l_t, 0.0) for l_t in l_ts]
    answer = shortest_transition(1e-4, bumpy, [0.0, 1.0, 2.0, 3.0], tol=0.1)
    assert 2.0 < answer['l_t'] <= 2.1


@pytest.mark.slow
def test_fig14_writes_spectra_that_integrate_to_the_radiated_energies(tmp_path):
    pytest.importorskip('dask.distributed')
    pytest.importorskip('matplotlib')
    from transrad_ros.cli.study import main
    assert main(['fig14', '--set', 'numerics.f_max=300', '--workers', '1',
                 '--cache', str(tmp_path / 'cache'), '-o', str(tmp_path)]) == 0
    out = tmp_path / 'fig14'
    assert {'results.csv', 'summary.json', 'fig14.png', 'fig14.svg'} <= {
        p.name for p in out.iterdir()}
    summary = json.loads((out / 'summary.json').read_text())
    with open(out / 'results.csv') as fh:
        rows = list(csv.DictReader(fh))
    f = np.array([float(r['f_Hz']) for r in rows])
    weights = np.full(len(f), f[1] - f[0])
    weights[0] /= 2                                  # omega = 0 stands for itself only
    nyquist = weights.copy()                         # an even number of samples: the last
    nyquist[-1] /= 2                                 # frequency is Nyquist's (the CSV does
    for name in ('left', 'left_lin', 'right', 'right_lin'):   # not say which)
        E_s = np.array([float(r[f'Es_{name}']) for r in rows])
        sums = (weights @ E_s, nyquist @ E_s)
        assert summary[f'E_{name}'] in [pytest.approx(e, rel=1e-6) for e in sums]
    assert summary['identity_rel_err'] < 1e-9
    assert summary['E_left_lin'] > 10 * summary['E_right_lin'] > 0     # most of it goes left


def test_axis_replaces_the_values_of_one_axis():
    from transrad_ros.cli.study import LT, STUDIES, sweep_axes
    base = case({})
    axes = sweep_axes(STUDIES['fig13'].small, [f'{LT}=0.1,0.25,3'], to_flat(base))
    assert axes[LT] == [0.1, 0.25, 3]
    assert {k: v for k, v in axes.items() if k != LT} == {
        k: v for k, v in STUDIES['fig13'].small.items() if k != LT}
    for bad in ('beam.rho=270', f'{LT}=0.1,-1', LT, f'{LT}=[0.1'):
        with pytest.raises(ParameterError):
            sweep_axes(STUDIES['fig13'].small, [bad], to_flat(base))


def test_settlement_axis_takes_trains_in_brackets():
    from transrad_ros.cli.study import SETTLEMENT, TRAIN, sweep_axes
    axes = sweep_axes(SETTLEMENT, [f'{TRAIN}=[0.0],[0.0,2.5]'], to_flat(case({})))
    assert axes[TRAIN] == [[0.0], [0.0, 2.5]] and SETTLEMENT[TRAIN][1] == [0, 2.5, 17.5, 20]
    with pytest.raises(ParameterError):
        sweep_axes(SETTLEMENT, [f'{TRAIN}=[2.5,0.0]'], to_flat(case({})))


def test_settlement_passage_two_is_fig17s_second_passage():
    """The N-passage curve's second row is run_one's second passage (Fig. 17), to rounding.

    Every passage deforms further: increments -7.23e-5, -1.21e-5, -1.23e-5 m^2 on this
    coarse case (dx 0.2 m, 500 Hz) by the default method, stepping (superposition: -7.25e-5,
    -1.18e-5, -1.27e-5; with the load started on x = 0 instead of in the left domain it gave
    -7.26e-5, -1.18e-5, -7.23e-6): not shaken down after three.
    """
    first = study.run_one(FAST, passages=2)
    curve = study.run(FAST, study='settlement', passages=3)
    rows = curve['rows']
    assert curve['status'] == 'ok' and [r['passage'] for r in rows] == [1, 2, 3]
    for name in ('A_pl', 'w_pl_min', 'events', 'P_max_norm', 'E_in', 'dE_in'):
        # to rounding, not bit for bit: a cold numba cache compiles the law anew, and the
        # second passage's sums may round differently (1 ulp seen)
        assert rows[0][name] == pytest.approx(first[name], rel=1e-12, abs=0), name
        assert rows[1][name] == pytest.approx(first[f'{name}_2'], rel=1e-12, abs=0), name
    increments = np.diff([0.0] + [r['A_pl'] for r in rows])
    assert np.all(increments < 0) and np.all(np.abs(increments[1:]) < 0.25 * abs(increments[0]))
    assert rows[2]['zone_from'] <= rows[2]['zone_to'] < FAST['domain.L']
    verdict = study.shakedown([r['A_pl'] for r in rows])
    assert verdict == {k: curve[k] for k in verdict}
    assert verdict['rate_last'] == pytest.approx(increments[2])
    assert verdict['shakedown'] is (verdict['growth_last'] < study.SHAKEDOWN_TOL)


@pytest.mark.slow
def test_a_settlement_verdict_says_where_the_passages_stopped():
    """A curve cut short by yielding at the domain's end says so, not "undecided (nan %)"."""
    from transrad_ros.cli.study import verdict
    rows = [{'A_pl': -1e-3}, {'A_pl': -3e-3}]
    grown = {'rows': rows, **study.shakedown([r['A_pl'] for r in rows]), 'status': 'ok'}
    assert verdict(grown) == 'still growing (last passage 66.67% of A_pl, -0.002 m^2)'
    cut = {'rows': [], **study.shakedown([]), 'status': 'plastic_at_boundary'}
    assert verdict(cut) == ("yielded at the domain's end in passage 1 (plastic_at_boundary); "
                            'before it undecided')
    assert verdict({**grown, 'status': 'plastic_at_boundary'}).startswith(
        "yielded at the domain's end in passage 3 (plastic_at_boundary); before it still")


def test_settlement_writes_a_row_per_passage_the_curves_and_the_verdicts(tmp_path,
                                                                         monkeypatch):
    """transrad-study settlement on two of its cases (the single axle and the car at l_t
    0.1 m, zeta 0.05; 200 Hz, dx 0.2 m): results.csv, the figure, summary.json."""
    pytest.importorskip('dask.distributed')
    pytest.importorskip('matplotlib')
    from transrad_ros.cli import study as cli
    monkeypatch.setitem(cli.SETTLEMENT, cli.ZETA, [0.05])
    monkeypatch.setitem(cli.SETTLEMENT, cli.LT, [0.1])
    assert cli.main(['settlement', '--passages', '2', '--set', 'numerics.f_max=200',
                     '--set', 'domain.dx=0.2', '--workers', '1',
                     '--cache', str(tmp_path / 'cache'), '-o', str(tmp_path)]) == 0
    out = tmp_path / 'settlement'
    assert {'results.csv', 'summary.json', 'settlement.png', 'settlement.svg'} <= {
        p.name for p in out.iterdir()}
    with open(out / 'results.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert [(r['train.axle_offsets'], r['passage']) for r in rows] == [
        ('[0.0]', '1'), ('[0.0]', '2'),
        ('[0.0, 2.5, 17.5, 20.0]', '1'), ('[0.0, 2.5, 17.5, 20.0]', '2')]
    assert all(float(r['A_pl']) <= 0 for r in rows)
    cases = json.loads((out / 'summary.json').read_text())['cases']
    assert [c['shakedown'] in (True, False) for c in cases] == [True, True]
