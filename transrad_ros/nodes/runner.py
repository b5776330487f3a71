"""Start a node, spin it, and shut ROS down cleanly on SIGINT or SIGTERM; or print its help."""
import math
import sys
import time

import rclpy
import rclpy.logging
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from transrad_ros.core.model.params import ParameterError


class Throttled:
    """Log at most once per ``period`` seconds for each kind of message (either thread).

    The first of each kind always goes out. (rclpy's ``throttle_duration_sec`` finds its
    caller's source line before it decides: a fraction of a millisecond a call, even when
    it then says nothing.) Each level is logged from a line of its own: rclpy fixes the
    severity of each calling line at its first call and raises ValueError on another.
    """

    def __init__(self, logger, period: float):
        self.logger, self.period, self._logged = logger, period, {}

    def __call__(self, level: str, kind: str, text: str) -> None:
        """Log ``text`` at ``level`` (info, warning, error) unless ``kind`` was just logged."""
        now = time.monotonic()
        if now - self._logged.get(kind, -math.inf) < self.period:
            return
        self._logged[kind] = now
        if level == 'error':
            self.logger.error(text)
        elif level == 'warning':
            self.logger.warning(text)
        else:
            self.logger.info(text)


def usage(name: str, summary: str, settings: dict) -> str:
    """Return a node's ``--help``: how to run it, its own parameters, then the case's."""
    from transrad_ros.config import parameter_help
    lines = [f'usage: ros2 run transrad_ros {name} [--ros-args -p NAME:=VALUE ...'
             ' --params-file FILE]', '', summary, '', f'parameters of {name}:']
    for key, spec in settings.items():
        unit = f' [{spec.unit}]' if spec.unit else ''
        lines.append(f'  {key} = {spec.default!r}{unit}: {spec.description} '
                     f'({spec.constraint})')
    return '\n'.join(lines + ['', parameter_help()])


def wants_help(args) -> bool:
    """Return whether the command line asks for help (-h or --help before any --ros-args)."""
    args = sys.argv[1:] if args is None else list(args)[1:]
    user = args[:args.index('--ros-args')] if '--ros-args' in args else args
    return '-h' in user or '--help' in user


def run_node(name, make, body, args=None):
    """Create a node and run it until `body` returns or SIGINT/SIGTERM shuts ROS down.

    A signal may arrive at any point, construction included; the executor can then fail on
    the dead context instead of raising ExternalShutdownException (ros2/rclpy#398), which is
    a shutdown too.

    Parameters
    ----------
    name : str
        Logger name for a failed start.
    make : callable
        ``make(args)`` returns the node; may raise ParameterError (or OSError: a file it
        cannot create).
    body : callable
        ``body(node, executor)`` spins; it cleans up after itself in ``finally``.
    args : list of str, optional
        Command line, default sys.argv.

    Returns
    -------
    int
        Exit status: 1 if the node could not start (invalid arguments or parameters), else 0.
    """
    try:
        rclpy.init(args=args)
    except RuntimeError as error:   # rcl: a missing or malformed --params-file, bad arguments
        rclpy.logging.get_logger(name).fatal(f'cannot start: {error}')
        return 1
    node = executor = None
    try:
        try:
            node = make(args)
        except (ParameterError, OSError) as error:
            rclpy.logging.get_logger(name).fatal(f'cannot start: {error}')
            return 1
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        body(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
