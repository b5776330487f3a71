"""Trains of several axles: parameters, presets, the linear superposition, Newmark.

A train's axles are load terms of their own in one Laplace interval (core/interval.py); the
initial field is the sum of their eigenfields and an axle still left of x = 0 acts through
the left domain's eigenfield forcing (core/eigenfield.TrainField) until it enters.
"""
import array

import numpy as np
import pytest
from tools import MEASURED

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.analysis.energy import train_power
from transrad_ros.core.model.params import (ParameterError, Params, from_flat, to_flat,
                                            with_overrides)
from transrad_ros.core.solvers.sequential import Simulation

CASE = 'config/soft_to_stiff.yaml'              # Fig. 8 (at MEASURED: dx 0.1 m, 2000 Hz)
# one frequency grid and end time for every run compared (the duration grows with a train)
LINEAR = ['foundation.plastic=false', 'numerics.load=hat', 'numerics.f_max=1000.0',
          'numerics.t_end=0.16', 'numerics.df=1.5', 'numerics.sigma=15.0']


@pytest.mark.parametrize('flat, match', [
    ({'train.axle_offsets': [2.5]}, r'train\.axle_offsets must start with 0\.0'),
    ({'train.axle_offsets': [0.0, -2.5]}, r'train\.axle_offsets must be a finite number >= 0'),
    ({'train.axle_offsets': [0.0, 17.5, 2.5]}, r'train\.axle_offsets must increase'),
    ({'train.axle_offsets': [0.0, 2.5, 2.5]}, r'train\.axle_offsets must increase'),
    ({'train.axle_offsets': [0.0, float('nan')]}, r'train\.axle_offsets must be a finite'),
    ({'train.axle_offsets': []}, r'train\.axle_offsets must start with 0\.0'),
    ({'train.axle_offsets': 2.5}, r'train\.axle_offsets must be a list of numbers'),
    ({'train.axle_offsets': [0.0, 2.5], 'train.axle_loads': [8e4]},
     r'train\.axle_loads must hold one load per axle of train\.axle_offsets \(2\)'),
    ({'train.axle_offsets': [0.0, 2.5], 'train.axle_loads': [8e4, 0.0]},
     r'train\.axle_loads must be a finite number > 0'),
    ({'train.axle_loads': [float('inf')]}, r'train\.axle_loads must be a finite number > 0'),
    ({'train.axle_loads': ['heavy']}, r'train\.axle_loads must be a number'),
    ({'train.axle_offsets': [0.0, 200.5]},
     r'train\.axle_offsets: a train of 200\.5 m is longer than 4 domains \(domain\.L = 50 m\)'),
])
def test_bad_trains_are_refused_naming_the_parameter(flat, match):
    with pytest.raises(ParameterError, match=match):
        from_flat(flat)


def test_lists_come_as_yaml_lists_overrides_and_ros_arrays():
    """A ROS DOUBLE_ARRAY arrives as array.array('d'); every form gives the same tuples."""
    from_yaml = load_params(shipped_config('train_bogie.yaml'))
    from_set = load_params(CASE, MEASURED + ['train.axle_offsets=[0, 2.5]'])
    from_ros = from_flat({**to_flat(from_set), 'train.axle_offsets': array.array('d', [0, 2.5])})
    assert from_yaml.train == from_set.train == from_ros.train
    assert from_set.train.axle_offsets == (0.0, 2.5) and from_set.axle_loads() == (8e4, 8e4)
    assert Params().axle_loads() == (8e4,)
    assert from_flat(to_flat(from_set)) == from_set          # flat names round-trip


@pytest.mark.parametrize('name, offsets', [
    ('train_single_axle.yaml', [0.0]),
    ('train_bogie.yaml', [0.0, 2.5]),
    ('train_car.yaml', [0.0, 2.5, 17.5, 20.0]),
    ('train_passenger.yaml', [24.5 * c + d for c in range(4) for d in (0.0, 2.5, 17.5, 20.0)]),
])
def test_presets_hold_the_geometry_their_comments_state(name, offsets):
    params = load_params(shipped_config(name))
    assert params.train.axle_offsets == pytest.approx(offsets, abs=1e-12)
    assert params.axle_loads() == (params.load.F0,) * len(offsets)
    assert params.duration() == pytest.approx(
        (params.domain.L + params.numerics.tail + offsets[-1]) / params.velocity())


