"""Radiated energy (Sect. 4.4): the free-field flux (Eq. 76) and its spectrum (Eq. 77)."""
import numpy as np
import pytest

from tools import CONFIG
from transrad_ros.config import load_params
from transrad_ros.core.energy import (free_field_flux, spectral_energy_density,
                                      spectral_integral)
from transrad_ros.core.solver import Simulation

SETS = ['domain.dx=0.1', 'numerics.f_max=500.0', 'foundation.damping=constant',
        'foundation.plastic=false']


def flux(sets, x_c, side):
    sim = Simulation(load_params(CONFIG / 'soft_to_stiff.yaml', sets))
    res = sim.run()
    S, parts = free_field_flux(res.x, res.t, res.w, res.w_dot, res.x_load,
                               sim.track.eigen[side], x_c)
    total, _ = free_field_flux(res.x, res.t, res.w, res.w_dot, res.x_load,
                               _zero_field(sim.track.eigen[side]), x_c)
    dt = res.t[1] - res.t[0]
    return res.t, S, parts, S.sum() * dt, total.sum() * dt


def _zero_field(eigen):
    """An eigenfield of no load: subtracting it leaves the whole field."""
    return type(eigen)(eigen.rho, eigen.c, eigen.k, 1e-300, eigen.v)


def test_free_field_flux_vanishes_on_a_homogeneous_track():
    _, _, _, E_f, E_total = flux(SETS + ['transition.p=1.0'], 25.0, 0)
    assert abs(E_total) > 1.0e-5                            # the eigenfield carries energy
    assert abs(E_f) < 1e-3 * abs(E_total)                    # measured 3e-5 at 2000 Hz


def test_flux_in_time_and_from_the_spectrum_agree():
    t, _, parts, E_f, _ = flux(SETS, 25.0, 0)
    omega, E_s = spectral_energy_density(t, parts)
    assert E_f < 0                                           # the free field runs left
    assert spectral_integral(omega, E_s, len(t)) == pytest.approx(E_f, rel=1e-6)
    assert np.all(np.isfinite(E_s))


@pytest.mark.parametrize('n', [512, 513])
def test_spectral_integral_is_parseval_for_even_and_odd_lengths(n):
    rng = np.random.default_rng(n)
    t = np.arange(n) * 1e-4
    parts = rng.standard_normal((4, n))            # white noise: no bin is negligible
    in_time = np.sum(parts[0] * parts[1] - parts[2] * parts[3]) * 1e-4
    omega, E_s = spectral_energy_density(t, parts)
    assert spectral_integral(omega, E_s, n) == pytest.approx(in_time, rel=1e-10)
