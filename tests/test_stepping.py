"""The stepping solver (w_A plus a time-stepped correction) against Newmark, superposition
and its own limits: the step, the sponge that ends its grid, a train."""
import gc
import weakref

import numpy as np
import pytest
from tools import CONFIG, MEASURED

from transrad_ros.config import load_params
from transrad_ros.core.linear.track import Track
from transrad_ros.core.reference import newmark
from transrad_ros.core.solvers import stepping
from transrad_ros.core.solvers.events import PlasticAtBoundary
from transrad_ros.core.solvers.kept import Kept
from transrad_ros.core.solvers.stepping import Stepping
from transrad_ros.core.solvers.superposition import Superposition

CASE = CONFIG / 'soft_to_stiff.yaml'            # Fig. 8 (at MEASURED: dx 0.1 m, 2000 Hz)
CAR = CONFIG / 'train_car.yaml'


def plastic_area(sim):
    return float(sim.w_pl.sum() * sim.track.dx)


@pytest.fixture(scope='module')
def fig8():
    return Track(load_params(CASE, MEASURED + ['numerics.load=hat']))


@pytest.fixture(scope='module')
def kept(fig8):
    """What the passages over fig8 share (its elastic runs, Green's functions)."""
    return Kept(fig8)


def stepped(track, substeps=2, foundation=None, kept=None):
    params = load_params(CASE, MEASURED + ['numerics.load=hat', f'numerics.substeps={substeps}',
                                           'numerics.method=stepping'])
    sim = Stepping(params, track=track, foundation=foundation, kept=kept)
    return sim, sim.run()


def test_hat_load_a_pl_matches_newmark(fig8, kept):
    """Fig. 8, hat load: A_pl against Newmark's on the same grid (an independent scheme:
    loads on the nodes, sponges, no Laplace part). Measured -7.35758e-5 against -7.35970e-5
    m^2 (dt 1e-5 s): 2.9e-4 apart."""
    sim, _ = stepped(fig8, kept=kept)
    reference = newmark.plastic_area(fig8.params, 1e-5)
    assert abs(plastic_area(sim) / reference - 1) < 4e-4


def test_agrees_with_the_superposition_solver(fig8, kept):
    """The same discrete model by the Green's functions: A_pl and the frames.

    Measured: A_pl 1.5e-5 apart; the frames 1.9e-4 of max|w| (the step's error in w_c)."""
    sim, result = stepped(fig8, kept=kept)
    other = Superposition(fig8.params, track=fig8, kept=kept)
    reference = other.run()
    assert abs(plastic_area(sim) / plastic_area(other) - 1) < 3e-5
    assert np.abs(result.w - reference.w).max() < 4e-4 * np.abs(reference.w).max()


def test_a_pl_converges_at_second_order_as_the_step_falls():
    """The car (dx 0.1 m, 2000 Hz, hat load), h = dt / r, r = 4, 8, 16: A_pl -7.301382,
    -7.308782, -7.309917e-4 m^2, changes 1.01e-3 and 1.55e-4 relative (ratio 6.5). With the
    nodes switched at the end of the step, the step not solved again on its new branches
    (``TRIES = 0``), the changes are 1.40e-3 and 4.09e-4 (ratio 3.4)."""
    params = load_params(CAR, MEASURED + ['numerics.load=hat', 'numerics.method=stepping'])
    kept = Kept(Track(params))
    values = []
    for r in (4, 8, 16):
        sim = Stepping(load_params(CAR, MEASURED + ['numerics.load=hat',
                                                    'numerics.method=stepping',
                                                    f'numerics.substeps={r}']), kept=kept)
        sim.run()
        values.append(plastic_area(sim))
    changes = np.abs(np.diff(values)) / abs(values[-1])
    assert changes[1] < 2e-4 and changes[1] < 0.2 * changes[0]


