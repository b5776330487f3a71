"""Shared fixtures: small, fast cases; and the knockouts of tests/knockouts.py."""
import os

import pytest

from transrad_ros.core.model.params import Params, with_overrides


def pytest_configure(config):
    """Switch off the mechanism named by TRANSRAD_KNOCKOUT, if any (tests/knockouts.py)."""
    name = os.environ.get('TRANSRAD_KNOCKOUT')
    if name:
        from knockouts import apply
        apply(name)


@pytest.fixture(scope='session')
def homogeneous_case():
    """Return a homogeneous track (p = 1), 20 m domain: the eigenfield is the exact answer."""
    return with_overrides(Params(), transition={'p': 1.0, 'x_tc': 10.0},
                          domain={'L': 20.0, 'dx': 0.05}, numerics={'tail': 10.0})
