"""ament_python package definition; also a plain pip-installable package."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'transrad_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['tests']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config',
         sorted(glob('config/*.yaml') + glob('config/*.rviz') + glob('config/*.json'))),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['numpy', 'scipy', 'numba', 'threadpoolctl', 'pyyaml', 'matplotlib',
                      'dask[distributed]', 'tqdm'],
    extras_require={
        'ros': ['ros-jazzy-rclpy[fastrtps]', 'ros-jazzy-common-interfaces', 'mcap',
                'mcap-ros2-support', 'rerun-sdk'],
        'dev': ['pytest', 'rosbags', 'pymcap-cli', 'colcon-core', 'colcon-ros',
                'colcon-common-extensions', 'flake8', 'pydocstyle'],
        'test': ['pytest', 'rosbags', 'pymcap-cli', 'flake8', 'pydocstyle'],  # colcon test
    },
    zip_safe=True,
    maintainer='transrad_ros developers',
    maintainer_email='dev@transrad.invalid',
    description='Sequential Laplace solver for railway transition zones, as a ROS 2 node',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'transrad-simulate = transrad_ros.cli.simulate:main',
            'transrad-fig7 = transrad_ros.cli.fig7:main',
            'transrad-snapshots = transrad_ros.cli.snapshots:main',
            'transrad-replay = transrad_ros.cli.replay:main',
            'transrad-recover = transrad_ros.cli.recover:main',
            'transrad-study = transrad_ros.cli.study:main',
            'track_response = transrad_ros.nodes.track_response:main',
            'train_simulator = transrad_ros.nodes.train_simulator:main',
        ],
    },
)
