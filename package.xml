<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>transrad_ros</name>
  <version>0.1.0</version>
  <description>
    Transition radiation in a railway track: an infinite Euler-Bernoulli beam on a locally
    inhomogeneous, elasto-plastic Winkler foundation under a moving load, solved by the
    sequential Laplace transform method, served as a ROS 2 node.
  </description>
  <maintainer email="dev@transrad.invalid">transrad_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- On PyPI only: keys in rosdistro's pip form (python3-<name>-pip); pip install them
       where rosdep does not resolve them (setup.py extras "ros" and "test"). -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-rerun-sdk-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-flake8</test_depend>
  <test_depend>python3-pydocstyle</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-pymcap-cli-pip</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
