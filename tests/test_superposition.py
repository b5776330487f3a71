"""The superposition solver against the sequential one, Newmark and its own limits.

Two methods for the same discrete model (core/solver.py restarts a Laplace interval of the
whole domain at every event; core/superposition.py steps only the yielding nodes' reaction
corrections on the elastic track's Green's functions), so they must agree where both are
resolved; the sequential method needs 2000 Hz at dx 0.1 m for that (at 1000 Hz its A_pl is
7 % short, the superposition's within 0.02 % of its 2000 Hz value).
"""
import gc
import time
import weakref

import numpy as np
import pytest
from scipy.integrate import quad
from tools import CONFIG, MEASURED

from transrad_ros.config import load_params
from transrad_ros.core.model import law
from transrad_ros.core.reference import newmark
from transrad_ros.core.solvers import superposition
from transrad_ros.core.solvers import zone, zone_kernels
from transrad_ros.core.solvers.green import FIELD_DTYPE, hat_transforms
from transrad_ros.core.analysis.energy import train_power
from transrad_ros.core.model.params import ParameterError
from transrad_ros.core.solvers.contract import Frames
from transrad_ros.core.solvers.sequential import Simulation
from transrad_ros.core.solvers.events import ZoneExceeded
from transrad_ros.core.solvers.kept import Kept
from transrad_ros.core.solvers.stepping import Stepping
from transrad_ros.core.solvers.superposition import WINDOW, Superposition
from transrad_ros.core.linear.track import Track

CASE = CONFIG / 'soft_to_stiff.yaml'            # Fig. 8 (at MEASURED: dx 0.1 m, 2000 Hz)
COARSE = ['numerics.f_max=500.0']


def plastic_area(sim):
    return float(np.trapezoid(sim.w_pl, sim.track.x))


@pytest.fixture(scope='module')
def converged_track():
    return Track(load_params(CASE, MEASURED + ['numerics.load=hat']))


@pytest.fixture(scope='module')
def converged_kept(converged_track):
    return Kept(converged_track)


@pytest.fixture(scope='module')
def coarse():
    params = load_params(CASE, MEASURED + COARSE + ['numerics.load=hat'])
    track = Track(params)
    sim = Superposition(params, track=track)
    return sim, sim.run()


def test_hat_transforms_match_quadrature():
    """The hats' Laplace transforms (whole, left and right halves) against quadrature."""
    h = 3.7e-5
    s = np.array([20.0 + 0j, 20.0 + 5e3j, 15.0 + 1.2e4j, 1.0 + 9e4j])
    whole, left, right = hat_transforms(s, h)
    for k, z in enumerate(s):
        def part(f, a, b):
            re = quad(lambda t: f(t) * np.exp(-z * t).real, a, b, epsabs=1e-16)[0]
            im = quad(lambda t: f(t) * np.exp(-z * t).imag, a, b, epsabs=1e-16)[0]
            return re + 1j * im
        expect_left = part(lambda t: 1 + t / h, -h, 0.0)
        expect_right = part(lambda t: 1 - t / h, 0.0, h)
        assert abs(left[k] - expect_left) < 1e-12 * h
        assert abs(right[k] - expect_right) < 1e-12 * h
        assert abs(whole[k] - expect_left - expect_right) < 1e-12 * h


def test_hermite_peak_finds_the_maximum_of_a_cubic():
    """A cubic is its own Hermite interpolant: the located peak is exact."""
    h = 2.0
    u = np.poly1d([-0.3, 0.2, 1.0, 0.5])       # rises at 0, falls at h
    du = u.deriv()
    t_peak = max(r.real for r in du.roots if 0 < r.real < h)
    got = zone_kernels.hermite_peak(np.array([u(0)]), np.array([u(h)]), np.array([du(0)]),
                                    np.array([du(h)]), h)
    assert abs(got[0] - u(t_peak)) < 1e-13


@pytest.mark.parametrize('norm', [0.006, 1.5])
def test_a_step_system_is_solved_on_its_support(norm):
    """g = diag(dk) (a_w + K_0 g) + diag(dc) (a_v + K_0' g) + R_h, zero off the support.

    At the node's step the coupling's norm is about 0.006 and the fixed point converges to
    round-off (1.7e-16 of the largest value here); at 1.5 it diverges, and the direct solve
    takes over (without it: residual 9 after its 40 iterations).
    """
    rng = np.random.default_rng(3)
    Y = 12
    dk, dc, R_h = np.zeros(Y), np.zeros(Y), np.zeros(Y)
    dk[[2, 3, 7]] = [-1.0, -2.0, 0.5]
    dc[[3, 9]] = [0.3, -0.2]
    R_h[[5, 7]] = [0.1, -0.4]                       # node 5: on branch A, a residual force
    k0w, k0v = rng.standard_normal((Y, Y)), rng.standard_normal((Y, Y))     # [j, i]
    support, coupling = zone_kernels.system(dk, dc, R_h, k0w, k0v)
    scale = norm / np.linalg.norm(coupling, 2)
    k0w, k0v = k0w * scale, k0v * scale
    support, coupling = zone_kernels.system(dk, dc, R_h, k0w, k0v)
    assert list(support) == [2, 3, 5, 7, 9]
    a_w, a_v = rng.standard_normal(Y), rng.standard_normal(Y)
    g, w, v = zone_kernels.solve(support, coupling, dk, dc, R_h, a_w, a_v, np.empty(Y),
                                 np.empty(Y), k0w, k0v)
    assert np.all(g[np.setdiff1d(np.arange(Y), support)] == 0.0)
    for got, expect in ((w, a_w + k0w.T @ g), (v, a_v + k0v.T @ g), (g, dk * w + dc * v + R_h)):
        assert np.abs(got - expect).max() <= 5e-16 * np.abs(expect).max()


