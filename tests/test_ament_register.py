"""scripts/register_ament.py puts the pip-installed package where ament looks for it."""
import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / 'scripts' / 'register_ament.py'


def test_a_registered_prefix_serves_the_share_directory_and_the_executables(tmp_path):
    """ament_index_python finds the package in the prefix; its executables and files are there.

    Twice, as a second ``make`` would: the second run replaces the first's.
    """
    pytest.importorskip('ament_index_python')
    for _ in range(2):
        done = subprocess.run([sys.executable, str(SCRIPT), '--prefix', str(tmp_path)],
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
    env = dict(os.environ, AMENT_PREFIX_PATH=str(tmp_path), ROS_LOG_DIR=str(tmp_path / 'log'))
    found = subprocess.run(
        [sys.executable, '-c', 'from ament_index_python.packages import get_package_prefix, '
         'get_package_share_directory as share; '
         'print(get_package_prefix("transrad_ros")); print(share("transrad_ros"))'],
        env=env, capture_output=True, text=True, timeout=60)
    assert found.stdout.split() == [str(tmp_path), str(tmp_path / 'share' / 'transrad_ros')], (
        found.stderr)
    share = tmp_path / 'share' / 'transrad_ros'
    for name in ('package.xml', 'launch/track_response.launch.py',
                 'config/track_response.yaml', 'config/track_response.rviz'):
        assert (share / name).read_bytes() == (REPO / name).read_bytes(), name
    lib = tmp_path / 'lib' / 'transrad_ros'
    assert {p.name for p in lib.iterdir()} >= {'track_response', 'train_simulator'}
    usage = subprocess.run([str(lib / 'train_simulator'), '--help'], env=env,
                           capture_output=True, text=True, timeout=60)
    assert usage.returncode == 0, usage.stderr
    assert usage.stdout.startswith('usage: ros2 run transrad_ros train_simulator')
