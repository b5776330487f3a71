"""Tests of the semi-analytical Fourier benchmark (Sect. 4.1), core/benchmark.py.

Reference values come from closed forms written out here (static beam on a Winkler foundation,
Fryba's undamped steady state, an independent finite-difference static solution) or from
docs/model.md (the paper's reference values); none is produced by the code under test.
"""
import math

import numpy as np
import pytest
from scipy.linalg import solve_banded

from transrad_ros.core.reference.benchmark import (benchmark_for, frequency_response,
                                                   homogeneous_steady_state,
                                                   piecewise_homogeneous_response)
from transrad_ros.core.model.params import Params, with_overrides

# Table 1, scaled by EI (physics.md).
EI = 6.42e6
RHO = 268.33 / EI
F0 = 80e3 / EI
K = 83.33e6 / EI
P_RATIO = 5.0
C_MIN = (4.0 * K / RHO ** 2) ** 0.25          # 415.207 m/s (physics.md)
BETA = (K / 4.0) ** 0.25
W_STATIC = F0 / (8.0 * BETA ** 3)             # 0.6443 mm (physics.md)
W_MAX_Z005 = -1.8586e-3                       # physics.md: w^e_max, 0.95 c_min, zeta = 0.05
W_MAX_Z020 = -1.1581e-3                       # physics.md: w^e_max, 0.95 c_min, zeta = 0.20


def damping(zeta, k=K):
    return 2.0 * zeta * math.sqrt(RHO * k)


def fryba(alpha, k=K):
    """Undamped steady state under the load, -w_static / sqrt(1 - alpha^2) (Fryba)."""
    beta = (k / 4.0) ** 0.25
    return -F0 / (8.0 * beta ** 3) / math.sqrt(1.0 - alpha ** 2)


def homogeneous(x, t, *, alpha, zeta, f_max):
    c = damping(zeta)
    return piecewise_homogeneous_response(
        x, t, rho=RHO, F0=F0, v=alpha * C_MIN, k_left=K, c_left=c, k_right=K, c_right=c,
        x_j=10.0, f_max=f_max)


def test_constants_match_physics_notes():
    assert C_MIN == pytest.approx(415.207, abs=1e-3)
    assert W_STATIC == pytest.approx(0.6443e-3, abs=5e-8)


# --- (1) homogeneous track: the closed-form steady state ---------------------------------
def test_static_limit():
    alpha = 0.02                                 # v = 8.3 m/s, dynamic correction alpha^2/2
    x = np.linspace(-3.0, 3.0, 61)
    w = homogeneous(x, [0.0], alpha=alpha, zeta=0.01, f_max=50.0)[0]
    assert np.argmin(w) == 30                    # peak under the load (x = v t = 0)
    assert w[30] == pytest.approx(-W_STATIC, rel=5e-4)
    assert w[30] == pytest.approx(fryba(alpha), rel=1e-4)
    # Static shape: w = -w_static exp(-beta|x|) (cos beta x + sin beta|x|).
    bx = BETA * np.abs(x)
    shape = -W_STATIC * np.exp(-bx) * (np.cos(bx) + np.sin(bx))
    assert np.max(np.abs(w - shape)) < 6e-4 * W_STATIC           # measured 2.5e-4


def test_fryba_half_critical_speed():
    alpha = 0.5
    x = np.linspace(-2.0, 2.0, 81)
    w = homogeneous(x, [0.0], alpha=alpha, zeta=0.001, f_max=1000.0)[0]
    assert w[40] == pytest.approx(fryba(alpha), rel=2e-4)       # t = 0: the load at x = 0
    assert w[40] == pytest.approx(-W_STATIC / math.sqrt(0.75), rel=2e-4)
    # the field moves with the load: w(x, t) depends on x - v t only
    shift = alpha * C_MIN * 0.02
    w2 = homogeneous(x + shift, [0.02], alpha=alpha, zeta=0.001, f_max=1000.0)[0]
    assert np.max(np.abs(w2 - w)) < 1e-12 * W_STATIC             # measured 2.4e-15