@pytest.mark.slow
def test_linear_softening_agrees_with_the_sequential_solver(converged_track, converged_kept):
    """Branch A halved on 8 nodes: a linear track that both methods solve exactly.

    The sequential solver solves the softened operator; the superposition solver the
    elastic one plus the corrections (k_A - k) w of the 8 nodes. Measured at 2000 Hz:
    w 4.0e-5 of max|w| apart (the band limit, not the step), w_dot 1.7e-3 of max|w_dot|.
    Without the Green's functions' tails beyond omega_max (green.Green._tails returning
    zeros) w_dot was 6.1e-3 apart and w 3.9e-5.
    """
    tr = converged_track
    params = tr.params
    soft = law.Foundation(k={h: tr.k[h].copy() for h in 'ABCD'}, c=tr.c, c_S=tr.sc.c_S,
                          u_el=1e3)                       # never yields: linear
    soft.k['A'][336:344] *= 0.5                           # x = 33.6..34.3 m
    a = Simulation(params, track=tr, foundation=soft).run()
    sim = Superposition(params, track=tr, foundation=soft, kept=converged_kept)
    b = sim.run()
    scale = np.abs(a.w).max()
    assert np.abs(a.w - b.w).max() < 1e-4 * scale
    assert np.abs(a.w_dot - b.w_dot).max() < 3e-3 * np.abs(a.w_dot).max()
    elastic = Simulation(params, track=tr).run()
    assert np.abs(a.w - elastic.w).max() > 30 * 1e-4 * scale     # the change is visible


@pytest.mark.slow
def test_hat_load_a_pl_matches_newmark(converged_track, converged_kept):
    """Fig. 8 with the hat load: A_pl against the Newmark check on the same grid.

    Measured: superposition -7.3577e-5 m^2, Newmark -7.3597e-5 (dt 1e-5 s; -7.3663e-5 at
    2e-5): 0.03 % apart; the issue asks for 0.1 %.
    """
    sim = Superposition(converged_track.params, track=converged_track, kept=converged_kept)
    sim.run()
    reference = newmark.plastic_area(converged_track.params, 1e-5)
    assert abs(plastic_area(sim) / reference - 1) < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize('sets', [['transition.p=2.0'], ['foundation.q=1.3'],
                                  ['load.speed=1.1']], ids=['p2', 'q1.3', 'supercritical'])
def test_a_pl_of_untuned_cases_matches_newmark(sets):
    """Fig. 8 with one parameter changed, hat load, against Newmark on the same grid; the
    stepping solver (the default method) too.

    Measured, Newmark at dt 5e-6 s: +0.001 %, +0.036 % and +0.054 % (at 1e-5 s, as in
    benchmarks/crosscheck.py and docs/validation.md: -0.02 %, -0.06 %, +0.09 %; Newmark's
    own step error, first order, falls from 0.17 % to 0.034 % at 1.1 c_min as dt halves);
    the stepping solver (16 steps a sample) -0.012 %, +0.020 % and -0.036 % (with its steps
    not settled, ``stepping.TRIES = 0``, p 2 loses its A_pl and 1.1 c_min yields at x = 0);
    the sequential method -2.9 %, -6.2 % and -0.79 %.
    """
    params = load_params(CASE, MEASURED + ['numerics.load=hat'] + sets)
    reference = newmark.plastic_area(params, 5e-6)
    for method in (Superposition, Stepping):
        sim = method(params)
        sim.run()
        assert abs(plastic_area(sim) / reference - 1) < 1e-3, method.__name__


@pytest.mark.slow
def test_a_pl_converges_as_the_step_falls(converged_track, converged_kept):
    """A_pl for h = dt / r, r = 1, 2, 4, 8: converged in the step from r = 1.

    Measured: -7.35757, -7.35769, -7.35787, -7.35792e-5 m^2 (changes 1.6e-5, 2.4e-5, 7.0e-6
    relative). With the load started on x = 0 (before Track.lead) -7.36140, -7.36218,
    -7.36222, -7.36223e-5: the first step's change was 1.1e-4, then 5.7e-6 and 2.3e-6.
    """
    values = []
    for r in (1, 2, 4, 8):
        params = load_params(CASE, MEASURED + ['numerics.load=hat', f'numerics.substeps={r}'])
        sim = Superposition(params, track=converged_track, kept=converged_kept)
        sim.run()
        values.append(plastic_area(sim))
    changes = np.abs(np.diff(values)) / abs(values[-1])
    assert np.all(changes < 7e-5) and changes[-1] < 2e-5


