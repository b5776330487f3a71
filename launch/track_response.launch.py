"""Start the track node and the train simulator with the shipped configs.

    ros2 launch transrad_ros track_response.launch.py [namespace:=/line1] [rviz:=true]

Both nodes read config/track_response.yaml (the case and the track node's settings); the
simulator also reads config/train_simulator.yaml. ``rviz:=true`` also starts RViz2 with
config/track_response.rviz (at the root namespace: its topics are absolute).
"""
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return the two nodes, in the namespace given by ``namespace``; RViz2 if ``rviz``."""
    config = Path(get_package_share_directory('transrad_ros')) / 'config'
    namespace = LaunchConfiguration('namespace')
    track = str(config / 'track_response.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='', description='namespace of both'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='also start rviz2 with config/track_response.rviz'),
        Node(package='transrad_ros', executable='track_response', namespace=namespace,
             parameters=[track], output='screen'),
        Node(package='transrad_ros', executable='train_simulator', namespace=namespace,
             parameters=[track, str(config / 'train_simulator.yaml')], output='screen'),
        Node(package='rviz2', executable='rviz2',
             arguments=['-d', str(config / 'track_response.rviz')],
             condition=IfCondition(LaunchConfiguration('rviz'))),
    ])
