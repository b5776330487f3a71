"""The twisted factorisation without pivoting against LAPACK's banded solver with pivoting."""
import numpy as np
import pytest
from scipy.linalg import solve_banded

from transrad_ros.core.linear.operator import BAND, Factorised
from transrad_ros.core.model.params import from_flat
from transrad_ros.core.linear.track import Track


def lapack_solve(R, f):
    """Solve each frequency's banded system by rows R (M, 2 BAND + 1, n) with zgbsv."""
    M, width, n = R.shape
    x = np.empty_like(f)
    for j in range(n):
        ab = np.zeros((width, M), dtype=complex)
        for d in range(width):
            off = d - BAND                          # column i + off
            rows = np.arange(max(0, -off), min(M, M - off))
            ab[BAND - off, rows + off] = R[rows, d, j]
        x[:, j] = solve_banded((BAND, BAND), ab, f[:, j])
    return x


@pytest.fixture(scope='module')
def track():
    return Track(from_flat({'domain.L': 20.0, 'domain.dx': 0.1, 'numerics.f_max': 250.0,
                            'transition.x_tc': 10.0}))


@pytest.mark.parametrize('where', ['none', 'middle', 'spread', 'moved'])
def test_solve_matches_pivoted_lapack(track, where):
    """Nodes off the reference, as branches B, C, D (stiffer) and S (k = 0, small c) make."""
    rng = np.random.default_rng(1)
    n, M = len(track.grid.s), track.M
    c, k = track.c.copy(), track.k['A'].copy()
    nodes = {'none': [], 'middle': [98, 100, 101, 104], 'spread': [30, 95, 170],
             'moved': [120, 122]}[where]
    nodes = np.array(nodes, dtype=int)
    k[nodes] *= rng.uniform(1.0, 3.0, nodes.size)
    k[nodes[::2]] = 0.0                                   # separated
    c[nodes[::2]] *= 0.01
    band = (lambda c, k: track.op.band(c, k, track.rho))
    fac = Factorised(band, track.grid.s, track.c, track.k['A'])
    if where == 'moved':                    # a first event elsewhere fixes the middle block
        c0, k0 = track.c.copy(), track.k['A'].copy()
        k0[[60, 61]] *= 2.0
        fac.solve(np.ones((M, n), dtype=complex), c0, k0)
        assert fac.window[1] < 120
    f = rng.standard_normal((M, n)) + 1j * rng.standard_normal((M, n))
    expected = lapack_solve(band(c, k), f)
    got = fac.solve(f.copy(), c, k)
    assert nodes.size == 0 or fac.window[0] <= nodes.min() <= nodes.max() <= fac.window[1]
    err = np.abs(got - expected).max(axis=0) / np.abs(expected).max(axis=0)
    assert err.max() < 1e-10


def test_a_zero_pivot_is_refused_with_its_place():
    """No pivoting: a vanishing pivot must stop the factorisation, not divide by it."""
    from transrad_ros.core.linear.operator import _Sweep
    rng = np.random.default_rng(2)
    R = rng.standard_normal((20, 2 * BAND + 1, 3)) + 0j
    R[:, BAND] += 50.0                            # diagonally dominant ...
    R[7, BAND, 1] = 0.0                           # ... but one row's own pivot
    R[7, :BAND, 1] = 0.0                          # that no earlier row changes
    R[1:7, BAND + 1:, 1] = 0.0
    with pytest.raises(np.linalg.LinAlgError, match='row 7, frequency index 1'):
        _Sweep(R, 20)


@pytest.mark.parametrize('rows', [[0], [3, 4, 5], [100, 101], [196, 197, 198, 199, 200]])
def test_coupled_columns_are_the_nonzeros_of_z(track, rows):
    """``coupled`` gives the columns that rows of Z(s) reach, Z's own nonzeros.

    The 9-point stencil's 4 either side in the interior, further at the ends (ghosts
    eliminated, the semi-infinite domains' dynamic stiffness); against Z's nonzeros at
    every frequency, for random damping and stiffness.
    """
    rng = np.random.default_rng(0)
    R = track.op.band(rng.random(track.M), rng.random(track.M), 1.0)
    rows = np.array(rows)
    i, d = np.nonzero(np.any(R[rows] != 0, axis=-1))
    assert np.array_equal(track.op.coupled(rows), np.unique(rows[i] + d - BAND))
    if rows.min() > 10 and rows.max() < track.M - 10:
        assert np.array_equal(track.op.coupled(rows), np.arange(rows.min() - 4, rows.max() + 5))
