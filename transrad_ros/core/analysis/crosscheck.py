"""The sequential method's own error, estimated against the stepping solver on its grid.

The sequential method (the paper's restarts) is short of the converged A_pl by 6-50 % at
resolutions where the other methods are within 0.5 % (docs/convergence.md); its error is not
visible in its own output. The stepping solver solves the same discrete model at a cost of
seconds, so its A_pl on the same track is an estimate of the sequential run's error: their
difference. ``LIMIT`` is where a run is told so.
"""
from __future__ import annotations

from ..linear.track import Track
from ..model.law import Foundation
from ..model.params import Params, with_overrides
from ..solvers.stepping import Stepping

LIMIT = 0.01                # relative difference in A_pl above which a run is warned


def sequential_error(params: Params, track: Track, A_pl: float,
                     foundation: Foundation | None = None) -> tuple[float, float]:
    """Return (A_pl by stepping [m^2], the sequential A_pl's relative difference from it).

    ``A_pl`` is the sequential run's over ``track`` from ``foundation`` (None: virgin).
    """
    same = {'method': 'stepping', 'substeps': 0, 'load': params.load_model()}
    sim = Stepping(with_overrides(params, numerics=same), track=track, foundation=foundation)
    sim.run()
    reference = float(sim.w_pl.sum() * track.dx)
    if reference == 0.0:
        return reference, 0.0 if A_pl == 0.0 else float('inf')
    return reference, A_pl / reference - 1.0


def warning(params: Params, error: float) -> str:
    """Return the one line a run over LIMIT gets: the difference, the resolution, what to set."""
    return (f'A_pl by numerics.method=sequential is {100 * error:+.1f} % from the stepping '
            f"solver's on this grid (domain.dx {params.domain.dx:g} m, numerics.f_max "
            f'{params.band_limit():g} Hz): raise numerics.f_max (its restarts lose less at '
            'a higher band limit) or use numerics.method=auto')
