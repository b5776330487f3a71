"""Shared fixtures: small, fast cases."""
import pytest

from transrad_ros.core.params import Params, with_overrides


@pytest.fixture(scope='session')
def homogeneous_case():
    """Return a homogeneous track (p = 1), 20 m domain: the eigenfield is the exact answer."""
    return with_overrides(Params(), transition={'p': 1.0, 'x_tc': 10.0},
                          domain={'L': 20.0, 'dx': 0.05}, numerics={'tail': 10.0})
