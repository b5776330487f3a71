"""Parameters: Table 1 defaults, derived speeds, refusals that name the field."""
import pytest

from transrad_ros.core.model.params import ParameterError, Params, from_flat, from_nested, to_flat
from transrad_ros.core.linear.track import Track


def test_defaults_are_table_1_and_c_min():
    p = Params()
    assert (p.beam.EI, p.beam.rho, p.load.F0) == (6.42e6, 268.33, 80e3)
    assert (p.foundation.k_A, p.foundation.k_B, p.foundation.k_C, p.foundation.k_D) == (
        83.33e6, 158.33e6, 233.33e6, 83.33e6)
    assert (p.transition.p, p.foundation.q) == (5.0, 1.1)
    assert p.soft_c_min() == pytest.approx(415.207, abs=1e-3)      # physics.md
    assert p.velocity() == pytest.approx(0.95 * 415.207, abs=1e-3)


@pytest.mark.parametrize('name, value, fragment', [
    ('load.speed', -1.0, 'load.speed'),
    ('foundation.zeta', 1.5, 'foundation.zeta'),
    ('foundation.q', 0.9, 'foundation.q'),
    ('domain.dx', 0.0, 'domain.dx'),
    ('transition.direction', 'up', 'transition.direction'),
    ('numerics.load', 'spline', 'numerics.load'),
    ('numerics.f_max', float('nan'), 'numerics.f_max'),
    ('beam.EI', 'abc', 'beam.EI'),
    ('nonsense.x', 1.0, 'nonsense.x'),
])
def test_invalid_values_are_refused_by_name(name, value, fragment):
    with pytest.raises(ParameterError, match=fragment.replace('.', r'\.')):
        from_flat({name: value})


def test_flat_and_nested_round_trip():
    p = from_nested({'load': {'speed': 1.0}, 'transition': {'l_t': 2.0}})
    assert p.load.speed == 1.0 and p.transition.l_t == 2.0
    assert from_flat(to_flat(p)) == p


def test_a_frequency_band_the_grid_cannot_carry_is_refused():
    """kappa(f_max) dx <= 2: dx 0.2 m carries 2000 Hz but not 4000 Hz (see Track)."""
    fast = {'domain.dx': 0.2, 'load.speed': 1.7}           # v / dx clear of f_max
    Track(from_flat({**fast, 'numerics.f_max': 2000.0}))
    with pytest.raises(ParameterError, match=r'numerics\.f_max = 4000.*domain\.dx <= 0\.157'):
        Track(from_flat({**fast, 'numerics.f_max': 4000.0}))


def test_a_load_passing_the_nodes_within_the_band_is_refused():
    """f_max <= 0.6 v/dx: at 0.95 c_min (394 m/s) dx 0.2 m carries 1000 Hz, not 2000 Hz."""
    Track(from_flat({'domain.dx': 0.2, 'numerics.f_max': 1000.0}))
    with pytest.raises(ParameterError, match=r'load\.speed = 394\.4 m/s.*domain\.dx <= 0\.118'
                       r'.*numerics\.load = hat'):
        Track(from_flat({'domain.dx': 0.2, 'numerics.f_max': 2000.0}))


def test_the_hat_load_may_pass_the_nodes_within_the_band():
    """f_max <= 2 v/dx with numerics.load = hat: its spectrum vanishes at v/dx."""
    hat = {'numerics.load': 'hat', 'numerics.f_max': 2000.0}
    Track(from_flat({**hat, 'domain.dx': 0.2}))
    with pytest.raises(ParameterError, match=r'load\.speed = 197\.2 m/s.*numerics\.load = hat'):
        Track(from_flat({**hat, 'domain.dx': 0.2, 'load.speed': 0.475}))


def test_every_parameter_is_described():
    from transrad_ros.core.model.describe import PARAMETERS

    assert list(PARAMETERS) == list(to_flat(Params()))
    assert all(spec.description and spec.constraint for spec in PARAMETERS.values())


