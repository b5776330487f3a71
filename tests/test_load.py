"""Load kernels (core/load.py): shape, moments and transforms against quadrature."""
import numpy as np
import pytest
from scipy.integrate import quad

from transrad_ros.core.model.load import CUBIC, HAT


def phi(kernel, r):
    j = np.searchsorted(kernel.knots, r) - 1
    return kernel.pieces[j](r) if 0 <= j < len(kernel.pieces) else 0.0


@pytest.mark.parametrize('kernel', [HAT, CUBIC], ids=['hat', 'cubic'])
def test_kernel_shares_the_load_out_exactly(kernel):
    """Partition of unity (so the spectrum vanishes at v/dx), interpolation, unit impulse."""
    for r in np.linspace(0.0, 1.0, 7):
        assert sum(phi(kernel, r - i) for i in range(-3, 4)) == pytest.approx(1.0, abs=1e-14)
    assert [phi(kernel, float(i)) for i in range(-2, 3)] == [0.0, 0.0, 1.0, 0.0, 0.0]
    moments = kernel.moments(-5.0)
    assert moments[0] == pytest.approx(1.0) and moments[1] == pytest.approx(0.0, abs=1e-15)
    z = 2j * np.pi * np.arange(1, 4)                     # the node-passing frequency, harmonics
    assert np.abs(kernel.transform(z, -kernel.support)).max() < 1e-12


def test_cubic_kernel_has_no_second_moment():
    """Why 'cubic' exists: the hat's second moment 1/6 lowers the peak under the load."""
    assert HAT.moments(-5.0)[2] == pytest.approx(1 / 6)
    assert CUBIC.moments(-5.0)[2] == pytest.approx(0.0, abs=1e-14)


@pytest.mark.parametrize('kernel', [HAT, CUBIC], ids=['hat', 'cubic'])
@pytest.mark.parametrize('z', [0.004 + 0.3j, 0.5 + 0.9j, 1.5 + 3j, 0.01 + 6.5j])
@pytest.mark.parametrize('r0', [-5.0, -0.4, 0.7])
def test_transform_matches_quadrature(kernel, z, r0):
    """int_r0^inf phi(r) exp(-z r) dr: the series (|z| <= 1) and the exact sum (|z| > 1)."""
    lo, hi = max(r0, -kernel.support), kernel.support
    parts = [quad(lambda r, f=f: f(phi(kernel, r) * np.exp(-z * r)), lo, hi,
                  points=list(kernel.knots), limit=200)[0] for f in (np.real, np.imag)]
    assert kernel.transform(np.array([z]), r0)[0] == pytest.approx(parts[0] + 1j * parts[1],
                                                                   abs=1e-13)
