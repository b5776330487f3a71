"""The layers import one way: ROS, MCAP and Rerun stay out of the core, and inside the core
model <- linear <- solvers <- analysis, with the references beside the solvers."""
import ast
from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / 'transrad_ros' / 'core'
BLOCK = '''
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'mcap', 'mcap_ros2', 'rerun', 'rosbags'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
import pkgutil, importlib, transrad_ros.core as core
for info in pkgutil.walk_packages(core.__path__, 'transrad_ros.core.'):
    importlib.import_module(info.name)
importlib.import_module('transrad_ros.passage')
print('ok')
'''
# what each subpackage of the core may import from (besides itself)
ALLOWED = {
    'model': set(),
    'linear': {'model'},
    'solvers': {'model', 'linear'},
    'reference': {'model', 'linear'},
    'analysis': {'model', 'linear', 'solvers'},
}


def test_core_imports_without_ros_mcap_rerun():
    out = subprocess.run([sys.executable, '-c', BLOCK], capture_output=True, text=True,
                         cwd=ROOT)   # the checkout's package
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'


def _imported_subpackages(path: Path) -> set:
    """The core's subpackages that a module of the core imports from."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 2 and node.module:
            found.add(node.module.split('.')[0])
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.startswith('transrad_ros'):
            parts = node.module.split('.')
            found.add(parts[2] if len(parts) > 2 and parts[1] == 'core' else parts[1])
    return found


def test_core_subpackages_import_one_way():
    assert {p.name for p in CORE.iterdir() if (p / '__init__.py').exists()} == set(ALLOWED)
    wrong = {f'{m.relative_to(CORE)} imports {sorted(bad)}'
             for pkg, allowed in ALLOWED.items() for m in (CORE / pkg).glob('*.py')
             if (bad := _imported_subpackages(m) - allowed - {pkg})}
    assert not wrong, wrong
