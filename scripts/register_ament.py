"""Register the pip-installed transrad_ros in the ament index of a prefix (the venv's).

    python scripts/register_ament.py [--prefix PREFIX]

``pip install -e`` installs neither the data files nor the executables where ament looks,
so ``launch_ros`` (and ``ros2 launch``, ``ros2 run``) cannot find the package. This does
what ``colcon build --symlink-install`` would for an ament_python package, in PREFIX
(default: this interpreter's ``sys.prefix``):

- ``share/ament_index/resource_index/packages/transrad_ros``, the package's marker;
- ``share/transrad_ros/{package.xml,config,launch}``, links to the checkout's, so that the
  share directory follows it as the editable install does;
- ``lib/transrad_ros/<name>``, an executable for each of the package's console scripts,
  run by this interpreter (where ``launch_ros`` looks for a package's executables).

A package in PREFIX is found with PREFIX on ``AMENT_PREFIX_PATH``. Running it again
replaces what it made before.
"""
import argparse
from importlib.metadata import distribution
import os
from pathlib import Path
import shutil
import sys

PACKAGE = 'transrad_ros'
CHECKOUT = Path(__file__).resolve().parents[1]
SHARED = ('package.xml', 'config', 'launch')


def _replace(path: Path) -> None:
    """Remove what is at path (a link, a file or a folder), if anything."""
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path)


def executables(package: str = PACKAGE) -> dict:
    """Return {name: 'module:function'} of the installed distribution's console scripts."""
    return {ep.name: ep.value for ep in distribution(package).entry_points
            if ep.group == 'console_scripts'}


def register(prefix: Path, python: str = sys.executable) -> list:
    """Register the package in prefix's ament index; return the paths made.

    Parameters
    ----------
    prefix : Path
        The install prefix whose ``share`` and ``lib`` receive the package.
    python : str
        The interpreter that runs the executables (it must import transrad_ros).

    Returns
    -------
    list of Path
    """
    made = []
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    marker.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(CHECKOUT / 'resource' / PACKAGE, marker)
    made.append(marker)
    share = prefix / 'share' / PACKAGE
    share.mkdir(parents=True, exist_ok=True)
    for name in SHARED:
        _replace(share / name)
        (share / name).symlink_to(CHECKOUT / name)
        made.append(share / name)
    lib = prefix / 'lib' / PACKAGE
    lib.mkdir(parents=True, exist_ok=True)
    for name, target in sorted(executables().items()):
        module, _, function = target.partition(':')
        path = lib / name
        _replace(path)
        path.write_text(f'#!{python}\nimport sys\n\nfrom {module} import {function}\n\n'
                        f'if __name__ == "__main__":\n    sys.exit({function}())\n')
        path.chmod(0o755)
        made.append(path)
    return made


def main(argv=None) -> int:
    """Register the package; print where; exit status 0."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    parser.add_argument('--prefix', type=Path, default=Path(sys.prefix),
                        help='install prefix (default: %(default)s)')
    args = parser.parse_args(argv)
    made = register(args.prefix.resolve())
    print(f'{PACKAGE} registered in the ament index of {args.prefix} ({len(made)} paths); '
          f'launch with AMENT_PREFIX_PATH={args.prefix}{os.pathsep}...')
    return 0


if __name__ == '__main__':
    sys.exit(main())
