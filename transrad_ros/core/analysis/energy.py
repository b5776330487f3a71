"""Energy quantities: the field under the load, power input (Sect. 4.5), energy balance."""
from __future__ import annotations

import numpy as np

from ..model.params import Params
from ..linear.under_load import under_load
from ..linear.stencil import fornberg


def power_input(F0: float, w_dot_under: np.ndarray) -> np.ndarray:
    """P = -F0 w_dot(x_load): the downward load works when the beam under it moves down [W]."""
    return -F0 * w_dot_under


def train_power(params: Params, x: np.ndarray, w_dot: np.ndarray,
                x_lead) -> tuple[np.ndarray, np.ndarray]:
    """Power input of the train [W]: in all, and of each axle.

    Parameters
    ----------
    params : Params
        The case; its train gives the axles' offsets and loads.
    x : ndarray (M,)
        Node coordinates [m].
    w_dot : ndarray (K, M)
        Nodal velocities [m/s] of K frames.
    x_lead : array_like (K,)
        The leading axle's position [m] in each frame.

    Returns
    -------
    total : ndarray (K,)
        The sum over the axles inside [0, L]; NaN while none is.
    axles : ndarray (K, J)
        :func:`power_input` of each axle, NaN while it is outside [0, L].
    """
    x_lead = np.asarray(x_lead, dtype=float)
    offsets = np.asarray(params.train.axle_offsets, dtype=float)
    axles = power_input(np.asarray(params.axle_loads(), dtype=float),
                        under_load(x, w_dot, x_lead[:, None] - offsets))
    inside = np.isfinite(axles).any(axis=-1)
    return np.where(inside, np.nansum(axles, axis=-1), np.nan), axles


def _derivative(w: np.ndarray, j, order: int, dx: float) -> np.ndarray:
    """d^order w / dx^order at node(s) j of fields (time, node): central 9-point stencil.

    ``j`` is a node or a slice of nodes (time, nodes), at least 4 nodes from either end.
    """
    nodes = np.arange(w.shape[-1])[j]
    windows = np.lib.stride_tricks.sliding_window_view(w, 9, axis=-1)[..., nodes - 4, :]
    return windows @ fornberg(range(-4, 5), order) / dx ** order


def energy_balance(x, t, w, w_dot, x_load, F0, rho, coefficient_log, a, b,
                   offsets=(0.0,)) -> dict:
    """Terms of the energy balance of the beam segment [a, b] over a run (scaled by EI).

    The equation of motion times w_dot, integrated over [a, b] and time: the work of the load
    equals the change of kinetic and bending energy, plus viscous dissipation, plus the work
    done on the foundation (stored and hysteresis), plus the net flux out of [a, b], with the
    flux S = w''' w_dot - w'' w_dot'. Everything comes from the sampled solution, so the
    residual measures the solution, not the method. A train's axles, ``offsets`` [m] behind
    the leading one at ``x_load``, carry ``F0`` each or one value of ``F0`` each; the load's
    work is theirs summed.
    """
    dx = x[1] - x[0]
    ja, jb = int(round((a - x[0]) / dx)), int(round((b - x[0]) / dx))
    seg = slice(ja, jb + 1)
    wq = np.full(jb - ja + 1, dx)
    wq[[0, -1]] *= 0.5

    def energy(k):
        curv = _derivative(w[k:k + 1], seg, 2, dx)[0]
        return np.sum(wq * (0.5 * rho * w_dot[k, seg] ** 2 + 0.5 * curv ** 2))

    starts = np.array([c[0] for c in coefficient_log])
    which = np.searchsorted(starts, t, side='right') - 1
    k_t = np.array([coefficient_log[i][1].k[seg] for i in which])
    c_t = np.array([coefficient_log[i][1].c[seg] for i in which])
    R_t = np.array([coefficient_log[i][1].R_h[seg] for i in which])
    v = w_dot[:, seg]
    p_load = 0.0
    for d, F in zip(offsets, np.broadcast_to(F0, len(offsets))):
        x_axle = x_load - d
        inside = (x_axle >= a) & (x_axle <= b)
        p_load = p_load + np.where(inside, -F * np.nan_to_num(under_load(x, w_dot, x_axle)),
                                   0.0)

    def flux(j):
        return (_derivative(w, j, 3, dx) * w_dot[:, j]
                - _derivative(w, j, 2, dx) * _derivative(w_dot, j, 1, dx))

    return {
        'load_work': np.trapezoid(p_load, t),
        'energy_change': energy(len(t) - 1) - energy(0),
        'viscous': np.trapezoid(np.sum(wq * c_t * v ** 2, axis=1), t),
        'foundation': np.trapezoid(np.sum(wq * (k_t * w[:, seg] - R_t) * v, axis=1), t),
        'flux_out': np.trapezoid(flux(jb) - flux(ja), t),
    }


def section_nodes(x, x_c) -> slice:
    """Return the 9 nodes of x whose stencils give the flux through the node nearest x_c."""
    j = int(np.clip(round((x_c - x[0]) / (x[1] - x[0])), 4, len(x) - 5))
    return slice(j - 4, j + 5)


def free_field_flux(x, w, w_dot, w_e, w_dot_e, x_c):
    """Free-field power flux S^f(t) through the node nearest x_c (Eq. 76, scaled by EI).

    w^f = w - w^e (Eq. 76), with w^e and w_dot^e the eigenfield of the medium at x_c on the
    same nodes and times as w and w_dot (time, node): the run of that medium's homogeneous
    track on the same grid (:func:`~.study.homogeneous`). It carries the same
    discretisation, band limit and load model as w, so that they cancel in w^f; the
    analytic eigenfield does not (measured in tests/test_energy.py). Positive S^f flows
    towards +x. Returns S^f and the four signals it is made of: w^f''', w^f_dot, w^f'',
    w^f_dot', from the 9-point central stencils.
    """
    dx = x[1] - x[0]
    nodes = section_nodes(x, x_c)
    wf = w[:, nodes] - w_e[:, nodes]
    vf = w_dot[:, nodes] - w_dot_e[:, nodes]
    d1, d2, d3 = (fornberg(range(-4, 5), m) / dx ** m for m in (1, 2, 3))
    parts = (wf @ d3, vf[:, 4], wf @ d2, vf @ d1)
    return parts[0] * parts[1] - parts[2] * parts[3], parts


def spectral_energy_density(t, parts):
    """E^s(omega) of Eq. (77) from the flux's signals on a uniform time grid.

    Returns (omega, E_s) with sum(weights * E_s) * d_omega equal to the time integral of
    S^f (rectangle rule) by Parseval's theorem (see :func:`spectral_integral`).
    """
    dt = t[1] - t[0]
    n = len(t)
    a, b, c, d = (np.fft.rfft(p) * dt for p in parts)
    omega = 2 * np.pi * np.fft.rfftfreq(n, dt)
    return omega, np.real(a * np.conj(b) - c * np.conj(d)) / np.pi


def spectral_integral(omega, E_s, n: int) -> float:
    """Integrate E^s over the one-sided frequencies with the weights of the discrete transform.

    ``n`` is the number of time samples the spectrum came from. Every frequency stands for
    itself and its negative, save omega = 0 and, for an even ``n``, the Nyquist frequency:
    their weight is 1/2.
    """
    wts = np.ones_like(E_s)
    wts[0] = 0.5
    if n % 2 == 0:
        wts[-1] = 0.5
    return float(np.sum(wts * E_s) * (omega[1] - omega[0]))
