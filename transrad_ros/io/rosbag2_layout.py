"""What rosbag2 writes for a topic: names, the ros2msg schema, the type hash, the QoS offer.

The recorder (mcap_sink.py) writes these so that rosbag2's readers, rosbags and Foxglove find
what ``ros2 bag record`` (storage plugin mcap, Jazzy) would have written.
"""
import importlib.util
import json
import os
from pathlib import Path
import re
import sys

import yaml

DELIMITER = '=' * 80
# rosbag2 (LocalMessageDefinitionSource) finds dependencies with this pattern and these
# primitives; the same rules give the same dependency set, hence the same schema text.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'))
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}  # RMW_DURATION_INFINITE
# What Fast DDS resolves SYSTEM_DEFAULT to for a publisher, as discovery then reports it.
_SYSTEM_DEFAULT = {'reliability': 'reliable', 'durability': 'volatile',
                   'liveliness': 'automatic'}


def split_type_name(type_name):
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into (package, interface, type).

    Parameters
    ----------
    type_name : str
        A ROS interface name; both spellings occur in .msg files and topic metadata.

    Returns
    -------
    tuple of str
    """
    parts = type_name.split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3 or not all(parts):
        raise ValueError(f'not a ROS message type name: {type_name!r}')
    return tuple(parts)


def fully_qualified(topic):
    """Return a topic name as rosbag2 records it: relative names in the root namespace.

    Parameters
    ----------
    topic : str
        A topic name, absolute or relative.

    Returns
    -------
    str
    """
    return topic if topic.startswith('/') else '/' + topic


def interface_file(type_name, suffix):
    """Find an installed interface file, as rosbag2 does through the ament index.

    The prefixes are ``AMENT_PREFIX_PATH`` (``sys.prefix`` when unset, as in a venv with the
    PyPI wheels), then the prefix the package's Python module is installed under, so a sourced
    workspace and a bare venv both work.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``.
    suffix : str
        ``.msg`` or ``.json``.

    Returns
    -------
    pathlib.Path
    """
    package, interface, name = split_type_name(type_name)
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', sys.prefix).split(os.pathsep)
                if p]
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin is not None:
        prefixes.extend(Path(spec.origin).parents)
    for prefix in prefixes:
        candidate = prefix / 'share' / package / interface / (name + suffix)
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f'no {name}{suffix} of {package} under {[str(p) for p in prefixes]}')


def _dependencies(text, package):
    names = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name not in _PRIMITIVES:
            names.add(name if '/' in name else f'{package}/{name}')
    return names


def message_definition(type_name):
    """Return the ``ros2msg`` schema text rosbag2 stores for a type.

    The type's .msg text, then each dependency (sorted, depth-first, each once) after a line
    of 80 ``=`` and a line ``MSG: pkg/Type``: byte for byte what rosbag2 writes, so tools that
    key on schema data see one schema.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``.

    Returns
    -------
    str
    """
    seen = set()

    def append(name):
        text = interface_file(name, '.msg').read_bytes().decode('utf-8')
        parts = [text]
        for dependency in sorted(_dependencies(text, split_type_name(name)[0])):
            if dependency not in seen:
                seen.add(dependency)
                parts.append(f'\n{DELIMITER}\nMSG: {dependency}\n{append(dependency)}')
        return ''.join(parts)

    return append(type_name)


def type_hash(type_name):
    """Return the RIHS01 type hash that a publisher of the type advertises.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``.

    Returns
    -------
    str
    """
    full_name = '/'.join(split_type_name(type_name))
    hashes = json.loads(interface_file(type_name, '.json').read_text())['type_hashes']
    return next(h['hash_string'] for h in hashes if h['type_name'] == full_name)


def _duration(value):
    nanoseconds = value.nanoseconds
    if nanoseconds == 0:  # unspecified: DDS discovery reports it as infinite
        return dict(_INFINITE)
    return {'sec': nanoseconds // 10**9, 'nsec': nanoseconds % 10**9}


def offered_qos(profile=None):
    """Describe a publisher's offer as ``ros2 bag record`` stores it (metadata version 9).

    rosbag2 stores the offers that DDS discovery reports, which carry no history or depth
    (``unknown``, 0), give unspecified durations as infinite and resolve system defaults.

    Parameters
    ----------
    profile : rclpy.qos.QoSProfile, optional
        The publisher's profile; None is a default publisher (reliable, volatile).

    Returns
    -------
    dict
    """
    offer = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
             'durability': 'volatile', 'deadline': dict(_INFINITE),
             'lifespan': dict(_INFINITE), 'liveliness': 'automatic',
             'liveliness_lease_duration': dict(_INFINITE),
             'avoid_ros_namespace_conventions': False}
    if profile is None:
        return offer
    for policy in ('reliability', 'durability', 'liveliness'):
        name = getattr(profile, policy).name.lower()
        offer[policy] = _SYSTEM_DEFAULT[policy] if name == 'system_default' else name
    for duration in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        offer[duration] = _duration(getattr(profile, duration))
    offer['avoid_ros_namespace_conventions'] = bool(profile.avoid_ros_namespace_conventions)
    return offer


class _Dumper(yaml.SafeDumper):
    """Indent block sequences inside mappings, as yaml-cpp (rosbag2's emitter) does."""

    def increase_indent(self, flow=False, indentless=False):
        return super().increase_indent(flow, False)


def dump_yaml(data):
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False)


def ros_type_name(message):
    package, interface = type(message).__module__.split('.')[:2]
    return f'{package}/{interface}/{type(message).__name__}'
