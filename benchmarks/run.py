"""Timings of the solvers: case, method, set-up, run, events, real-time factor.

Run with ``make bench``: it prints the tables and writes them to docs/benchmarks.md, so that
the page is always this script's last output. Real-time factor = simulated seconds per wall
second. The first table puts the three methods (numerics.method) side by side on each case
in one run; the second streams the superposition solver and the stepping solver in 20 ms
slices as the node does; the third times numba's compilation; then the sequential method on
more cases, profiled by the parts of the cost model (docs/performance.md); the train table
and the car over several passages (benchmarks/trains.py); last the node fed in real time
(benchmarks/node.py): the single axle, then the car at 4 and at 2 steps a sample, then the
passenger train at 4 and at 2 steps with both recordings, and at 2 with none.
"""
import cProfile
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from transrad_ros.config import shipped_config
from transrad_ros.config import load_params
from transrad_ros.core.solvers.sequential import Simulation
from transrad_ros.core.solvers import superposition
from transrad_ros.core.solvers.kept import Kept
from transrad_ros.core.solvers.superposition import Superposition
from transrad_ros.core.solvers.contract import SLICE
from transrad_ros.core.solvers.stepping import Stepping
from transrad_ros.core.linear.track import Track
from node import main as node
from trains import trains

NONLINEAR = shipped_config('soft_to_stiff.yaml')
CASES = [
    ('homogeneous track, 20 m, 1000 Hz', ['transition.p=1.0', 'transition.x_tc=10.0',
                                          'domain.L=20.0'], 0),
    ('Fig. 7 case, 50 m, 500 Hz', ['numerics.f_max=500.0'], 0),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 0),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 10),
    ('Fig. 7 case, 50 m, 1000 Hz', [], 100),
    ('stiff-to-soft, nonlinear, dx 0.1 m, 2000 Hz', shipped_config('stiff_to_soft.yaml'),
     NONLINEAR),
    ('soft-to-stiff, nonlinear, dx 0.1 m, 500 Hz', ['numerics.f_max=500.0'], NONLINEAR),
    ('soft-to-stiff, nonlinear, dx 0.2 m, 1000 Hz', ['domain.dx=0.2', 'numerics.f_max=1000.0'],
     NONLINEAR),
    ('soft-to-stiff, nonlinear, hat load, dx 0.1 m, 2000 Hz', ['numerics.load=hat'], NONLINEAR),
    ('soft-to-stiff, nonlinear, cubic load, dx 0.1 m, 2000 Hz', ['numerics.load=cubic'],
     NONLINEAR),
    ('soft-to-stiff, nonlinear, dx 0.1 m, 2000 Hz', [], NONLINEAR),
]
# parts of a run: (name, (file, function) pairs whose cumulative time it is, pairs subtracted)
SOLVE = ('operator.py', 'solve')
PARTS = [
    ('frequency solves (LU sweeps, middle-block refactorisation)', [SOLVE], []),
    ('right-hand sides (initial state, moving load, boundary forcing)',
     [('interval.py', 'solve_interval')], [SOLVE]),
    ('boundary history terms', [('boundary.py', 'history_forcing'), ('boundary.py', 'add')],
     []),
    ('inverse transforms (output samples, restart states)',
     [('interval.py', 'sample'), ('interval.py', 'state_at')], []),
    ('event location (root finding on single nodes)', [('_zeros_py.py', 'brentq')], []),
]


def case_params(sets, nonlinear):
    """Return a case at dx 0.1 m and 2000 Hz (for the sequential method) unless ``sets`` say."""
    if not isinstance(sets, list):
        return load_params(sets, COARSE)
    return load_params(NONLINEAR if nonlinear else shipped_config('fig7.yaml'),
                       (COARSE if nonlinear else []) + sets)


