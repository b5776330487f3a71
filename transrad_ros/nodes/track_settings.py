"""track_response's own parameters (the case's are the core's fields) and their checks."""
import math
from pathlib import Path
import time

from transrad_ros.core.model.describe import Setting
from transrad_ros.core.model.params import ParameterError

#: The node's own parameters (the case's are the core's fields, core.model.describe.PARAMETERS).
SETTINGS = {
    'mcap_path': Setting('', 'MCAP file of all inputs and outputs, its folder the bag; '
                         '{namespace}, {name}, {time} are the node\'s', "'' records none",
                         ''),
    'rrd_path': Setting('', 'Rerun recording; the same fields as mcap_path', "'' writes none",
                        ''),
    'overwrite_recording': Setting('', 'replace a recording that exists at mcap_path or '
                                   'rrd_path', 'true or false', False),
    'rerun_url': Setting('', 'Rerun viewer to stream to, e.g. rerun+http://...:9876/proxy',
                         "'' streams to none", ''),
    'velocity_tolerance': Setting('', 'relative speed change that restarts the solver',
                                  'finite, > 0', 0.02),
    'position_tolerance': Setting('m', 'allowed |x - (x_prev + v dt)| between two messages',
                                  'finite, > 0', 0.5),
    'max_speed': Setting('m/s', 'faster odometry is refused', 'finite, > 0', 1000.0),
    'max_lag': Setting('s', 'behind the stamps, only each slice\'s last frame goes out',
                       'finite, > 0', 0.1),
    'decimation': Setting('', 'publish every n-th solver frame', '>= 1', 1),
    'rerun_decimation': Setting('', 'log every n-th published frame to Rerun (1-3 ms each)',
                                '>= 1', 10),
    'status_period': Setting('s', 'wall time between track/status messages', 'finite, > 0',
                             0.5),
    'time_jump_forward': Setting('s', 'a stamp this far ahead of the last one resets the '
                                 'passage', 'finite, > 0', 10.0),
    'time_jump_backward': Setting('s', 'a stamp this far behind the last one resets the '
                                  'passage', 'finite, > 0', 0.1),
    'odometry_reliability': Setting('', 'QoS reliability of the odometry subscription',
                                    "'best_effort' (any publisher) or 'reliable'",
                                    'best_effort'),
}


def check_settings(settings):
    """Refuse settings outside their range, naming the parameter."""
    for name in ('velocity_tolerance', 'position_tolerance', 'max_speed', 'max_lag',
                 'status_period', 'time_jump_forward', 'time_jump_backward'):
        if not (math.isfinite(settings[name]) and settings[name] > 0):
            raise ParameterError(f'{name} must be a finite number > 0, got {settings[name]!r}')
    if settings['odometry_reliability'] not in ('best_effort', 'reliable'):
        raise ParameterError("odometry_reliability must be 'best_effort' or 'reliable', got "
                             f"{settings['odometry_reliability']!r}")
    for name in ('decimation', 'rerun_decimation'):
        if settings[name] < 1:
            raise ParameterError(f'{name} must be an integer >= 1, got {settings[name]!r}')


#: The fields a recording path may name, as ``ros2 bag record`` names its folders.
FIELDS = ('namespace', 'name', 'time')


def recording_path(template: str, namespace: str, name: str, overwrite: bool,
                   now: float | None = None) -> Path | None:
    """Resolve a recording path's fields; refuse one that exists unless ``overwrite``.

    ``{namespace}`` is the node's namespace without its slashes ('' at the root, ``a_b``
    for ``/a/b``), ``{name}`` its name, ``{time}`` the start time as
    ``YYYY_MM_DD-HH_MM_SS`` (local time). Returns None for an empty template. Only a
    regular file counts as an existing recording.
    """
    if not template:
        return None
    fields = {'namespace': namespace.strip('/').replace('/', '_'), 'name': name,
              'time': time.strftime('%Y_%m_%d-%H_%M_%S', time.localtime(now))}
    try:
        path = Path(template.format(**fields))
    except (KeyError, IndexError, ValueError) as error:
        raise ParameterError(f'recording path {template!r}: {error!r} is not one of the '
                             f'fields {", ".join("{" + f + "}" for f in FIELDS)}') from None
    if path.is_file() and not overwrite:        # a device (/dev/full, say) is no recording
        raise ParameterError(f'{path} exists: set overwrite_recording:=true to replace it, or '
                             'name another path (e.g. with {time})')
    return path
