"""Sine-squared stiffness and damping profiles of the transition zone (Eqs. 73, 74).

The profile shape runs from 0 on the soft side to 1 on the stiff side; every branch
stiffness is k_h(x) = k_h,soft (1 + (p - 1) shape(x)). A finite-difference node stands for a
cell of width dx, so the node values are cell averages of the profile (computed exactly):
an abrupt jump then sits where it belongs instead of up to half a cell off. The track takes
point values for an abrupt jump instead, with the stencil corrected across it
(operator.interface_correction): the cell averages left an error of second order in dx.
"""
from __future__ import annotations

import numpy as np

from .params import Params


def _ramp_integral(x: np.ndarray, x_tc: float, l_t: float) -> np.ndarray:
    """Antiderivative of the soft-to-stiff shape (0 left, sin^2 ramp, 1 right), 0 far left."""
    a = x_tc - 0.5 * l_t
    b = x_tc + 0.5 * l_t
    if l_t == 0.0:
        return np.maximum(x - x_tc, 0.0)
    y = np.clip(x, a, b)
    # sin^2(theta) with theta = ((y - x_tc)/l_t + 1/2) pi/2 = (y - a) pi / (2 l_t)
    theta = (y - a) * np.pi / (2.0 * l_t)
    inside = 0.5 * (y - a) - l_t / (2.0 * np.pi) * np.sin(2.0 * theta)
    return inside + np.maximum(x - b, 0.0)


def shape_point(x: np.ndarray, params: Params) -> np.ndarray:
    """Shape of Eq. (73) at points x: 0 soft, 1 stiff (mirrored for stiff-to-soft)."""
    tr = params.transition
    x = np.asarray(x, dtype=float)
    if tr.l_t == 0.0:
        s = np.where(x > tr.x_tc, 1.0, np.where(x == tr.x_tc, 0.5, 0.0))
    else:
        theta = ((np.clip(x, tr.x_tc - tr.l_t / 2, tr.x_tc + tr.l_t / 2) - tr.x_tc) / tr.l_t
                 + 0.5) * np.pi / 2
        s = np.sin(theta) ** 2
    return s if tr.direction == 'soft_to_stiff' else 1.0 - s


def shape_cells(x: np.ndarray, dx: float, params: Params) -> np.ndarray:
    """Average of the shape over the cells [x - dx/2, x + dx/2]."""
    tr = params.transition
    x = np.asarray(x, dtype=float)
    s = (_ramp_integral(x + dx / 2, tr.x_tc, tr.l_t)
         - _ramp_integral(x - dx / 2, tr.x_tc, tr.l_t)) / dx
    return s if tr.direction == 'soft_to_stiff' else 1.0 - s


def stiffness(shape: np.ndarray, k_soft: float, p: float) -> np.ndarray:
    """Branch stiffness k_h(x) = k_h,soft (1 + (p - 1) shape) (Eq. 73)."""
    return k_soft * (1.0 + (p - 1.0) * shape)


def damping(k_A: np.ndarray, rho: float, zeta: float, model: str, c_soft: float) -> np.ndarray:
    """Damping c(x): constant ratio zeta of branch A (Eq. 74), or the soft side's c."""
    if model == 'constant':
        return np.full_like(np.asarray(k_A, dtype=float), c_soft)
    return 2.0 * zeta * np.sqrt(rho * np.asarray(k_A, dtype=float))
