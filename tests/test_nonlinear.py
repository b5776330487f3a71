"""The event-driven nonlinear solver on the paper's cases (Sects. 4.2, Figs. 8 and 9).

A coarse grid (dx = 0.1 m, f_max = 500 Hz) keeps these fast; the runs at the resolution at
which A_pl converges (2000 Hz) and the Newmark check are marked slow. The convergence of A_pl
is measured by benchmarks/convergence.py (`make convergence`) and reported in the README.
"""
import gc

import numpy as np
import pytest

from tools import CONFIG, MEASURED
from transrad_ros.config import load_params
from transrad_ros.core.model import law
from transrad_ros.core.linear.interval import Interval
from transrad_ros.core.solvers.events import NumericalInstability, PlasticAtBoundary
from transrad_ros.core.solvers.sequential import Simulation

COARSE = ['domain.dx=0.1', 'numerics.f_max=500.0']


class Recording(Simulation):
    """Records the jumps of w and w_dot across every restart (Eqs. 17, 18), and for every
    node that leaves branch A the time since its settlement crossed u_el, (u - u_el) / u_dot
    at the restart."""

    jumps: list
    lags: list

    def _restart_here(self, t, u_peak=None):
        old = self.interval
        count = len(self.events)
        super()._restart_here(t, u_peak)
        changes = self.events[-1].changes if len(self.events) > count else []
        u, u_dot = -self.w, -self.w_dot
        self.lags = getattr(self, 'lags', []) + [
            (u[n] - self.track.u_el) / u_dot[n] for n, a, b in changes
            if (a, b) == (law.A, law.B)]
        probe = np.array([t + 1e-7])         # the limit from above
        w_old, v_old = old.state_at(self.track, probe)
        w_new, v_new = self.interval.state_at(self.track, probe)
        far = np.abs(self.track.x - self.load_position(t)) > 1.0
        dw, dv = np.abs(w_new - w_old)[0], np.abs(v_new - v_old)[0]
        self.jumps = getattr(self, 'jumps', []) + [
            (dw[far].max(), dv[far].max(), dw.max(), dv.max())]


@pytest.fixture(scope='module')
def soft_to_stiff():
    sim = Recording(load_params(CONFIG / 'soft_to_stiff.yaml', MEASURED + COARSE))
    return sim, sim.run()


def test_soft_to_stiff_deforms_just_left_of_the_transition(soft_to_stiff):
    sim, _ = soft_to_stiff
    x = sim.track.x
    yielded = x[sim.w_pl < 0]
    assert len(sim.events) > 5 and yielded.size > 0
    assert yielded.max() < 35.0 - 0.05 and yielded.min() > 35.0 - 3.0   # Fig. 8
    assert np.all(sim.w_pl <= 0)
    assert np.any(sim.branch == law.S) or any(
        to == law.S for e in sim.events for _, _, to in e.changes)   # separation occurs


def test_w_is_continuous_at_every_event(soft_to_stiff):
    sim, res = soft_to_stiff
    jumps = np.array(sim.jumps)
    assert len(jumps) == len(sim.restarts)
    assert jumps[:, 2].max() < 3e-3 * np.abs(res.w).max()     # measured: 2.4e-3 near the load


@pytest.fixture(scope='module')
def converged():
    """The resolution at which A_pl converges (dx 0.1 m, 2000 Hz: config/soft_to_stiff.yaml)."""
    sim = Recording(load_params(CONFIG / 'soft_to_stiff.yaml', MEASURED))
    return sim, sim.run()


@pytest.fixture(scope='module')
def converged_hat():
    """The same case with the load shared linearly between nodes (numerics.load = hat)."""
    sim = Recording(load_params(CONFIG / 'soft_to_stiff.yaml', MEASURED + ['numerics.load=hat']))
    return sim, sim.run()


@pytest.fixture(scope='module')
def converged_cubic():
    """The same case with Keys' cubic kernel over four nodes (numerics.load = cubic)."""
    sim = Recording(load_params(CONFIG / 'soft_to_stiff.yaml', MEASURED + ['numerics.load=cubic']))
    return sim, sim.run()


def worst_jump(run):
    sim, res = run
    return np.array(sim.jumps)[:, 3].max() / np.abs(res.w_dot).max()


@pytest.mark.slow
@pytest.mark.parametrize('run', ['converged_hat', 'converged_cubic'])
def test_w_dot_is_continuous_at_every_event(run, request):
    """Measured, max jump / max |w_dot|: 0.26 % with either kernel (dx 0.1 m, 2000 Hz);
    w: 4.0e-5 and 4.1e-5."""
    sim, res = request.getfixturevalue(run)
    assert len(sim.events) > 50
    assert worst_jump((sim, res)) < 5e-3
    assert np.array(sim.jumps)[:, 2].max() < 1.2e-4 * np.abs(res.w).max()


