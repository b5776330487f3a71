"""The numerical core and the passage state machine import with ROS, MCAP and Rerun unavailable."""
from pathlib import Path
import subprocess
import sys

BLOCK = '''
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'mcap', 'mcap_ros2', 'rerun', 'rosbags'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
import pkgutil, importlib, transrad_ros.core as core
for m in pkgutil.iter_modules(core.__path__):
    importlib.import_module('transrad_ros.core.' + m.name)
importlib.import_module('transrad_ros.passage')
print('ok')
'''


def test_core_imports_without_ros_mcap_rerun():
    out = subprocess.run([sys.executable, '-c', BLOCK], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])   # the checkout's package
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'