@pytest.mark.parametrize('case, converged', [([], -7.558e-5),
                                             (['load.speed=1.05'], -3.057e-4)])
def test_the_node_configs_step_is_converged(case, converged):
    """The node's config (4 steps a sample, dx 0.04 m, 1000 Hz): A_pl within 0.5 % of the
    converged value (Newmark refined to dx 0.00625 m, docs/convergence.md) and within 0.15 %
    of 32 steps a sample. Measured: Fig. 8 -7.551593e-5 against -7.551675e-5 (1.1e-5 apart,
    -0.08 % off the converged -7.558e-5); 1.05 c_min -3.054465e-4 against -3.058424e-4
    (1.29e-3 apart, -0.08 % off -3.057e-4). At 2 steps a sample 1.05 c_min is 2.84e-3 from
    32 (benchmarks/steps.py)."""
    params = load_params(CONFIG / 'track_response.yaml', case)
    assert params.numerics.substeps == 4 and params.numerics.method == 'stepping'
    track = Track(params)
    kept = Kept(track)
    node = Stepping(params, kept=kept)
    node.run()
    fine = Stepping(load_params(CONFIG / 'track_response.yaml', case + ['numerics.substeps=32']),
                    kept=kept)
    fine.run()
    assert abs(plastic_area(node) / converged - 1) < 5e-3
    assert abs(plastic_area(node) / plastic_area(fine) - 1) < 1.5e-3