def test_the_axles_elastic_limit_is_a_single_axle_of_f0():
    """With foundation.q_reference = axle, u_el is the single axle's: the same for a heavier,
    longer train (the limit before trains had their own, kept for earlier results)."""
    from transrad_ros.core.linear.track import Track

    single = Track(load_params(CASE, MEASURED))
    train = Track(load_params(CASE, MEASURED + ['train.axle_offsets=[0.0, 2.5]',
                                                'train.axle_loads=[1.2e5, 1.2e5]',
                                                'foundation.q_reference=axle']))
    assert train.u_el == single.u_el


def _run(overrides):
    sim = Simulation(load_params(CASE, MEASURED + LINEAR + overrides))
    return sim, sim.run()


def test_a_linear_train_is_the_sum_of_its_axles_scaled_responses():
    """Three axles equal the leading axle plus each trailing one's part, scaled, to 1e-10.

    A trailing axle's part is a two-axle run of equal loads minus the leading axle's run,
    scaled to the axle's own load; measured 1.8e-14 of max|w|. Every axle at load.F0
    (train.axle_loads ignored) fails it.
    """
    _, lead = _run([])
    _, second = _run(['train.axle_offsets=[0.0, 2.5]'])
    _, third = _run(['train.axle_offsets=[0.0, 17.5]'])
    _, train = _run(['train.axle_offsets=[0.0, 2.5, 17.5]',
                     'train.axle_loads=[8e4, 6e4, 1e5]'])
    summed = lead.w + 0.75 * (second.w - lead.w) + 1.25 * (third.w - lead.w)
    assert np.abs(train.w - summed).max() < 1e-10 * np.abs(train.w).max()
    assert np.array_equal(train.x_load, lead.x_load)            # the leading axle's position


def test_a_trailing_axle_is_the_shifted_scaled_single_axle_response():
    """A bogie minus its leading axle equals the single axle's run delayed by 2.5 m / v.

    The single axle's field before it enters is its eigenfield (Eqs. 35-37). The trailing
    axle enters mid-interval through the left boundary, the leading one at the interval's
    start from its exact eigenfield, so the two differ by the band limit at the entry:
    measured 8.9e-4 of max|w| at 1000 Hz (3.9e-4 at 2000 Hz, impulse load); 4.0e-3 when
    node 0 takes the trailing axle's whole hat, or none of it, while it crosses x = 0.
    """
    offset, ratio = 2.5, 6e4 / 8e4
    single, lead = _run([])
    _, bogie = _run([f'train.axle_offsets=[0.0, {offset}]', 'train.axle_loads=[8e4, 6e4]'])
    tr = single.track
    t = bogie.t - offset / tr.v
    before = t < 0
    w = np.empty_like(bogie.w)
    w[before] = tr.eigen[0](tr.x[None, :] - tr.v * t[before, None])
    w[~before] = single.interval.state_at(tr, t[~before])[0]
    error = np.abs(bogie.w - lead.w - ratio * w).max() / np.abs(bogie.w).max()
    assert error < 2.5e-3
    assert np.abs(ratio * w).max() > 0.3 * np.abs(bogie.w).max()    # the part is there


def test_train_power_sums_its_axles_power():
    """P^in in all is the sum over the axles inside [0, L], each -F_j w_dot(x_lead - d_j)."""
    sim, res = _run(['train.axle_offsets=[0.0, 2.5]', 'train.axle_loads=[8e4, 6e4]'])
    total, axles = train_power(sim.track.params, res.x, res.w_dot, res.x_load)
    both = np.isfinite(axles).all(axis=1)
    assert both.sum() > 100
    assert np.allclose(total[both], axles[both].sum(axis=1), rtol=1e-14, atol=0)
    entering = ~np.isfinite(axles[:, 1]) & np.isfinite(axles[:, 0])
    assert np.array_equal(total[entering], axles[entering, 0])