@pytest.mark.slow
def test_w_dot_jump_with_nodal_impulses(soft_to_stiff, converged):
    """With the paper's nodal impulses (Eq. 25) a restart cuts through the band-limited
    response to the impulses next to the load, and w_dot jumps there more than with a
    kernel (0.26 %, above). Measured at dx 0.1 m, max jump / max |w_dot|: 0.87 % at 500 Hz,
    1.18 % at 2000 Hz (1.98 % and 1.31 % before the displacement's w0_ddot/s^3 term; 7.0 %
    at 500 Hz while a young interval kept its own w_ddot0)."""
    assert max(worst_jump(converged), worst_jump(soft_to_stiff)) < 0.015


def test_nodes_leave_branch_a_within_one_snap_of_the_crossing(soft_to_stiff):
    """An event is located between samples (brentq on the interval's own solution) and the
    restart follows at the next load position on a node or mid-cell, at most dx / (2 v)
    later: no node may have crossed u_el longer ago than that when it leaves A. Measured
    (dx 0.1 m, 500 Hz; dt = 2.3 dx / (2 v)): at most 0.96 dx / (2 v) over 7 switches; with
    the root finding off (tests/knockouts.py event_location) 4.3, five of 8 above 1.1, and
    69 events fall to 40, A_pl -5.50e-5 m^2 to -6.16e-5."""
    sim, _ = soft_to_stiff
    lags = np.array(sim.lags) / (0.5 * sim.track.dx / sim.v)
    assert lags.size > 5
    assert lags.min() > -0.05 and lags.max() < 1.2


def test_events_go_on_with_the_load_in_the_right_domain(soft_to_stiff):
    """Appendix C: the free field keeps switching nodes after the load has left [0, L];
    the right domain's reference eigenfield carries the load there."""
    sim, res = soft_to_stiff
    beyond = [i for i, t in enumerate(sim.restarts) if sim.load_position(t) > sim.track.L]
    assert len(beyond) > 5                                            # measured: 20 of 55
    assert np.array(sim.jumps)[beyond, 2].max() < 3e-3 * np.abs(res.w).max()
    assert res.x_load[-1] > sim.track.L + 5.0
    assert len(sim.restarts) == len(sim.events)        # every restart switches a branch


SUPERCRITICAL = ['load.speed=1.05', 'numerics.load=cubic']


class Gaps(Simulation):
    """Records, at every restart, how much of the time before it has no output samples yet."""

    gaps: list

    def _restart_here(self, t, u_peak=None):
        self.gaps = getattr(self, 'gaps', []) + [t - self.k_next * self.track.grid.dt]
        super()._restart_here(t, u_peak)


@pytest.mark.slow
def test_every_sample_before_a_restart_comes_from_the_interval_before_it():
    """An event's restart waits for the load on a node or mid-cell, up to dx / (2 v) = 2.3e-4 s
    here (1.05 c_min, dx 0.2 m, 2000 Hz), longer than the two samples (dt 7.8e-5 s) scanned
    after a restart. Measured: no gap at any of 18 restarts; 10 of 19 restarts with gaps of up
    to 1.3e-4 s where the samples past the scanned chunk came from the next interval, before its
    start (at 4000 Hz, dx 0.1 m that made the ends' free field grow until the foundation
    "yielded" at x = 0.9 m)."""
    sim = Gaps(load_params(CONFIG / 'soft_to_stiff.yaml', MEASURED + SUPERCRITICAL + [
        'domain.dx=0.2', 'numerics.f_max=2000', 'numerics.t_end=0.08']))
    sim.run()
    assert len(sim.events) > 10
    assert max(sim.gaps) < 1e-12


def test_a_boundary_forcing_that_breaks_continuity_is_refused_as_unstable():
    """A restart whose ends jump feeds the next restart's history a field that is not
    outgoing, and the free field grows with no source: the solver refuses the run as
    unstable, not as plasticity. Fig. 7's case (dx 0.1 m, 500 Hz, 10 restarts) with the history
    forcing tripled: refused at a jump of 4.1 % of max |w_dot| at the left end (2 % refuses;
    sound runs: at most 0.22 % at the ends)."""
    class Tripled(Simulation):
        def _history_forcing(self, i, end):
            return 3.0 * super()._history_forcing(i, end)

    sim = Tripled(load_params(CONFIG / 'fig7.yaml', ['domain.dx=0.1', 'numerics.f_max=500.0']))
    with pytest.raises(NumericalInstability, match='left end'):
        sim.run(restarts=np.linspace(0.0, sim.track.duration, 12)[1:-1])


