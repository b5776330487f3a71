"""The guards still guard: every knockout of tests/knockouts.py fails its tests.

A knockout patches the code it switches off; when the code moves on, a patch can go stale
(failing its guards on an error of its own) or its guard can stop depending on the
mechanism. Both went unnoticed here once (docs/validation.md), which this run catches.
"""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_every_knockout_fails_its_guards():
    run = subprocess.run([sys.executable, str(ROOT / 'tests' / 'knockouts.py')], cwd=ROOT,
                         capture_output=True, text=True, timeout=1200)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.count(": fails\n") >= 18
