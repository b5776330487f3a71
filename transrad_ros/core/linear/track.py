"""The discretised track of one case: grid, profiles, frequency grid, operator, boundaries.

Everything here is fixed for a case and shared by all linear intervals: the frequency grid
is the same for every interval, so the banded operator and the boundary projections are
built once.
"""
from __future__ import annotations

import functools

import numpy as np

from ..model import law, profile
from .boundary import SemiInfinite
from ..model.eigenfield import Approach, Eigenfield, TrainField
from .laplace import FrequencyGrid
from .operator import BeamOperator, Factorised
from ..model.params import ParameterError, Params, scaled
from .stencil import fornberg

SLOPE_STENCIL = fornberg(np.arange(7), 1)            # one-sided w' at an end node, O(dx^6)
KAPPA_DX_MAX = 2.0          # highest bending wavenumber x dx the grid must carry at f_max
PASSING_RATIO_MAX = {'impulse': 0.6, 'hat': 2.0, 'cubic': 2.0}   # f_max / (v/dx), by load
LEAD_EFOLDS = 5.0           # the load starts this many decay lengths of its eigenfield's
#                             front inside the left domain (Track.lead)
JUMP_MARGIN = 8             # cells an abrupt jump keeps from each end (its correction)


class Track:
    """Static data of a case, scaled by EI."""

    def __init__(self, params: Params):
        params.validate()
        self.params = params
        sc = scaled(params)
        self.sc = sc
        self.rho, self.F0, self.v = sc.rho, sc.F0, sc.v
        # the axles: distances behind the leading one [m] and loads (scaled by EI)
        self.offsets = np.asarray(params.train.axle_offsets, dtype=float)
        self.loads = np.asarray(params.axle_loads()) / params.beam.EI
        dom, tr, fnd = params.domain, params.transition, params.foundation
        self.M = params.nodes()
        self.dx = dom.dx
        self.L = dom.dx * (self.M - 1)
        self.x = np.arange(self.M) * self.dx
        # semi-infinite domains: the profile's end values, homogeneous beyond
        end_shape = profile.shape_point(np.array([-1.0, self.L + 1.0]), params)
        kA_ends = profile.stiffness(end_shape, sc.k_soft['A'], tr.p)
        c_ends = profile.damping(kA_ends, sc.rho, fnd.zeta, fnd.damping, sc.c_soft)
        interface = None
        check_resolution(params)
        if tr.l_t == 0.0 and tr.p != 1.0:
            # an abrupt jump: each node takes its own side's foundation (a node on x_tc the
            # mean of both), and the stencil is corrected across it (interface_correction)
            shape = profile.shape_point(self.x, params)
            on = np.abs(self.x - tr.x_tc) < 1e-9 * self.dx
            shape[on] = 0.5
            interface = (tr.x_tc, kA_ends[1] - kA_ends[0], c_ends[1] - c_ends[0])
        else:
            shape = profile.shape_cells(self.x, self.dx, params)
        self.k = {h: profile.stiffness(shape, sc.k_soft[h], tr.p) for h in 'ABCD'}
        self.c = profile.damping(self.k['A'], sc.rho, fnd.zeta, fnd.damping, sc.c_soft)
        if interface is not None:
            self.c[on] = c_ends.mean()
        self.duration = params.duration()
        self.eigen = [Eigenfield(sc.rho, c_ends[i], kA_ends[i], sc.F0, sc.v) for i in (0, 1)]
        self.t_start = -self.lead(self.eigen[0]) / sc.v
        span = self.duration - self.t_start
        num = params.numerics
        window = num.window * span
        df = num.df if num.df > 0 else 1.0 / window
        sigma = num.sigma if num.sigma > 0 else num.sigma_window / window
        self.grid = FrequencyGrid(params.band_limit(), df, sigma)
        if self.grid.period < 2.0 * span:
            raise ParameterError(
                f'numerics.df = {df} Hz cannot resolve a run of {span:.3f} s (its '
                f'{-self.t_start:.4f} s of lead-in included): need df <= {0.5 / span:.4g} Hz')
        soft = 0 if tr.direction == 'soft_to_stiff' else 1
        # the train's peak steady-state settlement on the soft side, and one axle's of F0
        self.u_steady = abs(self.train_field(self.eigen[soft]).peak()[1])
        u_axle = abs(self.eigen[soft].peak()[1])
        # elastic limit: q times the soft side's peak steady-state settlement (Sect. 3)
        self.u_el = fnd.q * (self.u_steady if fnd.q_reference == 'train' else u_axle)
        rate = 0.05 * self.grid.omega[-1]
        self.ends = [SemiInfinite(side, x_end, sc.rho, c_ends[i], kA_ends[i], self.grid,
                                  self.eigen[i], rate)
                     for i, (side, x_end) in enumerate((('left', 0.0), ('right', self.L)))]
        self.op = BeamOperator(self.M, self.dx, self.grid.s, self.ends[0].k, self.ends[1].k,
                               interface)
        # the operator's method, not a closure over the track: the track and its factors
        # (gigabytes on a fine grid) would form a cycle that only the collector frees
        self.factors = Factorised(functools.partial(self.op.band, rho=sc.rho), self.grid.s,
                                  self.c, self.k['A'])
        self._delays = (None, None)
        self._approach = Approach(self.train_field(self.eigen[0]), self.x)

    def node_delays(self, v: float) -> np.ndarray:
        """exp(-s m dx / v) for m = 0..M-1 (M, n): the load's arrival delays between nodes."""
        if self._delays[0] != v:
            self._delays = (v, np.exp(-np.multiply.outer(self.x / v, self.grid.s)))
        return self._delays[1]

    def check_speed(self, v: float) -> None:
        """Refuse a load speed v whose node-passing frequency the band would resolve."""
        check_passing(self.params, v)

    @staticmethod
    def lead(eigen: Eigenfield) -> float:
        """Distance [m] the load starts inside the left semi-infinite domain.

        The run starts at t_start = -lead / v from the entry side's eigenfield (Eqs. 35-37),
        which is then the exact state of the left domain and, at the nodes, only the tail
        ahead of the load, decayed by about exp(-LEAD_EFOLDS). The boundary's
        reference eigenfield carries the load in (Sect. 2.3.2), so the discrete track
        builds its own steady state on its own stencil before t = 0.

        Starting with the load at x = 0 instead cut the first node's band-limited impulse in
        half, with no earlier interval to hold the other half. That start radiated a
        transient of first order in dx (homogeneous track, 0.95 c_min, 2000 Hz, e of Eq. 75
        at x = 5 m: 3.4e-3, 1.7e-3 at dx 0.1, 0.05 m); see docs/convergence.md.
        """
        return LEAD_EFOLDS / float(-eigen.ahead.imag.max())

    def train_field(self, eigen: Eigenfield) -> TrainField:
        """Return the train's steady state made of ``eigen``, the field of one axle of F0."""
        return TrainField(eigen, self.offsets, self.loads / eigen.F0)

    def virgin_foundation(self, switch_ratio: float) -> law.Foundation:
        """Return the track's foundation as built: every node on branch A, undeformed."""
        return law.Foundation(k=self.k, c=self.c, c_S=self.sc.c_S, u_el=self.u_el,
                              switch_ratio=switch_ratio)

    def initial_state(self, x_load: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the entry side's train field (w, w_dot) at the nodes, leading axle at x_load.

        The input initial conditions (Eqs. 35-37) at t_start, with x_load = -lead, and the
        field of a train that has not reached the domain yet (x_load <= 0): the sum of the
        axles' eigenfields (eigenfield.Approach).
        """
        return self._approach(x_load)

    def end_slopes(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """dw/dx at x = 0 and x = L from the nodal field (..., M), one-sided O(dx^6)."""
        return (w[..., :7] @ SLOPE_STENCIL / self.dx,
                -(w[..., ::-1][..., :7] @ SLOPE_STENCIL) / self.dx)


def check_resolution(params: Params) -> None:
    """Refuse what :class:`Track` refuses of a case's grid and band, without building it.

    The checks of :func:`check_spatial_resolution`, :func:`check_passing` and an abrupt
    jump's distance from the ends; cheap enough to check a sweep's points before they run.
    """
    sc = scaled(params)
    dom, tr = params.domain, params.transition
    check_spatial_resolution(sc.rho, dom.dx, params.band_limit())
    check_passing(params, sc.v)
    if tr.l_t == 0.0 and tr.p != 1.0 and not (
            JUMP_MARGIN * dom.dx <= tr.x_tc <= dom.L - JUMP_MARGIN * dom.dx):
        raise ParameterError(
            f'transition.x_tc = {tr.x_tc:g} m: an abrupt jump (transition.l_t = 0) must lie '
            f'{JUMP_MARGIN} cells ({JUMP_MARGIN * dom.dx:g} m) or more inside '
            f'[0, domain.L = {dom.L:g}] m')


def check_spatial_resolution(rho: float, dx: float, f_max: float) -> None:
    """Refuse frequencies whose bending waves the grid dx cannot carry (rho scaled by EI).

    The 9-point stencil (Eq. 79) undershoots kappa^4 by 15 % at kappa dx = 2 and by 37 %
    at 2.55: there the interior beam no longer matches the semi-infinite domains'
    continuous dynamic stiffness. Measured at dx 0.2 m and 4000 Hz (kappa dx 2.55): grid-
    scale noise at the right boundary, w_dot jumps of 12 % at restarts and A_pl 5.5 % off
    its converged value; at 2000 Hz (kappa dx 1.8) A_pl is within 0.2 %.
    """
    kappa = (rho * (2 * np.pi * f_max) ** 2) ** 0.25      # bare beam, scaled by EI
    if kappa * dx > KAPPA_DX_MAX:
        raise ParameterError(
            f'numerics.f_max = {f_max:g} Hz needs a finer grid than domain.dx = '
            f'{dx:g} m (bending wavelength {2 * np.pi / kappa:.3g} m): need '
            f'domain.dx <= {KAPPA_DX_MAX / kappa:.3g} m, or numerics.f_max <= '
            f'{(KAPPA_DX_MAX / dx) ** 2 / np.sqrt(rho) / (2 * np.pi):.4g} Hz')


def check_passing(params: Params, v: float) -> None:
    """Refuse a load speed v whose node-passing frequency v/dx the band would resolve.

    The point load acts on each node as an impulse when it passes (Eq. 25): a train of
    impulses dx/v apart, whose response carries a ripple at v/dx once f_max approaches
    it. Measured (linear, l_t = 0, 0.95 c_min, dx 0.2 m): f_max / (v/dx) = 0.51, 0.71,
    0.81, 1.01, 2.03 gives P_max errors of -0.7, +1.7, +2.9, +7.4, +31 % and a steady-
    state power ripple of 2.6, 10, 28, 39, 115 % of P_soft; Delta E^in changes sign.
    The hat load's spectrum vanishes at v/dx: at dx 0.2 m the ripple is 2.3, 3.6, 4.4,
    4.4 % for ratios 0.51..1.01 and P_max moves by 0.4 %; at dx 0.1 m 2.3, 3.1, 3.6,
    3.7 % for ratios 0.51, 1.0, 1.5, 2.0, P_max within 0.1 %. The cubic kernel: 2.5, 4.3 %
    at dx 0.2 m (ratios 0.51, 1.01), 3.0, 2.9 % at dx 0.1 m (1.0, 2.0), P_max within 0.5 %.
    """
    dx, f_max, load = params.domain.dx, params.band_limit(), params.load_model()
    ratio = PASSING_RATIO_MAX[load]
    if f_max > ratio * v / dx:
        raise ParameterError(
            f'load.speed = {v:.1f} m/s passes the nodes at v / domain.dx = '
            f'{v / dx:.0f} Hz, too close to numerics.f_max = {f_max:g} Hz for '
            f'numerics.load = {load} (the response would carry a ripple locked to the '
            f'nodes): need f_max <= {ratio * v / dx:.0f} Hz, domain.dx <= '
            f'{ratio * v / f_max:.3g} m or load.speed >= {f_max * dx / ratio:.1f} m/s'
            + ('' if load != 'impulse' else ', or numerics.load = hat'))
