"""Radiated energy (Sect. 4.4): the free-field flux (Eq. 76) and its spectrum (Eq. 77)."""
import numpy as np
import pytest

from tools import CONFIG, MEASURED
from transrad_ros.cli.study import RADIATION, RADIATION_DEFAULTS
from transrad_ros.config import load_params
from transrad_ros.core.reference import newmark
from transrad_ros.core.reference.benchmark import free_field_energy_for
from transrad_ros.core.analysis.energy import (free_field_flux, section_nodes,
                                               spectral_energy_density, spectral_integral)
from transrad_ros.core.solvers.factory import make_solver
from transrad_ros.core.solvers.sequential import Simulation
from transrad_ros.core.analysis.study import (SECTION, _radiated, case, grid_eigenfield,
                                              homogeneous, radiation_start)
from transrad_ros.core.linear.track import Track

SETS = ['domain.dx=0.1', 'numerics.f_max=500.0', 'foundation.damping=constant',
        'foundation.plastic=false']
# the linear abrupt limit of Fig. 13's case at the study's resolution and window
ABRUPT = {**RADIATION_DEFAULTS, **RADIATION, 'transition.l_t': 0.0, 'foundation.plastic': False}


def flux(sets, x_c, side):
    params = load_params(CONFIG / 'soft_to_stiff.yaml', MEASURED + sets)
    sim = Simulation(params)
    res = sim.run()
    eigen = Simulation(homogeneous(params, side, sim.track.grid)).run()
    S, parts = free_field_flux(res.x, res.w, res.w_dot, eigen.w, eigen.w_dot, x_c)
    zero = np.zeros_like(res.w)                 # subtracting nothing leaves the whole field
    total, _ = free_field_flux(res.x, res.w, res.w_dot, zero, zero, x_c)
    dt = res.t[1] - res.t[0]
    return res.t, S, parts, S.sum() * dt, total.sum() * dt


def test_free_field_flux_vanishes_on_a_homogeneous_track():
    _, _, _, E_f, E_total = flux(SETS + ['transition.p=1.0'], 25.0, 0)
    assert abs(E_total) > 1.0e-5                            # the eigenfield carries energy
    assert E_f == 0.0                      # the same grid's eigenfield is the run itself


def test_flux_in_time_and_from_the_spectrum_agree():
    t, _, parts, E_f, _ = flux(SETS, 25.0, 0)
    omega, E_s = spectral_energy_density(t, parts)
    assert E_f < 0                                           # the free field runs left
    assert spectral_integral(omega, E_s, len(t)) == pytest.approx(E_f, rel=1e-6)
    assert np.all(np.isfinite(E_s))


def test_section_eigenfield_is_the_homogeneous_run_at_its_nodes():
    """grid_eigenfield inverts the section's nodes only, by the direct trapezoidal sum: the
    homogeneous track's whole run (one FFT over every node) at those nodes, to 1e-13 of its
    peak (9e-15 and 2e-14 measured); on another frequency grid it is refused."""
    params = load_params(CONFIG / 'soft_to_stiff.yaml', MEASURED + SETS)
    grid = Track(params).grid
    medium = homogeneous(params, 1, grid)
    run = Simulation(medium).run()
    at = section_nodes(run.x, params.transition.x_tc + SECTION)
    w, w_dot = grid_eigenfield(medium, grid, run.t[5:], at)
    assert np.abs(w - run.w[5:, at]).max() < 1e-13 * np.abs(run.w).max()
    assert np.abs(w_dot - run.w_dot[5:, at]).max() < 1e-13 * np.abs(run.w_dot).max()
    with pytest.raises(ValueError, match='frequency grid is not the case'):
        grid_eigenfield(homogeneous(params, 1), grid, run.t, at)


@pytest.mark.parametrize('n', [512, 513])
def test_spectral_integral_is_parseval_for_even_and_odd_lengths(n):
    rng = np.random.default_rng(n)
    t = np.arange(n) * 1e-4
    parts = rng.standard_normal((4, n))            # white noise: no bin is negligible
    in_time = np.sum(parts[0] * parts[1] - parts[2] * parts[3]) * 1e-4
    omega, E_s = spectral_energy_density(t, parts)
    assert spectral_integral(omega, E_s, n) == pytest.approx(in_time, rel=1e-10)


