"""The batch run as the stream of its frames, with crossings located as solve_ivp's events.

On a homogeneous linear track the frames are the eigenfield (tests/test_no_reflection.py),
so the times at which a node's displacement crosses a level are known in closed form: the
load is where the eigenfield, at the node, takes that level.
"""
import numpy as np
import pytest
from scipy.optimize import brentq

from transrad_ros.core.model.params import ParameterError
from transrad_ros.core.solvers.contract import Frames, _Found
from transrad_ros.core.solvers.sequential import Simulation


def _level_crossing(j, level, direction, terminal=False):
    def crossed(t, w, w_dot):
        return w[:, j] - level
    crossed.direction, crossed.terminal = direction, terminal
    return crossed


def _time_crossing(t_cross, terminal=False):
    def crossed(t, w, w_dot):
        return t - t_cross
    crossed.direction, crossed.terminal = 1, terminal
    return crossed


def _frames(values):
    t = np.arange(len(values), dtype=float)
    return Frames(t, np.array(values, dtype=float)[:, None], np.zeros((len(t), 1)), t)


@pytest.fixture(scope='module')
def passage(homogeneous_case):
    """The node at x = 10 m, half the eigenfield's peak, and the whole run's two crossings."""
    sim = Simulation(homogeneous_case)
    eigen = sim.track.eigen[0]
    xi_peak, w_peak = eigen.peak()
    j = int(np.argmin(np.abs(sim.track.x - 10.0)))
    level = 0.5 * w_peak
    # xi = x - x_load: the node settles through the level as the load approaches (xi > 0)
    ahead = brentq(lambda xi: eigen(xi) - level, xi_peak, xi_peak + 3.0)
    behind = brentq(lambda xi: eigen(xi) - level, xi_peak - 3.0, xi_peak)
    exact = [(sim.track.x[j] - xi) / sim.v for xi in (ahead, behind)]
    res = sim.run(crossings=[_level_crossing(j, level, -1), _level_crossing(j, level, 1)])
    return sim, j, level, exact, res


def test_crossings_are_where_the_eigenfield_takes_the_level_in_their_direction(passage):
    """Downward as the load comes, upward as it goes: each once, at the exact load position.

    Measured: 0.29 mm and 0.05 mm of load travel from the eigenfield's positions (dx 50 mm,
    81 mm of travel between frames). Ignoring the direction finds both crossings twice.
    """
    sim, j, level, exact, res = passage
    assert [t.size for t in res.t_crossings] == [1, 1]
    for t, w, t_exact in zip(res.t_crossings, res.w_crossings, exact):
        assert abs(sim.v * (t[0] - t_exact)) < 5e-4
        assert w[0, j] == pytest.approx(level, rel=1e-12)
    assert res.status == 0 and res.t[-1] >= sim.track.duration - sim.track.grid.dt


def test_a_terminal_crossing_ends_the_run_at_the_frame_before_it(homogeneous_case, passage):
    """The frames are the whole run's up to the crossing; later crossings are not reported."""
    _, j, level, _, whole = passage
    sim = Simulation(homogeneous_case)
    res = sim.run(crossings=[_level_crossing(j, level, -1, terminal=True),
                             _level_crossing(j, level, 1)])
    assert res.status == 1 and 'terminal' in res.message
    t_end = res.t_crossings[0][0]
    assert t_end == pytest.approx(whole.t_crossings[0][0], rel=1e-12)
    assert res.t[-1] <= t_end < res.t[-1] + sim.track.grid.dt
    assert np.array_equal(res.w, whole.w[:res.t.size])
    assert res.t_crossings[1].size == 0


def test_a_run_goes_on_from_where_the_solver_stands(passage):
    """The solver that ran to its end has no frames left: the run says so, with its state."""
    sim, _, _, _, whole = passage
    again = sim.run()
    assert again.t.size == 0 and again.w.shape == (0, sim.track.M) and again.status == 0
    assert np.array_equal(again.w_pl, whole.w_pl) and again.events == whole.events


def test_a_speed_change_the_solver_cannot_follow_is_reported(homogeneous_case):
    """Past x = L the right end's reference cannot follow (Simulation.set_velocity)."""
    sim = Simulation(homogeneous_case)
    t = 0.99 * sim.track.duration
    res = sim.run(speeds=[(t, 1.1 * sim.v)])
    assert res.status == 0 and not res.restarts
    assert f'not followed: {1.1 * sim.v:g} m/s at t = {t:g} s' in res.message


@pytest.mark.parametrize('values, direction, times', [
    ([-1, 0, 1], 1, [1.0]),           # a zero at a frame counts once
    ([-1, 0, 1], -1, []),
    ([-1, 0, -1], 1, [1.0]),          # a touch from below: upward, at the touch
    ([-1, 0, -1], -1, []),
    ([0, 1, 2], 0, []),               # a start at zero is no crossing
    ([2, 1, -1, -3], 0, [1.5]),
    ([1, -1, 1, -1], -1, [0.5, 2.5]),
])
def test_crossings_are_changes_of_sign_between_frames(values, direction, times):
    """The rule of the module doc, on frames split into slices anywhere: the same times."""
    def fn(t, w, w_dot):
        return w[:, 0]
    fn.direction = direction
    for cut in range(len(values) + 1):
        found, whole = _Found(), _frames(values)
        for part in (slice(0, cut), slice(cut, None)):
            found.scan(fn, Frames(*(a[part] for a in (whole.t, whole.w, whole.w_dot,
                                                      whole.x_load))))
        assert found.t == pytest.approx(times, abs=1e-12), cut


def test_a_crossing_between_two_slices_is_found(homogeneous_case, passage):
    """The frame before a slice is carried into the next: 20 ms falls between two frames."""
    dt = passage[0].track.grid.dt
    t_cross = (np.floor(0.02 / dt) + 0.5) * dt
    res = Simulation(homogeneous_case).run(crossings=[_time_crossing(t_cross)])
    assert res.t_crossings[0] == pytest.approx([t_cross], abs=1e-12)


def test_a_terminal_crossing_drops_the_later_ones_of_its_slice(homogeneous_case):
    res = Simulation(homogeneous_case).run(
        crossings=[_time_crossing(0.055), _time_crossing(0.05, terminal=True)])
    assert res.status == 1 and res.t[-1] <= 0.05
    assert res.t_crossings[0].size == 0 and res.t_crossings[1] == pytest.approx([0.05])


def test_a_run_after_an_advance_gives_the_frames_from_there_on(homogeneous_case, passage):
    """The whole run's frames, to the rounding of sampling the interval in other chunks
    (measured 8.7e-15 of max|w|); a change dated before them is refused."""
    whole = passage[-1]
    sim = Simulation(homogeneous_case)
    first = sim.advance(0.03)
    with pytest.raises(ParameterError, match='before the frames given out'):
        sim.run(speeds=[(0.01, sim.v)])
    rest = sim.run()
    assert np.array_equal(np.r_[first.t, rest.t], whole.t)
    assert np.abs(np.vstack([first.w, rest.w]) - whole.w).max() < 3e-14 * np.abs(whole.w).max()


def test_a_speed_change_and_a_restart_at_the_same_time(homogeneous_case):
    sim = Simulation(homogeneous_case)
    res = sim.run(speeds=[(0.03, 1.02 * sim.v)], restarts=[0.03])
    assert len(res.restarts) == 2 and sim.v == pytest.approx(1.02 * sim.track.v)