@pytest.mark.slow
def test_second_passage_agrees_with_the_sequential_solver(converged_track, converged_kept):
    """A second load over the deformed foundation (g non-zero from t = 0), both methods.

    Measured: A_pl after two passages -8.4121e-5 (superposition) and -8.4434e-5 m^2
    (sequential): 0.37 % apart; the first passage 0.31 %.
    """
    tr = converged_track
    out = []
    for method, shared in ((Simulation, {}), (Superposition, {'kept': converged_kept})):
        first = method(tr.params, track=tr, **shared)
        first.run()
        second = method(tr.params, track=tr, foundation=first.foundation, **shared)
        second.run()
        out.append((plastic_area(first), plastic_area(second)))
    (seq1, seq2), (sup1, sup2) = out
    assert sup2 < 1.1 * sup1 < 0                          # the second passage deforms further
    assert abs(sup1 / seq1 - 1) < 1e-2
    assert abs(sup2 / seq2 - 1) < 1e-2


def test_a_restart_at_the_same_speed_changes_nothing(coarse):
    """set_velocity at the running speed: w_A restarts from its own state, g's memory stays.

    Measured: A_pl 6.3e-5 relative from the uninterrupted run (the linear restart's own
    error at 500 Hz); a 3 % faster train from there deforms 70 % more.
    """
    sim, _ = coarse
    for factor, low, high in ((1.0, 0.0, 2e-4), (1.03, 0.5, 1.0)):
        other = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
        other.advance(0.07)
        assert other.set_velocity(0.07, factor * other.v)
        other.advance(1.0)
        change = plastic_area(other) / plastic_area(sim) - 1
        assert low <= abs(change) < high


def test_forced_restarts_are_refused_with_the_method_that_has_them(coarse):
    sim, _ = coarse
    with pytest.raises(ParameterError, match='numerics.method = sequential'):
        Superposition(sim.track.params, track=sim.track, kept=sim.kept).run(restarts=[0.05])


def test_the_elastic_runs_share_their_first_interval_not_their_state(coarse):
    """Each passage's elastic response shares the kept run's first interval, not its state.

    The interval's arrays are read-only (a write raises). A copy advanced, restarted at
    another speed and advanced again leaves the next copy's frames equal to an earlier
    copy's. With the interval copied at every passage, np.shares_memory fails (checked once).
    """
    sim, _ = coarse
    runs = [sim.kept.elastic(sim.track.params) for _ in range(3)]
    assert runs[0].interval is not runs[1].interval
    assert np.shares_memory(runs[0].interval.W, runs[1].interval.W)
    with pytest.raises(ValueError, match='read-only'):
        runs[0].interval.W[0, 0] = 0.0
    reference = runs[0].advance(0.06)
    runs[1].advance(0.03)
    assert runs[1].set_velocity(0.03, 1.03 * runs[1].v)
    runs[1].advance(0.06)
    again = runs[2].advance(0.06)
    assert np.array_equal(again.w, reference.w) and np.array_equal(again.w_dot, reference.w_dot)


@pytest.mark.slow
def test_speed_change_agrees_with_the_sequential_solver(converged_track, converged_kept):
    """3 % faster from t = 0.07 s (before the transition), both methods.

    A_pl is steep in the speed here (+70 % for +3 %), so a 1.8 % gap is 0.08 % of speed.
    Measured: -1.2455e-4 (superposition) and -1.2230e-4 m^2 (sequential).
    """
    tr = converged_track
    values = []
    for method, shared in ((Simulation, {}), (Superposition, {'kept': converged_kept})):
        sim = method(tr.params, track=tr, **shared)
        sim.advance(0.07)
        assert sim.set_velocity(0.07, 1.03 * sim.v)
        sim.advance(1.0)
        values.append(plastic_area(sim))
    assert abs(values[1] / values[0] - 1) < 2.5e-2


@pytest.mark.slow
def test_far_history_equals_the_near_sum(monkeypatch):
    """The history's split (spectral far part, weights near) does not change the answer.

    Blocks of 8 and of 64 steps put the split at different lags; measured: A_pl equal to
    1e-12 relative, w to 1e-10 of max|w|.
    """
    params = load_params(CASE, MEASURED + COARSE + ['numerics.load=hat'])
    track = Track(params)
    kept = Kept(track)
    runs = []
    for block in (8, 64):
        monkeypatch.setattr(zone, 'BLOCK', block)
        sim = Superposition(params, track=track, kept=kept)
        runs.append((sim, sim.run()))
    (a, ra), (b, rb) = runs
    assert len(a.events) > 20
    assert abs(plastic_area(a) / plastic_area(b) - 1) < 1e-10
    assert np.abs(ra.w - rb.w).max() < 1e-9 * np.abs(ra.w).max()