@pytest.mark.parametrize('zeta, f_max, reference, rel', [
    (0.05, 1000.0, W_MAX_Z005, 3e-4),           # the paper's cut (the brief asks 5e-3)
    (0.05, 4000.0, W_MAX_Z005, 4e-5),           # resolved: physics.md's 5 digits round
    (0.20, 4000.0, W_MAX_Z020, 6e-5),           # to 2.7e-5 and 4.3e-5 of these
])
def test_near_critical_reference(zeta, f_max, reference, rel):
    """Measured: 1.0e-4 at 1000 Hz, 1.0e-5 (zeta 0.05) and 2.6e-5 (0.20) at 4000 Hz."""
    x = np.linspace(-1.0, 0.5, 1501)             # the damped peak lags behind the load
    w = homogeneous(x, [0.0], alpha=0.95, zeta=zeta, f_max=f_max)[0]
    assert w.min() == pytest.approx(reference, rel=rel)
    assert 0 < np.argmin(w) < x.size - 1         # an interior minimum, behind the load
    assert x[np.argmin(w)] < 0


# --- closed-form eigenfield helper (residues of Eq. 88) -----------------------------------
def test_steady_state_helper_matches_references():
    xi = np.linspace(-1.0, 0.5, 3001)
    v = 0.95 * C_MIN
    for zeta, ref, rel in ((0.05, W_MAX_Z005, 4e-5), (0.20, W_MAX_Z020, 6e-5)):
        w = homogeneous_steady_state(xi, rho=RHO, F0=F0, v=v, k=K, c=damping(zeta))
        assert w.min() == pytest.approx(ref, rel=rel)       # measured 9.3e-6, 2.6e-5
    w0 = homogeneous_steady_state(0.0, rho=RHO, F0=F0, v=0.5 * C_MIN, k=K, c=0.0)
    assert w0 == pytest.approx(fryba(0.5), rel=1e-12)


@pytest.mark.parametrize('alpha, zeta', [(0.3, 0.0), (0.95, 0.05), (1.3, 0.2)])
def test_steady_state_jump_conditions(alpha, zeta):
    # (3) w, w', w'' continuous at the load, w'''(0+) - w'''(0-) = -F0
    kw = dict(rho=RHO, F0=F0, v=alpha * C_MIN, k=K, c=damping(zeta))
    eps = 1e-9
    for order in range(3):
        right = homogeneous_steady_state(eps, order=order, **kw)
        left = homogeneous_steady_state(-eps, order=order, **kw)
        scale = abs(homogeneous_steady_state(0.3, order=order, **kw)) + W_STATIC
        assert abs(right - left) < 1e-6 * scale
    jump = (homogeneous_steady_state(eps, order=3, **kw)
            - homogeneous_steady_state(-eps, order=3, **kw))
    assert jump == pytest.approx(-F0, rel=1e-6)


# --- (2) the per-frequency solution at the interface --------------------------------------
OMEGAS = np.array([0.0, 1.0, 50.0, math.sqrt(K / RHO), math.sqrt(P_RATIO * K / RHO), 2000.0,
                   2.0 * math.pi * 1000.0, 2.0 * math.pi * 5000.0, -300.0])


@pytest.mark.parametrize('left, right', [((K, damping(0.05)), (P_RATIO * K, damping(0.05, 5 * K))),
                                         ((P_RATIO * K, 0.01), (K, 0.0005))])
def test_interface_continuity_in_fourier_domain(left, right):
    kw = dict(rho=RHO, F0=F0, v=0.95 * C_MIN, k_left=left[0], c_left=left[1],
              k_right=right[0], c_right=right[1], x_j=3.7)
    for order in range(4):
        wl = frequency_response(3.7, OMEGAS, order=order, side='left', **kw)[:, 0]
        wr = frequency_response(3.7, OMEGAS, order=order, side='right', **kw)[:, 0]
        # scale: the particular solution's size at this frequency and order
        q = np.abs(OMEGAS) / kw['v']
        scale = F0 / kw['v'] / np.abs(q ** 4 - RHO * OMEGAS ** 2 + K) * np.maximum(q, 1) ** order
        assert np.all(np.abs(wl - wr) < 1e-9 * scale)
    # not trivially continuous: at low frequency the halves' particular solutions differ
    kv = kw['v']
    p_l = -(F0 / kv) / (left[0] + 1j * OMEGAS[:3] * left[1] - RHO * OMEGAS[:3] ** 2)
    p_r = -(F0 / kv) / (right[0] + 1j * OMEGAS[:3] * right[1] - RHO * OMEGAS[:3] ** 2)
    assert np.all(np.abs(p_l - p_r) > 0.1 * np.abs(p_l))