METHOD_CASES = [
    ('Fig. 8, impulse load', []),
    ('Fig. 8, hat load', ['numerics.load=hat']),
    ('Fig. 8, zeta 0.20', ['foundation.zeta=0.2']),
    ('supercritical, 1.05 c_min', ['load.speed=1.05']),
]
# the resolutions, at dx 0.1 m: the sequential method's converged one in f_max (2000 Hz), the
# superposition's at the same, and at 1000 Hz, h = dt (the node's until the stepping solver,
# at h = dt/4, track_response.yaml, replaced it)
COARSE = ['domain.dx=0.1', 'numerics.f_max=2000.0']
NODE = ['domain.dx=0.1', 'numerics.f_max=1000.0']
RESOLUTIONS = [('sequential, 2000 Hz', Simulation, COARSE),
               ('superposition, 2000 Hz, h = dt/2', Superposition, COARSE),
               ('superposition, 1000 Hz, h = dt', Superposition,
                NODE + ['numerics.substeps=1']),
               ('stepping, 2000 Hz, h = dt/16', Stepping, COARSE),
               ('stepping, 1000 Hz, h = dt/4', Stepping, NODE + ['numerics.substeps=4'])]
AHEAD_S = 1.0               # [s] of wall time a solver built ahead is given before its train
FRAME_RATE = 1000.0         # [Hz] of full-field frames while streaming


def area(sim):
    return np.trapezoid(sim.w_pl, sim.track.x)