def test_the_near_sums_by_sub_blocks_equal_those_summed_step_by_step(monkeypatch, coarse):
    """The near sums of the block's earlier sub-blocks, pushed ahead, are the direct sums.

    With ``zone.SUB`` = ``zone.BLOCK`` (every step sums its block's earlier steps itself),
    16 (the default) and 5 (a last sub-block cut short by the block's end), a first and a
    second passage give the same events; w and A_pl differ by rounding only (measured:
    w 7e-16 and 3.4e-15 of max|w| in the first and second passage, A_pl 2.6e-15). Without
    the push (the near sums of the earlier sub-blocks left out), the test fails (checked
    once).
    """
    sim, _ = coarse
    params, track = sim.track.params, sim.track
    runs = []
    for sub in (zone.BLOCK, 16, 5):
        monkeypatch.setattr(zone, 'SUB', sub)
        first = Superposition(params, track=track, kept=sim.kept)
        w_first = first.run().w
        second = Superposition(params, track=track, foundation=first.foundation, kept=sim.kept)
        runs.append((first, w_first, second, second.run().w))
    (a, wa, a2, wa2) = runs[0]
    assert len(a.events) > 20 and len(a2.events) > 20
    for b, wb, b2, wb2 in runs[1:]:
        assert [str(e) for e in b.events] == [str(e) for e in a.events]
        assert [str(e) for e in b2.events] == [str(e) for e in a2.events]
        assert np.abs(wb - wa).max() < 3e-14 * np.abs(wa).max()
        assert np.abs(wb2 - wa2).max() < 3e-14 * np.abs(wa2).max()
        assert abs(plastic_area(b2) / plastic_area(a2) - 1) < 3e-14


def test_a_passage_on_the_same_track_reuses_what_its_zone_derives(coarse):
    """A later passage's zone takes the block's transforms and weights its set-up derived.

    They are shared (the transforms and the start state read-only; the weights with the
    candidate set's cache), and the start state is the kept run's: the spare solver a node
    builds at a passage's end took 27-40 ms, now 2 ms (measured at dx 0.04 m). Made afresh
    for each zone, the identities fail (checked once).
    """
    sim, _ = coarse
    other = Superposition(sim.track.params, track=sim.track, foundation=sim.foundation,
                          kept=sim.kept)
    assert other.zone._first[0] is sim.zone._first[0]
    for mine, theirs in ((other.zone._E, sim.zone._E), (other.zone._D, sim.zone._D),
                         (other._start[0], sim._start[0])):
        assert mine is theirs and not mine.flags.writeable


def test_the_events_do_not_depend_on_how_many_a_call_of_the_steps_logs(monkeypatch, coarse):
    """The compiled steps log events in buffers; Python takes them when the steps return.

    With room for one event per call (a return at every event) and for the default
    ``zone.EVENTS``, the events, the states after them, w and A_pl are identical. The
    second passage over the deformed track has events from its first steps on. With the
    branches' bounds, or the mask of nodes on B, not renewed after an event within a call,
    it fails (checked once each).
    """
    sim, _ = coarse
    runs = []
    for events in (1, zone.EVENTS):
        monkeypatch.setattr(zone, 'EVENTS', events)
        first = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
        first.run()
        second = Superposition(sim.track.params, track=sim.track, foundation=first.foundation,
                               kept=sim.kept)
        runs.append((first, second, second.run()))
    (a1, a2, ra), (b1, b2, rb) = runs
    assert len(a1.events) > 20 and len(a2.events) > 20
    for x, y in ((a1, b1), (a2, b2)):
        assert [str(e) for e in x.events] == [str(e) for e in y.events]
        assert len(x.zone.states) == len(y.zone.states)
        for (t, *state), (u, *other) in zip(x.zone.states, y.zone.states):
            assert t == u and all(np.array_equal(p, q) for p, q in zip(state, other))
        assert np.array_equal(x.w_pl, y.w_pl)
    assert np.array_equal(ra.w, rb.w)


def test_soft_to_stiff_yields_just_left_of_the_transition(coarse):
    """Fig. 8's finding, and the events' bookkeeping."""
    sim, res = coarse
    x = sim.track.x
    yielded = x[sim.w_pl < 0]
    assert yielded.size and yielded.max() < 35.0 and yielded.min() > 32.0
    assert np.all(np.isin(np.flatnonzero(sim.branch != law.A), sim.zone.nodes))
    assert sum(len(e.changes) for e in sim.events) >= np.sum(sim.branch != law.A)
    assert len(sim.coefficient_log) == len(sim.events) + 1


