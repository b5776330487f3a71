"""The passage state machine without ROS: odometry checks, time jumps and resets."""
import time

import numpy as np
import pytest
from tools import CONFIG, MEASURED

from transrad_ros.config import load_params
from transrad_ros.core.solvers.factory import make_solver
from transrad_ros.core.solvers.threads import one_blas_thread
from transrad_ros.core.model.params import Params, with_overrides
from transrad_ros.passage import Follower, Gate, Sample, UNCONFIRMED

CASE = with_overrides(Params(), transition={'x_tc': 10.0}, domain={'L': 20.0, 'dx': 0.1},
                      numerics={'f_max': 250.0}, load={'speed': 0.95},
                      foundation={'plastic': True})
V = CASE.velocity()


def gate():
    return Gate(CASE.domain.L, position_tolerance=0.5, max_speed=1000.0, jump_forward=10.0,
                jump_backward=0.1)


def stamp(t):
    return divmod(round(t * 1e9), 10**9)


def run(gate, times, x0=-5.0):
    """Check one message per time, the train at x0 + V t; return the verdicts."""
    return [gate.check(*stamp(t), x0 + V * t, V) for t in times]


def test_a_far_future_first_stamp_is_a_time_jump_not_a_wedge():
    """The jump back to t = 0 is taken once the second message confirms it."""
    g = gate()
    first = g.check(*stamp(1e6), -5.0, V)
    assert first.refused is None and first.jump is None
    verdicts = run(g, 1e-3 * np.arange(51))
    assert [v.refused for v in verdicts] == [UNCONFIRMED] + [None] * 50
    assert verdicts[1].jump is not None and 'behind' in verdicts[1].jump
    assert all(v.jump is None for v in verdicts[2:])
    assert verdicts[1].sample.train == first.sample.train + 1


def test_a_restart_at_zero_and_a_stamp_far_ahead_are_jumps():
    g = gate()
    run(g, 1e-3 * np.arange(200))
    restart = run(g, 1e-3 * np.arange(181))
    assert [v.refused for v in restart] == [UNCONFIRMED] + [None] * 180
    assert restart[1].jump is not None and restart[1].sample.train == 2
    assert all(v.jump is None for v in restart[2:])
    ahead = run(g, [100.0, 100.001])
    assert ahead[0].refused == UNCONFIRMED and 'ahead' in ahead[1].jump


def test_a_lone_far_future_stamp_is_refused_and_the_passage_goes_on():
    """One stamp 1e6 s ahead mid-passage: refused and counted, no jump, no new train.

    Before, it reset the passage at once (a new train) and the next message, back on the
    old timeline, was a second jump: two trains counted and the passage lost.
    """
    g = gate()
    before = run(g, 1e-3 * np.arange(100))
    outlier = g.check(*stamp(1e6), -5.0 + V * 0.1, V)
    after = run(g, 1e-3 * np.arange(100, 200))
    assert outlier.refused == UNCONFIRMED
    assert [v.refused for v in before + after] == [None] * 200
    assert all(v.jump is None for v in after)
    assert {v.sample.train for v in before + after} == {1}


def test_small_steps_back_are_still_refused():
    g = gate()
    run(g, [0.0, 0.05])
    assert g.check(*stamp(0.04), -5.0 + 0.04 * V, V).refused == 'stamp not after the previous one'
    assert g.check(*stamp(0.05), -5.0 + 0.05 * V, V).refused == 'stamp not after the previous one'


