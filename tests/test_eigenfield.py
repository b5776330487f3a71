"""Eigenfield (Eq. 34, App. B) against closed forms and the jump conditions."""
import numpy as np
import pytest

from transrad_ros.core.model.eigenfield import Approach, Eigenfield, TrainField, c_min
from transrad_ros.core.model.params import Params, scaled

P = Params()
S = scaled(P)
BETA = (S.k_soft['A'] / 4) ** 0.25
W_STATIC = S.F0 / (8 * BETA ** 3)              # F/(8 EI beta^3), scaled units


def field(speed_ratio, zeta):
    c = 2 * zeta * np.sqrt(S.rho * S.k_soft['A'])
    v = speed_ratio * c_min(S.rho, S.k_soft['A'])
    return Eigenfield(S.rho, c, S.k_soft['A'], S.F0, v)


def test_static_limit():
    assert W_STATIC == pytest.approx(0.6443e-3, rel=1e-3)        # physics.md
    e = field(1e-3, 0.01)
    assert e(np.array([0.0]))[0] == pytest.approx(-W_STATIC, rel=1e-4)


@pytest.mark.parametrize('alpha', [0.3, 0.5, 0.7])
def test_undamped_closed_form(alpha):
    e = field(alpha, 1e-4)                                       # Fryba: -w_s/sqrt(1-a^2)
    assert e(np.array([0.0]))[0] == pytest.approx(-W_STATIC / np.sqrt(1 - alpha ** 2), rel=1e-3)


@pytest.mark.parametrize('zeta, w_max', [(0.05, -1.8586e-3), (0.20, -1.1581e-3)])
def test_reference_peaks(zeta, w_max):
    assert field(0.95, zeta).peak()[1] == pytest.approx(w_max, rel=2e-4)   # physics.md


def test_jump_conditions_and_realness():
    e = field(0.95, 0.05)
    eps = np.array([-1e-10, 1e-10])
    for m in (0, 1, 2):
        left, right = e(eps, m)
        assert right == pytest.approx(left, abs=1e-8 * abs(S.F0))
    left, right = e(eps, 3)
    assert right - left == pytest.approx(-S.F0, rel=1e-8)
    xi = np.linspace(-20, 20, 101)
    z = xi[..., None]
    complex_sum = np.where(xi < 0,
                           np.sum(e.a_behind * np.exp(-1j * e.behind * z), -1),
                           np.sum(e.a_ahead * np.exp(-1j * e.ahead * z), -1))
    assert np.abs(complex_sum.imag).max() < 1e-12 * np.abs(complex_sum.real).max()


def test_equation_of_motion_away_from_load():
    """w'''' + rho v^2 w'' - c v w' + k w = 0 in the moving frame."""
    e = field(0.95, 0.05)
    xi = np.array([-3.0, -0.5, 0.4, 2.0])
    res = e(xi, 4) + e.rho * e.v ** 2 * e(xi, 2) - e.c * e.v * e(xi, 1) + e.k * e(xi, 0)
    assert np.abs(res).max() < 1e-10 * np.abs(e.k * e(xi, 0)).max()


def test_approach_is_the_train_field_evaluated_at_each_point():
    """The factored field of an approaching train against the axles' sum, point by point."""
    e = field(0.95, 0.05)
    offsets = np.array([0.0, 2.5, 17.5, 20.0, 24.5, 27.0, 42.0, 44.5])
    train = TrainField(e, offsets, np.linspace(1.0, 0.5, offsets.size))
    x = np.linspace(0.0, 50.0, 1251)
    approach = Approach(train, x)
    for x_lead in (-30.0, -10.0, -0.5, 0.0):
        w, w_dot = approach(x_lead)
        assert np.abs(w - train(x - x_lead)).max() < 1e-14 * np.abs(w).max()
        assert np.abs(w_dot - train.velocity(x - x_lead)).max() < 1e-14 * np.abs(w_dot).max()
    with pytest.raises(ValueError, match='has reached the points'):
        approach(0.1)