def test_streaming_does_not_depend_on_the_slices(monkeypatch, coarse):
    """advance() in 20 ms or 7 ms slices gives the batch run's frames (its own slices).

    Frames are assembled by fixed 20 ms windows on the global grid, whatever the calls.
    Measured at 500 Hz: 0 between slicings and against the batch run (which stepped its
    zone ahead, these not). Solving past the window (the zone advanced to the passage's
    end) fails the check that each call stops at its window, made without the lookahead
    (which steps one window further on purpose: the next test).
    """
    monkeypatch.setattr(superposition, 'LOOK_AHEAD', False)
    sim, res = coarse

    def stream(slice_s):
        solver = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
        parts, t = [], 0.0
        while not solver.done:
            t += slice_s
            parts.append(solver.advance(t))
            assert solver.zone.n * solver.h <= t + WINDOW + 1e-9    # no further than its window
        return solver, np.concatenate([p.w for p in parts])

    a, wa = stream(0.02)
    b, wb = stream(0.007)
    scale = np.abs(res.w).max()
    assert wa.shape == wb.shape == res.w.shape
    assert np.abs(wa - wb).max() < 1e-11 * scale
    assert np.abs(wa - res.w).max() < 1e-11 * scale
    assert plastic_area(a) == pytest.approx(plastic_area(sim), rel=1e-12)


@pytest.mark.parametrize('at', [0.05, 0.07])
def test_the_lookahead_changes_nothing(monkeypatch, coarse, at):
    """Stepping the zone ahead on a second thread gives the very same passage.

    Streamed in 20 ms slices with a 0.3 % speed change after the call at 0.06 s: at 0.05 s,
    inside what the lookahead has stepped at the old speed (it goes back to the end of the
    frames given out and steps again), or at 0.07 s, where the restart gives out part of a
    later window. After every other call the lookahead is stopped, as a speed change stops
    it, and started again from where it had stepped to. The frames, and the events and
    plastic deformation seen after each call, are those of the run without it. Measured:
    equal to 0. Each of these fails it (checked once): the hats of a window taken after the
    lookahead stepped on; the lookahead's events shown; no going back at the speed change;
    no going back when it is started again.
    """
    sim, _ = coarse

    def stream(look):
        monkeypatch.setattr(superposition, 'LOOK_AHEAD', look)
        solver = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
        parts, seen, t = [], [], 0.0
        while not solver.done:
            t += 0.02
            frames = solver.advance(t)
            times.append(frames.t)
            parts.append(frames.w)
            seen.append((list(solver.events), solver.w_pl.copy()))
            if len(parts) % 2:
                solver._join()
            if abs(t - 0.06) < 1e-9:
                assert solver.set_velocity(at, 1.003 * solver.v)
        return np.concatenate(parts), seen

    times = []
    (w_on, seen_on), (w_off, seen_off) = stream(True), stream(False)
    # every sample once, in order, across the restart (the elastic run caught up to the
    # samples given out before it restarts)
    k = np.rint(np.concatenate(times) / sim.track.grid.dt)
    assert np.array_equal(k, np.tile(np.arange(w_on.shape[0]), 2))
    assert w_on.shape == w_off.shape
    assert np.array_equal(w_on, w_off)
    assert len(seen_on) == len(seen_off) and seen_on[-1][0]
    for (events_on, pl_on), (events_off, pl_off) in zip(seen_on, seen_off):
        assert events_on == events_off
        assert np.array_equal(pl_on, pl_off)


def test_a_speed_change_before_the_first_frames_goes_back_to_the_start(monkeypatch, coarse):
    """The lookahead starts with the first call: a speed change before any frame is out.

    The zone has stepped ahead at the old speed (waited for here) and goes back to its
    start (the checkpoint taken at set-up). Frames and events equal those without the
    lookahead; without that checkpoint it kept the steps at the old speed (checked once).
    """
    sim, _ = coarse

    def stream(look):
        monkeypatch.setattr(superposition, 'LOOK_AHEAD', look)
        solver = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
        parts = [solver.advance(0.01).w]
        deadline = time.monotonic() + 30.0
        while look and solver.zone.n * solver.h < 0.03 and time.monotonic() < deadline:
            time.sleep(0.001)
        assert solver.zone.n * solver.h >= (0.03 if look else 0.0)
        assert solver.set_velocity(0.01, 1.003 * solver.v)
        t = 0.01
        while not solver.done:
            t += 0.02
            parts.append(solver.advance(t).w)
        return np.concatenate(parts), list(solver.events)

    (w_on, events_on), (w_off, events_off) = stream(True), stream(False)
    assert w_on.shape == w_off.shape and events_off
    assert np.array_equal(w_on, w_off)
    assert events_on == events_off


def test_a_dropped_passage_is_freed_at_once(monkeypatch, coarse):
    """A passage left mid-way is freed when dropped, with no collection, and so is its thread.

    The zone must not hold its passage: with the cycle (the zone holding the passage's
    bound method), the collector has to find it, and the node's next passage allocated its
    arrays afresh meanwhile (42 ms became 141 ms in page faults); the lookahead's thread,
    waiting for the frames, outlived the passage until then. Checked once.
    """
    sim, _ = coarse
    monkeypatch.setattr(superposition, 'AHEAD', 1)
    solver = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
    solver.advance(0.02)
    thread, passage = solver._ahead._thread, weakref.ref(solver)
    assert thread.is_alive()
    gc.disable()
    try:
        del solver
        assert passage() is None
    finally:
        gc.enable()
    thread.join(timeout=10.0)
    assert not thread.is_alive()