def test_a_reset_abandons_the_passage_and_keeps_or_forgets_the_foundation():
    follower = Follower(CASE, 0.02)
    first = [Sample(0.0, -1.0, V, 1, -1.0), Sample(1.0, V - 1.0, V, 1, -1.0)]
    second = [Sample(2.0, -1.0, V, 2, -1.0), Sample(2.0 + 6.0 / V, 5.0, V, 2, -1.0)]
    for sample in first + second:          # a whole passage, then the next train at x = 5 m
        for _ in follower.follow(sample):
            pass
    assert (follower.completed, follower.passages, follower.state) == (1, 2, 'in_domain')
    left = follower._foundation.w_pl.copy()
    assert left.min() < -1e-5
    follower.reset(second[-1].t, 'time jump')
    assert (follower.state, follower.resets, follower.reached) == ('idle', 1, None)
    np.testing.assert_array_equal(follower.w_pl, left)      # kept across a time jump
    assert any('train 2 abandoned' in text for _, text in follower.drain_events())
    for sample in (Sample(0.0, -1.0, V, 3, -1.0), Sample(2.0 / V, 1.0, V, 3, -1.0)):
        for _ in follower.follow(sample):              # a new run from t = 0
            pass
    assert (follower.passages, follower.state) == (3, 'in_domain')
    follower.reset(0.0, 'requested', undeform=True)
    assert not follower.w_pl.any() and not follower.branch.any()


def _fig8_by_superposition():
    return load_params(CONFIG / 'soft_to_stiff.yaml',
                       MEASURED + ['numerics.f_max=500.0', 'numerics.method=superposition'])


def _passage(train, v, t0, length):
    """Samples of one train every 1 ms from 1 m before the domain to past its end."""
    return [Sample(t0 + t, -1.0 + v * t, v, train, -1.0)
            for t in np.arange(0.0, (1.0 + length + 10.5) / v, 1e-3)]


