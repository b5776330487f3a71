"""Semi-analytical benchmark of Sect. 4.1: a piecewise-homogeneous linear track, solved by Fourier.

An infinite Euler-Bernoulli beam on a linear Winkler foundation that is homogeneous on each side
of an abrupt interface at ``x = x_j``, everything scaled by the bending stiffness EI::

    w'''' + rho w_tt + c(x) w_t + k(x) w = -F0 delta(x - v t),
    (k, c) = (k_left, c_left) for x < x_j,  (k_right, c_right) for x > x_j.

The load moves at constant speed ``v`` from ``x = -inf`` and is at ``x = 0`` at ``t = 0``. The
solution is written independently of the Laplace / finite-difference solver of this package.

Conventions
-----------
Fourier transform over time::

    W(x, omega) = int w(x, t) exp(-i omega t) dt,
    w(x, t) = 1/(2 pi) int W(x, omega) exp(+i omega t) d omega
            = 1/pi Re int_0^inf W(x, omega) exp(i omega t) d omega     (w is real).

The load becomes ``-(F0/v) exp(-i omega x / v)`` and each half obeys ``W'''' - kappa^4 W = load``
with ``kappa^4 = rho omega^2 - i omega c - k``. For ``omega >= 0`` kappa is the fourth root with
``arg(kappa^4)`` taken in ``[-pi, 0]`` (the limit from below the positive real axis, i.e. the
limit of vanishing positive damping), so that ``Re kappa > 0`` and ``Im kappa <= 0``. Of the four
exponents ``{kappa, i kappa, -kappa, -i kappa}`` the left half keeps ``{i kappa, kappa}`` (they
decay, or radiate, towards ``x = -inf``) and the right half ``{-i kappa, -kappa}``::

    W_left  = P_l exp(-i omega x / v) + a1 exp(i kappa_l (x - x_j)) + a2 exp(kappa_l (x - x_j)),
    W_right = P_r exp(-i omega x / v) + b1 exp(-i kappa_r (x - x_j)) + b2 exp(-kappa_r (x - x_j)),

with ``P = -(F0/v) / ((omega/v)^4 - rho omega^2 + i omega c + k)``. The four amplitudes follow from
continuity of W, W', W'' and W''' at ``x_j``. With ``exp(+i omega t)`` the propagating parts are
outgoing on both sides (this is the radiation condition).

The inverse integral is the trapezoidal rule on ``0 <= omega <= 2 pi f_max`` (half weights at both
ends). The cut at ``f_max`` is part of the definition, as in the paper, where the Laplace solution
is compared with the benchmark cut at the same maximum frequency; a much larger ``f_max`` gives the
resolved reference. The frequency step sets the period ``T = 2 pi / d omega`` of the time-domain
aliasing: by default T covers, with margin, every time at which the response at the requested
points is non-negligible (the eigenfield's exponential tails and, for an inhomogeneous track, the
free waves, which decay as ``exp(-c t / (2 rho))``).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['piecewise_homogeneous_response', 'benchmark_for', 'frequency_response',
           'homogeneous_steady_state', 'free_field_energy', 'free_field_energy_for']

# The default time window ends where the neglected tails are below exp(-_TAIL_EFOLDS)
# (about 1e-10) of their initial size; _WINDOW_MARGIN is a safety factor on the window.
_TAIL_EFOLDS = 23.0
_WINDOW_MARGIN = 1.25
# Elements (frequencies x points) evaluated per chunk of the inverse integral.
_CHUNK_ELEMENTS = 1 << 21


def _check_positive(name, value):
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f'{name} must be a finite number > 0, got {value!r}')


def _check_non_negative(name, value):
    if not (np.isfinite(value) and value >= 0):
        raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')


def _check_track(rho, F0, v, k_left, c_left, k_right, c_right, x_j):
    for name, value in (('rho', rho), ('F0', F0), ('v', v), ('k_left', k_left),
                        ('k_right', k_right)):
        _check_positive(name, value)
    _check_non_negative('c_left', c_left)
    _check_non_negative('c_right', c_right)
    if not np.isfinite(x_j):
        raise ValueError(f'x_j must be finite, got {x_j!r}')


def _kappa(omega, rho, k, c):
    """Fourth root of ``rho omega^2 - i omega c - k`` with ``Re >= 0 >= Im`` (omega >= 0)."""
    a = rho * omega ** 2 - k
    b = omega * c                                    # >= 0 (also +0.0 at omega = 0)
    modulus = np.hypot(a, b) ** 0.25
    return modulus * np.exp(-0.25j * np.arctan2(b, a))   # arg(kappa^4) in [-pi, 0]


def _particular(omega, rho, F0, v, k, c):
    """Amplitude P of the particular solution ``P exp(-i omega x / v)`` of one half."""
    return -(F0 / v) / ((omega / v) ** 4 - rho * omega ** 2 + k + 1j * omega * c)


def _amplitudes(omega, rho, F0, v, k_left, c_left, k_right, c_right, x_j):
    """Per-frequency exponents and amplitudes of both halves (omega >= 0, 1-D)."""
    kap_l = _kappa(omega, rho, k_left, c_left)
    kap_r = _kappa(omega, rho, k_right, c_right)
    p_l = _particular(omega, rho, F0, v, k_left, c_left)
    p_r = _particular(omega, rho, F0, v, k_right, c_right)
    gam = np.stack([1j * kap_l, kap_l, -1j * kap_r, -kap_r], axis=-1)       # (n, 4)
    q = -1j * omega / v                                                      # load exponent
    # Row n is the n-th derivative at x_j; dividing it by s^n keeps the system well scaled.
    s = np.abs(kap_l) + np.abs(kap_r) + omega / v
    powers = np.arange(4)
    sign = np.array([1.0, 1.0, -1.0, -1.0])
    mat = (gam[:, None, :] / s[:, None, None]) ** powers[None, :, None] * sign
    rhs = ((p_r - p_l) * np.exp(q * x_j))[:, None] * (q / s)[:, None] ** powers
    amp = np.linalg.solve(mat, rhs[..., None])[..., 0]                       # (n, 4)
    return gam, amp, p_l, p_r, q


def _field(x, omega, rho, F0, v, k_left, c_left, k_right, c_right, x_j, order=0, side=None,
           particular=True):
    """W^(order)(x, omega) for omega >= 0, shape (len(omega), len(x)).

    ``particular=False`` leaves out the particular part, the eigenfield's transform: what is
    left is the free field (the homogeneous part of each half).
    """
    gam, amp, p_l, p_r, q = _amplitudes(omega, rho, F0, v, k_left, c_left, k_right, c_right,
                                        x_j)
    if side is None:
        left = x < x_j
    elif side in ('left', 'right'):
        left = np.full(x.shape, side == 'left')
    else:
        raise ValueError(f"side must be None, 'left' or 'right', got {side!r}")
    out = np.empty((omega.size, x.size), dtype=complex)
    for mask, p, cols in ((left, p_l, (0, 1)), (~left, p_r, (2, 3))):
        if not mask.any():
            continue
        xs = x[mask]
        block = (p * q ** order * particular)[:, None] * np.exp(q[:, None] * xs[None, :])
        for m in cols:
            g = gam[:, m]
            block += (amp[:, m] * g ** order)[:, None] * np.exp(g[:, None] * (xs - x_j)[None, :])
        out[:, mask] = block
    return out


def frequency_response(x, omega, *, rho, F0, v, k_left, c_left, k_right, c_right, x_j,
                       order=0, side=None):
    """Fourier-domain field W(x, omega) of the piecewise-homogeneous track, or a derivative.

    Parameters
    ----------
    x : array_like
        Positions [m], 1-D (a scalar is taken as one point).
    omega : array_like
        Angular frequencies [rad/s], 1-D. Negative ones use ``W(x, -omega) = conj W(x, omega)``.
    rho, F0 : float
        Mass per length and load, both divided by EI.
    v : float
        Load speed [m/s], > 0.
    k_left, c_left, k_right, c_right : float
        Foundation stiffness and viscous damping of each half, divided by EI.
    x_j : float
        Position of the interface [m].
    order : int, optional
        Derivative ``d^order W / dx^order``, 0 to 4.
    side : {None, 'left', 'right'}, optional
        None evaluates each point with the formula of its own half (``x >= x_j`` is right);
        'left' or 'right' forces that half's formula at every point (for checks at ``x_j``).

    Returns
    -------
    numpy.ndarray
        Complex array of shape (len(omega), len(x)), transform convention
        ``W = int w exp(-i omega t) dt``.
    """
    _check_track(rho, F0, v, k_left, c_left, k_right, c_right, x_j)
    if int(order) != order or not 0 <= order <= 4:
        raise ValueError(f'order must be an integer 0..4, got {order!r}')
    x = np.atleast_1d(np.asarray(x, dtype=float))
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if x.ndim != 1 or omega.ndim != 1:
        raise ValueError('x and omega must be 1-D')
    out = _field(x, np.abs(omega), rho, F0, v, k_left, c_left, k_right, c_right, x_j,
                 int(order), side)
    neg = omega < 0
    out[neg] = np.conj(out[neg])
    return out


def _eigen_roots(rho, v, k, c):
    """Roots of ``s^4 - rho v^2 s^2 + i c v s + k`` (Eq. 88); the eigenfield is exp(-i s xi)."""
    roots = np.roots([1.0, 0.0, -rho * v ** 2, 1j * c * v, k])
    if np.min(np.abs(roots.imag)) <= 1e-12 * np.max(np.abs(roots)):
        raise ValueError('the steady state does not decay (undamped load at or above the '
                         'minimum phase velocity): give the foundation damping c > 0')
    return roots


def homogeneous_steady_state(xi, *, rho, F0, v, k, c, order=0):
    """Closed-form steady state (eigenfield) of a homogeneous track, by residues.

    ``w(xi) = -(F0 / 2 pi) int exp(-i s xi) / Q(s) ds`` with
    ``Q(s) = s^4 - rho v^2 s^2 + i c v s + k``: ahead of the load (``xi >= 0``) the roots with
    ``Im s < 0`` contribute ``i F0 exp(-i s xi) / Q'(s)``, behind it those with ``Im s > 0``
    contribute ``-i F0 exp(-i s xi) / Q'(s)``. This is the ``f_max -> inf`` limit of
    :func:`piecewise_homogeneous_response` with equal halves; it is an independent check of it.

    Parameters
    ----------
    xi : array_like
        Moving coordinate ``x - v t`` [m].
    rho, F0, k, c : float
        Mass per length, load, stiffness and damping, all divided by EI.
    v : float
        Load speed [m/s].
    order : int, optional
        Derivative ``d^order w / d xi^order``, 0 to 3 (``order = 3`` jumps by ``-F0`` at 0).

    Returns
    -------
    numpy.ndarray
        Real array shaped like ``xi`` (metres for order 0).
    """
    _check_track(rho, F0, v, k, c, k, c, 0.0)
    if int(order) != order or not 0 <= order <= 3:
        raise ValueError(f'order must be an integer 0..3, got {order!r}')
    xi = np.asarray(xi, dtype=float)
    roots = _eigen_roots(rho, v, k, c)
    dq = np.array([np.prod(np.delete(roots[n] - roots, n)) for n in range(4)])
    terms = np.exp(-1j * np.multiply.outer(xi, roots)) * ((-1j * roots) ** order / dq)
    ahead = 1j * F0 * np.where(roots.imag < 0, terms, 0).sum(axis=-1)
    behind = -1j * F0 * np.where(roots.imag > 0, terms, 0).sum(axis=-1)
    return np.where(xi >= 0, ahead, behind).real


def _default_step(x, t, rho, v, k_left, c_left, k_right, c_right, x_j):
    """Frequency step [rad/s] whose aliasing period covers the response at x over t."""
    homogeneous = k_left == k_right and c_left == c_right
    mu_ahead, mu_behind = np.inf, np.inf
    for k, c in ((k_left, c_left), (k_right, c_right)):
        roots = _eigen_roots(rho, v, k, c)
        mu_ahead = min(mu_ahead, np.min(-roots.imag[roots.imag < 0]))
        mu_behind = min(mu_behind, np.min(roots.imag[roots.imag > 0]))
    length_ahead = _TAIL_EFOLDS / mu_ahead
    length_behind = _TAIL_EFOLDS / mu_behind
    first = (min(x.min(), x_j) - length_ahead) / v
    last = (x.max() + length_behind) / v
    if not homogeneous:
        c_min = min(c_left, c_right)
        if c_min <= 0:
            raise ValueError('an undamped inhomogeneous track radiates free waves that never '
                             'decay: give c > 0 or an explicit n_freq')
        last = max(last, (max(x.max(), x_j) + length_behind) / v,
                   x_j / v + _TAIL_EFOLDS * 2.0 * rho / c_min)
    period = _WINDOW_MARGIN * (max(t.max(), last) - min(t.min(), first))
    return 2.0 * math.pi / period


def piecewise_homogeneous_response(x, t, *, rho, F0, v, k_left, c_left, k_right, c_right,
                                   x_j, f_max, n_freq=None):
    """Displacement of the piecewise-homogeneous linear track under the moving load (Sect. 4.1).

    Solves ``w'''' + rho w_tt + c w_t + k w = -F0 delta(x - v t)`` (scaled by EI) on an infinite
    beam with ``(k, c) = (k_left, c_left)`` for ``x < x_j`` and ``(k_right, c_right)`` for
    ``x > x_j``; the load comes from ``x = -inf`` and is at ``x = 0`` at ``t = 0``. The Fourier
    integral over time is cut at ``f_max`` (see the module docstring for the conventions).

    Parameters
    ----------
    x : array_like
        Positions [m], 1-D (a scalar is taken as one point).
    t : array_like
        Times [s], 1-D (a scalar is taken as one time).
    rho, F0 : float
        Mass per length and load magnitude, both divided by EI.
    v : float
        Load speed [m/s], > 0.
    k_left, c_left, k_right, c_right : float
        Foundation stiffness (> 0) and viscous damping (>= 0) of each half, divided by EI.
        Damping > 0 is needed for an inhomogeneous track and at or above critical speed.
    x_j : float
        Position of the interface [m].
    f_max : float
        Maximum frequency [Hz] of the inverse Fourier integral (part of the definition).
    n_freq : int, optional
        Number of frequencies in ``[0, 2 pi f_max]``, both ends included. By default the step
        is chosen so that the time-domain aliasing period covers, with margin, every time
        when the response at ``x`` is above about 1e-10 of its size, and ``t``.

    Returns
    -------
    numpy.ndarray
        Real array of shape (len(t), len(x)): w [m], positive upward (negative under the load).
    """
    _check_track(rho, F0, v, k_left, c_left, k_right, c_right, x_j)
    _check_positive('f_max', f_max)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if x.ndim != 1 or t.ndim != 1 or x.size == 0 or t.size == 0:
        raise ValueError('x and t must be non-empty 1-D arrays')
    omega_max = 2.0 * math.pi * f_max
    if n_freq is None:
        step = _default_step(x, t, rho, v, k_left, c_left, k_right, c_right, x_j)
        n_freq = int(math.ceil(omega_max / step)) + 1
    elif int(n_freq) != n_freq or n_freq < 2:
        raise ValueError(f'n_freq must be an integer >= 2, got {n_freq!r}')
    n_freq = int(n_freq)
    step = omega_max / (n_freq - 1)

    out = np.zeros((t.size, x.size))
    chunk = max(1, _CHUNK_ELEMENTS // x.size)
    for start in range(0, n_freq, chunk):
        index = np.arange(start, min(start + chunk, n_freq))
        omega = index * step
        weight = np.where((index == 0) | (index == n_freq - 1), 0.5, 1.0)
        field = _field(x, omega, rho, F0, v, k_left, c_left, k_right, c_right, x_j)
        field *= weight[:, None]
        phase = np.multiply.outer(t, omega)
        out += np.cos(phase) @ field.real - np.sin(phase) @ field.imag
    return out * (step / math.pi)


def _halves(params) -> dict:
    """Return the scaled track of a case's abrupt linear limit (:func:`benchmark_for`)."""
    from ..model.params import scaled

    s = scaled(params)
    fnd = params.foundation
    k_soft = s.k_soft['A']
    k_stiff = params.transition.p * k_soft
    if fnd.damping == 'ratio':
        c_soft = 2.0 * fnd.zeta * math.sqrt(s.rho * k_soft)
        c_stiff = 2.0 * fnd.zeta * math.sqrt(s.rho * k_stiff)
    elif fnd.damping == 'constant':
        c_soft = c_stiff = s.c_soft
    else:
        raise ValueError(f'unknown foundation.damping {fnd.damping!r}')
    if params.transition.direction == 'soft_to_stiff':
        left, right = (k_soft, c_soft), (k_stiff, c_stiff)
    elif params.transition.direction == 'stiff_to_soft':
        left, right = (k_stiff, c_stiff), (k_soft, c_soft)
    else:
        raise ValueError(f'unknown transition.direction {params.transition.direction!r}')
    return dict(rho=s.rho, F0=s.F0, v=s.v, k_left=left[0], c_left=left[1], k_right=right[0],
                c_right=right[1], x_j=params.transition.x_tc)


def benchmark_for(params, x, t, f_max=None):
    """Benchmark of Sect. 4.1 for a case: the abrupt, linear limit of ``params``.

    The foundation is linear (branch A only) with an abrupt transition at
    ``params.transition.x_tc`` (``l_t`` is ignored): soft ``k_A`` on the left and stiff
    ``p k_A`` on the right for 'soft_to_stiff', the mirror for 'stiff_to_soft'. Damping is
    ``c = 2 zeta sqrt(rho k)`` per side (``foundation.damping == 'ratio'``) or the soft side's
    c on both sides ('constant'). The load moves at ``params.velocity()`` and is at ``x = 0``
    at ``t = 0``.

    Parameters
    ----------
    params : Params
        The case (SI, unscaled).
    x : array_like
        Positions [m], 1-D.
    t : array_like
        Times [s], 1-D.
    f_max : float, optional
        Maximum frequency [Hz]; defaults to the case's band limit (``params.band_limit()``).

    Returns
    -------
    numpy.ndarray
        w [m], shape (len(t), len(x)), positive upward (negative under the load).
    """
    return piecewise_homogeneous_response(
        x, t, **_halves(params), f_max=params.band_limit() if f_max is None else f_max)


def free_field_energy(x, *, rho, F0, v, k_left, c_left, k_right, c_right, x_j, f_max,
                      n_freq):
    """Free-field energy through the cross-section x of the piecewise-homogeneous track (Eq. 77).

    The free field is the homogeneous part of each half's solution (the particular part is
    the eigenfield of that half), so its transform and x-derivatives are closed forms, and
    Eq. (77) is evaluated as written: with ``V = i omega W``,
    ``E^f / EI = 1/pi int_0^inf Re(W''' conj V - W'' conj V') d omega
    = 1/pi int_0^inf omega Im(W''' conj W - W'' conj W') d omega``,
    by the trapezoidal rule on ``n_freq`` frequencies in ``[0, 2 pi f_max]``. Positive
    energy flows towards +x. The integrand falls off fast enough that ``f_max`` of a few
    kHz is the all-frequency limit (see tests/test_energy.py).

    Parameters
    ----------
    x : float
        The cross-section [m]; each side's formula applies on its side of ``x_j``.
    rho, F0, v, k_left, c_left, k_right, c_right, x_j : float
        The track, as in :func:`piecewise_homogeneous_response`.
    f_max : float
        Upper end [Hz] of the integral.
    n_freq : int
        Number of frequencies.

    Returns
    -------
    float
        E^f / EI [1/m]: the energy [J] divided by EI [N m^2].
    """
    _check_track(rho, F0, v, k_left, c_left, k_right, c_right, x_j)
    _check_positive('f_max', f_max)
    omega = np.linspace(0.0, 2.0 * math.pi * f_max, int(n_freq))
    track = dict(rho=rho, F0=F0, v=v, k_left=k_left, c_left=c_left, k_right=k_right,
                 c_right=c_right, x_j=x_j, particular=False)
    W0, W1, W2, W3 = (_field(np.array([float(x)]), omega, **track, order=m)[:, 0]
                      for m in range(4))
    return float(np.trapezoid(omega * np.imag(W3 * np.conj(W0) - W2 * np.conj(W1)), omega)
                 / math.pi)


def free_field_energy_for(params, x, f_max=2000.0, n_freq=20_001) -> float:
    """Free-field energy [J] through the cross-section x of a case's abrupt linear limit.

    :func:`free_field_energy` of the track of :func:`benchmark_for`, times EI; positive
    towards +x.
    """
    return params.beam.EI * free_field_energy(x, **_halves(params), f_max=f_max,
                                              n_freq=n_freq)