def test_stiff_to_soft_does_not_deform():
    sim = Simulation(load_params(CONFIG / 'stiff_to_soft.yaml', MEASURED + COARSE))
    res = sim.run()
    assert not sim.events and np.all(sim.w_pl == 0.0)                 # Fig. 9
    assert np.abs(res.w).max() < sim.track.u_el


def test_yielding_next_to_a_boundary_is_refused():
    params = load_params(CONFIG / 'soft_to_stiff.yaml',
                         COARSE + ['transition.x_tc=1.5', 'domain.L=20.0'])
    with pytest.raises(PlasticAtBoundary, match='boundary'):
        Simulation(params).run()


@pytest.mark.slow
def test_second_passage_meets_the_deformed_track(soft_to_stiff):
    first, _ = soft_to_stiff
    second = Simulation(first.track.params, track=first.track, foundation=first.foundation)
    assert np.array_equal(second.w_pl, first.w_pl)          # starts from the deformation left
    second.run()
    dx = first.track.dx
    # plastic settlement only grows: u_pl follows the largest loading so far
    assert np.all(second.w_pl <= first.w_pl + 1e-15)
    assert second.w_pl.sum() * dx <= first.w_pl.sum() * dx


def balance(sim, res):
    from transrad_ros.core.analysis.energy import energy_balance
    terms = energy_balance(res.x, res.t, res.w, res.w_dot, res.x_load, sim.track.F0,
                           sim.track.rho, sim.coefficient_log, 5.0, 45.0)
    residual = (terms['load_work'] - terms['energy_change'] - terms['viscous']
                - terms['foundation'] - terms['flux_out'])
    return terms, residual / terms['load_work']


def test_energy_balance_of_the_linear_run():
    """Measured: 0.12 % at dx 0.1 m, 500 Hz; the accounting itself needs dx <= 0.1 m."""
    sim = Simulation(load_params(CONFIG / 'soft_to_stiff.yaml',
                                 COARSE + ['foundation.plastic=false']))
    _, rel = balance(sim, sim.run())
    assert abs(rel) < 3e-3


@pytest.mark.slow
@pytest.mark.parametrize('run, tolerance', [('converged', 2e-3), ('converged_hat', 7e-3),
                                            ('converged_cubic', 1.5e-3)])
def test_energy_balance_of_a_nonlinear_run_closes(run, tolerance, request):
    """Load work = beam energy change + viscous + foundation (stored and hysteresis)
    + flux out of [5, 45] m. Measured at 2000 Hz: -0.06 % (impulses; 4.8 % at 500 Hz, 1.2 % at
    1000 Hz, the velocity lost at restarts), 0.33 % (hat), 0.04 % (cubic)."""
    terms, rel = balance(*request.getfixturevalue(run))
    assert terms['foundation'] > 0                        # the foundation took energy
    assert abs(rel) < tolerance


@pytest.fixture(scope='module')
def newmark():
    """A_pl of an independent integrator of the same beam and law (core/newmark.py: no
    frequency band, no restarts, the load shared linearly between nodes) at dx 0.1, 0.05 m."""
    from transrad_ros.core.reference.newmark import plastic_area
    return [plastic_area(load_params(CONFIG / 'soft_to_stiff.yaml',
                                     MEASURED + [f'domain.dx={dx}']), dt=1e-5)
            for dx in (0.1, 0.05)]


@pytest.mark.slow
def test_the_sequential_method_at_its_own_resolution_is_within_one_percent():
    """Fig. 8 by numerics.method=sequential, otherwise at the defaults: dx 0.04 m, and its
    own band limit (3000 Hz) and load (the cubic kernel). A_pl against the converged value,
    -7.558e-5 m^2 (Newmark refined to dx 0.00625 m, docs/convergence.md): measured
    -7.51289e-5 (-0.60 %). At the other methods' own, 1000 Hz and the impulses
    (tests/knockouts.py sequential_own_resolution), -7.37487e-5 (-2.42 %)."""
    from transrad_ros.core.solvers.factory import make_solver
    sim = make_solver(load_params(CONFIG / 'soft_to_stiff.yaml', ['numerics.method=sequential']))
    assert isinstance(sim, Simulation)
    sim.run()
    area = np.trapezoid(sim.w_pl, sim.track.x)
    assert abs(area / -7.558e-5 - 1.0) < 8e-3