def test_candidate_set_grows_to_what_yields(monkeypatch, coarse):
    """A candidate set that misses yielding nodes is grown, never silently kept.

    Started from 2 of the 8 nodes that yield, the batch run adds the others and solves again,
    to the same answer; so does streaming, which solves the zone again up to the frames it
    was making (the frames given out before equal the batch run's where Y was: measured
    0). After a change of speed streaming refuses instead. Without the regrowth (Y kept at
    its 2 nodes) the streamed A_pl is 37 % of the batch run's (checked once).
    """
    sim, res = coarse
    chosen = Superposition._candidates

    def narrow(self, extra=()):
        return np.array([344, 345]) if len(extra) == 0 else chosen(self, extra)

    monkeypatch.setattr(Superposition, '_candidates', narrow)
    grown = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
    grown.run()
    assert grown.zone.nodes.size > 2
    assert plastic_area(grown) == pytest.approx(plastic_area(sim), rel=1e-9)
    streaming = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
    parts, t = [], 0.0
    while not streaming.done:
        t += 0.02
        parts.append(streaming.advance(t))
    assert streaming.zone.nodes.size > 2
    assert plastic_area(streaming) == pytest.approx(plastic_area(sim), rel=1e-9)
    w = np.concatenate([p.w for p in parts])
    assert np.abs(w[:, [344, 345]] - res.w[:, [344, 345]]).max() < 1e-11 * np.abs(res.w).max()
    changed = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
    changed.advance(0.02)
    assert changed.set_velocity(0.02, changed.v)
    with pytest.raises(ZoneExceeded, match='after a change of speed'):
        while not changed.done:
            changed.advance(changed.track.duration)


def test_w_a_at_y_from_the_samples_equals_its_spectral_sum():
    """With one step per sample the zone takes w_A at Y from the elastic run's samples.

    Against the far part's own spectral sum of the same interval (as with more steps per
    sample): the zone's w and A_pl equal to round-off (measured: w 5.5e-15 of max|w|, A_pl
    2.4e-15, 40 events at 500 Hz). The samples one step late fail it (checked once).
    """
    params = load_params(CASE, MEASURED + COARSE + ['numerics.load=hat',
                                                    'numerics.substeps=1'])
    track = Track(params)
    kept = Kept(track)
    runs = []
    for from_samples in (True, False):
        sup = Superposition(params, track=track, kept=kept)
        if not from_samples:
            sup._samples = sup._elastic_cache = None
        sup.run()
        runs.append(sup)
    a, b = runs
    assert a._elastic_part().steps is not None and b._elastic_part().steps is None
    assert len(a.events) > 20
    assert np.abs(a.zone.w - b.zone.w).max() < 1e-12 * np.abs(b.zone.w).max()
    assert plastic_area(a) == pytest.approx(plastic_area(b), rel=1e-12)


def test_stiff_to_soft_does_not_deform_and_needs_no_zone():
    """Fig. 9: no node comes near u_el, Y is empty and the run is the elastic one."""
    params = load_params(CONFIG / 'stiff_to_soft.yaml', MEASURED + COARSE)
    sim = Superposition(params)
    res = sim.run()
    assert sim.zone.nodes.size == 0 and not sim.events
    assert np.all(sim.w_pl == 0)
    elastic = Simulation(params, track=sim.track).run()
    assert np.abs(res.w - elastic.w).max() < 1e-12 * np.abs(elastic.w).max()


def test_exterior_factors_reproduce_the_green_columns(coarse):
    """Off Y the field of forces at Y comes from rank-4 factors per run of nodes.

    Against the columns themselves (Green.columns, the banded solves) for random forces at
    every frequency: measured 7.2e-8 of the field's largest value, the single precision
    that the factors are held and the field made in (4e-13 in double), rank 4 on each side:
    the sources that the run's rows reach. Factors from 3 of those 4 miss by 4.1e-3 (checked
    once).
    """
    sim, _ = coarse
    track, nodes = sim.track, sim.zone.nodes
    columns = sim.green.columns(nodes)
    forces = np.random.default_rng(1).standard_normal((track.grid.n, nodes.size, 2)) @ [1, 1j]
    direct = sum(col * forces[:, j, None] for j, col in enumerate(columns))
    stacked = np.full((2 * track.grid.n, track.M), np.nan, FIELD_DTYPE)  # runs write theirs
    parts = sim.green.exterior(nodes)
    for part in parts:
        part.field(stacked, forces)
    field = stacked[:track.grid.n] + 1j * stacked[track.grid.n:]
    others = np.setdiff1d(np.arange(track.M), nodes)
    assert [p.rank for p in parts] == [4, 4]
    assert np.array_equal(np.concatenate([p.rows for p in parts]), others)
    error = np.abs(field[:, others] - direct[:, others]).max()
    assert error < 2e-7 * np.abs(direct).max()
    assert np.all(np.isnan(field[:, nodes]))


