"""Helpers shared by tests that call command-line tools."""
from pathlib import Path
import shutil
import sys

import pytest

#: The shipped configs of the checkout under test, wherever the tests run from.
CONFIG = Path(__file__).resolve().parents[1] / 'config'


def cli(name):
    """Find a command-line tool of the venv running the tests, else on PATH."""
    path = Path(sys.executable).parent / name
    found = str(path) if path.exists() else shutil.which(name)
    if found is None:
        pytest.skip(f'{name} is not installed')
    return found


#: The resolution the shipped cases (config/soft_to_stiff.yaml, stiff_to_soft.yaml, the train
#: presets) had until issue 13 moved them to dx 0.04 m, 1000 Hz: the values the tests assert
#: of these cases were measured here. Put first in a list of --set values: later ones win.
MEASURED = ['domain.dx=0.1', 'numerics.f_max=2000.0']
