"""Convergence of the linear solution in dx at a fixed f_max (docs/convergence.md).

The observed order is the slope of a log-log fit of the error on three grids: on a
homogeneous track against the exact eigenfield, and on the abrupt jump of Fig. 7 against the
semi-analytical benchmark of Sect. 4.1 (core/benchmark.py), e(x) as in Eq. (75). The cubic
load kernel lets the coarsest grids carry the frequencies (the impulses are refused there).

Both mechanisms were switched off once to see these tests fail: with the load started at
x = 0 (``Track.lead`` returning 0) the homogeneous errors were 7.5e-3, 3.6e-3, 1.8e-3 (order
1.05) and 3.0e-3 on the issue's case; without the interface correction
(``operator.interface_correction`` giving no rows) the jump's errors against the cut
benchmark fell at order 2.3 (4.2e-2, 7.3e-3, 1.8e-3; soft side order 2.0).
"""
import numpy as np
import pytest

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.reference.benchmark import benchmark_for
from transrad_ros.core.analysis.error import relative_error
from transrad_ros.core.solvers.sequential import Simulation

FIG7 = shipped_config('fig7.yaml')
HOMOGENEOUS = ['transition.p=1.0', 'numerics.f_max=2000', 'numerics.load=cubic',
               'domain.L=20.0', 'transition.x_tc=10.0']
JUMP = ['numerics.load=cubic']


def observed_order(dx, errors) -> float:
    """Slope of log(error) against log(dx)."""
    return float(np.polyfit(np.log(dx), np.log(errors), 1)[0])


def eigenfield_error(sets, margin=2.5) -> float:
    """Largest e(x) against the exact eigenfield at nodes ``margin`` m or more from the ends."""
    sim = Simulation(load_params(FIG7, sets))
    res = sim.run()
    e = relative_error(res.w, sim.track.eigen[0](res.x[None, :] - res.x_load[:, None]))
    inner = (res.x >= margin - 1e-9) & (res.x <= res.x[-1] - margin + 1e-9)
    return float(e[inner].max())


def benchmark_error(sets, f_bench=None) -> tuple[float, float]:
    """Largest e(x) against the benchmark (cut at f_bench, default f_max): all, soft side."""
    params = load_params(FIG7, sets)
    res = Simulation(params).run()
    e = relative_error(res.w, benchmark_for(params, res.x, res.t, f_max=f_bench))
    return float(e.max()), float(e[res.x < params.transition.x_tc].max())


def test_homogeneous_track_converges_at_fourth_order():
    """Measured at 2000 Hz: 2.8e-3, 2.2e-4, 1.6e-5 at dx 0.2, 0.1, 0.05 m (order 3.7)."""
    dx = np.array([0.2, 0.1, 0.05])
    errors = [eigenfield_error(HOMOGENEOUS + [f'domain.dx={h}']) for h in dx]
    assert observed_order(dx, errors) > 3.3
    assert errors[-1] < 5e-5


@pytest.mark.slow
def test_homogeneous_track_matches_the_eigenfield_on_the_fig7_grid():
    """The issue's case, impulses, dx 0.05 m, 2000 Hz: 2.4e-5 (1.9e-3 at x = 5 m before)."""
    error = eigenfield_error(['transition.p=1.0', 'numerics.f_max=2000', 'domain.dx=0.05'])
    assert error < 6e-5


@pytest.mark.slow
def test_jump_converges_against_the_benchmark_cut_at_the_same_frequency():
    """The method's own error at 2000 Hz; measured max e 4.2e-2, 3.7e-3, 2.3e-4 (the stiff
    side's, order 3.8) and soft side 5.4e-3, 2.6e-4, 2.1e-5 at dx 0.2, 0.1, 0.05 m."""
    dx = np.array([0.2, 0.1, 0.05])
    errors = np.array([benchmark_error(JUMP + ['numerics.f_max=2000', f'domain.dx={h}'])
                       for h in dx])
    assert observed_order(dx, errors[:, 0]) > 3.2
    assert observed_order(dx, errors[:, 1]) > 3.2
    assert errors[-1, 0] < 7e-4


