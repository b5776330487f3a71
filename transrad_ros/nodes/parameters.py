"""The nodes' parameters: the case's dotted fields and each node's own settings.

Both nodes read the case from the same parameters, the core's dataclass fields under their
dotted names (``beam.EI``, ``load.speed``, ...), declared with ParameterDescriptors from
:data:`~transrad_ros.core.model.describe.PARAMETERS`.
"""
import math
import re
import sys

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter
import yaml

from transrad_ros.core.model.describe import PARAMETERS
from transrad_ros.core.model.params import ParameterError, Params, from_flat, to_flat

#: Parameters that rclpy declares on every node.
_BUILTIN = ('use_sim_time', 'start_type_description_service')


def _coerce(name, value, default):
    """Return a node setting as the type of its default; a parameters file may write 1 for 1.0."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    else:
        ok = isinstance(value, str)
    if not ok:
        raise ParameterError(f'{name} must be of type {type(default).__name__}, got {value!r}')
    return type(default)(value)


def command_line_parameters(args, node_name):
    """Return the ``-p name:=value`` arguments of a command line that apply to a node.

    rcl applies a ``-p`` like a ``/**`` section, which a node-specific section of a
    parameters file then overrides, whatever the order on the command line. Passed to the
    node as ``parameter_overrides``, these win over every parameters file, as a user expects.

    Parameters
    ----------
    args : list of str or None
        The command line (default sys.argv); only ``--ros-args`` sections are read.
    node_name : str
        The node's name, for ``-p node_name:name:=value``.

    Returns
    -------
    list of rclpy.parameter.Parameter
        Values parsed as YAML, as rcl parses them; a later one of a name wins.
    """
    found = {}
    inside = False
    tokens = iter(sys.argv if args is None else args)
    for token in tokens:
        if token in ('--ros-args', '--'):
            inside = token == '--ros-args'
        elif inside and token in ('-p', '--param'):
            name, _, text = next(tokens, '').partition(':=')
            target, _, name = name.rpartition(':')
            if name and target in ('', node_name):
                found[name] = Parameter(name, value=yaml.safe_load(text))
    return list(found.values())


def read_parameters(node, settings):
    """Declare the case and the node's settings, and check both.

    The node must be created with ``automatically_declare_parameters_from_overrides=True``:
    every name of the parameters file is then declared, so that a misspelt one is refused
    here instead of being silently ignored. Every parameter is then described and read-only
    (:func:`describe`).

    Parameters
    ----------
    node : rclpy.node.Node
        The node, straight after construction.
    settings : dict
        The node's own parameters: name -> :class:`transrad_ros.core.model.describe.Setting` (the
        default's type is enforced).

    Returns
    -------
    params : Params
        The validated case.
    values : dict
        The node's settings, coerced to the defaults' types.

    Raises
    ------
    ParameterError
        Naming the first unknown or invalid parameter.
    """
    defaults = {**to_flat(Params()), **{name: s.default for name, s in settings.items()}}
    for name, default in defaults.items():
        if not node.has_parameter(name):
            node.declare_parameter(name, default)
    declared = node.list_parameters([], 0).names
    unknown = sorted(name for name in declared if name not in defaults
                     and name not in _BUILTIN and not name.startswith('qos_overrides.'))
    if unknown:
        raise ParameterError(f'unknown parameter {unknown[0]!r}; known: {sorted(defaults)}')
    core = {name: node.get_parameter(name).value for name in to_flat(Params())}
    values = {name: _coerce(name, node.get_parameter(name).value, setting.default)
              for name, setting in settings.items()}
    case = from_flat(core)
    describe(node, {**PARAMETERS, **settings})
    return case, values


def describe(node, specs):
    """Give each parameter its descriptor, read-only: the case and settings are read once.

    ``ros2 param describe`` then shows the description with its unit and the allowed values,
    and ``ros2 param set`` is refused.

    Parameters
    ----------
    node : rclpy.node.Node
        The node, its parameters declared.
    specs : dict
        Name -> :class:`transrad_ros.core.model.describe.Spec`.
    """
    for name, spec in specs.items():
        unit = f' [{spec.unit}]' if spec.unit else ''
        kind = node.get_parameter(name).type_
        descriptor = ParameterDescriptor(type=kind.value, description=spec.description + unit,
                                         additional_constraints=spec.constraint,
                                         read_only=True)
        bounds = interval(spec.constraint)
        if bounds is not None and kind == Parameter.Type.DOUBLE:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=bounds[0], to_value=bounds[1], step=0.0)]
        elif bounds is not None and kind == Parameter.Type.INTEGER:
            low, high = (max(-INT_MAX, math.ceil(b)) if i == 0 else min(INT_MAX, math.floor(b))
                         for i, b in enumerate(bounds))
            descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
        try:
            node.set_descriptor(name, descriptor)
        except InvalidParameterValueException:      # rclpy checks the value against it
            raise ParameterError(f'{name} must be {spec.constraint}, got '
                                 f'{node.get_parameter(name).value!r}') from None


INT_MAX = 2 ** 63 - 1
_BOUND = r'(-?[0-9.]+(?:e-?[0-9]+)?)'


def interval(constraint: str) -> tuple[float, float] | None:
    """Return the closed interval [low, high] of a constraint's text, or None if it is none.

    ROS ranges are closed: an open end (``> 0``, ``in (0, 1)``) is the next float inside it,
    an unbounded one the largest float. ``finite, > 0``, ``>= 1``, ``< 0``, ``in (0, 1]``,
    ``an integer in [1, 64]`` are intervals; a choice or a relation between parameters is
    not (its text stays the only constraint).
    """
    big = sys.float_info.max
    text = constraint.removeprefix('finite, ').removeprefix('an integer ').strip()
    one = re.fullmatch(rf'(>=|>|<=|<) {_BOUND}', text)
    if one:
        op, value = one.group(1), float(one.group(2))
        return {'>=': (value, big), '>': (math.nextafter(value, big), big),
                '<=': (-big, value), '<': (-big, math.nextafter(value, -big))}[op]
    two = re.fullmatch(rf'in ([\[(]){_BOUND}, {_BOUND}([\])])', text)
    if two:
        low, high = float(two.group(2)), float(two.group(3))
        return (low if two.group(1) == '[' else math.nextafter(low, big),
                high if two.group(4) == ']' else math.nextafter(high, -big))
    return None
