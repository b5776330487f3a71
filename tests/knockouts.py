"""Switch off one mechanism of the solver or the studies, to show that its guards fail.

    python tests/knockouts.py [NAME ...]

runs, for each named mechanism (default: all of :data:`KNOCKOUTS`), pytest on the tests that
guard it with the environment variable TRANSRAD_KNOCKOUT=NAME, which tests/conftest.py
passes to :func:`apply` before any test runs. It prints whether each guarded test failed
on an assertion or a refusal of the code's own, and exits non-zero if any of them passed
with its mechanism off or failed otherwise (the knockout broke the code: stale against the
code it patches).
docs/validation.md lists the mechanisms, their guards and the values measured with each
mechanism on and off.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ENV = 'TRANSRAD_KNOCKOUT'


def _no_root_finding():
    """Events at the first sample past the crossing: brentq always reports no sign change."""
    from transrad_ros.core.solvers import sequential as solver

    def no_bracket(*args, **kwargs):
        raise ValueError('knocked out')
    solver.brentq = no_bracket


def _no_high_frequency_correction():
    """No analytic tail of w0/s + w0_dot/s^2 beyond omega_max (Eqs. 30-33)."""
    from transrad_ros.core.linear.laplace import FrequencyGrid

    def zero(self, t):
        n = np.atleast_1d(t).size
        return np.zeros(n), np.zeros(n), np.zeros(n)
    FrequencyGrid.correction = zero


def _no_third_order_correction():
    """No analytic tail of the displacement's w0_ddot/s^3 beyond omega_max (I_c)."""
    from transrad_ros.core.linear.laplace import FrequencyGrid
    exact = FrequencyGrid.correction

    def two_terms(self, t):
        Ia, Ib, Ic = exact(self, t)
        return Ia, Ib, np.zeros_like(Ic)
    FrequencyGrid.correction = two_terms


def _sequential_resolution_of_the_others():
    """Run the sequential method at the other methods' own band limit and load (1000 Hz)."""
    from transrad_ros.core.model import params
    params.SEQUENTIAL_PASSING_SHARE = 0.0
    params.SEQUENTIAL_F_MIN = params.OWN_F_MAX
    params.SEQUENTIAL_LOAD = 'impulse'


def _no_boundary_history():
    """Restarts forget the free field that left through the ends before them."""
    from transrad_ros.core.linear.boundary import SemiInfinite
    SemiInfinite.history_forcing = lambda self, *args: 0.0


def _reflecting_ends():
    """Free ends (w'' = w''' = 0 up to the forcing) instead of the semi-infinite domains."""
    from transrad_ros.core.linear import operator
    exact = operator.dynamic_stiffness
    operator.dynamic_stiffness = lambda k, side: 0.0 * exact(k, side)


def _no_acceleration_look_back():
    """Every interval starts with w_ddot0 = 0 in Eq. (29)."""
    from transrad_ros.core.solvers import sequential
    solve = sequential.solve_interval

    def solve_at_rest(track, T, w0, v0, a0, *rest):
        return solve(track, T, w0, v0, np.zeros_like(a0), *rest)
    sequential.solve_interval = solve_at_rest


def _no_restart_snapping():
    """Restarts at the requested time, wherever the load is between the nodes."""
    from transrad_ros.core.solvers.sequential import Simulation
    Simulation.restart_time = lambda self, t, after=False: t


def _impulses_for_every_load():
    """numerics.load = hat or cubic falls back to the nodal impulses of Eq. (25)."""
    from transrad_ros.core.linear import interval
    interval.KERNELS = {}


def _analytic_eigenfield():
    """Take the radiated energy's w^e from the analytic eigenfield, not the grid's run."""
    from transrad_ros.core.analysis import study
    from transrad_ros.core.linear.track import Track

    def analytic(params, grid, t, nodes):
        track = Track(params)
        field = track.train_field(track.eigen[0])
        xi = track.x[None, nodes] - track.v * t[:, None]
        return field(xi), field.velocity(xi)
    study.grid_eigenfield = analytic


def _radiation_from_the_start():
    """Integrate the radiated energy from the run's start (load at x = 0)."""
    from transrad_ros.core.analysis import study
    study.radiation_start = lambda track: -np.inf


def _short_radiation_window():
    """End the radiation studies' runs 10 m past x = L, as before, not 40 m."""
    from transrad_ros.cli.study import RADIATION
    RADIATION['numerics.tail'] = 10.0


def _no_lookahead_restore():
    """Keep what the lookahead stepped at a speed change inside its window."""
    from transrad_ros.core.solvers.zone import Zone
    Zone.restore = lambda self, checkpoint: None