@pytest.mark.slow
def test_a_bogie_on_fig8_matches_newmark():
    """Fig. 8 under a two-axle bogie (2.5 m): A_pl, the yielded nodes and when each yielded.

    u_el the single axle's (q_reference axle, as measured). Superposition (hat load, dx 0.1 m,
    2000 Hz) against Newmark on the same grid (dt
    1e-5 s), both with the train's axles: A_pl -1.82437e-4 against -1.82503e-4 m^2
    (0.036 %), the same 16 nodes yielded (x = 32.7-33.0 and 34.0-35.1 m), each first within
    34 us of Newmark's (the step h = 37 us; Newmark switches after its step); 255 branch
    changes against 246. Without its second axle the solver's A_pl is the single axle's,
    -7.36e-5 m^2: 60 % short.
    """
    from transrad_ros.core.reference import newmark
    from transrad_ros.core.solvers.superposition import Superposition

    params = load_params(shipped_config('train_bogie.yaml'),
                         MEASURED + ['numerics.load=hat', 'foundation.q_reference=axle'])
    dt = 1e-5
    sim = Superposition(params)
    sim.run()
    reference = newmark.passage(params, dt)
    A_pl = float(sim.w_pl.sum() * sim.track.dx)
    assert A_pl == pytest.approx(reference.A_pl, rel=1e-3)
    yielded = np.flatnonzero(sim.w_pl < 0)
    assert np.array_equal(yielded, np.flatnonzero(reference.w_pl < 0))
    first = {}
    for event in sim.events:
        for node, _, _ in event.changes:
            first.setdefault(node, event.t)
    assert sorted(first) == list(yielded)
    late = np.array([first[n] for n in yielded]) - reference.first_yield[yielded]
    assert np.abs(late).max() <= sim.h + dt


def test_a_bogies_steady_power_is_its_axles_on_the_steady_state(homogeneous_case):
    """On a homogeneous track each axle's power is -F_j w_dot of the train's steady state.

    The computed field's mean power while both axles are inside [0, L] (0.95 c_min, 2.5 m)
    against F_j v w'(x_j), w the sum of the eigenfields: 891 and 61602 W against 844 and
    61626 W (the trailing axle's field lifts the beam under the leading one, which alone
    would put in 33.0 kW), 7.5e-4 of the total at most; in all 62493 against soft_power's
    62470 W (3.7e-4).
    """
    from transrad_ros.core.analysis.study import soft_power

    params = with_overrides(homogeneous_case, train={'axle_offsets': (0.0, 2.5)})
    sim = Simulation(params)
    res = sim.run()
    total, axles = train_power(params, res.x, res.w_dot, res.x_load)
    inside = (res.x_load > 7.5) & (res.x_load < 17.5)
    field = sim.track.train_field(sim.track.eigen[0])
    steady = params.load.F0 * sim.track.v * field(-sim.track.offsets, 1)
    assert soft_power(sim.track) == pytest.approx(steady.sum(), rel=1e-12)
    assert np.abs(np.nanmean(axles[inside], axis=0) - steady).max() < 2e-3 * steady.sum()
    assert np.nanmean(total[inside]) == pytest.approx(soft_power(sim.track), rel=1e-3)


@pytest.mark.parametrize('reference', ['train', 'axle'])
def test_the_elastic_limit_is_q_times_the_chosen_steady_settlement(reference):
    """foundation.q_reference: u_el = q times the peak steady settlement on the soft side of
    the whole train ('train', the default) or of one axle ('axle').

    One axle of 80 kN at 0.95 c_min, zeta 0.05: w^e_max = -1.8586 mm (the eigenfield's closed
    form, docs/validation.md). The car's peak is taken here from the axles' fields summed
    on a 1 mm grid, not from the code's own peak search: 1.0608 times the axle's.
    """
    from transrad_ros.core.linear.track import Track

    params = load_params(shipped_config('train_car.yaml'),
                         [f'foundation.q_reference={reference}', 'domain.dx=0.1',
                          'numerics.f_max=500.0'])
    track = Track(params)
    one = track.eigen[0]
    xi = np.arange(-40.0, 10.0, 1e-3)
    car = -min(sum(one(xi + d) for d in params.train.axle_offsets))
    assert abs(-one(np.linspace(-1.0, 1.0, 20001)).min() - 1.8586e-3) < 5e-8
    expected = params.foundation.q * (car if reference == 'train' else 1.8586e-3)
    assert track.u_el == pytest.approx(expected, rel=2e-5)
