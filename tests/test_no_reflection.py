"""Non-reflective boundaries and restarts on a homogeneous track.

On a homogeneous linear track the exact response is the eigenfield, so any reflection from
the boundaries, any error in the moving load's passage into the right domain, and any
discontinuity at a restart show up as a difference from it.
"""
import numpy as np
import pytest

from transrad_ros.core.solver import Simulation

PEAK = 1.8586e-3                     # |w^e_max| at 0.95 c_min, zeta = 0.05 (physics.md)


def run(case, restarts=()):
    sim = Simulation(case)
    res = sim.run(restarts=restarts)
    exact = sim.track.eigen[0](res.x[None, :] - res.x_load[:, None])
    return sim, res, np.abs(res.w - exact).max(axis=1)


def test_load_crosses_and_leaves_without_reflection(homogeneous_case):
    sim, res, err = run(homogeneous_case)
    assert res.x_load[-1] > sim.track.L + 9.0          # the load has left the domain
    assert err[1:].max() < 5e-3 * PEAK
    late = res.x_load > sim.track.L
    assert err[late].max() < 3e-3 * PEAK               # nothing comes back from x = L


def test_restarts_keep_the_eigenfield(homogeneous_case):
    times = np.linspace(0.0, 0.07, 8)[1:] + 1.234e-5  # off the output grid
    sim, res, err = run(homogeneous_case, times)
    assert len(res.restarts) == len(times)
    assert err[1:].max() < 1.5e-2 * PEAK


def test_restart_is_continuous(homogeneous_case):
    sim = Simulation(homogeneous_case)
    sim.run(t_end=0.03)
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
    from transrad_ros.core.energy import power_input, under_load
    sim, res, _ = run(homogeneous_case)
    mid = (res.x_load > 5.0) & (res.x_load < 15.0)
    P = power_input(homogeneous_case.load.F0, under_load(res.x, res.w_dot, res.x_load))
    assert np.nanmean(P[mid]) == pytest.approx(33.0e3, rel=1e-2)


def test_velocity_change_is_a_restart_towards_the_new_steady_state():
    """After the load slows from 0.95 to 0.8 c_min the field around it relaxes to the
    eigenfield of the new speed (the transient decays), and energy still balances."""
    from transrad_ros.core.eigenfield import Eigenfield
    from transrad_ros.core.energy import energy_balance
    from transrad_ros.core.params import with_overrides
    from transrad_ros.core.params import Params
    case = with_overrides(Params(), transition={'p': 1.0, 'x_tc': 10.0},
                          domain={'L': 40.0, 'dx': 0.1}, numerics={'tail': 5.0, 'f_max': 500.0})
    sim = Simulation(case)
    sim.advance(0.02)
    v2 = 0.8 * case.soft_c_min()
    assert sim.set_velocity(0.02, v2)
    res = sim.run()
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