@pytest.mark.slow
def test_fig7_converges_against_the_resolved_benchmark():
    """4000 Hz against the benchmark resolved to 8000 Hz: what a user gets.

    Measured max e 6.5e-3, 8.5e-4, 5.4e-5 at dx 0.1, 0.05, 0.025 m (order 3.4, the stiff
    side's), soft side 7.3e-4, 5.5e-5, 6.0e-6. Without the interface correction 7.5e-3 and
    1.9e-3 at dx 0.1, 0.05 m; the issue measured 9.8e-3 at dx 0.05 m (impulses) before both.
    """
    dx = np.array([0.1, 0.05, 0.025])
    errors = np.array([benchmark_error(JUMP + ['numerics.f_max=4000', f'domain.dx={h}'],
                                       f_bench=8000.0) for h in dx])
    assert observed_order(dx, errors[:, 0]) > 3.0
    assert errors[1, 0] < 1e-3


def interface_residual(dx: float, corrected: bool) -> float:
    """Largest residual of Z(s) w = f near the jump, relative to |k w|, w the exact field.

    w is the benchmark's Fourier-domain field at 300 Hz (s = i omega); rows within 8 nodes of
    x_j = 25 m.
    """
    from transrad_ros.core.reference.benchmark import frequency_response
    from transrad_ros.core.linear.boundary import wavenumber
    from transrad_ros.core.linear.operator import BAND, BeamOperator
    from transrad_ros.core.model.params import scaled
    params = load_params(FIG7, [f'domain.dx={dx}'])
    sc = scaled(params)
    k_l, k_r = sc.k_soft['A'], params.transition.p * sc.k_soft['A']
    c_l, c_r = (2 * params.foundation.zeta * np.sqrt(sc.rho * k) for k in (k_l, k_r))
    M, x_j, omega = params.nodes(), params.transition.x_tc, 2 * np.pi * 300.0
    x = np.arange(M) * dx
    w = frequency_response(x, [omega], rho=sc.rho, F0=sc.F0, v=sc.v, k_left=k_l, c_left=c_l,
                           k_right=k_r, c_right=c_r, x_j=x_j)[0]
    s = np.array([1j * omega])
    ends = [wavenumber(s, sc.rho, c, k) for c, k in ((c_l, k_l), (c_r, k_r))]
    op = BeamOperator(M, dx, s, *ends, (x_j, k_r - k_l, c_r - c_l) if corrected else None)
    side = np.sign(np.round((x - x_j) / dx))
    k = np.where(side < 0, k_l, np.where(side > 0, k_r, 0.5 * (k_l + k_r)))
    c = np.where(side < 0, c_l, np.where(side > 0, c_r, 0.5 * (c_l + c_r)))
    R = op.band(c, k, sc.rho)[..., 0]
    rows = np.flatnonzero(np.abs(x - x_j) < 8 * dx)
    Zw = [R[i] @ w[i - BAND:i + BAND + 1] for i in rows]
    f = -(sc.F0 / sc.v) * np.exp(-1j * omega * x[rows] / sc.v)
    return float(np.abs(Zw - f).max() / np.abs(k[rows] * w[rows]).max())


def test_interface_correction_makes_the_rows_at_the_jump_consistent():
    """Against the benchmark's exact field: measured 5.4e-4, 1.4e-5, 5.3e-7 at dx 0.1, 0.05,
    0.025 m with the correction (order 5.0), 4.0e-2 at each without (no convergence)."""
    dx = np.array([0.1, 0.05, 0.025])
    corrected = [interface_residual(h, True) for h in dx]
    assert observed_order(dx, corrected) > 4.0
    assert corrected[-1] < 1.5e-6
    assert min(interface_residual(h, False) for h in dx) > 0.02
