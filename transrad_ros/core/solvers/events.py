"""What every solver reports: nonlinear events and the refusals a passage can end in."""
from __future__ import annotations

from dataclasses import dataclass
import os

import numpy as np

from ..model import law

EDGE_NODES = 10         # plastic behaviour this close to an end invalidates the boundaries


class PlasticAtBoundary(RuntimeError):
    """The foundation yielded next to a boundary, where it is assumed linear."""


class NumericalInstability(RuntimeError):
    """A restart made the solution jump at an end: the run feeds energy in with no source."""


@dataclass
class Event:
    """A nonlinear event: at time t [s] the nodes switched branch (from -> to, 'A'..'S')."""

    t: float
    nodes: list
    changes: list

    @property
    def moves(self) -> str:
        """The changes as text: ``node:from->to`` each, comma separated."""
        return ', '.join(f'{n}:{law.NAMES[a]}->{law.NAMES[b]}' for n, a, b in self.changes)

    def __str__(self):
        return f't={self.t:.6f} s {self.moves}'


class ZoneExceeded(RuntimeError):
    """A node outside the candidate set came close to yielding where Y cannot grow.

    After a change of speed, or when Y kept growing (``REGROWTH``).
    """


class ZoneTooLarge(MemoryError):
    """The candidate set's Green's functions would not fit in this machine's memory."""


def machine_memory() -> int:
    """Return this machine's physical memory [bytes], which the memory refusals measure."""
    return os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES')


def yielded_at_boundary(x, L: float) -> PlasticAtBoundary:
    """Return the refusal of a foundation yielded at ``x`` [m], within EDGE_NODES of an end.

    Its one line names the ways out: a longer domain or the transition elsewhere, where the
    yielding is the transition's transient; a higher elastic limit, where it runs on with
    the train (a car over Fig. 8's track reversed yields all the soft side at q 1.1, by
    Newmark too: no length ends it).
    """
    x = np.asarray(x, dtype=float)
    return PlasticAtBoundary(
        f'the foundation yielded at x = {x.min():.2f}..{x.max():.2f} m, within {EDGE_NODES} '
        f'nodes of a boundary of [0, {L:g}] m, where the non-reflective boundaries assume a '
        'linear foundation: lengthen domain.L or move transition.x_tc; where the yielding '
        'runs on with the train, no length ends it: raise foundation.q')