def methods():
    """Both methods on each case, the superposition's set-up split per track and per speed.

    The run time ratio is the sequential method's run over the row's, in the same process.
    The superposition's set-up per speed is the elastic run and the zone (the Green's
    columns kept); the next passage's, at the same speed, finds everything ready.
    """
    print('| case | method | set-up per track [s] | set-up per speed / next passage [s] '
          '| run [s] | events '
          '| candidates | real-time factor (run) | A_pl [m^2] | run time ratio |')
    print('| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for name, sets in METHOD_CASES + [('Fig. 8, second passage', [])]:
        second = name.endswith('second passage')
        base = None
        for label, method, extra in RESOLUTIONS:
            params = load_params(NONLINEAR, sets + extra)
            t0 = time.perf_counter()
            track = Track(params)
            per_track = time.perf_counter() - t0
            foundation, shared = None, {'kept': Kept(track)} if method is Superposition else {}
            if second:
                first = method(params, track=track, **shared)
                first.run()
                foundation = first.foundation
            t0 = time.perf_counter()
            sim = method(params, track=track, foundation=foundation, **shared)
            setup = time.perf_counter() - t0
            t0 = time.perf_counter()
            sim.run()
            run = time.perf_counter() - t0
            base = run if base is None else base
            per_speed, Y = setup, ''
            if method is Superposition:
                Y = sim.zone.nodes.size
                if not second:   # the Green's columns are kept: per speed alone, then per
                    kept = shared['kept']                     # passage (all of it kept)
                    kept.runs.clear()
                    kept.green()._kept = (b'', {})
                    t0 = time.perf_counter()
                    Superposition(params, track=track, kept=kept)
                    per_speed = time.perf_counter() - t0
                    per_track += setup - per_speed
                    t0 = time.perf_counter()
                    Superposition(params, track=track, kept=kept)
                    per_speed = f'{per_speed:.2f} / {time.perf_counter() - t0:.3f}'
            per_speed = per_speed if isinstance(per_speed, str) else f'{per_speed:.2f}'
            print(f'| {name} | {label} | {per_track:.2f} | {per_speed} | {run:.3f} '
                  f'| {len(sim.events)} | {Y} | {sim.track.duration / run:.2f} '
                  f'| {area(sim):.4e} | {base / run:.1f} |', flush=True)


def streaming():
    """Time the solvers advanced in 20 ms slices, with frames at 1 kHz or more.

    At the node's resolution (config/track_response.yaml: dx 0.04 m, 1000 Hz) and at dx
    0.1 m, the track's and the speed's set-up not timed; w in full, w_dot where the power
    needs it (``rates='axles'``), as the node asks; each slice is the next item of the
    solver's stream (``frames``). The superposition solver at one step per sample: called
    back to back, as fast as the solver goes, from a solver just built, with the zone
    stepped ahead on the second core (``superposition.LOOK_AHEAD``, the default) and
    without; back to back from a solver built ``AHEAD_S`` before, its zone stepped
    meanwhile (as the node built its solvers ahead, ``Follower._simulation``); and fed at
    real time, each slice asked for when its 20 ms have passed (as the node is), from a
    solver just built. Then the stepping solver at the node's 4 steps a sample, back to back
    and fed at real time, from a solver just built (:func:`stepped`). The second passage
    runs over the foundation that a batch run of the first left.
    """
    print('\n| case | dx [m] | lookahead | fed | slices | frames | whole passage real-time '
          'factor | worst slice real-time factor | events | Y | A_pl [m^2] |')
    print('| --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    modes = (('on', False, False), ('off', False, False), ('on, built ahead', False, True),
             ('on', True, False))
    for dx in (0.04, 0.1):
        for name, sets in METHOD_CASES + [('Fig. 8, second passage', [])]:
            params = load_params(shipped_config('track_response.yaml'),
                                 [f'domain.dx={dx}', 'numerics.method=superposition',
                                  'numerics.substeps=1', *sets])
            track = Track(params)
            stride = max(1, int(1.0 / (FRAME_RATE * track.grid.dt)))
            foundation, kept = None, Kept(track)
            if name.endswith('second passage'):     # over the foundation the first left
                first = Superposition(params, track=track, kept=kept)
                first.run()
                foundation = first.foundation
            for look, paced, ahead in modes:
                superposition.LOOK_AHEAD = look != 'off'
                sim = Superposition(params, track=track, foundation=foundation, kept=kept)
                if ahead:
                    sim.look_ahead()
                    time.sleep(AHEAD_S)
                stream_row(name, dx, look, paced, sim, stride)
            superposition.LOOK_AHEAD = True
            del sim, track, kept          # and what the passages over it shared
            stepped(name, dx, sets)


def stepped(name, dx, sets):
    """streaming()'s rows of the stepping solver at the node's config, on a track of its own."""
    params = load_params(shipped_config('track_response.yaml'), [f'domain.dx={dx}', *sets])
    track = Track(params)
    stride = max(1, int(1.0 / (FRAME_RATE * track.grid.dt)))
    foundation, kept = None, Kept(track)
    if name.endswith('second passage'):
        first = Stepping(params, track=track, kept=kept)
        first.run()
        foundation = first.foundation
    for paced in (False, True):
        sim = Stepping(params, track=track, foundation=foundation, kept=kept)
        sim.look_ahead()                    # as the node builds it: its kernel loaded
        stream_row(f'{name}, stepping at h = dt/{sim.substeps}', dx, '-', paced, sim, stride)


def stream_row(name, dx, look, paced, sim, stride):
    """Pull ``sim``'s stream of 20 ms slices to its end and print streaming()'s row of it.

    ``paced``: each slice asked for once its 20 ms have passed, else back to back.
    """
    stream = sim.frames(SLICE, stride, rates='axles')
    walls, frames, t = [], 0, 0.0
    start = time.perf_counter()
    while not sim.done:
        t += SLICE
        if paced:
            time.sleep(max(0.0, start + t - time.perf_counter()))
        t0 = time.perf_counter()
        frames += next(stream).t.size
        walls.append(time.perf_counter() - t0)
    simulated = min(t, sim.track.duration)
    zone = sim.zone_nodes.size if isinstance(sim, Superposition) else '-'
    print(f'| {name} | {dx:g} | {look} | {"real time" if paced else "back to back"} '
          f'| {len(walls)} | {frames} | {simulated / sum(walls):.2f} '
          f'| {SLICE / max(walls):.2f} | {len(sim.events)} | {zone} | {area(sim):.4e} |',
          flush=True)


COMPILE = """
import time
t0 = time.perf_counter()
from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.solvers.superposition import Superposition
t1 = time.perf_counter()
Superposition(load_params(shipped_config('soft_to_stiff.yaml'), ['numerics.f_max=500.0']))
print(t1 - t0, time.perf_counter() - t1)
"""


def compiled():
    """Import and first set-up with numba's cache empty, then with it filled."""
    print('\n| numba cache | import [s] | first set-up, 500 Hz [s] |')
    print('| --- | ---: | ---: |')
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ('empty (compiles)', 'filled (loads)'):
            out = subprocess.run([sys.executable, '-c', COMPILE], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            print(f'| {label} | {float(out[0]):.2f} | {float(out[1]):.2f} |', flush=True)


def main():
    print('## The methods side by side (Fig. 8 at dx 0.1 m)\n')
    methods()
    print('\n## Streaming in 20 ms slices')
    streaming()
    print('\n## Compilation (numba)')
    compiled()
    print('\n## The sequential method on more cases\n')
    print('| case | nodes | frequencies | events | intervals | set-up [s] | run [s] '
          '| simulated [s] | real-time factor | A_pl [m^2] |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for name, sets, events in CASES:
        nonlinear = events == NONLINEAR
        params = case_params(sets, nonlinear)
        t0 = time.perf_counter()
        sim = Simulation(params)
        t1 = time.perf_counter()
        times = [] if nonlinear else np.linspace(0.0, sim.track.duration, events + 2)[1:-1]
        res = sim.run(restarts=times)
        t2 = time.perf_counter()
        wall = t2 - t0
        n_events = len(sim.events) if nonlinear else events
        print(f'| {name} | {sim.track.M} | {sim.track.grid.n} | {n_events} '
              f'| {len(res.restarts) + 1} | {t1 - t0:.2f} | {t2 - t1:.2f} | {res.t[-1]:.3f} '
              f'| {res.t[-1] / wall:.3f} | {np.trapezoid(sim.w_pl, sim.track.x):.3e} |',
              flush=True)
    profile(CASES[-1][0], case_params(CASES[-1][1], True))
    print('\n## Trains (the stepping solver; trains.md)')
    trains()
    print('\n## The node fed in real time')
    node([])
    for steps in (4, 2):         # the car at the node's 4 steps a sample, and at 2 (trains.md)
        node(['--passages', '3', '--train', 'config/train_car.yaml',
              '--set', f'numerics.substeps={steps}'])
    # the passenger train at the node's 4 steps and at 2, and at 2 without recordings
    for steps, record in ((4, ['mcap', 'rerun']), (2, ['mcap', 'rerun']), (2, [])):
        node(['--passages', '1', '--train', 'config/train_passenger.yaml',
              '--set', f'numerics.substeps={steps}', '--record', *record])


def profile(name, params):
    """Where the time of one run goes, from cProfile's cumulative times."""
    profiler = cProfile.Profile()
    t0 = time.perf_counter()
    profiler.enable()
    Simulation(params).run()
    profiler.disable()
    total = time.perf_counter() - t0
    cumulative = {}
    for (path, _, function), row in pstats.Stats(profiler).stats.items():
        key = (path.rsplit('/', 1)[-1], function)
        cumulative[key] = cumulative.get(key, 0.0) + row[3]
    print(f'\n{name}, under cProfile ({total:.2f} s, set-up included):\n')
    print('| part | time [s] |')
    print('| --- | ---: |')
    counted = 0.0
    for part, plus, minus in PARTS:
        seconds = (sum(cumulative.get(f, 0.0) for f in plus)
                   - sum(cumulative.get(f, 0.0) for f in minus))
        counted += seconds
        print(f'| {part} | {seconds:.2f} |')
    print(f'| the rest (set-up, event scan, switching, bookkeeping) | {total - counted:.2f} |')


class Tee:
    """Standard output, copied into a list of lines (for docs/benchmarks.md)."""

    def __init__(self, out):
        self.out, self.text = out, []

    def write(self, text):
        self.text.append(text)
        return self.out.write(text)

    def flush(self):
        self.out.flush()


PAGE = Path(__file__).resolve().parents[1] / 'docs' / 'benchmarks.md'
HEADER = """# Benchmarks

Written by `make bench` (benchmarks/run.py) on {date}, on {machine}: every table below is
that run's output; ratios between rows of one table come from the same process. Method and
cost model: performance.md; the trains' table: trains.md.

"""


if __name__ == '__main__':
    tee = sys.stdout = Tee(sys.stdout)
    try:
        main()
    finally:
        sys.stdout = tee.out
        machine = f'{os.cpu_count()} cores, Python {sys.version.split()[0]}'
        PAGE.write_text(HEADER.format(date=time.strftime('%Y-%m-%d'), machine=machine)
                        + ''.join(tee.text))