def _wait_for(condition, timeout=60.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline
        time.sleep(0.01)


@pytest.fixture
def blas_as_in_the_node():
    """BLAS held to one thread for the whole test, as the node holds it for its life."""
    with one_blas_thread():
        yield


@pytest.mark.slow
def test_the_passage_streams_the_superposition_solver_as_the_batch_run_computes_it(
        blas_as_in_the_node):
    """Odometry through the passage state machine, with the node's stride, against run().

    The Fig. 8 case at 500 Hz by superposition: the frames the node would publish equal the
    batch run's, which is the stream of the same windows: at the candidate nodes (the zone's
    own values) exactly, elsewhere to the single precision of the corrections' field, which
    the node's stride inverts at its frames alone (measured 5.5e-8 or 1.1e-7 of max|w|,
    from run to run). The zone is stepped ahead from the solver's construction on, before a
    train is in sight, and so is the next passage's (without ``look_ahead`` in
    ``Follower._simulation`` that fails, checked once). BLAS is held to one thread
    throughout, as the node holds it: its limit is the process's and the zone's thread
    toggles it, so that without it the set-up's products change at rounding from run to run
    (in 4 of 8 repetitions in one process one node's w_pl was 4.3e-19 m apart).
    """
    case = _fig8_by_superposition()
    v, stride = case.velocity(), 3
    follower = Follower(case, 0.02, stride)
    assert follower._spare._ahead is not None
    batch = make_solver(with_overrides(case, load={'speed': v, 'speed_unit': 'm/s'}))
    res = batch.run()
    samples = _passage(1, v, 0.0, case.domain.L)
    assert list(follower.follow(samples[0])) and follower.state == 'approaching'
    frames, behind = [], []
    for s in samples[1:]:
        frames += [b for b in follower.follow(s) if b.index is not None]
        if follower.state == 'in_domain':     # the last slice end the stamp has passed
            behind.append(s.t - follower.reached)
    assert 0.0 <= min(behind) and max(behind) < follower.slice_s
    assert follower.reached == follower.t_end == pytest.approx(
        follower.t_entry + batch.track.duration, abs=1e-12)
    index = np.concatenate([b.index for b in frames])
    w = np.concatenate([b.w for b in frames])
    assert np.array_equal(index, np.arange(0, res.t.size, stride))
    expected = res.w[index]
    Y = batch.zone.nodes
    scale = np.abs(expected).max()
    assert np.abs(w[:, Y] - expected[:, Y]).max() < 1e-11 * scale
    assert np.abs(w - expected).max() < 2.5e-7 * scale
    assert np.array_equal(follower.w_pl, batch.w_pl)
    assert follower.state == 'done' and follower._spare._ahead is not None


@pytest.mark.slow
def test_the_next_passage_is_solved_on_the_end_state_foreseen_while_this_one_streams():
    """The next passage's solver is built on the state its zone foresees, and kept if met.

    Fig. 8 at 500 Hz by superposition, two trains at the same speed. Once the first
    passage's zone has been stepped to its end (here before the entry: the test waits for
    it), the solver for the second is built on that end state; the passage ends in it, so
    that solver is the second passage's, and its frames equal the batch run of a second
    passage over the first's foundation (as the first passage's in the test above; measured
    1.0-2.3e-7 of max|w| off Y, 3e-16 at Y). Without the solver built on the foreseen state
    the identity fails (checked once). The first passage's end
    state differs from the batch run's by rounding (u_m 4e-19 m, R_m 1.4e-17, as before
    this release), and so w_pl after the second (measured: 0 or 4.3e-19 m, 3e-15 of it).
    """
    case = _fig8_by_superposition()
    v, stride, L = case.velocity(), 3, case.domain.L
    batch = make_solver(with_overrides(case, load={'speed': v, 'speed_unit': 'm/s'}))
    batch.run()
    second = make_solver(batch.track.params, track=batch.track, foundation=batch.foundation,
                         kept=batch.kept)
    res = second.run()
    follower = Follower(case, 0.02, stride)
    first = _passage(1, v, 0.0, L)
    foreseen = []
    for sample in first:
        list(follower.follow(sample))
        if follower.state == 'approaching':     # the zone steps ahead meanwhile (all of it)
            _wait_for(lambda: follower.sim.foreseen() is not None)
        if follower._foreseen is not None and not foreseen:
            foreseen.append(follower._foreseen)
    assert foreseen and follower.state == 'done' and follower._spare is foreseen[0]
    frames = [b for s in _passage(2, v, first[-1].t + 0.1, L)
              for b in follower.follow(s) if b.index is not None]
    assert follower.sim is None and follower.completed == 2
    index = np.concatenate([b.index for b in frames])
    w = np.concatenate([b.w for b in frames])
    assert np.array_equal(index, np.arange(0, res.t.size, stride))
    expected = res.w[index]
    Y, scale = second.zone.nodes, np.abs(expected).max()
    assert np.abs(w[:, Y] - expected[:, Y]).max() < 1e-11 * scale
    assert np.abs(w - expected).max() < 5e-7 * scale
    assert np.abs(follower.w_pl - second.w_pl).max() < 3e-14 * np.abs(second.w_pl).max()


@pytest.mark.slow
def test_a_passage_that_ends_otherwise_than_foreseen_gets_its_next_solver_afresh():
    """A speed change after the end state was foreseen: that solver is dropped at the end.

    The first passage slows down by 3 % once the next passage's solver has been built on
    the state foreseen at the entry speed. The passage ends in another state (the speed
    change moves the plastic deformation), and the next solver starts from that one. Kept
    without comparing the states, it fails (checked once).
    """
    case = _fig8_by_superposition()
    v, L = case.velocity(), case.domain.L
    follower = Follower(case, 0.02, 3)
    samples = iter(_passage(1, v, 0.0, L))
    for sample in samples:
        list(follower.follow(sample))
        if follower.state == 'in_domain':
            break
    _wait_for(lambda: follower.sim.foreseen() is not None)
    for sample in samples:
        list(follower.follow(sample))
        if follower._foreseen is not None:
            break
    foreseen, t0, x0 = follower._foreseen, sample.t, sample.x
    slower = [Sample(t0 + t, x0 + 0.97 * v * t, 0.97 * v, 1, -1.0)
              for t in np.arange(1e-3, (L + 10.5 - x0) / (0.97 * v), 1e-3)]
    for sample in slower:
        list(follower.follow(sample))
    assert follower.state == 'done' and foreseen is not None
    assert follower._spare is not foreseen
    assert not np.array_equal(foreseen.foundation.u_m, follower._spare.foundation.u_m)
    for name in ('branch', 'u_m', 'R_m'):
        assert np.array_equal(getattr(follower._spare.foundation, name),
                              getattr(follower._foundation, name))


def test_a_train_passage_ends_when_its_last_axle_is_tail_past_the_domain():
    """The odometry is the leading axle's: a train 5 m long is done 5 m later than one axle.

    Leading axle at L + tail + 2 m: a single axle's passage is over (checked), the train's
    goes on; at L + tail + 6 m it is done. Without the train's length in Params.duration()
    the train's passage ends with the single axle's.
    """
    L, tail = CASE.domain.L, CASE.numerics.tail
    train = with_overrides(CASE, train={'axle_offsets': (0.0, 5.0)})
    states = {}
    for name, case in (('axle', CASE), ('train', train)):
        follower = Follower(case, 0.02)
        states[name] = []
        for x in (-1.0, L + tail + 2.0, L + tail + 6.0):
            for _ in follower.follow(Sample((x + 1.0) / V, x, V, 1, -1.0)):
                pass
            states[name].append(follower.state)
    assert states == {'axle': ['approaching', 'done', 'done'],
                      'train': ['approaching', 'in_domain', 'done']}


def test_branch_changes_are_one_line_a_slice_in_simulation_time():
    """The events of a plastic passage: one summary line per slice with branch changes, in
    the simulation time (the stamps'), and each solver event as a detail (for DEBUG); the
    passage's own events apart, its end counting the summaries' events and branch changes.

    Before, each solver event was a line of its own (77 in a passage of Fig. 8 at the
    default resolution), timed by the slice and by the solver's own clock at once.
    """
    case = with_overrides(_fig8_by_superposition(), numerics={'method': 'stepping'})
    v = case.velocity()
    follower = Follower(case, 0.02)
    t0 = 100.0                                   # stamps far from the solver's own t = 0
    for s in _passage(1, v, t0, case.domain.L):
        list(follower.follow(s))
    assert follower.state == 'done'
    lines, summaries = follower.drain_events(), follower.drain_summaries()
    details = follower.drain_details()
    slices = np.ceil((follower.t_end - follower.t_entry) / follower.slice_s)
    assert 0 < len(summaries) <= slices and len(lines) == 3
    assert all('branch changes' in text for _, text in summaries)
    counted = [sum(int(text.split()[k]) for _, text in summaries) for k in (0, 2)]
    assert len(details) == counted[0] > len(summaries)
    nodes = len({n for _, e in details for n in e.nodes})
    assert lines[-1][1] == (f'passage 1 done: {counted[0]} events, {counted[1]} branch '
                            f'changes at {nodes} nodes')
    assert all(follower.t_entry <= t <= follower.t_end for t, _ in summaries + details)
    assert all('->' in e.moves and 't=' not in e.moves for _, e in details)


def test_a_sequential_passage_is_told_its_error():
    """A passage by the paper's method (Fig. 8 at dx 0.1 m, 1000 Hz) is checked at its end
    against the stepping solver's A_pl from the same foundation: 2.3 % short, one warning
    that names the resolution. (The node logged nothing.)"""
    case = load_params(CONFIG / 'soft_to_stiff.yaml',
                       ['domain.dx=0.1', 'numerics.f_max=1000', 'numerics.method=sequential'])
    follower = Follower(case, 0.02)
    for s in _passage(1, case.velocity(), 0.0, case.domain.L):
        list(follower.follow(s))
    assert follower.state == 'done'
    warnings = follower.drain_warnings()
    assert len(warnings) == 1 and follower.drain_warnings() == []
    assert 'passage 1: A_pl by numerics.method=sequential is -2.3 %' in warnings[0][1]
    assert 'domain.dx 0.1 m, numerics.f_max 1000 Hz' in warnings[0][1]