def test_a_zone_too_large_for_the_memory_is_refused(monkeypatch, coarse):
    """A candidate set whose Green's functions would not fit is refused with its size."""
    sim, _ = coarse
    monkeypatch.setattr('transrad_ros.core.solvers.superposition.MEMORY_SHARE', 1e-6)
    with pytest.raises(MemoryError, match=r'candidate set holds 42 nodes .* GB'):
        Superposition(sim.track.params, track=sim.track, kept=sim.kept)


def test_y_grows_where_a_node_off_it_nears_u_el_not_at_the_level_that_chose_it():
    """Y is chosen at half-way from the steady state to u_el, grown at three quarters.

    Three passages over Fig. 8 (hat load, dx 0.1 m, 500 Hz): in the third the settlement
    just outside Y reaches 1.003 of the level that chose Y, 0.980 of the limit that grows
    it (measured). Y stays. Grown at the level instead (as before this release: at the
    node's dx 0.04 m a 3.6 s stall in the third passage), Y takes 12 more nodes, which
    stay elastic: the plastic deformation is the same (measured: A_pl identical). With the
    level as the growth's trigger the test fails (checked once).
    """
    params = load_params(CASE, MEASURED + COARSE + ['numerics.load=hat'])
    track = Track(params)
    kept = Kept(track)
    foundation = None
    for _ in range(2):
        sim = Superposition(params, track=track, foundation=foundation, kept=kept)
        sim.run()
        foundation = sim.foundation
    third = Superposition(params, track=track, foundation=foundation, kept=kept)
    res = third.run()
    assert np.array_equal(third.zone.nodes, sim.zone.nodes)
    outside = np.ones(track.M, dtype=bool)
    outside[third.zone.nodes] = False
    assert third.level < -res.w[:, outside].min() < third.limit
    at_level = Superposition(params, track=track, foundation=foundation, kept=kept)
    at_level.limit = at_level.level
    at_level.run()
    assert at_level.zone.nodes.size > third.zone.nodes.size
    assert plastic_area(at_level) == pytest.approx(plastic_area(third), rel=1e-12)


def test_a_regrown_candidate_set_keeps_what_it_had(monkeypatch, coarse):
    """Each regrowth adds to Y: what came near yielding once stays in, to the same answer.

    With candidates that are only the latest nodes found near yielding (no margin, not the
    first set), a Y rebuilt from those alone alternated between two sets until the batch
    run gave up (the four-axle car's second passage); grown from the last one it converges.
    With Y rebuilt from the latest nodes again the run raises ZoneExceeded (checked once).
    """
    sim, _ = coarse

    def latest_only(self, extra=()):
        return np.array([344, 345]) if len(extra) == 0 else np.asarray(extra)

    monkeypatch.setattr(Superposition, '_candidates', latest_only)
    grown = Superposition(sim.track.params, track=sim.track, kept=sim.kept)
    grown.run()
    assert np.isin([344, 345], grown.zone.nodes).all()
    assert plastic_area(grown) == pytest.approx(plastic_area(sim), rel=1e-9)


def test_a_later_passage_starts_from_the_set_the_last_one_grew_to(coarse):
    """Over a deformed foundation Y holds the last passage's grown set; a first passage not.

    At dx 0.04 m the node's third passage over Fig. 8 grows Y from 106 to 137 nodes
    mid-passage (a 5 s stall), and every later one did again from 106; from the grown set
    the fourth passage takes 0.44 s instead of 7.0 s, to the same A_pl (docs). Without
    the set kept the later passage's Y misses the two nodes (checked once).
    """
    sim, _ = coarse
    track, store = sim.track, sim.kept
    grown = np.union1d(sim.zone.nodes, [300, 301])          # as if the passage had grown Y
    before, store.nodes = store.nodes, grown
    try:
        later = Superposition(track.params, track=track, foundation=sim.foundation, kept=store)
        store.nodes = grown
        first = Superposition(track.params, track=track, kept=store)
    finally:
        store.nodes = before
    assert np.isin(grown, later.zone.nodes).all()
    assert not np.isin([300, 301], first.zone.nodes).any()


def test_a_passage_depends_on_earlier_ones_only_through_the_kept_it_is_given(coarse):
    """Nothing is kept on the Track: a later passage given no Kept chooses Y afresh.

    Over the deformed foundation, with a grown set in the last passage's Kept, a passage
    given no Kept makes its own and leaves that set out (given the Kept it takes it: the
    test above); the track's attributes are the very objects they were before it.
    """
    sim, _ = coarse
    track, store = sim.track, sim.kept
    attributes = dict(vars(track))
    grown = np.union1d(sim.zone.nodes, [300, 301])          # as if the passage had grown Y
    before, store.nodes = store.nodes, grown
    try:
        alone = Superposition(track.params, track=track, foundation=sim.foundation)
    finally:
        store.nodes = before
    assert alone.kept is not store and alone.green is not sim.green
    assert not np.isin([300, 301], alone.zone.nodes).any()
    assert vars(track).keys() == attributes.keys()
    assert all(vars(track)[name] is value for name, value in attributes.items())


