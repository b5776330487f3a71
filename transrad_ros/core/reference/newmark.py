"""An independent reference for the nonlinear solver: Newmark time stepping.

The same semi-discrete beam (the 9-point stencil of Eq. 79, the track's stiffness and
damping profiles, the foundation law of law.py), but integrated step by step in time with
the average-acceleration Newmark rule instead of the sequential Laplace transform: no
frequency band, no restarts, no event location (branches switch after the step in which a
threshold is crossed, an O(dt) error), the point load shared between its two nearest nodes
instead of nodal impulses, and a domain 40 m longer at each end (on the left, and the train's
length; on the right, and as far as the load runs past L) whose outer 25 m absorb the waves
(damping rising to 200 times the track's) instead of non-reflective boundaries.
A train is its axles' loads, each shared between its two nearest nodes, and the sum of their
eigenfields as the initial conditions.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..model.law import Foundation
from ..model.params import Params, scaled
from ..linear.stencil import CENTRAL_D4
from ..linear.track import Track

EXTENSION, SPONGE = 40.0, 25.0      # [m] added at each end; the absorbing part of it
BETA, GAMMA = 0.25, 0.5             # average acceleration: unconditionally stable, no damping
STATE = ('branch', 'u_m', 'R_m')    # a node's foundation state, which passages hand on


@dataclass
class Passage:
    """A Newmark passage over [0, L]: plastic deformation and when each node first yielded.

    ``w_pl`` [m] (M,) on the track's nodes; ``first_yield`` [s] (M,): the end of the step in
    which the node left branch A (NaN: never, or before this passage); ``switches``: branch
    changes in all; ``t`` [s] (K,): the start and the step ends, and ``w``, ``w_dot`` [m,
    m/s] (K, P) then at the probed nodes; ``foundation``: the state of [0, L] at the end,
    which a next passage may start from.
    """

    x: np.ndarray
    w_pl: np.ndarray
    first_yield: np.ndarray
    switches: int
    t: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    foundation: Foundation

    @property
    def A_pl(self) -> float:
        """Plastic deformation area [m^2] (<= 0), by the rectangle rule of the nodes."""
        return float(self.w_pl.sum() * (self.x[1] - self.x[0]))


def plastic_area(params: Params, dt: float, x_end: float = 60.0) -> float:
    """A_pl [m^2] over [0, L] after the leading axle has run from x = 0 to ``x_end``."""
    return passage(params, dt, x_end).A_pl


def passage(params: Params, dt: float, x_end: float = 60.0, probes=(),
            foundation: Foundation | None = None) -> Passage:
    """Run the train's leading axle from x = 0 to ``x_end`` [m] in steps dt [s].

    ``probes`` are indices of the track's nodes whose w and w_dot the passage records at
    every step. Past x = L the domain extends with the run, so that the load stays
    EXTENSION - SPONGE ahead of the sponge. ``foundation`` is the state of [0, L] that an
    earlier passage left (its ``foundation``, or a solver's); None: the virgin track. The
    beam starts from the train's eigenfield either way, as the solvers' passages do.
    """
    tr, sc = Track(params), scaled(params)
    # the axles behind the leading one start left of x = 0: the extension takes them in ahead
    # of its sponge (a car's last axle, 20 m back, in the sponge yielded all of [0, 24] m)
    dx, n_ext = tr.dx, int(round(EXTENSION / tr.dx))
    n_left = n_ext + int(np.ceil(tr.offsets[-1] / dx))
    n_right = n_ext + int(np.ceil(max(0.0, x_end - tr.L) / dx))
    x = np.arange(-n_left, tr.M + n_right) * dx

    def extended(a):
        return np.r_[np.full(n_left, a[0]), a, np.full(n_right, a[-1])]
    outer = np.maximum(0.0, np.maximum(x[0] + SPONGE - x, x - x[-1] + SPONGE)) / SPONGE
    fnd = Foundation(k={h: extended(tr.k[h]) for h in 'ABCD'},
                     c=extended(tr.c) * (1.0 + 200.0 * outer ** 2), c_S=sc.c_S,
                     u_el=tr.u_el, switch_ratio=params.foundation.switch_ratio)
    inside = slice(n_left, n_left + tr.M)
    if foundation is not None:
        for name in STATE:
            getattr(fnd, name)[inside] = getattr(foundation, name)
    offsets = np.arange(-4, 5)
    D4 = sp.diags([np.full(x.size - abs(o), CENTRAL_D4[o + 4]) for o in offsets], offsets,
                  format='csc') / dx ** 4
    rho, v = sc.rho, sc.v

    def load(t):
        f = np.zeros(x.size)
        for d, F in zip(tr.offsets, tr.loads):
            s = (v * t - d - x[0]) / dx
            j = int(np.floor(s))
            if 0 <= j < x.size - 1:
                f[j:j + 2] -= F / dx * np.array([1.0 + j - s, s - j])
        return f

    def branch_operator():
        k, c, R_h = fnd.coefficients()
        lu = splu((D4 + sp.diags(k + GAMMA / (BETA * dt) * c + rho / (BETA * dt ** 2))).tocsc())
        return lu, k, c, R_h

    field = tr.train_field(tr.eigen[0])
    w, w_dot = field(x), field.velocity(x)                  # input initial conditions
    first_yield = np.full(x.size, np.nan)
    switches = 0
    lu, k, c, R_h = branch_operator()
    w_ddot = (load(0.0) - D4 @ w - k * w + R_h - c * w_dot) / rho
    steps = int(np.ceil(x_end / v / dt))
    probed = n_left + np.asarray(probes, dtype=int)
    w_probed, w_dot_probed = np.empty((steps + 1, probed.size)), np.empty((steps + 1, probed.size))
    w_probed[0], w_dot_probed[0] = w[probed], w_dot[probed]
    for i in range(steps):
        t = (i + 1) * dt
        rhs = (load(t) + R_h
               + rho * (w / (BETA * dt ** 2) + w_dot / (BETA * dt) + (0.5 / BETA - 1) * w_ddot)
               + c * (GAMMA / (BETA * dt) * w + (GAMMA / BETA - 1) * w_dot
                      + dt * (GAMMA / (2 * BETA) - 1) * w_ddot))
        w_new = lu.solve(rhs)
        a_new = (w_new - w) / (BETA * dt ** 2) - w_dot / (BETA * dt) - (0.5 / BETA - 1) * w_ddot
        w_dot = w_dot + dt * ((1 - GAMMA) * w_ddot + GAMMA * a_new)
        w, w_ddot = w_new, a_new
        w_probed[i + 1], w_dot_probed[i + 1] = w[probed], w_dot[probed]
        changes = fnd.switch_branches(-w, -w_dot)
        if changes:
            switches += len(changes)
            left_a = [n for n, _, _ in changes if np.isnan(first_yield[n])]
            first_yield[left_a] = t
            lu, k, c, R_h = branch_operator()
            w_ddot = (load(t) - D4 @ w - k * w + R_h - c * w_dot) / rho    # the new force
    end = tr.virgin_foundation(params.foundation.switch_ratio)
    for name in STATE:
        getattr(end, name)[:] = getattr(fnd, name)[inside]
    return Passage(x=x[inside], w_pl=fnd.w_pl[inside], first_yield=first_yield[inside],
                   switches=switches, t=np.arange(steps + 1) * dt, w=w_probed,
                   w_dot=w_dot_probed, foundation=end)