def test_the_commands_help_lists_every_parameter_with_its_unit(capsys):
    from transrad_ros.cli import simulate
    from transrad_ros.core.model.describe import PARAMETERS

    with pytest.raises(SystemExit):
        simulate.parse(['--help'])
    out = capsys.readouterr().out
    for name, spec in PARAMETERS.items():
        assert f'  {name} = ' in out and spec.description in out, name
    assert 'beam.EI = 6420000.0 [N m^2]' in out


def test_the_readme_parameter_table_is_generated_from_the_metadata():
    from pathlib import Path

    from transrad_ros.config import parameter_table

    readme = (Path(__file__).resolve().parents[1] / 'README.md').read_text()
    assert parameter_table() in readme


def test_the_default_resolution_is_the_one_for_half_a_percent():
    """dx 0.04 m, 1000 Hz: A_pl within 0.5 % at Fig. 8, zeta 0.20, 1.05 c_min (issue 13).

    The code's defaults, the studies' and the shipped single-axle cases share it; the
    impulses' passing check then admits speeds down to 1000 Hz * 0.04 m / 0.6 = 0.16 c_min.
    """
    from transrad_ros.config import load_params, shipped_config
    from transrad_ros.core.analysis.study import STUDY_DEFAULTS, case
    from transrad_ros.core.linear.track import check_resolution
    p = Params()
    assert (p.domain.dx, p.band_limit()) == (0.04, 1000.0)
    assert STUDY_DEFAULTS == {'domain.dx': 0.04, 'numerics.f_max': 0.0}
    assert case({}).band_limit() == 1000.0
    assert case({'numerics.method': 'sequential'}).band_limit() == 3000.0    # its own
    for name in ('soft_to_stiff', 'stiff_to_soft', 'train_single_axle', 'train_bogie'):
        shipped = load_params(shipped_config(f'{name}.yaml'))
        assert (shipped.domain.dx, shipped.band_limit()) == (0.04, 1000.0), name
    check_resolution(case({'load.speed': 0.17}))
    with pytest.raises(ParameterError, match='load.speed'):
        check_resolution(case({'load.speed': 0.15}))


def test_the_sequential_method_has_a_band_limit_of_its_own():
    """f_max 0 is the method's own: 0.3 v / dx for the sequential method, rounded up, >= 2000 Hz.

    At 0.95 c_min = 394.4 m/s and dx 0.04 m, v / dx is 9861 Hz: 3000 Hz, where Fig. 8's A_pl
    is 0.35 % from the converged value against 2.4 % short at 1000 Hz (docs/convergence.md).
    An explicit numerics.f_max is kept whatever the method.
    """
    from transrad_ros.config import load_params, shipped_config
    fig8 = load_params(shipped_config('soft_to_stiff.yaml'))
    assert fig8.numerics.f_max == 0.0 and fig8.band_limit() == 1000.0
    sequential = from_flat({'numerics.method': 'sequential'}, fig8)
    assert sequential.band_limit() == 3000.0
    assert Track(sequential).grid.omega[-1] >= 2 * 3.14159 * 3000.0
    fast = from_flat({'load.speed': 1.05}, sequential)
    assert fast.band_limit() == 3500.0            # 0.3 * 436 / 0.04 = 3270 Hz, rounded up
    assert from_flat({'numerics.f_max': 2500.0}, sequential).band_limit() == 2500.0
    coarse = from_flat({'domain.dx': 0.1}, sequential)
    assert coarse.band_limit() == 2000.0          # never below SEQUENTIAL_F_MIN


def test_the_sequential_method_takes_the_cubic_load_of_its_own():
    """numerics.load '' is the method's own: impulses, and the cubic kernel for the
    sequential method (docs/convergence.md); an explicit load is kept whatever the method."""
    fig8 = Params()
    assert fig8.numerics.load == '' and fig8.load_model() == 'impulse'
    sequential = from_flat({'numerics.method': 'sequential'}, fig8)
    assert sequential.load_model() == 'cubic'
    assert from_flat({'numerics.load': 'impulse'}, sequential).load_model() == 'impulse'
    with pytest.raises(ParameterError, match=r"numerics\.load"):
        from_flat({'numerics.load': 'point'}, fig8)
