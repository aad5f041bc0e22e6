<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ballscrew_ros</name>
  <version>0.1.0</version>
  <description>
    Networked ball-screw servo axis with LuGre friction (eqs 1-5 of "Fuzzy Sliding Mode Control of a Ball Screw
    Driven Stage") and the SMC, complementary SMC and fuzzy SMC controllers, as ROS 2 nodes with MCAP recording
    and offline analysis.
  </description>
  <maintainer email="maintainers@ballscrew-ros.invalid">ballscrew_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages imported by ballscrew_ros/ and launch/ (test/test_package_xml.py checks this list) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- third-party Python, by rosdistro rosdep key (minimum versions as setup.py: a Jazzy install's) -->
  <exec_depend version_gte="1.26">python3-numpy</exec_depend>
  <exec_depend version_gte="1.11">python3-scipy</exec_depend>
  <exec_depend version_gte="3.6">python3-matplotlib</exec_depend>
  <exec_depend version_gte="0.59">python3-numba</exec_depend>
  <exec_depend version_gte="6.0">python3-yaml</exec_depend>
  <exec_depend version_gte="4.66">python3-tqdm</exec_depend>
  <!-- pip-only keys: rosbags is in rosdistro; mcap and foxglove-sdk are not, see rosdep/ballscrew_ros.yaml and
       doc/install.md -->
  <exec_depend version_gte="0.10">python3-rosbags-pip</exec_depend>
  <exec_depend version_gte="1.1">python3-mcap-pip</exec_depend>
  <exec_depend version_gte="0.30">python3-foxglove-sdk-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>python3-scikit-fuzzy-pip</test_depend>
  <test_depend>python3-networkx</test_depend>
  <test_depend>python3-websockets</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>
  <test_depend>python3-rosdep</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
