"""The sequential method's cost and error, foretold and estimated by the stepping solver.

The sequential method (the paper's restarts) is short of the converged A_pl by 6-50 % at
resolutions where the other methods are within 0.5 % (docs/convergence.md); its error is not
visible in its own output, and its cost (the whole domain solved again at every event) not
before it has run. The stepping solver solves the same discrete model at a cost of seconds,
so its run on the same track tells both before the sequential run starts: its events are the
restarts to come (:func:`foresight`), and its A_pl the reference whose difference estimates
the sequential run's error (:func:`relative_error`). ``LIMIT`` is where a run is told its
error, ``FORESIGHT_S`` where it is told its cost.
"""
from __future__ import annotations

from ..linear.track import Track
from ..model.law import Foundation
from ..model.params import Params, with_overrides
from ..solvers.stepping import Stepping

LIMIT = 0.01                # relative difference in A_pl above which a run is warned
FORESIGHT_S = 60.0          # [s] foreseen sequential run time above which a run is told


def applies(params: Params) -> bool:
    """Whether a run of ``params`` is cross-checked: the sequential method, yielding."""
    return params.numerics.method == 'sequential' and params.foundation.plastic


def reference(params: Params, track: Track, foundation: Foundation | None = None) -> Stepping:
    """Return the stepping solver's passage of the case over ``track``, run to its end.

    The sequential run's grid and load model (``numerics.load``), the stepping solver's own
    step; ``foundation`` the state the passage starts from (None: virgin).
    """
    same = {'method': 'stepping', 'substeps': 0, 'load': params.load_model()}
    sim = Stepping(with_overrides(params, numerics=same), track=track, foundation=foundation)
    sim.run()
    return sim


def plastic_area(sim) -> float:
    """A_pl [m^2] of a finished passage, by the rectangle rule of the nodes."""
    return float(sim.w_pl.sum() * sim.track.dx)


def relative_error(A_pl: float, A_ref: float) -> float:
    """Return the sequential run's relative difference from the stepping solver's A_pl."""
    if A_ref == 0.0:
        return 0.0 if A_pl == 0.0 else float('inf')
    return A_pl / A_ref - 1.0


def foreseen_seconds(ref: Stepping, interval_s: float) -> float:
    """Return the sequential run's time foreseen [s]: an interval solved again per event.

    ``ref`` the stepping solver's passage over the same track and foundation
    (:func:`reference`), ``interval_s`` [s] what the sequential run's first interval took.
    An estimate, not a bound: the sequential method restarts at fewer events than the
    stepping solver steps through (79 against 112 for Fig. 8 at dx 0.1 m), and each restart
    also samples its interval and rebuilds the boundary forcing. Measured for Fig. 8: 8.2 s
    foreseen against 9.6 s run (dx 0.1 m, 500 Hz), 42 against 62 s and 92 against 90 s (dx
    0.04 m, 1000 and 2000 Hz).
    """
    return len(ref.events) * interval_s


def foresight(params: Params, ref: Stepping, interval_s: float) -> str:
    """Return the one line a run foreseen over FORESIGHT_S gets: its cost and the way out."""
    minutes = foreseen_seconds(ref, interval_s) / 60.0
    return (f'numerics.method=sequential solves the whole domain again at every event: the '
            f'stepping solver meets {len(ref.events)} on this grid (domain.dx '
            f'{params.domain.dx:g} m, numerics.f_max {params.band_limit():g} Hz), at '
            f'{interval_s:.2f} s an interval here: about {minutes:.0f} min; '
            f'numerics.method=auto gives A_pl = {plastic_area(ref):.4e} m^2 in seconds')


def warning(params: Params, error: float) -> str:
    """Return the one line a run over LIMIT gets: the difference, the resolution, what to set."""
    return (f'A_pl by numerics.method=sequential is {100 * error:+.1f} % from the stepping '
            f"solver's on this grid (domain.dx {params.domain.dx:g} m, numerics.f_max "
            f'{params.band_limit():g} Hz): raise numerics.f_max (its restarts lose less at '
            'a higher band limit) or use numerics.method=auto')