def test_fourier_solution_solves_the_equation_and_decays():
    v = 0.95 * C_MIN
    c_l, c_r = damping(0.05), damping(0.05, P_RATIO * K)
    kw = dict(rho=RHO, F0=F0, v=v, k_left=K, c_left=c_l, k_right=P_RATIO * K, c_right=c_r,
              x_j=0.0)
    x = np.array([-12.0, -0.4, 0.3, 12.0])
    w4 = frequency_response(x, OMEGAS, order=4, **kw)
    w0 = frequency_response(x, OMEGAS, **kw)
    om = OMEGAS[:, None]
    k = np.where(x < 0, K, P_RATIO * K)[None, :]
    c = np.where(x < 0, c_l, c_r)[None, :]
    load = -(F0 / v) * np.exp(-1j * om * x[None, :] / v)
    residual = w4 + (k - RHO * om ** 2 + 1j * om * c) * w0 - load
    assert np.max(np.abs(residual)) < 1e-9 * F0 / v
    # the scattered part (field minus particular solution) decays away from the interface
    particular = load / (np.abs(om) ** 4 / v ** 4 - RHO * om ** 2 + k + 1j * om * c)
    scattered = np.abs(w0 - particular)
    near = np.abs(frequency_response(0.0, OMEGAS, **kw)[:, 0]
                  - (-(F0 / v) / (np.abs(OMEGAS) ** 4 / v ** 4 - RHO * OMEGAS ** 2
                                  + P_RATIO * K + 1j * OMEGAS * c_r)))
    assert np.all(scattered[:, [0, 3]] < near[:, None] + 1e-300)
    # real time signal: W(-omega) = conj W(omega)
    assert np.allclose(frequency_response(x, [-300.0], **kw),
                       np.conj(frequency_response(x, [300.0], **kw)), rtol=1e-13, atol=0)


# --- the piecewise track against independent references -----------------------------------
def _static_fd(k_left, k_right, a, h=0.005, half=30.0):
    """Independent static reference: w'''' + k(x) w = -F0 delta(x - a), interface at 0."""
    x = np.arange(-half, half + h / 2, h)
    k = np.where(x < 0, k_left, k_right)
    k[np.abs(x) < h / 2] = 0.5 * (k_left + k_right)          # cell average at the interface
    bands = np.zeros((5, x.size))
    bands[0], bands[1], bands[2], bands[3], bands[4] = 1.0, -4.0, 6.0 + k * h ** 4, -4.0, 1.0
    rhs = np.zeros(x.size)
    rhs[int(round((a + half) / h))] = -F0 * h ** 3
    return x, solve_banded((2, 2), bands, rhs)


@pytest.mark.parametrize('a', [-0.5, 0.0, 0.5])
def test_quasi_static_crossing_matches_static_interface_solution(a):
    v = 0.02 * C_MIN                            # dynamic effects ~ alpha^2 = 4e-4
    x = np.linspace(-5.0, 5.0, 41)
    w = piecewise_homogeneous_response(
        x, [a / v], rho=RHO, F0=F0, v=v, k_left=K, c_left=damping(0.01),
        k_right=P_RATIO * K, c_right=damping(0.01, P_RATIO * K), x_j=0.0, f_max=50.0)[0]
    xf, wf = _static_fd(K, P_RATIO * K, a)
    ref = np.interp(x, xf, wf)
    assert np.max(np.abs(w - ref)) < 1e-3 * np.max(np.abs(ref))
    # and the interface matters: a homogeneous soft track differs by far more
    bx = BETA * np.abs(x - a)
    soft = -W_STATIC * np.exp(-bx) * (np.cos(bx) + np.sin(bx))
    assert np.max(np.abs(soft - ref)) > 0.05 * np.max(np.abs(ref))


def test_far_from_the_transition_the_load_carries_its_own_eigenfield():
    params = Params()                            # Table 1, soft to stiff at x_tc = 35 m
    v = params.velocity()
    x = np.linspace(13.0, 16.5, 351)
    w = benchmark_for(params, x, [15.0 / v])[0]  # load 20 m before the transition
    assert w.min() == pytest.approx(W_MAX_Z005, rel=3e-4)          # measured 1.0e-4
    # stiff to soft: ahead of the transition the load moves on the stiff side
    stiff = with_overrides(params, transition={'direction': 'stiff_to_soft'},
                           foundation={'zeta': 0.002})
    w = benchmark_for(stiff, np.linspace(14.5, 15.5, 101), [15.0 / v], f_max=3000.0)[0]
    alpha = v / (4.0 * P_RATIO * K / RHO ** 2) ** 0.25
    assert w[50] == pytest.approx(fryba(alpha, P_RATIO * K), rel=1.5e-4)   # measured 5.3e-5