def _zone_holds_its_passage():
    """Give the zone the passage's own bound method: a reference cycle."""
    from types import SimpleNamespace
    from transrad_ros.core.solvers import superposition
    superposition.weakref = SimpleNamespace(WeakMethod=lambda method: lambda: method)


def _root_function_holds_its_interval():
    """Let an event's root function hold the interval, as it did: a cycle through brentq."""
    from transrad_ros.core.solvers.sequential import Simulation
    node_fn = Simulation._node_fn

    def holding(self, n, kind, offset=0.0):
        fn, interval = node_fn(self, n, kind, offset), self.interval
        return lambda t: fn(t) + 0.0 * interval.T
    Simulation._node_fn = holding


def _no_clustering_check():
    """Let restarts pile up their intervals whatever memory they hold."""
    from transrad_ros.core.solvers.sequential import Simulation
    Simulation._check_clustering = lambda self, t, h: None


def _newmark_forgets_the_foundation():
    """Start every Newmark passage on the virgin track, whatever foundation it is given."""
    from transrad_ros.core.reference import newmark
    passage = newmark.passage
    newmark.passage = lambda *args, foundation=None, **kwargs: passage(*args, **kwargs)


def _elastic_samples_a_step_late():
    """Give the frames and the zone the elastic run's samples one step late."""
    from transrad_ros.core.solvers.contract import Frames
    from transrad_ros.core.solvers.elastic import ElasticResponse
    init = ElasticResponse.__init__

    def late(self, run):
        init(self, run)
        s = self.samples
        w, w_dot = (np.concatenate([a[1:], a[-1:]]) for a in (s.w, s.w_dot))
        self.samples = Frames(s.t, w, w_dot, s.x_load)
    ElasticResponse.__init__ = late


def _no_kept_candidate_set():
    """Forget, for a later passage's Y, the set the last passage on the track grew to."""
    from transrad_ros.core.solvers.kept import Kept
    Kept.nodes = property(lambda self: np.zeros(0, dtype=int), lambda self, nodes: None)


def _stepping_events_at_step_ends():
    """Switch the stepping solver's branches at a step's end, not solved again (``TRIES = 0``)."""
    from transrad_ros.core.solvers import stepping
    stepping.TRIES = 0


def _stepping_without_sponge():
    """Leave the stepping solver's grid extension undamped (``SPONGE_GAIN = 0``): ends reflect."""
    from transrad_ros.core.solvers import stepping
    stepping.SPONGE_GAIN = 0.0


def _no_chatter_check():
    """Let a node change branch any number of times within the sequential look-back."""
    from transrad_ros.core.solvers.sequential import Simulation
    Simulation._check_chattering = lambda self, t, h, changes: None


def _throttled_from_one_line():
    """Log every level of the node's throttled messages from one line (rclpy refuses that)."""
    from transrad_ros.nodes import runner
    import math
    import time

    def one_line(self, level, kind, text):
        now = time.monotonic()
        if now - self._logged.get(kind, -math.inf) >= self.period:
            self._logged[kind] = now
            getattr(self.logger, level)(text)
    runner.Throttled.__call__ = one_line


