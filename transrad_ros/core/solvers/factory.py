"""The solver of a passage, as ``numerics.method`` names it.

Every method solves the same discrete model under one contract (:class:`~.contract.Solver`):
'sequential' restarts a Laplace interval of the whole domain at every event
(:class:`~.sequential.Simulation`, the paper's); 'superposition' steps the yielding nodes'
corrections on the elastic track's Green's functions (:class:`~.superposition.Superposition`);
'stepping' steps a correction field on the grid in time (:class:`~.stepping.Stepping`), at
a cost that does not grow with the train. 'auto' is stepping, for a single axle as for a
train: it set up and ran Fig. 8 in 0.6 s against superposition's 7 s, and streams a later
passage faster (docs/performance.md). A linear track needs none of them: it is the one
elastic interval, and the sequential object is returned.
"""
from __future__ import annotations

from ..model import law
from ..model.params import ParameterError, Params
from .events import NumericalInstability, PlasticAtBoundary, ZoneExceeded
from .kept import Kept, kept_for
from .sequential import Simulation
from .stepping import Stepping
from .superposition import Superposition
from ..linear.track import Track

__all__ = ['NumericalInstability', 'PlasticAtBoundary', 'ZoneExceeded', 'make_solver']


def make_solver(params: Params, track: Track | None = None,
                foundation: law.Foundation | None = None, restarts: bool = False,
                kept: Kept | None = None):
    """Return a passage of the load over ``track`` (from params if None) and ``foundation``.

    ``restarts=True`` asks for forced restarts (artificial events, Sect. 4.1), which only
    the sequential method has: refused for 'superposition' on a plastic foundation.
    ``kept`` is what the passages over ``track`` share (:class:`~.kept.Kept`, the solver's
    ``kept`` after a passage: pass it to the next one over the track; its track taken if
    ``track`` is None); None: the passage shares nothing with earlier ones. The sequential
    solver keeps nothing (its ``kept`` is None).
    """
    if kept is not None:
        track = kept_for(params, track, kept).track
    method = params.numerics.method
    if method == 'auto':
        method = 'stepping'
    if method == 'sequential' or not params.foundation.plastic:
        return Simulation(params, track=track, foundation=foundation)
    if restarts:
        raise ParameterError('artificial events on a plastic foundation need '
                             f'numerics.method = sequential, got {method!r}')
    if method == 'stepping':
        return Stepping(params, track=track, foundation=foundation, kept=kept)
    return Superposition(params, track=track, foundation=foundation, kept=kept)