@pytest.mark.parametrize('substeps', [2, 4, 16, 32])
def test_a_re_solves_reach_is_where_the_steps_response_has_decayed(substeps):
    """The rows a re-solve starts with (stepping_kernels.reach, from the stencil's slowest
    root) against the step matrix's own response to a unit force at a track node, solved
    on the whole grid: at the reach it has fallen below SMALL (1e-16) of its peak, at
    half the reach it has not. Measured at the node's grid: 119, 84, 43 and 32 rows at 2,
    4, 16 and 32 steps a sample. The fixed 48 rows before fell short at 2 and 4 steps.
    With the reach halved, the first assertion fails (checked once)."""
    from transrad_ros.core.linear import banded
    kernels = stepping.kernels
    params = load_params(CONFIG / 'track_response.yaml', [f'numerics.substeps={substeps}'])
    matrix = Stepping(params)._matrix
    reach = kernels.reach(matrix.diagonal, matrix.d4)
    row = matrix.start + 600
    force = np.zeros(matrix.diagonal.size)
    force[row] = 1.0
    response = np.abs(banded.solve(matrix.factor, matrix.d4, force))
    peak = response.max()
    assert max(response[row - reach], response[row + reach]) <= kernels.SMALL * peak
    assert min(response[row - reach // 2], response[row + reach // 2]) > kernels.SMALL * peak


def _solved_again(sim, nodes, reach, small):
    """A step of ``sim`` solved, then again with ``nodes`` stiffer by k_A / 2: the re-solve
    of a few rows (stepping_kernels._resolve) and that of the whole grid, (w, v, a) each."""
    from transrad_ros.core.linear import banded
    kernels = stepping.kernels
    work, matrix, branches = sim._work, sim._matrix, sim._branches
    w_A, v_A, _ = sim._elastic(sim._next)
    w_A, v_A = np.ascontiguousarray(w_A), np.ascontiguousarray(v_A)
    saved = sim._state
    solved = kernels.Correction(*(np.empty_like(a) for a in saved))
    kernels.newmark(saved, solved, matrix, branches, w_A, v_A, sim.track.sc.rho, sim.h,
                    work.u1, work.ud1)
    work.touched[:nodes.size] = nodes
    for name in ('dk', 'dc', 'R_h'):
        getattr(work, f'old_{name}')[nodes] = getattr(branches, name)[nodes]
    branches.dk[nodes] -= 0.5 * sim.track.k['A'][nodes]
    rows = matrix.start + nodes
    matrix.diagonal[rows] += 0.5 * sim.track.k['A'][nodes]
    banded.refactor(matrix.diagonal, matrix.d4, matrix.factor, rows.min(), rows.max())
    local = kernels.Correction(*(a.copy() for a in solved))
    assert kernels._resolve(saved, local, matrix, branches, work, nodes.size, w_A, v_A,
                            sim.track.sc.rho, sim.h, reach, small)
    whole = kernels.Correction(*(np.empty_like(a) for a in saved))
    kernels.newmark(saved, whole, matrix, branches, w_A, v_A, sim.track.sc.rho, sim.h,
                    work.u1, work.ud1)
    return local, whole


def test_a_step_solved_again_on_a_few_rows_is_the_whole_grids_solve(fig8, kept):
    """After a change of branch a step is solved again on the rows near the changed ones:
    the same (w, v, a) as a solve of the whole grid, to 1e-14, 1e-12 and 1e-10 of each
    (measured 6e-16, 4e-14, 3e-12: a solve's round-off, which v and a take through 2 / h
    and 4 / h^2; the change is 3 % of max abs w). From a reach of 1 row it widens until the
    change has decayed at its ends; without that test (small = inf) it is far off. The same
    about the middle rows of the twisted factor (banded.solve_across)."""
    params = load_params(CASE, MEASURED + ['numerics.load=hat', 'numerics.substeps=2',
                                           'numerics.method=stepping'])
    sim = Stepping(params, track=fig8, kept=kept)
    sim.advance(0.75 * sim.track.duration)      # past the transition: w_c acts
    assert sim._active and sim.events
    from transrad_ros.core.linear import banded
    middle = sim._matrix.factor.top.shape[1] - banded.BAND - sim._matrix.start   # a node
    for nodes in (np.array(sim.events[-1].nodes[:3]),   # the bottom half's rows
                  middle + np.array([-3, 1, 6])):      # about the middle rows
        for reach, small, holds in ((48, 1e-16, True), (1, 1e-16, True), (1, np.inf, False)):
            local, whole = _solved_again(sim, nodes, reach, small)
            apart = [np.abs(a - b).max() / np.abs(b).max() for a, b in zip(local, whole)]
            assert all(d < tol for d, tol in zip(apart, (1e-14, 1e-12, 1e-10))) == holds, \
                (nodes, reach, small, apart)


def test_frames_stepped_in_pieces_are_the_frames_stepped_at_once(fig8, kept):
    """The kernel steps the frames of a call together (stepping_kernels.frames), and stops
    early when its log of changes could not hold another frame's: advanced in uneven pieces
    with a stride, and with logs that hold one frame's changes, the frames, the events and
    A_pl are those of one call, bit for bit."""
    params = load_params(CASE, MEASURED + ['numerics.load=hat', 'numerics.substeps=2',
                                           'numerics.method=stepping'])
    whole = Stepping(params, track=fig8, kept=kept)
    want = whole.advance(whole.track.duration, stride=3)
    pieces = Stepping(params, track=fig8, kept=kept)
    M, substeps = pieces.track.M, pieces.substeps
    pieces._changes = np.zeros((4 * M * substeps, 3), dtype=np.int64)
    pieces._log = np.zeros((substeps, 4), dtype=np.int64)
    ends = np.r_[np.linspace(0.0, 1.0, 8) ** 2 * whole.track.duration, whole.track.duration]
    got = [pieces.advance(t, stride=3) for t in ends]
    assert len(whole.events) > 20 and sum(f.t.size for f in got) == want.t.size
    for name in ('t', 'w', 'w_dot', 'x_load'):
        assert np.array_equal(np.concatenate([getattr(f, name) for f in got]),
                              getattr(want, name)), name
    assert [(e.t, e.nodes, e.moves) for e in pieces.events] == \
        [(e.t, e.nodes, e.moves) for e in whole.events]
    assert plastic_area(pieces) == plastic_area(whole)


def test_look_ahead_loads_the_kernel_the_frames_then_call(fig8, kept):
    """look_ahead calls the kernel over no frames, so that numba loads it before the train
    comes (40-100 ms in a fresh process): with the frames' own argument types (no other
    compile in the passage), and changing nothing."""
    params = load_params(CASE, MEASURED + ['numerics.load=hat', 'numerics.substeps=2',
                                           'numerics.method=stepping'])
    warmed = Stepping(params, track=fig8, kept=kept)
    warmed.look_ahead()
    compiled = len(stepping.kernels.frames.signatures)
    got = warmed.advance(warmed.track.duration)
    assert len(stepping.kernels.frames.signatures) == compiled >= 1
    cold = Stepping(params, track=fig8, kept=kept)
    assert np.array_equal(cold.advance(cold.track.duration).w, got.w)


def test_the_sponge_leaves_no_reflection(fig8, kept, monkeypatch):
    """The grid's extension, 10 m or 50 m past each end: the same frames to 1e-6 of max|w|
    (measured 8.4e-7, as with the 15 m extension and its quadratic sponge before).

    With the sponge off (SPONGE_GAIN = 0) the ends of the grid reflect w_c back: 5.9e-4."""
    _, short = stepped(fig8, kept=kept)
    monkeypatch.setattr(stepping, 'EXTENSION', 50.0)
    monkeypatch.setattr(stepping, 'SPONGE', 40.0)
    _, long = stepped(fig8, kept=kept)
    assert np.abs(short.w - long.w).max() < 1e-6 * np.abs(long.w).max()


def test_the_sponge_leaves_a_car_no_reflection(monkeypatch):
    """The car (dx 0.1 m, 2000 Hz, hat load, 4 steps a sample), the extension 10 m or 50 m:
    the same frames to 6e-6 of max|w| (measured 4.4e-6; its waves reach the ends ten times
    stronger than the single axle's; 9.2e-6 with the 15 m extension and its quadratic sponge
    before). With the sponge off (SPONGE_GAIN = 0): 7.2e-3."""
    params = load_params(CAR, MEASURED + ['numerics.load=hat', 'numerics.method=stepping',
                                          'numerics.substeps=4'])
    short = Stepping(params).run()
    monkeypatch.setattr(stepping, 'EXTENSION', 50.0)
    monkeypatch.setattr(stepping, 'SPONGE', 40.0)
    long = Stepping(params).run()
    assert np.abs(short.w - long.w).max() < 6e-6 * np.abs(long.w).max()


def test_second_passage_agrees_with_the_superposition_solver(fig8, kept):
    """A second load over the deformed foundation (corrections from t = 0), both methods:
    A_pl 2.6e-4 apart."""
    first, _ = stepped(fig8, kept=kept)
    second, _ = stepped(fig8, foundation=first.foundation, kept=kept)
    sup1 = Superposition(fig8.params, track=fig8, kept=kept)
    sup1.run()
    sup2 = Superposition(fig8.params, track=fig8, foundation=sup1.foundation, kept=kept)
    sup2.run()
    assert plastic_area(second) < 1.1 * plastic_area(first) < 0
    assert abs(plastic_area(second) / plastic_area(sup2) - 1) < 5e-4


def second_passages(params):
    """A_pl's increments in a second passage over the foundation Newmark's first one left
    (dt 5e-6 s), by stepping and by Newmark; also the first passage's A_pl by each."""
    track = Track(params)
    x_end = track.v * track.duration                    # the leading axle at the passage's end
    first = newmark.passage(params, 5e-6, x_end)
    second = newmark.passage(params, 5e-6, x_end, foundation=first.foundation)
    one = Stepping(params, track=track)
    one.run()
    two = Stepping(params, track=track, foundation=first.foundation, kept=one.kept)
    two.run()
    return ((plastic_area(one), first.A_pl),
            (plastic_area(two) - first.A_pl, second.A_pl - first.A_pl))


@pytest.mark.slow
def test_a_second_passage_matches_newmark():
    """Fig. 8 (dx 0.1 m, 2000 Hz, hat load, 16 steps a sample), a second passage over the
    foundation Newmark's first one left: A_pl grows by -1.05477e-5 against Newmark's
    -1.05787e-5 m^2, 2.9e-3 apart (the first passage 1.0e-4). Handed on nothing (the virgin
    track) the second passage would add the first one's -7.36e-5."""
    params = load_params(CASE, MEASURED + ['numerics.load=hat', 'numerics.method=stepping',
                                           'numerics.substeps=16'])
    (first, first_newmark), (added, added_newmark) = second_passages(params)
    assert abs(first / first_newmark - 1) < 2e-4
    assert abs(added - added_newmark) < 4e-3 * abs(added_newmark)


@pytest.mark.slow
def test_a_cars_second_passage_is_within_two_percent_of_newmark():
    """The car (dx 0.1 m, 2000 Hz, hat load), the same: A_pl grows by -1.25851e-3 against
    Newmark's -1.23908e-3 m^2, 1.6 % apart, where the first passage is 1.1e-3 apart. Each
    is converged in its own step (16 or 32 steps a sample: 1e-4; dt 5e-6 or 2.5e-6 s: 1e-5)
    and the stepping in f_max (3000 and 3900 Hz: 2e-6); the superposition solver gives
    -1.25977e-3. The car's second passage digs new dips about 2.5 m apart, where a node
    yields in one solution and not in the other (docs/trains.md: how well it is
    determined)."""
    params = load_params(CAR, MEASURED + ['numerics.load=hat', 'numerics.method=stepping',
                                          'numerics.substeps=16'])
    (first, first_newmark), (added, added_newmark) = second_passages(params)
    assert abs(first / first_newmark - 1) < 1.5e-3
    assert abs(added - added_newmark) < 0.02 * abs(added_newmark)


@pytest.mark.slow
def test_a_car_a_pl_matches_newmark():
    """The four-axle car (u_el from its own steady state), hat load, at the node's dx 0.04 m,
    1000 Hz and 16 steps a sample, against Newmark on the same grid at dt 5e-6 s: measured
    -6.99436e-4 against -6.99527e-4 m^2, 1.3e-4 apart (8.7e-4 at 8 steps a sample)."""
    params = load_params(CAR, ['domain.dx=0.04', 'numerics.f_max=1000.0', 'numerics.load=hat',
                               'numerics.method=stepping', 'numerics.substeps=16'])
    sim = Stepping(params)
    sim.run()
    reference = newmark.plastic_area(params, 5e-6, x_end=params.domain.L + 30.0)
    assert abs(plastic_area(sim) / reference - 1) < 3e-4


@pytest.mark.slow
def test_a_long_transition_at_a_supercritical_speed_matches_newmark():
    """l_t 4 m at 1.05 c_min (nobody tuned for it), hat load, dx 0.04 m, 1000 Hz, 16 steps a
    sample, against Newmark on the same grid at dt 5e-6 s: measured -6.75678e-5 against
    -6.75436e-5 m^2, 3.6e-4 apart (Newmark at 1e-5 s: -6.75232e-5). The superposition
    solver, at its own step h = dt, gives -6.70892e-5: 6.7e-3 off (docs/studies.md); with the
    steps not settled (knockout stepping_event_location) 9.6e-4 off."""
    params = load_params(CASE, ['transition.l_t=4.0', 'load.speed=1.05', 'domain.dx=0.04',
                                'numerics.f_max=1000.0', 'numerics.load=hat',
                                'numerics.method=stepping', 'numerics.substeps=16'])
    sim = Stepping(params)
    sim.run()
    reference = newmark.plastic_area(params, 5e-6)
    assert abs(plastic_area(sim) / reference - 1) < 5e-4


@pytest.mark.slow
def test_the_car_preset_is_converged_in_dx():
    """config/train_car.yaml ships at dx 0.005 m: its A_pl within 0.3 % of dx 0.004 m's
    (measured -7.37747e-4 against -7.36267e-4 m^2, 0.2 %; -7.36150e-4 at 0.003125 m). Between
    dx 0.04 and 0.01 m the car's A_pl swings by 4 % (docs/trains.md): at dx 0.04 m it is
    -7.0742e-4, 3.9 % off."""
    areas = []
    for sets in ([], ['domain.dx=0.004']):          # one at a time: 4-6 GB each
        sim = Stepping(load_params(CAR, sets))
        sim.run()
        areas.append((sim.track.dx, plastic_area(sim)))
        del sim
    assert [dx for dx, _ in areas] == [0.005, 0.004]
    assert abs(areas[0][1] / areas[1][1] - 1) < 3e-3


def test_a_finished_passage_and_its_track_are_freed_at_once():
    """Dropped, a passage, its track and what the passages share go at once, with no
    collection. The track's factors held a closure over the track: a cycle, which only the
    collector freed (two car passages at dx 0.005 m in one process peaked at 8.5 GB, not
    5.5 GB). Checked once."""
    sim = Stepping(load_params(CAR, ['domain.dx=0.1', 'numerics.f_max=500.0']))
    sim.run()
    held = [weakref.ref(part) for part in (sim, sim.track, sim.kept)]
    gc.disable()
    try:
        del sim
        assert [ref() for ref in held] == [None, None, None]
    finally:
        gc.enable()


def test_a_long_domain_gives_the_field_of_the_short_one():
    """Fig. 8 (dx 0.1 m, 1000 Hz) on 50 m and on 120 m, the transition 15 m from the right end
    of each (different frequency grids and time steps): the plastic deformation, aligned at
    the transition, agrees node by node (measured 7.3e-6 of its peak; A_pl 6e-6 apart). The
    stepping cost is linear in L (the superposition's grew as L^2 and could not run 200 m)."""
    sims = {}
    for L in (50.0, 120.0):
        params = load_params(CASE, ['domain.dx=0.1', 'numerics.f_max=1000.0',
                                    'numerics.method=stepping', f'domain.L={L}',
                                    f'transition.x_tc={L - 15.0}'])
        sim = Stepping(params)
        sims[L] = (sim, sim.run())
    (short, _), (long, _) = sims[50.0], sims[120.0]
    shift = int(round(70.0 / short.track.dx))
    a, b = short.w_pl, long.w_pl[shift:]
    assert np.count_nonzero(a) >= 5
    assert np.abs(a - b).max() < 3e-5 * np.abs(a).max()
    assert np.abs(plastic_area(short) / plastic_area(long) - 1) < 3e-5


def test_a_yielding_that_runs_with_the_train_is_refused_naming_the_elastic_limit():
    """The car over Fig. 9's track (stiff to soft) at q 1.1 yields from x = 23.6 m on to the
    right end, for L 50 m and for L 90 m alike: Newmark on the same grid yields 23.6..90 m.
    No length ends it, so the refusal names foundation.q too; at q 1.3 nothing yields."""
    car = ['train.axle_offsets=[0.0, 2.5, 17.5, 20.0]', 'domain.dx=0.1', 'numerics.f_max=1000']
    params = load_params(CONFIG / 'stiff_to_soft.yaml', car)
    with pytest.raises(PlasticAtBoundary,
                       match=r'x = 23\.\d\d\.\.4\d\.\d\d m.*lengthen domain\.L.*'
                             r'raise foundation\.q'):
        Stepping(params).run()
    raised = Stepping(load_params(CONFIG / 'stiff_to_soft.yaml', car + ['foundation.q=1.3']))
    raised.run()
    assert not raised.events and np.all(raised.w_pl == 0.0)