NONLINEAR, NO_REFLECTION = 'tests/test_nonlinear.py', 'tests/test_no_reflection.py'
ENERGY, SUPERPOSITION = 'tests/test_energy.py', 'tests/test_superposition.py'
RADIATED_LINEAR = f'{ENERGY}::test_linear_radiated_energy_matches_the_exact_value_on_both_sides'
STEPPING = 'tests/test_stepping.py'
RADIATED_NEWMARK = f'{ENERGY}::test_nonlinear_radiated_energy_matches_newmark_on_the_same_grid'
KNOCKOUTS = {
    'event_location': (_no_root_finding, [
        f'{NONLINEAR}::test_nodes_leave_branch_a_within_one_snap_of_the_crossing']),
    'high_frequency_correction': (_no_high_frequency_correction, [
        f'{NO_REFLECTION}::test_restart_is_continuous']),
    'sequential_own_resolution': (_sequential_resolution_of_the_others, [
        f'{NONLINEAR}::test_the_sequential_method_at_its_own_resolution_is_within_one_percent']),
    'third_order_correction': (_no_third_order_correction, [
        f'{NO_REFLECTION}::test_clustered_restarts_keep_the_eigenfield']),
    'boundary_history': (_no_boundary_history, [
        f'{NO_REFLECTION}::test_restarts_keep_the_radiated_field_outgoing']),
    'non_reflective_boundaries': (_reflecting_ends, [
        f'{NO_REFLECTION}::test_restarts_keep_the_radiated_field_outgoing']),
    'w_ddot0_look_back': (_no_acceleration_look_back, [
        f'{NO_REFLECTION}::test_restarts_keep_the_eigenfield']),
    'restart_snapping': (_no_restart_snapping, [
        f'{NO_REFLECTION}::test_restarts_keep_the_eigenfield']),
    'load_kernels': (_impulses_for_every_load, [
        f'{NO_REFLECTION}::test_load_kernels_remove_the_node_passing_ripple']),
    'radiation_eigenfield_on_the_grid': (_analytic_eigenfield, [
        RADIATED_LINEAR, RADIATED_NEWMARK]),
    'radiation_window_start': (_radiation_from_the_start, [RADIATED_LINEAR]),
    'radiation_window_end': (_short_radiation_window, [RADIATED_LINEAR]),
    'lookahead_restore': (_no_lookahead_restore, [
        f'{SUPERPOSITION}::test_the_lookahead_changes_nothing[0.05]']),
    'no_passage_cycle': (_zone_holds_its_passage, [
        f'{SUPERPOSITION}::test_a_dropped_passage_is_freed_at_once']),
    'elastic_samples': (_elastic_samples_a_step_late, [
        f'{SUPERPOSITION}::test_w_a_at_y_from_the_samples_equals_its_spectral_sum']),
    'kept_candidate_set': (_no_kept_candidate_set, [
        f'{SUPERPOSITION}::test_a_later_passage_starts_from_the_set_the_last_one_grew_to']),
    'restart_frees_its_interval': (_root_function_holds_its_interval, [
        f'{NONLINEAR}::test_a_restart_frees_the_interval_it_ends']),
    'restart_clustering': (_no_clustering_check, [
        f'{NONLINEAR}::test_clustering_restarts_are_refused_before_they_fill_the_memory']),
    'newmark_foundation': (_newmark_forgets_the_foundation, [
        f'{STEPPING}::test_a_second_passage_matches_newmark']),
    'stepping_event_location': (_stepping_events_at_step_ends, [
        f'{STEPPING}::test_a_pl_converges_at_second_order_as_the_step_falls',
        f'{STEPPING}::test_a_long_transition_at_a_supercritical_speed_matches_newmark']),
    'stepping_sponge': (_stepping_without_sponge, [
        f'{STEPPING}::test_the_sponge_leaves_no_reflection',
        f'{STEPPING}::test_the_sponge_leaves_a_car_no_reflection']),
    'restart_chattering': (_no_chatter_check, [
        f'{NONLINEAR}::test_a_node_that_chatters_is_refused_at_its_first_sign']),
    'throttled_levels': (_throttled_from_one_line, [
        'tests/test_ros_nodes.py::test_the_throttled_log_takes_every_level_in_turn']),
}


def apply(name: str) -> None:
    """Switch off mechanism ``name`` for the rest of this process."""
    if name not in KNOCKOUTS:
        raise KeyError(f'{ENV}={name}: not one of {", ".join(KNOCKOUTS)}')
    KNOCKOUTS[name][0]()


def _verdict(root: Path, name: str, test: str) -> tuple[bool, str]:
    """Run one guard with knockout ``name``; return (caught, its line of the report)."""
    run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          test], cwd=root, env={**os.environ, ENV: name},
                         capture_output=True, text=True)
    reason = next((line for line in run.stdout.splitlines() if line.startswith('E ')),
                  run.stdout.strip().splitlines()[-1] if run.stdout.strip() else '')
    # 1: tests failed; 2-4: pytest broke. A failure that is neither an assertion's (or
    # pytest.raises') nor one of the code's own refusals (NumericalInstability, ...) is the
    # knockout breaking the code, not the guard catching it
    word = (reason.split()[1:2] or [''])[0]
    guarded = word in ('assert', 'AssertionError:', 'Failed:') or word.startswith(
        'transrad_ros.')
    caught = run.returncode == 1 and guarded
    verdict = 'fails' if caught else 'BROKE THE CODE' if run.returncode == 1 else 'NOT CAUGHT'
    return caught, f'{name}: {test}: {verdict}\n    {reason}'


def main(names) -> int:
    """Run every guard of the knockouts ``names`` (default: all), one per core at a time."""
    root = Path(__file__).resolve().parents[1]
    runs = [(name, test) for name in names or KNOCKOUTS for test in KNOCKOUTS[name][1]]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        verdicts = list(pool.map(lambda run: _verdict(root, *run), runs))
    for _, line in verdicts:
        print(line)
    return 0 if all(caught for caught, _ in verdicts) else 1


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
