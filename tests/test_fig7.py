"""Fig. 7: the linear limit against the semi-analytical benchmark (Sect. 4.1, Eq. 75).

A coarser grid than the paper's (dx = 0.1 m, f_max up to 500 Hz) keeps the test fast; the
full study is `transrad-fig7` and its numbers are in the README. Slow: 46 s.
"""
import pytest

from transrad_ros.cli.fig7 import study
from transrad_ros.config import load_params, shipped_config

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def rows():
    params = load_params(shipped_config('fig7.yaml'), ['domain.dx=0.1'])
    out = {}
    for n in (10, 100):
        table, _ = study(params, [250.0, 500.0], events=n, f_resolved=4000.0)
        out.update({(r['f_max_hz'], r['events']): r for r in table})
    return out


def test_error_falls_as_the_maximum_frequency_rises(rows):
    for n in (0, 10):
        assert rows[500.0, n]['max_e_resolved'] < 0.25 * rows[250.0, n]['max_e_resolved']
        assert rows[500.0, n]['max_e_cut'] < 0.5 * rows[250.0, n]['max_e_cut']
    assert rows[500.0, 0]['max_e_resolved'] < 3e-2


def test_ten_artificial_events_cost_little_accuracy(rows):
    """Restarts add their own error, which the start no longer hides.

    Measured at 500 Hz: max e_cut 4.9e-3 without events, 2.3e-2 with 10 (before the start in
    the left domain, Track.lead: 2.1e-2 and 2.7e-2); against the resolved benchmark 2.3e-2
    and 2.9e-2.
    """
    assert rows[500.0, 10]['max_e_cut'] < 3e-2
    assert rows[500.0, 10]['max_e_resolved'] < 1.5 * rows[500.0, 0]['max_e_resolved']


def test_hundred_artificial_events_cost_little_accuracy(rows):
    """Measured at 500 Hz: max e_cut 4.0e-2 with 100 events (4.1e-2 before Track.lead)."""
    assert rows[500.0, 100]['max_e_cut'] < 5e-2
    assert rows[500.0, 100]['max_e_resolved'] < 2.0 * rows[500.0, 0]['max_e_resolved']
