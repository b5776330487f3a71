"""The checks of ament_flake8 and ament_pep257, as a ROS package's tests run them.

flake8 with the package's setup.cfg (99 columns); pydocstyle with ament_pep257's default
ignore list (missing docstrings and the two mutually exclusive layout rules).
"""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ['transrad_ros', 'tests', 'benchmarks', 'launch', 'scripts', 'setup.py']
PEP257_IGNORE = 'D100,D101,D102,D103,D104,D105,D106,D107,D203,D212,D404'


def check(*args):
    done = subprocess.run([sys.executable, '-m', *args, *SOURCES], cwd=ROOT,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_flake8():
    check('flake8')


def test_pep257():
    check('pydocstyle', '--convention=pep257', f'--add-ignore={PEP257_IGNORE}')
