"""``colcon build`` installs the package where ``ros2 run`` and the ament index look."""
import os
from pathlib import Path
import subprocess
import sys

import pytest
from tools import cli

pytestmark = pytest.mark.slow     # colcon builds: make test runs them, -m 'not slow' not

REPO = Path(__file__).resolve().parents[1]


def test_colcon_build_installs_the_executables(tmp_path):
    result = subprocess.run(
        [cli('colcon'), '--log-base', str(tmp_path / 'log'), 'build',
         '--base-paths', str(REPO), '--build-base', str(tmp_path / 'build'),
         '--install-base', str(tmp_path / 'install')],
        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    prefix = tmp_path / 'install' / 'transrad_ros'
    for name in ('track_response', 'train_simulator', 'transrad-replay'):
        assert os.access(prefix / 'lib' / 'transrad_ros' / name, os.X_OK), name
    share = prefix / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'transrad_ros').is_file()
    assert (share / 'transrad_ros' / 'package.xml').is_file()
    assert (share / 'transrad_ros' / 'config' / 'track_response.yaml').is_file()

    site = next(prefix.glob('lib/python*/site-packages'))
    assert (site / 'transrad_ros' / 'nodes' / 'track_response.py').is_file()

    # the executables start unsourced with the two variables setup.bash would set (in this
    # venv the editable install's import hook still serves the package from the checkout)
    env = dict(os.environ, AMENT_PREFIX_PATH=f'{prefix}{os.pathsep}{sys.prefix}',
               PYTHONPATH=str(site), ROS_LOG_DIR=str(tmp_path / 'ros_log'))
    refused = subprocess.run([str(prefix / 'lib' / 'transrad_ros' / 'train_simulator'),
                              '--ros-args', '-p', 'time_scale:=0.0'],
                             env=env, capture_output=True, text=True, timeout=60)
    assert refused.returncode == 1 and 'time_scale' in refused.stderr, refused.stderr
    usage = subprocess.run([str(prefix / 'lib' / 'transrad_ros' / 'transrad-replay'), '--help'],
                           env=env, capture_output=True, text=True, timeout=60)
    assert usage.returncode == 0 and 'RUN' in usage.stdout.upper(), usage.stderr


def test_colcon_test_runs_the_suite_and_installed_commands_find_their_config(tmp_path):
    base = ['--log-base', str(tmp_path / 'log')]
    paths = ['--base-paths', str(REPO), '--build-base', str(tmp_path / 'build'),
             '--install-base', str(tmp_path / 'install')]
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path / 'ros_log'))
    for verb in (['build'], ['test', '--pytest-args', '-k', 'test_every_parameter_is_described']):
        result = subprocess.run([cli('colcon'), *base, *verb, *paths], cwd=tmp_path, env=env,
                                capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stdout + result.stderr
    result = subprocess.run([cli('colcon'), 'test-result', '--test-result-base',
                             str(tmp_path / 'build'), '--all'], cwd=tmp_path,
                            capture_output=True, text=True, timeout=60)
    assert 'Summary: 1 test, 0 errors, 0 failures, 0 skipped' in result.stdout, result.stdout
    prefix = tmp_path / 'install' / 'transrad_ros'
    share = prefix / 'share' / 'transrad_ros'
    assert (share / 'launch' / 'track_response.launch.py').is_file()
    site = next(prefix.glob('lib/python*/site-packages'))
    found = subprocess.run(
        [sys.executable, '-c', 'from transrad_ros.config import shipped_config; '
         'print(shipped_config("fig7.yaml"))'], cwd=tmp_path, capture_output=True, text=True,
        env=dict(env, AMENT_PREFIX_PATH=f'{prefix}{os.pathsep}{sys.prefix}', PYTHONPATH=str(site)),
        timeout=60)
    assert found.stdout.strip() == str(share / 'config' / 'fig7.yaml'), found.stderr
