"""The node's passages without ROS: the Follower fed a single axle's odometry, by method.

Run with ``python benchmarks/follower.py [--passages 4]`` (about a minute). The case is the
node's (config/track_response.yaml: Fig. 8 at dx 0.04 m, 1000 Hz), fed one sample a
millisecond from 10 m before the domain to its end as the node takes them (BLAS on one
thread, as in the node), passage after passage over the foundation each leaves. Per method
and step it prints the set-up (the first solver built), each passage's busy time and its
worst 20 ms slice, and the A_pl after the last passage. Simulated time a passage: its
``numerics.tail`` past x = L plus the 10 m lead.
"""
import argparse
import time

from transrad_ros.config import load_params, shipped_config
from transrad_ros.core.solvers.threads import one_blas_thread
from transrad_ros.passage import Follower, Sample

RUNS = [('superposition', 1), ('stepping', 16), ('stepping', 4)]
LEAD = 10.0         # [m] before x = 0 where each train is first seen
PERIOD = 1e-3       # [s] between odometry samples


def passages(method: str, substeps: int, count: int) -> tuple[float, list, float, float]:
    """Return (set-up, [(busy, worst slice) a passage], A_pl [m^2], simulated time a passage).

    Times in seconds.
    """
    params = load_params(shipped_config('track_response.yaml'), [
        f'numerics.method={method}', f'numerics.substeps={substeps}'])
    start = time.perf_counter()
    follower = Follower(params, 0.02, stride=5)
    setup = time.perf_counter() - start
    v, end = params.velocity(), params.domain.L + params.numerics.tail + 1.0
    t, out = 0.0, []
    for train in range(1, count + 1):
        x, busy, worst = -LEAD, 0.0, 0.0
        while x < end:
            begun = time.perf_counter()
            stream = follower.follow(Sample(t, x, v, train, -LEAD))
            while True:
                sliced = time.perf_counter()
                try:
                    next(stream)
                except StopIteration:
                    break
                worst = max(worst, time.perf_counter() - sliced)
            busy += time.perf_counter() - begun
            t, x = t + PERIOD, x + v * PERIOD
        out.append((busy, worst))
    return setup, out, float(follower.w_pl.sum() * params.domain.dx), (end + LEAD) / v


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--passages', type=int, default=4)
    args = ap.parse_args()
    print('\n| method, steps a sample | set-up [s] | simulated a passage [s] | busy a passage '
          '[s] (worst slice [ms]) | A_pl after them [m^2] |')
    print('| --- | ---: | ---: | --- | ---: |')
    with one_blas_thread():
        for method, substeps in RUNS:
            setup, runs, area, simulated = passages(method, substeps, args.passages)
            busy = ', '.join(f'{b:.3f} ({1e3 * w:.0f})' for b, w in runs)
            print(f'| {method}, {substeps} | {setup:.1f} | {simulated:.3f} | {busy} '
                  f'| {area:.5e} |', flush=True)


if __name__ == '__main__':
    main()
