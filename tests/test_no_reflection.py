"""Non-reflective boundaries and restarts on a homogeneous track.

On a homogeneous linear track the exact response is the eigenfield, so any reflection from
the boundaries, any error in the moving load's passage into the right domain, and any
discontinuity at a restart show up as a difference from it.
"""
import numpy as np
import pytest

from tools import CONFIG
from transrad_ros.config import load_params
from transrad_ros.core.reference.benchmark import benchmark_for
from transrad_ros.core.analysis.error import relative_error
from transrad_ros.core.model.params import Params, with_overrides
from transrad_ros.core.solvers.sequential import Simulation

PEAK = 1.8586e-3                     # |w^e_max| at 0.95 c_min, zeta = 0.05 (physics.md)


class Recording(Simulation):
    """Records the largest jump of w_dot across each restart, over all nodes."""

    jumps: list

    def _restart_here(self, t, u_peak=None):
        old = self.interval
        super()._restart_here(t, u_peak)
        probe = np.array([t + 1e-7])                 # the limit from above
        jump = self.interval.state_at(self.track, probe)[1] - old.state_at(self.track, probe)[1]
        self.jumps = getattr(self, 'jumps', []) + [np.abs(jump).max()]


def run(case, restarts=()):
    sim = Recording(case)
    res = sim.run(restarts=restarts)
    exact = sim.track.eigen[0](res.x[None, :] - res.x_load[:, None])
    return sim, res, np.abs(res.w - exact).max(axis=1)


def test_load_crosses_and_leaves_without_reflection(homogeneous_case):
    """The eigenfield throughout, also while the load passes into the right domain.

    Measured: max |w - w^e| 1.8e-4 PEAK, 1.5e-4 PEAK once the load is past L. The load
    starts in the left domain (Track.lead), on the steady state, so that there is no free
    field here to reflect, and one interval, whose high-frequency correction has decayed by
    t = 0: the ends and the correction are guarded where they act, by the restarts below
    (tests/knockouts.py).
    """
    sim, res, err = run(homogeneous_case)
    assert res.x_load[-1] > sim.track.L + 9.0          # the load has left the domain
    assert err[1:].max() < 5e-4 * PEAK
    late = res.x_load > sim.track.L
    assert err[late].max() < 3e-4 * PEAK               # nothing comes back from x = L


def test_restarts_keep_the_eigenfield(homogeneous_case):
    """Seven restarts off the output grid. Measured: max |w - w^e| 3.8e-3 PEAK (that of the
    start-up, as without restarts) and w_dot jumps of at most 0.51 % of max |w_dot|. With the
    restarts at the requested times instead of snapped to the load on a node or mid-cell
    (tests/knockouts.py restart_snapping) 1.04e-2 PEAK and 1.67 %; with w_ddot0 = 0
    (w_ddot0_look_back) jumps of 4.6 %."""
    times = np.linspace(0.0, 0.07, 8)[1:] + 1.234e-5  # off the output grid
    sim, res, err = run(homogeneous_case, times)
    assert len(res.restarts) == len(times)
    assert err[1:].max() < 6e-3 * PEAK
    assert max(sim.jumps) < 1e-2 * np.abs(res.w_dot).max()


def test_clustered_restarts_keep_the_eigenfield(homogeneous_case):
    """24 restarts within 2 ms at 1000 Hz, as yielding nodes make them one after another: each
    hands the next interval its state, and the displacement's part of w0_ddot / s^3 beyond
    omega_max (I_c) must be in it. Measured: max |w - w^e| 1.37e-2 PEAK, 8.5e-3 PEAK from
    5 ms after the last restart; without I_c (tests/knockouts.py third_order_correction)
    2.31e-2 and 1.66e-2, the error a wake each restart leaves behind the load."""
    case = with_overrides(homogeneous_case, numerics={'f_max': 1000.0})
    times = 0.03 + np.linspace(0.0, 2e-3, 24)
    sim, res, err = run(case, times)
    assert len(res.restarts) == len(times)
    assert err[1:].max() < 1.6e-2 * PEAK
    assert err[res.t > times[-1] + 5e-3].max() < 1.0e-2 * PEAK


def test_restarts_keep_the_radiated_field_outgoing():
    """Fig. 7's abrupt transition (dx 0.1 m, 500 Hz) radiates a free field through both ends;
    after a restart each end's forcing must carry on what left before it (Eqs. 52-67). The
    error e(x) of Eq. 75 against the benchmark cut at 500 Hz near the ends, with 10 artificial
    events: measured 2.28e-2 (left, x < 5 m) and 1.26e-2 (right, x > 45 m), 2.2e-2 and 5.2e-3
    without events (the start-up). Without the history terms (tests/knockouts.py
    boundary_history) the run is refused as NumericalInstability (w_dot jumps 2.6 % at the
    left end); without that refusal e is 7.43e-2 and 1.31e-2."""
    case = load_params(CONFIG / 'fig7.yaml', ['domain.dx=0.1', 'numerics.f_max=500.0'])
    sim = Simulation(case)
    res = sim.run(restarts=np.linspace(0.0, sim.track.duration, 12)[1:-1])
    e = relative_error(res.w, benchmark_for(case, res.x, res.t, f_max=500.0))
    assert e[res.x < 5.0].max() < 3e-2
    assert e[res.x > 45.0].max() < 2e-2


