"""config/track_response.rviz and config/foxglove_layout.json show what the nodes publish.

Every topic either file names is one the nodes publish, with a display of its type, and
the fixed frame is the frame the node stamps its point cloud with; the names and types
come from the nodes' code.
"""
import json
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
import yaml  # noqa: E402

from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402

from transrad_ros.nodes.outputs import topic, TOPICS  # noqa: E402
from transrad_ros.nodes.wire import FRAME_ID, ODOMETRY_TOPIC  # noqa: E402

CONFIG = Path(__file__).resolve().parents[1] / 'config'
#: Every topic the two nodes publish (at the root namespace), with its message type.
PUBLISHED = {'/' + topic(key): kind for key, kind, _ in TOPICS} | {'/' + ODOMETRY_TOPIC: Odometry}
RVIZ_DISPLAYS = {'rviz_default_plugins/PointCloud2': PointCloud2,
                 'rviz_default_plugins/Odometry': Odometry}


def rviz_displays(displays):
    """Yield (class, topic) of every display that subscribes, groups opened."""
    for display in displays:
        yield from rviz_displays(display.get('Displays', []))
        if 'Topic' in display:
            yield display['Class'], display['Topic']['Value']


def test_the_rviz_config_shows_the_deflected_beam_in_the_track_frame():
    manager = yaml.safe_load((CONFIG / 'track_response.rviz').read_text())['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == FRAME_ID
    shown = list(rviz_displays(manager['Displays']))
    for kind, name in shown:
        assert name in PUBLISHED, f'{name} is published by neither node'
        assert RVIZ_DISPLAYS[kind] is PUBLISHED[name], f'a {kind} display for {name}'
    assert ('rviz_default_plugins/PointCloud2', '/' + topic('deflection')) in shown


def test_the_foxglove_layout_reads_published_topics_and_fields():
    panels = json.loads((CONFIG / 'foxglove_layout.json').read_text())['configById']
    kinds = {name.split('!')[0] for name in panels}
    assert kinds == {'3D', 'Plot', 'RawMessages'}
    (scene,) = (config for name, config in panels.items() if name.startswith('3D!'))
    assert scene['followTf'] == FRAME_ID
    assert '/' + topic('deflection') in scene['topics']
    paths = [path['value'] for name, config in panels.items() if name.startswith('Plot!')
             for path in config['paths']]
    paths += [config['topicPath'] for name, config in panels.items()
              if name.startswith('RawMessages!')]
    assert '/' + topic('status') in paths
    assert '/' + topic('plastic_deformation') + '.data[:]' in paths
    for name in scene['topics']:
        assert name in PUBLISHED, f'{name} is published by neither node'
    for path in paths:      # message path syntax: /topic.field[...]
        name, _, field = path.partition('.')
        assert name in PUBLISHED, f'{name} is published by neither node'
        if field:
            assert field.split('[')[0] in PUBLISHED[name].get_fields_and_field_types(), path
