"""The twisted banded factor of the stepping solver's step matrix, against LAPACK."""
import numpy as np
import pytest
from scipy.linalg import solveh_banded

from transrad_ros.core.linear import banded
from transrad_ros.core.linear.stencil import CENTRAL_D4


def step_matrix(n, rng):
    """A step matrix of the 9-point stencil (dx 0.04 m) with a diagonal varying by node."""
    d4 = CENTRAL_D4[4:] / 0.04 ** 4
    return d4, d4[0] + 2e5 * (1.0 + rng.random(n))


def lapack(d4, diagonal, b):
    ab = np.zeros((banded.BAND + 1, diagonal.size))
    ab[banded.BAND] = diagonal
    for d in range(1, banded.BAND + 1):
        ab[banded.BAND - d, d:] = d4[d]
    return solveh_banded(ab, b)


@pytest.mark.parametrize('n', [12, 13, 14, 15, 2001, 2002])
def test_the_factor_solves_as_lapack(n):
    """Small and step-sized matrices, both halves equal or the bottom one row longer:
    agreement to 1e-12 (measured 3e-15)."""
    rng = np.random.default_rng(n)
    d4, diagonal = step_matrix(n, rng)
    b = rng.standard_normal(n)
    x = banded.solve(banded.factor(diagonal, d4), d4, b)
    ref = lapack(d4, diagonal, b)
    assert np.abs(x - ref).max() < 1e-12 * np.abs(ref).max()


def test_a_solve_may_overwrite_its_right_hand_side():
    """solve_into with x = b gives the solution (the stepping solver's step does so)."""
    rng = np.random.default_rng(3)
    d4, diagonal = step_matrix(101, rng)
    b = rng.standard_normal(101)
    ref = lapack(d4, diagonal, b)
    banded.solve_into(banded.factor(diagonal, d4), d4, b, b)
    assert np.abs(b - ref).max() < 1e-12 * np.abs(ref).max()


def test_too_small_a_matrix_is_refused():
    """Fewer than 3 BAND rows leave no room for the two halves and the middle."""
    d4, diagonal = step_matrix(banded.SMALLEST - 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match='3 BAND'):
        banded.factor(diagonal, d4)


@pytest.mark.parametrize('rows', [(3, 9), (990, 1010), (995, 1003), (998, 1001), (1998, 2000),
                                  (0, 2000)])
def test_a_refactor_is_the_factor_of_the_changed_matrix(rows):
    """Rows changed at the start, across and inside the middle, at the end, everywhere: the
    updated factor solves as the changed matrix (to round-off: the rows it leaves are those
    the change no longer reaches, measured some 30 rows past the last changed one)."""
    rng = np.random.default_rng(7)
    n = 2001
    d4, diagonal = step_matrix(n, rng)
    F = banded.factor(diagonal, d4)
    first, last = rows
    diagonal[first:last + 1] += 5e6 * rng.random(last + 1 - first)
    recomputed = banded.refactor(diagonal, d4, F, first, last)
    assert recomputed <= min(n, last + 1 - first + 100)
    b = rng.standard_normal(n)
    ref = lapack(d4, diagonal, b)
    assert np.abs(banded.solve(F, d4, b) - ref).max() < 1e-12 * np.abs(ref).max()
    assert np.abs(banded.solve(banded.factor(diagonal, d4), d4, b) - ref).max() < \
        1e-12 * np.abs(ref).max()


@pytest.mark.parametrize('n', [2001, 2002])
def test_a_solve_near_a_few_rows_is_the_whole_solve_there(n):
    """A right-hand side on 3 rows in either half, solved on the 200 rows about them with
    that half's factor alone (banded.solve_near, as the stepping solver's re-solve does):
    the whole matrix's solution there (LAPACK's), to 1e-13 of its peak (measured 7e-16).
    With the top's factor for rows of the bottom it is off by more than 1e-3 (checked
    once)."""
    rng = np.random.default_rng(n)
    d4, diagonal = step_matrix(n, rng)
    factor = banded.factor(diagonal, d4)
    m = factor.top.shape[1] - banded.BAND
    for row in (m // 2, n - m // 2):
        b = np.zeros(n)
        b[row:row + 3] = rng.standard_normal(3)
        ref = lapack(d4, diagonal, b)
        first, last = row - 100, row + 102
        if last < m:
            x = b[first:last + 1].copy()
            banded.solve_near(factor.top, x, first)
        else:
            x = b[first:last + 1][::-1].copy()
            banded.solve_near(factor.bottom, x, n - 1 - last)
            x = x[::-1]
        assert np.abs(x - ref[first:last + 1]).max() < 1e-13 * np.abs(ref).max()


@pytest.mark.parametrize('n', [2001, 2002])
def test_a_solve_across_the_middle_is_the_whole_solve_on_its_rows(n):
    """A right-hand side on rows about the middle ones (on one side, on both), solved on
    rows reaching across them (banded.solve_across, as the stepping solver's re-solve
    does): the whole matrix's solution on those rows (LAPACK's), to 1e-13 of its peak, on
    200 rows about it and on rows ending 2 rows past it, where the solution has not decayed
    at all: the substitutions run from zero at the rows' ends towards the middle, so they
    are exact, not truncated."""
    rng = np.random.default_rng(n + 1)
    d4, diagonal = step_matrix(n, rng)
    factor = banded.factor(diagonal, d4)
    m = factor.top.shape[1] - banded.BAND
    for rows in ([m - 40, m - 39, m - 38], [m - 3, m + 1, m + 6], [m + 20, m + 21]):
        b = np.zeros(n)
        b[rows] = rng.standard_normal(len(rows))
        ref = lapack(d4, diagonal, b)
        for first, last in ((min(rows) - 100, max(rows) + 100),
                            (min(min(rows) - 2, m - banded.BAND),
                             max(max(rows) + 2, m + 2 * banded.BAND - 1))):
            x = b.copy()
            banded.solve_across(factor, d4, x, first, last)
            error = np.abs(x[first:last + 1] - ref[first:last + 1]).max()
            assert error < 1e-13 * np.abs(ref).max(), (rows, first, last, error)
            assert np.array_equal(x[:first], b[:first])
            assert np.array_equal(x[last + 1:], b[last + 1:])