@pytest.mark.slow
def test_exact_free_field_energy_is_converged_in_frequency():
    """Eq. (77) on the benchmark's free field: 97.11341 J left, 0.1942267 J right (Table 1,
    abrupt, constant damping, 0.95 c_min); the integrand above 1000 Hz adds 4e-11 J."""
    params = case(ABRUPT)
    for x_c in (25.0, 45.0):
        fine = free_field_energy_for(params, x_c, f_max=4000.0, n_freq=400_001)
        assert free_field_energy_for(params, x_c) == pytest.approx(fine, rel=1e-9)
    assert free_field_energy_for(params, 25.0) == pytest.approx(-97.11341, rel=1e-6)


@pytest.mark.slow
def test_linear_radiated_energy_matches_the_exact_value_on_both_sides():
    """E^f of the study (_radiated) against the exact value of the abrupt linear track.

    Measured at dx 0.1 m, 2000 Hz, impulses: left 97.1193 J against 97.1134 (+0.006 %),
    right 0.19430 J against 0.19423 (+0.04 %). Knocked out (tests/knockouts.py), each
    fails: against the analytic eigenfield instead of the same grid's, left +0.045 % and
    right -36 % (the discrete near field of the load, as it passes the section and leaves
    the domain at x = L 5 m on, no longer cancels); integrated from the run's start, right
    +7.6 % (the load's entry transient); with the study's former tail of 10 m, left
    -0.36 % and right -2.7 % (the window).
    """
    params = case(ABRUPT)
    sim = Simulation(params)
    radiated = _radiated(params, sim.track, sim.run(), False)
    x_tc = params.transition.x_tc
    assert radiated['E_left'] == pytest.approx(-free_field_energy_for(params, x_tc - SECTION),
                                               rel=2e-4)
    assert radiated['E_right'] == pytest.approx(free_field_energy_for(params, x_tc + SECTION),
                                                rel=1.5e-3)


def newmark_radiated_right(params, dt):
    """E^f_right [J] of the Newmark check: the case and the stiff medium's homogeneous track
    stepped on the same grid, over the study's window (radiation_start to the run's end)."""
    track = Track(params)
    x_c = params.transition.x_tc + SECTION
    j = int(round(x_c / track.dx))
    probes = np.arange(j - 4, j + 5)
    x_end = params.duration() * params.velocity()
    run, eigen = (newmark.passage(p, dt, x_end, probes) for p in (params, homogeneous(params, 1)))
    window = params.velocity() * run.t >= radiation_start(track)
    S, _ = free_field_flux(track.x[probes], run.w[window], run.w_dot[window], eigen.w[window],
                           eigen.w_dot[window], x_c)
    return params.beam.EI * S.sum() * dt


@pytest.mark.slow
def test_nonlinear_radiated_energy_matches_newmark_on_the_same_grid():
    """Fig. 14's case (l_t 0.1 m, 0.95 c_min, zeta 0.05) with the hat load, the discrete
    model Newmark steps (core/newmark.py): E^f_right of the study against Newmark's.

    Measured by the default method (stepping): 0.47011 J against 0.47125 (dt 1e-5 s), 0.24 %
    apart (A_pl -7.874e-5 against -7.875e-5 m^2); by superposition 0.47020 J, 0.22 %, and
    0.57 and 0.87 % at l_t 1 and 2 m. Knocked out (tests/knockouts.py):
    against the analytic eigenfield, the study's value is 0.47830 J, 1.5 % high: fails.
    """
    params = case({**RADIATION_DEFAULTS, **RADIATION, 'transition.l_t': 0.1,
                   'numerics.load': 'hat'})
    sim = make_solver(params)
    radiated = _radiated(params, sim.track, sim.run(), False)
    assert radiated['E_right'] == pytest.approx(newmark_radiated_right(params, 1e-5), rel=7e-3)
