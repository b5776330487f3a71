"""What passages over one track share, held by their caller and passed from one to the next.

A passage of the superposition or stepping solver sets up what depends on the track and the
case alone: the elastic track's Green's functions (:class:`~.green.Green`, independent of the
speed), the case's elastic run (:class:`~.elastic.ElasticRun`, per speed) and, for a
later passage over a deformed foundation, the candidate set the last one grew to. A
:class:`Kept` holds them for one track. The caller that runs several passages over the
track (a study, the node's passage machine) passes one Kept to each; a passage given none
makes its own, so that it depends on no earlier passage. The Track holds none of it.
"""
from __future__ import annotations

import numpy as np

from ..linear.track import Track
from ..model.params import Params
from .elastic import ElasticResponse, ElasticRun, all_elastic
from .green import Green

SPEEDS_KEPT = 2             # elastic runs kept (cases differing in the speed), the latest


def kept_for(params: Params, track: Track | None, kept: Kept | None) -> Kept:
    """Return the Kept of a passage given ``track`` and ``kept`` (either may be None).

    ``kept`` if given (refused for another track); else a new one for ``track``, or for a
    Track made from params if that is None too.
    """
    if kept is None:
        return Kept(track or Track(params))
    kept.check(track or kept.track)
    return kept


class Kept:
    """The shared set-up of the passages over one track (module doc).

    Parameters
    ----------
    track : Track
        The track every passage given this Kept runs on.

    Attributes
    ----------
    track : Track
        As given.
    nodes : numpy.ndarray
        The candidate set Y of the last zone made with this Kept, grown ones included (int,
        empty before any).
    runs : dict
        The elastic runs by case, at most ``SPEEDS_KEPT``, the latest last.
    """

    def __init__(self, track: Track):
        self.track = track
        self.nodes = np.zeros(0, dtype=int)
        self.runs: dict[str, ElasticRun] = {}
        self._green: Green | None = None

    def check(self, track: Track) -> None:
        """Refuse a passage over another track than this Kept's."""
        if track is not self.track:
            raise ValueError('a Kept serves the passages over the track it was made for')

    def green(self) -> Green:
        """Return the track's Green's functions, made at the first call."""
        if self._green is None:
            self._green = Green(self.track)
        return self._green

    def elastic(self, params: Params) -> ElasticResponse:
        """Return a new elastic response of the case (params), its first interval shared.

        The run (its first interval, one FFT of the passage's samples) is solved once per
        case, for the last ``SPEEDS_KEPT`` cases.
        """
        key = repr(all_elastic(params))
        if key not in self.runs:
            self.runs[key] = ElasticRun.solve(params, self.track)
            while len(self.runs) > SPEEDS_KEPT:
                self.runs.pop(next(iter(self.runs)))
        return ElasticResponse(self.runs[key])
