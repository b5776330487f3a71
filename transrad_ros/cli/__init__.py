"""Batch commands. :func:`refusing` gives each the same one-line refusals and exit codes."""
from __future__ import annotations

import sys
from typing import Callable

import yaml

from ..core.model.params import ParameterError
from ..core.solvers.events import (NumericalInstability, PlasticAtBoundary, ZoneExceeded,
                                   ZoneTooLarge)

# what a command refuses, and its exit code: a parameter, a file or YAML (2); yield at an end,
# outside the superposition's zone or too large for the memory, or a run that grows with no
# source (3)
REFUSALS = ((ParameterError, 2), (OSError, 2), (yaml.YAMLError, 2), (PlasticAtBoundary, 3),
            (ZoneExceeded, 3), (ZoneTooLarge, 3), (NumericalInstability, 3))


def refusing(prog: str, body: Callable[[], int]) -> int:
    """Run a command's body; print a refusal as one line ``prog: message`` on stderr.

    Parameters
    ----------
    prog : str
        The command's name, which leads the line.
    body : callable
        The command's work; returns its exit code.

    Returns
    -------
    int
        The body's exit code, or that of the refusal in :data:`REFUSALS` (2 or 3).
    """
    try:
        return body()
    except tuple(kind for kind, _ in REFUSALS) as exc:
        print(f'{prog}: {exc}', file=sys.stderr)
        return next(code for kind, code in REFUSALS if isinstance(exc, kind))
