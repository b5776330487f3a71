"""Energy quantities: the field under the load, power input (Sect. 4.5)."""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline


def under_load(x: np.ndarray, field: np.ndarray, x_load: np.ndarray) -> np.ndarray:
    """A nodal field (time, node) at the load's position at each time; NaN outside [0, L]."""
    out = np.full(len(x_load), np.nan)
    inside = np.flatnonzero((x_load >= x[0]) & (x_load <= x[-1]))
    for k in inside:
        j = int(np.clip(np.searchsorted(x, x_load[k]), 3, len(x) - 4))
        sl = slice(j - 3, j + 4)                     # local cubic through 7 nodes
        out[k] = CubicSpline(x[sl], field[k, sl])(x_load[k])
    return out


def power_input(F0: float, w_dot_under: np.ndarray) -> np.ndarray:
    """P = -F0 w_dot(x_load): the downward load works when the beam under it moves down [W]."""
    return -F0 * w_dot_under
