<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- pnpy as a ROS 2 package, for colcon (docs/ros.md, "Building with colcon"). The Python
     package and its executables (pnpy, pnpy_ros_node) are defined in pyproject.toml. -->
<package format="3">
  <name>pnpy</name>
  <version>0.1.0</version>
  <description>
    Petri Net Plans executor for robots with a learning layer (UCBVI): plans run as a ROS 2 node,
    actions bound to ROS 2 actions, services and topics, guards read from topics, engagement from
    a detector topic or a camera.
  </description>
  <maintainer email="pnpy@example.org">pnpy maintainers</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- transitions (the action lifecycle) has no rosdep key everywhere: pip install transitions -->

  <test_depend>test_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