@pytest.mark.slow
def test_plastic_area_agrees_with_newmark_time_stepping(converged_cubic, newmark):
    """Measured, Newmark: -7.360e-5 m^2 at dx 0.1 m and -7.503e-5 at 0.05 m (dt 1e-5 s;
    2.5e-6 s changes them by 2e-4), -7.55e-5 extrapolated as dx^2 (-7.65e-5 as dx); the
    Laplace solver with its own load, the cubic kernel (dx 0.1 m, 2000 Hz): -7.5127e-5,
    0.50 % off. With the nodal impulses it overshoots, -7.676e-5 (+1.65 %:
    docs/convergence.md)."""
    sim, _ = converged_cubic
    coarse, fine = newmark
    reference = fine + (fine - coarse) / 3.0
    assert fine < coarse < 0
    assert abs(sim.w_pl.sum() * sim.track.dx / reference - 1.0) < 8e-3


@pytest.mark.slow
def test_hat_load_agrees_with_newmark_on_the_same_grid(converged_hat, newmark):
    """The same discrete model (stencil, law, load shared between nodes) integrated two ways:
    measured, Laplace -7.3554e-5 m^2 against Newmark -7.3586e-5 at dx 0.1 m, 0.04 % apart
    (0.27 % before the displacement's w0_ddot/s^3 term)."""
    sim, _ = converged_hat
    assert abs(sim.w_pl.sum() * sim.track.dx / newmark[0] - 1.0) < 1.5e-3


def test_a_restart_frees_the_interval_it_ends():
    """Each event is located by brentq, which wraps the node's function in a closure that
    refers to itself: only the cyclic collector frees it. The function holds the node's
    spectrum and not the interval, so that with the collector off 40 restarts leave three
    intervals alive at most (the current one, those a restart may look back at, and one
    being replaced), not 41. Measured on the
    car (dx 0.1 m, 3000 Hz), before: 18 GB resident within three minutes; after: 1.0 GB."""
    params = load_params(CONFIG / 'soft_to_stiff.yaml', COARSE)

    def intervals():
        return sum(type(o) is Interval for o in gc.get_objects())     # (proxies: no deref)

    gc.collect()
    gc.disable()
    try:
        before = intervals()                # those other tests' fixtures hold
        sim = Simulation(params)
        t = 0.0
        while len(sim.restarts) < 40:
            t += 0.002
            sim.advance(t)
        alive = intervals() - before
    finally:
        gc.enable()
    assert alive <= 3


def test_a_node_that_chatters_is_refused_at_its_first_sign(monkeypatch):
    """A node that changes branch more than CHATTER times within one look-back is refused in
    one line that names it and the method to use; with CHATTER at 0, at the first event."""
    from transrad_ros.core.solvers import sequential

    monkeypatch.setattr(sequential, 'CHATTER', 0)
    sim = Simulation(load_params(CONFIG / 'soft_to_stiff.yaml', COARSE))
    with pytest.raises(NumericalInstability,
                       match=r'restarts chatter: node \d+ \(x = .* m\) changed branch 1 times'
                             r'.* numerics.method=auto'):
        sim.run()
    assert len(sim.events) == 1


@pytest.mark.slow
def test_the_cars_chattering_restarts_are_refused_within_a_minute():
    """The car at dx 0.1 m, 2000 Hz by the paper's method: node 327 (x = 32.7 m) switches
    B -> C -> B ... restarts EVENT_XTOL apart. Refused by the chatter check after 172 events
    (measured 43 s, 0.94 GB); it was refused after 97 s at 6.9 GB when its intervals filled a
    quarter of the memory, and killed at 24 GB before that."""
    params = load_params(CONFIG / 'train_car.yaml', ['domain.dx=0.1', 'numerics.f_max=2000',
                                                     'numerics.method=sequential'])
    sim = Simulation(params)
    with pytest.raises(NumericalInstability, match='restarts chatter: node 327'):
        sim.run()
    assert len(sim.events) < 200


def test_clustering_restarts_are_refused_before_they_fill_the_memory(monkeypatch):
    """Restarts keep the intervals their look-back may reach; events that chatter pile them
    up (the car at dx 0.1 m, 2000 Hz: 213 within 50 us, 6.3 GB when refused after 97 s; it
    was killed at 24 GB). With the share of memory they may hold set to nothing, the first
    restart is refused, in one line that names the method to use."""
    from transrad_ros.core.solvers import sequential

    monkeypatch.setattr(sequential, 'RECENT_MEMORY_SHARE', 1e-12)
    sim = Simulation(load_params(CONFIG / 'soft_to_stiff.yaml', COARSE))
    with pytest.raises(NumericalInstability, match='restarts cluster: .* numerics.method=auto'):
        sim.run()
    assert sim.restarts == []                                   # at the first one
