"""Reading cases from YAML: plain groups, or a ROS 2 parameters file (``ros__parameters``)."""
from __future__ import annotations

from pathlib import Path
import sys

import yaml

from .core.model.describe import PARAMETERS
from .core.model.params import ParameterError, Params, from_flat, from_nested, to_flat

PACKAGE = 'transrad_ros'


def shipped_config(name: str) -> Path:
    """Return the path of a config file shipped with the package, by name (``fig7.yaml``).

    Looked up in the package's share directory through the ament index (a colcon install),
    then in the source checkout the package is imported from, then under the Python
    prefix (a plain pip install puts ``share/transrad_ros`` there).

    Raises
    ------
    FileNotFoundError
        Naming the places looked in.
    """
    places = []
    try:
        from ament_index_python.packages import get_package_share_directory
        places.append(Path(get_package_share_directory(PACKAGE)) / 'config')
    except (ImportError, LookupError, OSError):   # no ament index, or the package not in it
        pass
    places += [Path(__file__).resolve().parents[1] / 'config',
               Path(sys.prefix) / 'share' / PACKAGE / 'config']
    for place in places:
        if (place / name).is_file():
            return place / name
    raise FileNotFoundError(f'{name} is in none of {[str(p) for p in places]}')


def parameter_help() -> str:
    """Return the case's parameters for ``--help``: name, default, unit, meaning, range."""
    defaults = to_flat(Params())
    lines = ['parameters of a case (YAML groups, or --set NAME=VALUE):']
    for name, spec in PARAMETERS.items():
        unit = f' [{spec.unit}]' if spec.unit else ''
        lines.append(f'  {name} = {defaults[name]!r}{unit}: {spec.description} '
                     f'({spec.constraint})')
    return '\n'.join(lines)


def parameter_table() -> str:
    """Return the case's parameters as the Markdown table of the README."""
    defaults = to_flat(Params())
    rows = ['| parameter | default | unit | meaning | allowed |',
            '| --- | --- | --- | --- | --- |']
    rows += [f'| `{name}` | `{defaults[name]!r}` | {spec.unit} | {spec.description} | '
             f'{spec.constraint} |' for name, spec in PARAMETERS.items()]
    return '\n'.join(rows)


def load_tree(path: str | Path) -> dict:
    """Parameter groups from a YAML file; a ``node: {ros__parameters: ...}`` file is unwrapped."""
    with open(path) as fh:
        tree = yaml.safe_load(fh) or {}
    if not isinstance(tree, dict):
        raise ParameterError(f'{path}: expected a mapping of parameter groups')
    for value in tree.values():
        if isinstance(value, dict) and 'ros__parameters' in value:
            return value['ros__parameters']
    return tree


def load_params(path: str | Path | None = None, overrides: list[str] = ()) -> Params:
    """Params from an optional YAML file plus ``name=value`` overrides (validated)."""
    params = from_nested(load_tree(path)) if path else Params().validate()
    flat = {}
    for item in overrides:
        if '=' not in item:
            raise ParameterError(f'override {item!r} must read name=value')
        name, value = item.split('=', 1)
        flat[name.strip()] = yaml.safe_load(value)
    return from_flat(flat, params) if flat else params
