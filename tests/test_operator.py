"""The factorised beam operator: Woodbury updates against a factorisation of the same operator."""
import numpy as np
import pytest

from transrad_ros.core.operator import MAX_ACTIVE, Factorised
from transrad_ros.core.params import from_flat
from transrad_ros.core.track import Track


@pytest.mark.parametrize('changed', [5, MAX_ACTIVE + 12])     # Woodbury; then a new reference
def test_solve_with_nodes_off_the_reference(changed):
    track = Track(from_flat({'domain.L': 20.0, 'domain.dx': 0.1, 'numerics.f_max': 250.0,
                             'transition.x_tc': 10.0}))
    rng = np.random.default_rng(1)
    n, M = len(track.grid.s), track.M
    f = rng.standard_normal((n, M)) + 1j * rng.standard_normal((n, M))
    c, k = track.c.copy(), track.k['A'].copy()
    nodes = rng.choice(np.arange(20, M - 20), changed, replace=False)
    k[nodes] *= rng.uniform(0.0, 3.0, changed)           # as branches B, C, D, S do
    c[nodes[::2]] *= 0.1
    band = (lambda c, k: track.op.band(c, k, track.rho))
    updated = Factorised(band, track.grid.s, track.c, track.k['A'])
    direct = Factorised(band, track.grid.s, c, k)
    assert np.allclose(updated.solve(f, c, k), direct.solve(f, c, k), rtol=1e-9, atol=0)
    assert updated._active.size == (changed if changed <= MAX_ACTIVE else 0)
