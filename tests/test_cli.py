"""Every batch command refuses a bad parameter in one line and an exit code.

A refusal names the command and the parameter on one line of stderr: a value out of range
(caught when the case is read) and one the track refuses (a grid too coarse for f_max,
caught when the solver is set up; transrad-fig7 and transrad-snapshots printed a traceback,
transrad-study its Dask worker's log before its line).
"""
import pytest

from transrad_ros.cli import fig7, simulate, snapshots, study
from transrad_ros.config import shipped_config

FIG7 = str(shipped_config('fig7.yaml'))
COARSE = ['--set', 'domain.dx=0.1', '--set', 'numerics.f_max=4000']


def refusal(capsys, main, argv):
    """Run a command's main; return (exit code, stderr lines)."""
    code = main(argv)
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize('prog, main, argv', [
    ('transrad-simulate', simulate.main, [FIG7]),
    ('transrad-fig7', fig7.main, ['--f-max', '500']),
    ('transrad-snapshots', snapshots.main, [FIG7]),
    ('transrad-study', study.main, ['fig13']),
])
def test_a_value_out_of_range_is_refused_in_one_line(capsys, tmp_path, prog, main, argv):
    code, err = refusal(capsys, main, argv + ['--set', 'domain.dx=-1', '-o', str(tmp_path)])
    assert code == 2
    assert len(err) == 1 and err[0].startswith(f'{prog}: ') and 'domain.dx' in err[0]


@pytest.mark.parametrize('prog, main, argv', [
    ('transrad-simulate', simulate.main, [FIG7]),
    ('transrad-fig7', fig7.main, ['--f-max', '4000']),
    ('transrad-snapshots', snapshots.main, [FIG7]),
    ('transrad-study', study.main, ['fig13', '--workers', '1']),
])
def test_a_grid_the_track_refuses_is_refused_in_one_line(capsys, tmp_path, prog, main, argv):
    extra = ['--cache', str(tmp_path / 'cache')] if prog == 'transrad-study' else []
    code, err = refusal(capsys, main, argv + COARSE[:2] + ['-o', str(tmp_path)] + extra
                        + (COARSE[2:] if prog != 'transrad-fig7' else []))
    assert code == 2
    assert len(err) == 1 and err[0].startswith(f'{prog}: ') and 'numerics.f_max' in err[0]


def test_a_zone_too_large_is_refused_in_one_line(capsys, tmp_path, monkeypatch):
    """The superposition's memory refusal (ZoneTooLarge) is one line and exit code 3, naming
    the method to use instead; it was a traceback."""
    from transrad_ros.core.solvers import superposition
    monkeypatch.setattr(superposition, 'MEMORY_SHARE', 1e-6)
    code, err = refusal(capsys, simulate.main,
                        [str(shipped_config('soft_to_stiff.yaml')), '--set', 'domain.dx=0.1',
                         '--set', 'numerics.f_max=500', '--set', 'numerics.method=superposition',
                         '-o', str(tmp_path)])
    assert code == 3 and len(err) == 1
    assert err[0].startswith('transrad-simulate: the candidate set holds')
    assert 'numerics.method=stepping' in err[0]


def test_the_sequential_method_is_told_its_cost_before_it_runs(capsys, tmp_path, monkeypatch):
    """The stepping solver runs first on the sequential run's grid: its events foretell the
    restarts, each an interval of the whole domain. Above FORESIGHT_S (here 0 s) the run says
    so before it starts, in one line with the way out; summary.json holds the estimate."""
    import json
    from transrad_ros.core.analysis import crosscheck

    monkeypatch.setattr(crosscheck, 'FORESIGHT_S', 0.0)
    code = simulate.main([str(shipped_config('soft_to_stiff.yaml')), '--set', 'domain.dx=0.1',
                          '--set', 'numerics.f_max=500', '--set', 'numerics.method=sequential',
                          '-o', str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0 and len(err) == 2, err
    assert err[0].startswith('transrad-simulate: note: numerics.method=sequential solves the '
                             'whole domain again at every event')
    assert 'numerics.method=auto gives A_pl' in err[0]
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['sequential_foreseen_s'] > 0


def test_a_sequential_study_is_told_its_error_in_one_line(capsys, tmp_path):
    """A study by the paper's method (Fig. 8's single axle, dx 0.1 m, 1000 Hz, two passages):
    each passage also gets the stepping solver's A_pl from the same foundation, results.csv
    the relative difference (measured -2.3 and -6.0 %), and the case one warning line naming
    the passage, the resolution and what to set. (It was silent.)"""
    import csv

    code = study.main(['settlement', '--passages', '2', '--workers', '1',
                       '--axis', 'train.axle_offsets=[0.0]', '--axis', 'transition.l_t=0.1',
                       '--axis', 'foundation.zeta=0.05', '--set', 'numerics.method=sequential',
                       '--set', 'domain.dx=0.1', '--set', 'numerics.f_max=1000',
                       '--output', str(tmp_path / 'out'), '--cache', str(tmp_path / 'cache')])
    warned = [line for line in capsys.readouterr().err.splitlines() if 'warning' in line]
    assert code == 0 and len(warned) == 1, warned
    assert warned[0].startswith('transrad-study: warning: 1 axle(s), transition.l_t 0.1')
    assert 'passage 2: A_pl by numerics.method=sequential is -6.0 %' in warned[0]
    assert 'domain.dx 0.1 m, numerics.f_max 1000 Hz' in warned[0]
    with open(tmp_path / 'out' / 'settlement' / 'results.csv') as fh:
        rows = list(csv.DictReader(fh))
    apart = [float(r['A_pl_apart']) for r in rows]
    assert -0.03 < apart[0] < -0.02 and -0.07 < apart[1] < -0.05
    for r, e in zip(rows, apart):
        assert float(r['A_pl']) == pytest.approx((1 + e) * float(r['A_pl_stepping']), rel=1e-12)


def test_the_sequential_method_is_told_its_error_in_one_line(capsys, tmp_path):
    """Fig. 8 at dx 0.1 m, 500 Hz by the paper's method: 6.0 % short of the stepping solver on
    its grid (docs/convergence.md); the run says so in one line naming the resolution, and
    summary.json holds the estimate. (It was silent.)"""
    import json

    code = simulate.main([str(shipped_config('soft_to_stiff.yaml')), '--set', 'domain.dx=0.1',
                          '--set', 'numerics.f_max=500', '--set', 'numerics.method=sequential',
                          '-o', str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0 and len(err) == 1, err
    assert err[0].startswith('transrad-simulate: warning: A_pl by numerics.method=sequential')
    assert 'domain.dx 0.1 m, numerics.f_max 500 Hz' in err[0]
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert -0.07 < summary['sequential_error_estimate'] < -0.05
    assert summary['A_pl_m2'] == pytest.approx(
        (1 + summary['sequential_error_estimate']) * summary['A_pl_stepping_m2'], rel=1e-9)
