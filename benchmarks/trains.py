"""The train table: cost and A_pl against the number of axles, the stepping solver.

Each row runs in a process of its own, so that its peak memory is its own: Fig. 8's track
(config/soft_to_stiff.yaml, dx 0.04 m, 1000 Hz) under 1, 2, 4, 16 and 32 axles (a single
axle, a bogie, a car, 4 and 8 cars of config/train_car.yaml's axles, 24.5 m a car), u_el
from each train's own steady state (foundation.q_reference: train), solved by
``numerics.method=stepping`` at 16 steps per output step; the single axle and the car also by
superposition, for the ratio (the car by superposition takes 8.4 GB, the passenger train
is refused: trains.md). 8 cars run on a 150 m domain (transition 15 m from its end): on
50 m they yield the whole soft side, to x = 0. Then ``PASSAGES`` passages of the car over one
track, each over the foundation the last one left. Called by ``benchmarks/run.py``
(``make bench``); ``python benchmarks/trains.py`` prints it alone.
"""
import json
import subprocess
import sys
import time

import numpy as np

CAR = [0.0, 2.5, 17.5, 20.0]
AXLES = {1: [0.0], 2: [0.0, 2.5], 4: CAR,
         16: [24.5 * c + d for c in range(4) for d in CAR],
         32: [24.5 * c + d for c in range(8) for d in CAR]}
STEPPING = ['numerics.method=stepping', 'numerics.substeps=16']
# 8 cars yield the whole soft side of the 50 m domain to x = 0 (PlasticAtBoundary): 150 m
LONG = ['domain.L=150.0', 'transition.x_tc=135.0']
ROWS = ([(n, STEPPING) for n in (1, 2, 4, 16)] + [(32, STEPPING + LONG)]
        + [(1, ['numerics.method=superposition'])])
PASSAGES = 5


def peak_memory() -> float:
    """Return this process's peak resident memory [GB], its VmHWM.

    (getrusage's maxrss outlives exec: a child of a big process would report its parent's.)
    """
    for line in open('/proc/self/status'):
        if line.startswith('VmHWM:'):
            return int(line.split()[1]) * 1024 / 1e9
    return float('nan')


def one(axles: int, sets: list) -> dict:
    """Set up and run one passage in this process; return its figures."""
    from transrad_ros.config import load_params, shipped_config
    from transrad_ros.core.linear.track import Track
    from transrad_ros.core.solvers.factory import make_solver
    params = load_params(shipped_config('soft_to_stiff.yaml'),
                         [f'train.axle_offsets={AXLES[axles]}', *sets])
    t0 = time.perf_counter()
    track = Track(params)
    sim = make_solver(params, track=track)
    t1 = time.perf_counter()
    result = sim.run()
    t2 = time.perf_counter()
    zone = getattr(sim, 'zone_nodes', None)
    return {'setup': t1 - t0, 'run': t2 - t1, 'duration': float(result.t[-1]),
            'events': len(result.events), 'A_pl': float(sim.w_pl.sum() * track.dx),
            'yielded': int(np.count_nonzero(sim.w_pl)), 'Y': None if zone is None else len(zone),
            'memory': peak_memory()}


def passages() -> list:
    """PASSAGES passages of the car over one track (stepping): seconds and A_pl each."""
    from transrad_ros.config import load_params, shipped_config
    from transrad_ros.core.linear.track import Track
    from transrad_ros.core.solvers.factory import make_solver
    params = load_params(shipped_config('train_car.yaml'))
    track, out, sim = Track(params), [], None
    for _ in range(PASSAGES):
        t0 = time.perf_counter()
        sim = make_solver(params, track=track, foundation=None if sim is None else sim.foundation,
                          kept=None if sim is None else sim.kept)
        sim.run()
        out.append((time.perf_counter() - t0, float(sim.w_pl.sum() * track.dx)))
    return out


def trains():
    """Print the train table, each row from a process of its own, and the car's passages."""
    from transrad_ros.config import load_params, shipped_config
    print('\n| axles | method | set-up [s] | run [s] | real-time factor | events '
          '| peak memory [GB] | yielded nodes | A_pl [m^2] |')
    print('| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for axles, sets in ROWS:
        done = subprocess.run([sys.executable, __file__, str(axles), json.dumps(sets)],
                              capture_output=True, text=True)
        method = sets[0].split('=')[1] + (', L 150 m' if LONG[0] in sets else '')
        if done.returncode:
            reason = (done.stderr.strip().splitlines() or ['failed'])[-1]
            print(f'| {axles} | {method} | {reason} |||||||', flush=True)
            continue
        r = json.loads(done.stdout.strip().splitlines()[-1])
        print(f"| {axles} | {method} | {r['setup']:.1f} | {r['run']:.1f} "
              f"| {r['duration'] / r['run']:.3f} | {r['events']} | {r['memory']:.2f} "
              f"| {r['yielded']} | {r['A_pl']:.4e} |", flush=True)
    walls, dx = passages(), load_params(shipped_config('train_car.yaml')).domain.dx
    print(f'\nThe car (config/train_car.yaml, dx {dx:g} m), {PASSAGES} passages over one track: '
          + ', '.join(f'{t:.1f} s' for t, _ in walls) + '; A_pl '
          + ', '.join(f'{a:.4e}' for _, a in walls) + ' m^2', flush=True)


if __name__ == '__main__':
    if len(sys.argv) == 3:
        print(json.dumps(one(int(sys.argv[1]), json.loads(sys.argv[2]))))
    else:
        trains()