@pytest.mark.parametrize('load, power_rel', [('hat', 3e-2), ('cubic', 3e-3)])
def test_load_kernels_remove_the_node_passing_ripple(load, power_rel):
    """At dx 0.2 m, 2000 Hz the load passes the nodes at 1972 Hz, inside the band: nodal
    impulses (Eq. 25) would make the power input ripple; a kernel whose spectrum vanishes at
    v/dx does not. Measured over 5-15 m, (max - min) / mean of P: 3.6 % (hat), 3.0 % (cubic);
    mean P 32.40 kW (hat: its second moment lowers the peak), 33.03 kW (cubic). With the
    kernels replaced by impulses (tests/knockouts.py load_kernels) 38.6 %."""
    from transrad_ros.core.analysis.energy import power_input
    from transrad_ros.core.linear.under_load import under_load
    case = with_overrides(Params(), transition={'p': 1.0, 'x_tc': 10.0},
                          domain={'L': 20.0, 'dx': 0.2},
                          numerics={'tail': 2.0, 'f_max': 2000.0, 'load': load})
    res = Simulation(case).run()
    power = power_input(case.load.F0, under_load(res.x, res.w_dot, res.x_load))
    steady = power[(res.x_load > 5.0) & (res.x_load < 15.0)]
    assert (steady.max() - steady.min()) / steady.mean() < 8e-2
    assert steady.mean() == pytest.approx(33.0e3, rel=power_rel)      # physics.md


def test_restart_is_continuous(homogeneous_case):
    sim = Simulation(homogeneous_case)
    sim.advance(0.03)
    old = sim.interval
    T = 0.0301234
    sim.restart(T)
    new = sim.interval
    for dt in (0.0, 2e-4, 1e-3):
        w_old, v_old = old.state_at(sim.track, np.array([T + dt]))
        w_new, v_new = new.state_at(sim.track, np.array([T + dt]))
        assert np.abs(w_new - w_old).max() < 1e-2 * PEAK
        assert np.abs(v_new - v_old).max() < 2e-2 * np.abs(v_old).max()


def test_steady_power_input(homogeneous_case):
    """33.0 kW at 0.95 c_min, zeta = 0.05 (physics.md), from the computed field."""
    from transrad_ros.core.analysis.energy import power_input
    from transrad_ros.core.linear.under_load import under_load
    sim, res, _ = run(homogeneous_case)
    mid = (res.x_load > 5.0) & (res.x_load < 15.0)
    P = power_input(homogeneous_case.load.F0, under_load(res.x, res.w_dot, res.x_load))
    assert np.nanmean(P[mid]) == pytest.approx(33.0e3, rel=1e-2)


def test_velocity_change_is_a_restart_towards_the_new_steady_state():
    """After the load slows from 0.95 to 0.8 c_min the field around it relaxes to the
    eigenfield of the new speed (the transient decays), and energy still balances."""
    from transrad_ros.core.model.eigenfield import Eigenfield
    from transrad_ros.core.analysis.energy import energy_balance
    case = with_overrides(Params(), transition={'p': 1.0, 'x_tc': 10.0},
                          domain={'L': 40.0, 'dx': 0.1}, numerics={'tail': 5.0, 'f_max': 500.0})
    sim = Simulation(case)
    v2 = 0.8 * case.soft_c_min()
    res = sim.run(speeds=[(0.02, v2)])
    assert len(res.restarts) == 1 and sim.v == v2
    tr = sim.track
    new = Eigenfield(tr.rho, tr.c[0], tr.k['A'][0], tr.F0, v2)
    errors = []
    for t in (0.03, 0.07, 0.11):
        k = int(np.argmin(np.abs(res.t - t)))
        near = np.abs(res.x - res.x_load[k]) < 5.0
        errors.append(np.abs(res.w[k, near] - new(res.x[near] - res.x_load[k])).max())
    peak = abs(new.peak()[1])
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.05 * peak   # measured 2.7 %
    terms = energy_balance(res.x, res.t, res.w, res.w_dot, res.x_load, tr.F0, tr.rho,
                           sim.coefficient_log, 3.0, 37.0)
    residual = (terms['load_work'] - terms['energy_change'] - terms['viscous']
                - terms['foundation'] - terms['flux_out'])
    assert abs(residual) < 1e-2 * abs(terms['viscous'])


def test_velocity_change_past_the_domain_is_not_followed(homogeneous_case):
    sim = Simulation(homogeneous_case)
    sim.advance(0.06)                                  # load at 23.7 m, past L = 20 m
    assert not sim.set_velocity(0.06, 300.0)
