"""The batch run as the stream of its frames, with crossings located as solve_ivp's events.

On a homogeneous linear track the frames are the eigenfield (tests/test_no_reflection.py),
so the times at which a node's displacement crosses a level are known in closed form: the
load is where the eigenfield, at the node, takes that level.
"""
import numpy as np
import pytest
from scipy.optimize import brentq

from transrad_ros.core.solver import Simulation


def _level_crossing(j, level, direction, terminal=False):
    def crossed(t, w, w_dot):
        return w[:, j] - level
    crossed.direction, crossed.terminal = direction, terminal
    return crossed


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