def test_benchmark_for_wiring():
    params = with_overrides(Params(), transition={'x_tc': 5.0})
    v = params.velocity()
    x, t = np.linspace(0.0, 10.0, 21), np.linspace(0.0, 10.0 / v, 7)
    c_s, c_t = damping(0.05), damping(0.05, P_RATIO * K)
    common = dict(rho=RHO, F0=F0, v=v, x_j=5.0, f_max=300.0)
    cases = [({}, (K, c_s, P_RATIO * K, c_t)),
             ({'transition': {'direction': 'stiff_to_soft'}}, (P_RATIO * K, c_t, K, c_s)),
             ({'foundation': {'damping': 'constant'}}, (K, c_s, P_RATIO * K, c_s))]
    for override, (kl, cl, kr, cr) in cases:
        got = benchmark_for(with_overrides(params, **override), x, t, f_max=300.0)
        want = piecewise_homogeneous_response(x, t, k_left=kl, c_left=cl, k_right=kr,
                                              c_right=cr, **common)
        assert got.shape == (t.size, x.size) and got.dtype == float
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-18)
        assert got[0, 0] < 0                     # at t = 0 the load pushes x = 0 down


# --- (4) convergence ---------------------------------------------------------------------
def test_convergence_in_f_max():
    params = Params()
    v = params.velocity()
    x = np.array([34.0, 35.0, 40.0])
    t = np.array([34.5, 35.0, 36.0, 40.0]) / v
    reference = benchmark_for(params, x, t, f_max=16000.0)
    errors = [np.max(np.abs(benchmark_for(params, x, t, f_max=f) - reference))
              for f in (250.0, 500.0, 1000.0, 2000.0)]
    scale = np.max(np.abs(reference))
    # measured: 8.1-10.6 per doubling (f_max^-3), 1.7e-4 of the peak at 1000 Hz
    assert all(e2 < e1 / 6.0 for e1, e2 in zip(errors, errors[1:]))
    assert errors[2] < 5e-4 * scale              # the 1000 Hz cut


@pytest.mark.parametrize('zeta, x, t', [
    (0.05, np.linspace(0.0, 50.0, 101), np.linspace(0.0, 60.0, 50)),
    (0.01, np.linspace(20.0, 30.0, 21), np.linspace(20.0, 30.0, 20)),   # free waves ring on
])
def test_default_frequency_step_is_converged(zeta, x, t):
    v = 0.95 * C_MIN
    kw = dict(rho=RHO, F0=F0, v=v, k_left=K, c_left=damping(zeta), k_right=P_RATIO * K,
              c_right=damping(zeta, P_RATIO * K), x_j=25.0, f_max=1000.0)
    t = t / v                                    # t given as load positions
    w = piecewise_homogeneous_response(x, t, **kw)
    fine = piecewise_homogeneous_response(x, t, n_freq=24000, **kw)
    coarse = piecewise_homogeneous_response(x, t, n_freq=120, **kw)   # aliasing shows
    scale = np.max(np.abs(fine))
    assert np.max(np.abs(w - fine)) < 6e-8 * scale                # measured 2.0e-8, 1.6e-10
    assert np.max(np.abs(coarse - fine)) > 1e-2 * scale           # measured 0.77, 2.1e-2


def test_rejects_bad_input():
    kw = dict(rho=RHO, F0=F0, v=300.0, k_left=K, c_left=0.0, k_right=P_RATIO * K,
              c_right=0.0, x_j=0.0, f_max=100.0)
    with pytest.raises(ValueError, match='undamped'):
        piecewise_homogeneous_response([0.0], [0.0], **kw)
    with pytest.raises(ValueError, match='k_left'):
        piecewise_homogeneous_response([0.0], [0.0], **{**kw, 'k_left': -1.0})
    with pytest.raises(ValueError, match='damping'):            # undamped, supercritical
        homogeneous_steady_state(0.0, rho=RHO, F0=F0, v=1.2 * C_MIN, k=K, c=0.0)
