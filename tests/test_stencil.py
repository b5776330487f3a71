"""Appendix A stencils: the printed weights, and their order of accuracy (log-log fit)."""
import numpy as np
import pytest

from transrad_ros.core.linear.stencil import (CENTRAL_D4, END_DERIVS, END_OFFSETS, HYBRID_D4_NODE1,
                                              HYBRID_D4_NODE2, fornberg)


def order(weights, offsets, deriv, f, df, x0=0.3, hs=(0.2, 0.1, 0.05)):
    """Slope of log error against log h; h is kept where round-off (~h^-deriv) is negligible."""
    hs = np.asarray(hs)
    err = [abs(weights @ f(x0 + h * offsets) / h ** deriv - df(x0)) for h in hs]
    return np.polyfit(np.log(hs), np.log(err), 1)[0]


def f(x):
    """exp: no derivative vanishes, so the leading error term cannot cancel at some h."""
    return np.exp(x)


DERIV = {m: np.exp for m in (1, 2, 3, 4)}


def test_printed_weights_are_the_nine_point_stencils():
    assert np.allclose(fornberg(range(-4, 5), 4), CENTRAL_D4, atol=1e-14)
    assert np.allclose(fornberg(range(-2, 7), 4), HYBRID_D4_NODE1, atol=1e-14)
    assert np.allclose(fornberg(range(-3, 6), 4), HYBRID_D4_NODE2, atol=1e-14)


def test_central_fourth_derivative_is_sixth_order():
    assert order(CENTRAL_D4, np.arange(-4, 5), 4, f, DERIV[4],
                 hs=(0.4, 0.2, 0.1)) == pytest.approx(6.0, abs=0.2)


@pytest.mark.parametrize('weights, offsets', [(HYBRID_D4_NODE1, np.arange(-2, 7)),
                                              (HYBRID_D4_NODE2, np.arange(-3, 6))])
def test_hybrid_fourth_derivative_is_fifth_order(weights, offsets):
    """Nine points, off-centre: one order less than the central stencil."""
    assert order(weights, offsets, 4, f, DERIV[4]) == pytest.approx(5.0, abs=0.3)


@pytest.mark.parametrize('m, expected', [(1, 8.0), (2, 7.0), (3, 6.0)])
def test_boundary_derivatives(m, expected):
    assert order(END_DERIVS[m], END_OFFSETS, m, f, DERIV[m]) >= expected - 0.4
