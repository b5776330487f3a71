"""The discretised track of one case: grid, profiles, frequency grid, operator, boundaries.

Everything here is fixed for a case and shared by all linear intervals: the frequency grid
is the same for every interval, so the banded operator and the boundary projections are
built once.
"""
from __future__ import annotations

import numpy as np

from . import profile
from .boundary import SemiInfinite
from .eigenfield import Eigenfield, TrainField
from .laplace import FrequencyGrid
from .operator import BeamOperator, Factorised
from .params import ParameterError, Params, scaled
from .stencil import fornberg

SLOPE_STENCIL = fornberg(np.arange(7), 1)            # one-sided w' at an end node, O(dx^6)
KAPPA_DX_MAX = 2.0          # highest bending wavenumber x dx the grid must carry at f_max
PASSING_RATIO_MAX = {'impulse': 0.6, 'hat': 2.0, 'cubic': 2.0}   # f_max / (v/dx), by load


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
        shape = profile.shape_cells(self.x, self.dx, params)
        self.k = {h: profile.stiffness(shape, sc.k_soft[h], tr.p) for h in 'ABCD'}
        self.c = profile.damping(self.k['A'], sc.rho, fnd.zeta, fnd.damping, sc.c_soft)
        # semi-infinite domains: the profile's end values, homogeneous beyond
        end_shape = profile.shape_point(np.array([-1.0, self.L + 1.0]), params)
        kA_ends = profile.stiffness(end_shape, sc.k_soft['A'], tr.p)
        c_ends = profile.damping(kA_ends, sc.rho, fnd.zeta, fnd.damping, sc.c_soft)
        self.duration = params.duration()
        num = params.numerics
        window = num.window * self.duration
        df = num.df if num.df > 0 else 1.0 / window
        sigma = num.sigma if num.sigma > 0 else num.sigma_window / window
        self.grid = FrequencyGrid(num.f_max, df, sigma)
        if self.grid.period < 2.0 * self.duration:
            raise ParameterError(
                f'numerics.df = {df} Hz cannot resolve a run of {self.duration:.3f} s: '
                f'need df <= {0.5 / self.duration:.4g} Hz')
        self._check_spatial_resolution(num.f_max)
        self.check_speed(sc.v)
        self.eigen = [Eigenfield(sc.rho, c_ends[i], kA_ends[i], sc.F0, sc.v) for i in (0, 1)]
        soft = 0 if tr.direction == 'soft_to_stiff' else 1
        # elastic limit: q times the soft side's peak steady-state settlement (Sect. 3)
        self.u_el = fnd.q * abs(self.eigen[soft].peak()[1])
        # the train's peak steady-state settlement there: u_el / q for a single axle of F0
        self.u_steady = abs(self.train_field(self.eigen[soft]).peak()[1])
        rate = 0.05 * self.grid.omega[-1]
        self.ends = [SemiInfinite(side, x_end, sc.rho, c_ends[i], kA_ends[i], self.grid,
                                  self.eigen[i], rate)
                     for i, (side, x_end) in enumerate((('left', 0.0), ('right', self.L)))]
        self.op = BeamOperator(self.M, self.dx, self.grid.s, self.ends[0].k, self.ends[1].k)
        self.factors = Factorised(lambda c, k: self.op.band(c, k, sc.rho), self.grid.s,
                                  self.c, self.k['A'])
        self._delays = (None, None)

    def node_delays(self, v: float) -> np.ndarray:
        """exp(-s m dx / v) for m = 0..M-1 (M, n): the load's arrival delays between nodes."""
        if self._delays[0] != v:
            self._delays = (v, np.exp(-np.multiply.outer(self.x / v, self.grid.s)))
        return self._delays[1]

    def _check_spatial_resolution(self, f_max: float) -> None:
        """Refuse frequencies whose bending waves the grid cannot carry.

        The 9-point stencil (Eq. 79) undershoots kappa^4 by 15 % at kappa dx = 2 and by 37 %
        at 2.55: there the interior beam no longer matches the semi-infinite domains'
        continuous dynamic stiffness. Measured at dx 0.2 m and 4000 Hz (kappa dx 2.55): grid-
        scale noise at the right boundary, w_dot jumps of 12 % at restarts and A_pl 5.5 % off
        its converged value; at 2000 Hz (kappa dx 1.8) A_pl is within 0.2 %.
        """
        kappa = (self.rho * (2 * np.pi * f_max) ** 2) ** 0.25      # bare beam, scaled by EI
        if kappa * self.dx > KAPPA_DX_MAX:
            raise ParameterError(
                f'numerics.f_max = {f_max:g} Hz needs a finer grid than domain.dx = '
                f'{self.dx:g} m (bending wavelength {2 * np.pi / kappa:.3g} m): need '
                f'domain.dx <= {KAPPA_DX_MAX / kappa:.3g} m, or numerics.f_max <= '
                f'{(KAPPA_DX_MAX / self.dx) ** 2 / np.sqrt(self.rho) / (2 * np.pi):.4g} Hz')

    def check_speed(self, v: float) -> None:
        """Refuse a load speed whose node-passing frequency v/dx the band would resolve.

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
        f_max = self.params.numerics.f_max
        load = self.params.numerics.load
        ratio = PASSING_RATIO_MAX[load]
        if f_max > ratio * v / self.dx:
            raise ParameterError(
                f'load.speed = {v:.1f} m/s passes the nodes at v / domain.dx = '
                f'{v / self.dx:.0f} Hz, too close to numerics.f_max = {f_max:g} Hz for '
                f'numerics.load = {load} (the response would carry a ripple locked to the '
                f'nodes): need f_max <= {ratio * v / self.dx:.0f} Hz, domain.dx <= '
                f'{ratio * v / f_max:.3g} m or load.speed >= {f_max * self.dx / ratio:.1f} m/s'
                + ('' if load != 'impulse' else ', or numerics.load = hat'))

    def train_field(self, eigen: Eigenfield) -> TrainField:
        """Return the train's steady state made of ``eigen``, the field of one axle of F0."""
        return TrainField(eigen, self.offsets, self.loads / eigen.F0)

    def initial_state(self, x_load: float) -> tuple[np.ndarray, np.ndarray]:
        """Input initial conditions (Eqs. 35-37): the train's field on the entry side.

        ``x_load`` is the leading axle's position; the field is the sum of the axles'
        eigenfields.
        """
        field = self.train_field(self.eigen[0])
        xi = self.x - x_load
        return field(xi), field.velocity(xi)

    def end_slopes(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """dw/dx at x = 0 and x = L from the nodal field (..., M), one-sided O(dx^6)."""
        return (w[..., :7] @ SLOPE_STENCIL / self.dx,
                -(w[..., ::-1][..., :7] @ SLOPE_STENCIL) / self.dx)