def test_a_kept_serves_the_passages_over_its_own_track_only(coarse):
    """A Kept made for one track is refused for a passage over another."""
    sim, _ = coarse
    with pytest.raises(ValueError, match='the track it was made for'):
        Superposition(sim.track.params, track=Track(sim.track.params), kept=sim.kept)


def test_a_track_and_what_the_method_kept_for_it_are_released(coarse):
    """Nothing outlives the track: its Green's functions and elastic runs go with it.

    Kept in tables weakly keyed by the track, whose values referred back to it, they never
    went (a study's worker grew to 19 GB).
    """
    params = coarse[0].params
    track = Track(params)
    Superposition(params, track=track).run()
    gone = weakref.ref(track)
    del track
    gc.collect()
    assert gone() is None


def test_the_green_columns_go_once_the_zone_is_made(monkeypatch, coarse):
    """Past ``COLUMNS_KEPT`` the columns are dropped after set-up, to the same answer.

    A zone needs G among Y and the exterior factors only; the columns (n x M per node, 5 GB
    at Y 360, 2000 Hz) held beside them ended the four-axle car's third passage at 24 GB.
    Below the bound the 42 columns stay.
    """
    params = coarse[0].track.params
    kept = Superposition(params, track=Track(params))
    monkeypatch.setattr('transrad_ros.core.solvers.green.COLUMNS_KEPT', 0)
    lean = Superposition(params, track=Track(params))
    assert len(kept.green._columns) == kept.zone.nodes.size == 42
    assert lean.green._columns == {}
    assert np.array_equal(lean.run().w, kept.run().w)


def test_the_axles_rates_give_the_power_of_the_whole_field():
    """``rates='axles'`` (the node's) gives w_dot where the axles' power reads it, exactly.

    Streamed at the node's decimation (every 5th sample: the direct inverse), the bogie's
    frames with w_dot at every node and at the axles only: w equal, w_dot equal at the
    nodes kept to 1.8e-8 of max|w_dot| (the single-precision products of the exterior
    field differ in shape; 5e-18 in double) and NaN at the others outside Y, the power of
    both axles equal to 7.9e-9 of its largest value.
    """
    params = load_params(CONFIG / 'train_bogie.yaml', MEASURED + COARSE)
    track = Track(params)
    kept = Kept(track)

    def stream(rates):
        solver = Superposition(params, track=track, kept=kept)
        parts, t = [], 0.0
        while not solver.done:
            t += 0.02
            parts.append(solver.advance(t, 5, rates))
        return solver, Frames(*(np.concatenate([getattr(p, f) for p in parts])
                                for f in ('t', 'w', 'w_dot', 'x_load')))

    solver, every = stream('all')
    _, axles = stream('axles')
    assert np.array_equal(axles.w, every.w)
    kept = np.isfinite(axles.w_dot)
    scale = np.abs(every.w_dot).max()
    assert np.abs(axles.w_dot[kept] - every.w_dot[kept]).max() <= 5e-8 * scale
    outside = np.setdiff1d(np.arange(track.M), solver.zone.nodes)
    assert (~kept[:, outside]).mean() > 0.8           # 87 % at 500 Hz, dx 0.1 m
    P_every, P_axles = (train_power(params, track.x, f.w_dot, f.x_load)[1] for f in (every, axles))
    inside = np.isfinite(P_every)
    assert inside[:, 1].sum() > 60                   # the trailing axle: 69 of 87 frames
    assert np.array_equal(np.isfinite(P_axles), inside)
    scale = np.abs(P_every[inside]).max()
    assert np.abs(P_axles[inside] - P_every[inside]).max() <= 2.5e-8 * scale


def test_many_substeps_reach_the_passages_end():
    """The zone holds the steps up to the last frame's sample: at 16 steps a sample (the car
    preset's) the passage used to fail at its end (IndexError, the steps counted from the
    duration fell short of the last frame). Fig. 8 at dx 0.1 m, 500 Hz: the same frames as
    at 1 step a sample, and A_pl -7.547172e-5 against -7.546939e-5 m^2 at 4 (3.1e-5)."""
    base = ['domain.dx=0.1', 'numerics.f_max=500.0', 'numerics.method=superposition']
    track = Track(load_params(CASE, base))
    kept = Kept(track)
    runs = {}
    for substeps in (1, 4, 16):
        sim = Superposition(load_params(CASE, base + [f'numerics.substeps={substeps}']),
                            track=track, kept=kept)
        runs[substeps] = (sim.run(), float(sim.w_pl.sum() * track.dx))
    assert np.array_equal(runs[16][0].t, runs[1][0].t)
    assert abs(runs[16][1] / runs[4][1] - 1) < 1e-4
